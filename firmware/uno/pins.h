// pins.h: the only file that names the Uno's pins, ports and interrupt vectors (grbl cpu_map.h).
// The pin table is repeated in docs/firmware.md; keep the two in step.
//
//  Arduino  AVR   use                                  L298N   TB6612FNG  DRV8833
//  D0/D1    PD0/1 UART RX/TX (USB serial)
//  D2       PD2   left encoder A   (INT0, any edge)
//  D3       PD3   right encoder A  (INT1, any edge)
//  D4       PD4   left encoder B   (PCINT20)
//  D5       PD5   right motor PWM  (OC0B, Timer0)      ENB     PWMB       BIN1
//  D6       PD6   left motor PWM   (OC0A, Timer0)      ENA     PWMA       AIN1
//  D7       PD7   right encoder B  (PCINT23)
//  D8       PB0   left direction 1                     IN1     AIN1       AIN2
//  D9       PB1   left direction 2                     IN2     AIN2       -
//  D10      PB2   right direction 1                    IN3     BIN1       BIN2
//  D11      PB3   actuation latency output (high from the encoder read to both PWM registers
//                 written)
//  D12      PB4   right direction 2                    IN4     BIN2       -
//  D13      PB5   step timing output (high during the 50 Hz step; the on-board LED)
//  A0       PC0   driver enable                        -       STBY       nSLEEP
//  D3's OC2B is taken by INT1, so Timer2 has no usable PWM pair (D11 = OC2A is the latency pin).
#pragma once
#include <avr/io.h>

// ---- Encoders: all four inputs on port D -----------------------------------------------------
#define FD_ENC_PIN PIND
#define FD_ENC_PORT PORTD
#define FD_ENC_DDR DDRD
#define FD_ENC_L_A PD2
#define FD_ENC_R_A PD3
#define FD_ENC_L_B PD4
#define FD_ENC_R_B PD7
#define FD_ENC_L_A_VECT INT0_vect
#define FD_ENC_R_A_VECT INT1_vect
#define FD_ENC_B_VECT PCINT2_vect  // both B channels (port D pin-change group)
#define FD_ENC_B_PCIE PCIE2
#define FD_ENC_B_PCMSK PCMSK2
#define FD_ENC_L_B_PCINT PCINT20
#define FD_ENC_R_B_PCINT PCINT23

// ---- Motor PWM: Timer0, fast PWM ----------------------------------------------------------------
#define FD_PWM_DDR DDRD
#define FD_PWM_PORT PORTD
#define FD_PWM_L PD6  // OC0A
#define FD_PWM_R PD5  // OC0B
#define FD_PWM_L_OCR OCR0A
#define FD_PWM_R_OCR OCR0B
#define FD_PWM_L_COM1 COM0A1
#define FD_PWM_L_COM0 COM0A0
#define FD_PWM_R_COM1 COM0B1
#define FD_PWM_R_COM0 COM0B0

// ---- Motor direction pins: port B --------------------------------------------------------------
#define FD_DIR_DDR DDRB
#define FD_DIR_PORT PORTB
#define FD_DIR_L1 PB0  // D8
#define FD_DIR_L2 PB1  // D9
#define FD_DIR_R1 PB2  // D10
#define FD_DIR_R2 PB4  // D12

// ---- Driver enable (TB6612 STBY, DRV8833 nSLEEP): A0 -----------------------------------------
#define FD_EN_DDR DDRC
#define FD_EN_PORT PORTC
#define FD_EN_BIT PC0

// ---- Step timing output: D13 (PB5, LED) ------------------------------------------------------
#define FD_TIMING_DDR DDRB
#define FD_TIMING_PORT PORTB
#define FD_TIMING_BIT PB5
// ---- Actuation latency output: D11 (PB3) -----------------------------------------------------
#define FD_LATENCY_DDR DDRB
#define FD_LATENCY_PORT PORTB
#define FD_LATENCY_BIT PB3

// ---- Vectors of the tick and the UART ----------------------------------------------------------
#define FD_TICK_VECT TIMER1_COMPA_vect
#define FD_UART_RX_VECT USART_RX_vect
#define FD_UART_UDRE_VECT USART_UDRE_vect
