// safety.h: the safety state machine. Boot: disarmed. Motors run only when armed.
//
//   disarmed --arm--> armed --disarm--> disarmed
//   any --estop--> estop --clear_fault--> disarmed
//   disarmed/armed --fault(code)--> fault --clear_fault--> disarmed
//   armed --host timeout (no valid frame for host_timeout)--> disarmed
// Every transition out of armed stops the motors and clears targets and integrators (the app
// does that when safety_step / the command functions report a change).
#pragma once
#include <stdint.h>

namespace fd {

enum SafetyStateCode : uint8_t {
    kSafetyDisarmed = 0,
    kSafetyArmed = 1,
    kSafetyEstop = 2,
    kSafetyFault = 3,
};

// The codes of proto::FaultCode (messages.toml), which the host prints.
enum SafetyFault : uint8_t {
    kFaultNone = 0,
    kFaultEncoder = 1,       // encoder count jump beyond OdometryConfig::max_counts_per_tick
    kFaultOverrunStorm = 2,  // too many consecutive tick overruns
    kFaultStall = 3,         // a wheel driven at stall_duty or more without counts for stall_time
};

constexpr uint8_t kSafetyOverrunStorm = 10;  // consecutive overruns that raise a fault

struct Safety {
    uint8_t state;
    uint8_t fault;
    uint8_t overrun_run;       // consecutive overruns
    uint16_t host_age_ticks;   // ticks since the last valid frame from the host
};

void safety_init(Safety* s);
// Commands: return 1 when accepted (state possibly unchanged), 0 when refused (bad state).
uint8_t safety_arm(Safety* s);
uint8_t safety_disarm(Safety* s);
void safety_estop(Safety* s);
uint8_t safety_clear_fault(Safety* s);
void safety_fault(Safety* s, uint8_t code);
void safety_host_frame(Safety* s);
// Once per tick: host timeout (ticks, 0 = off) and overrun tracking. Returns 1 if the state
// changed this tick.
uint8_t safety_step(Safety* s, uint16_t host_timeout_ticks, uint8_t overrun);
static inline uint8_t safety_motors_enabled(const Safety* s) { return s->state == kSafetyArmed; }

}  // namespace fd
