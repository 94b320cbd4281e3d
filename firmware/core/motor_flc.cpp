// motor_flc.cpp: 1-D lookup over firmware/generated/motor_table.h (the only includer).
#include "motor_flc.h"

#include "interp.h"
#include "motor_table.h"

namespace fd {

namespace mt = motor_table;

static_assert(mt::kNumInputs == 1 && mt::kGrid1 == 1, "motor table must be one-dimensional");
static_assert(mt::kNumOutputs >= 1, "motor table needs an output");
static_assert(mt::kGrid0 >= 2, "at least two nodes");
static_assert(mt::kPosFracBits == 15, "lookup positions are Q15");
static_assert(mt::kIn0MaxQ16 > mt::kIn0MinQ16, "input range");
static_assert(mt::kOutFracBits[0] >= 0 && mt::kOutFracBits[0] <= 15, "output format");

namespace {

// Input range in RPM Q4 (the table's Q16 range shifted down by 12 bits).
constexpr int32_t kMinQ4 = mt::kIn0MinQ16 >> 12;
constexpr int32_t kSpanQ4 = (mt::kIn0MaxQ16 >> 12) - kMinQ4;
static_assert(kSpanQ4 > 0 && kSpanQ4 < 65536, "input span must fit 16 bits in RPM Q4");
// u = (x - min) * 32768 / span computed as ((x - min) * kK + 2^15) >> 16 with kK = 2^31 / span.
constexpr uint32_t kK = (uint32_t)(UINT32_C(0x80000000) / (uint32_t)kSpanQ4);

}  // namespace

int32_t motor_flc_pos_q15(int32_t rpm_q4) {
    int32_t d = rpm_q4 - kMinQ4;
    if (d <= 0) {
        return 0;
    }
    if (d >= kSpanQ4) {
        return 32768;
    }
    // 0 < d < kSpanQ4 < 2^16: a 32 x 16 product (the plain one is a 32 x 32 __mulsi3 on the AVR)
    return (int32_t)(((uint32_t)fx_mul32x16u((int32_t)kK, (uint16_t)d) + 32768UL) >> 16);
}

int32_t motor_flc_lookup(int32_t u0) { return interp_linear(&mt::kTable[0][0], mt::kGrid0, u0); }

int32_t motor_flc_volts_q12(int32_t rpm_q4) {
    // the position is in [0, 32768] (motor_flc_pos_q15): no clip needed
    const int32_t out =
        interp_linear_q15(&mt::kTable[0][0], mt::kGrid0, (uint16_t)motor_flc_pos_q15(rpm_q4));
    const int8_t fb = mt::kOutFracBits[0];
    if (fb >= 12) {
        return out >> (uint8_t)(fb - 12);
    }
    return out * (INT32_C(1) << (uint8_t)(12 - fb));
}

int32_t motor_flc_entry(uint8_t i0) {
    return i0 < mt::kGrid0 ? interp_read(&mt::kTable[0][i0]) : 0;
}
uint8_t motor_flc_grid() { return mt::kGrid0; }
uint32_t motor_flc_table_hash() { return mt::kTableHash32; }

}  // namespace fd
