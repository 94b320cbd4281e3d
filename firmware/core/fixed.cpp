// fixed.cpp: the fixed-point helpers of fixed.h.
#include "fixed.h"

namespace fd {

int32_t fx_clamp(int32_t v, int32_t lo, int32_t hi) { return fx_clampi(v, lo, hi); }

void fx_zero(void* p, uint16_t n) {
    uint8_t* b = static_cast<uint8_t*>(p);
    for (; n != 0; --n) *b++ = 0;
}

int32_t fx_abs(int32_t v) { return v < 0 ? -v : v; }

int16_t fx_sat16(int32_t v) { return (int16_t)fx_clampi(v, -32768, 32767); }

namespace {

// |q| < 2^15. a == ah * 2^16 + al (ah = floor(a / 2^16) is int16 for any int32 a, 0 <= al <
// 2^16): a q / 2^15 = 2 ah q + al q / 2^15 with 2 ah q exact (|ah| <= 2^14 for |a| < 2^30), so
// round(a q / 2^15) = 2 ah q + ((al q + 2^14) >> 15): two 16 x 16 products, no 32-bit multiply
// and no looping shift; bit-identical to the general split in mul_q15_rest.
__attribute__((always_inline)) inline int32_t mul_q15_small(int32_t a, int32_t q) {
    const int16_t q16 = (int16_t)q;
    const int16_t ah = (int16_t)(a >> 16);
    const uint16_t al = (uint16_t)a;
    const int32_t lo = fx_mulsu16(q16, al);  // |.| < 2^31
    return (int32_t)((uint32_t)fx_mul16(ah, q16) * 2U) + fx_asr(lo + INT32_C(16384), 15);
}

}  // namespace

// |q| >= 2^15. Kept out of fx_mul_q15 so that the common path stays a small leaf (no
// -mcall-prologues register save on every call). C linkage: the AVR fx_mul_q15 jumps here.
extern "C" __attribute__((noinline, used)) int32_t fd_mul_q15_rest(int32_t a, int32_t q) {
    // |q| in [2^15, 3 * 2^15): a q / 2^15 = +-a + a (q -+ 2^15) / 2^15 with +-a an exact
    // integer, so the rounding is that of the remainder (cos = 32768 and the circle's
    // 32768 - cos <= 65536 land here; formerly two 32-bit __mulsi3 calls).
    if (q >= 32768 && q < 98304) {
        return a + fx_mul_q15(a, q - 32768);
    }
    if (q <= -32768 && q > -98304) {
        return fx_mul_q15(a, q + 32768) - a;
    }
    const int32_t ah = a >> 15;              // floor
    const int32_t al = a & INT32_C(0x7FFF);  // a == ah * 2^15 + al, al >= 0
    return ah * q + fx_asr(al * q + INT32_C(16384), 15);
}

#if defined(__AVR__) && defined(__AVR_HAVE_MUL__)
// floor((a q + 2^14) / 2^15) mod 2^32 for every int32 a when q in [-2^15, 2^15) (the value of
// mul_q15_small / fd_mul_q15_rest; q = 2^15 returns a, other q jump to fd_mul_q15_rest): the
// exact 48-bit product from eight unsigned 8 x 8
// hardware multiplies and two conditional subtractions for the signs (the former signed partial
// products each paid a sign extension over the bytes above: ~8 cycles a call more), rounded and
// shifted. Only call-clobbered registers, so no register save at all (the C form paid a
// 10-register push/pop on every call). avr-gcc ABI: a = r25:r22, q = r21:r18, result r25:r22,
// r1 zero on return. tests/firmware/test_fixed_avr.py checks it in simavr against the exact
// product.
__attribute__((naked, noinline)) int32_t fx_mul_q15(int32_t a, int32_t q) {
    (void)a;
    (void)q;
    __asm__ volatile(
        // q in [-2^15, 2^15): bytes 3, 2 of q are the sign extension of byte 1 (the product
        // below is exact for every 16-bit q, -2^15 included; the C form's |q| < 2^15 split only
        // bounds its 16 x 16 partial products)
        "mov  r26, r19\n\t"
        "lsl  r26\n\t"
        "sbc  r26, r26\n\t"
        "cp   r20, r26\n\t"
        "cpc  r21, r26\n\t"
        "breq 1f\n\t"
        // else: q = 2^15 (sin, cos = 1) gives a exactly; other q the C split
        "tst  r18\n\t"
        "brne 9f\n\t"
        "cpi  r19, 0x80\n\t"
        "brne 9f\n\t"
        "cp   r20, r1\n\t"
        "cpc  r21, r1\n\t"
        "brne 9f\n\t"
        "ret\n\t"                   // q = 2^15: a
        "9:\n\t"
        "jmp  fd_mul_q15_rest\n\t"  // other |q| >= 2^15
        "1:\n\t"
        // the unsigned product of a's and q's bytes (a_u q_u: plain 8 x 8 multiplies, carries
        // only upwards), then the signed one mod 2^48: a q = a_u q_u - 2^32 q_u [a < 0] -
        // 2^16 a_u [q < 0] (+ 2^48 [both], dropped). P1 = r20, P5..P2 = r31 r30 r27 r26.
        "clr  r21\n\t"       // zero
        "mul  r22, r18\n\t"  // A0 Q0 @0: only its high byte is kept (P1)
        "mov  r20, r1\n\t"
        "mul  r24, r18\n\t"  // A2 Q0 @2 -> P3 P2
        "movw r26, r0\n\t"
        "mul  r25, r19\n\t"  // A3 Q1 @4 -> P5 P4
        "movw r30, r0\n\t"
        "mul  r23, r18\n\t"  // A1 Q0 @1
        "add  r20, r0\n\t"
        "adc  r26, r1\n\t"
        "adc  r27, r21\n\t"
        "adc  r30, r21\n\t"
        "adc  r31, r21\n\t"
        "mul  r22, r19\n\t"  // A0 Q1 @1
        "add  r20, r0\n\t"
        "adc  r26, r1\n\t"
        "adc  r27, r21\n\t"
        "adc  r30, r21\n\t"
        "adc  r31, r21\n\t"
        "mul  r23, r19\n\t"  // A1 Q1 @2
        "add  r26, r0\n\t"
        "adc  r27, r1\n\t"
        "adc  r30, r21\n\t"
        "adc  r31, r21\n\t"
        "mul  r25, r18\n\t"  // A3 Q0 @3
        "add  r27, r0\n\t"
        "adc  r30, r1\n\t"
        "adc  r31, r21\n\t"
        "mul  r24, r19\n\t"  // A2 Q1 @3
        "add  r27, r0\n\t"
        "adc  r30, r1\n\t"
        "adc  r31, r21\n\t"
        "sbrs r25, 7\n\t"    // a < 0: - 2^32 q_u
        "rjmp 2f\n\t"
        "sub  r30, r18\n\t"
        "sbc  r31, r19\n"
        "2:\n\t"
        "sbrs r19, 7\n\t"    // q < 0: - 2^16 a_u
        "rjmp 3f\n\t"
        "sub  r26, r22\n\t"
        "sbc  r27, r23\n\t"
        "sbc  r30, r24\n\t"
        "sbc  r31, r25\n"
        "3:\n\t"
        "subi r20, 0xC0\n\t" // + 2^14 = 0x40 at P1
        "sbci r26, 0xFF\n\t"
        "sbci r27, 0xFF\n\t"
        "sbci r30, 0xFF\n\t"
        "sbci r31, 0xFF\n\t"
        "lsl  r20\n\t"       // >> 15 = << 1 of P1..P5, keep P2..P5
        "rol  r26\n\t"
        "rol  r27\n\t"
        "rol  r30\n\t"
        "rol  r31\n\t"
        "movw r22, r26\n\t"
        "movw r24, r30\n\t"
        "clr  r1\n\t"
        "ret\n\t");
}
#else
int32_t fx_mul_q15(int32_t a, int32_t q) {
    if (q > -32768 && q < 32768) {
        return mul_q15_small(a, q);
    }
    return fd_mul_q15_rest(a, q);
}
#endif

int32_t fx_norm_q15(int32_t x, int32_t max, int32_t k) { return fx_norm_q15i(x, max, k); }

int32_t fx_norm_k(int32_t max) { return (int32_t)((UINT32_C(1) << 30) / (uint32_t)max); }

#if defined(__AVR__) && defined(__AVR_HAVE_MUL__)
// The value of the C form below: P = a b from four 8 x 8 products (AVR201's signed partial
// products; byte 0 is not needed, nothing else lands there), P + 2^12 = byte 1 + 0x10, then
// >> 13 = bytes 1..3 (and the sign) shifted left by 3, taking bytes 2..4. avr-gcc ABI: a =
// r25:r24, b = r23:r22, result r25:r22; only call-clobbered registers, r1 zero on return.
// tests/firmware/test_outer_avr.py checks it in simavr against the exact value.
__attribute__((naked, noinline)) int32_t fx_mul16_q13(int16_t a, int16_t b) {
    (void)a;
    (void)b;
    __asm__ volatile(
        "movw r20, r24\n\t"  // a = r21:r20 (mulsu takes r16..r23)
        "clr  r26\n\t"       // zero
        "muls r21, r23\n\t"  // aH bH @2 -> P2 P3
        "movw r18, r0\n\t"
        "mul  r20, r22\n\t"  // aL bL @0: its high byte is P1
        "mov  r27, r1\n\t"
        "mulsu r21, r22\n\t" // aH bL @1 (signed: extend into P3)
        "sbc  r19, r26\n\t"
        "add  r27, r0\n\t"
        "adc  r18, r1\n\t"
        "adc  r19, r26\n\t"
        "mulsu r23, r20\n\t" // bH aL @1
        "sbc  r19, r26\n\t"
        "add  r27, r0\n\t"
        "adc  r18, r1\n\t"
        "adc  r19, r26\n\t"
        "clr  r1\n\t"
        "subi r27, 0xF0\n\t" // + 2^12 = 0x10 at P1
        "sbci r18, 0xFF\n\t"
        "sbci r19, 0xFF\n\t"
        "mov  r25, r19\n\t"  // S = sign of P
        "lsl  r25\n\t"
        "sbc  r25, r25\n\t"
        "lsl  r27\n\t"       // (S P3 P2 P1) << 3
        "rol  r18\n\t"
        "rol  r19\n\t"
        "rol  r25\n\t"
        "lsl  r27\n\t"
        "rol  r18\n\t"
        "rol  r19\n\t"
        "rol  r25\n\t"
        "lsl  r27\n\t"
        "rol  r18\n\t"
        "rol  r19\n\t"
        "rol  r25\n\t"
        "movw r22, r18\n\t"  // result = S P3 P2 (sign-extended)
        "mov  r24, r25\n\t"
        "lsl  r25\n\t"
        "sbc  r25, r25\n\t"
        "ret\n\t");
}
#else
int32_t fx_mul16_q13(int16_t a, int16_t b) { return fx_asr(fx_mul16(a, b) + 4096, 13); }
#endif

#if defined(__AVR__) && defined(__AVR_HAVE_MUL__)
// The value of the C form below, as one register-only block: both products by AVR200's
// shift-add (32 steps, ~520 cycles each), n += floor(d / 2), then a restoring division of the
// 64-bit n by the 64-bit d (64 steps, ~2,150 cycles, fewer when n's top bytes are 0; d = 0
// gives all ones, as the C form): 1,400 to 3,600 cycles a call (gcc's code for the C form:
// 4,200 typically, 6,400 at worst) in ~300 B instead of 1,100 (gcc keeps few of the C form's
// 64-bit values in registers). N =
// r9:r2 (the dividend, then the quotient), R = r17:r10 (remainder), D = r31:r30:r27:r26:r25:r22;
// the multiply takes r21:r18 times r25:r22 into r31:r30:r27:r26:r25:r22 and counts in r1
// (zero again at its end); ovf waits on the stack and the block stores *ovf itself (a C store
// after the block made gcc keep the pointer in a stack frame, 10 B more).
// tests/firmware/test_fixed_avr.py checks it in simavr against the exact value.
uint32_t fx_umuldiv(uint32_t n1, uint32_t n2, uint32_t d1, uint32_t d2, uint8_t* ovf) {
    register uint32_t q asm("r22") = n1;
    register uint32_t b asm("r18") = n2;
    register uint32_t c asm("r14") = d1;
    register uint32_t d asm("r10") = d2;
    register uint8_t* o asm("r8") = ovf;
    __asm__ volatile(
        "push r8\n\t"         // ovf, for the end
        "push r9\n\t"
        "rcall 1f\n\t"        // N = n1 n2
        "movw r2, r22\n\t"
        "movw r4, r24\n\t"
        "movw r6, r26\n\t"
        "movw r8, r30\n\t"
        "movw r18, r14\n\t"
        "movw r20, r16\n\t"
        "movw r22, r10\n\t"
        "movw r24, r12\n\t"
        "rcall 1f\n\t"        // D = d1 d2
        "movw r10, r22\n\t"   // N += D >> 1 (R as the scratch)
        "movw r12, r24\n\t"
        "movw r14, r26\n\t"
        "movw r16, r30\n\t"
        "lsr  r17\n\t"
        "ror  r16\n\t"
        "ror  r15\n\t"
        "ror  r14\n\t"
        "ror  r13\n\t"
        "ror  r12\n\t"
        "ror  r11\n\t"
        "ror  r10\n\t"
        "add  r2, r10\n\t"
        "adc  r3, r11\n\t"
        "adc  r4, r12\n\t"
        "adc  r5, r13\n\t"
        "adc  r6, r14\n\t"
        "adc  r7, r15\n\t"
        "adc  r8, r16\n\t"
        "adc  r9, r17\n\t"    // the 64-bit sum wraps, as the C form's
        "clr  r10\n\t"        // R = 0
        "clr  r11\n\t"
        "movw r12, r10\n\t"
        "movw r14, r10\n\t"
        "movw r16, r10\n\t"
        "ldi  r18, 64\n\t"
        // D != 0: while N's top byte is 0, eight steps shift in zeros (R stays 0 < D, eight
        // zero quotient bits): byte moves instead (n < 2^32 skips half the loop, ~1,000 cycles)
        "mov  r19, r22\n\t"
        "or   r19, r23\n\t"
        "or   r19, r24\n\t"
        "or   r19, r25\n\t"
        "or   r19, r26\n\t"
        "or   r19, r27\n\t"
        "or   r19, r30\n\t"
        "or   r19, r31\n\t"
        "breq 2f\n\t"
        "7:\n\t"
        "tst  r9\n\t"
        "brne 2f\n\t"
        "mov  r9, r8\n\t"
        "mov  r8, r7\n\t"
        "mov  r7, r6\n\t"
        "mov  r6, r5\n\t"
        "mov  r5, r4\n\t"
        "mov  r4, r3\n\t"
        "mov  r3, r2\n\t"
        "clr  r2\n\t"
        "subi r18, 8\n\t"
        "brne 7b\n\t"
        "rjmp 8f\n\t"         // n = 0: the quotient is 0 (N)
        "2:\n\t"
        "lsl  r2\n\t"         // R:N <<= 1
        "rol  r3\n\t"
        "rol  r4\n\t"
        "rol  r5\n\t"
        "rol  r6\n\t"
        "rol  r7\n\t"
        "rol  r8\n\t"
        "rol  r9\n\t"
        "rol  r10\n\t"
        "rol  r11\n\t"
        "rol  r12\n\t"
        "rol  r13\n\t"
        "rol  r14\n\t"
        "rol  r15\n\t"
        "rol  r16\n\t"
        "rol  r17\n\t"
        "brcs 3f\n\t"         // 2R + bit >= 2^64 > D: subtract (mod 2^64 the true value)
        "cp   r10, r22\n\t"
        "cpc  r11, r23\n\t"
        "cpc  r12, r24\n\t"
        "cpc  r13, r25\n\t"
        "cpc  r14, r26\n\t"
        "cpc  r15, r27\n\t"
        "cpc  r16, r30\n\t"
        "cpc  r17, r31\n\t"
        "brcs 4f\n\t"         // R < D
        "3:\n\t"
        "sub  r10, r22\n\t"
        "sbc  r11, r23\n\t"
        "sbc  r12, r24\n\t"
        "sbc  r13, r25\n\t"
        "sbc  r14, r26\n\t"
        "sbc  r15, r27\n\t"
        "sbc  r16, r30\n\t"
        "sbc  r17, r31\n\t"
        "inc  r2\n\t"         // quotient bit (bit 0 is 0 after the shift)
        "4:\n\t"
        "dec  r18\n\t"
        "brne 2b\n\t"
        "8:\n\t"
        "movw r22, r2\n\t"    // the low word of the quotient
        "movw r24, r4\n\t"
        "pop  r31\n\t"        // Z = ovf
        "pop  r30\n\t"
        "sbiw r30, 0\n\t"
        "breq 9f\n\t"
        "mov  r26, r6\n\t"    // *ovf = 1 when q_hi bytes | bit 31 != 0, else 0
        "or   r26, r7\n\t"
        "or   r26, r8\n\t"
        "or   r26, r9\n\t"
        "mov  r27, r25\n\t"
        "andi r27, 0x80\n\t"
        "or   r26, r27\n\t"
        "cpse r26, r1\n\t"
        "ldi  r26, 1\n\t"
        "st   Z, r26\n\t"
        "rjmp 9f\n\t"
        // r31:r30:r27:r26:r25:r22 = r21:r18 * r25:r22 (AVR200 mpy32u: the multiplier shifts
        // out of the low word as the product's low half shifts in)
        "1:\n\t"
        "ldi  r30, 32\n\t"
        "mov  r1, r30\n\t"
        "clr  r26\n\t"
        "clr  r27\n\t"
        "movw r30, r26\n\t"
        "lsr  r25\n\t"
        "ror  r24\n\t"
        "ror  r23\n\t"
        "ror  r22\n\t"
        "5:\n\t"
        "brcc 6f\n\t"
        "add  r26, r18\n\t"
        "adc  r27, r19\n\t"
        "adc  r30, r20\n\t"
        "adc  r31, r21\n\t"
        "6:\n\t"
        "ror  r31\n\t"
        "ror  r30\n\t"
        "ror  r27\n\t"
        "ror  r26\n\t"
        "ror  r25\n\t"
        "ror  r24\n\t"
        "ror  r23\n\t"
        "ror  r22\n\t"
        "dec  r1\n\t"
        "brne 5b\n\t"
        "ret\n\t"
        "9:\n\t"
        : "+r"(q), "+r"(b), "+r"(c), "+r"(d), "+r"(o)
        :
        : "r2", "r3", "r4", "r5", "r6", "r7", "r26", "r27", "r30", "r31", "memory");
    return q;
}
#else
namespace {

struct U64 {
    uint32_t hi;
    uint32_t lo;
};

// Exact 32 x 32 -> 64 product from four 16 x 16 partial products.
U64 umul32(uint32_t a, uint32_t b) {
    // 16-bit halves as uint16_t: gcc then emits 16 x 16 -> 32 multiplies (__umulhisi3 on the
    // AVR, ~20 cycles) instead of 32 x 32 ones.
    const uint16_t al = (uint16_t)a;
    const uint16_t ah = (uint16_t)(a >> 16);
    const uint16_t bl = (uint16_t)b;
    const uint16_t bh = (uint16_t)(b >> 16);
    const uint32_t ll = (uint32_t)al * bl;
    const uint32_t lh = (uint32_t)al * bh;
    const uint32_t hl = (uint32_t)ah * bl;
    const uint32_t mid = (ll >> 16) + (lh & 0xFFFFU) + (hl & 0xFFFFU);  // < 3 * 2^16
    U64 r;
    r.lo = (ll & 0xFFFFU) | (mid << 16);
    r.hi = (uint32_t)ah * bh + (lh >> 16) + (hl >> 16) + (mid >> 16);
    return r;
}

}  // namespace

uint32_t fx_umuldiv(uint32_t n1, uint32_t n2, uint32_t d1, uint32_t d2, uint8_t* ovf) {
    U64 n = umul32(n1, n2);
    const U64 d = umul32(d1, d2);
    // n += floor(d / 2)
    const uint32_t hlo = (d.lo >> 1) | (d.hi << 31);
    const uint32_t lo = n.lo + hlo;
    n.hi = n.hi + (d.hi >> 1) + (lo < n.lo ? 1U : 0U);
    n.lo = lo;
    // floor(n / d) by long division in base 2^32: the high quotient word is n.hi / d when d fits
    // 32 bits (0 when it does not: d > n.hi), the remainder then takes the 32 bits of n.lo one
    // at a time. Two loops on purpose: with a 32-bit divisor the remainder fits 32 bits and the
    // loop is about twice as fast as the 64-bit one. (The AVR build uses the assembly above.)
    uint32_t q_hi = 0;
    uint32_t q_lo = 0;
    if (d.hi == 0) {
        if (d.lo == 0) {
            q_hi = UINT32_C(0xFFFFFFFF);  // division by zero: all ones, as the bitwise loop gave
            q_lo = UINT32_C(0xFFFFFFFF);
        } else if (n.hi == 0) {
            q_lo = n.lo / d.lo;
        } else {
            q_hi = n.hi / d.lo;
            uint32_t r = n.hi % d.lo;  // < d.lo
            uint32_t w = n.lo;
            for (uint8_t i = 0; i < 32U; ++i) {
                const uint8_t carry = (uint8_t)(r >> 31);  // 2r + bit >= 2^32 > d.lo
                r = (r << 1) | (w >> 31);
                w <<= 1;
                q_lo <<= 1;
                if (carry || r >= d.lo) {
                    r -= d.lo;
                    q_lo |= 1U;
                }
            }
        }
    } else {
        // d >= 2^32 > n.hi: the quotient fits 32 bits; the remainder starts as n.hi.
        U64 r = {0, n.hi};
        uint32_t w = n.lo;
        for (uint8_t i = 0; i < 32U; ++i) {
            const uint8_t carry = (uint8_t)(r.hi >> 31);
            r.hi = (r.hi << 1) | (r.lo >> 31);
            r.lo = (r.lo << 1) | (w >> 31);
            w <<= 1;
            q_lo <<= 1;
            if (carry || r.hi > d.hi || (r.hi == d.hi && r.lo >= d.lo)) {
                r.hi = r.hi - d.hi - (r.lo < d.lo ? 1U : 0U);
                r.lo -= d.lo;
                q_lo |= 1U;
            }
        }
    }
    if (ovf) {
        *ovf = (q_hi != 0 || q_lo > UINT32_C(0x7FFFFFFF)) ? 1 : 0;
    }
    return q_lo;
}
#endif

#if defined(__AVR__) && defined(__AVR_HAVE_MUL__)
// The value of the C form below: the sign (bit 7 of the top bytes' xor) in r2, |a|, |b|, |c|
// in place, d2 = 1 and no overflow flag, fx_umuldiv (which keeps r2), the quotient negated for
// a negative sign. gcc's code for the C form moved the arguments through r4..r11 and saved 15
// registers one by one (164 B; this is 140 B). avr-gcc ABI: a = r25:r22, b = r21:r18, c =
// r17:r14, result r25:r22. tests/firmware/test_fixed_avr.py checks it in simavr.
int32_t fx_muldiv(int32_t a, int32_t b, int32_t c) {
    register int32_t ra asm("r22") = a;
    register int32_t rb asm("r18") = b;
    register int32_t rc asm("r14") = c;
    __asm__ volatile(
        "mov  r2, r25\n\t"
        "eor  r2, r21\n\t"
        "eor  r2, r17\n\t"
        "sbrs r25, 7\n\t"
        "rjmp 1f\n\t"
        "com  r25\n\t"
        "com  r24\n\t"
        "com  r23\n\t"
        "neg  r22\n\t"
        "sbci r23, 0xFF\n\t"
        "sbci r24, 0xFF\n\t"
        "sbci r25, 0xFF\n\t"
        "1:\n\t"
        "sbrs r21, 7\n\t"
        "rjmp 2f\n\t"
        "com  r21\n\t"
        "com  r20\n\t"
        "com  r19\n\t"
        "neg  r18\n\t"
        "sbci r19, 0xFF\n\t"
        "sbci r20, 0xFF\n\t"
        "sbci r21, 0xFF\n\t"
        "2:\n\t"
        "sbrs r17, 7\n\t"
        "rjmp 3f\n\t"
        "com  r17\n\t"          // com sets C: the adc chain adds the 1 of -c = ~c + 1
        "com  r16\n\t"
        "com  r15\n\t"
        "com  r14\n\t"
        "adc  r14, r1\n\t"
        "adc  r15, r1\n\t"
        "adc  r16, r1\n\t"
        "adc  r17, r1\n\t"
        "3:\n\t"
        "clr  r10\n\t"          // d2 = 1
        "clr  r11\n\t"
        "movw r12, r10\n\t"
        "inc  r10\n\t"
        "clr  r8\n\t"           // ovf = nullptr
        "clr  r9\n\t"
        "call %x[umuldiv]\n\t"
        "sbrs r2, 7\n\t"
        "rjmp 4f\n\t"
        "com  r25\n\t"
        "com  r24\n\t"
        "com  r23\n\t"
        "neg  r22\n\t"
        "sbci r23, 0xFF\n\t"
        "sbci r24, 0xFF\n\t"
        "sbci r25, 0xFF\n\t"
        "4:\n\t"
        : "+r"(ra), "+r"(rb), "+r"(rc)
        : [umuldiv] "i"(&fx_umuldiv)
        : "r2", "r8", "r9", "r10", "r11", "r12", "r13", "r26", "r27", "r30", "r31");
    return ra;
}
#else
namespace {
uint32_t uabs(int32_t v) { return v < 0 ? 0U - (uint32_t)v : (uint32_t)v; }
}  // namespace

int32_t fx_muldiv(int32_t a, int32_t b, int32_t c) {
    const bool neg = ((a < 0) != (b < 0)) != (c < 0);  // sign of a * b / c (q = 0 when a b = 0)
    const uint32_t q = fx_umuldiv(uabs(a), uabs(b), uabs(c), 1U, nullptr);
    return (int32_t)(neg ? 0U - q : q);
}
#endif

}  // namespace fd
