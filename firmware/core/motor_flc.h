// motor_flc.h: the paper's Experiment 1 motor-speed FLC (Table 3) as an inner-loop option,
// evaluated by 1-D interpolation over firmware/generated/motor_table.h.
//
// The paper's FLC maps a speed in RPM (Slow / Right / High around 175 RPM) to a voltage
// (Down / No change / Up around 2.5 V). Used as a controller it is incremental: the input is the
// speed error re-centred on the "Right" speed, x = 175 RPM + (measured - target) [RPM], and the
// output above or below "No change" is a voltage step applied every tick:
//   duty += gain * (FLC(x) - 2.5 V) / 12 V   (accumulated, clamped: anti-windup)
#pragma once
#include <stdint.h>

namespace fd {

// The FLC surface: output volts in Q12 for an input in RPM Q4 (clipped to the table's range).
int32_t motor_flc_volts_q12(int32_t rpm_q4);

// Raw table access for tests.
int32_t motor_flc_lookup(int32_t u0);  // stored units
int32_t motor_flc_entry(uint8_t i0);
uint8_t motor_flc_grid();
uint32_t motor_flc_table_hash();

// Lookup position (Q15, 0 = input minimum, 32768 = maximum) of an input in RPM Q4.
int32_t motor_flc_pos_q15(int32_t rpm_q4);

}  // namespace fd
