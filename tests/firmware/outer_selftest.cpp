// outer_selftest.cpp: runs the outer loop's AVR-only arithmetic (firmware/core/trig.cpp and
// the inline assembly of fixed.h, built for the ATmega328P) on inputs placed in RAM by the simavr
// test (test_outer_avr.py), which compares the results with the host build's portable C or the
// exact arithmetic. Protocol: the test writes fd_t_n inputs into fd_t_a / fd_t_b, sets fd_t_cmd
// to the operation and runs until the program has cleared it; results are in fd_t_s / fd_t_c.
//   1 trig_sincos_q15(a)        -> s, c
//   2 trig_sin_q15, trig_cos_q15 -> s, c
//   3 fx_mul32x8(a, (int8_t)b)  -> s
//   4 fx_mulu16((uint16_t)a, (uint16_t)b) -> s
//   5 trig_b32_to_rad_q15(a)    -> s
//   6 trig_sqrt_u32(a)          -> s
//   7 fx_mul16_q13((int16_t)a, (int16_t)b) -> s
//   8 trig_b32_to_mrad(a)       -> s
//   9 trig_rad_q15_to_mrad(a)   -> s
//  10 fx_mul32x8u(a, (uint8_t)b) -> s
#include <stdint.h>

#include "fixed.h"
#include "trig.h"

extern "C" {
volatile uint8_t fd_t_cmd;
volatile uint8_t fd_t_n;
uint32_t fd_t_a[48];
int32_t fd_t_b[48];
int32_t fd_t_s[48];
int32_t fd_t_c[48];
}

int main(void) {
    for (;;) {
        const uint8_t op = fd_t_cmd;
        if (op != 0) {
            const uint8_t n = fd_t_n;
            for (uint8_t i = 0; i < n; ++i) {
                const uint32_t a = fd_t_a[i];
                const int32_t b = fd_t_b[i];
                int32_t s = 0;
                int32_t c = 0;
                if (op == 1) {
                    const fd::SinCos sc = fd::trig_sincos_q15(a);
                    s = sc.s;
                    c = sc.c;
                } else if (op == 2) {
                    s = fd::trig_sin_q15(a);
                    c = fd::trig_cos_q15(a);
                } else if (op == 3) {
                    s = fd::fx_mul32x8((int32_t)a, (int8_t)b);
                } else if (op == 4) {
                    s = (int32_t)fd::fx_mulu16((uint16_t)a, (uint16_t)b);
                } else if (op == 5) {
                    s = fd::trig_b32_to_rad_q15((int32_t)a);
                } else if (op == 6) {
                    s = fd::trig_sqrt_u32(a);
                } else if (op == 8) {
                    s = fd::trig_b32_to_mrad((int32_t)a);
                } else if (op == 9) {
                    s = fd::trig_rad_q15_to_mrad((int32_t)a);
                } else if (op == 10) {
                    s = (int32_t)fd::fx_mul32x8u(a, (uint8_t)b);
                } else {
                    s = fd::fx_mul16_q13((int16_t)a, (int16_t)b);
                }
                fd_t_s[i] = s;
                fd_t_c[i] = c;
            }
            fd_t_cmd = 0;
        }
    }
}
