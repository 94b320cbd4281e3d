/* fd_simavr.c: see fd_simavr.h. */
#include "fd_simavr.h"

#include <math.h>
#include <stdarg.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "avr_eeprom.h"
#include "avr_ioport.h"
#include "avr_uart.h"
#include "sim_avr.h"
#include "sim_cycle_timers.h"
#include "sim_elf.h"
#include "sim_hex.h"
#include "sim_io.h"
#include "sim_irq.h"

typedef struct {
    uint8_t *data;
    uint32_t head, tail, cap; /* FIFO in a growable array: data[tail..head) */
} fd_bytes_t;

typedef struct {
    int configured;
    avr_irq_t *a, *b;
    char port_a, port_b;
    uint8_t bit_a, bit_b;
    uint8_t phase;        /* 0..3: (A,B) = 00, 10, 11, 01 */
    double rate;          /* edges per second, signed */
    double carry;         /* fractional cycles carried to the next edge */
    int64_t edges;        /* net edges emitted (+ forward) */
    int armed;            /* a cycle timer is registered */
    avr_cycle_count_t next; /* the cycle of the pending edge (when armed) */
    double stop_done;     /* stopped (rate 0): the part of its step travelled [0, 1], ... */
    int stop_dir;         /* ... in this direction (+1, -1; 0 before any motion) */
    struct fd_sim *sim;
    /* scheduled edges (fd_sim_quad_schedule): FIFO data[tail..head) */
    uint64_t *sched_cycle;
    int8_t *sched_step;
    uint32_t sched_head, sched_tail, sched_cap;
    int sched_armed;      /* the schedule's cycle timer is registered */
} fd_quad_t;

struct fd_sim {
    avr_t *avr;
    avr_irq_t *uart_in;
    int xon;
    fd_bytes_t in, out;
    uint64_t tx_total;
    avr_irq_t *watch;
    uint8_t watch_level;
    uint64_t *edge_cycle;
    uint8_t *edge_level;
    uint32_t edge_head, edge_tail, edge_cap;
    fd_quad_t quad[FD_SIM_MAX_QUAD];
    uint32_t resets;
    uint8_t ext_mask[12], ext_value[12]; /* externally driven pins per port 'A'..'L' */
    void (*core_reset)(avr_t *avr);
    uint64_t *prof;       /* cycles per flash word while the gate bit is set (NULL: off) */
    uint32_t prof_words;
    uint16_t prof_addr;   /* data-space address of the gate register */
    uint8_t prof_mask;
};

static char g_error[256];

static void set_error(const char *fmt, ...) {
    va_list ap;
    va_start(ap, fmt);
    vsnprintf(g_error, sizeof g_error, fmt, ap);
    va_end(ap);
}

const char *fd_sim_last_error(void) { return g_error; }

static int bytes_push(fd_bytes_t *b, const uint8_t *data, uint32_t len) {
    if (b->tail > 0 && b->head + len > b->cap) { /* compact first */
        memmove(b->data, b->data + b->tail, b->head - b->tail);
        b->head -= b->tail;
        b->tail = 0;
    }
    if (b->head + len > b->cap) {
        uint32_t cap = b->cap ? b->cap : 4096;
        while (cap < b->head + len) cap *= 2;
        uint8_t *p = realloc(b->data, cap);
        if (!p) return -1;
        b->data = p;
        b->cap = cap;
    }
    memcpy(b->data + b->head, data, len);
    b->head += len;
    return 0;
}

static uint32_t bytes_len(const fd_bytes_t *b) { return b->head - b->tail; }

/* ---- UART ---------------------------------------------------------------------------------- */

static void uart_pump(struct fd_sim *s) {
    while (s->xon && bytes_len(&s->in) > 0) {
        uint8_t byte = s->in.data[s->in.tail++];
        avr_raise_irq(s->uart_in, byte); /* may call xoff_hook synchronously */
    }
}

static void uart_out_hook(struct avr_irq_t *irq, uint32_t value, void *param) {
    (void)irq;
    struct fd_sim *s = param;
    uint8_t byte = (uint8_t)value;
    bytes_push(&s->out, &byte, 1);
    s->tx_total++;
}

static void xon_hook(struct avr_irq_t *irq, uint32_t value, void *param) {
    (void)irq;
    (void)value;
    struct fd_sim *s = param;
    s->xon = 1;
    uart_pump(s);
}

static void xoff_hook(struct avr_irq_t *irq, uint32_t value, void *param) {
    (void)irq;
    (void)value;
    struct fd_sim *s = param;
    s->xon = 0;
}

/* ---- pins ---------------------------------------------------------------------------------- */

static avr_irq_t *pin_irq(struct fd_sim *s, char port, uint8_t bit) {
    if (bit > 7 || port < 'A' || port > 'L') return NULL;
    return avr_io_getirq(s->avr, AVR_IOCTL_IOPORT_GETIRQ(port), bit);
}

/* Drive a pin from outside. The external level is also registered with the ioport
 * (AVR_IOCTL_IOPORT_SET_EXTERNAL): otherwise simavr re-applies the pull-up to an input pin with
 * PORT = 1 whenever the firmware writes that PORT register, and a driven-low encoder line would
 * read high for a moment (on the chip the driver wins over the ~35 kOhm pull-up). */
static void drive_pin(struct fd_sim *s, avr_irq_t *irq, char port, uint8_t bit, int level) {
    int k = port - 'A';
    s->ext_mask[k] |= (uint8_t)(1u << bit);
    if (level) {
        s->ext_value[k] |= (uint8_t)(1u << bit);
    } else {
        s->ext_value[k] &= (uint8_t)~(1u << bit);
    }
    avr_ioport_external_t e = {.name = (unsigned)port, .mask = s->ext_mask[k],
                               .value = s->ext_value[k]};
    avr_ioctl(s->avr, AVR_IOCTL_IOPORT_SET_EXTERNAL(port), &e);
    avr_raise_irq(irq, level ? 1 : 0);
}

static void watch_hook(struct avr_irq_t *irq, uint32_t value, void *param) {
    (void)irq;
    struct fd_sim *s = param;
    uint8_t level = value ? 1 : 0;
    if (level == s->watch_level) return;
    s->watch_level = level;
    if (s->edge_head - s->edge_tail >= s->edge_cap) { /* full: grow */
        uint32_t n = s->edge_head - s->edge_tail;
        uint32_t cap = s->edge_cap ? s->edge_cap * 2 : 4096;
        uint64_t *c = malloc(sizeof *c * cap);
        uint8_t *l = malloc(cap);
        if (!c || !l) {
            free(c);
            free(l);
            return;
        }
        for (uint32_t i = 0; i < n; ++i) {
            uint32_t k = (s->edge_tail + i) % (s->edge_cap ? s->edge_cap : 1);
            c[i] = s->edge_cycle[k];
            l[i] = s->edge_level[k];
        }
        free(s->edge_cycle);
        free(s->edge_level);
        s->edge_cycle = c;
        s->edge_level = l;
        s->edge_cap = cap;
        s->edge_tail = 0;
        s->edge_head = n;
    }
    uint32_t k = s->edge_head % s->edge_cap;
    s->edge_cycle[k] = s->avr->cycle;
    s->edge_level[k] = level;
    s->edge_head++;
}

/* ---- quadrature generators ------------------------------------------------------------------ */

static const uint8_t kQuadA[4] = {0, 1, 1, 0};
static const uint8_t kQuadB[4] = {0, 0, 1, 1};

static avr_cycle_count_t quad_next(fd_quad_t *q, avr_cycle_count_t when) {
    double period = (double)q->sim->avr->frequency / (q->rate < 0 ? -q->rate : q->rate);
    double total = period + q->carry;
    avr_cycle_count_t whole = (avr_cycle_count_t)total;
    if (whole < 1) whole = 1;
    q->carry = total - (double)whole;
    return when + whole;
}

/* One quadrature step of generator q: exactly one of the two pins changes (Gray code). */
static void quad_step(fd_quad_t *q, int dir) {
    q->phase = (uint8_t)((q->phase + (dir > 0 ? 1 : 3)) & 3);
    q->edges += dir;
    if (dir > 0 ? (q->phase & 1) == 1 : (q->phase & 1) == 0) {
        drive_pin(q->sim, q->a, q->port_a, q->bit_a, kQuadA[q->phase]); /* 00->10, 11->01 */
    } else {
        drive_pin(q->sim, q->b, q->port_b, q->bit_b, kQuadB[q->phase]);
    }
}

/* The schedule's timer: apply every edge due, re-arm at the next one (absolute cycle). */
static avr_cycle_count_t quad_sched_timer(struct avr_t *avr, avr_cycle_count_t when,
                                          void *param) {
    fd_quad_t *q = param;
    /* timers run at instruction boundaries: apply every edge due by now (when <= cycle) */
    const avr_cycle_count_t now = avr->cycle > when ? avr->cycle : when;
    while (q->sched_tail != q->sched_head && q->sched_cycle[q->sched_tail] <= now) {
        quad_step(q, q->sched_step[q->sched_tail]);
        q->sched_tail++;
    }
    if (q->sched_tail == q->sched_head) {
        q->sched_tail = q->sched_head = 0;
        q->sched_armed = 0;
        return 0;
    }
    return q->sched_cycle[q->sched_tail];
}

static avr_cycle_count_t quad_timer(struct avr_t *avr, avr_cycle_count_t when, void *param) {
    (void)avr;
    fd_quad_t *q = param;
    if (q->rate == 0.0) {
        q->armed = 0;
        return 0;
    }
    int dir = q->rate > 0 ? 1 : -1;
    quad_step(q, dir);
    q->next = quad_next(q, when);
    return q->next;
}

/* ---- life cycle ---------------------------------------------------------------------------- */

static void sleep_noop(avr_t *avr, avr_cycle_count_t how_long) {
    (void)avr;
    (void)how_long;
}

static struct fd_sim *g_sims[16]; /* reset hook lookup (simavr's reset callback has no param) */

static void counting_reset(avr_t *avr) {
    for (int i = 0; i < 16; ++i) {
        struct fd_sim *s = g_sims[i];
        if (s && s->avr == avr) {
            s->resets++;
            if (s->core_reset) s->core_reset(avr);
            return;
        }
    }
}

/* simavr's default logger prints its trace lines ("Loaded 26872 .text ...") on stdout, which
 * is the port path's channel in `fuzzydrive simavr`: print what the MCU's log level asks for
 * (none by default), and errors while loading, on stderr. */
static void quiet_logger(avr_t *avr, const int level, const char *format, va_list ap) {
    if (avr ? level <= avr->log : level <= LOG_ERROR) vfprintf(stderr, format, ap);
}

fd_sim_t *fd_sim_create(const char *elf_path, uint32_t freq_hz) {
    avr_global_logger_set(quiet_logger);
    elf_firmware_t fw;
    memset(&fw, 0, sizeof fw);
    if (elf_path && elf_read_firmware(elf_path, &fw) != 0) {
        set_error("cannot read ELF %s", elf_path);
        return NULL;
    }
    avr_t *avr = avr_make_mcu_by_name("atmega328p");
    if (!avr) {
        set_error("simavr has no atmega328p core");
        return NULL;
    }
    struct fd_sim *s = calloc(1, sizeof *s);
    if (!s) {
        set_error("out of memory");
        return NULL;
    }
    int slot = -1;
    for (int i = 0; i < 16; ++i) {
        if (!g_sims[i]) {
            slot = i;
            break;
        }
    }
    if (slot < 0) {
        free(s);
        set_error("too many simulators in one process (16)");
        return NULL;
    }
    s->avr = avr;
    avr_init(avr);
    avr->log = 0; /* quiet: no "Loaded ..." lines on stdout */
    avr->frequency = freq_hz ? freq_hz : 16000000;
    if (elf_path) { /* else the flash stays erased (0xFF), as avr_init leaves it */
        fw.frequency = avr->frequency;
        strcpy(fw.mmcu, "atmega328p");
        avr_load_firmware(avr, &fw);
    }
    avr->sleep = sleep_noop;
    avr->log = 0;
    g_sims[slot] = s;
    s->core_reset = avr->reset;
    avr->reset = counting_reset;

    uint32_t flags = 0;
    avr_ioctl(avr, AVR_IOCTL_UART_GET_FLAGS('0'), &flags);
    flags &= ~(uint32_t)(AVR_UART_FLAG_STDIO | AVR_UART_FLAG_POLL_SLEEP);
    avr_ioctl(avr, AVR_IOCTL_UART_SET_FLAGS('0'), &flags);
    s->uart_in = avr_io_getirq(avr, AVR_IOCTL_UART_GETIRQ('0'), UART_IRQ_INPUT);
    avr_irq_register_notify(avr_io_getirq(avr, AVR_IOCTL_UART_GETIRQ('0'), UART_IRQ_OUTPUT),
                            uart_out_hook, s);
    avr_irq_register_notify(avr_io_getirq(avr, AVR_IOCTL_UART_GETIRQ('0'), UART_IRQ_OUT_XON),
                            xon_hook, s);
    avr_irq_register_notify(avr_io_getirq(avr, AVR_IOCTL_UART_GETIRQ('0'), UART_IRQ_OUT_XOFF),
                            xoff_hook, s);
    for (int i = 0; i < FD_SIM_MAX_QUAD; ++i) s->quad[i].sim = s;
    return s;
}

void fd_sim_destroy(fd_sim_t *s) {
    if (!s) return;
    for (int i = 0; i < 16; ++i) {
        if (g_sims[i] == s) g_sims[i] = NULL;
    }
    avr_terminate(s->avr);
    free(s->in.data);
    free(s->out.data);
    free(s->edge_cycle);
    free(s->edge_level);
    for (int i = 0; i < FD_SIM_MAX_QUAD; ++i) {
        free(s->quad[i].sched_cycle);
        free(s->quad[i].sched_step);
    }
    free(s);
}

/* A no-op timer at the end of a run: a sleeping core fast-forwards to its next timer event, so
 * without it run(n) could end thousands of cycles late (at the next UART byte or PWM event) and
 * inputs set between runs would be late by as much. */
static avr_cycle_count_t run_end_timer(avr_t *avr, avr_cycle_count_t when, void *param) {
    (void)avr;
    (void)when;
    (void)param;
    return 0;
}

static int run_until(fd_sim_t *s, avr_cycle_count_t end) {
    avr_t *avr = s->avr;
    int state = avr->state;
    if (s->prof) {
        while (avr->cycle < end) {
            const uint32_t pc = avr->pc >> 1;
            const avr_cycle_count_t before = avr->cycle;
            const int gated = (avr->data[s->prof_addr] & s->prof_mask) != 0;
            state = avr_run(avr);
            if (gated && pc < s->prof_words) s->prof[pc] += avr->cycle - before;
            if (state == cpu_Done || state == cpu_Crashed) break;
        }
        return state;
    }
    while (avr->cycle < end) {
        state = avr_run(avr);
        if (state == cpu_Done || state == cpu_Crashed) break;
    }
    return state;
}

int fd_sim_run(fd_sim_t *s, uint64_t cycles) {
    avr_t *avr = s->avr;
    uart_pump(s);
    if (cycles != 0) avr_cycle_timer_register(avr, cycles, run_end_timer, s);
    const int state = run_until(s, avr->cycle + cycles);
    avr_cycle_timer_cancel(avr, run_end_timer, s);
    return state;
}

int fd_sim_profile(fd_sim_t *s, uint64_t *hist, uint32_t words, uint16_t gate_addr,
                   uint8_t gate_mask) {
    if (hist && (gate_addr > s->avr->ramend || words == 0)) {
        set_error("profile: bad gate address 0x%x or empty histogram", gate_addr);
        return -1;
    }
    s->prof = hist;
    s->prof_words = hist ? words : 0;
    s->prof_addr = gate_addr;
    s->prof_mask = gate_mask;
    return 0;
}

uint64_t fd_sim_cycle(const fd_sim_t *s) { return s->avr->cycle; }
uint32_t fd_sim_frequency(const fd_sim_t *s) { return s->avr->frequency; }
int fd_sim_state(const fd_sim_t *s) { return s->avr->state; }
uint32_t fd_sim_reset_count(const fd_sim_t *s) { return s->resets; }

void fd_sim_reset(fd_sim_t *s) {
    /* simavr's avr_reset keeps the EEPROM array; save and restore it anyway so a simulated
     * reset behaves like the chip whatever the simavr version does. */
    uint16_t size = fd_sim_eeprom_size(s);
    uint8_t *copy = size ? malloc(size) : NULL;
    if (copy) fd_sim_eeprom_read(s, 0, copy, size);
    avr_reset(s->avr);
    /* As the reset pin does on the chip: EXTRF in MCUSR (simavr's avr_reset leaves MCUSR 0). */
    avr_regbit_setto(s->avr, s->avr->reset_flags.extrf, 1);
    if (copy) {
        fd_sim_eeprom_write(s, 0, copy, size);
        free(copy);
    }
    s->xon = 0;
}

int fd_sim_load_bootloader(fd_sim_t *s, const char *hex_path) {
    ihex_chunk_p chunks = NULL;
    int n = read_ihex_chunks(hex_path, &chunks);
    if (n <= 0) {
        set_error("cannot read Intel hex %s", hex_path);
        return -1;
    }
    avr_t *avr = s->avr;
    uint32_t lo = UINT32_MAX, hi = 0;
    for (int i = 0; i < n; ++i) {
        if (chunks[i].baseaddr < lo) lo = chunks[i].baseaddr;
        if (chunks[i].baseaddr + chunks[i].size > hi) hi = chunks[i].baseaddr + chunks[i].size;
    }
    const int boot_start = lo == 0x7000 || lo == 0x7800 || lo == 0x7C00 || lo == 0x7E00;
    if (!boot_start || hi > avr->flashend + 1) {
        set_error("%s spans 0x%04X..0x%04X: a bootloader must start at a boot-section address "
                  "(0x7000, 0x7800, 0x7C00 or 0x7E00) and end by 0x%04X",
                  hex_path, lo, hi - 1, avr->flashend);
        free_ihex_chunks(chunks);
        return -1;
    }
    for (int i = 0; i < n; ++i) memcpy(avr->flash + chunks[i].baseaddr, chunks[i].data, chunks[i].size);
    free_ihex_chunks(chunks);
    avr->reset_pc = lo; /* BOOTRST programmed: resets start in the loader */
    fd_sim_reset(s);
    return 0;
}

uint32_t fd_sim_pc(const fd_sim_t *s) { return s->avr->pc; }
void fd_sim_set_pc(fd_sim_t *s, uint32_t byte_addr) { s->avr->pc = byte_addr & ~1u; }

/* ---- UART API ------------------------------------------------------------------------------- */

uint32_t fd_sim_uart_write(fd_sim_t *s, const uint8_t *data, uint32_t len) {
    if (bytes_push(&s->in, data, len) != 0) return 0;
    return len;
}

uint32_t fd_sim_uart_input_pending(const fd_sim_t *s) { return bytes_len(&s->in); }
uint32_t fd_sim_uart_output_available(const fd_sim_t *s) { return bytes_len(&s->out); }
uint64_t fd_sim_uart_tx_total(const fd_sim_t *s) { return s->tx_total; }

uint32_t fd_sim_uart_read(fd_sim_t *s, uint8_t *buf, uint32_t cap) {
    uint32_t n = bytes_len(&s->out);
    if (n > cap) n = cap;
    memcpy(buf, s->out.data + s->out.tail, n);
    s->out.tail += n;
    if (s->out.tail == s->out.head) s->out.tail = s->out.head = 0;
    return n;
}

/* ---- pins API ------------------------------------------------------------------------------- */

int fd_sim_pin_set(fd_sim_t *s, char port, uint8_t bit, int level) {
    avr_irq_t *irq = pin_irq(s, port, bit);
    if (!irq) return -1;
    drive_pin(s, irq, port, bit, level);
    return 0;
}

int fd_sim_pin_get(fd_sim_t *s, char port, uint8_t bit) {
    avr_irq_t *irq = pin_irq(s, port, bit);
    if (!irq) return -1;
    return irq->value ? 1 : 0;
}

uint8_t fd_sim_read_mem(const fd_sim_t *s, uint16_t addr) {
    if (addr > s->avr->ramend) return 0;
    return s->avr->data[addr];
}

void fd_sim_write_mem(fd_sim_t *s, uint16_t addr, uint8_t value) {
    if (addr > s->avr->ramend) return;
    if (addr < 0x100) {
        avr_core_watch_write(s->avr, addr, value);
    } else {
        s->avr->data[addr] = value;
    }
}

int fd_sim_watch_pin(fd_sim_t *s, char port, uint8_t bit) {
    avr_irq_t *irq = pin_irq(s, port, bit);
    if (!irq) return -1;
    if (s->watch) avr_irq_unregister_notify(s->watch, watch_hook, s);
    s->watch = irq;
    s->watch_level = irq->value ? 1 : 0;
    s->edge_head = s->edge_tail = 0;
    avr_irq_register_notify(irq, watch_hook, s);
    return 0;
}

uint32_t fd_sim_edges_pending(const fd_sim_t *s) { return s->edge_head - s->edge_tail; }

uint32_t fd_sim_edges(fd_sim_t *s, uint64_t *cycles, uint8_t *levels, uint32_t cap) {
    uint32_t n = 0;
    while (n < cap && s->edge_tail != s->edge_head) {
        uint32_t k = s->edge_tail % s->edge_cap;
        cycles[n] = s->edge_cycle[k];
        levels[n] = s->edge_level[k];
        s->edge_tail++;
        n++;
    }
    if (s->edge_tail == s->edge_head) s->edge_tail = s->edge_head = 0;
    return n;
}

/* ---- quadrature API ------------------------------------------------------------------------- */

int fd_sim_quad_config(fd_sim_t *s, int idx, char port_a, uint8_t bit_a, char port_b,
                       uint8_t bit_b) {
    if (idx < 0 || idx >= FD_SIM_MAX_QUAD) return -1;
    fd_quad_t *q = &s->quad[idx];
    q->a = pin_irq(s, port_a, bit_a);
    q->b = pin_irq(s, port_b, bit_b);
    if (!q->a || !q->b) return -1;
    q->port_a = port_a;
    q->port_b = port_b;
    q->bit_a = bit_a;
    q->bit_b = bit_b;
    q->configured = 1;
    q->phase = 0;
    drive_pin(s, q->a, port_a, bit_a, 0);
    drive_pin(s, q->b, port_b, bit_b, 0);
    return 0;
}

/* A new rate continues from where the wheel is within its current step: the pending edge was
   timed for the old rate (near a standstill, or a reversal, seconds away), so it is re-timed
   from the part of the step still to go. A reversal travels back over the step's start: the
   edge it crosses first is the last one emitted, stepped back. */
int fd_sim_quad_rate(fd_sim_t *s, int idx, double edges_per_s) {
    if (idx < 0 || idx >= FD_SIM_MAX_QUAD || !s->quad[idx].configured) return -1;
    fd_quad_t *q = &s->quad[idx];
    avr_t *avr = s->avr;
    double done = q->stop_done; /* the part of the step travelled, in done_dir */
    int done_dir = q->stop_dir;
    if (q->armed) {
        const double period = (double)avr->frequency / fabs(q->rate);
        const double left = q->next > avr->cycle ? (double)(q->next - avr->cycle) / period : 0.0;
        done = left >= 1.0 ? 0.0 : 1.0 - left;
        done_dir = q->rate > 0 ? 1 : -1;
        avr_cycle_timer_cancel(avr, quad_timer, q);
        q->armed = 0;
    }
    q->rate = edges_per_s;
    if (edges_per_s == 0.0) {
        q->stop_done = done;
        q->stop_dir = done_dir;
        return 0;
    }
    const int dir = edges_per_s > 0 ? 1 : -1;
    const double to_go = (done_dir == 0 || dir == done_dir) ? 1.0 - done : done;
    const double cycles = to_go * (double)avr->frequency / fabs(edges_per_s);
    avr_cycle_count_t whole = (avr_cycle_count_t)cycles;
    if (whole < 1) whole = 1;
    q->carry = cycles - (double)whole;
    q->next = avr->cycle + whole;
    q->armed = 1;
    avr_cycle_timer_register(avr, whole, quad_timer, q);
    return 0;
}

int64_t fd_sim_quad_edges(const fd_sim_t *s, int idx) {
    if (idx < 0 || idx >= FD_SIM_MAX_QUAD) return 0;
    return s->quad[idx].edges;
}

int fd_sim_quad_set_phase(fd_sim_t *s, int idx, int phase) {
    if (idx < 0 || idx >= FD_SIM_MAX_QUAD || !s->quad[idx].configured || phase < 0 ||
        phase > 3) {
        set_error("quad_set_phase: bad generator %d or phase %d", idx, phase);
        return -1;
    }
    fd_quad_t *q = &s->quad[idx];
    q->phase = (uint8_t)phase;
    drive_pin(s, q->a, q->port_a, q->bit_a, kQuadA[phase]);
    drive_pin(s, q->b, q->port_b, q->bit_b, kQuadB[phase]);
    return 0;
}

int fd_sim_quad_schedule(fd_sim_t *s, int idx, const uint64_t *cycles, const int8_t *steps,
                         uint32_t n) {
    if (idx < 0 || idx >= FD_SIM_MAX_QUAD || !s->quad[idx].configured) {
        set_error("quad_schedule: generator %d not configured", idx);
        return -1;
    }
    fd_quad_t *q = &s->quad[idx];
    if (q->rate != 0.0) {
        set_error("quad_schedule: generator %d runs at a rate", idx);
        return -1;
    }
    uint64_t last = q->sched_head != q->sched_tail ? q->sched_cycle[q->sched_head - 1]
                                                   : s->avr->cycle;
    for (uint32_t i = 0; i < n; ++i) {
        if (cycles[i] < last || (steps[i] != 1 && steps[i] != -1)) {
            set_error("quad_schedule: edge %u at cycle %llu out of order (after %llu) or bad step",
                      i, (unsigned long long)cycles[i], (unsigned long long)last);
            return -1;
        }
        last = cycles[i];
    }
    if (n == 0) return 0;
    if (q->sched_tail > 0) { /* compact */
        uint32_t k = q->sched_head - q->sched_tail;
        memmove(q->sched_cycle, q->sched_cycle + q->sched_tail, k * sizeof *q->sched_cycle);
        memmove(q->sched_step, q->sched_step + q->sched_tail, k);
        q->sched_head = k;
        q->sched_tail = 0;
    }
    if (q->sched_head + n > q->sched_cap) {
        uint32_t cap = q->sched_cap ? q->sched_cap : 1024;
        while (cap < q->sched_head + n) cap *= 2;
        uint64_t *c = realloc(q->sched_cycle, cap * sizeof *c);
        if (!c) return -1;
        q->sched_cycle = c;
        int8_t *st = realloc(q->sched_step, cap);
        if (!st) return -1;
        q->sched_step = st;
        q->sched_cap = cap;
    }
    memcpy(q->sched_cycle + q->sched_head, cycles, n * sizeof *cycles);
    memcpy(q->sched_step + q->sched_head, steps, n);
    q->sched_head += n;
    if (!q->sched_armed) {
        q->sched_armed = 1;
        /* register takes a delay relative to now; an edge due now fires at the next cycle */
        uint64_t first = q->sched_cycle[q->sched_tail];
        uint64_t delay = first > s->avr->cycle ? first - s->avr->cycle : 1;
        avr_cycle_timer_register(s->avr, delay, quad_sched_timer, q);
    }
    return 0;
}

uint32_t fd_sim_quad_scheduled(const fd_sim_t *s, int idx) {
    if (idx < 0 || idx >= FD_SIM_MAX_QUAD) return 0;
    return s->quad[idx].sched_head - s->quad[idx].sched_tail;
}

int fd_sim_run_until_edges(fd_sim_t *s, uint64_t max_cycles, uint32_t edges) {
    avr_t *avr = s->avr;
    uart_pump(s);
    const avr_cycle_count_t end = avr->cycle + max_cycles;
    if (max_cycles != 0) avr_cycle_timer_register(avr, max_cycles, run_end_timer, s);
    int state = avr->state;
    while (avr->cycle < end && s->edge_head - s->edge_tail < edges) {
        state = avr_run(avr);
        if (state == cpu_Done || state == cpu_Crashed) break;
    }
    avr_cycle_timer_cancel(avr, run_end_timer, s);
    return state;
}

/* ---- EEPROM API ----------------------------------------------------------------------------- */

uint16_t fd_sim_eeprom_size(const fd_sim_t *s) { return (uint16_t)(s->avr->e2end + 1); }

int fd_sim_eeprom_read(fd_sim_t *s, uint16_t addr, uint8_t *buf, uint16_t len) {
    if ((uint32_t)addr + len > fd_sim_eeprom_size(s)) return -1;
    /* simavr 1.6's avr_ioctl reports -1 even when the EEPROM module handled the request: judge
     * by the result. With ee == NULL, GET returns a pointer into the EEPROM array. */
    avr_eeprom_desc_t d = {.ee = NULL, .offset = addr, .size = len};
    avr_ioctl(s->avr, AVR_IOCTL_EEPROM_GET, &d);
    if (!d.ee) return -1;
    memcpy(buf, d.ee, len);
    return 0;
}

int fd_sim_eeprom_write(fd_sim_t *s, uint16_t addr, const uint8_t *buf, uint16_t len) {
    if ((uint32_t)addr + len > fd_sim_eeprom_size(s)) return -1;
    avr_eeprom_desc_t d = {.ee = (uint8_t *)buf, .offset = addr, .size = len};
    avr_ioctl(s->avr, AVR_IOCTL_EEPROM_SET, &d);
    avr_eeprom_desc_t g = {.ee = NULL, .offset = addr, .size = len};
    avr_ioctl(s->avr, AVR_IOCTL_EEPROM_GET, &g);
    return (g.ee && memcmp(g.ee, buf, len) == 0) ? 0 : -1;
}
