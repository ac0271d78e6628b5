/*
 * The servo PI of Accarino 2014 (003) as firmware for the Arduino Mega 2560 with an MCP2515
 * CAN shield, for `hilbench run scenarios/servo/step_avr_can.toml --dut avr:servo_pi_can.elf`.
 * The law, gains, clamping and -7.2 null offset are those of ../servo_pi/servo_pi.c (and of the
 * harness's reference, controllers/src/servo_pi.rs); only the I/O differs:
 *
 *   in:  ServoFeedback (0x100: pot_adc_counts, u16 LE) and ServoSetpoint (0x110: setpoint_deg,
 *        i16 LE x 0.01 deg), from the scenario's servo.dbc, through the MCP2515's filters;
 *   out: ServoCommand (0x020: servo_write, i16 LE x 0.01), one per ServoFeedback frame, and
 *        DutHeartbeat (0x701: an alive counter) once the controller is up, then every 100 ms
 *        (Timer1).
 *
 * One PI step per ServoFeedback frame (the plant publishes it every 5 ms, the DBC's cycle
 * time: Ts = 5 ms), with the latest setpoint; until both have arrived it sends nothing (the
 * reference holds the null instead). The driver (mcp2515.c) polls the INT pin.
 *
 *   UART0 TX: "servo_pi_can ready", then one line per second "t=<s> D=<counts> r=<0.01 deg>
 *   w=<write*100>", or "mcp2515 init failed".
 *
 * Build-time parameters (Makefile): KP, KI, OUTPUT_LIMIT; CNF1..3 (default: 500 kbit/s on the
 * shield's 16 MHz crystal); the defects DEFECT=no_init (never initialises the MCP2515) and
 * DEFECT=wrong_bitrate (the 8 MHz module's 500 kbit/s settings on a 16 MHz crystal: 1 Mbit/s).
 */
#include <avr/interrupt.h>
#include <avr/io.h>
#include <math.h>
#include <stdint.h>

#include "mcp2515.h"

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
/* 500 kbit/s at 16 MHz: TQ = 2/16 MHz = 125 ns, 1+1+7+7 = 16 TQ (DS section 5). */
#ifndef CNF1
#define CNF1 0x00
#endif
#ifndef CNF2
#define CNF2 0xF0
#endif
#ifndef CNF3
#define CNF3 0x86
#endif

#define ID_COMMAND 0x020
#define ID_FEEDBACK 0x100
#define ID_SETPOINT 0x110
#define ID_HEARTBEAT 0x701

static volatile uint8_t heartbeat_due = 1; /* the first one as soon as the bus is up */

ISR(TIMER1_COMPA_vect) { heartbeat_due = 1; }

static void uart_init(void) {
    UBRR0 = 16; /* 115200 baud at 16 MHz with U2X */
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

int main(void) {
    const float a = 280.0f / 5.0f, b = 90.0f / 280.0f, d = 5.0f / 1023.0f;
    const float kp = (float)(KP), ki = (float)(KI), ts = (float)(TS_S), lim = (float)(OUTPUT_LIMIT);
    float integral = 0.0f;
    int16_t setpoint_raw = 0;
    uint8_t have_setpoint = 0, alive = 0;
    uint16_t steps = 0;
    uint32_t seconds = 0;

    uart_init();
    /* Timer1: CTC every 100 ms (prescaler 256: 62.5 kHz), the heartbeat's cycle time. */
    TCCR1B = (1 << WGM12) | (1 << CS12);
    OCR1A = 6250 - 1;
    TIMSK1 = (1 << OCIE1A);
    sei();

#ifdef NO_INIT
    uart_puts("servo_pi_can: no MCP2515 init (planted defect)\n");
    for (;;) {
    }
#endif
    if (mcp_init(CNF1, CNF2, CNF3, ID_FEEDBACK, ID_SETPOINT) != 0) {
        uart_puts("mcp2515 init failed\n");
        for (;;) {
        }
    }
    uart_puts("servo_pi_can ready\n");
    for (;;) {
        if (heartbeat_due) {
            heartbeat_due = 0;
            mcp_frame hb = {ID_HEARTBEAT, 1, {alive++}};
            mcp_send(1, &hb);
        }
        if (!mcp_pending()) continue;
        mcp_frame f;
        if (!mcp_receive(&f) || f.len < 2) continue;
        int16_t raw = (int16_t)((uint16_t)f.data[0] | (uint16_t)f.data[1] << 8);
        if (f.id == ID_SETPOINT) {
            setpoint_raw = raw;
            have_setpoint = 1;
            continue;
        }
        if (f.id != ID_FEEDBACK || !have_setpoint) continue;
        uint16_t counts = (uint16_t)raw;
        float measured_deg = a * d * (float)counts;
        float setpoint_deg = 0.01f * (float)setpoint_raw;
        float e = b * (setpoint_deg - measured_deg);
        float u = kp * e + integral;
        float sat = u > lim ? lim : (u < -lim ? -lim : u);
        uint8_t saturated = sat != u;
        if (!(saturated && signbit(e) == signbit(u))) integral += ki * ts * e;
        float write = sat + NULL_OFFSET;
        write = write > 90.0f ? 90.0f : (write < -90.0f ? -90.0f : write);
        int16_t w = (int16_t)lroundf(write * 100.0f);
        mcp_frame cmd = {ID_COMMAND, 2, {(uint8_t)w, (uint8_t)((uint16_t)w >> 8)}};
        mcp_send(0, &cmd);
        if (++steps >= (uint16_t)(1.0f / TS_S + 0.5f)) {
            steps = 0;
            seconds++;
            uart_puts("t=");
            uart_putl((int32_t)seconds);
            uart_puts(" D=");
            uart_putl(counts);
            uart_puts(" r=");
            uart_putl(setpoint_raw);
            uart_puts(" w=");
            uart_putl(w);
            uart_putc('\n');
        }
    }
}
