// Origami Studio module board: ATmega32U4, three DRV8801 motor drivers, three LS7366R
// quadrature counters (SPI); local position control of the three tendon spools. I2C slave of
// the bridge (docs/protocol.md §6). Build: `make -C firmware sync`, then
// `arduino-cli compile -b arduino:avr:leonardo firmware/module` (a 32U4 at 16 MHz).
//
// Pin map: the paper's PCB is not published; the pins below are an example and must match the
// board. The module address is OP_MODULE_BASE_ADDRESS + the index set on ADDR0..ADDR2.

#include <SPI.h>
#include <Wire.h>

#include "src/module_bus.h"

static const uint8_t PIN_ENABLE[3] = {9, 10, 11};    // DRV8801 ENABLE (PWM)
static const uint8_t PIN_PHASE[3] = {4, 6, 8};       // DRV8801 PHASE (direction)
static const uint8_t PIN_NFAULT[3] = {A0, A1, A2};   // DRV8801 nFAULT (open drain, low = fault)
static const uint8_t PIN_NSLEEP = 12;                // DRV8801 nSLEEP, shared
static const uint8_t PIN_CS[3] = {5, 7, 13};         // LS7366R chip selects
static const uint8_t PIN_ADDR[3] = {A3, A4, A5};     // address jumpers (to ground = 1)
static const uint8_t PIN_LED = 30;                   // tip LED (TXLED on a Leonardo-style board)

// Control: PD on counts at 1 kHz, target slewed at the tendon speed limit.
static const float KP = 0.6f, KD = 0.02f;            // PWM per count, PWM per count/s
static const float MAX_COUNTS_PER_MS = 2.7f;         // 0.05 m/s / (2 pi 6 mm / 2048)
static const int32_t COUNT_MIN = 0, COUNT_MAX = 5432; // 0..0.10 m of tendon extension
static const int32_t FOLLOWING_LIMIT = 1500;         // counts
static const uint16_t FOLLOWING_MS = 500;
static const uint16_t BUS_TIMEOUT_MS = 250;          // no bridge traffic: hold position

static volatile uint8_t rx_buf[OP_MODULE_MAX_WRITE];
static volatile uint8_t rx_len = 0;
static volatile bool rx_ready = false;
static volatile uint32_t last_bus_ms = 0;
static uint8_t status_out[OP_MODULE_STATUS_SIZE];

static int32_t counts[3], target[3];
static float command[3];        // slewed target (counts)
static int32_t last_count[3];
static bool holding = true;     // start holding until the bridge enables us
static uint8_t faults = 0;
static uint16_t following_ms[3] = {0, 0, 0};

// --- LS7366R -------------------------------------------------------------------------
static void ls7366_write(uint8_t cs, uint8_t op, uint8_t value) {
  digitalWrite(cs, LOW);
  SPI.transfer(op);
  SPI.transfer(value);
  digitalWrite(cs, HIGH);
}

static int32_t ls7366_read_counter(uint8_t cs) {
  uint32_t v = 0;
  digitalWrite(cs, LOW);
  SPI.transfer(0x60);  // RD CNTR
  for (uint8_t i = 0; i < 4; ++i) v = (v << 8) | SPI.transfer(0x00);
  digitalWrite(cs, HIGH);
  return (int32_t)v;
}

static void ls7366_clear(uint8_t cs) {
  digitalWrite(cs, LOW);
  SPI.transfer(0x20);  // CLR CNTR
  digitalWrite(cs, HIGH);
}

static uint8_t ls7366_read_mdr0(uint8_t cs) {
  digitalWrite(cs, LOW);
  SPI.transfer(0x48);  // RD MDR0
  uint8_t v = SPI.transfer(0x00);
  digitalWrite(cs, HIGH);
  return v;
}

// --- motors --------------------------------------------------------------------------
static void drive(uint8_t j, float u) {
  if (u > 255.0f) u = 255.0f;
  if (u < -255.0f) u = -255.0f;
  digitalWrite(PIN_PHASE[j], u >= 0.0f ? HIGH : LOW);
  analogWrite(PIN_ENABLE[j], (int)(u >= 0.0f ? u : -u));
}

static void hold_here() {
  holding = true;
  for (uint8_t j = 0; j < 3; ++j) {
    target[j] = counts[j];
    command[j] = (float)counts[j];
  }
}

// --- I2C slave (interrupt context: copy only) ----------------------------------------
static void on_receive(int n) {
  uint8_t len = 0;
  while (Wire.available() > 0) {
    uint8_t b = (uint8_t)Wire.read();
    if (len < OP_MODULE_MAX_WRITE) rx_buf[len++] = b;
  }
  if (n > 0 && !rx_ready) {
    rx_len = len;
    rx_ready = true;
  }
  last_bus_ms = millis();
}

static void on_request() {
  Wire.write(status_out, OP_MODULE_STATUS_SIZE);
  last_bus_ms = millis();
}

static void apply_command() {
  uint8_t buf[OP_MODULE_MAX_WRITE];
  uint8_t len;
  noInterrupts();
  len = rx_len;
  for (uint8_t i = 0; i < len; ++i) buf[i] = rx_buf[i];
  rx_ready = false;
  interrupts();
  if (!op_module_check_command(buf, len)) return;
  switch (buf[0]) {
    case OP_MCMD_TARGETS:
      if (holding) break;
      for (uint8_t j = 0; j < 3; ++j) {
        int32_t t = (int32_t)((uint32_t)buf[1 + 4 * j] | ((uint32_t)buf[2 + 4 * j] << 8) |
                              ((uint32_t)buf[3 + 4 * j] << 16) | ((uint32_t)buf[4 + 4 * j] << 24));
        target[j] = t < COUNT_MIN ? COUNT_MIN : (t > COUNT_MAX ? COUNT_MAX : t);
      }
      break;
    case OP_MCMD_HOLD:
      hold_here();
      break;
    case OP_MCMD_ZERO:
      for (uint8_t j = 0; j < 3; ++j) ls7366_clear(PIN_CS[j]);
      for (uint8_t j = 0; j < 3; ++j) counts[j] = last_count[j] = 0;
      {
        bool was_holding = holding;
        hold_here();  // new origin: target = here
        holding = was_holding;
      }
      break;
    case OP_MCMD_ENABLE:
      hold_here();
      holding = false;
      faults &= (uint8_t)~OP_FAULT_FOLLOWING;
      break;
    case OP_MCMD_LED:
      digitalWrite(PIN_LED, buf[1] ? HIGH : LOW);
      break;
  }
}

void setup() {
  uint8_t index = 0;
  for (uint8_t j = 0; j < 3; ++j) {
    pinMode(PIN_ENABLE[j], OUTPUT);
    pinMode(PIN_PHASE[j], OUTPUT);
    pinMode(PIN_NFAULT[j], INPUT_PULLUP);
    pinMode(PIN_CS[j], OUTPUT);
    digitalWrite(PIN_CS[j], HIGH);
    pinMode(PIN_ADDR[j], INPUT_PULLUP);
    if (digitalRead(PIN_ADDR[j]) == LOW) index |= (uint8_t)(1u << j);
  }
  pinMode(PIN_NSLEEP, OUTPUT);
  digitalWrite(PIN_NSLEEP, HIGH);
  pinMode(PIN_LED, OUTPUT);
  SPI.begin();
  SPI.beginTransaction(SPISettings(2000000, MSBFIRST, SPI_MODE0));
  for (uint8_t j = 0; j < 3; ++j) {
    ls7366_write(PIN_CS[j], 0x88, 0x03);  // WR MDR0: x4 quadrature, free-running, no index
    ls7366_write(PIN_CS[j], 0x90, 0x00);  // WR MDR1: 4-byte counter, counting enabled
    ls7366_clear(PIN_CS[j]);
  }
  Wire.begin((uint8_t)(OP_MODULE_BASE_ADDRESS + index));
  Wire.onReceive(on_receive);
  Wire.onRequest(on_request);
  hold_here();
}

void loop() {
  static uint32_t last_ms = 0;
  uint32_t now = millis();
  if (rx_ready) apply_command();
  if (now == last_ms) return;  // 1 kHz control
  uint32_t elapsed = now - last_ms;
  last_ms = now;

  faults &= (uint8_t)~(OP_FAULT_DRIVER | OP_FAULT_ENCODER);
  for (uint8_t j = 0; j < 3; ++j) {
    counts[j] = ls7366_read_counter(PIN_CS[j]);
    if (digitalRead(PIN_NFAULT[j]) == LOW) faults |= OP_FAULT_DRIVER;
    if (ls7366_read_mdr0(PIN_CS[j]) != 0x03) faults |= OP_FAULT_ENCODER;  // chip lost config
  }
  uint32_t since_bus;
  noInterrupts();
  since_bus = now - last_bus_ms;
  interrupts();
  if (!holding && since_bus > BUS_TIMEOUT_MS) hold_here();  // the bridge is gone
  if (faults & (OP_FAULT_DRIVER | OP_FAULT_ENCODER)) hold_here();

  for (uint8_t j = 0; j < 3; ++j) {
    float step = MAX_COUNTS_PER_MS * (float)elapsed;
    float diff = (float)target[j] - command[j];
    command[j] += diff > step ? step : (diff < -step ? -step : diff);
    float error = command[j] - (float)counts[j];
    float velocity = (float)(counts[j] - last_count[j]) * 1000.0f / (float)elapsed;
    last_count[j] = counts[j];
    drive(j, KP * error - KD * velocity);
    int32_t lag = target[j] - counts[j];
    bool far = (lag > FOLLOWING_LIMIT || lag < -FOLLOWING_LIMIT) && command[j] == (float)target[j];
    following_ms[j] = far ? (uint16_t)(following_ms[j] + elapsed) : 0;
    if (following_ms[j] > FOLLOWING_MS) {
      faults |= OP_FAULT_FOLLOWING;
      hold_here();
    }
  }

  uint8_t status = (uint8_t)(faults | (holding ? OP_MSTATUS_HOLDING : 0));
  noInterrupts();  // on_request reads status_out
  op_module_pack_status(status, counts, status_out);
  interrupts();
}
