/* Origami Studio link protocol v2 (docs/protocol.md): CRC-16/CCITT-FALSE, COBS framing,
 * message codec. Plain C99, no allocation, no I/O: compiled into the Arduino sketches and,
 * on the host, by tests/firmware/test_protocol_c.py against firmware/protocol/test_vectors.json.
 */
#ifndef ORIGAMI_PROTOCOL_H
#define ORIGAMI_PROTOCOL_H

#include <stddef.h>
#include <stdint.h>

#ifdef __cplusplus
extern "C" {
#endif

#define OP_PROTOCOL_VERSION 2
#define OP_MAX_MODULES 8
#define OP_MAX_PAYLOAD (3 + 2 + OP_MAX_MODULES * 13)
#define OP_MAX_FRAME (OP_MAX_PAYLOAD + 2 + 2) /* COBS body without the 0x00 delimiter */
#define OP_MAX_WIRE (OP_MAX_FRAME + 1)

enum op_type {
  OP_HELLO = 0x01,
  OP_DISCOVER = 0x02,
  OP_SET_TARGETS = 0x03,
  OP_HEARTBEAT = 0x04,
  OP_ZERO = 0x05,
  OP_LED = 0x06,
  OP_STOP = 0x07,
  OP_RESET_STOP = 0x08,
  OP_CLEAR_BOOT = 0x09,
  OP_ACK = 0x80,
  OP_HELLO_REPLY = 0x81,
  OP_MODULES = 0x82,
  OP_STATE = 0x83,
  OP_ERROR = 0xEE
};

enum op_state_flag {
  OP_FLAG_STOPPED = 0x01,
  OP_FLAG_WATCHDOG = 0x02,
  OP_FLAG_LED = 0x04,
  OP_FLAG_FAULT = 0x08,
  OP_FLAG_BOOTED = 0x10 /* booted, and no CLEAR_BOOT since: targets are refused */
};
enum op_module_fault { OP_FAULT_NO_RESPONSE = 0x01, OP_FAULT_DRIVER = 0x02, OP_FAULT_ENCODER = 0x04, OP_FAULT_FOLLOWING = 0x08 };
enum op_error_code {
  OP_E_BAD_VERSION = 0x01,
  OP_E_UNKNOWN_TYPE = 0x02,
  OP_E_BAD_LENGTH = 0x03,
  OP_E_BAD_VALUE = 0x04,
  OP_E_MODULE_COUNT = 0x05,
  OP_E_STOPPED = 0x06,
  OP_E_MODULE_FAULT = 0x07
};

/* Result of decoding. OP_NONE: the stream reader needs more bytes. */
typedef enum {
  OP_OK = 0,
  OP_NONE,
  OP_ERR_COBS,
  OP_ERR_CRC,
  OP_ERR_FRAME_LENGTH, /* frame too long or too short: reported as "length" */
  OP_ERR_VERSION,
  OP_ERR_TYPE,
  OP_ERR_LENGTH,
  OP_ERR_VALUE
} op_status;

/* One decoded message; only the fields of its type are meaningful. */
typedef struct {
  uint8_t type;
  uint8_t seq;
  uint8_t n;                               /* modules in SET_TARGETS/STATE/MODULES */
  int32_t counts[OP_MAX_MODULES * 3];      /* SET_TARGETS targets, STATE measured counts */
  uint8_t faults[OP_MAX_MODULES];          /* STATE per-module fault bits */
  uint8_t addresses[OP_MAX_MODULES];       /* MODULES I2C addresses */
  uint8_t flags;                           /* STATE flags */
  uint8_t value;                           /* ZERO mask, LED on, ACK acked type */
  uint8_t code, detail;                    /* ERROR */
  uint8_t version, fw_major, fw_minor;     /* HELLO_REPLY */
  uint8_t modules;                         /* HELLO_REPLY module count */
  uint16_t watchdog_ms;                    /* HELLO_REPLY */
} op_message;

/* Stream reader: push bytes one by one; a 0x00 completes a frame. */
typedef struct {
  uint8_t buf[OP_MAX_FRAME];
  size_t len;
  uint8_t overflow;
} op_reader;

uint16_t op_crc16(const uint8_t *data, size_t len, uint16_t crc); /* start with 0xFFFF */
size_t op_cobs_encode(const uint8_t *in, size_t len, uint8_t *out, size_t cap); /* 0 on overflow */
/* Returns decoded length, or (size_t)-1 on invalid input/overflow. */
size_t op_cobs_decode(const uint8_t *in, size_t len, uint8_t *out, size_t cap);

/* payload -> wire bytes (COBS(payload||crc_be) || 0x00); returns length or 0. */
size_t op_frame_encode(const uint8_t *payload, size_t len, uint8_t *out, size_t cap);
/* body between delimiters -> payload; *payload_len set on OP_OK. */
op_status op_frame_decode(const uint8_t *body, size_t len, uint8_t *payload, size_t *payload_len);

op_status op_decode_payload(const uint8_t *payload, size_t len, op_message *msg);
size_t op_encode_payload(const op_message *msg, uint8_t *out, size_t cap); /* 0 if invalid */
/* message -> wire bytes; returns length or 0. */
size_t op_encode_message(const op_message *msg, uint8_t *out, size_t cap);

void op_reader_init(op_reader *reader);
/* OP_NONE until a frame completes; then OP_OK (msg filled) or the error. */
op_status op_reader_push(op_reader *reader, uint8_t byte, op_message *msg);

#ifdef __cplusplus
}
#endif
#endif
