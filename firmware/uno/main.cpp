// main.cpp: the Uno firmware's main loop (no Arduino core: avr-libc only).
//
//   boot: save reset cause (.init3) -> pins, Timer0 PWM, encoders, UART, Timer1 tick -> core init
//         (loads parameters from EEPROM, queues HELLO) -> watchdog on.
//   loop: feed received bytes to the core; on a tick, run the step; start the UART's UDRE
//         interrupt when the core queued frames (it sends them straight from the core's frame
//         ring); sleep (idle) until the next interrupt.
//   step: fd::fd_app_prepare (the reference) -> encoders -> fd::fd_app_control -> motor outputs
//         (PWM written) -> fd::fd_app_report (telemetry framing) -> kick the watchdog (only a
//         completed step does).
//
// The step is timed with Timer1 counts (0.5 us) and D13 is high while it runs, D11 from the
// encoder read until both PWM registers are written, so a logic analyser or the simavr harness
// can time the whole step and the actuation latency exactly.
// The measured duration goes to the core with the next step (telemetry exec_us / exec_max_us).
#include <avr/interrupt.h>
#include <avr/io.h>
#include <avr/sleep.h>

#include "app.h"
#include "config.h"
#include "encoder.h"
#include "motor.h"
#include "pins.h"
#include "reset.h"
#include "tick.h"
#include "uart.h"

namespace {

uint16_t g_exec_us;  // duration of the previous step [us]

void feed_rx(void) {
    uint8_t buf[16];
    for (;;) {
        const uint8_t n = uart_read(buf, sizeof buf);
        if (n == 0) {
            return;
        }
        fd::fd_app_feed(buf, n);
    }
}

void step(uint8_t missed) {
    const uint32_t t0 = tick_now_counts();
    FD_TIMING_PORT |= _BV(FD_TIMING_BIT);
    fd::fd_app_prepare();  // the reference: no measurement needed, so before the encoder read
    FD_LATENCY_PORT |= _BV(FD_LATENCY_BIT);
    int32_t enc_l;
    int32_t enc_r;
    encoder_read(&enc_l, &enc_r);
    int16_t pwm_l = 0;
    int16_t pwm_r = 0;
    // A missed tick means the previous step (or something in the loop) overran: report at
    // least one period so the core counts the overrun.
    uint16_t prev = g_exec_us;
    if (missed && prev <= fd::kLoopPeriodUs) {
        prev = fd::kLoopPeriodUs + 1;
    }
    // Encoders -> control -> PWM first; telemetry after: framing never delays actuation.
    fd::fd_app_control(enc_l, enc_r, prev, &pwm_l, &pwm_r);
    motor_set(pwm_l, pwm_r);
    FD_LATENCY_PORT &= (uint8_t)~_BV(FD_LATENCY_BIT);
    fd::fd_app_report();
    uart_tx_kick();  // the telemetry frame goes out from the core's ring, byte by byte
    FD_TIMING_PORT &= (uint8_t)~_BV(FD_TIMING_BIT);
    // Only a completed tick feeds the watchdog: if the ticks stop (a stopped timer, a lost
    // interrupt, a hung step) the board resets within FD_WATCHDOG_TIMEOUT and boots disarmed.
    watchdog_kick();
    // Modulo the 256-tick window (256 x 40000 counts), not 2^32: a step that straddles the
    // tick where the u8 tick counter wraps would otherwise read as ~4.3e9 counts.
    uint32_t dt = tick_now_counts() - t0;
    if (dt >= 0x80000000UL) {
        dt += 256UL * (FD_TIMER1_TOP + 1UL);
    }
    const uint32_t us = dt / 2;                  // 0.5 us per count
    g_exec_us = us > 0xFFFFUL ? (uint16_t)0xFFFF : (uint16_t)us;
}

}  // namespace

int main(void) {
    FD_TIMING_PORT &= (uint8_t)~_BV(FD_TIMING_BIT);
    FD_TIMING_DDR |= _BV(FD_TIMING_BIT);
    FD_LATENCY_PORT &= (uint8_t)~_BV(FD_LATENCY_BIT);
    FD_LATENCY_DDR |= _BV(FD_LATENCY_BIT);
    motor_init();
    encoder_init();
    uart_init();
    tick_init();
    set_sleep_mode(SLEEP_MODE_IDLE);
    sei();

    // A frame delimiter first: a host that saw half a frame before this reset drops it now
    // instead of merging it with HELLO (back-to-back delimiters are idle on the link).
    uart_put_now(0);

    fd::AppInit init;
    init.reset_cause = reset_cause();
    init.build_flags = motor_build_flags();
    init.simulator = 0;
    fd::fd_app_init(&init);  // parameters from EEPROM (or defaults), HELLO queued
    watchdog_start();

    for (;;) {
        feed_rx();
        uint8_t missed;
        if (tick_take(&missed)) {
            step(missed);
        }
        uart_tx_kick();  // replies to what feed_rx fed
        // Sleep until the next interrupt unless one already left work: check with interrupts
        // off, then sei + sleep (the instruction after sei runs before any interrupt).
        cli();
        if (FD_SLEEP_IDLE && !tick_pending() && !uart_rx_pending()) {
            sleep_enable();
            sei();
            sleep_cpu();
            sleep_disable();
        }
        sei();
    }
}
