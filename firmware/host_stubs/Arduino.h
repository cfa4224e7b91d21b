/* Minimal Arduino API stubs so tests/firmware can syntax-check the sketches with g++ on the
 * host. Declarations only (nothing is linked or run). */
#ifndef ORIGAMI_ARDUINO_STUB_H
#define ORIGAMI_ARDUINO_STUB_H
#include <stddef.h>
#include <stdint.h>
#include <string.h>

#define HIGH 1
#define LOW 0
#define INPUT 0
#define OUTPUT 1
#define INPUT_PULLUP 2
#define MSBFIRST 1
#define SPI_MODE0 0
enum { A0 = 18, A1, A2, A3, A4, A5 };

void pinMode(uint8_t pin, uint8_t mode);
void digitalWrite(uint8_t pin, uint8_t value);
int digitalRead(uint8_t pin);
void analogWrite(uint8_t pin, int value);
uint32_t millis(void);
void noInterrupts(void);
void interrupts(void);

class HardwareSerial {
 public:
  void begin(uint32_t baud);
  int available();
  int read();
  size_t write(uint8_t b);
  size_t write(const uint8_t *buf, size_t n);
};
extern HardwareSerial Serial;
#endif
