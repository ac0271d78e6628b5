/*
 * servo_pi.c - the servo controller of Accarino 2014 (003 sections 3.2, 4.2) as firmware would
 * write it, behind the hilbench C ABI (hilbench_dut.h).
 *
 * The same law as the in-process reference controller, controllers/src/servo_pi.rs,
 * with the same arithmetic in the same order, so the two give bit-identical commands:
 *
 *   delta = a * d * D                measured angle, deg    (a = 280/5 deg/V, d = 5/1023 V)
 *   e     = b * (r - delta)          speed-scale error      (b = 90/280 1/deg)
 *   u     = Kp * e + I               I: the integrator
 *   I    += Ki * Ts * e              forward Euler, Ts = 5 ms, unless u is saturated and e
 *                                    pushes it further (clamping anti-windup, 003 3.2.2)
 *   servo_write = clamp(clamp(u, -lim, lim) + null_offset, -90, 90)   null_offset = -7.2 (4.2)
 *
 * Frames, packed by hand after scenarios/servo/servo.dbc (Intel byte order, standard ids):
 *   ServoFeedback 0x100 (rx): pot_adc_counts  0|16 unsigned, factor 1
 *   ServoSetpoint 0x110 (rx): setpoint_deg    0|16 signed,   factor 0.01
 *   ServoCommand  0x020 (tx): servo_write     0|16 signed,   factor 0.01
 *   DutHeartbeat  0x701 (tx): dut_alive_counter 0|8, every 100 ms (the DBC's cycle time)
 *
 * Build (no libm needed):  cc -shared -fPIC -O2 -ffp-contract=off -o libservo_pi.so servo_pi.c
 * -ffp-contract=off keeps a*b+c from becoming a fused multiply-add on targets that have one, which
 * would change the last bit of a result; x86-64's baseline has no FMA, but other hosts may.
 */
#include "hilbench_dut.h"

#include <stdlib.h>
#include <string.h>

#define ID_COMMAND 0x020u
#define ID_FEEDBACK 0x100u
#define ID_SETPOINT 0x110u
#define ID_HEARTBEAT 0x701u
#define HEARTBEAT_PERIOD_NS 100000000ull /* DBC GenMsgCycleTime of DutHeartbeat: 100 ms */

typedef struct {
    double kp, ki;                   /* gains (003 Table 8) */
    double ts_s, a, b, d;            /* 003 6.2, eq. (8), (10), (12) */
    double null_offset, output_limit; /* 003 4.2, 3.2.2 */
    int anti_windup;                 /* 003 3.2.2 */
    double integral;
    int have_counts, have_setpoint;
    double counts, setpoint;
    uint64_t hb_next_ns;
    uint32_t hb_count;
} servo_pi;

uint32_t hb_abi_version(void) { return HB_ABI_VERSION; }

const char *hb_name(void) { return "servo-pi (003, C)"; }

const char *hb_version(void) { return "1"; }

const char *hb_strerror(int code) {
    switch (code) {
    case HB_ERR_PARAMS:
        return "bad params: expected kp=<0..1000> [ki=<0..1000>] [ts_s= a= b= d= null_offset= "
               "output_limit= anti_windup=true|false]";
    case HB_ERR_NOMEM:
        return "out of memory";
    case HB_ERR_INTERNAL:
        return "the command is not finite";
    case HB_ERR_TX_FULL:
        return "no room for the command and heartbeat frames";
    default:
        return NULL;
    }
}

/* f64::round_ties_even exactly as the harness's DBC codec computes it (signal.rs): adding and
 * subtracting 2^52 rounds with the hardware's round-half-to-even. */
static double round_ties_even(double x) {
    const double two52 = 4503599627370496.0;
    if (__builtin_fabs(x) < two52) {
        double c = __builtin_copysign(two52, x);
        return __builtin_copysign((x + c) - c, x);
    }
    return x;
}

/* Rust's f64::signum: 1 for +0 and positives, -1 for -0 and negatives, NaN for NaN. */
static double signum(double x) { return x != x ? x : __builtin_copysign(1.0, x); }

/* Rust's f64::clamp (NaN passes through). */
static double clamp(double x, double lo, double hi) {
    if (x < lo) x = lo;
    if (x > hi) x = hi;
    return x;
}

static int parse_number(const char *v, size_t n, double lo, double hi, double *out) {
    char buf[64];
    char *end;
    if (n == 0 || n >= sizeof buf) return 0;
    memcpy(buf, v, n);
    buf[n] = '\0';
    *out = strtod(buf, &end);
    /* Written positively so that NaN fails. */
    return *end == '\0' && *out >= lo && *out <= hi;
}

static int key_is(const char *k, size_t n, const char *name) {
    return strlen(name) == n && memcmp(k, name, n) == 0;
}

static int parse_params(const char *s, servo_pi *c) {
    int have_kp = 0;
    while (s && *s) {
        const char *k, *eq, *v;
        size_t kn, vn;
        while (*s == ' ' || *s == '\t' || *s == '\n' || *s == '\r') s++;
        if (!*s) break;
        k = s;
        while (*s && *s != ' ' && *s != '\t' && *s != '\n' && *s != '\r') s++;
        eq = memchr(k, '=', (size_t)(s - k));
        if (!eq) return 0;
        kn = (size_t)(eq - k);
        v = eq + 1;
        vn = (size_t)(s - v);
        if (key_is(k, kn, "kp")) {
            if (!parse_number(v, vn, 0.0, 1000.0, &c->kp)) return 0;
            have_kp = 1;
        } else if (key_is(k, kn, "ki")) {
            if (!parse_number(v, vn, 0.0, 1000.0, &c->ki)) return 0;
        } else if (key_is(k, kn, "ts_s")) {
            if (!parse_number(v, vn, 1e-5, 10.0, &c->ts_s)) return 0;
        } else if (key_is(k, kn, "a")) {
            if (!parse_number(v, vn, 1e-6, 1e6, &c->a)) return 0;
        } else if (key_is(k, kn, "b")) {
            if (!parse_number(v, vn, 1e-6, 1e6, &c->b)) return 0;
        } else if (key_is(k, kn, "d")) {
            if (!parse_number(v, vn, 1e-9, 1e3, &c->d)) return 0;
        } else if (key_is(k, kn, "null_offset")) {
            if (!parse_number(v, vn, -90.0, 90.0, &c->null_offset)) return 0;
        } else if (key_is(k, kn, "output_limit")) {
            if (!parse_number(v, vn, 0.0, 90.0, &c->output_limit)) return 0;
        } else if (key_is(k, kn, "anti_windup")) {
            if (vn == 4 && memcmp(v, "true", 4) == 0) c->anti_windup = 1;
            else if (vn == 5 && memcmp(v, "false", 5) == 0) c->anti_windup = 0;
            else return 0;
        } else {
            return 0;
        }
    }
    return have_kp;
}

int hb_init(const char *params, uint64_t seed, void **ctx) {
    servo_pi *c;
    (void)seed; /* the PI draws no random numbers */
    c = calloc(1, sizeof *c);
    if (!c) return HB_ERR_NOMEM;
    /* Defaults of servo_pi.rs Params::default(), each from 003 (see the header comment). */
    c->ts_s = 0.005;
    c->a = 280.0 / 5.0;
    c->b = 90.0 / 280.0;
    c->d = 5.0 / 1023.0;
    c->null_offset = -7.2;
    c->output_limit = 90.0;
    c->anti_windup = 1;
    if (!parse_params(params, c)) {
        free(c);
        return HB_ERR_PARAMS;
    }
    *ctx = c;
    return HB_OK;
}

void hb_shutdown(void *ctx) { free(ctx); }

static double pi_update(servo_pi *c, double adc_counts, double setpoint_deg) {
    double measured_deg = c->a * c->d * adc_counts;
    double e = c->b * (setpoint_deg - measured_deg);
    double u = c->kp * e + c->integral;
    double lim = c->output_limit;
    double sat = clamp(u, -lim, lim);
    int saturated = sat != u;
    if (!(c->anti_windup && saturated && signum(e) == signum(u))) {
        c->integral += c->ki * c->ts_s * e;
    }
    return clamp(sat + c->null_offset, -90.0, 90.0);
}

static int is_plain_standard(const hb_frame *f, uint32_t id, uint8_t dlc) {
    return f->id == id && f->flags == 0 && f->dlc == dlc;
}

int hb_step(void *ctx, uint64_t now_ns, const hb_frame *rx, size_t n_rx, hb_frame *tx,
            size_t tx_cap, size_t *n_tx) {
    servo_pi *c = ctx;
    size_t i, n = 0;
    double write, raw;
    int16_t raw16;
    *n_tx = 0;
    for (i = 0; i < n_rx; i++) {
        const hb_frame *f = &rx[i];
        /* Frames that do not match their DBC message exactly are dropped, as firmware drops a
         * bad frame. */
        if (is_plain_standard(f, ID_FEEDBACK, 2)) {
            uint16_t r = (uint16_t)(f->data[0] | (f->data[1] << 8));
            c->counts = (double)r * 1.0 + 0.0;
            c->have_counts = 1;
        } else if (is_plain_standard(f, ID_SETPOINT, 2)) {
            int16_t r = (int16_t)(uint16_t)(f->data[0] | (f->data[1] << 8));
            c->setpoint = (double)r * 0.01 + 0.0;
            c->have_setpoint = 1;
        }
    }
    /* Until both a reading and a setpoint have arrived, hold the servo at its null. */
    write = (c->have_counts && c->have_setpoint) ? pi_update(c, c->counts, c->setpoint)
                                                 : c->null_offset;
    if (!(write >= -90.0 && write <= 90.0)) return HB_ERR_INTERNAL;
    if (tx_cap < 2) return HB_ERR_TX_FULL;
    raw = round_ties_even((write - 0.0) / 0.01);
    raw16 = (int16_t)raw;
    memset(&tx[n], 0, sizeof tx[n]);
    tx[n].id = ID_COMMAND;
    tx[n].dlc = 2;
    tx[n].data[0] = (uint8_t)((uint16_t)raw16 & 0xff);
    tx[n].data[1] = (uint8_t)((uint16_t)raw16 >> 8);
    n++;
    if (now_ns >= c->hb_next_ns) {
        memset(&tx[n], 0, sizeof tx[n]);
        tx[n].id = ID_HEARTBEAT;
        tx[n].dlc = 1;
        tx[n].data[0] = (uint8_t)(c->hb_count % 256u);
        n++;
        c->hb_count++;
        c->hb_next_ns += HEARTBEAT_PERIOD_NS;
    }
    *n_tx = n;
    return HB_OK;
}
