// trig.h: integer trigonometry on binary angles (2^32 = one turn), sqrt, hypot.
//
// Accuracy (checked by tests/core/test_fixed_trig.py):
//   trig_sin_q15 / trig_cos_q15: |error| <= 2 LSB of Q15 (6.1e-5) over the whole circle.
//   trig_atan2_b32: |error| < 2e-6 rad for vectors longer than 2^8 (24 CORDIC iterations).
//   trig_sqrt_u32: exact floor(sqrt(v)); trig_hypot: floor-exact while both components are
//   <= 46340, beyond that they are shifted down together with rounding (relative error < 2^-13).
#pragma once
#include <stdint.h>

namespace fd {

// Binary angle: uint32_t where 2^32 is one turn, so wrap-around is free and exact.
constexpr uint32_t kB32HalfTurn = 0x80000000UL;
constexpr uint32_t kB32QuarterTurn = 0x40000000UL;

// sin/cos in Q15; the result is in [-32768, 32768] (32768 = exactly 1.0, hence int32_t): for
// configuration-time uses that need 1.0 exactly (a path's origin).
int32_t trig_sin_q15(uint32_t angle_b32);
int32_t trig_cos_q15(uint32_t angle_b32);
// Both of one angle for the per-tick code, as int16 (so that every product with them is a
// 16 x 16 one): the values of the two calls saturated at +-32767 (1.0 reads 1 - 2^-15, a
// relative error of 3e-5, 0.03 mm a metre).
struct SinCos {
    int16_t s;
    int16_t c;
};
SinCos trig_sincos_q15(uint32_t angle_b32);

// A 16-bit binary angle (2^16 = one turn) from a 32-bit one, rounded to the nearest.
static inline uint16_t trig_b32_to_b16(uint32_t angle_b32) {
    return (uint16_t)((angle_b32 + 0x8000UL) >> 16);
}

// sin and cos of a 16-bit binary angle, Q15 saturated at +-32767: the control path's form (the
// table's 128 segments a quadrant interpolated with a 7-bit position, in 16-bit arithmetic;
// within 2 LSB of the b32 form).
SinCos trig_sincos_b16(uint16_t angle_b16);

// atan2(y, x) as a binary angle; atan2(0, 0) = 0. Any int32 inputs.
uint32_t trig_atan2_b32(int32_t y, int32_t x);

// floor(sqrt(v)).
uint16_t trig_sqrt_u32(uint32_t v);

// sqrt(a^2 + b^2) for any int32 inputs (see accuracy above).
uint32_t trig_hypot(int32_t a, int32_t b);

// A signed binary angle (int32, +-2^31 = +-pi) in radians Q15 (pi = 102944), and back (mod 2 pi).
int32_t trig_b32_to_rad_q15(int32_t angle_b32);
uint32_t trig_rad_q15_to_b32(int32_t rad_q15);
// (int16_t)((trig_b32_to_rad_q15(b) * 1000 + 16384) >> 15): the angle in mrad (telemetry).
int16_t trig_b32_to_mrad(int32_t angle_b32);
// Its second half: (int16_t)((rad_q15 * 1000 + 16384) >> 15) for |rad_q15| < 2^23 (an angle
// already in radians, trig_b32_to_rad_q15's range), so that
// trig_rad_q15_to_mrad(trig_b32_to_rad_q15(b)) = trig_b32_to_mrad(b).
int16_t trig_rad_q15_to_mrad(int32_t rad_q15);

}  // namespace fd
