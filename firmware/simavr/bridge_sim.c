/* Runs the compiled bridge firmware (bridge.ino built for the ATmega2560) in simavr.
 *
 *   bridge_sim FIRMWARE.elf [--modules N] [--link PATH]
 *
 * - UART0 (the Mega's USB serial) is bridged to a pseudo-terminal; the first stdout line is
 *   "pty <path>". With --link, PATH is a symlink to the current pty (survives unplug/replug).
 * - The module boards (I2C slaves 0x10 + i) are modelled here on simavr's TWI bus: they speak
 *   the register protocol of protocol/module_bus.h with the shared C code, apply
 *   TARGETS/HOLD/ZERO/ENABLE/LED as module.ino does, clamp to its travel and slew at its tendon
 *   speed limit; the spool follows the slewed command exactly (module.ino's PD loop, the
 *   DRV8801 and the LS7366R are not modelled).
 * - Simulated time never runs ahead of wall time (the firmware's millis() watchdog must mean
 *   real milliseconds); when the host machine is too slow it runs behind, never catching up
 *   in a burst. "status" reports the ratio.
 * - Commands on stdin, one line each, one reply line each:
 *     status                        -> "status key=value ..." (see print_status)
 *     faults drop=P corrupt=P delay=S dead=MASK mute=0|1   (any subset) -> "ok"
 *     unplug                        -> "ok"      (the pty disappears)
 *     replug                        -> "pty <path>"
 *     quit
 *   drop/corrupt apply to every byte in both directions, delay (s, wall time) to every byte
 *   the bridge sends, mute discards every byte the host sends, dead boards do not answer
 *   their address.
 */
#define _DEFAULT_SOURCE
#include <errno.h>
#include <fcntl.h>
#include <stdarg.h>
#include <poll.h>
#include <pty.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <termios.h>
#include <time.h>
#include <unistd.h>

#include <avr_twi.h>
#include <avr_uart.h>
#include <sim_avr.h>
#include <sim_elf.h>
#include <sim_irq.h>

#include "module_bus.h"
#include "origami_protocol.h"

#define F_CPU_HZ 16000000u
#define SLICE_CYCLES (F_CPU_HZ / 1000u) /* run 1 ms of simulated time between I/O checks */
#define MAX_LAG_S 0.02                  /* behind wall time by more than this: forgive */

/* module.ino's travel and speed limit (counts). */
#define COUNT_MIN 0
#define COUNT_MAX 5432
#define MAX_COUNTS_PER_MS 2.7
#define BUS_TIMEOUT_MS 250

typedef struct {
  double position[3]; /* spool position in counts of the board's counter */
  double origin[3];   /* true position at counter 0 (counts since power-up) */
  double command[3];  /* slewed target */
  int32_t target[3];
  int holding, led, dead;
  uint8_t rx[32];
  uint8_t rx_len;
  uint8_t tx[OP_MODULE_STATUS_SIZE];
  uint8_t tx_at;
  double last_bus_s;
} module_board;

static avr_t *avr;
static module_board boards[OP_MAX_MODULES];
static int n_boards = 3;
static int selected = -1, selected_read = 0;
static avr_irq_t *twi_in, *uart_in;

static int pty_master = -1, pty_slave = -1;
static char pty_path[128];
static const char *link_path = NULL;

static int uart_xon = 1;
static uint8_t in_buf[4096];
static size_t in_len = 0, in_at = 0;
typedef struct {
  double due;
  uint8_t byte;
} timed_byte;
static timed_byte out_q[8192];
static size_t out_head = 0, out_tail = 0;

static double drop_rate = 0.0, corrupt_rate = 0.0, reply_delay = 0.0;
static int mute = 0;
static unsigned rng_state = 12345u;

static uint16_t addr_stopped = 0, addr_watchdog = 0;
static unsigned watchdog_trips = 0;
static int trip_pending = 0;
static double watchdog_latency = -1.0, trip_rx_s = 0.0, last_rx_s = 0.0;
static unsigned long frames_ok = 0, frames_bad = 0, bytes_dropped = 0, bytes_corrupted = 0;
static op_reader monitor; /* classifies what the firmware receives, like a protocol analyser */

static double wall_base = 0.0, started_wall = 0.0;

/* Simulated minus (forgiven) wall time (s); lag beyond MAX_LAG_S is forgiven, so a slow
 * host machine slows the firmware's clock down instead of letting it race to catch up. */
static double pace(void);

static double wall_now(void) {
  struct timespec ts;
  clock_gettime(CLOCK_MONOTONIC, &ts);
  return (double)ts.tv_sec + ts.tv_nsec * 1e-9;
}

static double sim_now(void) { return (double)avr->cycle / (double)F_CPU_HZ; }

static double uniform(void) {
  rng_state = rng_state * 1103515245u + 12345u;
  return (double)((rng_state >> 8) & 0xFFFFFF) / (double)0x1000000;
}

/* Fault injection on one byte: returns 0 if dropped. */
static int inject(uint8_t *b) {
  if (drop_rate > 0.0 && uniform() < drop_rate) {
    ++bytes_dropped;
    return 0;
  }
  if (corrupt_rate > 0.0 && uniform() < corrupt_rate) {
    ++bytes_corrupted;
    *b ^= (uint8_t)(1 + (int)(uniform() * 255.0));
  }
  return 1;
}

static double pace(void) {
  double lag = (wall_now() - wall_base) - sim_now();
  if (lag > MAX_LAG_S) {
    wall_base += lag - MAX_LAG_S;
    lag = MAX_LAG_S;
  }
  return -lag;
}

/* --- module boards ------------------------------------------------------------------- */

static int32_t counter(const module_board *m, int j) { return (int32_t)(m->position[j] + 0.5); }

static void hold_here(module_board *m) {
  int j;
  m->holding = 1;
  for (j = 0; j < 3; ++j) {
    m->target[j] = counter(m, j);
    m->command[j] = m->position[j] = (double)m->target[j];
  }
}

static void apply_command(module_board *m) {
  int j;
  if (!op_module_check_command(m->rx, m->rx_len)) return;
  switch (m->rx[0]) {
    case OP_MCMD_TARGETS:
      if (m->holding) break;
      for (j = 0; j < 3; ++j) {
        const uint8_t *p = m->rx + 1 + 4 * j;
        int32_t t = (int32_t)((uint32_t)p[0] | ((uint32_t)p[1] << 8) | ((uint32_t)p[2] << 16) |
                              ((uint32_t)p[3] << 24));
        m->target[j] = t < COUNT_MIN ? COUNT_MIN : (t > COUNT_MAX ? COUNT_MAX : t);
      }
      break;
    case OP_MCMD_HOLD:
      hold_here(m);
      break;
    case OP_MCMD_ZERO: {
      int was_holding = m->holding;
      for (j = 0; j < 3; ++j) {
        m->origin[j] += m->position[j];
        m->position[j] = 0.0;
      }
      hold_here(m);
      m->holding = was_holding;
      break;
    }
    case OP_MCMD_ENABLE:
      hold_here(m);
      m->holding = 0;
      break;
    case OP_MCMD_LED:
      m->led = m->rx[1];
      break;
  }
}

static void step_boards(double dt_ms) {
  int i, j;
  for (i = 0; i < n_boards; ++i) {
    module_board *m = &boards[i];
    if (!m->holding && sim_now() - m->last_bus_s > BUS_TIMEOUT_MS / 1000.0) hold_here(m);
    for (j = 0; j < 3; ++j) {
      double step = MAX_COUNTS_PER_MS * dt_ms;
      double diff = (double)m->target[j] - m->command[j];
      m->command[j] += diff > step ? step : (diff < -step ? -step : diff);
      m->position[j] = m->command[j];
    }
  }
}

static void twi_ack(uint8_t addr) { avr_raise_irq(twi_in, avr_twi_irq_msg(TWI_COND_ACK, addr, 1)); }

/* Bus traffic from the bridge (simavr's TWI master); we answer as the addressed board. */
static void on_twi(struct avr_irq_t *irq, uint32_t value, void *param) {
  avr_twi_msg_irq_t v;
  (void)irq;
  (void)param;
  v.u.v = value;
  if (v.u.twi.msg & TWI_COND_STOP) {
    if (selected >= 0 && !selected_read) apply_command(&boards[selected]);
    selected = -1;
  }
  if (v.u.twi.msg & TWI_COND_START) {
    int index = (v.u.twi.addr >> 1) - OP_MODULE_BASE_ADDRESS;
    if (selected >= 0 && !selected_read) apply_command(&boards[selected]);
    selected = -1;
    if (index >= 0 && index < n_boards && !boards[index].dead) {
      module_board *m = &boards[index];
      int j;
      int32_t counts[3];
      selected = index;
      selected_read = v.u.twi.addr & 1;
      m->rx_len = 0;
      m->tx_at = 0;
      m->last_bus_s = sim_now();
      for (j = 0; j < 3; ++j) counts[j] = counter(m, j);
      op_module_pack_status((uint8_t)(m->holding ? OP_MSTATUS_HOLDING : 0), counts, m->tx);
      twi_ack(v.u.twi.addr);
    }
  }
  if (selected < 0) return;
  if (v.u.twi.msg & TWI_COND_WRITE) {
    module_board *m = &boards[selected];
    if (m->rx_len < sizeof m->rx) m->rx[m->rx_len++] = v.u.twi.data;
    twi_ack(v.u.twi.addr);
  }
  if (v.u.twi.msg & TWI_COND_READ) {
    module_board *m = &boards[selected];
    uint8_t b = m->tx_at < OP_MODULE_STATUS_SIZE ? m->tx[m->tx_at++] : 0xFF;
    avr_raise_irq(twi_in, avr_twi_irq_msg(TWI_COND_READ, v.u.twi.addr, b));
  }
}

/* --- UART <-> pty -------------------------------------------------------------------- */

static void on_uart_out(struct avr_irq_t *irq, uint32_t value, void *param) {
  uint8_t b = (uint8_t)value;
  (void)irq;
  (void)param;
  if (!inject(&b)) return;
  if ((out_tail + 1) % (sizeof out_q / sizeof out_q[0]) == out_head) return; /* host not reading */
  out_q[out_tail].due = wall_now() + reply_delay;
  out_q[out_tail].byte = b;
  out_tail = (out_tail + 1) % (sizeof out_q / sizeof out_q[0]);
}

static void on_xon(struct avr_irq_t *irq, uint32_t value, void *param) {
  (void)irq, (void)value, (void)param;
  uart_xon = 1;
}

static void on_xoff(struct avr_irq_t *irq, uint32_t value, void *param) {
  (void)irq, (void)value, (void)param;
  uart_xon = 0;
}

static void feed_uart(void) {
  while (uart_xon && in_at < in_len) {
    uint8_t b = in_buf[in_at++];
    op_message msg;
    op_status st = op_reader_push(&monitor, b, &msg);
    if (st == OP_OK) ++frames_ok;
    else if (st == OP_ERR_COBS || st == OP_ERR_CRC || st == OP_ERR_FRAME_LENGTH) ++frames_bad;
    last_rx_s = sim_now();
    avr_raise_irq(uart_in, b);
  }
  if (in_at == in_len) in_at = in_len = 0;
}

static void plug(void) {
  struct termios raw;
  if (openpty(&pty_master, &pty_slave, pty_path, NULL, NULL) != 0) {
    perror("openpty");
    exit(1);
  }
  tcgetattr(pty_slave, &raw);
  cfmakeraw(&raw);
  tcsetattr(pty_slave, TCSANOW, &raw);
  fcntl(pty_master, F_SETFL, fcntl(pty_master, F_GETFL) | O_NONBLOCK);
  if (link_path) {
    char tmp[4200];
    snprintf(tmp, sizeof tmp, "%s.tmp", link_path);
    unlink(tmp);
    if (symlink(pty_path, tmp) != 0 || rename(tmp, link_path) != 0) perror("link");
  }
  printf("pty %s\n", pty_path);
  fflush(stdout);
}

static void unplug(void) {
  if (pty_master >= 0) close(pty_master);
  if (pty_slave >= 0) close(pty_slave);
  pty_master = pty_slave = -1;
  out_head = out_tail = 0;
  in_len = in_at = 0;
  if (link_path) unlink(link_path);
}

static void pump_pty(void) {
  uint8_t chunk[512];
  ssize_t n, i;
  double now = wall_now();
  if (pty_master < 0) return;
  if (in_len < sizeof in_buf - sizeof chunk) {
    n = read(pty_master, chunk, sizeof chunk);
    for (i = 0; i < n; ++i) {
      uint8_t b = chunk[i];
      if (mute || !inject(&b)) continue;
      in_buf[in_len++] = b;
    }
  }
  while (out_head != out_tail && out_q[out_head].due <= now) {
    if (write(pty_master, &out_q[out_head].byte, 1) != 1 && errno == EAGAIN) break;
    out_head = (out_head + 1) % (sizeof out_q / sizeof out_q[0]);
  }
}

/* simavr's messages go to stderr (stdout is the command channel); only warnings and worse. */
static void log_to_stderr(avr_t *a, const int level, const char *format, va_list ap) {
  (void)a;
  if (level <= LOG_WARNING) vfprintf(stderr, format, ap);
}

/* --- probes and commands ------------------------------------------------------------- */

static uint16_t find_symbol(const elf_firmware_t *f, const char *name) {
  size_t n = strlen(name);
  uint32_t i;
  for (i = 0; i < f->symbolcount; ++i) {
    const char *s = f->symbol[i]->symbol;
    if (strncmp(s, name, n) == 0 && (s[n] == '\0' || s[n] == '.'))
      return (uint16_t)(f->symbol[i]->addr & 0xFFFF);
  }
  fprintf(stderr, "bridge_sim: symbol %s not found in the firmware\n", name);
  exit(2);
}

static void probe(void) {
  static int was_tripped = 0;
  int tripped = avr->data[addr_watchdog] != 0;
  if (tripped && !was_tripped) {
    ++watchdog_trips;
    trip_pending = 1;
    trip_rx_s = last_rx_s;
  }
  was_tripped = tripped;
  if (trip_pending) {
    int i, all = 1;
    for (i = 0; i < n_boards; ++i) all &= boards[i].holding || boards[i].dead;
    if (all) {
      watchdog_latency = sim_now() - trip_rx_s;
      trip_pending = 0;
    }
  }
}

static void print_status(void) {
  int i, j;
  double wall = wall_now() - started_wall;
  printf("status sim_s=%.4f speed=%.3f stopped=%d watchdog=%d trips=%u latency=%.4f "
         "frames_ok=%lu frames_bad=%lu dropped=%lu corrupted=%lu holding=",
         sim_now(), wall > 0.0 ? sim_now() / wall : 0.0,
         avr->data[addr_stopped] != 0, avr->data[addr_watchdog] != 0, watchdog_trips,
         watchdog_latency, frames_ok, frames_bad, bytes_dropped, bytes_corrupted);
  for (i = 0; i < n_boards; ++i) printf(i ? ",%d" : "%d", boards[i].holding);
  printf(" led=");
  for (i = 0; i < n_boards; ++i) printf(i ? ",%d" : "%d", boards[i].led);
  printf(" true_counts=");
  for (i = 0; i < n_boards; ++i)
    for (j = 0; j < 3; ++j) printf(i || j ? ",%.2f" : "%.2f", boards[i].origin[j] + boards[i].position[j]);
  printf("\n");
}


static void command(char *line) {
  char *tok;
  if (strncmp(line, "status", 6) == 0) {
    print_status();
  } else if (strncmp(line, "faults", 6) == 0) {
    for (tok = strtok(line + 6, " \n"); tok; tok = strtok(NULL, " \n")) {
      if (sscanf(tok, "drop=%lf", &drop_rate) == 1) continue;
      if (sscanf(tok, "corrupt=%lf", &corrupt_rate) == 1) continue;
      if (sscanf(tok, "delay=%lf", &reply_delay) == 1) continue;
      if (sscanf(tok, "mute=%d", &mute) == 1) continue;
      {
        unsigned mask, i;
        if (sscanf(tok, "dead=%u", &mask) == 1) {
          for (i = 0; i < (unsigned)n_boards; ++i) boards[i].dead = (mask >> i) & 1u;
          continue;
        }
      }
      printf("error unknown fault %s\n", tok);
      fflush(stdout);
      return;
    }
    printf("ok\n");
  } else if (strncmp(line, "unplug", 6) == 0) {
    unplug();
    printf("ok\n");
  } else if (strncmp(line, "replug", 6) == 0) {
    unplug();
    plug();
    return;
  } else if (strncmp(line, "quit", 4) == 0) {
    unplug();
    exit(0);
  } else {
    printf("error unknown command\n");
  }
  fflush(stdout);
}

static void read_commands(void) {
  static char line[512];
  static size_t len = 0;
  ssize_t n = read(STDIN_FILENO, line + len, sizeof line - 1 - len);
  size_t i, start = 0;
  if (n == 0) { /* the parent went away */
    unplug();
    exit(0);
  }
  if (n < 0) return;
  len += (size_t)n;
  for (i = 0; i < len; ++i) {
    if (line[i] == '\n') {
      line[i] = '\0';
      command(line + start);
      start = i + 1;
    }
  }
  memmove(line, line + start, len - start);
  len -= start;
  if (len == sizeof line - 1) len = 0;
}

int main(int argc, char **argv) {
  elf_firmware_t f;
  int i;
  uint32_t flags = 0;
  const char *elf = NULL;
  for (i = 1; i < argc; ++i) {
    if (strcmp(argv[i], "--modules") == 0 && i + 1 < argc) n_boards = atoi(argv[++i]);
    else if (strcmp(argv[i], "--link") == 0 && i + 1 < argc) link_path = argv[++i];
    else elf = argv[i];
  }
  if (!elf || n_boards < 0 || n_boards > OP_MAX_MODULES) {
    fprintf(stderr, "usage: bridge_sim FIRMWARE.elf [--modules 0..%d] [--link PATH]\n",
            OP_MAX_MODULES);
    return 2;
  }
  avr_global_logger_set(log_to_stderr);
  memset(&f, 0, sizeof f);
  if (elf_read_firmware(elf, &f) != 0) {
    fprintf(stderr, "bridge_sim: cannot read %s\n", elf);
    return 2;
  }
  avr = avr_make_mcu_by_name("atmega2560");
  if (!avr) return 2;
  avr_init(avr);
  avr->log = LOG_ERROR;
  avr_load_firmware(avr, &f);
  avr->frequency = F_CPU_HZ;
  addr_stopped = find_symbol(&f, "_ZL7stopped");
  addr_watchdog = find_symbol(&f, "_ZL16watchdog_tripped");

  avr_ioctl(avr, AVR_IOCTL_UART_GET_FLAGS('0'), &flags);
  flags &= ~(uint32_t)(AVR_UART_FLAG_STDIO | AVR_UART_FLAG_POLL_SLEEP);
  avr_ioctl(avr, AVR_IOCTL_UART_SET_FLAGS('0'), &flags);
  uart_in = avr_io_getirq(avr, AVR_IOCTL_UART_GETIRQ('0'), UART_IRQ_INPUT);
  avr_irq_register_notify(avr_io_getirq(avr, AVR_IOCTL_UART_GETIRQ('0'), UART_IRQ_OUTPUT),
                          on_uart_out, NULL);
  avr_irq_register_notify(avr_io_getirq(avr, AVR_IOCTL_UART_GETIRQ('0'), UART_IRQ_OUT_XON),
                          on_xon, NULL);
  avr_irq_register_notify(avr_io_getirq(avr, AVR_IOCTL_UART_GETIRQ('0'), UART_IRQ_OUT_XOFF),
                          on_xoff, NULL);
  twi_in = avr_io_getirq(avr, AVR_IOCTL_TWI_GETIRQ(0), TWI_IRQ_INPUT);
  avr_irq_register_notify(avr_io_getirq(avr, AVR_IOCTL_TWI_GETIRQ(0), TWI_IRQ_OUTPUT), on_twi,
                          NULL);
  for (i = 0; i < n_boards; ++i) boards[i].holding = 1;
  op_reader_init(&monitor);
  fcntl(STDIN_FILENO, F_SETFL, fcntl(STDIN_FILENO, F_GETFL) | O_NONBLOCK);
  plug();

  started_wall = wall_base = wall_now();
  for (;;) {
    avr_cycle_count_t end = avr->cycle + SLICE_CYCLES;
    while (avr->cycle < end) {
      int state = avr_run(avr);
      if (state == cpu_Done || state == cpu_Crashed) {
        fprintf(stderr, "bridge_sim: the firmware stopped (state %d)\n", state);
        return 1;
      }
    }
    step_boards(1.0);
    probe();
    feed_uart();
    for (;;) { /* I/O, and wait while simulated time is ahead of wall time */
      struct pollfd fds[2];
      nfds_t nfds = 1;
      double ahead;
      pump_pty();
      ahead = pace();
      fds[0].fd = STDIN_FILENO;
      fds[0].events = POLLIN;
      fds[0].revents = 0;
      if (pty_master >= 0 && in_len < sizeof in_buf - 512) {
        fds[1].fd = pty_master;
        fds[1].events = POLLIN;
        fds[1].revents = 0;
        nfds = 2;
      }
      poll(fds, nfds, ahead > 0.0 ? 1 + (int)(ahead * 1000.0) : 0);
      if (fds[0].revents & (POLLIN | POLLHUP)) read_commands();
      pump_pty();
      feed_uart(); /* at once, not after the next slice */
      if (pace() <= 0.0005) break;
    }
  }
}
