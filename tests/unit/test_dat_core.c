/*
 * test_dat_core.c - CMocka unit tests of the firmware core (firmware/core/src/dat.c).
 *
 * Built once per arithmetic (-DDAT_ARITH_DOUBLE / _FLOAT / _FIXED) by
 * mk/unit.mk; see unit_arith.h for the tolerances and the rules that keep
 * this one source valid for every arithmetic.
 *
 * Equations under test (Ghapani, Ren, Chen, Song; dat.h):
 *   Algorithm 1: (vel-free-fil-in)  d/dt ups = y - beta sum(w_i-w_j) - gamma sum sgn(w_i-w_j) - a^r
 *                (vel-free-fil)     w = ups - alpha y
 *                (vel-free-control) u = -alpha y + beta sum(w_i-w_j) + gamma sum sgn(w_i-w_j) + a^r
 *   Algorithm 2: (ini-free-fil-in)  d/dt ups = y - beta w - gamma sgn(w) - kappa r - kappa v^r - a^r
 *                (ini-free-fil)     w = ups - alpha y
 *                (ini-free-control) u = -kappa(x-r) - kappa(v-v^r) - alpha y + beta w
 *                                       + gamma sgn(w) + a^r
 *   with y = sum_j (x_i - x_j) and forward Euler ups(k+1) = ups(k) + dt * d/dt ups(k).
 *
 * Unless a test says otherwise the gains are those of default_cfg():
 *   alpha = 2, beta = 3, gamma = 0.5, kappa = 1.5, dt = 0.125, eps = 0, ups0 = 0.
 */
#include <setjmp.h>
#include <stdarg.h>
#include <stddef.h>
#include <stdint.h>
#include <string.h>

#include <cmocka.h>

#include "dat/dat.h"
#include "unit_arith.h"

#define ALPHA 2.0
#define BETA 3.0
#define GAMMA 0.5
#define KAPPA 1.5
#define DT 0.125

/* ------------------------------------------------------------------ helpers */

static dat_config_t default_cfg(dat_algorithm_t alg, unsigned dim, unsigned nn)
{
    dat_config_t c;
    memset(&c, 0, sizeof c);
    c.algorithm = alg;
    c.dim = (uint8_t)dim;
    c.num_neighbors = (uint8_t)nn;
    c.alpha = R(ALPHA);
    c.beta = R(BETA);
    c.gamma = R(GAMMA);
    c.kappa = R(KAPPA);
    c.dt = R(DT);
    c.boundary_eps = dat_zero();
    for (unsigned k = 0; k < DAT_MAX_DIM; ++k) {
        c.upsilon0[k] = dat_zero();
    }
    return c;
}

static void sensors_zero(dat_sensors_t *s)
{
    for (unsigned k = 0; k < DAT_MAX_DIM; ++k) {
        for (unsigned j = 0; j < DAT_MAX_NEIGHBORS; ++j) {
            s->rel_pos[j][k] = dat_zero();
        }
        s->pos[k] = dat_zero();
        s->vel[k] = dat_zero();
        s->r[k] = dat_zero();
        s->vr[k] = dat_zero();
        s->ar[k] = dat_zero();
    }
}

static void nw_fill(dat_neighbor_w_t *nw, double v)
{
    for (unsigned j = 0; j < DAT_MAX_NEIGHBORS; ++j) {
        for (unsigned k = 0; k < DAT_MAX_DIM; ++k) {
            (*nw)[j][k] = R(v);
        }
    }
}

static void init_agent(dat_agent_t *a, const dat_config_t *c)
{
    assert_int_equal(dat_init(a, c), DAT_OK);
}

/* One dat_step that must succeed; u, w (as double) out.  Also checks that
 * phase 1 (dat_filter_output) gives the same w as phase 2 reports. */
static void step_ok(dat_agent_t *a, const dat_sensors_t *s, const dat_neighbor_w_t *nw,
                    double u[DAT_MAX_DIM], double w[DAT_MAX_DIM])
{
    dat_real_t w1[DAT_MAX_DIM];
    dat_real_t ur[DAT_MAX_DIM];
    dat_real_t wr[DAT_MAX_DIM];
    assert_int_equal(dat_filter_output(a, s, w1), DAT_OK);
    assert_int_equal(dat_step(a, s, nw, ur, wr), DAT_OK);
    for (unsigned k = 0; k < DAT_MAX_DIM; ++k) {
        u[k] = D(ur[k]);
        w[k] = D(wr[k]);
        assert_exact(D(w1[k]), w[k]);
    }
}

static double ups(const dat_agent_t *a, unsigned k) { return D(a->upsilon[k]); }

/* The fixture of the tests of one agent: agent a of the test's config c
 * (default_cfg and what the test changes in it), sensors s all 0, the
 * neighbours' w nw all 0; the test then sets the inputs it is about. */
typedef struct {
    dat_agent_t a;
    dat_sensors_t s;
    dat_neighbor_w_t nw;
} one_agent_t;

static void one_agent(one_agent_t *f, const dat_config_t *c)
{
    init_agent(&f->a, c);
    sensors_zero(&f->s);
    nw_fill(&f->nw, 0.0);
}

/* ======================================================= Algorithm 1 terms */

/* (vel-free-fil) and the -alpha y term of (vel-free-control), the +y term of
 * (vel-free-fil-in): only rel_pos nonzero; neighbours' w equal to w_i so every
 * w_i - w_j is 0 (no beta or gamma contribution). */
static void test_alg1_term_relpos(void **state)
{
    (void)state;
    // Fixture
    dat_config_t c = default_cfg(DAT_ALG1_VEL_FREE, 1, 2);
    one_agent_t f;
    one_agent(&f, &c);
    f.s.rel_pos[0][0] = RP(0.5);
    f.s.rel_pos[1][0] = RP(0.25); /* y = 0.75 */
    nw_fill(&f.nw, -1.5); /* = w_i = 0 - 2*0.75 */
    double u[DAT_MAX_DIM], w[DAT_MAX_DIM];

    // Test
    step_ok(&f.a, &f.s, &f.nw, u, w);

    // Assert
    assert_near(w[0], -1.5, TOL_ABS);           /* w = ups - alpha y = 0 - 2*0.75 */
    assert_near(u[0], -1.5, TOL_ABS);           /* u = -alpha y = -1.5 */
    assert_near(ups(&f.a, 0), 0.09375, TOL_ABS); /* ups = 0 + 0.125 * y(0.75) */
    assert_int_equal(f.a.step, 1);
}

/* beta sum(w_i - w_j), alone: differences +0.5 and -1.5, so the sgn sum is
 * +1 - 1 = 0 and only the beta term remains. */
static void test_alg1_term_beta(void **state)
{
    (void)state;
    // Fixture
    dat_config_t c = default_cfg(DAT_ALG1_VEL_FREE, 1, 2);
    c.upsilon0[0] = R(1.0); /* w_i = 1 (no rel_pos) */
    one_agent_t f;
    one_agent(&f, &c);
    f.nw[0][0] = R(0.5); /* w_i - w_0 = +0.5 */
    f.nw[1][0] = R(2.5); /* w_i - w_1 = -1.5 */
    double u[DAT_MAX_DIM], w[DAT_MAX_DIM];

    // Test
    step_ok(&f.a, &f.s, &f.nw, u, w);

    // Assert
    assert_near(w[0], 1.0, TOL_ABS);
    assert_near(u[0], -3.0, TOL_ABS);          /* beta * (-1.0) */
    assert_near(ups(&f.a, 0), 1.375, TOL_ABS); /* 1 + 0.125 * (+3.0) */
}

/* gamma sum sgn(w_i - w_j), alone: differences +0.5, +0.25, -0.75 sum to 0
 * (no beta term) but their signs sum to +1. */
static void test_alg1_term_gamma(void **state)
{
    (void)state;
    // Fixture
    dat_config_t c = default_cfg(DAT_ALG1_VEL_FREE, 1, 3);
    c.upsilon0[0] = R(1.0);
    one_agent_t f;
    one_agent(&f, &c);
    f.nw[0][0] = R(0.5);
    f.nw[1][0] = R(0.75);
    f.nw[2][0] = R(1.75);
    double u[DAT_MAX_DIM], w[DAT_MAX_DIM];

    // Test
    step_ok(&f.a, &f.s, &f.nw, u, w);

    // Assert
    assert_near(u[0], 0.5, TOL_ABS);            /* gamma * (+1 +1 -1) */
    assert_near(ups(&f.a, 0), 0.9375, TOL_ABS); /* 1 + 0.125 * (-0.5) */
}

/* +a^r in (vel-free-control), -a^r in (vel-free-fil-in), alone. */
static void test_alg1_term_ar(void **state)
{
    (void)state;
    // Fixture
    dat_config_t c = default_cfg(DAT_ALG1_VEL_FREE, 1, 2);
    one_agent_t f;
    one_agent(&f, &c);
    f.s.ar[0] = R(0.75);
    /* f.nw: 0 (one_agent) = w_i */
    double u[DAT_MAX_DIM], w[DAT_MAX_DIM];

    // Test
    step_ok(&f.a, &f.s, &f.nw, u, w);

    // Assert
    assert_near(u[0], 0.75, TOL_ABS);
    assert_near(ups(&f.a, 0), -0.09375, TOL_ABS); /* 0 + 0.125 * (-0.75) */
}

/* All terms at once, p = 2, two neighbours.
 * Component 0: ups0 = 1, rel_pos = {0.5, -0.25} -> y = 0.25, alpha y = 0.5,
 *   w = 1 - 0.5 = 0.5; w_j = {0.25, -0.5} -> dw = {0.25, 1.0}, sum dw = 1.25,
 *   sum sgn = 2; a^r = 0.5.
 *   u = -0.5 + 3*1.25 + 0.5*2 + 0.5 = -0.5 + 3.75 + 1 + 0.5 = 4.75
 *   ups_dot = 0.25 - 3.75 - 1 - 0.5 = -5.0; ups(1) = 1 + 0.125*(-5) = 0.375
 * Component 1: ups0 = -0.5, rel_pos = {-1.0, 0.5} -> y = -0.5, alpha y = -1,
 *   w = -0.5 + 1 = 0.5; w_j = {0.5, 1.5} -> dw = {0, -1}, sum dw = -1,
 *   sum sgn = 0 + (-1) = -1; a^r = -0.25.
 *   u = 1 + 3*(-1) + 0.5*(-1) - 0.25 = -2.75
 *   ups_dot = -0.5 + 3 + 0.5 + 0.25 = 3.25; ups(1) = -0.5 + 0.40625 = -0.09375
 * Component 2 (beyond p): u = w = 0, ups untouched. */
static void test_alg1_combined(void **state)
{
    (void)state;
    // Fixture
    dat_config_t c = default_cfg(DAT_ALG1_VEL_FREE, 2, 2);
    c.upsilon0[0] = R(1.0);
    c.upsilon0[1] = R(-0.5);
    one_agent_t f;
    one_agent(&f, &c);
    f.s.rel_pos[0][0] = RP(0.5);
    f.s.rel_pos[1][0] = RP(-0.25);
    f.s.rel_pos[0][1] = RP(-1.0);
    f.s.rel_pos[1][1] = RP(0.5);
    f.s.ar[0] = R(0.5);
    f.s.ar[1] = R(-0.25);
    f.nw[0][0] = R(0.25);
    f.nw[1][0] = R(-0.5);
    f.nw[0][1] = R(0.5);
    f.nw[1][1] = R(1.5);
    double u[DAT_MAX_DIM], w[DAT_MAX_DIM];

    // Test
    step_ok(&f.a, &f.s, &f.nw, u, w);

    // Assert
    assert_near(w[0], 0.5, TOL_ABS);
    assert_near(w[1], 0.5, TOL_ABS);
    assert_near(u[0], 4.75, TOL_ABS);
    assert_near(u[1], -2.75, TOL_ABS);
    assert_near(ups(&f.a, 0), 0.375, TOL_ABS);
    assert_near(ups(&f.a, 1), -0.09375, TOL_ABS);
    assert_exact(u[2], 0.0);
    assert_exact(w[2], 0.0);
    assert_exact(ups(&f.a, 2), 0.0);
    assert_int_equal(f.a.step, 1);
}

/* alpha y from relative positions finer than dat_real_t's LSB: the fixed
 * build keeps x_i - x_j in their own format (Q11.20) and rounds each edge's
 * alpha (x_i - x_j) once, so w = ups - alpha y is within nn/2 LSB of the exact
 * value (in Q16.15, 1.1e-5 m would have been 0: w off by alpha * 2.2e-5 =
 * 4.4e-4 m/s, 14 LSB).  alpha = 20 (the paper's case 1), rel_pos = {1.1e-5,
 * 1.1e-5}: 11.5 LSB of Q11.20 each, alpha times it 7.2 LSB of Q16.15. */
static void test_alg1_fine_relative_positions(void **state)
{
    (void)state;
    // Fixture
    dat_config_t c = default_cfg(DAT_ALG1_VEL_FREE, 1, 2);
    c.alpha = R(20.0);
    c.upsilon0[0] = R(1.0);
    one_agent_t f;
    one_agent(&f, &c);
    f.s.rel_pos[0][0] = RP(1.1e-5);
    f.s.rel_pos[1][0] = RP(1.1e-5);
    dat_real_t w[DAT_MAX_DIM];

    // Test
    assert_int_equal(dat_filter_output(&f.a, &f.s, w), DAT_OK);

    // Assert
    const double exact =
        1.0 - 20.0 * (dat_relpos_to_double(f.s.rel_pos[0][0]) + dat_relpos_to_double(f.s.rel_pos[1][0]));
#if defined(DAT_ARITH_FIXED)
    assert_near(dat_to_double(w[0]), exact, 2 * 0.5 * UNIT_LSB); /* one rounding per edge */
#else
    assert_near(dat_to_double(w[0]), exact, TOL_ABS);
#endif
}

#if defined(DAT_ARITH_FIXED)
/* y = sum_j (x_i - x_j) saturates in the relative positions' format (2048 m
 * in Q11.20), counted, while alpha y, the Q16.15 sum of the edges' products,
 * does not: rel_pos = {1500, 1500}, alpha = 20: y -> 2048 (one event), alpha y
 * = 60000 exactly; the filter integrates the saturated y. */
static void test_alg1_relative_position_sum_saturates(void **state)
{
    (void)state;
    // Fixture
    dat_config_t c = default_cfg(DAT_ALG1_VEL_FREE, 1, 2);
    c.alpha = R(20.0);
    c.dt = R(0.125);
    one_agent_t f;
    one_agent(&f, &c);
    f.s.rel_pos[0][0] = RP(1500.0);
    f.s.rel_pos[1][0] = RP(1500.0);
    nw_fill(&f.nw, -60000.0); /* = w: no dw, no sgn */
    double u[DAT_MAX_DIM], w[DAT_MAX_DIM];

    // Test
    step_ok(&f.a, &f.s, &f.nw, u, w);

    // Assert
    assert_exact(w[0], -60000.0);
    assert_exact(u[0], -60000.0);
    assert_int_equal(f.a.saturations, 1);
    assert_near(ups(&f.a, 0), 0.125 * ((double)DAT_FIXED_MAX * DAT_FIXED_RELPOS_LSB), TOL_ABS);
}
#endif

/* ======================================================= Algorithm 2 terms */

/* -kappa (x - r) of (ini-free-control), alone: x = 0.5, r = 0 (so the
 * filter's -kappa r is 0), w = 0. */
static void test_alg2_term_kappa_pos_error(void **state)
{
    (void)state;
    // Fixture
    dat_config_t c = default_cfg(DAT_ALG2_INI_FREE, 1, 2);
    one_agent_t f;
    one_agent(&f, &c);
    f.s.pos[0] = R(0.5);
    double u[DAT_MAX_DIM], w[DAT_MAX_DIM];

    // Test
    step_ok(&f.a, &f.s, NULL, u, w);

    // Assert
    assert_near(w[0], 0.0, TOL_ABS);
    assert_near(u[0], -0.75, TOL_ABS);       /* -1.5 * 0.5 */
    assert_near(ups(&f.a, 0), 0.0, TOL_ABS); /* the position error does not enter the filter */
}

/* -kappa r of (ini-free-fil-in), alone: x = r = 0.5, so x - r = 0. */
static void test_alg2_term_kappa_r_filter(void **state)
{
    (void)state;
    // Fixture
    dat_config_t c = default_cfg(DAT_ALG2_INI_FREE, 1, 2);
    one_agent_t f;
    one_agent(&f, &c);
    f.s.pos[0] = R(0.5);
    f.s.r[0] = R(0.5);
    double u[DAT_MAX_DIM], w[DAT_MAX_DIM];

    // Test
    step_ok(&f.a, &f.s, NULL, u, w);

    // Assert
    assert_near(u[0], 0.0, TOL_ABS);
    assert_near(ups(&f.a, 0), -0.09375, TOL_ABS); /* 0.125 * (-1.5 * 0.5) */
}

/* -kappa (v - v^r) of (ini-free-control), alone: v = 0.5, v^r = 0. */
static void test_alg2_term_kappa_vel_error(void **state)
{
    (void)state;
    // Fixture
    dat_config_t c = default_cfg(DAT_ALG2_INI_FREE, 1, 2);
    one_agent_t f;
    one_agent(&f, &c);
    f.s.vel[0] = R(0.5);
    double u[DAT_MAX_DIM], w[DAT_MAX_DIM];

    // Test
    step_ok(&f.a, &f.s, NULL, u, w);

    // Assert
    assert_near(u[0], -0.75, TOL_ABS);
    assert_near(ups(&f.a, 0), 0.0, TOL_ABS);
}

/* -kappa v^r of (ini-free-fil-in), alone: v = v^r = 0.25. */
static void test_alg2_term_kappa_vr_filter(void **state)
{
    (void)state;
    // Fixture
    dat_config_t c = default_cfg(DAT_ALG2_INI_FREE, 1, 2);
    one_agent_t f;
    one_agent(&f, &c);
    f.s.vel[0] = R(0.25);
    f.s.vr[0] = R(0.25);
    double u[DAT_MAX_DIM], w[DAT_MAX_DIM];

    // Test
    step_ok(&f.a, &f.s, NULL, u, w);

    // Assert
    assert_near(u[0], 0.0, TOL_ABS);
    assert_near(ups(&f.a, 0), -0.046875, TOL_ABS); /* 0.125 * (-1.5 * 0.25) */
}

/* -alpha y of (ini-free-control) and +y of (ini-free-fil-in): rel_pos with
 * ups0 = alpha y so that w = 0 (no beta, no gamma). */
static void test_alg2_term_relpos(void **state)
{
    (void)state;
    // Fixture
    dat_config_t c = default_cfg(DAT_ALG2_INI_FREE, 1, 2);
    c.upsilon0[0] = R(1.5); /* = alpha * 0.75 */
    one_agent_t f;
    one_agent(&f, &c);
    f.s.rel_pos[0][0] = RP(0.5);
    f.s.rel_pos[1][0] = RP(0.25);
    double u[DAT_MAX_DIM], w[DAT_MAX_DIM];

    // Test
    step_ok(&f.a, &f.s, NULL, u, w);

    // Assert
    assert_near(w[0], 0.0, TOL_ABS);            /* (ini-free-fil): 1.5 - 2*0.75 */
    assert_near(u[0], -1.5, TOL_ABS);           /* -alpha y */
    assert_near(ups(&f.a, 0), 1.59375, TOL_ABS); /* 1.5 + 0.125 * 0.75 */
}

/* +beta w (control) and -beta w (filter): two agents that differ only in beta
 * (3 and 1), same w = 0.5 > 0, so gamma sgn(w) is the same in both and the
 * difference isolates the beta term. */
static void test_alg2_term_beta_w(void **state)
{
    (void)state;
    // Fixture
    dat_config_t c3 = default_cfg(DAT_ALG2_INI_FREE, 1, 2);
    c3.upsilon0[0] = R(0.5); /* w = 0.5 */
    dat_config_t c1 = c3;
    c1.beta = R(1.0);
    dat_agent_t a3, a1;
    init_agent(&a3, &c3);
    init_agent(&a1, &c1);
    dat_sensors_t s;
    sensors_zero(&s);
    double u3[DAT_MAX_DIM], w3[DAT_MAX_DIM], u1[DAT_MAX_DIM], w1[DAT_MAX_DIM];

    // Test
    step_ok(&a3, &s, NULL, u3, w3);
    step_ok(&a1, &s, NULL, u1, w1);

    // Assert
    assert_near(w3[0], 0.5, TOL_ABS);
    assert_near(u3[0], 2.0, TOL_ABS);            /* 3*0.5 + 0.5*1 */
    assert_near(u1[0], 1.0, TOL_ABS);            /* 1*0.5 + 0.5*1 */
    assert_near(u3[0] - u1[0], 1.0, TOL_ABS);    /* (3 - 1) * w */
    assert_near(ups(&a3, 0), 0.25, TOL_ABS);     /* 0.5 + 0.125 * (-2.0) */
    assert_near(ups(&a1, 0), 0.375, TOL_ABS);    /* 0.5 + 0.125 * (-1.0) */
}

/* +gamma sgn(w) (control) and -gamma sgn(w) (filter): two agents that differ
 * only in gamma (0.5 and 2), same w = -0.25 < 0. */
static void test_alg2_term_gamma_sgn(void **state)
{
    (void)state;
    // Fixture
    dat_config_t ca = default_cfg(DAT_ALG2_INI_FREE, 1, 2);
    ca.upsilon0[0] = R(-0.25);
    dat_config_t cb = ca;
    cb.gamma = R(2.0);
    dat_agent_t aa, ab;
    init_agent(&aa, &ca);
    init_agent(&ab, &cb);
    dat_sensors_t s;
    sensors_zero(&s);
    double ua[DAT_MAX_DIM], wa[DAT_MAX_DIM], ub[DAT_MAX_DIM], wb[DAT_MAX_DIM];

    // Test
    step_ok(&aa, &s, NULL, ua, wa);
    step_ok(&ab, &s, NULL, ub, wb);

    // Assert
    assert_near(ua[0], -1.25, TOL_ABS);           /* 3*(-0.25) + 0.5*(-1) */
    assert_near(ub[0], -2.75, TOL_ABS);           /* 3*(-0.25) + 2*(-1) */
    assert_near(ub[0] - ua[0], -1.5, TOL_ABS);    /* (2 - 0.5) * sgn(w) */
    assert_near(ups(&aa, 0), -0.09375, TOL_ABS);  /* -0.25 + 0.125 * 1.25 */
    assert_near(ups(&ab, 0), 0.09375, TOL_ABS);   /* -0.25 + 0.125 * 2.75 */
}

/* +a^r (control), -a^r (filter), alone. */
static void test_alg2_term_ar(void **state)
{
    (void)state;
    // Fixture
    dat_config_t c = default_cfg(DAT_ALG2_INI_FREE, 1, 2);
    one_agent_t f;
    one_agent(&f, &c);
    f.s.ar[0] = R(0.75);
    double u[DAT_MAX_DIM], w[DAT_MAX_DIM];

    // Test
    step_ok(&f.a, &f.s, NULL, u, w);

    // Assert
    assert_near(u[0], 0.75, TOL_ABS);
    assert_near(ups(&f.a, 0), -0.09375, TOL_ABS);
}

/* All terms at once, p = 1, three neighbours.
 *   ups0 = 1, rel_pos = {0.25, -0.5, 0.5} -> y = 0.25, alpha y = 0.5, w = 0.5
 *   x = 2, r = 1.5 -> kappa (x - r) = 0.75;  v = -0.5, v^r = 0.5 -> kappa (v - v^r) = -1.5
 *   a^r = 0.25
 *   u = -0.75 + 1.5 - 0.5 + 3*0.5 + 0.5*1 + 0.25 = 2.5
 *   ups_dot = 0.25 - 1.5 - 0.5 - 1.5*1.5 - 1.5*0.5 - 0.25
 *           = 0.25 - 1.5 - 0.5 - 2.25 - 0.75 - 0.25 = -5.0
 *   ups(1) = 1 + 0.125 * (-5) = 0.375 */
static void test_alg2_combined(void **state)
{
    (void)state;
    // Fixture
    dat_config_t c = default_cfg(DAT_ALG2_INI_FREE, 1, 3);
    c.upsilon0[0] = R(1.0);
    one_agent_t f;
    one_agent(&f, &c);
    f.s.rel_pos[0][0] = RP(0.25);
    f.s.rel_pos[1][0] = RP(-0.5);
    f.s.rel_pos[2][0] = RP(0.5);
    f.s.pos[0] = R(2.0);
    f.s.r[0] = R(1.5);
    f.s.vel[0] = R(-0.5);
    f.s.vr[0] = R(0.5);
    f.s.ar[0] = R(0.25);
    double u[DAT_MAX_DIM], w[DAT_MAX_DIM];

    // Test
    step_ok(&f.a, &f.s, NULL, u, w);

    // Assert
    assert_near(w[0], 0.5, TOL_ABS);
    assert_near(u[0], 2.5, TOL_ABS);
    assert_near(ups(&f.a, 0), 0.375, TOL_ABS);
    assert_exact(u[1], 0.0);
    assert_exact(u[2], 0.0);
    assert_int_equal(f.a.step, 1);
}

/* Algorithm 2 ignores neighbor_w entirely (it may be NULL, and garbage in it
 * changes nothing). */
static void test_alg2_ignores_neighbor_w(void **state)
{
    (void)state;
    // Fixture
    dat_config_t c = default_cfg(DAT_ALG2_INI_FREE, 1, 3);
    c.upsilon0[0] = R(1.0);
    dat_agent_t a, b;
    init_agent(&a, &c);
    init_agent(&b, &c);
    dat_sensors_t s;
    sensors_zero(&s);
    s.rel_pos[0][0] = RP(0.25);
    s.ar[0] = R(0.25);
    dat_neighbor_w_t nw;
    nw_fill(&nw, 7.0);
    double ua[DAT_MAX_DIM], wa[DAT_MAX_DIM], ub[DAT_MAX_DIM], wb[DAT_MAX_DIM];

    // Test
    step_ok(&a, &s, NULL, ua, wa);
    step_ok(&b, &s, &nw, ub, wb);

    // Assert
    assert_exact(ua[0], ub[0]);
    assert_exact(ups(&a, 0), ups(&b, 0));
    assert_near(ua[0], 3.0 * 0.5 + 0.5 - 0.5 + 0.25, TOL_ABS); /* w = 1 - 0.5 = 0.5 */
}

/* ==================================================================== sgn */

/* Algorithm 1: a zero difference w_i - w_j contributes exactly 0 to the sgn
 * sum.  Neighbours w = {0.5, 0.25}, w_i = 0.5: dw = {0, 0.25}.
 *   u = beta*0.25 + gamma*(0 + 1) = 0.75 + 0.5 = 1.25
 *   (sgn(0) = +1 would give 1.75, sgn(0) = -1 would give 0.75). */
static void test_sgn_zero_difference_alg1(void **state)
{
    (void)state;
    // Fixture
    dat_config_t c = default_cfg(DAT_ALG1_VEL_FREE, 1, 2);
    c.upsilon0[0] = R(0.5);
    dat_agent_t a, b;
    init_agent(&a, &c);
    c.num_neighbors = 1;
    init_agent(&b, &c);
    dat_sensors_t s;
    sensors_zero(&s);
    dat_neighbor_w_t nw;
    nw_fill(&nw, 0.5);
    nw[1][0] = R(0.25);
    double u[DAT_MAX_DIM], w[DAT_MAX_DIM], ub[DAT_MAX_DIM], wb[DAT_MAX_DIM];

    // Test
    step_ok(&a, &s, &nw, u, w);
    step_ok(&b, &s, &nw, ub, wb); /* one neighbour, dw = 0 only */

    // Assert
    assert_near(u[0], 1.25, TOL_ABS);
    assert_near(ups(&a, 0), 0.5 - 0.125 * 1.25, TOL_ABS);
    assert_exact(ub[0], 0.0);        /* beta*0 + gamma*sgn(0) exactly 0 */
    assert_exact(ups(&b, 0), 0.5);   /* ups_dot exactly 0 */
}

/* Algorithm 2: sgn(w_i) = 0 at w_i = 0.  ups0 = alpha y = 1 with y = 0.5:
 *   w = 0, u = -alpha y = -1 exactly (sgn(0) = +-1 would add +-0.5),
 *   ups(1) = 1 + 0.125 * 0.5 = 1.0625. */
static void test_sgn_zero_w_alg2(void **state)
{
    (void)state;
    // Fixture
    dat_config_t c = default_cfg(DAT_ALG2_INI_FREE, 1, 1);
    c.upsilon0[0] = R(1.0);
    one_agent_t f;
    one_agent(&f, &c);
    f.s.rel_pos[0][0] = RP(0.5);
    double u[DAT_MAX_DIM], w[DAT_MAX_DIM];

    // Test
    step_ok(&f.a, &f.s, NULL, u, w);

    // Assert
    assert_exact(w[0], 0.0);
    assert_exact(u[0], -1.0);
    assert_exact(ups(&f.a, 0), 1.0625);
}

/* dat_sgn itself: 0 at 0, exactly +-1 at the smallest magnitudes the
 * arithmetic holds (subnormal and smallest normal; one LSB in fixed point). */
static void test_sgn_tiny_values(void **state)
{
    (void)state;
    // Fixture
    const dat_real_t zero = R(0.0);
    const dat_real_t tp = R(UNIT_TINY);
    const dat_real_t tn = R(-UNIT_TINY);
    const dat_real_t np = R(UNIT_TINY_NORMAL);
    const dat_real_t nn = R(-UNIT_TINY_NORMAL);

    // Test
    const double s0 = D(dat_sgn(zero));
    const double s1 = D(dat_sgn(tp));
    const double s2 = D(dat_sgn(tn));
    const double s3 = D(dat_sgn(np));
    const double s4 = D(dat_sgn(nn));

    // Assert
    assert_true(D(tp) > 0.0); /* the fixture really is nonzero */
    assert_true(D(tn) < 0.0);
    assert_exact(s0, 0.0);
    assert_exact(s1, 1.0);
    assert_exact(s2, -1.0);
    assert_exact(s3, 1.0);
    assert_exact(s4, -1.0);
}

/* The same through dat_step.  Algorithm 2 with w = +-tiny: u = beta w +
 * gamma sgn(w) = +-gamma (beta*tiny vanishes).  Algorithm 1 with w_i = 0 and
 * a neighbour at -tiny: u = gamma. */
static void test_sgn_tiny_through_step(void **state)
{
    (void)state;
    // Fixture
    dat_config_t cp = default_cfg(DAT_ALG2_INI_FREE, 1, 1);
    cp.upsilon0[0] = R(UNIT_TINY);
    dat_config_t cn = cp;
    cn.upsilon0[0] = R(-UNIT_TINY);
    dat_config_t c1 = default_cfg(DAT_ALG1_VEL_FREE, 1, 1);
    dat_agent_t ap, an, a1;
    init_agent(&ap, &cp);
    init_agent(&an, &cn);
    init_agent(&a1, &c1);
    dat_sensors_t s;
    sensors_zero(&s);
    dat_neighbor_w_t nw;
    nw_fill(&nw, -UNIT_TINY);
    double up[DAT_MAX_DIM], wp[DAT_MAX_DIM], un[DAT_MAX_DIM], wn[DAT_MAX_DIM];
    double u1[DAT_MAX_DIM], w1[DAT_MAX_DIM];

    // Test
    step_ok(&ap, &s, NULL, up, wp);
    step_ok(&an, &s, NULL, un, wn);
    step_ok(&a1, &s, &nw, u1, w1);

    // Assert
    assert_true(wp[0] > 0.0);
    assert_true(wn[0] < 0.0);
    assert_near(up[0], GAMMA, TOL_ABS);
    assert_near(un[0], -GAMMA, TOL_ABS);
    assert_near(ups(&ap, 0), -DT * GAMMA, TOL_ABS);
    assert_near(ups(&an, 0), DT * GAMMA, TOL_ABS);
    assert_near(u1[0], GAMMA, TOL_ABS);
    assert_near(ups(&a1, 0), -DT * GAMMA, TOL_ABS);
}

/* ========================================================= boundary layer */

/* Algorithm 2, eps = 0.5: sgn(w) -> sat(w / 0.5).
 *   w = 0.25 (inside):  u = 3*0.25 + 0.5*0.5 = 1.0
 *   w = 0.5 (edge):     u = 1.5 + 0.5*1 = 2.0
 *   w = 1.0 (outside):  u = 3 + 0.5 = 3.5
 *   w = -2 (outside):   u = -6 - 0.5 = -6.5
 *   w = -0.125:         u = -0.375 + 0.5*(-0.25) = -0.5
 *   w = 0:              u = 0 */
static void test_boundary_layer_alg2(void **state)
{
    (void)state;
    static const double wv[] = {0.25, 0.5, 1.0, -2.0, -0.125, 0.0};
    static const double uexp[] = {1.0, 2.0, 3.5, -6.5, -0.5, 0.0};
    for (unsigned i = 0; i < sizeof wv / sizeof wv[0]; ++i) {
        // Fixture
        dat_config_t c = default_cfg(DAT_ALG2_INI_FREE, 1, 1);
        c.boundary_eps = R(0.5);
        c.upsilon0[0] = R(wv[i]);
        one_agent_t f;
        one_agent(&f, &c);
        double u[DAT_MAX_DIM], w[DAT_MAX_DIM];

        // Test
        step_ok(&f.a, &f.s, NULL, u, w);

        // Assert
        assert_near(w[0], wv[i], TOL_ABS);
        assert_near(u[0], uexp[i], TOL_ABS);
        assert_near(ups(&f.a, 0), wv[i] - DT * uexp[i], TOL_ABS); /* ups_dot = -u here */
    }
}

/* Algorithm 1, eps = 0.5, w_i = 0, neighbours w = {0.125, -1.0}:
 *   dw = {-0.125, 1.0}, sum dw = 0.875; sat = {-0.25, 1}, sum = 0.75
 *   u = 3*0.875 + 0.5*0.75 = 2.625 + 0.375 = 3.0; ups(1) = 0 - 0.125*3 = -0.375
 * (exact sgn would give 3*0.875 + 0.5*0 = 2.625). */
static void test_boundary_layer_alg1(void **state)
{
    (void)state;
    // Fixture
    dat_config_t c = default_cfg(DAT_ALG1_VEL_FREE, 1, 2);
    c.boundary_eps = R(0.5);
    dat_config_t c0 = c;
    c0.boundary_eps = R(0.0);
    dat_agent_t a, a0;
    init_agent(&a, &c);
    init_agent(&a0, &c0);
    dat_sensors_t s;
    sensors_zero(&s);
    dat_neighbor_w_t nw;
    nw_fill(&nw, 0.0);
    nw[0][0] = R(0.125);
    nw[1][0] = R(-1.0);
    double u[DAT_MAX_DIM], w[DAT_MAX_DIM], u0[DAT_MAX_DIM], w0[DAT_MAX_DIM];

    // Test
    step_ok(&a, &s, &nw, u, w);
    step_ok(&a0, &s, &nw, u0, w0);

    // Assert
    assert_near(u[0], 3.0, TOL_ABS);
    assert_near(ups(&a, 0), -0.375, TOL_ABS);
    assert_near(u0[0], 2.625, TOL_ABS);
}

/* sat(.) is applied per edge, sum_j sat((w_i - w_j)/eps) (vel-free-control,
 * vel-free-fil-in with sgn replaced), not to a sum of the differences: with
 * both neighbours at 0.125 (w_i = 0) each edge gives sat(-0.25) = -0.25, where
 * a sat of the running sum would give -0.25 + sat(-0.5) = -0.75.  (The values of
 * test_boundary_layer_alg1 give 0.75 for that reading too; a sat of the whole
 * sum, 1 there, is caught by that test.) */
static void test_boundary_layer_alg1_per_edge(void **state)
{
    (void)state;
    // Fixture: beta 3, gamma 0.5, dt 0.125 (default_cfg), eps 0.5
    dat_config_t c = default_cfg(DAT_ALG1_VEL_FREE, 1, 2);
    c.boundary_eps = R(0.5);
    one_agent_t f;
    one_agent(&f, &c);
    f.nw[0][0] = R(0.125);
    f.nw[1][0] = R(0.125);
    double u[DAT_MAX_DIM], w[DAT_MAX_DIM];

    // Test
    step_ok(&f.a, &f.s, &f.nw, u, w);

    // Assert: u = beta (-0.25) + gamma (-0.25 - 0.25) = -1; ups = dt (0.75 + 0.25) = 0.125
    assert_near(u[0], -1.0, TOL_ABS);
    assert_near(ups(&f.a, 0), 0.125, TOL_ABS);
}

/* The boundary-layer path of Algorithm 1 reads w_j(k) of its own component k
 * (every other boundary-layer test has p = 1, and test_keep_matches_plain
 * compares two paths of the core with each other, not with values).  eps =
 * 0.5 (sat(dw / eps) = sat(2 dw)), p = 3, two neighbours, no rel_pos, so
 * w_i = ups0:
 *   k = 0: w_i = 0,     w_j = {0.125, -1.0}: dw = {-0.125, 1.0},  sat = {-0.25, 1}
 *          u = 3*0.875 + 0.5*0.75 = 3.0;      ups = 0 - 0.125*3.0 = -0.375
 *   k = 1: w_i = 0.5,   w_j = {0.5, 0.25}:   dw = {0, 0.25},      sat = {0, 0.5}
 *          u = 3*0.25 + 0.5*0.5 = 1.0;        ups = 0.5 - 0.125*1.0 = 0.375
 *   k = 2: w_i = -0.25, w_j = {1.75, -0.5}:  dw = {-2.0, 0.25},   sat = {-1, 0.5}
 *          u = 3*(-1.75) + 0.5*(-0.5) = -5.5; ups = -0.25 + 0.125*5.5 = 0.4375
 * (w_j(0) in every component would give u = {3.0, 6.0, -3.375}.) */
static void test_boundary_layer_alg1_components(void **state)
{
    (void)state;
    // Fixture: beta 3, gamma 0.5, dt 0.125 (default_cfg), eps 0.5
    dat_config_t c = default_cfg(DAT_ALG1_VEL_FREE, 3, 2);
    c.boundary_eps = R(0.5);
    c.upsilon0[0] = R(0.0);
    c.upsilon0[1] = R(0.5);
    c.upsilon0[2] = R(-0.25);
    one_agent_t f;
    one_agent(&f, &c);
    f.nw[0][0] = R(0.125);
    f.nw[1][0] = R(-1.0);
    f.nw[0][1] = R(0.5);
    f.nw[1][1] = R(0.25);
    f.nw[0][2] = R(1.75);
    f.nw[1][2] = R(-0.5);
    double u[DAT_MAX_DIM], w[DAT_MAX_DIM];

    // Test
    step_ok(&f.a, &f.s, &f.nw, u, w);

    // Assert: dyadic values, TOL_ABS (unit_arith.h)
    assert_near(u[0], 3.0, TOL_ABS);
    assert_near(u[1], 1.0, TOL_ABS);
    assert_near(u[2], -5.5, TOL_ABS);
    assert_near(ups(&f.a, 0), -0.375, TOL_ABS);
    assert_near(ups(&f.a, 1), 0.375, TOL_ABS);
    assert_near(ups(&f.a, 2), 0.4375, TOL_ABS);
}

/* A positive but subnormal boundary_eps has no finite 1/eps in float/double:
 * dat_config_validate must refuse it (it once passed, and sat(0 * Inf) = NaN
 * then poisoned u and ups while dat_step returned DAT_OK). */
static void test_subnormal_eps_refused_or_finite(void **state)
{
    (void)state;
    // Fixture: Algorithm 2 with w = 0, the smallest positive eps
    dat_config_t c = default_cfg(DAT_ALG2_INI_FREE, 1, 1);
    c.boundary_eps = R(UNIT_TINY);
    dat_agent_t a;
    dat_sensors_t s;
    sensors_zero(&s);
    dat_real_t u[DAT_MAX_DIM], w[DAT_MAX_DIM];

    // Test
    dat_err_t ev = dat_config_validate(&c);
    dat_err_t es = DAT_OK;
    if (ev == DAT_OK) {
        init_agent(&a, &c);
        es = dat_step(&a, &s, NULL, u, w);
    }

    // Assert
    if (ev == DAT_OK) {
        assert_int_equal(es, DAT_OK);
        assert_true(isfinite(D(u[0])));
        assert_true(isfinite(ups(&a, 0)));
    } else {
        assert_int_equal(ev, DAT_ERR_EPS);
    }
}

/* ======================================================== sum property */

#define UNIT_MAX_AGENTS 12

typedef struct {
    unsigned n;
    unsigned deg[UNIT_MAX_AGENTS];
    unsigned nbr[UNIT_MAX_AGENTS][DAT_MAX_NEIGHBORS];
} graph_t;

static uint64_t rng_next(uint64_t *st)
{
    /* splitmix64 */
    uint64_t z = (*st += 0x9e3779b97f4a7c15ULL);
    z = (z ^ (z >> 30)) * 0xbf58476d1ce4e5b9ULL;
    z = (z ^ (z >> 27)) * 0x94d049bb133111ebULL;
    return z ^ (z >> 31);
}

static double rng_uniform(uint64_t *st, double lo, double hi)
{
    return lo + (hi - lo) * ((double)(rng_next(st) >> 11) * 0x1.0p-53);
}

static int graph_has_edge(const graph_t *g, unsigned i, unsigned j)
{
    for (unsigned k = 0; k < g->deg[i]; ++k) {
        if (g->nbr[i][k] == j) {
            return 1;
        }
    }
    return 0;
}

static void graph_add_edge(graph_t *g, unsigned i, unsigned j)
{
    assert_true(i != j);
    assert_false(graph_has_edge(g, i, j));
    assert_true(g->deg[i] < DAT_MAX_NEIGHBORS && g->deg[j] < DAT_MAX_NEIGHBORS);
    g->nbr[i][g->deg[i]++] = j;
    g->nbr[j][g->deg[j]++] = i;
}

static void graph_init(graph_t *g, unsigned n)
{
    memset(g, 0, sizeof *g);
    assert_true(n <= UNIT_MAX_AGENTS);
    g->n = n;
}

static void graph_ring(graph_t *g, unsigned n)
{
    graph_init(g, n);
    for (unsigned i = 0; i < n; ++i) {
        graph_add_edge(g, i, (i + 1) % n);
    }
}

static void graph_path(graph_t *g, unsigned n)
{
    graph_init(g, n);
    for (unsigned i = 0; i + 1 < n; ++i) {
        graph_add_edge(g, i, i + 1);
    }
}

static void graph_star(graph_t *g, unsigned n)
{
    graph_init(g, n);
    for (unsigned i = 1; i < n; ++i) {
        graph_add_edge(g, 0, i);
    }
}

static void graph_complete(graph_t *g, unsigned n)
{
    graph_init(g, n);
    for (unsigned i = 0; i < n; ++i) {
        for (unsigned j = i + 1; j < n; ++j) {
            graph_add_edge(g, i, j);
        }
    }
}

/* Random spanning tree (each node joins a random earlier one) plus `extra`
 * random chords, degrees kept <= DAT_MAX_NEIGHBORS. */
static void graph_random(graph_t *g, unsigned n, unsigned extra, uint64_t seed)
{
    uint64_t st = seed;
    graph_init(g, n);
    for (unsigned i = 1; i < n; ++i) {
        unsigned j;
        do {
            j = (unsigned)(rng_next(&st) % i);
        } while (g->deg[j] >= DAT_MAX_NEIGHBORS);
        graph_add_edge(g, i, j);
    }
    for (unsigned tries = 0, added = 0; added < extra && tries < 1000; ++tries) {
        unsigned i = (unsigned)(rng_next(&st) % n), j = (unsigned)(rng_next(&st) % n);
        if (i == j || graph_has_edge(g, i, j) || g->deg[i] >= DAT_MAX_NEIGHBORS ||
            g->deg[j] >= DAT_MAX_NEIGHBORS) {
            continue;
        }
        graph_add_edge(g, i, j);
        ++added;
    }
}

static int graph_connected(const graph_t *g)
{
    unsigned seen[UNIT_MAX_AGENTS] = {0}, queue[UNIT_MAX_AGENTS], head = 0, tail = 0;
    seen[0] = 1;
    queue[tail++] = 0;
    while (head < tail) {
        unsigned i = queue[head++];
        for (unsigned k = 0; k < g->deg[i]; ++k) {
            unsigned j = g->nbr[i][k];
            if (!seen[j]) {
                seen[j] = 1;
                queue[tail++] = j;
            }
        }
    }
    return tail == g->n;
}

typedef struct {
    const graph_t *g;
    unsigned p;
    dat_agent_t agent[UNIT_MAX_AGENTS];
    dat_sensors_t sens[UNIT_MAX_AGENTS];
    dat_real_t w[UNIT_MAX_AGENTS][DAT_MAX_DIM];      /* w_i(k) of this step */
    dat_real_t w_prev[UNIT_MAX_AGENTS][DAT_MAX_DIM]; /* w_i(k-1) */
    dat_real_t u[UNIT_MAX_AGENTS][DAT_MAX_DIM];
    uint64_t rng;
} swarm_t;

static void swarm_init(swarm_t *sw, const graph_t *g, unsigned p, uint64_t seed)
{
    memset(sw, 0, sizeof *sw);
    sw->g = g;
    sw->p = p;
    sw->rng = seed;
    for (unsigned i = 0; i < g->n; ++i) {
        dat_config_t c = default_cfg(DAT_ALG1_VEL_FREE, p, g->deg[i]);
        c.dt = R(0.01);
        for (unsigned k = 0; k < p; ++k) {
            c.upsilon0[k] = R(rng_uniform(&sw->rng, -1.0, 1.0));
        }
        init_agent(&sw->agent[i], &c);
        for (unsigned k = 0; k < DAT_MAX_DIM; ++k) {
            sw->w[i][k] = dat_zero();
        }
    }
}

/* New random absolute positions and a^r; relative positions x_i - x_j from
 * them (so rel_pos of the edge (i, j) is exactly minus that of (j, i)). */
static void swarm_sample(swarm_t *sw)
{
    double x[UNIT_MAX_AGENTS][DAT_MAX_DIM];
    const graph_t *g = sw->g;
    for (unsigned i = 0; i < g->n; ++i) {
        for (unsigned k = 0; k < sw->p; ++k) {
            x[i][k] = rng_uniform(&sw->rng, -1.0, 1.0);
        }
    }
    for (unsigned i = 0; i < g->n; ++i) {
        sensors_zero(&sw->sens[i]);
        for (unsigned k = 0; k < sw->p; ++k) {
            for (unsigned m = 0; m < g->deg[i]; ++m) {
                sw->sens[i].rel_pos[m][k] = RP(x[i][k] - x[g->nbr[i][m]][k]);
            }
            sw->sens[i].ar[k] = R(rng_uniform(&sw->rng, -0.5, 0.5));
        }
    }
}

/* One step of the whole swarm.  Phase 1: every agent's w_i(k).  Phase 2:
 * dat_step with the neighbours' w_j of the same step (stale = 0) or of the
 * previous step (stale = 1, the wrong pairing of the negative control). */
static void swarm_step(swarm_t *sw, int stale)
{
    const graph_t *g = sw->g;
    memcpy(sw->w_prev, sw->w, sizeof sw->w);
    for (unsigned i = 0; i < g->n; ++i) {
        assert_int_equal(dat_filter_output(&sw->agent[i], &sw->sens[i], sw->w[i]), DAT_OK);
    }
    for (unsigned i = 0; i < g->n; ++i) {
        dat_neighbor_w_t nw;
        nw_fill(&nw, 0.0);
        for (unsigned m = 0; m < g->deg[i]; ++m) {
            for (unsigned k = 0; k < DAT_MAX_DIM; ++k) {
                nw[m][k] = stale ? sw->w_prev[g->nbr[i][m]][k] : sw->w[g->nbr[i][m]][k];
            }
        }
        dat_real_t w_out[DAT_MAX_DIM];
        assert_int_equal(dat_step(&sw->agent[i], &sw->sens[i], &nw, sw->u[i], w_out), DAT_OK);
        for (unsigned k = 0; k < DAT_MAX_DIM; ++k) {
            assert_exact(D(w_out[k]), D(sw->w[i][k])); /* phase 2 reports phase 1's w */
        }
        assert_int_equal(sw->agent[i].saturations, 0);
    }
}

/* |sum_i u_i - sum_i a_i^r| (component k) and the scale for TOL_SUM. */
static double swarm_sum_error(const swarm_t *sw, unsigned k, double *scale)
{
    double su = 0.0, sa = 0.0, sc = 1.0;
    for (unsigned i = 0; i < sw->g->n; ++i) {
        su += D(sw->u[i][k]);
        sa += D(sw->sens[i].ar[k]);
        sc += fabs(D(sw->u[i][k])) + fabs(D(sw->sens[i].ar[k]));
    }
    *scale = sc;
    return fabs(su - sa);
}

#define SUM_STEPS 12

/* Runs SUM_STEPS steps with the correct pairing, checks sum u = sum a^r at
 * every step and component.  In fixed point exactly (tolerance 0): every
 * edge term is rounded antisymmetrically, alpha (x_i - x_j) included, and the
 * relative positions are not multiples of dat_real_t's LSB (their own, finer
 * format), so one rounding of alpha y per agent would not cancel. */
#if defined(DAT_ARITH_FIXED)
#define TOL_SUM_PROPERTY(n, scale) 0.0
#else
#define TOL_SUM_PROPERTY(n, scale) TOL_SUM(n, scale)
#endif
static void check_sum_property(const graph_t *g, unsigned p, uint64_t seed)
{
    swarm_t *sw = test_malloc(sizeof *sw);
    swarm_init(sw, g, p, seed);
    for (unsigned step = 0; step < SUM_STEPS; ++step) {
        swarm_sample(sw);
        swarm_step(sw, 0);
        for (unsigned k = 0; k < p; ++k) {
            double scale;
            double err = swarm_sum_error(sw, k, &scale);
            if (!(err <= TOL_SUM_PROPERTY(g->n, scale))) {
                print_error("n=%u p=%u step %u comp %u: |sum u - sum ar| = %.3g > %.3g\n", g->n,
                            p, step, k, err, TOL_SUM_PROPERTY(g->n, scale));
                fail();
            }
        }
    }
    test_free(sw);
}

static void test_sum_property_ring10(void **state)
{
    (void)state;
    // Fixture
    graph_t g;
    graph_ring(&g, 10);
    assert_true(graph_connected(&g));

    // Test + Assert (every step, every component, p = 2 and p = 3)
    check_sum_property(&g, 2, 101);
    check_sum_property(&g, 3, 102);
}

static void test_sum_property_path5(void **state)
{
    (void)state;
    // Fixture
    graph_t g;
    graph_path(&g, 5);
    assert_true(graph_connected(&g));

    // Test + Assert
    check_sum_property(&g, 2, 201);
    check_sum_property(&g, 3, 202);
}

static void test_sum_property_star6(void **state)
{
    (void)state;
    // Fixture
    graph_t g;
    graph_star(&g, 6);
    assert_true(graph_connected(&g));
    assert_int_equal(g.deg[0], 5);

    // Test + Assert
    check_sum_property(&g, 2, 301);
    check_sum_property(&g, 3, 302);
}

static void test_sum_property_complete4(void **state)
{
    (void)state;
    // Fixture
    graph_t g;
    graph_complete(&g, 4);
    assert_true(graph_connected(&g));

    // Test + Assert
    check_sum_property(&g, 2, 401);
    check_sum_property(&g, 3, 402);
}

static void test_sum_property_random(void **state)
{
    (void)state;
    // Fixture: 11 agents, spanning tree + 9 chords, fixed seed
    graph_t g;
    graph_random(&g, 11, 9, 0x5eedULL);
    assert_true(graph_connected(&g));
    unsigned edges = 0;
    for (unsigned i = 0; i < g.n; ++i) {
        edges += g.deg[i];
    }
    assert_int_equal(edges / 2, 10 + 9);

    // Test + Assert
    check_sum_property(&g, 2, 501);
    check_sum_property(&g, 3, 502);
}

/* Negative control: pairing one's own w_i(k) with the neighbours' w_j(k-1)
 * breaks the antisymmetry of the edge terms, and sum u != sum a^r.  The same
 * data with the correct pairing satisfies the property (so the failure is due
 * to the pairing, not to the data). */
static void test_sum_property_fails_with_stale_w(void **state)
{
    (void)state;
    // Fixture
    graph_t g;
    graph_random(&g, 11, 9, 0x5eedULL);
    swarm_t *good = test_malloc(sizeof *good);
    swarm_t *bad = test_malloc(sizeof *bad);
    swarm_init(good, &g, 2, 601);
    swarm_init(bad, &g, 2, 601);
    swarm_sample(good);
    swarm_sample(bad);
    swarm_step(good, 0);
    swarm_step(bad, 0); /* step 0: same pairing, same state */
    swarm_sample(good);
    swarm_sample(bad); /* same seed: same positions and a^r at step 1 */

    // Test
    swarm_step(good, 0);
    swarm_step(bad, 1);

    // Assert
    for (unsigned k = 0; k < 2; ++k) {
        double sg, sb;
        double eg = swarm_sum_error(good, k, &sg);
        double eb = swarm_sum_error(bad, k, &sb);
        assert_true(eg <= TOL_SUM(g.n, sg));
        if (!(eb > 100.0 * TOL_SUM(g.n, sb) && eb > 0.1)) {
            print_error("stale pairing: |sum u - sum ar| = %.3g, expected a clear violation\n", eb);
            fail();
        }
    }
    test_free(good);
    test_free(bad);
}

/* ===================================================== config validation */

/* validate and init must both return `expect`; a failed init leaves the
 * agent untouched. */
static void expect_invalid(const dat_config_t *c, dat_err_t expect)
{
    dat_agent_t a, before;
    memset(&a, 0xa5, sizeof a);
    memcpy(&before, &a, sizeof a);
    assert_int_equal(dat_config_validate(c), expect);
    assert_int_equal(dat_init(&a, c), expect);
    assert_memory_equal(&a, &before, sizeof a);
}

static void test_config_valid_defaults(void **state)
{
    (void)state;
    // Fixture
    dat_config_t c1 = default_cfg(DAT_ALG1_VEL_FREE, 1, 1);
    dat_config_t c2 = default_cfg(DAT_ALG2_INI_FREE, DAT_MAX_DIM, DAT_MAX_NEIGHBORS);
    c2.boundary_eps = R(0.25);
    c2.upsilon0[0] = R(-3.0);
    dat_agent_t a;

    // Test
    dat_err_t e1 = dat_config_validate(&c1);
    dat_err_t e2 = dat_config_validate(&c2);
    dat_err_t ei = dat_init(&a, &c2);

    // Assert
    assert_int_equal(e1, DAT_OK);
    assert_int_equal(e2, DAT_OK);
    assert_int_equal(ei, DAT_OK);
    assert_int_equal(a.step, 0);
    assert_exact(ups(&a, 0), -3.0);
    assert_exact(D(a.inv_eps), 4.0);
}

static void test_config_null(void **state)
{
    (void)state;
    // Fixture
    dat_config_t c = default_cfg(DAT_ALG1_VEL_FREE, 1, 1);
    dat_agent_t a;

    // Test
    dat_err_t ev = dat_config_validate(NULL);
    dat_err_t ei1 = dat_init(NULL, &c);
    dat_err_t ei2 = dat_init(&a, NULL);

    // Assert
    assert_int_equal(ev, DAT_ERR_NULL);
    assert_int_equal(ei1, DAT_ERR_NULL);
    assert_int_equal(ei2, DAT_ERR_NULL);
}

static void test_config_algorithm(void **state)
{
    (void)state;
    // Fixture
    dat_config_t c0 = default_cfg(DAT_ALG1_VEL_FREE, 1, 1);
    dat_config_t c3 = c0;
    c0.algorithm = (dat_algorithm_t)0;
    c3.algorithm = (dat_algorithm_t)3;

    // Test + Assert
    expect_invalid(&c0, DAT_ERR_ALGORITHM);
    expect_invalid(&c3, DAT_ERR_ALGORITHM);
}

static void test_config_dim(void **state)
{
    (void)state;
    // Fixture
    dat_config_t c0 = default_cfg(DAT_ALG2_INI_FREE, 0, 1);
    dat_config_t c4 = default_cfg(DAT_ALG2_INI_FREE, DAT_MAX_DIM + 1, 1);

    // Test + Assert
    expect_invalid(&c0, DAT_ERR_DIM);
    expect_invalid(&c4, DAT_ERR_DIM);
}

static void test_config_neighbors(void **state)
{
    (void)state;
    // Fixture
    dat_config_t c0 = default_cfg(DAT_ALG1_VEL_FREE, 2, 0);
    dat_config_t cm = default_cfg(DAT_ALG1_VEL_FREE, 2, DAT_MAX_NEIGHBORS + 1);

    // Test + Assert
    expect_invalid(&c0, DAT_ERR_NEIGHBORS);
    expect_invalid(&cm, DAT_ERR_NEIGHBORS);
}

/* Bad values of a gain / dt: 0, negative, and (where representable) NaN, +Inf. */
static const double bad_positive[] = {
    0.0, -1.0,
#if UNIT_HAVE_NONFINITE
    UNIT_NAN, UNIT_INF,
#endif
};
#define N_BAD_POSITIVE (sizeof bad_positive / sizeof bad_positive[0])

static void test_config_gains(void **state)
{
    (void)state;
    for (unsigned alg = 1; alg <= 2; ++alg) {
        for (unsigned b = 0; b < N_BAD_POSITIVE; ++b) {
            for (unsigned which = 0; which < 3; ++which) {
                // Fixture
                dat_config_t c = default_cfg((dat_algorithm_t)alg, 1, 1);
                dat_real_t *g = which == 0 ? &c.alpha : which == 1 ? &c.beta : &c.gamma;
                *g = R(bad_positive[b]);

                // Test + Assert
                expect_invalid(&c, DAT_ERR_GAIN);
            }
        }
    }
}

/* kappa is not used by Algorithm 1 and not checked there; Algorithm 2
 * rejects it. */
static void test_config_kappa(void **state)
{
    (void)state;
    for (unsigned b = 0; b < N_BAD_POSITIVE; ++b) {
        // Fixture
        dat_config_t c1 = default_cfg(DAT_ALG1_VEL_FREE, 1, 1);
        dat_config_t c2 = default_cfg(DAT_ALG2_INI_FREE, 1, 1);
        c1.kappa = R(bad_positive[b]);
        c2.kappa = R(bad_positive[b]);
        dat_agent_t a;

        // Test
        dat_err_t e1 = dat_config_validate(&c1);
        dat_err_t ei = dat_init(&a, &c1);

        // Assert
        assert_int_equal(e1, DAT_OK);
        assert_int_equal(ei, DAT_OK);
        expect_invalid(&c2, DAT_ERR_GAIN);
    }
}

static void test_config_dt(void **state)
{
    (void)state;
    for (unsigned alg = 1; alg <= 2; ++alg) {
        for (unsigned b = 0; b < N_BAD_POSITIVE; ++b) {
            // Fixture
            dat_config_t c = default_cfg((dat_algorithm_t)alg, 1, 1);
            c.dt = R(bad_positive[b]);

            // Test + Assert
            expect_invalid(&c, DAT_ERR_DT);
        }
    }
}

static void test_config_eps(void **state)
{
    (void)state;
    // Fixture
    dat_config_t cn = default_cfg(DAT_ALG2_INI_FREE, 1, 1);
    cn.boundary_eps = R(-0.125);
    dat_config_t c0 = cn;
    c0.boundary_eps = R(0.0);
#if UNIT_HAVE_NONFINITE
    dat_config_t cnan = cn;
    cnan.boundary_eps = R(UNIT_NAN);
    dat_config_t cinf = cn;
    cinf.boundary_eps = R(UNIT_INF);
#endif

    // Test + Assert
    expect_invalid(&cn, DAT_ERR_EPS);
    assert_int_equal(dat_config_validate(&c0), DAT_OK);
#if UNIT_HAVE_NONFINITE
    expect_invalid(&cnan, DAT_ERR_EPS);
    expect_invalid(&cinf, DAT_ERR_EPS);
#endif
}

static void test_config_upsilon0(void **state)
{
    (void)state;
#if UNIT_HAVE_NONFINITE
    for (unsigned k = 0; k < DAT_MAX_DIM; ++k) {
        // Fixture
        dat_config_t cnan = default_cfg(DAT_ALG1_VEL_FREE, DAT_MAX_DIM, 2);
        dat_config_t cinf = cnan;
        cnan.upsilon0[k] = R(UNIT_NAN);
        cinf.upsilon0[k] = R(-UNIT_INF);

        // Test + Assert
        expect_invalid(&cnan, DAT_ERR_INIT);
        expect_invalid(&cinf, DAT_ERR_INIT);
    }
#else
    skip(); /* this arithmetic holds no NaN/Inf */
#endif
}

/* Rules are checked in the documented order: the first violated one wins. */
static void test_config_first_violation(void **state)
{
    (void)state;
    // Fixture
    dat_config_t c = default_cfg(DAT_ALG1_VEL_FREE, 0, 0);
    c.alpha = R(-1.0);
    c.dt = R(0.0);

    // Test
    dat_err_t e = dat_config_validate(&c);

    // Assert
    assert_int_equal(e, DAT_ERR_DIM);
}

/* ================================================== non-finite step input */

#if UNIT_HAVE_NONFINITE
/* Sets one input element (selected by `field`, 0..n_fields-1) to v. */
enum { F_RELPOS, F_AR, F_NW, F_POS, F_VEL, F_R, F_VR, F_COUNT };

static void poison(dat_sensors_t *s, dat_neighbor_w_t *nw, unsigned field, unsigned j,
                   unsigned k, double v)
{
    switch (field) {
    case F_RELPOS: s->rel_pos[j][k] = RP(v); break;
    case F_AR: s->ar[k] = R(v); break;
    case F_NW: (*nw)[j][k] = R(v); break;
    case F_POS: s->pos[k] = R(v); break;
    case F_VEL: s->vel[k] = R(v); break;
    case F_R: s->r[k] = R(v); break;
    default: s->vr[k] = R(v); break;
    }
}

/* eps: the config's boundary_eps (0: exact sgn) */
static void nonfinite_case_eps(dat_algorithm_t alg, unsigned field, unsigned j, unsigned k, double v,
                               double eps)
{
    // Fixture: an agent one step in, with nonzero state
    dat_config_t c = default_cfg(alg, 2, 2);
    c.boundary_eps = R(eps);
    c.upsilon0[0] = R(0.5);
    c.upsilon0[1] = R(-0.25);
    one_agent_t f;
    one_agent(&f, &c);
    f.s.rel_pos[0][0] = RP(0.25);
    f.s.rel_pos[1][1] = RP(-0.5);
    f.s.ar[0] = R(0.125);
    f.s.pos[1] = R(1.0);
    nw_fill(&f.nw, 0.25);
    double u[DAT_MAX_DIM], w[DAT_MAX_DIM];
    step_ok(&f.a, &f.s, &f.nw, u, w);
    dat_agent_t fresh = f.a;
    dat_sensors_t bad = f.s;
    dat_neighbor_w_t badnw;
    memcpy(badnw, f.nw, sizeof f.nw);
    poison(&bad, &badnw, field, j, k, v);
    dat_real_t ur[DAT_MAX_DIM], wr[DAT_MAX_DIM];
    for (unsigned m = 0; m < DAT_MAX_DIM; ++m) {
        ur[m] = R(7.0);
    }

    // Test
    dat_err_t e = dat_step(&f.a, &bad, &badnw, ur, wr);
    dat_err_t ef = dat_filter_output(&f.a, &bad, wr);

    // Assert
    assert_int_equal(e, DAT_ERR_NONFINITE);
    if (field != F_NW) {
        assert_int_equal(ef, DAT_ERR_NONFINITE);
    }
    for (unsigned m = 0; m < DAT_MAX_DIM; ++m) {
        assert_exact(D(ur[m]), 0.0); /* u_out zeroed on error */
        assert_exact(ups(&f.a, m), ups(&fresh, m));
    }
    assert_int_equal(f.a.step, fresh.step);
    /* The next good step gives exactly what the untouched agent gives. */
    double u1[DAT_MAX_DIM], w1[DAT_MAX_DIM], u2[DAT_MAX_DIM], w2[DAT_MAX_DIM];
    step_ok(&f.a, &f.s, &f.nw, u1, w1);
    step_ok(&fresh, &f.s, &f.nw, u2, w2);
    for (unsigned m = 0; m < DAT_MAX_DIM; ++m) {
        assert_exact(u1[m], u2[m]);
        assert_exact(ups(&f.a, m), ups(&fresh, m));
    }
}

static void nonfinite_case(dat_algorithm_t alg, unsigned field, unsigned j, unsigned k, double v)
{
    nonfinite_case_eps(alg, field, j, k, v, 0.0);
}

/* Algorithm 1: NaN and -Inf in each neighbour's relative position, a^r and w_j,
 * each component, with boundary_eps = eps (0: sgn). */
static void alg1_nonfinite_cases(double eps)
{
    static const unsigned fields[] = {F_RELPOS, F_AR, F_NW};
    for (unsigned f = 0; f < 3; ++f) {
        for (unsigned j = 0; j < 2; ++j) {
            for (unsigned k = 0; k < 2; ++k) {
                nonfinite_case_eps(DAT_ALG1_VEL_FREE, fields[f], j, k, UNIT_NAN, eps);
                nonfinite_case_eps(DAT_ALG1_VEL_FREE, fields[f], j, k, -UNIT_INF, eps);
            }
        }
    }
}
#endif

static void test_step_nonfinite_alg1(void **state)
{
    (void)state;
#if UNIT_HAVE_NONFINITE
    alg1_nonfinite_cases(0.0);
#else
    skip();
#endif
}

/* The same under the boundary layer (Algorithm 1's other phase-2 loop, which
 * checks the neighbours' w_j on its own): a non-finite w_j is refused with
 * DAT_ERR_NONFINITE, the state untouched.  In fixed point only this check
 * catches it (no result is checked there: the marker would enter the
 * saturating sums and give a finite u_i). */
static void test_step_nonfinite_alg1_boundary_layer(void **state)
{
    (void)state;
#if UNIT_HAVE_NONFINITE
    alg1_nonfinite_cases(0.25);
#else
    skip();
#endif
}

static void test_step_nonfinite_alg2(void **state)
{
    (void)state;
#if UNIT_HAVE_NONFINITE
    static const unsigned fields[] = {F_RELPOS, F_AR, F_POS, F_VEL, F_R, F_VR};
    for (unsigned f = 0; f < 6; ++f) {
        for (unsigned k = 0; k < 2; ++k) {
            nonfinite_case(DAT_ALG2_INI_FREE, fields[f], 1, k, UNIT_NAN);
            nonfinite_case(DAT_ALG2_INI_FREE, fields[f], 1, k, UNIT_INF);
        }
    }
#else
    skip();
#endif
}

static void test_step_null_args(void **state)
{
    (void)state;
    // Fixture
    dat_config_t c = default_cfg(DAT_ALG1_VEL_FREE, 1, 1);
    c.upsilon0[0] = R(0.5);
    one_agent_t f;
    one_agent(&f, &c);
    dat_real_t u[DAT_MAX_DIM], w[DAT_MAX_DIM];
    u[0] = R(7.0);

    // Test
    dat_err_t e_nw = dat_step(&f.a, &f.s, NULL, u, w); /* Algorithm 1 needs neighbor_w */
    dat_err_t e_ag = dat_step(NULL, &f.s, &f.nw, u, w);
    dat_err_t e_se = dat_step(&f.a, NULL, &f.nw, u, w);
    dat_err_t e_u = dat_step(&f.a, &f.s, &f.nw, NULL, w);
    dat_err_t e_f = dat_filter_output(&f.a, &f.s, NULL);

    // Assert
    assert_int_equal(e_nw, DAT_ERR_NULL);
    assert_exact(D(u[0]), 0.0);
    assert_int_equal(e_ag, DAT_ERR_NULL);
    assert_int_equal(e_se, DAT_ERR_NULL);
    assert_int_equal(e_u, DAT_ERR_NULL);
    assert_int_equal(e_f, DAT_ERR_NULL);
    assert_int_equal(f.a.step, 0);
    assert_exact(ups(&f.a, 0), 0.5);
}

/* dat_reset: ups <- upsilon0, step <- 0; the next step equals a fresh agent's. */
static void test_reset(void **state)
{
    (void)state;
    // Fixture
    dat_config_t c = default_cfg(DAT_ALG2_INI_FREE, 3, 2);
    c.upsilon0[0] = R(0.5);
    c.upsilon0[1] = R(-0.25);
    c.upsilon0[2] = R(1.0);
    dat_agent_t a, fresh;
    init_agent(&a, &c);
    init_agent(&fresh, &c);
    dat_sensors_t s;
    sensors_zero(&s);
    for (unsigned k = 0; k < 3; ++k) {
        s.rel_pos[0][k] = RP(0.25 * (k + 1));
        s.pos[k] = R(1.0);
        s.ar[k] = R(-0.5);
    }
    double u[DAT_MAX_DIM], w[DAT_MAX_DIM];
    for (int i = 0; i < 3; ++i) {
        step_ok(&a, &s, NULL, u, w);
    }
    assert_int_equal(a.step, 3);
    assert_true(ups(&a, 0) != 0.5);

    // Test
    dat_reset(&a);
    dat_reset(NULL); /* harmless */

    // Assert
    assert_int_equal(a.step, 0);
    assert_exact(ups(&a, 0), 0.5);
    assert_exact(ups(&a, 1), -0.25);
    assert_exact(ups(&a, 2), 1.0);
    double u2[DAT_MAX_DIM], w2[DAT_MAX_DIM];
    step_ok(&a, &s, NULL, u, w);
    step_ok(&fresh, &s, NULL, u2, w2);
    for (unsigned k = 0; k < DAT_MAX_DIM; ++k) {
        assert_exact(u[k], u2[k]);
        assert_exact(ups(&a, k), ups(&fresh, k));
    }
}

/* ups_i beyond p is 0 after dat_init and after dat_reset, whatever
 * cfg.upsilon0 holds there (dat_config_validate does not look beyond p), and
 * stays 0 through the steps. */
static void test_reset_state_beyond_dim_is_zero(void **state)
{
    (void)state;
    // Fixture: p = 2, a nonzero upsilon0[2] the agent must not take
    dat_config_t c = default_cfg(DAT_ALG1_VEL_FREE, 2, 1);
    c.upsilon0[0] = R(0.5);
    c.upsilon0[1] = R(-0.25);
    c.upsilon0[2] = R(7.5);
    dat_agent_t a;

    // Test 1: dat_init
    init_agent(&a, &c);
    // Assert 1
    assert_exact(ups(&a, 0), 0.5);
    assert_exact(ups(&a, 1), -0.25);
    assert_exact(ups(&a, 2), 0.0);

    // Test 2: two steps, then dat_reset
    dat_sensors_t s;
    dat_neighbor_w_t nw;
    sensors_zero(&s);
    nw_fill(&nw, 0.25);
    s.rel_pos[0][0] = RP(0.25);
    double u[DAT_MAX_DIM], w[DAT_MAX_DIM];
    step_ok(&a, &s, &nw, u, w);
    step_ok(&a, &s, &nw, u, w);
    assert_exact(ups(&a, 2), 0.0);
    dat_reset(&a);
    // Assert 2
    assert_exact(ups(&a, 0), 0.5);
    assert_exact(ups(&a, 1), -0.25);
    assert_exact(ups(&a, 2), 0.0);
}

static void test_strerror(void **state)
{
    (void)state;
    // Fixture
    static const dat_err_t codes[] = {DAT_OK, DAT_ERR_NULL, DAT_ERR_ALGORITHM, DAT_ERR_DIM,
                                      DAT_ERR_NEIGHBORS, DAT_ERR_GAIN, DAT_ERR_DT, DAT_ERR_EPS,
                                      DAT_ERR_INIT, DAT_ERR_NONFINITE, DAT_ERR_OVERFLOW};
    const char *unknown = dat_strerror((dat_err_t)-100);

    // Test + Assert: every code has its own message, distinct from "unknown"
    for (unsigned i = 0; i < sizeof codes / sizeof codes[0]; ++i) {
        const char *m = dat_strerror(codes[i]);
        assert_non_null(m);
        assert_string_not_equal(m, unknown);
        for (unsigned j = 0; j < i; ++j) {
            assert_string_not_equal(m, dat_strerror(codes[j]));
        }
    }
}

/* ============================================ kept phase 1, dt_fine (issue 4) */

/* A small deterministic generator of dyadic inputs (exact in every build). */
static unsigned keep_rng_state = 12345u;
static double keep_rand(void)
{
    keep_rng_state = keep_rng_state * 1103515245u + 12345u;
    const int v = (int)((keep_rng_state >> 16) & 0x3ffu) - 512; /* -512..511 */
    return (double)v / 256.0;                                      /* |v| < 2, 8 fraction bits */
}

static void keep_random_inputs(dat_sensors_t *s, dat_neighbor_w_t *nw, unsigned dim, unsigned nn)
{
    sensors_zero(s);
    nw_fill(nw, 0.0);
    for (unsigned k = 0; k < dim; ++k) {
        for (unsigned j = 0; j < nn; ++j) {
            s->rel_pos[j][k] = RP(keep_rand());
            (*nw)[j][k] = R(keep_rand());
        }
        s->pos[k] = R(keep_rand());
        s->vel[k] = R(keep_rand());
        s->r[k] = R(keep_rand());
        s->vr[k] = R(keep_rand());
        s->ar[k] = R(keep_rand());
    }
}

/* The fixture of the tests of a kept phase 1: agent a and its twin fresh of
 * the test's config c (both just initialised; fresh is what a must match),
 * and keep_random_inputs s, nw for c's p and number of neighbours. */
typedef struct {
    dat_agent_t a, fresh;
    dat_sensors_t s;
    dat_neighbor_w_t nw;
} keep_fixture_t;

static void keep_fixture(keep_fixture_t *f, const dat_config_t *c)
{
    init_agent(&f->a, c);
    init_agent(&f->fresh, c);
    keep_random_inputs(&f->s, &f->nw, c->dim, c->num_neighbors);
}

/* dat_filter_output_keep + dat_step gives bit for bit what dat_filter_output
 * + dat_step gives (u, w, ups, saturations), for both algorithms, with and
 * without the boundary layer, every dimension and 1..3 neighbours. */
static void test_keep_matches_plain(void **state)
{
    (void)state;
    for (unsigned alg = 1; alg <= 2; ++alg) {
        for (unsigned layer = 0; layer <= 1; ++layer) {
            for (unsigned dim = 1; dim <= DAT_MAX_DIM; ++dim) {
                for (unsigned nn = 1; nn <= 3; ++nn) {
                    // Fixture
                    dat_config_t c = default_cfg((dat_algorithm_t)alg, dim, nn);
                    c.boundary_eps = layer ? R(0.25) : dat_zero();
                    dat_agent_t plain, kept;
                    init_agent(&plain, &c);
                    init_agent(&kept, &c);
                    for (unsigned step = 0; step < 20; ++step) {
                        dat_sensors_t s;
                        dat_neighbor_w_t nw;
                        keep_random_inputs(&s, &nw, dim, nn);
                        dat_real_t wp[DAT_MAX_DIM], wk[DAT_MAX_DIM], up[DAT_MAX_DIM],
                            uk[DAT_MAX_DIM], wp2[DAT_MAX_DIM], wk2[DAT_MAX_DIM];

                        // Test
                        assert_int_equal(dat_filter_output(&plain, &s, wp), DAT_OK);
                        assert_int_equal(dat_step(&plain, &s, &nw, up, wp2), DAT_OK);
                        assert_int_equal(dat_filter_output_keep(&kept, &s, wk), DAT_OK);
                        assert_int_equal(dat_step(&kept, &s, &nw, uk, wk2), DAT_OK);

                        // Assert
                        for (unsigned k = 0; k < DAT_MAX_DIM; ++k) {
                            assert_exact(D(wk[k]), D(wp[k]));
                            assert_exact(D(wk2[k]), D(wp2[k]));
                            assert_exact(D(uk[k]), D(up[k]));
                            assert_exact(ups(&kept, k), ups(&plain, k));
                        }
                        assert_int_equal(kept.saturations, plain.saturations);
                        assert_int_equal(kept.step, plain.step);
                    }
                }
            }
        }
    }
}

/* A kept phase 1 is used by the dat_step of the same step at every step k,
 * not only at step 0: after three steps, keep, then change *s (which the
 * caller must not do; here only to see which values dat_step takes):
 * dat_step gives the kept w_i(k) and the u_i(k) and ups_i(k+1) of the
 * unchanged sensors, exactly what a twin stepped with those gives. */
static void test_keep_used_after_step0(void **state)
{
    (void)state;
    // Fixture: a and its twin three steps in, with the same inputs
    dat_config_t c = default_cfg(DAT_ALG1_VEL_FREE, 2, 2);
    keep_fixture_t f;
    keep_fixture(&f, &c);
    dat_real_t u[DAT_MAX_DIM], uf[DAT_MAX_DIM], wk[DAT_MAX_DIM], wa[DAT_MAX_DIM], wf[DAT_MAX_DIM];
    for (int i = 0; i < 3; ++i) {
        assert_int_equal(dat_step(&f.a, &f.s, &f.nw, u, NULL), DAT_OK);
        assert_int_equal(dat_step(&f.fresh, &f.s, &f.nw, uf, NULL), DAT_OK);
    }
    assert_int_equal(f.a.step, 3);
    const dat_sensors_t orig = f.s;

    // Test: kept at step 3, then *s changed before the dat_step
    assert_int_equal(dat_filter_output_keep(&f.a, &f.s, wk), DAT_OK);
    f.s.rel_pos[0][0] = RP(1.5);
    f.s.rel_pos[1][1] = RP(-0.75);
    assert_int_equal(dat_step(&f.a, &f.s, &f.nw, u, wa), DAT_OK);
    assert_int_equal(dat_step(&f.fresh, &orig, &f.nw, uf, wf), DAT_OK);

    // Assert: the kept values were used
    for (unsigned k = 0; k < DAT_MAX_DIM; ++k) {
        assert_exact(D(wa[k]), D(wk[k]));
        assert_exact(D(wa[k]), D(wf[k]));
        assert_exact(D(u[k]), D(uf[k]));
        assert_exact(ups(&f.a, k), ups(&f.fresh, k));
    }
    assert_int_equal(f.a.step, 4);
}

/* The kept phase 1 is used only by the dat_step of the same step with the
 * same sensors pointer: another pointer, a reset, or a second dat_step
 * recompute phase 1 from the sensors they are given. */
static void test_keep_not_reused(void **state)
{
    (void)state;
    // Fixture
    dat_config_t c = default_cfg(DAT_ALG1_VEL_FREE, 2, 2);
    dat_agent_t kept, plain;
    init_agent(&kept, &c);
    init_agent(&plain, &c);
    dat_sensors_t s1, s2;
    dat_neighbor_w_t nw1, nw2;
    keep_random_inputs(&s1, &nw1, 2, 2);
    keep_random_inputs(&s2, &nw2, 2, 2);
    dat_real_t w[DAT_MAX_DIM], uk[DAT_MAX_DIM], up[DAT_MAX_DIM];

    // Test 1: kept for s1, stepped with s2 (another pointer)
    assert_int_equal(dat_filter_output_keep(&kept, &s1, w), DAT_OK);
    assert_int_equal(dat_step(&kept, &s2, &nw2, uk, NULL), DAT_OK);
    assert_int_equal(dat_step(&plain, &s2, &nw2, up, NULL), DAT_OK);
    // Assert 1
    for (unsigned k = 0; k < DAT_MAX_DIM; ++k) {
        assert_exact(D(uk[k]), D(up[k]));
        assert_exact(ups(&kept, k), ups(&plain, k));
    }

    // Test 2: kept, then reset: the step after the reset recomputes
    assert_int_equal(dat_filter_output_keep(&kept, &s1, w), DAT_OK);
    dat_reset(&kept);
    dat_reset(&plain);
    s1.rel_pos[0][0] = RP(1.75); /* changed after the keep: must be seen */
    assert_int_equal(dat_step(&kept, &s1, &nw1, uk, NULL), DAT_OK);
    assert_int_equal(dat_step(&plain, &s1, &nw1, up, NULL), DAT_OK);
    // Assert 2
    for (unsigned k = 0; k < DAT_MAX_DIM; ++k) {
        assert_exact(D(uk[k]), D(up[k]));
        assert_exact(ups(&kept, k), ups(&plain, k));
    }

    // Test 3: two dat_step in a row after one keep: the second recomputes
    assert_int_equal(dat_filter_output_keep(&kept, &s2, w), DAT_OK);
    assert_int_equal(dat_step(&kept, &s2, &nw2, uk, NULL), DAT_OK);
    assert_int_equal(dat_step(&plain, &s2, &nw2, up, NULL), DAT_OK);
    s2.rel_pos[1][1] = RP(-1.25);
    assert_int_equal(dat_step(&kept, &s2, &nw2, uk, NULL), DAT_OK);
    assert_int_equal(dat_step(&plain, &s2, &nw2, up, NULL), DAT_OK);
    // Assert 3
    for (unsigned k = 0; k < DAT_MAX_DIM; ++k) {
        assert_exact(D(uk[k]), D(up[k]));
        assert_exact(ups(&kept, k), ups(&plain, k));
    }
    assert_int_equal(kept.step, 3); /* reset in test 2, then three steps */
}

/* After a dat_step that should have used up a kept phase 1: new data in the
 * same sensors buffer, then a step of a and of a fresh agent with it: a must
 * give exactly what the fresh one gives (it read *s again), and be at step 1. */
static void assert_new_data_seen(dat_agent_t *a, dat_agent_t *fresh, dat_sensors_t *s, const dat_neighbor_w_t *nw)
{
    dat_real_t u[DAT_MAX_DIM], uf[DAT_MAX_DIM], wa[DAT_MAX_DIM], wf[DAT_MAX_DIM];
    s->rel_pos[0][0] = RP(1.5);
    s->rel_pos[1][1] = RP(-0.75);
    assert_int_equal(dat_step(a, s, nw, u, wa), DAT_OK);
    assert_int_equal(dat_step(fresh, s, nw, uf, wf), DAT_OK);
    for (unsigned k = 0; k < DAT_MAX_DIM; ++k) {
        assert_exact(D(u[k]), D(uf[k]));
        assert_exact(D(wa[k]), D(wf[k]));
        assert_exact(ups(a, k), ups(fresh, k));
    }
    assert_int_equal(a->step, 1);
}

#if UNIT_HAVE_NONFINITE
/* A non-finite input: dat_filter_output_keep refuses it (nothing kept), and
 * a neighbour's non-finite w_j in dat_step after a kept phase 1 leaves the
 * state untouched (the in-place update of ups is undone). */
static void test_keep_nonfinite(void **state)
{
    (void)state;
    // Fixture
    dat_config_t c = default_cfg(DAT_ALG1_VEL_FREE, 3, 2);
    c.upsilon0[0] = R(0.5);
    c.upsilon0[2] = R(-0.75);
    dat_agent_t a;
    init_agent(&a, &c);
    dat_sensors_t s, bad;
    dat_neighbor_w_t nw;
    keep_random_inputs(&s, &nw, 3, 2);
    bad = s;
    bad.ar[2] = R(UNIT_NAN);
    dat_real_t w[DAT_MAX_DIM], u[DAT_MAX_DIM];

    // Test + Assert: refused input
    assert_int_equal(dat_filter_output_keep(&a, &bad, w), DAT_ERR_NONFINITE);
    assert_int_equal(dat_step(&a, &bad, &nw, u, NULL), DAT_ERR_NONFINITE);

    // Test + Assert: bad neighbour w, last component, after a kept phase 1
    assert_int_equal(dat_filter_output_keep(&a, &s, w), DAT_OK);
    nw[1][2] = R(UNIT_INF);
    for (unsigned k = 0; k < DAT_MAX_DIM; ++k) {
        u[k] = R(3.0);
    }
    assert_int_equal(dat_step(&a, &s, &nw, u, NULL), DAT_ERR_NONFINITE);
    assert_exact(ups(&a, 0), 0.5);
    assert_exact(ups(&a, 1), 0.0);
    assert_exact(ups(&a, 2), -0.75);
    for (unsigned k = 0; k < DAT_MAX_DIM; ++k) {
        assert_exact(D(u[k]), 0.0);
    }
    assert_int_equal(a.step, 0);
}

/* A dat_step that fails in phase 2 (a neighbour's non-finite w_j) uses up the
 * kept phase 1 like one that succeeds: the next dat_step with the same
 * sensors pointer, whose data the caller has changed since, recomputes
 * y, alpha y and w_i from them (it gives what a fresh agent gives) instead
 * of taking the old ones. */
static void test_keep_cleared_by_failed_step(void **state)
{
    (void)state;
    // Fixture
    dat_config_t c = default_cfg(DAT_ALG1_VEL_FREE, 2, 2);
    keep_fixture_t f;
    keep_fixture(&f, &c);
    dat_neighbor_w_t bad_nw;
    memcpy(bad_nw, f.nw, sizeof bad_nw);
    bad_nw[0][1] = R(UNIT_NAN);
    dat_real_t w[DAT_MAX_DIM], u[DAT_MAX_DIM];
    assert_int_equal(dat_filter_output_keep(&f.a, &f.s, w), DAT_OK);
    assert_int_equal(dat_step(&f.a, &f.s, &bad_nw, u, NULL), DAT_ERR_NONFINITE);

    // Test and assert: new data in the same buffer, good neighbours' w
    assert_new_data_seen(&f.a, &f.fresh, &f.s, &f.nw);
}

/* The same for a dat_step that ran phase 1 itself (no dat_filter_output_keep
 * before it) and then failed in phase 2: its own phase 1 is used up too,
 * although the failed step leaves the step count, and so keep_step == step,
 * as it was. */
static void test_own_phase1_cleared_by_failed_step(void **state)
{
    (void)state;
    // Fixture
    dat_config_t c = default_cfg(DAT_ALG1_VEL_FREE, 2, 2);
    keep_fixture_t f;
    keep_fixture(&f, &c);
    dat_neighbor_w_t bad_nw;
    memcpy(bad_nw, f.nw, sizeof bad_nw);
    bad_nw[1][0] = R(UNIT_NAN);
    dat_real_t u[DAT_MAX_DIM];
    assert_int_equal(dat_step(&f.a, &f.s, &bad_nw, u, NULL), DAT_ERR_NONFINITE);

    // Test and assert: new data in the same buffer, good neighbours' w
    assert_new_data_seen(&f.a, &f.fresh, &f.s, &f.nw);
}

/* A dat_filter_output_keep that refuses its input drops what an earlier one
 * of the same step kept: kept from good data, then the caller puts a NaN
 * into the same buffer and calls it again (DAT_ERR_NONFINITE); the dat_step
 * that follows must read the buffer again and refuse it too (not step with
 * the old y, alpha y and w_i and return DAT_OK): state and step count
 * untouched, u zeroed. */
static void test_keep_refused_drops_earlier_keep(void **state)
{
    (void)state;
    // Fixture
    dat_config_t c = default_cfg(DAT_ALG1_VEL_FREE, 2, 2);
    c.upsilon0[0] = R(0.5);
    c.upsilon0[1] = R(-0.25);
    dat_agent_t a;
    init_agent(&a, &c);
    dat_sensors_t s;
    dat_neighbor_w_t nw;
    keep_random_inputs(&s, &nw, 2, 2);
    dat_real_t w[DAT_MAX_DIM], u[DAT_MAX_DIM];
    for (unsigned k = 0; k < DAT_MAX_DIM; ++k) {
        u[k] = R(3.0);
    }
    assert_int_equal(dat_filter_output_keep(&a, &s, w), DAT_OK);
    s.rel_pos[1][1] = RP(UNIT_NAN);

    // Test
    const dat_err_t ek = dat_filter_output_keep(&a, &s, w);
    const dat_err_t es = dat_step(&a, &s, &nw, u, NULL);

    // Assert
    assert_int_equal(ek, DAT_ERR_NONFINITE);
    assert_int_equal(es, DAT_ERR_NONFINITE);
    for (unsigned k = 0; k < DAT_MAX_DIM; ++k) {
        assert_exact(D(u[k]), 0.0);
    }
    assert_exact(ups(&a, 0), 0.5);
    assert_exact(ups(&a, 1), -0.25);
    assert_int_equal(a.step, 0);
}
#endif

/* A dat_step refused for a NULL argument uses up a kept phase 1 too (dat.h:
 * "every call, successful or not"): it returned before clearing it, and the
 * next dat_step with the same sensors pointer took the old y, alpha y and
 * w_i(k) without reading *sensors again (a review's reproduction: a NaN
 * relative position set after the refused call was not seen). */
static void test_keep_cleared_by_null_argument_step(void **state)
{
    (void)state;
    for (int which = 0; which < 2; ++which) { /* 0: neighbor_w NULL, 1: u_out NULL */
        // Fixture
        dat_config_t c = default_cfg(DAT_ALG1_VEL_FREE, 2, 2);
        keep_fixture_t f;
        keep_fixture(&f, &c);
        dat_real_t w[DAT_MAX_DIM], u[DAT_MAX_DIM];
        assert_int_equal(dat_filter_output_keep(&f.a, &f.s, w), DAT_OK);
        assert_int_equal(which == 0 ? dat_step(&f.a, &f.s, NULL, u, NULL)
                                    : dat_step(&f.a, &f.s, &f.nw, NULL, NULL),
                         DAT_ERR_NULL);

        // Test and assert: new data in the same buffer
        assert_new_data_seen(&f.a, &f.fresh, &f.s, &f.nw);
    }
}

/* dat_reset uses up a kept phase 1 also at step 0, where keep_step == step
 * still holds after the reset (test_keep_not_reused resets at step 1, where
 * the step comparison alone already refuses the kept values): new data in
 * the same sensors buffer after the reset must be seen. */
static void test_keep_cleared_by_reset_at_step0(void **state)
{
    (void)state;
    // Fixture: kept at step 0
    dat_config_t c = default_cfg(DAT_ALG1_VEL_FREE, 2, 2);
    keep_fixture_t f;
    keep_fixture(&f, &c);
    dat_real_t w[DAT_MAX_DIM];
    assert_int_equal(dat_filter_output_keep(&f.a, &f.s, w), DAT_OK);

    // Test
    dat_reset(&f.a);

    // Assert: new data in the same buffer
    assert_new_data_seen(&f.a, &f.fresh, &f.s, &f.nw);
}

/* dat_filter_output and dat_filter_output_keep refuse each NULL argument
 * with DAT_ERR_NULL (test_step_null_args covers only dat_filter_output's
 * NULL w_out), without reading or writing through it, and a refused
 * dat_filter_output_keep keeps nothing: the next dat_step gives what a fresh
 * agent gives. */
static void test_filter_output_null_args(void **state)
{
    (void)state;
    // Fixture
    dat_config_t c = default_cfg(DAT_ALG1_VEL_FREE, 2, 2);
    c.upsilon0[0] = R(0.5);
    keep_fixture_t f;
    keep_fixture(&f, &c);
    dat_real_t w[DAT_MAX_DIM];

    // Test
    const dat_err_t e_fa = dat_filter_output(NULL, &f.s, w);
    const dat_err_t e_fs = dat_filter_output(&f.a, NULL, w);
    const dat_err_t e_ka = dat_filter_output_keep(NULL, &f.s, w);
    const dat_err_t e_ks = dat_filter_output_keep(&f.a, NULL, w);
    const dat_err_t e_kw = dat_filter_output_keep(&f.a, &f.s, NULL);

    // Assert
    assert_int_equal(e_fa, DAT_ERR_NULL);
    assert_int_equal(e_fs, DAT_ERR_NULL);
    assert_int_equal(e_ka, DAT_ERR_NULL);
    assert_int_equal(e_ks, DAT_ERR_NULL);
    assert_int_equal(e_kw, DAT_ERR_NULL);
    assert_int_equal(f.a.step, 0);
    assert_exact(ups(&f.a, 0), 0.5);
    assert_new_data_seen(&f.a, &f.fresh, &f.s, &f.nw);
}

#if !defined(DAT_ARITH_FIXED)
/* Finite inputs whose results overflow (float/double): y = 1.5 MAX makes
 * w_i +Inf.  Phase 1 does not check its result (the M4F step's budget):
 * dat_filter_output gives DAT_OK and the infinite w_i (the receivers refuse
 * such a FILTER); dat_step of the step refuses its u_i(k) with
 * DAT_ERR_OVERFLOW (it gave DAT_OK and an infinite command), also after a
 * kept phase 1, with u zeroed and the state untouched. */
static void test_finite_inputs_overflowing(void **state)
{
    (void)state;
    // Fixture
    dat_config_t c = default_cfg(DAT_ALG1_VEL_FREE, 1, 2);
    dat_agent_t a, b;
    init_agent(&a, &c);
    init_agent(&b, &c);
    dat_sensors_t s;
    sensors_zero(&s);
#if defined(DAT_ARITH_FLOAT)
    const double big = 0.75 * (double)FLT_MAX;
#else
    const double big = 0.75 * DBL_MAX;
#endif
    s.rel_pos[0][0] = RP(big);
    s.rel_pos[1][0] = RP(big); /* y = 1.5 MAX: +Inf */
    dat_neighbor_w_t nw;
    nw_fill(&nw, 0.0);
    dat_real_t w[DAT_MAX_DIM], u[DAT_MAX_DIM];
    for (unsigned k = 0; k < DAT_MAX_DIM; ++k) {
        u[k] = R(3.0);
    }

    // Test + Assert
    assert_int_equal(dat_filter_output(&a, &s, w), DAT_OK);
    assert_true(isinf(D(w[0])));
    assert_int_equal(dat_step(&a, &s, &nw, u, NULL), DAT_ERR_OVERFLOW);
    assert_int_equal(dat_filter_output_keep(&b, &s, w), DAT_OK);
    assert_int_equal(dat_step(&b, &s, &nw, u, NULL), DAT_ERR_OVERFLOW);
    for (unsigned k = 0; k < DAT_MAX_DIM; ++k) {
        assert_exact(D(u[k]), 0.0);
        assert_exact(ups(&b, k), 0.0);
    }
    assert_int_equal(a.step, 0);
    assert_int_equal(b.step, 0);
    // a neighbour's non-finite w_j is still DAT_ERR_NONFINITE, not an overflow
    s.rel_pos[0][0] = RP(0.5);
    s.rel_pos[1][0] = RP(0.25);
    nw[1][0] = R(UNIT_INF);
    assert_int_equal(dat_step(&b, &s, &nw, u, NULL), DAT_ERR_NONFINITE);
}

/* Phase 2's result overflows while phase 1's does not: a filter state of
 * 0.75 MAX gives a finite w_i(k), but beta times it (Algorithm 2: beta w_i;
 * Algorithm 1: beta sum_j (w_i - w_j) with w_j = 0) makes u_i(k)
 * non-finite.  dat_step refuses with DAT_ERR_OVERFLOW, u zeroed,
 * ups_i(k) and the step count as before. */
static void test_phase2_overflow_is_refused(void **state)
{
    (void)state;
#if defined(DAT_ARITH_FLOAT)
    const double big = 0.75 * (double)FLT_MAX;
#else
    const double big = 0.75 * DBL_MAX;
#endif
    for (int alg = 1; alg <= 2; ++alg) {
        // Fixture
        dat_config_t c = default_cfg(alg == 1 ? DAT_ALG1_VEL_FREE : DAT_ALG2_INI_FREE, 1, 2);
        c.upsilon0[0] = R(big);
        one_agent_t f;
        one_agent(&f, &c);
        dat_real_t w[DAT_MAX_DIM], u[DAT_MAX_DIM];
        for (unsigned k = 0; k < DAT_MAX_DIM; ++k) {
            u[k] = R(3.0);
        }

        // Test
        const dat_err_t e1 = dat_filter_output_keep(&f.a, &f.s, w);
        const dat_err_t e2 = dat_step(&f.a, &f.s, &f.nw, u, NULL);

        // Assert
        assert_int_equal(e1, DAT_OK);
        assert_true(isfinite(D(w[0])));
        assert_int_equal(e2, DAT_ERR_OVERFLOW);
        for (unsigned k = 0; k < DAT_MAX_DIM; ++k) {
            assert_exact(D(u[k]), 0.0);
        }
        assert_exact(ups(&f.a, 0), D(R(big)));
        assert_int_equal(f.a.step, 0);
    }
}
#endif

/* The saturation count sticks at its maximum instead of wrapping (it read 1,
 * 4, 7 after UINT32_MAX - 1 in the fixed build), and its message field is
 * clamped to INT32_MAX. */
/* dat_reset is a fresh start: the saturation count of the run before is 0 again
 * (dat.h), as after dat_init. */
static void test_reset_clears_saturations(void **state)
{
    (void)state;
    // Fixture: an agent that has counted saturations
    dat_config_t c = default_cfg(DAT_ALG1_VEL_FREE, 1, 2);
    dat_agent_t a;
    init_agent(&a, &c);
    dat_add_saturations(&a, 7);

    // Test
    dat_reset(&a);

    // Assert
    assert_int_equal(a.saturations, 0);
    assert_int_equal(dat_saturations_i32(&a), 0);
}

static void test_saturation_count_sticks_at_max(void **state)
{
    (void)state;
    // Fixture
    dat_config_t c = default_cfg(DAT_ALG1_VEL_FREE, 1, 2);
    dat_agent_t a;
    init_agent(&a, &c);

    // Test + Assert
    dat_add_saturations(&a, 5);
    assert_int_equal(a.saturations, 5);
    assert_int_equal(dat_saturations_i32(&a), 5);
    a.saturations = (dat_satcount_t)INT32_MAX + 1u;
    assert_int_equal(dat_saturations_i32(&a), INT32_MAX);
    a.saturations = UINT32_MAX - 1u;
    dat_add_saturations(&a, 3);
    assert_true(a.saturations == UINT32_MAX);
    dat_add_saturations(&a, 1);
    assert_true(a.saturations == UINT32_MAX);
    assert_int_equal(dat_saturations_i32(&a), INT32_MAX);
#if defined(DAT_ARITH_FIXED)
    // and through dat_step: a step that saturates at the count's maximum
    dat_sensors_t s;
    sensors_zero(&s);
    s.rel_pos[0][0] = RP(2000.0);
    s.rel_pos[1][0] = RP(2000.0); /* alpha y far beyond Q16.15: clamped, counted */
    dat_neighbor_w_t nw;
    nw_fill(&nw, 0.0);
    dat_real_t u[DAT_MAX_DIM], w[DAT_MAX_DIM];
    a.saturations = UINT32_MAX - 1u;
    assert_int_equal(dat_step(&a, &s, &nw, u, w), DAT_OK);
    assert_true(a.saturations == UINT32_MAX);
#endif
}

/* cfg.dt_fine, when set, is the period of the Euler step (cfg.dt is then
 * not used); 0 means cfg.dt. */
static void test_dt_fine(void **state)
{
    (void)state;
    // Fixture: the same agent with dt = 0.0625 given two ways
    dat_config_t c1 = default_cfg(DAT_ALG1_VEL_FREE, 1, 2);
    c1.dt = R(0.0625);
    dat_config_t c2 = default_cfg(DAT_ALG1_VEL_FREE, 1, 2);
    c2.dt = R(0.125); /* ignored */
    c2.dt_fine = dat_dt_from_double(0.0625);
    dat_agent_t a1, a2;
    init_agent(&a1, &c1);
    init_agent(&a2, &c2);
    dat_sensors_t s;
    sensors_zero(&s);
    s.rel_pos[0][0] = RP(0.5);
    s.rel_pos[1][0] = RP(0.25);
    dat_neighbor_w_t nw;
    nw_fill(&nw, -1.5);
    double u1[DAT_MAX_DIM], w1[DAT_MAX_DIM], u2[DAT_MAX_DIM], w2[DAT_MAX_DIM];

    // Test
    step_ok(&a1, &s, &nw, u1, w1);
    step_ok(&a2, &s, &nw, u2, w2);

    // Assert: ups = 0 + dt * y = 0.0625 * 0.75
    assert_exact(ups(&a1, 0), 0.046875);
    assert_exact(ups(&a2, 0), 0.046875);
    assert_exact(dat_dt_to_double(a2.dt), 0.0625);
}

/* The same for Algorithm 2's Euler step (test_dt_fine covers Algorithm 1's
 * only): dt = 0.0625 given as cfg.dt, or as cfg.dt_fine with a cfg.dt of
 * 0.125 that must not be used.  a^r = 0.75 alone: ups = 0 - dt * 0.75. */
static void test_dt_fine_alg2(void **state)
{
    (void)state;
    // Fixture
    dat_config_t c1 = default_cfg(DAT_ALG2_INI_FREE, 1, 1);
    c1.dt = R(0.0625);
    dat_config_t c2 = default_cfg(DAT_ALG2_INI_FREE, 1, 1);
    c2.dt = R(0.125); /* ignored */
    c2.dt_fine = dat_dt_from_double(0.0625);
    dat_agent_t a1, a2;
    init_agent(&a1, &c1);
    init_agent(&a2, &c2);
    dat_sensors_t s;
    sensors_zero(&s);
    s.ar[0] = R(0.75);
    double u1[DAT_MAX_DIM], w1[DAT_MAX_DIM], u2[DAT_MAX_DIM], w2[DAT_MAX_DIM];

    // Test
    step_ok(&a1, &s, NULL, u1, w1);
    step_ok(&a2, &s, NULL, u2, w2);

    // Assert: dyadic, exact in every arithmetic (dt = 0.125 would give -0.09375)
    assert_exact(u1[0], 0.75);
    assert_exact(u2[0], 0.75);
    assert_exact(ups(&a1, 0), -0.046875);
    assert_exact(ups(&a2, 0), -0.046875);
}

static void test_dt_fine_invalid(void **state)
{
    (void)state;
    static const double bad[] = {
        -0.001, -1.0,
#if UNIT_HAVE_NONFINITE
        UNIT_NAN, UNIT_INF,
#endif
    };
    for (unsigned b = 0; b < sizeof bad / sizeof bad[0]; ++b) {
        // Fixture
        dat_config_t c = default_cfg(DAT_ALG2_INI_FREE, 1, 1);
        c.dt_fine = dat_dt_from_double(bad[b]);

        // Test + Assert: refused even with a valid cfg.dt
        expect_invalid(&c, DAT_ERR_DT);
    }
#if defined(DAT_ARITH_FIXED)
    // Fixed point: the period's format holds dt < 1 s only
    dat_config_t c1 = default_cfg(DAT_ALG1_VEL_FREE, 1, 1);
    c1.dt = R(1.0);
    expect_invalid(&c1, DAT_ERR_DT);
    dat_config_t c2 = default_cfg(DAT_ALG1_VEL_FREE, 1, 1);
    c2.dt_fine = dat_dt_from_double(1.0);
    expect_invalid(&c2, DAT_ERR_DT);
    dat_config_t c3 = default_cfg(DAT_ALG1_VEL_FREE, 1, 1);
    c3.dt = R(0.999969482421875); /* the largest Q16.15 value below 1 s */
    assert_int_equal(dat_config_validate(&c3), DAT_OK);
#else
    dat_config_t c1 = default_cfg(DAT_ALG1_VEL_FREE, 1, 1);
    c1.dt = R(2.0);
    assert_int_equal(dat_config_validate(&c1), DAT_OK);
#endif
}

int main(void)
{
    const struct CMUnitTest tests[] = {
        cmocka_unit_test(test_alg1_term_relpos),
        cmocka_unit_test(test_alg1_term_beta),
        cmocka_unit_test(test_alg1_term_gamma),
        cmocka_unit_test(test_alg1_term_ar),
        cmocka_unit_test(test_alg1_combined),
        cmocka_unit_test(test_alg1_fine_relative_positions),
#if defined(DAT_ARITH_FIXED)
        cmocka_unit_test(test_alg1_relative_position_sum_saturates),
#endif
        cmocka_unit_test(test_alg2_term_kappa_pos_error),
        cmocka_unit_test(test_alg2_term_kappa_r_filter),
        cmocka_unit_test(test_alg2_term_kappa_vel_error),
        cmocka_unit_test(test_alg2_term_kappa_vr_filter),
        cmocka_unit_test(test_alg2_term_relpos),
        cmocka_unit_test(test_alg2_term_beta_w),
        cmocka_unit_test(test_alg2_term_gamma_sgn),
        cmocka_unit_test(test_alg2_term_ar),
        cmocka_unit_test(test_alg2_combined),
        cmocka_unit_test(test_alg2_ignores_neighbor_w),
        cmocka_unit_test(test_sgn_zero_difference_alg1),
        cmocka_unit_test(test_sgn_zero_w_alg2),
        cmocka_unit_test(test_sgn_tiny_values),
        cmocka_unit_test(test_sgn_tiny_through_step),
        cmocka_unit_test(test_boundary_layer_alg2),
        cmocka_unit_test(test_boundary_layer_alg1),
        cmocka_unit_test(test_boundary_layer_alg1_per_edge),
        cmocka_unit_test(test_boundary_layer_alg1_components),
        cmocka_unit_test(test_subnormal_eps_refused_or_finite),
        cmocka_unit_test(test_sum_property_ring10),
        cmocka_unit_test(test_sum_property_path5),
        cmocka_unit_test(test_sum_property_star6),
        cmocka_unit_test(test_sum_property_complete4),
        cmocka_unit_test(test_sum_property_random),
        cmocka_unit_test(test_sum_property_fails_with_stale_w),
        cmocka_unit_test(test_config_valid_defaults),
        cmocka_unit_test(test_config_null),
        cmocka_unit_test(test_config_algorithm),
        cmocka_unit_test(test_config_dim),
        cmocka_unit_test(test_config_neighbors),
        cmocka_unit_test(test_config_gains),
        cmocka_unit_test(test_config_kappa),
        cmocka_unit_test(test_config_dt),
        cmocka_unit_test(test_config_eps),
        cmocka_unit_test(test_config_upsilon0),
        cmocka_unit_test(test_config_first_violation),
        cmocka_unit_test(test_step_nonfinite_alg1),
        cmocka_unit_test(test_step_nonfinite_alg1_boundary_layer),
        cmocka_unit_test(test_step_nonfinite_alg2),
        cmocka_unit_test(test_step_null_args),
        cmocka_unit_test(test_reset),
        cmocka_unit_test(test_reset_state_beyond_dim_is_zero),
        cmocka_unit_test(test_strerror),
        cmocka_unit_test(test_keep_matches_plain),
        cmocka_unit_test(test_keep_used_after_step0),
        cmocka_unit_test(test_keep_not_reused),
        cmocka_unit_test(test_keep_cleared_by_null_argument_step),
        cmocka_unit_test(test_keep_cleared_by_reset_at_step0),
        cmocka_unit_test(test_filter_output_null_args),
#if UNIT_HAVE_NONFINITE
        cmocka_unit_test(test_keep_nonfinite),
        cmocka_unit_test(test_keep_cleared_by_failed_step),
        cmocka_unit_test(test_own_phase1_cleared_by_failed_step),
        cmocka_unit_test(test_keep_refused_drops_earlier_keep),
#endif
        cmocka_unit_test(test_dt_fine),
        cmocka_unit_test(test_dt_fine_alg2),
        cmocka_unit_test(test_dt_fine_invalid),
#if !defined(DAT_ARITH_FIXED)
        cmocka_unit_test(test_finite_inputs_overflowing),
        cmocka_unit_test(test_phase2_overflow_is_refused),
#endif
        cmocka_unit_test(test_saturation_count_sticks_at_max),
        cmocka_unit_test(test_reset_clears_saturations),
    };
    return cmocka_run_group_tests_name("dat_core[" DAT_ARITH_NAME "]", tests, NULL, NULL);
}
