/*
 * When does simavr apply a new OCR1A in fast PWM mode 14 (TOP = ICR1)? The datasheets of both
 * MCUs double-buffer OCR1x in this mode: a new value takes effect at BOTTOM, the next frame.
 * Timer1 makes 1500 us pulses in a 20 ms frame on OC1A (PB5 on the ATmega2560, PB1 on the
 * ATmega328P); in the 50th frame (t = 1 s), 0.5 ms into its pulse, the firmware sets 2000 us.
 * harness/cli/tests/avr.rs reads which pulse first comes out 2000 us long: the README's
 * comparison of the two servo_pi builds rests on the answer.
 *
 * Builds with `avr-gcc -mmcu=atmega2560 -DF_CPU=16000000UL -Os` or `-mmcu=atmega328p`.
 */
#include <avr/io.h>
#include <stdint.h>

#if defined(__AVR_ATmega328P__)
#define PULSE_BIT PB1
#else
#define PULSE_BIT PB5
#endif

int main(void) {
    DDRB |= (1 << PULSE_BIT);
    TCCR1A = (1 << COM1A1) | (1 << WGM11);
    ICR1 = 39999;                /* 20 ms at 0.5 us a count */
    OCR1A = 2999;                /* high for OCR1A + 1 counts: 1500 us */
    TCCR1B = (1 << WGM13) | (1 << WGM12) | (1 << CS11);
    uint8_t frames = 0;
    for (;;) {
        while (!(TIFR1 & (1 << TOV1))) {
        }
        TIFR1 = (1 << TOV1);     /* TOV1 at TOP: a frame begins */
        if (++frames == 50) {
            while (TCNT1 < 1000) {
            }
            OCR1A = 3999;        /* 2000 us */
        }
    }
}
