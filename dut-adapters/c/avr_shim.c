/*
 * The smallest C layer between hilbench's `avr` DUT adapter (dut-adapters/src/external/avr/)
 * and libsimavr. simavr's `avr_t` is a large struct whose layout follows its build options, so
 * its fields (cycle, pc, state, sreg, vcc) are read here, in C against the installed headers,
 * instead of mirroring the struct in Rust. Everything the adapter calls is in this file;
 * nothing here keeps global state except the logger hook, which simavr only offers globally
 * and which routes each message to its own instance (through avr->custom.data).
 *
 * Built by dut-adapters/build.rs with the `avr` feature (links -lsimavr -lelf).
 */
#include <pthread.h>
#include <stdarg.h>
#include <stdint.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include <simavr/avr_adc.h>
#include <simavr/avr_ioport.h>
#include <simavr/avr_spi.h>
#include <simavr/avr_uart.h>
#include <simavr/sim_avr.h>
#include <simavr/sim_elf.h>
#include <simavr/sim_irq.h>

#define EDGES_MAX 8192
#define UART_MAX 4096
#define LOG_MAX 2048

typedef struct hb_edge {
    uint64_t cycle;
    uint32_t level;
} hb_edge;

#define WATCH_MAX 16

/* A watched output pin: its edges go to `edges` with `id` (0 is the pulse pin). */
typedef struct hb_watch {
    struct hb_avr *h;
    uint32_t id;
} hb_watch;

typedef struct hb_avr {
    avr_t *avr;
    hb_watch watch[WATCH_MAX];
    uint32_t n_watch;
    uint32_t code_end; /* the end of the ELF's flash image, bytes */
    void (*core_reset)(struct avr_t *);
    uint32_t resets;
    hb_edge edges[EDGES_MAX];
    uint32_t n_edges;
    uint32_t edges_lost;
    uint8_t uart[UART_MAX];
    uint32_t n_uart;
    uint32_t uart_lost;
    char log[LOG_MAX];
    uint32_t n_log;
    avr_irq_t *adc[16];
    /* The SPI device (an MCP2515 model on the Rust side), when attached. */
    struct hb_spi_dev *spi;
} hb_avr;

/* What the SPI device says after each event: the byte it shifts out (SPI bytes only), its INT
   pin, and the cycle it wants to be woken at (0: none). */
typedef struct hb_spi_reply {
    uint32_t miso;
    uint32_t int_low;
    uint64_t wake_cycle;
} hb_spi_reply;

/* kind 0: an SPI byte `value` from the MCU; 1: CS pin level `value`; 2: the wake-up asked for. */
typedef void (*hb_spi_cb)(void *ctx, uint32_t kind, uint32_t value, uint64_t cycle,
                          hb_spi_reply *out);

typedef struct hb_spi_dev {
    hb_spi_cb cb;
    void *ctx;
    avr_spi_t *spi;
    avr_irq_t *miso;    /* SPI_IRQ_INPUT */
    avr_irq_t *int_pin; /* the device's INT output, an input of the MCU */
    int int_low;
} hb_spi_dev;

/* Status codes of hb_avr_run_until. */
enum {
    HB_REACHED = 0,
    HB_DONE = 1,
    HB_CRASHED = 2,
    HB_SLEEP_NO_WAKE = 3,
    HB_RESET = 4,
    HB_BAD_PC = 5,
    HB_HANG = 6,
    HB_NULL_JUMP = 7
};

static void hb_logger(avr_t *avr, const int level, const char *format, va_list ap) {
    if (!avr || level > LOG_WARNING) return;
    hb_avr *h = (hb_avr *)avr->custom.data;
    if (!h || h->n_log >= LOG_MAX - 1) return;
    int n = vsnprintf(h->log + h->n_log, LOG_MAX - h->n_log, format, ap);
    if (n > 0) h->n_log += (uint32_t)n < LOG_MAX - h->n_log ? (uint32_t)n : LOG_MAX - 1 - h->n_log;
}

static void hb_install_logger(void) { avr_global_logger_set(hb_logger); }

/* Virtual time: a sleeping MCU skips ahead in cycles, never in wall time (simavr's raw sleep
   callback calls usleep). */
static void hb_no_sleep(avr_t *avr, avr_cycle_count_t how_long) {
    (void)avr;
    (void)how_long;
}

static void hb_reset_hook(avr_t *avr) {
    hb_avr *h = (hb_avr *)avr->custom.data;
    if (h) {
        h->resets++;
        if (h->core_reset) h->core_reset(avr);
    }
}

static void hb_pin(struct avr_irq_t *irq, uint32_t value, void *param) {
    (void)irq;
    hb_avr *h = (hb_avr *)param;
    if (h->n_edges < EDGES_MAX) {
        h->edges[h->n_edges].cycle = h->avr->cycle;
        h->edges[h->n_edges].level = value ? 1 : 0;
        h->n_edges++;
    } else {
        h->edges_lost++;
    }
}

/* An edge of watched pin `id`: level bit 0, id in the bits above. */
static void hb_watched_pin(struct avr_irq_t *irq, uint32_t value, void *param) {
    (void)irq;
    hb_watch *w = (hb_watch *)param;
    hb_avr *h = w->h;
    if (h->n_edges < EDGES_MAX) {
        h->edges[h->n_edges].cycle = h->avr->cycle;
        h->edges[h->n_edges].level = (w->id << 1) | (value ? 1u : 0u);
        h->n_edges++;
    } else {
        h->edges_lost++;
    }
}

static void hb_uart(struct avr_irq_t *irq, uint32_t value, void *param) {
    (void)irq;
    hb_avr *h = (hb_avr *)param;
    if (h->n_uart < UART_MAX) h->uart[h->n_uart++] = (uint8_t)value;
    else h->uart_lost++;
}

static void hb_err(char *err, size_t len, const char *msg) {
    if (err && len) snprintf(err, len, "%s", msg);
}

/* Loads `elf` onto a fresh `mcu` at `freq_hz`, with 5 V supplies, edges of pin `pin` of port
   `port` recorded, and UART `uart` (its digit, '0'..) captured. NULL and `err` set on failure. */
hb_avr *hb_avr_new(const char *elf, const char *mcu, uint32_t freq_hz, char port, int pin,
                   char uart, uint32_t vcc_mv, char *err, size_t err_len) {
    /* port 0: no pulse pin. */
    /* Trials may load MCUs from several threads; the hook is installed once. */
    static pthread_once_t logger_once = PTHREAD_ONCE_INIT;
    pthread_once(&logger_once, hb_install_logger);
    elf_firmware_t *f = calloc(1, sizeof *f);
    if (!f) {
        hb_err(err, err_len, "out of memory");
        return NULL;
    }
    if (elf_read_firmware(elf, f) != 0) {
        free(f);
        hb_err(err, err_len, "simavr cannot read it as an AVR ELF (elf_read_firmware failed)");
        return NULL;
    }
    hb_avr *h = calloc(1, sizeof *h);
    if (!h) {
        free(f);
        hb_err(err, err_len, "out of memory");
        return NULL;
    }
    h->avr = avr_make_mcu_by_name(mcu);
    if (!h->avr) {
        free(f);
        free(h);
        hb_err(err, err_len, "simavr does not know this MCU");
        return NULL;
    }
    avr_t *avr = h->avr;
    avr->custom.data = h;
    avr_init(avr);
    avr->log = LOG_WARNING;
    avr->custom.data = h;
    if (f->flashsize > avr->flashend + 1u) {
        snprintf(err, err_len, "its code (%u bytes) does not fit the %s's %u-byte flash",
                 (unsigned)f->flashsize, mcu, (unsigned)(avr->flashend + 1u));
        avr_terminate(avr);
        free(f);
        free(h);
        return NULL;
    }
    avr_load_firmware(avr, f);
    /* simavr 1.6 leaves avr->codeend at 0: keep the image's end here. */
    h->code_end = f->flashbase + f->flashsize;
    free(f);
    avr->frequency = freq_hz;
    avr->vcc = avr->avcc = avr->aref = vcc_mv;
    avr->sleep = hb_no_sleep;
    h->core_reset = avr->reset;
    avr->reset = hb_reset_hook;

    if (port) {
        avr_irq_t *p = avr_io_getirq(avr, AVR_IOCTL_IOPORT_GETIRQ(port), pin);
        if (!p) {
            snprintf(err, err_len, "the %s has no port %c", mcu, port);
            avr_terminate(avr);
            free(h);
            return NULL;
        }
        avr_irq_register_notify(p, hb_pin, h);
    }
    avr_irq_t *u = avr_io_getirq(avr, AVR_IOCTL_UART_GETIRQ(uart), UART_IRQ_OUTPUT);
    if (u) {
        uint32_t flags = 0; /* no console echo, no wall-clock sleep when the code polls UCSRA */
        avr_ioctl(avr, AVR_IOCTL_UART_SET_FLAGS(uart), &flags);
        avr_irq_register_notify(u, hb_uart, h);
    }
    for (int i = 0; i < 16; i++) h->adc[i] = avr_io_getirq(avr, AVR_IOCTL_ADC_GETIRQ, ADC_IRQ_ADC0 + i);
    return h;
}

void hb_avr_free(hb_avr *h) {
    if (!h) return;
    avr_terminate(h->avr);
    free(h->spi);
    free(h);
}

/* ---- An SPI device on the MCU's SPI bus, selected by a CS pin, with an INT pin. ---- */

static avr_cycle_count_t hb_spi_timer(avr_t *avr, avr_cycle_count_t when, void *param);

/* Applies a device's reply: drives INT, (re)arms its wake-up. */
static void hb_spi_apply(hb_avr *h, const hb_spi_reply *r) {
    hb_spi_dev *d = h->spi;
    avr_t *avr = h->avr;
    int low = r->int_low ? 1 : 0;
    if (low != d->int_low) {
        d->int_low = low;
        avr_raise_irq(d->int_pin, low ? 0 : 1);
    }
    avr_cycle_timer_cancel(avr, hb_spi_timer, h);
    if (r->wake_cycle) {
        uint64_t in = r->wake_cycle > avr->cycle ? r->wake_cycle - avr->cycle : 1;
        avr_cycle_timer_register(avr, in, hb_spi_timer, h);
    }
}

static avr_cycle_count_t hb_spi_timer(avr_t *avr, avr_cycle_count_t when, void *param) {
    (void)when;
    hb_avr *h = (hb_avr *)param;
    hb_spi_reply r = {0xff, 0, 0};
    h->spi->cb(h->spi->ctx, 2, 0, avr->cycle, &r);
    hb_spi_apply(h, &r); /* re-arms itself if asked: the slot was freed before this call */
    return 0;
}

/* The byte the MCU shifted out, at the end of its transfer: the device answers at once, and
   the MCU reads the answer from SPDR. */
static void hb_spi_byte(struct avr_irq_t *irq, uint32_t value, void *param) {
    (void)irq;
    hb_avr *h = (hb_avr *)param;
    hb_spi_reply r = {0xff, 0, 0};
    h->spi->cb(h->spi->ctx, 0, value & 0xff, h->avr->cycle, &r);
    avr_raise_irq(h->spi->miso, r.miso & 0xff);
    hb_spi_apply(h, &r);
}

static void hb_spi_cs(struct avr_irq_t *irq, uint32_t value, void *param) {
    (void)irq;
    hb_avr *h = (hb_avr *)param;
    hb_spi_reply r = {0xff, 0, 0};
    h->spi->cb(h->spi->ctx, 1, value ? 1 : 0, h->avr->cycle, &r);
    hb_spi_apply(h, &r);
}

/* simavr 1.6 ends every SPI transfer 100 us after SPDR is written, whatever the clock
   (avr_spi.c: "should be speed dependent"): 1600 cycles a byte at 16 MHz instead of 16 at
   F_CPU/2. Called after simavr's own SPDR write handler (shared I/O handlers run in the order
   they were registered), this moves that transfer's end to 8 SCK periods: SCK = F_CPU / 4, 16,
   64, 128 by SPR1:0, twice as fast with SPI2X (ATmega2560 datasheet, Table 21-5). */
static void hb_spi_spdr_write(struct avr_t *avr, avr_io_addr_t addr, uint8_t v, void *param) {
    (void)addr;
    (void)v;
    hb_avr *h = (hb_avr *)param;
    avr_spi_t *p = h->spi->spi;
    uint8_t spcr = avr->data[p->r_spcr], spsr = avr->data[p->r_spsr];
    static const uint32_t div[4] = {4, 16, 64, 128};
    uint32_t cycles = 8 * div[spcr & 3] / ((spsr & 1) ? 2 : 1);
    for (avr_cycle_timer_slot_p t = avr->cycle_timers.timer; t; t = t->next) {
        if (t->param == p) {
            avr_cycle_timer_t fn = t->timer;
            avr_cycle_timer_cancel(avr, fn, p);
            avr_cycle_timer_register(avr, cycles, fn, p);
            break;
        }
    }
}

/* Attaches an SPI device: `cb(ctx, …)` is called on every SPI byte and every edge of pin
   `cs_pin` of `cs_port`, and drives pin `int_pin` of `int_port` (high until it says low).
   0, or -1 with `err` set. */
int hb_avr_attach_spi(hb_avr *h, char cs_port, int cs_pin, char int_port, int int_pin,
                      hb_spi_cb cb, void *ctx, char *err, size_t err_len) {
    avr_t *avr = h->avr;
    if (h->spi) {
        hb_err(err, err_len, "an SPI device is attached already");
        return -1;
    }
    avr_spi_t *spi = NULL;
    for (avr_io_t *io = avr->io_port; io; io = io->next)
        if (io->kind && strcmp(io->kind, "spi") == 0) spi = (avr_spi_t *)io;
    avr_irq_t *mosi = avr_io_getirq(avr, AVR_IOCTL_SPI_GETIRQ(0), SPI_IRQ_OUTPUT);
    avr_irq_t *miso = avr_io_getirq(avr, AVR_IOCTL_SPI_GETIRQ(0), SPI_IRQ_INPUT);
    if (!spi || !mosi || !miso) {
        hb_err(err, err_len, "simavr's model of this MCU has no SPI");
        return -1;
    }
    avr_irq_t *cs = avr_io_getirq(avr, AVR_IOCTL_IOPORT_GETIRQ(cs_port), cs_pin);
    avr_irq_t *intp = avr_io_getirq(avr, AVR_IOCTL_IOPORT_GETIRQ(int_port), int_pin);
    if (!cs || !intp) {
        snprintf(err, err_len, "simavr's model has no port %c", cs ? int_port : cs_port);
        return -1;
    }
    hb_spi_dev *d = calloc(1, sizeof *d);
    if (!d) {
        hb_err(err, err_len, "out of memory");
        return -1;
    }
    d->cb = cb;
    d->ctx = ctx;
    d->spi = spi;
    d->miso = miso;
    d->int_pin = intp;
    d->int_low = 0;
    h->spi = d;
    avr_irq_register_notify(mosi, hb_spi_byte, h);
    avr_irq_register_notify(cs, hb_spi_cs, h);
    avr_register_io_write(avr, spi->r_spdr, hb_spi_spdr_write, h);
    avr_raise_irq(intp, 1); /* INT idles high */
    return 0;
}

/* After the Rust side changed the device between runs (a frame from the bus). */
void hb_avr_spi_update(hb_avr *h, int int_low, uint64_t wake_cycle) {
    if (!h->spi) return;
    hb_spi_reply r = {0xff, (uint32_t)(int_low ? 1 : 0), wake_cycle};
    hb_spi_apply(h, &r);
}

/* 1 if the MCU has ADC input `channel`. */
int hb_avr_has_adc(const hb_avr *h, int channel) {
    return channel >= 0 && channel < 16 && h->adc[channel] != NULL;
}

void hb_avr_set_adc_mv(hb_avr *h, int channel, uint32_t mv) {
    if (hb_avr_has_adc(h, channel)) avr_raise_irq(h->adc[channel], mv);
}

static uint16_t hb_opcode(const avr_t *avr, avr_flashaddr_t pc) {
    if (pc + 1 > avr->flashend) return 0xffff;
    return (uint16_t)(avr->flash[pc] | (avr->flash[pc + 1] << 8));
}

/* WDTCSR's WDE bit: a running watchdog resets even a dead loop. WDTCSR is at data address 0x60
   on both MCUs the adapter knows (ATmega2560 and ATmega328P datasheets, register summaries). */
static int hb_watchdog_on(const avr_t *avr) { return (avr->data[0x60] & (1 << 3)) != 0; }

#define OP_SLEEP 0x9588
#define OP_RJMP_SELF 0xcfff /* rjmp .-2 */

/* Runs until the cycle count reaches `target` or the MCU stops. simavr's raw run executes one
   instruction per avr_run call, so the PC is checked against the end of the code after each. */
int hb_avr_run_until(hb_avr *h, uint64_t target) {
    avr_t *avr = h->avr;
    uint32_t resets = h->resets;
    while (avr->cycle < target) {
        int st = avr_run(avr);
        if (h->resets != resets) return HB_RESET;
        if (st == cpu_Crashed) return HB_CRASHED;
        if (st == cpu_Done) {
            /* simavr ends a SLEEP with interrupts off at once, the PC on or just past it. */
            int slept = hb_opcode(avr, avr->pc) == OP_SLEEP ||
                        (avr->pc >= 2 && hb_opcode(avr, avr->pc - 2) == OP_SLEEP);
            return slept ? HB_SLEEP_NO_WAKE : HB_DONE;
        }
        if (avr->pc >= h->code_end) return HB_BAD_PC;
        if (avr->pc == 0) return HB_NULL_JUMP; /* at 0 without a reset: a null pointer */
    }
    /* A jump to itself with interrupts off can never leave (avr-libc's end of main, or a hung
       loop): say so now rather than after the pulse watchdog. */
    if (!avr->sreg[S_I] && !hb_watchdog_on(avr) && hb_opcode(avr, avr->pc) == OP_RJMP_SELF)
        return HB_HANG;
    return HB_REACHED;
}

uint64_t hb_avr_cycle(const hb_avr *h) { return h->avr->cycle; }
uint32_t hb_avr_pc(const hb_avr *h) { return h->avr->pc; }
int hb_avr_interrupts_on(const hb_avr *h) { return h->avr->sreg[S_I] ? 1 : 0; }

/* Moves up to `max` recorded edges to `out`; returns how many. `lost` gets the edges dropped
   since the last call because the buffer was full. */
/* Records the edges of pin `pin` of port `port` as pin `id` (1..): 0, or -1 and `err` set. */
int hb_avr_watch_pin(hb_avr *h, char port, int pin, uint32_t id, char *err, size_t err_len) {
    if (h->n_watch >= WATCH_MAX || id == 0 || id > 0x7fffffffu) {
        hb_err(err, err_len, "too many watched pins");
        return -1;
    }
    avr_irq_t *p = avr_io_getirq(h->avr, AVR_IOCTL_IOPORT_GETIRQ(port), pin);
    if (!p) {
        snprintf(err, err_len, "simavr's model of this MCU has no port %c", port);
        return -1;
    }
    hb_watch *w = &h->watch[h->n_watch++];
    w->h = h;
    w->id = id;
    avr_irq_register_notify(p, hb_watched_pin, w);
    return 0;
}

/* Drives input pin `pin` of port `port` to `level` from outside (a switch, a sensor): 0, or -1
   when simavr's model lacks the port. */
int hb_avr_set_pin(hb_avr *h, char port, int pin, int level) {
    avr_irq_t *p = avr_io_getirq(h->avr, AVR_IOCTL_IOPORT_GETIRQ(port), pin);
    if (!p) return -1;
    avr_raise_irq(p, level ? 1 : 0);
    return 0;
}

uint32_t hb_avr_take_edges(hb_avr *h, hb_edge *out, uint32_t max, uint32_t *lost) {
    uint32_t n = h->n_edges < max ? h->n_edges : max;
    memcpy(out, h->edges, n * sizeof *out);
    memmove(h->edges, h->edges + n, (h->n_edges - n) * sizeof *out);
    h->n_edges -= n;
    *lost = h->edges_lost;
    h->edges_lost = 0;
    return n;
}

uint32_t hb_avr_take_uart(hb_avr *h, uint8_t *out, uint32_t max, uint32_t *lost) {
    uint32_t n = h->n_uart < max ? h->n_uart : max;
    memcpy(out, h->uart, n);
    memmove(h->uart, h->uart + n, h->n_uart - n);
    h->n_uart -= n;
    *lost = h->uart_lost;
    h->uart_lost = 0;
    return n;
}

/* Moves simavr's own warnings and errors for this MCU (NUL-terminated) to `out`. */
uint32_t hb_avr_take_log(hb_avr *h, char *out, uint32_t max) {
    uint32_t n = h->n_log < max ? h->n_log : max;
    memcpy(out, h->log, n);
    h->n_log = 0;
    return n;
}
