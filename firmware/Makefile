# Firmware: shared protocol code (plain C) + Arduino sketches.
#   make -C firmware sync        copy protocol/ into each sketch's src/ (needed by arduino-cli)
#   make -C firmware test        host build + shared test vectors + sketch syntax checks (pytest)
#   make -C firmware bridge      arduino-cli compile for the Mega 2560   (needs arduino-cli)
#   make -C firmware module      arduino-cli compile for the ATmega32U4  (needs arduino-cli)
PROTOCOL := protocol/origami_protocol.c protocol/origami_protocol.h protocol/module_bus.c protocol/module_bus.h
PYTHON ?= ../.venv/bin/python

.PHONY: sync test bridge module vectors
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
