// config.h: build-time options of the Uno firmware (grbl style: every option here, commented;
// impossible combinations rejected with #error). Override any of them with -D on the command
// line (make firmware FW_DEFS="-DFD_MOTOR_DRIVER=FD_DRIVER_TB6612", or platformio build_flags).
#pragma once

// ---- Motor driver ----------------------------------------------------------------------------
#define FD_DRIVER_L298N 1    // per motor: EN = PWM, IN1/IN2 = direction (coast at 0)
#define FD_DRIVER_TB6612 2   // per motor: PWMx = PWM, xIN1/xIN2 = direction; shared STBY pin
#define FD_DRIVER_DRV8833 3  // per motor: IN1 = PWM, IN2 = direction level (see docs/firmware.md)

#ifndef FD_MOTOR_DRIVER
#define FD_MOTOR_DRIVER FD_DRIVER_L298N
#endif

// Timer0 PWM clock prescaler (fast PWM, 8-bit): 8 -> 7.8 kHz, 64 -> 977 Hz. The L298N's bipolar
// stage switches slowly: default to 977 Hz for it, 7.8 kHz for the MOSFET drivers.
#ifndef FD_PWM_PRESCALER
#if FD_MOTOR_DRIVER == FD_DRIVER_L298N
#define FD_PWM_PRESCALER 64
#else
#define FD_PWM_PRESCALER 8
#endif
#endif

// Reverse a motor's polarity (1) instead of swapping its wires: +PWM must drive the wheel forward.
#ifndef FD_MOTOR_INVERT_LEFT
#define FD_MOTOR_INVERT_LEFT 0
#endif
#ifndef FD_MOTOR_INVERT_RIGHT
#define FD_MOTOR_INVERT_RIGHT 0
#endif

// ---- Encoders --------------------------------------------------------------------------------
// Both channels of both encoders are decoded on every edge (x4: 1440 edges per revolution of a
// 360-PPR encoder). The count handed to the core is the x4 count shifted right by this many bits:
// 2 -> 360 counts/rev (matches the core's default encoder_cpr = 360), 1 -> 720, 0 -> 1440 (then
// set the encoder_cpr parameter to 1440). The shift is of the cumulative count, so jitter on one
// edge never accumulates.
#ifndef FD_ENC_REPORT_SHIFT
#define FD_ENC_REPORT_SHIFT 2
#endif
// Reverse an encoder's count direction (1): forward wheel motion must count up.
#ifndef FD_ENC_INVERT_LEFT
#define FD_ENC_INVERT_LEFT 0
#endif
#ifndef FD_ENC_INVERT_RIGHT
#define FD_ENC_INVERT_RIGHT 0
#endif

// ---- Serial ----------------------------------------------------------------------------------
// The link's baud rate (U2X mode). 115200 for the USB serial: UBRR = 16, actual 117647 baud
// (+2.1 %, as the Arduino core). For a Bluetooth serial module (HC-05/HC-06) build with
// FW_DEFS="-DFD_BAUD=38400UL" (UBRR = 51, 38462 baud, +0.2 %) or 57600UL (UBRR = 34, 57143 baud,
// -0.8 %); the default telemetry takes 56 % of 38,400 baud (docs/protocol.md).
#ifndef FD_BAUD
#define FD_BAUD 115200UL
#endif
// UART RX ring [bytes], a power of two in 16..128: 32 B last 2.8 ms at 115200 baud, more than
// twice the longest step (the main loop empties it between steps). There is no UART TX ring: the UDRE interrupt sends straight from the core's
// frame ring (FD_APP_TX_CAPACITY, 128 B), so a frame is copied once, by the framing itself.
#ifndef FD_UART_RX_SIZE
#define FD_UART_RX_SIZE 32
#endif

// ---- Watchdog --------------------------------------------------------------------------------
// Timeout of the AVR watchdog (avr/wdt.h WDTO_*). Only a completed 50 Hz step resets it, so
// 120 ms is six periods without one; EEPROM writes (3.4 ms a byte) reset it per byte.
#ifndef FD_WATCHDOG_TIMEOUT
#define FD_WATCHDOG_TIMEOUT WDTO_120MS
#endif

// ---- Power ---------------------------------------------------------------------------------
// Idle-sleep between interrupts (1) or spin (0). Sleeping changes no timing that matters: every
// interrupt wakes the loop within 4 cycles + the ISR.
#ifndef FD_SLEEP_IDLE
#define FD_SLEEP_IDLE 1
#endif

// ---- Control tick ----------------------------------------------------------------------------
#define FD_TICK_HZ 50
#define FD_TIMER1_PRESCALER 8  // 2 MHz: 0.5 us per count, 40000 counts per tick
#define FD_TIMER1_TOP ((uint16_t)(F_CPU / FD_TIMER1_PRESCALER / FD_TICK_HZ - 1))

// ---- Checks ----------------------------------------------------------------------------------
#if FD_MOTOR_DRIVER != FD_DRIVER_L298N && FD_MOTOR_DRIVER != FD_DRIVER_TB6612 && \
    FD_MOTOR_DRIVER != FD_DRIVER_DRV8833
#error "FD_MOTOR_DRIVER must be FD_DRIVER_L298N, FD_DRIVER_TB6612 or FD_DRIVER_DRV8833"
#endif
#if FD_PWM_PRESCALER != 1 && FD_PWM_PRESCALER != 8 && FD_PWM_PRESCALER != 64
#error "FD_PWM_PRESCALER must be 1, 8 or 64 (62.5 kHz, 7.8 kHz, 977 Hz)"
#endif
#if FD_ENC_REPORT_SHIFT < 0 || FD_ENC_REPORT_SHIFT > 2
#error "FD_ENC_REPORT_SHIFT must be 0 (x4), 1 (x2) or 2 (x1)"
#endif
#if (FD_UART_RX_SIZE & (FD_UART_RX_SIZE - 1)) || FD_UART_RX_SIZE > 128 || FD_UART_RX_SIZE < 16
#error "FD_UART_RX_SIZE must be a power of two in 16..128"
#endif
#if FD_BAUD != 115200UL && FD_BAUD != 57600UL && FD_BAUD != 38400UL && FD_BAUD != 19200UL && \
    FD_BAUD != 9600UL
#error "FD_BAUD must be 9600, 19200, 38400, 57600 or 115200 (UL)"
#endif
#if F_CPU != 16000000L
#error "the Uno firmware assumes a 16 MHz clock (UBRR, Timer1 TOP, exec-time units)"
#endif
