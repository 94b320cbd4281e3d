// shifts_check.cpp: fx_asr / fx_lsr (firmware/core/fixed.h: the two-halves forms) against the
// plain shifts, for every shift count 0..31 on edge values and a pseudo-random stream. Built and
// run on the host by test_shifts.py; prints the number of mismatches and exits non-zero on any.
#include <stdint.h>
#include <stdio.h>

#include "fixed.h"

namespace {

template <int N>
struct Check {
    static long run(int32_t x) {
        long bad = 0;
        if (fd::fx_asr(x, N) != (x >> N)) ++bad;
        if (fd::fx_lsr((uint32_t)x, N) != ((uint32_t)x >> N)) ++bad;
        return bad + Check<N - 1>::run(x);
    }
};
template <>
struct Check<-1> {
    static long run(int32_t) { return 0; }
};

}  // namespace

int main() {
    static const int32_t edges[] = {0, 1, -1, 2, -2, 127, 128, -128, -129, 255, 256, -256,
                                    32767, 32768, -32768, -32769, 65535, 65536, -65536,
                                    0x7FFFFFFF, INT32_MIN, 0x00FFFFFF, -0x01000000,
                                    0x12345678, -0x12345678};
    long bad = 0;
    for (const int32_t e : edges) bad += Check<31>::run(e);
    uint32_t s = 1;
    for (long i = 0; i < 2000000; ++i) {
        s = s * 1664525U + 1013904223U;
        bad += Check<31>::run((int32_t)s);
    }
    printf("%ld\n", bad);
    return bad != 0;
}
