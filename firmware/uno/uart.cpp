// uart.cpp: USART0 rings. The RX ISR stores one byte; the UDRE ISR sends one byte and disables
// itself when the ring is empty. Indices are uint8_t (atomic on the AVR); each side writes only
// its own index, so neither the main loop nor the ISRs need to disable interrupts.
#include "uart.h"

#include <avr/interrupt.h>
#include <avr/io.h>

#include "config.h"
#include "pins.h"

namespace {

constexpr uint8_t kRxMask = FD_UART_RX_SIZE - 1;
constexpr uint8_t kTxMask = FD_UART_TX_SIZE - 1;

uint8_t rx_buf[FD_UART_RX_SIZE];
volatile uint8_t rx_head;  // written by the ISR
volatile uint8_t rx_tail;  // written by the main loop
volatile uint16_t rx_lost;

uint8_t tx_buf[FD_UART_TX_SIZE];
volatile uint8_t tx_head;  // written by the main loop
volatile uint8_t tx_tail;  // written by the ISR

}  // namespace

void uart_init(void) {
    constexpr uint16_t ubrr = (uint16_t)((F_CPU / 8 + FD_BAUD / 2) / FD_BAUD - 1);  // U2X
    UBRR0H = (uint8_t)(ubrr >> 8);
    UBRR0L = (uint8_t)ubrr;
    UCSR0A = _BV(U2X0);
    UCSR0C = _BV(UCSZ01) | _BV(UCSZ00);  // 8N1
    UCSR0B = _BV(RXEN0) | _BV(TXEN0) | _BV(RXCIE0);
}

uint8_t uart_read(uint8_t* buf, uint8_t cap) {
    uint8_t tail = rx_tail;
    const uint8_t head = rx_head;
    uint8_t n = 0;
    while (tail != head && n < cap) {
        buf[n++] = rx_buf[tail];
        tail = (uint8_t)((tail + 1) & kRxMask);
    }
    rx_tail = tail;
    return n;
}

uint8_t uart_tx_free(void) {
    return (uint8_t)(kTxMask - ((uint8_t)(tx_head - tx_tail) & kTxMask));
}

uint8_t uart_write(const uint8_t* data, uint8_t len) {
    uint8_t head = tx_head;
    const uint8_t room = uart_tx_free();
    const uint8_t n = len < room ? len : room;
    for (uint8_t i = 0; i < n; ++i) {
        tx_buf[head] = data[i];
        head = (uint8_t)((head + 1) & kTxMask);
    }
    tx_head = head;
    // tx_head is published before this read-modify-write, so the UDRE ISR cannot find the ring
    // empty and clear UDRIE0 in between.
    if (n) {
        UCSR0B |= _BV(UDRIE0);
    }
    return n;
}

uint8_t* uart_tx_span(uint8_t* room) {
    const uint8_t head = tx_head;
    const uint8_t free_total = uart_tx_free();
    const uint8_t to_end = (uint8_t)(FD_UART_TX_SIZE - head);
    *room = free_total < to_end ? free_total : to_end;
    return &tx_buf[head];
}

void uart_tx_commit(uint8_t n) {
    if (n == 0) {
        return;
    }
    tx_head = (uint8_t)((tx_head + n) & kTxMask);
    UCSR0B |= _BV(UDRIE0);  // after publishing tx_head (see uart_write)
}

uint16_t uart_rx_overflows(void) {
    const uint8_t s = SREG;
    cli();
    const uint16_t v = rx_lost;
    SREG = s;
    return v;
}

// ~1.5 us at 16 MHz.
ISR(FD_UART_RX_VECT) {
    const uint8_t status = UCSR0A;
    const uint8_t b = UDR0;
    (void)status;
    const uint8_t head = rx_head;
    const uint8_t next = (uint8_t)((head + 1) & kRxMask);
    if (next == rx_tail) {
        if (rx_lost != 0xFFFFU) {
            rx_lost = rx_lost + 1;
        }
        return;
    }
    rx_buf[head] = b;
    rx_head = next;
}

ISR(FD_UART_UDRE_VECT) {
    const uint8_t tail = tx_tail;
    if (tail == tx_head) {
        UCSR0B &= (uint8_t)~_BV(UDRIE0);
        return;
    }
    UDR0 = tx_buf[tail];
    tx_tail = (uint8_t)((tail + 1) & kTxMask);
}

uint8_t uart_rx_pending(void) { return rx_head != rx_tail; }
