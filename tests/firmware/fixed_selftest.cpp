// fixed_selftest.cpp: runs the core's fixed-point primitives (firmware/core/fixed.cpp, built for
// the ATmega328P with the firmware's flags) on inputs placed in RAM by the simavr test
// (test_fixed_avr.py), so the AVR-only code paths (inline/naked assembly) are checked against
// the exact arithmetic. Protocol: the test writes fd_t_n pairs into fd_t_a / fd_t_q, sets
// fd_t_cmd to the operation (1 fx_mul_q15, 2 fx_mul32x16, 3 fx_mul32x16u; 4 fx_muldiv(a, q, c),
// 5 fx_umuldiv(a, q, c, d) with its overflow flag in fd_t_o and its duration in CPU cycles in
// fd_t_cy, by Timer1 at the CPU clock) and runs until the program has cleared it; results are
// in fd_t_r.
#include <avr/io.h>
#include <stdint.h>

#include "fixed.h"

extern "C" {
volatile uint8_t fd_t_cmd;
volatile uint8_t fd_t_n;
int32_t fd_t_a[48];
int32_t fd_t_q[48];
int32_t fd_t_r[48];
int32_t fd_t_c[48];
int32_t fd_t_d[48];
uint8_t fd_t_o[48];
uint16_t fd_t_cy[48];
}

int main(void) {
    TCCR1A = 0;
    TCCR1B = _BV(CS10);  // Timer1 counts CPU cycles
    for (;;) {
        const uint8_t op = fd_t_cmd;
        if (op != 0) {
            const uint8_t n = fd_t_n;
            for (uint8_t i = 0; i < n; ++i) {
                if (op == 1) {
                    fd_t_r[i] = fd::fx_mul_q15(fd_t_a[i], fd_t_q[i]);
                } else if (op == 2) {
                    fd_t_r[i] = fd::fx_mul32x16(fd_t_a[i], (int16_t)fd_t_q[i]);
                } else if (op == 3) {
                    fd_t_r[i] = fd::fx_mul32x16u(fd_t_a[i], (uint16_t)fd_t_q[i]);
                } else if (op == 4) {
                    fd_t_r[i] = fd::fx_muldiv(fd_t_a[i], fd_t_q[i], fd_t_c[i]);
                } else {
                    uint8_t o = 0xAA;
                    const uint32_t a = (uint32_t)fd_t_a[i];
                    const uint32_t q = (uint32_t)fd_t_q[i];
                    const uint32_t c = (uint32_t)fd_t_c[i];
                    const uint32_t d = (uint32_t)fd_t_d[i];
                    const uint16_t t0 = TCNT1;
                    const uint32_t r = fd::fx_umuldiv(a, q, c, d, &o);
                    fd_t_cy[i] = (uint16_t)(TCNT1 - t0);
                    fd_t_r[i] = (int32_t)r;
                    fd_t_o[i] = o;
                }
            }
            fd_t_cmd = 0;
        }
    }
}
