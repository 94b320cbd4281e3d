// safety.cpp: see safety.h.
#include "safety.h"

namespace fd {

void safety_init(Safety* s) {
    s->state = kSafetyDisarmed;
    s->fault = kFaultNone;
    s->overrun_run = 0;
    s->host_age_ticks = 0;
}

uint8_t safety_arm(Safety* s) {
    if (s->state == kSafetyArmed) {
        return 1;
    }
    if (s->state != kSafetyDisarmed) {
        return 0;
    }
    s->state = kSafetyArmed;
    s->host_age_ticks = 0;
    return 1;
}

uint8_t safety_disarm(Safety* s) {
    if (s->state == kSafetyArmed || s->state == kSafetyDisarmed) {
        s->state = kSafetyDisarmed;
        return 1;
    }
    return 0;
}

void safety_estop(Safety* s) { s->state = kSafetyEstop; }

uint8_t safety_clear_fault(Safety* s) {
    if (s->state == kSafetyEstop || s->state == kSafetyFault) {
        s->state = kSafetyDisarmed;
        s->fault = kFaultNone;
        s->overrun_run = 0;
        return 1;
    }
    return 0;
}

void safety_fault(Safety* s, uint8_t code) {
    if (s->state != kSafetyEstop) {
        s->state = kSafetyFault;
        s->fault = code;
    }
}

void safety_host_frame(Safety* s) { s->host_age_ticks = 0; }

uint8_t safety_step(Safety* s, uint16_t host_timeout_ticks, uint8_t overrun) {
    const uint8_t before = s->state;
    if (s->host_age_ticks < 0xFFFFU) {
        ++s->host_age_ticks;
    }
    if (overrun) {
        if (s->overrun_run < 0xFFU) {
            ++s->overrun_run;
        }
        if (s->overrun_run >= kSafetyOverrunStorm) {
            safety_fault(s, kFaultOverrunStorm);
        }
    } else {
        s->overrun_run = 0;
    }
    if (s->state == kSafetyArmed && host_timeout_ticks != 0 &&
        s->host_age_ticks >= host_timeout_ticks) {
        s->state = kSafetyDisarmed;
    }
    return s->state != before;
}

}  // namespace fd
