/*
 * test_ports.c - CMocka unit tests of the two ports' message handling on the
 * host, in the arithmetic of the build (-DDAT_ARITH_DOUBLE / _FLOAT / _FIXED;
 * the Cortex-M3 image is fixed point, the M4F float):
 *
 *  - the Cortex-M port's periodic task (firmware/port/cortex-m/dat_cm_task.c)
 *    through its entry point for a received payload, dat_cm_task_on_payload();
 *    the link (dat_link.h) is this file's: every frame the task sends is
 *    parsed back (dat_frame.c) and decoded;
 *  - the Cortex-M byte framing itself (dat_frame.c): lengths, resync, check
 *    bytes;
 *  - the POSIX port's wire-to-core conversions (firmware/port/posix/
 *    dat_port_posix.c).
 *
 * Built by tests/unit/ports.mk, with lcm-gen's code (no pubsub) whose
 * malloc/free go to the port's own arena (firmware/port/cortex-m/lcm_arena.c,
 * linked in; tests/fuzz/cm_arena_host.h), as on the target.  The step protocol under test is dat.h's two-phase step (phase 1
 * (vel-free-fil) w_i(k), phase 2 (vel-free-control) u_i(k)); the conversion
 * tests hold the ports to docs/fixed-point.md: a finite wire value beyond the
 * core's format (Q11.20 for x_i - x_j: |x| < 2048 m; Q16.15 otherwise) is
 * clamped and counted in the agent's saturations, the floating-point builds
 * never count.
 */
#include <float.h>
#include <math.h>
#include <setjmp.h>
#include <stdarg.h>
#include <stddef.h>
#include <stdint.h>
#include <string.h>

#include <cmocka.h>

#include "dat/dat.h"
#include "dat_cm.h"
#include "dat_command_t.h"
#include "dat_event_t.h"
#include "dat_filter_t.h"
#include "dat_frame.h"
#include "dat_hello_t.h"
#include "dat_link.h"
#include "dat_port_posix.h"
#include "dat_sensor_t.h"

#define RUN 7
#define FAR 3000.0 /* m: beyond Q11.20's +-2048 m */

/* ------------------------------------------------ the link: what the task sent */

static dat_frame_rx_t tx_rx;
static dat_filter_t sent_f[4];
static dat_command_t sent_c[4];
static unsigned nf, nc, n_other;
static uint8_t sent_other[256]; /* the last other payload (a hello) */
static uint16_t sent_other_len;

void dat_link_init(void) {}

/* What the link has received for the task (empty unless a test queues
 * frames with link_queue_*): dat_link_read hands it out, up to max a call. */
static uint8_t link_in[1024];
static size_t link_in_len, link_in_pos;

size_t dat_link_read(uint8_t *buf, size_t max)
{
    size_t n = link_in_len - link_in_pos;
    if (n > max) {
        n = max;
    }
    memcpy(buf, link_in + link_in_pos, n);
    link_in_pos += n;
    return n;
}

void dat_link_write(const uint8_t *buf, size_t n)
{
    for (size_t i = 0; i < n; ++i) {
        const uint16_t len = dat_frame_rx_feed(&tx_rx, buf[i]);
        if (len == 0) {
            continue;
        }
        dat_filter_t f;
        dat_command_t c;
        if (dat_filter_t_decode(tx_rx.payload, 0, len, &f) == (int)len) {
            assert_true(nf < 4);
            sent_f[nf++] = f;
        } else if (dat_command_t_decode(tx_rx.payload, 0, len, &c) == (int)len) {
            assert_true(nc < 4);
            sent_c[nc++] = c;
        } else {
            n_other++; /* hello */
            assert_true(len <= sizeof sent_other);
            memcpy(sent_other, tx_rx.payload, len);
            sent_other_len = len;
        }
    }
}

static void sent_reset(void)
{
    nf = nc = n_other = 0;
}

/* ------------------------------------------------ fixtures */

static dat_cm_task_t task;

/* Agent 0 of a ring, neighbours 1 and 3, p = 2, paper case 1's gains, run RUN. */
static void task_config(dat_algorithm_t alg, dat_cm_config_t *out)
{
    dat_cm_config_t cfg;
    memset(&cfg, 0, sizeof cfg);
    cfg.run = RUN;
    cfg.agent_id = 0;
    cfg.neighbor_id[0] = 1;
    cfg.neighbor_id[1] = 3;
    cfg.core.algorithm = alg;
    cfg.core.dim = 2;
    cfg.core.num_neighbors = 2;
    cfg.core.alpha = dat_from_double(20.0);
    cfg.core.beta = dat_from_double(400.0);
    cfg.core.gamma = dat_from_double(5.0);
    cfg.core.kappa = dat_from_double(1.0);
    cfg.core.dt = dat_from_double(0.001);
    cfg.core.dt_fine = dat_dt_from_double(0.001);
    cfg.core.boundary_eps = dat_zero();
    *out = cfg;
}

/* The task of task_config(alg), initialised with run `run` (-1: any). */
static void task_start_run(dat_algorithm_t alg, int32_t run)
{
    dat_cm_config_t cfg;
    task_config(alg, &cfg);
    cfg.run = run;
    assert_int_equal(dat_cm_task_init(&task, &cfg), DAT_OK);
    dat_frame_rx_init(&tx_rx);
    sent_reset();
}

static void task_start(dat_algorithm_t alg) { task_start_run(alg, RUN); }

static uint8_t payload[DAT_FRAME_MAX_PAYLOAD + 8u];

/* SENSOR(step) for agent 0 (neighbours 1 and 3): x_0 - x_1 = (rel00, 0.25),
 * x_0 - x_3 = (-0.5, 0.125), a^r = (ar0, 0.0625), the rest 0.  The message
 * points into the static rows below (valid until the next call). */
static int32_t sensor_nb[2];
static double sensor_rel[2][3];
static double *sensor_rows[2];
static dat_sensor_t sensor_msg;

static dat_sensor_t *sensor_message(int64_t step, double rel00, double ar0)
{
    const double rel[2][3] = {{rel00, 0.25, 0.0}, {-0.5, 0.125, 0.0}};
    memcpy(sensor_rel, rel, sizeof rel);
    sensor_nb[0] = 1;
    sensor_nb[1] = 3;
    sensor_rows[0] = sensor_rel[0];
    sensor_rows[1] = sensor_rel[1];
    dat_sensor_t *m = &sensor_msg;
    memset(m, 0, sizeof *m);
    m->run = RUN;
    m->step = step;
    m->t = 0.001 * (double)step;
    m->agent = 0;
    m->dim = 2;
    m->num_neighbors = 2;
    m->neighbor = sensor_nb;
    m->rel_pos = sensor_rows;
    m->ar[0] = ar0;
    m->ar[1] = 0.0625;
    return m;
}

/* sensor_message(step, rel00, ar0) to the task, with extra trailing zero bytes after it. */
static void send_sensor(int64_t step, double rel00, double ar0, unsigned extra)
{
    const int n = dat_sensor_t_encode(payload, 0, (int)sizeof(payload) - 8, sensor_message(step, rel00, ar0));
    assert_true(n > 0);
    memset(payload + n, 0, extra);
    dat_cm_task_on_payload(&task, payload, (uint16_t)((unsigned)n + extra));
}

/* FILTER(step) of agent `from` of run `run`: w_j = (w0, -0.25, w2). */
static dat_filter_t filter_message(int32_t run, int64_t step, int32_t from, double w0, double w2)
{
    dat_filter_t m;
    memset(&m, 0, sizeof m);
    m.run = run;
    m.step = step;
    m.agent = from;
    m.dim = 2;
    m.w[0] = w0;
    m.w[1] = -0.25;
    m.w[2] = w2;
    return m;
}

/* The encoded *m to the task, with extra trailing zero bytes after it. */
static void send_filter_msg(const dat_filter_t *m, unsigned extra)
{
    const int n = dat_filter_t_encode(payload, 0, (int)sizeof(payload) - 8, m);
    assert_true(n > 0);
    memset(payload + n, 0, extra);
    dat_cm_task_on_payload(&task, payload, (uint16_t)((unsigned)n + extra));
}

/* FILTER(step) of neighbour `from`: w_j = (w0, -0.25); extra trailing bytes. */
static void send_filter(int64_t step, int32_t from, double w0, unsigned extra)
{
    const dat_filter_t m = filter_message(RUN, step, from, w0, 0.0);
    send_filter_msg(&m, extra);
}

/* The encoded *m to the task (no trailing bytes). */
static void send_sensor_msg(const dat_sensor_t *m)
{
    const int n = dat_sensor_t_encode(payload, 0, (int)sizeof(payload) - 8, m);
    assert_true(n > 0);
    dat_cm_task_on_payload(&task, payload, (uint16_t)n);
}

/* FILTER(k) of both neighbours, 1 then 3: w_1 = (0.125, -0.25), w_3 = (-0.375, -0.25). */
static void send_neighbor_filters(int64_t k)
{
    send_filter(k, 1, 0.125, 0);
    send_filter(k, 3, -0.375, 0);
}

/* Step k of Algorithm 1 done: the sensor, both neighbours' filters. */
static void step_done(int64_t k)
{
    sent_reset();
    send_sensor(k, 1.5, 0.5, 0);
    send_neighbor_filters(k);
    assert_int_equal(nf, 1);
    assert_int_equal(nc, 1);
    assert_int_equal(sent_c[0].step, k);
    assert_int_equal(sent_c[0].status, 0);
}

static dat_port_ident_t posix_ident(void)
{
    dat_port_ident_t id;
    memset(&id, 0, sizeof id);
    id.run = RUN;
    id.id = 0;
    id.n = 4;
    id.num_neighbors = 2;
    id.neighbor[0] = 1;
    id.neighbor[1] = 3;
    id.dim = 2;
    return id;
}

/* The POSIX port's conversion of SENSOR m for posix_ident() with Algorithm
 * alg, into scratch sensors with a saturation count from 0, for the tests
 * that look only at its result (0 accepted, -1 refused) and at the reason
 * *why (DAT_REJ_COUNT unless the port sets it). */
static int posix_sensor_result(dat_algorithm_t alg, const dat_sensor_t *m, dat_reject_t *why)
{
    dat_port_ident_t id = posix_ident();
    id.algorithm = alg;
    dat_sensors_t s;
    dat_satcount_t sat = 0;
    *why = DAT_REJ_COUNT;
    return dat_port_sensors_from_msg_sat(&id, m, &s, &sat, why);
}

/* The same for FILTER m (posix_ident(); the result is the neighbour's slot or -1). */
static int posix_filter_result(const dat_filter_t *m, dat_reject_t *why)
{
    const dat_port_ident_t id = posix_ident();
    dat_real_t w[DAT_MAX_DIM];
    dat_satcount_t sat = 0;
    *why = DAT_REJ_COUNT;
    return dat_port_w_from_msg_sat(&id, m, w, &sat, why);
}

/* A rejected message: counted (rejected went up by one), nothing sent, step
 * k still to do. */
static void assert_rejected(int64_t k, int32_t rejected_before)
{
    assert_int_equal(task.rejected, rejected_before + 1);
    assert_int_equal(nf + nc + n_other, 0);
    assert_int_equal(task.step, k);
    assert_int_equal(task.have_sensor, 0);
}

/* u_0(0) of step_done(0) on a fresh task (Algorithm 1, run RUN). */
static void reference_u0(double u[2])
{
    task_start(DAT_ALG1_VEL_FREE);
    step_done(0);
    u[0] = sent_c[0].u[0];
    u[1] = sent_c[0].u[1];
}

/* The one COMMAND sent: status 0 and u bit for bit u_ref. */
static void assert_command_u(const double u[2])
{
    assert_int_equal(nc, 1);
    assert_int_equal(sent_c[0].status, 0);
    assert_true(sent_c[0].u[0] == u[0]);
    assert_true(sent_c[0].u[1] == u[1]);
}

/* ======================================== Cortex-M task: configuration and events */

/* N_i must be ascending ids other than i (the plant's order): {3, 1} would
 * never match a SENSOR, {1, 1} never complete a step's filters, so the task
 * refuses them, and a self or negative id, at init. */
static void test_cm_init_refuses_bad_neighbor_list(void **state)
{
    (void)state;
    const int32_t bad[][2] = {{3, 1}, {1, 1}, {0, 3}, {-1, 3}};
    for (size_t k = 0; k < sizeof bad / sizeof bad[0]; ++k) {
        dat_cm_config_t cfg;
        task_config(DAT_ALG1_VEL_FREE, &cfg);
        cfg.neighbor_id[0] = bad[k][0];
        cfg.neighbor_id[1] = bad[k][1];
        assert_int_equal(dat_cm_task_init(&task, &cfg), DAT_ERR_NEIGHBORS);
    }
    dat_cm_config_t cfg;
    task_config(DAT_ALG1_VEL_FREE, &cfg);
    cfg.agent_id = -1;
    assert_int_equal(dat_cm_task_init(&task, &cfg), DAT_ERR_NEIGHBORS);
}

/* EVENT `kind` of run `run` to the task. */
static void send_event(int32_t run, const char *kind)
{
    dat_event_t m;
    memset(&m, 0, sizeof m);
    m.run = run;
    m.step = 0;
    m.kind = (char *)kind;
    m.reason = (char *)"";
    const int n = dat_event_t_encode(payload, 0, (int)sizeof(payload) - 8, &m);
    assert_true(n > 0);
    dat_cm_task_on_payload(&task, payload, (uint16_t)n);
}

/* With run = -1 (the production image) the task takes the run of its first
 * SENSOR.  An EVENT before that (a previous run's "end") is not this run's:
 * rejected, and the run that follows is served; after the latch, its own
 * run's "end" stops the task and another run's is rejected. */
static void test_cm_event_before_run_latched_is_rejected(void **state)
{
    (void)state;
    task_start_run(DAT_ALG1_VEL_FREE, -1);
    send_event(RUN - 1, "end");
    assert_int_equal(task.stopped, 0);
    assert_int_equal(task.rejected, 1);
    step_done(0); /* SENSOR(0) of run RUN: FILTER and COMMAND */
    assert_int_equal(task.run, RUN);
    send_event(RUN - 1, "end");
    assert_int_equal(task.stopped, 0);
    assert_int_equal(task.rejected, 2);
    send_event(RUN, "end");
    assert_int_equal(task.stopped, 1);
}

/* ======================================== Cortex-M task: non-finite messages */

/* A SENSOR(k) with a^r NaN (k > 0) is rejected, as by the POSIX port (the
 * same message: DAT_REJ_NONFINITE): counted, no FILTER, no COMMAND, the step
 * not consumed; a repeat is rejected again (not answered with the previous
 * step's w and u); a good SENSOR(k) then runs step k as usual. */
static void test_cm_nonfinite_sensor_rejected(void **state)
{
    (void)state;
    // Fixture
    task_start(DAT_ALG1_VEL_FREE);
    step_done(0);
    dat_reject_t why;
    assert_int_equal(posix_sensor_result(DAT_ALG1_VEL_FREE, sensor_message(1, 1.5, (double)NAN), &why), -1);
    assert_int_equal(why, DAT_REJ_NONFINITE);

    // Test + Assert: rejected, and its repeat, twice
    for (int rep = 0; rep < 3; ++rep) {
        sent_reset();
        send_sensor(1, 1.5, (double)NAN, 0);
        assert_rejected(1, rep);
    }

    // Test + Assert: the good SENSOR(1) runs step 1, its repeat answered as done
    step_done(1);
    assert_int_equal(sent_c[0].rejected, 3);
    sent_reset();
    send_sensor(1, 1.5, 0.5, 0);
    assert_int_equal(nf, 1);
    assert_int_equal(nc, 1);
    assert_int_equal(sent_f[0].step, 1);
    assert_int_equal(sent_c[0].step, 1);
    assert_int_equal(sent_c[0].status, 0);
}

/* A repeated SENSOR with a NaN in x_0 - x_1 (the first double after t, a
 * value the algorithm reads) is rejected like any other non-finite message:
 * neither the repeat of the step just done nor the one of the step in
 * progress is answered (the check comes before the step is looked at). */
static void test_cm_nonfinite_repeat_rejected(void **state)
{
    (void)state;
    // Fixture: step 0 done
    task_start(DAT_ALG1_VEL_FREE);
    step_done(0);

    // Test + Assert: a repeat of step 0, done
    sent_reset();
    send_sensor(0, (double)NAN, 0.5, 0);
    assert_rejected(1, 0);

    // Test + Assert: a repeat of step 1, in progress (waiting for its filters)
    send_sensor(1, 1.5, 0.5, 0);
    assert_int_equal(nf, 1);
    sent_reset();
    send_sensor(1, -(double)INFINITY, 0.5, 0);
    assert_int_equal(task.rejected, 2);
    assert_int_equal(nf + nc + n_other, 0);
    assert_int_equal(task.have_sensor, 1);
}

/* The same at step 0, before any step was done, in both algorithms. */
static void test_cm_nonfinite_first_sensor_rejected(void **state)
{
    (void)state;
    const dat_algorithm_t algs[2] = {DAT_ALG1_VEL_FREE, DAT_ALG2_INI_FREE};
    for (int a = 0; a < 2; ++a) {
        task_start(algs[a]);
        send_sensor(0, 1.5, (double)INFINITY, 0);
        assert_rejected(0, 0);
        send_sensor(0, 1.5, (double)NAN, 0);
        assert_rejected(0, 1);
        send_sensor(0, 1.5, 0.5, 0);
        assert_int_equal(nf, algs[a] == DAT_ALG1_VEL_FREE ? 1 : 0);
        assert_int_equal(nc, algs[a] == DAT_ALG2_INI_FREE ? 1 : 0);
    }
}

/* The largest finite doubles (exponent 0x7FE, the one below NaN's and Inf's)
 * are finite: a SENSOR with t, x_i, v_i = +-DBL_MAX (fields Algorithm 1 does
 * not read) is accepted by the POSIX port and by the task (FILTER(0) out). */
static void test_cm_largest_finite_double_accepted(void **state)
{
    (void)state;
    // Fixture
    task_start(DAT_ALG1_VEL_FREE);
    dat_sensor_t *m = sensor_message(0, 1.5, 0.5);
    m->t = DBL_MAX;
    m->pos[0] = -DBL_MAX;
    m->vel[1] = DBL_MAX;
    dat_reject_t why;
    assert_int_equal(posix_sensor_result(DAT_ALG1_VEL_FREE, m, &why), 0);

    // Test
    send_sensor_msg(m);

    // Assert
    assert_int_equal(task.rejected, 0);
    assert_int_equal(task.have_sensor, 1);
    assert_int_equal(nf, 1);
}

/* A NaN or Inf in a field Algorithm 1 does not read (t, x_i, v_i, r_i, v_i^r,
 * a component of x_i - x_j or a^r beyond p = 2) still makes the message bad:
 * the POSIX port rejects it (DAT_REJ_NONFINITE), and the task rejects the
 * same message, without an answer.  (The last two cases are values it reads.) */
static void test_cm_nonfinite_unread_field_rejected(void **state)
{
    (void)state;
    for (int field = 0; field < 10; ++field) {
        for (int inf = 0; inf < 2; ++inf) {
            // Fixture
            task_start(DAT_ALG1_VEL_FREE);
            dat_sensor_t *m = sensor_message(0, 1.5, 0.5);
            const double bad = inf ? -(double)INFINITY : (double)NAN;
            switch (field) {
            case 0: m->t = bad; break;
            case 1: m->pos[0] = bad; break;
            case 2: m->vel[1] = bad; break;
            case 3: m->r[2] = bad; break;
            case 4: m->vr[0] = bad; break;
            case 5: sensor_rel[0][2] = bad; break;
            case 6: sensor_rel[1][2] = bad; break;
            case 7: m->ar[2] = bad; break;
            case 8: sensor_rel[0][0] = bad; break; /* the first double after t */
            default: sensor_rel[1][1] = bad; break;
            }
            dat_reject_t why;
            assert_int_equal(posix_sensor_result(DAT_ALG1_VEL_FREE, m, &why), -1);
            assert_int_equal(why, DAT_REJ_NONFINITE);

            // Test
            send_sensor_msg(m);

            // Assert
            assert_rejected(0, 0);
        }
    }
}

/* A FILTER(k) with a NaN or Inf in w (also in a component beyond p) is
 * rejected (POSIX: DAT_REJ_NONFINITE) and not stored: the step waits for a
 * good copy and then gives the u of a run without the bad one (the old task
 * stored it and answered status -9, u = 0, after its own FILTER(k) had gone
 * out: the neighbours finished step k with it, sum u != sum a^r). */
static void test_cm_nonfinite_filter_rejected(void **state)
{
    (void)state;
    double u_ref[2];
    reference_u0(u_ref);
    const double bad[3][2] = {{(double)NAN, 0.0}, {(double)INFINITY, 0.0}, {0.125, (double)NAN}};
    for (int b = 0; b < 3; ++b) {
        // Fixture
        const dat_filter_t m = filter_message(RUN, 0, 1, bad[b][0], bad[b][1]);
        dat_reject_t why;
        assert_int_equal(posix_filter_result(&m, &why), -1);
        assert_int_equal(why, DAT_REJ_NONFINITE);
        task_start(DAT_ALG1_VEL_FREE);
        send_sensor(0, 1.5, 0.5, 0);
        assert_int_equal(nf, 1);

        // Test + Assert: rejected, the slot still empty
        send_filter_msg(&m, 0);
        assert_int_equal(task.rejected, 1);
        assert_int_equal(task.w_mask, 0u);
        send_filter(0, 3, -0.375, 0);
        assert_int_equal(nc, 0);

        // Test + Assert: the good copy completes the step
        send_filter(0, 1, 0.125, 0);
        assert_command_u(u_ref);
        assert_int_equal(sent_c[0].rejected, 1);
    }
}

/* ======================================== Cortex-M task: which FILTER is used */

/* Two FILTER(k) of one neighbour with different w: the first is kept (the
 * POSIX agent's rule, agent_main.c on_filter), the second ignored and not
 * counted (a repeat is no error), before and after our SENSOR(k). */
static void test_cm_filter_first_copy_kept(void **state)
{
    (void)state;
    double u_ref[2];
    reference_u0(u_ref);
    for (int before = 0; before < 2; ++before) {
        task_start(DAT_ALG1_VEL_FREE);
        if (!before) {
            send_sensor(0, 1.5, 0.5, 0);
        }
        send_filter(0, 1, 0.125, 0);
        send_filter(0, 1, 7.0, 0);
        if (before) {
            send_sensor(0, 1.5, 0.5, 0);
        }
        send_filter(0, 3, -0.375, 0);
        assert_command_u(u_ref);
        assert_int_equal(task.rejected, 0);
    }
}

/* FILTER m is refused by the POSIX port with reason want, and by a task at
 * step 0 (counted as rejected, its slot left empty); the task stays started
 * at step 0 for the caller. */
static void assert_filter_refused_by_both(const dat_filter_t *m, dat_reject_t want)
{
    dat_reject_t why;
    assert_int_equal(posix_filter_result(m, &why), -1);
    assert_int_equal(why, want);
    task_start(DAT_ALG1_VEL_FREE);
    send_sensor(0, 1.5, 0.5, 0);
    send_filter_msg(m, 0);
    assert_int_equal(task.rejected, 1);
    assert_int_equal(task.w_mask, 0u);
}

/* A FILTER of an agent that is not our neighbour is rejected and counted,
 * as by the POSIX port (DAT_REJ_NEIGHBOR), and not used. */
static void test_cm_filter_non_neighbor_rejected(void **state)
{
    (void)state;
    double u_ref[2];
    reference_u0(u_ref);
    const dat_filter_t m = filter_message(RUN, 0, 2, 9.0, 0.0);
    assert_filter_refused_by_both(&m, DAT_REJ_NEIGHBOR);
    send_neighbor_filters(0);
    assert_command_u(u_ref);
    assert_int_equal(sent_c[0].rejected, 1);
}

/* With run = -1 (the production image) the run is unknown until SENSOR(0):
 * a neighbour's FILTER(0) of another run that came first is dropped when
 * SENSOR(0) latches the run, counted rejected, and step 0 waits for this
 * run's copy (the old task used the other run's w: another u_0(0)). */
static void test_cm_early_filter_of_other_run_dropped(void **state)
{
    (void)state;
    double u_ref[2];
    reference_u0(u_ref);

    // Fixture
    task_start_run(DAT_ALG1_VEL_FREE, -1);
    const dat_filter_t other = filter_message(RUN - 1, 0, 1, 9.0, 0.0);
    send_filter_msg(&other, 0);
    send_filter(0, 3, -0.375, 0);
    assert_int_equal(task.rejected, 0);

    // Test + Assert: SENSOR(0) latches RUN and drops neighbour 1's filter
    send_sensor(0, 1.5, 0.5, 0);
    assert_int_equal(task.run, RUN);
    assert_int_equal(task.rejected, 1);
    assert_int_equal(nf, 1);
    assert_int_equal(nc, 0);
    send_filter_msg(&other, 0); /* now refused on arrival: another run */
    assert_int_equal(task.rejected, 2);
    assert_int_equal(nc, 0);

    // Test + Assert: this run's copy completes the step
    send_filter(0, 1, 0.125, 0);
    assert_command_u(u_ref);
    assert_int_equal(sent_c[0].rejected, 2);
}

/* Before the run is latched, a neighbour's FILTER(0) is replaced by one of
 * another run (the first copy is kept within a run), the displaced one
 * counted: a previous run's stale copy that came first does not keep this
 * run's out. */
static void test_cm_early_filter_replaced_by_other_run(void **state)
{
    (void)state;
    double u_ref[2];
    reference_u0(u_ref);
    task_start_run(DAT_ALG1_VEL_FREE, -1);
    const dat_filter_t other = filter_message(RUN - 1, 0, 1, 9.0, 0.0);
    send_filter_msg(&other, 0);
    send_filter(0, 1, 0.125, 0);
    assert_int_equal(task.rejected, 1);
    send_filter(0, 1, 5.0, 0); /* a repeat within RUN: ignored */
    send_sensor(0, 1.5, 0.5, 0);
    send_filter(0, 3, -0.375, 0);
    assert_command_u(u_ref);
    assert_int_equal(task.rejected, 1);
}

/* Before the run is latched, a FILTER's conversion saturations wait with its
 * slot: a neighbour's early FILTER(0) of another run with w beyond the format
 * (1e39: beyond float's and Q16.15's range; exact in double) is dropped at the
 * latch with its saturation (it was counted on arrival, and stayed counted
 * after the rejection); one of this run is kept at the latch and counted then. */
static void test_cm_early_filter_saturations_count_only_if_kept(void **state)
{
    (void)state;
#if defined(DAT_ARITH_DOUBLE)
    const dat_satcount_t want = 0;
#else
    const dat_satcount_t want = 1;
#endif
    double u_ref[2];
    reference_u0(u_ref);

    // Test + Assert: another run's copy, dropped at the latch, counts nothing
    task_start_run(DAT_ALG1_VEL_FREE, -1);
    const dat_filter_t other = filter_message(RUN - 1, 0, 1, 1e39, 0.0);
    send_filter_msg(&other, 0);
    assert_int_equal(task.agent.saturations, 0);
    send_sensor(0, 1.5, 0.5, 0);
    assert_int_equal(task.rejected, 1);
    assert_int_equal(task.agent.saturations, 0);
    send_neighbor_filters(0);
    assert_command_u(u_ref);
    assert_int_equal(sent_c[0].saturations, 0);

    // Test + Assert: this run's copy, kept at the latch, is counted there
    task_start_run(DAT_ALG1_VEL_FREE, -1);
    const dat_filter_t ours = filter_message(RUN, 0, 1, 1e39, 0.0);
    send_filter_msg(&ours, 0);
    assert_int_equal(task.agent.saturations, 0);
    send_sensor(0, 1.5, 0.5, 0);
    assert_int_equal(task.rejected, 0);
    assert_int_equal(task.agent.saturations, want);

    // Test + Assert: after the latch, a FILTER's saturation counts on arrival
    task_start(DAT_ALG1_VEL_FREE);
    send_sensor(0, 1.5, 0.5, 0);
    send_filter_msg(&ours, 0);
    assert_int_equal(task.agent.saturations, want);
}

/* The task compares with a constant fingerprint of dat_event_t instead of
 * linking lcm-gen's hash code for it: lcm-gen's value. */
static void test_cm_event_hash_is_lcm_gens(void **state)
{
    (void)state;
    assert_true(DAT_CM_EVENT_HASH == __dat_event_t_get_hash());
}

/* Algorithm 2 communicates no w (as the POSIX port): neither a step nor its
 * repeat sends FILTER; a non-finite SENSOR is rejected, also on a repeat. */
static void test_cm_alg2_repeat_no_filter(void **state)
{
    (void)state;
    // Fixture
    task_start(DAT_ALG2_INI_FREE);

    // Test + Assert: a step and its repeat
    send_sensor(0, 1.5, 0.5, 0);
    assert_int_equal(nf, 0);
    assert_int_equal(nc, 1);
    assert_int_equal(sent_c[0].status, 0);
    const double u0 = sent_c[0].u[0];
    sent_reset();
    send_sensor(0, 1.5, 0.5, 0);
    assert_int_equal(nf, 0);
    assert_int_equal(nc, 1);
    assert_int_equal(sent_c[0].status, 0);
    assert_true(sent_c[0].u[0] == u0);

    // Test + Assert: rejected, and its repeat
    sent_reset();
    send_sensor(1, 1.5, (double)NAN, 0);
    assert_rejected(1, 0);
    send_sensor(1, 1.5, (double)NAN, 0);
    assert_rejected(1, 1);
}

/* ======================================== Cortex-M task: trailing bytes */

/* A SENSOR or FILTER with bytes after the message is refused (counted in
 * rejected, nothing sent, nothing used), as by the POSIX port. */
static void test_cm_trailing_bytes_rejected(void **state)
{
    (void)state;
    // Fixture
    task_start(DAT_ALG1_VEL_FREE);

    // Test + Assert: sensor
    send_sensor(0, 1.5, 0.5, 1);
    assert_int_equal(task.rejected, 1);
    assert_int_equal(nf + nc, 0);
    assert_int_equal(task.have_sensor, 0);

    // Test + Assert: filter (after a good sensor)
    send_sensor(0, 1.5, 0.5, 0);
    assert_int_equal(nf, 1);
    send_filter(0, 1, 0.125, 3);
    assert_int_equal(task.rejected, 2);
    assert_int_equal(task.w_mask, 0u);
    send_neighbor_filters(0);
    assert_int_equal(nc, 1);
    assert_int_equal(sent_c[0].status, 0);
    assert_int_equal(sent_c[0].rejected, 2);
}

/* The count of rejected messages (int32, carried by every COMMAND) sticks at
 * INT32_MAX: a long-running link's 2^31st rejection must not overflow it
 * (undefined behaviour; with wrapping, a negative count on the wire). */
static void test_cm_rejected_count_sticks_at_its_maximum(void **state)
{
    (void)state;
    // Fixture: a task whose count is one below its maximum
    task_start(DAT_ALG1_VEL_FREE);
    task.rejected = INT32_MAX - 1;
    const uint8_t short_payload[4] = {0};

    // Test: three rejected messages (shorter than a type hash), then a step
    dat_cm_task_on_payload(&task, short_payload, sizeof short_payload);
    dat_cm_task_on_payload(&task, short_payload, sizeof short_payload);
    send_sensor(0, 1.5, 0.5, 1); /* trailing byte: rejected */
    step_done(0);

    // Assert
    assert_int_equal(task.rejected, INT32_MAX);
    assert_int_equal(sent_c[0].rejected, INT32_MAX);
}

/* A payload of 1 to 7 bytes cannot hold a type hash: rejected (counted),
 * also at 7 bytes, whatever byte follows it in the buffer. */
static void test_cm_payload_shorter_than_a_hash_rejected(void **state)
{
    (void)state;
    task_start(DAT_ALG1_VEL_FREE);
    memset(payload, 0, sizeof payload);
    for (uint16_t len = 1; len < 8; ++len) {
        dat_cm_task_on_payload(&task, payload, len);
        assert_int_equal(task.rejected, len);
    }
    assert_int_equal(nf + nc + n_other, 0);
}

/* dat_frame.h's payload sizes, which size the frame buffer and the UART ring, are
 * lcm-gen's: a sensor message with DAT_MAX_NEIGHBORS neighbours and a filter message. */
static void test_cm_frame_sizes_are_lcm_gens(void **state)
{
    (void)state;
    // Fixture: the largest sensor message and a filter message
    static int32_t nb[DAT_MAX_NEIGHBORS];
    static double rel[DAT_MAX_NEIGHBORS][3];
    static double *rows[DAT_MAX_NEIGHBORS];
    for (int j = 0; j < DAT_MAX_NEIGHBORS; ++j) {
        nb[j] = j + 1;
        rows[j] = rel[j];
    }
    dat_sensor_t m = *sensor_message(0, 0.0, 0.0);
    m.num_neighbors = DAT_MAX_NEIGHBORS;
    m.neighbor = nb;
    m.rel_pos = rows;
    const dat_filter_t f = filter_message(RUN, 0, 1, 0.0, 0.0);

    // Test
    const int ns = dat_sensor_t_encoded_size(&m);
    const int nfilter = dat_filter_t_encoded_size(&f);

    // Assert
    assert_int_equal(ns, DAT_FRAME_MAX_PAYLOAD);
    assert_int_equal(nfilter, DAT_FRAME_FILTER_PAYLOAD);
}

/* ======================================== Cortex-M task: SENSOR of another agent */

/* A SENSOR whose run, agent, p, |N_i| or neighbour list is not the task's is
 * rejected (counted, not answered, not used), as by the POSIX port; the
 * configured message then runs step 0. */
static void test_cm_sensor_not_ours_rejected(void **state)
{
    (void)state;
    task_start(DAT_ALG1_VEL_FREE);
    for (int c = 0; c < 5; ++c) {
        // Fixture: step 0's message with one field not ours
        dat_sensor_t *m = sensor_message(0, 1.5, 0.5);
        switch (c) {
        case 0: m->run = RUN + 1; break;
        case 1: m->agent = 2; break;
        case 2: m->dim = 3; break;
        case 3: m->num_neighbors = 1; break; /* N_i = {1} */
        default: sensor_nb[1] = 2; break;    /* N_i = {1, 2} */
        }
        dat_reject_t why;
        assert_int_equal(posix_sensor_result(DAT_ALG1_VEL_FREE, m, &why), -1);
        sent_reset();

        // Test
        send_sensor_msg(m);

        // Assert
        assert_rejected(0, c);
    }
    step_done(0);
    assert_int_equal(sent_c[0].rejected, 5);
}

/* ======================================== Cortex-M task: messages of other steps */

/* Only the step in progress (k) is served: a SENSOR of a later step, or of a
 * step before the one just done (k - 2), is rejected (counted, not answered,
 * not used), and so is a FILTER of a later step (the slot stays empty); the
 * step then runs as usual. */
static void test_cm_sensor_and_filter_of_other_steps_rejected(void **state)
{
    (void)state;
    // Fixture: steps 0 and 1 done, step 2 to do
    task_start(DAT_ALG1_VEL_FREE);
    step_done(0);
    step_done(1);

    // Test + Assert: SENSOR(3) and SENSOR(4) (later), SENSOR(0) (before the step just done)
    const int64_t other[3] = {3, 4, 0};
    for (int c = 0; c < 3; ++c) {
        sent_reset();
        send_sensor(other[c], 1.5, 0.5, 0);
        assert_rejected(2, c);
    }

    // Test + Assert: FILTER(3) of both neighbours, before and after SENSOR(2)
    send_filter(3, 1, 0.125, 0);
    assert_int_equal(task.rejected, 4);
    assert_int_equal(task.w_mask, 0u);
    send_sensor(2, 1.5, 0.5, 0);
    assert_int_equal(nf, 1);
    send_filter(3, 3, -0.375, 0);
    assert_int_equal(task.rejected, 5);
    assert_int_equal(task.w_mask, 0u);
    assert_int_equal(nc, 0);

    // Test + Assert: step 2's own filters complete it
    send_neighbor_filters(2);
    assert_int_equal(nc, 1);
    assert_int_equal(sent_c[0].step, 2);
    assert_int_equal(sent_c[0].status, 0);
    assert_int_equal(sent_c[0].rejected, 5);
}

/* A SENSOR of the step before the one in progress is answered as a repeat
 * only once that step is done and the next not begun (as by the POSIX
 * agent, which rejects the others as DAT_REJ_STEP): SENSOR(-1) before any
 * step and SENSOR(0) while step 1 waits for its filters are rejected
 * (counted, not answered, step 1's sensor kept). */
static void test_cm_sensor_of_the_step_before_rejected_unless_just_done(void **state)
{
    (void)state;
    // Test + Assert: SENSOR(-1) on a fresh task
    task_start(DAT_ALG1_VEL_FREE);
    send_sensor(-1, 1.5, 0.5, 0);
    assert_rejected(0, 0);

    // Test + Assert: SENSOR(0) while step 1 waits
    step_done(0);
    send_sensor(1, 1.5, 0.5, 0);
    sent_reset();
    send_sensor(0, 1.5, 0.5, 0);
    assert_int_equal(task.rejected, 2);
    assert_int_equal(nf + nc + n_other, 0);
    assert_int_equal(task.step, 1);
    assert_int_equal(task.have_sensor, 1);
    send_neighbor_filters(1);
    assert_int_equal(nc, 1);
    assert_int_equal(sent_c[0].step, 1);
}

/* A repeat of SENSOR(k) while step k waits for its filters is answered, as
 * by the POSIX port, with FILTER(k) again (the same w_i(k)) and COMMAND(k)
 * with status DAT_CM_STATUS_WAITING, u = 0 and w = w_i(k); the COMMAND(k) of
 * the step, once done, carries that w_i(k) too. */
static void test_cm_repeat_while_waiting(void **state)
{
    (void)state;
    // Fixture: step 0 done, SENSOR(1) in, its filters not yet
    task_start(DAT_ALG1_VEL_FREE);
    step_done(0);
    sent_reset();
    send_sensor(1, 1.5, 0.5, 0);
    assert_int_equal(nf, 1);
    assert_int_equal(nc, 0);
    const dat_filter_t f1 = sent_f[0];
    assert_true(f1.w[0] != 0.0 || f1.w[1] != 0.0);

    // Test
    sent_reset();
    send_sensor(1, 1.5, 0.5, 0);

    // Assert
    assert_int_equal(nf, 1);
    assert_int_equal(nc, 1);
    assert_int_equal(sent_f[0].step, 1);
    assert_memory_equal(sent_f[0].w, f1.w, sizeof f1.w);
    assert_int_equal(sent_c[0].step, 1);
    assert_int_equal(sent_c[0].status, DAT_CM_STATUS_WAITING);
    assert_true(sent_c[0].u[0] == 0.0 && sent_c[0].u[1] == 0.0 && sent_c[0].u[2] == 0.0);
    assert_memory_equal(sent_c[0].w, f1.w, sizeof f1.w);
    assert_int_equal(task.rejected, 0);
    assert_int_equal(task.have_sensor, 1);

    // Test + Assert: the filters complete step 1; its COMMAND carries w_i(1)
    sent_reset();
    send_neighbor_filters(1);
    assert_int_equal(nc, 1);
    assert_int_equal(sent_c[0].status, 0);
    assert_memory_equal(sent_c[0].w, f1.w, sizeof f1.w);
}

/* An agent with DAT_MAX_NEIGHBORS neighbours (the largest N_i the task and
 * its arena take): its SENSOR(0) (the largest payload) is accepted,
 * FILTER(0) goes out, and the last neighbour's FILTER(0) completes the step. */
static void test_cm_max_neighbors_step(void **state)
{
    (void)state;
    // Fixture: agent 0, N_i = {1, ..., DAT_MAX_NEIGHBORS}
    dat_cm_config_t cfg;
    task_config(DAT_ALG1_VEL_FREE, &cfg);
    cfg.core.num_neighbors = DAT_MAX_NEIGHBORS;
    static int32_t nb[DAT_MAX_NEIGHBORS];
    static double rel[DAT_MAX_NEIGHBORS][3];
    static double *rows[DAT_MAX_NEIGHBORS];
    for (int j = 0; j < DAT_MAX_NEIGHBORS; ++j) {
        cfg.neighbor_id[j] = j + 1;
        nb[j] = j + 1;
        rel[j][0] = 0.25 * (double)(j + 1);
        rel[j][1] = -0.125;
        rows[j] = rel[j];
    }
    assert_int_equal(dat_cm_task_init(&task, &cfg), DAT_OK);
    dat_frame_rx_init(&tx_rx);
    sent_reset();
    dat_sensor_t m = *sensor_message(0, 0.0, 0.5);
    m.num_neighbors = DAT_MAX_NEIGHBORS;
    m.neighbor = nb;
    m.rel_pos = rows;

    // Test
    send_sensor_msg(&m);

    // Assert
    assert_int_equal(task.rejected, 0);
    assert_int_equal(nf, 1);
    assert_true(dat_relpos_to_double(task.sensors.rel_pos[DAT_MAX_NEIGHBORS - 1][0]) ==
                0.25 * (double)DAT_MAX_NEIGHBORS);

    // Test + Assert: the neighbours' filters, the last one completes the step
    for (int j = 0; j < DAT_MAX_NEIGHBORS; ++j) {
        assert_int_equal(nc, 0);
        send_filter(0, j + 1, 0.125, 0);
    }
    assert_int_equal(task.rejected, 0);
    assert_int_equal(nc, 1);
    assert_int_equal(sent_c[0].step, 0);
    assert_int_equal(sent_c[0].status, 0);
}

/* ======================================== Cortex-M task: hello and the end of the run */

/* `ticks` ticks of the task (the link has nothing to read). */
static void run_ticks(unsigned ticks)
{
    for (unsigned t = 0; t < ticks; ++t) {
        dat_cm_task_tick(&task);
    }
}

/* Until SENSOR(0) the task says hello every DAT_CM_HELLO_TICKS ticks, from
 * its first tick; not while step 0 waits for its filters, nor after it. */
static void test_cm_hello_until_step_0(void **state)
{
    (void)state;
    // Fixture
    task_start(DAT_ALG1_VEL_FREE);

    // Test + Assert: ticks 0, H and 2H say hello
    run_ticks(2u * DAT_CM_HELLO_TICKS + 1u);
    assert_int_equal(n_other, 3);
    assert_int_equal(nf + nc, 0);
    run_ticks(DAT_CM_HELLO_TICKS - 1u); /* up to tick 3H - 1: none */
    assert_int_equal(n_other, 3);

    // Test + Assert: SENSOR(0) in, its filters not yet: silent
    send_sensor(0, 1.5, 0.5, 0);
    sent_reset();
    run_ticks(2u * DAT_CM_HELLO_TICKS);
    assert_int_equal(n_other, 0);

    // Test + Assert: step 0 done: silent
    send_neighbor_filters(0);
    assert_int_equal(nc, 1);
    sent_reset();
    run_ticks(2u * DAT_CM_HELLO_TICKS);
    assert_int_equal(n_other, 0);
}

/* The last HELLO the task sent, decoded into *h (its arrays in the port's
 * arena, valid until the next decode). */
static void sent_hello(dat_hello_t *h)
{
    assert_true(n_other > 0);
    dat_lcm_arena_reset();
    assert_int_equal(dat_hello_t_decode(sent_other, 0, sent_other_len, h), (int)sent_other_len);
}

/* HELLO carries the task's configuration: run (-1 before the latch), agent,
 * pid 0, algorithm, p, N_i, the arithmetic of the build; once SENSOR(0) has
 * latched the run, FILTER(0) and COMMAND(0) carry that run (not cfg.run = -1). */
static void test_cm_hello_and_latched_run_on_the_wire(void **state)
{
    (void)state;
    // Fixture: an Algorithm 2 agent with p = 3 (neither N_i's size nor algorithm 1)
    dat_cm_config_t cfg;
    task_config(DAT_ALG2_INI_FREE, &cfg);
    cfg.core.dim = 3;
    cfg.run = -1;
    cfg.agent_id = 5;
    cfg.neighbor_id[0] = 2;
    cfg.neighbor_id[1] = 9;
    assert_int_equal(dat_cm_task_init(&task, &cfg), DAT_OK);
    dat_frame_rx_init(&tx_rx);
    sent_reset();

    // Test
    run_ticks(1);

    // Assert
    assert_int_equal(n_other, 1);
    dat_hello_t h;
    sent_hello(&h);
    assert_int_equal(h.run, -1);
    assert_int_equal(h.agent, 5);
    assert_int_equal(h.pid, 0);
    assert_int_equal(h.algorithm, DAT_ALG2_INI_FREE);
    assert_int_equal(h.dim, 3);
    assert_int_equal(h.num_neighbors, 2);
    assert_int_equal(h.neighbor[0], 2);
    assert_int_equal(h.neighbor[1], 9);
    assert_string_equal(h.arith, DAT_ARITH_NAME);

    // Test + Assert: Algorithm 1, run -1: its hello, then FILTER(0) and COMMAND(0) of run RUN
    task_start_run(DAT_ALG1_VEL_FREE, -1);
    run_ticks(1);
    sent_hello(&h);
    assert_int_equal(h.algorithm, DAT_ALG1_VEL_FREE);
    assert_int_equal(h.dim, 2);
    step_done(0);
    assert_int_equal(sent_f[0].run, RUN);
    assert_int_equal(sent_f[0].agent, 0);
    assert_int_equal(sent_c[0].run, RUN);
    assert_int_equal(sent_c[0].agent, 0);
}

/* The frame of the n-byte payload p appended to what the link holds for the task. */
static void link_queue_frame(const uint8_t *p, size_t n)
{
    assert_true(link_in_len + n + DAT_FRAME_OVERHEAD <= sizeof link_in);
    memcpy(link_in + link_in_len + DAT_FRAME_HEADER, p, n);
    link_in_len += dat_frame_seal(link_in + link_in_len, n);
}

/* One tick takes in everything the link holds, not one read's worth (32
 * bytes): SENSOR(0) (more than 200 bytes) and both neighbours' FILTER(0),
 * framed, give FILTER(0) and COMMAND(0) in that tick, and no hello; a frame
 * split across two ticks is received on the second. */
static void test_cm_tick_reads_all_the_link_holds(void **state)
{
    (void)state;
    // Fixture
    task_start(DAT_ALG1_VEL_FREE);
    link_in_len = link_in_pos = 0;
    int n = dat_sensor_t_encode(payload, 0, (int)sizeof(payload), sensor_message(0, 1.5, 0.5));
    assert_true(n > 200);
    link_queue_frame(payload, (size_t)n);
    const int32_t from[2] = {1, 3};
    for (int j = 0; j < 2; ++j) {
        const dat_filter_t f = filter_message(RUN, 0, from[j], 0.125, 0.0);
        n = dat_filter_t_encode(payload, 0, (int)sizeof(payload), &f);
        assert_true(n > 0);
        link_queue_frame(payload, (size_t)n);
    }

    // Test
    run_ticks(1);

    // Assert
    assert_int_equal(link_in_pos, link_in_len);
    assert_int_equal(nf, 1);
    assert_int_equal(nc, 1);
    assert_int_equal(n_other, 0);
    assert_int_equal(sent_c[0].step, 0);
    assert_int_equal(sent_c[0].status, 0);
    assert_int_equal(task.rx.errors, 0);

    // Test + Assert: SENSOR(1) in two parts, one a tick
    link_in_len = link_in_pos = 0;
    n = dat_sensor_t_encode(payload, 0, (int)sizeof(payload), sensor_message(1, 1.5, 0.5));
    link_queue_frame(payload, (size_t)n);
    const size_t all = link_in_len;
    link_in_len = 100;
    sent_reset();
    run_ticks(1);
    assert_int_equal(nf + nc, 0);
    link_in_len = all;
    run_ticks(1);
    assert_int_equal(nf, 1);
    assert_int_equal(sent_f[0].step, 1);
    link_in_len = link_in_pos = 0;
}

/* EVENT end or abort of the task's run stops it (stopped = 1 / 2): no more
 * hellos (also at step 0), SENSOR and FILTER ignored (not answered, not
 * counted); an event of another kind does not stop it. */
static void test_cm_end_and_abort_stop_the_task(void **state)
{
    (void)state;
    const char *kinds[2] = {"end", "abort"};
    for (int e = 0; e < 2; ++e) {
        // Fixture
        task_start(DAT_ALG1_VEL_FREE);
        send_event(RUN, "pause");
        assert_int_equal(task.stopped, 0);

        // Test
        send_event(RUN, kinds[e]);
        run_ticks(2u * DAT_CM_HELLO_TICKS);
        send_sensor(0, 1.5, 0.5, 0);
        send_filter(0, 1, 0.125, 0);

        // Assert
        assert_int_equal(task.stopped, e + 1);
        assert_int_equal(nf + nc + n_other, 0);
        assert_int_equal(task.rejected, 0);
        assert_int_equal(task.have_sensor, 0);
        assert_int_equal(task.w_mask, 0u);
    }

    // Test + Assert: before the run is latched (run -1), no event is the run's, not even one of run -1
    task_start_run(DAT_ALG1_VEL_FREE, -1);
    send_event(-1, "end");
    assert_int_equal(task.stopped, 0);
    assert_int_equal(task.rejected, 1);
}

/* v big-endian into p[0..n) (n <= 8): the wire's byte order. */
static void put_be(uint8_t *p, uint64_t v, unsigned n)
{
    for (unsigned i = 0; i < n; ++i) {
        p[i] = (uint8_t)(v >> (8u * (n - 1u - i)));
    }
}

/* EVENTs of the task's run cut short or with a bad kind string are rejected
 * (counted) and stop nothing, whatever the bytes after the payload hold
 * (here what a good "end" would have there): a payload too short for the
 * kind's length (22 bytes), a kind "end" whose NUL lies beyond the payload,
 * a kind "end" without its NUL.  A good "end" then stops the task. */
static void test_cm_malformed_event_rejected(void **state)
{
    (void)state;
    // Fixture
    task_start(DAT_ALG1_VEL_FREE);
    struct {
        uint16_t len;     /* payload length given to the task */
        uint32_t klen;    /* the kind's length field (with the NUL) */
        const char *kind; /* the bytes at 24.. in the buffer (with their NUL) */
    } const cases[3] = {{22u, 1u, ""}, {27u, 4u, "end"}, {27u, 3u, "end"}};
    for (int c = 0; c < 3; ++c) {
        memset(payload, 0, sizeof payload);
        put_be(payload, (uint64_t)DAT_CM_EVENT_HASH, 8);
        put_be(payload + 8, (uint64_t)(uint32_t)RUN, 4);
        put_be(payload + 20, cases[c].klen, 4);
        memcpy(payload + 24, cases[c].kind, strlen(cases[c].kind) + 1u);

        // Test
        dat_cm_task_on_payload(&task, payload, cases[c].len);

        // Assert
        assert_int_equal(task.rejected, c + 1);
        assert_int_equal(task.stopped, 0);
    }

    // Test + Assert: the good one
    send_event(RUN, "end");
    assert_int_equal(task.stopped, 1);
    assert_int_equal(task.rejected, 3);
}

/* The kind of an EVENT is compared whole, with its length: a kind of length
 * 0 (no room even for the NUL) is rejected (counted); "end\0x" (6 bytes with
 * the NUL: a NUL inside) is no "end" and stops nothing (a kind the task does
 * not know: not counted either); "end" then stops the task. */
static void test_cm_event_kind_compared_whole(void **state)
{
    (void)state;
    // Fixture
    task_start(DAT_ALG1_VEL_FREE);
    static const uint8_t end_x[6] = {'e', 'n', 'd', 0, 'x', 0};

    // Test + Assert: kind length 0 (the byte before the kind, the length's last, is 0)
    memset(payload, 0, sizeof payload);
    put_be(payload, (uint64_t)DAT_CM_EVENT_HASH, 8);
    put_be(payload + 8, (uint64_t)(uint32_t)RUN, 4);
    put_be(payload + 20, 0u, 4);
    dat_cm_task_on_payload(&task, payload, 28u);
    assert_int_equal(task.rejected, 1);
    assert_int_equal(task.stopped, 0);

    // Test + Assert: "end\0x"
    put_be(payload + 20, sizeof end_x, 4);
    memcpy(payload + 24, end_x, sizeof end_x);
    dat_cm_task_on_payload(&task, payload, (uint16_t)(24u + sizeof end_x + 4u));
    assert_int_equal(task.rejected, 1);
    assert_int_equal(task.stopped, 0);

    // Test + Assert: the good one
    send_event(RUN, "end");
    assert_int_equal(task.stopped, 1);
}

/* ======================================== Cortex-M framing (dat_frame.c) */

static uint8_t frame_buf[2u * (DAT_FRAME_MAX_PAYLOAD + DAT_FRAME_OVERHEAD) + 8u];

/* A frame of n payload bytes (byte i = 37 i + 1) sealed at buf: its length. */
static size_t frame_of(uint8_t *buf, size_t n)
{
    for (size_t i = 0; i < n; ++i) {
        buf[DAT_FRAME_HEADER + i] = (uint8_t)(i * 37u + 1u);
    }
    return dat_frame_seal(buf, n);
}

/* The n bytes at b fed to rx: the number of frames it returned, the length
 * of the last in *last. */
static unsigned frames_fed(dat_frame_rx_t *rx, const uint8_t *b, size_t n, uint16_t *last)
{
    unsigned frames = 0;
    for (size_t i = 0; i < n; ++i) {
        const uint16_t len = dat_frame_rx_feed(rx, b[i]);
        if (len > 0) {
            frames++;
            *last = len;
        }
    }
    return frames;
}

/* The largest payload (a SENSOR of DAT_MAX_NEIGHBORS neighbours, more than
 * 255 bytes) is sealed with both length bytes (little-endian) and received;
 * a length of 0 or beyond the largest is a frame error, and the parser is in
 * sync again for the frame after it. */
static void test_cm_frame_lengths(void **state)
{
    (void)state;
    static dat_frame_rx_t rx;
    uint16_t last = 0;
    const size_t max = DAT_FRAME_MAX_PAYLOAD;
    assert_true(max > 255u);

    // Test + Assert: the largest frame
    dat_frame_rx_init(&rx);
    const size_t n = frame_of(frame_buf, max);
    assert_int_equal(n, max + DAT_FRAME_OVERHEAD);
    assert_int_equal(frame_buf[0], DAT_FRAME_SYNC0);
    assert_int_equal(frame_buf[1], DAT_FRAME_SYNC1);
    assert_int_equal(frame_buf[2], max & 0xFFu);
    assert_int_equal(frame_buf[3], max >> 8);
    assert_int_equal(frames_fed(&rx, frame_buf, n, &last), 1);
    assert_int_equal(last, max);
    assert_memory_equal(rx.payload, frame_buf + DAT_FRAME_HEADER, max);
    assert_int_equal(rx.errors, 0);

    // Test + Assert: length 0, then length max + 1, each followed by a good frame
    const uint16_t bad_len[2] = {0u, (uint16_t)(max + 1u)};
    for (int b = 0; b < 2; ++b) {
        dat_frame_rx_init(&rx);
        const uint8_t header[4] = {DAT_FRAME_SYNC0, DAT_FRAME_SYNC1, (uint8_t)(bad_len[b] & 0xFFu),
                                   (uint8_t)(bad_len[b] >> 8)};
        assert_int_equal(frames_fed(&rx, header, sizeof header, &last), 0);
        assert_int_equal(rx.errors, 1);
        const size_t good = frame_of(frame_buf, 10);
        last = 0;
        assert_int_equal(frames_fed(&rx, frame_buf, good, &last), 1);
        assert_int_equal(last, 10);
        assert_int_equal(rx.errors, 1);
    }
}

/* The parser finds a frame after stray bytes, also after a lone D4 (D4 D4 7A:
 * the second D4 starts the frame). */
static void test_cm_frame_resync(void **state)
{
    (void)state;
    static dat_frame_rx_t rx;
    const uint8_t stray[3][3] = {
        {0x00u, 0x7Au, 0x11u}, {0x55u, 0x00u, DAT_FRAME_SYNC0}, {DAT_FRAME_SYNC0, 0x12u, DAT_FRAME_SYNC0}};
    for (int s = 0; s < 3; ++s) {
        // Fixture: the stray bytes, then a frame of 20 bytes
        dat_frame_rx_init(&rx);
        memcpy(frame_buf, stray[s], 3);
        const size_t n = 3u + frame_of(frame_buf + 3, 20);
        uint16_t last = 0;

        // Test + Assert
        assert_int_equal(frames_fed(&rx, frame_buf, n, &last), 1);
        assert_int_equal(last, 20);
        assert_memory_equal(rx.payload, frame_buf + 3 + DAT_FRAME_HEADER, 20);
    }
}

/* A frame whose first or second check byte is wrong, or whose two check
 * bytes are swapped, is dropped (counted in errors); the next good frame is
 * received. */
static void test_cm_frame_check_bytes(void **state)
{
    (void)state;
    static dat_frame_rx_t rx;
    for (int c = 0; c < 3; ++c) {
        // Fixture: a frame with its check bytes spoilt
        dat_frame_rx_init(&rx);
        const size_t n = frame_of(frame_buf, 20);
        uint8_t *ck = frame_buf + DAT_FRAME_HEADER + 20;
        assert_true(ck[0] != ck[1]);
        if (c == 0) {
            ck[0] ^= 0x01u;
        } else if (c == 1) {
            ck[1] ^= 0x01u;
        } else {
            const uint8_t t = ck[0];
            ck[0] = ck[1];
            ck[1] = t;
        }
        uint16_t last = 0;

        // Test + Assert: dropped
        assert_int_equal(frames_fed(&rx, frame_buf, n, &last), 0);
        assert_int_equal(rx.errors, 1);

        // Test + Assert: a good frame after it
        const size_t good = frame_of(frame_buf, 20);
        assert_int_equal(frames_fed(&rx, frame_buf, good, &last), 1);
        assert_int_equal(last, 20);
        assert_int_equal(rx.errors, 1);
    }
}

/* A frame needs both sync bytes also right after another frame: a frame
 * whose D4 is lost (7A len ... ck straight after a good frame) is not taken;
 * the frame after it is. */
static void test_cm_frame_after_frame_needs_both_sync_bytes(void **state)
{
    (void)state;
    static dat_frame_rx_t rx;
    dat_frame_rx_init(&rx);
    uint16_t last = 0;
    // Fixture: a good frame of 20 bytes, then one of 10 bytes without its D4
    const size_t a = frame_of(frame_buf, 20);
    const size_t b = frame_of(frame_buf + a, 10);
    assert_int_equal(frame_buf[a], DAT_FRAME_SYNC0);
    memmove(frame_buf + a, frame_buf + a + 1, b - 1u);

    // Test + Assert: the first one only
    assert_int_equal(frames_fed(&rx, frame_buf, a + b - 1u, &last), 1);
    assert_int_equal(last, 20);

    // Test + Assert: a good frame after it
    const size_t c = frame_of(frame_buf, 12);
    assert_int_equal(frames_fed(&rx, frame_buf, c, &last), 1);
    assert_int_equal(last, 12);
}

/* Messages of other types on the link (another agent's COMMAND, a HELLO) are
 * not for the agent: neither answered nor counted rejected, also in the
 * middle of a step. */
static void test_cm_other_types_ignored(void **state)
{
    (void)state;
    // Fixture: another agent's COMMAND(0) and HELLO
    task_start(DAT_ALG1_VEL_FREE);
    static uint8_t other[2][128];
    int len[2];
    dat_command_t c;
    memset(&c, 0, sizeof c);
    c.run = RUN;
    c.agent = 1;
    c.dim = 2;
    len[0] = dat_command_t_encode(other[0], 0, (int)sizeof other[0], &c);
    int32_t nb[2] = {0, 2};
    dat_hello_t h;
    memset(&h, 0, sizeof h);
    h.run = RUN;
    h.agent = 1;
    h.dim = 2;
    h.num_neighbors = 2;
    h.neighbor = nb;
    h.arith = (char *)"double";
    len[1] = dat_hello_t_encode(other[1], 0, (int)sizeof other[1], &h);
    assert_true(len[0] > 0 && len[1] > 0);

    // Test + Assert: before SENSOR(0) and while step 0 waits for its filters
    for (int t = 0; t < 2; ++t) {
        dat_cm_task_on_payload(&task, other[t], (uint16_t)len[t]);
    }
    assert_int_equal(task.rejected, 0);
    assert_int_equal(nf + nc + n_other, 0);
    send_sensor(0, 1.5, 0.5, 0);
    sent_reset();
    for (int t = 0; t < 2; ++t) {
        dat_cm_task_on_payload(&task, other[t], (uint16_t)len[t]);
    }
    assert_int_equal(task.rejected, 0);
    assert_int_equal(nf + nc + n_other, 0);
    assert_int_equal(task.have_sensor, 1);
}

/* ======================================== conversions: counted saturation */

/* x_0 - x_1 = 3000 m: fixed point clamps it to Q11.20's bound, +2048 - 2^-20 m,
 * and counts one saturation as soon as the sensor is taken in (phase 1's own
 * saturations join the counter in dat_step); COMMAND reports it.  float and
 * double: exact, nothing counted. */
static void test_cm_relpos_beyond_format_counted(void **state)
{
    (void)state;
    // Fixture
    task_start(DAT_ALG1_VEL_FREE);

    // Test
    send_sensor(0, FAR, 0.5, 0);

    // Assert
#if defined(DAT_ARITH_FIXED)
    assert_int_equal(task.agent.saturations, 1);
    assert_int_equal(task.sensors.rel_pos[0][0], DAT_FIXED_MAX);
#else
    assert_int_equal(task.agent.saturations, 0);
    assert_true(dat_relpos_to_double(task.sensors.rel_pos[0][0]) == FAR);
#endif
    send_neighbor_filters(0);
    assert_int_equal(nc, 1);
#if defined(DAT_ARITH_FIXED)
    assert_true(sent_c[0].saturations >= 1);
#else
    assert_int_equal(sent_c[0].saturations, 0);
#endif
    assert_int_equal(sent_c[0].saturations, (int32_t)task.agent.saturations);
}

/* A finite x_0 - x_1 whose alpha y overflows the float/double arithmetic
 * (alpha = 20): w_0(0) is +-Inf (phase 1 does not check its result; the
 * receivers refuse such a FILTER) and the core refuses u_0(0)
 * (DAT_ERR_OVERFLOW): the task reports it in COMMAND(0) (status < 0,
 * u = 0), as the POSIX agent does, also to a repeat.  Before, the core gave
 * DAT_OK and COMMAND(0) an infinite u with status 0.  Fixed point clamps the
 * value and steps (counted, status 0). */
static void test_cm_overflowing_step_reports_the_core_error(void **state)
{
    (void)state;
#if defined(DAT_ARITH_FLOAT)
    const double big = 1e38;
#else
    const double big = 1e307;
#endif
    // Fixture
    task_start(DAT_ALG1_VEL_FREE);

    // Test
    sent_reset();
    send_sensor(0, big, 0.5, 0);
    send_neighbor_filters(0);

    // Assert
    assert_int_equal(nf, 1);
    assert_int_equal(nc, 1);
    assert_int_equal(sent_c[0].step, 0);
#if defined(DAT_ARITH_FIXED)
    assert_int_equal(sent_c[0].status, 0);
    assert_true(sent_c[0].saturations >= 1);
#else
    assert_int_equal(sent_c[0].status, DAT_ERR_OVERFLOW);
    assert_true(sent_c[0].u[0] == 0.0 && sent_c[0].u[1] == 0.0);
    // a repeat of SENSOR(0) gets the same answer
    sent_reset();
    send_sensor(0, big, 0.5, 0);
    assert_int_equal(nc, 1);
    assert_int_equal(sent_c[0].status, DAT_ERR_OVERFLOW);
#endif
}

/* SENSOR with x_i, v_i, r_i, v_i^r at 70 km (beyond Q16.15) to the task, as
 * send_sensor(step, 1.5, 0.5, 0) otherwise. */
static void send_far_state_sensor(int64_t step)
{
    dat_sensor_t *m = sensor_message(step, 1.5, 0.5);
    m->pos[0] = 70000.0;
    m->vel[1] = -70000.0;
    m->r[0] = 70000.0;
    m->vr[1] = 70000.0;
    const int n = dat_sensor_t_encode(payload, 0, (int)sizeof(payload) - 8, m);
    assert_true(n > 0);
    dat_cm_task_on_payload(&task, payload, (uint16_t)n);
}

/* The task converts what its algorithm reads: Algorithm 1 neither converts
 * nor counts x_i, v_i, r_i, v_i^r (beyond the fixed format here), so its
 * step counts nothing; Algorithm 2 reads them: four clamps in fixed point. */
static void test_cm_converts_what_the_algorithm_reads(void **state)
{
    (void)state;
    task_start(DAT_ALG1_VEL_FREE);
    send_far_state_sensor(0);
    assert_int_equal(task.agent.saturations, 0);
    assert_true(dat_to_double(task.sensors.pos[0]) == 0.0 && dat_to_double(task.sensors.r[0]) == 0.0);
    send_neighbor_filters(0);
    assert_int_equal(nc, 1);
    assert_int_equal(sent_c[0].status, 0);
    assert_int_equal(sent_c[0].saturations, 0);

    task_start(DAT_ALG2_INI_FREE);
    send_far_state_sensor(0);
#if defined(DAT_ARITH_FIXED)
    assert_true(task.agent.saturations >= 4); /* the four inputs; the step may clamp more */
    assert_int_equal(task.sensors.pos[0], DAT_FIXED_MAX);
#else
    assert_true(dat_to_double(task.sensors.pos[0]) == 70000.0);
#endif
}

/* SENSOR(0) is converted row by row for every neighbour (x_0 - x_1 and
 * x_0 - x_3, the last row too) and component by component up to p = 2; a
 * component beyond p (here non-zero on the wire, also beyond the fixed
 * format) is not taken in: 0 in the task's sensors, nothing counted. */
static void test_cm_sensor_rows_and_components_converted(void **state)
{
    (void)state;
    const dat_algorithm_t algs[2] = {DAT_ALG1_VEL_FREE, DAT_ALG2_INI_FREE};
    for (int a = 0; a < 2; ++a) {
        // Fixture: components 2 (beyond p) non-zero
        task_start(algs[a]);
        dat_sensor_t *m = sensor_message(0, 1.5, 0.5);
        sensor_rel[0][2] = 0.75;
        sensor_rel[1][2] = FAR;
        m->pos[2] = 70000.0;
        m->vel[2] = 0.75;
        m->r[2] = 0.75;
        m->vr[2] = 0.75;
        m->ar[2] = 70000.0;
        m->pos[1] = 0.375;
        m->vr[0] = -0.125;

        // Test
        send_sensor_msg(m);

        // Assert (Algorithm 2 has run step 0 at once: its sensors are still there)
        const int alg2 = algs[a] == DAT_ALG2_INI_FREE;
        assert_int_equal(task.rejected, 0);
        assert_int_equal(nc, alg2 ? 1 : 0);
        assert_true(dat_relpos_to_double(task.sensors.rel_pos[0][0]) == 1.5);
        assert_true(dat_relpos_to_double(task.sensors.rel_pos[0][1]) == 0.25);
        assert_true(dat_relpos_to_double(task.sensors.rel_pos[1][0]) == -0.5);
        assert_true(dat_relpos_to_double(task.sensors.rel_pos[1][1]) == 0.125);
        assert_true(dat_to_double(task.sensors.ar[0]) == 0.5);
        assert_true(dat_to_double(task.sensors.ar[1]) == 0.0625);
        assert_true(dat_relpos_to_double(task.sensors.rel_pos[0][2]) == 0.0);
        assert_true(dat_relpos_to_double(task.sensors.rel_pos[1][2]) == 0.0);
        assert_true(dat_to_double(task.sensors.ar[2]) == 0.0);
        assert_true(dat_to_double(task.sensors.pos[2]) == 0.0 && dat_to_double(task.sensors.vel[2]) == 0.0);
        assert_true(dat_to_double(task.sensors.r[2]) == 0.0 && dat_to_double(task.sensors.vr[2]) == 0.0);
        assert_true(dat_to_double(task.sensors.pos[1]) == (alg2 ? 0.375 : 0.0));
        assert_true(dat_to_double(task.sensors.vr[0]) == (alg2 ? -0.125 : 0.0));
        if (!alg2) {
            assert_int_equal(task.agent.saturations, 0); /* step 0 still waits: nothing of the core's yet */
        }
    }
}

/* A neighbour's w_j beyond Q16.15 (|w| >= 65536) is counted too. */
static void test_cm_filter_beyond_format_counted(void **state)
{
    (void)state;
    // Fixture
    task_start(DAT_ALG1_VEL_FREE);
    send_sensor(0, 1.5, 0.5, 0);

    // Test
    send_filter(0, 1, 1e6, 0);

    // Assert
#if defined(DAT_ARITH_FIXED)
    assert_int_equal(task.agent.saturations, 1);
#else
    assert_int_equal(task.agent.saturations, 0);
#endif
}


/* The POSIX port's sensor conversion: rel_pos 3000 m and pos 70000 m are
 * clamped and counted (fixed), exact and not counted (float, double); a
 * message within the formats counts nothing; NULL counts nothing.  (An
 * Algorithm 2 agent: it reads pos; Algorithm 1's below.) */
static void test_posix_sensor_beyond_format_counted(void **state)
{
    (void)state;
    // Fixture
    dat_port_ident_t id = posix_ident();
    id.algorithm = DAT_ALG2_INI_FREE;
    dat_sensor_t *m = sensor_message(0, FAR, 0.0);
    m->pos[1] = 70000.0;
    dat_sensors_t s;
    dat_reject_t why;
    dat_satcount_t sat = 0;

    // Test
    assert_int_equal(dat_port_sensors_from_msg_sat(&id, m, &s, &sat, &why), 0);

    // Assert
#if defined(DAT_ARITH_FIXED)
    assert_int_equal(sat, 2);
    assert_int_equal(s.rel_pos[0][0], DAT_FIXED_MAX);
    assert_int_equal(s.pos[1], DAT_FIXED_MAX);
#else
    assert_int_equal(sat, 0);
    assert_true(dat_relpos_to_double(s.rel_pos[0][0]) == FAR);
    assert_true(dat_to_double(s.pos[1]) == 70000.0);
#endif

    // Test + Assert: within the formats; and without a counter
    sensor_rel[0][0] = -2047.5;
    m->pos[1] = -65535.5;
    sat = 0;
    assert_int_equal(dat_port_sensors_from_msg_sat(&id, m, &s, &sat, &why), 0);
    assert_int_equal(sat, 0);
    assert_true(dat_relpos_to_double(s.rel_pos[0][0]) == -2047.5);
    assert_int_equal(dat_port_sensors_from_msg(&id, m, &s, &why), 0);
}

/* An Algorithm 1 agent reads x_i - x_j and a_i^r only: the port converts
 * those, and a pos, vel, r or vr beyond the format is neither converted nor
 * counted (the batch's fast path and the Cortex-M task do the same), while a
 * non-finite one still rejects the message. */
static void test_posix_sensor_alg1_converts_what_it_reads(void **state)
{
    (void)state;
    // Fixture
    dat_port_ident_t id = posix_ident();
    id.algorithm = DAT_ALG1_VEL_FREE;
    dat_sensor_t *m = sensor_message(0, 1.0, 0.0);
    m->pos[0] = 70000.0;
    m->vel[1] = -70000.0;
    m->r[0] = 1e39;
    m->vr[1] = 70000.0;
    m->ar[1] = 70000.0;
    dat_sensors_t s;
    dat_reject_t why;
    dat_satcount_t sat = 0;

    // Test
    assert_int_equal(dat_port_sensors_from_msg_sat(&id, m, &s, &sat, &why), 0);

    // Assert: only a_i^r is beyond the fixed format (float: 1e39 is not read)
#if defined(DAT_ARITH_FIXED)
    assert_int_equal(sat, 1);
    assert_int_equal(s.ar[1], DAT_FIXED_MAX);
#else
    assert_int_equal(sat, 0);
    assert_true(dat_to_double(s.ar[1]) == 70000.0);
#endif
    assert_true(dat_to_double(s.pos[0]) == 0.0 && dat_to_double(s.vel[1]) == 0.0);
    assert_true(dat_to_double(s.r[0]) == 0.0 && dat_to_double(s.vr[1]) == 0.0);
    assert_true(dat_relpos_to_double(s.rel_pos[0][0]) == 1.0);

    // Test + Assert: NaN in a field it does not read is still a bad message
    m->vel[0] = (double)NAN;
    assert_int_equal(dat_port_sensors_from_msg_sat(&id, m, &s, &sat, &why), -1);
    assert_int_equal(why, DAT_REJ_NONFINITE);
}

/* The POSIX port's filter conversion: w beyond Q16.15 counted (fixed only). */
static void test_posix_filter_beyond_format_counted(void **state)
{
    (void)state;
    // Fixture
    const dat_port_ident_t id = posix_ident();
    dat_filter_t m;
    memset(&m, 0, sizeof m);
    m.run = RUN;
    m.agent = 3;
    m.dim = 2;
    m.w[0] = -1e6;
    m.w[1] = 0.5;
    dat_real_t w[DAT_MAX_DIM];
    dat_reject_t why;
    dat_satcount_t sat = 0;

    // Test
    assert_int_equal(dat_port_w_from_msg_sat(&id, &m, w, &sat, &why), 1);

    // Assert
#if defined(DAT_ARITH_FIXED)
    assert_int_equal(sat, 1);
    assert_int_equal(w[0], -DAT_FIXED_MAX);
#else
    assert_int_equal(sat, 0);
    assert_true(dat_to_double(w[0]) == -1e6);
#endif
    assert_true(dat_to_double(w[1]) == 0.5);
}

/* A SENSOR with the right number of neighbours but other ids (one id
 * another agent's, or both swapped: rel_pos row j belongs to neighbour j) is
 * rejected by the POSIX port (DAT_REJ_NEIGHBOR) and by the task, without an
 * answer; the same message with our ids is accepted. */
static void test_posix_sensor_other_neighbor_ids_rejected(void **state)
{
    (void)state;
    const int32_t other[3][2] = {{1, 2}, {0, 3}, {3, 1}};
    for (int c = 0; c < 3; ++c) {
        // Fixture
        dat_sensor_t *m = sensor_message(0, 1.5, 0.5);
        dat_reject_t why;
        assert_int_equal(posix_sensor_result(DAT_ALG1_VEL_FREE, m, &why), 0);
        sensor_nb[0] = other[c][0];
        sensor_nb[1] = other[c][1];

        // Test + Assert
        assert_int_equal(posix_sensor_result(DAT_ALG1_VEL_FREE, m, &why), -1);
        assert_int_equal(why, DAT_REJ_NEIGHBOR);
        task_start(DAT_ALG1_VEL_FREE);
        send_sensor_msg(m);
        assert_rejected(0, 0);
    }
}

/* A FILTER of a neighbour whose dim is not ours (1 or 3 for p = 2, also
 * with w finite in every component) is rejected by the POSIX port
 * (DAT_REJ_DIM) and by the task, and not stored. */
static void test_posix_filter_wrong_dim_rejected(void **state)
{
    (void)state;
    const int8_t dims[3] = {1, 3, 0};
    for (int c = 0; c < 3; ++c) {
        // Fixture
        dat_filter_t m = filter_message(RUN, 0, 1, 0.125, 0.0);
        dat_reject_t why;
        assert_int_equal(posix_filter_result(&m, &why), 0); /* slot 0 */
        m.dim = dims[c];

        // Test + Assert
        assert_filter_refused_by_both(&m, DAT_REJ_DIM);
    }
}

/* A SENSOR that is not this agent's is rejected by the POSIX port, each for
 * its reason: another run (DAT_REJ_RUN), another agent (DAT_REJ_AGENT),
 * another dim (DAT_REJ_DIM), one neighbour fewer or more (DAT_REJ_NEIGHBOR,
 * also when the first two ids and rows are ours); the same message
 * otherwise unchanged is accepted. */
static void test_posix_sensor_of_another_run_agent_dim_or_count_rejected(void **state)
{
    (void)state;
    int32_t nb3[3] = {1, 3, 2};
    double rel3[3][3] = {{1.5, 0.25, 0.0}, {-0.5, 0.125, 0.0}, {0.0, 0.0, 0.0}};
    double *rows3[3] = {rel3[0], rel3[1], rel3[2]};
    for (int c = 0; c < 6; ++c) {
        // Fixture
        dat_sensor_t *m = sensor_message(0, 1.5, 0.5);
        dat_reject_t why;
        assert_int_equal(posix_sensor_result(DAT_ALG1_VEL_FREE, m, &why), 0);
        dat_reject_t want = DAT_REJ_NEIGHBOR;
        switch (c) {
        case 0: m->run = RUN + 1; want = DAT_REJ_RUN; break;
        case 1: m->agent = 1; want = DAT_REJ_AGENT; break;
        case 2: m->dim = 3; want = DAT_REJ_DIM; break;
        case 3: m->dim = 1; want = DAT_REJ_DIM; break;
        case 4: m->num_neighbors = 1; break;
        default: m->num_neighbors = 3, m->neighbor = nb3, m->rel_pos = rows3; break;
        }

        // Test
        const int r = posix_sensor_result(DAT_ALG1_VEL_FREE, m, &why);

        // Assert
        assert_int_equal(r, -1);
        assert_int_equal(why, want);
    }
}

/* An Algorithm 2 agent's sensor conversion takes each field from its own
 * wire field, component by component (x_i, v_i, r_i, v_i^r, a_i^r and the
 * rows of x_i - x_j all distinct), and counts a value beyond the fixed
 * format in each of v_i, r_i, v_i^r (one each; float, double: none). */
static void test_posix_sensor_alg2_fields_from_their_own_wire_fields(void **state)
{
    (void)state;
    // Fixture
    dat_port_ident_t id = posix_ident();
    id.algorithm = DAT_ALG2_INI_FREE;
    dat_sensor_t *m = sensor_message(0, 1.5, 0.5);
    const double pos[2] = {1.0, 2.0}, vel[2] = {3.0, 4.0}, r[2] = {5.0, 6.0}, vr[2] = {7.0, 8.0};
    for (int k = 0; k < 2; ++k) {
        m->pos[k] = pos[k];
        m->vel[k] = vel[k];
        m->r[k] = r[k];
        m->vr[k] = vr[k];
    }
    dat_sensors_t s;
    dat_reject_t why;
    dat_satcount_t sat = 0;

    // Test
    assert_int_equal(dat_port_sensors_from_msg_sat(&id, m, &s, &sat, &why), 0);

    // Assert
    assert_int_equal(sat, 0);
    for (int k = 0; k < 2; ++k) {
        assert_true(dat_to_double(s.pos[k]) == pos[k]);
        assert_true(dat_to_double(s.vel[k]) == vel[k]);
        assert_true(dat_to_double(s.r[k]) == r[k]);
        assert_true(dat_to_double(s.vr[k]) == vr[k]);
    }
    assert_true(dat_to_double(s.ar[0]) == 0.5 && dat_to_double(s.ar[1]) == 0.0625);
    assert_true(dat_relpos_to_double(s.rel_pos[0][0]) == 1.5 && dat_relpos_to_double(s.rel_pos[0][1]) == 0.25);
    assert_true(dat_relpos_to_double(s.rel_pos[1][0]) == -0.5 && dat_relpos_to_double(s.rel_pos[1][1]) == 0.125);

    // Test + Assert: beyond Q16.15 in v_i, r_i and v_i^r, one component each
    m->vel[0] = 70000.0;
    m->r[1] = -70000.0;
    m->vr[0] = 70000.0;
    sat = 0;
    assert_int_equal(dat_port_sensors_from_msg_sat(&id, m, &s, &sat, &why), 0);
#if defined(DAT_ARITH_FIXED)
    assert_int_equal(sat, 3);
    assert_int_equal(s.vr[0], DAT_FIXED_MAX);
#else
    assert_int_equal(sat, 0);
    assert_true(dat_to_double(s.vr[0]) == 70000.0);
#endif
}

/* A FILTER that is not for this agent is rejected by the POSIX port, each
 * for its reason: another run (DAT_REJ_RUN), a sender that is no agent of
 * the run (-1 or n: DAT_REJ_AGENT, not DAT_REJ_NEIGHBOR). */
static void test_posix_filter_of_another_run_or_no_agent_rejected(void **state)
{
    (void)state;
    const struct {
        int32_t run, from;
        dat_reject_t want;
    } cases[3] = {{RUN + 1, 1, DAT_REJ_RUN}, {RUN, 4, DAT_REJ_AGENT}, {RUN, -1, DAT_REJ_AGENT}};
    for (int c = 0; c < 3; ++c) {
        // Fixture
        const dat_port_ident_t id = posix_ident(); /* n = 4 */
        const dat_filter_t m = filter_message(cases[c].run, 0, cases[c].from, 0.125, 0.0);
        dat_real_t w[DAT_MAX_DIM];
        dat_reject_t why = DAT_REJ_COUNT;
        dat_satcount_t sat = 0;

        // Test
        const int slot = dat_port_w_from_msg_sat(&id, &m, w, &sat, &why);

        // Assert
        assert_int_equal(slot, -1);
        assert_int_equal(why, cases[c].want);
    }
}

/* A neighbour's w beyond p (here w[2] = 1e6 for p = 2) is neither kept
 * (0 in the core's w) nor counted as a saturation, in every arithmetic. */
static void test_posix_filter_component_beyond_dim_ignored(void **state)
{
    (void)state;
    // Fixture
    const dat_port_ident_t id = posix_ident();
    const dat_filter_t m = filter_message(RUN, 0, 3, 0.125, 1e6);
    dat_real_t w[DAT_MAX_DIM];
    dat_reject_t why;
    dat_satcount_t sat = 0;

    // Test
    assert_int_equal(dat_port_w_from_msg_sat(&id, &m, w, &sat, &why), 1);

    // Assert
    assert_int_equal(sat, 0);
    assert_true(dat_to_double(w[0]) == 0.125 && dat_to_double(w[1]) == -0.25);
    assert_true(dat_to_double(w[2]) == 0.0);
}

/* The POSIX port's outgoing FILTER and COMMAND (p = 3): run, step, agent,
 * dim, and every component of u and w in its own field. */
static void test_posix_filter_and_command_to_msg(void **state)
{
    (void)state;
    // Fixture
    dat_port_ident_t id = posix_ident();
    id.dim = 3;
    const dat_real_t u[DAT_MAX_DIM] = {dat_from_double(1.5), dat_from_double(-2.0), dat_from_double(0.25)};
    const dat_real_t w[DAT_MAX_DIM] = {dat_from_double(-0.5), dat_from_double(3.0), dat_from_double(-4.0)};
    dat_filter_t f;
    dat_command_t c;

    // Test
    dat_port_filter_to_msg(&id, 42, w, &f);
    dat_port_command_to_msg(&id, 42, u, w, &c);

    // Assert
    assert_int_equal(f.run, RUN);
    assert_int_equal(f.step, 42);
    assert_int_equal(f.agent, 0);
    assert_int_equal(f.dim, 3);
    assert_int_equal(c.run, RUN);
    assert_int_equal(c.step, 42);
    assert_int_equal(c.agent, 0);
    assert_int_equal(c.dim, 3);
    for (int k = 0; k < 3; ++k) {
        assert_true(f.w[k] == dat_to_double(w[k]));
        assert_true(c.w[k] == dat_to_double(w[k]));
        assert_true(c.u[k] == dat_to_double(u[k]));
    }
}

/* p = 2: the outgoing FILTER's and COMMAND's third components are 0 on the
 * wire whatever the array holds beyond dim (a dat-export or a neighbour
 * reading w[2] sees no stray value).  Kills: dat_port_filter_to_msg's and
 * dat_port_command_to_msg's 'k < id->dim && k < 3' -> 'k < 3'. */
static void test_posix_filter_and_command_to_msg_beyond_dim_are_zero(void **state)
{
    (void)state;
    // Fixture
    dat_port_ident_t id = posix_ident();
    id.dim = 2;
    const dat_real_t u[DAT_MAX_DIM] = {dat_from_double(1.5), dat_from_double(-2.0), dat_from_double(0.25)};
    const dat_real_t w[DAT_MAX_DIM] = {dat_from_double(-0.5), dat_from_double(3.0), dat_from_double(-4.0)};
    dat_filter_t f;
    dat_command_t c;

    // Test
    dat_port_filter_to_msg(&id, 7, w, &f);
    dat_port_command_to_msg(&id, 7, u, w, &c);

    // Assert
    assert_int_equal(f.dim, 2);
    assert_int_equal(c.dim, 2);
    for (int k = 0; k < 2; ++k) {
        assert_true(f.w[k] == dat_to_double(w[k]));
        assert_true(c.w[k] == dat_to_double(w[k]));
        assert_true(c.u[k] == dat_to_double(u[k]));
    }
    assert_true(f.w[2] == 0.0);
    assert_true(c.w[2] == 0.0);
    assert_true(c.u[2] == 0.0);
}

/* ------------------------------------------------ dat_port_config */

#if !defined(DAT_ARITH_DOUBLE)
static int has_prefix(const char *s, const char *prefix) { return strncmp(s, prefix, strlen(prefix)) == 0; }
#endif

/* A configuration every build holds: Algorithm 2, p = 2, eps 0. */
static dat_port_config_t port_config(void)
{
    const dat_port_config_t in = {.algorithm = DAT_ALG2_INI_FREE, .dim = 2, .num_neighbors = 2, .alpha = 2.0,
                                  .beta = 1.0, .gamma = 1.0, .kappa = 1.0, .dt = 1e-3, .boundary_eps = 0.0,
                                  .upsilon0 = {0.5, -0.25, 0.0}};
    return in;
}

/* dat_port_config's verdict: 0, or -1 with its field and message */
static int port_config_check(const dat_port_config_t *in, const char **field, char *err, size_t errlen)
{
    dat_config_t cfg;
    *field = "(unset)";
    err[0] = '\0';
    return dat_port_config(in, &cfg, field, err, errlen);
}

/* A value beyond the format (float: |v| > FLT_MAX, fixed: > 65535.99997) that the
 * configuration does not read is not refused: kappa for Algorithm 1, upsilon0[k]
 * for k >= p.  What it reads is (double holds them all).  Kills, in the float
 * and fixed builds, config_value's 'if (!used) return 0' deleted and the
 * upsilon0 rows' 'in->dim > 2' -> 'in->dim > 1' and 'in->dim > 1' -> 'in->dim > 0'. */
static void test_posix_config_checks_only_what_the_core_reads(void **state)
{
    (void)state;
    // Fixture
    const char *field;
    char err[256];
    dat_port_config_t in = port_config();
    in.algorithm = DAT_ALG1_VEL_FREE;
    in.kappa = 1e300;
    in.upsilon0[2] = -1e300;

    // Test, Assert
    assert_int_equal(port_config_check(&in, &field, err, sizeof err), 0);
    in.dim = 1;
    in.upsilon0[1] = 1e300;
    assert_int_equal(port_config_check(&in, &field, err, sizeof err), 0);
    in.dim = 3;
    in.upsilon0[1] = 0.0;
    in.algorithm = DAT_ALG2_INI_FREE;
    in.kappa = 1.0;
#if defined(DAT_ARITH_DOUBLE)
    assert_int_equal(port_config_check(&in, &field, err, sizeof err), 0);
#else
    assert_int_equal(port_config_check(&in, &field, err, sizeof err), -1);
    assert_string_equal(field, "upsilon0");
    assert_true(has_prefix(err, "upsilon0[2] = -1e+300 is beyond the " DAT_ARITH_NAME " build's range ("));
    in.upsilon0[2] = 0.0;
    in.kappa = 1e300;
    assert_int_equal(port_config_check(&in, &field, err, sizeof err), -1);
    assert_string_equal(field, "kappa");
#endif
}

/* The largest value of the build in its message, with the digits that read back
 * as it (fixed: 65535.99996948242, 16 digits; float: FLT_MAX, 17), the value
 * with the fewest (100000, not 1e+05).  Kills shortest()'s 'digits = 6' ->
 * 'digits = 1' (fixed) and 'digits <= 17' -> 'digits <= 15' (fixed, float). */
static void test_posix_config_beyond_range_message(void **state)
{
    (void)state;
    // Fixture
    const char *field;
    char err[256];
    dat_port_config_t in = port_config();
#if defined(DAT_ARITH_FIXED)
    in.alpha = 100000.0;
    const char *want = "alpha = 100000 is beyond the fixed build's range (|value| must round to at most "
                       "65535.99996948242)";
#elif defined(DAT_ARITH_FLOAT)
    in.alpha = 1e39;
    const char *want = "alpha = 1e+39 is beyond the float build's range (|value| must be at most "
                       "3.4028234663852886e+38)";
#else
    in.alpha = 1e300;
    const char *want = NULL;
#endif

    // Test
    const int rc = port_config_check(&in, &field, err, sizeof err);

    // Assert
    if (want == NULL) {
        assert_int_equal(rc, 0);
    } else {
        assert_int_equal(rc, -1);
        assert_string_equal(field, "alpha");
        assert_string_equal(err, want);
    }
}

/* A gain or boundary_eps > 0 that rounds to 0 is refused (float: 1e-60, fixed:
 * below 2^-16), named by its scenario key; 0 itself is not (eps 0: the exact sgn),
 * nor a gain of 0 (dat_init refuses that with its own reason).  Kills the kappa
 * row's nonzero 1 -> 0 (float, fixed). */
static void test_posix_config_gain_that_rounds_to_0(void **state)
{
    (void)state;
    // Fixture
    const char *field;
    char err[256];
    dat_port_config_t in = port_config();
    in.kappa = 1e-60;

    // Test
    const int rc = port_config_check(&in, &field, err, sizeof err);

    // Assert
#if defined(DAT_ARITH_DOUBLE)
    assert_int_equal(rc, 0);
#else
    assert_int_equal(rc, -1);
    assert_string_equal(field, "kappa");
    assert_string_equal(err, "kappa = 1e-60 rounds to 0 in the " DAT_ARITH_NAME " build");
    in.kappa = 1.0;
    in.boundary_eps = 1e-60;
    assert_int_equal(port_config_check(&in, &field, err, sizeof err), -1);
    assert_string_equal(field, "boundary_eps");
    assert_string_equal(err, "boundary_eps = 1e-60 rounds to 0 in the " DAT_ARITH_NAME " build");
#endif
    in.kappa = 0.0;
    in.boundary_eps = 0.0;
    assert_int_equal(port_config_check(&in, &field, err, sizeof err), 0);
}

/* A dt > 0 the period's format cannot hold is refused first, as "dt"
 * (float: 1e-50 rounds to 0; fixed: below half of Q0.31's LSB); double
 * holds it.  Without a field pointer (dat-agent's call) only the message.
 * Kills config_dt's '*field = "dt"' -> '*field = ""' (float, fixed). */
static void test_posix_config_dt_the_format_cannot_hold(void **state)
{
    (void)state;
    // Fixture
    const char *field;
    char err[256];
    dat_port_config_t in = port_config();
    in.dt = 1e-50;
    in.alpha = 1e300; /* beyond float and fixed: dt is checked before it */

    // Test
    const int rc = port_config_check(&in, &field, err, sizeof err);

    // Assert
#if defined(DAT_ARITH_DOUBLE)
    assert_int_equal(rc, 0);
#else
    assert_int_equal(rc, -1);
    assert_string_equal(field, "dt");
#if defined(DAT_ARITH_FIXED)
    assert_true(has_prefix(err, "dt = 1e-50 s cannot be held by the fixed build's period format (Q"));
#else
    assert_string_equal(err, "dt = 1e-50 s rounds to 0 in the float build");
#endif
    dat_config_t cfg;
    err[0] = '\0';
    assert_int_equal(dat_port_config(&in, &cfg, NULL, err, sizeof err), -1);
    assert_true(has_prefix(err, "dt = 1e-50 s "));
#endif
}

/* p and the neighbour count beyond a uint8_t become 0 (which dat_init
 * refuses), not their low byte (257 -> 1, a configuration that would pass).
 * Kills dat_port_config's 'in->dim > 0 && in->dim <= 255 ? in->dim : 0' ->
 * '(uint8_t)in->dim'. */
static void test_posix_config_counts_beyond_a_byte_are_0(void **state)
{
    (void)state;
    // Fixture
    dat_port_config_t in = port_config();
    in.dim = 257;
    in.num_neighbors = 258;
    dat_config_t cfg;
    char err[256];
    dat_agent_t core;

    // Test
    const int rc = dat_port_config(&in, &cfg, NULL, err, sizeof err);

    // Assert
    assert_int_equal(rc, 0);
    assert_int_equal(cfg.dim, 0);
    assert_int_equal(cfg.num_neighbors, 0);
    assert_int_equal(dat_init(&core, &cfg), DAT_ERR_DIM);
    in.dim = 2;
    assert_int_equal(dat_port_config(&in, &cfg, NULL, err, sizeof err), 0);
    assert_int_equal(cfg.dim, 2);
    assert_int_equal(cfg.num_neighbors, 0);
    assert_int_equal(dat_init(&core, &cfg), DAT_ERR_NEIGHBORS);
    in.num_neighbors = -1;
    in.dim = -1;
    assert_int_equal(dat_port_config(&in, &cfg, NULL, err, sizeof err), 0);
    assert_int_equal(cfg.dim, 0);
    assert_int_equal(cfg.num_neighbors, 0);
}

int main(void)
{
    const struct CMUnitTest tests[] = {
        cmocka_unit_test(test_cm_init_refuses_bad_neighbor_list),
        cmocka_unit_test(test_cm_event_before_run_latched_is_rejected),
        cmocka_unit_test(test_cm_nonfinite_sensor_rejected),
        cmocka_unit_test(test_cm_nonfinite_repeat_rejected),
        cmocka_unit_test(test_cm_nonfinite_first_sensor_rejected),
        cmocka_unit_test(test_cm_largest_finite_double_accepted),
        cmocka_unit_test(test_cm_nonfinite_unread_field_rejected),
        cmocka_unit_test(test_cm_nonfinite_filter_rejected),
        cmocka_unit_test(test_cm_filter_first_copy_kept),
        cmocka_unit_test(test_cm_filter_non_neighbor_rejected),
        cmocka_unit_test(test_cm_early_filter_of_other_run_dropped),
        cmocka_unit_test(test_cm_early_filter_replaced_by_other_run),
        cmocka_unit_test(test_cm_early_filter_saturations_count_only_if_kept),
        cmocka_unit_test(test_cm_event_hash_is_lcm_gens),
        cmocka_unit_test(test_cm_alg2_repeat_no_filter),
        cmocka_unit_test(test_cm_trailing_bytes_rejected),
        cmocka_unit_test(test_cm_rejected_count_sticks_at_its_maximum),
        cmocka_unit_test(test_cm_payload_shorter_than_a_hash_rejected),
        cmocka_unit_test(test_cm_frame_sizes_are_lcm_gens),
        cmocka_unit_test(test_cm_sensor_not_ours_rejected),
        cmocka_unit_test(test_cm_sensor_and_filter_of_other_steps_rejected),
        cmocka_unit_test(test_cm_sensor_of_the_step_before_rejected_unless_just_done),
        cmocka_unit_test(test_cm_repeat_while_waiting),
        cmocka_unit_test(test_cm_max_neighbors_step),
        cmocka_unit_test(test_cm_hello_until_step_0),
        cmocka_unit_test(test_cm_hello_and_latched_run_on_the_wire),
        cmocka_unit_test(test_cm_tick_reads_all_the_link_holds),
        cmocka_unit_test(test_cm_end_and_abort_stop_the_task),
        cmocka_unit_test(test_cm_malformed_event_rejected),
        cmocka_unit_test(test_cm_event_kind_compared_whole),
        cmocka_unit_test(test_cm_frame_lengths),
        cmocka_unit_test(test_cm_frame_resync),
        cmocka_unit_test(test_cm_frame_check_bytes),
        cmocka_unit_test(test_cm_frame_after_frame_needs_both_sync_bytes),
        cmocka_unit_test(test_cm_other_types_ignored),
        cmocka_unit_test(test_cm_relpos_beyond_format_counted),
        cmocka_unit_test(test_cm_overflowing_step_reports_the_core_error),
        cmocka_unit_test(test_cm_converts_what_the_algorithm_reads),
        cmocka_unit_test(test_cm_sensor_rows_and_components_converted),
        cmocka_unit_test(test_cm_filter_beyond_format_counted),
        cmocka_unit_test(test_posix_sensor_beyond_format_counted),
        cmocka_unit_test(test_posix_sensor_alg1_converts_what_it_reads),
        cmocka_unit_test(test_posix_filter_beyond_format_counted),
        cmocka_unit_test(test_posix_sensor_other_neighbor_ids_rejected),
        cmocka_unit_test(test_posix_filter_wrong_dim_rejected),
        cmocka_unit_test(test_posix_sensor_of_another_run_agent_dim_or_count_rejected),
        cmocka_unit_test(test_posix_sensor_alg2_fields_from_their_own_wire_fields),
        cmocka_unit_test(test_posix_filter_of_another_run_or_no_agent_rejected),
        cmocka_unit_test(test_posix_filter_component_beyond_dim_ignored),
        cmocka_unit_test(test_posix_filter_and_command_to_msg),
        cmocka_unit_test(test_posix_filter_and_command_to_msg_beyond_dim_are_zero),
        cmocka_unit_test(test_posix_config_checks_only_what_the_core_reads),
        cmocka_unit_test(test_posix_config_beyond_range_message),
        cmocka_unit_test(test_posix_config_gain_that_rounds_to_0),
        cmocka_unit_test(test_posix_config_dt_the_format_cannot_hold),
        cmocka_unit_test(test_posix_config_counts_beyond_a_byte_are_0),
    };
    return cmocka_run_group_tests_name("ports (" DAT_ARITH_NAME ")", tests, NULL, NULL);
}
