// app.cpp: see app.h.
#include "app.h"

#include <stddef.h>

#include "fixed.h"
#include "gain_scheduler.h"
#include "trig.h"

namespace fd {

namespace {

using params::ParamId;

// A parameter's value by id, the table index resolved at compile time (params::index_of is
// constexpr): a direct load instead of a lookup call per use. The value is within its table
// range (params_set and params_load store no other, params_defaults the defaults).
template <ParamId kId>
int32_t P(const App* a) {
    constexpr int16_t kIndex = params::index_of((uint8_t)kId);
    static_assert(kIndex >= 0, "unknown parameter id");
    const int32_t v = a->params.values[kIndex];
    return v;
}

// Telemetry conversions. Each equals the plain form in its comment for every argument
// (tests/core/test_telemetry_conv.py runs both on the host: exhaustively where the argument has
// at most 2^20 distinct results, on every boundary and at random elsewhere); they avoid 32-bit
// shifts, compares and products that the result does not need. k * 1000 wraps modulo 2^32, as
// the plain form does on both targets.
// sat16((v + 512) >> 10): (v + 512) >> 10 fits 16 bits iff (v + 512) >> 16 is in [-512, 512).
int16_t q10_to_mm16(int32_t v) {
    const int32_t x = (int32_t)((uint32_t)v + 512U);
    const int16_t h = (int16_t)(x >> 16);
    if (h < -512) return -32768;
    if (h >= 512) return 32767;
    // |x| < 2^25 here: floor(x / 2^10) = h 2^6 + floor(lo / 2^10) (x = h 2^16 + lo) lies in
    // [-32768, 32767], so it is assembled in 16-bit operations
    return (int16_t)(uint16_t)((uint16_t)((uint16_t)h << 6) + (uint16_t)((uint16_t)x >> 10));
}
// mm Q4 and mm/s Q3 as whole mm, rounded.
int16_t q4_to_mm(int16_t v) { return (int16_t)(((int32_t)v + 8) >> 4); }
int16_t q3_to_mm(int16_t v) { return (int16_t)(((int32_t)v + 4) >> 3); }
// An outer gain K_p, K_d (Q10) as milli-units: (k * 1000 + 512) >> 10 (<= 64000).
uint16_t q10_to_milli(uint16_t k) { return (uint16_t)((fx_mulu16(k, 1000U) + 512U) >> 10); }
// K_i T (Q16 per tick) as K_i in milli-units: k rate 1000 / 2^16, rounded (<= 50000 at 50 Hz).
uint16_t ki_t_to_milli(uint16_t k) {
    static_assert(kLoopRateHz * 1000U <= 65535U, "the product's factor fits 16 bits");
    return (uint16_t)((fx_mulu16(k, (uint16_t)(kLoopRateHz * 1000U)) + 32768U) >> 16);
}
// clamp((f * 1000 + 4096) >> 13, 0, 65535) for a Q13 int16: 0 for f <= 0, else
// (8000 f + 32768) >> 16 (< 2^28, no clamp: 16 x 16 product, the high word). Out of line with
// the product inline (three inlined copies each called libgcc's __usmulhisi3).
__attribute__((noinline)) uint16_t q13_to_milli(int16_t f) {
    if (f <= 0) return 0;
    return (uint16_t)((fx_mulu16((uint16_t)f, 8000U) + 32768U) >> 16);
}
// The motor command in duty/255: (d * 255 + 16384) >> 15 for a Q15 duty (|d 255| < 2^23), a
// 16 x 16 product. tests/firmware/test_telemetry_avr.py checks the AVR build for every int16.
inline int16_t duty_q15_to_255(int16_t d) {
    return (int16_t)fx_asr(fx_mul16(d, 255) + 16384, 15);
}
// Counters into TELEMETRY's u8 fields, saturating (a plain conversion would wrap: 256 errors
// would read 0).
uint8_t sat8(uint16_t v) { return v > 255U ? 255U : (uint8_t)v; }

// ms -> ticks, rounded up (the product wraps modulo 2^32): out of line, two callers.
__attribute__((noinline)) uint32_t ms_to_ticks(uint32_t ms) {
    return (ms * kLoopRateHz + 999U) / 1000U;
}

__attribute__((noinline)) void send_ack(App* a, const LinkFrame* f) {
    proto::Ack m;
    m.msg_id = f->msg_id;
    m.seq = f->seq;
    a->link.send_msg(m);
}

void send_nack(App* a, const LinkFrame* f, proto::NackCode code) {
    proto::Nack m;
    m.msg_id = f->msg_id;
    m.seq = f->seq;
    m.code = (uint8_t)code;
    a->last_nack = m.code;
    a->link.send_msg(m);
}

// reply: answers a HELLO_REQUEST (HelloFlags::kReply); the boot HELLO has it clear, which
// tells a host that the frame sequence restarts.
void send_hello(App* a, bool reply) {
    proto::Hello m;
    m.fw_major = kFwMajor;
    m.fw_minor = kFwMinor;
    m.fw_patch = kFwPatch;
    m.protocol_version = proto::kProtocolVersion;
    m.schema_hash = proto::kSchemaHash32;
    m.gain_table_hash = gain_scheduler_table_hash();
    m.loop_rate_hz = kLoopRateHz;
    m.reset_cause = a->reset_cause;
    m.flags = (uint8_t)(a->hello_flags | (reply ? (uint8_t)proto::HelloFlags::kReply : 0));
    m.build_flags = a->build_flags;
    a->link.send_msg(m);
}

void send_status(App* a) {
    const LinkCounters& c = a->link.counters();
    proto::Status m;
    m.uptime_ms = a->ticks * (1000U / kLoopRateHz);
    m.rx_frames = c.rx_frames;
    // crc_errors, framing_errors, overruns, dropped_tx: the four consecutive u16 fields, the
    // counters' own width (both little-endian)
    static_assert(offsetof(LinkCounters, framing_errors) == offsetof(LinkCounters, crc_errors) + 2 &&
                      offsetof(LinkCounters, overruns) == offsetof(LinkCounters, crc_errors) + 4 &&
                      offsetof(LinkCounters, dropped_tx) == offsetof(LinkCounters, crc_errors) + 6,
                  "LinkCounters layout");
    static_assert(offsetof(proto::Status, framing_errors) == offsetof(proto::Status, crc_errors) + 2 &&
                      offsetof(proto::Status, rx_overruns) == offsetof(proto::Status, crc_errors) + 4 &&
                      offsetof(proto::Status, dropped_tx) == offsetof(proto::Status, crc_errors) + 6,
                  "Status layout");
    __builtin_memcpy(reinterpret_cast<uint8_t*>(&m) + offsetof(proto::Status, crc_errors),
                     &c.crc_errors, 4 * sizeof c.crc_errors);
    m.tick_overruns = a->tick_overruns;
    m.tx_free = a->link.tx_free();
    m.tx_capacity = a->link.tx_capacity();
    m.exec_max_us = a->exec_max_us;
    m.state = a->safety.state;
    m.param_source = a->params.source;
    m.last_nack = a->last_nack;
    m.reset_cause = a->reset_cause;
    m.fault = a->safety.state == kSafetyFault ? a->safety.fault : (uint8_t)kFaultNone;
    a->link.send_msg(m);
}

void send_param_value(App* a, uint8_t id) {
    // id is known (the callers checked): the row's words straight from PROGMEM into the message
    // (params_info's copy through the stack, inlined here, cost ~90 B).
    const int16_t idx = params_index(id);
    const params::ParamInfo* row = params_row((uint8_t)idx);
    // min, max, default: consecutive in the row and in the message, one 12-byte copy (the three
    // 32-bit reads kept fd_pgm_read_i32 out of line for every PROGMEM reader: -86 B in all).
    static_assert(offsetof(params::ParamInfo, max) == offsetof(params::ParamInfo, min) + 4 &&
                      offsetof(params::ParamInfo, def) == offsetof(params::ParamInfo, min) + 8 &&
                      offsetof(proto::ParamValue, max_value) ==
                          offsetof(proto::ParamValue, min_value) + 4 &&
                      offsetof(proto::ParamValue, default_value) ==
                          offsetof(proto::ParamValue, min_value) + 8,
                  "min, max, default are consecutive");
    proto::ParamValue m;
    m.id = id;
    m.value = a->params.values[idx];
    const uint8_t* src = reinterpret_cast<const uint8_t*>(&row->min);
    uint8_t* dst = reinterpret_cast<uint8_t*>(&m.min_value);
    for (uint8_t i = 0; i < 12; ++i) {
        dst[i] = fd_pgm_read_u8(src + i);
    }
    a->link.send_msg(m);
}

// Everything stops: targets, trajectory, integrators.
void stop_motion(App* a, uint8_t traj_state) {
    if (a->traj.kind != kTrajNone) {
        a->traj_state = traj_state;
    }
    traj_reset(&a->traj);
    a->traj_end_tick = 0;
    a->test_ticks = 0;
    controller_reset(&a->ctrl);
}

// Out of line (as start_trajectory): inlined into its single caller each costs more flash
// (register pressure in the big caller) than the call: -290 B and -140 B on the AVR.
__attribute__((noinline)) void send_telemetry(App* a) {
    proto::Telemetry m;
    const ControllerState& c = a->ctrl;
    m.t_ms = (a->ticks - 1U) * (1000U / kLoopRateHz);  // the tick app_control just ran
    m.state = a->safety.state;
    m.traj_state = a->traj_state;
    m.x_mm = q10_to_mm16(a->odo.x_mm_q10);
    m.y_mm = q10_to_mm16(a->odo.y_mm_q10);
    m.theta_mrad = trig_b32_to_mrad((int32_t)a->odo.theta_b32);
    m.ref_x_mm = q10_to_mm16(a->ref.x_mm_q10);
    m.ref_y_mm = q10_to_mm16(a->ref.y_mm_q10);
    m.ref_theta_mrad = trig_b32_to_mrad((int32_t)a->ref.theta_b32);
    m.e_y_mm = q4_to_mm(c.err.ey_mm_q4);
    m.v_cmd_l_mm_s = q3_to_mm(c.vl_target_mm_s_q3);
    m.v_cmd_r_mm_s = q3_to_mm(c.vr_target_mm_s_q3);
    m.kp_milli = q10_to_milli(c.k.kp);
    m.ki_milli = ki_t_to_milli(c.k.ki);
    m.kd_milli = q10_to_milli(c.k.kd);
    m.dkp_milli = q13_to_milli(c.gf.kp_q13);
    m.dki_milli = q13_to_milli(c.gf.ki_q13);
    m.dkd_milli = q13_to_milli(c.gf.kd_q13);
    a->link.send_msg(m);
}

__attribute__((noinline)) void send_diag(App* a) {
    proto::TelemetryDiag m;
    const ControllerState& c = a->ctrl;
    m.controller = a->ctrl_cfg.mode;
    m.inner = a->ctrl_cfg.wheel.inner_mode;
    m.traj_kind = a->traj.kind;
    m.fault = a->safety.state == kSafetyFault ? a->safety.fault : (uint8_t)kFaultNone;
    m.flags = a->diag_flags;
    m.e_x_mm = q4_to_mm(c.err.ex_mm_q4);
    m.e_theta_mrad = trig_b32_to_mrad((int32_t)c.err.eth_b16 * 65536);
    // (twice a second: the plain shift and the out-of-line clamp)
    m.e_comp_mm = (uint16_t)fx_clamp(
        (tracking_composite_mm_q4(&c.err, P<ParamId::kAlphaE>(a)) + 8) >> 4, 0, 65535);
    m.v_meas_l_mm_s = q3_to_mm(a->odo.v_l_mm_s_q3);
    m.v_meas_r_mm_s = q3_to_mm(a->odo.v_r_mm_s_q3);
    m.pwm_l = a->pwm_l;
    m.pwm_r = a->pwm_r;
    m.exec_us = a->exec_us;
    m.exec_max_us = a->exec_max_us;
    const LinkCounters& lc = a->link.counters();
    m.crc_errors = sat8(lc.crc_errors);
    m.overruns = sat8(a->tick_overruns);
    m.dropped_tx = sat8(lc.dropped_tx);
    m.pose_fixes = a->pose.fixes;
    m.pose_rejects = a->pose.rejects;
    a->link.send_msg(m);
}

// The stall / encoder-loss fault: a wheel that was driven at stall_duty or more during the last
// period (prev_pwm, the command applied since the previous tick) and moved at most one count
// adds a tick; any other tick starts the count again. stall_limit_ticks of them in a row fault.
// Out of line: one copy for the two wheels (-84 B, ~20 cycles a tick while armed).
__attribute__((noinline)) uint8_t stall_step(uint16_t* ticks, int16_t prev_pwm, int16_t d_counts,
                                             uint8_t duty, uint16_t limit) {
    const int16_t p = prev_pwm < 0 ? (int16_t)-prev_pwm : prev_pwm;
    const int16_t d = d_counts < 0 ? (int16_t)-d_counts : d_counts;
    if (duty == 0 || limit == 0 || p < duty || d > 1) {
        *ticks = 0;
        return 0;
    }
    if (*ticks < 0xFFFFU) ++*ticks;
    return *ticks >= limit;
}

// 0 when started, else the NackCode of the refusal (no code is 0; returned, not stored through
// a pointer into the caller's frame).
static_assert((uint8_t)proto::NackCode::kOutOfRange != 0 && (uint8_t)proto::NackCode::kBadEnum != 0,
              "NackCodes are nonzero");
__attribute__((noinline)) uint8_t start_trajectory(App* a, const proto::StartTrajectory& m) {
    constexpr uint8_t kOutOfRange = (uint8_t)proto::NackCode::kOutOfRange;
    if (m.speed_mm_s < -2000 || m.speed_mm_s > 2000 || m.direction < -1 || m.direction > 1 ||
        m.offset_heading_mrad < -3142 || m.offset_heading_mrad > 3142) {
        return kOutOfRange;
    }
    // The path's origin: the current pose shifted by the offset, given in the robot frame.
    const uint32_t th = a->odo.theta_b32;
    const SinCos sc = trig_sincos_q15(th);  // saturated at +-32767: an offset of <= 32 m
    const int32_t ox = (int32_t)m.offset_x_mm * 1024;  // mm Q10, |ox| < 2^25
    const int32_t oy = (int32_t)m.offset_y_mm * 1024;
    TrajPose o;
    o.x_mm_q10 = a->odo.x_mm_q10 + fx_mul_q15(ox, sc.c) - fx_mul_q15(oy, sc.s);
    o.y_mm_q10 = a->odo.y_mm_q10 + fx_mul_q15(ox, sc.s) + fx_mul_q15(oy, sc.c);
    // mrad -> binary angle: 2^32 / (2000 pi) = 683565.3 per mrad; the product wraps mod 2^32.
    o.theta_b32 = th + (uint32_t)(int32_t)m.offset_heading_mrad * 683565u;
    switch (m.kind) {
        case kTrajLine:
            traj_start_line(&a->traj, &o, m.speed_mm_s, m.length_mm, kLoopRateHz);
            break;
        case kTrajCircle:
        case kTrajEight: {
            // traj_start_eight is a CCW circle set-up with kind = eight: one call site here
            // (each inlined start_round costs ~140 B on the AVR).
            const uint8_t eight = m.kind == kTrajEight;
            if (!traj_start_circle(&a->traj, &o, m.radius_mm, m.speed_mm_s,
                                   (int8_t)(!eight && m.direction < 0 ? -1 : 1), m.laps,
                                   kLoopRateHz)) {
                return kOutOfRange;
            }
            if (eight) {
                a->traj.kind = kTrajEight;
            }
            break;
        }
        case kTrajSquare: {
            // corners turned in place with the wheels at the path speed: omega = 2 v / b,
            // within omega_max [mrad/s]; b from the odometry's wheelbase [um]
            const int32_t b_mm = P<ParamId::kWheelbase>(a) / 1000;
            int32_t turn = b_mm > 0 ? fx_muldiv(m.speed_mm_s, 2000, b_mm) : 0;
            if (turn > P<ParamId::kOmegaMax>(a)) {
                turn = P<ParamId::kOmegaMax>(a);
            }
            if (!traj_start_square(&a->traj, &o, m.length_mm, m.speed_mm_s,
                                   (int8_t)(m.direction < 0 ? -1 : 1), m.laps, turn,
                                   kLoopRateHz)) {
                return kOutOfRange;
            }
            break;
        }
        case kTrajTwist:
            traj_start_twist(&a->traj);
            break;
        default:
            return (uint8_t)proto::NackCode::kBadEnum;
    }
    controller_clear_integrators(&a->ctrl);
    a->traj_end_tick = m.duration_ms ? a->ticks + ms_to_ticks(m.duration_ms) : 0;
    a->traj_state = (uint8_t)proto::TrajectoryState::kRunning;
    return 0;
}

// The payloads of the commands that have one. dispatch has checked f->len ==
// payload_size(msg_id), which is the member's kSize (static_asserts), and copies the frame's
// payload into it once for every case (one copy call instead of one per case: -44 B on the AVR).
union CommandPayload {
    proto::SetMode set_mode;
    proto::StartTrajectory start;
    proto::Twist twist;
    proto::MotorTest motor_test;
    proto::ParamGet param_get;
    proto::ParamSet param_set;
    proto::PoseFix pose_fix;
};

template <class T>
constexpr bool payload_matches() {
    return proto::payload_size(T::kId) == T::kSize;
}
static_assert(payload_matches<proto::MotorTest>(), "generated sizes disagree");
static_assert(payload_matches<proto::SetMode>() && payload_matches<proto::StartTrajectory>() &&
                  payload_matches<proto::Twist>() && payload_matches<proto::ParamGet>() &&
                  payload_matches<proto::ParamSet>() && payload_matches<proto::PoseFix>(),
              "generated sizes disagree");

// Every command's payload fits the union (the copy takes f->len bytes).
constexpr bool payloads_fit(uint8_t id) {
    return id >= 0x40 ||
           ((proto::payload_size(id) == proto::kUnknownSize ||
             proto::payload_size(id) <= sizeof(CommandPayload)) &&
            payloads_fit((uint8_t)(id + 1)));
}
static_assert(payloads_fit(0x02), "a command payload is larger than CommandPayload");

// The payload sizes of the command ids 0x02 .. 0x24 (kUnknownSize: none), from the generated
// payload_size at compile time: a PROGMEM byte an id instead of its compare tree (-16 B).
constexpr uint8_t kCmdFirst = 0x02;
constexpr uint8_t kCmdCount = 0x25 - kCmdFirst;
struct CmdSizes {
    uint8_t n[kCmdCount];
};
constexpr CmdSizes cmd_sizes() {
    CmdSizes s{};
    for (uint8_t i = 0; i < kCmdCount; ++i) {
        s.n[i] = proto::payload_size((uint8_t)(kCmdFirst + i));
    }
    return s;
}
constexpr CmdSizes kCmdSizes FD_PROGMEM = cmd_sizes();
// The ids past the table up to 0x3F are no commands.
constexpr bool no_cmd_after_table(uint8_t id) {
    return id >= 0x40 || (proto::payload_size(id) == proto::kUnknownSize &&
                          no_cmd_after_table((uint8_t)(id + 1)));
}
static_assert(no_cmd_after_table(kCmdFirst + kCmdCount), "a command id past kCmdSizes");

__attribute__((noinline)) void dispatch(App* a, const LinkFrame* f) {
    using proto::MsgId;
    using proto::NackCode;
    const uint8_t cmd = (uint8_t)(f->msg_id - kCmdFirst);
    const uint8_t expected =
        cmd < kCmdCount ? fd_pgm_read_u8(&kCmdSizes.n[cmd]) : proto::kUnknownSize;
    const MsgId id = (MsgId)f->msg_id;
    if (expected == proto::kUnknownSize) {
        send_nack(a, f, NackCode::kUnknownMessage);
        return;
    }
    if (f->len != expected) {
        send_nack(a, f, NackCode::kBadLength);
        return;
    }
    // PARAM_SAVE, PARAM_LOAD and PARAM_RESET are refused while armed (the EEPROM write blocks,
    // a new configuration would jump the running controller): one check for the three.
    static_assert((uint8_t)MsgId::kParamLoad == (uint8_t)MsgId::kParamSave + 1 &&
                      (uint8_t)MsgId::kParamReset == (uint8_t)MsgId::kParamSave + 2,
                  "PARAM_SAVE, PARAM_LOAD, PARAM_RESET are consecutive ids");
    if ((uint8_t)(f->msg_id - (uint8_t)MsgId::kParamSave) < 3U &&
        safety_motors_enabled(&a->safety)) {
        send_nack(a, f, NackCode::kBusy);
        return;
    }
    // START_TRAJECTORY, TWIST and MOTOR_TEST move the robot: refused unless armed.
    if ((id == MsgId::kStartTrajectory || id == MsgId::kTwist || id == MsgId::kMotorTest) &&
        !safety_motors_enabled(&a->safety)) {
        send_nack(a, f, NackCode::kNotArmed);
        return;
    }
    CommandPayload p;
    proto::detail::copy(reinterpret_cast<uint8_t*>(&p), f->payload, f->len);
    // ARM, DISARM and CLEAR_FAULT refused by the safety state machine share one NACK site.
    uint8_t bad_state = 0;
    switch (id) {
        case MsgId::kHelloRequest:
            send_hello(a, true);
            return;
        case MsgId::kStatusRequest:
            send_status(a);
            return;
        case MsgId::kArm:
            bad_state = !safety_arm(&a->safety);
            break;
        case MsgId::kDisarm:
            if (safety_disarm(&a->safety)) {
                stop_motion(a, (uint8_t)proto::TrajectoryState::kAborted);
            } else {
                bad_state = 1;
            }
            break;
        case MsgId::kEstop:
            safety_estop(&a->safety);
            stop_motion(a, (uint8_t)proto::TrajectoryState::kAborted);
            break;
        case MsgId::kClearFault:
            if (safety_clear_fault(&a->safety)) {
                a->odo.fault = 0;
            } else {
                bad_state = 1;
            }
            break;
        case MsgId::kSetMode: {
            const proto::SetMode& m = p.set_mode;
            if (m.controller > kCtrlAlg2 || m.inner > kInnerFlc) {
                send_nack(a, f, NackCode::kBadEnum);
                return;
            }
            params_set(&a->params, (uint8_t)ParamId::kControllerMode, m.controller);
            params_set(&a->params, (uint8_t)ParamId::kInnerMode, m.inner);
            app_apply_params(a);
            break;
        }
        case MsgId::kStartTrajectory: {
            const proto::StartTrajectory& m = p.start;
            if (a->traj_state == (uint8_t)proto::TrajectoryState::kRunning &&
                f->seq == a->start_seq && a->ticks - a->start_tick < kStartRepeatTicks) {
                break;  // a repeat (its ACK was lost): ACK again, keep the path it started
            }
            const uint8_t code = start_trajectory(a, m);
            if (code != 0) {
                send_nack(a, f, (NackCode)code);
                return;
            }
            a->start_seq = f->seq;
            a->start_tick = a->ticks;
            break;
        }
        case MsgId::kStopTrajectory:
            if (a->traj.kind != kTrajNone) {
                a->traj_state = (uint8_t)proto::TrajectoryState::kAborted;
            }
            traj_stop(&a->traj);  // reference holds; the rate limits brake the robot
            a->traj_end_tick = 0;
            break;
        case MsgId::kTwist: {
            const proto::Twist& m = p.twist;
            if (m.v_mm_s < -2000 || m.v_mm_s > 2000 || m.omega_mrad_s < -20000 ||
                m.omega_mrad_s > 20000) {
                send_nack(a, f, NackCode::kOutOfRange);
                return;
            }
            // A new twist clears the integrators; traj_twist_command starts it (traj_start_twist)
            // when none runs (one inlined start instead of two; the two states are independent).
            if (a->traj.kind != kTrajTwist) {
                controller_clear_integrators(&a->ctrl);
            }
            traj_twist_command(&a->traj, m.v_mm_s, m.omega_mrad_s);
            a->traj_state = (uint8_t)proto::TrajectoryState::kRunning;
            break;
        }
        case MsgId::kMotorTest: {
            const proto::MotorTest& m = p.motor_test;
            const int16_t lim = (int16_t)P<ParamId::kPwmLimit>(a);
            if (m.left_duty < -lim || m.left_duty > lim || m.right_duty < -lim ||
                m.right_duty > lim || m.duration_ms < 20 || m.duration_ms > 10000) {
                send_nack(a, f, NackCode::kOutOfRange);
                return;
            }
            stop_motion(a, (uint8_t)proto::TrajectoryState::kAborted);
            a->traj.kind = kTrajMotorTest;
            a->traj_state = (uint8_t)proto::TrajectoryState::kRunning;
            a->test_duty_l = m.left_duty;
            a->test_duty_r = m.right_duty;
            a->test_ticks = (uint16_t)ms_to_ticks(m.duration_ms);
            break;
        }
        case MsgId::kPoseFix: {
            // A stream: no ACK (a NACK only for a fix the robot cannot use at all)
            const proto::PoseFix& m = p.pose_fix;
            const uint8_t reset = m.flags & (uint8_t)proto::PoseFixFlags::kReset;
            if (m.age_ms >= kPoseRingLen * (1000U / kLoopRateHz) || (m.flags & ~reset)) {
                send_nack(a, f, NackCode::kOutOfRange);
                return;
            }
            // pose_gain [1/1000, 0..1000] -> Q15: (g 8388) >> 8 (1000 -> 32765, a byte shift);
            // reset: adopt the fix (gain 1, no gate)
            static_assert(kLoopRateHz == 50, "age_ms / 20 below");
            const uint16_t g =
                reset ? (uint16_t)32768U
                      : (uint16_t)(fx_mulu16((uint16_t)P<ParamId::kPoseGain>(a), 8388U) >> 8);
            // lag = floor(age_ms / 20) = (age_ms 3277) >> 16 for age_ms < 240: 3277 / 2^16
            // exceeds 1/20 by 6.1e-6, so the product lies at most 0.0015 above age_ms / 20,
            // which is an integer or at least 0.05 below the next one (exact, no division)
            static_assert(offsetof(proto::PoseFix, x_mm) == 0 &&
                              offsetof(proto::PoseFix, y_mm) == 2 &&
                              offsetof(proto::PoseFix, theta_b16) == 4,
                          "x, y, theta: the first three int16 of the payload");
            pose_fix_fuse(&a->pose, &a->odo, f->payload,
                          (uint8_t)(fx_mulu16(m.age_ms, 3277U) >> 16), g,
                          reset ? (uint16_t)0 : (uint16_t)P<ParamId::kPoseGate>(a));
            return;
        }
        case MsgId::kParamGet: {
            const proto::ParamGet& m = p.param_get;
            if (params_index(m.id) < 0) {
                send_nack(a, f, NackCode::kBadParamId);
                return;
            }
            send_param_value(a, m.id);
            return;  // answered by PARAM_VALUE
        }
        case MsgId::kParamSet: {
            const proto::ParamSet& m = p.param_set;
            // The id is checked once here (params_get would look it up again).
            const int16_t idx = params_index(m.id);
            if (idx < 0) {
                send_nack(a, f, NackCode::kBadParamId);
                return;
            }
            const int32_t old = a->params.values[idx];
            const uint8_t old_source = a->params.source;
            const uint8_t r = params_set(&a->params, m.id, m.value);
            if (r != kParamOk) {  // kParamOutOfRange (the id is known)
                send_nack(a, f, NackCode::kOutOfRange);
                return;
            }
            if (!app_apply_params(a)) {
                // in range but unusable together with the others (geometry): refuse, restore
                a->params.values[idx] = old;
                a->params.source = old_source;
                app_apply_params(a);
                send_nack(a, f, NackCode::kOutOfRange);
                return;
            }
            send_ack(a, f);
            send_param_value(a, m.id);
            return;
        }
        case MsgId::kParamSave:
            if (!params_save(&a->params)) {
                send_nack(a, f, NackCode::kEepromError);
                return;
            }
            break;
        case MsgId::kParamLoad:
            if (!params_load(&a->params)) {
                send_nack(a, f, NackCode::kEepromError);
                return;
            }
            if (!app_apply_params(a)) {
                params_defaults(&a->params);
                app_apply_params(a);
                send_nack(a, f, NackCode::kEepromError);
                return;
            }
            break;
        case MsgId::kParamReset:
            params_defaults(&a->params);
            app_apply_params(a);
            break;
        default:
            send_nack(a, f, NackCode::kUnknownMessage);
            return;
    }
    if (bad_state) {
        send_nack(a, f, NackCode::kBadState);
        return;
    }
    send_ack(a, f);
}

// The static instance is constructed by fd_app_init, not by a static constructor: the Link's
// constructor as a dynamic initialiser of a global cost 174 B (its zero stores repeat what .bss
// already holds) plus libgcc's constructor loop. Storage is zero-filled .bss, as a global App's.
struct InPlace {};
inline App* g_app() { return fd_app_static(); }

}  // namespace

alignas(App) uint8_t g_app_mem[sizeof(App)];

}  // namespace fd

// Placement form with a private tag (no <new> on avr-libc; not the reserved standard form).
inline void* operator new(size_t, void* p, fd::InPlace) noexcept { return p; }

namespace fd {

namespace {

// A parameter's wire value v in its configuration format: round(v mul / div) clamped to
// [lo, hi] (the parameters are >= 0 and in their ranges: params_set refuses others).
int32_t scaled(int32_t v, int32_t mul, int32_t div, int32_t lo, int32_t hi) {
    return fx_clamp(fx_muldiv(v, mul, div), lo, hi);
}

int16_t scaled16(int32_t v, int32_t mul, int32_t div, int16_t hi) {
    return (int16_t)scaled(v, mul, div, 0, hi);
}

uint16_t scaled_u16(int32_t v, int32_t mul, int32_t div) {
    return (uint16_t)scaled(v, mul, div, 0, 65535);
}

// A rate limiter's step per tick, at least 1 (the limiters need a step).
int16_t at_least_1(int16_t step) { return step < 1 ? (int16_t)1 : step; }

constexpr int32_t kRate = kLoopRateHz;

// The outer loop and wheel configuration from the parameters: every ControllerConfig field, in
// the formats controller.h gives (parameter units in messages.toml: milli-units, mm, mrad/s,
// duty/255).
void controller_configure(App* a) {
    ControllerConfig* c = &a->ctrl_cfg;
    c->kp_base_q10 = scaled_u16(P<ParamId::kKpBase>(a), 1024, 1000);
    c->ki_base_t_q16 = scaled_u16(P<ParamId::kKiBase>(a), 65536, 1000 * kRate);  // K_i T
    c->kd_base_q10 = scaled_u16(P<ParamId::kKdBase>(a), 1024, 1000);
    c->kx_q11 = scaled_u16(P<ParamId::kKxAlong>(a), 2048, 1000);
    c->e_max_mm_q4 = scaled(P<ParamId::kEMax>(a), 16, 1, 16, 80000);
    c->de_max_mm_s_q3 = scaled(P<ParamId::kEdotMax>(a), 8, 1, 8, 40000);
    c->e_norm_k = fx_norm_k(c->e_max_mm_q4);
    c->de_norm_k = fx_norm_k(c->de_max_mm_s_q3);
    c->omega_max_q10 = scaled16(P<ParamId::kOmegaMax>(a), 1024, 1000, 8192);
    // rate limits per tick; omega_rate_max 0 = no rate limit
    const int32_t omega_rate = P<ParamId::kOmegaRateMax>(a);
    c->domega_max_q10 = omega_rate <= 0
                            ? (int16_t)32767
                            : at_least_1(scaled16(omega_rate, 1024, 1000 * kRate, 32767));
    c->v_max_mm_s_q3 = scaled16(P<ParamId::kVMax>(a), 8, 1, 16000);
    c->dv_max_mm_s_q3 = at_least_1(scaled16(P<ParamId::kAccelMax>(a), 8, kRate, 32767));
    c->half_base_mm_q5 = (int16_t)fx_clamp(a->odo_cfg.wheelbase_mm_q10 >> 6, 32, 17600);
    const uint8_t mode = (uint8_t)P<ParamId::kControllerMode>(a);
    c->mode = mode <= (uint8_t)kCtrlAlg2 ? mode : (uint8_t)kCtrlPid;
    pid_config(&c->outer, scaled16(P<ParamId::kIMax>(a), 1024, 1000, 10240), c->omega_max_q10,
               (uint32_t)P<ParamId::kDFilterN>(a), kLoopRateHz);

    WheelConfig* w = &c->wheel;
    w->duty_max_q15 = scaled16(P<ParamId::kPwmLimit>(a), 32768, 255, 32767);
    w->deadband_q15 = scaled16(P<ParamId::kFfDeadband>(a), 32768, 255, w->duty_max_q15);
    // milli duty/255 per mm/s -> duty_q15 per mm/s: * 32768 / 255000
    w->kv_q5 = scaled_u16(P<ParamId::kFfBemfGain>(a), 32768 * 32, 255000);
    w->g.kp = scaled_u16(P<ParamId::kWheelKp>(a), 32768 * 16, 255000);
    w->g.ki = scaled_u16(P<ParamId::kWheelKi>(a), 32768 * 256, 255000 * kRate);  // K_i T, Q8
    w->g.kd = 0;
    // the wheel PI's integral limit: the whole duty range (the output clamp bounds the sum)
    pid_config(&w->pi, w->duty_max_q15, w->duty_max_q15, 0, kLoopRateHz);
    w->inner_mode = P<ParamId::kInnerMode>(a) == kInnerFlc ? kInnerFlc : kInnerPi;
    w->flc_gain_q8 = (uint16_t)scaled(P<ParamId::kMotorFlcGain>(a), 256, 1000, 0, 4096);
    // duty_q15 per volt Q12, in Q8: 32768 / V_supply / 4096 * 256 = 2048000 / supply_mv
    const int32_t mv = P<ParamId::kSupplyVoltage>(a);
    w->flc_k_q8 = (uint16_t)(INT32_C(2048000) / (mv < 1000 ? 1000 : mv));
}

// The parameters' ranges keep every conversion above inside its format (a parameter table
// change that breaks one fails the build here).
constexpr int64_t pmax(ParamId id) { return params::kTable[params::index_of((uint8_t)id)].max; }
static_assert(pmax(ParamId::kKpBase) * 1024 / 1000 <= 65535 &&
                  pmax(ParamId::kKiBase) * 65536 / (1000 * kRate) <= 65535 &&
                  pmax(ParamId::kKxAlong) * 2048 / 1000 <= 65535 &&
                  pmax(ParamId::kFfBemfGain) * 32768 * 32 / 255000 <= 65535 &&
                  pmax(ParamId::kWheelKp) * 32768 * 16 / 255000 <= 65535 &&
                  pmax(ParamId::kWheelKi) * 32768 * 256 / (255000 * kRate) <= 65535,
              "a gain parameter's range overflows its 16-bit format");

// A wheel's rpm factor from the diameter and its correction (ppm off 1e6), out of line: the
// left and right copies inlined cost 42 B more on the AVR.
__attribute__((noinline)) int32_t rpm_factor(int32_t diam, int32_t corr) {
    return wheel_rpm_factor(fx_muldiv(diam, 1000000 + corr, 1000000));
}

}  // namespace

uint8_t app_apply_params(App* a) {
    const int32_t diam = P<ParamId::kWheelDiameter>(a);
    const int32_t base = P<ParamId::kWheelbase>(a);
    const int32_t cl = P<ParamId::kWheelCorrLeft>(a) - 1000000;
    const int32_t cr = P<ParamId::kWheelCorrRight>(a) - 1000000;
    if (!odometry_config(&a->odo_cfg, diam, (uint16_t)P<ParamId::kEncoderCpr>(a), base, cl, cr,
                         P<ParamId::kWheelbaseCorr>(a) - 1000000, kLoopRateHz)) {
        return 0;  // unusable geometry (e.g. so few counts per turn that a tick overflows)
    }
    controller_configure(a);
    ControllerConfig* c = &a->ctrl_cfg;
    c->rpm_q4_per_mm_s_q16_l = rpm_factor(diam, cl);
    c->rpm_q4_per_mm_s_q16_r = rpm_factor(diam, cr);
    traj_config_twist(&a->traj, (uint16_t)P<ParamId::kTwistTimeout>(a), P<ParamId::kAccelMax>(a),
                      P<ParamId::kOmegaRateMax>(a) > 0 ? P<ParamId::kOmegaRateMax>(a) : 1000000,
                      kLoopRateHz);
    a->host_timeout_ticks = (uint16_t)ms_to_ticks((uint32_t)P<ParamId::kHostTimeout>(a));
    a->stall_limit_ticks = (uint16_t)ms_to_ticks((uint32_t)P<ParamId::kStallTime>(a));
    a->stall_duty = (uint8_t)P<ParamId::kStallDuty>(a);
    a->wiring = (uint8_t)((P<ParamId::kMotorsSwapped>(a) ? kWireMotorsSwapped : 0) |
                          (P<ParamId::kMotorLeftReversed>(a) ? kWireMotorLeftReversed : 0) |
                          (P<ParamId::kMotorRightReversed>(a) ? kWireMotorRightReversed : 0) |
                          (P<ParamId::kEncodersSwapped>(a) ? kWireEncodersSwapped : 0) |
                          (P<ParamId::kEncoderLeftReversed>(a) ? kWireEncoderLeftReversed : 0) |
                          (P<ParamId::kEncoderRightReversed>(a) ? kWireEncoderRightReversed : 0));
    // The encoder-rate fault limit from the fastest a wheel is commanded: v_max plus the turn
    // at omega_max (omega b / 2) [mm/s]; omega_max <= 8000 mrad/s, b <= 1.1 m (params table):
    // the product fits 32 bits
    const uint32_t turn_mm_s =
        ((uint32_t)P<ParamId::kOmegaMax>(a) * (uint32_t)(base / 1000) + 1000U) / 2000U;
    const uint32_t wheel_max = (uint32_t)P<ParamId::kVMax>(a) + turn_mm_s;
    odometry_set_speed_limit(&a->odo_cfg, (uint16_t)(wheel_max > 32767U ? 32767U : wheel_max));
    return 1;
}

void app_init(App* a, const AppInit* init) {
    a->link.reset();
    safety_init(&a->safety);
    a->traj.tw_timeout_ticks = 0;
    a->traj.tw_dv_max = 1;
    a->traj.tw_dw_max = 1;
    traj_reset(&a->traj);
    odometry_reset(&a->odo);
    controller_reset(&a->ctrl);
    // ref ... build_flags (the App's tail, app.h declares them last) to 0 in one loop (a store
    // per field cost ~80 B): ref as traj_step gives it for no trajectory (all 0, no pose; the
    // former traj_step call here cost 30 B), traj_state kIdle, host_timeout_ticks until
    // app_apply_params below sets it.
    static_assert((uint8_t)proto::TrajectoryState::kIdle == 0, "kIdle is 0");
    uint8_t* const tail = reinterpret_cast<uint8_t*>(&a->ref);
    fx_zero(tail, (uint16_t)(reinterpret_cast<uint8_t*>(a + 1) - tail));
    a->reset_cause = init ? init->reset_cause : 0;
    a->build_flags = init ? init->build_flags : 0;
    a->hello_flags = (init && init->simulator) ? (uint8_t)proto::HelloFlags::kSimulator : 0;
    if (!params_load(&a->params) || !app_apply_params(a)) {
        params_defaults(&a->params);
        a->hello_flags |= (uint8_t)proto::HelloFlags::kParamsDefaults;
        app_apply_params(a);
    }
    send_hello(a, false);
}

void app_feed(App* a, const uint8_t* data, uint16_t len) {
    for (uint16_t i = 0; i < len; ++i) {
        LinkFrame f;
        if (a->link.feed(data[i], &f)) {
            // a sensor's POSE_FIX stream is no sign that the host program is alive: it does not
            // keep the host timeout from disarming
            if (f.msg_id != (uint8_t)proto::MsgId::kPoseFix) safety_host_frame(&a->safety);
            dispatch(a, &f);
        }
    }
}

namespace {

// The wheels' duties (a->pwm_l, a->pwm_r) onto the outputs through the wiring parameters: each
// wheel's sign, then the outputs swapped if the motors are.
__attribute__((noinline)) void wire_outputs(const App* a, int16_t* out_l, int16_t* out_r) {
    const uint8_t w = a->wiring;
    const int16_t ml = (w & kWireMotorLeftReversed) ? (int16_t)-a->pwm_l : a->pwm_l;
    const int16_t mr = (w & kWireMotorRightReversed) ? (int16_t)-a->pwm_r : a->pwm_r;
    *out_l = (w & kWireMotorsSwapped) ? mr : ml;
    *out_r = (w & kWireMotorsSwapped) ? ml : mr;
}

}  // namespace

void app_prepare(App* a) {
    // The reference does not depend on the measurement: it is computed before the encoders are
    // read, so its trigonometry is not on the actuation path. A stop later in the tick (a
    // fault, the host lost) replaces it by the idle reference (app_control). When a timed path
    // ends on the very tick a fault stops the robot, the path reads "done", not "aborted".
    if (a->traj_end_tick != 0 && a->ticks >= a->traj_end_tick) {
        traj_stop(&a->traj);
        a->traj_end_tick = 0;
        a->traj_state = (uint8_t)proto::TrajectoryState::kDone;
    }
    traj_step_to(&a->traj, &a->ref);
    if (a->traj.timed_out) {
        controller_clear_integrators(&a->ctrl);
        a->traj_state = (uint8_t)proto::TrajectoryState::kTimeout;
    }
    if (a->traj.done && a->traj_state == (uint8_t)proto::TrajectoryState::kRunning) {
        a->traj_state = (uint8_t)proto::TrajectoryState::kDone;
    }
}

void app_control(App* a, int32_t enc_l, int32_t enc_r, uint16_t prev_exec_us, int16_t* pwm_l,
                 int16_t* pwm_r) {
    a->exec_us = prev_exec_us;
    if (prev_exec_us > a->exec_max_us) {
        a->exec_max_us = prev_exec_us;
    }
    const uint8_t overrun = prev_exec_us > kLoopPeriodUs;
    if (overrun && a->tick_overruns < 0xFFFFU) {
        ++a->tick_overruns;
    }

    // The wiring parameters: the inputs' increments mapped to the wheels (swapped inputs first,
    // then each wheel's sign), so that changing a parameter never makes the counts jump.
    const int32_t din_l = a->enc_started ? (int32_t)((uint32_t)enc_l - (uint32_t)a->enc_in_l) : 0;
    const int32_t din_r = a->enc_started ? (int32_t)((uint32_t)enc_r - (uint32_t)a->enc_in_r) : 0;
    a->enc_in_l = enc_l;
    a->enc_in_r = enc_r;
    a->enc_started = 1;
    const uint8_t w = a->wiring;
    int32_t dw_l = (w & kWireEncodersSwapped) ? din_r : din_l;
    int32_t dw_r = (w & kWireEncodersSwapped) ? din_l : din_r;
    if (w & kWireEncoderLeftReversed) dw_l = -dw_l;
    if (w & kWireEncoderRightReversed) dw_r = -dw_r;
    a->enc_l = (int32_t)((uint32_t)a->enc_l + (uint32_t)dw_l);
    a->enc_r = (int32_t)((uint32_t)a->enc_r + (uint32_t)dw_r);
    odometry_update(&a->odo, &a->odo_cfg, a->enc_l, a->enc_r);
    // A fault (encoders, stall), the host lost or an overrun disarm below: each one stops the
    // path too, so that a robot armed again later does not chase where it would have been.
    const uint8_t was_armed = safety_motors_enabled(&a->safety);
    if (a->odo.fault && a->safety.state != kSafetyFault) {
        safety_fault(&a->safety, kFaultEncoder);
    }
    if (safety_motors_enabled(&a->safety)) {
        const uint8_t sl = stall_step(&a->stall_ticks_l, a->pwm_l, a->odo.d_l_counts,
                                      a->stall_duty, a->stall_limit_ticks);
        const uint8_t sr = stall_step(&a->stall_ticks_r, a->pwm_r, a->odo.d_r_counts,
                                      a->stall_duty, a->stall_limit_ticks);
        if (sl || sr) {
            safety_fault(&a->safety, kFaultStall);
        }
    } else {
        a->stall_ticks_l = 0;
        a->stall_ticks_r = 0;
    }
    safety_step(&a->safety, a->host_timeout_ticks, overrun);
    if (was_armed && !safety_motors_enabled(&a->safety)) {
        stop_motion(a, (uint8_t)proto::TrajectoryState::kAborted);
        // the reference app_prepare computed is void: the idle one instead
        traj_step_to(&a->traj, &a->ref);
    }
    uint8_t flags = 0;
    if (a->traj.kind == kTrajTwist && a->traj_state == (uint8_t)proto::TrajectoryState::kTimeout) {
        flags |= proto::TelemetryFlags::kTwistTimeout;
    }

    int16_t dl = 0;
    int16_t dr = 0;
    if (a->traj.kind == kTrajMotorTest) {
        // MOTOR_TEST: the duties as given, the controller bypassed, until the time is up
        if (a->test_ticks > 0 && safety_motors_enabled(&a->safety)) {
            --a->test_ticks;
            a->pwm_l = a->test_duty_l;
            a->pwm_r = a->test_duty_r;
        } else {
            a->pwm_l = 0;
            a->pwm_r = 0;
            traj_reset(&a->traj);
            a->traj_state = (uint8_t)proto::TrajectoryState::kDone;
        }
        controller_reset(&a->ctrl);
        a->tlm_flags = flags;
        a->diag_flags |= flags;
        wire_outputs(a, pwm_l, pwm_r);
        ++a->ticks;
        return;
    }
    if (safety_motors_enabled(&a->safety)) {
        const int16_t w_prev = a->ctrl.omega_cmd_rad_s_q10;
        controller_step(&a->ctrl, &a->ctrl_cfg, &a->ref, &a->odo);
        dl = a->ctrl.wl.duty_q15;
        dr = a->ctrl.wr.duty_q15;
        const ControllerConfig& c = a->ctrl_cfg;
        const int16_t dmax = c.wheel.duty_max_q15;
        if (dl >= dmax || dl <= -dmax) {
            flags |= proto::TelemetryFlags::kPwmSatLeft;
        }
        if (dr >= dmax || dr <= -dmax) {
            flags |= proto::TelemetryFlags::kPwmSatRight;
        }
        const int16_t i_outer = pid_integral(&a->ctrl.outer);
        if (c.outer.i_max > 0 && (i_outer >= c.outer.i_max || i_outer <= -c.outer.i_max)) {
            flags |= proto::TelemetryFlags::kIntegratorClamped;
        }
        const int16_t w = a->ctrl.omega_cmd_rad_s_q10;
        const int16_t dw = (int16_t)(w - w_prev);  // both within +-omega_max <= 8192
        if (w >= c.omega_max_q10 || w <= -c.omega_max_q10 || dw >= c.domega_max_q10 ||
            dw <= -c.domega_max_q10) {
            flags |= proto::TelemetryFlags::kOmegaLimited;
        }
        const int16_t v = a->ctrl.v_cmd_mm_s_q3;
        if (v >= c.v_max_mm_s_q3 || v <= -c.v_max_mm_s_q3) {
            flags |= proto::TelemetryFlags::kVLimited;
        }
    } else {
        controller_reset(&a->ctrl);
    }
    a->pwm_l = duty_q15_to_255(dl);
    a->pwm_r = duty_q15_to_255(dr);
    a->tlm_flags = flags;
    a->diag_flags |= flags;
    wire_outputs(a, pwm_l, pwm_r);
    ++a->ticks;
}

void app_report(App* a) {
    // the tick's pose into the pose-fix history: after the PWM write (not on the actuation
    // path), before any command of the next period (a POSE_FIX's age counts from here)
    pose_ring_push(&a->pose, &a->odo);
    // TELEMETRY_DIAG every diag_divider ticks, and at once when a mode or state it reports
    // changed; before the tick's TELEMETRY, so that a log row has the values of its own tick
    const uint8_t key[5] = {a->ctrl_cfg.mode, a->ctrl_cfg.wheel.inner_mode, a->traj.kind,
                            a->traj_state, a->safety.state};
    uint8_t changed = 0;
    for (uint8_t i = 0; i < sizeof key; ++i) {
        changed |= (uint8_t)(key[i] != a->diag_key[i]);
        a->diag_key[i] = key[i];
    }
    const uint8_t ddiv = (uint8_t)P<ParamId::kDiagDivider>(a);
    ++a->diag_count;
    if (changed || a->ticks == 1U || (ddiv != 0 && a->diag_count >= ddiv)) {
        a->diag_count = 0;
        send_diag(a);
        a->diag_flags = 0;
    }
    const uint8_t div = (uint8_t)P<ParamId::kTelemetryDivider>(a);
    if (div != 0 && ++a->tlm_count >= div) {
        a->tlm_count = 0;
        send_telemetry(a);
    }
}

void app_step(App* a, int32_t enc_l, int32_t enc_r, uint16_t prev_exec_us, int16_t* pwm_l,
              int16_t* pwm_r) {
    app_prepare(a);
    app_control(a, enc_l, enc_r, prev_exec_us, pwm_l, pwm_r);
    app_report(a);
}

uint16_t app_take_tx(App* a, uint8_t* buf, uint16_t cap) { return a->link.tx_pop(buf, cap); }

// Default-initialisation: only the Link constructor runs (its ring pointer, capacity and
// fingerprint); app_init sets the rest. A second call re-runs it with the same values.
void fd_app_init(const AppInit* init) { app_init(new (g_app_mem, InPlace()) App, init); }
void fd_app_feed(const uint8_t* data, uint16_t len) { app_feed(g_app(), data, len); }
void fd_app_control(int32_t enc_l, int32_t enc_r, uint16_t prev_exec_us, int16_t* pwm_l,
                    int16_t* pwm_r) {
    app_control(g_app(), enc_l, enc_r, prev_exec_us, pwm_l, pwm_r);
}
void fd_app_prepare() { app_prepare(g_app()); }
void fd_app_report() { app_report(g_app()); }
App* fd_app_instance() { return g_app(); }

}  // namespace fd
