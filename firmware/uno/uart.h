// uart.h: USART0 at FD_BAUD with interrupt-driven RX and TX rings. Never blocks: uart_write
// takes what fits and returns how many bytes it took.
#pragma once
#include <stdint.h>

void uart_init(void);
// Bytes received and not yet read; read up to cap of them.
uint8_t uart_read(uint8_t* buf, uint8_t cap);
// Free room in the TX ring [bytes].
uint8_t uart_tx_free(void);
// Queue up to len bytes (returns how many were queued) and start the UDRE interrupt.
uint8_t uart_write(const uint8_t* data, uint8_t len);
// Contiguous free room at the TX ring's head: *room bytes may be written at the returned
// pointer, then published with uart_tx_commit (lets the caller fill the ring without a bounce
// buffer). *room is 0 when the ring is full.
uint8_t* uart_tx_span(uint8_t* room);
// Publish n bytes written into the span and start the UDRE interrupt.
void uart_tx_commit(uint8_t n);
// Bytes lost because the RX ring was full (saturates at 0xFFFF).
uint16_t uart_rx_overflows(void);
// Nonzero when received bytes wait to be read.
uint8_t uart_rx_pending(void);
