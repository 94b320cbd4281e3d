// telemetry_conv_selftest.cpp: the telemetry conversions of firmware/core/app.cpp (included here,
// so the test sees the helpers of its anonymous namespace) against their plain forms, built on the
// host by test_telemetry_conv.py. Exhaustive over b >> 12 (b32_to_mrad) and int16 (q13_to_milli);
// every boundary, a wide exhaustive range and random values for the int32 arguments.
// Prints "ok" and exits 0, or the first mismatch and exits 1.
#include <stdio.h>

#include "app.cpp"
#include "hal_eeprom.h"

namespace fd {  // params.cpp's HAL (never called here)
uint8_t hal_eeprom_read(uint16_t, uint8_t*, uint16_t) { return 0; }
uint8_t hal_eeprom_write(uint16_t, const uint8_t*, uint16_t) { return 0; }
}  // namespace fd

// The plain forms; v + 512 and k * 1000 wrap modulo 2^32 as both targets' code does (written
// out here: signed overflow would let the compiler assume it away).
namespace ref {
using namespace fd;
int32_t q10_to_mm(int32_t v) { return fx_asr((int32_t)((uint32_t)v + 512U), 10); }
int16_t q10_to_mm16(int32_t v) { return fx_sat16(q10_to_mm(v)); }
int16_t b32_to_mrad(int32_t b) { return (int16_t)fx_asr(trig_b32_to_rad_q15(b) * 1000 + 16384, 15); }
uint16_t q8_to_milli(int32_t k) {
    const int64_t c = k < 0 ? 0 : (k > 65535 ? 65535 : k);  // the gain clamped to uint16
    const int64_t m = (c * 1000 + 128) >> 8;
    return (uint16_t)(m > 65535 ? 65535 : m);
}
uint16_t q13_to_milli(int32_t f) { return (uint16_t)fx_clampi(fx_asr(f * 1000 + 4096, 13), 0, 65535); }
}  // namespace ref

namespace {

uint32_t g_rng = 12345;
uint32_t rnd() {
    g_rng ^= g_rng << 13;
    g_rng ^= g_rng >> 17;
    g_rng ^= g_rng << 5;
    return g_rng;
}

int g_bad = 0;
void check(const char* what, int64_t arg, int64_t got, int64_t want) {
    if (got != want && g_bad++ == 0) {
        printf("%s(%lld) = %lld, plain form %lld\n", what, (long long)arg, (long long)got,
               (long long)want);
    }
}

void q10(int32_t v) { check("q10_to_mm16", v, fd::q10_to_mm16(v), ref::q10_to_mm16(v)); }
void q12(int32_t k) { check("q8_to_milli", k, fd::q8_to_milli(k), ref::q8_to_milli(k)); }

}  // namespace

int main() {
    for (int32_t s = -(1 << 19); s < (1 << 19); ++s) {
        static const uint32_t kLow[] = {0U, 0xFFFU, 0x800U};
        for (uint32_t low : kLow) {
            const int32_t b = (int32_t)(((uint32_t)s << 12) | low);
            check("b32_to_mrad", b, fd::trig_b32_to_mrad(b), ref::b32_to_mrad(b));
        }
    }
    for (int32_t f = -32768; f < 32768; ++f) {
        check("q13_to_milli", f, fd::q13_to_milli((int16_t)f), ref::q13_to_milli(f));
    }
    for (int32_t v = -(1 << 27); v <= (1 << 27); ++v) q10(v);
    for (int32_t d = 0; d < (1 << 20); ++d) {
        q10(INT32_MAX - d);
        q10(INT32_MIN + d);
    }
    for (int32_t k = -(1 << 22); k <= (1 << 22); ++k) q12(k);
    // k * 1000 + 2048 (mod 2^32) near 0 and 2^28 and the int32 ends: k around (j 2^32 + e) / 1000.
    for (int64_t j = -500; j <= 500; ++j) {
        static const int64_t kEdge[] = {0, INT64_C(1) << 28, INT64_C(1) << 31};
        for (int64_t e : kEdge) {
            const int64_t k0 = (j * (INT64_C(1) << 32) + e) / 1000;
            for (int64_t k = k0 - 8; k <= k0 + 8; ++k) {
                if (k >= INT32_MIN && k <= INT32_MAX) q12((int32_t)k);
            }
        }
    }
    for (int i = 0; i < 20000000; ++i) {
        const uint32_t r = rnd();
        q10((int32_t)r);
        q12((int32_t)r);
        q12((int32_t)r >> (r & 15));
    }
    if (g_bad != 0) {
        printf("%d mismatches\n", g_bad);
        return 1;
    }
    printf("ok\n");
    return 0;
}
