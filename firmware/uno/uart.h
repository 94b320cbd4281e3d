// uart.h: USART0 at FD_BAUD. RX: interrupt-driven ring. TX: the UDRE interrupt sends straight
// from the core's frame ring (fd::App::link); nothing here blocks.
#pragma once
#include <stdint.h>

void uart_init(void);
// Bytes received and not yet read; read up to cap of them.
uint8_t uart_read(uint8_t* buf, uint8_t cap);
// One byte straight into the data register, for boot before the core exists (the register is
// empty then: nothing else has been sent since uart_init).
void uart_put_now(uint8_t b);
// Start the UDRE interrupt when the core's frame ring holds bytes (call after the core queued
// frames: after a step, after feeding received bytes). Needs fd_app_init first.
void uart_tx_kick(void);
// Bytes lost because the RX ring was full (saturates at 0xFFFF).
uint16_t uart_rx_overflows(void);
// Nonzero when received bytes wait to be read.
uint8_t uart_rx_pending(void);
