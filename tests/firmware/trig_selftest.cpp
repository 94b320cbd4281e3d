// trig_selftest.cpp: runs the core's trigonometry (firmware/core/trig.cpp, built for the
// ATmega328P) on angles placed in RAM by the simavr test (test_trig_avr.py), so the AVR-only
// assembly (trig_sincos_q15) is checked against the portable C of the host build. Protocol: the
// test writes fd_t_n angles into fd_t_a, sets fd_t_cmd (1 trig_sincos_q15, 2 trig_sin_q15 and
// trig_cos_q15) and runs until the program has cleared it; results are in fd_t_s / fd_t_c.
#include <stdint.h>

#include "trig.h"

extern "C" {
volatile uint8_t fd_t_cmd;
volatile uint8_t fd_t_n;
uint32_t fd_t_a[48];
int32_t fd_t_s[48];
int32_t fd_t_c[48];
}

int main(void) {
    for (;;) {
        const uint8_t op = fd_t_cmd;
        if (op != 0) {
            const uint8_t n = fd_t_n;
            for (uint8_t i = 0; i < n; ++i) {
                if (op == 1) {
                    const fd::SinCos sc = fd::trig_sincos_q15(fd_t_a[i]);
                    fd_t_s[i] = sc.s;
                    fd_t_c[i] = sc.c;
                } else {
                    fd_t_s[i] = fd::trig_sin_q15(fd_t_a[i]);
                    fd_t_c[i] = fd::trig_cos_q15(fd_t_a[i]);
                }
            }
            fd_t_cmd = 0;
        }
    }
}
