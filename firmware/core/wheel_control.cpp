// wheel_control.cpp: see wheel_control.h.
#include "wheel_control.h"

#include "fixed.h"
#include "motor_flc.h"

namespace fd {

namespace {
constexpr int32_t kMaxWheelMmS = 4096;  // speed clamp, mm/s

// A speed in mm/s Q10 as whole mm/s (rounded), clamped to +-kMaxWheelMmS.
__attribute__((always_inline)) inline int32_t wheel_mm_s(int32_t mm_s_q10) {
    return fx_clampi(fx_asr(mm_s_q10 + 512, 10), -kMaxWheelMmS, kMaxWheelMmS);
}

// The feed-forward of a target already in whole mm/s (wheel_step2's FLC path reuses it).
__attribute__((always_inline)) inline int32_t feedforward_mm_q15(const WheelConfig* c,
                                                                 int32_t v_mm_s) {
    if (v_mm_s == 0) {
        return 0;
    }
    // |v_mm_s| <= kMaxWheelMmS = 4096 (b in [-65536, 65535]): the inline 32 x 17-bit product
    const int32_t back_emf = (pid_mul_lo(c->kv_q8, v_mm_s) + 128) >> 8;
    const int32_t ff = back_emf + (v_mm_s > 0 ? c->deadband_q15 : -c->deadband_q15);
    return fx_clampi(ff, -c->duty_max_q15, c->duty_max_q15);
}
}  // namespace

int32_t wheel_rpm_factor(int32_t wheel_diam_um) {
    if (wheel_diam_um < 1000) {
        wheel_diam_um = 1000;
    }
    // rpm = v [mm/s] * 60 / (pi D [mm]); Q4 and Q16: v * 60 * 16 * 2^16 * 1000 / (pi D_um)
    constexpr int32_t kNum = (int32_t)(INT64_C(60) * 16 * 65536 * 1000 * 1000000 / 3141593 / 1000);
    // clamped here, once, to wheel_step2's [0, 2^18] (~2^17.8 for an 85 mm wheel) instead of
    // every tick there
    return fx_clamp(fx_muldiv(kNum, 1000, wheel_diam_um), 0, INT32_C(1) << 18);
}

void wheel_reset(WheelState* s) {
    pid_reset(&s->pi);
    s->flc_acc_q15 = 0;
    s->ff_q15 = 0;
    s->duty_q15 = 0;
}

void wheel_clear_integral(WheelState* s) {
    pid_clear_integral(&s->pi);
    s->flc_acc_q15 = 0;
}

int32_t wheel_feedforward_q15(const WheelConfig* c, int32_t target_mm_s_q10) {
    return feedforward_mm_q15(c, wheel_mm_s(target_mm_s_q10));
}

void wheel_step2(WheelState* s, const WheelConfig* c, const int32_t* rpm_factor_q16,
                 const int32_t* target_mm_s_q10, const int32_t* measured_mm_s_q10) {
    // A loop over the two wheels (two calls of a one-wheel step paid -mcall-prologues' full
    // register save twice).
    for (uint8_t w = 0; w < 2; ++w, ++s) {
        const int32_t target = target_mm_s_q10[w];
        const int32_t t_mm = wheel_mm_s(target);  // the feed-forward's, and the FLC's
        const int32_t ff = feedforward_mm_q15(c, t_mm);
        s->ff_q15 = ff;
        int32_t fb;
        if (c->inner_mode == kInnerFlc) {
            // x = 175 RPM + (measured - target) [RPM Q4]
            const int32_t m_mm = wheel_mm_s(measured_mm_s_q10[w]);
            // k ~ 2^17.8 for an 85 mm wheel, in [0, 2^18] (wheel_rpm_factor's clamp): |m - t| <=
            // 2^13 times k/4 fits 31 bits
            const int32_t k = rpm_factor_q16[w];
            // |m - t| <= 2 kMaxWheelMmS = 8192: a 32 x 16 product
            // (>> 14 by byte moves: a plain 32-bit >> 14 is a 14-step loop on the AVR)
            const int32_t err_rpm_q4 =
                fx_asr(fx_mul32x16(k >> 2, (int16_t)(m_mm - t_mm)) + (1 << 13), 14);
            const int32_t dv_q12 = motor_flc_volts_q12(kMotorFlcCenterRpmQ4 + err_rpm_q4) -
                                   kMotorFlcNeutralVoltsQ12;
            // duty step = gain * dV * (32768 / V_supply): (dv * gain) >> 8 (<= 2^18), * k_q8 >> 8.
            // 32 x 16 products: flc_gain_q8 is in [0, 4096] (its kConv clamp) and flc_k_q8 =
            // 2048000 / supply_mv in [0, 2048] (app_apply_params, supply_mv >= 1000).
            const int32_t step =
                (fx_mul32x16u(fx_mul32x16u(dv_q12, (uint16_t)c->flc_gain_q8) >> 8,
                              (uint16_t)c->flc_k_q8) + 128) >> 8;
            s->flc_acc_q15 = fx_clampi(s->flc_acc_q15 + step, -c->duty_max_q15, c->duty_max_q15);
            fb = s->flc_acc_q15;
        } else {
            // the speed read here, not held across the feed-forward
            // mm/s Q10 -> Q5, rounded (the PI clamps it to +-kWheelErrMaxQ5)
            const int16_t e_q5 = fx_sat16(fx_asr(target - measured_mm_s_q10[w] + 16, 5));
            // anti-windup on the duty actually applied: ff + fb, saturated at duty_max
            fb = pid_step_ff(&s->pi, &c->pi, &c->g, e_q5, 0, 1, ff, c->duty_max_q15);
        }
        s->duty_q15 = fx_clampi(ff + fb, -c->duty_max_q15, c->duty_max_q15);
    }
}

}  // namespace fd
