/* plant.c - see plant.h */
#include "plant.h"

#include <math.h>
#include <stdio.h>
#include <string.h>

void plant_init(plant_t *pl, const scenario_t *scn, plant_agent_t *agents)
{
    memset(pl, 0, sizeof *pl);
    pl->scn = scn;
    pl->agents = agents;
    pl->step = 0;
    pl->t = 0.0;
    /* final window [duration - error_window, duration], by step index (no float compare drift):
     * the samples t_k >= duration - error_window, so a window that is not a whole number of
     * periods is rounded down to one (rounded to nearest, 0.0005 s at dt = 1 ms took a sample
     * 1 ms before the end, and 0.0999 s of a 0.1 s run took t = 0); the 1e-6 step is for the
     * division's rounding (5 / 0.001 is not exactly 5000 in binary) */
    double window = scn->error_window < scn->duration ? scn->error_window : scn->duration;
    pl->window_first = scn->steps - (long)floor(window / scn->dt + 1e-6);
    pl->errs_step = -1;
    pl->measured_step = -1;
    pl->max_abs_u_step = -1;
    pl->max_abs_u_agent = -1;
    pl->max_abs_u_window = -1.0;
    for (int i = 0; i < scn->n; ++i) {
        plant_agent_t *a = &agents[i];
        double ups0[SCN_MAX_DIM];
        memset(a, 0, sizeof *a);
        scenario_initial(scn, i, a->x, a->v, a->r, a->vr, ups0);
        scenario_ar(scn, i, 0.0, a->ar);
    }
}

void plant_sensors(const plant_t *pl, int i, double rel_pos[][SCN_MAX_DIM], double pos[SCN_MAX_DIM],
                   double vel[SCN_MAX_DIM], double r[SCN_MAX_DIM], double vr[SCN_MAX_DIM],
                   double ar[SCN_MAX_DIM])
{
    const scenario_t *scn = pl->scn;
    const plant_agent_t *a = &pl->agents[i];
    for (int j = 0; j < scn->degree[i]; ++j) {
        const plant_agent_t *b = &pl->agents[scn->neighbors[i][j]];
        for (int d = 0; d < SCN_MAX_DIM; ++d) {
            rel_pos[j][d] = a->x[d] - b->x[d];
        }
    }
    for (int d = 0; d < SCN_MAX_DIM; ++d) {
        pos[d] = a->x[d];
        vel[d] = a->v[d];
        r[d] = a->r[d];
        vr[d] = a->vr[d];
        ar[d] = a->ar[d];
    }
}

/* max(m, v) for an accumulator m that is never NaN (it starts at 0 and only
 * takes values of v that compare greater): the value fmax(m, v) gives, NaN v
 * included (m stays), without a libm call per component. */
static inline double max_acc(double m, double v) { return v > m ? v : m; }

/* max_i ||x_i - avg r||_inf and max_i ||v_i - avg v^r||_inf over d < p;
 * returns 1 if one of the differences is not finite. */
static inline __attribute__((always_inline)) int errors_p(const plant_t *pl, const int p, const double *avg_r,
                                                         const double *avg_vr, double *pos, double *vel)
{
    double pos_err = 0, vel_err = 0;
    int nonfinite = 0;
    for (int i = 0; i < pl->scn->n; ++i) {
        for (int d = 0; d < p; ++d) {
            double ep = fabs(pl->agents[i].x[d] - avg_r[d]);
            double ev = fabs(pl->agents[i].v[d] - avg_vr[d]);
            nonfinite |= !isfinite(ep) | !isfinite(ev);
            pos_err = max_acc(pos_err, ep);
            vel_err = max_acc(vel_err, ev);
        }
    }
    *pos = pos_err;
    *vel = vel_err;
    return nonfinite;
}

/* The sums and maxima of plant_measure() with p a constant (the component
 * loops unroll); the same operations in the same order for any p. */
static inline __attribute__((always_inline)) void measure_p(plant_t *pl, const int p)
{
    const scenario_t *scn = pl->scn;
    const int n = scn->n;
    double avg_r[SCN_MAX_DIM] = {0}, avg_vr[SCN_MAX_DIM] = {0}, sum_x[SCN_MAX_DIM] = {0};
    double abs_sum = 0.0;
    for (int i = 0; i < n; ++i) {
        const plant_agent_t *a = &pl->agents[i];
        for (int d = 0; d < p; ++d) {
            avg_r[d] += a->r[d];
            avg_vr[d] += a->vr[d];
            sum_x[d] += a->x[d];
            abs_sum += plant_abs_terms(a, d);
        }
    }
    pl->abs_sum = abs_sum;
    double drift = 0;
    for (int d = 0; d < p; ++d) {
        drift = max_acc(drift, fabs(sum_x[d] - avg_r[d]));
        avg_r[d] /= n;
        avg_vr[d] /= n;
        pl->avg_r[d] = avg_r[d];
        pl->avg_vr[d] = avg_vr[d];
    }
    if (!isfinite(drift)) {
        pl->nonfinite = 1;
    }
    pl->max_sum_drift = max_acc(pl->max_sum_drift, drift);
    pl->measured_step = pl->step;
    /* Below the bound, |x_i| and |avg r| are <= about 2^1020 (abs_sum is at
     * least each of its terms and about their sum), so x_i - avg r cannot
     * overflow: every error is finite and only the window needs them. */
    const int in_window = pl->step >= pl->window_first;
    if (in_window || !(abs_sum <= 0x1p1020)) {
        double pos_err, vel_err;
        if (errors_p(pl, p, avg_r, avg_vr, &pos_err, &vel_err)) {
            pl->nonfinite = 1;
        }
        pl->final_pos_err = pos_err;
        pl->final_vel_err = vel_err;
        pl->errs_step = pl->step;
        if (in_window) {
            pl->max_pos_err = max_acc(pl->max_pos_err, pos_err);
            pl->max_vel_err = max_acc(pl->max_vel_err, vel_err);
        }
    }
}

void plant_measure(plant_t *pl)
{
    switch (pl->scn->p) {
    case 1: measure_p(pl, 1); break;
    case 2: measure_p(pl, 2); break;
    default: measure_p(pl, pl->scn->p); break;
    }
}

void plant_final_errors(const plant_t *pl, double *pos_err, double *vel_err)
{
    if (pl->errs_step == pl->step) {
        *pos_err = pl->final_pos_err;
        *vel_err = pl->final_vel_err;
        return;
    }
    errors_p(pl, pl->scn->p, pl->avg_r, pl->avg_vr, pos_err, vel_err);
}

/* The ZOH step of plant_advance() with p a constant (the loop unrolls);
 * held: the input signals too, with a^r(t_k) held (inputs = held). */
static inline __attribute__((always_inline)) void integrate_p(plant_t *pl, const int p, const int held)
{
    const scenario_t *scn = pl->scn;
    const double dt = scn->dt, h = 0.5 * dt * dt;
    for (int i = 0; i < scn->n; ++i) {
        plant_agent_t *a = &pl->agents[i];
        for (int d = 0; d < p; ++d) {
            /* exact zero-order-hold integration of x' = v, v' = u (non-agents-dynamic) */
            a->x[d] = a->x[d] + dt * a->v[d] + h * a->u[d];
            a->v[d] = a->v[d] + dt * a->u[d];
            if (held) {
                /* and of r' = v^r, v^r' = a^r (ref-dynamic) with a^r(t_k) held */
                a->r[d] = a->r[d] + dt * a->vr[d] + h * a->ar[d];
                a->vr[d] = a->vr[d] + dt * a->ar[d];
            }
        }
    }
}

/* Node m (0, 1) of two-point Gauss-Legendre quadrature on [0, 1]:
 * 1/2 -+ sqrt(3)/6 (inputs = continuous: node m of step k is at t_k + gl_node(m) dt). */
static inline double gl_node(int m)
{
    const double c = 0.5 - 0.28867513459481288225;
    return m ? 1.0 - c : c;
}

/* inputs = continuous: r' = v^r, v^r' = a^r(t) (ref-dynamic) over
 * [t_k, t_k + dt] by two-point Gauss-Legendre quadrature (plant.h). */
static void integrate_inputs_continuous(plant_t *pl)
{
    const scenario_t *scn = pl->scn;
    const double dt = scn->dt, tk = (double)pl->step * dt;
    const double s[2] = {gl_node(0) * dt, gl_node(1) * dt};
    double ar[2][SCN_MAX_AGENTS];
    for (int d = 0; d < scn->p; ++d) {
        scenario_ar_component(scn, d, tk + s[0], ar[0]);
        scenario_ar_component(scn, d, tk + s[1], ar[1]);
        for (int i = 0; i < scn->n; ++i) {
            plant_agent_t *a = &pl->agents[i];
            a->ar_node[0][d] = ar[0][i];
            a->ar_node[1][d] = ar[1][i];
            /* each node's term scaled before the sum: a^r near DBL_MAX must not
             * overflow a sum whose result is finite */
            a->r[d] = a->r[d] + dt * a->vr[d] + (0.5 * dt * (dt - s[0]) * ar[0][i] + 0.5 * dt * (dt - s[1]) * ar[1][i]);
            a->vr[d] = a->vr[d] + (0.5 * dt * ar[0][i] + 0.5 * dt * ar[1][i]);
        }
    }
}

/* max |u_i(k)| of the commands about to be applied at step k (plant.h) */
static void keep_max_abs_u(plant_t *pl)
{
    const scenario_t *scn = pl->scn;
    double m = 0.0;
    int who = 0;
    for (int i = 0; i < scn->n; ++i) {
        for (int d = 0; d < scn->p; ++d) {
            const double a = fabs(pl->agents[i].u[d]);
            if (a > m || (isnan(a) && !isnan(m))) {
                m = a;
                who = i;
            }
        }
    }
    if (pl->max_abs_u_step < 0 || m > pl->max_abs_u || (isnan(m) && !isnan(pl->max_abs_u))) {
        pl->max_abs_u = m;
        pl->max_abs_u_step = pl->step;
        pl->max_abs_u_agent = who;
    }
    if (pl->step >= pl->window_first && !isnan(pl->max_abs_u_window) && !(m <= pl->max_abs_u_window)) {
        pl->max_abs_u_window = m;
    }
}

void plant_advance(plant_t *pl)
{
    const scenario_t *scn = pl->scn;
    keep_max_abs_u(pl);
    if (scn->inputs_continuous) {
        integrate_inputs_continuous(pl);
        integrate_p(pl, scn->p, 0);
    } else {
        switch (scn->p) {
        case 1: integrate_p(pl, 1, 1); break;
        case 2: integrate_p(pl, 2, 1); break;
        default: integrate_p(pl, scn->p, 1); break;
        }
    }
    const double dt = scn->dt;
    pl->step++;
    pl->t = (double)pl->step * dt;
    /* a_i^r(t_{k+1}) of every agent; the parts of the expression that do not
     * depend on i are evaluated once per block of agents */
    double ar[SCN_MAX_AGENTS];
    for (int d = 0; d < scn->p; ++d) { /* beyond p a^r is 0 (plant_init), as scenario_ar gives it */
        scenario_ar_component(scn, d, pl->t, ar);
        for (int i = 0; i < scn->n; ++i) {
            pl->agents[i].ar[d] = ar[i];
        }
    }
}

/* Agent i's non-finite input value of kind `what` at the current step, as a
 * message: 0 and 1 a^r at the last period's first / second quadrature node
 * (inputs = continuous; both before t_k), 2 a^r(t_k), 3 r or v^r at t_k
 * overflowed.  Returns -1 with err set, or 0. */
static int input_error(const plant_t *pl, int i, int what, char *err, size_t errlen)
{
    const scenario_t *scn = pl->scn;
    const plant_agent_t *a = &pl->agents[i];
    const int line = scenario_key_line(scn, "ar");
    char where[160];
    if (what < 2) {
        if (!scn->inputs_continuous || pl->step == 0) {
            return 0;
        }
        const double tk = (double)(pl->step - 1) * scn->dt;
        for (int d = 0; d < scn->p; ++d) {
            if (!isfinite(a->ar_node[what][d])) {
                snprintf(err, errlen,
                         "%s:%d: ar: component %d is not finite at t = %.10g s (a quadrature node of step %ld's "
                         "period, inputs = continuous) for agent %d (i = %d)",
                         scn->path, line, d, tk + gl_node(what) * scn->dt, pl->step - 1, i, i + 1);
                return -1;
            }
        }
        return 0;
    }
    snprintf(where, sizeof where, "at t = %.10g s (step %ld) for agent %d (i = %d)", pl->t, pl->step, i, i + 1);
    for (int d = 0; d < scn->p; ++d) {
        if (what == 2 && !isfinite(a->ar[d])) {
            snprintf(err, errlen, "%s:%d: ar: component %d is not finite %s", scn->path, line, d, where);
            return -1;
        }
        /* a^r (at t_k and at the nodes), r0 and v^r0 are finite here: a sum of
         * finite values that is not finite has overflowed */
        if (what == 3 && (!isfinite(a->r[d]) || !isfinite(a->vr[d]))) {
            snprintf(err, errlen, "%s:%d: ar: the input %s (component %d), integrated from r0, vr0 and ar, overflows %s",
                     scn->path, line, isfinite(a->r[d]) ? "velocity v^r" : "position r", d, where);
            return -1;
        }
    }
    return 0;
}

int plant_check_inputs(const scenario_t *scn, char *err, size_t errlen)
{
    static plant_agent_t agents[SCN_MAX_AGENTS]; /* scratch */
    plant_t pl;
    plant_init(&pl, scn, agents); /* u = 0: x and v are integrated too, and not looked at */
    const int n = scn->n, p = scn->p;
    for (;;) {
        /* the usual case first: one pass without branches per value */
        int bad = 0;
        for (int i = 0; i < n; ++i) {
            const plant_agent_t *a = &agents[i];
            for (int d = 0; d < p; ++d) {
                bad |= !isfinite(a->ar[d]) | !isfinite(a->r[d]) | !isfinite(a->vr[d]) |
                       !isfinite(a->ar_node[0][d]) | !isfinite(a->ar_node[1][d]); /* 0 unless continuous */
            }
        }
        if (bad) {
            /* the first in time: every agent's first node, then second node
             * (inside the last period), then a^r(t_k), then r, v^r at t_k */
            for (int what = 0; what < 4; ++what) {
                for (int i = 0; i < n; ++i) {
                    if (input_error(&pl, i, what, err, errlen) != 0) {
                        return -1;
                    }
                }
            }
        }
        if (pl.step >= scn->steps) {
            return 0;
        }
        plant_advance(&pl);
    }
}
