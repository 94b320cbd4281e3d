// odometry.cpp: see odometry.h. Configuration uses 64-bit intermediates (fx_umuldiv, rare); the
// tick does not.
#include "odometry.h"

#include <stddef.h>

#include "fixed.h"
#include "trig.h"

namespace fd {

namespace {

int32_t apply_ppm(int32_t v, int32_t ppm) { return fx_muldiv(v, 1000000 + ppm, 1000000); }

// now - prev (the counters wrap modulo 2^32), limited to +-lim; beyond it a fault.
int16_t clamp_delta(int32_t now, int32_t prev, int16_t lim, uint8_t* fault) {
    const int32_t d = (int32_t)((uint32_t)now - (uint32_t)prev);
    if (d > lim || d < -lim) {
        *fault = 1;
        return d > 0 ? lim : (int16_t)-lim;
    }
    return (int16_t)d;
}

// A wheel's speed [mm/s Q3] from its travel this tick [mm Q20]: mm Q8 a tick (|.| <= 63 mm,
// kOdometryMaxTravelMm: int16) times 8 rate (a 16 x 16 product), Q8 -> Q0, saturated (only the
// rate can take it beyond: 3150 mm/s at 50 Hz).
int16_t wheel_speed_q3(int32_t travel_q20, uint16_t rate_x8) {
    const int16_t t_q8 = fx_asr_to16(travel_q20 + 2048, 12);
    return fx_sat16(fx_asr(fx_mulsu16(t_q8, rate_x8) + 128, 8));
}

}  // namespace

uint8_t odometry_config(OdometryConfig* c, int32_t wheel_diam_um, uint16_t counts_per_rev,
                        int32_t wheelbase_um, int32_t corr_l_ppm, int32_t corr_r_ppm,
                        int32_t corr_b_ppm, uint16_t rate_hz) {
    // rate_hz < 256 (the loop runs at 50 Hz): keeps the tick's speed products small
    if (wheel_diam_um < 1000 || counts_per_rev < 1 || wheelbase_um < 10000 || rate_hz < 1 ||
        rate_hz > 255) {
        return 0;
    }
    if (corr_l_ppm < -500000 || corr_r_ppm < -500000 || corr_b_ppm < -500000) {
        return 0;
    }
    const int32_t dl_um = apply_ppm(wheel_diam_um, corr_l_ppm);
    const int32_t dr_um = apply_ppm(wheel_diam_um, corr_r_ppm);
    const int32_t b_um = apply_ppm(wheelbase_um, corr_b_ppm);
    // travel per count = pi D / cpr [mm] in Q20: D_um * (pi * 2^20) / (1000 cpr); pi*2^20 = 3294199
    // heading per count = (pi D / cpr) / b [rad] = D * 2^31 / (cpr * b) [binary angle]
    // (dl_um, dr_um, b_um > 0: diameters and wheelbase >= 1000 um, corrections >= -50 %)
    // One loop over the four factors (ml, mr, al, ar): each must fit 31 bits and keep the
    // per-tick products inside 31 bits up to kOdometryMinCountsPerTickCap counts; the travels
    // must be >= 1.
    const int32_t lim = INT32_C(0x7FFFFFFF) / kOdometryMinCountsPerTickCap;
    int32_t k[4];
    for (uint8_t i = 0; i < 4; ++i) {
        const uint8_t heading = i >= 2;
        uint8_t ovf;
        k[i] = (int32_t)fx_umuldiv((uint32_t)((i & 1U) ? dr_um : dl_um),
                                   heading ? 0x80000000UL : 3294199U,
                                   heading ? (uint32_t)counts_per_rev : 1000U,
                                   heading ? (uint32_t)b_um : (uint32_t)counts_per_rev, &ovf);
        if (ovf || k[i] > lim || (!heading && k[i] < 1)) {
            return 0;
        }
    }
    // the four factors are the config's first fields, in k's order: one copy loop (four 32-bit
    // stores cost ~50 B more on the AVR)
    static_assert(offsetof(OdometryConfig, mm_q20_per_count_l) == 0 &&
                      offsetof(OdometryConfig, mm_q20_per_count_r) == 4 &&
                      offsetof(OdometryConfig, b32_per_count_l) == 8 &&
                      offsetof(OdometryConfig, b32_per_count_r) == 12,
                  "OdometryConfig starts with the four per-count factors");
    __builtin_memcpy(c, k, sizeof k);
    c->wheelbase_mm_q10 = fx_muldiv(b_um, 1024, 1000);
    c->rate_hz = rate_hz;
    // 2 pi rate 1024 2^12 / 2^20 = 8 pi rate, rounded (<= 6409 for 255 Hz)
    c->omega_k = (uint16_t)((UINT32_C(25736) * rate_hz + 512U) >> 10);
    odometry_set_speed_limit(c, kOdometryDefaultWheelSpeedMmS);
    return 1;
}

void odometry_set_speed_limit(OdometryConfig* c, uint16_t wheel_speed_max_mm_s) {
    // counts a tick at speed v = v / rate / (mm per count) = 2 v 2^20 / (rate mm_q20) for twice
    // v, with the smaller wheel's travel per count (it counts faster); rounded half up, + 2.
    const int32_t mm_q20 = c->mm_q20_per_count_l < c->mm_q20_per_count_r ? c->mm_q20_per_count_l
                                                                          : c->mm_q20_per_count_r;
    uint8_t ovf;
    const uint32_t n = fx_umuldiv(2U * (uint32_t)wheel_speed_max_mm_s, UINT32_C(1) << 20,
                                  c->rate_hz, (uint32_t)mm_q20, &ovf);
    // saturate where a delta times the largest per-count factor would leave 31 bits (the
    // factors are positive except the heading ones, whose magnitude counts), and at int16
    const int32_t k[4] = {c->mm_q20_per_count_l, c->mm_q20_per_count_r, c->b32_per_count_l,
                          c->b32_per_count_r};
    int32_t k_max = 1;
    for (uint8_t i = 0; i < 4; ++i) {
        const int32_t a = fx_abs(k[i]);
        if (a > k_max) k_max = a;
    }
    uint32_t cap = (uint32_t)(INT32_C(0x7FFFFFFF) / k_max);
    if (cap > 32767U) cap = 32767U;
    // and where a wheel's travel would pass kOdometryMaxTravelMm a tick (the 16-bit travel and
    // speed formats of odometry_update; 3.15 m/s at 50 Hz), with the larger wheel's travel per
    // count, at least 2
    const int32_t mm_q20_max = c->mm_q20_per_count_l > c->mm_q20_per_count_r
                                   ? c->mm_q20_per_count_l
                                   : c->mm_q20_per_count_r;
    uint32_t travel_cap = (uint32_t)((kOdometryMaxTravelMm << 20) / mm_q20_max);
    if (travel_cap < 2U) travel_cap = 2U;
    if (cap > travel_cap) cap = travel_cap;
    c->max_counts_per_tick = (int16_t)((ovf || n + 2U > cap) ? cap : n + 2U);
}

void odometry_reset(OdometryState* s) {
    fx_zero(s, sizeof *s);  // pose, previous counts, speeds, has_prev and fault: all 0
}

void odometry_set_pose(OdometryState* s, int32_t x_mm_q10, int32_t y_mm_q10, uint32_t theta_b32) {
    s->x_mm_q10 = x_mm_q10;
    s->y_mm_q10 = y_mm_q10;
    s->theta_b32 = theta_b32;
}

void odometry_update(OdometryState* s, const OdometryConfig* c, int32_t enc_l, int32_t enc_r) {
    if (!s->has_prev) {
        s->enc_prev_l = enc_l;
        s->enc_prev_r = enc_r;
        s->has_prev = 1;
        return;
    }
    const int16_t lim = c->max_counts_per_tick;
    const int16_t dl = clamp_delta(enc_l, s->enc_prev_l, lim, &s->fault);
    const int16_t dr = clamp_delta(enc_r, s->enc_prev_r, lim, &s->fault);
    s->enc_prev_l = enc_l;
    s->enc_prev_r = enc_r;
    s->d_l_counts = dl;
    s->d_r_counts = dr;

    // |dl|, |dr| <= max_counts_per_tick and each factor <= 2^31 / that cap (odometry_config):
    // the travels [mm Q20] fit 31 bits
    const int32_t sl_q20 = c->mm_q20_per_count_l * dl;
    const int32_t sr_q20 = c->mm_q20_per_count_r * dr;
    s->v_l_mm_s_q3 = wheel_speed_q3(sl_q20, (uint16_t)(c->rate_hz * 8U));
    s->v_r_mm_s_q3 = wheel_speed_q3(sr_q20, (uint16_t)(c->rate_hz * 8U));
    // the heading change as a binary angle (modulo 2^32: the products may wrap, the angle too)
    const uint32_t dth = (uint32_t)c->b32_per_count_r * (uint32_t)(int32_t)dr -
                         (uint32_t)c->b32_per_count_l * (uint32_t)(int32_t)dl;
    // body rate: the change in 2^-20 turns (saturated at 2^15, ~10 rad/s at 50 Hz) times omega_k
    const int16_t dth_b20 = fx_sat16(fx_asr((int32_t)dth + 2048, 12));
    s->omega_rad_s_q10 = fx_sat16(fx_asr(fx_mulsu16(dth_b20, c->omega_k) + 2048, 12));

    // the travel along the mid-point heading (second-order exact for a constant turn rate)
    const int32_t half = (int32_t)dth >> 1;
    const SinCos sc = trig_sincos_b16(trig_b32_to_b16(s->theta_b32 + (uint32_t)half));
    int16_t cx = sc.c;
    int16_t cy = sc.s;
    // For a fast turn the chord is shorter than the arc by sinc(h), h = dtheta / 2: below
    // |h| = 181 / 2^15 rad (0.3 degrees) sinc rounds to 1 in Q15, and the test is on half itself
    // (|h| > 181 iff half >= 925 2^12 or half < -924 2^12), so the common tick skips it.
    if (half >= INT32_C(925) * 4096 || half < INT32_C(-924) * 4096) {
        // sinc(h) = sin(h)/h ~ 1 - h^2/6 + h^4/120 (error < 2e-4 at |h| = 1 rad)
        const int32_t r = trig_b32_to_rad_q15(half);
        const uint16_t ah = (uint16_t)fx_clampi(fx_abs(r), 0, 32768);
        // |h| <= 2^15: h2, h4 <= 2^15 and 27307 <= sinc <= 32768, exact 16 x 16 products
        const uint16_t h2 = (uint16_t)fx_lsr(fx_mulu16(ah, ah), 15);
        const uint16_t h4 = (uint16_t)fx_lsr(fx_mulu16(h2, h2), 15);
        const int32_t sinc = 32768 - (int32_t)fx_lsr(fx_mulu16(h2, 5461) + 16384U, 15) +
                             (int32_t)fx_lsr(fx_mulu16(h4, 273) + 16384U, 15);
        cx = (int16_t)fx_asr(fx_mulsu16(sc.c, (uint16_t)sinc) + 16384, 15);
        cy = (int16_t)fx_asr(fx_mulsu16(sc.s, (uint16_t)sinc) + 16384, 15);
    }
    // the mean travel in mm Q9 (|.| <= kOdometryMaxTravelMm < 64 mm: max_counts_per_tick),
    // times the Q15 direction: Q24 -> the pose's Q10
    const int16_t s_q9 = fx_sat16(fx_asr(sl_q20 + sr_q20 + 2048, 12));
    s->x_mm_q10 += fx_asr(fx_mul16(s_q9, cx) + 8192, 14);
    s->y_mm_q10 += fx_asr(fx_mul16(s_q9, cy) + 8192, 14);
    s->theta_b32 += dth;
}

// The ring holds whole millimetres modulo 2^16 (as the fixes' int16 positions: differences are
// taken modulo 2^16, exact for poses within 32 m of each other) and the top half of the binary
// angle.
static int16_t mm_of_q10(int32_t mm_q10) {
    return (int16_t)(uint16_t)(((uint32_t)mm_q10 + 512U) >> 10);  // rounded, modulo 2^16
}

void pose_ring_push(PoseFusion* f, const OdometryState* s) {
    uint8_t h = (uint8_t)(f->head + 1U);
    if (h >= kPoseRingLen) h = 0;
    f->head = h;
    PosePast* e = &f->ring[h];
    e->x_mm = mm_of_q10(s->x_mm_q10);
    e->y_mm = mm_of_q10(s->y_mm_q10);
    e->th_b16 = (int16_t)(uint16_t)(s->theta_b32 >> 16);
}

static int16_t le16(const uint8_t* b) { return (int16_t)(uint16_t)(b[0] | (uint16_t)(b[1] << 8)); }

// fix - past modulo 2^16; true when within the gate (gate 0: no gate)
static bool pose_diff(int16_t fix, int16_t past, uint16_t gate, int16_t* d) {
    *d = (int16_t)(uint16_t)((uint16_t)fix - (uint16_t)past);
    const uint16_t ad = *d < 0 ? (uint16_t)(0U - (uint16_t)*d) : (uint16_t)*d;
    return gate == 0 || ad <= gate;
}

uint8_t pose_fix_fuse(PoseFusion* f, OdometryState* s, const uint8_t* fix, uint8_t lag,
                      uint16_t gain_q15, uint16_t gate_mm) {
    if (gain_q15 == 0) return kPoseIgnored;
    uint8_t i = (uint8_t)(f->head + kPoseRingLen - lag);  // lag < kPoseRingLen (the caller)
    if (i >= kPoseRingLen) i = (uint8_t)(i - kPoseRingLen);
    const PosePast* past = &f->ring[i];
    const uint16_t gate_th = gate_mm == 0 ? 0 : (uint16_t)kPoseGateHeadingB16;
    int16_t dx, dy, dth;
    if (!pose_diff(le16(fix), past->x_mm, gate_mm, &dx) ||
        !pose_diff(le16(fix + 2), past->y_mm, gate_mm, &dy) ||
        !pose_diff(le16(fix + 4), past->th_b16, gate_th, &dth)) {
        ++f->rejects;
        return kPoseRejected;
    }
    // the correction g d (|g d| <= 2^30): mm Q15 -> the pose's Q10 (>> 5), heading b16 Q15 ->
    // b32 (<< 1); the ring's entries move by g d rounded to their unit
    const int32_t gx = fx_mulsu16(dx, gain_q15);
    const int32_t gy = fx_mulsu16(dy, gain_q15);
    const int32_t gth = fx_mulsu16(dth, gain_q15);
    s->x_mm_q10 += gx >> 5;
    s->y_mm_q10 += gy >> 5;
    s->theta_b32 += (uint32_t)gth << 1;
    const int16_t cx = (int16_t)fx_asr(gx + 16384, 15);
    const int16_t cy = (int16_t)fx_asr(gy + 16384, 15);
    const int16_t cth = (int16_t)fx_asr(gth + 16384, 15);
    for (uint8_t n = 0; n < kPoseRingLen; ++n) {
        PosePast* e = &f->ring[n];
        e->x_mm = (int16_t)(e->x_mm + cx);
        e->y_mm = (int16_t)(e->y_mm + cy);
        e->th_b16 = (int16_t)(e->th_b16 + cth);
    }
    ++f->fixes;
    return kPoseFused;
}

}  // namespace fd
