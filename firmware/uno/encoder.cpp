// encoder.cpp: x4 quadrature decoding. A channels on INT0/INT1 (any edge), B channels on the
// port-D pin-change interrupt; the three vectors share one handler, which reads PIND once and
// steps each wheel through a 16-entry transition table (old AB, new AB) -> -1, 0, +1 (a wheel
// whose inputs did not change is left alone); a double change (both channels, a missed edge)
// counts an error and leaves the count alone. Forward = A leads B (A rises while B is low).
// Cost (simavr, entry to reti): about 210 cycles (13 us) per edge; at 0.5 m/s a 360-PPR wheel
// gives 2,700 edges/s: about 7 % of the CPU for both wheels. (Three handlers, each decoding
// only its own wheel where it could, took ~178 cycles an edge and 194 B more flash.)
#include "encoder.h"

#include <avr/interrupt.h>
#include <avr/io.h>
#include <avr/pgmspace.h>

#include "config.h"
#include "pins.h"

namespace {

// Index (old << 2) | new, state = (A << 1) | B. Forward sequence 00 -> 10 -> 11 -> 01 -> 00.
// 2 marks an invalid transition.
const int8_t kStep[16] PROGMEM = {
    0, -1, +1, 2,   // from 00
    +1, 0, 2, -1,   // from 01
    -1, 2, 0, +1,   // from 10
    2, +1, -1, 0,   // from 11
};

struct Channel {
    int32_t count;  // x4 count
    uint8_t state;  // last (A << 1) | B
};

volatile Channel g_left;
volatile Channel g_right;
volatile uint16_t g_errors;

inline uint8_t left_state(uint8_t pins) {
    return (uint8_t)(((pins >> FD_ENC_L_A) & 1U) << 1 | ((pins >> FD_ENC_L_B) & 1U));
}
inline uint8_t right_state(uint8_t pins) {
    return (uint8_t)(((pins >> FD_ENC_R_A) & 1U) << 1 | ((pins >> FD_ENC_R_B) & 1U));
}

inline void decode(volatile Channel& ch, uint8_t now, int8_t sign) {
    const uint8_t old = ch.state;
    if (now == old) {
        return;
    }
    const int8_t step = (int8_t)pgm_read_byte(&kStep[(old << 2) | now]);
    ch.state = now;
    if (step == 2) {
        if (g_errors != 0xFFFFU) {
            g_errors = g_errors + 1;
        }
        return;
    }
    ch.count = ch.count + (sign > 0 ? step : -step);
}

constexpr int8_t kSignL = FD_ENC_INVERT_LEFT ? -1 : 1;
constexpr int8_t kSignR = FD_ENC_INVERT_RIGHT ? -1 : 1;

}  // namespace

void encoder_init(void) {
    const uint8_t mask =
        _BV(FD_ENC_L_A) | _BV(FD_ENC_L_B) | _BV(FD_ENC_R_A) | _BV(FD_ENC_R_B);
    FD_ENC_DDR &= (uint8_t)~mask;
    FD_ENC_PORT |= mask;  // pull-ups: open-collector encoders work without resistors
    const uint8_t pins = FD_ENC_PIN;
    g_left.state = left_state(pins);
    g_right.state = right_state(pins);
    // The counts start at 0 from .bss (encoder_init runs once, at boot, before sei): no stores.
    EICRA = _BV(ISC00) | _BV(ISC10);  // INT0, INT1 on any logical change
    EIFR = _BV(INTF0) | _BV(INTF1);
    EIMSK = _BV(INT0) | _BV(INT1);
    FD_ENC_B_PCMSK = _BV(FD_ENC_L_B_PCINT) | _BV(FD_ENC_R_B_PCINT);
    PCIFR = _BV(FD_ENC_B_PCIE);
    PCICR |= _BV(FD_ENC_B_PCIE);
}

void encoder_read(int32_t* left, int32_t* right) {
    const uint8_t s = SREG;
    cli();
    const int32_t l = g_left.count;
    const int32_t r = g_right.count;
    SREG = s;
    *left = l >> FD_ENC_REPORT_SHIFT;  // arithmetic shift: floor, a function of position
    *right = r >> FD_ENC_REPORT_SHIFT;
}

uint16_t encoder_errors(void) {
    const uint8_t s = SREG;
    cli();
    const uint16_t e = g_errors;
    SREG = s;
    return e;
}

// Every encoder edge: INT0 (left A), INT1 (right A) and PCINT2 (either B) are one handler.
ISR(FD_ENC_B_VECT) {
    const uint8_t pins = FD_ENC_PIN;
    decode(g_left, left_state(pins), kSignL);
    decode(g_right, right_state(pins), kSignR);
}
ISR(FD_ENC_L_A_VECT, ISR_ALIASOF(FD_ENC_B_VECT));
ISR(FD_ENC_R_A_VECT, ISR_ALIASOF(FD_ENC_B_VECT));
