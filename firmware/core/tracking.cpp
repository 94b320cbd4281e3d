// tracking.cpp: see tracking.h.
#include "tracking.h"

#include "fixed.h"
#include "trig.h"

namespace fd {

namespace {

// A rotated error (Q19: mm Q4 times the Q15 direction) in mm Q4, rounded, the halvings undone,
// saturated at +-32767 (symmetric: its negation is in range).
int16_t rotated(int32_t e_q19, uint8_t scale) {
    const int32_t e = fx_asr(e_q19 + 16384, 15) * (INT32_C(1) << (scale > 15 ? 15 : scale));
    return (int16_t)fx_clampi(e, -32767, 32767);
}

}  // namespace

TrackErr tracking_errors(int32_t x_mm_q10, int32_t y_mm_q10, uint32_t theta_b32, int32_t xr_mm_q10,
                         int32_t yr_mm_q10, uint32_t thetar_b32) {
    // the position difference [mm Q10], halved together until both are within +-2^21 (2 m),
    // the halvings counted in `scale`; then in mm Q4: floor((d + 2^5) / 2^6) =
    // floor((4 d + 2^7) / 2^8), two doublings and a byte shift, within int16
    int32_t dx = (int32_t)((uint32_t)xr_mm_q10 - (uint32_t)x_mm_q10);
    int32_t dy = (int32_t)((uint32_t)yr_mm_q10 - (uint32_t)y_mm_q10);
    const int32_t lim = (INT32_C(1) << 21) - 33;  // (lim + 32) >> 6 = 32767
    uint8_t scale = 0;
    while (dx > lim || dx < -lim || dy > lim || dy < -lim) {
        dx >>= 1;
        dy >>= 1;
        ++scale;
    }
    dx = fx_asr(dx * 4 + 128, 8);
    dy = fx_asr(dy * 4 + 128, 8);
    const SinCos sc = trig_sincos_b16(trig_b32_to_b16(theta_b32));
    // |dx c + dy s| <= |(dx, dy)| |(c, s)| < 2^15.5 2^15: the sum of the two products fits 31 bits
    const int32_t ex = fx_mul16((int16_t)dx, sc.c) + fx_mul16((int16_t)dy, sc.s);
    const int32_t ey = fx_mul16((int16_t)dy, sc.c) - fx_mul16((int16_t)dx, sc.s);
    TrackErr e;
    e.ex_mm_q4 = rotated(ex, scale);
    e.ey_mm_q4 = rotated(ey, scale);
    e.eth_b16 = (int16_t)trig_b32_to_b16(thetar_b32 - theta_b32);
    return e;
}

int32_t tracking_composite_mm_q4(const TrackErr* e, int32_t alpha_mm_per_rad) {
    const int32_t alpha = fx_clampi(alpha_mm_per_rad, 0, 10000);
    // alpha [mm/rad] |e_theta| [rad Q15] = mm Q15 -> Q4; |e_theta| <= pi: the product < 2^31
    const int32_t eth_rad_q15 = fx_abs(trig_b32_to_rad_q15((int32_t)e->eth_b16 * 65536));
    const int32_t ang = fx_asr(fx_mul32x16(eth_rad_q15, (int16_t)alpha) + 1024, 11);
    return (int32_t)trig_hypot(e->ex_mm_q4, e->ey_mm_q4) + ang;
}

}  // namespace fd
