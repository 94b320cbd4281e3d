// pid_selftest.cpp: runs the core's PID (firmware/core/pid.cpp, built for the ATmega328P) and the
// table blend (interp.h) on
// configurations, states and inputs placed in RAM by the simavr test (test_pid_avr.py), so the
// AVR assembly pid_step is checked against the host build of the portable C. Protocol: the test
// fills the buffers, sets fd_t_cmd and runs until the program has cleared it:
//   1: pid_config from fd_t_cfg (i_max, out_max, n_milli, rate_hz, gain_shift, in_max)
//   2: the PidState from fd_t_st (i_q8, d_filt, e_prev, has_prev)
//   3: fd_t_n steps, inputs fd_t_in[i] (kp, ki, kd, e, de, has_de), outputs fd_t_out[i]
//      (u, then the state after the step: i_q8, d_filt, e_prev, has_prev)
//   4: fd_t_n blends interp_lerp16(a, b, f) (interp.h), inputs fd_t_in[i] (a, b, f), result in
//      fd_t_out[i][0]
//   5: fd_t_n gain_scheduler_eval(e, de), inputs fd_t_in[i] (e, de), the three factors in
//      fd_t_out[i][0..2]
//   6: fd_t_n products pid_mul_lo(a, b) (pid.h), inputs fd_t_in[i] (a, b), result fd_t_out[i][0]
//   7: fd_t_n motor_flc_volts_q12(rpm_q4), inputs fd_t_in[i][0], result fd_t_out[i][0]
//   9: fd_t_n pid_preload(kp, ki, kd, e, u_target) (inputs fd_t_in[i][0..4]), each from the
//      state fd_t_st (i_q8, d_filt, e_prev, has_prev); the state after it in fd_t_out[i][1..4]
//   8: as 3 with pid_step_pi8(kp, ki, e) (inputs fd_t_in[i][0], [1], [3]; kd, de, has_de unused)
#include <stdint.h>

#include "gain_scheduler.h"
#include "interp.h"
#include "motor_flc.h"
#include "fixed.h"
#include "pid.h"

extern "C" {
volatile uint8_t fd_t_cmd;
volatile uint8_t fd_t_n;
int32_t fd_t_cfg[6];
int32_t fd_t_st[4];
int32_t fd_t_in[16][6];
int32_t fd_t_out[16][5];
}

namespace {
fd::PidConfig g_cfg;
fd::PidState g_st;
}  // namespace

int main(void) {
    for (;;) {
        const uint8_t op = fd_t_cmd;
        if (op == 1) {
            fd::pid_config(&g_cfg, fd_t_cfg[0], fd_t_cfg[1], (uint32_t)fd_t_cfg[2],
                           (uint16_t)fd_t_cfg[3], (uint8_t)fd_t_cfg[4], fd_t_cfg[5]);
            fd_t_cmd = 0;
        } else if (op == 2) {
            g_st.i_q8 = fd_t_st[0];
            g_st.d_filt = fd_t_st[1];
            g_st.e_prev = fd_t_st[2];
            g_st.has_prev = (uint8_t)fd_t_st[3];
            fd_t_cmd = 0;
        } else if (op == 3 || op == 8) {  // pid_step, or the wheel-PI entry (kd 0, de 0)
            const uint8_t n = fd_t_n;
            for (uint8_t i = 0; i < n; ++i) {
                const int32_t* in = fd_t_in[i];
                const fd::PidGains g = fd::pid_gains(in[0], in[1], in[2]);
                int32_t* out = fd_t_out[i];
                const int16_t e = fd::fx_sat16(in[3]);
                out[0] = op == 3 ? fd::pid_step(&g_st, &g_cfg, &g, e, fd::fx_sat16(in[4]),
                                                (uint8_t)in[5])
                                 : fd::pid_step_pi8(&g_st, &g_cfg, &g, e);
                out[1] = g_st.i_q8;
                out[2] = g_st.d_filt;
                out[3] = g_st.e_prev;
                out[4] = g_st.has_prev;
            }
            fd_t_cmd = 0;
        } else if (op == 9) {
            const uint8_t n = fd_t_n;
            for (uint8_t i = 0; i < n; ++i) {
                const int32_t* in = fd_t_in[i];
                const fd::PidGains g = fd::pid_gains(in[0], in[1], in[2]);
                g_st.i_q8 = fd_t_st[0];
                g_st.d_filt = fd_t_st[1];
                g_st.e_prev = fd_t_st[2];
                g_st.has_prev = (uint8_t)fd_t_st[3];
                fd::pid_preload(&g_st, &g_cfg, &g, fd::fx_sat16(in[3]), in[4]);
                int32_t* out = fd_t_out[i];
                out[1] = g_st.i_q8;
                out[2] = g_st.d_filt;
                out[3] = g_st.e_prev;
                out[4] = g_st.has_prev;
            }
            fd_t_cmd = 0;
        } else if (op == 4) {
            const uint8_t n = fd_t_n;
            for (uint8_t i = 0; i < n; ++i) {
                const int32_t* in = fd_t_in[i];
                fd_t_out[i][0] = fd::interp_lerp16((int16_t)in[0], (int16_t)in[1], (uint16_t)in[2]);
            }
            fd_t_cmd = 0;
        } else if (op == 6) {
            const uint8_t n = fd_t_n;
            for (uint8_t i = 0; i < n; ++i) {
                fd_t_out[i][0] = fd::pid_mul_lo(fd_t_in[i][0], fd_t_in[i][1]);
            }
            fd_t_cmd = 0;
        } else if (op == 7) {
            const uint8_t n = fd_t_n;
            for (uint8_t i = 0; i < n; ++i) {
                fd_t_out[i][0] = fd::motor_flc_volts_q12(fd_t_in[i][0]);
            }
            fd_t_cmd = 0;
        } else if (op == 5) {
            const uint8_t n = fd_t_n;
            for (uint8_t i = 0; i < n; ++i) {
                const fd::GainFactors gf = fd::gain_scheduler_eval(fd_t_in[i][0], fd_t_in[i][1]);
                fd_t_out[i][0] = gf.kp_q13;
                fd_t_out[i][1] = gf.ki_q13;
                fd_t_out[i][2] = gf.kd_q13;
            }
            fd_t_cmd = 0;
        }
    }
}
