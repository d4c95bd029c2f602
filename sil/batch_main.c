/*
 * dat-batch - the in-process batch mode: the plant (plant.c) and all n
 * firmware cores (firmware/core/src/dat.c, one dat_agent_t per agent) in one
 * process, no IPC, for sweeps and Monte-Carlo runs.
 *
 *   dat-batch SCENARIO --out DIR [--truth-every N] [--no-log] [--log-control] [--progress S] [--run ID]
 *   dat-batch SCENARIO --core-bench [--bench-steps S] [--repeat R]
 *
 * Same discretisation and message timing semantics as the lockstep SIL
 * (README "Step protocol"), step k:
 *   1. the plant's sensor data of t_k, filled into a dat_sensor_t exactly as
 *      dat-plant fills SENSOR_<i>(k), converted by the posix port's
 *      dat_port_sensors_from_msg_sat(); phase 1: dat_filter_output_keep() -> w_i(k),
 *      into a dat_filter_t by dat_port_filter_to_msg() (FILTER_<i>(k));
 *   2. exchange within the step: agent i reads every neighbour's FILTER(k)
 *      through dat_port_w_from_msg_sat(); phase 2: dat_step() -> u_i(k),
 *      ups_i(k+1), into a dat_command_t by dat_port_command_to_msg();
 *   3. the plant takes u_i(k), w_i(k) from the command as dat-plant does
 *      (finite check, components beyond p zeroed), writes TRUTH(k) every
 *      truth_every steps, and advances with u_i(k) held (plant_advance).
 * Every value crosses the same double <-> dat_real_t conversions as on the
 * wire (LCM carries doubles bit for bit), so the results equal the SIL's;
 * tests/integration/test_batch.py compares the two trajectory files byte for
 * byte.  What the SIL needs for losses (retransmission, timeouts, the join
 * handshake) has no counterpart here: nothing is lost.
 *
 * Outputs in DIR: log.lcm (an LCM event log: HELLO of every agent, EVENT start,
 * TRUTH every truth_every steps and TRUTH(N), EVENT end, on the channels
 * DAT_<run>_<NAME>, run = this process id unless --run) and summary.json with
 * the lockstep summary's fields ("mode": "batch").  --truth-every N writes
 * TRUTH every N steps instead of the scenario's truth_every; --no-log writes
 * no log.lcm (for benchmarks; the metrics in summary.json do not depend on
 * either, they are computed at every step).  --log-control also writes what
 * the SIL's control bus carries: every SENSOR_<i>(k), FILTER_<i>(k) (Algorithm
 * 1) and COMMAND_<i>(k), once each.
 *
 * --core-bench: runs --bench-steps steps of the scenario recording every
 * agent's core inputs, then replays them R times into freshly reset cores
 * and prints, as one JSON line, the median cost in ns of dat_filter_output +
 * dat_step per agent-step (as dat-agent calls them), and of
 * dat_filter_output_keep + dat_step ("_keep"); both replays are checked to
 * reproduce every u_i of the run bit for bit.
 *
 * Exit codes: 0 the run completed (see dat_achieved), 2 bad scenario or
 * usage, 1 the run failed (a core error or rejected data, named; the log
 * could not be written), 130 interrupted.
 */
#include <errno.h>
#include <fcntl.h>
#include <float.h>
#include <getopt.h>
#include <math.h>
#include <signal.h>
#include <stdarg.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <time.h>
#include <unistd.h>

#include "batch_log.h"
#include "agent_config.h"
#include "dat/dat.h"
#include "dat_command_t.h"
#include "dat_filter_t.h"
#include "dat_port_posix.h"
#include "dat_sensor_t.h"
#include "plant.h"
#include "scenario.h"
#include "sil_util.h"
#include "summary.h"

typedef struct {
    dat_agent_t core;
    dat_port_ident_t id;
    dat_sensors_t sensors;     /* of the current step */
    dat_real_t w[DAT_MAX_DIM]; /* w_i(k) */
    dat_filter_t filter;       /* FILTER_<i>(k), as it would go on the wire */
    int32_t saturations;       /* as reported in the last COMMAND */
    /* set up once: SENSOR's neighbour list and rel_pos rows, and the
     * neighbours' w in slot order (slots and components the exchange does
     * not fill stay 0, as in dat-agent's zeroed buffer) */
    int32_t nb[SCN_MAX_DEGREE];
    double rel[SCN_MAX_DEGREE][SCN_MAX_DIM];
    double *rel_rows[SCN_MAX_DEGREE];
    dat_neighbor_w_t nw;
} batch_agent_t;

/* Recording of the core's inputs for --core-bench. */
typedef struct {
    long steps;                /* steps to record */
    dat_sensors_t *sensors;    /* [steps][n] */
    dat_neighbor_w_t *nw;      /* [steps][n] */
    double *u;                 /* [steps][n][DAT_MAX_DIM], the SIL's u_i(k) */
} recording_t;

static scenario_t g_scn;
static plant_agent_t g_pa[SCN_MAX_AGENTS];
static batch_agent_t g_ba[SCN_MAX_AGENTS];
static recording_t *g_rec;
static batch_log_t *g_ctl_log; /* --log-control: SENSOR/FILTER/COMMAND too */
static volatile sig_atomic_t g_signal;

static void on_signal(int sig) { g_signal = sig; }

/* Sets up agent i as dat-sil starts dat-agent: the scenario's values are
 * passed there as %.17g text and read back with strtod, i.e. exactly. */
static int agents_init(const char *scn_path)
{
    for (int i = 0; i < g_scn.n; ++i) {
        batch_agent_t *a = &g_ba[i];
        memset(a, 0, sizeof *a);
        if (g_scn.degree[i] > DAT_MAX_NEIGHBORS) {
            fprintf(stderr, "dat-batch: agent %d: %d neighbours, the firmware supports at most %d\n", i,
                    g_scn.degree[i], DAT_MAX_NEIGHBORS);
            return -1;
        }
        dat_config_t cfg; /* as dat-agent's, from the same doubles (dat-sil passes them as %.17g) */
        char cerr[SCN_ERR_LEN];
        if (sil_agent_config(&g_scn, scn_path, i, &cfg, &a->core, cerr, sizeof cerr) != 0) {
            fprintf(stderr, "dat-batch: %s\n", cerr);
            return -1;
        }
        a->id.run = 0;
        a->id.id = i;
        a->id.n = g_scn.n;
        a->id.dim = g_scn.p;
        a->id.algorithm = g_scn.algorithm;
        a->id.num_neighbors = g_scn.degree[i];
        for (int j = 0; j < g_scn.degree[i]; ++j) {
            a->id.neighbor[j] = g_scn.neighbors[i][j];
            a->nb[j] = g_scn.neighbors[i][j];
            a->rel_rows[j] = a->rel[j];
        }
        /* FILTER_<i>'s fields other than step and w, for phase1_fast() */
        const dat_real_t w0[DAT_MAX_DIM] = {0};
        dat_port_filter_to_msg(&a->id, 0, w0, &a->filter);
    }
    return 0;
}

/* The run's error for agent i at the plant's step: "agent i: step k (t = ...
 * s): " and what; returns -1. */
static int __attribute__((format(printf, 5, 6)))
agent_error(const plant_t *pl, int i, char *err, size_t errlen, const char *fmt, ...)
{
    int l = snprintf(err, errlen, "agent %d: step %ld (t = %.3f s): ", i, pl->step, pl->t);
    if (l >= 0 && (size_t)l < errlen) {
        va_list ap;
        va_start(ap, fmt);
        vsnprintf(err + l, errlen - (size_t)l, fmt, ap);
        va_end(ap);
    }
    return -1;
}

/* Phase 1 of step k for agent i: SENSOR_<i>(k) in, FILTER_<i>(k) out. */
static int phase1(const plant_t *pl, int i, char *err, size_t errlen)
{
    batch_agent_t *a = &g_ba[i];
    /* as publish_sensor() in plant_main.c; plant_sensors() fills every
     * component of rel_pos, pos, vel, r, vr, ar, the rest is set here */
    dat_sensor_t m;
    plant_sensors(pl, i, a->rel, m.pos, m.vel, m.r, m.vr, m.ar);
    m.run = a->id.run;
    m.step = pl->step;
    m.t = pl->t;
    m.agent = i;
    m.dim = (int8_t)g_scn.p;
    m.num_neighbors = (int8_t)g_scn.degree[i];
    m.neighbor = a->nb;
    m.rel_pos = a->rel_rows;
    if (g_ctl_log) {
        batch_log_sensor(g_ctl_log, i, &m);
    }
    /* as on_sensor() in agent_main.c */
    dat_reject_t why;
    dat_satcount_t sat = 0; /* out-of-range wire values (fixed point), counted as the agent counts them */
    if (dat_port_sensors_from_msg_sat(&a->id, &m, &a->sensors, &sat, &why) != 0) {
        /* the plant's words for the same case (plant_main.c, sensor_data_bad) */
        return agent_error(pl, i, err, errlen, "sensor data rejected (%s)%s", dat_reject_names[why],
                           why == DAT_REJ_NONFINITE ? ": the plant's state or the scenario's inputs are NaN or Inf" : "");
    }
    dat_add_saturations(&a->core, sat);
    if (dat_filter_output_keep(&a->core, &a->sensors, a->w) != DAT_OK) { /* it refuses non-finite inputs only */
        return agent_error(pl, i, err, errlen, "non-finite sensor data");
    }
    dat_port_filter_to_msg(&a->id, pl->step, a->w, &a->filter);
    if (g_ctl_log && g_scn.algorithm == DAT_ALG1_VEL_FREE) {
        batch_log_filter(g_ctl_log, i, &a->filter); /* Algorithm 2 publishes no FILTER */
    }
    return 0;
}

/* The fast path of a step (no --log-control, no --core-bench): the same
 * values as phase1() and phase2() without building and re-checking the
 * messages.  It is taken for step k only if every component of x_i, v_i,
 * r_i, v_i^r, a_i^r of every agent has |value| <= 2^1021, so all of them and
 * every x_i - x_j are finite, which is what the port's finiteness check of
 * SENSOR asks: for d < p, plant_measure() sums their absolute values
 * (pl->abs_sum, NaN or +Inf if one is; a sum can exceed the bound when no
 * value does, and the step then just takes the checked path); the
 * components d >= p are checked once, before step 0, by
 * plant_state_bounded(): nothing changes them (plant_advance() moves d < p
 * only, a^r is 0 beyond).  The
 * port's identity checks (run, agent, dim, neighbour list) hold by
 * construction.  Otherwise the step takes the checked path, which names any
 * error exactly as the SIL's agent would. */
#define BATCH_BOUND 0x1p1021

static int plant_state_bounded(const plant_t *pl, int d0, int d1)
{
    double sum = 0.0; /* as pl->abs_sum */
    for (int i = 0; i < g_scn.n; ++i) {
        for (int d = d0; d < d1; ++d) {
            sum += plant_abs_terms(&pl->agents[i], d);
        }
    }
    return isfinite(pl->t) && sum <= BATCH_BOUND;
}

/* Phase 1, fast: phase1() fills SENSOR_<i>(k) from the plant (plant_sensors)
 * and dat_port_sensors_from_msg_sat() converts its components d < p of the
 * neighbour rows j < degree with dat_from_double_sat(); here the same doubles
 * (x_i - x_j, x_i, v_i, r_i, v_i^r, a_i^r) go through the same
 * conversions into the same slots, their clamps counted the same way.  The other slots of a->sensors are
 * 0 (agents_init), as after the port's memset.  FILTER_<i>(k).w is
 * dat_to_double(w_i(k)) for d < p and 0 beyond, as dat_port_filter_to_msg()
 * writes it.  Returns 1 if that w is finite (what phase 2's receivers
 * check), 0 if not, -1 on a core error (named in err). */
static inline __attribute__((always_inline)) int phase1_fast(const plant_t *pl, int i, const int p, char *err,
                                                             size_t errlen)
{
    batch_agent_t *a = &g_ba[i];
    const plant_agent_t *x = &pl->agents[i];
    const int deg = g_scn.degree[i];
    dat_sensors_t *s = &a->sensors;
    dat_satcount_t sat = 0; /* as the port counts them (nothing outside fixed point) */
    for (int j = 0; j < deg; ++j) {
        const plant_agent_t *b = &pl->agents[g_scn.neighbors[i][j]];
        for (int d = 0; d < p; ++d) {
            s->rel_pos[j][d] = dat_relpos_from_double_sat(x->x[d] - b->x[d], &sat);
        }
    }
    for (int d = 0; d < p; ++d) {
        s->ar[d] = dat_from_double_sat(x->ar[d], &sat);
    }
    /* Algorithm 1 reads rel_pos and ar only (dat.c: phase1, alg1_phase2):
     * pos, vel, r, vr are not set for it (they keep what agents_init() or an
     * earlier checked step left, which it never reads) */
    if (g_scn.algorithm == DAT_ALG2_INI_FREE) {
        for (int d = 0; d < p; ++d) {
            s->pos[d] = dat_from_double_sat(x->x[d], &sat);
            s->vel[d] = dat_from_double_sat(x->v[d], &sat);
            s->r[d] = dat_from_double_sat(x->r[d], &sat);
            s->vr[d] = dat_from_double_sat(x->vr[d], &sat);
        }
    }
    dat_add_saturations(&a->core, sat);
    if (dat_filter_output_keep(&a->core, s, a->w) != DAT_OK) { /* it refuses non-finite inputs only */
        return agent_error(pl, i, err, errlen, "non-finite sensor data");
    }
    /* its other fields are set once (agents_init) as dat_port_filter_to_msg sets them */
    a->filter.step = pl->step;
    int ok = 1;
    for (int d = 0; d < p && d < 3; ++d) {
        a->filter.w[d] = dat_to_double(a->w[d]);
        ok &= fabs(a->filter.w[d]) <= DBL_MAX;
    }
    return ok;
}

/* What the run stops with when the plant refuses agent i's COMMAND(k). */
static int refuse_command(const plant_t *pl, int i, char *err, size_t errlen)
{
    return agent_error(pl, i, err, errlen, "non-finite command (the plant rejects it)");
}

/* Phase 2 of step k for agent i: the neighbours' FILTER(k) in, COMMAND_<i>(k)
 * out and taken by the plant.  0, -1 on an error (in err), or -2 (in err too)
 * if a neighbour's FILTER was refused as non-finite: the SIL's agent then
 * waits for a good copy (its core not stepped), which phase2_all() takes
 * into account. */
static int phase2(const plant_t *pl, int i, char *err, size_t errlen)
{
    batch_agent_t *a = &g_ba[i];
    dat_neighbor_w_t *nw = &a->nw;
    if (g_scn.algorithm == DAT_ALG1_VEL_FREE) {
        /* as on_filter() in agent_main.c */
        for (int j = 0; j < g_scn.degree[i]; ++j) {
            const batch_agent_t *b = &g_ba[g_scn.neighbors[i][j]];
            dat_reject_t why;
            /* straight into slot j: the port's slot order is id.neighbor[],
             * which is neighbors[i][] (checked) */
            dat_satcount_t sat = 0;
            int slot = dat_port_w_from_msg_sat(&a->id, &b->filter, (*nw)[j], &sat, &why);
            dat_add_saturations(&a->core, sat);
            if (slot < 0) {
                agent_error(pl, i, err, errlen, "FILTER of agent %d rejected (%s)", b->id.id, dat_reject_names[why]);
                return why == DAT_REJ_NONFINITE ? -2 : -1;
            }
            if (slot != j) {
                snprintf(err, errlen, "agent %d: internal error: neighbour %d in slot %d, not %d", i, b->id.id,
                         slot, j);
                return -1;
            }
        }
    }
    dat_real_t u[DAT_MAX_DIM], w[DAT_MAX_DIM];
    if (g_rec && pl->step < g_rec->steps) {
        size_t at = (size_t)pl->step * (size_t)g_scn.n + (size_t)i;
        g_rec->sensors[at] = a->sensors;
        memcpy(g_rec->nw[at], *nw, sizeof *nw);
    }
    dat_err_t e = dat_step(&a->core, &a->sensors, nw, u, w);
    if (e != DAT_OK) {
        return agent_error(pl, i, err, errlen, "core error: %s", dat_strerror(e));
    }
    dat_command_t cmd;
    dat_port_command_to_msg(&a->id, pl->step, u, w, &cmd);
    cmd.status = 0;
    cmd.saturations = dat_saturations_i32(&a->core);
    cmd.rejected = 0;
    if (g_ctl_log) {
        batch_log_command(g_ctl_log, i, &cmd);
    }
    /* as on_command() in plant_main.c */
    for (int d = 0; d < 3; ++d) {
        if (!isfinite(cmd.u[d]) || !isfinite(cmd.w[d])) {
            return refuse_command(pl, i, err, errlen);
        }
    }
    plant_agent_t *pa = &pl->agents[i];
    for (int d = 0; d < SCN_MAX_DIM; ++d) {
        pa->u[d] = d < g_scn.p ? cmd.u[d] : 0;
        pa->w[d] = d < g_scn.p ? cmd.w[d] : 0;
    }
    a->saturations = cmd.saturations;
    if (g_rec && pl->step < g_rec->steps) {
        size_t at = (size_t)pl->step * (size_t)g_scn.n + (size_t)i;
        for (int d = 0; d < DAT_MAX_DIM; ++d) {
            g_rec->u[at * DAT_MAX_DIM + (size_t)d] = d < 3 ? cmd.u[d] : 0;
        }
    }
    return 0;
}

/* Phase 2, fast (only when every agent's phase1_fast() gave a finite w):
 * each neighbour's FILTER(k).w[d] goes through dat_from_double_sat() (clamps counted) into slot j
 * (d < p; the other components stay 0, as the port writes them); the plant
 * takes dat_to_double(u_i(k)), dat_to_double(w_i(k)) for d < p (0 beyond, as
 * plant_init left them) after the finiteness check it makes of COMMAND_<i>(k). */
static inline __attribute__((always_inline)) int phase2_fast(const plant_t *pl, int i, const int p, char *err,
                                                             size_t errlen)
{
    batch_agent_t *a = &g_ba[i];
    dat_neighbor_w_t *nw = &a->nw;
    if (g_scn.algorithm == DAT_ALG1_VEL_FREE) {
        dat_satcount_t sat = 0;
        for (int j = 0; j < g_scn.degree[i]; ++j) {
            const double *wj = g_ba[g_scn.neighbors[i][j]].filter.w;
            for (int d = 0; d < p; ++d) {
                (*nw)[j][d] = dat_from_double_sat(wj[d], &sat);
            }
        }
        dat_add_saturations(&a->core, sat);
    }
    dat_real_t u[DAT_MAX_DIM], w[DAT_MAX_DIM];
    dat_err_t e = dat_step(&a->core, &a->sensors, nw, u, w);
    if (e != DAT_OK) {
        return agent_error(pl, i, err, errlen, "core error: %s", dat_strerror(e));
    }
    int ok = 1;
    for (int d = 0; d < p; ++d) {
        ok &= fabs(dat_to_double(u[d])) <= DBL_MAX; /* w is phase 1's w_i(k), checked there */
    }
    if (!ok) {
        return refuse_command(pl, i, err, errlen); /* as phase2(): the core has stepped */
    }
    plant_agent_t *pa = &pl->agents[i];
    for (int d = 0; d < p; ++d) {
        pa->u[d] = dat_to_double(u[d]);
        pa->w[d] = dat_to_double(w[d]);
    }
    a->saturations = dat_saturations_i32(&a->core);
    return 0;
}

/* Phase 2 of step k, every agent, on the checked path, as the lockstep SIL
 * ends it: an agent whose neighbour's FILTER is not finite waits (its core is
 * not stepped); a core error (or any other error) of the lowest agent id
 * stops the run, as the plant names the lowest id of the step's errors; only
 * if there is none, the first agent left waiting is named. */
static int phase2_all(const plant_t *pl, char *err, size_t errlen)
{
    char waiting[256] = "";
    for (int i = 0; i < g_scn.n; ++i) {
        const int r = phase2(pl, i, err, errlen);
        if (r == -2) {
            if (!waiting[0]) {
                snprintf(waiting, sizeof waiting, "%s", err);
            }
            continue;
        }
        if (r != 0) {
            return r;
        }
    }
    if (waiting[0]) {
        snprintf(err, errlen, "%s", waiting);
        return -1;
    }
    return 0;
}

/* Step k on the fast path, p = the scenario's p; nonzero on an error (in err). */
static inline __attribute__((always_inline)) int fast_step(const plant_t *pl, const int p, char *err,
                                                           size_t errlen)
{
    const int n = g_scn.n;
    int bad = 0, w_ok = 1;
    for (int i = 0; i < n && !bad; ++i) {
        int r = phase1_fast(pl, i, p, err, errlen);
        bad = r < 0;
        w_ok &= r > 0;
    }
    if (!bad && !w_ok) { /* a non-finite w_j: the checked phase 2, as the SIL ends such a step */
        return phase2_all(pl, err, errlen);
    }
    for (int i = 0; i < n && !bad; ++i) {
        bad = phase2_fast(pl, i, p, err, errlen);
    }
    return bad;
}

typedef struct {
    const char *status;
    int rc;
    double wall;
    double cpu;        /* CPU time of this process over the same span */
    char err[256];
} run_result_t;

static double cpu_now(void)
{
    struct timespec ts;
    clock_gettime(CLOCK_PROCESS_CPUTIME_ID, &ts);
    return (double)ts.tv_sec + 1e-9 * (double)ts.tv_nsec;
}

/* The whole run, from step 0 to TRUTH(N); stops after max_steps if >= 0. */
static void run(plant_t *pl, batch_log_t *bl, int truth_every, long max_steps, double progress_period,
                run_result_t *res)
{
    res->status = "ok";
    res->rc = 0;
    res->err[0] = '\0';
    int tty = isatty(2);
    double c0 = cpu_now(), t0 = sil_now(), last_progress = t0;
    const int n = g_scn.n;
    /* the checked message path where its messages are wanted (--log-control)
     * or the core's inputs are recorded (--core-bench); DAT_BATCH_SLOW=1
     * forces it (for comparisons) */
    const char *slow = getenv("DAT_BATCH_SLOW");
    const int fast = !g_ctl_log && !g_rec && !(slow && strcmp(slow, "1") == 0) &&
                     plant_state_bounded(pl, g_scn.p, SCN_MAX_DIM);
    /* steps until the next TRUTH: 1 at step 0 (run() starts at the plant's step 0) */
    long truth_countdown = truth_every > 0 ? 1 + (truth_every - pl->step % truth_every) % truth_every : 0;
    for (;;) {
        plant_measure(pl);
        if (pl->step >= g_scn.steps || (max_steps >= 0 && pl->step >= max_steps)) {
            if (batch_log_truth(bl, pl, 1) != 0) {
                res->status = "log error";
                res->rc = 1;
            }
            break;
        }
        if (g_signal) {
            res->status = "interrupted";
            res->rc = 130;
            snprintf(res->err, sizeof res->err, "dat-batch got signal %d (%s) at step %ld", (int)g_signal,
                     strsignal((int)g_signal), pl->step);
            break;
        }
        int bad = 0;
        if (fast && isfinite(pl->t) && pl->abs_sum <= BATCH_BOUND) {
            /* p as a constant, so that the component loops unroll */
            switch (g_scn.p) {
            case 1: bad = fast_step(pl, 1, res->err, sizeof res->err); break;
            case 2: bad = fast_step(pl, 2, res->err, sizeof res->err); break;
            default: bad = fast_step(pl, 3, res->err, sizeof res->err); break;
            }
        } else {
            for (int i = 0; i < n && !bad; ++i) {
                bad = phase1(pl, i, res->err, sizeof res->err);
            }
            if (!bad) {
                bad = phase2_all(pl, res->err, sizeof res->err);
            }
        }
        if (bad) {
            res->status = "agent error";
            res->rc = 1;
            break;
        }
        /* TRUTH(k) for k % truth_every == 0, counted down instead of a division per step */
        int truth_due = truth_every > 0 && --truth_countdown == 0;
        if (truth_due) {
            truth_countdown = truth_every;
        }
        if (truth_due && batch_log_truth(bl, pl, 0) != 0) {
            res->status = "log error";
            res->rc = 1;
            break;
        }
        plant_advance(pl);
        if (progress_period > 0 && (pl->step & 1023) == 0) {
            double t = sil_now();
            if (t - last_progress >= progress_period) {
                double rtf = pl->t / (t - t0);
                if (tty) {
                    fprintf(stderr, "\rt = %6.2f / %.2f s  rtf %.1f", pl->t, g_scn.duration, rtf);
                } else {
                    fprintf(stderr, "progress: t = %.2f / %.2f s, rtf %.1f\n", pl->t, g_scn.duration, rtf);
                }
                last_progress = t;
            }
        }
    }
    /* the run is done when its log is written (the writer thread may be behind) */
    if (batch_log_flush(bl) != 0 && res->rc == 0) {
        res->status = "log error";
        res->rc = 1;
    }
    res->wall = sil_now() - t0;
    res->cpu = cpu_now() - c0;
    if (progress_period > 0 && tty) {
        fputc('\n', stderr);
    }
}

/* Every agent's saturation count as its last COMMAND reported it (summary.json, the warning). */
static void batch_saturations(int sat[SCN_MAX_AGENTS])
{
    for (int i = 0; i < g_scn.n; ++i) {
        sat[i] = (int)g_ba[i].saturations;
    }
}

/* summary.json with the fields of dat-plant's (plant_main.c write_summary),
 * "mode": "batch", plus what only the batch has ("log", "truth_every_logged").
 * Could be shared later with plant_main.c. */
static int g_summary_fd = -1; /* summary.json.tmp, made by reserve_summary */

static void summary_paths(const char *out_dir, char *path, size_t plen, char *tmp, size_t tlen)
{
    snprintf(path, plen, "%s/summary.json", out_dir);
    snprintf(tmp, tlen, "%s/summary.json.tmp", out_dir);
}

/* Creates summary.json.tmp before the run, with room for the summary
 * allocated (posix_fallocate; 8 KiB + 256 bytes an agent, more than a
 * summary takes), so that a log that fills the disk leaves room for the
 * summary that reports it.  Best effort: without it (a file system without
 * fallocate, a disk already full) write_summary writes as before. */
static void reserve_summary(const char *out_dir, int n)
{
    char path[1100], tmp[1110];
    summary_paths(out_dir, path, sizeof path, tmp, sizeof tmp);
    g_summary_fd = open(tmp, O_WRONLY | O_CREAT | O_TRUNC | O_CLOEXEC, 0666);
    if (g_summary_fd >= 0) {
        (void)posix_fallocate(g_summary_fd, 0, (off_t)8192 + (off_t)256 * n);
    }
}

static int write_summary(const plant_t *pl, const char *out_dir, const run_result_t *res, int logged,
                         int truth_every)
{
    char path[1100], tmp[1110];
    summary_paths(out_dir, path, sizeof path, tmp, sizeof tmp);
    FILE *f = g_summary_fd >= 0 ? fdopen(g_summary_fd, "w") : fopen(tmp, "w");
    if (!f) {
        fprintf(stderr, "dat-batch: cannot write %s: %s\n", tmp, strerror(errno));
        if (g_summary_fd >= 0) {
            close(g_summary_fd);
            unlink(tmp);
        }
        g_summary_fd = -1;
        return -1;
    }
    g_summary_fd = -1; /* f owns it */
    int sat[SCN_MAX_AGENTS];
    batch_saturations(sat);
    /* every agent's id.run is the run's number (main), the log's too */
    sil_summary_common(f, &g_scn, pl, (int)g_ba[0].id.run, res->status, "batch", DAT_ARITH_NAME, res->wall, res->cpu,
                       sat);
    fprintf(f, ",\n  \"truth_every\": %d", truth_every); /* the TRUTH stride (in the log, if written) */
    fprintf(f, ",\n  \"rejected\": 0,\n  \"rejected_by_plant\": 0,\n  \"rejected_per_agent\": [");
    for (int i = 0; i < g_scn.n; ++i) {
        fprintf(f, "%s0", i ? ", " : "");
    }
    /* the lockstep summary's per-reason counts: nothing crosses a network here, nothing is rejected */
    fputs("],\n  \"rejected_by_plant_reason\": {\"decode\": 0, \"run\": 0, \"agent\": 0, \"dim\": 0, "
          "\"step\": 0, \"nonfinite\": 0, \"hello\": 0},\n  \"rejected_by_reason_per_agent\": [", f);
    for (int i = 0; i < g_scn.n; ++i) {
        fprintf(f, "%s{", i ? ", " : "");
        for (int k = 0; k < DAT_REJ_COUNT; ++k) {
            fprintf(f, "%s\"%s\": 0", k ? ", " : "", dat_reject_names[k]);
        }
        fputc('}', f);
    }
    fprintf(f, "],\n  \"retransmits\": 0,\n  \"slowest_step\": null,\n  \"transport\": {\"kind\": \"none (in-process batch)\"},\n  \"log\": \"%s\",\n  \"truth_every_logged\": %d", logged ? "full" : "none",
            logged ? truth_every : 0);
    if (res->err[0]) {
        fputs(",\n  \"error\": ", f);
        sil_json_string(f, res->err);
    }
    fputs("\n}\n", f);
    /* (fflush and ftruncate: the room reserved beyond the summary goes) */
    int bad = fflush(f) != 0 || ferror(f) || ftruncate(fileno(f), ftello(f)) != 0;
    if (fclose(f) != 0 || bad || rename(tmp, path) != 0) {
        fprintf(stderr, "dat-batch: cannot write %s: %s\n", path, strerror(errno));
        unlink(tmp); /* no half-written summary left behind */
        return -1;
    }
    return 0;
}

static int cmp_double(const void *a, const void *b)
{
    double x = *(const double *)a, y = *(const double *)b;
    return (x > y) - (x < y);
}

/* One replay of the recording into reset cores: phase 1 for every agent,
 * then phase 2, step by step, as the run calls them (keep: phase 1 with
 * dat_filter_output_keep, whose results dat_step then reuses).  check:
 * compare every u_i with the run's; returns -1 if one differs. */
static int replay(const recording_t *rec, int keep, int check, volatile double *sink)
{
    const int n = g_scn.n;
    for (int i = 0; i < n; ++i) {
        dat_reset(&g_ba[i].core);
    }
    for (long k = 0; k < rec->steps; ++k) {
        const dat_sensors_t *sk = &rec->sensors[(size_t)k * (size_t)n];
        const dat_neighbor_w_t *nk = &rec->nw[(size_t)k * (size_t)n];
        dat_real_t w[DAT_MAX_DIM], u[DAT_MAX_DIM];
        for (int i = 0; i < n; ++i) {
            if (keep) {
                (void)dat_filter_output_keep(&g_ba[i].core, &sk[i], w);
            } else {
                (void)dat_filter_output(&g_ba[i].core, &sk[i], w);
            }
        }
        for (int i = 0; i < n; ++i) {
            (void)dat_step(&g_ba[i].core, &sk[i], &nk[i], u, w);
            if (check) {
                const double *want = &rec->u[((size_t)k * (size_t)n + (size_t)i) * DAT_MAX_DIM];
                for (int d = 0; d < g_scn.p; ++d) {
                    double got = dat_to_double(u[d]);
                    if (memcmp(&got, &want[d], sizeof got) != 0) {
                        fprintf(stderr, "dat-batch: --core-bench replay%s differs from the run at step %ld, agent %d\n",
                                keep ? " (keep)" : "", k, i);
                        return -1;
                    }
                }
            }
        }
        *sink += dat_to_double(u[0]);
    }
    return 0;
}

static double median(double *v, int len)
{
    qsort(v, (size_t)len, sizeof *v, cmp_double);
    return len % 2 ? v[len / 2] : 0.5 * (v[len / 2 - 1] + v[len / 2]);
}

/* --core-bench: record bench_steps steps, replay them into reset cores;
 * samples of the two phase-1 variants alternate (fair under noise). */
static int g_stdout_closed; /* fd 1 was closed at the start (now /dev/null) */

static int core_bench(long bench_steps, int repeat)
{
    const int n = g_scn.n;
    int rc = 1;
    if (bench_steps > g_scn.steps) {
        bench_steps = g_scn.steps;
    }
    recording_t rec = {.steps = bench_steps};
    size_t cells = (size_t)bench_steps * (size_t)n;
    rec.sensors = malloc(cells * sizeof *rec.sensors);
    rec.nw = malloc(cells * sizeof *rec.nw);
    rec.u = malloc(cells * DAT_MAX_DIM * sizeof *rec.u);
    double *samples = malloc(2 * (size_t)repeat * sizeof *samples);
    if (!rec.sensors || !rec.nw || !rec.u || !samples) {
        fprintf(stderr, "dat-batch: out of memory for --core-bench\n");
        goto out;
    }
    g_rec = &rec;
    plant_t pl;
    plant_init(&pl, &g_scn, g_pa);
    batch_log_t bl;
    batch_log_open(&bl, NULL, 0, n);
    run_result_t res;
    run(&pl, &bl, 0, bench_steps, 0, &res);
    g_rec = NULL;
    if (res.rc != 0) {
        fprintf(stderr, "dat-batch: %s\n", res.err[0] ? res.err : res.status);
        goto out;
    }
    /* enough replays per sample for >= ~2e5 agent-steps (some ms) */
    long per_replay = bench_steps * n;
    long inner = per_replay >= 200000 ? 1 : (200000 + per_replay - 1) / per_replay;
    volatile double sink = 0;
    if (replay(&rec, 0, 1, &sink) != 0 || replay(&rec, 1, 1, &sink) != 0) {
        goto out;
    }
    for (int s = 0; s < repeat; ++s) {
        for (int keep = 0; keep < 2; ++keep) {
            double t0 = sil_now();
            for (long r = 0; r < inner; ++r) {
                replay(&rec, keep, 0, &sink);
            }
            samples[keep * repeat + s] = 1e9 * (sil_now() - t0) / (double)(inner * per_replay);
        }
    }
    double *plain = samples, *kept = samples + repeat;
    double med = median(plain, repeat), med_keep = median(kept, repeat);
    printf("{\"scenario\": \"%s\", \"arith\": \"%s\", \"n\": %d, \"steps_recorded\": %ld, \"agent_steps_per_sample\": %ld, "
           "\"samples\": %d, \"ns_per_agent_step\": %.2f, \"ns_min\": %.2f, \"ns_max\": %.2f, "
           "\"ns_per_agent_step_keep\": %.2f, \"ns_min_keep\": %.2f}\n",
           g_scn.name, DAT_ARITH_NAME, n, bench_steps, inner * per_replay, repeat, med, plain[0],
           plain[repeat - 1], med_keep, kept[0]);
    /* the result is all it gives: one that cannot be written is a failure */
    if (fflush(stdout) != 0 || ferror(stdout) || g_stdout_closed) {
        fprintf(stderr, "dat-batch: --core-bench: cannot write the result to stdout: %s\n",
                g_stdout_closed ? "it is closed" : strerror(errno));
        rc = 1;
        goto out;
    }
    rc = 0;
out:
    free(rec.sensors);
    free(rec.nw);
    free(rec.u);
    free(samples);
    return rc;
}

static void usage(FILE *f)
{
    fprintf(f, "usage: dat-batch SCENARIO --out DIR [--truth-every N] [--no-log] [--log-control] [--progress S]\n"
                    "                 [--run ID]\n"
                    "       dat-batch SCENARIO --core-bench [--bench-steps S] [--repeat R]\n");
}

int main(int argc, char **argv)
{
    /* closed standard fds (dat-batch <&- >&- 2>&-): /dev/null, or log.lcm or
     * summary.json.tmp would be opened as fd 2 and get the run's messages */
    g_stdout_closed = (sil_std_fds_open() & 2) != 0;
    /* a closed stdout or stderr (a pipe into head, a closed terminal) must not
     * kill the run: writes to it fail with EPIPE and the run goes on */
    signal(SIGPIPE, SIG_IGN);
    /* Ctrl-C, SIGTERM, SIGHUP (a closed terminal): from the start, so that one
     * during the scenario's checks (long for a large run) is named and starts
     * nothing, and one during the run ends it as "interrupted", as dat-sil */
    sil_on_stop_signals(on_signal);
    const char *out_dir = NULL;
    long truth_every = 0, run_id = -1, bench_steps = 200, repeat = 31;
    int no_log = 0, bench = 0, log_control = 0;
    double progress_period = 0;
    static const struct option opts[] = {
        {"out", 1, 0, 'o'}, {"truth-every", 1, 0, 't'}, {"no-log", 0, 0, 'N'}, {"progress", 1, 0, 'p'},
        {"run", 1, 0, 'r'}, {"core-bench", 0, 0, 'B'}, {"log-control", 0, 0, 'L'}, {"bench-steps", 1, 0, 'S'}, {"repeat", 1, 0, 'R'},
        {"help", 0, 0, 'h'}, {0, 0, 0, 0},
    };
    int opt;
    while ((opt = getopt_long(argc, argv, "", opts, NULL)) != -1) {
        int bad = 0;
        switch (opt) {
        case 'o': out_dir = optarg; break;
        case 't': bad = sil_opt_long("dat-batch", "--truth-every", optarg, 1, 1000000000L, &truth_every); break;
        case 'N': no_log = 1; break;
        case 'p': bad = sil_opt_double("dat-batch", "--progress", optarg, 0, 1e6, &progress_period); break;
        case 'r': bad = sil_opt_long("dat-batch", "--run", optarg, 0, 0x7fffffffL, &run_id); break;
        case 'B': bench = 1; break;
        case 'L': log_control = 1; break;
        case 'S': bad = sil_opt_long("dat-batch", "--bench-steps", optarg, 1, 100000, &bench_steps); break;
        case 'R': bad = sil_opt_long("dat-batch", "--repeat", optarg, 1, 10000, &repeat); break;
        case 'h':
            usage(stdout);
            fputs("\nRuns SCENARIO (a .scn file) in one process: all n firmware cores and the plant, no IPC;\n"
                  "the same results as the lockstep SIL (dat-sil), byte for byte (docs/batch.md). Writes\n"
                  "DIR/log.lcm (HELLO, TRUTH, EVENT) and DIR/summary.json.\n"
                  "  --out DIR          run directory (created; refused while another run uses it)\n"
                  "  --truth-every N    TRUTH every N steps (default: the scenario's truth_every)\n"
                  "  --no-log           write no log.lcm (the metrics are the same)\n"
                  "  --log-control      also log every SENSOR/FILTER/COMMAND, as dat-sil --log-control\n"
                  "  --progress S       progress line every S s (default 0: none)\n"
                  "  --run ID           the run number in the channel names (default: the process id)\n"
                  "  --core-bench       host core step cost: a replay of the run's first steps, checked\n"
                  "                     bit for bit (--bench-steps S, default 200; --repeat R, default 31)\n"
                  "Exit: 0 run completed (see dat_achieved in summary.json), 1 the run failed (named),\n"
                  "2 bad scenario or option (nothing started), 130 interrupted.\n", stdout);
            return 0;
        default: usage(stderr); return 2;
        }
        if (bad) {
            return 2;
        }
    }
    if (optind + 1 != argc || (!bench && !out_dir)) {
        usage(stderr);
        return 2;
    }
    if (no_log && log_control) {
        fprintf(stderr, "dat-batch: --log-control logs the control messages into the log, which --no-log does not write\n");
        return 2;
    }
    if (bench && (out_dir || no_log || log_control || truth_every > 0)) {
        /* it writes nothing: an --out would be silently ignored */
        fprintf(stderr, "dat-batch: --core-bench writes no run: --out, --no-log, --log-control and --truth-every "
                        "are not for it\n");
        return 2;
    }
    char err[SCN_ERR_LEN];
    if (scenario_load(argv[optind], &g_scn, err, sizeof err) != 0) {
        fprintf(stderr, "%s\n", err);
        return 2;
    }
    if (agents_init(argv[optind]) != 0) {
        return 2;
    }
    if (plant_check_inputs(&g_scn, err, sizeof err) != 0) { /* a^r, r, v^r finite at every step */
        fprintf(stderr, "%s\n", err);
        return 2;
    }
    if (g_signal) {
        fprintf(stderr, "dat-batch: %s before the run started: nothing started\n", strsignal((int)g_signal));
        return 130;
    }
    if (bench) {
        /* it writes nothing but its result: a signal may end it at once */
        sil_on_stop_signals(SIG_DFL);
        return core_bench(bench_steps, (int)repeat);
    }
    char log_path[1100];
    snprintf(log_path, sizeof log_path, "%s/log.lcm", out_dir);
    /* the directory is this run's (another run's in it is refused); the
     * previous run's outputs go (log.lcm too: with --no-log no stale log is
     * left next to this summary, and one that cannot be removed, e.g. a
     * directory of that name, is refused before anything starts) */
    if (sil_claim_out_dir("dat-batch", out_dir, 1) != 0) {
        return 2;
    }
    int32_t run_no = (int32_t)(run_id >= 0 ? run_id : (long)(getpid() & 0x7fffffff));
    int te = truth_every > 0 ? (int)truth_every : g_scn.truth_every;
    for (int i = 0; i < g_scn.n; ++i) {
        g_ba[i].id.run = run_no;
        g_ba[i].filter.run = run_no; /* agents_init built it with run 0: phase1_fast sets only step and w */
    }
    /* a file size limit (ulimit -f) makes write(2) fail with EFBIG, which
     * stops the run as "log error" like a full disk, instead of SIGXFSZ
     * killing the process without a summary (before the writer thread is
     * made: a disposition is the process's) */
    signal(SIGXFSZ, SIG_IGN);

    fprintf(stderr, "dat-batch: %s: algorithm %d, n = %d, p = %d, %s graph, dt = %g s, %ld steps, %s; run %d\n",
            g_scn.name, g_scn.algorithm, g_scn.n, g_scn.p, g_scn.graph, g_scn.dt, g_scn.steps, DAT_ARITH_NAME,
            (int)run_no);
    batch_log_t bl;
    if (batch_log_open(&bl, no_log ? NULL : log_path, run_no, g_scn.n) != 0) {
        return 1;
    }
    reserve_summary(out_dir, g_scn.n);
    if (log_control && !no_log) {
        g_ctl_log = &bl;
    }
    plant_t pl;
    plant_init(&pl, &g_scn, g_pa);
    int rc = 0;
    /* the join: every agent's HELLO, then the start (what the SIL logs) */
    for (int i = 0; i < g_scn.n; ++i) {
        batch_log_hello(&bl, &g_scn, i, DAT_ARITH_NAME);
    }
    batch_log_event(&bl, 0, "start", "");
    run_result_t res;
    run(&pl, &bl, no_log ? 0 : te, -1, progress_period, &res);
    rc = res.rc;
    if (res.err[0]) {
        fprintf(stderr, "dat-batch: %s: %s\n", rc == 130 ? "interrupted" : "FAILED", res.err);
    }
    batch_log_event(&bl, pl.step, rc ? "abort" : "end", res.status);
    if (batch_log_close(&bl) != 0) {
        if (rc == 0) {
            res.status = "log error";
            rc = 1;
        }
    }
    if (strcmp(res.status, "log error") == 0 && !res.err[0] && batch_log_failure(&bl)) {
        /* the summary says why (it already said "log error") */
        snprintf(res.err, sizeof res.err, "cannot write log.lcm: %s", batch_log_failure(&bl));
    }
    if (write_summary(&pl, out_dir, &res, !no_log, te) != 0 && rc == 0) {
        rc = 1;
    }
    int sat[SCN_MAX_AGENTS];
    batch_saturations(sat);
    sil_warn_saturations("dat-batch", &g_scn, sat);
    fprintf(stderr, "dat-batch: %s: %ld steps in %.3f s, rtf %.1f%s%s%s\n", res.status, pl.step, res.wall,
            res.wall > 0 ? (double)pl.step * g_scn.dt / res.wall : 0.0, no_log ? " (no log)" : "",
            rc ? "; outputs so far in " : "", rc ? out_dir : "");
    return rc;
}
