// controller.h: the cascade of the architecture brief §2.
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
//           the wheel PI gains (K_p, K_i) times FIS(e, e') of the previous tick
//           (controller_alg2_wheel_gains, called by the app) (the hybrid's scheduling inputs, not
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

struct ControllerConfig {
    int32_t kp_base_q11;  // rad/s per unit e, [0, 65535] (parameter range 30.0: 61440)
    int32_t ki_base_q11;  // rad/s per unit e per s, [0, 65535]
    int32_t kd_base_q11;  // rad/s per unit e', [0, 65535]
    int32_t kx_q11;       // 1/s, [0, 65535] (parameter range 20.0: 40960)
    int32_t e_max_mm_q10;
    int32_t e_norm_k;
    int32_t de_max_mm_s_q10;
    int32_t de_norm_k;
    PidConfig outer;            // output omega in rad/s Q15, gains Q8, inputs Q15
    int32_t omega_max_q15;      // rad/s Q15
    int32_t domega_max_q15;     // per tick
    int32_t v_max_mm_s_q10;
    int32_t dv_max_mm_s_q10;    // per tick
    int32_t half_base_mm_q4;    // b/2 for the wheel split
    uint8_t mode;               // CtrlMode
    WheelConfig wheel;              // shared by both wheels
    int32_t rpm_q4_per_mm_s_q16_l;  // per-wheel diameter (motor FLC input conversion)
    int32_t rpm_q4_per_mm_s_q16_r;
};

struct ControllerState {
    PidState outer;
    WheelState wl;
    WheelState wr;
    TrackErr err;
    GainFactors gf;
    PidGains k;  // gains in use, Q8 (K_base Q11 x factor Q13 / 2^16)
    int32_t e_q15;
    int32_t de_q15;
    int32_t omega_fb_q15;         // outer-loop correction
    int32_t v_cmd_mm_s_q10;       // after limits
    int32_t omega_cmd_rad_s_q15;  // after limits
    int32_t vl_target_mm_s_q10;
    int32_t vr_target_mm_s_q10;
    uint8_t mode_active;
};

// The configuration is filled from the parameters by app_apply_params (app.cpp, one PROGMEM
// conversion table): gains and k_x milli -> Q11 clamped to [0, 65535]; e_max, e'_max
// [mm, mm/s] clamped to [1, 100000] -> Q10 and their 2^30 / max normalisers; omega_max [mrad/s]
// clamped to [0, 8000] -> Q15; omega_rate [mrad/s^2] clamped to [0, 10^6] -> Q15 per tick
// (>= 1; a parameter of 0 = no rate limit, 2^30); v_max [mm/s] [0, 4000] and accel [mm/s^2]
// [0, 10^5] -> Q10 (accel per tick, >= 1); i_max [mrad/s] [0, 10000] -> Q15; b/2 in mm Q4.

void controller_reset(ControllerState* s);
// Zero all integrators (outer I, wheel PI / FLC accumulators), e.g. on a command timeout.
void controller_clear_integrators(ControllerState* s);

// One tick: reference and odometry in, motor duties (Q15) out in s->wl.duty_q15 and
// s->wr.duty_q15 (int16 range: clamped to +-duty_max <= 32767).
__attribute__((noinline))  // out of line: -100 B
void controller_step(ControllerState* s, const ControllerConfig* c, const TrajRef* ref,
                     const OdometryState* odo);

// alg2: the wheel PI's gains (c->wheel.g) = the configured wheel_kp, wheel_ki (kp_q3, ki_q3)
// times the factors gf (the controller's last, s->gf), or as configured when gf is null. The
// app calls it before controller_step in alg2 mode, so the wheel gains follow the scheduling
// one tick (20 ms) late; a configuration (controller_configure) restores them.
void controller_alg2_wheel_gains(ControllerConfig* c, const GainFactors* gf);

// The gains a mode would use for normalised inputs (e, e'), Q12 (for tests and telemetry).
PidGains controller_gains(const ControllerConfig* c, uint8_t mode, int32_t e_q15, int32_t de_q15,
                          GainFactors* gf_out);

}  // namespace fd
