// fixed.cpp: the fixed-point helpers of fixed.h.
#include "fixed.h"

namespace fd {

int32_t fx_clamp(int32_t v, int32_t lo, int32_t hi) { return v < lo ? lo : (v > hi ? hi : v); }

int32_t fx_abs(int32_t v) { return v < 0 ? -v : v; }

int16_t fx_sat16(int32_t v) { return (int16_t)fx_clamp(v, -32768, 32767); }

int32_t fx_mul_q15(int32_t a, int32_t q) {
    if (q > -32768 && q < 32768) {
        // a == ah * 2^16 + al (ah = floor(a / 2^16) is int16 for any int32 a, 0 <= al < 2^16):
        // a q / 2^15 = 2 ah q + al q / 2^15 with 2 ah q exact (|ah| <= 2^14 for |a| < 2^30), so
        // round(a q / 2^15) = 2 ah q + ((al q + 2^14) >> 15): two 16 x 16 products, no 32-bit
        // multiply and no looping shift; bit-identical to the split below.
        const int16_t q16 = (int16_t)q;
        const int16_t ah = (int16_t)(a >> 16);
        const uint16_t al = (uint16_t)a;
        const int32_t lo = fx_mulsu16(q16, al);  // |.| < 2^31
        return (int32_t)((uint32_t)fx_mul16(ah, q16) * 2U) + fx_asr(lo + INT32_C(16384), 15);
    }
    const int32_t ah = a >> 15;              // floor
    const int32_t al = a & INT32_C(0x7FFF);  // a == ah * 2^15 + al, al >= 0
    return ah * q + fx_asr(al * q + INT32_C(16384), 15);
}

int32_t fx_norm_q15(int32_t x, int32_t max, int32_t k) {
    const int32_t c = fx_clamp(x, -max, max);
    return fx_clamp(fx_asr(c * k + INT32_C(16384), 15), -32768, 32768);
}

int32_t fx_norm_k(int32_t max) { return (int32_t)((UINT32_C(1) << 30) / (uint32_t)max); }

namespace {

struct U64 {
    uint32_t hi;
    uint32_t lo;
};

// Exact 32 x 32 -> 64 product from four 16 x 16 partial products.
U64 umul32(uint32_t a, uint32_t b) {
    const uint32_t al = a & 0xFFFFU;
    const uint32_t ah = a >> 16;
    const uint32_t bl = b & 0xFFFFU;
    const uint32_t bh = b >> 16;
    const uint32_t ll = al * bl;
    const uint32_t lh = al * bh;
    const uint32_t hl = ah * bl;
    const uint32_t mid = (ll >> 16) + (lh & 0xFFFFU) + (hl & 0xFFFFU);  // < 3 * 2^16
    U64 r;
    r.lo = (ll & 0xFFFFU) | (mid << 16);
    r.hi = ah * bh + (lh >> 16) + (hl >> 16) + (mid >> 16);
    return r;
}

uint32_t uabs(int32_t v) { return v < 0 ? 0U - (uint32_t)v : (uint32_t)v; }

}  // namespace

uint32_t fx_umuldiv(uint32_t n1, uint32_t n2, uint32_t d1, uint32_t d2, uint8_t* ovf) {
    U64 n = umul32(n1, n2);
    const U64 d = umul32(d1, d2);
    // n += floor(d / 2)
    const uint32_t hlo = (d.lo >> 1) | (d.hi << 31);
    const uint32_t lo = n.lo + hlo;
    n.hi = n.hi + (d.hi >> 1) + (lo < n.lo ? 1U : 0U);
    n.lo = lo;
    // restoring long division, one quotient bit per step
    U64 r = {0, 0};
    U64 q = {0, 0};
    for (uint8_t i = 0; i < 64U; ++i) {
        r.hi = (r.hi << 1) | (r.lo >> 31);
        r.lo = (r.lo << 1) | (n.hi >> 31);
        n.hi = (n.hi << 1) | (n.lo >> 31);
        n.lo <<= 1;
        q.hi = (q.hi << 1) | (q.lo >> 31);
        q.lo <<= 1;
        if (r.hi > d.hi || (r.hi == d.hi && r.lo >= d.lo)) {
            r.hi = r.hi - d.hi - (r.lo < d.lo ? 1U : 0U);
            r.lo -= d.lo;
            q.lo |= 1U;
        }
    }
    if (ovf) {
        *ovf = (q.hi != 0 || q.lo > 0x7FFFFFFFUL) ? 1 : 0;
    }
    return q.lo;
}

int32_t fx_muldiv(int32_t a, int32_t b, int32_t c) {
    const bool neg = ((a < 0) != (b < 0)) != (c < 0);  // sign of a * b / c (q = 0 when a b = 0)
    const uint32_t q = fx_umuldiv(uabs(a), uabs(b), uabs(c), 1U, nullptr);
    return (int32_t)(neg ? 0U - q : q);
}

}  // namespace fd
