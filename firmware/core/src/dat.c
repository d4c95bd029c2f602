/*
 * dat.c - the two DAT algorithms of the paper, one period at a time.
 * See dat.h for the equations, the discretisation and the step protocol.
 */

/* No contraction of a * b + c into a fused multiply-add, whatever the
 * command line says: GCC's default for -std=gnu11/gnu17 (what
 * arm-none-eabi-gcc and vendor IDEs use) is -ffp-contract=fast, which fuses
 * where the optimiser happens to see a * b + c, differently in each inlined
 * copy of the same expression, so the w_i(k) dat_filter_output returns
 * would differ from the one dat_step uses, and target and host results would
 * differ.  Before any #include, so that the headers' inline functions
 * compiled into this file are covered too.  (Files of the user's that call
 * the headers' inline functions need -ffp-contract=off themselves: dat.h.) */
#if defined(__clang__)
#pragma STDC FP_CONTRACT OFF
#elif defined(__GNUC__)
#pragma GCC optimize("fp-contract=off")
#endif

#include "dat/dat.h"

#include <stddef.h>

#if defined(__GNUC__) || defined(__clang__)
#define DAT_ALWAYS_INLINE_ __attribute__((always_inline))
#define DAT_NOINLINE_ __attribute__((noinline))
/* a refused step's path: out of line, off the hot path */
#define DAT_COLD_ __attribute__((cold, noinline))
#else
#define DAT_ALWAYS_INLINE_
#define DAT_NOINLINE_
#define DAT_COLD_
#endif

/* Unroll the loops over the components (at most DAT_MAX_DIM iterations). */
#if defined(__GNUC__) && !defined(__clang__) && __GNUC__ >= 8
#define DAT_UNROLL_DIM_ _Pragma("GCC unroll 3")
#else
#define DAT_UNROLL_DIM_
#endif


static int gain_ok(dat_real_t g)
{
    return dat_is_finite(g) && dat_gt(g, dat_zero());
}

/* The period the Euler step uses: cfg.dt_fine if set, else cfg.dt (which
 * must then be a valid gain-like value, finite and > 0, as before). */
static dat_dt_t effective_dt(const dat_config_t *cfg)
{
    if (cfg->dt_fine != (dat_dt_t)0) {
        return cfg->dt_fine; /* checked by dat_dt_valid (NaN != 0, so it lands here) */
    }
    return gain_ok(cfg->dt) ? dat_dt_from_real(cfg->dt) : (dat_dt_t)0;
}

dat_err_t dat_config_validate(const dat_config_t *cfg)
{
    if (cfg == NULL) {
        return DAT_ERR_NULL;
    }
    if (cfg->algorithm != DAT_ALG1_VEL_FREE && cfg->algorithm != DAT_ALG2_INI_FREE) {
        return DAT_ERR_ALGORITHM;
    }
    if (cfg->dim < 1 || cfg->dim > DAT_MAX_DIM) {
        return DAT_ERR_DIM;
    }
    if (cfg->num_neighbors < 1 || cfg->num_neighbors > DAT_MAX_NEIGHBORS) {
        return DAT_ERR_NEIGHBORS;
    }
    if (!gain_ok(cfg->alpha) || !gain_ok(cfg->beta) || !gain_ok(cfg->gamma)) {
        return DAT_ERR_GAIN;
    }
    if (cfg->algorithm == DAT_ALG2_INI_FREE && !gain_ok(cfg->kappa)) {
        return DAT_ERR_GAIN;
    }
    if (!dat_dt_valid(effective_dt(cfg))) {
        return DAT_ERR_DT;
    }
    if (!dat_is_finite(cfg->boundary_eps) || dat_gt(dat_zero(), cfg->boundary_eps)) {
        return DAT_ERR_EPS;
    }
    if (dat_gt(cfg->boundary_eps, dat_zero())) {
        /* 1/eps must be representable: a subnormal eps gives +Inf, and then
         * sat(0 * Inf) = NaN in the step */
        dat_satcount_t unused = 0;
        if (!dat_is_finite(dat_recip(cfg->boundary_eps, &unused))) {
            return DAT_ERR_EPS;
        }
    }
    for (unsigned k = 0; k < cfg->dim; ++k) {
        if (!dat_is_finite(cfg->upsilon0[k])) {
            return DAT_ERR_INIT;
        }
    }
    return DAT_OK;
}

void dat_reset(dat_agent_t *agent)
{
    if (agent == NULL) {
        return;
    }
    for (unsigned k = 0; k < DAT_MAX_DIM; ++k) {
        agent->upsilon[k] = (k < agent->cfg.dim) ? agent->cfg.upsilon0[k] : dat_zero();
    }
    agent->step = 0;
    agent->saturations = 0;
    agent->keep_valid = 0;
}

dat_err_t dat_init(dat_agent_t *agent, const dat_config_t *cfg)
{
    if (agent == NULL) {
        return DAT_ERR_NULL;
    }
    dat_err_t err = dat_config_validate(cfg);
    if (err != DAT_OK) {
        return err;
    }
    agent->cfg = *cfg;
    agent->dt = effective_dt(cfg);
    agent->keep_sensors = NULL;
    agent->keep_step = 0;
    dat_reset(agent);
    agent->inv_eps = dat_zero();
    if (dat_gt(cfg->boundary_eps, dat_zero())) {
        /* after dat_reset, so a fixed-point saturation of 1/eps stays counted */
        agent->inv_eps = dat_recip(cfg->boundary_eps, &agent->saturations);
    }
    return DAT_OK;
}

/* ------------------------------------------------------------ the step
 *
 * Cost notes (Cortex-M, issue 4; docs/fixed-point.md has the figures):
 *  - every input is read once; its finiteness is accumulated branch-free
 *    (dat_finacc, dat_scalar.h) on the value the computation loads anyway and
 *    tested once per phase;
 *  - phase 1's results (y, alpha y, w) are kept in the agent for phase 2
 *    (dat_filter_output_keep), which then neither recomputes nor re-checks
 *    them; dat_step without a kept phase 1 runs it itself;
 *  - the sum of exact signs is an int (exact, like the sum of +-1 it replaces);
 *  - ups_i(k+1) is written in place, the old value saved for the rare undo;
 *  - the loops over the <= DAT_MAX_DIM components are unrolled (the sgn
 *    version of Algorithm 1's phase 2 and phase 1 only: code size matters
 *    on the Cortex-M3).
 * The operations and their order are those of the equations in dat.h,
 * unchanged: the results are bit-identical to the straightforward
 * implementation in all three arithmetics (checked on 20000 steps of case 1). */

static inline void zero_vec(dat_real_t *v)
{
    for (unsigned k = 0; k < DAT_MAX_DIM; ++k) {
        v[k] = dat_zero();
    }
}

static inline void put_vec(dat_real_t *restrict dst, const dat_real_t *restrict src, unsigned dim)
{
    for (unsigned k = 0; k < DAT_MAX_DIM; ++k) {
        dst[k] = (k < dim) ? src[k] : dat_zero();
    }
}

/* dat_init guarantees 1 <= dim <= DAT_MAX_DIM; the clamp makes the bound
 * visible to the compiler (for the unrolling) and keeps even a corrupted
 * agent in bounds. */
static inline unsigned dim_of(const dat_config_t *cfg)
{
    return cfg->dim < DAT_MAX_DIM ? cfg->dim : DAT_MAX_DIM;
}

static inline unsigned nn_of(const dat_config_t *cfg)
{
    return cfg->num_neighbors < DAT_MAX_NEIGHBORS ? cfg->num_neighbors : DAT_MAX_NEIGHBORS;
}

/* Phase 1, component k: y = sum_j (x_i - x_j), alpha y and
 * w_i = ups_i - alpha y ((vel-free-fil) / (ini-free-fil)). */
static inline DAT_ALWAYS_INLINE_ dat_finacc_t
phase1_component(const dat_agent_t *restrict agent, const dat_sensors_t *restrict s,
                 dat_real_t *restrict y, dat_real_t *restrict ay, dat_real_t *restrict w,
                 dat_satcount_t *restrict sat, dat_finacc_t acc, unsigned k, unsigned nn)
{
    /* y = sum_j (x_i - x_j) and alpha y from the relative positions in their
     * own format (Q11.20 in fixed point).  alpha y: in fixed point each
     * edge's alpha (x_i - x_j) is rounded to dat_real_t on its own,
     * antisymmetrically, so that sum_i alpha y_i = 0 exactly (the sum
     * property of Algorithm 1, sum_i u_i = sum_i a_i^r); y, which enters only
     * the filter input, is the sum rounded once.  In float/double both are
     * the plain sum and alpha times it (dat_scalar.h). */
    dat_relpos_t sum = dat_zero();
    dat_real_t ay_acc = dat_zero();
    for (unsigned j = 0; j < nn; ++j) {
        const dat_relpos_t r = s->rel_pos[j][k];
        acc = dat_finacc(acc, r);
        sum = dat_relpos_add(sum, r, sat);
        ay_acc = dat_gain_edge_acc(ay_acc, agent->cfg.alpha, r, sat);
    }
    const dat_real_t alpha_y = dat_gain_edge_end(ay_acc, agent->cfg.alpha, sat);
    y[k] = dat_relpos_to_real(sum, sat);
    ay[k] = alpha_y;
    w[k] = dat_sub(agent->upsilon[k], alpha_y, sat);
    return dat_finacc(acc, s->ar[k]);
}

/* Phase 1 for every component; accumulates the finiteness of every sensor
 * input the algorithm reads (also those only phase 2 reads: a_i^r, and pos,
 * vel, r, v^r for Algorithm 2). */
static inline DAT_ALWAYS_INLINE_ dat_finacc_t
phase1(const dat_agent_t *restrict agent, const dat_sensors_t *restrict s, dat_real_t *restrict y,
       dat_real_t *restrict ay, dat_real_t *restrict w, dat_satcount_t *restrict sat,
       const int unroll)
{
    const unsigned dim = dim_of(&agent->cfg);
    const unsigned nn = nn_of(&agent->cfg);
    dat_finacc_t acc = DAT_FINACC_INIT;
    if (unroll) {
        DAT_UNROLL_DIM_
        for (unsigned k = 0; k < dim; ++k) {
            acc = phase1_component(agent, s, y, ay, w, sat, acc, k, nn);
        }
    } else {
        for (unsigned k = 0; k < dim; ++k) {
            acc = phase1_component(agent, s, y, ay, w, sat, acc, k, nn);
        }
    }
    if (agent->cfg.algorithm == DAT_ALG2_INI_FREE) {
        for (unsigned k = 0; k < dim; ++k) {
            acc = dat_finacc(acc, s->pos[k]);
            acc = dat_finacc(acc, s->vel[k]);
            acc = dat_finacc(acc, s->r[k]);
            acc = dat_finacc(acc, s->vr[k]);
        }
    }
    return acc;
}

dat_err_t dat_filter_output(const dat_agent_t *agent, const dat_sensors_t *sensors,
                            dat_real_t w_out[DAT_MAX_DIM])
{
    if (agent == NULL || sensors == NULL || w_out == NULL) {
        return DAT_ERR_NULL;
    }
    dat_satcount_t sat = 0; /* pure: phase 1's events are counted by dat_step */
    dat_real_t y[DAT_MAX_DIM], ay[DAT_MAX_DIM], w[DAT_MAX_DIM];
    if (!dat_finacc_ok(phase1(agent, sensors, y, ay, w, &sat, 0))) {
        return DAT_ERR_NONFINITE;
    }
    put_vec(w_out, w, agent->cfg.dim);
    return DAT_OK;
}

/* Phase 1 into the agent's kept values (dat_step calls this too, when
 * phase 1 of its step was not kept). */
dat_err_t dat_filter_output_keep(dat_agent_t *agent, const dat_sensors_t *sensors,
                                 dat_real_t w_out[DAT_MAX_DIM])
{
    if (agent == NULL || sensors == NULL || w_out == NULL) {
        return DAT_ERR_NULL;
    }
    agent->keep_valid = 0;
    dat_satcount_t sat = 0;
    if (!dat_finacc_ok(
            phase1(agent, sensors, agent->keep_y, agent->keep_ay, agent->keep_w, &sat, 1))) {
        return DAT_ERR_NONFINITE;
    }
    agent->keep_sat = sat;
    agent->keep_step = agent->step;
    agent->keep_sensors = sensors;
    agent->keep_valid = 1;
    put_vec(w_out, agent->keep_w, agent->cfg.dim);
    return DAT_OK;
}

/* Phase 2 of Algorithm 1, component k: u_i(k) into u[k], ups_i(k+1) into
 * agent->upsilon[k] (the old value into old[k], for the caller's undo when
 * the returned accumulator says that a neighbour's w_j, or u_i(k) itself in
 * float/double, was not finite). */
static inline DAT_ALWAYS_INLINE_ dat_finacc_t
alg1_component(dat_agent_t *restrict agent, const dat_sensors_t *restrict s,
               const dat_neighbor_w_t *restrict nw, dat_real_t *restrict u,
               dat_real_t *restrict old, dat_satcount_t *restrict sat, dat_finacc_t acc,
               unsigned k, unsigned nn, const int layer)
{
    const dat_config_t *restrict cfg = &agent->cfg;
    /* Edge terms with the neighbours' w_j of the same step: each (w_i - w_j)
     * is the exact negative of the neighbour's (w_j - w_i). */
    const dat_real_t wk = agent->keep_w[k];
    dat_real_t dw_sum = dat_zero(); /* sum_j (w_i - w_j) */
    dat_real_t gamma_sgn;           /* gamma sum_j sgn(w_i - w_j) */
    if (layer) {
        dat_real_t sat_sum = dat_zero(); /* sum_j sat((w_i - w_j) / eps) */
        for (unsigned j = 0; j < nn; ++j) {
            const dat_real_t wj = (*nw)[j][k];
            acc = dat_finacc(acc, wj);
            const dat_real_t dw = dat_sub(wk, wj, sat);
            dw_sum = dat_add(dw_sum, dw, sat);
            sat_sum = dat_add(sat_sum, dat_sat_unit(dw, agent->inv_eps, sat), sat);
        }
        gamma_sgn = dat_mul(cfg->gamma, sat_sum, sat);
    } else {
        int sgn_count = 0; /* sum of exact signs: an exact small integer */
        for (unsigned j = 0; j < nn; ++j) {
            const dat_real_t wj = (*nw)[j][k];
            acc = dat_finacc(acc, wj);
            const dat_real_t dw = dat_sub(wk, wj, sat);
            dw_sum = dat_add(dw_sum, dw, sat);
            if (dat_gt(dw, dat_zero())) {
                ++sgn_count;
            } else if (dat_gt(dat_zero(), dw)) {
                --sgn_count;
            }
        }
        gamma_sgn = dat_mul_int(cfg->gamma, sgn_count, sat);
    }
    const dat_real_t beta_dw = dat_mul(cfg->beta, dw_sum, sat);
    const dat_real_t ar = s->ar[k];
    /* (vel-free-control): u_i = -alpha y + beta sum(w_i-w_j)
     *                         + gamma sum sgn(w_i-w_j) + a_i^r */
    u[k] = dat_add(dat_add(dat_sub(beta_dw, agent->keep_ay[k], sat), gamma_sgn, sat), ar, sat);
    acc = dat_finacc_result(acc, u[k]);
    /* (vel-free-fil-in): d/dt ups_i = y - beta sum(w_i-w_j)
     *                                - gamma sum sgn(w_i-w_j) - a_i^r */
    const dat_real_t upsilon_dot =
        dat_sub(dat_sub(dat_sub(agent->keep_y[k], beta_dw, sat), gamma_sgn, sat), ar, sat);
    /* Forward Euler over one period: ups_i(k+1) = ups_i(k) + dt * d/dt ups_i(k). */
    const dat_real_t ups = agent->upsilon[k];
    old[k] = ups;
    agent->upsilon[k] = dat_add(ups, dat_mul_dt(agent->dt, upsilon_dot, sat), sat);
    return acc;
}

/* Phase 2 of Algorithm 1 for every component. */
static inline DAT_ALWAYS_INLINE_ dat_finacc_t alg1_phase2(dat_agent_t *restrict agent,
                                                          const dat_sensors_t *restrict s,
                                                          const dat_neighbor_w_t *restrict nw,
                                                          dat_real_t *restrict u,
                                                          dat_real_t *restrict old,
                                                          dat_satcount_t *restrict sat)
{
    const unsigned dim = dim_of(&agent->cfg);
    const unsigned nn = nn_of(&agent->cfg);
    dat_finacc_t acc = DAT_FINACC_INIT;
    if (dat_gt(agent->inv_eps, dat_zero())) {
        for (unsigned k = 0; k < dim; ++k) {
            acc = alg1_component(agent, s, nw, u, old, sat, acc, k, nn, 1);
        }
    } else {
        DAT_UNROLL_DIM_
        for (unsigned k = 0; k < dim; ++k) {
            acc = alg1_component(agent, s, nw, u, old, sat, acc, k, nn, 0);
        }
    }
    return acc;
}

/* Phase 2 of Algorithm 2 (every input already checked by phase 1); the old
 * ups_i(k) into old[k], for the caller's undo when the returned accumulator
 * says that u_i(k) is not finite. */
static dat_finacc_t alg2_phase2(dat_agent_t *restrict agent, const dat_sensors_t *restrict s,
                                dat_real_t *restrict u, dat_real_t *restrict old, dat_satcount_t *restrict sat)
{
    dat_finacc_t uacc = DAT_FINACC_INIT;
    const dat_config_t *restrict cfg = &agent->cfg;
    const int layer = dat_gt(agent->inv_eps, dat_zero());
    const unsigned dim = dim_of(cfg);
    for (unsigned k = 0; k < dim; ++k) {
        const dat_real_t w = agent->keep_w[k];
        const dat_real_t beta_w = dat_mul(cfg->beta, w, sat);
        const dat_real_t gamma_sgn = layer
            ? dat_mul(cfg->gamma, dat_sat_unit(w, agent->inv_eps, sat), sat)
            : dat_mul_int(cfg->gamma, dat_sgn_int(w), sat);
        const dat_real_t kappa_r = dat_mul(cfg->kappa, s->r[k], sat);
        const dat_real_t kappa_vr = dat_mul(cfg->kappa, s->vr[k], sat);
        const dat_real_t kappa_ex = dat_mul(cfg->kappa, dat_sub(s->pos[k], s->r[k], sat), sat);
        const dat_real_t kappa_ev = dat_mul(cfg->kappa, dat_sub(s->vel[k], s->vr[k], sat), sat);
        /* (ini-free-control): u_i = -kappa (x_i-r_i) - kappa (v_i-v_i^r)
         *                   - alpha y + beta w_i + gamma sgn(w_i) + a_i^r */
        dat_real_t uk = dat_neg(dat_add(kappa_ex, kappa_ev, sat));
        uk = dat_sub(uk, agent->keep_ay[k], sat);
        uk = dat_add(uk, beta_w, sat);
        uk = dat_add(uk, gamma_sgn, sat);
        u[k] = dat_add(uk, s->ar[k], sat);
        uacc = dat_finacc_result(uacc, u[k]);
        /* (ini-free-fil-in): d/dt ups_i = y - beta w_i - gamma sgn(w_i)
         *                    - kappa r_i - kappa v_i^r - a_i^r */
        dat_real_t upsilon_dot = dat_sub(agent->keep_y[k], beta_w, sat);
        upsilon_dot = dat_sub(upsilon_dot, gamma_sgn, sat);
        upsilon_dot = dat_sub(upsilon_dot, kappa_r, sat);
        upsilon_dot = dat_sub(upsilon_dot, kappa_vr, sat);
        upsilon_dot = dat_sub(upsilon_dot, s->ar[k], sat);
        if (DAT_CHECKS_RESULTS) { /* fixed point: old is NULL (nothing to undo) */
            old[k] = agent->upsilon[k];
        }
        agent->upsilon[k] =
            dat_add(agent->upsilon[k], dat_mul_dt(agent->dt, upsilon_dot, sat), sat);
    }
    return uacc;
}

/* Are the neighbours' w_j (k < p) all finite?  (The slow path of a refused
 * phase 2: which error.  Fixed point checks no result, so there a refusal is
 * always a non-finite w_j.) */
DAT_COLD_ static int w_finite(const dat_agent_t *agent, const dat_neighbor_w_t *nw)
{
    if (!DAT_CHECKS_RESULTS) {
        return 0;
    }
    dat_finacc_t acc = DAT_FINACC_INIT;
    for (unsigned j = 0; j < nn_of(&agent->cfg); ++j) {
        for (unsigned k = 0; k < dim_of(&agent->cfg); ++k) {
            acc = dat_finacc(acc, (*nw)[j][k]);
        }
    }
    return dat_finacc_ok(acc);
}

/* A refused phase 2: ups_i(k) back from old (the state is left untouched),
 * u zeroed; returns err. */
DAT_COLD_ static dat_err_t step_refused(dat_agent_t *agent, const dat_real_t *old, dat_real_t *u_out,
                                        dat_err_t err)
{
    for (unsigned k = 0; k < dim_of(&agent->cfg); ++k) {
        agent->upsilon[k] = old[k];
    }
    zero_vec(u_out);
    return err;
}

dat_err_t dat_step(dat_agent_t *agent, const dat_sensors_t *sensors,
                   const dat_neighbor_w_t *neighbor_w, dat_real_t u_out[DAT_MAX_DIM],
                   dat_real_t w_out[DAT_MAX_DIM])
{
    if (agent == NULL) {
        return DAT_ERR_NULL;
    }
    /* Phase 1 of this step: kept by dat_filter_output_keep (its checks and
     * results stand), or run below.  Used up by this call whatever it gives,
     * a refused argument included: a dat_step that fails must not leave
     * phase 1 kept, or a later dat_step with the same sensors pointer would
     * take the old y, alpha y and w_i(k) without re-reading (or re-checking)
     * *sensors. */
    const int kept = agent->keep_valid && agent->keep_step == agent->step && agent->keep_sensors == sensors;
    agent->keep_valid = 0;
    if (sensors == NULL || u_out == NULL) {
        return DAT_ERR_NULL;
    }
    const int alg1 = agent->cfg.algorithm == DAT_ALG1_VEL_FREE;
    if (alg1 && neighbor_w == NULL) {
        zero_vec(u_out);
        return DAT_ERR_NULL;
    }
    if (!kept) {
        dat_real_t w_scratch[DAT_MAX_DIM];
        const dat_err_t e1 = dat_filter_output_keep(agent, sensors, w_scratch);
        if (e1 != DAT_OK) {
            zero_vec(u_out);
            return e1;
        }
        agent->keep_valid = 0; /* set by dat_filter_output_keep; used up here */
    }
    const unsigned dim = dim_of(&agent->cfg);
    dat_satcount_t sat = agent->keep_sat;
    /* Refused: a neighbour's w_j not finite, or (float/double) u_i(k) itself,
     * which with finite inputs is not finite only when the state has outgrown
     * the type (an unstable loop; fixed point clamps and counts: no code) */
    if (alg1) {
        dat_real_t old[DAT_MAX_DIM];
        if (!dat_finacc_ok(alg1_phase2(agent, sensors, neighbor_w, u_out, old, &sat))) {
            return step_refused(agent, old, u_out, w_finite(agent, neighbor_w) ? DAT_ERR_OVERFLOW : DAT_ERR_NONFINITE);
        }
    } else {
#if DAT_CHECKS_RESULTS
        dat_real_t old[DAT_MAX_DIM];
        if (!dat_finacc_ok(alg2_phase2(agent, sensors, u_out, old, &sat))) {
            return step_refused(agent, old, u_out, DAT_ERR_OVERFLOW);
        }
#else
        (void)alg2_phase2(agent, sensors, u_out, NULL, &sat); /* cannot fail: keeps no old */
#endif
    }
    for (unsigned k = 0; k < DAT_MAX_DIM; ++k) { /* constant bound: no memset call */
        if (k >= dim) {
            u_out[k] = dat_zero();
        }
    }
    if (w_out != NULL) {
        put_vec(w_out, agent->keep_w, dim);
    }
#if defined(DAT_ARITH_FIXED)
    /* the step's own saturation events (rare: values beyond Q16.15); the
     * count sticks at its maximum.  The float/double arithmetic never
     * saturates (their only count is the port's conversion of a finite double
     * beyond +-FLT_MAX, dat_scalar.h), so there is nothing to add: no code on
     * the M4F, whose step is within a few instructions of its budget */
    if (sat != 0u) {
        dat_add_saturations(agent, sat);
    }
#else
    (void)sat;
#endif
    agent->step++;
    return DAT_OK;
}

const char *dat_strerror(dat_err_t err)
{
    switch (err) {
    case DAT_OK: return "ok";
    case DAT_ERR_NULL: return "null pointer";
    case DAT_ERR_ALGORITHM: return "algorithm must be 1 or 2";
    case DAT_ERR_DIM: return "dimension p out of range";
    case DAT_ERR_NEIGHBORS: return "neighbour count out of range";
    case DAT_ERR_GAIN: return "gains must be finite and > 0";
    case DAT_ERR_DT: return "dt must be finite and > 0";
    case DAT_ERR_EPS: return "boundary_eps must be finite and >= 0, and 1/boundary_eps finite";
    case DAT_ERR_INIT: return "upsilon0 must be finite";
    case DAT_ERR_NONFINITE: return "non-finite step input";
    case DAT_ERR_OVERFLOW: return "a result of the step is not finite (the state outgrew the arithmetic: an unstable loop?)";
    }
    return "unknown error";
}
