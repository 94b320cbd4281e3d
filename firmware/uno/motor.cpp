// motor.cpp: Timer0 fast PWM (mode 3, TOP 0xFF) on OC0A (left) and OC0B (right), plus the
// direction pins of the selected driver. A zero duty disconnects the compare output and drives
// the pin low (fast PWM with OCR = 0 would still emit a one-count spike every period). A direct
// reversal (a duty that changes sign without a zero step) coasts the channel until the timer
// overflow loads the new duty (motor_set).
//
// L298N / TB6612FNG: PWM on EN/PWMx, direction on IN1/IN2 (10 forward, 01 reverse, 00 coast).
// DRV8833 with one PWM per motor (Timer0 has only two channels, Timer1 is the tick and OC2B's
// pin is INT1): IN2 is a direction level, IN1 the PWM. Forward: IN2 = 0, IN1 non-inverted
// (drive/coast, fast decay). Reverse: IN2 = 1, IN1 inverted (IN1 low = drive reverse, high =
// brake, slow decay), so OCR holds |duty| in both directions.
#include "motor.h"

#include <avr/interrupt.h>
#include <avr/io.h>

#include "fd_pgm.h"  // before protocol.h
#include "../generated/protocol.h"
#include "config.h"
#include "pins.h"

namespace {

#if FD_PWM_PRESCALER == 1
constexpr uint8_t kCs0 = _BV(CS00);
#elif FD_PWM_PRESCALER == 8
constexpr uint8_t kCs0 = _BV(CS01);
#else
constexpr uint8_t kCs0 = _BV(CS01) | _BV(CS00);
#endif

inline uint8_t duty_of(int16_t v) {
    const int16_t a = v < 0 ? (int16_t)-v : v;
    return a > 255 ? (uint8_t)255 : (uint8_t)a;
}

// The channel's next state into *tccr / *dir (its bits cleared by the caller) and its OCR.
// com1/com0: the channel's COM0x1/COM0x0 bit numbers; d1/d2: its direction pins. Returns the
// channel's COM bits (high byte) and direction bits (low byte) when it is driving now and cmd
// drives the other way (a direct reversal, see motor_set), else 0.
inline uint16_t channel_plan(int16_t cmd, volatile uint8_t& ocr, uint8_t com1, uint8_t com0,
                            uint8_t d1, uint8_t d2, uint8_t* tccr, uint8_t* dir) {
    const uint8_t duty = duty_of(cmd);
#if FD_MOTOR_DRIVER == FD_DRIVER_DRV8833
    const uint8_t was_reverse = FD_DIR_PORT & _BV(d1);
#else
    const uint8_t was_reverse = FD_DIR_PORT & _BV(d2);
#endif
    const uint8_t reverses =
        (TCCR0A & _BV(com1)) && duty != 0 && (was_reverse != 0) != (cmd < 0);
    if (duty != 0) {
#if FD_MOTOR_DRIVER == FD_DRIVER_DRV8833
        (void)d2;
        if (cmd > 0) {
            *tccr |= _BV(com1);  // non-inverting
        } else {
            *tccr |= (uint8_t)(_BV(com1) | _BV(com0));  // inverting
            *dir |= _BV(d1);
        }
#else
        *tccr |= _BV(com1);
        *dir |= cmd > 0 ? _BV(d1) : _BV(d2);
#endif
    }
    ocr = duty;
    return reverses ? (uint16_t)((_BV(com1) | _BV(com0)) << 8 | _BV(d1) | _BV(d2)) : 0;
}

constexpr uint8_t kComBits =
    _BV(FD_PWM_L_COM1) | _BV(FD_PWM_L_COM0) | _BV(FD_PWM_R_COM1) | _BV(FD_PWM_R_COM0);
// The COM and direction bits of a reversing channel, set by the Timer0 overflow ISR.
volatile uint8_t g_pending_com;
volatile uint8_t g_pending_dir;

constexpr uint8_t kDirBits =
    _BV(FD_DIR_L1) | _BV(FD_DIR_L2) | _BV(FD_DIR_R1) | _BV(FD_DIR_R2);

}  // namespace

void motor_init(void) {
    FD_PWM_PORT &= (uint8_t)~(_BV(FD_PWM_L) | _BV(FD_PWM_R));
    FD_PWM_DDR |= _BV(FD_PWM_L) | _BV(FD_PWM_R);
    FD_DIR_PORT &=
        (uint8_t)~(_BV(FD_DIR_L1) | _BV(FD_DIR_L2) | _BV(FD_DIR_R1) | _BV(FD_DIR_R2));
#if FD_MOTOR_DRIVER == FD_DRIVER_DRV8833
    FD_DIR_DDR |= _BV(FD_DIR_L1) | _BV(FD_DIR_R1);  // D9/D12 unused
#else
    FD_DIR_DDR |= _BV(FD_DIR_L1) | _BV(FD_DIR_L2) | _BV(FD_DIR_R1) | _BV(FD_DIR_R2);
#endif
    OCR0A = 0;
    OCR0B = 0;
    TCCR0A = _BV(WGM01) | _BV(WGM00);  // fast PWM, outputs disconnected
    TCCR0B = kCs0;
#if FD_MOTOR_DRIVER != FD_DRIVER_L298N
    FD_EN_DDR |= _BV(FD_EN_BIT);
    FD_EN_PORT |= _BV(FD_EN_BIT);  // STBY / nSLEEP high: driver enabled, outputs coast at 0 duty
#endif
}

void motor_set(int16_t left, int16_t right) {
    // A reversal still pending from the previous call is dropped: its channel is coasting
    // (COM disconnected), so channel_plan sees it as stopped and connects it directly.
    TIMSK0 = 0;
    if (FD_MOTOR_INVERT_LEFT) {
        left = (int16_t)-left;
    }
    if (FD_MOTOR_INVERT_RIGHT) {
        right = (int16_t)-right;
    }
    uint8_t tccr = (uint8_t)(TCCR0A & ~kComBits);
    uint8_t dir = (uint8_t)(FD_DIR_PORT & ~kDirBits);
    const uint16_t rev = channel_plan(left, FD_PWM_L_OCR, FD_PWM_L_COM1, FD_PWM_L_COM0,
                                      FD_DIR_L1, FD_DIR_L2, &tccr, &dir) |
                         channel_plan(right, FD_PWM_R_OCR, FD_PWM_R_COM1, FD_PWM_R_COM0,
                                      FD_DIR_R1, FD_DIR_R2, &tccr, &dir);
    // A direct reversal. OCR0x is double-buffered in fast PWM (the new duty takes effect at
    // BOTTOM) but COM and the direction pins act at once: switched together, the bridge would
    // drive the new direction at the old duty for up to one PWM period (1 ms at 977 Hz), and
    // the L298N would swap IN1/IN2 with EN possibly high. So the reversing channel coasts now
    // (disconnected, PWM pin low, direction pins released) and the Timer0 overflow interrupt
    // connects it in the new direction once the new OCR is loaded: the step does not wait.
    const uint8_t rev_com = (uint8_t)(rev >> 8);
    const uint8_t rev_dir = (uint8_t)rev;
    g_pending_com = (uint8_t)(tccr & rev_com);
    g_pending_dir = (uint8_t)(dir & rev_dir);
    TCCR0A = (uint8_t)(tccr & ~rev_com);
    // the level of a disconnected PWM pin, written after the disconnect and before the
    // direction pins change (on the chip the PORT bit drives the pin as soon as COM is cleared;
    // simavr updates the pin only when the port is written)
    FD_PWM_PORT &= (uint8_t)~(_BV(FD_PWM_L) | _BV(FD_PWM_R));
    FD_DIR_PORT = (uint8_t)(dir & ~rev_dir);
    if (rev != 0) {
        TIFR0 = _BV(TOV0);  // an overflow before the new OCR was written does not count
        TIMSK0 = _BV(TOIE0);
    }
}

// The deferred half of a direct reversal (motor_set): TOV0 is set at TOP, the new OCR is
// loaded at the BOTTOM that follows, with the output low in between (so connecting at TOP does
// not drive the old duty). motor_set clears TOIE0 before it touches TCCR0A or the direction
// port, so this read-modify-write never races it.
ISR(TIMER0_OVF_vect) {
    TCCR0A |= g_pending_com;
    FD_DIR_PORT |= g_pending_dir;
    TIMSK0 = 0;
}

uint8_t motor_build_flags(void) {
#if FD_MOTOR_DRIVER == FD_DRIVER_L298N
    return fd::proto::BuildFlags::kDriverL298n;
#elif FD_MOTOR_DRIVER == FD_DRIVER_TB6612
    return fd::proto::BuildFlags::kDriverTb6612;
#else
    return fd::proto::BuildFlags::kDriverDrv8833;
#endif
}
