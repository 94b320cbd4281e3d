// tick.cpp: Timer1 CTC at 50 Hz. The ISR only raises a flag (about 1 us); the main loop runs the
// step. Timestamps combine TCNT1 with the ISR's tick counter so a step may be timed across
// a tick boundary.
#include "tick.h"

#include <avr/interrupt.h>
#include <avr/io.h>

#include "config.h"
#include "pins.h"

static_assert(FD_TIMER1_PRESCALER == 8, "tick.cpp sets CS11 (prescaler 8)");
static_assert(FD_TIMER1_TOP == 39999, "50 Hz at 16 MHz / 8");

namespace {
volatile uint8_t g_pending;  // ticks not yet taken
volatile uint8_t g_ticks;    // free-running tick counter
}  // namespace

void tick_init(void) {
    TCCR1A = 0;
    TCCR1B = 0;
    TCNT1 = 0;
    OCR1A = FD_TIMER1_TOP;
    TIFR1 = _BV(OCF1A);
    TIMSK1 = _BV(OCIE1A);
    TCCR1B = _BV(WGM12) | _BV(CS11);  // CTC on OCR1A, clk/8
}

uint8_t tick_take(uint8_t* missed) {
    const uint8_t s = SREG;
    cli();
    const uint8_t p = g_pending;
    g_pending = 0;
    SREG = s;
    *missed = p > 1 ? (uint8_t)(p - 1) : 0;
    return p != 0;
}

uint32_t tick_now_counts(void) {
    const uint8_t s = SREG;
    cli();
    uint16_t c = TCNT1;
    uint8_t t = g_ticks;
    if (TIFR1 & _BV(OCF1A)) {  // compare match not yet serviced: count it
        c = TCNT1;
        ++t;
    }
    SREG = s;
    return (uint32_t)t * (FD_TIMER1_TOP + 1UL) + c;
}

ISR(FD_TICK_VECT) {
    g_ticks = (uint8_t)(g_ticks + 1);
    if (g_pending != 0xFF) {
        g_pending = (uint8_t)(g_pending + 1);
    }
}

uint8_t tick_pending(void) { return g_pending; }
