/*
 * A probe of the emulated SPI's timing, for harness/cli/tests/avr.rs: times one SPI byte (SPDR
 * written to SPIF set, Timer1 counting CPU cycles) at F_CPU/2, F_CPU/4 and F_CPU/128 and
 * prints the three cycle counts on UART0 ("25 41 1033": 8 SCK periods plus the loop's own
 * cycles). simavr 1.6 alone takes 100 us (1600 cycles) whatever the clock; the adapter's shim
 * corrects it. Never initialises the MCP2515, so its trial ends for want of frames.
 */
#include <avr/io.h>
#include <stdint.h>

static void uart_putc(char c) {
    while (!(UCSR0A & (1 << UDRE0))) {
    }
    UDR0 = c;
}

static void uart_putu(uint16_t v) {
    char b[6];
    uint8_t n = 0;
    do {
        b[n++] = (char)('0' + v % 10);
        v /= 10;
    } while (v);
    while (n) uart_putc(b[--n]);
}

static uint16_t byte_cycles(uint8_t spcr, uint8_t spsr) {
    SPCR = spcr;
    SPSR = spsr;
    PORTB &= ~(1 << PB0);
    uint16_t t0 = TCNT1;
    SPDR = 0x03;
    while (!(SPSR & (1 << SPIF))) {
    }
    uint16_t t1 = TCNT1;
    PORTB |= (1 << PB0);
    return (uint16_t)(t1 - t0);
}

int main(void) {
    UBRR0 = 16;
    UCSR0A = (1 << U2X0);
    UCSR0B = (1 << TXEN0);
    UCSR0C = (1 << UCSZ01) | (1 << UCSZ00);
    DDRB = (1 << PB0) | (1 << PB1) | (1 << PB2);
    PORTB = (1 << PB0);
    TCCR1B = (1 << CS10); /* Timer1 at F_CPU */
    uint8_t on = (1 << SPE) | (1 << MSTR);
    uint16_t half = byte_cycles(on, 1 << SPI2X);
    uint16_t quarter = byte_cycles(on, 0);
    uint16_t slowest = byte_cycles(on | (1 << SPR1) | (1 << SPR0), 0);
    uart_putu(half);
    uart_putc(' ');
    uart_putu(quarter);
    uart_putc(' ');
    uart_putu(slowest);
    uart_putc('\n');
    for (;;) {
    }
}
