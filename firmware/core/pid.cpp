// pid.cpp: see pid.h.
#include "pid.h"

#include "fixed.h"

namespace fd {

void pid_config(PidConfig* c, int16_t i_max, int16_t out_max, uint32_t n_milli, uint16_t rate_hz) {
    c->i_max = i_max < 0 ? (int16_t)0 : i_max;
    c->out_max = out_max < 0 ? (int16_t)0 : out_max;
    // a = N T / (1 + N T) = N / (N + rate), N in 1/1000 s^-1; N = 0 means no filter (a = 1)
    if (n_milli == 0 || rate_hz == 0) {
        c->d_alpha_q15 = 32767;
    } else {
        const uint32_t n = n_milli > 65535U ? 65535U : n_milli;
        c->d_alpha_q15 = (int16_t)((n * 32768UL) / (n + 1000UL * rate_hz));
    }
}

void pid_reset(PidState* s) {
    s->acc = 0;
    s->d_filt = 0;
}

namespace {

// (x K) >> SHIFT, rounded, saturated to int16: a P or D term in output units.
template <uint8_t SHIFT>
int16_t gain_term(int16_t x, uint16_t k) {
    if (k == 0) return 0;
    const int32_t p = fx_mulsu16(x, k);  // |x k| < 2^31
    return fx_sat16(fx_asr(p + (INT32_C(1) << (SHIFT - 1)), SHIFT));
}

// The integral increment in accumulator units: (e K_i T) shifted by INC_SHIFT, saturated so
// that one step can at most cross the accumulator's whole range.
template <int8_t INC_SHIFT>
int32_t increment(int16_t e, uint16_t ki) {
    const int32_t p = fx_mulsu16(e, ki);  // |e ki| < 2^31
    if (INC_SHIFT <= 0) return fx_asr(p, (uint8_t)-INC_SHIFT);
    const int32_t lim = INT32_C(0x7FFFFFFF) >> (INC_SHIFT > 0 ? INC_SHIFT : 0);
    return fx_clampi(p, -lim, lim) * (INT32_C(1) << (INC_SHIFT > 0 ? INC_SHIFT : 0));
}

}  // namespace

template <uint8_t P_SHIFT, int8_t INC_SHIFT>
int16_t PidLoop<P_SHIFT, INC_SHIFT>::step(PidState* s, const PidConfig* c, const PidGains* g,
                                          int16_t e, int16_t de, int16_t ff, int16_t cmd_max) {
    const int16_t p = gain_term<P_SHIFT>(e, g->kp);
    const int16_t d_raw = gain_term<P_SHIFT>(de, g->kd);
    if (c->d_alpha_q15 >= 32767) {
        s->d_filt = d_raw;  // unfiltered (N = 0)
    } else {
        // D_f += a (D - D_f), the step saturated to int16: one 16 x 16 product
        const int16_t step = fx_sat16((int32_t)d_raw - s->d_filt);
        s->d_filt = fx_sat16(s->d_filt + fx_asr(fx_mul16(step, c->d_alpha_q15) + 16384, 15));
    }
    const int32_t pd = (int32_t)p + s->d_filt;

    // Conditional integration on the final command: hold the integral while the command the
    // caller applies (ff + PID, or the PID at its own limit) saturates and the increment would
    // push it further in (only the side the increment points to is tested).
    const int32_t inc = g->ki == 0 ? 0 : increment<INC_SHIFT>(e, g->ki);
    if (inc != 0) {
        const int32_t u_pid = pd + pid_integral(s);
        const int32_t u_cmd = u_pid + ff;
        const bool hold = inc > 0 ? (u_cmd > cmd_max || u_pid > c->out_max)
                                  : (u_cmd < -cmd_max || u_pid < -c->out_max);
        if (!hold) {
            // acc + inc within +-i_max << 16, without overflowing on the way (|inc| < 2^31)
            const int32_t lim = (int32_t)c->i_max * 65536;
            if (inc > 0) {
                s->acc = s->acc > lim - inc ? lim : s->acc + inc;
            } else {
                s->acc = s->acc < -lim - inc ? -lim : s->acc + inc;
            }
        }
    }
    return (int16_t)fx_clampi(pd + pid_integral(s), -c->out_max, c->out_max);
}

template <uint8_t P_SHIFT, int8_t INC_SHIFT>
void PidLoop<P_SHIFT, INC_SHIFT>::preload(PidState* s, const PidConfig* c, const PidGains* g,
                                          int16_t e, int16_t u_target) {
    const int32_t i = (int32_t)u_target - gain_term<P_SHIFT>(e, g->kp) - s->d_filt;
    s->acc = fx_clampi(i, -c->i_max, c->i_max) * INT32_C(65536);
}

template struct PidLoop<15, -5>;  // OuterPid
template struct PidLoop<8, 4>;    // WheelPid

}  // namespace fd
