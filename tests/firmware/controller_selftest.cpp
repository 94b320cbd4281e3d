// controller_selftest.cpp: the controller's helpers (firmware/core/controller.cpp, included here
// so the helpers of its anonymous namespace are visible) built for the ATmega328P,
// on inputs placed in RAM by the simavr test (test_controller_avr.py), which compares them with
// the exact arithmetic. Protocol: the test writes fd_t_n inputs into fd_t_a / fd_t_b, sets
// fd_t_cmd to the operation and runs until the program has cleared it; results are in fd_t_s.
//   1 normalise(a, b, fx_norm_k(b)) -> s
#include <stdint.h>

#include "controller.cpp"

extern "C" {
volatile uint8_t fd_t_cmd;
volatile uint8_t fd_t_n;
int32_t fd_t_a[48];
int32_t fd_t_b[48];
int32_t fd_t_s[48];
}

int main(void) {
    for (;;) {
        const uint8_t op = fd_t_cmd;
        if (op != 0) {
            const uint8_t n = fd_t_n;
            for (uint8_t i = 0; i < n; ++i) {
                fd_t_s[i] = fd::normalise((int16_t)fd_t_a[i], fd_t_b[i], fd::fx_norm_k(fd_t_b[i]));
            }
            fd_t_cmd = 0;
        }
    }
}
