// wheel_control.h: per-wheel inner loop at 50 Hz — feed-forward (dead band + back-EMF) plus PI on
// the encoder speed with anti-windup (no D: one count is a 9 mm/s step at 50 Hz), or the paper's
// Experiment 1 motor-speed FLC (incremental, see motor_flc.h) in place of the PI.
//   ff(v) = sign(v) * deadband + kv * v      (0 when v = 0)
//   duty  = sat(ff(v_target) + PI(v_target - v_measured), +-duty_max)
// Speeds are mm/s Q3 (int16: +-4095 mm/s), duties Q15 (+-32767 = +-100 %).
#pragma once
#include <stdint.h>

#include "pid.h"

namespace fd {

enum InnerMode : uint8_t { kInnerPi = 0, kInnerFlc = 1 };

// FLC operating point from the paper's Table 3: "Right speed" peaks at 175 RPM, "No change" at 2.5 V.
constexpr int32_t kMotorFlcCenterRpmQ4 = 175 * 16;
constexpr int32_t kMotorFlcNeutralVoltsQ12 = 10240;  // 2.5 V

struct WheelConfig {
    int16_t duty_max_q15;  // [0, 32767]
    int16_t deadband_q15;  // duty that just overcomes static friction, [0, duty_max]
    uint16_t kv_q5;        // back-EMF feed-forward, duty_q15 per mm/s, Q5, [0, 8224]
    PidConfig pi;          // output duty Q15 (WheelPid's units, pid.h)
    PidGains g;            // the PI's gains as configured (kd = 0)
    uint8_t inner_mode;    // InnerMode
    uint16_t flc_gain_q8;  // FLC: duty step per tick = gain * (V_flc - 2.5 V) / V_supply, [0, 4096]
    uint16_t flc_k_q8;     // FLC: duty_q15 per volt Q12, in Q8 (= 2048000 / supply_mv), [0, 2048]
};

struct WheelState {
    PidState pi;
    int16_t flc_acc_q15;  // FLC incremental accumulator
    int16_t ff_q15;       // last feed-forward
    int16_t duty_q15;     // last output
};

// The wheel's rpm factor: RPM Q4 per mm/s, in Q16 (the motor FLC's input conversion), from the
// effective diameter in micrometres; clamped to [0, 2^18].
int32_t wheel_rpm_factor(int32_t wheel_diam_um);

void wheel_reset(WheelState* s);
void wheel_clear_integral(WheelState* s);

// The feed-forward duty of a target speed.
int16_t wheel_feedforward_q15(const WheelConfig* c, int16_t target_mm_s_q3);

// One wheel's step: target and measured speed in, s->duty_q15 out. g: the PI's gains for this
// tick (c->g, or alg2's scheduled ones); rpm_factor_q16: wheel_rpm_factor of this wheel.
void wheel_step(WheelState* s, const WheelConfig* c, const PidGains* g, int32_t rpm_factor_q16,
                int16_t target_mm_s_q3, int16_t measured_mm_s_q3);

}  // namespace fd
