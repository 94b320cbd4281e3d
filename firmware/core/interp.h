// interp.h: the exact bilinear / linear lookup over generated PROGMEM tables (shared by the gain
// scheduler and the motor FLC). Bit-identical to fuzzydrive.compiler.fixedpoint.lookup.
#pragma once
#include <stdint.h>

#include "fd_pgm.h"
#include "fixed.h"

namespace fd {

// One axis: the lower node index and the Q15 weight of the upper node (f in [0, 32768]).
struct InterpAxis {
    uint8_t cell;
    uint16_t f;
};

// u: position in Q15, clipped to [0, 32768] first; n: nodes along the axis (n >= 2).
__attribute__((always_inline)) static inline InterpAxis interp_axis(int32_t u, uint8_t n) {
    if (u < 0) {
        u = 0;
    } else if (u > 32768) {
        u = 32768;
    }
    // u <= 2^15 and n - 1 < 2^8: a 16 x 16 product; p >> 15 by byte moves (fixed.h)
    const uint32_t p = (uint32_t)fx_mulsu16((int16_t)(n - 1U), (uint16_t)u);
    InterpAxis ax;
    uint32_t cell = fx_lsr(p, 15);
    uint32_t f = p & 0x7FFFUL;
    if (cell >= (uint32_t)(n - 1U)) {
        cell = n - 2U;
        f = 32768UL;
    }
    ax.cell = (uint8_t)cell;
    ax.f = (uint16_t)f;
    return ax;
}

// interp_axis(u, n) for u in [0, 32768] (a position already clipped), the same cell and weight:
// for n - 1 = 2^k (the 17- and 33-node tables; other n take interp_axis) the product (n - 1) u
// is a shift: cell = u >> (15 - k), f = 2^k u mod 2^15 = (u << k mod 2^16) mod 2^15, in 16-bit
// operations, and u = 32768 is interp_axis' last-cell case (cell n - 2, weight 32768).
__attribute__((always_inline)) static inline InterpAxis interp_axis_q15(uint16_t u, uint8_t n) {
    const uint8_t m = (uint8_t)(n - 1U);
    if ((m & (m - 1U)) != 0U || m > 128U) {
        return interp_axis(u, n);
    }
    uint8_t k = 0;
    while ((1U << k) < m) {
        ++k;  // constant after inlining: n is a compile-time table size
    }
    InterpAxis ax;
    if (u >= 32768U) {
        ax.cell = (uint8_t)(n - 2U);
        ax.f = 32768U;
        return ax;
    }
    ax.cell = (uint8_t)(u >> (15U - k));
    ax.f = (uint16_t)((uint16_t)(u << k) & 0x7FFFU);
    return ax;
}

// The axis of a signed Q15 signal s (-1..+1, clipped to [-32768, 32768]) over an input range of
// [-1, 1]: the position u = (s + 32768 + 1) >> 1, i.e. round-half-up of (s + 1) / 2 * 32768, in
// 16-bit operations, then interp_axis_q15.
// s >= 32767 is the top position u = 32768; otherwise
// u = (max(s, -32768) + 32769) >> 1 is in [0, 32767] (the sum is in [1, 65535], 16 bits) and
// interp_axis' clip is a no-op.
__attribute__((always_inline)) static inline InterpAxis interp_axis_signed_q15(int32_t s, uint8_t n) {
    if (s >= 32767) {
        return interp_axis_q15(32768U, n);
    }
    if (s < -32768) {
        s = -32768;
    }
    return interp_axis_q15((uint16_t)((uint16_t)((uint16_t)s + 32769U) >> 1), n);
}

// (a * (32768 - f) + b * f + 16384) >> 15 with a, b table values (int16 range) and f in [0, 32768]:
// both weights fit 16 bits unsigned, so two signed x unsigned 16 x 16 -> 32 products (a single
// (b - a) f is 17 x 16 bits, a libgcc 32 x 32 call). The weights sum to 2^15, so the sum is a
// blend of a and b times 2^15: |.| <= 2^30, and its rounded >> 15 is the high word of twice it
// plus 2^15 (a move, no shift loop). The result lies between a and b: an int16.
__attribute__((always_inline)) static inline int16_t interp_lerp16(int16_t a, int16_t b, uint16_t f) {
    const int32_t sum = fx_mulsu16(a, (uint16_t)(32768U - f)) + fx_mulsu16(b, f);
    return (int16_t)(uint16_t)(((uint32_t)sum * 2U + 32768U) >> 16);
}

// The same blend for neighbours closer than 2^15 (|b - a| <= 32767, a table whose values span
// less than 2^15: the caller's static_assert), as a + (((b - a) f + 2^14) >> 15) - the same value,
// since a (32768 - f) + b f = 2^15 a + (b - a) f - with one 16 x 16 product instead of two
// (|(b - a) f| <= 2^30, so twice it plus 2^15 fits and the >> 15 is the high word of that).
__attribute__((always_inline)) static inline int16_t interp_lerp16_near(int16_t a, int16_t b,
                                                                        uint16_t f) {
    const int32_t p = fx_mulsu16((int16_t)(b - a), f);
    return (int16_t)(a + (int16_t)(uint16_t)(((uint32_t)p * 2U + 32768U) >> 16));
}

__attribute__((always_inline)) static inline int32_t interp_lerp(int32_t a, int32_t b, uint16_t f) {
    return interp_lerp16((int16_t)a, (int16_t)b, f);
}

static inline int32_t interp_read(const int16_t* p) { return fd_pgm_read_i16(p); }
static inline int32_t interp_read(const int8_t* p) { return fd_pgm_read_i8(p); }

// Bilinear lookup in a row-major table t[i0 * n1 + i1] of n0 x n1 nodes (value_t int16 or int8).
template <typename T>
int32_t interp_bilinear(const T* t, uint8_t n0, uint8_t n1, int32_t u0, int32_t u1) {
    const InterpAxis a0 = interp_axis(u0, n0);
    const InterpAxis a1 = interp_axis(u1, n1);
    const uint16_t base = (uint16_t)(a0.cell * (uint16_t)n1 + a1.cell);
    const int32_t a = interp_read(t + base);
    const int32_t b = interp_read(t + base + n1);
    const int32_t c = interp_read(t + base + 1U);
    const int32_t d = interp_read(t + base + n1 + 1U);
    const int32_t v0 = interp_lerp(a, b, a0.f);
    const int32_t v1 = interp_lerp(c, d, a0.f);
    return interp_lerp(v0, v1, a1.f);
}

// 1-D lookup in t[0..n0-1] at a position u0 already in [0, 32768] (16-bit axis arithmetic).
template <typename T>
int32_t interp_linear_q15(const T* t, uint8_t n0, uint16_t u0) {
    const InterpAxis a0 = interp_axis_q15(u0, n0);
    return interp_lerp(interp_read(t + a0.cell), interp_read(t + a0.cell + 1U), a0.f);
}

// 1-D lookup in t[0..n0-1]; u0 is clipped to [0, 32768] first.
template <typename T>
int32_t interp_linear(const T* t, uint8_t n0, int32_t u0) {
    return interp_linear_q15(t, n0, (uint16_t)(u0 < 0 ? 0 : u0 > 32768 ? 32768 : u0));
}

}  // namespace fd
