// trajectory.cpp: see trajectory.h. Starting a trajectory uses 64-bit divisions (rare); the
// per-tick path is 32-bit.
//
// noclone on the functions that read and write many TrajState fields: the firmware has one
// TrajState, at a link-time address, and without it gcc specialises each such function for that
// address (a ".constprop" clone) and reaches every field by its absolute address (lds/sts, 4 B
// a byte) instead of through the pointer (ldd/std, 2 B). -680 B of flash on the AVR; the host
// build is unaffected.
#include "trajectory.h"

#include <stddef.h>

#include "fixed.h"
#include "trig.h"

namespace fd {

namespace {

constexpr uint32_t kB32PerRad = 683565276UL;  // 2^32 / (2 pi)

__attribute__((noinline, noclone)) void set_origin(TrajState* t, const TrajPose* o) {
    t->x0_mm_q10 = o->x_mm_q10;
    t->y0_mm_q10 = o->y_mm_q10;
    t->theta0_b32 = o->theta_b32;
    // once per start, not per tick; exact (1.0 = 32768), so that a line along an axis ends
    // where it should
    t->cos0_q15 = trig_cos_q15(o->theta_b32);
    t->sin0_q15 = trig_sin_q15(o->theta_b32);
}

// a q / 2^15 rounded for q in [-32768, 32768] (an exact cosine or sine): 1.0 is a itself. Out of
// line: four callers, two of them per tick on a line (+10 cycles there, -66 B).
__attribute__((noinline)) int32_t mul_q15_one(int32_t a, int32_t q) {
    return q > 32767 ? a : fx_mul_q15(a, (int16_t)q);
}

// One more lap (circle, eight, square) driven: done after `laps` of them (0 = endless).
void lap_done(TrajState* t) {
    if (t->laps != 0 && ++t->laps_done >= t->laps) {
        t->done = 1;
    }
}

// The centre of the circle the reference drives: origin + dir R (-sin theta0, cos theta0)
// (at the start, and when an eight changes direction; never per tick).
__attribute__((noinline, noclone)) void set_centre(TrajState* t) {
    int32_t rs = mul_q15_one(t->radius_mm_q10, t->sin0_q15);
    int32_t rc = mul_q15_one(t->radius_mm_q10, t->cos0_q15);
    if (t->dir < 0) {
        rs = -rs;
        rc = -rc;
    }
    t->cx_mm_q10 = t->x0_mm_q10 - rs;
    t->cy_mm_q10 = t->y0_mm_q10 + rc;
}

// v moved toward target by at most step (> 0: traj_config_twist makes the ramp limits >= 1).
// The values are within +-2^27 (twist commands are clamped): target - v does not overflow.
int32_t toward(int32_t v, int32_t target, int32_t step) {
    return v + fx_clamp(target - v, -step, step);
}

uint8_t start_round(TrajState* t, uint8_t kind, const TrajPose* origin, int32_t radius_mm,
                    int32_t speed_mm_s, int8_t dir, uint16_t laps, uint16_t rate_hz) {
    if (radius_mm <= 0 || radius_mm > 1000000 || speed_mm_s <= 0 || speed_mm_s > 100000 ||
        rate_hz == 0) {
        return 0;
    }
    traj_reset(t);
    t->kind = kind;
    t->dir = dir >= 0 ? 1 : -1;
    set_origin(t, origin);
    t->radius_mm_q10 = traj_mm_to_q10(radius_mm);
    set_centre(t);
    t->v_mm_s_q10 = traj_mm_to_q10(speed_mm_s);
    t->omega_rad_s_q15 = fx_muldiv(speed_mm_s, 32768, radius_mm);
    // speed, radius > 0 (checked above); the quotient modulo 2^32 (a binary angle per tick)
    t->dphase_b32 = fx_umuldiv((uint32_t)speed_mm_s, kB32PerRad, (uint32_t)radius_mm, rate_hz, nullptr);
    t->laps = laps;
    return 1;
}

}  // namespace

// Out of line (as traj_mrad_s_to_q15): a 32-bit * 1024 is a 10-step shift loop on the AVR.
int32_t traj_mm_to_q10(int32_t mm) { return (int32_t)((uint32_t)mm << 10); }

__attribute__((noinline)) int32_t traj_mrad_s_to_q15(int32_t mrad_s) {
    // rad/s Q15 = mrad/s * 32768 / 1000, rounded half away from zero (symmetric): the value of
    // the former mrad_s * 32 + (mrad_s * 768 + 500) / 1000 (for |mrad_s| < 2^31 / 768, where that
    // did not overflow), through the shared fx_muldiv instead of its own code (-120 B on the AVR;
    // configuration and TWIST commands only). Out of line: each inlined call loads the two
    // constant arguments (-36 B for three callers).
    return fx_muldiv(mrad_s, 32768, 1000);
}

// The twist configuration (timeout, ramp limits) is the struct's tail and survives a reset:
// everything before it to 0 in one fx_zero call (the former copy-out, zero-all, copy-back cost
// ~60 B more on the AVR).
static_assert(offsetof(TrajState, tw_dw_max) + sizeof(int32_t) == sizeof(TrajState) &&
                  offsetof(TrajState, tw_dw_max) == offsetof(TrajState, tw_dv_max) + 4 &&
                  offsetof(TrajState, tw_dv_max) ==
                      (offsetof(TrajState, tw_timeout_ticks) + 2 + alignof(int32_t) - 1) /
                          alignof(int32_t) * alignof(int32_t),
              "tw_timeout_ticks, tw_dv_max, tw_dw_max are TrajState's last members");
static_assert(kTrajNone == 0, "a zeroed kind is kTrajNone");

void traj_reset(TrajState* t) {
    fx_zero(t, offsetof(TrajState, tw_timeout_ticks));  // kind = kTrajNone
    t->dir = 1;
}

void traj_config_twist(TrajState* t, uint16_t timeout_ms, int32_t accel_mm_s2,
                       int32_t ang_accel_mrad_s2, uint16_t rate_hz) {
    if (rate_hz == 0) {
        rate_hz = 1;
    }
    t->tw_timeout_ticks = (uint16_t)(((uint32_t)timeout_ms * rate_hz + 999U) / 1000U);
    // at least 1 per tick, clamped before the store (not stored, reloaded and stored again)
    const int32_t dv = fx_muldiv(accel_mm_s2, 1024, rate_hz);
    const int32_t dw = fx_muldiv(traj_mrad_s_to_q15(ang_accel_mrad_s2), 1, rate_hz);
    t->tw_dv_max = dv < 1 ? 1 : dv;
    t->tw_dw_max = dw < 1 ? 1 : dw;
}

__attribute__((noclone)) void traj_start_line(TrajState* t, const TrajPose* origin,
                                              int32_t speed_mm_s, int32_t length_mm,
                                              uint16_t rate_hz) {
    traj_reset(t);
    if (rate_hz == 0) {
        rate_hz = 1;
    }
    t->kind = kTrajLine;
    set_origin(t, origin);
    t->v_mm_s_q10 = traj_mm_to_q10(fx_clamp(speed_mm_s, -100000, 100000));
    // per tick: v * 1024 / rate = whole + frac / 65536 (frac of the Q10 unit), the whole part
    // rounded down: the quotient and remainder of one division (libgcc returns both), the
    // remainder (the sign of v) made non-negative
    int32_t q = t->v_mm_s_q10 / (int32_t)rate_hz;
    int32_t rem = t->v_mm_s_q10 % (int32_t)rate_hz;
    if (rem < 0) {
        q -= 1;
        rem += (int32_t)rate_hz;
    }
    t->ds_mm_q10 = q;
    t->ds_frac_q16 = (uint16_t)(((uint32_t)rem << 16) / rate_hz);
    t->length_mm_q10 = length_mm > 0 ? traj_mm_to_q10(fx_clamp(length_mm, 0, 2000000)) : 0;
}

uint8_t traj_start_circle(TrajState* t, const TrajPose* origin, int32_t radius_mm,
                          int32_t speed_mm_s, int8_t dir, uint16_t laps, uint16_t rate_hz) {
    return start_round(t, kTrajCircle, origin, radius_mm, speed_mm_s, dir, laps, rate_hz);
}

uint8_t traj_start_eight(TrajState* t, const TrajPose* origin, int32_t radius_mm,
                         int32_t speed_mm_s, uint16_t laps, uint16_t rate_hz) {
    // the same set-up as a CCW circle (one copy of the code in flash), then the kind
    if (!traj_start_circle(t, origin, radius_mm, speed_mm_s, 1, laps, rate_hz)) {
        return 0;
    }
    t->kind = kTrajEight;
    return 1;
}

uint8_t traj_start_square(TrajState* t, const TrajPose* origin, int32_t side_mm,
                          int32_t speed_mm_s, int8_t dir, uint16_t laps, int32_t turn_mrad_s,
                          uint16_t rate_hz) {
    if (side_mm <= 0 || speed_mm_s <= 0 || turn_mrad_s <= 0 || rate_hz == 0) {
        return 0;
    }
    // The first side is a line from the origin; traj_start_line resets the state.
    traj_start_line(t, origin, speed_mm_s, side_mm, rate_hz);
    t->kind = kTrajSquare;
    t->dir = dir >= 0 ? 1 : -1;
    t->laps = laps;
    const int32_t turn = fx_clamp(turn_mrad_s, 1, 60000);
    const int32_t w_q15 = traj_mrad_s_to_q15(turn);
    t->turn_rad_s_q15 = t->dir > 0 ? w_q15 : -w_q15;
    // the turn's binary angle per tick: w [rad/s] * 2^32 / (2 pi) / rate
    t->dphase_b32 = fx_umuldiv((uint32_t)turn, kB32PerRad / 1000U, 1U, rate_hz, nullptr);
    return 1;
}

namespace {

// The square at a corner: the reference stays at the corner (the end of the side, placed by
// traj_step_to) and turns in place by a quarter turn at turn_rad_s_q15; then the next side
// starts from the corner with the new heading (set_origin). Out of line: called once a tick
// only while turning.
constexpr uint32_t kQuarterB32 = 0x40000000UL;

__attribute__((noinline, noclone)) void square_corner(TrajState* t, TrajRef* r) {
    const uint32_t turned = t->phase_b32 + t->dphase_b32;
    if (turned < kQuarterB32) {
        r->omega_rad_s_q15 = t->turn_rad_s_q15;
        r->theta_b32 = t->dir > 0 ? t->theta0_b32 + t->phase_b32 : t->theta0_b32 - t->phase_b32;
        t->phase_b32 = turned;
        return;
    }
    const uint32_t th = t->dir > 0 ? t->theta0_b32 + kQuarterB32 : t->theta0_b32 - kQuarterB32;
    r->theta_b32 = th;
    const TrajPose corner = {r->x_mm_q10, r->y_mm_q10, th};
    set_origin(t, &corner);
    t->turning = 0;
    t->phase_b32 = 0;
    t->s_mm_q10 = 0;
    t->s_frac_q16 = 0;
    if (++t->side == 4) {
        t->side = 0;
        lap_done(t);
    }
}

}  // namespace

void traj_start_twist(TrajState* t) {
    traj_reset(t);
    t->kind = kTrajTwist;
}

void traj_twist_command(TrajState* t, int32_t v_mm_s, int32_t omega_mrad_s) {
    if (t->kind != kTrajTwist) {
        traj_start_twist(t);
    }
    // fx_clampi: inlined into the app's TWIST, whose 16-bit values always lie within the bounds,
    // the clamps fold away
    t->tw_v_target = traj_mm_to_q10(fx_clampi(v_mm_s, -100000, 100000));
    t->tw_w_target = traj_mrad_s_to_q15(fx_clampi(omega_mrad_s, -60000, 60000));
    t->tw_age_ticks = 0;
}

void traj_stop(TrajState* t) { traj_reset(t); }

TrajRef traj_step(TrajState* t) {
    TrajRef r;
    traj_step_to(t, &r);
    return r;
}

__attribute__((noinline, noclone)) void traj_step_to(TrajState* t, TrajRef* out) {
    TrajRef& r = *out;
    r.v_mm_s_q10 = 0;  // x, y, theta: set with the pose, 0 without one (below)
    r.omega_rad_s_q15 = 0;
    r.has_pose = 0;
    t->timed_out = 0;
    int32_t lx = 0;  // line, square: the distance along the side
    switch (t->kind) {
        case kTrajLine:
        case kTrajSquare: {  // a square's side is the line from its corner
            if (t->turning) {  // at the corner: the end of the side, turned below (after place)
                lx = t->length_mm_q10;
                r.has_pose = 1;
                break;
            }
            lx = t->s_mm_q10;
            r.theta_b32 = t->theta0_b32;
            r.has_pose = 1;
            if (!t->done) {
                r.v_mm_s_q10 = t->v_mm_s_q10;
                const uint32_t f = (uint32_t)t->s_frac_q16 + t->ds_frac_q16;
                t->s_frac_q16 = (uint16_t)f;
                t->s_mm_q10 += t->ds_mm_q10 + (int32_t)(f >> 16);
                if (t->length_mm_q10 > 0 && fx_abs(t->s_mm_q10) >= t->length_mm_q10) {
                    t->s_mm_q10 = t->s_mm_q10 < 0 ? -t->length_mm_q10 : t->length_mm_q10;
                    if (t->kind == kTrajSquare) {
                        t->turning = 1;  // the side's end: the corner comes next
                    } else {
                        t->done = 1;
                    }
                }
            }
            break;
        }
        case kTrajCircle:
        case kTrajEight: {
            // the point on the circle at the reference heading: centre + dir R (sin, -cos)
            r.theta_b32 = t->dir > 0 ? t->theta0_b32 + t->phase_b32 : t->theta0_b32 - t->phase_b32;
            const SinCos sc = trig_sincos_q15(r.theta_b32);
            int32_t rs = fx_mul_q15(t->radius_mm_q10, sc.s);  // |R| < 2^30
            int32_t rc = fx_mul_q15(t->radius_mm_q10, sc.c);
            if (t->dir < 0) {
                rs = -rs;
                rc = -rc;
            }
            r.x_mm_q10 = t->cx_mm_q10 + rs;
            r.y_mm_q10 = t->cy_mm_q10 - rc;
            r.has_pose = 1;
            if (!t->done) {
                r.v_mm_s_q10 = t->v_mm_s_q10;
                r.omega_rad_s_q15 = t->dir > 0 ? t->omega_rad_s_q15 : -t->omega_rad_s_q15;
                const uint32_t next = t->phase_b32 + t->dphase_b32;
                if (next < t->phase_b32) {  // completed a lap (phase wrapped)
                    if (t->kind == kTrajEight) {
                        t->dir = (int8_t)-t->dir;
                        set_centre(t);  // the other circle, tangent at the origin
                        if (t->dir > 0) {  // back on the first circle: a whole eight
                            lap_done(t);
                        }
                    } else {
                        lap_done(t);
                    }
                    if (t->done) {
                        t->phase_b32 = 0;
                        break;
                    }
                }
                t->phase_b32 = next;
            }
            break;
        }
        case kTrajTwist: {
            if (t->tw_age_ticks < 0xFFFFU) {
                ++t->tw_age_ticks;
            }
            if (t->tw_timeout_ticks != 0 && t->tw_age_ticks == t->tw_timeout_ticks) {
                t->tw_v_target = 0;
                t->tw_w_target = 0;
                t->timed_out = 1;
            }
            t->tw_v = toward(t->tw_v, t->tw_v_target, t->tw_dv_max);
            t->tw_w = toward(t->tw_w, t->tw_w_target, t->tw_dw_max);
            r.v_mm_s_q10 = t->tw_v;
            r.omega_rad_s_q15 = t->tw_w;
            break;
        }
        default:
            break;
    }
    if (t->kind == kTrajLine || t->kind == kTrajSquare) {
        // origin + lx (cos theta0, sin theta0), exact for an axis-aligned line
        r.x_mm_q10 = t->x0_mm_q10 + mul_q15_one(lx, t->cos0_q15);
        r.y_mm_q10 = t->y0_mm_q10 + mul_q15_one(lx, t->sin0_q15);
        if (t->kind == kTrajSquare && t->turning) {
            square_corner(t, &r);
        }
    } else if (!r.has_pose) {
        r.x_mm_q10 = 0;
        r.y_mm_q10 = 0;
        r.theta_b32 = 0;
    }
    ++t->ticks;
}

}  // namespace fd
