// trajectory.h: on-board reference trajectories generated from time (tick count) in fixed point:
// straight line, circle (radius, speed, direction), figure eight (two tangent circles, CCW then
// CW), a square with turns in place (UMBmark), and a host-streamed twist (v, omega) with a
// command timeout that ramps to zero.
//
// Paths are laid out in the odometry frame from an origin pose (x0, y0, theta0); at t = 0 the
// reference is at the origin, heading theta0. Circle/eight, with phase phi(t) = (v / R) t:
//   local = (R sin phi, dir R (1 - cos phi)), heading = theta0 + dir phi, omega_r = dir v / R
// computed per tick as centre + dir R (sin(heading), -cos(heading)): the centre (origin +
// dir R (-sin theta0, cos theta0)) is set at the start and when an eight changes circle, so a tick
// takes one sine/cosine pair and two products.
// The phase is a binary angle advanced by an exact integer per tick, so it never drifts.
#pragma once
#include <stdint.h>

namespace fd {

enum TrajKind : uint8_t {
    kTrajNone = 0,    // no motion, reference = hold (v = omega = 0, no pose reference)
    kTrajLine = 1,
    kTrajCircle = 2,
    kTrajEight = 3,
    kTrajTwist = 4,   // host-streamed (v, omega); no pose reference
    kTrajSquare = 5,  // sides as lines, turns in place at the corners
    kTrajMotorTest = 6,  // open-loop duties (the app's MOTOR_TEST): no reference at all
};

struct TrajRef {
    int32_t x_mm_q10;
    int32_t y_mm_q10;
    uint32_t theta_b32;
    int32_t v_mm_s_q10;
    int32_t omega_rad_s_q15;
    uint8_t has_pose;  // 0: velocity reference only (none / twist)
};

struct TrajState {
    uint8_t kind;
    int8_t dir;        // +1 CCW (left), -1 CW
    uint8_t done;      // line reached its length / circle its laps
    uint8_t timed_out; // twist: set on the tick the timeout fired (the controller clears state)
    // A path's origin, or a twist's command and ramp state: a twist never reads the origin and
    // a path never the twist's state (each kind starts from traj_reset's zeros), so they share
    // storage (20 B of RAM).
    union {
        struct {
            int32_t x0_mm_q10, y0_mm_q10;
            uint32_t theta0_b32;
            int32_t cos0_q15, sin0_q15;  // of theta0, set with the origin; exact: [-32768, 32768]
        };
        struct {
            int32_t tw_v_target, tw_w_target;  // mm/s Q10, rad/s Q15
            int32_t tw_v, tw_w;                // ramped values
            uint16_t tw_age_ticks;             // ticks since the last twist command
        };
    };
    int32_t radius_mm_q10;
    int32_t cx_mm_q10, cy_mm_q10;  // circle / eight: the centre of the circle being driven
    int32_t v_mm_s_q10;
    int32_t omega_rad_s_q15;
    uint32_t phase_b32;
    uint32_t dphase_b32;    // per tick
    int32_t s_mm_q10;       // line: travelled reference distance
    int32_t ds_mm_q10;      // line: per tick, whole part
    uint16_t ds_frac_q16;   // line: per tick, fraction (of 1/1024 mm) in Q16
    uint16_t s_frac_q16;
    int32_t length_mm_q10;  // line: 0 = endless
    uint16_t laps;          // circle / eight / square: 0 = endless
    uint16_t laps_done;
    uint8_t side;           // square: 0..3, the side being driven or the corner after it
    uint8_t turning;        // square: turning in place at the end of `side`
    int32_t turn_rad_s_q15; // square: turn rate at the corners (the sign of dir)
    uint32_t ticks;
    // twist configuration (kept by traj_reset)
    uint16_t tw_timeout_ticks;
    int32_t tw_dv_max;  // ramp limits per tick (mm/s Q10, rad/s Q15)
    int32_t tw_dw_max;
};

void traj_reset(TrajState* t);  // kind = none
// Ramp limits and timeout for the twist mode. accel in mm/s^2, ang_accel in mrad/s^2.
void traj_config_twist(TrajState* t, uint16_t timeout_ms, int32_t accel_mm_s2,
                       int32_t ang_accel_mrad_s2, uint16_t rate_hz);

// A path's origin: the pose, in the odometry frame, where the reference starts.
struct TrajPose {
    int32_t x_mm_q10;
    int32_t y_mm_q10;
    uint32_t theta_b32;
};

void traj_start_line(TrajState* t, const TrajPose* origin, int32_t speed_mm_s, int32_t length_mm,
                     uint16_t rate_hz);
// dir: +1 CCW, -1 CW. Returns 0 on invalid arguments (radius <= 0 or speed <= 0).
uint8_t traj_start_circle(TrajState* t, const TrajPose* origin, int32_t radius_mm,
                          int32_t speed_mm_s, int8_t dir, uint16_t laps, uint16_t rate_hz);
uint8_t traj_start_eight(TrajState* t, const TrajPose* origin, int32_t radius_mm,
                         int32_t speed_mm_s, uint16_t laps, uint16_t rate_hz);
// A square of side_mm (> 0) at speed_mm_s (> 0); the corners turn 90 degrees in place at
// turn_mrad_s (> 0), dir +1 CCW (left turns), -1 CW; laps squares (0 = endless). Returns 0 on
// invalid arguments. Each side is the line trajectory from the corner where the last ended, so
// the reference stays exact over any number of sides.
uint8_t traj_start_square(TrajState* t, const TrajPose* origin, int32_t side_mm,
                          int32_t speed_mm_s, int8_t dir, uint16_t laps, int32_t turn_mrad_s,
                          uint16_t rate_hz);
void traj_start_twist(TrajState* t);
// A streamed twist command: v [mm/s], omega [mrad/s]; restarts the timeout.
void traj_twist_command(TrajState* t, int32_t v_mm_s, int32_t omega_mrad_s);
void traj_stop(TrajState* t);

// The reference for the current tick, then advance time by one tick.
TrajRef traj_step(TrajState* t);
// The same into *r (the app's tick: a returned TrajRef was built in a temporary and copied,
// 21 bytes by a loop, ~150 cycles). r must not point into *t.
void traj_step_to(TrajState* t, TrajRef* r);

// mm (mm/s) -> Q10 (mm * 1024, modulo 2^32), mrad/s -> rad/s Q15 helpers.
int32_t traj_mm_to_q10(int32_t mm);
int32_t traj_mrad_s_to_q15(int32_t mrad_s);

}  // namespace fd
