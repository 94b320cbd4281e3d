// tracking.cpp: see tracking.h.
#include "tracking.h"

#include "fixed.h"
#include "trig.h"

namespace fd {

TrackErr tracking_errors(int32_t x_mm_q10, int32_t y_mm_q10, uint32_t theta_b32, int32_t xr_mm_q10,
                         int32_t yr_mm_q10, uint32_t thetar_b32) {
    const int32_t p[3] = {x_mm_q10, y_mm_q10, (int32_t)theta_b32};
    const int32_t pr[3] = {xr_mm_q10, yr_mm_q10, (int32_t)thetar_b32};
    TrackErr e;
    tracking_errors_to(&e, p, pr);
    return e;
}

void tracking_errors_to(TrackErr* out, const int32_t* p, const int32_t* pr) {
    TrackErr& e = *out;
    // Differences clamped to +-1 km (fx_mul_q15 needs |a| < 2^30).
    const int32_t lim = INT32_C(1000000) * 1024;
    const int32_t dx = fx_clampi(pr[0] - p[0], -lim, lim);
    const int32_t dy = fx_clampi(pr[1] - p[1], -lim, lim);
    const SinCos sc = trig_sincos_q15((uint32_t)p[2]);
    const int16_t c = sc.c;
    const int16_t s = sc.s;
    e.ex_mm_q10 = fx_mul_q15(dx, c) + fx_mul_q15(dy, s);
    e.ey_mm_q10 = fx_mul_q15(dy, c) - fx_mul_q15(dx, s);
    e.eth_b32 = (int32_t)((uint32_t)pr[2] - (uint32_t)p[2]);
}

int32_t tracking_composite_mm_q10(const TrackErr* e, int32_t alpha_mm_per_rad) {
    const int32_t alpha = fx_clampi(alpha_mm_per_rad, 0, 10000);
    // alpha [mm/rad] * |e_theta| [rad Q15] = mm Q15 -> Q10
    // 0 <= alpha <= 10000: a 32 x 16 product
    const int32_t ang =
        fx_asr(fx_mul32x16(fx_abs(trig_b32_to_rad_q15(e->eth_b32)), (int16_t)alpha) + 16, 5);
    return (int32_t)trig_hypot(e->ex_mm_q10, e->ey_mm_q10) + ang;
}

}  // namespace fd
