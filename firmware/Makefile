# Firmware: shared protocol code (plain C) + Arduino sketches.
#   make -C firmware sync        copy protocol/ into each sketch's src/ (needed by arduino-cli)
#   make -C firmware test        host build + shared test vectors + sketch syntax checks, the AVR
#                                build and the bridge ELF in simavr (pytest)
#   make -C firmware bridge      arduino-cli compile for the Mega 2560   (needs arduino-cli)
#   make -C firmware module      arduino-cli compile for the ATmega32U4  (needs arduino-cli)
#   make -C firmware avr         avr-gcc build of both sketches against Debian's arduino-core-avr
#                                (gcc-avr, avr-libc, arduino-core-avr), -Wall -Wextra -Werror on
#                                our code; ELF/HEX + avr-size in $(BUILD)/{bridge,module}/
#   make -C firmware simavr      the simavr harness that runs the bridge ELF with its UART on a pty
#                                (gcc, libsimavr-dev, libelf-dev); see docs/protocol.md §9
PROTOCOL := protocol/origami_protocol.c protocol/origami_protocol.h protocol/module_bus.c protocol/module_bus.h
PYTHON ?= ../.venv/bin/python

.PHONY: sync test bridge module vectors avr avr-bridge avr-module simavr
sync:
	mkdir -p bridge/src module/src
	cp $(PROTOCOL) bridge/src/
	cp $(PROTOCOL) module/src/

vectors:
	cd .. && $(PYTHON) -m app.protocol.vectors

test:
	cd .. && $(PYTHON) -m pytest -q tests/firmware tests/app/protocol

bridge: sync
	arduino-cli compile -b arduino:avr:mega bridge

module: sync
	arduino-cli compile -b arduino:avr:leonardo module

# --- avr-gcc build (no arduino-cli): the flags of the core's platform.txt -------------------
ARDUINO_AVR ?= /usr/share/arduino/hardware/arduino/avr
BUILD ?= build
AVR_CC := avr-gcc
AVR_CXX := avr-g++
CORE_DIR := $(ARDUINO_AVR)/cores/arduino
WIRE_DIR := $(ARDUINO_AVR)/libraries/Wire/src
SPI_DIR := $(ARDUINO_AVR)/libraries/SPI/src
ARDUINO_VERSION := 10807
OUR_WARNINGS := -Wall -Wextra -Werror
COMMON := -g -Os -ffunction-sections -fdata-sections -flto -DF_CPU=16000000L \
  -DARDUINO=$(ARDUINO_VERSION) -DARDUINO_ARCH_AVR
CFLAGS_AVR := $(COMMON) -std=gnu11 -fno-fat-lto-objects
# DECIMAL_DIG: the core's WString.cpp needs it, avr-gcc 5's float.h defines it for C only.
CXXFLAGS_AVR := $(COMMON) -std=gnu++11 -fpermissive -fno-exceptions -fno-threadsafe-statics \
  -Wno-error=narrowing -DDECIMAL_DIG=__DECIMAL_DIG__

bridge_MCU := atmega2560
bridge_DEFS := -DARDUINO_AVR_MEGA2560
bridge_VARIANT := mega
bridge_LIBS := $(WIRE_DIR)/Wire.cpp $(WIRE_DIR)/utility/twi.c
bridge_INC := -I$(WIRE_DIR)
module_MCU := atmega32u4
module_DEFS := -DARDUINO_AVR_LEONARDO -DUSB_VID=0x2341 -DUSB_PID=0x8036 \
  '-DUSB_MANUFACTURER="Unknown"' '-DUSB_PRODUCT="Arduino Leonardo"'
module_VARIANT := leonardo
module_LIBS := $(WIRE_DIR)/Wire.cpp $(WIRE_DIR)/utility/twi.c $(SPI_DIR)/SPI.cpp
module_INC := -I$(WIRE_DIR) -I$(SPI_DIR)

CORE_SOURCES := $(wildcard $(CORE_DIR)/*.c $(CORE_DIR)/*.cpp $(CORE_DIR)/*.S)

# $(1): sketch name. The sketch and the shared protocol code are compiled first, with warnings
# as errors; the core and its libraries with the core's own flags (platform.txt; not ours to
# fix: Debian's twi.c warns about its fallthrough attributes under avr-gcc 5).
define avr_sketch
$(BUILD)/$(1)/$(1).elf: $(1)/$(1).ino $(PROTOCOL) $(CORE_SOURCES) $($(1)_LIBS) Makefile
	rm -rf $(BUILD)/$(1) && mkdir -p $(BUILD)/$(1)/src $(BUILD)/$(1)/obj
	cp $(PROTOCOL) $(BUILD)/$(1)/src/
	printf '#include <Arduino.h>\n#line 1 "$(1).ino"\n' > $(BUILD)/$(1)/$(1).cpp
	cat $(1)/$(1).ino >> $(BUILD)/$(1)/$(1).cpp
	set -e; inc="-I$(CORE_DIR) -I$(ARDUINO_AVR)/variants/$($(1)_VARIANT) $($(1)_INC)"; \
	$(AVR_CXX) -c $(CXXFLAGS_AVR) $(OUR_WARNINGS) -mmcu=$($(1)_MCU) $($(1)_DEFS) $$$$inc \
	  $(BUILD)/$(1)/$(1).cpp -o $(BUILD)/$(1)/obj/$(1).o; \
	objs=""; \
	for src in origami_protocol module_bus; do \
	  $(AVR_CC) -c $(CFLAGS_AVR) $(OUR_WARNINGS) -mmcu=$($(1)_MCU) $($(1)_DEFS) $$$$inc \
	    $(BUILD)/$(1)/src/$$$$src.c -o $(BUILD)/$(1)/obj/$$$$src.o; \
	  objs="$$$$objs $(BUILD)/$(1)/obj/$$$$src.o"; \
	done; \
	for src in $(CORE_SOURCES) $($(1)_LIBS); do \
	  obj=$(BUILD)/$(1)/obj/$$$$(basename $$$$src).o; objs="$$$$objs $$$$obj"; \
	  case $$$$src in \
	    *.cpp) $(AVR_CXX) -c $(CXXFLAGS_AVR) -mmcu=$($(1)_MCU) $($(1)_DEFS) $$$$inc $$$$src -o $$$$obj ;; \
	    *.S) $(AVR_CC) -c -g -x assembler-with-cpp -flto -mmcu=$($(1)_MCU) $($(1)_DEFS) $$$$inc $$$$src -o $$$$obj ;; \
	    *) $(AVR_CC) -c $(CFLAGS_AVR) -mmcu=$($(1)_MCU) $($(1)_DEFS) $$$$inc $$$$src -o $$$$obj ;; \
	  esac; \
	done; \
	$(AVR_CC) $(OUR_WARNINGS) -Os -g -flto -fuse-linker-plugin -Wl,--gc-sections -mmcu=$($(1)_MCU) \
	  -o $$@ $(BUILD)/$(1)/obj/$(1).o $$$$objs -lm
	avr-objcopy -O ihex -R .eeprom $$@ $(BUILD)/$(1)/$(1).hex
	avr-size --format=avr --mcu=$($(1)_MCU) $$@ | tee $(BUILD)/$(1)/size.txt

avr-$(1): $(BUILD)/$(1)/$(1).elf
endef
$(eval $(call avr_sketch,bridge))
$(eval $(call avr_sketch,module))

avr: avr-bridge avr-module

# --- the simavr harness (host gcc + libsimavr): runs $(BUILD)/bridge/bridge.elf on a pty -----
HOST_CC ?= gcc
simavr: $(BUILD)/bridge_sim
$(BUILD)/bridge_sim: simavr/bridge_sim.c $(PROTOCOL) Makefile
	mkdir -p $(BUILD)
	$(HOST_CC) -std=gnu99 -O2 -Wall -Wextra -Werror -Iprotocol $$(pkg-config --cflags simavr) \
	  simavr/bridge_sim.c protocol/origami_protocol.c protocol/module_bus.c -o $@ \
	  $$(pkg-config --libs simavr) -lelf -lutil
