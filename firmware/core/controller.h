// controller.h: the cascade: outer tracking loop with scheduled gains, inner wheel-speed loops.
//
// Outer loop (50 Hz, odometry pose vs reference), normalised inputs
//   e = sat(e_y / e_max),  e' = sat(de_y / de_max),  de_y = v_r sin(e_theta) - omega e_x
// gains per mode (K_base = (K_p, K_i, K_d), FIS = the generated gain table, factors ~ [0.5, 2]):
//   pid:    K = K_base                                   (fixed gains)
//   hybrid: K = K_base (.) FIS(e, e')                     (multiplicative scheduling)
//   flc:    K_p = K_p,base FIS_p(e, e'), K_d = K_d,base FIS_d(e, e'), K_i = 0 — a fuzzy PD: the
//           static nonlinear surface u(e, e') = K_p(e,e') e + K_d(e,e') e' implied by the same
//           rule base, without integral action and without gain memory.
//   kanayama: K = K_base with K_p times |v_r| / 256 mm/s (Q13 factor, <= 4): Kanayama et al.'s
//           omega = omega_r + v_r (k_y e_y + k_theta sin e_theta), since K_d e' carries
//           v_r sin(e_theta) already (k_y = K_p / (e_max 0.256 m/s), k_theta = K_d / e'_max).
//   alg2:   the paper's Algorithm 2 (an ablation): no outer loop, omega = omega_r and v = v_r;
//           the wheel PI gains (K_p, K_i) times FIS(e, e') of the previous tick (the hybrid's
//           scheduling inputs, not
//           the paper's composite E >= 0, which would use half the table). It cannot remove a
//           pose offset: its equilibrium is zero wheel-speed error whatever the pose.
//   omega = omega_r + K_p e + I + K_d e'   (I <- sat(I + K_i e T, +-I_max); PID in pid.h)
//   v     = v_r cos(e_theta) + k_x e_x
// limited: |v| <= v_max, |dv/dt| <= a_max, |omega| <= omega_max, |d omega/dt| <= omega_rate_max.
// Inner loop per wheel: v_{L,R} = v -+ omega b/2 -> wheel_control (feed-forward + PI or FLC).
#pragma once
#include <stdint.h>

#include "gain_scheduler.h"
#include "odometry.h"
#include "pid.h"
#include "tracking.h"
#include "trajectory.h"
#include "wheel_control.h"

namespace fd {

enum CtrlMode : uint8_t {
    kCtrlPid = 0,
    kCtrlFlc = 1,
    kCtrlHybrid = 2,
    kCtrlKanayama = 3,
    kCtrlAlg2 = 4,
};

// The configuration, filled from the parameters by controller_configure (app.cpp). Formats and
// ranges (docs/control-law.md has the table of every signal):
struct ControllerConfig {
    uint16_t kp_base_q10;     // rad/s per unit e, Q10, [0, 30720] (parameter range 0..30)
    uint16_t ki_base_t_q16;   // K_i T: rad/s per unit e per tick, Q16, [0, 39322]
    uint16_t kd_base_q10;     // rad/s per unit e', Q10
    uint16_t kx_q11;          // 1/s, Q11, [0, 40960]
    int32_t e_max_mm_q4;      // normaliser of e_y, [16, 80000] (1 mm .. 5 m)
    int32_t e_norm_k;         // floor(2^30 / e_max)
    int32_t de_max_mm_s_q3;   // normaliser of e_y', [8, 40000]
    int32_t de_norm_k;
    PidConfig outer;          // output omega rad/s Q10 (OuterPid, pid.h)
    int16_t omega_max_q10;    // rad/s Q10, [0, 8192]
    int16_t domega_max_q10;   // rad/s Q10 per tick, >= 1
    int16_t v_max_mm_s_q3;    // mm/s Q3, [0, 16000]
    int16_t dv_max_mm_s_q3;   // mm/s Q3 per tick, >= 1
    int16_t half_base_mm_q5;  // b/2, mm Q5, [32, 17600]
    uint8_t mode;             // CtrlMode
    WheelConfig wheel;        // shared by both wheels
    int32_t rpm_q4_per_mm_s_q16_l;  // per-wheel diameter (motor FLC input conversion)
    int32_t rpm_q4_per_mm_s_q16_r;
};

struct ControllerState {
    PidState outer;
    WheelState wl;
    WheelState wr;
    TrackErr err;
    GainFactors gf;      // the gain factors of the last tick, Q13
    PidGains k;          // the outer gains in use (OuterPid's units)
    int16_t e_q15;       // normalised e_y and e_y'
    int16_t de_q15;
    int16_t omega_fb_q10;         // outer-loop correction, rad/s Q10
    int16_t v_cmd_mm_s_q3;        // after limits
    int16_t omega_cmd_rad_s_q10;  // after limits
    int16_t vl_target_mm_s_q3;
    int16_t vr_target_mm_s_q3;
    uint8_t mode_active;
};

void controller_reset(ControllerState* s);
// Zero all integrators (outer I, wheel PI / FLC accumulators), e.g. on a command timeout.
void controller_clear_integrators(ControllerState* s);

// One tick: reference and odometry in, motor duties (Q15) out in s->wl.duty_q15 and
// s->wr.duty_q15 (clamped to +-duty_max).
void controller_step(ControllerState* s, const ControllerConfig* c, const TrajRef* ref,
                     const OdometryState* odo);

// The gains a mode would use for normalised inputs (e, e') (OuterPid's units), and the factors.
PidGains controller_gains(const ControllerConfig* c, uint8_t mode, int16_t e_q15, int16_t de_q15,
                          GainFactors* gf_out);

}  // namespace fd
