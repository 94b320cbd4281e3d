// wheel_control.h: per-wheel inner loop at 50 Hz — feed-forward (dead band + back-EMF) plus PI on
// the encoder speed with anti-windup (no D: one count is a 37 mm/s step at 50 Hz), or the paper's
// Experiment 1 motor-speed FLC (incremental, see motor_flc.h) in place of the PI.
//   ff(v) = sign(v) * deadband + kv * v      (0 when |v| < 1 mm/s)
//   duty  = sat(ff(v_target) + PI(v_target - v_measured), +-duty_max)
#pragma once
#include <stdint.h>

#include "pid.h"

namespace fd {

enum InnerMode : uint8_t { kInnerPi = 0, kInnerFlc = 1 };

// FLC operating point from the paper's Table 3: "Right speed" peaks at 175 RPM, "No change" at 2.5 V.
constexpr int32_t kMotorFlcCenterRpmQ4 = 175 * 16;
constexpr int32_t kMotorFlcNeutralVoltsQ12 = 10240;  // 2.5 V

struct WheelConfig {
    int32_t deadband_q15;   // duty that just overcomes static friction
    int32_t kv_q8;          // back-EMF feed-forward, duty_q15 per mm/s, Q8
    PidConfig pi;           // error in mm/s Q5, gain_shift 8: gains Q3 duty_q15 per mm/s
    int32_t kp_q3;          // the PI's gains as converted from the parameters, [0, 65535]:
    int32_t ki_q3;          // duty_q15 per mm/s (per mm/s*s for K_i) in Q3
    PidGains g;             // the same for the PID (kd = 0)
    int32_t duty_max_q15;
    uint8_t inner_mode;
    int32_t flc_gain_q8;    // FLC: duty step per tick = gain * (V_flc - 2.5 V) / V_supply
    int32_t flc_k_q8;       // FLC: duty_q15 per volt Q12, in Q8 (= 32768 / V_supply / 4096 * 256)
};

struct WheelState {
    PidState pi;
    int32_t flc_acc_q15;  // FLC incremental accumulator
    int32_t ff_q15;       // last feed-forward
    int32_t duty_q15;     // last output
};

// The configuration is filled from the parameters by app_apply_params (app.cpp, table-driven):
// deadband and duty_max as duty fractions Q15; kv as duty_q15 per mm/s Q8; kp (duty_q15 per
// mm/s) and ki (duty_q15 per mm/s per s) in Q3; the PI's integral limit = duty_max, its input
// clamp kWheelErrMaxQ5; flc_k_q8 = 2048000 / supply_mv (supply >= 1000 mV).
// The PI's error is in mm/s Q5 (1/32 mm/s), an int16: |error| <= 1024 mm/s - 2^-5, and the gains
// Q3 (duty_q15 per mm/s, 1/8 ~ 1 milli of the parameters' duty/255 unit), so that gain x error is
// a 16 x 16 product in duty_q15 Q8 and the PID's gain shift is 8 (a byte move).
constexpr int32_t kMaxWheelErrMmS = 1024;
constexpr int32_t kWheelErrMaxQ5 = kMaxWheelErrMmS * 32 - 1;  // 32767
// The FLC's speed conversion for a wheel of this diameter: RPM Q4 per mm/s, in Q16, clamped to
// [0, 2^18] (wheel_step2's range for it: the only use).
int32_t wheel_rpm_factor(int32_t wheel_diam_um);
void wheel_reset(WheelState* s);
void wheel_clear_integral(WheelState* s);
// Both wheels' steps (left, then right): s[w], rpm_factor_q16[w], target_mm_s_q10[w] and
// measured_mm_s_q10[w] for w = 0, 1 (adjacent fields of the controller state and configuration
// and of the odometry). The duties are s[w].duty_q15. One call (one register save) for both.
void wheel_step2(WheelState* s, const WheelConfig* c, const int32_t* rpm_factor_q16,
                 const int32_t* target_mm_s_q10, const int32_t* measured_mm_s_q10);

// Feed-forward alone (for tests and the simulator's open-loop checks).
int32_t wheel_feedforward_q15(const WheelConfig* c, int32_t target_mm_s_q10);

}  // namespace fd
