// pid_selftest.cpp: runs the core's PID (firmware/core/pid.cpp, built for the ATmega328P) and the
// table blend (interp.h) on configurations, states and inputs placed in RAM by the simavr test
// (test_pid_avr.py), which compares them with the host build of the same C. Protocol: the test
// fills the buffers, sets fd_t_cmd and runs until the program has cleared it:
//   1: pid_config from fd_t_cfg (i_max, out_max, n_milli, rate_hz)
//   2: the PidState from fd_t_st (acc, d_filt)
//   3: fd_t_n steps, inputs fd_t_in[i] (loop, kp, ki, kd, e, de, ff, cmd_max; loop 0 OuterPid,
//      1 WheelPid), outputs fd_t_out[i] (u, then the state after the step: acc, d_filt)
//   4: fd_t_n blends interp_lerp16(a, b, f) (interp.h), inputs fd_t_in[i] (a, b, f), result in
//      fd_t_out[i][0]
//   5: fd_t_n gain_scheduler_eval(e, de), inputs fd_t_in[i] (e, de), the three factors in
//      fd_t_out[i][0..2]
//   7: fd_t_n motor_flc_volts_q12(rpm_q4), inputs fd_t_in[i][0], result fd_t_out[i][0]
//   9: fd_t_n preloads (loop, kp, e, u_target) (inputs fd_t_in[i][0..3]), each from the state
//      fd_t_st; the state after it in fd_t_out[i][1..2]
#include <stdint.h>

#include "gain_scheduler.h"
#include "interp.h"
#include "motor_flc.h"
#include "fixed.h"
#include "pid.h"

extern "C" {
volatile uint8_t fd_t_cmd;
volatile uint8_t fd_t_n;
int32_t fd_t_cfg[4];
int32_t fd_t_st[2];
int32_t fd_t_in[16][8];
int32_t fd_t_out[16][3];
}

namespace {
fd::PidConfig g_cfg;
fd::PidState g_st;
}  // namespace

int main(void) {
    for (;;) {
        const uint8_t op = fd_t_cmd;
        if (op == 1) {
            fd::pid_config(&g_cfg, (int16_t)fd_t_cfg[0], (int16_t)fd_t_cfg[1],
                           (uint32_t)fd_t_cfg[2], (uint16_t)fd_t_cfg[3]);
            fd_t_cmd = 0;
        } else if (op == 2) {
            g_st.acc = fd_t_st[0];
            g_st.d_filt = (int16_t)fd_t_st[1];
            fd_t_cmd = 0;
        } else if (op == 3) {
            const uint8_t n = fd_t_n;
            for (uint8_t i = 0; i < n; ++i) {
                const int32_t* in = fd_t_in[i];
                const fd::PidGains g = {(uint16_t)in[1], (uint16_t)in[2], (uint16_t)in[3]};
                const int16_t e = (int16_t)in[4];
                const int16_t de = (int16_t)in[5];
                const int16_t ff = (int16_t)in[6];
                const int16_t cmd_max = (int16_t)in[7];
                int32_t* out = fd_t_out[i];
                out[0] = in[0] == 0 ? fd::OuterPid::step(&g_st, &g_cfg, &g, e, de, ff, cmd_max)
                                    : fd::WheelPid::step(&g_st, &g_cfg, &g, e, de, ff, cmd_max);
                out[1] = g_st.acc;
                out[2] = g_st.d_filt;
            }
            fd_t_cmd = 0;
        } else if (op == 9) {
            const uint8_t n = fd_t_n;
            for (uint8_t i = 0; i < n; ++i) {
                const int32_t* in = fd_t_in[i];
                const fd::PidGains g = {(uint16_t)in[1], 0, 0};
                g_st.acc = fd_t_st[0];
                g_st.d_filt = (int16_t)fd_t_st[1];
                if (in[0] == 0) {
                    fd::OuterPid::preload(&g_st, &g_cfg, &g, (int16_t)in[2], (int16_t)in[3]);
                } else {
                    fd::WheelPid::preload(&g_st, &g_cfg, &g, (int16_t)in[2], (int16_t)in[3]);
                }
                fd_t_out[i][1] = g_st.acc;
                fd_t_out[i][2] = g_st.d_filt;
            }
            fd_t_cmd = 0;
        } else if (op == 4) {
            const uint8_t n = fd_t_n;
            for (uint8_t i = 0; i < n; ++i) {
                const int32_t* in = fd_t_in[i];
                fd_t_out[i][0] = fd::interp_lerp16((int16_t)in[0], (int16_t)in[1], (uint16_t)in[2]);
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
