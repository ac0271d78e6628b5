/*
 * A limit-switch interlock, for the adapter's digital pins (dut-adapters/src/external/avr/
 * dut.rs, its digital I/O test): the drive is enabled (PD3 high) exactly while the limit switch
 * input (PD2) is low; the main loop polls the input and copies its inverse to the output.
 *
 * Builds with `avr-gcc -mmcu=atmega2560 -DF_CPU=16000000UL -Os` (or -mmcu=atmega328p: PD2 and
 * PD3 are the Uno's pins 2 and 3).
 */
#include <avr/io.h>

int main(void) {
    DDRD |= (1 << PD3);
    DDRD &= ~(1 << PD2);
    for (;;) {
        if (PIND & (1 << PD2)) {
            PORTD &= ~(1 << PD3);
        } else {
            PORTD |= (1 << PD3);
        }
    }
}
