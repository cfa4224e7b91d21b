/* Origami Studio link protocol v2: see origami_protocol.h and docs/protocol.md. */
#include "origami_protocol.h"

#include <string.h>

uint16_t op_crc16(const uint8_t *data, size_t len, uint16_t crc) {
  size_t i;
  int bit;
  for (i = 0; i < len; ++i) {
    crc ^= (uint16_t)((uint16_t)data[i] << 8);
    for (bit = 0; bit < 8; ++bit) {
      crc = (crc & 0x8000u) ? (uint16_t)((crc << 1) ^ 0x1021u) : (uint16_t)(crc << 1);
    }
  }
  return crc;
}

size_t op_cobs_encode(const uint8_t *in, size_t len, uint8_t *out, size_t cap) {
  size_t read = 0, write = 1, code_at = 0;
  uint8_t code = 1;
  if (cap == 0) return 0;
  while (read < len) {
    if (write >= cap) return 0;
    if (in[read] == 0) {
      out[code_at] = code;
      code = 1;
      code_at = write++;
      ++read;
    } else {
      out[write++] = in[read++];
      if (++code == 0xFF) {
        out[code_at] = code;
        code = 1;
        code_at = write++;
        if (write > cap) return 0;
      }
    }
  }
  if (code_at >= cap) return 0;
  out[code_at] = code;
  return write;
}

size_t op_cobs_decode(const uint8_t *in, size_t len, uint8_t *out, size_t cap) {
  size_t read = 0, write = 0;
  while (read < len) {
    uint8_t code = in[read++];
    uint8_t i;
    if (code == 0) return (size_t)-1;
    for (i = 1; i < code; ++i) {
      if (read >= len || in[read] == 0 || write >= cap) return (size_t)-1;
      out[write++] = in[read++];
    }
    if (code != 0xFF && read < len) {
      if (write >= cap) return (size_t)-1;
      out[write++] = 0;
    }
  }
  return write;
}

size_t op_frame_encode(const uint8_t *payload, size_t len, uint8_t *out, size_t cap) {
  uint8_t raw[OP_MAX_PAYLOAD + 2];
  uint16_t crc;
  size_t n;
  if (len < 3 || len > OP_MAX_PAYLOAD) return 0;
  memcpy(raw, payload, len);
  crc = op_crc16(payload, len, 0xFFFF);
  raw[len] = (uint8_t)(crc >> 8);
  raw[len + 1] = (uint8_t)(crc & 0xFF);
  n = op_cobs_encode(raw, len + 2, out, cap);
  if (n == 0 || n >= cap) return 0;
  out[n] = 0;
  return n + 1;
}

op_status op_frame_decode(const uint8_t *body, size_t len, uint8_t *payload, size_t *payload_len) {
  uint8_t raw[OP_MAX_FRAME];
  size_t n;
  uint16_t received;
  if (len > OP_MAX_FRAME) return OP_ERR_FRAME_LENGTH;
  n = op_cobs_decode(body, len, raw, sizeof raw);
  if (n == (size_t)-1) return OP_ERR_COBS;
  if (n < 5 || n > OP_MAX_PAYLOAD + 2) return OP_ERR_FRAME_LENGTH;
  received = (uint16_t)(((uint16_t)raw[n - 2] << 8) | raw[n - 1]);
  if (received != op_crc16(raw, n - 2, 0xFFFF)) return OP_ERR_CRC;
  memcpy(payload, raw, n - 2);
  *payload_len = n - 2;
  return OP_OK;
}

static int32_t get_i32(const uint8_t *p) {
  uint32_t v = (uint32_t)p[0] | ((uint32_t)p[1] << 8) | ((uint32_t)p[2] << 16) | ((uint32_t)p[3] << 24);
  return (int32_t)v;
}

static void put_i32(uint8_t *p, int32_t value) {
  uint32_t v = (uint32_t)value;
  p[0] = (uint8_t)v;
  p[1] = (uint8_t)(v >> 8);
  p[2] = (uint8_t)(v >> 16);
  p[3] = (uint8_t)(v >> 24);
}

static int is_request(uint8_t t) { return t >= OP_HELLO && t <= OP_CLEAR_BOOT; }

static int is_error_code(uint8_t c) { return c >= OP_E_BAD_VERSION && c <= OP_E_MODULE_FAULT; }

/* int32 minimum is not a valid count (the range is symmetric, as in the Python codec). */
static int counts_ok(const int32_t *c, size_t n) {
  size_t i;
  for (i = 0; i < n; ++i) {
    if (c[i] == INT32_MIN) return 0;
  }
  return 1;
}

op_status op_decode_payload(const uint8_t *payload, size_t len, op_message *msg) {
  const uint8_t *body;
  size_t blen, i;
  uint8_t n;
  if (len < 3) return OP_ERR_FRAME_LENGTH;
  memset(msg, 0, sizeof *msg);
  /* type and seq are set even on error, so the bridge can address its ERROR reply. */
  msg->type = payload[1];
  msg->seq = payload[2];
  if (payload[0] != OP_PROTOCOL_VERSION) return OP_ERR_VERSION;
  body = payload + 3;
  blen = len - 3;
  switch (msg->type) {
    case OP_HELLO:
    case OP_DISCOVER:
    case OP_HEARTBEAT:
    case OP_STOP:
    case OP_RESET_STOP:
    case OP_CLEAR_BOOT:
      return blen == 0 ? OP_OK : OP_ERR_LENGTH;
    case OP_SET_TARGETS:
      if (blen < 1) return OP_ERR_LENGTH;
      n = body[0];
      if (n < 1 || n > OP_MAX_MODULES) return OP_ERR_VALUE;
      if (blen != 1u + 12u * n) return OP_ERR_LENGTH;
      msg->n = n;
      for (i = 0; i < 3u * n; ++i) msg->counts[i] = get_i32(body + 1 + 4 * i);
      return counts_ok(msg->counts, 3u * n) ? OP_OK : OP_ERR_VALUE;
    case OP_ZERO:
      if (blen != 1) return OP_ERR_LENGTH;
      if (body[0] == 0) return OP_ERR_VALUE;
      msg->value = body[0];
      return OP_OK;
    case OP_LED:
      if (blen != 1) return OP_ERR_LENGTH;
      if (body[0] > 1) return OP_ERR_VALUE;
      msg->value = body[0];
      return OP_OK;
    case OP_ACK:
      if (blen != 1) return OP_ERR_LENGTH;
      if (!is_request(body[0])) return OP_ERR_VALUE;
      msg->value = body[0];
      return OP_OK;
    case OP_HELLO_REPLY:
      if (blen != 6) return OP_ERR_LENGTH;
      msg->version = body[0];
      msg->fw_major = body[1];
      msg->fw_minor = body[2];
      msg->modules = body[3];
      msg->watchdog_ms = (uint16_t)(body[4] | (body[5] << 8));
      if (msg->modules > OP_MAX_MODULES || msg->watchdog_ms == 0) return OP_ERR_VALUE;
      return OP_OK;
    case OP_MODULES:
      if (blen < 1) return OP_ERR_LENGTH;
      n = body[0];
      if (n > OP_MAX_MODULES) return OP_ERR_VALUE;
      if (blen != 1u + n) return OP_ERR_LENGTH;
      msg->n = n;
      for (i = 0; i < n; ++i) {
        size_t j;
        uint8_t a = body[1 + i];
        if (a < 0x08 || a > 0x77) return OP_ERR_VALUE;
        for (j = 0; j < i; ++j) {
          if (msg->addresses[j] == a) return OP_ERR_VALUE;
        }
        msg->addresses[i] = a;
      }
      return OP_OK;
    case OP_STATE:
      if (blen < 2) return OP_ERR_LENGTH;
      msg->flags = body[0];
      n = body[1];
      if (msg->flags & 0xE0) return OP_ERR_VALUE;
      if (n < 1 || n > OP_MAX_MODULES) return OP_ERR_VALUE;
      if (blen != 2u + 13u * n) return OP_ERR_LENGTH;
      msg->n = n;
      for (i = 0; i < n; ++i) {
        const uint8_t *m = body + 2 + 13 * i;
        if (m[0] & 0xF0) return OP_ERR_VALUE;
        msg->faults[i] = m[0];
        msg->counts[3 * i] = get_i32(m + 1);
        msg->counts[3 * i + 1] = get_i32(m + 5);
        msg->counts[3 * i + 2] = get_i32(m + 9);
      }
      return counts_ok(msg->counts, 3u * n) ? OP_OK : OP_ERR_VALUE;
    case OP_ERROR:
      if (blen != 2) return OP_ERR_LENGTH;
      if (!is_error_code(body[0])) return OP_ERR_VALUE;
      msg->code = body[0];
      msg->detail = body[1];
      return OP_OK;
    default:
      return OP_ERR_TYPE;
  }
}

size_t op_encode_payload(const op_message *msg, uint8_t *out, size_t cap) {
  size_t len = 3, i;
  if (cap < OP_MAX_PAYLOAD) return 0;
  out[0] = OP_PROTOCOL_VERSION;
  out[1] = msg->type;
  out[2] = msg->seq;
  switch (msg->type) {
    case OP_HELLO:
    case OP_DISCOVER:
    case OP_HEARTBEAT:
    case OP_STOP:
    case OP_RESET_STOP:
    case OP_CLEAR_BOOT:
      break;
    case OP_SET_TARGETS:
      if (msg->n < 1 || msg->n > OP_MAX_MODULES) return 0;
      out[len++] = msg->n;
      for (i = 0; i < 3u * msg->n; ++i, len += 4) put_i32(out + len, msg->counts[i]);
      break;
    case OP_ZERO:
    case OP_LED:
    case OP_ACK:
      out[len++] = msg->value;
      break;
    case OP_HELLO_REPLY:
      out[len++] = msg->version;
      out[len++] = msg->fw_major;
      out[len++] = msg->fw_minor;
      out[len++] = msg->modules;
      out[len++] = (uint8_t)(msg->watchdog_ms & 0xFF);
      out[len++] = (uint8_t)(msg->watchdog_ms >> 8);
      break;
    case OP_MODULES:
      if (msg->n > OP_MAX_MODULES) return 0;
      out[len++] = msg->n;
      for (i = 0; i < msg->n; ++i) out[len++] = msg->addresses[i];
      break;
    case OP_STATE:
      if (msg->n < 1 || msg->n > OP_MAX_MODULES) return 0;
      out[len++] = msg->flags;
      out[len++] = msg->n;
      for (i = 0; i < msg->n; ++i) {
        out[len++] = msg->faults[i];
        put_i32(out + len, msg->counts[3 * i]);
        put_i32(out + len + 4, msg->counts[3 * i + 1]);
        put_i32(out + len + 8, msg->counts[3 * i + 2]);
        len += 12;
      }
      break;
    case OP_ERROR:
      out[len++] = msg->code;
      out[len++] = msg->detail;
      break;
    default:
      return 0;
  }
  return len;
}

size_t op_encode_message(const op_message *msg, uint8_t *out, size_t cap) {
  uint8_t payload[OP_MAX_PAYLOAD];
  size_t len = op_encode_payload(msg, payload, sizeof payload);
  if (len == 0) return 0;
  return op_frame_encode(payload, len, out, cap);
}

void op_reader_init(op_reader *reader) {
  reader->len = 0;
  reader->overflow = 0;
}

op_status op_reader_push(op_reader *reader, uint8_t byte, op_message *msg) {
  uint8_t payload[OP_MAX_PAYLOAD];
  size_t plen = 0;
  op_status st;
  if (reader->overflow) {
    if (byte == 0) reader->overflow = 0;
    return OP_NONE;
  }
  if (byte != 0) {
    if (reader->len >= OP_MAX_FRAME) {
      reader->len = 0;
      reader->overflow = 1;
      return OP_ERR_FRAME_LENGTH;
    }
    reader->buf[reader->len++] = byte;
    return OP_NONE;
  }
  if (reader->len == 0) return OP_NONE;
  st = op_frame_decode(reader->buf, reader->len, payload, &plen);
  reader->len = 0;
  if (st != OP_OK) return st;
  return op_decode_payload(payload, plen, msg);
}
