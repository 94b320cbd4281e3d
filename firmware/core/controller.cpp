// controller.cpp: see controller.h.
#include "controller.h"

#include <stddef.h>

#include "fixed.h"
#include "trig.h"

namespace fd {

namespace {

// K_base (Q12, in [0, 32767]: app_apply_params' clamp) times a factor (Q13, int16_t): a 16 x 16
// product (exact, so the same as the 32 x 32 one): fx_mul16_q13, on the AVR a register-only leaf.
inline int32_t scale_q13(int32_t k_q12, int16_t f_q13) {
    return fx_mul16_q13((int16_t)k_q12, f_q13);
}

// fx_norm_q15 for a (max, k) pair stored together (e_max, its k; e'_max, its k): one pointer
// argument instead of three 32-bit ones (the third goes in call-saved r14..r17, so the call
// pushed and popped eight registers). The same value as fx_norm_q15(x, mk[0], mk[1]) without
// its final clamp to [-32768, 32768], which cannot bind: k = floor(2^30 / max) (both set by
// controller_configure, max in [1, 2^30)), so |c k| <= 2^30 and (c k + 2^14) >> 15 is in
// [-32768, 32768].
#if defined(__AVR__) && defined(__AVR_HAVE_MUL__)
// On the AVR a register-only leaf (the C form saved ten registers around a libgcc 32 x 16
// product, ~155 cycles a call): the clamp to +-max as pid_step's (A > max: max; A < 0 and
// A + max < 0: A - (A + max) = -max), then the product of fx_norm_q15i (max < 2^15: k times c
// as a signed 16-bit value, else c times k as an unsigned 16-bit one): the low 32 bits of A B
// from seven 8 x 8 products of A's bytes and B's unsigned bytes (byte 0 is the low byte of a0 b0
// alone, so only its high byte is kept), less 2^16 A for a negative signed B; exact, as the
// product fits 31 bits. Then + 2^14 and >> 15 (bytes 1..3 shifted left by 1, the sign from the
// carry). avr-gcc ABI: x in r25:r22, mk in r21:r20, result r25:r22; only call-clobbered
// registers (T used), r1 zero on return. tests/firmware/test_controller_avr.py checks it in
// simavr against fx_norm_q15.
__attribute__((naked, noinline)) int32_t norm_q15(int32_t x, const int32_t* mk) {
    (void)x;
    (void)mk;
    __asm__ volatile(
        "movw r30, r20\n\t"  // Z = mk
        "ld   r18, Z\n\t"    // B = max
        "ldd  r19, Z+1\n\t"
        "ldd  r20, Z+2\n\t"
        "ldd  r21, Z+3\n\t"
        "clt\n\t"            // T = max < 2^15 (max >= 1: bytes 3..1 below 0x000080)
        "cpi  r19, 0x80\n\t"
        "cpc  r20, r1\n\t"
        "cpc  r21, r1\n\t"
        "brcc 1f\n\t"
        "set\n"
        "1:\n\t"
        "sbrc r25, 7\n\t"    // c = clamp(x, -max, max) in r25:r22
        "rjmp 2f\n\t"
        "cp   r18, r22\n\t"
        "cpc  r19, r23\n\t"
        "cpc  r20, r24\n\t"
        "cpc  r21, r25\n\t"
        "brge 3f\n\t"        // x <= max
        "movw r22, r18\n\t"
        "movw r24, r20\n\t"
        "rjmp 3f\n"
        "2:\n\t"
        "add  r18, r22\n\t"  // x < 0: x + max (no overflow)
        "adc  r19, r23\n\t"
        "adc  r20, r24\n\t"
        "adc  r21, r25\n\t"
        "brpl 3f\n\t"        // x >= -max
        "sub  r22, r18\n\t"  // x - (x + max) = -max
        "sbc  r23, r19\n\t"
        "sbc  r24, r20\n\t"
        "sbc  r25, r21\n"
        "3:\n\t"
        "brts 4f\n\t"
        "movw r18, r22\n\t"  // max >= 2^15: A = c, B = k (<= 2^15, unsigned)
        "movw r20, r24\n\t"
        "ldd  r26, Z+4\n\t"
        "ldd  r27, Z+5\n\t"
        "rjmp 5f\n"
        "4:\n\t"
        "movw r26, r22\n\t"  // max < 2^15: A = k, B = c (|c| < 2^15, signed)
        "ldd  r18, Z+4\n\t"
        "ldd  r19, Z+5\n\t"
        "ldd  r20, Z+6\n\t"
        "ldd  r21, Z+7\n"
        "5:\n\t"
        "clr  r23\n\t"       // zero
        "mul  r18, r26\n\t"  // a0 b0 @0: its high byte is P1 (r22)
        "mov  r22, r1\n\t"
        "mul  r20, r26\n\t"  // a2 b0 @2 -> P3 P2 = r25 r24
        "movw r24, r0\n\t"
        "mul  r19, r26\n\t"  // a1 b0 @1
        "add  r22, r0\n\t"
        "adc  r24, r1\n\t"
        "adc  r25, r23\n\t"
        "mul  r18, r27\n\t"  // a0 b1 @1
        "add  r22, r0\n\t"
        "adc  r24, r1\n\t"
        "adc  r25, r23\n\t"
        "mul  r21, r26\n\t"  // a3 b0 @3 (low byte)
        "add  r25, r0\n\t"
        "mul  r19, r27\n\t"  // a1 b1 @2
        "add  r24, r0\n\t"
        "adc  r25, r1\n\t"
        "mul  r20, r27\n\t"  // a2 b1 @3 (low byte)
        "add  r25, r0\n\t"
        "clr  r1\n\t"
        "brtc 6f\n\t"
        "sbrs r27, 7\n\t"
        "rjmp 6f\n\t"
        "sub  r24, r18\n\t"  // signed B < 0: - 2^16 A
        "sbc  r25, r19\n"
        "6:\n\t"
        "subi r22, 0xC0\n\t" // + 2^14 = 0x40 at P1
        "sbci r24, 0xFF\n\t"
        "sbci r25, 0xFF\n\t"
        "lsl  r22\n\t"       // >> 15: C:P3:P2 = bits 31..15
        "rol  r24\n\t"
        "rol  r25\n\t"
        "mov  r22, r24\n\t"
        "mov  r23, r25\n\t"
        "sbc  r24, r24\n\t"  // the sign (bit 31)
        "mov  r25, r24\n\t"
        "ret\n\t");
}
#else
__attribute__((noinline)) int32_t norm_q15(int32_t x, const int32_t* mk) {
    const int32_t max = mk[0];
    const int32_t k = mk[1];
    const int32_t c = fx_clampi(x, -max, max);
    // the product as fx_norm_q15i takes it (exact: |c k| <= 2^30)
    const int32_t ck = max < 32768 ? fx_mul32x16(k, (int16_t)c) : fx_mul32x16u(c, (uint16_t)k);
    return fx_asr(ck + INT32_C(16384), 15);
}
#endif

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
    if (mode == kCtrlPid) {
        gf.kp_q13 = 8192;
        gf.ki_q13 = 8192;
        gf.kd_q13 = 8192;
    } else {
        gf = gain_scheduler_eval(e_q15, de_q15);
    }
    k.kp = scale_q13(c->kp_base_q12, gf.kp_q13);
    k.ki = mode == kCtrlFlc ? 0 : scale_q13(c->ki_base_q12, gf.ki_q13);
    k.kd = scale_q13(c->kd_base_q12, gf.kd_q13);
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
        tracking_errors_to(&s->err, &odo->x_mm_q10, &ref->x_mm_q10, &c->alpha_mm_per_rad);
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
        if (mode != s->mode_active) {
            // Bumpless mode change: keep the outer correction continuous (flc has no integral).
            if (s->mode_active != 0xFF && mode != kCtrlFlc) {
                pid_preload(&s->outer, &c->outer, &s->k, s->e_q15, s->omega_fb_q15);
            } else if (mode == kCtrlFlc) {
                pid_clear_integral(&s->outer);
            }
            s->mode_active = mode;
        }
        s->omega_fb_q15 = pid_step(&s->outer, &c->outer, &s->k, s->e_q15, s->de_q15, 1);
        w = ref->omega_rad_s_q15 + s->omega_fb_q15;
        // v = v_r cos(e_theta) + k_x e_x, with e_x in mm Q4 (|.| <= 2^14) times k_x Q12
        // clamp(floor(ex / 64), +-16000) = floor(clamp(ex, +-1024000) / 64) (1024000 = 16000 2^6),
        // and for |x| < 2^20 floor(x / 64) = (4 x) >> 8: two 1-bit steps and a byte move, not six
        uint32_t u = (uint32_t)fx_clampi(s->err.ex_mm_q10, -1024000, 1024000);
        FD_OPAQUE(u);
        u <<= 1;
        FD_OPAQUE(u);
        u <<= 1;
        const int32_t ex_q4 = (int32_t)u >> 8;
        // |ex_q4| <= 16000 and k_x in [0, 65535] (app_apply_params' clamp): a 16 x 16 product,
        // exact (< 2^30), so the same as the 32 x 32 one
        v = fx_mul_q15(ref->v_mm_s_q10, eth.c) +
            fx_asr(fx_mulsu16((int16_t)ex_q4, (uint16_t)c->kx_q12) + 32, 6);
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
        s->err.eth_rad_q15 = 0;
        s->err.e_comp_mm_q10 = 0;
        s->mode_active = c->mode;
    }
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

}  // namespace fd
