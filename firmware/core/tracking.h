// tracking.h: robot-frame tracking errors and the paper's composite error.
//   e_x = cos(theta) dx + sin(theta) dy      (along-track, + when the reference is ahead)
//   e_y = -sin(theta) dx + cos(theta) dy     (cross-track, + when the path is to the left)
//   e_theta = wrap(theta_r - theta)
//   E = sqrt(e_x^2 + e_y^2) + alpha |e_theta|
// with (dx, dy) = reference position - odometry position.
#pragma once
#include <stdint.h>

namespace fd {

struct TrackErr {
    int32_t ex_mm_q10;
    int32_t ey_mm_q10;
    int32_t eth_b32;       // signed binary angle (+-2^31 = +-pi); in radians for telemetry only
};

// alpha in mm per rad. (The composite E is not part of it: tracking_composite_mm_q10.)
TrackErr tracking_errors(int32_t x_mm_q10, int32_t y_mm_q10, uint32_t theta_b32, int32_t xr_mm_q10,
                         int32_t yr_mm_q10, uint32_t thetar_b32);
// The same into *e (not overlapping the inputs), from the poses (x, y, theta) at p[0..2] and
// pr[0..2] and *alpha: each value read where it is used (the controller's tick: arguments loaded
// up front were held across the calls, spilled to its frame).
void tracking_errors_to(TrackErr* e, const int32_t* p, const int32_t* pr);
// The paper's composite error E = sqrt(e_x^2 + e_y^2) + alpha |e_theta| [mm Q10] of e, alpha in
// mm per rad (clamped to [0, 10000]). Only telemetry reports it: computed when a frame is filled,
// not in the control path (the square root is ~500 cycles).
int32_t tracking_composite_mm_q10(const TrackErr* e, int32_t alpha_mm_per_rad);

}  // namespace fd
