// core_abi.cpp: extern "C" entry points (prefix fd_) into the control core for Python (ctypes):
// whole-core instances in caller-provided buffers, plus direct access to the modules for tests.
#include <time.h>

#include <new>
#include <stddef.h>
#include <stdint.h>
#include <string.h>

#include "app.h"
#include "fixed.h"
#include "gain_scheduler.h"
#include "motor_flc.h"
#include "odometry.h"
#include "pid.h"
#include "tracking.h"
#include "trajectory.h"
#include "trig.h"

#ifndef FD_SOURCE_HASH
#define FD_SOURCE_HASH "unknown"
#endif

namespace {

fd::App* A(void* p) { return static_cast<fd::App*>(p); }

// State exported by fd_core_state(): names in order, values as int32 (angles as int32 bits).
const char kStateNames[] =
    "ticks,state,fault,mode,inner,traj_kind,traj_state,traj_done,"
    "x_mm_q10,y_mm_q10,theta_b32,ref_x_mm_q10,ref_y_mm_q10,ref_theta_b32,ref_v_mm_s_q10,"
    "ref_omega_rad_s_q15,ex_mm_q10,ey_mm_q10,eth_b32,e_comp_mm_q10,e_q15,de_q15,"
    "kp_q12,ki_q12,kd_q12,fkp_q13,fki_q13,fkd_q13,outer_i_q15,omega_fb_q15,"
    "v_cmd_mm_s_q10,omega_cmd_rad_s_q15,vl_target_mm_s_q10,vr_target_mm_s_q10,"
    "v_l_mm_s_q10,v_r_mm_s_q10,omega_meas_rad_s_q15,wheel_i_l_q15,wheel_i_r_q15,"
    "flc_acc_l_q15,flc_acc_r_q15,pwm_l,pwm_r,tw_v_mm_s_q10,tw_w_rad_s_q15,"
    "tw_v_target_mm_s_q10,tw_w_target_rad_s_q15,exec_max_us,tick_overruns,param_source,"
    "hello_flags,tlm_flags,last_nack";

}  // namespace

extern "C" {

// ---- identity ----
uint32_t fd_abi_version(void) { return 1; }
const char* fd_source_hash(void) { return FD_SOURCE_HASH; }

// ---- whole core ----
uint32_t fd_core_sizeof(void) { return (uint32_t)sizeof(fd::App); }
uint32_t fd_core_alignof(void) { return (uint32_t)alignof(fd::App); }

// Construct and initialise a core in `buf` (fd_core_sizeof() bytes, fd_core_alignof() aligned).
void* fd_core_init(void* buf, uint8_t reset_cause, uint8_t simulator) {
    fd::App* a = new (buf) fd::App();
    fd::AppInit init;
    init.reset_cause = reset_cause;
    init.build_flags = 0;
    init.simulator = simulator;
    fd::app_init(a, &init);
    return a;
}

void fd_core_feed(void* core, const uint8_t* data, uint16_t len) { fd::app_feed(A(core), data, len); }

void fd_core_step(void* core, int32_t enc_l, int32_t enc_r, uint16_t prev_exec_us, int16_t* pwm_l,
                  int16_t* pwm_r) {
    fd::app_step(A(core), enc_l, enc_r, prev_exec_us, pwm_l, pwm_r);
}

uint16_t fd_core_take_tx(void* core, uint8_t* buf, uint16_t cap) {
    return fd::app_take_tx(A(core), buf, cap);
}

const char* fd_core_state_names(void) { return kStateNames; }

// Fill out[0..n) with the values named by fd_core_state_names(); returns the count written.
uint16_t fd_core_state(void* core, int32_t* out, uint16_t n) {
    const fd::App* a = A(core);
    const fd::ControllerState& c = a->ctrl;
    const int32_t alpha = a->params.values[fd::params::index_of((uint8_t)fd::params::ParamId::kAlphaE)];
    // the twist's state shares storage with a path's origin (TrajState): 0 unless a twist runs
    const bool tw = a->traj.kind == fd::kTrajTwist;
    const int32_t v[] = {
        (int32_t)a->ticks, a->safety.state, a->safety.fault, a->ctrl_cfg.mode,
        a->ctrl_cfg.wheel.inner_mode, a->traj.kind, a->traj_state, a->traj.done,
        a->odo.x_mm_q10, a->odo.y_mm_q10, (int32_t)a->odo.theta_b32, a->ref.x_mm_q10,
        a->ref.y_mm_q10, (int32_t)a->ref.theta_b32, a->ref.v_mm_s_q10, a->ref.omega_rad_s_q15,
        // the exported units predate the 16-bit core: scaled up from its formats
        c.err.ex_mm_q4 * 64, c.err.ey_mm_q4 * 64, (int32_t)c.err.eth_b16 * 65536,
        fd::tracking_composite_mm_q4(&c.err, alpha) * 64, c.e_q15, c.de_q15,
        c.k.kp * 4, (c.k.ki * 25) >> 3, c.k.kd * 4, c.gf.kp_q13, c.gf.ki_q13, c.gf.kd_q13,
        fd::pid_integral(&c.outer) * 32, c.omega_fb_q10 * 32, c.v_cmd_mm_s_q3 * 128,
        c.omega_cmd_rad_s_q10 * 32, c.vl_target_mm_s_q3 * 128, c.vr_target_mm_s_q3 * 128,
        a->odo.v_l_mm_s_q3 * 128, a->odo.v_r_mm_s_q3 * 128, a->odo.omega_rad_s_q10 * 32,
        fd::pid_integral(&c.wl.pi), fd::pid_integral(&c.wr.pi), c.wl.flc_acc_q15,
        c.wr.flc_acc_q15, a->pwm_l, a->pwm_r, tw ? a->traj.tw_v : 0, tw ? a->traj.tw_w : 0,
        tw ? a->traj.tw_v_target : 0, tw ? a->traj.tw_w_target : 0, a->exec_max_us, a->tick_overruns, a->params.source,
        a->hello_flags, a->tlm_flags, a->last_nack,
    };
    const uint16_t count = (uint16_t)(sizeof(v) / sizeof(v[0]));
    const uint16_t k = n < count ? n : count;
    memcpy(out, v, k * sizeof(int32_t));
    return k;
}

// Direct controls (tests and the simulator's scenario set-up), bypassing the protocol.
uint8_t fd_core_arm(void* core) { return fd::safety_arm(&A(core)->safety); }
void fd_core_estop(void* core) { fd::safety_estop(&A(core)->safety); }
void fd_core_set_pose(void* core, int32_t x_mm_q10, int32_t y_mm_q10, uint32_t theta_b32) {
    fd::odometry_set_pose(&A(core)->odo, x_mm_q10, y_mm_q10, theta_b32);
}
// Start a trajectory with its origin at the given pose (the protocol starts from the current
// pose). kind: fd::TrajKind. Returns 1 on success.
uint8_t fd_core_start_traj(void* core, uint8_t kind, int32_t x0_mm_q10, int32_t y0_mm_q10,
                           uint32_t theta0_b32, int32_t speed_mm_s, int32_t radius_mm,
                           int32_t length_mm, int8_t dir, uint16_t laps) {
    fd::App* a = A(core);
    const fd::TrajPose o = {x0_mm_q10, y0_mm_q10, theta0_b32};
    uint8_t ok = 1;
    switch (kind) {
        case fd::kTrajLine:
            fd::traj_start_line(&a->traj, &o, speed_mm_s, length_mm, fd::kLoopRateHz);
            break;
        case fd::kTrajCircle:
            ok = fd::traj_start_circle(&a->traj, &o, radius_mm, speed_mm_s, dir, laps,
                                       fd::kLoopRateHz);
            break;
        case fd::kTrajEight:
            ok = fd::traj_start_eight(&a->traj, &o, radius_mm, speed_mm_s, laps, fd::kLoopRateHz);
            break;
        case fd::kTrajTwist:
            fd::traj_start_twist(&a->traj);
            break;
        default:
            return 0;
    }
    if (ok) {
        a->traj_state = (uint8_t)fd::proto::TrajectoryState::kRunning;
        fd::controller_clear_integrators(&a->ctrl);
    }
    return ok;
}
void fd_core_twist(void* core, int32_t v_mm_s, int32_t omega_mrad_s) {
    fd::traj_twist_command(&A(core)->traj, v_mm_s, omega_mrad_s);
    A(core)->traj_state = (uint8_t)fd::proto::TrajectoryState::kRunning;
}
// Parameter access: returns fd::ParamResult (0 ok, 1 bad id, 2 out of range).
uint8_t fd_core_param_set(void* core, uint8_t id, int32_t value) {
    fd::App* a = A(core);
    const int32_t old = fd::params_get(&a->params, id);
    const uint8_t r = fd::params_set(&a->params, id, value);
    if (r == fd::kParamOk && !fd::app_apply_params(a)) {
        fd::params_set(&a->params, id, old);
        fd::app_apply_params(a);
        return fd::kParamOutOfRange;
    }
    return r;
}
int32_t fd_core_param_get(void* core, uint8_t id) { return fd::params_get(&A(core)->params, id); }
uint16_t fd_core_params_serialize(void* core, uint8_t* buf, uint16_t cap) {
    return fd::params_serialize(&A(core)->params, buf, cap);
}
uint8_t fd_core_params_deserialize(void* core, const uint8_t* buf, uint16_t len) {
    fd::App* a = A(core);
    fd::ParamStore backup = a->params;
    if (!fd::params_deserialize(&a->params, buf, len) || !fd::app_apply_params(a)) {
        a->params = backup;
        fd::app_apply_params(a);
        return 0;
    }
    return 1;
}
uint16_t fd_params_block_max(void) { return fd::kParamsBlockMax; }
uint8_t fd_params_count(void) { return fd::params::kCount; }
// Row `index` of the parameter table: out = {id, type, min, max, default}.
void fd_params_info(uint8_t index, int32_t* out) {
    const fd::params::ParamInfo r = fd::params_info(index);
    out[0] = r.id;
    out[1] = r.type;
    out[2] = r.min;
    out[3] = r.max;
    out[4] = r.def;
}

// Benchmark (host only; reads the host clock, which the core never does): n steps of `core`
// with an ideal plant (wheels move at the commanded speeds), ns_out[i] = duration of step i
// including telemetry encoding; the TX ring is drained after each step (not timed).
void fd_bench_steps(void* core, uint32_t n, uint32_t* ns_out) {
    fd::App* a = A(core);
    double left_mm = 0.0;
    double right_mm = 0.0;
    const double mm_per_count = 3.14159265358979 * 85.0 / 360.0;
    uint8_t sink[256];
    for (uint32_t i = 0; i < n; ++i) {
        const int32_t el = (int32_t)(left_mm / mm_per_count);
        const int32_t er = (int32_t)(right_mm / mm_per_count);
        int16_t pl = 0;
        int16_t pr = 0;
        timespec t0;
        timespec t1;
        clock_gettime(CLOCK_MONOTONIC, &t0);
        fd::app_step(a, el, er, 0, &pl, &pr);
        clock_gettime(CLOCK_MONOTONIC, &t1);
        ns_out[i] = (uint32_t)((t1.tv_sec - t0.tv_sec) * 1000000000L + (t1.tv_nsec - t0.tv_nsec));
        left_mm += a->ctrl.vl_target_mm_s_q3 / 8.0 * 0.02;
        right_mm += a->ctrl.vr_target_mm_s_q3 / 8.0 * 0.02;
        while (fd::app_take_tx(a, sink, sizeof(sink)) != 0) {
        }
    }
}

// ---- gain scheduler / motor FLC ----
int32_t fd_sched_lookup(uint8_t output, int32_t u0, int32_t u1) {
    return fd::gain_scheduler_lookup(output, u0, u1);
}
int32_t fd_sched_entry(uint8_t output, uint8_t i0, uint8_t i1) {
    return fd::gain_scheduler_entry(output, i0, i1);
}
uint8_t fd_sched_grid(uint8_t axis) { return fd::gain_scheduler_grid(axis); }
uint8_t fd_sched_num_outputs(void) { return fd::gain_scheduler_num_outputs(); }
int8_t fd_sched_out_frac_bits(uint8_t output) { return fd::gain_scheduler_out_frac_bits(output); }
uint32_t fd_sched_table_hash(void) { return fd::gain_scheduler_table_hash(); }
void fd_sched_eval(int32_t e_q15, int32_t de_q15, int16_t* out3) {
    const fd::GainFactors g = fd::gain_scheduler_eval(e_q15, de_q15);
    out3[0] = g.kp_q13;
    out3[1] = g.ki_q13;
    out3[2] = g.kd_q13;
}
// Lookup over many points (fast path for the bit-exactness tests).
void fd_sched_lookup_many(uint8_t output, const int32_t* u0, const int32_t* u1, int32_t* out,
                          uint32_t n) {
    for (uint32_t i = 0; i < n; ++i) {
        out[i] = fd::gain_scheduler_lookup(output, u0[i], u1[i]);
    }
}
int32_t fd_motor_lookup(int32_t u0) { return fd::motor_flc_lookup(u0); }
int32_t fd_motor_entry(uint8_t i0) { return fd::motor_flc_entry(i0); }
uint8_t fd_motor_grid(void) { return fd::motor_flc_grid(); }
int32_t fd_motor_volts_q12(int32_t rpm_q4) { return fd::motor_flc_volts_q12(rpm_q4); }
int32_t fd_motor_pos_q15(int32_t rpm_q4) { return fd::motor_flc_pos_q15(rpm_q4); }

// ---- trig ----
int32_t fd_trig_sin_q15(uint32_t a) { return fd::trig_sin_q15(a); }
int32_t fd_trig_cos_q15(uint32_t a) { return fd::trig_cos_q15(a); }
// out = {sin, cos} of a 16-bit binary angle
void fd_trig_sincos_b16(uint16_t a, int16_t* out) {
    const fd::SinCos sc = fd::trig_sincos_b16(a);
    out[0] = sc.s;
    out[1] = sc.c;
}
uint32_t fd_trig_atan2_b32(int32_t y, int32_t x) { return fd::trig_atan2_b32(y, x); }
uint16_t fd_trig_sqrt_u32(uint32_t v) { return fd::trig_sqrt_u32(v); }
uint32_t fd_trig_hypot(int32_t a, int32_t b) { return fd::trig_hypot(a, b); }

// ---- pid (caller-provided state/config buffers) ----
// loop: 0 = the outer loop's format (OuterPid), 1 = the wheel PI's (WheelPid); see pid.h.
uint32_t fd_pid_sizeof_state(void) { return (uint32_t)sizeof(fd::PidState); }
uint32_t fd_pid_sizeof_config(void) { return (uint32_t)sizeof(fd::PidConfig); }
void fd_pid_config(void* cfg, int16_t i_max, int16_t out_max, uint32_t n_milli, uint16_t rate_hz) {
    fd::pid_config(static_cast<fd::PidConfig*>(cfg), i_max, out_max, n_milli, rate_hz);
}
void fd_pid_reset(void* st) { fd::pid_reset(static_cast<fd::PidState*>(st)); }
int16_t fd_pid_step(void* st, const void* cfg, uint8_t loop, uint16_t kp, uint16_t ki, uint16_t kd,
                    int16_t e, int16_t de, int16_t ff, int16_t cmd_max) {
    fd::PidState* s = static_cast<fd::PidState*>(st);
    const fd::PidConfig* c = static_cast<const fd::PidConfig*>(cfg);
    const fd::PidGains g = {kp, ki, kd};
    return loop == 0 ? fd::OuterPid::step(s, c, &g, e, de, ff, cmd_max)
                     : fd::WheelPid::step(s, c, &g, e, de, ff, cmd_max);
}
void fd_pid_preload(void* st, const void* cfg, uint8_t loop, uint16_t kp, int16_t e, int16_t u) {
    fd::PidState* s = static_cast<fd::PidState*>(st);
    const fd::PidConfig* c = static_cast<const fd::PidConfig*>(cfg);
    const fd::PidGains g = {kp, 0, 0};
    if (loop == 0) {
        fd::OuterPid::preload(s, c, &g, e, u);
    } else {
        fd::WheelPid::preload(s, c, &g, e, u);
    }
}
int16_t fd_pid_integral(const void* st) {
    return fd::pid_integral(static_cast<const fd::PidState*>(st));
}

// ---- odometry ----
uint32_t fd_odo_sizeof_state(void) { return (uint32_t)sizeof(fd::OdometryState); }
uint32_t fd_odo_sizeof_config(void) { return (uint32_t)sizeof(fd::OdometryConfig); }
uint8_t fd_odo_config(void* cfg, int32_t diam_um, uint16_t cpr, int32_t base_um, int32_t cl_ppm,
                      int32_t cr_ppm, int32_t cb_ppm, uint16_t rate_hz) {
    return fd::odometry_config(static_cast<fd::OdometryConfig*>(cfg), diam_um, cpr, base_um,
                               cl_ppm, cr_ppm, cb_ppm, rate_hz);
}
void fd_odo_reset(void* st) { fd::odometry_reset(static_cast<fd::OdometryState*>(st)); }
void fd_odo_update(void* st, const void* cfg, int32_t enc_l, int32_t enc_r) {
    fd::odometry_update(static_cast<fd::OdometryState*>(st),
                        static_cast<const fd::OdometryConfig*>(cfg), enc_l, enc_r);
}
// out = {x_mm_q10, y_mm_q10, theta_b32 (bits), v_l_mm_s_q3, v_r_mm_s_q3, omega_rad_s_q10, fault}
void fd_odo_read(const void* st, int32_t* out) {
    const fd::OdometryState* s = static_cast<const fd::OdometryState*>(st);
    out[0] = s->x_mm_q10;
    out[1] = s->y_mm_q10;
    out[2] = (int32_t)s->theta_b32;
    out[3] = s->v_l_mm_s_q3;
    out[4] = s->v_r_mm_s_q3;
    out[5] = s->omega_rad_s_q10;
    out[6] = s->fault;
}

// ---- trajectory ----
uint32_t fd_traj_sizeof(void) { return (uint32_t)sizeof(fd::TrajState); }
void fd_traj_init(void* t, uint16_t timeout_ms, int32_t accel_mm_s2, int32_t ang_accel_mrad_s2) {
    fd::TrajState* s = static_cast<fd::TrajState*>(t);
    memset(s, 0, sizeof(*s));
    fd::traj_config_twist(s, timeout_ms, accel_mm_s2, ang_accel_mrad_s2, fd::kLoopRateHz);
    fd::traj_reset(s);
}
uint8_t fd_traj_start(void* t, uint8_t kind, int32_t x0, int32_t y0, uint32_t th0,
                      int32_t speed_mm_s, int32_t radius_mm, int32_t length_mm, int8_t dir,
                      uint16_t laps) {
    fd::TrajState* s = static_cast<fd::TrajState*>(t);
    const fd::TrajPose o = {x0, y0, th0};
    switch (kind) {
        case fd::kTrajLine:
            fd::traj_start_line(s, &o, speed_mm_s, length_mm, fd::kLoopRateHz);
            return 1;
        case fd::kTrajCircle:
            return fd::traj_start_circle(s, &o, radius_mm, speed_mm_s, dir, laps, fd::kLoopRateHz);
        case fd::kTrajEight:
            return fd::traj_start_eight(s, &o, radius_mm, speed_mm_s, laps, fd::kLoopRateHz);
        case fd::kTrajTwist:
            fd::traj_start_twist(s);
            return 1;
        default:
            return 0;
    }
}
void fd_traj_twist(void* t, int32_t v_mm_s, int32_t omega_mrad_s) {
    fd::traj_twist_command(static_cast<fd::TrajState*>(t), v_mm_s, omega_mrad_s);
}
// out = {x_mm_q10, y_mm_q10, theta_b32, v_mm_s_q10, omega_rad_s_q15, has_pose, done, timed_out}
void fd_traj_step(void* t, int32_t* out) {
    fd::TrajState* s = static_cast<fd::TrajState*>(t);
    const fd::TrajRef r = fd::traj_step(s);
    out[0] = r.x_mm_q10;
    out[1] = r.y_mm_q10;
    out[2] = (int32_t)r.theta_b32;
    out[3] = r.v_mm_s_q10;
    out[4] = r.omega_rad_s_q15;
    out[5] = r.has_pose;
    out[6] = s->done;
    out[7] = s->timed_out;
}

// ---- tracking ----
// out = {ex_mm_q4, ey_mm_q4, eth_b16, eth_rad_q15, e_comp_mm_q4}
void fd_tracking_errors(int32_t x, int32_t y, uint32_t th, int32_t xr, int32_t yr, uint32_t thr,
                        int32_t alpha_mm_per_rad, int32_t* out) {
    const fd::TrackErr e = fd::tracking_errors(x, y, th, xr, yr, thr);
    out[0] = e.ex_mm_q4;
    out[1] = e.ey_mm_q4;
    out[2] = e.eth_b16;
    out[3] = fd::trig_b32_to_rad_q15((int32_t)e.eth_b16 * 65536);
    out[4] = fd::tracking_composite_mm_q4(&e, alpha_mm_per_rad);
}

}  // extern "C"
