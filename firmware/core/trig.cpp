// trig.cpp: integer sin/cos (quarter-wave table + linear interpolation), atan2 (CORDIC), sqrt.
#include "trig.h"

#include "fd_pgm.h"
#include "fixed.h"

// kSinQ15[i] = round(32768 * sin(i * (pi/2) / 128)), i = 0..128 (python3: see docs/control-law.md).
// C linkage: the AVR trig_sincos_q15 (assembly) reads it by name. Increasing, and consecutive
// entries differ by 2 ... 402 (< 2^9): the interpolation's difference fits 9 bits. Entry 129
// (32768 again) is a pad: the assembly interpolates at idx 128 too (r = 2^30, frac 0: t0
// exactly) instead of testing for it; the C form never reads it.
extern "C" {
extern const uint16_t fd_sin_q15_tab[130];
__attribute__((used)) const uint16_t fd_sin_q15_tab[130] FD_PROGMEM = {
    0, 402, 804, 1206, 1608, 2009, 2411, 2811, 3212, 3612, 4011, 4410,
    4808, 5205, 5602, 5998, 6393, 6787, 7180, 7571, 7962, 8351, 8740, 9127,
    9512, 9896, 10279, 10660, 11039, 11417, 11793, 12167, 12540, 12910, 13279, 13646,
    14010, 14373, 14733, 15091, 15447, 15800, 16151, 16500, 16846, 17190, 17531, 17869,
    18205, 18538, 18868, 19195, 19520, 19841, 20160, 20475, 20788, 21097, 21403, 21706,
    22006, 22302, 22595, 22884, 23170, 23453, 23732, 24008, 24279, 24548, 24812, 25073,
    25330, 25583, 25833, 26078, 26320, 26557, 26791, 27020, 27246, 27467, 27684, 27897,
    28106, 28311, 28511, 28707, 28899, 29086, 29269, 29448, 29622, 29792, 29957, 30118,
    30274, 30425, 30572, 30715, 30853, 30986, 31114, 31238, 31357, 31471, 31581, 31686,
    31786, 31881, 31972, 32058, 32138, 32214, 32286, 32352, 32413, 32470, 32522, 32568,
    32610, 32647, 32679, 32706, 32729, 32746, 32758, 32766, 32768, 32768,
};
}

namespace fd {

namespace {

// kAtanB32[i] = round(atan(2^-i) / (2 pi) * 2^32): CORDIC micro-rotation angles in binary angle.
const uint32_t kAtanB32[24] FD_PROGMEM = {
    536870912UL, 316933406UL, 167458907UL, 85004756UL, 42667331UL, 21354465UL,
    10679838UL, 5340245UL, 2670163UL, 1335087UL, 667544UL, 333772UL,
    166886UL, 83443UL, 41722UL, 20861UL, 10430UL, 5215UL,
    2608UL, 1304UL, 652UL, 326UL, 163UL, 81UL,
};

}  // namespace

#if defined(__AVR__) && defined(__AVR_HAVE_MUL__)
// sin and cos of one angle together, the values of the portable trig_sin_q15 below (cos(a) =
// sin(a + 2^30): the same r = a mod 2^30, mirrored for the one of the two that the portable
// form mirrors), register-only (no -mcall-prologues save, no table read twice for a quadrant
// shuffle). Called by trig_sincos_q15 (trig.h) from inline assembly: angle in r25:r22, s out
// in r21:r18, c in r25:r22; clobbers r0 r26 r27 r30 r31 besides, r1 zero on return. The local routine 5:
// takes the bytes 1..3 of r in [0, 2^30] in r23 r24 r25 and returns the magnitude
// t0 + ((t1 - t0) frac + 2^14) >> 15 in r25:r24 (32768 for r = 2^30: the pad entry, no test;
// the rounding by subi/sbci, the 9-bit shift's carry added to t0's high byte), clobbering r0 r1
// r22 r23 r26 r27 r30 r31: idx = r >> 23 = byte 3 << 1 | bit 23, frac = (r >> 8) & 0x7FFF; the product
// d frac < 2^24 (d < 2^9: its high byte is 0 or 1) needs no byte 0 (nothing is added there).
// tests/firmware/test_outer_avr.py checks it in simavr against the host's portable form.
extern "C" __attribute__((naked, noinline, used)) void fd_trig_sincos_q15_asm() {
    __asm__ volatile(
        "mov  r18, r25\n\t"   // T = top byte (quadrant in bits 7, 6)
        "andi r25, 0x3F\n\t"  // m = a mod 2^30 = r25:r22
        "clr  r26\n\t"        // n = 2^30 - m: bytes 1..3 in r19 r20 r21
        "clr  r19\n\t"
        "clr  r20\n\t"
        "ldi  r21, 0x40\n\t"
        "sub  r26, r22\n\t"
        "sbc  r19, r23\n\t"
        "sbc  r20, r24\n\t"
        "sbc  r21, r25\n\t"
        "sbrs r18, 6\n\t"     // quadrant 1 or 3: sin takes n, cos takes m (else the reverse)
        "rjmp 1f\n\t"
        "mov  r26, r23\n\t"
        "mov  r23, r19\n\t"
        "mov  r19, r26\n\t"
        "movw r30, r24\n\t"
        "movw r24, r20\n\t"
        "movw r20, r30\n\t"
        "1:\n\t"
        "rcall 5f\n\t"        // sin magnitude -> r25:r24
        "movw r30, r24\n\t"
        "mov  r23, r19\n\t"   // cos input
        "movw r24, r20\n\t"
        "movw r20, r30\n\t"   // sin magnitude -> r21:r20
        "rcall 5f\n\t"        // cos magnitude -> r25:r24
        "mov  r26, r18\n\t"   // T
        "movw r18, r20\n\t"   // s = +magnitude
        "clr  r20\n\t"
        "clr  r21\n\t"
        "sbrs r26, 7\n\t"     // sin < 0 in quadrants 2, 3
        "rjmp 2f\n\t"
        "com  r21\n\t"
        "com  r20\n\t"
        "com  r19\n\t"
        "neg  r18\n\t"
        "sbci r19, 0xFF\n\t"
        "sbci r20, 0xFF\n\t"
        "sbci r21, 0xFF\n\t"
        "2:\n\t"
        "movw r22, r24\n\t"   // c = +magnitude
        "clr  r24\n\t"
        "clr  r25\n\t"
        "mov  r27, r26\n\t"   // cos < 0 in quadrants 1, 2: bit 7 xor bit 6
        "lsl  r27\n\t"
        "eor  r27, r26\n\t"
        "sbrs r27, 7\n\t"
        "ret\n\t"
        "com  r25\n\t"
        "com  r24\n\t"
        "com  r23\n\t"
        "neg  r22\n\t"
        "sbci r23, 0xFF\n\t"
        "sbci r24, 0xFF\n\t"
        "sbci r25, 0xFF\n\t"
        "ret\n\t"
        // magnitude of sin for r in [0, 2^30], bytes 1..3 in r23 r24 r25
        "5:\n\t"
        "lsl  r24\n\t"        // C = bit 23
        "rol  r25\n\t"        // idx = r >> 23 (0..128)
        "lsr  r24\n\t"        // frac = r24:r23 (15 bits)
        "mov  r30, r25\n\t"   // Z = &table[idx] (2 idx <= 256: the carry into r31)
        "clr  r31\n\t"
        "lsl  r30\n\t"
        "rol  r31\n\t"
        "subi r30, lo8(-(fd_sin_q15_tab))\n\t"
        "sbci r31, hi8(-(fd_sin_q15_tab))\n\t"
        "lpm  r26, Z+\n\t"    // t0 = r27:r26
        "lpm  r27, Z+\n\t"
        "lpm  r22, Z+\n\t"    // t1 = r31:r22 (idx 128: the pad entry, frac = 0)
        "lpm  r31, Z\n\t"
        "sub  r22, r26\n\t"   // d = t1 - t0 = r31:r22, r31 in {0, 1}
        "sbc  r31, r27\n\t"
        "mul  r22, r23\n\t"   // dL fracL: only its high byte (P1) is kept
        "mov  r30, r1\n\t"
        "clr  r25\n\t"        // P2
        "mul  r22, r24\n\t"   // dL fracH @1
        "add  r30, r0\n\t"
        "adc  r25, r1\n\t"
        "sbrs r31, 0\n\t"
        "rjmp 7f\n\t"
        "add  r30, r23\n\t"   // dH = 1: + frac @1
        "adc  r25, r24\n\t"
        "7:\n\t"
        "clr  r1\n\t"
        "subi r30, 0xC0\n\t"  // + 2^14 (bit 6 of P1); d frac + 2^14 < 2^24
        "sbci r25, 0xFF\n\t"
        "lsl  r30\n\t"        // >> 15: C:r25 = bits 23..15
        "rol  r25\n\t"
        "adc  r27, r1\n\t"    // t0 + that
        "add  r26, r25\n\t"
        "adc  r27, r1\n\t"
        "movw r24, r26\n\t"
        "ret\n\t");
}

int32_t trig_sin_q15(uint32_t angle_b32) { return trig_sincos_q15(angle_b32).s; }
int32_t trig_cos_q15(uint32_t angle_b32) { return trig_sincos_q15(angle_b32).c; }
#else
int32_t trig_sin_q15(uint32_t angle_b32) {
    // Byte-wise extraction (no 32-bit shifts by 30/23, which loop on the AVR):
    // quadrant = angle >> 30, idx = r >> 23 = (r >> 16) >> 7, frac = (r >> 8) & 0x7FFF.
    // quadrant bits tested in the top byte (a ">> 6" of it was compiled as a 6-step loop)
    const uint8_t top = (uint8_t)(angle_b32 >> 24);
    uint32_t r = angle_b32 & 0x3FFFFFFFUL;
    if (top & 0x40U) {
        r = 0x40000000UL - r;  // mirror: sin(pi/2 + x) = sin(pi/2 - x)
    }
    const uint8_t idx = (uint8_t)((uint16_t)(r >> 16) >> 7);  // 0..128
    int32_t v;
    if (idx >= 128U) {
        v = 32768;
    } else {
        const int16_t t0 = (int16_t)fd_pgm_read_u16(&fd_sin_q15_tab[idx]);
        const int16_t t1 = (int16_t)fd_pgm_read_u16(&fd_sin_q15_tab[idx + 1U]);
        // Q15 position inside the segment; t1 - t0 <= 402: a 16 x 16 product
        const int16_t frac = (int16_t)((uint16_t)(r >> 8) & 0x7FFFU);
        v = t0 + fx_asr(fx_mul16((int16_t)(t1 - t0), frac) + 16384, 15);
    }
    return (top & 0x80U) ? -v : v;
}

int32_t trig_cos_q15(uint32_t angle_b32) { return trig_sin_q15(angle_b32 + 0x40000000UL); }

SinCos trig_sincos_q15(uint32_t angle_b32) {
    SinCos r;
    r.s = trig_sin_q15(angle_b32);
    r.c = trig_cos_q15(angle_b32);
    return r;
}
#endif

uint32_t trig_atan2_b32(int32_t y, int32_t x) {
    if (x == 0 && y == 0) {
        return 0;
    }
    // Pre-rotate into the right half plane (|angle| <= 90 deg) and scale so that the CORDIC
    // growth (x 1.647) cannot overflow: inputs are shifted down to at most 2^29 in magnitude.
    uint32_t angle = 0;
    if (x < 0) {
        // rotate by 180 deg: (x, y) -> (-x, -y); INT32_MIN cannot be negated, so halve first then
        // (the loss of one bit is irrelevant at that magnitude).
        if (x == INT32_MIN || y == INT32_MIN) {
            x >>= 1;
            y >>= 1;
        }
        x = -x;
        y = -y;
        angle = 0x80000000UL;
    }
    if (y == 0) {
        return angle;  // exact on the axis (CORDIC would leave a residue of a few units)
    }
    const int32_t hi = INT32_C(1) << 29;
    const int32_t lo = INT32_C(1) << 28;
    while (x > hi || y > hi || y < -hi) {
        x >>= 1;
        y >>= 1;
    }
    // Scale small vectors up for resolution.
    while (x < lo && y < lo && y > -lo) {
        x *= 2;  // not <<: left-shifting a negative value is undefined in C++14
        y *= 2;
    }
    for (uint8_t i = 0; i < 24U; ++i) {
        const int32_t xs = x >> i;
        const int32_t ys = y >> i;
        const uint32_t a = fd_pgm_read_u32(&kAtanB32[i]);
        if (y > 0) {
            x += ys;
            y -= xs;
            angle += a;
        } else {
            x -= ys;
            y += xs;
            angle -= a;
        }
    }
    return angle;
}

#if defined(__AVR__) && defined(__AVR_HAVE_MUL__)
// The portable algorithm below in registers (a leaf without saves; inlined C spilled the loop's
// values to the stack): when v < 2^16 the root is the 8-bit stage on v itself (< 256). Stage
// one: X = v >> 16 (or v), h = the largest 8-bit t with t^2 <= X (8 x 8 products). Stage two:
// r = h:l, the largest l with (256 h + l)^2 <= v, the square from three 8 x 8 products
// (h^2 2^16 + 2 h l 2^8 + l^2). avr-gcc ABI: v in r25:r22, root in r25:r24; r16 saved (a zero).
// tests/firmware/test_outer_avr.py checks it in simavr against the exact floor(sqrt(v)).
__attribute__((naked, noinline)) uint16_t trig_sqrt_u32(uint32_t v) {
    (void)v;
    __asm__ volatile(
        "movw r26, r24\n\t"  // X = v >> 16
        "clr  r21\n\t"
        "cp   r24, r1\n\t"
        "cpc  r25, r1\n\t"
        "brne 1f\n\t"
        "movw r26, r22\n\t"  // v < 2^16: X = v, the root is stage one's
        "inc  r21\n\t"
        "1:\n\t"
        "clr  r20\n\t"       // h
        "ldi  r19, 0x80\n\t" // trial bit
        "2:\n\t"
        "mov  r18, r20\n\t"
        "or   r18, r19\n\t"
        "mul  r18, r18\n\t"
        "cp   r26, r0\n\t"
        "cpc  r27, r1\n\t"
        "brlo 3f\n\t"
        "mov  r20, r18\n\t"
        "3:\n\t"
        "lsr  r19\n\t"
        "brne 2b\n\t"
        "clr  r1\n\t"
        "tst  r21\n\t"
        "breq 4f\n\t"
        "mov  r24, r20\n\t"
        "clr  r25\n\t"
        "ret\n\t"
        "4:\n\t"
        "push r16\n\t"
        "clr  r16\n\t"
        "mov  r31, r20\n\t"  // tH = h
        "clr  r30\n\t"       // l
        "ldi  r19, 0x80\n\t"
        "5:\n\t"
        "mov  r18, r30\n\t"  // tL = l | bit
        "or   r18, r19\n\t"
        "mul  r31, r31\n\t"  // tH^2 @2
        "movw r26, r0\n\t"
        "mul  r18, r18\n\t"  // tL^2 @0
        "movw r20, r0\n\t"
        "mul  r31, r18\n\t"  // 2 tH tL @1
        "add  r21, r0\n\t"
        "adc  r26, r1\n\t"
        "adc  r27, r16\n\t"
        "add  r21, r0\n\t"
        "adc  r26, r1\n\t"
        "adc  r27, r16\n\t"
        "cp   r22, r20\n\t"  // v >= t^2 ?
        "cpc  r23, r21\n\t"
        "cpc  r24, r26\n\t"
        "cpc  r25, r27\n\t"
        "brlo 6f\n\t"
        "mov  r30, r18\n\t"
        "6:\n\t"
        "lsr  r19\n\t"
        "brne 5b\n\t"
        "clr  r1\n\t"
        "pop  r16\n\t"
        "mov  r24, r30\n\t"
        "mov  r25, r31\n\t"
        "ret\n\t");
}
#else
uint16_t trig_sqrt_u32(uint32_t v) {
    // The root r = floor(sqrt(v)) < 2^16 bit by bit from the top, a bit kept when the square of
    // the trial value is <= v (so r is the largest value with r^2 <= v). Its high byte is
    // floor(sqrt(floor(v / 2^16))) (floor(sqrt(floor(x))) = floor(sqrt(x))): 8 x 8 products
    // against the high half of v; the low byte 16 x 16 products against v. No 32-bit shift loop.
    const uint16_t vh = (uint16_t)(v >> 16);
    uint8_t h = 0;
    for (uint8_t bit = 0x80U; bit != 0; bit = (uint8_t)(bit >> 1)) {
        const uint8_t t = (uint8_t)(h | bit);
        if ((uint16_t)((uint16_t)t * t) <= vh) {
            h = t;
        }
    }
    uint16_t r = (uint16_t)((uint16_t)h << 8);
    for (uint8_t bit = 0x80U; bit != 0; bit = (uint8_t)(bit >> 1)) {
        const uint16_t t = (uint16_t)(r | bit);
        if (fx_mulu16(t, t) <= v) {
            r = t;
        }
    }
    return r;
}
#endif

uint32_t trig_hypot(int32_t a, int32_t b) {
    uint32_t ua = (uint32_t)(a < 0 ? -a : a);
    uint32_t ub = (uint32_t)(b < 0 ? -b : b);
    uint8_t shift = 0;
    // Keep a^2 + b^2 inside 32 bits: both at most 46340 (2 * 46340^2 < 2^32); round when shifting.
    while (ua > 46340UL || ub > 46340UL) {
        ua = (ua + 1U) >> 1;
        ub = (ub + 1U) >> 1;
        ++shift;
    }
    // ua, ub <= 46340 < 2^16: 16 x 16 products (exact)
    return (uint32_t)trig_sqrt_u32(fx_mulu16((uint16_t)ua, (uint16_t)ua) +
                                   fx_mulu16((uint16_t)ub, (uint16_t)ub))
           << shift;
}

#if defined(__AVR__) && defined(__AVR_HAVE_MUL__)
// The value of the portable form below: t = b32 >> 12 (bytes 1..3 shifted right by 4: |t| <
// 2^19), P = t 3217 mod 2^32 (six 8 x 8 partial products, the top byte of t signed: |P| < 2^31
// so the low 32 bits are the product), (P + 2^13) >> 14 = bytes 1..3 of P + 2^13 (sign-extended)
// shifted left by 2, taking bytes 2..4. avr-gcc ABI: angle in r25:r22, result r25:r22; only
// call-clobbered registers, r1 zero on return. tests/firmware/test_outer_avr.py checks it in
// simavr against the definition round((b32 >> 12) 6434 / 2^15).
__attribute__((naked, noinline)) int32_t trig_b32_to_rad_q15(int32_t angle_b32) {
    (void)angle_b32;
    __asm__ volatile(
        "asr  r25\n\t"       // t = r25:r24:r23 >> 4 (T2 T1 T0)
        "ror  r24\n\t"
        "ror  r23\n\t"
        "asr  r25\n\t"
        "ror  r24\n\t"
        "ror  r23\n\t"
        "asr  r25\n\t"
        "ror  r24\n\t"
        "ror  r23\n\t"
        "asr  r25\n\t"
        "ror  r24\n\t"
        "ror  r23\n\t"
        "mov  r21, r25\n\t"  // T2 (mulsu takes r16..r23)
        "ldi  r18, 0x91\n\t" // 3217 = 0x0C91 (K1 K0)
        "ldi  r19, 0x0C\n\t"
        "clr  r22\n\t"       // zero
        "mul  r23, r18\n\t"  // T0 K0 @0 -> P1 (P0 is not needed: nothing else lands there)
        "mov  r20, r1\n\t"
        "mul  r24, r19\n\t"  // T1 K1 @2 -> P2 P3
        "movw r26, r0\n\t"
        "mul  r23, r19\n\t"  // T0 K1 @1
        "add  r20, r0\n\t"
        "adc  r26, r1\n\t"
        "adc  r27, r22\n\t"
        "mul  r24, r18\n\t"  // T1 K0 @1
        "add  r20, r0\n\t"
        "adc  r26, r1\n\t"
        "adc  r27, r22\n\t"
        "mulsu r21, r18\n\t" // T2 K0 @2 (signed; above byte 3 dropped)
        "add  r26, r0\n\t"
        "adc  r27, r1\n\t"
        "mulsu r21, r19\n\t" // T2 K1 @3
        "add  r27, r0\n\t"
        "clr  r1\n\t"
        "subi r20, 0xE0\n\t" // + 2^13 = 0x20 at P1
        "sbci r26, 0xFF\n\t"
        "sbci r27, 0xFF\n\t"
        "mov  r24, r27\n\t"  // S = sign of P
        "lsl  r24\n\t"
        "sbc  r24, r24\n\t"
        "lsl  r20\n\t"       // (P3 P2 P1, S) << 2
        "rol  r26\n\t"
        "rol  r27\n\t"
        "rol  r24\n\t"
        "lsl  r20\n\t"
        "rol  r26\n\t"
        "rol  r27\n\t"
        "rol  r24\n\t"
        "mov  r22, r26\n\t"  // result = S P3 P2 (sign-extended)
        "mov  r23, r27\n\t"
        "mov  r25, r24\n\t"
        "lsl  r25\n\t"
        "sbc  r25, r25\n\t"
        "ret\n\t");
}
#else
int32_t trig_b32_to_rad_q15(int32_t angle_b32) {
    // rad = b32 * 2 pi / 2^32; in Q15: b32 * pi / 2^16 = (b32 >> 12) * (pi * 2^11) >> 15 ... done
    // in two steps to keep 32-bit products: (b32 >> 12) has |.| <= 2^19, pi*2^11 = 6434 (13 bits).
    // (b32 >> 12) * 6434 needs up to 34 bits: fx_mul_q15 gives the exact round((b32 >> 12) * 6434
    // / 2^15) in 32-bit arithmetic. (The former "(b32 >> 12) * 6434L" was 64-bit on the host but
    // overflowed 32-bit long on the AVR for |angle| > ~2 rad.)
    // round((b32 >> 12) 6434 / 2^15) = floor((2 (t 3217 + 2^13)) / 2^15) = (t 3217 + 2^13) >> 14
    // with t = b32 >> 12 (|t| <= 2^19, so |t 3217| < 1.7e9 < 2^31): one 32 x 16 product.
    return fx_asr(fx_mul32x16(fx_asr(angle_b32, 12), 3217) + 8192, 14);
}
#endif

#if defined(__AVR__) && defined(__AVR_HAVE_MUL__)
// The value of the C form below, register-only (the C form took ~145 cycles a call with two
// libgcc products and a 6-register save): X = t 6434 + (u + 4) 2^8 + 146 u from four 8 x 8
// products (t signed: AVR201's signed partial products), r = X >> 11 = bytes 1..3 of X shifted
// right by 3 (24 bits: |r| <= 102944), then W = r 1000 + 2^14 mod 2^32 from five products (r's
// top byte signed; nothing lands at byte 0 but R0 1000's own low byte, so only its high byte is
// kept), and the result is bits 15..30 of W (bytes 1..3 shifted left by 1, taking bytes 2, 3).
// avr-gcc ABI: b in r25:r22, result r25:r24; only call-clobbered registers, r1 zero on return.
// tests/firmware/test_outer_avr.py checks it in simavr against the definition.
__attribute__((naked, noinline)) int16_t trig_b32_to_mrad(int32_t angle_b32) {
    (void)angle_b32;
    __asm__ volatile(
        "clr  r27\n\t"        // zero
        "mov  r26, r23\n\t"   // u = bits 12..15
        "swap r26\n\t"
        "andi r26, 0x0F\n\t"
        "mov  r23, r25\n\t"   // tH (mulsu takes r16..r23), tL = r24
        "ldi  r22, 0x22\n\t"  // 6434 = 0x1922 (K1 K0)
        "ldi  r21, 0x19\n\t"
        "mul  r24, r22\n\t"   // tL K0 @0 -> X1 X0 = r19 r18
        "movw r18, r0\n\t"
        "mulsu r23, r21\n\t"  // tH K1 @2 -> X3 X2 = r31 r30
        "movw r30, r0\n\t"
        "mul  r24, r21\n\t"   // tL K1 @1
        "add  r19, r0\n\t"
        "adc  r30, r1\n\t"
        "adc  r31, r27\n\t"
        "mulsu r23, r22\n\t"  // tH K0 @1 (C = sign: extend into X3)
        "sbc  r31, r27\n\t"
        "add  r19, r0\n\t"
        "adc  r30, r1\n\t"
        "adc  r31, r27\n\t"
        "ldi  r22, 0x92\n\t"  // + 1024 + 402 u = (u + 4) 2^8 + 0x92 u
        "mul  r26, r22\n\t"
        "subi r26, 0xFC\n\t"  // u + 4 <= 19
        "add  r18, r0\n\t"
        "adc  r19, r1\n\t"
        "adc  r30, r27\n\t"
        "adc  r31, r27\n\t"
        "add  r19, r26\n\t"
        "adc  r30, r27\n\t"
        "adc  r31, r27\n\t"
        "asr  r31\n\t"        // r = (X3 X2 X1) >> 3 = R2 R1 R0 (r31 r30 r19)
        "ror  r30\n\t"
        "ror  r19\n\t"
        "asr  r31\n\t"
        "ror  r30\n\t"
        "ror  r19\n\t"
        "asr  r31\n\t"
        "ror  r30\n\t"
        "ror  r19\n"
        "fd_trig_mrad_tail:\n\t"  // trig_rad_q15_to_mrad enters here (R, r27 = 0)
        "mov  r23, r31\n\t"   // R2 (signed, for mulsu)
        "ldi  r22, 0xE8\n\t"  // 1000 = 0x03E8 (M1 M0)
        "ldi  r21, 0x03\n\t"
        "mul  r19, r22\n\t"   // R0 M0 @0: its high byte is W1 (r18)
        "mov  r18, r1\n\t"
        "mul  r30, r21\n\t"   // R1 M1 @2 -> W3 W2 = r25 r24
        "movw r24, r0\n\t"
        "mul  r19, r21\n\t"   // R0 M1 @1
        "add  r18, r0\n\t"
        "adc  r24, r1\n\t"
        "adc  r25, r27\n\t"
        "mul  r30, r22\n\t"   // R1 M0 @1
        "add  r18, r0\n\t"
        "adc  r24, r1\n\t"
        "adc  r25, r27\n\t"
        "mulsu r23, r22\n\t"  // R2 M0 @2 (signed; above byte 3 dropped)
        "add  r24, r0\n\t"
        "adc  r25, r1\n\t"
        "mul  r23, r21\n\t"   // R2 M1 @3 (low byte: the same signed or not)
        "add  r25, r0\n\t"
        "clr  r1\n\t"
        "subi r18, 0xC0\n\t"  // + 2^14 = 0x40 at W1
        "sbci r24, 0xFF\n\t"
        "sbci r25, 0xFF\n\t"
        "lsl  r18\n\t"        // bits 15..30
        "rol  r24\n\t"
        "rol  r25\n\t"
        "ret\n\t"
        ".global fd_trig_mrad_tail\n\t");
}

// r's low three bytes as R2 R1 R0 (|r| < 2^23), then trig_b32_to_mrad's second half. avr-gcc
// ABI: r in r25:r22, result r25:r24; the registers of trig_b32_to_mrad.
__attribute__((naked, noinline)) int16_t trig_rad_q15_to_mrad(int32_t rad_q15) {
    (void)rad_q15;
    __asm__ volatile(
        "clr  r27\n\t"
        "mov  r19, r22\n\t"
        "mov  r30, r23\n\t"
        "mov  r31, r24\n\t"
        "jmp  fd_trig_mrad_tail\n\t");
}
#else
int16_t trig_rad_q15_to_mrad(int32_t rad_q15) {
    const uint32_t w = (uint32_t)fx_mul32x16(rad_q15, 1000) + 16384U;
    return (int16_t)(((uint16_t)(w >> 16) << 1) | ((uint16_t)w >> 15));
}

int16_t trig_b32_to_mrad(int32_t angle_b32) {
    // With s = b >> 12 = 16 t + u (t = b >> 16, u = bits 12..15), trig_b32_to_rad_q15's
    // round((s * 6434) / 2^15) is r = (t * 6434 + floor((u * 6434 + 16384) / 16)) >> 11, a
    // 16 x 16 product; 1024 + 402 u in place of that floor (1024 + floor(u * 3217 / 8)) changes r
    // for some b but the result for none (tests/core/test_telemetry_conv.py is exhaustive). Then
    // (r * 1000 + 16384) >> 15 as written (|r| <= 102944), of which only the low 16 bits (bits
    // 15..30 of the sum) are kept.
    int16_t t = (int16_t)(angle_b32 >> 16);
    FD_OPAQUE(t);  // a 16 x 16 product (gcc would multiply the sign-extended 32-bit value)
    const uint8_t u = (uint8_t)((uint16_t)angle_b32 >> 12);
    return trig_rad_q15_to_mrad(
        fx_asr((int32_t)t * 6434 + (int32_t)(1024U + (uint16_t)u * 402U), 11));
}
#endif

uint32_t trig_rad_q15_to_b32(int32_t rad_q15) {
    // b32 = rad_q15 * 2^17 / (2 pi) = rad_q15 * 20860.757. The integer part is multiplied modulo
    // 2^32 (an angle wraps anyway), the fraction 0.757 ~ 194/256 is added separately.
    const uint32_t whole = (uint32_t)rad_q15 * 20860UL;
    const int32_t frac = (rad_q15 * INT32_C(194)) >> 8;  // |rad_q15| < 2^23 keeps this in range
    return whole + (uint32_t)frac;
}

}  // namespace fd
