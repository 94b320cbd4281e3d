// uart.cpp: USART0. The RX ISR stores one byte in the RX ring; the UDRE ISR sends one byte of
// the core's frame ring (Link::tx_pop_byte) and disables itself when that is empty. Indices and
// counts are uint8_t (atomic on the AVR); each side writes only its own, so neither the main loop
// nor the ISRs need to disable interrupts.
#include "uart.h"

#include <avr/interrupt.h>
#include <avr/io.h>

#include "app.h"
#include "config.h"
#include "pins.h"

namespace {

constexpr uint8_t kRxMask = FD_UART_RX_SIZE - 1;

uint8_t rx_buf[FD_UART_RX_SIZE];
volatile uint8_t rx_head;  // written by the ISR
volatile uint8_t rx_tail;  // written by the main loop
volatile uint16_t rx_lost;

}  // namespace

void uart_init(void) {
    constexpr uint16_t ubrr = (uint16_t)((F_CPU / 8 + FD_BAUD / 2) / FD_BAUD - 1);  // U2X
    // U2X before UBRR: the order does not matter to the chip, but simavr derives the byte time
    // when UBRR is written, from the U2X bit at that moment (the link would run at half speed)
    UCSR0A = _BV(U2X0);
    UBRR0H = (uint8_t)(ubrr >> 8);
    UBRR0L = (uint8_t)ubrr;
    UCSR0C = _BV(UCSZ01) | _BV(UCSZ00);  // 8N1
    UCSR0B = _BV(RXEN0) | _BV(TXEN0) | _BV(RXCIE0);
}

uint8_t uart_read(uint8_t* buf, uint8_t cap) {
    uint8_t tail = rx_tail;
    const uint8_t head = rx_head;
    // rx_buf is not volatile: without a barrier the compiler may read it before rx_head (only
    // volatile accesses are ordered among themselves) and take a byte the ISR had not stored.
    __asm__ __volatile__("" ::: "memory");
    uint8_t n = 0;
    while (tail != head && n < cap) {
        buf[n++] = rx_buf[tail];
        tail = (uint8_t)((tail + 1) & kRxMask);
    }
    rx_tail = tail;
    return n;
}

void uart_put_now(uint8_t b) { UDR0 = b; }

void uart_tx_kick(void) {
    // After the frames were published (Link::send advanced its count): the ISR cannot find the
    // ring empty and clear UDRIE0 between this test and the read-modify-write.
    if (fd::fd_app_static()->link.tx_available() != 0) {
        UCSR0B |= _BV(UDRIE0);
    }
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

// The core's ring is at a link-time address (fd_app_static) with a constant size: the same
// loads as a ring of the UART's own.
ISR(FD_UART_UDRE_VECT) {
    uint8_t b;
    if (fd::fd_app_static()->link.tx_pop_byte(&b)) {
        UDR0 = b;
    } else {
        UCSR0B &= (uint8_t)~_BV(UDRIE0);
    }
}

uint8_t uart_rx_pending(void) { return rx_head != rx_tail; }
