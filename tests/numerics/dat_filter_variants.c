/* dat-filter-variants: an experiment, not the firmware (docs/boundary-layer.md,
 * "The discretisation of the filter").
 *
 *   dat-filter-variants SCENARIO.scn --filter explicit|semi-implicit [--eps E]
 *                       [--where both|control|filter] [--exchanges M] [--trace FILE]
 *
 * Algorithm 1 (paper (vel-free-fil-in), (vel-free-fil), (vel-free-control))
 * in double, written out here on its own, with the plant of sil/plant.c in
 * the lockstep SIL's step order; prints max_pos_err and max_vel_err as
 * summary.json has them (maxima over the final window).
 *
 * --filter explicit       forward Euler of ups_i, what firmware/core/src/dat.c
 *                         does (the check that this file is Algorithm 1 as the
 *                         core runs it: make numerics-filter-variants compares
 *                         its figures with dat-numerics' in double).
 * --filter semi-implicit  a variant of our own (Acary & Brogliato's implicit
 *                         treatment of the switching term, applied to the
 *                         agent's own filter output only): ups_i(k+1) solves
 *                             ups_i(k+1) = ups_i(k) + dt [ y_i - beta sum_j (v - w_j)
 *                                          - gamma sum_j s(v - w_j) - a_i^r ],
 *                             v = ups_i(k+1) - alpha y_i(k),
 *                         with the neighbours' w_j(k) of the step (one exchange
 *                         per step, as Algorithm 1 has), s = sat(./eps), or the
 *                         set-valued sgn for eps = 0 (the implicit sgn). The
 *                         left side minus the right is strictly increasing in v,
 *                         so v is unique; it is found by bisection to the last
 *                         bit. u_i stays explicit, with w_i(k) and the w_j(k):
 *                         its edge terms stay exactly antisymmetric, so
 *                         sum_i u_i = sum_i a_i^r and the sum property of
 *                         Algorithm 1 is untouched whatever the filter does.
 *
 * --where both            sat(./eps) replaces both sgn terms (the default, as the core's
 *                         boundary_eps does);
 * --where control         only the control law's (vel-free-control); the filter keeps sgn;
 * --where filter          only the filter's (vel-free-fil-in); the control law keeps sgn.
 *                         (Variants of our own: is one of the two places enough?)
 *
 * --exchanges M           a variant of our own: M exchanges of w per control
 *                         period (default 1, Algorithm 1 as the core runs it).
 *                         The sensor sample (so y_i) and u_i stay once per
 *                         period dt; the filter (vel-free-fil-in) is stepped M
 *                         times with dt/M, each time with w_i = ups_i - alpha y_i
 *                         and the neighbours' w_j of that sub-step (the
 *                         communication M times as fast as the control). u_i
 *                         uses the w of the first sub-step, so M = 1 is the
 *                         explicit filter bit for bit, and its edge terms stay
 *                         antisymmetric (sum_i u_i = sum_i a_i^r) for every M.
 *                         Explicit filter only.
 * --u first               (default) u_i from the first sub-step's w, as above;
 * --u mean                u_i's w terms, beta sum_j (w_i - w_j) + gamma sum_j s(w_i - w_j),
 *                         averaged over the M sub-steps (the control value of
 *                         each sub-step, held by the plant as its mean over the
 *                         period). Each sub-step's edge terms are antisymmetric,
 *                         so the mean keeps sum_i u_i = sum_i a_i^r. M = 1: the
 *                         same as first.
 */
#include <errno.h>
#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "plant.h"
#include "scenario.h"

static scenario_t g_scn; /* large: static */

/* sat(s / eps) as the core computes it (s times 1/eps); the sgn for eps = 0 */
static double sat_unit(double s, double eps)
{
    if (eps == 0.0) {
        return s > 0 ? 1.0 : (s < 0 ? -1.0 : 0.0);
    }
    const double q = s * (1.0 / eps);
    return q > 1.0 ? 1.0 : (q < -1.0 ? -1.0 : q);
}

/* f(v) = v + dt beta sum_j (v - w_j) + dt gamma sum_j s(v - w_j) - c: strictly
 * increasing in v. Returns the v with f(v) = 0, or with 0 in f's jump there
 * (eps = 0): bisection until the bracket is two adjacent doubles. */
static double solve_own(double c, const double *wj, int deg, double dt, double beta, double gamma,
                        double eps)
{
    double sum_w = 0.0;
    for (int j = 0; j < deg; ++j) {
        sum_w += wj[j];
    }
    const double den = 1.0 + dt * beta * deg;
    const double span = dt * gamma * deg;
    double lo = (c + dt * beta * sum_w - span) / den, hi = (c + dt * beta * sum_w + span) / den;
    /* widen by a few ulps against the rounding of the bracket itself */
    lo -= 4 * fabs(lo) * 0x1p-52 + 0x1p-1074;
    hi += 4 * fabs(hi) * 0x1p-52 + 0x1p-1074;
    for (int it = 0; it < 2200; ++it) {
        const double mid = lo + (hi - lo) / 2;
        if (mid <= lo || mid >= hi) {
            break;
        }
        double f = mid - c;
        for (int j = 0; j < deg; ++j) {
            f += dt * beta * (mid - wj[j]) + dt * gamma * sat_unit(mid - wj[j], eps);
        }
        if (f > 0) {
            hi = mid;
        } else if (f < 0) {
            lo = mid;
        } else {
            return mid;
        }
    }
    /* at a jump of the set-valued sgn the root is the breakpoint itself */
    for (int j = 0; j < deg; ++j) {
        if (wj[j] >= lo && wj[j] <= hi) {
            return wj[j];
        }
    }
    return lo + (hi - lo) / 2;
}

int main(int argc, char **argv)
{
    const char *path = NULL, *trace = NULL;
    int semi = -1, where = 0, exchanges = 1, u_mean = 0; /* where: 0 both, 1 control, 2 filter */
    double eps = -1;
    static const char *const where_names[] = {"both", "control", "filter"};
    for (int a = 1; a < argc; ++a) {
        const int has = a + 1 < argc;
        if (strcmp(argv[a], "--filter") == 0 && has) {
            const char *m = argv[++a];
            semi = strcmp(m, "semi-implicit") == 0 ? 1 : (strcmp(m, "explicit") == 0 ? 0 : -2);
            if (semi == -2) {
                fprintf(stderr, "dat-filter-variants: --filter must be explicit or semi-implicit (got '%s')\n", m);
                return 1;
            }
        } else if (strcmp(argv[a], "--eps") == 0 && has) {
            char *end;
            errno = 0;
            eps = strtod(argv[++a], &end);
            if (*argv[a] == '\0' || *end != '\0' || errno != 0 || !(eps >= 0) || !isfinite(eps)) {
                fprintf(stderr, "dat-filter-variants: --eps must be a number >= 0 (got '%s')\n", argv[a]);
                return 1;
            }
        } else if (strcmp(argv[a], "--where") == 0 && has) {
            const char *m = argv[++a];
            where = -1;
            for (int k = 0; k < 3; ++k) {
                where = strcmp(m, where_names[k]) == 0 ? k : where;
            }
            if (where < 0) {
                fprintf(stderr, "dat-filter-variants: --where must be both, control or filter (got '%s')\n", m);
                return 1;
            }
        } else if (strcmp(argv[a], "--exchanges") == 0 && has) {
            char *end;
            errno = 0;
            const long m = strtol(argv[++a], &end, 10);
            if (*argv[a] == '\0' || *end != '\0' || errno != 0 || m < 1 || m > 64) {
                fprintf(stderr, "dat-filter-variants: --exchanges must be an integer 1..64 (got '%s')\n", argv[a]);
                return 1;
            }
            exchanges = (int)m;
        } else if (strcmp(argv[a], "--u") == 0 && has) {
            const char *m = argv[++a];
            u_mean = strcmp(m, "mean") == 0 ? 1 : (strcmp(m, "first") == 0 ? 0 : -1);
            if (u_mean < 0) {
                fprintf(stderr, "dat-filter-variants: --u must be first or mean (got '%s')\n", m);
                return 1;
            }
        } else if (strcmp(argv[a], "--trace") == 0 && has) {
            trace = argv[++a];
        } else if (argv[a][0] != '-' && path == NULL) {
            path = argv[a];
        } else {
            path = NULL;
            semi = -1;
            break;
        }
    }
    if (path == NULL || semi < 0) {
        fprintf(stderr, "usage: dat-filter-variants SCENARIO.scn --filter explicit|semi-implicit "
                        "[--eps E] [--where both|control|filter] [--exchanges M] [--u first|mean] [--trace FILE]\n");
        return 1;
    }
    if (exchanges > 1 && semi) {
        fprintf(stderr, "dat-filter-variants: --exchanges needs --filter explicit\n");
        return 1;
    }
    char err[SCN_ERR_LEN];
    if (scenario_load(path, &g_scn, err, sizeof err) != 0) {
        fprintf(stderr, "dat-filter-variants: %s\n", err);
        return 1;
    }
    if (g_scn.algorithm != 1) {
        fprintf(stderr, "dat-filter-variants: %s: Algorithm 1 only (algorithm = %d)\n", path, g_scn.algorithm);
        return 1;
    }
    if (eps >= 0) {
        g_scn.boundary_eps = eps;
    }
    eps = g_scn.boundary_eps;
    /* the boundary layer of each switching term (0: the exact sgn) */
    const double eps_u = where == 2 ? 0.0 : eps, eps_f = where == 1 ? 0.0 : eps;
    const int n = g_scn.n, p = g_scn.p;
    const double dt = g_scn.dt, alpha = g_scn.alpha, beta = g_scn.beta, gamma = g_scn.gamma;
    plant_agent_t *pa = calloc((size_t)n, sizeof *pa);
    double(*ups)[SCN_MAX_DIM] = calloc((size_t)n, sizeof *ups);
    double(*y)[SCN_MAX_DIM] = calloc((size_t)n, sizeof *y);
    double(*w)[SCN_MAX_DIM] = calloc((size_t)n, sizeof *w);
    double(*uw)[SCN_MAX_DIM] = calloc((size_t)n, sizeof *uw); /* --u mean: sum over sub-steps of u's w terms */
    if (pa == NULL || ups == NULL || y == NULL || w == NULL || uw == NULL) {
        fprintf(stderr, "dat-filter-variants: out of memory\n");
        return 1;
    }
    for (int i = 0; i < n; ++i) {
        double x0[SCN_MAX_DIM], v0[SCN_MAX_DIM], r0[SCN_MAX_DIM], vr0[SCN_MAX_DIM];
        scenario_initial(&g_scn, i, x0, v0, r0, vr0, ups[i]);
    }
    plant_t pl;
    plant_init(&pl, &g_scn, pa);
    FILE *tf = NULL;
    if (trace != NULL) {
        if ((tf = fopen(trace, "w")) == NULL) {
            fprintf(stderr, "dat-filter-variants: %s: %s\n", trace, strerror(errno));
            return 1;
        }
        fprintf(tf, "t pos_err vel_err\n");
    }
    for (;;) {
        plant_measure(&pl);
        if (tf != NULL) {
            double pe, ve;
            plant_final_errors(&pl, &pe, &ve);
            fprintf(tf, "%.4f %.6e %.6e\n", pl.t, pe, ve);
        }
        if (pl.step >= g_scn.steps || pl.nonfinite) {
            break;
        }
        /* (vel-free-fil): w_i = ups_i - alpha sum_j (x_i - x_j), y_i = sum_j (x_i - x_j) */
        for (int i = 0; i < n; ++i) {
            for (int d = 0; d < p; ++d) {
                double s = 0.0;
                for (int j = 0; j < g_scn.degree[i]; ++j) {
                    s += pa[i].x[d] - pa[g_scn.neighbors[i][j]].x[d];
                }
                y[i][d] = s;
                w[i][d] = ups[i][d] - alpha * s;
            }
        }
        for (int i = 0; i < n; ++i) {
            const int deg = g_scn.degree[i];
            for (int d = 0; d < p; ++d) {
                double wj[SCN_MAX_DEGREE], dw = 0.0, ss = 0.0;
                for (int j = 0; j < deg; ++j) {
                    wj[j] = w[g_scn.neighbors[i][j]][d];
                    dw += w[i][d] - wj[j];
                    ss += sat_unit(w[i][d] - wj[j], eps_u);
                }
                const double ar = pa[i].ar[d];
                /* (vel-free-control), explicit in both variants */
                pa[i].u[d] = ((beta * dw - alpha * y[i][d]) + gamma * ss) + ar;
                pa[i].w[d] = w[i][d];
                if (semi) {
                    const double c = ups[i][d] - alpha * y[i][d] + dt * (y[i][d] - ar);
                    const double v = solve_own(c, wj, deg, dt, beta, gamma, eps_f);
                    ups[i][d] = v + alpha * y[i][d];
                }
            }
        }
        /* the explicit filter: (vel-free-fil-in) by forward Euler, in M sub-steps
         * of dt/M (--exchanges M; M = 1: one step of dt, as the core), w
         * (vel-free-fil) exchanged before each; y_i and a_i^r held */
        for (int sub = 0; !semi && sub < exchanges; ++sub) {
            const double h = dt / exchanges;
            for (int i = 0; sub > 0 && i < n; ++i) {
                for (int d = 0; d < p; ++d) {
                    w[i][d] = ups[i][d] - alpha * y[i][d];
                }
            }
            for (int i = 0; i < n; ++i) {
                for (int d = 0; d < p; ++d) {
                    double dw = 0.0, sf = 0.0, su = 0.0;
                    for (int j = 0; j < g_scn.degree[i]; ++j) {
                        const double wj = w[g_scn.neighbors[i][j]][d];
                        dw += w[i][d] - wj;
                        sf += sat_unit(w[i][d] - wj, eps_f);
                        su += sat_unit(w[i][d] - wj, eps_u);
                    }
                    ups[i][d] += h * (((y[i][d] - beta * dw) - gamma * sf) - pa[i].ar[d]);
                    uw[i][d] = (sub == 0 ? 0.0 : uw[i][d]) + (beta * dw + gamma * su);
                }
            }
        }
        for (int i = 0; u_mean && !semi && exchanges > 1 && i < n; ++i) {
            for (int d = 0; d < p; ++d) {
                pa[i].u[d] = (uw[i][d] / exchanges - alpha * y[i][d]) + pa[i].ar[d];
            }
        }
        plant_advance(&pl);
    }
    if (tf != NULL && fclose(tf) != 0) {
        fprintf(stderr, "dat-filter-variants: %s: write error\n", trace);
        return 1;
    }
    double fpe, fve;
    plant_final_errors(&pl, &fpe, &fve);
    printf("{\"scenario\": \"%s\", \"filter\": \"%s\", \"eps\": %.17g, \"where\": \"%s\", \"exchanges\": %d, \"u\": \"%s\", \"steps\": %ld, \"nonfinite\": %d, "
           "\"max_pos_err\": %.17g, \"max_vel_err\": %.17g, \"max_sum_drift\": %.17g, "
           "\"final_pos_err\": %.17g, \"final_vel_err\": %.17g}\n",
           g_scn.name, semi ? "semi-implicit" : "explicit", eps, where_names[where], exchanges, u_mean ? "mean" : "first", pl.step, pl.nonfinite, pl.max_pos_err,
           pl.max_vel_err, pl.max_sum_drift, fpe, fve);
    free(pa);
    free(ups);
    free(y);
    free(w);
    free(uw);
    return pl.nonfinite ? 2 : 0;
}
