// telemetry_conv_selftest.cpp: the telemetry conversions of firmware/core/app.cpp (included here,
// so the test sees the helpers of its anonymous namespace) against their plain forms, built on the
// host by test_telemetry_conv.py. Exhaustive over b >> 12 (b32_to_mrad) and every 16-bit argument;
// every boundary, a wide exhaustive range and random values for the int32 arguments.
// Prints "ok" and exits 0, or the first mismatch and exits 1.
#include <math.h>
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
int16_t q4_to_mm(int32_t v) { return (int16_t)floor(v / 16.0 + 0.5); }
int16_t q3_to_mm(int32_t v) { return (int16_t)floor(v / 8.0 + 0.5); }
uint16_t q10_to_milli(int32_t k) { return (uint16_t)floor(k * 1000.0 / 1024.0 + 0.5); }
uint16_t ki_t_to_milli(int32_t k) { return (uint16_t)floor(k * 50.0 * 1000.0 / 65536.0 + 0.5); }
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
    // the 16-bit ones: every argument
    static_assert(fd::kLoopRateHz == 50, "ref::ki_t_to_milli is written for 50 Hz");
    for (int32_t v = -32768; v < 32768; ++v) {
        check("q4_to_mm", v, fd::q4_to_mm((int16_t)v), ref::q4_to_mm(v));
        check("q3_to_mm", v, fd::q3_to_mm((int16_t)v), ref::q3_to_mm(v));
    }
    for (int32_t k = 0; k < 65536; ++k) {
        check("q10_to_milli", k, fd::q10_to_milli((uint16_t)k), ref::q10_to_milli(k));
        check("ki_t_to_milli", k, fd::ki_t_to_milli((uint16_t)k), ref::ki_t_to_milli(k));
    }
    for (int i = 0; i < 20000000; ++i) {
        q10((int32_t)rnd());
    }
    if (g_bad != 0) {
        printf("%d mismatches\n", g_bad);
        return 1;
    }
    printf("ok\n");
    return 0;
}
