// trig.cpp: integer sin/cos (quarter-wave table + linear interpolation), atan2 (CORDIC), sqrt.
#include "trig.h"

#include "fd_pgm.h"
#include "fixed.h"

// kSinQ15[i] = round(32768 * sin(i * (pi/2) / 128)), i = 0..128 (python3: see docs/control-law.md).
// Increasing, and consecutive entries differ by 2 ... 402 (< 2^9): the interpolation's
// difference fits 9 bits. Entry 129 (32768 again) is a pad that trig_sin_q15 never reads.
extern "C" {
extern const uint16_t fd_sin_q15_tab[130];
__attribute__((used)) const uint16_t fd_sin_q15_tab[130] FD_PROGMEM = {
    0, 402, 804, 1206, 1608, 2009, 2411, 2811, 3212, 3612, 4011, 4410,
    4808, 5205, 5602, 5998, 6393, 6787, 7180, 7571, 7962, 8351, 8740, 9127,
    9512, 9896, 10279, 10660, 11039, 11417, 11793, 12167, 12540, 12910, 13279, 13646,
    14010, 14373, 14733, 15091, 15447, 15800, 16151, 16500, 16846, 17190, 17531, 17869,
    18205, 18538, 18868, 19195, 19520, 19841, 20160, 20475, 20788, 21097, 21403, 21706,
    22006, 22302, 22595, 22884, 23170, 23453, 23732, 24008, 24279, 24548, 24812, 25073,
    25330, 25583, 25833, 26078, 26320, 26557, 26791, 27020, 27246, 27467, 27684, 27897,
    28106, 28311, 28511, 28707, 28899, 29086, 29269, 29448, 29622, 29792, 29957, 30118,
    30274, 30425, 30572, 30715, 30853, 30986, 31114, 31238, 31357, 31471, 31581, 31686,
    31786, 31881, 31972, 32058, 32138, 32214, 32286, 32352, 32413, 32470, 32522, 32568,
    32610, 32647, 32679, 32706, 32729, 32746, 32758, 32766, 32768, 32768,
};
}

namespace fd {

namespace {

// kAtanB32[i] = round(atan(2^-i) / (2 pi) * 2^32): CORDIC micro-rotation angles in binary angle.
const uint32_t kAtanB32[24] FD_PROGMEM = {
    536870912UL, 316933406UL, 167458907UL, 85004756UL, 42667331UL, 21354465UL,
    10679838UL, 5340245UL, 2670163UL, 1335087UL, 667544UL, 333772UL,
    166886UL, 83443UL, 41722UL, 20861UL, 10430UL, 5215UL,
    2608UL, 1304UL, 652UL, 326UL, 163UL, 81UL,
};

}  // namespace

namespace {

// sin(x) in Q15 for x = r / 2^30 quarter turns, 0 <= r <= 2^30: [0, 32768].
uint16_t quarter_sin(uint32_t r) {
    const uint8_t idx = (uint8_t)((uint16_t)(r >> 16) >> 7);  // r >> 23 by bytes: 0..128
    if (idx >= 128U) {
        return 32768U;
    }
    const uint16_t t0 = fd_pgm_read_u16(&fd_sin_q15_tab[idx]);
    const uint16_t t1 = fd_pgm_read_u16(&fd_sin_q15_tab[idx + 1U]);
    // Q15 position inside the segment; 0 <= t1 - t0 <= 402: an unsigned 16 x 16 product
    // (< 2^24), rounded >> 15 as the high word of twice it (a byte move, not a 15-step loop)
    const uint16_t frac = (uint16_t)(r >> 8) & 0x7FFFU;
    const uint32_t p = fx_mulu16((uint16_t)(t1 - t0), frac) + 16384U;
    return (uint16_t)(t0 + (uint16_t)((p << 1) >> 16));  // <= t1 <= 32768
}

// The angle's quadrant (0..3, from the top byte: no 32-bit shift by 30) and the offset in it.
__attribute__((always_inline)) inline uint8_t quadrant(uint32_t angle_b32, uint32_t* r) {
    *r = angle_b32 & 0x3FFFFFFFUL;
    return (uint8_t)((uint8_t)(angle_b32 >> 24) >> 6);
}

int16_t sat_q15(uint16_t m, uint8_t neg) {
    const int16_t v = m > 32767U ? (int16_t)32767 : (int16_t)m;
    return neg ? (int16_t)-v : v;
}

}  // namespace

int32_t trig_sin_q15(uint32_t angle_b32) {
    uint32_t r;
    const uint8_t q = quadrant(angle_b32, &r);
    // sin(pi/2 + x) = sin(pi/2 - x): the odd quadrants mirrored; the lower half negative
    const int32_t m = quarter_sin((q & 1U) ? 0x40000000UL - r : r);
    return q >= 2U ? -m : m;
}

int32_t trig_cos_q15(uint32_t angle_b32) { return trig_sin_q15(angle_b32 + 0x40000000UL); }

SinCos trig_sincos_q15(uint32_t angle_b32) {
    // cos(a) = sin(a + pi/2): the next quadrant with the same offset, so the two magnitudes are
    // those of r and 2^30 - r (which is which depends on the quadrant's parity); the values of
    // trig_sin_q15 and trig_cos_q15 saturated at +-32767
    uint32_t r;
    const uint8_t q = quadrant(angle_b32, &r);
    const uint16_t m_r = quarter_sin(r);
    const uint16_t m_mirror = quarter_sin(0x40000000UL - r);
    SinCos sc;
    sc.s = sat_q15((q & 1U) ? m_mirror : m_r, q >= 2U);
    sc.c = sat_q15((q & 1U) ? m_r : m_mirror, q == 1U || q == 2U);
    return sc;
}

namespace {

// sin(x) in Q15 for x = r / 2^14 quarter turns, 0 <= r <= 2^14: [0, 32768]. r / 128 is the
// table entry, r mod 128 the position in the segment; consecutive entries differ by <= 402, so
// the product (<= 402 * 127) fits 16 bits.
uint16_t quarter_sin_b16(uint16_t r) {
    const uint8_t idx = (uint8_t)(r >> 7);
    if (idx >= 128U) {
        return 32768U;
    }
    const uint16_t t0 = fd_pgm_read_u16(&fd_sin_q15_tab[idx]);
    const uint16_t t1 = fd_pgm_read_u16(&fd_sin_q15_tab[idx + 1U]);
    const uint8_t frac = (uint8_t)(r & 127U);
    return (uint16_t)(t0 + (uint16_t)(((uint16_t)(t1 - t0) * frac + 64U) >> 7));
}

}  // namespace

SinCos trig_sincos_b16(uint16_t angle_b16) {
    // as trig_sincos_q15: the quadrant from the top two bits, the magnitudes those of r and
    // 2^14 - r
    const uint8_t q = (uint8_t)(angle_b16 >> 14);
    const uint16_t r = angle_b16 & 0x3FFFU;
    const uint16_t m_r = quarter_sin_b16(r);
    const uint16_t m_mirror = quarter_sin_b16((uint16_t)(0x4000U - r));
    SinCos sc;
    sc.s = sat_q15((q & 1U) ? m_mirror : m_r, q >= 2U);
    sc.c = sat_q15((q & 1U) ? m_r : m_mirror, q == 1U || q == 2U);
    return sc;
}

uint32_t trig_atan2_b32(int32_t y, int32_t x) {
    if (x == 0 && y == 0) {
        return 0;
    }
    // Pre-rotate into the right half plane (|angle| <= 90 deg) and scale so that the CORDIC
    // growth (x 1.647) cannot overflow: inputs are shifted down to at most 2^29 in magnitude.
    uint32_t angle = 0;
    if (x < 0) {
        // rotate by 180 deg: (x, y) -> (-x, -y); INT32_MIN cannot be negated, so halve first then
        // (the loss of one bit is irrelevant at that magnitude).
        if (x == INT32_MIN || y == INT32_MIN) {
            x >>= 1;
            y >>= 1;
        }
        x = -x;
        y = -y;
        angle = 0x80000000UL;
    }
    if (y == 0) {
        return angle;  // exact on the axis (CORDIC would leave a residue of a few units)
    }
    const int32_t hi = INT32_C(1) << 29;
    const int32_t lo = INT32_C(1) << 28;
    while (x > hi || y > hi || y < -hi) {
        x >>= 1;
        y >>= 1;
    }
    // Scale small vectors up for resolution.
    while (x < lo && y < lo && y > -lo) {
        x *= 2;  // not <<: left-shifting a negative value is undefined in C++14
        y *= 2;
    }
    for (uint8_t i = 0; i < 24U; ++i) {
        const int32_t xs = x >> i;
        const int32_t ys = y >> i;
        const uint32_t a = fd_pgm_read_u32(&kAtanB32[i]);
        if (y > 0) {
            x += ys;
            y -= xs;
            angle += a;
        } else {
            x -= ys;
            y += xs;
            angle -= a;
        }
    }
    return angle;
}

uint16_t trig_sqrt_u32(uint32_t v) {
    // The root r = floor(sqrt(v)) < 2^16 bit by bit from the top, a bit kept when the square of
    // the trial value is <= v (so r is the largest value with r^2 <= v). Its high byte is
    // floor(sqrt(floor(v / 2^16))) (floor(sqrt(floor(x))) = floor(sqrt(x))): 8 x 8 products
    // against the high half of v; the low byte 16 x 16 products against v. No 32-bit shift loop.
    const uint16_t vh = (uint16_t)(v >> 16);
    uint8_t h = 0;
    for (uint8_t bit = 0x80U; bit != 0; bit = (uint8_t)(bit >> 1)) {
        const uint8_t t = (uint8_t)(h | bit);
        if ((uint16_t)((uint16_t)t * t) <= vh) {
            h = t;
        }
    }
    uint16_t r = (uint16_t)((uint16_t)h << 8);
    for (uint8_t bit = 0x80U; bit != 0; bit = (uint8_t)(bit >> 1)) {
        const uint16_t t = (uint16_t)(r | bit);
        if (fx_mulu16(t, t) <= v) {
            r = t;
        }
    }
    return r;
}

uint32_t trig_hypot(int32_t a, int32_t b) {
    uint32_t ua = (uint32_t)(a < 0 ? -a : a);
    uint32_t ub = (uint32_t)(b < 0 ? -b : b);
    uint8_t shift = 0;
    // Keep a^2 + b^2 inside 32 bits: both at most 46340 (2 * 46340^2 < 2^32); round when shifting.
    while (ua > 46340UL || ub > 46340UL) {
        ua = (ua + 1U) >> 1;
        ub = (ub + 1U) >> 1;
        ++shift;
    }
    // ua, ub <= 46340 < 2^16: 16 x 16 products (exact)
    return (uint32_t)trig_sqrt_u32(fx_mulu16((uint16_t)ua, (uint16_t)ua) +
                                   fx_mulu16((uint16_t)ub, (uint16_t)ub))
           << shift;
}

int32_t trig_b32_to_rad_q15(int32_t angle_b32) {
    // rad = b32 * 2 pi / 2^32; in Q15: b32 * pi / 2^16 = (b32 >> 12) * (pi * 2^11) >> 15 ... done
    // in two steps to keep 32-bit products: (b32 >> 12) has |.| <= 2^19, pi*2^11 = 6434 (13 bits).
    // (b32 >> 12) * 6434 needs up to 34 bits: fx_mul_q15 gives the exact round((b32 >> 12) * 6434
    // / 2^15) in 32-bit arithmetic. (The former "(b32 >> 12) * 6434L" was 64-bit on the host but
    // overflowed 32-bit long on the AVR for |angle| > ~2 rad.)
    // round((b32 >> 12) 6434 / 2^15) = floor((2 (t 3217 + 2^13)) / 2^15) = (t 3217 + 2^13) >> 14
    // with t = b32 >> 12 (|t| <= 2^19, so |t 3217| < 1.7e9 < 2^31): one 32 x 16 product.
    return fx_asr(fx_mul32x16(fx_asr(angle_b32, 12), 3217) + 8192, 14);
}

int16_t trig_rad_q15_to_mrad(int32_t rad_q15) {
    const uint32_t w = (uint32_t)fx_mul32x16(rad_q15, 1000) + 16384U;
    return (int16_t)(((uint16_t)(w >> 16) << 1) | ((uint16_t)w >> 15));
}

int16_t trig_b32_to_mrad(int32_t angle_b32) {
    // With s = b >> 12 = 16 t + u (t = b >> 16, u = bits 12..15), trig_b32_to_rad_q15's
    // round((s * 6434) / 2^15) is r = (t * 6434 + floor((u * 6434 + 16384) / 16)) >> 11, a
    // 16 x 16 product; 1024 + 402 u in place of that floor (1024 + floor(u * 3217 / 8)) changes r
    // for some b but the result for none (tests/core/test_telemetry_conv.py is exhaustive). Then
    // (r * 1000 + 16384) >> 15 as written (|r| <= 102944), of which only the low 16 bits (bits
    // 15..30 of the sum) are kept.
    int16_t t = (int16_t)(angle_b32 >> 16);
    const uint8_t u = (uint8_t)((uint16_t)angle_b32 >> 12);
    return trig_rad_q15_to_mrad(
        fx_asr((int32_t)t * 6434 + (int32_t)(1024U + (uint16_t)u * 402U), 11));
}

uint32_t trig_rad_q15_to_b32(int32_t rad_q15) {
    // b32 = rad_q15 * 2^17 / (2 pi) = rad_q15 * 20860.757. The integer part is multiplied modulo
    // 2^32 (an angle wraps anyway), the fraction 0.757 ~ 194/256 is added separately.
    const uint32_t whole = (uint32_t)rad_q15 * 20860UL;
    const int32_t frac = (rad_q15 * INT32_C(194)) >> 8;  // |rad_q15| < 2^23 keeps this in range
    return whole + (uint32_t)frac;
}

}  // namespace fd
