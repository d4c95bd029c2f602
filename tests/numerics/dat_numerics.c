/*
 * dat_numerics.c - in-process run of a scenario with the real firmware core
 * (one source, built per arithmetic: -DDAT_ARITH_DOUBLE / _FLOAT / _FIXED),
 * recording the range of every stored quantity (docs/fixed-point.md) and the
 * tracking errors.
 *
 *   dat-numerics SCENARIO.scn [--eps E] [--periods N] [--dt-mode fine|real]
 *                [--steps N] [--json FILE] [--tail T] [--trace FILE]
 *
 * The loop is the lockstep SIL's (README "Step protocol", sil/batch_main.c):
 * per step k, plant_measure; every agent's sensors (sil/plant.c) converted
 * with dat_from_double (x_i, v_i, r_i, v_i^r for Algorithm 2 only, as in
 * the ports), dat_filter_output_keep -> w_i(k); then every agent's
 * dat_step with its neighbours' w_j(k) of the same step (through double, as
 * on the wire); u_i(k) -> dat_to_double -> the plant; plant_advance.
 *
 *   --eps E        boundary layer eps (overrides the scenario's boundary_eps;
 *                  0 = exact sgn)
 *   --periods N    the same duration in N control periods: dt = duration / N
 *                  (overrides the scenario's dt; the final error window
 *                  keeps its length in seconds)
 *   --dt-mode fine cfg.dt_fine = dat_dt_from_double(dt) (default; the
 *                  period in its own format, Q0.31 in the fixed build)
 *   --dt-mode real only cfg.dt = dat_from_double(dt), what a port that does
 *                  not set dt_fine gets (Q16.15 in the fixed build)
 *   --tail T       also report the maxima over t >= T s (default 0.5)
 *   --trace FILE   per step: t, max_i ||x_i - avg r||_inf, max_i ||v_i - avg v^r||_inf
 *
 * Intermediates: the harness recomputes each agent's step through the same
 * scalar seam (dat_add, dat_mul, ... of dat_scalar.h) in the same order as
 * dat.c, from the same inputs, records every partial result, and checks
 * that its u_i(k) and ups_i(k+1) equal the core's bit for bit (exit 3 if
 * not), so the recorded intermediates are the core's.
 *
 * Output: one JSON object (stdout, or FILE): scenario, arith, eps, dt, dt_mode,
 * steps, max_pos_err, max_vel_err (plant.c, final window), max_sum_drift,
 * saturations (sum over agents), fixed_format (the fixed build's formats:
 * fraction bits, LSB and largest value of dat_real_t, dat_dt_t and
 * dat_relpos_t; null in float and double), "max" / "max_tail": quantity ->
 * max |v| of what the agent stores (including the configuration: gain = the
 * largest gain, dt, eps, inv_eps), and "unconverted_max" / "_tail": the
 * plant's x, v, r, v^r where the algorithm does not read them (Algorithm 1).
 * Exit 0 ok, 1 bad arguments/scenario, 2 core error, 3 recomputation mismatch.
 */
#include <errno.h>
#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "dat/dat.h"
#include "plant.h"
#include "scenario.h"

/* The recorded quantities, in output order. */
enum {
    Q_REL_POS, Q_POS, Q_VEL, Q_R, Q_VR, Q_AR, /* inputs */
    Q_UPSILON, Q_W, Q_U,                    /* state, outputs */
    Q_Y, Q_ALPHA_Y, Q_DW, Q_DW_SUM, Q_BETA_DW, Q_BETA_W, Q_SWITCH_SUM, Q_GAMMA_SGN,
    Q_KAPPA_R, Q_KAPPA_VR, Q_POS_ERR, Q_VEL_ERR, Q_KAPPA_EX, Q_KAPPA_EV,
    Q_U_PARTIAL, Q_UPSILON_DOT, Q_UPSILON_DOT_PARTIAL, Q_DT_UPSILON_DOT,
    Q_GAIN, Q_DT, Q_EPS, Q_INV_EPS,         /* configuration, constant over the run */
    Q_COUNT
};
static const char *const q_name[Q_COUNT] = {
    "rel_pos", "pos", "vel", "r", "vr", "ar",
    "upsilon", "w", "u",
    "y", "alpha_y", "dw", "dw_sum", "beta_dw", "beta_w", "switch_sum", "gamma_sgn",
    "kappa_r", "kappa_vr", "pos_minus_r", "vel_minus_vr", "kappa_ex", "kappa_ev",
    "u_partial", "upsilon_dot", "upsilon_dot_partial", "dt_upsilon_dot",
    "gain", "dt", "eps", "inv_eps",
};
/* Quantities of one algorithm only (-1 = both). */
static const int q_alg[Q_COUNT] = {
    -1, -1, -1, -1, -1, -1,
    -1, -1, -1,
    -1, -1, 1, 1, 1, 2, -1, -1,
    2, 2, 2, 2, 2, 2,
    -1, -1, -1, -1,
    -1, -1, -1, -1,
};
/* The sensed own state x_i, v_i, r_i, v_i^r: read by Algorithm 2 only, and
 * converted by the ports (dat_port_posix.c, dat_cm_task.c, batch_main.c) and
 * here for it only.  Under Algorithm 1 their maxima are the plant's, written
 * as "unconverted_max" instead of "max": no stored quantity of the agent. */
static int q_plant_state(int q) { return q == Q_POS || q == Q_VEL || q == Q_R || q == Q_VR; }

static double g_max[Q_COUNT], g_max_tail[Q_COUNT];
static int g_in_tail;

static void rec(int q, dat_real_t v)
{
    const double a = fabs(dat_to_double(v));
    if (a > g_max[q]) {
        g_max[q] = a;
    }
    if (g_in_tail && a > g_max_tail[q]) {
        g_max_tail[q] = a;
    }
}

/* A configuration value: the same over the whole run (and its tail). */
static void rec_const(int q, double v)
{
    const double a = fabs(v);
    if (a > g_max[q]) {
        g_max[q] = a;
    }
    if (a > g_max_tail[q]) {
        g_max_tail[q] = a;
    }
}

static void rec_d(int q, double v)
{
    const double a = fabs(v);
    if (a > g_max[q]) {
        g_max[q] = a;
    }
    if (g_in_tail && a > g_max_tail[q]) {
        g_max_tail[q] = a;
    }
}

/* Recomputes phase 2 through the seam in dat.c's order, recording every
 * partial result; returns u and ups(k+1) for the comparison with the core. */
static void shadow_step(const dat_agent_t *a, const dat_sensors_t *s, const dat_neighbor_w_t *nw,
                        const dat_real_t w[DAT_MAX_DIM], dat_real_t u[DAT_MAX_DIM],
                        dat_real_t ups_next[DAT_MAX_DIM])
{
    const dat_config_t *c = &a->cfg;
    const int layer = dat_gt(a->inv_eps, dat_zero());
    for (unsigned k = 0; k < c->dim; ++k) {
        dat_relpos_t ysum = dat_zero();
        dat_real_t ay_acc = dat_zero();
        for (unsigned j = 0; j < c->num_neighbors; ++j) {
            ysum = dat_relpos_add(ysum, s->rel_pos[j][k], NULL);
            ay_acc = dat_gain_edge_acc(ay_acc, c->alpha, s->rel_pos[j][k], NULL);
        }
        const dat_real_t y = dat_relpos_to_real(ysum, NULL);
        const dat_real_t ay = dat_gain_edge_end(ay_acc, c->alpha, NULL);
        rec_d(Q_Y, dat_relpos_to_double(ysum));
        rec(Q_ALPHA_Y, ay);
        dat_real_t upsdot;
        if (c->algorithm == DAT_ALG1_VEL_FREE) {
            dat_real_t dws = dat_zero(), sws = dat_zero();
            int count = 0;
            for (unsigned j = 0; j < c->num_neighbors; ++j) {
                const dat_real_t dw = dat_sub(w[k], (*nw)[j][k], NULL);
                rec(Q_DW, dw);
                dws = dat_add(dws, dw, NULL);
                if (layer) {
                    sws = dat_add(sws, dat_sat_unit(dw, a->inv_eps, NULL), NULL);
                } else {
                    count += dat_sgn_int(dw);
                }
            }
            const dat_real_t gs = layer ? dat_mul(c->gamma, sws, NULL) : dat_mul_int(c->gamma, count, NULL);
            rec(Q_SWITCH_SUM, layer ? sws : dat_mul_int(dat_from_double(1.0), count, NULL));
            rec(Q_DW_SUM, dws);
            const dat_real_t bdw = dat_mul(c->beta, dws, NULL);
            rec(Q_BETA_DW, bdw);
            rec(Q_GAMMA_SGN, gs);
            dat_real_t t = dat_sub(bdw, ay, NULL);
            rec(Q_U_PARTIAL, t);
            t = dat_add(t, gs, NULL);
            rec(Q_U_PARTIAL, t);
            u[k] = dat_add(t, s->ar[k], NULL);
            rec(Q_U_PARTIAL, u[k]);
            t = dat_sub(y, bdw, NULL);
            rec(Q_UPSILON_DOT_PARTIAL, t);
            t = dat_sub(t, gs, NULL);
            rec(Q_UPSILON_DOT_PARTIAL, t);
            upsdot = dat_sub(t, s->ar[k], NULL);
        } else {
            const dat_real_t bw = dat_mul(c->beta, w[k], NULL);
            const dat_real_t sw = layer ? dat_sat_unit(w[k], a->inv_eps, NULL) : dat_sgn(w[k]);
            const dat_real_t gs = dat_mul(c->gamma, sw, NULL);
            const dat_real_t kr = dat_mul(c->kappa, s->r[k], NULL);
            const dat_real_t kvr = dat_mul(c->kappa, s->vr[k], NULL);
            const dat_real_t ex = dat_sub(s->pos[k], s->r[k], NULL);
            const dat_real_t ev = dat_sub(s->vel[k], s->vr[k], NULL);
            const dat_real_t kex = dat_mul(c->kappa, ex, NULL);
            const dat_real_t kev = dat_mul(c->kappa, ev, NULL);
            rec(Q_BETA_W, bw);
            rec(Q_SWITCH_SUM, sw);
            rec(Q_GAMMA_SGN, gs);
            rec(Q_KAPPA_R, kr);
            rec(Q_KAPPA_VR, kvr);
            rec(Q_POS_ERR, ex);
            rec(Q_VEL_ERR, ev);
            rec(Q_KAPPA_EX, kex);
            rec(Q_KAPPA_EV, kev);
            dat_real_t t = dat_add(kex, kev, NULL);
            rec(Q_U_PARTIAL, t);
            t = dat_neg(t);
            t = dat_sub(t, ay, NULL);
            rec(Q_U_PARTIAL, t);
            t = dat_add(t, bw, NULL);
            rec(Q_U_PARTIAL, t);
            t = dat_add(t, gs, NULL);
            rec(Q_U_PARTIAL, t);
            u[k] = dat_add(t, s->ar[k], NULL);
            rec(Q_U_PARTIAL, u[k]);
            t = dat_sub(y, bw, NULL);
            rec(Q_UPSILON_DOT_PARTIAL, t);
            t = dat_sub(t, gs, NULL);
            rec(Q_UPSILON_DOT_PARTIAL, t);
            t = dat_sub(t, kr, NULL);
            rec(Q_UPSILON_DOT_PARTIAL, t);
            t = dat_sub(t, kvr, NULL);
            rec(Q_UPSILON_DOT_PARTIAL, t);
            upsdot = dat_sub(t, s->ar[k], NULL);
        }
        rec(Q_UPSILON_DOT, upsdot);
        rec(Q_UPSILON_DOT_PARTIAL, upsdot);
        const dat_real_t inc = dat_mul_dt(a->dt, upsdot, NULL);
        rec(Q_DT_UPSILON_DOT, inc);
        ups_next[k] = dat_add(a->upsilon[k], inc, NULL);
    }
}

static void usage(void)
{
    fprintf(stderr, "usage: dat-numerics SCENARIO.scn [--eps E] [--periods N] [--dt-mode fine|real] "
                    "[--steps N] [--json FILE] [--tail T] [--trace FILE]\n");
}

static int parse_num(const char *opt, const char *s, double *out)
{
    char *end = NULL;
    errno = 0;
    *out = strtod(s, &end);
    if (errno != 0 || end == s || *end != '\0' || !isfinite(*out)) {
        fprintf(stderr, "dat-numerics: %s: not a finite number: '%s'\n", opt, s);
        return -1;
    }
    return 0;
}

static scenario_t g_scn; /* large: static */

int main(int argc, char **argv)
{
    const char *path = NULL, *json = NULL, *trace = NULL;
    double eps = -1.0, tail = 0.5, steps_arg = -1.0, periods = -1.0;
    int dt_fine = 1;
    for (int i = 1; i < argc; ++i) {
        const char *a = argv[i];
        const int has = i + 1 < argc;
        if (strcmp(a, "--eps") == 0 && has) {
            if (parse_num(a, argv[++i], &eps) != 0 || eps < 0) {
                fprintf(stderr, "dat-numerics: --eps must be >= 0\n");
                return 1;
            }
        } else if (strcmp(a, "--periods") == 0 && has) {
            if (parse_num(a, argv[++i], &periods) != 0 || periods < 1 || periods > 1e9 ||
                periods != floor(periods)) {
                fprintf(stderr, "dat-numerics: --periods must be a whole number in 1..1e9\n");
                return 1;
            }
        } else if (strcmp(a, "--tail") == 0 && has) {
            if (parse_num(a, argv[++i], &tail) != 0) {
                return 1;
            }
        } else if (strcmp(a, "--steps") == 0 && has) {
            if (parse_num(a, argv[++i], &steps_arg) != 0 || steps_arg < 1) {
                fprintf(stderr, "dat-numerics: --steps must be >= 1\n");
                return 1;
            }
        } else if (strcmp(a, "--dt-mode") == 0 && has) {
            const char *m = argv[++i];
            if (strcmp(m, "fine") == 0) {
                dt_fine = 1;
            } else if (strcmp(m, "real") == 0) {
                dt_fine = 0;
            } else {
                fprintf(stderr, "dat-numerics: --dt-mode must be fine or real (got '%s')\n", m);
                return 1;
            }
        } else if (strcmp(a, "--trace") == 0 && has) {
            trace = argv[++i];
        } else if (strcmp(a, "--json") == 0 && has) {
            json = argv[++i];
        } else if (a[0] == '-' || path != NULL) {
            usage();
            return 1;
        } else {
            path = a;
        }
    }
    if (path == NULL) {
        usage();
        return 1;
    }
    char err[SCN_ERR_LEN];
    if (scenario_load(path, &g_scn, err, sizeof err) != 0) {
        fprintf(stderr, "dat-numerics: %s\n", err);
        return 1;
    }
    if (eps >= 0) {
        g_scn.boundary_eps = eps;
    }
    if (periods > 0) {
        g_scn.dt = g_scn.duration / periods;
        g_scn.steps = (long)periods;
    }
    const long steps = steps_arg > 0 ? (long)steps_arg : g_scn.steps;
    const int n = g_scn.n;
    plant_agent_t *pa = calloc((size_t)n, sizeof *pa);
    dat_agent_t *ag = calloc((size_t)n, sizeof *ag);
    dat_sensors_t *sens = calloc((size_t)n, sizeof *sens);
    dat_real_t(*w)[DAT_MAX_DIM] = calloc((size_t)n, sizeof *w);
    if (pa == NULL || ag == NULL || sens == NULL || w == NULL) {
        fprintf(stderr, "dat-numerics: out of memory\n");
        return 1;
    }
    for (int i = 0; i < n; ++i) {
        if (g_scn.degree[i] > DAT_MAX_NEIGHBORS) {
            fprintf(stderr, "dat-numerics: agent %d has %d neighbours, the core holds %d\n", i,
                    g_scn.degree[i], DAT_MAX_NEIGHBORS);
            return 1;
        }
        double x0[SCN_MAX_DIM], v0[SCN_MAX_DIM], r0[SCN_MAX_DIM], vr0[SCN_MAX_DIM], ups0[SCN_MAX_DIM];
        scenario_initial(&g_scn, i, x0, v0, r0, vr0, ups0);
        dat_config_t c;
        memset(&c, 0, sizeof c);
        c.algorithm = (dat_algorithm_t)g_scn.algorithm;
        c.dim = (uint8_t)g_scn.p;
        c.num_neighbors = (uint8_t)g_scn.degree[i];
        c.alpha = dat_from_double(g_scn.alpha);
        c.beta = dat_from_double(g_scn.beta);
        c.gamma = dat_from_double(g_scn.gamma);
        c.kappa = dat_from_double(g_scn.kappa > 0 ? g_scn.kappa : 1.0);
        c.dt = dat_from_double(g_scn.dt);
        if (dt_fine) {
            c.dt_fine = dat_dt_from_double(g_scn.dt);
        }
        c.boundary_eps = dat_from_double(g_scn.boundary_eps);
        for (int k = 0; k < DAT_MAX_DIM; ++k) {
            c.upsilon0[k] = k < g_scn.p ? dat_from_double(ups0[k]) : dat_zero();
        }
        const dat_err_t e = dat_init(&ag[i], &c);
        if (e != DAT_OK) {
            fprintf(stderr, "dat-numerics: agent %d: dat_init: %s\n", i, dat_strerror(e));
            return 2;
        }
        for (int k = 0; k < g_scn.p; ++k) {
            rec(Q_UPSILON, ag[i].upsilon[k]);
        }
        /* the stored configuration: gains (kappa only where Algorithm 2 uses
         * it), the period in its own format, eps and 1/eps (0: sgn) */
        rec_const(Q_GAIN, dat_to_double(ag[i].cfg.alpha));
        rec_const(Q_GAIN, dat_to_double(ag[i].cfg.beta));
        rec_const(Q_GAIN, dat_to_double(ag[i].cfg.gamma));
        if (c.algorithm == DAT_ALG2_INI_FREE) {
            rec_const(Q_GAIN, dat_to_double(ag[i].cfg.kappa));
        }
        rec_const(Q_DT, dat_dt_to_double(ag[i].dt));
        rec_const(Q_EPS, dat_to_double(ag[i].cfg.boundary_eps));
        rec_const(Q_INV_EPS, dat_to_double(ag[i].inv_eps));
    }
    plant_t pl;
    plant_init(&pl, &g_scn, pa);
    FILE *tf = NULL;
    if (trace != NULL) {
        if ((tf = fopen(trace, "w")) == NULL) {
            fprintf(stderr, "dat-numerics: %s: %s\n", trace, strerror(errno));
            return 1;
        }
        fprintf(tf, "t pos_err vel_err\n");
    }
    const long tail_step = (long)ceil(tail / g_scn.dt - 1e-9);
    for (;;) {
        plant_measure(&pl);
        if (tf != NULL) {
            double pe, ve; /* plant_measure() has them in the final window only */
            plant_final_errors(&pl, &pe, &ve);
            fprintf(tf, "%.4f %.6e %.6e\n", pl.t, pe, ve);
        }
        g_in_tail = pl.step >= tail_step;
        for (int i = 0; i < n; ++i) { /* the plant's state is a quantity of the doc too */
            for (int d = 0; d < g_scn.p; ++d) {
                rec_d(Q_POS, pa[i].x[d]);
                rec_d(Q_VEL, pa[i].v[d]);
                rec_d(Q_R, pa[i].r[d]);
                rec_d(Q_VR, pa[i].vr[d]);
            }
        }
        if (pl.step >= steps) {
            break;
        }
        /* phase 1, every agent */
        for (int i = 0; i < n; ++i) {
            double rp[SCN_MAX_DEGREE][SCN_MAX_DIM], pos[SCN_MAX_DIM], vel[SCN_MAX_DIM], r[SCN_MAX_DIM],
                vr[SCN_MAX_DIM], ar[SCN_MAX_DIM];
            plant_sensors(&pl, i, rp, pos, vel, r, vr, ar);
            dat_sensors_t *s = &sens[i];
            memset(s, 0, sizeof *s);
            for (int k = 0; k < g_scn.p; ++k) {
                for (int j = 0; j < g_scn.degree[i]; ++j) {
                    s->rel_pos[j][k] = dat_relpos_from_double(rp[j][k]);
                    rec_d(Q_REL_POS, dat_relpos_to_double(s->rel_pos[j][k]));
                }
                if (g_scn.algorithm == DAT_ALG2_INI_FREE) { /* as the ports: Algorithm 1 does not read them */
                    s->pos[k] = dat_from_double(pos[k]);
                    s->vel[k] = dat_from_double(vel[k]);
                    s->r[k] = dat_from_double(r[k]);
                    s->vr[k] = dat_from_double(vr[k]);
                }
                s->ar[k] = dat_from_double(ar[k]);
                rec(Q_AR, s->ar[k]);
            }
            const dat_err_t e = dat_filter_output_keep(&ag[i], s, w[i]);
            if (e != DAT_OK) {
                fprintf(stderr, "dat-numerics: agent %d: step %ld: dat_filter_output: %s\n", i, pl.step,
                        dat_strerror(e));
                return 2;
            }
            for (int k = 0; k < g_scn.p; ++k) {
                rec(Q_W, w[i][k]);
            }
        }
        /* phase 2, every agent, with the neighbours' w of the same step */
        for (int i = 0; i < n; ++i) {
            dat_neighbor_w_t nw;
            memset(nw, 0, sizeof nw);
            for (int j = 0; j < g_scn.degree[i]; ++j) {
                for (int k = 0; k < g_scn.p; ++k) { /* through double, as on the wire */
                    nw[j][k] = dat_from_double(dat_to_double(w[g_scn.neighbors[i][j]][k]));
                }
            }
            dat_real_t su[DAT_MAX_DIM], sups[DAT_MAX_DIM];
            shadow_step(&ag[i], &sens[i], &nw, w[i], su, sups);
            dat_real_t u[DAT_MAX_DIM];
            const dat_err_t e = dat_step(&ag[i], &sens[i], &nw, u, NULL);
            if (e != DAT_OK) {
                fprintf(stderr, "dat-numerics: agent %d: step %ld: dat_step: %s\n", i, pl.step, dat_strerror(e));
                return 2;
            }
            for (int k = 0; k < g_scn.p; ++k) {
                if (dat_to_double(su[k]) != dat_to_double(u[k]) ||
                    dat_to_double(sups[k]) != dat_to_double(ag[i].upsilon[k])) {
                    fprintf(stderr,
                            "dat-numerics: agent %d: step %ld: recomputed u/ups differ from the core's "
                            "(u %.17g vs %.17g, ups %.17g vs %.17g)\n",
                            i, pl.step, dat_to_double(su[k]), dat_to_double(u[k]), dat_to_double(sups[k]),
                            dat_to_double(ag[i].upsilon[k]));
                    return 3;
                }
                rec(Q_U, u[k]);
                rec(Q_UPSILON, ag[i].upsilon[k]);
                pa[i].u[k] = dat_to_double(u[k]);
                pa[i].w[k] = dat_to_double(w[i][k]);
            }
        }
        plant_advance(&pl);
    }
    if (tf != NULL && fclose(tf) != 0) {
        fprintf(stderr, "dat-numerics: %s: write error\n", trace);
        return 1;
    }
    unsigned long sat = 0;
    for (int i = 0; i < n; ++i) {
        sat += ag[i].saturations;
    }
    FILE *f = stdout;
    if (json != NULL && (f = fopen(json, "w")) == NULL) {
        fprintf(stderr, "dat-numerics: %s: %s\n", json, strerror(errno));
        return 1;
    }
    fprintf(f, "{\n  \"scenario\": \"%s\",\n  \"arith\": \"%s\",\n  \"algorithm\": %d,\n", g_scn.name,
            DAT_ARITH_NAME, g_scn.algorithm);
    fprintf(f, "  \"eps\": %.17g,\n  \"dt\": %.17g,\n  \"dt_mode\": \"%s\",\n  \"steps\": %ld,\n",
            g_scn.boundary_eps, g_scn.dt, dt_fine ? "fine" : "real", pl.step);
    fprintf(f, "  \"max_pos_err\": %.17g,\n  \"max_vel_err\": %.17g,\n  \"max_sum_drift\": %.17g,\n",
            pl.max_pos_err, pl.max_vel_err, pl.max_sum_drift);
    double final_pos_err, final_vel_err;
    plant_final_errors(&pl, &final_pos_err, &final_vel_err);
    fprintf(f, "  \"final_pos_err\": %.17g,\n  \"final_vel_err\": %.17g,\n", final_pos_err, final_vel_err);
    fprintf(f, "  \"saturations\": %lu,\n  \"nonfinite\": %d,\n  \"tail_from_s\": %.17g,\n", sat, pl.nonfinite,
            tail);
    /* The build's formats (dat_fixed.h), which docs/fixed-point.md states and
     * tests/numerics/check_ranges.py compares with it; null in float/double. */
#if defined(DAT_ARITH_FIXED)
    fprintf(f,
            "  \"fixed_format\": {\n    \"fraction_bits\": %d,\n    \"lsb\": %.17g,\n"
            "    \"max_representable\": %.17g,\n    \"dt_fraction_bits\": %d,\n    \"dt_lsb\": %.17g,\n"
            "    \"relpos_fraction_bits\": %d,\n    \"relpos_lsb\": %.17g,\n"
            "    \"relpos_max_representable\": %.17g\n  },\n",
            DAT_FIXED_FRAC, DAT_FIXED_LSB, dat_to_double(DAT_FIXED_MAX), DAT_FIXED_DT_FRAC, DAT_FIXED_DT_LSB,
            DAT_FIXED_RELPOS_FRAC, DAT_FIXED_RELPOS_LSB, dat_relpos_to_double(DAT_FIXED_MAX));
#else
    fprintf(f, "  \"fixed_format\": null,\n");
#endif
    /* passes: max, max_tail (what the agent stores); unconverted_max(_tail):
     * the plant's x, v, r, v^r under Algorithm 1, which no port converts */
    static const char *const section[4] = {"max", "max_tail", "unconverted_max", "unconverted_max_tail"};
    for (int pass = 0; pass < 4; ++pass) {
        fprintf(f, "  \"%s\": {", section[pass]);
        int first = 1;
        for (int q = 0; q < Q_COUNT; ++q) {
            if (q_alg[q] != -1 && q_alg[q] != g_scn.algorithm) {
                continue;
            }
            const int stored = !q_plant_state(q) || g_scn.algorithm == DAT_ALG2_INI_FREE;
            if (stored != (pass < 2)) {
                continue;
            }
            fprintf(f, "%s\n    \"%s\": %.9g", first ? "" : ",", q_name[q], (pass % 2 == 0) ? g_max[q] : g_max_tail[q]);
            first = 0;
        }
        fprintf(f, "%s}%s\n", first ? "" : "\n  ", pass < 3 ? "," : "");
    }
    fprintf(f, "}\n");
    if (f != stdout && fclose(f) != 0) {
        fprintf(stderr, "dat-numerics: %s: write error\n", json);
        return 1;
    }
    free(pa);
    free(ag);
    free(sens);
    free(w);
    return 0;
}
