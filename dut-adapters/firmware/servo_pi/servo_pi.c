/*
 * The servo PI of Accarino 2014 (003, sections 3.2.2, 4.2 and 6.2) as plain avr-libc firmware
 * for the Arduino Mega 2560 (ATmega2560, 16 MHz), for `hilbench run --dut avr:servo_pi.elf`.
 *
 * The same law as the harness's in-process reference (controllers/src/servo_pi.rs,
 * `Pi::update`), per 5 ms tick:
 *
 *   delta = a*d*D                     measured angle, deg (a = 280/5 deg/V, d = 5/1023 V)
 *   e     = b*(r - delta)             error on the speed scale (b = 90/280 1/deg)
 *   u     = Kp*e + I
 *   I    += Ki*Ts*e                   forward Euler, unless u is saturated and e pushes it
 *                                     further (clamping anti-windup)
 *   write = clamp(sat(u) + null_offset, -90, 90)
 *
 * Pins (the scenario's [dut.avr] pin map says the same):
 *   ADC0 (Mega A0)   potentiometer, 0..5 V = 0..280 deg
 *   ADC1 (Mega A1)   setpoint on the same scale (the rig's reference as an analog voltage)
 *   OC1A = PB5 (Mega pin 11)   servo pulse, 1500 us + 10 us per servo-write unit, 20 ms frame
 *
 * Built with `make MCU=atmega328p` (an Uno), the same law with two differences: OC1A is PB1
 * (the Uno's pin 9; ADC0/ADC1 are its A0/A1, PC0/PC1), and both the pulse and the Ts tick come
 * from Timer1's compare interrupts (the 328P has no Timer3; see TIMER1_COMPA_vect below for
 * why the pulse is not the timer's hardware one). scenarios/servo/step_avr_328p.toml wires it.
 *   UART0 TX         one line per second: "t=<s> D=<counts> r=<counts> w=<write*100>"
 *
 * Arithmetic is `float` (IEEE single; avr-gcc's `double` is the same 32-bit type), where the
 * reference uses f64: the integrator's increments Ki*Ts*e (about 1e-3) lose their low bits
 * against an I of tens, so I drifts from the reference's by a few 1e-6 per step at most.
 *
 * Build-time parameters (see the Makefile): KP, KI, TS_S, NULL_OFFSET, OUTPUT_LIMIT, and
 * NO_ANTI_WINDUP (the planted defect: the integrator runs on while the output is saturated).
 */
#include <avr/interrupt.h>
#include <avr/io.h>
#include <math.h>
#include <stdint.h>

#ifndef KP
#define KP 2.0f
#endif
#ifndef KI
#define KI 0.5f
#endif
#ifndef TS_S
#define TS_S 0.005f
#endif
#ifndef NULL_OFFSET
#define NULL_OFFSET (-7.2f)
#endif
#ifndef OUTPUT_LIMIT
#define OUTPUT_LIMIT 90.0f
#endif

/* Timer1 ticks at F_CPU/8 = 2 MHz: 0.5 us. */
#define TICKS_PER_US 2u
#define FRAME_TICKS 40000u          /* 20 ms */
#define CENTER_US 1500.0f           /* servo-write 0 */
#define US_PER_UNIT 10.0f           /* the plant's us_per_unit (003 Table 3: 600-2400 us) */

static volatile uint8_t tick;       /* set every Ts by Timer3 (Timer1's COMPB on the 328P) */

/* The pulse and the tick from Timer1's interrupts: always on the 328P, on the Mega with
   `make PULSE=isr` (to compare the two output stages on one MCU). */
#if defined(__AVR_ATmega328P__) && !defined(ISR_PULSE)
#define ISR_PULSE 1
#endif
#if defined(__AVR_ATmega328P__)
#define PULSE_BIT PB1               /* OC1A: the Uno's pin 9 */
#else
#define PULSE_BIT PB5               /* OC1A: the Mega's pin 11 */
#endif

#if defined(ISR_PULSE)
/* The 328P has no Timer3, and simavr 1.6's 328P model does not take a new OCR1A in fast PWM
   mode 14 once Timer1 runs (checked with a probe), so the Mega's hardware pulse cannot be used
   on it. Timer1 counts freely (normal mode, 0.5 us a count) and does both jobs in its two
   compare interrupts:
   - COMPA makes the pulse as the Arduino Servo library does: it sets or clears the pin and moves
     OCR1A to the next edge, latching the width at each rising edge, so every frame is 20 ms;
     each edge comes one interrupt latency (a few cycles, the same for both edges) after its
     match;
   - COMPB is the Ts clock, matching at each frame's start as Timer3 does on the Mega (the
     PI's sample then lands just after a pulse began, so the pulse it sets goes out in the
     next frame, on both MCUs; the ADC reads fall at the same phase of the plant's 5 ms
     feedback frames, which a shift of 20 us already changes). COMPA has the higher priority,
     so the pulse's edge goes first and the tick waits for it; no tick falls at a falling
     edge (0.5..2.5 ms into the frame; ticks at 0, 5, 10, 15 ms).
   16-bit compare values wrap with the counter, so the sums below need no care. */
#define TS_TICKS ((uint16_t)(TS_S * (F_CPU / 8) + 0.5f))
#define TICK_PHASE 0u
static volatile uint16_t pulse_ticks;
static uint16_t high_ticks;
ISR(TIMER1_COMPA_vect) {
    /* The pin first, on both paths, so both edges come the same few cycles after their
       match and the width is the one asked for. */
    if (PORTB & (1 << PULSE_BIT)) {
        PORTB &= ~(1 << PULSE_BIT);
        OCR1A += FRAME_TICKS - high_ticks;
    } else {
        PORTB |= (1 << PULSE_BIT);
        high_ticks = pulse_ticks;
        OCR1A += high_ticks;
    }
}
ISR(TIMER1_COMPB_vect) {
    OCR1B += TS_TICKS;
    tick = 1;
}
#else
ISR(TIMER3_COMPA_vect) { tick = 1; }
#endif

static uint16_t adc_read(uint8_t channel) {
    ADMUX = (1 << REFS0) | (channel & 7);   /* AVcc reference */
    ADCSRA |= (1 << ADSC);
    while (ADCSRA & (1 << ADSC)) {
    }
    return ADC;
}

static void uart_init(void) {
    UBRR0 = 16;                            /* 115200 baud at 16 MHz with U2X (2.1 % error) */
    UCSR0A = (1 << U2X0);
    UCSR0B = (1 << TXEN0);
    UCSR0C = (1 << UCSZ01) | (1 << UCSZ00);
}

static void uart_putc(char c) {
    while (!(UCSR0A & (1 << UDRE0))) {
    }
    UDR0 = c;
}

static void uart_puts(const char *s) {
    while (*s) uart_putc(*s++);
}

static void uart_putl(int32_t v) {
    char buf[12];
    uint8_t n = 0;
    uint32_t u = v < 0 ? (uint32_t)(-v) : (uint32_t)v;
    if (v < 0) uart_putc('-');
    do {
        buf[n++] = (char)('0' + u % 10);
        u /= 10;
    } while (u && n < sizeof buf);
    while (n) uart_putc(buf[--n]);
}

static void set_pulse(float write) {
    float us = CENTER_US + US_PER_UNIT * write;
#if defined(ISR_PULSE)
    uint16_t ticks = (uint16_t)(us * TICKS_PER_US + 0.5f);
    cli();
    pulse_ticks = ticks;
    sei();
#else
    /* Round to the nearest 0.5 us tick; in fast PWM the pin is high for OCR1A + 1 ticks. */
    OCR1A = (uint16_t)(us * TICKS_PER_US + 0.5f) - 1;
#endif
}

int main(void) {
    const float a = 280.0f / 5.0f, b = 90.0f / 280.0f, d = 5.0f / 1023.0f;
    const float kp = (float)(KP), ki = (float)(KI), ts = (float)(TS_S), lim = (float)(OUTPUT_LIMIT);
    float integral = 0.0f;
    uint16_t ticks = 0;
    uint32_t seconds = 0;

    ADCSRA = (1 << ADEN) | 7;              /* ADC on, prescaler 128: 125 kHz, 104 us a sample */
    uart_init();

    DDRB |= (1 << PULSE_BIT);
#if defined(ISR_PULSE)
    /* Timer1: normal mode at 0.5 us a count, the first pulse from count 1, the first tick
       one Ts after the first frame began. */
    set_pulse(NULL_OFFSET);                /* hold the null until the first sample */
    OCR1A = 1;
    OCR1B = 1 + TICK_PHASE + TS_TICKS;
    TIMSK1 = (1 << OCIE1A) | (1 << OCIE1B);
    TCCR1B = (1 << CS11);
#else
    /* Timer1: fast PWM, TOP = ICR1, non-inverting OC1A: the pulse starts each 20 ms frame. */
    TCCR1A = (1 << COM1A1) | (1 << WGM11);
    ICR1 = FRAME_TICKS - 1;
    set_pulse(NULL_OFFSET);                /* hold the null until the first sample */
    TCCR1B = (1 << WGM13) | (1 << WGM12) | (1 << CS11);
#endif

#if !defined(ISR_PULSE)
    /* Timer3: CTC at Ts (prescaler 8), the sampling clock of the PI. */
    OCR3A = (uint16_t)(TS_S * (F_CPU / 8) + 0.5f) - 1;
    TCCR3B = (1 << WGM32) | (1 << CS31);
    TIMSK3 = (1 << OCIE3A);
#endif
    sei();

    uart_puts("servo_pi ready\n");
    for (;;) {
        while (!tick) {
        }
        tick = 0;
        uint16_t counts = adc_read(0);
        uint16_t setpoint_counts = adc_read(1);
        float measured_deg = a * d * (float)counts;
        float setpoint_deg = a * d * (float)setpoint_counts;
        float e = b * (setpoint_deg - measured_deg);
        float u = kp * e + integral;
        float sat = u > lim ? lim : (u < -lim ? -lim : u);
#ifdef NO_ANTI_WINDUP
        integral += ki * ts * e;
#else
        /* As the reference's `e.signum() == u.signum()`: the sign bits, so e = +0 counts as
           positive. */
        uint8_t saturated = sat != u;
        if (!(saturated && signbit(e) == signbit(u))) integral += ki * ts * e;
#endif
        float write = sat + NULL_OFFSET;
        write = write > 90.0f ? 90.0f : (write < -90.0f ? -90.0f : write);
        set_pulse(write);
        if (++ticks >= (uint16_t)(1.0f / TS_S + 0.5f)) {
            ticks = 0;
            seconds++;
            uart_puts("t=");
            uart_putl((int32_t)seconds);
            uart_puts(" D=");
            uart_putl(counts);
            uart_puts(" r=");
            uart_putl(setpoint_counts);
            uart_puts(" w=");
            uart_putl((int32_t)(write * 100.0f));
            uart_putc('\n');
        }
    }
}
