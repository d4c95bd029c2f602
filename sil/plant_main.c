/*
 * dat-plant - the SIL plant process: the agents' double-integrator physics,
 * their input signals and sensors, in deterministic lockstep with the agents.
 *
 * Transport: the per-recipient inboxes of sil/transport.h (docs/transport.md):
 * HELLO, COMMAND and RTSTATS arrive in the plant's inbox, SENSOR and EVENT go
 * to each agent's inbox; TRUTH and EVENT also go to the run bus (liblcm, for
 * the log).
 *
 * Step protocol (the plant's side):
 *   join:   wait for HELLO from every agent (each agent has bound its inbox by then)
 *   step k: publish SENSOR_<i>(k) to every agent; wait for COMMAND_<i>(k) of
 *           every agent; publish TRUTH(k) every truth_every steps; integrate
 *           over [t_k, t_k+dt) with u_i(k) held; k <- k+1.
 *   end:    TRUTH(N) of the final state, summary.json, EVENT "end".
 * Lossless: a missing command after the retransmit period makes the plant
 * re-send that agent's SENSOR(k) (agents answer repeats idempotently).  An
 * agent silent for --agent-timeout is named and the run fails (exit 3).
 *
 * Real-time mode (--realtime): the plant runs on wall time (timerfd at dt):
 * each period it applies the latest command of every agent over the past
 * period, integrates, and sends the new sensor samples; the agents run their
 * own clocks.  Their RTSTATS (missed periods, jitter) go into summary.json.
 */
#include <errno.h>
#include <getopt.h>
#include <lcm/lcm.h>
#include <math.h>
#include <signal.h>
#include <stdarg.h>
#include <stdint.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <poll.h>
#include <sys/prctl.h>
#include <sys/stat.h>
#include <sys/timerfd.h>
#include <unistd.h>

#include "dat/dat.h" /* dat_strerror: an agent's core error by name */
#include "dat_command_t.h"
#include "dat_event_t.h"
#include "dat_hello_t.h"
#include "dat_lcm_guard.h"
#include "dat_rtstats_t.h"
#include "dat_sensor_t.h"
#include "dat_truth_t.h"
#include "plant.h"
#include "scenario.h"
#include "sil_util.h"
#include "summary.h"
#include "transport.h"

static scenario_t g_scn;
static plant_agent_t g_agents[SCN_MAX_AGENTS];
static volatile sig_atomic_t g_signal;

/* message kinds for fault injection tags */
enum { KIND_SENSOR = 1 };

/* Why the plant rejected a message (summary.json rejected_by_plant_reason). */
enum { PR_DECODE, PR_RUN, PR_AGENT, PR_DIM, PR_STEP, PR_NONFINITE, PR_HELLO, PR_COUNT };

typedef struct {
    dtp_t tp;        /* inbox: HELLO, COMMAND, RTSTATS in; SENSOR, EVENT out */
    int port_base;
    lcm_t *bus;      /* run bus: TRUTH and EVENT out (what the run log must never lose) */
    int run;
    char prefix[96];
    size_t prefix_len;
    int sensor_attempt[SCN_MAX_AGENTS];
    /* real-time mode */
    int realtime;
    char policy[32];                   /* the plant's scheduling policy as applied ("SCHED_FIFO 10", "SCHED_OTHER") */
    int memory_locked;                 /* mlockall succeeded */
    int64_t cmd_step[SCN_MAX_AGENTS];  /* step of the latest command applied */
    long silence_clock;                /* periods of the run, one wakeup counting at most a quarter of the agent timeout */
    long cmd_tick[SCN_MAX_AGENTS];     /* silence_clock when its latest command (any step) came */
    long late_commands;                /* periods integrated with an agent's command older than the last sensor step */
    long plant_missed, plant_periods;
    double sum_resid_max, sum_resid_sq;  /* |sum_i u_i - sum_i a_i^r| per step and component */
    long sum_resid_n;
    int have_stats[SCN_MAX_AGENTS];
    int num_stats;
    dat_rtstats_t stats[SCN_MAX_AGENTS];
    char rt_warning[400];              /* why the run did not keep real time ("" if it did) */
    plant_t pl;
    int joined[SCN_MAX_AGENTS];
    int num_joined;
    char arith[16];
    int have_cmd[SCN_MAX_AGENTS];
    int waiting[SCN_MAX_AGENTS];  /* said "waiting for neighbours" this step */
    int num_cmd;
    int saturations[SCN_MAX_AGENTS];
    int agent_rejected[SCN_MAX_AGENTS];
    long rejected;         /* commands/hellos the plant rejected */
    long rejected_why[PR_COUNT]; /* the same by reason */
    long retransmits;      /* SENSOR messages sent again */
    double slowest_s;      /* lockstep: the longest step, wall s from its SENSORs out to its last COMMAND in
                            * (or to the agent timeout that stopped the run) */
    long slowest_step;     /* its k (-1: none completed or timed out yet) */
    double agent_timeout;  /* s: what a step may take (--agent-timeout) */
    int agent_error;       /* agent id that reported a core error, or -1 */
    int agent_status;
    int64_t agent_error_step; /* the step of its COMMAND (in real time it can be before the plant's step) */
    int sensor_bad;        /* first agent whose sensor data are not finite, or -1 */
    long nonfinite_cmd_step[SCN_MAX_AGENTS]; /* step of its last non-finite COMMAND (-1: none) */
    char error[320];       /* why the run stopped, for summary.json ("" if it did not) */
    /* the run stopped for silent agents (summary.json "silent", which dat-sil reads to
     * name each with its pid and state): which, before the join or after, the bound */
    int silent_known, silent_at_join;
    double silent_timeout;
    int silent[SCN_MAX_AGENTS];
} plant_ctx_t;

static void on_signal(int sig) { g_signal = sig; }

#define STATS_ON_SIGNAL_S 0.3 /* how long an interrupted run waits for the agents' statistics */

static const char *const plant_reject_names[PR_COUNT] = {"decode", "run", "agent", "dim", "step", "nonfinite", "hello"};
/* The agents' reasons, in the order of dat_rtstats_t.rejected (= dat_reject_names of
 * firmware/port/posix/dat_port_posix.c; tests/integration/test_validation.py checks them). */
#define AGENT_REJ_COUNT 7
static const char *const agent_reject_names[AGENT_REJ_COUNT] = {"decode", "run", "agent", "neighbor", "dim", "step",
                                                                "nonfinite"};

static void plant_reject(plant_ctx_t *c, int why)
{
    c->rejected++;
    c->rejected_why[why]++;
}

static void on_hello(plant_ctx_t *c, const void *data, size_t size)
{
    dat_hello_t h;
    /* shape first: leaks and an unterminated arith otherwise (dat_lcm_guard.h) */
    if (!dat_lcm_hello_ok(data, size, SCN_MAX_DEGREE) || dat_hello_t_decode(data, 0, (int)size, &h) < 0) {
        plant_reject(c, PR_DECODE);
        return;
    }
    int ok = h.run == c->run && h.agent >= 0 && h.agent < g_scn.n && h.algorithm == g_scn.algorithm &&
             h.dim == g_scn.p && h.num_neighbors == g_scn.degree[h.agent];
    for (int j = 0; ok && j < h.num_neighbors; ++j) {
        ok = h.neighbor[j] == g_scn.neighbors[h.agent][j];
    }
    if (!ok) {
        plant_reject(c, h.run != c->run ? PR_RUN : PR_HELLO); /* another run, or not this scenario's agent */
    } else if (!c->joined[h.agent]) {
        c->joined[h.agent] = 1;
        c->num_joined++;
        snprintf(c->arith, sizeof c->arith, "%s", h.arith);
    }
    dat_hello_t_decode_cleanup(&h);
}

/* Agent i reported core error status in its COMMAND of step k: of the
 * step's errors the lowest agent id is named, as dat-batch names the first in
 * agent order, not whichever arrived first. In real time one tick can bring
 * errors of different steps: the earliest step's is named (then the lowest
 * id), with its own step. */
static void note_agent_error(plant_ctx_t *c, int i, int32_t status, int64_t k)
{
    if (c->agent_error < 0 || k < c->agent_error_step || (k == c->agent_error_step && i < c->agent_error)) {
        c->agent_error = i;
        c->agent_status = status;
        c->agent_error_step = k;
    }
}

static void on_command(plant_ctx_t *c, const void *data, size_t size)
{
    dat_command_t m;
    int used = dat_command_t_decode(data, 0, (int)size, &m);
    if (used < 0 || used != (int)size) {
        if (used >= 0) {
            dat_command_t_decode_cleanup(&m);
        }
        plant_reject(c, PR_DECODE);
        return;
    }
    int i = m.agent;
    if (m.run != c->run || i < 0 || i >= g_scn.n || m.dim != g_scn.p) {
        plant_reject(c, m.run != c->run ? PR_RUN : m.dim != g_scn.p && i >= 0 && i < g_scn.n ? PR_DIM : PR_AGENT);
        return;
    }
    if (c->realtime) {
        /* the latest command of each agent, whatever its step */
        int finite = 1;
        for (int d = 0; d < 3; ++d) {
            finite = finite && isfinite(m.u[d]) && isfinite(m.w[d]);
        }
        if (m.status != 0 || !finite || m.step > c->pl.step) {
            if (m.status < 0) {
                note_agent_error(c, i, m.status, m.step);
            } else {
                plant_reject(c, !finite ? PR_NONFINITE : PR_STEP);
            }
            return;
        }
        c->cmd_tick[i] = c->silence_clock; /* alive, if late */
        if (m.step < c->cmd_step[i]) {
            return; /* older than the one we hold */
        }
        c->cmd_step[i] = m.step;
        for (int d = 0; d < SCN_MAX_DIM; ++d) {
            g_agents[i].u[d] = d < g_scn.p ? m.u[d] : 0;
            g_agents[i].w[d] = d < g_scn.p ? m.w[d] : 0;
        }
        c->saturations[i] = m.saturations;
        c->agent_rejected[i] = m.rejected;
        return;
    }
    if (m.step < c->pl.step) {
        return; /* an idempotent repeat of a finished step */
    }
    if (m.step > c->pl.step) {
        plant_reject(c, PR_STEP); /* from the future */
        return;
    }
    if (m.status == 1) {
        c->waiting[i] = 1; /* alive, waiting for its neighbours' FILTER */
        return;
    }
    if (m.status != 0) {
        /* a core error: the agent's answer of this step (lockstep_step waits
         * for every agent's answer, then the lowest id is named) */
        note_agent_error(c, i, m.status, m.step);
        if (!c->have_cmd[i]) {
            c->have_cmd[i] = 1;
            c->num_cmd++;
        }
        return;
    }
    for (int d = 0; d < 3; ++d) {
        if (!isfinite(m.u[d]) || !isfinite(m.w[d])) {
            plant_reject(c, PR_NONFINITE);
            c->nonfinite_cmd_step[i] = m.step; /* named if no finite one comes (lockstep_step) */
            return;
        }
    }
    if (c->have_cmd[i]) {
        return; /* duplicate */
    }
    for (int d = 0; d < SCN_MAX_DIM; ++d) {
        g_agents[i].u[d] = d < g_scn.p ? m.u[d] : 0;
        g_agents[i].w[d] = d < g_scn.p ? m.w[d] : 0;
    }
    c->saturations[i] = m.saturations;
    c->agent_rejected[i] = m.rejected;
    c->have_cmd[i] = 1;
    c->num_cmd++;
}

static void publish_event(plant_ctx_t *c, const char *kind, const char *reason)
{
    char ch[160];
    snprintf(ch, sizeof ch, "%sEVENT", c->prefix);
    dat_event_t ev = {.run = c->run, .step = c->pl.step, .kind = (char *)kind, .reason = (char *)reason};
    dat_event_t_publish(c->bus, ch, &ev); /* for the log */
    unsigned char buf[1024];
    int len = dat_event_t_encoded_size(&ev);
    if (len > (int)sizeof buf || dat_event_t_encode(buf, 0, (int)sizeof buf, &ev) < 0) {
        return;
    }
    /* a few copies to every agent's inbox: the event is what lets agents stop at once */
    for (int k = 0; k < 3; ++k) {
        for (int i = 0; i < g_scn.n; ++i) {
            dtp_queue(&c->tp, DTP_PORT_AGENT(c->port_base, i), ch, buf, (size_t)len, NULL);
        }
    }
    dtp_flush(&c->tp);
}

static void on_rtstats(plant_ctx_t *c, const void *data, size_t size)
{
    dat_rtstats_t m;
    int used = dat_rtstats_t_decode(data, 0, (int)size, &m);
    if (used < 0 || used != (int)size || m.run != c->run || m.agent < 0 || m.agent >= g_scn.n) {
        plant_reject(c, used < 0 || used != (int)size ? PR_DECODE : m.run != c->run ? PR_RUN : PR_AGENT);
        return;
    }
    if (!c->have_stats[m.agent]) {
        c->have_stats[m.agent] = 1;
        c->stats[m.agent] = m;
        c->num_stats++;
    }
}

/* one message from the inbox, by channel */
static void dispatch(plant_ctx_t *c, const char *channel, const void *data, size_t size)
{
    if (strncmp(channel, c->prefix, c->prefix_len) != 0) {
        plant_reject(c, PR_RUN); /* another run's (or nobody's) message */
        return;
    }
    const char *rest = channel + c->prefix_len;
    if (strncmp(rest, "COMMAND_", 8) == 0) {
        on_command(c, data, size);
    } else if (strcmp(rest, "HELLO") == 0) {
        on_hello(c, data, size);
    } else if (strncmp(rest, "RTSTATS_", 8) == 0) {
        on_rtstats(c, data, size);
    } else {
        plant_reject(c, PR_DECODE); /* not a channel the plant reads */
    }
}

/* receives for up to timeout_ms (then whatever else is already there);
 * returns -1 on a socket error */
static int pump(plant_ctx_t *c, int timeout_ms)
{
    const char *ch;
    const void *d;
    size_t l;
    int r = dtp_recv(&c->tp, timeout_ms, &ch, &d, &l);
    while (r > 0) {
        dispatch(c, ch, d, l);
        r = dtp_recv(&c->tp, 0, &ch, &d, &l);
    }
    return r;
}

static void publish_sensor(plant_ctx_t *c, int i)
{
    static double rel[SCN_MAX_DEGREE][SCN_MAX_DIM];
    static double *rel_rows[SCN_MAX_DEGREE];
    dat_sensor_t m;
    memset(&m, 0, sizeof m);
    int32_t nb[SCN_MAX_DEGREE];
    plant_sensors(&c->pl, i, rel, m.pos, m.vel, m.r, m.vr, m.ar);
    /* data that every agent would reject (dat_port_sensors_from_msg): not sent,
     * the run stops naming the agent (as dat-batch does), instead of the agent
     * staying silent until the agent timeout */
    int finite = isfinite(c->pl.t);
    for (int d = 0; d < 3; ++d) {
        finite &= isfinite(m.pos[d]) & isfinite(m.vel[d]) & isfinite(m.r[d]) & isfinite(m.vr[d]) & isfinite(m.ar[d]);
        for (int j = 0; j < g_scn.degree[i]; ++j) {
            finite &= isfinite(rel[j][d]);
        }
    }
    if (!finite) {
        if (c->sensor_bad < 0) {
            c->sensor_bad = i;
        }
        return;
    }
    for (int j = 0; j < g_scn.degree[i]; ++j) {
        nb[j] = g_scn.neighbors[i][j];
        rel_rows[j] = rel[j];
    }
    m.run = c->run;
    m.step = c->pl.step;
    m.t = c->pl.t;
    m.agent = i;
    m.dim = (int8_t)g_scn.p;
    m.num_neighbors = (int8_t)g_scn.degree[i];
    m.neighbor = nb;
    m.rel_pos = rel_rows;
    /* the channel names, formatted once (the plant's serial work per step) */
    static char ch_sensor[SCN_MAX_AGENTS][128];
    char *ch = ch_sensor[i];
    if (!ch[0]) {
        snprintf(ch, sizeof ch_sensor[i], "%sSENSOR_%d", c->prefix, i);
    }
    unsigned char buf[2048];
    int len = dat_sensor_t_encoded_size(&m);
    if (len <= (int)sizeof buf && dat_sensor_t_encode(buf, 0, (int)sizeof buf, &m) >= 0) {
        dtp_tag_t tag = {KIND_SENSOR, m.step, i, c->sensor_attempt[i]++};
        dtp_queue(&c->tp, DTP_PORT_AGENT(c->port_base, i), ch, buf, (size_t)len, &tag);
    }
}

static void publish_truth(plant_ctx_t *c, int final)
{
    static double *rows[6][SCN_MAX_AGENTS];
    static double zero[SCN_MAX_AGENTS][SCN_MAX_DIM];
    for (int i = 0; i < g_scn.n; ++i) {
        rows[0][i] = g_agents[i].x;
        rows[1][i] = g_agents[i].v;
        rows[2][i] = g_agents[i].r;
        rows[3][i] = g_agents[i].vr;
        rows[4][i] = final ? zero[i] : g_agents[i].u;
        rows[5][i] = final ? zero[i] : g_agents[i].w;
    }
    dat_truth_t m = {
        .run = c->run, .step = c->pl.step, .t = c->pl.t, .n = g_scn.n, .dim = (int8_t)g_scn.p,
        .x = rows[0], .v = rows[1], .r = rows[2], .vr = rows[3], .u = rows[4], .w = rows[5],
    };
    char ch[160];
    snprintf(ch, sizeof ch, "%sTRUTH", c->prefix);
    dat_truth_t_publish(c->bus, ch, &m);
}

/* {"1": .., "2-4": .., ...}: missed periods by stretch length (dtp_stretch_bin) */
static void write_stretches(FILE *f, const int64_t by_stretch[DTP_STRETCH_BINS])
{
    fputc('{', f);
    for (int k = 0; k < DTP_STRETCH_BINS; ++k) {
        fprintf(f, "%s\"%s\": %lld", k ? ", " : "", dtp_stretch_names[k], (long long)by_stretch[k]);
    }
    fputc('}', f);
}

/* A real-time run that did not keep real time (the plant or the agents missed
 * more than RT_MISSED_WARN of their periods) is a run whose figures are not
 * those of the loop at dt: c->rt_warning says so (stderr and summary.json
 * realtime.warning), with the late share too. Late commands alone do not warn:
 * free-running agents' timers are not in phase with the plant's, so at normal
 * priority 5-13 % of the agent-periods can be late in a run that missed under
 * 1 % (and an agent that went silent makes all of its periods late). */
#define RT_MISSED_WARN 0.05
static void realtime_check(plant_ctx_t *c)
{
    const long steps = c->plant_periods + c->plant_missed;
    long long ap = 0, am = 0;
    for (int i = 0; i < g_scn.n; ++i) {
        if (c->have_stats[i]) {
            ap += c->stats[i].periods;
            am += c->stats[i].missed;
        }
    }
    const double plant_rate = steps > 0 ? (double)c->plant_missed / (double)steps : 0;
    const double agent_rate = ap + am > 0 ? (double)am / (double)(ap + am) : 0;
    const double late_rate = steps > 0 ? (double)c->late_commands / ((double)steps * g_scn.n) : 0;
    c->rt_warning[0] = '\0';
    if (plant_rate > RT_MISSED_WARN || agent_rate > RT_MISSED_WARN) {
        snprintf(c->rt_warning, sizeof c->rt_warning,
                 "the run did not keep real time at dt = %g s: the plant missed %.1f %% of its periods, the agents "
                 "%.1f %% of theirs, and %.1f %% of the agent-periods were integrated with an older step's command "
                 "(missing over %.0f %% is this warning); its figures are not those of the loop at that period",
                 g_scn.dt, 100 * plant_rate, 100 * agent_rate, 100 * late_rate, 100 * RT_MISSED_WARN);
    }
}

static int write_summary(plant_ctx_t *c, const char *out_dir, double wall, const char *status)
{
    char path[1100];
    snprintf(path, sizeof path, "%s/summary.json", out_dir);
    char tmp[1110];
    snprintf(tmp, sizeof tmp, "%s.tmp", path);
    FILE *f = fopen(tmp, "w");
    if (!f) {
        fprintf(stderr, "plant: cannot write %s: %s\n", tmp, strerror(errno));
        return -1;
    }
    long total_rej = c->rejected;
    for (int i = 0; i < g_scn.n; ++i) {
        total_rej += c->agent_rejected[i];
    }
    sil_summary_common(f, &g_scn, &c->pl, c->run, status, c->realtime ? "realtime" : "lockstep", c->arith, wall,
                       -1.0, c->saturations);
    fprintf(f, ",\n  \"truth_every\": %d", g_scn.truth_every); /* the TRUTH stride in the log (dat-export) */
    fprintf(f, ",\n  \"rejected\": %ld,\n  \"rejected_by_plant\": %ld,\n  \"rejected_per_agent\": [", total_rej, c->rejected);
    for (int i = 0; i < g_scn.n; ++i) {
        fprintf(f, "%s%d", i ? ", " : "", c->agent_rejected[i]);
    }
    fputs("],\n  \"rejected_by_plant_reason\": {", f);
    for (int k = 0; k < PR_COUNT; ++k) {
        fprintf(f, "%s\"%s\": %ld", k ? ", " : "", plant_reject_names[k], c->rejected_why[k]);
    }
    /* each agent's own count by reason, from its end-of-run statistics (null if none came) */
    fputs("},\n  \"rejected_by_reason_per_agent\": [", f);
    for (int i = 0; i < g_scn.n; ++i) {
        fputs(i ? ", " : "", f);
        if (!c->have_stats[i]) {
            fputs("null", f);
            continue;
        }
        fputc('{', f);
        for (int k = 0; k < AGENT_REJ_COUNT; ++k) {
            fprintf(f, "%s\"%s\": %d", k ? ", " : "", agent_reject_names[k], c->stats[i].rejected[k]);
        }
        fputc('}', f);
    }
    fprintf(f, "],\n  \"retransmits\": %ld,\n", c->retransmits);
    if (!c->realtime) {
        /* how near the run came to the agent timeout (a step over it stops the run) */
        if (c->slowest_step >= 0) {
            fprintf(f, "  \"slowest_step\": {\"step\": %ld, \"wall_s\": %.6f, \"agent_timeout_s\": %.6g},\n",
                    c->slowest_step, c->slowest_s, c->agent_timeout);
        } else {
            fprintf(f, "  \"slowest_step\": null,\n");
        }
    }
    fprintf(f, "  \"transport\": {\"kind\": \"dtp inboxes (LCM udpm wire format)\", \"port_base\": %d, "
               "\"plant_sent\": %ld, \"plant_received\": %ld, \"plant_bad_packets\": %ld, "
               "\"plant_injected_drops\": %ld, \"plant_injected_dups\": %ld, \"plant_injected_reorders\": %ld, "
               "\"plant_injected_delays\": %ld}",
            c->port_base, c->tp.sent, c->tp.received, c->tp.bad, c->tp.dropped, c->tp.duplicated,
            c->tp.reordered, c->tp.delayed);
    if (c->realtime) {
        long periods = 0, missed = 0;
        int64_t by_stretch[DTP_STRETCH_BINS] = {0};
        double worst_p99 = 0, worst_max = 0;
        /* policy: null for a run that never started (a join timeout, a signal
         * during the join), whose plant applied no policy */
        fputs(",\n  \"realtime\": {\n    \"policy\": ", f);
        if (c->policy[0]) {
            sil_json_string(f, c->policy);
        } else {
            fputs("null", f);
        }
        fprintf(f, ",\n    \"memory_locked\": %s,\n"
                   "    \"plant_periods\": %ld,\n    \"plant_missed\": %ld,\n"
                   "    \"late_commands\": %ld,\n    \"sum_u_minus_sum_ar\": ",
                c->memory_locked ? "true" : "false", c->plant_periods, c->plant_missed, c->late_commands);
        if (g_scn.algorithm == 1 && c->sum_resid_n > 0) {
            /* Algorithm 1's sum property (Theorem 3.3): Algorithm 2's control law has none, null */
            fputs("{\"max\": ", f);
            sil_json_double(f, c->sum_resid_max);
            fputs(", \"rms\": ", f);
            sil_json_double(f, sqrt(c->sum_resid_sq / (double)(c->sum_resid_n * g_scn.p)));
            fputc('}', f);
        } else {
            fputs("null", f);
        }
        fputs(",\n    \"warning\": ", f);
        if (c->rt_warning[0]) {
            sil_json_string(f, c->rt_warning);
        } else {
            fputs("null", f);
        }
        fprintf(f, ",\n    \"agents_reporting\": %d,\n    \"agents\": [", c->num_stats);
        for (int i = 0; i < g_scn.n; ++i) {
            const dat_rtstats_t *m = &c->stats[i];
            if (!c->have_stats[i]) {
                fprintf(f, "%s\n      null", i ? "," : "");
                continue;
            }
            periods += m->periods;
            missed += m->missed;
            worst_p99 = m->jitter_p99_us > worst_p99 ? m->jitter_p99_us : worst_p99;
            worst_max = m->jitter_max_us > worst_max ? m->jitter_max_us : worst_max;
            fprintf(f, "%s\n      {\"agent\": %d, \"periods\": %lld, \"missed\": %lld, \"missed_rate\": ",
                    i ? "," : "", i, (long long)m->periods, (long long)m->missed);
            sil_json_double(f, m->periods + m->missed > 0 ? (double)m->missed / (double)(m->periods + m->missed) : 0);
            fprintf(f, ", \"no_new_sensor\": %lld, \"stale_filter\": %lld, \"jitter_us\": {\"p50\": ",
                    (long long)m->no_sensor, (long long)m->stale_filter);
            sil_json_double(f, m->jitter_p50_us);
            fputs(", \"p99\": ", f);
            sil_json_double(f, m->jitter_p99_us);
            fputs(", \"max\": ", f);
            sil_json_double(f, m->jitter_max_us);
            fputs("}, \"missed_by_stretch\": ", f);
            write_stretches(f, m->missed_by_stretch);
            fputc('}', f);
            for (int k = 0; k < DTP_STRETCH_BINS; ++k) {
                by_stretch[k] += m->missed_by_stretch[k];
            }
        }
        /* over the agents reporting; null if none did (not a perfect 0) */
        fputs("\n    ],\n    \"missed_rate\": ", f);
        if (c->num_stats == 0) {
            fputs("null,\n    \"missed_by_stretch\": null,\n    \"worst_jitter_p99_us\": null,\n"
                  "    \"worst_jitter_max_us\": null\n  }", f);
        } else {
            sil_json_double(f, periods + missed > 0 ? (double)missed / (double)(periods + missed) : 0);
            fputs(",\n    \"missed_by_stretch\": ", f);
            write_stretches(f, by_stretch);
            fputs(",\n    \"worst_jitter_p99_us\": ", f);
            sil_json_double(f, worst_p99);
            fputs(",\n    \"worst_jitter_max_us\": ", f);
            sil_json_double(f, worst_max);
            fputs("\n  }", f);
        }
    }
    if (c->silent_known) {
        /* the agents the plant found silent (status "agent silent"), machine-readable:
         * dat-sil names each with its pid and process state (the format is fixed: it
         * parses it) */
        fputs(",\n  \"silent\": {\"agents\": [", f);
        for (int i = 0, first = 1; i < g_scn.n; ++i) {
            if (c->silent[i]) {
                fprintf(f, "%s%d", first ? "" : ", ", i);
                first = 0;
            }
        }
        fprintf(f, "], \"at_join\": %s, \"timeout_s\": ", c->silent_at_join ? "true" : "false");
        sil_json_double(f, c->silent_timeout);
        fputc('}', f);
    }
    if (c->error[0]) { /* why the run stopped (as dat-batch's "error") */
        fputs(",\n  \"error\": ", f);
        sil_json_string(f, c->error);
    }
    fputs("\n}\n", f);
    if (fclose(f) != 0 || rename(tmp, path) != 0) {
        fprintf(stderr, "plant: cannot write %s: %s\n", path, strerror(errno));
        unlink(tmp); /* no half-written summary left behind */
        return -1;
    }
    return 0;
}

static void progress(const plant_ctx_t *c, double t0, double now, int tty, int final)
{
    double sim = c->pl.t, total = g_scn.duration, wall = now - t0;
    double rtf = wall > 0 ? sim / wall : 0;
    if (tty) {
        int width = 30, fill = (int)(width * sim / total + 0.5);
        fprintf(stderr, "\r[%.*s%*s] t = %6.2f / %.2f s  rtf %.2f", fill,
                "##############################", width - fill, "", sim, total, rtf);
        if (final) {
            fputc('\n', stderr);
        }
    } else {
        fprintf(stderr, "progress: t = %.2f / %.2f s, rtf %.2f\n", sim, total, rtf);
    }
}


/* The run stops: why goes to c->error (summary.json's "error") and, as
 * "plant: <why>", to stderr; *status = st.  Returns the plant's exit code 3. */
static int plant_stop(plant_ctx_t *c, const char **status, const char *st, const char *fmt, ...)
    __attribute__((format(printf, 4, 5)));
static int plant_stop(plant_ctx_t *c, const char **status, const char *st, const char *fmt, ...)
{
    va_list ap;
    va_start(ap, fmt);
    vsnprintf(c->error, sizeof c->error, fmt, ap);
    va_end(ap);
    fprintf(stderr, "plant: %s\n", c->error);
    *status = st;
    return 3;
}

/* The agents with heard[i] == 0 are the silent ones (summary.json "silent"), found
 * after timeout s, before the join (at_join) or during the run. */
static void note_silent(plant_ctx_t *c, const int *heard, int at_join, double timeout)
{
    c->silent_known = 1;
    c->silent_at_join = at_join;
    c->silent_timeout = timeout;
    for (int i = 0; i < g_scn.n; ++i) {
        c->silent[i] = !heard[i];
    }
}

/* Whether an agent that may still send its end-of-run statistics has not: one
 * named silent (stopped, hung: it sent nothing for the agent timeout) is not
 * waited for, so a run failed for it ends without the 2 s wait. */
static int stats_outstanding(const plant_ctx_t *c)
{
    for (int i = 0; i < g_scn.n; ++i) {
        if (!c->have_stats[i] && !(c->silent_known && c->silent[i])) {
            return 1;
        }
    }
    return 0;
}

/* An agent reported a core error in its COMMAND (c->agent_error). */
static int agent_error_stop(plant_ctx_t *c, const char **status)
{
    /* dat-batch's words for the same error (sil/batch_main.c agent_error) */
    return plant_stop(c, status, "agent error", "agent %d: step %lld (t = %.3f s): core error: %s", c->agent_error,
                      (long long)c->agent_error_step, (double)c->agent_error_step * g_scn.dt,
                      dat_strerror((dat_err_t)c->agent_status));
}

/* Step k's sensor samples to every agent, sent at once.  If some agent's
 * data were not finite (not sent, publish_sensor), the run stops naming it,
 * with dat-batch's words for the same case.  Returns 0, or the exit code. */
static int publish_sensors(plant_ctx_t *c, const char **status)
{
    dtp_set_step(&c->tp, c->pl.step);
    for (int i = 0; i < g_scn.n; ++i) {
        publish_sensor(c, i);
    }
    dtp_flush(&c->tp);
    if (c->sensor_bad < 0) {
        return 0;
    }
    return plant_stop(c, status, "agent error",
                      "agent %d: step %ld (t = %.3f s): sensor data rejected (nonfinite): the plant's state or the "
                      "scenario's inputs are NaN or Inf", c->sensor_bad, c->pl.step, c->pl.t);
}

/* Lockstep: one step k.  Returns 0, or an exit code with *status set. */
static int lockstep_step(plant_ctx_t *c, double agent_timeout, double retransmit, const char **status)
{
    memset(c->have_cmd, 0, sizeof(int) * (size_t)g_scn.n);
    memset(c->waiting, 0, sizeof(int) * (size_t)g_scn.n);
    memset(c->sensor_attempt, 0, sizeof(int) * (size_t)g_scn.n);
    c->num_cmd = 0;
    if (publish_sensors(c, status)) {
        return 3;
    }
    double ts = sil_now(), last_tx = ts;
    int wait_ms = (int)(retransmit * 1000 + 0.5);
    if (wait_ms < 1) {
        wait_ms = 1;
    }
    while (c->num_cmd < g_scn.n && !g_signal) {
        if (c->agent_error >= 0) {
            /* a core error: the step ends once every agent has answered or
             * says it waits for a neighbour (one that stopped at the error) */
            int all = 1;
            for (int i = 0; i < g_scn.n && all; ++i) {
                all = c->have_cmd[i] || c->waiting[i];
            }
            if (all) {
                break;
            }
        }
        if (pump(c, wait_ms) < 0) {
            fprintf(stderr, "plant: receive error: %s\n", strerror(errno));
            *status = "transport error";
            return 1;
        }
        /* the time first, then the signal: a stop between the two is seen by the check */
        double t = sil_now();
        if (c->num_cmd >= g_scn.n || g_signal) {
            /* a signal: the run is interrupted, and the wait it cut short judges no agent (a
             * plant stopped with SIGSTOP mid-step and continued with dat-sil's SIGTERM took the
             * seconds it was stopped for the agents' silence, and said "agent silent") */
            break;
        }
        if (t - last_tx >= retransmit) {
            for (int i = 0; i < g_scn.n; ++i) {
                if (!c->have_cmd[i]) {
                    publish_sensor(c, i);
                    c->retransmits++;
                }
            }
            dtp_flush(&c->tp);
            last_tx = t;
        }
        if (t - ts > agent_timeout) {
            if (c->agent_error >= 0) {
                break; /* the error is named (the caller), not the silence it caused */
            }
            /* the step that stops the run is the slowest (wall_s > agent_timeout_s): the summary says
             * so, not the slowest step that completed */
            c->slowest_s = t - ts;
            c->slowest_step = c->pl.step;
            /* an agent whose only commands of this step were non-finite is
             * not silent: it is named for that (as dat-batch does) */
            for (int i = 0; i < g_scn.n; ++i) {
                if (!c->have_cmd[i] && c->nonfinite_cmd_step[i] == c->pl.step) {
                    return plant_stop(c, status, "agent error",
                                      "agent %d: step %ld (t = %.3f s): non-finite command (the plant rejects it)", i,
                                      c->pl.step, c->pl.t);
                }
            }
            /* name the silent ones: neither a command nor a "waiting" reply */
            static int heard[SCN_MAX_AGENTS];
            for (int i = 0; i < g_scn.n; ++i) {
                heard[i] = c->have_cmd[i] || c->waiting[i];
            }
            char miss[256], wait[256];
            sil_name_missing(miss, sizeof miss, heard, g_scn.n);
            note_silent(c, heard, 0, agent_timeout); /* none if every missing one is waiting for neighbours */
            for (int i = 0; i < g_scn.n; ++i) {
                heard[i] = !c->waiting[i];
            }
            sil_name_missing(wait, sizeof wait, heard, g_scn.n);
            if (miss[0]) {
                return plant_stop(c, status, "agent silent",
                                  "step %ld (t = %.3f s): no command from agent(s) %s within %g s%s%s%s", c->pl.step,
                                  c->pl.t, miss, agent_timeout, wait[0] ? " (agent(s) " : "", wait,
                                  wait[0] ? " are alive, waiting for neighbours)" : "");
            }
            return plant_stop(c, status, "agent silent",
                              "step %ld (t = %.3f s): agent(s) %s still wait for neighbours after %g s", c->pl.step,
                              c->pl.t, wait, agent_timeout);
        }
    }
    if (c->num_cmd >= g_scn.n) {
        const double took = sil_now() - ts;
        if (c->slowest_step < 0 || took > c->slowest_s) {
            c->slowest_s = took;
            c->slowest_step = c->pl.step;
        }
    }
    return 0;
}

/* Real-time mode: the plant on wall time.  Each period: the latest command
 * of every agent is held over the period that starts now (u = 0 until an
 * agent's first command), the state advances, and the new sensor samples
 * go out; the agents compute on their own clocks. */
static int realtime_run(plant_ctx_t *c, int tfd, double t0, double agent_timeout, double progress_period, int tty,
                        const char **status)
{
    double last_progress = t0;
    /* silence is counted in periods the plant ran, not in wall time: after a
     * stall of the plant (or of the whole machine) it runs again before the
     * agents' commands of the stall can be in, and no agent is to blame. A
     * wakeup that integrates several periods counts them, up to a quarter of
     * the agent timeout: a plant that keeps up only with several periods per
     * wakeup (n = 100 on 2 cores) still counts wall time, and no single stall
     * makes an agent silent. */
    const long silent_ticks = (long)ceil(agent_timeout / g_scn.dt - 1e-9);
    const uint64_t stall_cap = silent_ticks / 4 > 1 ? (uint64_t)(silent_ticks / 4) : 1;
    c->silence_clock = 0;
    for (int i = 0; i < g_scn.n; ++i) {
        c->cmd_tick[i] = 0; /* the agents have joined: each has agent_timeout for its first command */
    }
    plant_measure(&c->pl);
    if (publish_sensors(c, status)) {
        return 3;
    }
    for (;;) {
        uint64_t exp = 0;
        while (exp == 0 && !g_signal) {
            /* only the clock wakes the plant; commands wait in the inbox */
            struct pollfd pfd[1] = {{tfd, POLLIN, 0}};
            if (poll(pfd, 1, 100) < 0 && errno != EINTR) {
                *status = "poll error";
                return 1;
            }
            if ((pfd[0].revents & POLLIN) && read(tfd, &exp, sizeof exp) != (ssize_t)sizeof exp) {
                exp = 0;
            }
        }
        if (g_signal) {
            *status = "interrupted";
            return 130;
        }
        /* expirations beyond the run's last period (a stall at its end) are
         * not periods of the run: neither integrated nor counted as missed */
        const uint64_t left = (uint64_t)(g_scn.steps - c->pl.step);
        if (exp > left) {
            exp = left;
        }
        c->silence_clock += (long)(exp < stall_cap ? exp : stall_cap);
        if (pump(c, 0) < 0) {
            *status = "transport error";
            return 1;
        }
        if (c->agent_error >= 0) {
            return agent_error_stop(c, status);
        }
        /* an agent that sends no command for the agent timeout (in ticks of the
         * plant) is silent (stopped, hung): named, as in lockstep, instead of its
         * last command held to the end */
        static int heard[SCN_MAX_AGENTS];
        int silent = 0;
        for (int i = 0; i < g_scn.n; ++i) {
            heard[i] = c->silence_clock - c->cmd_tick[i] <= silent_ticks;
            silent += !heard[i];
        }
        if (silent) {
            char miss[256];
            sil_name_missing(miss, sizeof miss, heard, g_scn.n);
            note_silent(c, heard, 0, agent_timeout);
            return plant_stop(c, status, "agent silent", "step %ld (t = %.3f s): no command from agent(s) %s for %g s",
                              c->pl.step, c->pl.t, miss, agent_timeout);
        }
        /* counted once it is integrated (a tick that stops the run is not: plant_periods +
         * plant_missed = the steps integrated) */
        c->plant_missed += (long)(exp - 1);
        c->plant_periods++;
        /* wall time: every period that has elapsed is integrated (missed ones
         * with the commands held), the sensors go out once, for the last */
        for (uint64_t e = 0; e < exp; ++e) {
            double su[SCN_MAX_DIM] = {0};
            for (int i = 0; i < g_scn.n; ++i) {
                c->late_commands += c->cmd_step[i] < c->pl.step; /* none for the last sensor sample yet */
                for (int d = 0; d < g_scn.p; ++d) {
                    su[d] += g_agents[i].u[d] - g_agents[i].ar[d];
                }
            }
            /* Algorithm 1's sum property: sum_i u_i = sum_i a_i^r at every step */
            for (int d = 0; d < g_scn.p; ++d) {
                double r = fabs(su[d]);
                c->sum_resid_max = r > c->sum_resid_max ? r : c->sum_resid_max;
                c->sum_resid_sq += r * r;
            }
            c->sum_resid_n++;
            if (c->pl.step % g_scn.truth_every == 0) {
                publish_truth(c, 0); /* x(t_k) and the u held over [t_k, t_k+dt) */
            }
            plant_advance(&c->pl);
            plant_measure(&c->pl);
            if (c->pl.step >= g_scn.steps) {
                publish_truth(c, 1);
                return 0;
            }
        }
        if (publish_sensors(c, status)) {
            return 3;
        }
        if (progress_period > 0) {
            double t = sil_now();
            if (t - last_progress >= progress_period) {
                progress(c, t0, t, tty, 0);
                last_progress = t;
            }
        }
    }
}

int main(int argc, char **argv)
{
    /* a closed stdout or stderr (a pipe into head, a closed terminal) must not
     * kill the run: writes to it fail with EPIPE and the run goes on */
    signal(SIGPIPE, SIG_IGN);
    static plant_ctx_t c;
    memset(&c, 0, sizeof c);
    c.slowest_step = -1;
    c.agent_error = -1;
    c.sensor_bad = -1;
    for (int i = 0; i < SCN_MAX_AGENTS; ++i) {
        c.nonfinite_cmd_step[i] = -1;
    }
    c.port_base = -1;
    const char *url = "udpm://239.255.76.67:7667?ttl=0", *prefix = "DAT_", *out_dir = NULL, *faults = NULL;
    double join_timeout = -1, agent_timeout = 1.0, retransmit = 0.01, progress_period = 0;
    int run = -1, log_control = 0, rt_prio = 0;
    static const struct option opts[] = {
        {"run", 1, 0, 'r'}, {"prefix", 1, 0, 'P'}, {"url", 1, 0, 'u'}, {"out", 1, 0, 'o'},
        {"join-timeout", 1, 0, 'J'}, {"agent-timeout", 1, 0, 'T'}, {"retransmit-ms", 1, 0, 'R'},
        {"progress", 1, 0, 'p'}, {"port-base", 1, 0, 'b'}, {"realtime", 0, 0, 't'}, {"rt-priority", 1, 0, 'Y'},
        {"log-control", 0, 0, 'l'}, {"faults", 1, 0, 'f'}, {"multi-host", 0, 0, 'M'},
        {"help", 0, 0, 'h'}, {0, 0, 0, 0},
    };
    int opt, multi_host = 0;
    while ((opt = getopt_long(argc, argv, "", opts, NULL)) != -1) {
        int bad = 0;
        switch (opt) {
        case 'r':
            bad = sil_opt_int("dat-plant", "--run", optarg, 0, INT32_MAX, &run);
            break;
        case 'P': prefix = optarg; break;
        case 'u': url = optarg; break;
        case 'o': out_dir = optarg; break;
        case 'J': bad = sil_opt_double("dat-plant", "--join-timeout", optarg, 1e-3, 1e6, &join_timeout); break;
        case 'T': bad = sil_opt_double("dat-plant", "--agent-timeout", optarg, 1e-3, 1e6, &agent_timeout); break;
        case 'R':
            bad = sil_opt_double("dat-plant", "--retransmit-ms", optarg, 1, 1e6, &retransmit) /* whole-ms waits */;
            retransmit /= 1000.0;
            break;
        case 'p': bad = sil_opt_double("dat-plant", "--progress", optarg, 0, 1e6, &progress_period); break;
        case 'b':
            bad = sil_opt_int("dat-plant", "--port-base", optarg, 1024, 65535, &c.port_base);
            break;
        case 't': c.realtime = 1; break;
        case 'Y':
            bad = sil_opt_int("dat-plant", "--rt-priority", optarg, 0, 99, &rt_prio);
            break;
        case 'l': log_control = 1; break;
        case 'f': faults = optarg; break;
        case 'M': multi_host = 1; break;
        case 'h': /* the same text, to stdout, exit 0 */
        default:
            fprintf(opt == 'h' ? stdout : stderr,
                    "usage: dat-plant SCENARIO --run RUN --out DIR --port-base PORT [--prefix P] [--url URL]\n"
                    "       [--join-timeout S] [--agent-timeout S] [--retransmit-ms MS] [--progress S]\n"
                    "       [--realtime] [--rt-priority P] [--log-control] [--faults SPEC] [--multi-host]\n"
                    "(started by dat-sil, one per run)\n");
            return opt == 'h' ? 0 : 2;
        }
        if (bad) {
            return 2;
        }
    }
    if (optind + 1 != argc || run < 0 || !out_dir) {
        fprintf(stderr, "usage: dat-plant SCENARIO --run RUN --out DIR --port-base PORT [options]\n");
        return 2;
    }
    /* where summary.json goes must exist and be writable before the join, not
     * found out at the end of the run (dat-sil creates it; by hand it may not) */
    struct stat st;
    const char *bad_out = NULL;
    if (stat(out_dir, &st) != 0) {
        bad_out = strerror(errno);
    } else if (!S_ISDIR(st.st_mode)) {
        bad_out = "not a directory";
    } else if (access(out_dir, W_OK | X_OK) != 0) {
        bad_out = strerror(errno);
    }
    if (bad_out) {
        fprintf(stderr, "plant: --out %s: %s\n", out_dir, bad_out);
        return 2;
    }
    char err[SCN_ERR_LEN];
    if (scenario_load(argv[optind], &g_scn, err, sizeof err) != 0) {
        fprintf(stderr, "%s\n", err);
        return 2;
    }
    if (c.port_base < 1024 || c.port_base + DTP_PORTS(g_scn.n) > 65536) {
        fprintf(stderr, "plant: --port-base must leave room for %d ports in 1024..65535\n", DTP_PORTS(g_scn.n));
        return 2;
    }
    dtp_fault_t fault;
    memset(&fault, 0, sizeof fault);
    if (faults && dtp_parse_faults(faults, &fault, err, sizeof err) != 0) {
        fprintf(stderr, "plant: --faults: %s\n", err);
        return 2;
    }
    const int ttl = dtp_url_ttl(url);
    if (ttl < 0) {
        fprintf(stderr, "plant: --url %s: " DTP_BAD_TTL "\n", url);
        return 2;
    }
    if (ttl > 0 && !multi_host) { /* as dat-sil: nothing leaves this host by mistake */
        fprintf(stderr, "plant: --url ttl=%d would send multicast off this host (add --multi-host if that is meant)\n", ttl);
        return 2;
    }
    if (join_timeout < 0) {
        join_timeout = 10.0 + 0.05 * g_scn.n;
    }
    const pid_t parent = getppid(); /* the launcher: PR_SET_PDEATHSIG's SIGTERM comes when it is gone */
    prctl(PR_SET_PDEATHSIG, SIGTERM);
    sil_on_stop_signals(on_signal); /* SIGINT, SIGTERM, SIGHUP (a closed terminal): interrupted, with a summary */
    c.run = run;
    snprintf(c.prefix, sizeof c.prefix, "%s", prefix);
    c.prefix_len = strlen(c.prefix);
    snprintf(c.arith, sizeof c.arith, "unknown");
    plant_init(&c.pl, &g_scn, g_agents);

    if (dtp_open(&c.tp, DTP_PORT_PLANT(c.port_base), err, sizeof err) != 0) {
        fprintf(stderr, "plant: transport: %s\n", err);
        return 1;
    }
    if (ttl && dtp_set_ttl(&c.tp, ttl) != 0) {
        fprintf(stderr, "plant: cannot set ttl %d: %s\n", ttl, strerror(errno));
        return 1;
    }
    if (log_control) {
        c.tp.tap_port = DTP_PORT_TAP(c.port_base);
    }
    dtp_set_faults(&c.tp, &fault, 0);
    /* the run bus: publish only (no subscription, so liblcm starts no receive thread) */
    c.bus = lcm_create(url);
    if (!c.bus) {
        fprintf(stderr, "plant: cannot create LCM on %s\n", url);
        return 1;
    }

    /* join handshake: every agent has said hello, i.e. has bound its inbox */
    double tj = sil_now();
    while (c.num_joined < g_scn.n && !g_signal) {
        if (pump(&c, 50) < 0) {
            fprintf(stderr, "plant: receive error: %s\n", strerror(errno));
            return 1;
        }
        if (sil_now() - tj > join_timeout && !g_signal) { /* a signal: stopped, no agent judged */
            char miss[256];
            sil_name_missing(miss, sizeof miss, c.joined, g_scn.n);
            note_silent(&c, c.joined, 1, join_timeout);
            const char *status = "ok";
            plant_stop(&c, &status, "agent silent", "agent(s) %s did not join within %g s", miss, join_timeout);
            publish_event(&c, "abort", "join timeout");
            write_summary(&c, out_dir, sil_now() - tj, status); /* no step done: no errors (null) */
            dtp_close(&c.tp);
            lcm_destroy(c.bus);
            return 3;
        }
    }
    /* a signal during the join (the launcher stopping a run whose agent died
     * before it joined): the run never started, so no EVENT start; the abort
     * and the summary below say "interrupted" */
    const int stopped_at_join = g_signal != 0;
    if (!stopped_at_join) {
        publish_event(&c, "start", "");
    }
    int tty = isatty(2);
    double t0 = sil_now(), last_progress = t0;
    const char *status = "ok";
    int rc = 0;
    int tfd = -1;
    /* a run stopped at the join does not start: no policy, no locked memory, no timer */
    const int rt_start = c.realtime && !stopped_at_join;
    if (rt_start && rt_prio > 0 && dtp_rt_priority(rt_prio, err, sizeof err) != 0) {
        fprintf(stderr, "plant: --rt-priority: %s; running without\n", err);
    }
    if (rt_start) {
        if (dtp_rt_prepare(err, sizeof err) != 0) {
            fprintf(stderr, "plant: real-time mode: %s; memory not locked\n", err);
        } else {
            c.memory_locked = 1;
        }
        dtp_sched_name(c.policy, sizeof c.policy);
    }
    if (rt_start) {
        tfd = timerfd_create(CLOCK_MONOTONIC, TFD_CLOEXEC);
        struct itimerspec its;
        long ns = (long)(g_scn.dt * 1e9 + 0.5);
        its.it_interval.tv_sec = ns / 1000000000L;
        its.it_interval.tv_nsec = ns % 1000000000L;
        its.it_value = its.it_interval;
        if (tfd < 0 || timerfd_settime(tfd, 0, &its, NULL) != 0) {
            fprintf(stderr, "plant: timerfd: %s\n", strerror(errno));
            return 1;
        }
        for (int i = 0; i < g_scn.n; ++i) {
            c.cmd_step[i] = -1;
        }
    }
    c.agent_timeout = agent_timeout;
    if (stopped_at_join) {
        status = "interrupted";
        rc = 130;
    } else if (c.realtime) {
        rc = realtime_run(&c, tfd, t0, agent_timeout, progress_period, tty, &status);
    }
    for (; !c.realtime && !stopped_at_join;) {
        plant_measure(&c.pl);
        if (c.pl.step >= g_scn.steps) {
            publish_truth(&c, 1);
            break;
        }
        if (g_signal) {
            status = "interrupted";
            rc = 130;
            break;
        }
        rc = lockstep_step(&c, agent_timeout, retransmit, &status);
        if (rc) {
            break;
        }
        if (g_signal) {
            status = "interrupted";
            rc = 130;
            break;
        }
        if (c.agent_error >= 0) {
            rc = agent_error_stop(&c, &status);
            break;
        }
        if (c.pl.step % g_scn.truth_every == 0) {
            publish_truth(&c, 0);
        }
        plant_advance(&c.pl);
        if (progress_period > 0) {
            double t = sil_now();
            if (t - last_progress >= progress_period) {
                progress(&c, t0, t, tty, 0);
                last_progress = t;
            }
        }
    }
    double wall = sil_now() - t0;
    if (progress_period > 0 && rc == 0) {
        progress(&c, t0, sil_now(), tty, 1);
    }
    publish_event(&c, rc ? "abort" : "end", status);
    if (c.realtime || rc == 0) {
        /* the agents answer "end" with their statistics (a failed lockstep run does not wait) */
        double te = sil_now(), last_ev = te;
        /* interrupted (or a signal while waiting): 0.3 s at most, for what the agents stopped
         * by the same signal send (a real-time agent sends its statistics then too) */
        while (stats_outstanding(&c) && sil_now() - te < (g_signal ? STATS_ON_SIGNAL_S : 2.0)) {
            pump(&c, 20);
            if (stats_outstanding(&c) && sil_now() - last_ev > 0.1) {
                publish_event(&c, rc ? "abort" : "end", status);
                last_ev = sil_now();
            }
        }
        if (c.num_stats < g_scn.n && rc == 0) {
            char cut[96] = ""; /* the run was complete; a signal during the wait cut it to STATS_ON_SIGNAL_S */
            if (g_signal) {
                snprintf(cut, sizeof cut, " before signal %d (%s) ended the wait", (int)g_signal,
                         strsignal((int)g_signal));
            }
            fprintf(stderr, "plant: only %d of %d agents reported their end-of-run statistics%s\n", c.num_stats,
                    g_scn.n, cut);
        }
    }
    if (c.realtime) {
        realtime_check(&c);
        if (c.rt_warning[0]) {
            fprintf(stderr, "plant: warning: %s\n", c.rt_warning);
        }
    }
    if (rc == 130 && !c.error[0] && g_signal && getppid() != parent) {
        /* a live dat-sil writes its own reason into the summary (and takes an error of the
         * plant's for the reason); a launcher that is gone (killed) cannot, so the plant says why */
        snprintf(c.error, sizeof c.error, "the plant got signal %d (%s); its parent process (the launcher) is gone, "
                 "so the run was stopped", (int)g_signal, strsignal((int)g_signal));
    }
    if (write_summary(&c, out_dir, wall, status) != 0 && rc == 0) {
        rc = 1;
    }
    sil_warn_saturations("plant", &g_scn, c.saturations);
    if (tfd >= 0) {
        close(tfd);
    }
    dtp_close(&c.tp);
    lcm_destroy(c.bus);
    return rc;
}
