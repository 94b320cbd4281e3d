// controller.cpp: see controller.h.
#include "controller.h"

#include "fixed.h"
#include "trig.h"

namespace fd {

namespace {

// A base gain times a Q13 factor (>= 0), rounded, saturated to the 16-bit gain range: a 16 x 16
// product; (p >> 13) fits 16 bits iff p < 2^29, i.e. its high half is below 2^13.
uint16_t scale_q13(uint16_t k, int16_t f_q13) {
    if (f_q13 <= 0) return 0;
    const uint32_t p = fx_mulu16(k, (uint16_t)f_q13) + 4096U;
    if ((uint16_t)(p >> 16) >= 8192U) return 65535U;
    return (uint16_t)fx_asr_to16((int32_t)p, 13);
}

// sat(x / max) in Q15 with k = floor(2^30 / max) (controller_configure); |result| <= 32767.
int16_t normalise(int16_t x, int32_t max, int32_t k) {
    return fx_sat16(fx_norm_q15i(x, max, k));
}

int16_t rate_limit(int16_t prev, int16_t next, int16_t step) {
    const int32_t d = (int32_t)next - prev;
    if (d > step) return (int16_t)(prev + step);
    if (d < -step) return (int16_t)(prev - step);
    return next;
}

// A reference speed mm/s Q10 -> Q3 and rate rad/s Q15 -> Q10, rounded and saturated:
// floor((v + 2^6) / 2^7) = floor((2 v + 2^7) / 2^8), a doubling and a byte shift (|v| <= 2000
// mm/s, |w| <= 20 rad/s: the trajectory generator's ranges, far inside 2^30).
int16_t ref_speed_q3(int32_t v_q10) { return fx_sat16(fx_asr(v_q10 * 2 + 128, 8)); }
int16_t ref_rate_q10(int32_t w_q15) { return fx_sat16(fx_asr(w_q15 * 8 + 128, 8)); }

const GainFactors kUnitFactors = {8192, 8192, 8192};

}  // namespace

void controller_reset(ControllerState* s) {
    // every field to 0 (the PID and wheel states, errors, gains, commands, targets), the gain
    // factors to x1.0, no mode active yet (the first step takes the configured one without
    // transfer)
    fx_zero(s, sizeof *s);
    s->gf = kUnitFactors;
    s->mode_active = 0xFF;
}

void controller_clear_integrators(ControllerState* s) {
    pid_reset(&s->outer);
    wheel_clear_integral(&s->wl);
    wheel_clear_integral(&s->wr);
}

PidGains controller_gains(const ControllerConfig* c, uint8_t mode, int16_t e_q15, int16_t de_q15,
                          GainFactors* gf_out) {
    // pid, kanayama: fixed; flc, hybrid, alg2: the FIS
    const GainFactors gf = (mode == kCtrlPid || mode == kCtrlKanayama)
                               ? kUnitFactors
                               : gain_scheduler_eval(e_q15, de_q15);
    PidGains k;
    k.kp = scale_q13(c->kp_base_q10, gf.kp_q13);
    k.ki = mode == kCtrlFlc ? (uint16_t)0 : scale_q13(c->ki_base_t_q16, gf.ki_q13);
    k.kd = scale_q13(c->kd_base_q10, gf.kd_q13);
    if (gf_out) {
        *gf_out = gf;
    }
    return k;
}

void controller_step(ControllerState* s, const ControllerConfig* c, const TrajRef* ref,
                     const OdometryState* odo) {
    const int16_t v_r = ref_speed_q3(ref->v_mm_s_q10);
    const int16_t w_r = ref_rate_q10(ref->omega_rad_s_q15);
    const uint8_t mode = c->mode;
    // alg2 schedules the wheel gains with the factors of the previous tick (none without a path)
    PidGains wheel_gains = c->wheel.g;
    if (mode == kCtrlAlg2 && ref->has_pose) {
        wheel_gains.kp = scale_q13(c->wheel.g.kp, s->gf.kp_q13);
        wheel_gains.ki = scale_q13(c->wheel.g.ki, s->gf.ki_q13);
    }
    int16_t v = v_r;
    int16_t w = w_r;
    if (ref->has_pose) {
        s->err = tracking_errors(odo->x_mm_q10, odo->y_mm_q10, odo->theta_b32, ref->x_mm_q10,
                                 ref->y_mm_q10, ref->theta_b32);
        const SinCos eth = trig_sincos_b16((uint16_t)s->err.eth_b16);
        // de_y = v_r sin(e_theta) - omega e_x (kinematic, not differenced odometry):
        // mm/s Q3 sin Q15 >> 15, and rad/s Q10 mm Q4 = Q14 >> 11: mm/s Q3
        const int32_t vr_sin = fx_asr(fx_mul16(v_r, eth.s) + 16384, 15);
        const int32_t om_ex = fx_asr(fx_mul16(odo->omega_rad_s_q10, s->err.ex_mm_q4) + 1024, 11);
        const int16_t de_y = fx_sat16(vr_sin - om_ex);
        s->e_q15 = normalise(s->err.ey_mm_q4, c->e_max_mm_q4, c->e_norm_k);
        s->de_q15 = normalise(de_y, c->de_max_mm_s_q3, c->de_norm_k);
        s->k = controller_gains(c, mode, s->e_q15, s->de_q15, &s->gf);
        if (mode == kCtrlAlg2) {
            // no outer loop: the path's own twist; the factors scheduled are the wheels'
            s->k.kp = 0;
            s->k.ki = 0;
            s->k.kd = 0;
            pid_reset(&s->outer);
            s->omega_fb_q10 = 0;
        } else {
            if (mode == kCtrlKanayama) {
                // K_p times |v_r| / 256 mm/s as a Q13 factor: |v_r| [mm/s Q3] * 4, <= 4.0
                s->gf.kp_q13 = (int16_t)fx_clampi(fx_abs(v_r) * 4, 0, 32767);
                s->k.kp = scale_q13(c->kp_base_q10, s->gf.kp_q13);
            }
            if (mode != s->mode_active) {
                // Bumpless mode change: keep the outer correction continuous (flc has no
                // integral).
                if (mode == kCtrlFlc) {
                    pid_reset(&s->outer);
                } else if (s->mode_active != 0xFF) {
                    OuterPid::preload(&s->outer, &c->outer, &s->k, s->e_q15, s->omega_fb_q10);
                }
            }
            // anti-windup on the command actually applied: omega_r + the PID, at omega_max
            s->omega_fb_q10 = OuterPid::step(&s->outer, &c->outer, &s->k, s->e_q15, s->de_q15,
                                             w_r, c->omega_max_q10);
            w = fx_sat16((int32_t)w_r + s->omega_fb_q10);
            // v = v_r cos(e_theta) + k_x e_x: mm/s Q3 cos Q15 >> 15, and 1/s Q11 mm Q4 >> 12
            v = fx_sat16(fx_asr(fx_mul16(v_r, eth.c) + 16384, 15) +
                         fx_asr(fx_mulsu16(s->err.ex_mm_q4, c->kx_q11) + 2048, 12));
        }
    } else {
        // Velocity reference only (idle or streamed twist): no pose loop, no integral.
        pid_reset(&s->outer);
        s->omega_fb_q10 = 0;
        s->e_q15 = 0;
        s->de_q15 = 0;
        s->err.ex_mm_q4 = 0;
        s->err.ey_mm_q4 = 0;
        s->err.eth_b16 = 0;
    }
    s->mode_active = mode;

    v = (int16_t)fx_clampi(v, -c->v_max_mm_s_q3, c->v_max_mm_s_q3);
    v = rate_limit(s->v_cmd_mm_s_q3, v, c->dv_max_mm_s_q3);
    w = (int16_t)fx_clampi(w, -c->omega_max_q10, c->omega_max_q10);
    w = rate_limit(s->omega_cmd_rad_s_q10, w, c->domega_max_q10);
    s->v_cmd_mm_s_q3 = v;
    s->omega_cmd_rad_s_q10 = w;

    // the wheel split: omega [rad/s Q10] b/2 [mm Q5] = mm/s Q15 -> Q3
    const int32_t dw = fx_asr(fx_mul16(w, c->half_base_mm_q5) + 2048, 12);
    s->vl_target_mm_s_q3 = fx_sat16((int32_t)v - dw);
    s->vr_target_mm_s_q3 = fx_sat16((int32_t)v + dw);
    if (!ref->has_pose && v == 0 && w == 0) {
        // Stopped without a pose reference (idle, twist ramped out): motors off, no integral left
        // to keep them humming.
        wheel_clear_integral(&s->wl);
        wheel_clear_integral(&s->wr);
        s->wl.duty_q15 = 0;
        s->wr.duty_q15 = 0;
        return;
    }
    wheel_step(&s->wl, &c->wheel, &wheel_gains, c->rpm_q4_per_mm_s_q16_l, s->vl_target_mm_s_q3,
               odo->v_l_mm_s_q3);
    wheel_step(&s->wr, &c->wheel, &wheel_gains, c->rpm_q4_per_mm_s_q16_r, s->vr_target_mm_s_q3,
               odo->v_r_mm_s_q3);
}

}  // namespace fd
