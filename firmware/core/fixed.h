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

// floor(x / 2^n), n a compile-time constant in [0, 31] (always inlined; the branches fold).
// n = q + r (q a multiple of 8, r < 8). For q in {8, 16} and r >= 5: (x >> q) << (8 - r) >> 8,
// i.e. byte moves, 8 - r <= 3 single-bit left steps and byte moves again (floor(floor(x / 2^q)
// 2^(8-r) / 2^8) = floor(x / 2^n); |x >> q| < 2^23, so the left steps cannot overflow). The
// former form or-ed in the dropped byte shifted right by r, which avr-gcc 5.4 compiled as a
// 16-bit loop of r steps (~5 cycles a step). Otherwise byte moves and r single-bit steps.
__attribute__((always_inline)) static inline int32_t fx_asr(int32_t x, uint8_t n) {
    return x >> n;
}

// Logical shift of an unsigned value, same technique (x >> q < 2^24 for q >= 8).
__attribute__((always_inline)) static inline uint32_t fx_lsr(uint32_t x, uint8_t n) {
    return x >> n;
}

// 16 x 16 -> 32 products. avr-gcc 5.4 often widens these to a 32 x 32 __mulsi3 call (~60
// cycles with the register shuffling); on the AVR they are the hardware-multiply sequences of
// Atmel's AVR201 (~20 cycles). Elsewhere plain C; the results are identical by construction
// (exact products, no overflow possible).
__attribute__((always_inline)) static inline int32_t fx_mul16(int16_t a, int16_t b) {  // signed x signed
    return (int32_t)a * (int32_t)b;
}

__attribute__((always_inline)) static inline int32_t fx_mulsu16(int16_t a, uint16_t b) {  // signed x unsigned
    return (int32_t)a * (int32_t)b;
}

// unsigned 16 x 16 -> 32 (exact): the four hardware multiplies inline (avr-gcc calls
// __umulhisi3 for these once an operand has been 32 bits wide).
__attribute__((always_inline)) static inline uint32_t fx_mulu16(uint16_t a, uint16_t b) {
    return (uint32_t)a * (uint32_t)b;
}

// 32 x 8 products: the low 32 bits of a * b for an 8-bit signed b, as the 32 x 32 product gives
// for any a (on the AVR: |b| times the four bytes of a, four hardware multiplies, then the sign;
// the product mod 2^32 of a and -|b| is the negated product mod 2^32). ~20 cycles inline
// against ~50 for a __mulshisi3 call.
__attribute__((always_inline)) static inline int32_t fx_mul32x8(int32_t a, int8_t b) {
    return (int32_t)((uint32_t)a * (uint32_t)(int32_t)b);
}

// The low 32 bits of a * b for an unsigned 8-bit b (four hardware multiplies, no sign step:
// ~16 cycles inline against ~45 for a __muluhisi3 call with its argument moves).
__attribute__((always_inline)) static inline uint32_t fx_mul32x8u(uint32_t a, uint8_t b) {
    return a * (uint32_t)b;
}

// 32 x 16 products: the low 32 bits of a * b, for a 16-bit b (the call site says why it fits).
// avr-gcc 5.4 with LTO calls the 32 x 32 __mulsi3 (~70 cycles) for these once b has been an
// int32_t; on the AVR they call libgcc's own 16 x 32 routines directly (__mulshisi3 /
// __muluhisi3, ~40 cycles; R25:R22 = R27:R26 * R21:R18, clobber r0 only, r1 cleared), the
// routines gcc uses when it sees the 16-bit operand. Same product, so the same bits.
__attribute__((always_inline)) static inline int32_t fx_mul32x16(int32_t a, int16_t b) {
    return a * (int32_t)b;
}
__attribute__((always_inline)) static inline int32_t fx_mul32x16u(int32_t a, uint16_t b) {
    return a * (int32_t)b;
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
int16_t fx_sat16(int32_t v);

// Zero n bytes at p (state resets: one loop instead of a store per field).
void fx_zero(void* p, uint16_t n);

// round(a * q / 2^15) (half up) computed exactly for |a| < 2^30, |q| <= 2^16, without a 64-bit
// product: 16 x 16 products in C, on the AVR a register-only assembly routine (fixed.cpp).
int32_t fx_mul_q15(int32_t a, int32_t q);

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
// On the AVR a register-only leaf (fixed.cpp).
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
