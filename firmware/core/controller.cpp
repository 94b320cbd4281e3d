// controller.cpp: see controller.h.
#include "controller.h"

#include <stddef.h>

#include "fixed.h"
#include "trig.h"

namespace fd {

namespace {

// K_base (Q11, in [0, 65535]: app_apply_params' clamp) times a factor (Q13, [0, 32767]) is Q24:
// an unsigned 16 x 16 product (< 2^31 with the rounding term), rounded to the PID's Q8 by taking
// the high word (no shift loop). The gain is in [0, 32767] (< 2^15 Q8 = 128 rad/s per unit),
// within the outer PID's k_max (65535).
inline uint16_t scale_q13(int32_t k_q11, int16_t f_q13) {
    const uint32_t p = fx_mulu16((uint16_t)k_q11, (uint16_t)f_q13) + 32768U;
    return (uint16_t)(p >> 16);
}

// fx_norm_q15 for a (max, k) pair stored together (e_max, its k; e'_max, its k): one pointer
// argument instead of three 32-bit ones (the third goes in call-saved r14..r17, so the call
// pushed and popped eight registers). The same value as fx_norm_q15(x, mk[0], mk[1]) without
// its final clamp to [-32768, 32768], which cannot bind: k = floor(2^30 / max) (both set by
// controller_configure, max in [1, 2^30)), so |c k| <= 2^30 and (c k + 2^14) >> 15 is in
// [-32768, 32768].
__attribute__((noinline)) int32_t norm_q15(int32_t x, const int32_t* mk) {
    const int32_t max = mk[0];
    const int32_t k = mk[1];
    const int32_t c = fx_clampi(x, -max, max);
    // the product as fx_norm_q15i takes it (exact: |c k| <= 2^30)
    const int32_t ck = max < 32768 ? fx_mul32x16(k, (int16_t)c) : fx_mul32x16u(c, (uint16_t)k);
    // (ck + 2^14) >> 15 = floor((2 ck + 2^15) / 2^16): the high word of 2 ck + 2^15 (mod 2^32)
    // read as int16, a move instead of a 15-step shift. That is exact while the result is below
    // 32768; the one result beyond int16, 32768 (= 1.0, for ck >= 2^30 - 2^14), is kept apart.
    if (ck >= (INT32_C(1) << 30) - (INT32_C(1) << 14)) return 32768;
    return (int16_t)(uint16_t)(((uint32_t)ck * 2U + 32768U) >> 16);
}

int32_t rate_limit(int32_t prev, int32_t next, int32_t step) {
    if (next > prev + step) {
        return prev + step;
    }
    if (next < prev - step) {
        return prev - step;
    }
    return next;
}

}  // namespace

void controller_reset(ControllerState* s) {
    // Every field is reset: the PID and wheel states, errors, gains, commands and targets to 0
    // (as pid_reset / wheel_reset do), the gain factors to x1.0.
    fx_zero(s, sizeof *s);
    s->gf.kp_q13 = 8192;
    s->gf.ki_q13 = 8192;
    s->gf.kd_q13 = 8192;
    s->mode_active = 0xFF;  // none yet: the first step takes the configured mode without transfer
}

void controller_clear_integrators(ControllerState* s) {
    pid_clear_integral(&s->outer);
    wheel_clear_integral(&s->wl);
    wheel_clear_integral(&s->wr);
}

PidGains controller_gains(const ControllerConfig* c, uint8_t mode, int32_t e_q15, int32_t de_q15,
                          GainFactors* gf_out) {
    PidGains k;
    GainFactors gf;
    if (mode == kCtrlPid || mode == kCtrlKanayama) {  // fixed; flc, hybrid, alg2: the FIS
        gf.kp_q13 = 8192;
        gf.ki_q13 = 8192;
        gf.kd_q13 = 8192;
    } else {
        gf = gain_scheduler_eval(e_q15, de_q15);
    }
    k.kp = scale_q13(c->kp_base_q11, gf.kp_q13);
    k.ki = mode == kCtrlFlc ? (uint16_t)0 : scale_q13(c->ki_base_q11, gf.ki_q13);
    k.kd = scale_q13(c->kd_base_q11, gf.kd_q13);
    if (gf_out) {
        *gf_out = gf;
    }
    return k;
}

void controller_step(ControllerState* s, const ControllerConfig* c, const TrajRef* ref,
                     const OdometryState* odo) {
    // the reference's v and omega read where they are used (not held across the pose loop's
    // calls)
    int32_t v;
    int32_t w;
    if (ref->has_pose) {
        static_assert(offsetof(OdometryState, y_mm_q10) == 4 &&
                          offsetof(OdometryState, theta_b32) == 8 &&
                          offsetof(TrajRef, y_mm_q10) == 4 && offsetof(TrajRef, theta_b32) == 8,
                      "poses as (x, y, theta)");
        tracking_errors_to(&s->err, &odo->x_mm_q10, &ref->x_mm_q10);
        // de_y = v_r sin(e_theta) - omega e_x  (kinematic, not differenced odometry)
        const SinCos eth = trig_sincos_q15((uint32_t)s->err.eth_b32);
        const int32_t vr_sin = fx_mul_q15(ref->v_mm_s_q10, eth.s);
        const int32_t ex_mm = fx_clampi(fx_asr(s->err.ex_mm_q10, 10), -2000, 2000);
        const int32_t om = fx_clampi(odo->omega_rad_s_q15, -(INT32_C(1) << 18), INT32_C(1) << 18);
        // rad/s Q15 * mm -> mm/s Q10; |ex_mm| <= 2000: a 32 x 16 product
        const int32_t om_ex = fx_asr(fx_mul32x16(om, (int16_t)ex_mm), 5);
        static_assert(offsetof(ControllerConfig, e_norm_k) ==
                          offsetof(ControllerConfig, e_max_mm_q10) + sizeof(int32_t),
                      "e_max, its k adjacent");
        static_assert(offsetof(ControllerConfig, de_norm_k) ==
                          offsetof(ControllerConfig, de_max_mm_s_q10) + sizeof(int32_t),
                      "e'_max, its k adjacent");
        s->e_q15 = norm_q15(s->err.ey_mm_q10, &c->e_max_mm_q10);
        s->de_q15 = norm_q15(vr_sin - om_ex, &c->de_max_mm_s_q10);

        const uint8_t mode = c->mode;
        s->k = controller_gains(c, mode, s->e_q15, s->de_q15, &s->gf);
        if (mode == kCtrlAlg2) {
            // no outer loop: the path's own twist; the factors scheduled are the wheels'
            s->k.kp = 0;
            s->k.ki = 0;
            s->k.kd = 0;
            pid_reset(&s->outer);
            s->omega_fb_q15 = 0;
            s->mode_active = mode;
            v = ref->v_mm_s_q10;
            w = ref->omega_rad_s_q15;
            goto limits;
        }
        if (mode == kCtrlKanayama) {
            // K_p times |v_r| / 256 mm/s as a Q13 factor: |v| [mm/s Q10] / 2^5, <= 32767 (4.0)
            const int32_t f = fx_clampi(fx_asr(fx_abs(ref->v_mm_s_q10), 5), 0, 32767);
            s->gf.kp_q13 = (int16_t)f;
            s->k.kp = scale_q13(c->kp_base_q11, (int16_t)f);
        }
        if (mode != s->mode_active) {
            // Bumpless mode change: keep the outer correction continuous (flc has no integral).
            if (s->mode_active != 0xFF && mode != kCtrlFlc) {
                pid_preload(&s->outer, &c->outer, &s->k, fx_sat16(s->e_q15), s->omega_fb_q15);
            } else if (mode == kCtrlFlc) {
                pid_clear_integral(&s->outer);
            }
            s->mode_active = mode;
        }
        // anti-windup on the command actually applied: omega_r + the PID, limited at omega_max
        // e, e' in [-32768, 32768] as int16 (32768 -> 32767, the PID's in_max anyway)
        s->omega_fb_q15 = pid_step_ff(&s->outer, &c->outer, &s->k, fx_sat16(s->e_q15),
                                      fx_sat16(s->de_q15), 1,
                                      ref->omega_rad_s_q15, c->omega_max_q15);
        w = ref->omega_rad_s_q15 + s->omega_fb_q15;
        // v = v_r cos(e_theta) + k_x e_x, with e_x in mm Q4 (|.| <= 2^14) times k_x Q12
        // clamp(floor(ex / 64), +-16000) = floor(clamp(ex, +-1024000) / 64) (1024000 = 16000 2^6),
        // and for |x| < 2^20 floor(x / 64) = (4 x) >> 8: two 1-bit steps and a byte move, not six
        uint32_t u = (uint32_t)fx_clampi(s->err.ex_mm_q10, -1024000, 1024000);
        u <<= 1;
        u <<= 1;
        const int32_t ex_q4 = (int32_t)u >> 8;
        // |ex_q4| <= 16000 and k_x Q11 in [0, 65535] (app_apply_params' clamp): a 16 x 16
        // product, exact (< 2^30), mm/s Q15 -> Q10 rounded
        v = fx_mul_q15(ref->v_mm_s_q10, eth.c) +
            fx_asr(fx_mulsu16((int16_t)ex_q4, (uint16_t)c->kx_q11) + 16, 5);
    } else {
        // Velocity reference only (idle or streamed twist): no pose loop, no integral.
        v = ref->v_mm_s_q10;
        w = ref->omega_rad_s_q15;
        pid_reset(&s->outer);
        s->omega_fb_q15 = 0;
        s->e_q15 = 0;
        s->de_q15 = 0;
        s->err.ex_mm_q10 = 0;
        s->err.ey_mm_q10 = 0;
        s->err.eth_b32 = 0;
        s->mode_active = c->mode;
    }
limits:
    v = fx_clampi(v, -c->v_max_mm_s_q10, c->v_max_mm_s_q10);
    v = rate_limit(s->v_cmd_mm_s_q10, v, c->dv_max_mm_s_q10);
    w = fx_clampi(w, -c->omega_max_q15, c->omega_max_q15);
    w = rate_limit(s->omega_cmd_rad_s_q15, w, c->domega_max_q15);
    s->v_cmd_mm_s_q10 = v;
    s->omega_cmd_rad_s_q15 = w;

    // omega [rad/s Q15] * b/2 [mm Q4] = mm/s Q19 -> Q10; b/2 in [1, 8191] (app_apply_params'
    // clamp): a 32 x 16 product
    const int32_t dw = fx_asr(fx_mul32x16(w, (int16_t)c->half_base_mm_q4) + 256, 9);
    s->vl_target_mm_s_q10 = v - dw;
    s->vr_target_mm_s_q10 = v + dw;
    if (!ref->has_pose && v == 0 && w == 0) {
        // Stopped without a pose reference (idle, twist ramped out): motors off, no integral left
        // to keep them humming.
        wheel_clear_integral(&s->wl);
        wheel_clear_integral(&s->wr);
        s->wl.duty_q15 = 0;
        s->wr.duty_q15 = 0;
        return;
    }
    static_assert(offsetof(ControllerState, wr) ==
                          offsetof(ControllerState, wl) + sizeof(WheelState) &&
                      offsetof(ControllerState, vr_target_mm_s_q10) ==
                          offsetof(ControllerState, vl_target_mm_s_q10) + sizeof(int32_t) &&
                      offsetof(ControllerConfig, rpm_q4_per_mm_s_q16_r) ==
                          offsetof(ControllerConfig, rpm_q4_per_mm_s_q16_l) + sizeof(int32_t) &&
                      offsetof(OdometryState, v_r_mm_s_q10) ==
                          offsetof(OdometryState, v_l_mm_s_q10) + sizeof(int32_t),
                  "left, right adjacent for wheel_step2");
    wheel_step2(&s->wl, &c->wheel, &c->rpm_q4_per_mm_s_q16_l, &s->vl_target_mm_s_q10,
                &odo->v_l_mm_s_q10);
}

void controller_alg2_wheel_gains(ControllerConfig* c, const GainFactors* gf) {
    WheelConfig* w = &c->wheel;
    static_assert(offsetof(PidGains, ki) == 2 && offsetof(GainFactors, ki_q13) == 2 &&
                      offsetof(WheelConfig, ki_q3) == offsetof(WheelConfig, kp_q3) + 4,
                  "kp, ki adjacent");
    // kp_q3, ki_q3 in [0, 65535] (their kConv clamp) times a factor in [0, 32767]: < 2^31;
    // >> 13 and saturated to the PI's [0, 65535]. Without factors: the configured gains.
    for (uint8_t k = 0; k < 2; ++k) {
        const int32_t g = (&w->kp_q3)[k];
        const uint32_t v =
            gf ? (uint32_t)fx_mul32x16u(g, (uint16_t)(&gf->kp_q13)[k]) >> 13 : (uint32_t)g;
        (&w->g.kp)[k] = v > 65535U ? (uint16_t)65535U : (uint16_t)v;
    }
}

}  // namespace fd
