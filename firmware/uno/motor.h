// motor.h: two DC motor channels on Timer0 PWM with the driver chosen in config.h.
#pragma once
#include <stdint.h>

void motor_init(void);
// duty/255, +-255; + drives the wheel forward (after FD_MOTOR_INVERT_*). 0 coasts.
void motor_set(int16_t left, int16_t right);
// HELLO.build_flags bits of the compiled driver.
uint8_t motor_build_flags(void);
