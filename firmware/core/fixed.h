// fixed.h: fixed-point helpers shared by the control core (saturation, Q-format products).
//
// Formats used across the core (see docs/control-law.md):
//   Qn      value = stored / 2^n (int16/int32);  Q15 normalised signals: 32768 = 1.0
//   _mm_q10 positions in millimetres Q10 (1 LSB = 1/1024 mm ~ 0.98 um); speeds _mm_s_q10
//   _b32    binary angle, uint32 2^32 = one turn (signed int32 differences: +-2^31 = +-pi)
//   _rad_s_q15 angular rates in rad/s Q15;  duty_q15 motor command, +-32767 = +-100 %
#pragma once
#include <stdint.h>

namespace fd {

// The core relies on >> of negative values being an arithmetic (floor) shift, as gcc does on
// x86-64 and AVR. This cannot be asserted for every expression; this one is representative.
static_assert((-3 >> 1) == -2, "arithmetic right shift of negative integers required");
static_assert(sizeof(int32_t) == 4 && sizeof(int16_t) == 2, "fixed-width integers");

// The helpers are out of line (fixed.cpp): on the AVR every inlined 32-bit clamp costs ~30 bytes
// of flash, and the budget is flash, not cycles.

int32_t fx_clamp(int32_t v, int32_t lo, int32_t hi);
int32_t fx_abs(int32_t v);
int16_t fx_sat16(int32_t v);

// round(a * q / 2^15) computed exactly in 32-bit arithmetic for |a| < 2^30, |q| <= 2^15
// (a is split into 15-bit halves; no 64-bit product on the AVR).
int32_t fx_mul_q15(int32_t a, int32_t q);

// Saturating normalisation to Q15: sat(x / max) with k = floor(2^30 / max) precomputed,
// result in [-32768, 32768]. Requires 0 < max < 2^30.
int32_t fx_norm_q15(int32_t x, int32_t max, int32_t k);

// k for fx_norm_q15.
int32_t fx_norm_k(int32_t max);

// round(a * b / c) (half away from zero) with a 64-bit intermediate, for configuration-time
// conversions only (never per tick); c != 0, |a * b| < 2^62. One copy of the 64-bit code.
int64_t fx_muldiv64(int64_t a, int64_t b, int64_t c);
static inline int32_t fx_muldiv(int32_t a, int32_t b, int32_t c) {
    return (int32_t)fx_muldiv64(a, b, c);
}

}  // namespace fd
