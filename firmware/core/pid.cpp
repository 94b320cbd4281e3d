// pid.cpp: see pid.h.
#include "pid.h"

#include <stddef.h>

#include "fixed.h"

namespace fd {

namespace {

#if !(defined(__AVR__) && defined(__AVR_HAVE_MUL__) && !defined(FD_PID_STEP_C))
// x >> sh for the two shifts in use (12: outer loop, 8: wheel PI) without a looping shift (the
// C forms' only: the AVR assembly has its own).
int32_t asr_gain(int32_t x, uint8_t sh) {
    if (sh == 12U) {
        return fx_asr(x, 12);
    }
    if (sh == 8U) {
        return fx_asr(x, 8);
    }
    return x >> sh;
}
#endif

// k * x (the low 32 bits, as the plain product). The inputs are clamped to +-in_max, which the
// app sets to 32768 (outer loop) or kMaxWheelErrMmS = 1024 (wheel PI): |x| fits 16 bits
// unsigned, so on the AVR a 32 x 16 product of |x| negated for x < 0 (-(k |x|) = k x mod
// 2^32), with the 32 x 32 product kept for a larger in_max.
__attribute__((always_inline)) inline int32_t mul_in(int32_t k, int32_t x) {
#if defined(__AVR__) && defined(__AVR_HAVE_MUL__)
    const uint32_t ax = x < 0 ? 0U - (uint32_t)x : (uint32_t)x;
    if ((uint16_t)(ax >> 16) != 0U) {
        return k * x;
    }
    const uint32_t p = (uint32_t)fx_mul32x16u(k, (uint16_t)ax);
    return (int32_t)(x < 0 ? 0U - p : p);
#else
    return k * x;
#endif
}

}  // namespace

void pid_reset(PidState* s) {
    s->i_q8 = 0;
    s->d_filt = 0;
    s->e_prev = 0;
    s->has_prev = 0;
}

void pid_clear_integral(PidState* s) {
    s->i_q8 = 0;
    s->d_filt = 0;
    s->has_prev = 0;
}

void pid_config(PidConfig* c, int32_t i_max, int32_t out_max, uint32_t n_milli, uint16_t rate_hz,
                uint8_t gain_shift, int32_t in_max) {
    c->gain_shift = gain_shift > 20 ? 20 : gain_shift;
    c->half = c->gain_shift ? (INT32_C(1) << (uint8_t)(c->gain_shift - 1U)) : 0;
    c->in_max = in_max < 1 ? 1 : in_max;
    c->k_max = INT32_C(0x7FFFFFFF) / c->in_max;
    if (rate_hz < 32) {
        rate_hz = 32;  // keeps K_i * e * T inside 31 bits (dt_q16 <= 2048)
    }
    c->i_max = fx_clamp(i_max, 0, INT32_C(0x3FFFFF));  // i_max << 8 must fit 31 bits
    c->out_max = out_max < 0 ? 0 : out_max;
    c->rate_hz = rate_hz;
    c->dt_q16 = (uint16_t)((65536UL + rate_hz / 2U) / rate_hz);
    // a = N T / (1 + N T) = N / (N + rate), N in 1/1000 s^-1; N = 0 means no filter (a = 1).
    if (n_milli == 0) {
        c->d_alpha_q15 = 32767;
    } else {
        const uint32_t n = n_milli > 65535U ? 65535U : n_milli;
        c->d_alpha_q15 = (int16_t)((n * 32768UL) / (n + 1000UL * rate_hz));
    }
}

#if defined(__AVR__) && defined(__AVR_HAVE_MUL__) && !defined(FD_PID_STEP_C)
// The AVR pid_step: the C form below as register-only assembly (bit-identical: the same
// operations on the same two's complement bits, checked in simavr against the host build by
// tests/firmware/test_pid_avr.py). gcc 5.4 kept only a few of the C form's 32-bit values in
// registers (a 24-byte frame, ~120 stack loads and stores a call, -mcall-prologues' full
// register save) and called asr_gain and libgcc's 32 x 16 products with their fixed
// registers. Here: A = r25:r22 (accumulator), B = r21:r18 (operand), E = r5:r2 (clamped e),
// P = r9:r6 (p, then p + d), M = r11:r10:r17:r16 (product scratch, and the clamped de while
// kd is clamped), Y = s, Z = c, X = g;
// the T flag holds has_de != 0 up to the derivative, then (from .Lpid_join) whether the ki clamp
// is skipped (T set on entry: fd_pid_step_pi8, whose P and D are its own). Local subroutines
// (rcall):
//   clamp   A = fx_clampi(A, -B, B) for B >= 0 (B destroyed)
//   clampk  B = c->k_max, then clamp
//   mulin   A = the low 32 bits of A * B: mul for B in [-65536, 65535] (B's top 16 bits all 0
//           or all 1), else libgcc's __mulsi3 (not reached by the firmware: |e|, |de| <=
//           in_max <= 32768)
//   mul     A = the low 32 bits of A * B for B in [-65536, 65535]: B = bl - 2^16 bh (bl = B's
//           low half, bh = B's sign), A B = A bl - 2^16 A bh mod 2^32; seven 8 x 8 multiplies
//           for the partial products of A bl below 2^32, then A's low half subtracted from
//           the top half when B < 0. B's byte 2 is used as a zero register (destroyed).
//   halfasr A = (A + c->half) >> c->gain_shift
//   asr     A = A >> r21 (arithmetic, r21 in [0, 31], destroyed): bit 4 a 16-bit move, bit 3
//           an 8-bit move, then at most 7 single-bit steps
// PidState: i_q8 @0, d_filt @4, e_prev @8, has_prev @12. PidConfig: i_max @0, out_max @4,
// d_alpha_q15 @8, dt_q16 @10, rate_hz @12, gain_shift @14, half @15, in_max @19, k_max @23.
// PidGains: kp @0, ki @4, kd @8 (static_asserts below).
static_assert(offsetof(PidState, i_q8) == 0 && offsetof(PidState, d_filt) == 4 &&
                  offsetof(PidState, e_prev) == 8 && offsetof(PidState, has_prev) == 12,
              "PidState layout used by the AVR pid_step");
static_assert(offsetof(PidConfig, i_max) == 0 && offsetof(PidConfig, out_max) == 4 &&
                  offsetof(PidConfig, d_alpha_q15) == 8 && offsetof(PidConfig, dt_q16) == 10 &&
                  offsetof(PidConfig, rate_hz) == 12 && offsetof(PidConfig, gain_shift) == 14 &&
                  offsetof(PidConfig, half) == 15 && offsetof(PidConfig, in_max) == 19 &&
                  offsetof(PidConfig, k_max) == 23,
              "PidConfig layout used by the AVR pid_step");
static_assert(offsetof(PidGains, kp) == 0 && offsetof(PidGains, ki) == 4 &&
                  offsetof(PidGains, kd) == 8,
              "PidGains layout used by the AVR pid_step");

// avr-gcc ABI: s = r25:r24, c = r23:r22, g = r21:r20, e = r19:r16, de = r15:r12, has_de = r10;
// result r25:r22; r2-r11, r16, r17, r28, r29 saved (r15:r12, de, is only read); r1 zero on
// return.
__attribute__((naked, noinline, noclone)) int32_t pid_step(PidState* s, const PidConfig* c,
                                                           const PidGains* g, int32_t e,
                                                           int32_t de, uint8_t has_de) {
    (void)s;
    (void)c;
    (void)g;
    (void)e;
    (void)de;
    (void)has_de;
    __asm__ volatile(
        "clt\n"  // T clear: the general step (fd_pid_step_pi8 enters with T set)
        ".Lpid_entry:\n\t"
        "push r2\n\t"
        "push r3\n\t"
        "push r4\n\t"
        "push r5\n\t"
        "push r6\n\t"
        "push r7\n\t"
        "push r8\n\t"
        "push r9\n\t"
        "push r10\n\t"
        "push r11\n\t"
        "push r16\n\t"
        "push r17\n\t"
        "push r28\n\t"
        "push r29\n\t"
        "movw r28, r24\n\t"  // Y = s
        "movw r30, r22\n\t"  // Z = c
        "movw r26, r20\n\t"  // X = g
        // E = e = clamp(e, +-in_max)
        "movw r22, r16\n\t"
        "movw r24, r18\n\t"
        "ldd  r18, Z+19\n\t"
        "ldd  r19, Z+20\n\t"
        "ldd  r20, Z+21\n\t"
        "ldd  r21, Z+22\n\t"
        "rcall .Lpid_clamp\n\t"
        "movw r2, r22\n\t"
        "movw r4, r24\n\t"
        "brtc 1f\n\t"
        // fd_pid_step_pi8 (pid.h: gain_shift 8, unfiltered, kd = 0, de = 0 supplied, gains
        // within +-k_max): P = (kp e + 128) >> 8 (no gain clamp, the shift by byte moves) and
        // d_raw = 0, then on at .Lpid_join (e_prev, has_prev, d_filt = d_raw: a = 32767), and
        // the integral with T still set (no clamp of ki)
        "ld   r22, X+\n\t"  // A = kp
        "ld   r23, X+\n\t"
        "ld   r24, X+\n\t"
        "ld   r25, X+\n\t"  // X = &g->ki
        "movw r18, r2\n\t"
        "movw r20, r4\n\t"
        "rcall .Lpid_mul\n\t"  // |e| <= in_max <= 32768: B in [-65536, 65535]
        "subi r22, 0x80\n\t"  // + 128
        "sbci r23, 0xFF\n\t"
        "sbci r24, 0xFF\n\t"
        "sbci r25, 0xFF\n\t"
        "mov  r6, r23\n\t"  // >> 8
        "mov  r7, r24\n\t"
        "mov  r8, r25\n\t"
        "lsl  r25\n\t"
        "sbc  r9, r9\n\t"
        "clr  r22\n\t"  // A = d_raw = 0
        "clr  r23\n\t"
        "movw r24, r22\n\t"
        "rjmp .Lpid_join\n"
        "1:\n\t"
        "tst  r10\n\t"
        "breq 1f\n\t"
        "set\n\t"  // T = has_de != 0
        "1:\n\t"
        // P = p = (clamp(kp, +-k_max) * e + half) >> sh
        "ld   r22, X+\n\t"
        "ld   r23, X+\n\t"
        "ld   r24, X+\n\t"
        "ld   r25, X+\n\t"  // X = &g->ki
        "rcall .Lpid_clampk\n\t"
        "movw r18, r2\n\t"
        "movw r20, r4\n\t"
        "rcall .Lpid_mulin\n\t"
        "rcall .Lpid_halfasr\n\t"
        "movw r6, r22\n\t"
        "movw r8, r24\n\t"
        // d_raw: 0 when kd == 0 (then kd * de = 0 for any de, and half >> sh = 0)
        "adiw r26, 4\n\t"
        "ld   r0, X+\n\t"
        "ld   r18, X+\n\t"
        "or   r0, r18\n\t"
        "ld   r18, X+\n\t"
        "or   r0, r18\n\t"
        "ld   r18, X+\n\t"
        "or   r0, r18\n\t"
        "sbiw r26, 8\n\t"  // X = &g->ki
        "clr  r22\n\t"
        "clr  r23\n\t"
        "movw r24, r22\n\t"
        "tst  r0\n\t"
        "breq 4f\n\t"
        "brts 3f\n\t"
        // A = de = has_prev ? (e - e_prev) * rate_hz : 0 (A is 0 here)
        "ldd  r0, Y+12\n\t"
        "tst  r0\n\t"
        "breq 6f\n\t"
        "movw r22, r2\n\t"
        "movw r24, r4\n\t"
        "ldd  r18, Y+8\n\t"
        "ldd  r19, Y+9\n\t"
        "ldd  r20, Y+10\n\t"
        "ldd  r21, Y+11\n\t"
        "sub  r22, r18\n\t"
        "sbc  r23, r19\n\t"
        "sbc  r24, r20\n\t"
        "sbc  r25, r21\n\t"
        "ldd  r18, Z+12\n\t"
        "ldd  r19, Z+13\n\t"
        "clr  r21\n\t"  // rate_hz >= 0: bh = 0
        "rcall .Lpid_mul\n\t"
        "rjmp 6f\n"
        "3:\n\t"
        "movw r22, r12\n\t"  // A = de (the argument, only read: r15:r12 not saved)
        "movw r24, r14\n"
        "6:\n\t"
        // de = clamp(de, +-in_max), kept in M; d_raw = (clamp(kd, +-k_max) * de + half) >> sh
        "ldd  r18, Z+19\n\t"
        "ldd  r19, Z+20\n\t"
        "ldd  r20, Z+21\n\t"
        "ldd  r21, Z+22\n\t"
        "rcall .Lpid_clamp\n\t"
        "movw r16, r22\n\t"
        "movw r10, r24\n\t"
        "adiw r26, 4\n\t"
        "ld   r22, X+\n\t"
        "ld   r23, X+\n\t"
        "ld   r24, X+\n\t"
        "ld   r25, X+\n\t"
        "sbiw r26, 8\n\t"  // X = &g->ki
        "rcall .Lpid_clampk\n\t"
        "movw r18, r16\n\t"
        "movw r20, r10\n\t"
        "rcall .Lpid_mulin\n\t"
        "rcall .Lpid_halfasr\n"
        "4:\n\t"
        "clt\n"  // T: the ki clamp skipped (fd_pid_step_pi8 only)
        ".Lpid_join:\n\t"
        // A = d_raw. e_prev = e, has_prev = 1
        "std  Y+8, r2\n\t"
        "std  Y+9, r3\n\t"
        "std  Y+10, r4\n\t"
        "std  Y+11, r5\n\t"
        "ldi  r18, 1\n\t"
        "std  Y+12, r18\n\t"
        // a < 32767: d = d_filt + ((clamp(d_raw - d_filt, +-2^16) * a + 2^14) >> 15)
        "ldd  r18, Z+8\n\t"
        "ldd  r19, Z+9\n\t"
        "cpi  r18, 0xFF\n\t"
        "ldi  r20, 0x7F\n\t"
        "cpc  r19, r20\n\t"
        "brge 5f\n\t"  // a >= 32767: d = d_raw
        "ldd  r18, Y+4\n\t"
        "ldd  r19, Y+5\n\t"
        "ldd  r20, Y+6\n\t"
        "ldd  r21, Y+7\n\t"
        "sub  r22, r18\n\t"
        "sbc  r23, r19\n\t"
        "sbc  r24, r20\n\t"
        "sbc  r25, r21\n\t"
        "ldi  r18, 0\n\t"
        "ldi  r19, 0\n\t"
        "ldi  r20, 1\n\t"
        "ldi  r21, 0\n\t"
        "rcall .Lpid_clamp\n\t"
        "ldd  r18, Z+8\n\t"
        "ldd  r19, Z+9\n\t"
        "mov  r21, r19\n\t"  // bh = the sign of a (int16_t)
        "rcall .Lpid_mul\n\t"
        "subi r23, 0xC0\n\t"  // + 2^14
        "sbci r24, 0xFF\n\t"
        "sbci r25, 0xFF\n\t"
        "lsl  r23\n\t"  // >> 15: C:r25:r24 = bits 31..15
        "rol  r24\n\t"
        "rol  r25\n\t"
        "movw r22, r24\n\t"
        "sbc  r24, r24\n\t"
        "mov  r25, r24\n\t"
        "ldd  r18, Y+4\n\t"
        "ldd  r19, Y+5\n\t"
        "ldd  r20, Y+6\n\t"
        "ldd  r21, Y+7\n\t"
        "add  r22, r18\n\t"
        "adc  r23, r19\n\t"
        "adc  r24, r20\n\t"
        "adc  r25, r21\n\t"
        "5:\n\t"
        "std  Y+4, r22\n\t"  // d_filt = d
        "std  Y+5, r23\n\t"
        "std  Y+6, r24\n\t"
        "std  Y+7, r25\n\t"
        "add  r6, r22\n\t"  // P = p + d
        "adc  r7, r23\n\t"
        "adc  r8, r24\n\t"
        "adc  r9, r25\n\t"
        // inc_q8 = (clamp((clamp(ki, +-k_max) * e) >> sh, +-(2^20 - 1)) * dt_q16) >> 8
        "ld   r22, X+\n\t"
        "ld   r23, X+\n\t"
        "ld   r24, X+\n\t"
        "ld   r25, X+\n\t"
        "brts 1f\n\t"
        "rcall .Lpid_clampk\n"
        "1:\n\t"
        "movw r18, r2\n\t"
        "movw r20, r4\n\t"
        "rcall .Lpid_mulin\n\t"
        "brts 1f\n\t"
        "ldd  r21, Z+14\n\t"
        "rcall .Lpid_asr\n\t"
        "rjmp 2f\n"
        "1:\n\t"
        "mov  r22, r23\n\t"  // fd_pid_step_pi8: >> 8 by byte moves
        "mov  r23, r24\n\t"
        "mov  r24, r25\n\t"
        "lsl  r25\n\t"
        "sbc  r25, r25\n"
        "2:\n\t"
        "ldi  r18, 0xFF\n\t"
        "ldi  r19, 0xFF\n\t"
        "ldi  r20, 0x0F\n\t"
        "ldi  r21, 0\n\t"
        "rcall .Lpid_clamp\n\t"
        "ldd  r18, Z+10\n\t"
        "ldd  r19, Z+11\n\t"
        "clr  r21\n\t"  // dt_q16 >= 0: bh = 0
        "rcall .Lpid_mul\n\t"
        "mov  r22, r23\n\t"
        "mov  r23, r24\n\t"
        "mov  r24, r25\n\t"
        "lsl  r25\n\t"
        "sbc  r25, r25\n\t"
        // M = u_unsat = p + d + (i_q8 >> 8)
        "ldd  r16, Y+1\n\t"
        "ldd  r17, Y+2\n\t"
        "ldd  r10, Y+3\n\t"
        "mov  r11, r10\n\t"
        "lsl  r11\n\t"
        "sbc  r11, r11\n\t"
        "add  r16, r6\n\t"
        "adc  r17, r7\n\t"
        "adc  r10, r8\n\t"
        "adc  r11, r9\n\t"
        // hold = (u_unsat > out_max && inc > 0) || (u_unsat < -out_max && inc < 0)
        "ldd  r18, Z+4\n\t"
        "ldd  r19, Z+5\n\t"
        "ldd  r20, Z+6\n\t"
        "ldd  r21, Z+7\n\t"
        "tst  r25\n\t"
        "brmi 6f\n\t"
        "mov  r0, r22\n\t"
        "or   r0, r23\n\t"
        "or   r0, r24\n\t"
        "or   r0, r25\n\t"
        "breq 7f\n\t"  // inc == 0
        "cp   r18, r16\n\t"
        "cpc  r19, r17\n\t"
        "cpc  r20, r10\n\t"
        "cpc  r21, r11\n\t"
        "brlt 8f\n\t"  // out_max < u_unsat: hold
        "rjmp 7f\n\t"
        "6:\n\t"
        "com  r21\n\t"  // B = -out_max
        "com  r20\n\t"
        "com  r19\n\t"
        "neg  r18\n\t"
        "sbci r19, 0xFF\n\t"
        "sbci r20, 0xFF\n\t"
        "sbci r21, 0xFF\n\t"
        "cp   r16, r18\n\t"
        "cpc  r17, r19\n\t"
        "cpc  r10, r20\n\t"
        "cpc  r11, r21\n\t"
        "brlt 8f\n\t"  // u_unsat < -out_max: hold
        "7:\n\t"
        // i_q8 = clamp(i_q8 + inc, +-i_max * 256)
        "ldd  r18, Y+0\n\t"
        "ldd  r19, Y+1\n\t"
        "ldd  r20, Y+2\n\t"
        "ldd  r21, Y+3\n\t"
        "add  r22, r18\n\t"
        "adc  r23, r19\n\t"
        "adc  r24, r20\n\t"
        "adc  r25, r21\n\t"
        "clr  r18\n\t"
        "ldd  r19, Z+0\n\t"
        "ldd  r20, Z+1\n\t"
        "ldd  r21, Z+2\n\t"
        "rcall .Lpid_clamp\n\t"
        "std  Y+0, r22\n\t"
        "std  Y+1, r23\n\t"
        "std  Y+2, r24\n\t"
        "std  Y+3, r25\n\t"
        "rjmp 9f\n\t"
        "8:\n\t"
        "ldd  r22, Y+0\n\t"
        "ldd  r23, Y+1\n\t"
        "ldd  r24, Y+2\n\t"
        "ldd  r25, Y+3\n\t"
        "9:\n\t"
        // result = clamp(p + d + (i_q8 >> 8), +-out_max)
        "mov  r22, r23\n\t"
        "mov  r23, r24\n\t"
        "mov  r24, r25\n\t"
        "lsl  r25\n\t"
        "sbc  r25, r25\n\t"
        "add  r22, r6\n\t"
        "adc  r23, r7\n\t"
        "adc  r24, r8\n\t"
        "adc  r25, r9\n\t"
        "ldd  r18, Z+4\n\t"
        "ldd  r19, Z+5\n\t"
        "ldd  r20, Z+6\n\t"
        "ldd  r21, Z+7\n\t"
        "rcall .Lpid_clamp\n\t"
        "pop  r29\n\t"
        "pop  r28\n\t"
        "pop  r17\n\t"
        "pop  r16\n\t"
        "pop  r11\n\t"
        "pop  r10\n\t"
        "pop  r9\n\t"
        "pop  r8\n\t"
        "pop  r7\n\t"
        "pop  r6\n\t"
        "pop  r5\n\t"
        "pop  r4\n\t"
        "pop  r3\n\t"
        "pop  r2\n\t"
        "ret\n"

        // ---- fd_pid_step_pi8: pid_step's first four arguments, T set
        ".global fd_pid_step_pi8\n"
        ".type fd_pid_step_pi8, @function\n"
        "fd_pid_step_pi8:\n\t"
        "set\n\t"
        "rjmp .Lpid_entry\n"

        // ---- fd_pid_preload (pid_preload's arguments: s, c, g, e, u_target = r15:r12, only read):
        // the C form below (the same operations on the same bits) with the subroutines here;
        // gcc 5.4's C form was 362 B. e waits on the stack while kp is clamped.
        ".global fd_pid_preload\n"
        ".type fd_pid_preload, @function\n"
        "fd_pid_preload:\n\t"
        "push r10\n\t"  // the mul scratch M and Y
        "push r11\n\t"
        "push r16\n\t"
        "push r17\n\t"
        "push r28\n\t"
        "push r29\n\t"
        "movw r28, r24\n\t"  // Y = s
        "movw r30, r22\n\t"  // Z = c
        "movw r26, r20\n\t"  // X = g
        "movw r22, r16\n\t"  // A = e = clamp(e, +-in_max)
        "movw r24, r18\n\t"
        "ldd  r18, Z+19\n\t"
        "ldd  r19, Z+20\n\t"
        "ldd  r20, Z+21\n\t"
        "ldd  r21, Z+22\n\t"
        "rcall .Lpid_clamp\n\t"
        "push r22\n\t"
        "push r23\n\t"
        "push r24\n\t"
        "push r25\n\t"
        "ld   r22, X+\n\t"  // A = clamp(kp, +-k_max)
        "ld   r23, X+\n\t"
        "ld   r24, X+\n\t"
        "ld   r25, X+\n\t"
        "rcall .Lpid_clampk\n\t"
        "pop  r21\n\t"  // B = e
        "pop  r20\n\t"
        "pop  r19\n\t"
        "pop  r18\n\t"
        "rcall .Lpid_mulin\n\t"
        "rcall .Lpid_halfasr\n\t"  // A = p = (kp e + half) >> sh
        "movw r18, r12\n\t"  // B = u_target - p - d_filt (mod 2^32, as the C form)
        "movw r20, r14\n\t"
        "sub  r18, r22\n\t"
        "sbc  r19, r23\n\t"
        "sbc  r20, r24\n\t"
        "sbc  r21, r25\n\t"
        "ldd  r22, Y+4\n\t"
        "ldd  r23, Y+5\n\t"
        "ldd  r24, Y+6\n\t"
        "ldd  r25, Y+7\n\t"
        "sub  r18, r22\n\t"
        "sbc  r19, r23\n\t"
        "sbc  r20, r24\n\t"
        "sbc  r21, r25\n\t"
        "movw r22, r18\n\t"  // A = i = clamp(B, +-i_max)
        "movw r24, r20\n\t"
        "ldd  r18, Z+0\n\t"
        "ldd  r19, Z+1\n\t"
        "ldd  r20, Z+2\n\t"
        "ldd  r21, Z+3\n\t"
        "rcall .Lpid_clamp\n\t"
        "std  Y+0, __zero_reg__\n\t"  // i_q8 = i * 256 (|i| <= i_max <= 0x3FFFFF: fits)
        "std  Y+1, r22\n\t"
        "std  Y+2, r23\n\t"
        "std  Y+3, r24\n\t"
        "pop  r29\n\t"
        "pop  r28\n\t"
        "pop  r17\n\t"
        "pop  r16\n\t"
        "pop  r11\n\t"
        "pop  r10\n\t"
        "ret\n"

        // ---- clampk: B = k_max, then clamp
        ".Lpid_clampk:\n\t"
        "ldd  r18, Z+23\n\t"
        "ldd  r19, Z+24\n\t"
        "ldd  r20, Z+25\n\t"
        "ldd  r21, Z+26\n"
        // ---- clamp: A = A < -B ? -B : (A > B ? B : A) for B >= 0 (every limit here: in_max >= 1,
        // k_max >= 1, out_max >= 0, i_max * 256 >= 0 by pid_config, and the constants). A >= 0
        // can only exceed B; A < 0 can only be below -B, and then A + B (no overflow: A < 0 <= B)
        // is negative, and A - (A + B) = -B.
        ".Lpid_clamp:\n\t"
        "sbrc r25, 7\n\t"
        "rjmp 1f\n\t"
        "cp   r18, r22\n\t"
        "cpc  r19, r23\n\t"
        "cpc  r20, r24\n\t"
        "cpc  r21, r25\n\t"
        "brge 2f\n\t"  // A <= B
        "movw r22, r18\n\t"
        "movw r24, r20\n\t"
        "ret\n"
        "1:\n\t"
        "add  r18, r22\n\t"
        "adc  r19, r23\n\t"
        "adc  r20, r24\n\t"
        "adc  r21, r25\n\t"
        "brpl 2f\n\t"  // A + B >= 0: A >= -B
        "sub  r22, r18\n\t"
        "sbc  r23, r19\n\t"
        "sbc  r24, r20\n\t"
        "sbc  r25, r21\n"
        "2:\n\t"
        "ret\n"

        // ---- mulin: B's top 16 bits all 0 or all 1 -> mul, else __mulsi3
        ".Lpid_mulin:\n\t"
        "cp   r20, r21\n\t"
        "brne 1f\n\t"
        "cpi  r20, 0\n\t"
        "breq .Lpid_mul\n\t"
        "cpi  r20, 0xFF\n\t"
        "breq .Lpid_mul\n\t"
        "1:\n\t"
        "push r26\n\t"
        "push r27\n\t"
        "push r30\n\t"
        "push r31\n\t"
        "call __mulsi3\n\t"  // r25:r22 *= r21:r18
        "pop  r31\n\t"
        "pop  r30\n\t"
        "pop  r27\n\t"
        "pop  r26\n\t"
        "ret\n"

        // ---- mul: A = A * B mod 2^32 for B in [-65536, 65535] (M scratch, r20 zero)
        ".Lpid_mul:\n\t"
        "clr  r20\n\t"
        "mul  r22, r18\n\t"  // a0 b0 @0
        "movw r16, r0\n\t"
        "mul  r24, r18\n\t"  // a2 b0 @16
        "movw r10, r0\n\t"
        "mul  r23, r18\n\t"  // a1 b0 @8
        "add  r17, r0\n\t"
        "adc  r10, r1\n\t"
        "adc  r11, r20\n\t"
        "mul  r22, r19\n\t"  // a0 b1 @8
        "add  r17, r0\n\t"
        "adc  r10, r1\n\t"
        "adc  r11, r20\n\t"
        "mul  r25, r18\n\t"  // a3 b0 @24 (low byte)
        "add  r11, r0\n\t"
        "mul  r24, r19\n\t"  // a2 b1 @24 (low byte)
        "add  r11, r0\n\t"
        "mul  r23, r19\n\t"  // a1 b1 @16
        "add  r10, r0\n\t"
        "adc  r11, r1\n\t"
        "clr  r1\n\t"
        "sbrs r21, 7\n\t"
        "rjmp 1f\n\t"
        "sub  r10, r22\n\t"  // B < 0: - 2^16 A
        "sbc  r11, r23\n\t"
        "1:\n\t"
        "movw r22, r16\n\t"
        "movw r24, r10\n\t"
        "ret\n"

        // ---- halfasr: A = (A + half) >> gain_shift
        ".Lpid_halfasr:\n\t"
        "ldd  r18, Z+15\n\t"
        "ldd  r19, Z+16\n\t"
        "ldd  r20, Z+17\n\t"
        "ldd  r21, Z+18\n\t"
        "add  r22, r18\n\t"
        "adc  r23, r19\n\t"
        "adc  r24, r20\n\t"
        "adc  r25, r21\n\t"
        "ldd  r21, Z+14\n"
        // ---- asr: A = A >> r21
        ".Lpid_asr:\n\t"
        "sbrs r21, 4\n\t"
        "rjmp 1f\n\t"
        "movw r22, r24\n\t"
        "mov  r24, r23\n\t"
        "lsl  r24\n\t"
        "sbc  r24, r24\n\t"
        "mov  r25, r24\n\t"
        "1:\n\t"
        "sbrs r21, 3\n\t"
        "rjmp 2f\n\t"
        "mov  r22, r23\n\t"
        "mov  r23, r24\n\t"
        "mov  r24, r25\n\t"
        "lsl  r25\n\t"
        "sbc  r25, r25\n\t"
        "2:\n\t"
        "andi r21, 7\n\t"
        "breq 4f\n\t"
        "3:\n\t"
        "asr  r25\n\t"
        "ror  r24\n\t"
        "ror  r23\n\t"
        "ror  r22\n\t"
        "dec  r21\n\t"
        "brne 3b\n\t"
        "4:\n\t"
        "ret\n\t");
}
#else
int32_t pid_step(PidState* s, const PidConfig* c, const PidGains* g, int32_t e, int32_t de,
                 uint8_t has_de) {
    e = fx_clampi(e, -c->in_max, c->in_max);
    const int32_t kp = fx_clampi(g->kp, -c->k_max, c->k_max);
    const int32_t ki = fx_clampi(g->ki, -c->k_max, c->k_max);
    const int32_t kd = fx_clampi(g->kd, -c->k_max, c->k_max);
    const uint8_t sh = c->gain_shift;
    const int32_t half = c->half;  // precomputed: a variable shift loops on the AVR

    if (!has_de) {
        // rate_hz is 16 bits (uint16_t): a 32 x 16 product, the same low 32 bits
        de = s->has_prev ? fx_mul32x16u(e - s->e_prev, c->rate_hz) : 0;
    }
    de = fx_clampi(de, -c->in_max, c->in_max);
    s->e_prev = e;
    s->has_prev = 1;

    const int32_t p = asr_gain(mul_in(kp, e) + half, sh);
    const int32_t d_raw = asr_gain(mul_in(kd, de) + half, sh);
    // d_filt += a (d_raw - d_filt); the step is clamped to 2^16 so that the product fits.
    const int32_t dd = fx_clampi(d_raw - s->d_filt, -(INT32_C(1) << 16), INT32_C(1) << 16);
    if (c->d_alpha_q15 >= 32767) {
        s->d_filt = d_raw;  // unfiltered (N = 0)
    } else {
        // d_alpha_q15 is int16_t (0 <= a <= 32767): a 32 x 16 product, |dd| <= 2^16
        s->d_filt += fx_asr(fx_mul32x16(dd, c->d_alpha_q15) + 16384, 15);
    }
    const int32_t d = s->d_filt;

    // Integral increment: (K_i e) per second times T, kept with 8 extra fraction bits.
    const int32_t lim = (INT32_C(1) << 20) - 1;
    const int32_t rate = fx_clampi(asr_gain(mul_in(ki, e), sh), -lim, lim);  // output units per second
    // dt_q16 is uint16_t (<= 2048): a 32 x 16 product
    const int32_t inc_q8 = fx_mul32x16u(rate, c->dt_q16) >> 8;  // |.| <= 2^20 * 2^11 / 2^8
    const int32_t i_lim_q8 = c->i_max * 256;
    const int32_t i_now = s->i_q8 >> 8;
    const int32_t u_unsat = p + i_now + d;
    // Conditional integration: hold the integral while the output is saturated and the
    // increment would push it further into saturation.
    const uint8_t hold = (u_unsat > c->out_max && inc_q8 > 0) ||
                         (u_unsat < -c->out_max && inc_q8 < 0);
    if (!hold) {
        s->i_q8 = fx_clampi(s->i_q8 + inc_q8, -i_lim_q8, i_lim_q8);
    }
    const int32_t i = s->i_q8 >> 8;
    return fx_clampi(p + i + d, -c->out_max, c->out_max);
}
#endif

#if !(defined(__AVR__) && defined(__AVR_HAVE_MUL__) && !defined(FD_PID_STEP_C))
// The C form is pid_step itself (the AVR entry is in pid_step's assembly above).
int32_t pid_step_pi8(PidState* s, const PidConfig* c, const PidGains* g, int32_t e) {
    return pid_step(s, c, g, e, 0, 1);
}
#endif

#if defined(__AVR__) && defined(__AVR_HAVE_MUL__) && !defined(FD_PID_STEP_C)
// Out of line: the caller passes what LTO does not make constant (the assembly entry inline
// there cost the per-tick controller_step 7 cycles of register pressure).
__attribute__((noinline)) void pid_preload(PidState* s, const PidConfig* c, const PidGains* g,
                                           int32_t e, int32_t u_target) {
    fd_pid_preload(s, c, g, e, u_target);
}
#else
__attribute__((noinline))
void pid_preload(PidState* s, const PidConfig* c, const PidGains* g, int32_t e, int32_t u_target) {
    e = fx_clamp(e, -c->in_max, c->in_max);
    const int32_t kp = fx_clamp(g->kp, -c->k_max, c->k_max);
    const uint8_t sh = c->gain_shift;
    const int32_t half = c->half;  // precomputed: a variable shift loops on the AVR
    const int32_t p = asr_gain(kp * e + half, sh);
    const int32_t i = fx_clamp(u_target - p - s->d_filt, -c->i_max, c->i_max);
    s->i_q8 = i * 256;
}
#endif

}  // namespace fd
