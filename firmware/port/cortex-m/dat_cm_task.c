/*
 * dat_cm_task.c - the periodic DAT task of the Cortex-M port (see dat_cm.h).
 * Hardware-free: it talks to the outside only through dat_link.h.
 */
#include "dat_cm.h"

#include <string.h>

#include "dat_command_t.h"
#include "dat_event_t.h"
#include "dat_filter_t.h"
#include "dat_hello_t.h"
#include "dat_link.h"

/* The neighbour masks (w_mask, try_step's all) hold one bit per neighbour
 * slot and shift 1u by num_neighbors: defined only below unsigned's width. */
_Static_assert(DAT_MAX_NEIGHBORS < 32 && sizeof(unsigned) * 8u >= 32u,
               "dat_cm_task.c: the neighbour bitmasks need DAT_MAX_NEIGHBORS <= 31");

/* Byte offsets in an encoded dat_sensor_t: hash 8, run 4, step 8, t 8,
 * agent 4, dim 1, num_neighbors 1, neighbor[n] 4n, then the doubles
 * rel_pos[n][3], pos, vel, r, vr, ar (3n + 15 of them) to the end. */
#define SENSOR_T_OFFSET 20
#define SENSOR_NUM_NEIGHBORS_OFFSET 33
/* dat_filter_t: hash 8, run 4, step 8, agent 4, dim 1, then w[3] to the end. */
#define FILTER_W_DOUBLES 3u

static int64_t payload_hash(const uint8_t *p)
{
    uint64_t h = 0;
    for (unsigned i = 0; i < 8; ++i) {
        h = (h << 8) | p[i];
    }
    return (int64_t)h;
}

/* Any of the n big-endian IEEE 754 doubles at p is NaN or +-Inf (exponent
 * all ones): read on the wire bytes, before any conversion. */
static __attribute__((noinline)) int any_nonfinite(const uint8_t *p, unsigned n)
{
    for (; n > 0u; --n, p += 8) {
        if ((p[0] & 0x7fu) == 0x7fu && (p[1] & 0xf0u) == 0xf0u) {
            return 1;
        }
    }
    return 0;
}

/* A rejected message (README.md, "Messages the task rejects"): counted in
 * the int32 `rejected` that COMMAND carries, which sticks at INT32_MAX (as the
 * saturation count does) instead of overflowing: undefined behaviour, and a
 * negative count on the wire, after 2^31 rejections of a long-running link. */
static __attribute__((noinline)) void count_rejected(dat_cm_task_t *task)
{
    task->rejected += task->rejected != INT32_MAX;
}

dat_err_t dat_cm_task_init(dat_cm_task_t *task, const dat_cm_config_t *cfg)
{
    if (task == NULL || cfg == NULL) {
        return DAT_ERR_NULL;
    }
    /* zeroed byte by byte through a volatile lvalue (as startup_cm.c zeroes
     * .bss): a memset call, or a loop the compiler turns into one, would
     * link newlib's memset (160 B of the M3's flash) for this alone */
    volatile unsigned char *zero = (volatile unsigned char *)task;
    for (size_t i = 0; i < sizeof(*task); ++i) {
        zero[i] = 0u;
    }
    task->cfg = *cfg;
    task->run = cfg->run;
    task->status = dat_init(&task->agent, &cfg->core);
    /* N_i as the plant lists it in every SENSOR (ascending ids, not i):
     * another order never matches (sensor_matches), a repeated id never
     * completes the step's filters (w_mask), so either would leave the task
     * waiting without a word; refused here as the POSIX agent refuses them */
    if (task->status == DAT_OK) {
        if (cfg->agent_id < 0) {
            task->status = DAT_ERR_NEIGHBORS;
        }
        int32_t prev = -1; /* ascending from 0: also refuses a negative id */
        for (unsigned j = 0; j < cfg->core.num_neighbors; ++j) {
            const int32_t nb = cfg->neighbor_id[j];
            if (nb <= prev || nb == cfg->agent_id) {
                task->status = DAT_ERR_NEIGHBORS;
            }
            prev = nb;
        }
    }
    dat_frame_rx_init(&task->rx);
    return (dat_err_t)task->status;
}

static void send_frame(dat_cm_task_t *task, int payload_len)
{
    if (payload_len > 0) {
        dat_link_write(task->tx, dat_frame_seal(task->tx, (size_t)payload_len));
    }
}

#define TX_ARGS(task) (task)->tx, DAT_FRAME_HEADER, (int)(sizeof((task)->tx) - DAT_FRAME_OVERHEAD)

static void send_hello(dat_cm_task_t *task)
{
    dat_hello_t m;
    m.run = task->cfg.run;
    m.agent = task->cfg.agent_id;
    m.pid = 0;
    m.algorithm = (int8_t)task->cfg.core.algorithm;
    m.dim = (int8_t)task->cfg.core.dim;
    m.num_neighbors = (int8_t)task->cfg.core.num_neighbors;
    m.neighbor = task->cfg.neighbor_id;
    m.arith = (char *)DAT_ARITH_NAME;
    send_frame(task, dat_hello_t_encode(TX_ARGS(task), &m));
}

static void send_filter_k(dat_cm_task_t *task, int64_t step)
{
    dat_filter_t m;
    m.run = task->run;
    m.step = step;
    m.agent = task->cfg.agent_id;
    m.dim = (int8_t)task->cfg.core.dim;
    for (unsigned k = 0; k < 3; ++k) {
        m.w[k] = (k < DAT_MAX_DIM) ? dat_to_double(task->w[k]) : 0.0;
    }
    send_frame(task, dat_filter_t_encode(TX_ARGS(task), &m));
}

static void send_filter(dat_cm_task_t *task)
{
    send_filter_k(task, task->step);
}

static void send_command_k(dat_cm_task_t *task, int64_t step, const dat_real_t u[DAT_MAX_DIM],
                           int32_t status)
{
    dat_command_t m;
    m.run = task->run;
    m.step = step;
    m.agent = task->cfg.agent_id;
    m.dim = (int8_t)task->cfg.core.dim;
    for (unsigned k = 0; k < 3; ++k) {
        m.u[k] = (k < DAT_MAX_DIM) ? dat_to_double(u[k]) : 0.0;
        m.w[k] = (k < DAT_MAX_DIM) ? dat_to_double(task->w[k]) : 0.0;
    }
    m.status = status;
    m.saturations = dat_saturations_i32(&task->agent); /* clamped to INT32_MAX, never negative */
    m.rejected = task->rejected;
    send_frame(task, dat_command_t_encode(TX_ARGS(task), &m));
}

static void send_command(dat_cm_task_t *task, const dat_real_t u[DAT_MAX_DIM])
{
    send_command_k(task, task->step, u, task->status);
}

/* The end of step k, once its sensor is in and (Algorithm 1) every
 * neighbour's w_j(k): phase 2 (dat_step), COMMAND(k) out.  It is kept, with
 * whether FILTER(k) went out, for a repeated SENSOR(k), which gets the same
 * answer.  The inputs are finite (non-finite messages are rejected before
 * they are stored), so dat_step does not refuse them; if it still returned
 * an error, COMMAND(k) would carry it (status < 0, u = 0 from the core). */
static void try_step(dat_cm_task_t *task)
{
    const uint32_t all = (1u << task->cfg.core.num_neighbors) - 1u;
    const int alg1 = task->cfg.core.algorithm == DAT_ALG1_VEL_FREE;
    if (!task->have_sensor || (alg1 && task->w_mask != all)) {
        return;
    }
    dat_real_t u[DAT_MAX_DIM];
    task->status = dat_step(&task->agent, &task->sensors, alg1 ? &task->neighbor_w : NULL, u, NULL);
    send_command(task, u);
    for (unsigned k = 0; k < DAT_MAX_DIM; ++k) {
        task->last_u[k] = u[k];
    }
    task->last_filter = (uint8_t)alg1; /* Algorithm 1 sent FILTER(k) in phase 1 */
    task->have_last = 1;
    task->step++;
    task->have_sensor = 0;
    task->w_mask = 0;
}

/* The wire's doubles -> the core's arithmetic.  rel: the relative positions,
 * in their own format (dat_relpos_t, the same C type as dat_real_t in every
 * build; one function for both, so that the image holds one copy of the
 * conversion).  A value beyond the format (fixed point: |x_i - x_j| >= 2048 m
 * in Q11.20, |v| >= 65536 in Q16.15) is clamped and counted in the agent's
 * saturation counter, the one COMMAND reports (docs/fixed-point.md); the
 * float build counts only a value beyond +-FLT_MAX, the double build never. */
_Static_assert(_Generic((dat_relpos_t)0, dat_real_t: 1, default: 0), "dat_relpos_t is dat_real_t's type");
static void copy_vec_(dat_cm_task_t *task, dat_real_t dst[DAT_MAX_DIM], const double src[3], unsigned dim,
                      int rel)
{
    dat_satcount_t sat = 0;
    for (unsigned k = 0; k < DAT_MAX_DIM; ++k) {
        dst[k] = (k >= dim) ? dat_zero()
                            : (rel ? dat_relpos_from_double_sat(src[k], &sat) : dat_from_double_sat(src[k], &sat));
    }
    dat_add_saturations(&task->agent, sat); /* sticks at its maximum, as the core's own count */
}

/* Run, agent, shape and neighbour list are ours (the step is checked apart). */
static int sensor_matches(const dat_cm_task_t *task, const dat_sensor_t *m)
{
    const dat_config_t *c = &task->cfg.core;
    if ((task->run >= 0 && m->run != task->run) || m->agent != task->cfg.agent_id ||
        m->dim != (int8_t)c->dim || m->num_neighbors != (int8_t)c->num_neighbors) {
        return 0;
    }
    for (unsigned j = 0; j < c->num_neighbors; ++j) {
        if (m->neighbor[j] != task->cfg.neighbor_id[j]) {
            return 0;
        }
    }
    return 1;
}

static void on_sensor(dat_cm_task_t *task, const uint8_t *payload, uint16_t len)
{
    /* lcm-gen allocates num_neighbors-sized arrays: refuse what the arena
     * (sized for DAT_MAX_NEIGHBORS) cannot hold before decoding.  Trailing
     * bytes after the message are refused, and so is a NaN or Inf in any of
     * its doubles, also one the algorithm does not read (t; pos, vel, r, vr
     * for Algorithm 1; components beyond dim), before the step is looked at:
     * rejected, not answered (also as a repeat), not used - the POSIX port's
     * rule (dat_port_sensors_from_msg_sat; README.md here, "Messages the
     * task rejects").  The decode consumed exactly len bytes, so the 3n + 15
     * doubles after t are the message's last bytes. */
    const int8_t n = len > SENSOR_NUM_NEIGHBORS_OFFSET ? (int8_t)payload[SENSOR_NUM_NEIGHBORS_OFFSET] : -1;
    const unsigned nd = 3u * (unsigned)n + 15u;
    dat_lcm_arena_reset();
    if (len <= SENSOR_NUM_NEIGHBORS_OFFSET || n < 0 || n > DAT_MAX_NEIGHBORS ||
        dat_sensor_t_decode(payload, 0, len, &task->msg) != (int)len || !sensor_matches(task, &task->msg) ||
        any_nonfinite(payload + SENSOR_T_OFFSET, 1u) || any_nonfinite(payload + len - 8u * nd, nd)) {
        count_rejected(task);
        return;
    }
    const dat_sensor_t *m = &task->msg;
    if (m->step == task->step && task->have_sensor) {
        /* a repeat of the step in progress: we are alive, waiting for neighbours */
        send_filter(task);
        const dat_real_t zero[DAT_MAX_DIM] = {0};
        send_command_k(task, task->step, zero, DAT_CM_STATUS_WAITING);
        return;
    }
    if (task->have_last && !task->have_sensor && m->step == task->step - 1) {
        /* a repeat of the step just done: the same answer again, FILTER(k)
         * only if it went out (Algorithm 1); task->status is still step k's */
        if (task->last_filter) {
            send_filter_k(task, m->step);
        }
        send_command_k(task, m->step, task->last_u, task->status);
        return;
    }
    if (m->step != task->step || task->have_sensor) {
        count_rejected(task);
        return;
    }
    const unsigned dim = task->cfg.core.dim;
    /* The run is ours from here on (latched now if cfg.run was -1): a
     * neighbour's early FILTER(0) of another run, taken while the run was
     * unknown, is dropped and counted rejected, as the POSIX port would
     * have rejected it on arrival (once latched, every slot has our run).
     * The core reads rows j < |N_i| and components k < p of x_i - x_j
     * alone (dat.c's phase 1), so only those are converted. */
    const int latching = task->run < 0;
    task->run = m->run;
    for (unsigned j = 0; j < (unsigned)n; ++j) {
        if ((task->w_mask >> j) & 1u) {
            if (task->w_run[j] != m->run) {
                task->w_mask &= ~(1u << j);
                count_rejected(task);
            } else if (latching) {
                /* an early FILTER of this run: its saturations count now that it is used */
                dat_add_saturations(&task->agent, task->w_sat[j]);
            }
        }
        copy_vec_(task, task->sensors.rel_pos[j], m->rel_pos[j], dim, 1);
    }
    /* x_i, v_i, r_i, v_i^r: Algorithm 2 only (ini-free-fil-in, ini-free-control);
     * Algorithm 1 reads x_i - x_j and a_i^r alone, so nothing else of the
     * message is converted (the fields stay 0 from dat_cm_task_init), nor
     * counted if it is beyond the format (as the POSIX port,
     * dat_port_sensors_from_msg_sat) */
    if (task->cfg.core.algorithm == DAT_ALG2_INI_FREE) {
        copy_vec_(task, task->sensors.pos, m->pos, dim, 0);
        copy_vec_(task, task->sensors.vel, m->vel, dim, 0);
        copy_vec_(task, task->sensors.r, m->r, dim, 0);
        copy_vec_(task, task->sensors.vr, m->vr, dim, 0);
    }
    copy_vec_(task, task->sensors.ar, m->ar, dim, 0);

    /* Phase 1: publish w_i(k) (vel-free-fil) for the neighbours.  The
     * inputs are finite (checked above; a clamped value is finite), so the
     * core does not refuse them (it refuses nothing else in phase 1); if it
     * did, the message would be rejected like one with a NaN: no FILTER(k),
     * the step still to do.  A w_i(k) that overflowed (float, an unstable
     * loop) goes out, the neighbours refuse it, and dat_step refuses u_i(k):
     * COMMAND(k) carries that error (try_step). */
    if (dat_filter_output_keep(&task->agent, &task->sensors, task->w) != DAT_OK) {
        count_rejected(task);
        return;
    }
    task->have_sensor = 1;
    if (task->cfg.core.algorithm == DAT_ALG1_VEL_FREE) {
        send_filter(task);
    }
    try_step(task);
}

static void on_filter(dat_cm_task_t *task, const uint8_t *payload, uint16_t len)
{
    /* Rejected (counted, not used), as by the POSIX port
     * (dat_port_w_from_msg_sat): bytes after the message, another run, a
     * step other than ours, another p, a NaN or Inf in w (any of its three
     * components), a sender that is not our neighbour.  A rejected FILTER
     * leaves the slot waiting for a good copy. */
    dat_filter_t m;
    if (dat_filter_t_decode(payload, 0, len, &m) != (int)len || (task->run >= 0 && m.run != task->run) ||
        m.step != task->step || m.dim != (int8_t)task->cfg.core.dim ||
        any_nonfinite(payload + len - 8u * FILTER_W_DOUBLES, FILTER_W_DOUBLES)) {
        count_rejected(task);
        return;
    }
    for (unsigned j = 0; j < task->cfg.core.num_neighbors; ++j) {
        if (task->cfg.neighbor_id[j] == m.agent) {
            if ((task->w_mask >> j) & 1u) {
                /* A second FILTER(k) of this neighbour: the first copy is
                 * kept (POSIX port).  Before the run is latched the slot's
                 * copy may be of another run: a copy of a different run
                 * replaces it, the one displaced is counted rejected. */
                if (task->w_run[j] == m.run) {
                    return;
                }
                count_rejected(task);
            }
            /* Before the latch the copy may be of another run, dropped at the latch: its
             * saturations (at most p) wait in w_sat[j], counted only if it is kept (on_sensor) */
            const dat_satcount_t before = task->agent.saturations;
            copy_vec_(task, task->neighbor_w[j], m.w, task->cfg.core.dim, 0);
            if (task->run < 0) {
                task->w_sat[j] = (uint8_t)(task->agent.saturations - before);
                task->agent.saturations = before;
            }
            task->w_run[j] = m.run;
            task->w_mask |= 1u << j;
            try_step(task);
            return;
        }
    }
    count_rejected(task); /* not our neighbour's */
}

static uint32_t be32(const uint8_t *p)
{
    return ((uint32_t)p[0] << 24) | ((uint32_t)p[1] << 16) | ((uint32_t)p[2] << 8) | (uint32_t)p[3];
}

/* p[0..n) equals the string s with its NUL (no strcmp: newlib's costs 442 B
 * of the M3's flash). */
static int bytes_equal(const uint8_t *p, uint32_t n, const char *s)
{
    for (uint32_t i = 0; i < n; ++i) {
        if (p[i] != (uint8_t)s[i]) {
            return 0;
        }
        if (s[i] == '\0') {
            return i + 1u == n;
        }
    }
    return 0;
}

/* dat_event_t: hash 8, run int32, step int64, kind string (int32 length with
 * the NUL, then the bytes), reason string.  Only run and kind are needed, so
 * they are read in place (lcm-gen's decoder would allocate both strings). */
static void on_event(dat_cm_task_t *task, const uint8_t *payload, uint16_t len)
{
    if (len < 8u + 4u + 8u + 4u) {
        count_rejected(task);
        return;
    }
    const int32_t run = (int32_t)be32(payload + 8);
    const uint32_t klen = be32(payload + 20);
    if (klen < 1u || klen > (uint32_t)len - 24u || payload[24u + klen - 1u] != 0u) {
        count_rejected(task);
        return;
    }
    /* run < 0: no run latched yet (the first SENSOR latches it), so an event
     * cannot be this run's: a previous run's "end" must not stop the task
     * before its run has begun */
    if (task->run < 0 || run != task->run) {
        count_rejected(task);
        return;
    }
    const uint8_t *kind = payload + 24;
    if (bytes_equal(kind, klen, "end")) {
        task->stopped = 1;
    } else if (bytes_equal(kind, klen, "abort")) {
        task->stopped = 2;
    }
}

void dat_cm_task_on_payload(dat_cm_task_t *task, const uint8_t *payload, uint16_t len)
{
    if (len < 8) {
        count_rejected(task);
        return;
    }
    const int64_t hash = payload_hash(payload);
    if (hash == DAT_CM_EVENT_HASH) {
        on_event(task, payload, len);
        return;
    }
    if (task->stopped) {
        return; /* the run is over: nothing more to do */
    }
    if (hash == __dat_sensor_t_get_hash()) {
        on_sensor(task, payload, len);
    } else if (hash == __dat_filter_t_get_hash()) {
        on_filter(task, payload, len);
    }
    /* Anything else (events, other agents' commands) is not for the agent. */
}

void dat_cm_task_tick(dat_cm_task_t *task)
{
    uint8_t chunk[32];
    size_t n;
    while ((n = dat_link_read(chunk, sizeof(chunk))) > 0) {
        for (size_t i = 0; i < n; ++i) {
            const uint16_t len = dat_frame_rx_feed(&task->rx, chunk[i]);
            if (len > 0) {
                dat_cm_task_on_payload(task, task->rx.payload, len);
            }
        }
    }
    /* Join handshake: announce ourselves until the plant's step 0 arrives. */
    if (!task->stopped && task->step == 0 && !task->have_sensor &&
        task->ticks % DAT_CM_HELLO_TICKS == 0u) {
        send_hello(task);
    }
    task->ticks++;
}
