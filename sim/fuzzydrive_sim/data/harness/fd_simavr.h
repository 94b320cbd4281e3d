/* fd_simavr.h: a small C API on libsimavr for driving the real firmware from Python (ctypes).
 *
 * One fd_sim per simulated ATmega328P. Everything is deterministic: time advances only in
 * fd_sim_run, counted in CPU cycles (avr->cycle). UART input is queued host-side and handed to
 * the simulated UART only while it signals XON; UART output is captured in a growable buffer.
 * Pins are named by port letter ('B', 'C', 'D') and bit. Addresses are data-space addresses
 * (I/O register + 0x20, as in avr-libc's <avr/iom328p.h> with __SFR_OFFSET 0x20).
 */
#ifndef FD_SIMAVR_H
#define FD_SIMAVR_H

#include <stdint.h>

#ifdef __cplusplus
extern "C" {
#endif

typedef struct fd_sim fd_sim_t;

/* CPU states (simavr's cpu_* values). */
enum {
    FD_SIM_LIMBO = 0,
    FD_SIM_STOPPED = 1,
    FD_SIM_RUNNING = 2,
    FD_SIM_SLEEPING = 3,
    FD_SIM_STEP = 4,
    FD_SIM_STEP_DONE = 5,
    FD_SIM_DONE = 6,
    FD_SIM_CRASHED = 7,
};

#define FD_SIM_MAX_QUAD 2

/* Load an ELF for atmega328p at freq_hz (0: 16 MHz). NULL on failure (see fd_sim_last_error).
 * elf_path NULL: a board with an erased flash (every byte 0xFF), for fd_sim_load_bootloader. */
fd_sim_t *fd_sim_create(const char *elf_path, uint32_t freq_hz);
/* Write an Intel-hex bootloader (Optiboot) into the boot section and make its first address the
 * reset vector, as the BOOTRST fuse does: every reset, the watchdog's included, starts there.
 * Then reset as the reset pin does (MCUSR = EXTRF), so the loader waits for a programmer.
 * Returns 0, or -1 (see fd_sim_last_error) for an unreadable file or an image that does not lie
 * inside one of the ATmega328P's boot-section sizes (0x7000, 0x7800, 0x7C00, 0x7E00 .. 0x7FFF). */
int fd_sim_load_bootloader(fd_sim_t *s, const char *hex_path);
void fd_sim_destroy(fd_sim_t *s);
const char *fd_sim_last_error(void);

/* Run until `cycles` more cycles have elapsed (at most one instruction more: a sleeping core's
 * fast-forward stops at the end of the run instead of skipping past it) or the CPU stops.
 * Returns the CPU state. */
int fd_sim_run(fd_sim_t *s, uint64_t cycles);
uint64_t fd_sim_cycle(const fd_sim_t *s);
uint32_t fd_sim_frequency(const fd_sim_t *s);
int fd_sim_state(const fd_sim_t *s);
/* Reset the MCU as the reset pin would: RAM and registers reset, EEPROM kept. */
void fd_sim_reset(fd_sim_t *s);
/* Number of watchdog or other resets seen since create (avr_reset calls). */
uint32_t fd_sim_reset_count(const fd_sim_t *s);

/* Cycle profile: while (data[gate_addr] & gate_mask) != 0 before an instruction, its cycles
 * (including any interrupt entry it triggers) are added to hist[pc / 2] (flash word index,
 * words entries; the caller owns the array and keeps it alive). hist NULL turns it off.
 * Returns 0, or -1 for a bad gate address. */
int fd_sim_profile(fd_sim_t *s, uint64_t *hist, uint32_t words, uint16_t gate_addr,
                   uint8_t gate_mask);

/* Program counter [byte address]. Setting it (e.g. to avr-libc's _exit: cli + endless loop)
 * simulates a hung firmware, for watchdog tests. */
uint32_t fd_sim_pc(const fd_sim_t *s);
void fd_sim_set_pc(fd_sim_t *s, uint32_t byte_addr);

/* UART0. write: queue bytes for the MCU (returns len). read: take captured output bytes. */
uint32_t fd_sim_uart_write(fd_sim_t *s, const uint8_t *data, uint32_t len);
uint32_t fd_sim_uart_input_pending(const fd_sim_t *s);
uint32_t fd_sim_uart_output_available(const fd_sim_t *s);
uint32_t fd_sim_uart_read(fd_sim_t *s, uint8_t *buf, uint32_t cap);
/* Total bytes the firmware has transmitted since create. */
uint64_t fd_sim_uart_tx_total(const fd_sim_t *s);

/* Drive an input pin (external level 0/1). Returns 0 on success. */
int fd_sim_pin_set(fd_sim_t *s, char port, uint8_t bit, int level);
/* Last level on a pin (driven by the MCU or from outside); -1 for a bad pin. */
int fd_sim_pin_get(fd_sim_t *s, char port, uint8_t bit);
/* Data-space byte (registers, SRAM); writes go through simavr's I/O handlers. */
uint8_t fd_sim_read_mem(const fd_sim_t *s, uint16_t addr);
void fd_sim_write_mem(fd_sim_t *s, uint16_t addr, uint8_t value);

/* Record level changes of one pin with their cycle. Only one pin is watched at a time;
 * watching clears the record. */
int fd_sim_watch_pin(fd_sim_t *s, char port, uint8_t bit);
/* Pop up to cap recorded edges (cycles[i], levels[i]); returns how many. */
uint32_t fd_sim_edges(fd_sim_t *s, uint64_t *cycles, uint8_t *levels, uint32_t cap);
uint32_t fd_sim_edges_pending(const fd_sim_t *s);

/* Quadrature generator `idx` (0..FD_SIM_MAX_QUAD-1) on pins A and B. rate: edges per second,
 * positive = A leads B. Edges are spaced by freq/|rate| cycles with fractional carry, so the
 * average rate is exact. */
int fd_sim_quad_config(fd_sim_t *s, int idx, char port_a, uint8_t bit_a, char port_b,
                       uint8_t bit_b);
int fd_sim_quad_rate(fd_sim_t *s, int idx, double edges_per_s);
int64_t fd_sim_quad_edges(const fd_sim_t *s, int idx);
/* Put generator idx at quadrature phase 0..3 ((A,B) = 00, 10, 11, 01), driving both pins; the
 * edge counter is not changed. Phase 2 (both high, the idle level of pull-ups) before the
 * firmware configures its external interrupts: simavr polls a low INT0/INT1 pin every cycle
 * while the pin is low if it went low in the power-on low-level mode, which makes the whole
 * simulation about 50 times slower. Returns 0, or -1 for a bad generator or phase. */
int fd_sim_quad_set_phase(fd_sim_t *s, int idx, int phase);
/* Scheduled edges instead of a rate (do not mix the two on one generator): append n edges, the
 * i-th at absolute cycle cycles[i] (non-decreasing, not in the past) one quadrature step forward
 * (steps[i] = +1) or back (-1). A cycle timer applies each edge at its cycle (at the instruction
 * boundary it falls on, as simavr samples every input).
 * Returns 0, or -1 (bad generator, a rate running, cycles out of order or in the past). */
int fd_sim_quad_schedule(fd_sim_t *s, int idx, const uint64_t *cycles, const int8_t *steps,
                         uint32_t n);
/* Scheduled edges of generator idx not applied yet. */
uint32_t fd_sim_quad_scheduled(const fd_sim_t *s, int idx);

/* Run until the watched pin (fd_sim_watch_pin) has at least `edges` recorded edges pending, or
 * `max_cycles` more cycles have elapsed, or the CPU stops. Returns the CPU state. */
int fd_sim_run_until_edges(fd_sim_t *s, uint64_t max_cycles, uint32_t edges);

/* EEPROM access (1 KB on the ATmega328P). Return 0 on success. */
int fd_sim_eeprom_read(fd_sim_t *s, uint16_t addr, uint8_t *buf, uint16_t len);
int fd_sim_eeprom_write(fd_sim_t *s, uint16_t addr, const uint8_t *buf, uint16_t len);
uint16_t fd_sim_eeprom_size(const fd_sim_t *s);

#ifdef __cplusplus
}
#endif

#endif /* FD_SIMAVR_H */
