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

// ---- Shifts the AVR does cheaply -------------------------------------------------------------
// avr-gcc compiles a 32-bit shift by a constant that is not a multiple of 8 as a loop of 1-bit
// steps over four bytes (~5 cycles a bit: >> 15 is ~80 cycles), and folds (x >> 8) >> 2 back
// into that loop. fx_asr / fx_lsr give the same floor(x / 2^n) from the two 16-bit halves,
// which it compiles as byte moves and short 16-bit steps:
//   x = hi 2^16 + lo (hi = floor(x / 2^16), 0 <= lo < 2^16), so for 8 <= n < 16
//   floor(x / 2^n) = hi 2^(16 - n) + floor(lo / 2^n)        (hi 2^(16 - n) is an integer)
//   and for 16 <= n < 32: floor(x / 2^n) = floor(hi / 2^(n - 16))   (a 16-bit shift).
// n is a constant at every call site (the branches fold away). Plain C on every target:
// tests/core checks both against the plain shift.
__attribute__((always_inline)) static inline int32_t fx_asr(int32_t x, uint8_t n) {
    if (n < 8) {
        return x >> n;
    }
    const int16_t hi = (int16_t)(x >> 16);
    if (n >= 16) {
        return (int32_t)(int16_t)(hi >> (n - 16));
    }
    const uint16_t lo = (uint16_t)x;
    // hi 2^(16 - n) as an unsigned shift (defined for a negative hi, the same bits)
    return (int32_t)((uint32_t)(int32_t)hi << (16 - n)) + (int32_t)(uint16_t)(lo >> n);
}

// floor(x / 2^n) for 8 <= n < 16 when the result is known to fit int16 (the caller says why): the
// same halves, assembled in 16-bit operations (no 32-bit shift at all).
__attribute__((always_inline)) static inline int16_t fx_asr_to16(int32_t x, uint8_t n) {
    const uint16_t hi = (uint16_t)((uint32_t)x >> 16);
    const uint16_t lo = (uint16_t)x;
    return (int16_t)(uint16_t)((uint16_t)(hi << (16 - n)) | (uint16_t)(lo >> n));
}

// The same for an unsigned x (floor(x / 2^n), logical).
__attribute__((always_inline)) static inline uint32_t fx_lsr(uint32_t x, uint8_t n) {
    if (n < 8) {
        return x >> n;
    }
    const uint16_t hi = (uint16_t)(x >> 16);
    if (n >= 16) {
        return (uint32_t)(uint16_t)(hi >> (n - 16));
    }
    const uint16_t lo = (uint16_t)x;
    return ((uint32_t)hi << (16 - n)) + (uint32_t)(uint16_t)(lo >> n);
}

// 16 x 16 -> 32 products, exact (no overflow possible): avr-gcc 5.4 calls its 16 x 16 -> 32
// routines (~20-25 cycles) when both operands are visibly 16 bits.
__attribute__((always_inline)) static inline int32_t fx_mul16(int16_t a, int16_t b) {
    return (int32_t)a * (int32_t)b;
}

__attribute__((always_inline)) static inline int32_t fx_mulsu16(int16_t a, uint16_t b) {
    return (int32_t)a * (int32_t)b;
}

__attribute__((always_inline)) static inline uint32_t fx_mulu16(uint16_t a, uint16_t b) {
    return (uint32_t)a * (uint32_t)b;
}

// 32 x 16 and 32 x 8 products: the low 32 bits of a b (the call site says why b fits).
// Written as the plain product: splitting a into 16-bit halves by hand measured slower and
// larger with avr-gcc 5.4 (it calls __mulsi3 either way once a is 32 bits wide).
__attribute__((always_inline)) static inline int32_t fx_mul32x16(int32_t a, int16_t b) {
    return (int32_t)((uint32_t)a * (uint32_t)(int32_t)b);
}
__attribute__((always_inline)) static inline int32_t fx_mul32x16u(int32_t a, uint16_t b) {
    return (int32_t)((uint32_t)a * (uint32_t)b);
}
__attribute__((always_inline)) static inline int32_t fx_mul32x8(int32_t a, int8_t b) {
    return (int32_t)((uint32_t)a * (uint32_t)(int32_t)b);
}
__attribute__((always_inline)) static inline uint32_t fx_mul32x8u(uint32_t a, uint8_t b) {
    return a * (uint32_t)b;
}

// The helpers are out of line (fixed.cpp): on the AVR every inlined 32-bit clamp costs ~30 bytes
// of flash, and the budget is flash, not cycles.

// Out of line (configuration paths: one call instead of ~30 bytes of compares per use).
__attribute__((noinline)) int32_t fx_clamp(int32_t v, int32_t lo, int32_t hi);
// The same clamp inlined, for the per-tick paths (a call costs more cycles than the compare).
__attribute__((always_inline)) static inline int32_t fx_clampi(int32_t v, int32_t lo, int32_t hi) {
    return v < lo ? lo : (v > hi ? hi : v);
}
int32_t fx_abs(int32_t v);
// v saturated to int16 (inline: the control path narrows most of its 32-bit products this way).
__attribute__((always_inline)) static inline int16_t fx_sat16(int32_t v) {
    return v > 32767 ? (int16_t)32767 : (v < -32768 ? (int16_t)-32768 : (int16_t)v);
}

// Zero n bytes at p (state resets: one loop instead of a store per field).
void fx_zero(void* p, uint16_t n);

// round(a * q / 2^15) (half up) for a Q15 factor q (a sine, cosine, weight) and |a| < 2^30,
// exact, without a 64-bit product: two 16 x 16 products (fixed.cpp says how).
int32_t fx_mul_q15(int32_t a, int16_t q);

// Saturating normalisation to Q15: sat(x / max) with k = floor(2^30 / max) precomputed,
// result in [-32768, 32768]. Requires 0 < max < 2^30.
int32_t fx_norm_q15(int32_t x, int32_t max, int32_t k);
// The same inlined (for a caller's own out-of-line wrapper).
__attribute__((always_inline)) static inline int32_t fx_norm_q15i(int32_t x, int32_t max,
                                                                  int32_t k) {
    const int32_t c = fx_clampi(x, -max, max);
    // |c| <= max and k = floor(2^30 / max): when max < 2^15, c fits 16 bits signed, else k <=
    // 2^15 fits 16 bits unsigned; either way a 32 x 16 product (exact: |c k| <= 2^30).
    const int32_t ck = max < 32768 ? fx_mul32x16(k, (int16_t)c) : fx_mul32x16u(c, (uint16_t)k);
    return fx_clampi(fx_asr(ck + INT32_C(16384), 15), -32768, 32768);
}

// k for fx_norm_q15.
int32_t fx_norm_k(int32_t max);

// floor((a b + 2^12) / 2^13): a Q12 gain times a Q13 factor, rounded (exact 16 x 16 product).
int32_t fx_mul16_q13(int16_t a, int16_t b);

// floor((n1 n2 + floor(d1 d2 / 2)) / (d1 d2)): round half up of n1 n2 / (d1 d2) with exact
// 64-bit intermediates held in two 32-bit words (no int64_t, so no libgcc __muldi3/__divdi3 on
// the AVR: one small shift-subtract loop). For configuration-time conversions only (never per
// tick); d1 d2 != 0 and < 2^63. Returns the low 32 bits of the quotient; *ovf (if given) is set
// to 1 when the quotient does not fit 31 bits, else 0.
uint32_t fx_umuldiv(uint32_t n1, uint32_t n2, uint32_t d1, uint32_t d2, uint8_t* ovf);

// round(a * b / c) (half away from zero) with a 64-bit intermediate, truncated to 32 bits;
// c != 0. Configuration-time only.
int32_t fx_muldiv(int32_t a, int32_t b, int32_t c);

}  // namespace fd
