/*
 * Deliberately broken servo firmwares for the AVR adapter's failure tests
 * (harness/cli/tests/avr.rs). Each is one build of this file with -DFAULT_<NAME>; each starts
 * the servo's 20 ms Timer1 pulse train on OC1A (PB5, the Mega's pin 11) at 1500 us, as the
 * real firmware does, except where the fault is that it never does, and then fails:
 *
 *   FAULT_SILENT       never drives the pin, interrupts on: no pulse from the start
 *   FAULT_STOP         pulses for 0.51 s, then stops Timer1 between pulses, interrupts on
 *   FAULT_HANG         pulses, then loops on itself with interrupts off (nothing can run again)
 *   FAULT_LONG_PULSE   pulses of 3000 us, outside the servo's range
 *   FAULT_SLEEP        pulses for 0.5 s, then sleeps with interrupts off
 *   FAULT_WATCHDOG     enables a 15 ms watchdog and never resets it: the MCU resets
 *   FAULT_RETURN       returns from main after 0.5 s
 *   FAULT_BAD_JUMP     calls an address past the end of its code after 0.5 s (a corrupt
 *                      function pointer)
 *   FAULT_NULL_JUMP    calls address 0 after 0.5 s (a null function pointer)
 *   FAULT_UART_FLOOD   writes its UART as fast as it can and never pulses
 *
 * Builds with `avr-gcc -mmcu=atmega2560` (all) or `-mmcu=atmega328p` (FAULT_SILENT, for the
 * wrong-MCU test).
 */
#include <avr/interrupt.h>
#include <avr/io.h>
#include <avr/sleep.h>
#include <avr/wdt.h>
#include <util/delay.h>

__attribute__((unused)) static void pulses(uint16_t width_us) {
    DDRB |= (1 << PB5);
    TCCR1A = (1 << COM1A1) | (1 << WGM11);
    TCCR1B = (1 << WGM13) | (1 << WGM12) | (1 << CS11);
    ICR1 = 39999;
    OCR1A = (uint16_t)(width_us * 2u - 1u);
}

int main(void) {
#if defined(FAULT_SILENT)
    sei();
    for (;;) {
    }
#elif defined(FAULT_UART_FLOOD)
    UBRR0 = 0; /* 1 Mbaud at 16 MHz */
    UCSR0B = (1 << TXEN0);
    UCSR0C = (1 << UCSZ01) | (1 << UCSZ00);
    for (uint8_t c = 0;; c++) {
        while (!(UCSR0A & (1 << UDRE0))) {
        }
        UDR0 = (c % 64 == 63) ? '\n' : (char)('A' + c % 26);
    }
#elif defined(FAULT_LONG_PULSE)
    pulses(3000);
    sei();
    for (;;) {
    }
#else
    pulses(1500);
    _delay_ms(500);
#if defined(FAULT_STOP)
    _delay_ms(10);
    TCCR1B = 0;
    TCCR1A = 0;
    sei();
    for (;;) {
    }
#elif defined(FAULT_HANG)
    cli();
    for (;;) {
    }
#elif defined(FAULT_SLEEP)
    cli();
    set_sleep_mode(SLEEP_MODE_PWR_DOWN);
    sleep_enable();
    sleep_cpu();
    for (;;) {
    }
#elif defined(FAULT_WATCHDOG)
    wdt_enable(WDTO_15MS);
    for (;;) {
    }
#elif defined(FAULT_RETURN)
    return 0;
#elif defined(FAULT_BAD_JUMP)
    ((void (*)(void))0x4000)(); /* word address: byte 0x8000, past the code */
    for (;;) {
    }
#elif defined(FAULT_NULL_JUMP)
    void (*volatile null_fn)(void) = 0;
    null_fn();
    for (;;) {
    }
#else
#error "pick a fault: -DFAULT_SILENT, -DFAULT_STOP, ..."
#endif
#endif
}
