/*
 * faulty.c - deliberately broken controllers for the C ABI adapter's tests
 * (dut-adapters/tests/cabi.rs). Each -D flag builds one fault:
 *
 *   -DFAULT_NONE          a well-behaved controller that sends one frame per step
 *   -DFAULT_INIT_ERROR    hb_init returns HB_ERR_PARAMS
 *   -DFAULT_STEP_ERROR    hb_step returns 7 from its third call on (hb_strerror knows 7)
 *   -DFAULT_TX_OVERFLOW   hb_step claims tx_cap + 1 frames
 *   -DFAULT_BAD_DLC       hb_step returns a frame with dlc 9
 *   -DFAULT_BAD_ID        hb_step returns a standard frame with id 0x800 (12 bits)
 *   -DFAULT_NO_STEP       the library has no hb_step symbol
 *   -DFAULT_ABI           hb_abi_version returns 99
 *
 * Faults only a child process survives (dut-adapters/tests/cabi_child.rs, tests/faults.rs), each
 * from the third hb_step on:
 *
 *   -DFAULT_SEGV          writes through a null pointer (SIGSEGV)
 *   -DFAULT_ABORT         calls abort() (SIGABRT)
 *   -DFAULT_EXIT0         calls exit(0): the process ends "successfully" mid-trial
 *   -DFAULT_EXIT3         calls exit(3)
 *   -DFAULT_HANG          loops for ever
 *   -DFAULT_SLEEP         sleeps 60 s
 *   -DFAULT_PRINTF        well-behaved, but prints to stdout at every step (the host keeps the
 *                         protocol on its own descriptor, so this changes nothing)
 *
 * Params: "log=PATH" appends "init" and "shutdown" lines to PATH, so a test can check that the
 * adapter shuts every context down exactly once. Not an example of good practice: real
 * controllers do no I/O.
 */
#if defined(FAULT_SLEEP)
#define _POSIX_C_SOURCE 200809L
#include <unistd.h>
#endif
#include "hilbench_dut.h"

#include <stdio.h>
#include <stdlib.h>
#include <string.h>

typedef struct {
    char log[512];
    unsigned steps;
} faulty;

static void note(const faulty *c, const char *what) {
    FILE *f;
    if (!c->log[0]) return;
    f = fopen(c->log, "a");
    if (!f) return;
    fprintf(f, "%s\n", what);
    fclose(f);
}

uint32_t hb_abi_version(void) {
#ifdef FAULT_ABI
    return 99u;
#else
    return HB_ABI_VERSION;
#endif
}

const char *hb_name(void) { return "faulty"; }

const char *hb_strerror(int code) { return code == 7 ? "simulated sensor fault" : NULL; }

int hb_init(const char *params, uint64_t seed, void **ctx) {
    (void)seed;
#ifdef FAULT_INIT_ERROR
    (void)params;
    (void)ctx;
    return HB_ERR_PARAMS;
#else
    faulty *c = calloc(1, sizeof *c);
    if (!c) return HB_ERR_NOMEM;
    if (params && strncmp(params, "log=", 4) == 0) {
        strncpy(c->log, params + 4, sizeof c->log - 1);
    }
    note(c, "init");
    *ctx = c;
    return HB_OK;
#endif
}

void hb_shutdown(void *ctx) {
    faulty *c = ctx;
    note(c, "shutdown");
    free(c);
}

#ifndef FAULT_NO_STEP
int hb_step(void *ctx, uint64_t now_ns, const hb_frame *rx, size_t n_rx, hb_frame *tx,
            size_t tx_cap, size_t *n_tx) {
    faulty *c = ctx;
    (void)now_ns;
    (void)rx;
    (void)n_rx;
    c->steps++;
    memset(&tx[0], 0, sizeof tx[0]);
    tx[0].id = 0x020;
    tx[0].dlc = 2;
    tx[0].data[0] = 0x30; /* servo_write = -7.2 -> raw -720 = 0xfd30 */
    tx[0].data[1] = 0xfd;
    *n_tx = 1;
#if defined(FAULT_STEP_ERROR)
    if (c->steps >= 3) return 7;
#elif defined(FAULT_SEGV)
    if (c->steps >= 3) *(volatile int *)(size_t)c->log[sizeof c->log - 1] = 1;
#elif defined(FAULT_ABORT)
    if (c->steps >= 3) abort();
#elif defined(FAULT_EXIT0)
    if (c->steps >= 3) exit(0);
#elif defined(FAULT_EXIT3)
    if (c->steps >= 3) exit(3);
#elif defined(FAULT_HANG)
    if (c->steps >= 3)
        for (volatile unsigned spin = 1; spin;) spin = 1;
#elif defined(FAULT_SLEEP)
    if (c->steps >= 3) sleep(60);
#elif defined(FAULT_PRINTF)
    printf("step %u\n", c->steps);
    fflush(stdout);
#elif defined(FAULT_TX_OVERFLOW)
    *n_tx = tx_cap + 1;
#elif defined(FAULT_BAD_DLC)
    tx[0].dlc = 9;
#elif defined(FAULT_BAD_ID)
    tx[0].id = 0x800;
#endif
    (void)tx_cap;
    return HB_OK;
}
#endif
