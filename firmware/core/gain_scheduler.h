// gain_scheduler.h: fuzzy gain factors (dKp, dKi, dKd) from the generated gain table by bilinear
// interpolation — the on-board equivalent of evaluating the paper's Table 1 FIS.
#pragma once
#include <stdint.h>

namespace fd {

struct GainFactors {
    // Factors in Q13 (8192 = x1.0), converted from the table's stored format.
    int16_t kp_q13;
    int16_t ki_q13;
    int16_t kd_q13;
};

// e_q15, de_q15: the normalised inputs e/e_max and de/de_max in Q15, any value (saturated to
// [-1, 1] by the position mapping).
GainFactors gain_scheduler_eval(int32_t e_q15, int32_t de_q15);

// Raw table access for tests and the HELLO message.
int32_t gain_scheduler_lookup(uint8_t output, int32_t u0, int32_t u1);  // stored units
int32_t gain_scheduler_entry(uint8_t output, uint8_t i0, uint8_t i1);    // stored units
uint8_t gain_scheduler_grid(uint8_t axis);
uint8_t gain_scheduler_num_outputs();
int8_t gain_scheduler_out_frac_bits(uint8_t output);
uint32_t gain_scheduler_table_hash();

}  // namespace fd
