/* Bridge <-> module-board I2C register protocol (docs/protocol.md §6). Plain C99.
 *
 * Module board i answers at 7-bit address OP_MODULE_BASE_ADDRESS + i (solder jumpers).
 * Bridge writes:  cmd u8 | args | crc16 (CCITT-FALSE over cmd|args, big-endian)
 * Bridge reads:   OP_MODULE_STATUS_SIZE bytes:
 *                 status u8 | counts 3 x int32 LE | crc16 (over status|counts, big-endian)
 */
#ifndef ORIGAMI_MODULE_BUS_H
#define ORIGAMI_MODULE_BUS_H

#include <stdint.h>

#include "origami_protocol.h"

#ifdef __cplusplus
extern "C" {
#endif

#define OP_MODULE_BASE_ADDRESS 0x10
#define OP_MODULE_STATUS_SIZE 15
#define OP_MODULE_MAX_WRITE 15

enum op_module_cmd {
  OP_MCMD_TARGETS = 0x10, /* 3 x int32 LE target counts */
  OP_MCMD_HOLD = 0x11,    /* hold the measured position, refuse targets until ENABLE */
  OP_MCMD_ZERO = 0x12,    /* current position becomes count 0 */
  OP_MCMD_ENABLE = 0x13,  /* accept targets again, starting from the measured counts */
  OP_MCMD_LED = 0x14      /* u8 0/1 */
};

/* status byte: the OP_FAULT_* bits of origami_protocol.h, plus: */
#define OP_MSTATUS_HOLDING 0x80

/* Returns the number of bytes written to out (OP_MODULE_MAX_WRITE is enough). */
uint8_t op_module_pack_command(uint8_t cmd, const int32_t *counts, uint8_t value, uint8_t *out);
/* 1 if a command frame is intact (length and CRC match its cmd), else 0. */
int op_module_check_command(const uint8_t *in, uint8_t len);
void op_module_pack_status(uint8_t status, const int32_t counts[3], uint8_t out[OP_MODULE_STATUS_SIZE]);
/* 1 and fills status/counts if the CRC matches, else 0. */
int op_module_unpack_status(const uint8_t in[OP_MODULE_STATUS_SIZE], uint8_t *status, int32_t counts[3]);

#ifdef __cplusplus
}
#endif
#endif
