/* selftest_fw.c: a tiny ATmega328P program for testing the simavr harness without the core.
 * Timer1 CTC at 50 Hz toggles OC1A (PB1) in hardware and PB5 in its ISR; PB0 mirrors PD2; the UART echoes every byte + 1; a byte
 * 0xEE writes 0x5A to EEPROM address 7. */
#include <avr/eeprom.h>
#include <avr/interrupt.h>
#include <avr/io.h>

ISR(TIMER1_COMPA_vect) { PINB = _BV(PB5); }

int main(void) {
    DDRB = _BV(PB5) | _BV(PB1) | _BV(PB0);
    TCCR1A = _BV(COM1A0); /* toggle OC1A on compare match */
    UBRR0 = 16;
    UCSR0A = _BV(U2X0);
    UCSR0B = _BV(RXEN0) | _BV(TXEN0);
    UCSR0C = _BV(UCSZ01) | _BV(UCSZ00);
    OCR1A = 39999;
    TIMSK1 = _BV(OCIE1A);
    TCCR1B = _BV(WGM12) | _BV(CS11);
    sei();
    for (;;) {
        if (PIND & _BV(PD2)) PORTB |= _BV(PB0); else PORTB &= (uint8_t)~_BV(PB0);
        if (UCSR0A & _BV(RXC0)) {
            uint8_t b = UDR0;
            if (b == 0xEE) eeprom_write_byte((uint8_t *)7, 0x5A);
            while (!(UCSR0A & _BV(UDRE0))) {}
            UDR0 = (uint8_t)(b + 1);
        }
    }
}
