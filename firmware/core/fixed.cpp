// fixed.cpp: the fixed-point helpers of fixed.h.
#include "fixed.h"

namespace fd {

int32_t fx_clamp(int32_t v, int32_t lo, int32_t hi) { return fx_clampi(v, lo, hi); }

void fx_zero(void* p, uint16_t n) {
    uint8_t* b = static_cast<uint8_t*>(p);
    for (; n != 0; --n) *b++ = 0;
}

int32_t fx_abs(int32_t v) { return v < 0 ? -v : v; }

int32_t fx_mul_q15(int32_t a, int16_t q) {
    // round(a q / 2^15) = floor((2a q + 2^15) / 2^16). With 2a = h 2^16 + l (h = floor(2a /
    // 2^16) a signed 16-bit value for |a| < 2^30, 0 <= l < 2^16) that is
    //   h q + floor((l q + 2^15) / 2^16)
    // (h q 2^16 is a multiple of 2^16): two 16 x 16 -> 32 products, |l q + 2^15| < 2^31, and a
    // >> 16 that is a move of the high word, no 32-bit product and no shift loop.
    const uint32_t a2 = (uint32_t)a << 1;
    const int16_t h = (int16_t)(uint16_t)(a2 >> 16);
    const uint16_t l = (uint16_t)a2;
    const int32_t lo = fx_mulsu16(q, l) + INT32_C(32768);
    return fx_mul16(h, q) + (int32_t)(int16_t)(uint16_t)((uint32_t)lo >> 16);
}

int32_t fx_norm_q15(int32_t x, int32_t max, int32_t k) { return fx_norm_q15i(x, max, k); }

int32_t fx_norm_k(int32_t max) { return (int32_t)((UINT32_C(1) << 30) / (uint32_t)max); }

int32_t fx_mul16_q13(int16_t a, int16_t b) { return fx_asr(fx_mul16(a, b) + 4096, 13); }

namespace {

struct U64 {
    uint32_t hi;
    uint32_t lo;
};

// Exact 32 x 32 -> 64 product from four 16 x 16 partial products.
U64 umul32(uint32_t a, uint32_t b) {
    // 16-bit halves as uint16_t: gcc then emits 16 x 16 -> 32 multiplies (__umulhisi3 on the
    // AVR, ~20 cycles) instead of 32 x 32 ones.
    const uint16_t al = (uint16_t)a;
    const uint16_t ah = (uint16_t)(a >> 16);
    const uint16_t bl = (uint16_t)b;
    const uint16_t bh = (uint16_t)(b >> 16);
    const uint32_t ll = (uint32_t)al * bl;
    const uint32_t lh = (uint32_t)al * bh;
    const uint32_t hl = (uint32_t)ah * bl;
    const uint32_t mid = (ll >> 16) + (lh & 0xFFFFU) + (hl & 0xFFFFU);  // < 3 * 2^16
    U64 r;
    r.lo = (ll & 0xFFFFU) | (mid << 16);
    r.hi = (uint32_t)ah * bh + (lh >> 16) + (hl >> 16) + (mid >> 16);
    return r;
}

}  // namespace

uint32_t fx_umuldiv(uint32_t n1, uint32_t n2, uint32_t d1, uint32_t d2, uint8_t* ovf) {
    U64 n = umul32(n1, n2);
    const U64 d = umul32(d1, d2);
    // n += floor(d / 2)
    const uint32_t hlo = (d.lo >> 1) | (d.hi << 31);
    const uint32_t lo = n.lo + hlo;
    n.hi = n.hi + (d.hi >> 1) + (lo < n.lo ? 1U : 0U);
    n.lo = lo;
    // floor(n / d) by long division in base 2^32: the high quotient word is n.hi / d when d fits
    // 32 bits (0 when it does not: d > n.hi), the remainder then takes the 32 bits of n.lo one
    // at a time. Two loops on purpose: with a 32-bit divisor the remainder fits 32 bits and the
    // loop is about twice as fast as the 64-bit one.
    uint32_t q_hi = 0;
    uint32_t q_lo = 0;
    if (d.hi == 0) {
        if (d.lo == 0) {
            q_hi = UINT32_C(0xFFFFFFFF);  // division by zero: all ones, as the bitwise loop gave
            q_lo = UINT32_C(0xFFFFFFFF);
        } else if (n.hi == 0) {
            q_lo = n.lo / d.lo;
        } else {
            q_hi = n.hi / d.lo;
            uint32_t r = n.hi % d.lo;  // < d.lo
            uint32_t w = n.lo;
            for (uint8_t i = 0; i < 32U; ++i) {
                const uint8_t carry = (uint8_t)(r >> 31);  // 2r + bit >= 2^32 > d.lo
                r = (r << 1) | (w >> 31);
                w <<= 1;
                q_lo <<= 1;
                if (carry || r >= d.lo) {
                    r -= d.lo;
                    q_lo |= 1U;
                }
            }
        }
    } else {
        // d >= 2^32 > n.hi: the quotient fits 32 bits; the remainder starts as n.hi.
        U64 r = {0, n.hi};
        uint32_t w = n.lo;
        for (uint8_t i = 0; i < 32U; ++i) {
            const uint8_t carry = (uint8_t)(r.hi >> 31);
            r.hi = (r.hi << 1) | (r.lo >> 31);
            r.lo = (r.lo << 1) | (w >> 31);
            w <<= 1;
            q_lo <<= 1;
            if (carry || r.hi > d.hi || (r.hi == d.hi && r.lo >= d.lo)) {
                r.hi = r.hi - d.hi - (r.lo < d.lo ? 1U : 0U);
                r.lo -= d.lo;
                q_lo |= 1U;
            }
        }
    }
    if (ovf) {
        *ovf = (q_hi != 0 || q_lo > UINT32_C(0x7FFFFFFF)) ? 1 : 0;
    }
    return q_lo;
}

namespace {
uint32_t uabs(int32_t v) { return v < 0 ? 0U - (uint32_t)v : (uint32_t)v; }
}  // namespace

int32_t fx_muldiv(int32_t a, int32_t b, int32_t c) {
    const bool neg = ((a < 0) != (b < 0)) != (c < 0);  // sign of a * b / c (q = 0 when a b = 0)
    const uint32_t q = fx_umuldiv(uabs(a), uabs(b), uabs(c), 1U, nullptr);
    return (int32_t)(neg ? 0U - q : q);
}

}  // namespace fd
