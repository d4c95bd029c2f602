/*
 * dat-agent - one agent's firmware on POSIX: the portable core plus the SIL
 * transport (sil/transport.h: LCM udpm wire format, one inbox port per
 * process, send and receive in this thread).
 *
 * Lockstep step protocol (the agent's side; docs/transport.md):
 *   1. receive SENSOR_<i> for step k (sensor data sampled at t_k) in the inbox
 *   2. Algorithm 1: compute w_i(k) (dat_filter_output_keep), send FILTER_<i>(k) to
 *      every neighbour's inbox, wait for FILTER_<j>(k) of every neighbour
 *      (buffered if early)
 *   3. dat_step: u_i(k), ups_i(k+1); send COMMAND_<i>(k) to the plant's inbox
 * Algorithm 2 skips step 2's communication.  Until step 0's sensor data
 * arrives the agent announces itself with HELLO every 20 ms (join handshake,
 * to the plant's inbox and to the run bus for the log).
 * Idempotent retransmission: a repeated SENSOR(k) for a finished step k is
 * answered with the stored FILTER(k)/COMMAND(k); while waiting, the agent
 * re-sends its FILTER(k) every retransmit period to the neighbours whose
 * FILTER(k) it lacks, and a repeated FILTER(k) is answered with ours.  Nothing is computed
 * twice and no stale or missing value is ever used.
 *
 * Real-time mode (--realtime): the periodic task runs from a timerfd at dt on
 * the latest sensor sample and the latest neighbour w_j it has; missed
 * periods and period jitter are reported to the plant (RTSTATS) at the end.
 *
 * Exit codes: 0 the plant ended the run (EVENT end/abort); 1 a transport or
 * system error; 2 usage; 3 no message from the plant for --plant-timeout
 * (--join-timeout, default 120 s, before the first SENSOR; dat-sil passes
 * twice the plant's join timeout + 5 s): the launcher names the plant as silent;
 * 75 --exit-at-step (fault injection);
 * 128 + N stopped by signal N (SIGINT, SIGTERM, SIGHUP) with no other error.
 */
#include <errno.h>
#include <getopt.h>
#include <limits.h>
#include <lcm/lcm.h>
#include <math.h>
#include <poll.h>
#include <signal.h>
#include <stdint.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <sys/prctl.h>
#include <sys/timerfd.h>
#include <time.h>
#include <unistd.h>

#include "dat/dat.h"
#include "dat_command_t.h"
#include "dat_event_t.h"
#include "dat_filter_t.h"
#include "dat_hello_t.h"
#include "dat_lcm_guard.h"
#include "dat_port_posix.h"
#include "dat_rtstats_t.h"
#include "dat_sensor_t.h"
#include "sil_util.h"
#include "transport.h"

typedef enum { ST_JOINING, ST_WAIT_SENSOR, ST_WAIT_NEIGHBORS, ST_DONE } agent_state_t;

/* message kinds for fault injection tags */
enum { KIND_FILTER = 2, KIND_COMMAND = 3 };

typedef struct {
    int valid[2];
    int64_t step[2];
    dat_real_t w[2][DAT_MAX_DIM];
    /* real-time mode: the latest w_j, whatever its step */
    double last_reply;        /* lockstep: when our FILTER last answered a repeat of its */
    int rt_valid, rt_fresh;   /* fresh: received since the task last used it */
    int64_t rt_step;
    dat_real_t rt_w[DAT_MAX_DIM];
} nbr_slot_t;

typedef struct {
    dtp_t tp;                  /* inbox + sends */
    int port_base, bus_port;
    dat_agent_t core;
    dat_port_ident_t id;
    char prefix[96];
    size_t prefix_len;
    char ch_command[128], ch_filter[128], ch_hello[128], ch_rtstats[128];
    agent_state_t state;
    int64_t cur_step;          /* the step being worked on / last finished */
    dat_sensors_t sensors;     /* of cur_step */
    dat_real_t w_own[DAT_MAX_DIM];
    dat_filter_t filter_msg;   /* stored for idempotent retransmission */
    dat_command_t command_msg;
    int have_filter, have_command;
    int filter_attempt, command_attempt;
    nbr_slot_t nbr[DAT_MAX_NEIGHBORS];
    uint32_t rejected[DAT_REJ_COUNT];
    uint32_t rejected_total;
    double last_plant_msg;     /* monotonic s */
    double last_progress;
    int stop;                  /* 1 end, 2 abort */
    int fatal;
    int core_error;            /* the core refused a step (dat_err_t < 0, named on stderr and sent to the plant) */
    int64_t kill_at, exit_at;  /* fault injection: SIGKILL self / exit 75 at this step */
    int rejoin;                /* restarted mid-run: accept the current step as the first */
    double retransmit;         /* s */
    /* real-time mode */
    int realtime;
    int rt_have_sensor, rt_new_sensor;
    int64_t rt_sensor_step;
    dat_sensors_t rt_sensors;
    long rt_periods, rt_no_sensor, rt_stale_filter;
    int64_t rt_missed;                              /* timer periods missed (timerfd overruns) */
    int64_t rt_missed_by_stretch[DTP_STRETCH_BINS]; /* rt_missed by stretch length (dtp_count_missed) */
    dtp_jitter_t *rt_jitter;   /* |period - dt| per execution after the first, us (whole run) */
    double rt_last_tick;
} agent_t;

static volatile sig_atomic_t g_signal;

static void on_signal(int sig) { g_signal = sig; }

static void reject(agent_t *a, dat_reject_t why)
{
    a->rejected[why]++;
    a->rejected_total++;
}

/* encodes an LCM message into buf; returns its size or -1 */
#define ENCODE(type, msgp, buf)                                                       \
    (type##_encoded_size(msgp) <= (int)sizeof(buf) ? type##_encode(buf, 0, (int)sizeof(buf), msgp) >= 0 \
                                                          ? type##_encoded_size(msgp)                       \
                                                          : -1                                             \
                                                    : -1)

/* The neighbour masks (bit j: neighbour slot j) shift 1u by num_neighbors
 * (send_filter): defined only below unsigned's width. */
_Static_assert(DAT_MAX_NEIGHBORS < 32 && sizeof(unsigned) * CHAR_BIT >= 32,
               "agent_main.c: the neighbour bitmasks need DAT_MAX_NEIGHBORS <= 31");

/* sends the stored FILTER to the neighbours in mask (bit j: neighbour slot j) */
static void send_filter_to(agent_t *a, unsigned mask)
{
    /* Algorithm 2 communicates nothing: its w_i only travels in COMMAND, for logs. */
    if (!a->have_filter || a->core.cfg.algorithm != DAT_ALG1_VEL_FREE || !mask) {
        return;
    }
    unsigned char buf[512];
    int len = ENCODE(dat_filter_t, &a->filter_msg, buf);
    if (len < 0) {
        return;
    }
    for (int j = 0; j < a->id.num_neighbors; ++j) {
        if (!(mask & (1u << j))) {
            continue;
        }
        dtp_tag_t tag = {KIND_FILTER, a->filter_msg.step, a->id.neighbor[j], a->filter_attempt};
        dtp_queue(&a->tp, DTP_PORT_AGENT(a->port_base, a->id.neighbor[j]), a->ch_filter, buf, (size_t)len, &tag);
    }
    a->filter_attempt++;
    dtp_flush(&a->tp);
}

static void send_filter(agent_t *a) { send_filter_to(a, (1u << a->id.num_neighbors) - 1); }

/* the neighbours whose FILTER(step) has not arrived */
static unsigned missing_neighbors(const agent_t *a, int64_t step)
{
    unsigned m = 0;
    int p = (int)(step & 1);
    for (int j = 0; j < a->id.num_neighbors; ++j) {
        if (!a->nbr[j].valid[p] || a->nbr[j].step[p] != step) {
            m |= 1u << j;
        }
    }
    return m;
}

static void send_command_msg(agent_t *a, const dat_command_t *m, int attempt)
{
    unsigned char buf[512];
    int len = ENCODE(dat_command_t, m, buf);
    if (len >= 0) {
        dtp_tag_t tag = {KIND_COMMAND, m->step, -1, attempt};
        dtp_send(&a->tp, DTP_PORT_PLANT(a->port_base), a->ch_command, buf, (size_t)len, &tag);
    }
}

static void send_command(agent_t *a)
{
    if (a->have_command) {
        a->command_msg.rejected = (int32_t)a->rejected_total;
        send_command_msg(a, &a->command_msg, a->command_attempt++);
    }
}

static int neighbors_ready(const agent_t *a, int64_t step)
{
    for (int j = 0; j < a->id.num_neighbors; ++j) {
        const nbr_slot_t *s = &a->nbr[j];
        int p = (int)(step & 1);
        if (!s->valid[p] || s->step[p] != step) {
            return 0;
        }
    }
    return 1;
}

/* The core refused step k (err): named on stderr and reported to the plant
 * as COMMAND(k) with status err and u = w = 0 (the plant stops the run naming
 * it, as dat-batch does: summary.json "agent error"); the agent answers
 * repeats with it until the plant ends the run (exit 0, as for every run the
 * plant ended: the plant's summary has the failure).  Until 2026-12-24 a
 * finite-input step whose result overflowed went out as an infinite command
 * with status 0. */
static void report_core_error(agent_t *a, int64_t k, dat_err_t err)
{
    fprintf(stderr, "agent %d: step %lld: %s%s\n", a->id.id, (long long)k,
            err == DAT_ERR_NONFINITE ? "" : "core error: ",
            err == DAT_ERR_NONFINITE ? "non-finite sensor data" : dat_strerror(err));
    const dat_real_t zero[DAT_MAX_DIM] = {0};
    dat_port_command_to_msg(&a->id, k, zero, zero, &a->command_msg);
    a->command_msg.status = (int32_t)err;
    a->command_msg.saturations = dat_saturations_i32(&a->core);
    a->core_error = (int)err;
    a->have_command = 1;
    a->command_attempt = 0;
    a->state = ST_DONE;
    send_command(a);
}

static void finish_step(agent_t *a)
{
    dat_neighbor_w_t nw;
    memset(nw, 0, sizeof nw);
    int p = (int)(a->cur_step & 1);
    for (int j = 0; j < a->id.num_neighbors; ++j) {
        memcpy(nw[j], a->nbr[j].w[p], sizeof nw[j]);
    }
    dat_real_t u[DAT_MAX_DIM], w[DAT_MAX_DIM];
    dat_err_t err = dat_step(&a->core, &a->sensors, &nw, u, w);
    if (err != DAT_OK) {
        report_core_error(a, a->cur_step, err);
        return;
    }
    dat_port_command_to_msg(&a->id, a->cur_step, u, w, &a->command_msg);
    a->command_msg.status = 0;
    a->command_msg.saturations = dat_saturations_i32(&a->core);
    a->have_command = 1;
    a->state = ST_DONE;
    a->last_progress = sil_now();
    send_command(a);
}

/* Storage for a dat_sensor_t's variable-length arrays (see sensor_msg_decode). */
typedef struct {
    int32_t neighbor[DAT_MAX_NEIGHBORS];
    double rel[DAT_MAX_NEIGHBORS][3];
    double *rel_rows[DAT_MAX_NEIGHBORS];
} sensor_store_t;

/* dat_sensor_t_decode without its allocations (four malloc/free pairs per
 * message, every step): the shape is checked first (dat_lcm_guard.h), then
 * the fingerprint and the fields are read in lcm-gen's order with LCM's own
 * primitive decoders (lcm_coretypes.h), the arrays into *st.  The same bytes
 * give the same values and the same messages are refused as with
 * dat_sensor_t_decode.  Returns the bytes used (== len) or -1. */
static int sensor_msg_decode(const void *data, size_t len, dat_sensor_t *m, sensor_store_t *st)
{
    if (!dat_lcm_sensor_ok(data, len, DAT_MAX_NEIGHBORS)) {
        return -1;
    }
    const int max = (int)len;
    int pos = 0, r;
    int64_t hash;
#define SENSOR_GET(type, ptr, count)                                           \
    do {                                                                      \
        if ((r = __##type##_decode_array(data, pos, max - pos, (ptr), (count))) < 0) { \
            return -1;                                                        \
        }                                                                     \
        pos += r;                                                             \
    } while (0)
    SENSOR_GET(int64_t, &hash, 1);
    if (hash != __dat_sensor_t_get_hash()) {
        return -1;
    }
    SENSOR_GET(int32_t, &m->run, 1);
    SENSOR_GET(int64_t, &m->step, 1);
    SENSOR_GET(double, &m->t, 1);
    SENSOR_GET(int32_t, &m->agent, 1);
    SENSOR_GET(int8_t, &m->dim, 1);
    SENSOR_GET(int8_t, &m->num_neighbors, 1);
    m->neighbor = st->neighbor;
    SENSOR_GET(int32_t, st->neighbor, m->num_neighbors);
    m->rel_pos = st->rel_rows;
    for (int j = 0; j < m->num_neighbors; ++j) {
        st->rel_rows[j] = st->rel[j];
        SENSOR_GET(double, st->rel[j], 3);
    }
    SENSOR_GET(double, m->pos, 3);
    SENSOR_GET(double, m->vel, 3);
    SENSOR_GET(double, m->r, 3);
    SENSOR_GET(double, m->vr, 3);
    SENSOR_GET(double, m->ar, 3);
#undef SENSOR_GET
    return pos;
}

/* Decodes and checks a sensor message; returns 0 with *s, *k and in *sat the
 * saturations of its conversion (for the caller to add if it uses *s), or -1
 * (counted as rejected). */
static int decode_sensor(agent_t *a, const void *data, size_t len, dat_sensors_t *s, int64_t *k,
                         dat_satcount_t *sat)
{
    dat_sensor_t msg;
    sensor_store_t st;
    int used = sensor_msg_decode(data, len, &msg, &st);
    if (used < 0 || used != (int)len) {
        reject(a, DAT_REJ_DECODE);
        return -1;
    }
    dat_reject_t why;
    *sat = 0;
    if (dat_port_sensors_from_msg_sat(&a->id, &msg, s, sat, &why) != 0) {
        reject(a, why);
        return -1;
    }
    *k = msg.step;
    return 0;
}

static void on_sensor(agent_t *a, const void *data, size_t len)
{
    dat_sensors_t s;
    int64_t k;
    dat_satcount_t sat;
    if (decode_sensor(a, data, len, &s, &k, &sat) != 0) {
        return;
    }
    if (a->state != ST_JOINING && k == a->cur_step) {
        /* a repeat of the current step: answer idempotently */
        a->last_plant_msg = sil_now();
        send_filter(a);
        if (a->state == ST_DONE) {
            send_command(a);
        } else if (a->state == ST_WAIT_NEIGHBORS) {
            /* tell the plant we are alive but waiting for neighbours (status 1),
             * so that it can name the agent that is really silent */
            dat_command_t wait_msg;
            dat_real_t zero[DAT_MAX_DIM] = {0};
            dat_port_command_to_msg(&a->id, k, zero, a->w_own, &wait_msg);
            wait_msg.status = 1;
            wait_msg.rejected = (int32_t)a->rejected_total;
            send_command_msg(a, &wait_msg, 1000 + a->command_attempt++);
        }
        return;
    }
    int first = a->state == ST_JOINING;
    int64_t expect = first ? 0 : a->cur_step + 1;
    if (!(first && a->rejoin && k >= 0) && (k != expect || (!first && a->state != ST_DONE))) {
        reject(a, DAT_REJ_STEP);
        return;
    }
    if (k == a->kill_at) {
        fprintf(stderr, "agent %d: fault injection: killing myself at step %lld\n", a->id.id, (long long)k);
        raise(SIGKILL);
    }
    if (k == a->exit_at) {
        fprintf(stderr, "agent %d: fault injection: exiting at step %lld for a restart\n", a->id.id, (long long)k);
        a->fatal = 75;
        return;
    }
    a->last_plant_msg = sil_now();
    a->cur_step = k;
    a->sensors = s;
    dat_add_saturations(&a->core, sat); /* out-of-range wire values of the step's data */
    a->have_filter = 0;
    a->have_command = 0;
    a->filter_attempt = 0;
    a->command_attempt = 0;
    dtp_set_step(&a->tp, k);
    /* phase 1, kept for dat_step of this step (a->sensors stays as it is until then) */
    const dat_err_t err = dat_filter_output_keep(&a->core, &a->sensors, a->w_own);
    if (err != DAT_OK) { /* non-finite sensor data: cannot happen (the conversion refuses them first) */
        report_core_error(a, k, err);
        return;
    }
    dat_port_filter_to_msg(&a->id, k, a->w_own, &a->filter_msg);
    a->have_filter = 1;
    a->last_progress = sil_now();
    if (a->core.cfg.algorithm == DAT_ALG1_VEL_FREE) {
        a->state = ST_WAIT_NEIGHBORS;
        send_filter(a);
        if (neighbors_ready(a, k)) {
            finish_step(a);
        }
    } else {
        finish_step(a);
    }
}

/* Decodes and checks a neighbour's filter message; returns its slot, with in
 * *sat the saturations of w's conversion (for the caller to add if it keeps
 * w), or -1 (counted as rejected). */
static int decode_filter(agent_t *a, const void *data, size_t len, dat_filter_t *msg, dat_real_t w[DAT_MAX_DIM],
                         dat_satcount_t *sat)
{
    int used = dat_filter_t_decode(data, 0, (int)len, msg);
    if (used < 0) {
        reject(a, DAT_REJ_DECODE);
        return -1;
    }
    dat_filter_t_decode_cleanup(msg);
    if (used != (int)len) {
        reject(a, DAT_REJ_DECODE);
        return -1;
    }
    dat_reject_t why;
    *sat = 0;
    int slot = dat_port_w_from_msg_sat(&a->id, msg, w, sat, &why);
    if (slot < 0) {
        reject(a, why);
    }
    return slot;
}

static void on_filter(agent_t *a, const void *data, size_t len)
{
    dat_filter_t msg;
    dat_real_t w[DAT_MAX_DIM];
    dat_satcount_t sat;
    int slot = decode_filter(a, data, len, &msg, w, &sat);
    if (slot < 0) {
        return;
    }
    /* A neighbour can be at most one step ahead of us (the plant starts
     * step k+1 only when every command of step k is in), or repeat a past
     * step; anything else is invalid.  A restarted agent (--rejoin) does not
     * know the step before its first sensor message: it keeps what comes. */
    int64_t base = a->state == ST_JOINING ? 0 : a->cur_step;
    if (!(a->rejoin && a->state == ST_JOINING) && (msg.step < base - 1 || msg.step > base + 1)) {
        reject(a, DAT_REJ_STEP);
        return;
    }
    if (msg.step < base && !(a->rejoin && a->state == ST_JOINING)) {
        return; /* a retransmission of the previous step: already used */
    }
    nbr_slot_t *s = &a->nbr[slot];
    int p = (int)(msg.step & 1);
    if (s->valid[p] && s->step[p] >= msg.step) {
        /* a repeat: the neighbour is still waiting (a waiting agent re-sends
         * its FILTER(k) to the neighbours it lacks), so it may lack ours:
         * answer with our FILTER(k), to it only, at most once per period */
        double t = sil_now();
        if (msg.step == a->cur_step && a->have_filter && t - s->last_reply >= a->retransmit) {
            s->last_reply = t;
            send_filter_to(a, 1u << slot);
        }
        return;
    }
    s->valid[p] = 1;
    s->step[p] = msg.step;
    memcpy(s->w[p], w, sizeof s->w[p]);
    dat_add_saturations(&a->core, sat);
    if (a->state == ST_WAIT_NEIGHBORS && msg.step == a->cur_step && neighbors_ready(a, a->cur_step)) {
        finish_step(a);
    }
}

static void on_event(agent_t *a, const void *data, size_t len)
{
    dat_event_t msg;
    /* shape first: leaks and unterminated strings otherwise (dat_lcm_guard.h) */
    int used = dat_lcm_event_ok(data, len) ? dat_event_t_decode(data, 0, (int)len, &msg) : -1;
    if (used < 0) {
        reject(a, DAT_REJ_DECODE);
        return;
    }
    if (used != (int)len || !msg.kind) {
        reject(a, DAT_REJ_DECODE);
    } else if (msg.run == a->id.run) {
        if (strcmp(msg.kind, "end") == 0) {
            a->stop = 1;
        } else if (strcmp(msg.kind, "abort") == 0) {
            a->stop = 2;
        }
    } else {
        reject(a, DAT_REJ_RUN);
    }
    dat_event_t_decode_cleanup(&msg);
}

/* ---------------------------------------------------------------- real-time mode */

static void rt_on_sensor(agent_t *a, const void *data, size_t len)
{
    dat_sensors_t s;
    int64_t k;
    dat_satcount_t sat;
    if (decode_sensor(a, data, len, &s, &k, &sat) != 0) {
        return;
    }
    a->last_plant_msg = sil_now();
    if (a->rt_have_sensor && k <= a->rt_sensor_step) {
        return; /* older than what we have (reordered / repeated) */
    }
    a->rt_sensors = s;
    dat_add_saturations(&a->core, sat);
    a->rt_sensor_step = k;
    a->rt_have_sensor = 1;
    a->rt_new_sensor = 1;
    if (a->state == ST_JOINING) {
        a->state = ST_DONE;
    }
}

static void rt_on_filter(agent_t *a, const void *data, size_t len)
{
    dat_filter_t msg;
    dat_real_t w[DAT_MAX_DIM];
    dat_satcount_t sat;
    int slot = decode_filter(a, data, len, &msg, w, &sat);
    if (slot < 0) {
        return;
    }
    /* in real-time mode a FILTER's step is the sender's task count (it sends
     * a new w_j every period, also on an unchanged sensor sample) */
    nbr_slot_t *s = &a->nbr[slot];
    if (s->rt_valid && msg.step <= s->rt_step) {
        return;
    }
    s->rt_valid = 1;
    s->rt_fresh = 1;
    s->rt_step = msg.step;
    memcpy(s->rt_w, w, sizeof s->rt_w);
    dat_add_saturations(&a->core, sat);
}

/* the periodic task: one execution on the latest data */
static void rt_task(agent_t *a)
{
    if (!a->rt_have_sensor) {
        return;
    }
    if (a->core_error) { /* refused once (named): the plant is told again, the core is not stepped again */
        send_command(a);
        return;
    }
    a->rt_periods++;
    if (!a->rt_new_sensor) {
        a->rt_no_sensor++;
    }
    a->rt_new_sensor = 0;
    int64_t k = a->rt_sensor_step;
    a->cur_step = k; /* the step worked on: named if the plant goes silent */
    dat_real_t w_own[DAT_MAX_DIM];
    const dat_err_t ferr = dat_filter_output(&a->core, &a->rt_sensors, w_own);
    if (ferr != DAT_OK) {
        report_core_error(a, k, ferr);
        return;
    }
    dat_neighbor_w_t nw;
    memset(nw, 0, sizeof nw);
    int stand_in = 0; /* some w_j is this agent's own w_i (nothing received from j yet) */
    if (a->core.cfg.algorithm == DAT_ALG1_VEL_FREE) {
        dat_port_filter_to_msg(&a->id, a->rt_periods, w_own, &a->filter_msg);
        a->have_filter = 1;
        a->filter_attempt = 0;
        send_filter(a);
        for (int j = 0; j < a->id.num_neighbors; ++j) {
            nbr_slot_t *s = &a->nbr[j];
            if (s->rt_valid) {
                memcpy(nw[j], s->rt_w, sizeof nw[j]);
                a->rt_stale_filter += !s->rt_fresh;
                s->rt_fresh = 0;
            } else {
                memcpy(nw[j], w_own, sizeof nw[j]); /* nothing yet: no edge force */
                a->rt_stale_filter++;
                stand_in = 1;
            }
        }
    }
    dat_real_t u[DAT_MAX_DIM], w[DAT_MAX_DIM];
    dat_err_t err = dat_step(&a->core, &a->rt_sensors, &nw, u, w);
    if (err == DAT_ERR_NONFINITE && stand_in) {
        /* The sensors passed phase 1 and every received w_j was finite (the
         * port refuses others), so the non-finite w_j is the stand-in: this
         * agent's own w_i(k) overflowed, a result of its state, not an input
         * (it was named "non-finite sensor data" until 2026-12-24) */
        err = DAT_ERR_OVERFLOW;
    }
    if (err != DAT_OK) {
        report_core_error(a, k, err);
        return;
    }
    dat_port_command_to_msg(&a->id, k, u, w, &a->command_msg);
    a->command_msg.saturations = dat_saturations_i32(&a->core);
    a->have_command = 1;
    a->command_attempt = 0;
    send_command(a);
}

static void rt_send_stats(agent_t *a)
{
    dat_rtstats_t m;
    memset(&m, 0, sizeof m);
    m.run = a->id.run;
    m.agent = a->id.id;
    m.periods = a->rt_periods;
    m.missed = a->rt_missed;
    m.no_sensor = a->rt_no_sensor;
    m.stale_filter = a->rt_stale_filter;
    _Static_assert(DTP_STRETCH_BINS == sizeof m.missed_by_stretch / sizeof m.missed_by_stretch[0],
                   "dat_rtstats_t.missed_by_stretch: one per stretch bin");
    for (int k = 0; k < DTP_STRETCH_BINS; ++k) {
        m.missed_by_stretch[k] = a->rt_missed_by_stretch[k];
    }
    _Static_assert(DAT_REJ_COUNT == sizeof m.rejected / sizeof m.rejected[0], "dat_rtstats_t.rejected: one per reason");
    for (int k = 0; k < DAT_REJ_COUNT; ++k) {
        m.rejected[k] = (int32_t)a->rejected[k];
    }
    const dtp_jitter_t *j = a->rt_jitter;
    if (j && j->n > 0) {
        m.jitter_p50_us = dtp_jitter_pct(j, 0.50); /* nearest rank: p50 <= p99 <= max */
        m.jitter_p99_us = dtp_jitter_pct(j, 0.99);
        m.jitter_max_us = j->max_us;
    }
    unsigned char buf[512];
    int len = ENCODE(dat_rtstats_t, &m, buf);
    if (len > 0) {
        for (int k = 0; k < 3; ++k) {
            dtp_queue(&a->tp, DTP_PORT_PLANT(a->port_base), a->ch_rtstats, buf, (size_t)len, NULL);
        }
        dtp_queue(&a->tp, a->bus_port, a->ch_rtstats, buf, (size_t)len, NULL);
        dtp_flush(&a->tp);
    }
}

/* ---------------------------------------------------------------- main */

static void dispatch(agent_t *a, const char *channel, const void *data, size_t len)
{
    if (strncmp(channel, a->prefix, a->prefix_len) != 0) {
        reject(a, DAT_REJ_RUN); /* another run's (or nobody's) message */
        return;
    }
    const char *rest = channel + a->prefix_len;
    if (strncmp(rest, "SENSOR_", 7) == 0) {
        (a->realtime ? rt_on_sensor : on_sensor)(a, data, len);
    } else if (strncmp(rest, "FILTER_", 7) == 0 && a->core.cfg.algorithm == DAT_ALG1_VEL_FREE) {
        (a->realtime ? rt_on_filter : on_filter)(a, data, len);
    } else if (strcmp(rest, "EVENT") == 0) {
        on_event(a, data, len);
    } else {
        reject(a, DAT_REJ_DECODE); /* not a channel this agent reads */
    }
}

static void send_hello(agent_t *a)
{
    dat_hello_t h;
    memset(&h, 0, sizeof h);
    h.run = a->id.run;
    h.agent = a->id.id;
    h.pid = (int32_t)getpid();
    h.algorithm = (int8_t)a->core.cfg.algorithm;
    h.dim = (int8_t)a->id.dim;
    h.num_neighbors = (int8_t)a->id.num_neighbors;
    h.neighbor = a->id.neighbor;
    h.arith = (char *)DAT_ARITH_NAME;
    unsigned char buf[512];
    int len = ENCODE(dat_hello_t, &h, buf);
    if (len > 0) {
        dtp_queue(&a->tp, DTP_PORT_PLANT(a->port_base), a->ch_hello, buf, (size_t)len, NULL);
        dtp_queue(&a->tp, a->bus_port, a->ch_hello, buf, (size_t)len, NULL);
        dtp_flush(&a->tp);
    }
}

static void usage(FILE *f)
{
    fprintf(f,
            "usage: dat-agent --id I --n N --algorithm 1|2 --p P --neighbors j,k,... --alpha A --beta B\n"
            "                 --gamma G [--kappa K] --dt DT [--eps EPS] [--upsilon0 a,b,c] --run RUN\n"
            "                 --port-base PORT [--prefix DAT_] [--url BUS_URL] [--plant-timeout S] [--join-timeout S]\n"
            "                 [--retransmit-ms MS] [--realtime] [--rt-priority P] [--log-control] [--faults SPEC]\n"
            "                 [--kill-at-step K] [--exit-at-step K] [--rejoin] [--multi-host] [--check-only]\n"
            "  --check-only: check the command line as for a run (exit 0, or 2 naming what is wrong), start nothing\n");
}

/* a step option (sil_opt_long into int64_t): a typo is exit 2, not a silent 0 */
static int opt_step(const char *opt, const char *text, int64_t *out)
{
    long v;
    if (sil_opt_long("dat-agent", opt, text, 0, LONG_MAX, &v) != 0) {
        return -1;
    }
    *out = v;
    return 0;
}

int main(int argc, char **argv)
{
    /* a closed stdout or stderr (a pipe into head, a closed terminal) must not
     * kill the run: writes to it fail with EPIPE and the run goes on */
    signal(SIGPIPE, SIG_IGN);
    static agent_t a;
    memset(&a, 0, sizeof a);
    double alpha = NAN, beta = NAN, gamma_ = NAN, kappa = 0, dt = NAN, eps = 0;
    int kappa_set = 0;
    double ups0[DAT_MAX_DIM] = {0}, nb[64];
    int id = -1, n = -1, alg = 0, p = 0, nnb = -1, run = -1, log_control = 0, rt_prio = 0, check_only = 0;
    const char *prefix = "DAT_", *url = "udpm://239.255.76.67:7667?ttl=0", *faults = NULL;
    double plant_timeout = 5.0, join_timeout = 120.0, retransmit = 0.005;
    a.port_base = -1;
    a.kill_at = a.exit_at = -1;
    static const struct option opts[] = {
        {"id", 1, 0, 'i'}, {"n", 1, 0, 'n'}, {"algorithm", 1, 0, 'a'}, {"p", 1, 0, 'p'},
        {"neighbors", 1, 0, 'N'}, {"alpha", 1, 0, 'A'}, {"beta", 1, 0, 'B'}, {"gamma", 1, 0, 'G'},
        {"kappa", 1, 0, 'K'}, {"dt", 1, 0, 'd'}, {"eps", 1, 0, 'e'}, {"upsilon0", 1, 0, 'U'},
        {"run", 1, 0, 'r'}, {"prefix", 1, 0, 'P'}, {"url", 1, 0, 'u'}, {"plant-timeout", 1, 0, 'T'},
        {"join-timeout", 1, 0, 'J'},
        {"retransmit-ms", 1, 0, 'R'}, {"port-base", 1, 0, 'b'}, {"realtime", 0, 0, 't'}, {"rt-priority", 1, 0, 'Y'},
        {"log-control", 0, 0, 'l'}, {"faults", 1, 0, 'f'}, {"kill-at-step", 1, 0, 'k'},
        {"exit-at-step", 1, 0, 'x'}, {"rejoin", 0, 0, 'j'}, {"multi-host", 0, 0, 'M'}, {"check-only", 0, 0, 'O'}, {"help", 0, 0, 'h'},
        {0, 0, 0, 0},
    };
    int c, multi_host = 0;
    while ((c = getopt_long(argc, argv, "", opts, NULL)) != -1) {
        int bad = 0;
        switch (c) {
        case 'i': bad = sil_opt_int("dat-agent", "--id", optarg, 0, 65535, &id); break;
        case 'n': bad = sil_opt_int("dat-agent", "--n", optarg, 2, 65535, &n); break;
        case 'a': bad = sil_opt_int("dat-agent", "--algorithm", optarg, 1, 2, &alg); break;
        case 'p': bad = sil_opt_int("dat-agent", "--p", optarg, 1, DAT_MAX_DIM, &p); break;
        case 'N':
            nnb = sil_parse_ids(optarg, nb, 64);
            if (nnb < 1) {
                fprintf(stderr, "dat-agent: --neighbors '%s': expected agent ids separated by commas\n", optarg);
                bad = 1;
            }
            break;
        /* gains, dt and eps: any finite number here; dat_init() checks what each must be */
        case 'A': bad = sil_opt_finite("dat-agent", "--alpha", optarg, &alpha); break;
        case 'B': bad = sil_opt_finite("dat-agent", "--beta", optarg, &beta); break;
        case 'G': bad = sil_opt_finite("dat-agent", "--gamma", optarg, &gamma_); break;
        case 'K': bad = sil_opt_finite("dat-agent", "--kappa", optarg, &kappa), kappa_set = 1; break;
        case 'd': bad = sil_opt_finite("dat-agent", "--dt", optarg, &dt); break;
        case 'e': bad = sil_opt_finite("dat-agent", "--eps", optarg, &eps); break;
        case 'U':
            if (sil_parse_list(optarg, ups0, DAT_MAX_DIM) < 1) { /* '' too: 1 to 3 numbers */
                fprintf(stderr, "dat-agent: bad --upsilon0 '%s'\n", optarg);
                return 2;
            }
            break;
        case 'r': bad = sil_opt_int("dat-agent", "--run", optarg, 0, INT32_MAX, &run); break;
        case 'P': prefix = optarg; break;
        case 'u': url = optarg; break;
        case 'T': bad = sil_opt_double("dat-agent", "--plant-timeout", optarg, 1e-3, 1e6, &plant_timeout); break;
        case 'J': bad = sil_opt_double("dat-agent", "--join-timeout", optarg, 1e-3, 1e6, &join_timeout); break;
        case 'R':
            bad = sil_opt_double("dat-agent", "--retransmit-ms", optarg, 1, 1e6, &retransmit) /* whole-ms waits */;
            retransmit /= 1000.0;
            break;
        case 'b': bad = sil_opt_int("dat-agent", "--port-base", optarg, 1024, 65535, &a.port_base); break;
        case 't': a.realtime = 1; break;
        case 'Y': bad = sil_opt_int("dat-agent", "--rt-priority", optarg, 0, 99, &rt_prio); break;
        case 'l': log_control = 1; break;
        case 'f': faults = optarg; break;
        case 'k': bad = opt_step("--kill-at-step", optarg, &a.kill_at); break;
        case 'x': bad = opt_step("--exit-at-step", optarg, &a.exit_at); break;
        case 'j': a.rejoin = 1; break;
        case 'M': multi_host = 1; break;
        case 'O': check_only = 1; break;
        case 'h': usage(stdout); return 0;
        default: usage(stderr); return 2;
        }
        if (bad) {
            return 2;
        }
    }
    if (id < 0 || n < 2 || id >= n || nnb < 1 || run < 0 || optind != argc) {
        /* say which (a usage text alone leaves the user to guess) */
        if (optind != argc) {
            fprintf(stderr, "dat-agent: unexpected argument '%s'\n", argv[optind]);
        } else if (n < 2) {
            fprintf(stderr, "dat-agent: --n N (at least 2) is required\n");
        } else if (id < 0 || id >= n) {
            fprintf(stderr, "dat-agent: --id I in 0..%d (n = %d) is required\n", n - 1, n);
        } else if (nnb < 1) {
            fprintf(stderr, "dat-agent: --neighbors j,k,... (at least one) is required\n");
        } else {
            fprintf(stderr, "dat-agent: --run RUN is required\n");
        }
        usage(stderr);
        return 2;
    }
    /* the configuration's required options, by name (the core's check would
     * only say "gains must be finite and > 0") */
    const char *missing = alg == 0                     ? "--algorithm 1|2"
                          : p == 0                     ? "--p P"
                          : isnan(alpha)               ? "--alpha A"
                          : isnan(beta)                ? "--beta B"
                          : isnan(gamma_)              ? "--gamma G"
                          : isnan(dt)                  ? "--dt DT"
                          : alg == 2 && !kappa_set     ? "--kappa K (Algorithm 2)"
                                                       : NULL;
    if (missing) {
        fprintf(stderr, "dat-agent: %s is required\n", missing);
        usage(stderr);
        return 2;
    }
    if (a.port_base < 1024 || a.port_base + DTP_PORTS(n) > 65536) {
        fprintf(stderr, "agent %d: --port-base must leave room for %d ports in 1024..65535\n", id, DTP_PORTS(n));
        return 2;
    }
    a.retransmit = retransmit;
    if (nnb > DAT_MAX_NEIGHBORS) {
        fprintf(stderr, "agent %d: %d neighbours, the firmware supports at most %d\n", id, nnb,
                DAT_MAX_NEIGHBORS);
        return 2;
    }
    char err[256];
    a.bus_port = dtp_url_port(url, err, sizeof err);
    int ttl = dtp_url_ttl(url);
    if (a.bus_port < 0 || ttl < 0) {
        fprintf(stderr, "agent %d: --url %s\n", id, a.bus_port < 0 ? err : DTP_BAD_TTL);
        return 2;
    }
    if (ttl > 0 && !multi_host) { /* as dat-sil: nothing leaves this host by mistake */
        fprintf(stderr, "agent %d: --url ttl=%d would send multicast off this host (add --multi-host if that is meant)\n",
                id, ttl);
        return 2;
    }
    dtp_fault_t fault;
    memset(&fault, 0, sizeof fault);
    if (faults && dtp_parse_faults(faults, &fault, err, sizeof err) != 0) {
        fprintf(stderr, "agent %d: --faults: %s\n", id, err);
        return 2;
    }
    const dat_port_config_t pcfg = {
        .algorithm = (dat_algorithm_t)alg, .dim = p, .num_neighbors = nnb,
        .alpha = alpha, .beta = beta, .gamma = gamma_, .kappa = kappa, .dt = dt, .boundary_eps = eps,
        .upsilon0 = {ups0[0], ups0[1], ups0[2]},
    };
    dat_config_t cfg;
    if (dat_port_config(&pcfg, &cfg, NULL, err, sizeof err) != 0) {
        fprintf(stderr, "agent %d: invalid configuration: %s\n", id, err);
        return 2;
    }
    dat_err_t derr = dat_init(&a.core, &cfg);
    if (derr != DAT_OK) {
        fprintf(stderr, "agent %d: invalid configuration: %s\n", id, dat_strerror(derr));
        return 2;
    }
    a.id.run = run;
    a.id.id = id;
    a.id.n = n;
    a.id.dim = p;
    a.id.algorithm = alg;
    a.id.num_neighbors = nnb;
    for (int j = 0; j < nnb; ++j) {
        a.id.neighbor[j] = (int32_t)nb[j];
        if (a.id.neighbor[j] < 0 || a.id.neighbor[j] >= n || a.id.neighbor[j] == id ||
            (j > 0 && a.id.neighbor[j] <= a.id.neighbor[j - 1])) {
            fprintf(stderr, "agent %d: --neighbors must be ascending ids in 0..%d other than %d\n", id,
                    n - 1, id);
            return 2;
        }
    }
    snprintf(a.prefix, sizeof a.prefix, "%s", prefix);
    a.prefix_len = strlen(a.prefix);
    snprintf(a.ch_command, sizeof a.ch_command, "%sCOMMAND_%d", prefix, id);
    snprintf(a.ch_filter, sizeof a.ch_filter, "%sFILTER_%d", prefix, id);
    snprintf(a.ch_hello, sizeof a.ch_hello, "%sHELLO", prefix);
    snprintf(a.ch_rtstats, sizeof a.ch_rtstats, "%sRTSTATS_%d", prefix, id);

    if (check_only) {
        return 0; /* --check-only: the command line is one this agent would run (dat-sil's check before a restart) */
    }
    prctl(PR_SET_PDEATHSIG, SIGTERM); /* never outlive the launcher */
    sil_on_stop_signals(on_signal); /* SIGINT, SIGTERM, SIGHUP: exit 128 + the signal, statistics said */

    if (dtp_open(&a.tp, DTP_PORT_AGENT(a.port_base, id), err, sizeof err) != 0) {
        fprintf(stderr, "agent %d: transport: %s\n", id, err);
        return 1;
    }
    if (ttl && dtp_set_ttl(&a.tp, ttl) != 0) {
        fprintf(stderr, "agent %d: cannot set ttl %d: %s\n", id, ttl, strerror(errno));
        return 1;
    }
    if (log_control) {
        a.tp.tap_port = DTP_PORT_TAP(a.port_base);
    }
    dtp_set_faults(&a.tp, &fault, (uint32_t)(id + 1));

    int tfd = -1;
    if (a.realtime) {
        a.rt_jitter = calloc(1, sizeof *a.rt_jitter); /* once, before the loop (256 KB) */
        tfd = timerfd_create(CLOCK_MONOTONIC, TFD_CLOEXEC | TFD_NONBLOCK);
        if (!a.rt_jitter || tfd < 0) {
            fprintf(stderr, "agent %d: real-time mode: %s\n", id, strerror(errno));
            return 1;
        }
    }
    if (a.realtime && rt_prio > 0 && dtp_rt_priority(rt_prio, err, sizeof err) != 0) {
        fprintf(stderr, "agent %d: --rt-priority: %s; running without\n", id, err);
    }
    if (a.realtime && dtp_rt_prepare(err, sizeof err) != 0) {
        fprintf(stderr, "agent %d: real-time mode: %s; memory not locked\n", id, err);
    }
    int timer_armed = 0;

    a.state = ST_JOINING;
    a.cur_step = -1;
    double t0 = sil_now(), last_hello = 0;
    a.last_plant_msg = t0;
    a.last_progress = t0;
    int rc = 0;
    int wait_ms = (int)(retransmit * 1000 + 0.5);
    if (wait_ms < 1) {
        wait_ms = 1;
    }
    /* The lockstep's waits: only an agent waiting for its neighbours' FILTER
     * has something to do when nothing arrives (re-send its own every
     * retransmission period, a poll with a high-resolution timeout in
     * dtp_recv).  Waiting for the next SENSOR it has nothing to do but watch
     * the plant's silence, so it waits up to 100 ms (a tenth of the plant
     * timeout if shorter; not under DTP_RCVTIMEO_MIN_MS), which dtp_recv does
     * blocked in recvmmsg itself: one system call fewer per step than poll +
     * recvmmsg. */
    int idle_ms = (int)(plant_timeout * 100.0);
    idle_ms = idle_ms > 100 ? 100 : idle_ms < DTP_RCVTIMEO_MIN_MS ? DTP_RCVTIMEO_MIN_MS : idle_ms;
    while (!g_signal && !a.stop && !a.fatal) {
        double t = 0; /* now: each branch below sets it after its wait */
        if (a.state == ST_JOINING && (t = sil_now()) - last_hello >= 0.02) {
            send_hello(&a);
            last_hello = t;
        }
        int got;
        if (a.realtime) {
            if (!timer_armed && a.rt_have_sensor) {
                /* the periodic task starts with the first sensor sample */
                struct itimerspec its;
                long ns = (long)(dt * 1e9 + 0.5);
                its.it_interval.tv_sec = ns / 1000000000L;
                its.it_interval.tv_nsec = ns % 1000000000L;
                its.it_value = its.it_interval;
                timerfd_settime(tfd, 0, &its, NULL);
                timer_armed = 1;
                a.rt_last_tick = sil_now();
            }
            /* once the task runs, only its timer wakes the agent: what arrived
             * meanwhile waits in the inbox and is taken in at the tick (one
             * wakeup per period instead of one per message) */
            struct pollfd pfd[2] = {{tfd, POLLIN, 0}, {dtp_fd(&a.tp), POLLIN, 0}};
            int r = poll(pfd, timer_armed ? 1 : 2, 20);
            if (r < 0 && errno != EINTR) {
                fprintf(stderr, "agent %d: poll: %s\n", id, strerror(errno));
                rc = 1;
                break;
            }
            if (r > 0 && (pfd[0].revents & POLLIN)) {
                uint64_t exp = 0;
                if (read(tfd, &exp, sizeof exp) == (ssize_t)sizeof exp && exp > 0) {
                    double tick = sil_now();
                    dtp_count_missed(exp, &a.rt_missed, a.rt_missed_by_stretch);
                    if (a.rt_periods > 0) {
                        dtp_jitter_add(a.rt_jitter, fabs(tick - a.rt_last_tick - dt) * 1e6);
                    }
                    a.rt_last_tick = tick;
                    /* take in everything that arrived before this tick */
                    const char *ch;
                    const void *d;
                    size_t l;
                    while ((got = dtp_recv(&a.tp, 0, &ch, &d, &l)) > 0) {
                        dispatch(&a, ch, d, l);
                    }
                    rt_task(&a);
                }
            }
            if (r > 0 && !timer_armed && (pfd[1].revents & POLLIN)) {
                const char *ch;
                const void *d;
                size_t l;
                while ((got = dtp_recv(&a.tp, 0, &ch, &d, &l)) > 0) {
                    dispatch(&a, ch, d, l);
                }
            }
            t = sil_now();
        } else {
            const char *ch;
            const void *d;
            size_t l;
            int timeout = a.state == ST_JOINING ? 20 : a.state == ST_WAIT_NEIGHBORS ? wait_ms : idle_ms;
            got = dtp_recv(&a.tp, timeout, &ch, &d, &l);
            if (got < 0) {
                fprintf(stderr, "agent %d: receive error: %s\n", id, strerror(errno));
                rc = 1;
                break;
            }
            if (got > 0) {
                dispatch(&a, ch, d, l);
            }
            t = sil_now();
            if (a.state == ST_WAIT_NEIGHBORS && t - a.last_progress >= retransmit) {
                /* a neighbour's FILTER(k) is missing: re-send ours to it; it
                 * answers a repeat with its own (a finished agent keeps no timer) */
                send_filter_to(&a, missing_neighbors(&a, a.cur_step));
                a.last_progress = t;
            }
        }
        double limit = a.state == ST_JOINING ? join_timeout : plant_timeout;
        /* not after a signal: the wait it cut short judges no plant (an agent stopped with SIGSTOP
         * past its timeout and continued with SIGTERM said the plant was silent, and exited 3) */
        if (!g_signal && t - a.last_plant_msg > limit) {
            if (a.state == ST_JOINING) {
                fprintf(stderr, "agent %d: no message from the plant for %g s, before its first SENSOR (--join-timeout); "
                        "exiting\n", id, limit);
            } else {
                fprintf(stderr, "agent %d: no message from the plant for %g s (at step %lld); exiting\n",
                        id, limit, (long long)a.cur_step);
            }
            rc = 3;
            break;
        }
    }
    if (a.stop || (a.realtime && g_signal && a.state != ST_JOINING)) {
        /* the end of the run: statistics (real-time figures, rejections by reason) for the summary;
         * in real time also when stopped by a signal (an interrupted run: the plant, stopped by the
         * same signal, waits a little for them, so that what was measured so far is not lost) */
        rt_send_stats(&a);
    }
    if (a.fatal) {
        rc = a.fatal; /* 75, --exit-at-step: the only fatal end (a bad message is rejected and counted) */
    }
    if (a.rejected_total) {
        fprintf(stderr, "agent %d: rejected %u messages:", id, a.rejected_total);
        for (int k = 0; k < DAT_REJ_COUNT; ++k) {
            if (a.rejected[k]) {
                fprintf(stderr, " %s=%u", dat_reject_names[k], a.rejected[k]);
            }
        }
        fprintf(stderr, "\n");
    }
    dtp_close(&a.tp);
    if (tfd >= 0) {
        close(tfd);
    }
    free(a.rt_jitter);
    if (g_signal && !rc) {
        rc = 128 + (int)g_signal;
    }
    return rc;
}
