// wheel_control.cpp: see wheel_control.h.
#include "wheel_control.h"

#include "fixed.h"
#include "motor_flc.h"

namespace fd {

int32_t wheel_rpm_factor(int32_t wheel_diam_um) {
    if (wheel_diam_um < 1000) {
        wheel_diam_um = 1000;
    }
    // rpm = v [mm/s] * 60 / (pi D [mm]); Q4 and Q16: v * 60 * 16 * 2^16 * 1000 / (pi D_um)
    constexpr int32_t kNum = (int32_t)(INT64_C(60) * 16 * 65536 * 1000 * 1000000 / 3141593 / 1000);
    return fx_clamp(fx_muldiv(kNum, 1000, wheel_diam_um), 0, INT32_C(1) << 18);
}

void wheel_reset(WheelState* s) {
    pid_reset(&s->pi);
    s->flc_acc_q15 = 0;
    s->ff_q15 = 0;
    s->duty_q15 = 0;
}

void wheel_clear_integral(WheelState* s) {
    pid_reset(&s->pi);
    s->flc_acc_q15 = 0;
}

int16_t wheel_feedforward_q15(const WheelConfig* c, int16_t v_q3) {
    if (v_q3 == 0) {
        return 0;
    }
    // kv [duty_q15 per mm/s, Q5] v [mm/s Q3] = Q8 -> Q0: a 16 x 16 product and a byte shift
    const int32_t back_emf = fx_asr(fx_mulsu16(v_q3, c->kv_q5) + 128, 8);
    const int32_t ff = back_emf + (v_q3 > 0 ? c->deadband_q15 : -c->deadband_q15);
    return (int16_t)fx_clampi(ff, -c->duty_max_q15, c->duty_max_q15);
}

namespace {

// The paper's motor FLC, incremental: the duty accumulator moves by the FLC's voltage change
// for the speed error (in RPM around its 175 RPM operating point).
int16_t motor_flc_step(WheelState* s, const WheelConfig* c, int32_t rpm_factor_q16,
                       int16_t target_q3, int16_t measured_q3) {
    // error in RPM Q4: (m - t) [mm/s Q3] k [RPM Q4 per mm/s Q16] / 2^19, with k / 8 (< 2^15)
    // so that the 32 x 16 product fits (|m - t| < 2^15 after the saturation)
    const int16_t dv_q3 = fx_sat16((int32_t)measured_q3 - target_q3);
    const int32_t err_rpm_q4 = fx_asr(fx_mul32x16(rpm_factor_q16 >> 3, dv_q3) + 32768, 16);
    const int32_t dv_q12 =
        motor_flc_volts_q12(kMotorFlcCenterRpmQ4 + err_rpm_q4) - kMotorFlcNeutralVoltsQ12;
    // duty step = gain dV (32768 / V_supply): (dv gain) >> 8 (|.| <= 2^18), times k_q8 >> 8
    const int32_t step =
        fx_asr(fx_mul32x16u(fx_asr(fx_mul32x16u(dv_q12, c->flc_gain_q8), 8), c->flc_k_q8) + 128,
               8);
    s->flc_acc_q15 =
        (int16_t)fx_clampi(s->flc_acc_q15 + step, -c->duty_max_q15, c->duty_max_q15);
    return s->flc_acc_q15;
}

}  // namespace

void wheel_step(WheelState* s, const WheelConfig* c, const PidGains* g, int32_t rpm_factor_q16,
                int16_t target_q3, int16_t measured_q3) {
    const int16_t ff = wheel_feedforward_q15(c, target_q3);
    s->ff_q15 = ff;
    int16_t fb;
    if (c->inner_mode == kInnerFlc) {
        fb = motor_flc_step(s, c, rpm_factor_q16, target_q3, measured_q3);
    } else {
        // anti-windup on the duty actually applied: ff + fb, saturated at duty_max
        // the speed error in mm/s Q4 (WheelPid's input), saturated at +-2047 mm/s
        const int16_t e_q4 = fx_sat16(((int32_t)target_q3 - measured_q3) * 2);
        fb = WheelPid::step(&s->pi, &c->pi, g, e_q4, 0, ff, c->duty_max_q15);
    }
    s->duty_q15 = (int16_t)fx_clampi((int32_t)ff + fb, -c->duty_max_q15, c->duty_max_q15);
}

}  // namespace fd
