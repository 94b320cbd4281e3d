// pid.h: the discrete PID of both loops, 16-bit signals, with the paper's derivative filter N,
// anti-windup on the command actually applied, and bumpless gain changes.
//
//   P = K_p e,  D_f <- D_f + a (K_d de - D_f)  (a = N T / (1 + N T), N in 1/s)
//   I <- sat(I + K_i T e, +-i_max), held while the applied command saturates in e's direction
//   u = sat(P + I + D_f, +-out_max)
//
// The integral accumulates K_i T e, so a new K_i changes its slope, never its value. Gains are
// supplied on every step (the outer loop schedules them). One form for both loops; each loop's
// fixed-point scaling is its PidLoop instance (docs/control-law.md lists the units):
//   P, D = (e K_p) >> p_shift, (de K_d) >> p_shift          (16 x 16 -> 32 products)
//   the integral is held as a 32-bit accumulator, output units times 2^16: I = acc >> 16, and
//   the increment K_i T e is (e K_i) shifted by inc_shift (left if > 0, right if < 0).
#pragma once
#include <stdint.h>

namespace fd {

struct PidGains {
    uint16_t kp;
    uint16_t ki;  // K_i T: the increment per tick per unit of e
    uint16_t kd;
};

struct PidConfig {
    int16_t i_max;        // integral limit, output units, >= 0
    int16_t out_max;      // output limit, output units, >= 0
    int16_t d_alpha_q15;  // derivative filter coefficient a, [0, 32767] (32767: unfiltered)
};

struct PidState {
    int32_t acc;     // integral, output units << 16
    int16_t d_filt;  // filtered derivative term, output units
};

// n_milli: the derivative filter N in 1/1000 s^-1 (0: unfiltered); rate_hz: the loop rate.
void pid_config(PidConfig* c, int16_t i_max, int16_t out_max, uint32_t n_milli, uint16_t rate_hz);
void pid_reset(PidState* s);

// One loop's PID: P_SHIFT, the fraction bits of K_p and K_d relative to output / input units;
// INC_SHIFT: (e K_i) << INC_SHIFT (>> -INC_SHIFT when negative) is the increment in accumulator
// units (K_i holds K_i T). Two instances, OuterPid and WheelPid (below).
template <uint8_t P_SHIFT, int8_t INC_SHIFT>
struct PidLoop {
    // One step. ff: the feed-forward the caller adds to the output, cmd_max: the limit of the
    // command it applies (ff + output); both decide when the integral is held (anti-windup).
    static int16_t step(PidState* s, const PidConfig* c, const PidGains* g, int16_t e, int16_t de,
                        int16_t ff, int16_t cmd_max);
    // Bumpless transfer: set the integral so that the output for e (with the current D_f) is
    // u_target (within i_max).
    static void preload(PidState* s, const PidConfig* c, const PidGains* g, int16_t e,
                        int16_t u_target);
};

// Outer loop: e, de Q15 (normalised), K_p, K_d rad/s per unit in Q10, K_i T rad/s per unit per
// tick in Q16, output omega rad/s Q10: (Q15 Q10) >> 15 = Q10; (Q15 Q16) >> 5 = Q26 = Q10 << 16.
using OuterPid = PidLoop<15, -5>;
// Wheel PI: e mm/s Q4 (+-2047 mm/s), K_p duty_q15 per mm/s in Q4, K_i T duty_q15 per mm/s per
// tick in Q8, output duty Q15: (Q4 Q4) >> 8 = Q0; (Q4 Q8) << 4 = Q16.
using WheelPid = PidLoop<8, 4>;

// The integral term, output units.
static inline int16_t pid_integral(const PidState* s) { return (int16_t)(s->acc >> 16); }

}  // namespace fd
