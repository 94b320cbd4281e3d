// app.h: the entry points the HALs call — init, feed received bytes, one 50 Hz step (encoder
// counts in, motor commands out), take bytes to transmit. Owns the link, parameters, safety,
// odometry, trajectory and controller, and dispatches decoded commands (ACK/NACK for each).
// Time is the tick count (never a clock): t_ms = ticks * 20.
#pragma once
#include <stdint.h>

#include "fd_pgm.h"  // before protocol.h (via link.h / params.h)
#include "controller.h"
#include "link.h"
#include "odometry.h"
#include "params.h"
#include "safety.h"
#include "trajectory.h"

namespace fd {

constexpr uint16_t kLoopRateHz = 50;
// A START_TRAJECTORY with the sequence number of the one that started the running trajectory,
// within this many ticks of it, is the host repeating a command whose ACK it lost: ACKed again,
// not restarted from where the robot is now (docs/protocol.md, "Commands and replies").
constexpr uint16_t kStartRepeatTicks = 3 * kLoopRateHz;
constexpr uint16_t kLoopPeriodUs = 20000;
// TX ring: one TELEMETRY (75 B on the wire) plus replies (ACK 8 B, PARAM_VALUE 23 B). The HAL
// sends straight from it (the Uno's UART ISR: fd_app_static()->link.tx_pop_byte; the host
// builds: app_take_tx). Override with -DFD_APP_TX_CAPACITY=n (75..255).
#ifndef FD_APP_TX_CAPACITY
#define FD_APP_TX_CAPACITY 128
#endif
constexpr uint16_t kAppTxCapacity = FD_APP_TX_CAPACITY;
constexpr uint8_t kFwMajor = 0;
constexpr uint8_t kFwMinor = 2;  // 0.2: protocol 2 (split telemetry, fault codes), the plain-C++ core
constexpr uint8_t kFwPatch = 0;

// The wiring parameters (motors_swapped ... encoder_right_reversed) as bits of App::wiring.
enum : uint8_t {
    kWireMotorsSwapped = 0x01,
    kWireMotorLeftReversed = 0x02,
    kWireMotorRightReversed = 0x04,
    kWireEncodersSwapped = 0x08,
    kWireEncoderLeftReversed = 0x10,
    kWireEncoderRightReversed = 0x20,
};

struct AppInit {
    uint8_t reset_cause;  // proto::ResetCause
    uint8_t build_flags;  // proto::BuildFlags bits
    uint8_t simulator;    // sets HelloFlags::kSimulator
};

struct App {
    LinkBuffers<kAppTxCapacity> link;
    ParamStore params;
    OdometryConfig odo_cfg;
    OdometryState odo;
    TrajState traj;
    ControllerConfig ctrl_cfg;
    ControllerState ctrl;
    Safety safety;
    TrajRef ref;
    uint32_t ticks;
    uint32_t traj_end_tick;  // 0 = no duration limit
    uint32_t start_tick;     // ticks when the running trajectory's START_TRAJECTORY came
    uint16_t host_timeout_ticks;
    uint16_t exec_us;
    uint16_t exec_max_us;
    uint16_t tick_overruns;
    int16_t pwm_l;  // last motor commands, duty/255
    int16_t pwm_r;
    uint8_t traj_state;  // proto::TrajectoryState
    uint8_t start_seq;   // that START_TRAJECTORY's sequence number
    uint8_t tlm_flags;
    uint8_t tlm_count;
    uint8_t last_nack;
    uint8_t hello_flags;
    uint8_t reset_cause;
    uint8_t build_flags;
    // TELEMETRY_DIAG: ticks since the last one, the TelemetryFlags seen since, and what the
    // last one reported of the modes and states (a change sends the next one at once)
    uint8_t diag_count;
    uint8_t diag_flags;
    uint8_t diag_key[5];
    // Stall / encoder-loss fault: the limit [ticks] and duty [duty/255] (0 = off), and how many
    // consecutive ticks each wheel was driven at that duty or more with at most 1 count
    uint16_t stall_limit_ticks;
    uint8_t stall_duty;
    uint16_t stall_ticks_l;
    uint16_t stall_ticks_r;
    // Wiring: the kWire* bits of the parameters; the last raw encoder inputs and the wheels'
    // counts built from their increments (enc_started: the inputs were seen once).
    uint8_t wiring;
    uint8_t enc_started;
    int32_t enc_in_l, enc_in_r;
    int32_t enc_l, enc_r;
    // MOTOR_TEST: the duties [duty/255] and the ticks left
    int16_t test_duty_l, test_duty_r;
    uint16_t test_ticks;
    // POSE_FIX: the odometry's recent poses and the fixes' counters (odometry.h)
    PoseFusion pose;
};

void app_init(App* a, const AppInit* init);
void app_feed(App* a, const uint8_t* data, uint16_t len);
// One control tick, in three parts so that nothing delays actuation:
//   app_prepare: the path's reference for this tick (it needs no measurement), before the HAL
//     reads the encoders.
//   app_control: odometry, safety, controller -> the motor commands in duty/255 (+-255).
//     enc_*: cumulative encoder counts; prev_exec_us: measured duration of the previous tick
//     (0 when unknown). The HAL writes the PWM as soon as this returns.
//   app_report: then the telemetry of the tick (encoding and framing into the TX ring).
// app_step runs the three (the host builds, which have no PWM register to write in between).
void app_prepare(App* a);
void app_control(App* a, int32_t enc_l, int32_t enc_r, uint16_t prev_exec_us, int16_t* pwm_l,
                 int16_t* pwm_r);
void app_report(App* a);
void app_step(App* a, int32_t enc_l, int32_t enc_r, uint16_t prev_exec_us, int16_t* pwm_l,
              int16_t* pwm_r);
uint16_t app_take_tx(App* a, uint8_t* buf, uint16_t cap);

// Re-derive every module configuration from the parameter store (after set/load/reset).
// Returns 0 (nothing applied) when the geometry is unusable although each value is in range.
uint8_t app_apply_params(App* a);

// The same entry points on one static instance, for the HALs.
void fd_app_init(const AppInit* init);
void fd_app_feed(const uint8_t* data, uint16_t len);
void fd_app_prepare();
void fd_app_control(int32_t enc_l, int32_t enc_r, uint16_t prev_exec_us, int16_t* pwm_l,
                    int16_t* pwm_r);
void fd_app_report();
// The static instance itself (HAL diagnostics, on-target benchmarks). It is constructed by
// fd_app_init (no static constructor): use it only after that.
App* fd_app_instance();

// Its storage, declared here so that a HAL's ISR reaches the instance at a link-time address
// (the Uno's UART ISR drains link's TX ring through fd_app_static(): no call, no pointer load).
alignas(App) extern uint8_t g_app_mem[sizeof(App)];
inline App* fd_app_static() { return reinterpret_cast<App*>(g_app_mem); }

}  // namespace fd
