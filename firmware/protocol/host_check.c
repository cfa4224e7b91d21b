/* Host-side harness for the shared test vectors (built by tests/firmware/test_protocol_c.py).
 * Reads commands on stdin, one per line, and prints one line per command:
 *   C <hex>   CRC-16/CCITT-FALSE of the bytes            -> "crc=XXXX"
 *   S <hex>   feed the bytes to the stream reader         -> results joined by " ; "
 * Each stream result is the message's canonical text plus " | <re-encoded wire hex>", or
 * "error=<reason>" (same text as app/protocol/vectors.py).
 */
#include <stdio.h>
#include <string.h>

#include "origami_protocol.h"

static size_t unhex(const char *s, uint8_t *out, size_t cap) {
  size_t n = 0;
  unsigned v;
  while (s[0] && s[1] && s[0] != '\n' && n < cap) {
    if (sscanf(s, "%2x", &v) != 1) break;
    out[n++] = (uint8_t)v;
    s += 2;
  }
  return n;
}

static const char *type_name(uint8_t t) {
  switch (t) {
    case OP_HELLO: return "HELLO";
    case OP_DISCOVER: return "DISCOVER";
    case OP_SET_TARGETS: return "SET_TARGETS";
    case OP_HEARTBEAT: return "HEARTBEAT";
    case OP_ZERO: return "ZERO";
    case OP_LED: return "LED";
    case OP_STOP: return "STOP";
    case OP_RESET_STOP: return "RESET_STOP";
    case OP_CLEAR_BOOT: return "CLEAR_BOOT";
    case OP_ACK: return "ACK";
    case OP_HELLO_REPLY: return "HELLO_REPLY";
    case OP_MODULES: return "MODULES";
    case OP_STATE: return "STATE";
    case OP_ERROR: return "ERROR";
    default: return "?";
  }
}

static const char *reason(op_status st) {
  switch (st) {
    case OP_ERR_COBS: return "cobs";
    case OP_ERR_CRC: return "crc";
    case OP_ERR_FRAME_LENGTH: return "length";
    case OP_ERR_VERSION: return "version";
    case OP_ERR_TYPE: return "type";
    case OP_ERR_LENGTH: return "length";
    case OP_ERR_VALUE: return "value";
    default: return "?";
  }
}

static void print_ints(const char *key, const int32_t *v, size_t n) {
  size_t i;
  printf(" %s=", key);
  for (i = 0; i < n; ++i) printf(i ? ",%ld" : "%ld", (long)v[i]);
}

static void print_message(const op_message *m) {
  uint8_t wire[OP_MAX_WIRE];
  size_t i, n;
  printf("%s seq=%u", type_name(m->type), m->seq);
  switch (m->type) {
    case OP_SET_TARGETS: print_ints("counts", m->counts, 3u * m->n); break;
    case OP_ZERO: printf(" mask=%u", m->value); break;
    case OP_LED: printf(" on=%u", m->value); break;
    case OP_ACK: printf(" acked=%u", m->value); break;
    case OP_HELLO_REPLY:
      printf(" version=%u firmware=%u.%u modules=%u watchdog_ms=%u", m->version, m->fw_major,
             m->fw_minor, m->modules, m->watchdog_ms);
      break;
    case OP_MODULES:
      printf(" addresses=");
      for (i = 0; i < m->n; ++i) printf(i ? ",%u" : "%u", m->addresses[i]);
      break;
    case OP_STATE:
      printf(" flags=%u faults=", m->flags);
      for (i = 0; i < m->n; ++i) printf(i ? ",%u" : "%u", m->faults[i]);
      print_ints("counts", m->counts, 3u * m->n);
      break;
    case OP_ERROR: printf(" code=%u detail=%u", m->code, m->detail); break;
    default: break;
  }
  n = op_encode_message(m, wire, sizeof wire);
  printf(" | ");
  for (i = 0; i < n; ++i) printf("%02x", wire[i]);
}

int main(void) {
  static char line[65536];
  static uint8_t data[32768];
  while (fgets(line, sizeof line, stdin)) {
    size_t n = unhex(line + 2, data, sizeof data), i;
    if (line[0] == 'C') {
      printf("crc=%04X\n", op_crc16(data, n, 0xFFFF));
    } else if (line[0] == 'S') {
      op_reader reader;
      op_message msg;
      int first = 1;
      op_reader_init(&reader);
      for (i = 0; i < n; ++i) {
        op_status st = op_reader_push(&reader, data[i], &msg);
        if (st == OP_NONE) continue;
        if (!first) printf(" ; ");
        first = 0;
        if (st == OP_OK) print_message(&msg);
        else printf("error=%s", reason(st));
      }
      printf("\n");
    } else {
      printf("?\n");
    }
    fflush(stdout);
  }
  return 0;
}
