// gain_scheduler.cpp: bilinear lookup over firmware/generated/gain_table.h (the only includer).
#include "gain_scheduler.h"

#include "gain_table.h"
#include "interp.h"

namespace fd {

namespace gt = gain_table;

static_assert(gt::kNumInputs == 2, "gain table must have two inputs (e, de)");
static_assert(gt::kNumOutputs == 3, "gain table must have three outputs (dKp, dKi, dKd)");
static_assert(gt::kGrid0 >= 2 && gt::kGrid1 >= 2, "at least two nodes per axis");
static_assert(gt::kPosFracBits == 15, "lookup positions are Q15");
// Every output's values span less than 2^15 (the generator's declared output ranges, in Q16,
// scaled to the stored format): neighbours differ by at most 32767, so the cell blends take
// interp_lerp16_near's one product.
constexpr bool span_fits_int16(uint8_t o) {
    return o >= gt::kNumOutputs ||
           (gt::kOutFracBits[o] <= 16 &&
            ((gt::kOutMaxQ16[o] - gt::kOutMinQ16[o]) >> (16 - gt::kOutFracBits[o])) <= 32767 &&
            span_fits_int16((uint8_t)(o + 1U)));
}
static_assert(span_fits_int16(0), "a gain factor's range spans 2^15 or more: use interp_lerp16");
static_assert(gt::kIn0MinQ16 == -65536 && gt::kIn0MaxQ16 == 65536,
              "input 0 must be normalised to [-1, 1] (the core maps e/e_max onto it)");
static_assert(gt::kIn1MinQ16 == -65536 && gt::kIn1MaxQ16 == 65536,
              "input 1 must be normalised to [-1, 1] (the core maps de/de_max onto it)");

namespace {

// Stored value -> Q13 factor (shift left or right by the difference of fractional bits).
__attribute__((always_inline)) inline int16_t to_q13(int32_t stored, int8_t frac_bits) {
    int32_t v = stored;
    if (frac_bits > 13) {
        const uint8_t s = (uint8_t)(frac_bits - 13);
        v = (v + (INT32_C(1) << (s - 1U))) >> s;
    } else if (frac_bits < 13) {
        v = v * (INT32_C(1) << (uint8_t)(13 - frac_bits));
    }
    if (v < 0) {
        v = 0;  // a gain factor is never negative
    } else if (v > 32767) {
        v = 32767;
    }
    return (int16_t)v;
}

// to_q13 of an int16 value (a blend of the table) for frac_bits >= 13 in 16-bit operations (the
// others take to_q13): (v + 2^(s-1)) >> s = (v >> s) + bit s-1 of v (v = q 2^s + r with
// 0 <= r < 2^s: (r + 2^(s-1)) >> s is that bit), in [-2^15 >> s, 2^15 >> s], so only the
// clamp at 0 can apply for s >= 1; for s = 0 (Q13 already) v <= 32767 and the same holds.
__attribute__((always_inline)) inline int16_t to_q13_16(int16_t v, int8_t frac_bits) {
    if (frac_bits < 13 || frac_bits > 28) {
        return to_q13(v, frac_bits);
    }
    const uint8_t s = (uint8_t)(frac_bits - 13);
    int16_t r = v;
    if (s > 0U) {
        r = (int16_t)((v >> s) + ((v >> (s - 1U)) & 1));
    }
    return r < 0 ? (int16_t)0 : r;
}

}  // namespace

int32_t gain_scheduler_lookup(uint8_t output, int32_t u0, int32_t u1) {
    if (output >= gt::kNumOutputs) {
        return 0;
    }
    return interp_bilinear(&gt::kTable[output][0], gt::kGrid0, gt::kGrid1, u0, u1);
}

namespace {

// An int8 table (the firmware's: factors in Q5 / Q6, steps of 1/32 and 1/64) is blended at Q12:
// each node is widened first (times 2^(12 - frac_bits), a byte product), so the factor moves
// smoothly between the nodes instead of in steps of the stored LSB; the blend is then doubled to
// Q13. An int16 table (frac_bits >= 13) is blended as stored and rounded to Q13 (to_q13_16).
constexpr bool kWidened = sizeof(gt::value_t) == 1;
constexpr int8_t kBlendFracBits = 12;
constexpr bool frac_bits_fit(uint8_t o) {
    return o >= gt::kNumOutputs ||
           (gt::kOutFracBits[o] >= 5 && gt::kOutFracBits[o] <= kBlendFracBits &&
            frac_bits_fit((uint8_t)(o + 1U)));
}
static_assert(!kWidened || frac_bits_fit(0),
              "an int8 table's outputs need 5..12 fraction bits (widened to Q12 by a byte factor)");
// The widening factor of output o (1 for an int16 table), <= 128.
constexpr uint8_t widen(uint8_t o) {
    return kWidened ? (uint8_t)(1U << (uint8_t)(kBlendFracBits - gt::kOutFracBits[o])) : 1U;
}

// One output at a shared cell: the same values as interp_bilinear on the widened nodes, on int16
// values (nodes and their blends, see interp_lerp16_near: int8 x 128 spans less than 2^15).
__attribute__((always_inline)) inline int16_t cell_lookup(const gt::value_t* t, uint16_t f0,
                                                          uint16_t f1, uint8_t w) {
    const int16_t a = (int16_t)((int16_t)interp_read(t) * w);
    const int16_t b = (int16_t)((int16_t)interp_read(t + gt::kGrid1) * w);
    const int16_t c = (int16_t)((int16_t)interp_read(t + 1U) * w);
    const int16_t d = (int16_t)((int16_t)interp_read(t + gt::kGrid1 + 1U) * w);
    const int16_t v0 = interp_lerp16_near(a, b, f0);
    const int16_t v1 = interp_lerp16_near(c, d, f0);
    return interp_lerp16_near(v0, v1, f1);
}

// A blend -> the Q13 factor, >= 0.
__attribute__((always_inline)) inline int16_t factor_q13(int16_t v, uint8_t o) {
    if (!kWidened) {
        return to_q13_16(v, gt::kOutFracBits[o]);
    }
    return v < 0 ? (int16_t)0 : (int16_t)(v * 2);  // Q12 -> Q13 (|v| <= 2^15 / 2^(12-7) x 2^7)
}

}  // namespace

GainFactors gain_scheduler_eval(int32_t e_q15, int32_t de_q15) {
    // The cell and its weights are computed once for the three outputs (bit-identical to three
    // gain_scheduler_lookup calls on the widened table).
    const InterpAxis a0 = interp_axis_signed_q15(e_q15, gt::kGrid0);
    const InterpAxis a1 = interp_axis_signed_q15(de_q15, gt::kGrid1);
    const uint16_t base = (uint16_t)(a0.cell * (uint16_t)gt::kGrid1 + a1.cell);
    // one loop body for the three outputs (a call per output would pay -mcall-prologues' full
    // register save each time; three inlined copies cost flash)
    int16_t v[gt::kNumOutputs];
    const gt::value_t* t = &gt::kTable[0][base];
    for (uint8_t o = 0; o < gt::kNumOutputs; ++o) {
        v[o] = cell_lookup(t, a0.f, a1.f, o == 0 ? widen(0) : o == 1 ? widen(1) : widen(2));
        t += gt::kGrid0 * gt::kGrid1;
    }
    GainFactors g;
    g.kp_q13 = factor_q13(v[gt::kOut_dKp], gt::kOut_dKp);
    g.ki_q13 = factor_q13(v[gt::kOut_dKi], gt::kOut_dKi);
    g.kd_q13 = factor_q13(v[gt::kOut_dKd], gt::kOut_dKd);
    return g;
}

int32_t gain_scheduler_entry(uint8_t output, uint8_t i0, uint8_t i1) {
    if (output >= gt::kNumOutputs || i0 >= gt::kGrid0 || i1 >= gt::kGrid1) {
        return 0;
    }
    return interp_read(&gt::kTable[output][(uint16_t)(i0 * (uint16_t)gt::kGrid1 + i1)]);
}

uint8_t gain_scheduler_grid(uint8_t axis) { return axis == 0 ? gt::kGrid0 : gt::kGrid1; }
uint8_t gain_scheduler_num_outputs() { return gt::kNumOutputs; }
int8_t gain_scheduler_out_frac_bits(uint8_t output) {
    return output < gt::kNumOutputs ? gt::kOutFracBits[output] : 0;
}
uint32_t gain_scheduler_table_hash() { return gt::kTableHash32; }

}  // namespace fd
