// odometry.h: pose from encoder counts by exact arc integration (the paper's ICC equations 9-13).
//
// Per tick, with wheel travels s_L, s_R and wheelbase b: s = (s_L + s_R)/2, dtheta = (s_R - s_L)/b.
// Rotating about the ICC (eq. 11) moves the robot along the chord of the arc:
//   x += s * sinc(dtheta/2) * cos(theta + dtheta/2),  y += s * sinc(dtheta/2) * sin(theta + dtheta/2)
// which is eq. 11 rewritten without R (exact for any R, including straight lines, R = inf).
// Distances per count and heading per count are precomputed per wheel from the wheel diameter,
// the encoder resolution, the wheelbase and the calibration factors (UMBmark-style, in ppm).
#pragma once
#include <stdint.h>

namespace fd {

// The encoder-rate fault: a count delta per tick beyond max_counts_per_tick is a fault. The limit
// is derived from the wheel's speed limit (odometry_set_speed_limit): twice the counts a wheel at
// that speed gives in one tick, plus 2 for quantisation; odometry_config sets it for
// kOdometryDefaultWheelSpeedMmS. It saturates where the per-tick products (count delta times a
// per-count factor) would leave 31 bits, which is never below kOdometryMinCountsPerTickCap, and
// where a wheel would travel more than kOdometryMaxTravelMm in a tick.
constexpr uint16_t kOdometryDefaultWheelSpeedMmS = 2000;
constexpr int32_t kOdometryMinCountsPerTickCap = 128;
// The most a wheel may travel in a tick, mm (3.15 m/s at 50 Hz): max_counts_per_tick never
// allows more, so the tick's travels (mm Q9) and speeds (mm/s Q3) fit 16 bits.
constexpr int32_t kOdometryMaxTravelMm = 63;

struct OdometryConfig {
    int32_t mm_q20_per_count_l;  // wheel travel per count, mm Q20
    int32_t mm_q20_per_count_r;
    int32_t b32_per_count_l;  // heading change per count of one wheel, binary angle
    int32_t b32_per_count_r;
    int32_t wheelbase_mm_q10;  // effective wheelbase
    uint16_t rate_hz;
    uint16_t omega_k;  // body rate [rad/s Q10] per heading change [2^-20 turn per tick], Q12
    int16_t max_counts_per_tick;  // encoder-rate fault limit [counts], 2..32767
};

struct OdometryState {
    int32_t x_mm_q10;
    int32_t y_mm_q10;
    uint32_t theta_b32;
    int32_t enc_prev_l;
    int32_t enc_prev_r;
    // last tick (measurements for the controllers)
    int16_t v_l_mm_s_q3;  // wheel speeds, mm/s Q3 (+-4095 mm/s, saturated)
    int16_t v_r_mm_s_q3;
    int16_t omega_rad_s_q10;  // body rate, rad/s Q10 (+-32 rad/s, saturated)
    uint8_t has_prev;
    uint8_t fault;  // a count delta exceeded max_counts_per_tick (sticky until reset)
    int16_t d_l_counts;  // the last tick's count deltas (after the fault clamp)
    int16_t d_r_counts;
};

// Geometry: wheel diameter [um], encoder counts per wheel revolution, wheelbase [um], and
// correction factors in ppm (0 = nominal; e.g. +1000 = +0.1 %) for each wheel diameter and the
// wheelbase, and the update rate [Hz, 1..255]. Returns 0
// when the geometry or the rate is unusable (the config is left unchanged).
uint8_t odometry_config(OdometryConfig* c, int32_t wheel_diam_um, uint16_t counts_per_rev,
                        int32_t wheelbase_um, int32_t corr_l_ppm, int32_t corr_r_ppm,
                        int32_t corr_b_ppm, uint16_t rate_hz);

// The encoder-rate fault limit from the fastest a wheel may go [mm/s] (see above).
void odometry_set_speed_limit(OdometryConfig* c, uint16_t wheel_speed_max_mm_s);

void odometry_reset(OdometryState* s);
void odometry_set_pose(OdometryState* s, int32_t x_mm_q10, int32_t y_mm_q10, uint32_t theta_b32);

// One tick from the cumulative encoder counts (any int32; wrap-around is handled). The first call
// only latches the counts.
void odometry_update(OdometryState* s, const OdometryConfig* c, int32_t enc_l, int32_t enc_r);

// ---- External pose fixes (POSE_FIX), latency-compensated ------------------------------------
// A ring of the poses of the last kPoseRingLen ticks (mm and a 16-bit binary angle: 6 B each).
// A fix measured `lag` ticks before the newest entry is compared with that entry; the present
// pose moves by gain times the difference (position and heading: the correction measured at the
// fix's time, applied now), and every entry of the ring moves by the same amount, so that the
// next fix is not compared with poses from before this correction (which would count it twice
// when the sensor's latency exceeds its period). The heading correction does not rotate the
// path travelled since the fix (second order: latency x speed x heading correction, < 1 mm for
// 0.1 s at 0.5 m/s and 1 deg).
// FD_POSE_RING_LEN (2..12, 12 by default) trades history for RAM: 6 B a tick; POSE_FIX.age_ms
// must then stay below 20 ms times it (older fixes are NACKed).
#ifndef FD_POSE_RING_LEN
#define FD_POSE_RING_LEN 12
#endif
constexpr uint8_t kPoseRingLen = FD_POSE_RING_LEN;
static_assert(kPoseRingLen >= 2 && kPoseRingLen <= 12,
              "FD_POSE_RING_LEN: 2..12 (POSE_FIX.age_ms <= 239, the lag product's range)");
// Heading gate: a fix whose heading differs by more than 0.5 rad (in pi/32768 rad) is an outlier.
constexpr int16_t kPoseGateHeadingB16 = 5215;

struct PosePast {
    int16_t x_mm;  // whole mm modulo 2^16 (differences taken modulo 2^16)
    int16_t y_mm;
    int16_t th_b16;  // theta_b32 >> 16
};

struct PoseFusion {
    PosePast ring[kPoseRingLen];
    uint8_t head;     // index of the newest entry
    uint8_t fixes;    // fused, modulo 256
    uint8_t rejects;  // refused by the gate, modulo 256
};

// The pose after odometry_update into the ring (every tick).
void pose_ring_push(PoseFusion* f, const OdometryState* s);

enum PoseFixResult : uint8_t { kPoseFused = 0, kPoseRejected = 1, kPoseIgnored = 2 };

// Fuse a fix: fix[0..5] = x, y [mm], heading [pi/32768 rad] as little-endian int16 (POSE_FIX's
// first three fields, as they came), measured lag ticks before the
// newest ring entry (lag < kPoseRingLen): gain_q15 in [0, 32768] (0: ignored), gate_mm 0 = no
// gate (else a fix with |dx| or |dy| > gate_mm, or |dtheta| > kPoseGateHeadingB16, is rejected
// and counted).
uint8_t pose_fix_fuse(PoseFusion* f, OdometryState* s, const uint8_t* fix, uint8_t lag,
                      uint16_t gain_q15, uint16_t gate_mm);

}  // namespace fd
