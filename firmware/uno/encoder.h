// encoder.h: quadrature decoding of both wheel encoders (x4: every edge of A and B).
#pragma once
#include <stdint.h>

void encoder_init(void);
// Cumulative counts handed to the core (x4 count >> FD_ENC_REPORT_SHIFT), read atomically.
void encoder_read(int32_t* left, int32_t* right);
// Transitions where both channels changed at once (an edge was missed; the count is not moved).
uint16_t encoder_errors(void);
