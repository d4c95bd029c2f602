/*
 * plant.h - the agents' physics, input signals, sensors and error metrics.
 *
 * No LCM and no I/O: the plant process (plant_main.c), the in-process batch
 * mode and the replay generator for the target tests all use this one model.
 *
 * Physics (paper (non-agents-dynamic)): x' = v, v' = u, with u_i(k) held
 * constant over [t_k, t_k + dt) (zero-order hold), integrated exactly:
 *     x(k+1) = x(k) + dt v(k) + dt^2/2 u(k),   v(k+1) = v(k) + dt u(k).
 * Input signals (paper (ref-dynamic)): r' = v^r, v^r' = a^r, in one of two
 * models (scenario key inputs):
 *   held (default): a^r(t_k) held over the period and integrated the same
 *     exact way, so that the input signal the agents track is exactly the one
 *     their a_i^r samples describe (a reference generated digitally at the
 *     control period);
 *   continuous: a^r(t) at every instant, the scenario's expression being the
 *     signal's acceleration in continuous time; each period by two-point
 *     Gauss-Legendre quadrature (nodes t_k + dt (1/2 -+ sqrt(3)/6), inside
 *     the period, so a jump of a^r at a sample instant, as mod(t,2)'s at
 *     t = 2, 4, ..., is integrated exactly): with s_m the nodes' offsets,
 *       v^r(k+1) = v^r(k) + dt/2 (a^r(s_1) + a^r(s_2)),
 *       r(k+1) = r(k) + dt v^r(k) + dt/2 ((dt - s_1) a^r(s_1) + (dt - s_2) a^r(s_2)),
 *     v^r exact for a^r cubic within the period, r for a^r quadratic (the
 *     integrand (dt - s) a^r is then cubic; the error over a run is O(dt^4),
 *     T dt^4 / 180 for a^r = t^3); a jump inside a period costs O(dt) of
 *     it once.  The agents still sense
 *     a^r(t_k) (and r, v^r at t_k), so Algorithm 1 integrates the samples
 *     while the signal integrates the expression: README, "Finding: sampled
 *     a^r".  Costs two more evaluations of a^r per agent and step.
 */
#ifndef SIL_PLANT_H
#define SIL_PLANT_H

#include <math.h>

#include "scenario.h"

typedef struct {
    double x[SCN_MAX_DIM], v[SCN_MAX_DIM];   /* agent position m, velocity m/s */
    double r[SCN_MAX_DIM], vr[SCN_MAX_DIM];  /* input signal m, its velocity m/s */
    double ar[SCN_MAX_DIM];                  /* a_i^r(t_k), m/s^2 */
    double u[SCN_MAX_DIM];                   /* last applied command, m/s^2 */
    double w[SCN_MAX_DIM];                   /* last reported filter output */
    double ar_node[2][SCN_MAX_DIM];          /* inputs = continuous: a_i^r at the last period's
                                                two quadrature nodes, m/s^2 (else 0) */
} plant_agent_t;

/* |x| + |v| + |r| + |v^r| + |a^r| of component d of agent a: NaN or +Inf if
 * one of them is, otherwise a bound on each (plant_t.abs_sum sums it). */
static inline double plant_abs_terms(const plant_agent_t *a, int d)
{
    return ((fabs(a->x[d]) + fabs(a->v[d])) + (fabs(a->r[d]) + fabs(a->vr[d]))) + fabs(a->ar[d]);
}

typedef struct {
    const scenario_t *scn;
    long step;                 /* k */
    double t;                  /* t_k = k dt */
    plant_agent_t *agents;     /* scn->n entries, owned by the caller */
    /* error metrics over the final window [duration - error_window, duration] */
    double max_pos_err;        /* max_i ||x_i - avg r||_inf */
    double max_vel_err;        /* max_i ||v_i - avg v^r||_inf */
    double max_sum_drift;      /* max over the whole run of ||sum x_i - sum r_i||_inf */
    /* the errors of the last plant_measure() (plant_final_errors() has them) */
    double final_pos_err, final_vel_err;
    long errs_step;            /* the step final_*_err are of (-1: none yet) */
    long measured_step;        /* the step of the last plant_measure() (-1: none yet: avg r unknown) */
    double avg_r[SCN_MAX_DIM], avg_vr[SCN_MAX_DIM]; /* avg r, avg v^r at the last plant_measure() */
    int nonfinite;             /* a NaN/Inf state was seen */
    long window_first;         /* the first step k of the final window */
    /* sum over agents and d < p of plant_abs_terms() at the last
     * plant_measure(): NaN or +Inf if a value is; a bound on every value */
    double abs_sum;
    /* the commands applied (plant_advance), m/s^2: max over agents, components and
     * steps of |u_i(k)|, the first step and agent where it is reached (-1: no step
     * applied yet), and the same maximum over the steps of the final window only
     * (-1: none of its steps applied yet); a non-finite u is NaN here */
    double max_abs_u;
    long max_abs_u_step;
    int max_abs_u_agent;
    double max_abs_u_window;
} plant_t;

/* Sets up step 0 from the scenario's initial conditions. */
void plant_init(plant_t *pl, const scenario_t *scn, plant_agent_t *agents);

/* Fills agent i's sensor data of the current step (all sampled at t_k).
 * rel_pos[j] is x_i - x_{neighbors[i][j]}. */
void plant_sensors(const plant_t *pl, int i, double rel_pos[][SCN_MAX_DIM], double pos[SCN_MAX_DIM],
                   double vel[SCN_MAX_DIM], double r[SCN_MAX_DIM], double vr[SCN_MAX_DIM],
                   double ar[SCN_MAX_DIM]);

/* Updates the error metrics with the state of the current step.  The
 * errors against the average (max_i ||x_i - avg r||, max_i ||v_i - avg v^r||)
 * are computed in the final error window only, or when the state is too
 * large to bound them (then also for nonfinite); before the window every
 * one is finite when every state value is below 2^1020 in magnitude, which
 * is all nonfinite needs. */
void plant_measure(plant_t *pl);

/* The errors of the state of the last plant_measure() (the state must not
 * have advanced since: plant_advance() is always followed by it), computed
 * now if that measure did not. */
void plant_final_errors(const plant_t *pl, double *pos_err, double *vel_err);

/* Applies every agent's u (already stored in agents[i].u) over one period
 * and advances to step k+1 (evaluating a^r(t_{k+1})); keeps max_abs_u. */
void plant_advance(plant_t *pl);

/* Checks the scenario's input signals over the whole run before anything
 * starts: a_i^r(t_k) of every agent, and r_i(t_k), v_i^r(t_k) integrated from
 * it exactly as plant_advance() integrates them, at every step k = 0..steps
 * (t = 0, dt, ..., duration; the last one is the final TRUTH's state).
 * Returns 0 if every value is finite, or -1 with the first step, agent and
 * component where one is not in err:
 *   "path:line: ar: component d is not finite at t = T s (step k) for agent j (i = j+1)"
 *   "path:line: ar: the input position r (component d), integrated from r0,
 *    vr0 and ar, overflows at t = ..." (or velocity v^r)
 * (line: the key ar's).  Runs a plant with u = 0 in a static scratch state
 * (not re-entrant); it costs about what the plant's own evaluation of a^r
 * costs over the run (README.md, "Scenario files"). */
int plant_check_inputs(const scenario_t *scn, char *err, size_t errlen);

#endif /* SIL_PLANT_H */
