// Origami Studio bridge: Arduino Mega 2560 between the desktop (USB serial) and the module
// boards (I2C). Protocol: docs/protocol.md. Build: `make -C firmware sync` copies the shared
// protocol code into src/, then `arduino-cli compile -b arduino:avr:mega firmware/bridge`.
//
// Safety: the modules are stopped (hold position) when no valid frame arrived for
// WATCHDOG_MS, when a module stops answering, or on STOP. Every stop is latched until the
// host sends RESET_STOP. The watchdog arms at the first valid frame after power-up.
// A boot (power-up or reset) sets BOOTED: targets are refused until the host sends CLEAR_BOOT,
// so a host that knew the encoder zero from before the boot never drives from the new one.

#include <Wire.h>

#include "src/module_bus.h"
#include "src/origami_protocol.h"

static const uint32_t BAUD = 500000;      // exact on a 16 MHz Mega (U2X), 0% error
static const uint16_t WATCHDOG_MS = 150;  // protocol promise: stopped within 200 ms
static const uint16_t POLL_MS = 5;        // I2C state poll period
static const uint8_t MISSES_TO_FAULT = 3; // consecutive failed polls before a module is lost
static const uint8_t FW_MAJOR = 1, FW_MINOR = 1;

static op_reader reader;
static op_message request, reply;
static uint8_t wire_out[OP_MAX_WIRE];

static uint8_t n_modules = 0;
static uint8_t addresses[OP_MAX_MODULES];
static int32_t measured[OP_MAX_MODULES * 3];
static uint8_t module_faults[OP_MAX_MODULES];
static uint8_t misses[OP_MAX_MODULES];

static bool stopped = false, watchdog_tripped = false, fault_latched = false, led_on = false;
static bool armed = false;
static bool booted = true;  // cleared by CLEAR_BOOT; a reset starts it again
static uint32_t last_rx_ms = 0, last_poll_ms = 0;

static bool module_write(uint8_t index, uint8_t cmd, const int32_t *counts, uint8_t value) {
  uint8_t buf[OP_MODULE_MAX_WRITE];
  uint8_t len = op_module_pack_command(cmd, counts, value, buf);
  Wire.beginTransmission(addresses[index]);
  Wire.write(buf, len);
  return Wire.endTransmission() == 0;
}

static bool module_poll(uint8_t index) {
  uint8_t buf[OP_MODULE_STATUS_SIZE];
  uint8_t status;
  int32_t counts[3];
  if (Wire.requestFrom(addresses[index], (uint8_t)OP_MODULE_STATUS_SIZE) != OP_MODULE_STATUS_SIZE) {
    return false;
  }
  for (uint8_t i = 0; i < OP_MODULE_STATUS_SIZE; ++i) buf[i] = (uint8_t)Wire.read();
  if (!op_module_unpack_status(buf, &status, counts)) return false;
  module_faults[index] = status & 0x0F;
  memcpy(&measured[3 * index], counts, sizeof counts);
  return true;
}

static void discover() {
  n_modules = 0;
  for (uint8_t a = OP_MODULE_BASE_ADDRESS; a < OP_MODULE_BASE_ADDRESS + OP_MAX_MODULES; ++a) {
    Wire.beginTransmission(a);
    if (Wire.endTransmission() == 0) addresses[n_modules++] = a;
  }
  for (uint8_t i = 0; i < n_modules; ++i) {
    module_faults[i] = 0;
    misses[i] = 0;
    module_poll(i);
  }
}

static void stop_all() {
  stopped = true;
  for (uint8_t i = 0; i < n_modules; ++i) module_write(i, OP_MCMD_HOLD, 0, 0);
}

static void poll_modules() {
  bool lost = false;
  for (uint8_t i = 0; i < n_modules; ++i) {
    if (module_poll(i)) {
      misses[i] = 0;
    } else if (misses[i] < 255) {
      ++misses[i];
    }
    if (misses[i] >= MISSES_TO_FAULT) {
      module_faults[i] |= OP_FAULT_NO_RESPONSE;
      lost = true;
    }
  }
  if (lost && !fault_latched) {
    fault_latched = true;
    stop_all();
  }
}

static void fill_state(op_message *m) {
  m->type = OP_STATE;
  m->flags = (stopped ? OP_FLAG_STOPPED : 0) | (watchdog_tripped ? OP_FLAG_WATCHDOG : 0) |
             (led_on ? OP_FLAG_LED : 0) | (fault_latched ? OP_FLAG_FAULT : 0) |
             (booted ? OP_FLAG_BOOTED : 0);
  m->n = n_modules;
  for (uint8_t i = 0; i < n_modules; ++i) {
    m->faults[i] = module_faults[i];
    m->counts[3 * i] = measured[3 * i];
    m->counts[3 * i + 1] = measured[3 * i + 1];
    m->counts[3 * i + 2] = measured[3 * i + 2];
  }
}

static void error_reply(uint8_t code, uint8_t detail) {
  reply.type = OP_ERROR;
  reply.code = code;
  reply.detail = detail;
}

static void handle(const op_message *req) {
  memset(&reply, 0, sizeof reply);
  reply.seq = req->seq;
  switch (req->type) {
    case OP_HELLO:
      reply.type = OP_HELLO_REPLY;
      reply.version = OP_PROTOCOL_VERSION;
      reply.fw_major = FW_MAJOR;
      reply.fw_minor = FW_MINOR;
      reply.modules = n_modules;
      reply.watchdog_ms = WATCHDOG_MS;
      break;
    case OP_DISCOVER:
      discover();
      reply.type = OP_MODULES;
      reply.n = n_modules;
      memcpy(reply.addresses, addresses, n_modules);
      break;
    case OP_HEARTBEAT:
      fill_state(&reply);
      break;
    case OP_SET_TARGETS:
      if (req->n != n_modules) {
        error_reply(OP_E_MODULE_COUNT, n_modules);
      } else if (stopped || booted) {
        error_reply(OP_E_STOPPED, OP_SET_TARGETS);
      } else {
        for (uint8_t i = 0; i < n_modules; ++i) {
          module_write(i, OP_MCMD_TARGETS, &req->counts[3 * i], 0);
        }
        fill_state(&reply);
      }
      break;
    case OP_ZERO:
      for (uint8_t i = 0; i < n_modules; ++i) {
        // The board acknowledged: report the new origin now, not at the next poll (5 ms).
        if ((req->value & (1u << i)) && module_write(i, OP_MCMD_ZERO, 0, 0)) {
          memset(&measured[3 * i], 0, 3 * sizeof measured[0]);
        }
      }
      reply.type = OP_ACK;
      reply.value = OP_ZERO;
      break;
    case OP_LED:
      led_on = req->value != 0;
      if (n_modules) module_write(n_modules - 1, OP_MCMD_LED, 0, req->value);  // tip module
      reply.type = OP_ACK;
      reply.value = OP_LED;
      break;
    case OP_STOP:
      stop_all();
      reply.type = OP_ACK;
      reply.value = OP_STOP;
      break;
    case OP_RESET_STOP: {
      uint8_t lost = 0xFF;
      for (uint8_t i = 0; i < n_modules && lost == 0xFF; ++i) {
        if (module_faults[i] & OP_FAULT_NO_RESPONSE) lost = i;
      }
      if (lost != 0xFF) {
        error_reply(OP_E_MODULE_FAULT, lost);
      } else {
        for (uint8_t i = 0; i < n_modules; ++i) module_write(i, OP_MCMD_ENABLE, 0, 0);
        stopped = watchdog_tripped = fault_latched = false;
        reply.type = OP_ACK;
        reply.value = OP_RESET_STOP;
      }
      break;
    }
    case OP_CLEAR_BOOT:
      booted = false;
      reply.type = OP_ACK;
      reply.value = OP_CLEAR_BOOT;
      break;
    default:  // replies sent to the bridge
      error_reply(OP_E_UNKNOWN_TYPE, req->type);
      break;
  }
}

static void send_reply() {
  size_t n = op_encode_message(&reply, wire_out, sizeof wire_out);
  if (n == 0) return;
  Serial.write((uint8_t)0);  // leading delimiter flushes the host's partial frame, if any
  Serial.write(wire_out, n);
}

void setup() {
  Serial.begin(BAUD);
  Wire.begin();
  Wire.setClock(400000);
  Wire.setWireTimeout(3000, true);  // us; a hung bus must not hang the watchdog
  op_reader_init(&reader);
  discover();
  for (uint8_t i = 0; i < n_modules; ++i) module_write(i, OP_MCMD_HOLD, 0, 0);
  for (uint8_t i = 0; i < n_modules; ++i) module_write(i, OP_MCMD_ENABLE, 0, 0);
}

void loop() {
  while (Serial.available() > 0) {
    op_status st = op_reader_push(&reader, (uint8_t)Serial.read(), &request);
    if (st == OP_NONE || st == OP_ERR_COBS || st == OP_ERR_CRC || st == OP_ERR_FRAME_LENGTH) {
      continue;  // not a frame we can trust: no reply, the host retries
    }
    last_rx_ms = millis();
    armed = true;
    if (st == OP_OK) {
      handle(&request);
    } else {
      memset(&reply, 0, sizeof reply);
      reply.seq = request.seq;
      if (st == OP_ERR_VERSION) error_reply(OP_E_BAD_VERSION, OP_PROTOCOL_VERSION);
      else if (st == OP_ERR_TYPE) error_reply(OP_E_UNKNOWN_TYPE, request.type);
      else if (st == OP_ERR_LENGTH) error_reply(OP_E_BAD_LENGTH, request.type);
      else error_reply(OP_E_BAD_VALUE, request.type);
    }
    send_reply();
  }
  uint32_t now = millis();
  if (armed && !stopped && (uint32_t)(now - last_rx_ms) > WATCHDOG_MS) {
    watchdog_tripped = true;
    stop_all();
  }
  if ((uint32_t)(now - last_poll_ms) >= POLL_MS) {
    last_poll_ms = now;
    poll_modules();
  }
}
