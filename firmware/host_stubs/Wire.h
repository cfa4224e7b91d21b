/* Wire (I2C) stub for host syntax checks; see Arduino.h. */
#ifndef ORIGAMI_WIRE_STUB_H
#define ORIGAMI_WIRE_STUB_H
#include "Arduino.h"
class TwoWire {
 public:
  void begin();
  void begin(uint8_t address);
  void setClock(uint32_t hz);
  void setWireTimeout(uint32_t us, bool reset);
  void beginTransmission(uint8_t address);
  uint8_t endTransmission();
  uint8_t requestFrom(uint8_t address, uint8_t n);
  size_t write(uint8_t b);
  size_t write(const uint8_t *buf, size_t n);
  int available();
  int read();
  void onReceive(void (*handler)(int));
  void onRequest(void (*handler)(void));
};
extern TwoWire Wire;
#endif
