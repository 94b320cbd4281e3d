// pid.cpp: see pid.h.
#include "pid.h"

#include <stddef.h>

#include "fixed.h"

namespace fd {

namespace {

// x >> sh for other shifts than the controller's 8 (tests and other configurations): a
// variable shift, a loop on the AVR.
__attribute__((noinline)) int32_t asr_var(int32_t x, uint8_t sh) { return x >> sh; }

// x >> sh: the shift in use for both loops (8: gains Q8, a byte move) inline, others by call.
__attribute__((always_inline)) inline int32_t asr_gain(int32_t x, uint8_t sh) {
    return sh == 8U ? fx_asr(x, 8) : asr_var(x, sh);
}

}  // namespace

PidGains pid_gains(int32_t kp, int32_t ki, int32_t kd) {
    PidGains g;
    g.kp = (uint16_t)fx_clamp(kp, 0, 65535);
    g.ki = (uint16_t)fx_clamp(ki, 0, 65535);
    g.kd = (uint16_t)fx_clamp(kd, 0, 65535);
    return g;
}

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
    // 16-bit inputs and gains: |e| <= in_max <= 32767, 0 <= K <= k_max <= 65535
    c->in_max = (int16_t)fx_clamp(in_max, 1, 32767);
    c->k_max = (uint16_t)fx_clamp(INT32_C(0x7FFFFFFF) / c->in_max, 0, 65535);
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

int32_t pid_step(PidState* s, const PidConfig* c, const PidGains* g, int16_t e, int16_t de,
                 uint8_t has_de) {
    return pid_step_ff(s, c, g, e, de, has_de, 0, c->out_max);
}

// 16-bit clamp to +-lim (lim >= 0)
__attribute__((always_inline)) static inline int16_t clamp16(int16_t v, int16_t lim) {
    return v > lim ? lim : (v < -lim ? (int16_t)-lim : v);
}

int32_t pid_step_ff(PidState* s, const PidConfig* c, const PidGains* g, int16_t e_in, int16_t de_in,
                    uint8_t has_de, int32_t ff, int32_t cmd_max) {
    const int16_t in_max = (int16_t)c->in_max;  // in [1, 32767] (pid_config)
    const int16_t e = clamp16(e_in, in_max);
    const uint16_t kp = g->kp;  // [0, 65535] = [0, k_max]: no clamp
    const uint16_t ki = g->ki;
    const uint16_t kd = g->kd;
    const uint8_t sh = c->gain_shift;
    const int32_t half = c->half;  // precomputed: a variable shift loops on the AVR

    int16_t de = clamp16(de_in, in_max);
    if (!has_de) {
        // rate_hz is 16 bits (uint16_t): a 32 x 16 product, the same low 32 bits
        de = s->has_prev ? (int16_t)fx_clampi(fx_mul32x16u((int32_t)e - s->e_prev, c->rate_hz),
                                              -in_max, in_max)
                         : (int16_t)0;
    }
    s->e_prev = e;
    s->has_prev = 1;

    // K e: 16 x 16 -> 32 products (|K e| <= 65535 * 32767 < 2^31)
    const int32_t p = asr_gain(fx_mulsu16(e, kp) + half, sh);
    // kd = 0 (the wheel PIs, K_d = 0 set): (0 + half) >> sh is 0, without the product
    const int32_t d_raw = kd == 0 ? 0 : asr_gain(fx_mulsu16(de, kd) + half, sh);
    if (c->d_alpha_q15 >= 32767) {
        s->d_filt = d_raw;  // unfiltered (N = 0)
    } else {
        // d_filt += a (d_raw - d_filt); the step is clamped to 2^16, and a (Q15, 0 <= a <=
        // 32767) times it rounded is fx_mul_q15 (exact for |dd| < 2^30)
        const int32_t dd = fx_clampi(d_raw - s->d_filt, -(INT32_C(1) << 16), INT32_C(1) << 16);
        s->d_filt += fx_mul_q15(dd, c->d_alpha_q15);
    }
    // p + d once: |p|, |d| <= 2^22 here, so the sums below fit 31 bits
    const int32_t pd = p + s->d_filt;

    // Integral increment: (K_i e) per second times T, kept with 8 extra fraction bits.
    const int32_t lim = (INT32_C(1) << 20) - 1;
    // ki = 0 (flc mode): no increment, without the two products
    int32_t inc_q8 = 0;
    if (ki != 0) {
        const int32_t rate = fx_clampi(asr_gain(fx_mulsu16(e, ki), sh), -lim, lim);  // per second
        // dt_q16 is uint16_t (<= 2048): a 32 x 16 product
        inc_q8 = fx_mul32x16u(rate, c->dt_q16) >> 8;  // |.| <= 2^20 * 2^11 / 2^8
    }
    // Conditional integration on the final command: hold the integral while the command the
    // caller applies (ff + PID, or the PID output at its own limit) saturates and the increment
    // would push it further in: only the side the increment points to is tested (a zero
    // increment never holds). |ff| is a clamped command.
    uint8_t hold = 0;
    if (inc_q8 != 0) {
        const int32_t u_pid = pd + (s->i_q8 >> 8);
        const int32_t u_cmd = ff + u_pid;
        hold = inc_q8 > 0 ? (u_cmd > cmd_max || u_pid > c->out_max)
                          : (u_cmd < -cmd_max || u_pid < -c->out_max);
    }
    if (!hold) {
        const int32_t i_lim_q8 = c->i_max * 256;
        s->i_q8 = fx_clampi(s->i_q8 + inc_q8, -i_lim_q8, i_lim_q8);
    }
    return fx_clampi(pd + (s->i_q8 >> 8), -c->out_max, c->out_max);
}

int32_t pid_step_pi8(PidState* s, const PidConfig* c, const PidGains* g, int16_t e) {
    return pid_step(s, c, g, e, 0, 1);
}

__attribute__((noinline))
void pid_preload(PidState* s, const PidConfig* c, const PidGains* g, int16_t e, int32_t u_target) {
    const int16_t e16 = clamp16(e, (int16_t)c->in_max);
    const uint16_t kp = g->kp;
    const uint8_t sh = c->gain_shift;
    const int32_t half = c->half;  // precomputed: a variable shift loops on the AVR
    const int32_t p = asr_gain(fx_mulsu16(e16, kp) + half, sh);
    const int32_t i = fx_clamp(u_target - p - s->d_filt, -c->i_max, c->i_max);
    s->i_q8 = i * 256;
}

}  // namespace fd
