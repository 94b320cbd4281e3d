// pid.h: discrete PID with the paper's derivative filter N, anti-windup by clamping and
// conditional integration, and bumpless gain changes (the integral accumulates K_i * e * T, so a
// new K_i changes the slope, never the value). Gains are supplied on every step.
//
//   P = K_p e                       K_* in Q(gain_shift), e and de in the caller's units
//   I <- sat(I + K_i e T, +-i_max)   (not integrated while the output saturates in e's direction)
//   D_f <- D_f + a (K_d de - D_f),   a = N T / (1 + N T)   (first-order filter, N in 1/s)
//   u = sat(P + I + D_f, +-out_max)
// de is either supplied (e.g. a kinematic derivative) or the backward difference (e - e_prev) / T.
// Range contract (enforced by clamping): |e|, |de| <= in_max <= 32767 (int16) and
// 0 <= K <= k_max = min((2^31 - 1) / in_max, 65535) (uint16), so every K * e is a 16 x 16 -> 32
// product that fits 31 bits; the integral rate K_i e / 2^shift is clamped to +-2^20.
#pragma once
#include <stdint.h>

namespace fd {

// The low 32 bits of a * b (what the plain 32 x 32 product gives, computed modulo 2^32 so that
// it is defined for any a, b); the call site says why b fits. tests/firmware/test_pid_avr.py
// checks the AVR build against the host build.
__attribute__((always_inline)) static inline int32_t pid_mul_lo(int32_t a, int32_t b) {
    return (int32_t)((uint32_t)a * (uint32_t)b);
}

struct PidGains {  // in Q(PidConfig::gain_shift), [0, 65535] (= k_max for every in_max <= 32767)
    uint16_t kp;
    uint16_t ki;
    uint16_t kd;
};

// Gains from 32-bit values (tests, the host interface), saturated to the PID's range [0, 65535].
PidGains pid_gains(int32_t kp, int32_t ki, int32_t kd);

struct PidConfig {
    int32_t i_max;        // integral limit, output units
    int32_t out_max;      // output limit, output units
    int16_t d_alpha_q15;  // derivative filter coefficient a (32767 = unfiltered)
    uint16_t dt_q16;      // step period T in seconds, Q16 (1311 for 50 Hz)
    uint16_t rate_hz;     // 1 / T, for the backward difference
    uint8_t gain_shift;   // fraction bits of the gains (12: 4096 = 1.0)
    int32_t half;         // 2^(gain_shift - 1) (0 for shift 0): rounding of the gain products
    int16_t in_max;       // input clamp, [1, 32767]
    uint16_t k_max;       // gain clamp, [0, 65535]
};

struct PidState {
    int32_t i_q8;    // integral, output units Q8 (8 extra fraction bits against truncation)
    int32_t d_filt;  // filtered derivative term, output units
    int32_t e_prev;
    uint8_t has_prev;
};


void pid_reset(PidState* s);
// rate_hz >= 32 (clamped); in_max clamped to [1, 32767]; N = n_milli / 1000 [1/s] (0: no filter).
void pid_config(PidConfig* c, int32_t i_max, int32_t out_max, uint32_t n_milli, uint16_t rate_hz,
                uint8_t gain_shift, int32_t in_max);

// One step. de: supplied derivative when has_de != 0, else the backward difference is used.
// e and de are int16 (callers saturate: the PID clamps them to +-in_max <= 32767 anyway).
int32_t pid_step(PidState* s, const PidConfig* c, const PidGains* g, int16_t e, int16_t de,
                 uint8_t has_de);
// The same for a PID whose output the caller adds to a feed-forward ff and saturates at
// +-cmd_max: the integral also holds while ff + output is saturated in the increment's direction
// (anti-windup on the final command, feed-forward included). pid_step is ff = 0, cmd_max =
// out_max.
int32_t pid_step_ff(PidState* s, const PidConfig* c, const PidGains* g, int16_t e, int16_t de,
                    uint8_t has_de, int32_t ff, int32_t cmd_max);

// pid_step(s, c, g, e, 0, 1) for the wheel PI's configuration: the same result and state, for
// c from pid_config with gain_shift 8, n_milli 0 (d_alpha 32767: unfiltered) and in_max <= 32768,
// g->kd == 0 and |g->kp|, |g->ki| <= c->k_max (known at configuration time, so no per-tick gain
// clamp: controller_configure's static_assert for the wheels). pid_step there: de = clamp(0) = 0, d_raw = (kd de + 128) >> 8 = 0, d_filt = d_raw = 0
// (unfiltered), so d = 0 and the rest is P and I with constant shifts.
// It is pid_step itself (tests/firmware/test_pid_avr.py checks the AVR build against the host
// build).
int32_t pid_step_pi8(PidState* s, const PidConfig* c, const PidGains* g, int16_t e);

// Bumpless transfer: set the integral so that the next output equals u_target with the new
// gains and the same error (clamped to +-i_max). Used on controller mode changes.

void pid_preload(PidState* s, const PidConfig* c, const PidGains* g, int16_t e, int32_t u_target);

// Clear the integral (and derivative memory) only, e.g. on a command timeout.
void pid_clear_integral(PidState* s);

// The integral term in output units.
static inline int32_t pid_integral(const PidState* s) { return s->i_q8 >> 8; }

}  // namespace fd
