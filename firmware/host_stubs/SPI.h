/* SPI stub for host syntax checks; see Arduino.h. */
#ifndef ORIGAMI_SPI_STUB_H
#define ORIGAMI_SPI_STUB_H
#include "Arduino.h"
class SPISettings {
 public:
  SPISettings(uint32_t clock, uint8_t order, uint8_t mode);
};
class SPIClass {
 public:
  void begin();
  void beginTransaction(SPISettings settings);
  uint8_t transfer(uint8_t b);
};
extern SPIClass SPI;
#endif
