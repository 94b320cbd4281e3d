// fixed.cpp: the fixed-point helpers of fixed.h.
#include "fixed.h"

namespace fd {

int32_t fx_clamp(int32_t v, int32_t lo, int32_t hi) { return v < lo ? lo : (v > hi ? hi : v); }

int32_t fx_abs(int32_t v) { return v < 0 ? -v : v; }

int16_t fx_sat16(int32_t v) { return (int16_t)fx_clamp(v, -32768, 32767); }

int32_t fx_mul_q15(int32_t a, int32_t q) {
    const int32_t ah = a >> 15;              // floor
    const int32_t al = a & INT32_C(0x7FFF);  // a == ah * 2^15 + al, al >= 0
    return ah * q + ((al * q + INT32_C(16384)) >> 15);
}

int32_t fx_norm_q15(int32_t x, int32_t max, int32_t k) {
    const int32_t c = fx_clamp(x, -max, max);
    return fx_clamp((c * k + INT32_C(16384)) >> 15, -32768, 32768);
}

int32_t fx_norm_k(int32_t max) { return (int32_t)((UINT32_C(1) << 30) / (uint32_t)max); }

int64_t fx_muldiv64(int64_t a, int64_t b, int64_t c) {
    int64_t n = a * b;
    const bool neg = (n < 0) != (c < 0);
    if (n < 0) {
        n = -n;
    }
    if (c < 0) {
        c = -c;
    }
    const int64_t q = (n + c / 2) / c;
    return neg ? -q : q;
}

}  // namespace fd
