// telemetry_selftest.cpp: send_telemetry's conversions (firmware/core/app.cpp, included here so
// the helpers of its anonymous namespace are visible) built for the ATmega328P, on inputs placed
// in RAM by the simavr test (test_telemetry_avr.py), which compares them with the plain forms.
// Protocol: the test writes fd_t_n inputs into fd_t_a, sets fd_t_cmd to the operation and runs
// until the program has cleared it; results are in fd_t_s.
//   1 q10_to_milli((uint16_t)a) -> s
//   4 ki_t_to_milli((uint16_t)a) -> s
//   2 duty_q15_to_255((int16_t)a) -> s (app_step's motor command conversion)
//   3 q10_to_mm16(a) -> s
#include <stdint.h>

#include "app.cpp"
#include "hal_eeprom.h"

namespace fd {  // params.cpp's HAL (never called here)
uint8_t hal_eeprom_read(uint16_t, uint8_t*, uint16_t) { return 0; }
uint8_t hal_eeprom_write(uint16_t, const uint8_t*, uint16_t) { return 0; }
}  // namespace fd

extern "C" {
volatile uint8_t fd_t_cmd;
volatile uint8_t fd_t_n;
int32_t fd_t_a[48];
int32_t fd_t_s[48];
}

int main(void) {
    for (;;) {
        const uint8_t op = fd_t_cmd;
        if (op != 0) {
            const uint8_t n = fd_t_n;
            for (uint8_t i = 0; i < n; ++i) {
                fd_t_s[i] = op == 1   ? (int32_t)fd::q10_to_milli((uint16_t)fd_t_a[i])
                            : op == 4 ? (int32_t)fd::ki_t_to_milli((uint16_t)fd_t_a[i])
                            : op == 3 ? (int32_t)fd::q10_to_mm16(fd_t_a[i])
                                      : (int32_t)fd::duty_q15_to_255((int16_t)fd_t_a[i]);
            }
            fd_t_cmd = 0;
        }
    }
}
