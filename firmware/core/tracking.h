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
    int16_t ex_mm_q4;  // mm Q4, +-2047 mm (saturated: a larger error keeps its sign)
    int16_t ey_mm_q4;
    int16_t eth_b16;   // binary angle, 2^16 = one turn (+-2^15 = +-pi)
};

// The errors of the pose (x, y [mm Q10], theta [b32]) against the reference (xr, yr, thetar).
// Beyond +-2047 mm the difference vector is scaled down before the rotation (its direction
// kept) and the rotated errors saturate at +-2047 mm.
TrackErr tracking_errors(int32_t x_mm_q10, int32_t y_mm_q10, uint32_t theta_b32, int32_t xr_mm_q10,
                         int32_t yr_mm_q10, uint32_t thetar_b32);

// The paper's composite error E = sqrt(e_x^2 + e_y^2) + alpha |e_theta| [mm Q4] of e, alpha in
// mm per rad (clamped to [0, 10000]). Only telemetry reports it: computed when a frame is filled,
// not in the control path (the square root is ~500 cycles).
int32_t tracking_composite_mm_q4(const TrackErr* e, int32_t alpha_mm_per_rad);

}  // namespace fd
