/* Bridge <-> module-board I2C register protocol: see module_bus.h. */
#include "module_bus.h"

static void put_i32(uint8_t *p, int32_t value) {
  uint32_t v = (uint32_t)value;
  p[0] = (uint8_t)v;
  p[1] = (uint8_t)(v >> 8);
  p[2] = (uint8_t)(v >> 16);
  p[3] = (uint8_t)(v >> 24);
}

static int32_t get_i32(const uint8_t *p) {
  return (int32_t)((uint32_t)p[0] | ((uint32_t)p[1] << 8) | ((uint32_t)p[2] << 16) |
                   ((uint32_t)p[3] << 24));
}

static uint8_t put_crc(uint8_t *buf, uint8_t len) {
  uint16_t crc = op_crc16(buf, len, 0xFFFF);
  buf[len] = (uint8_t)(crc >> 8);
  buf[len + 1] = (uint8_t)crc;
  return (uint8_t)(len + 2);
}

static int crc_ok(const uint8_t *buf, uint8_t len) {
  uint16_t crc;
  if (len < 3) return 0;
  crc = op_crc16(buf, (size_t)(len - 2), 0xFFFF);
  return buf[len - 2] == (uint8_t)(crc >> 8) && buf[len - 1] == (uint8_t)crc;
}

uint8_t op_module_pack_command(uint8_t cmd, const int32_t *counts, uint8_t value, uint8_t *out) {
  uint8_t len = 1;
  out[0] = cmd;
  if (cmd == OP_MCMD_TARGETS) {
    put_i32(out + 1, counts[0]);
    put_i32(out + 5, counts[1]);
    put_i32(out + 9, counts[2]);
    len = 13;
  } else if (cmd == OP_MCMD_LED) {
    out[1] = value ? 1 : 0;
    len = 2;
  }
  return put_crc(out, len);
}

int op_module_check_command(const uint8_t *in, uint8_t len) {
  if (len < 3 || !crc_ok(in, len)) return 0;
  switch (in[0]) {
    case OP_MCMD_TARGETS: return len == 15;
    case OP_MCMD_LED: return len == 4 && in[1] <= 1;
    case OP_MCMD_HOLD:
    case OP_MCMD_ZERO:
    case OP_MCMD_ENABLE: return len == 3;
    default: return 0;
  }
}

void op_module_pack_status(uint8_t status, const int32_t counts[3], uint8_t out[OP_MODULE_STATUS_SIZE]) {
  out[0] = status;
  put_i32(out + 1, counts[0]);
  put_i32(out + 5, counts[1]);
  put_i32(out + 9, counts[2]);
  put_crc(out, 13);
}

int op_module_unpack_status(const uint8_t in[OP_MODULE_STATUS_SIZE], uint8_t *status, int32_t counts[3]) {
  if (!crc_ok(in, OP_MODULE_STATUS_SIZE)) return 0;
  *status = in[0];
  counts[0] = get_i32(in + 1);
  counts[1] = get_i32(in + 5);
  counts[2] = get_i32(in + 9);
  return 1;
}
