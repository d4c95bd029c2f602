/*
 * dat-scenario - checks a scenario file, or prints it as JSON.
 *   dat-scenario --check FILE          exit 0 if valid; else "file:line: message", exit 2
 *       (valid: the file, every agent's firmware configuration in this
 *       build's arithmetic, and the input signals a_i^r, r_i, v_i^r finite at
 *       every step t = 0, dt, ..., duration, as dat-sil and dat-batch check
 *       them; both modes)
 *   dat-scenario --json [--bounds] FILE
 *       the parsed scenario as JSON; --bounds adds the input-signal bounds over the
 *       duration (max over agents and steps of ||r_i||_2, ||v_i^r||_2, ||a_i^r||_2 and
 *       max_ij ||a_i^r - a_j^r||_2), with r and v^r integrated exactly as the plant does
 *       (the last one pairwise for n <= 64; for n > 64 and p > 1 an upper bound, the
 *       diagonal of the a_i^r's bounding box, at most sqrt(p) times the maximum:
 *       "ard_bar_is_bound": true),
 *       "bounds_t": the first time (s) at which each maximum is reached, and
 *       "bounds_half": the same maxima over the run's first half (t <= duration / 2;
 *       dat-gains compares them, to see an input still growing).  These are
 *       maxima over the run's samples t = 0, dt, ..., duration, not the sup over
 *       [0, inf) of the paper's assumptions (bounded-a, bounded-v-a).  The inputs
 *       are finite (checked first); a norm beyond the double range is null.
 */
#include <errno.h>
#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "plant.h"
#include "scenario.h"
#include "agent_config.h"
#include "sil_util.h"

static scenario_t scn;

static double norm2(const double *v, int p)
{
    double s = 0;
    for (int d = 0; d < p; ++d) {
        s += v[d] * v[d];
    }
    if (isinf(s)) { /* a square overflowed (|v_d| > 1.3e154): scaled, Inf only if the norm is */
        double m = 0;
        for (int d = 0; d < p; ++d) {
            m = fmax(m, fabs(v[d]));
        }
        if (isinf(m)) {
            return m; /* e.g. a difference a_i^r - a_j^r beyond the double range */
        }
        s = 0;
        for (int d = 0; d < p; ++d) {
            s += (v[d] / m) * (v[d] / m);
        }
        return m * sqrt(s);
    }
    return sqrt(s);
}

/* The input-signal bounds over the run, in t[] the first time (s) each is reached,
 * and in half[] the bounds over the run's first half (steps k <= steps / 2). */
enum { B_R, B_VR, B_AR, B_ARD, B_COUNT };

static void keep_max(double *bar, double *t_of, double v, double t)
{
    if (v > *bar) {
        *bar = v;
        *t_of = t;
    }
}

/* max_ij ||a_i^r - a_j^r||_2 pairwise when cheap, else the diagonal of the
 * a_i^r's bounding box: exact for p = 1 (its width), an upper bound for p > 1 */
#define ARD_PAIRWISE(s) ((long)(s).n * (s).n <= 4096)
#define ARD_IS_BOUND(s) (!ARD_PAIRWISE(s) && (s).p > 1)

static void bounds(double bar[B_COUNT], double t[B_COUNT], double half[B_COUNT])
{
    static plant_agent_t agents[SCN_MAX_AGENTS];
    plant_t pl;
    plant_init(&pl, &scn, agents);
    for (int b = 0; b < B_COUNT; ++b) {
        bar[b] = 0;
        t[b] = 0;
    }
    for (long k = 0; k <= scn.steps; ++k) {
        const double tk = (double)k * scn.dt;
        double amin[SCN_MAX_DIM], amax[SCN_MAX_DIM];
        for (int d = 0; d < scn.p; ++d) {
            amin[d] = INFINITY;
            amax[d] = -INFINITY;
        }
        for (int i = 0; i < scn.n; ++i) {
            const plant_agent_t *a = &agents[i];
            keep_max(&bar[B_R], &t[B_R], norm2(a->r, scn.p), tk);
            keep_max(&bar[B_VR], &t[B_VR], norm2(a->vr, scn.p), tk);
            keep_max(&bar[B_AR], &t[B_AR], norm2(a->ar, scn.p), tk);
            for (int d = 0; d < scn.p; ++d) {
                amin[d] = fmin(amin[d], a->ar[d]);
                amax[d] = fmax(amax[d], a->ar[d]);
            }
        }
        /* max_ij ||a_i - a_j||_2: exact for p = 1; for p > 1 computed pairwise when cheap */
        if (ARD_PAIRWISE(scn)) {
            for (int i = 0; i < scn.n; ++i) {
                for (int j = i + 1; j < scn.n; ++j) {
                    double diff[SCN_MAX_DIM];
                    for (int d = 0; d < scn.p; ++d) {
                        diff[d] = agents[i].ar[d] - agents[j].ar[d];
                    }
                    keep_max(&bar[B_ARD], &t[B_ARD], norm2(diff, scn.p), tk);
                }
            }
        } else { /* upper bound via the bounding box */
            double diff[SCN_MAX_DIM];
            for (int d = 0; d < scn.p; ++d) {
                diff[d] = amax[d] - amin[d];
            }
            keep_max(&bar[B_ARD], &t[B_ARD], norm2(diff, scn.p), tk);
        }
        if (2 * k <= scn.steps) {
            memcpy(half, bar, sizeof bar[0] * B_COUNT);
        }
        if (k < scn.steps) {
            plant_advance(&pl);
        }
    }
}

static void print_json(int with_bounds)
{
    FILE *f = stdout;
    fputs("{\"path\": ", f);
    sil_json_string(f, scn.path);
    fputs(", \"name\": ", f);
    sil_json_string(f, scn.name);
    fprintf(f, ", \"algorithm\": %d, \"n\": %d, \"p\": %d, \"graph\": ", scn.algorithm, scn.n, scn.p);
    sil_json_string(f, scn.graph);
    fputs(", \"edges\": [", f);
    for (int e = 0; e < scn.num_edges; ++e) {
        fprintf(f, "%s[%d, %d]", e ? ", " : "", scn.edges[e].a, scn.edges[e].b);
    }
    fputs("]", f);
    const struct { const char *k; double v; } nums[] = {
        {"alpha", scn.alpha}, {"beta", scn.beta}, {"gamma", scn.gamma}, {"kappa", scn.kappa},
        {"dt", scn.dt}, {"duration", scn.duration}, {"error_window", scn.error_window},
        {"pos_tol", scn.pos_tol}, {"vel_tol", scn.vel_tol}, {"boundary_eps", scn.boundary_eps},
    };
    for (size_t q = 0; q < sizeof nums / sizeof nums[0]; ++q) {
        fprintf(f, ", \"%s\": ", nums[q].k);
        sil_json_double(f, nums[q].v);
    }
    fprintf(f, ", \"steps\": %ld, \"truth_every\": %d, \"inputs\": \"%s\"", scn.steps, scn.truth_every,
            scenario_inputs_name(&scn));
    /* sum_i of x_i(0), v_i(0), r_i(0), v_i^r(0) per component: Algorithm 1's
     * Assumption 3.2 (initial) asks sum x(0) = sum r(0), sum v(0) = sum v^r(0)
     * (dat-gains checks it) */
    double sums[4][SCN_MAX_DIM] = {{0}};
    for (int i = 0; i < scn.n; ++i) {
        double x0[SCN_MAX_DIM], v0[SCN_MAX_DIM], r0[SCN_MAX_DIM], vr0[SCN_MAX_DIM], ups0[SCN_MAX_DIM];
        scenario_initial(&scn, i, x0, v0, r0, vr0, ups0);
        for (int d = 0; d < scn.p; ++d) {
            sums[0][d] += x0[d];
            sums[1][d] += v0[d];
            sums[2][d] += r0[d];
            sums[3][d] += vr0[d];
        }
    }
    static const char *const sum_names[4] = {"x", "v", "r", "vr"};
    fputs(", \"initial_sums\": {", f);
    for (int q = 0; q < 4; ++q) {
        fprintf(f, "%s\"%s\": [", q ? ", " : "", sum_names[q]);
        for (int d = 0; d < scn.p; ++d) {
            fputs(d ? ", " : "", f);
            sil_json_double(f, sums[q][d]);
        }
        fputs("]", f);
    }
    fputs("}", f);
    /* the gains, period and 1/eps as agent 0's core stores them in this build's
     * arithmetic (dat-gains analyses these in a fixed or float build: a fixed
     * build's eps = 0.050002 is 1638/32768 = 0.0499878, on the other side of
     * case 1's eps* = 0.05); inv_eps 0: no boundary layer */
    {
        static dat_config_t cfg;
        static dat_agent_t core;
        char err[SCN_ERR_LEN];
        if (sil_agent_config(&scn, scn.path, 0, &cfg, &core, err, sizeof err) == 0) {
            const struct { const char *k; double v; } c[] = {
                {"alpha", dat_to_double(core.cfg.alpha)}, {"beta", dat_to_double(core.cfg.beta)},
                {"gamma", dat_to_double(core.cfg.gamma)}, {"kappa", dat_to_double(core.cfg.kappa)},
                {"dt", dat_dt_to_double(core.dt)}, {"inv_eps", dat_to_double(core.inv_eps)},
            };
            fputs(", \"core\": {\"arith\": \"" DAT_ARITH_NAME "\"", f);
            for (size_t q = 0; q < sizeof c / sizeof c[0]; ++q) {
                fprintf(f, ", \"%s\": ", c[q].k);
                sil_json_double(f, c[q].v);
            }
            fputs("}", f);
        }
    }
    if (with_bounds) {
        static const char *const names[B_COUNT] = {"r_bar", "vr_bar", "ar_bar", "ard_bar"};
        static const char *const keys[3] = {", \"bounds\": {", ", \"bounds_t\": {", ", \"bounds_half\": {"};
        double bar[B_COUNT], t[B_COUNT], half[B_COUNT];
        bounds(bar, t, half);
        const double *const vals[3] = {bar, t, half};
        for (int pass = 0; pass < 3; ++pass) {
            fputs(keys[pass], f);
            for (int b = 0; b < B_COUNT; ++b) {
                fprintf(f, "%s\"%s\": ", b ? ", " : "", names[b]);
                sil_json_double(f, vals[pass][b]);
            }
            fputs("}", f);
        }
        fprintf(f, ", \"ard_bar_is_bound\": %s", ARD_IS_BOUND(scn) ? "true" : "false");
    }
    fputs("}\n", f);
}

int main(int argc, char **argv)
{
    int check = 0, json = 0, with_bounds = 0;
    const char *path = NULL;
    for (int a = 1; a < argc; ++a) {
        if (strcmp(argv[a], "--check") == 0) {
            check = 1;
        } else if (strcmp(argv[a], "--json") == 0) {
            json = 1;
        } else if (strcmp(argv[a], "--bounds") == 0) {
            with_bounds = 1;
        } else if (strcmp(argv[a], "--help") == 0 || strcmp(argv[a], "-h") == 0) {
            printf("usage: dat-scenario --check|--json [--bounds] FILE\n\n"
                   "  --check    exit 0 if FILE is a valid scenario for this build (the file, every agent's\n"
                   "             configuration in this build's arithmetic, the input signals finite at every\n"
                   "             step), else one line 'file:line: message' and exit 2\n"
                   "  --json     the parsed scenario as JSON on stdout (the same checks first)\n"
                   "  --bounds   with --json: the input signals' bounds over the run (bounds), when each is\n"
                   "             first reached (bounds_t) and over the run's first half (bounds_half)\n"
                   "Exit: 0 valid, 2 not (the message names file and line), 1 stdout cannot be written.\n");
            return 0;
        } else if (argv[a][0] == '-' || path) {
            fprintf(stderr, "usage: dat-scenario --check|--json [--bounds] FILE\n");
            return 2;
        } else {
            path = argv[a];
        }
    }
    if (with_bounds && !json) {
        fprintf(stderr, "dat-scenario: --bounds adds the input bounds to --json's output; it is not for --check\n");
        return 2;
    }
    if (!path || check == json) {
        fprintf(stderr, "usage: dat-scenario --check|--json [--bounds] FILE\n");
        return 2;
    }
    char err[SCN_ERR_LEN];
    if (scenario_load(path, &scn, err, sizeof err) != 0) {
        fprintf(stderr, "%s\n", err);
        return 2;
    }
    /* and every agent's firmware configuration in this build's arithmetic,
     * as dat-sil and dat-batch check it before they start */
    if (sil_check_agent_configs(&scn, path, err, sizeof err) != 0) {
        fprintf(stderr, "%s\n", err);
        return 2;
    }
    /* and the input signals at every step of the run (a^r, and r, v^r as the
     * plant integrates them), as dat-sil and dat-batch check them */
    if (plant_check_inputs(&scn, err, sizeof err) != 0) {
        fprintf(stderr, "%s\n", err);
        return 2;
    }
    if (json) {
        print_json(with_bounds);
        /* a full disk, /dev/full or a closed stdout: the JSON is lost, which is an error */
        if (fflush(stdout) != 0 || ferror(stdout)) {
            fprintf(stderr, "dat-scenario: cannot write stdout: %s\n", strerror(errno));
            return 1;
        }
    }
    return 0;
}
