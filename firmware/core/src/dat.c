/*
 * dat.c - the two DAT algorithms of the paper, one period at a time.
 * See dat.h for the equations, the discretisation and the step protocol.
 */
#include "dat/dat.h"

#include <stddef.h>

static int gain_ok(dat_real_t g)
{
    return dat_is_finite(g) && dat_gt(g, dat_zero());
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
    if (!gain_ok(cfg->dt)) {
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
    dat_reset(agent);
    agent->inv_eps = dat_zero();
    if (dat_gt(cfg->boundary_eps, dat_zero())) {
        /* after dat_reset, so a fixed-point saturation of 1/eps stays counted */
        agent->inv_eps = dat_recip(cfg->boundary_eps, &agent->saturations);
    }
    return DAT_OK;
}

/* sgn(s), or sat(s/eps) when the boundary layer is on. */
static dat_real_t switching(const dat_agent_t *agent, dat_real_t s, dat_satcount_t *sat)
{
    if (dat_gt(agent->inv_eps, dat_zero())) {
        return dat_sat_unit(s, agent->inv_eps, sat);
    }
    return dat_sgn(s);
}

static int sensors_finite(const dat_config_t *cfg, const dat_sensors_t *s,
                          const dat_neighbor_w_t *nw)
{
    for (unsigned k = 0; k < cfg->dim; ++k) {
        for (unsigned j = 0; j < cfg->num_neighbors; ++j) {
            if (!dat_is_finite(s->rel_pos[j][k])) {
                return 0;
            }
            if (nw != NULL && !dat_is_finite((*nw)[j][k])) {
                return 0;
            }
        }
        if (!dat_is_finite(s->ar[k])) {
            return 0;
        }
        if (cfg->algorithm == DAT_ALG2_INI_FREE &&
            (!dat_is_finite(s->pos[k]) || !dat_is_finite(s->vel[k]) ||
             !dat_is_finite(s->r[k]) || !dat_is_finite(s->vr[k]))) {
            return 0;
        }
    }
    return 1;
}

/* sum_j (x_i - x_j), component k. */
static dat_real_t relpos_sum(const dat_agent_t *agent, const dat_sensors_t *s, unsigned k,
                             dat_satcount_t *sat)
{
    dat_real_t y = dat_zero();
    for (unsigned j = 0; j < agent->cfg.num_neighbors; ++j) {
        y = dat_add(y, s->rel_pos[j][k], sat);
    }
    return y;
}

dat_err_t dat_filter_output(const dat_agent_t *agent, const dat_sensors_t *sensors,
                            dat_real_t w_out[DAT_MAX_DIM])
{
    if (agent == NULL || sensors == NULL || w_out == NULL) {
        return DAT_ERR_NULL;
    }
    if (!sensors_finite(&agent->cfg, sensors, NULL)) {
        return DAT_ERR_NONFINITE;
    }
    dat_satcount_t sat = 0;
    for (unsigned k = 0; k < DAT_MAX_DIM; ++k) {
        w_out[k] = dat_zero();
    }
    for (unsigned k = 0; k < agent->cfg.dim; ++k) {
        dat_real_t y = relpos_sum(agent, sensors, k, &sat);
        /* (vel-free-fil) / (ini-free-fil): w_i = ups_i - alpha sum_j (x_i - x_j) */
        w_out[k] = dat_sub(agent->upsilon[k], dat_mul(agent->cfg.alpha, y, &sat), &sat);
    }
    return DAT_OK;
}

dat_err_t dat_step(dat_agent_t *agent, const dat_sensors_t *sensors,
                   const dat_neighbor_w_t *neighbor_w, dat_real_t u_out[DAT_MAX_DIM],
                   dat_real_t w_out[DAT_MAX_DIM])
{
    if (agent == NULL || sensors == NULL || u_out == NULL) {
        return DAT_ERR_NULL;
    }
    for (unsigned k = 0; k < DAT_MAX_DIM; ++k) {
        u_out[k] = dat_zero();
    }
    const dat_config_t *cfg = &agent->cfg;
    if (cfg->algorithm == DAT_ALG1_VEL_FREE && neighbor_w == NULL) {
        return DAT_ERR_NULL;
    }
    if (!sensors_finite(cfg, sensors, cfg->algorithm == DAT_ALG1_VEL_FREE ? neighbor_w : NULL)) {
        return DAT_ERR_NONFINITE;
    }

    dat_satcount_t sat = 0;
    dat_real_t next_upsilon[DAT_MAX_DIM];
    dat_real_t w_now[DAT_MAX_DIM];
    for (unsigned k = 0; k < DAT_MAX_DIM; ++k) {
        next_upsilon[k] = agent->upsilon[k];
        w_now[k] = dat_zero();
    }

    for (unsigned k = 0; k < cfg->dim; ++k) {
        const dat_real_t y = relpos_sum(agent, sensors, k, &sat);     /* sum_j (x_i - x_j) */
        const dat_real_t alpha_y = dat_mul(cfg->alpha, y, &sat);
        const dat_real_t w = dat_sub(agent->upsilon[k], alpha_y, &sat); /* (*-fil) */
        dat_real_t u;
        dat_real_t upsilon_dot;
        w_now[k] = w;

        if (cfg->algorithm == DAT_ALG1_VEL_FREE) {
            /* Edge terms with the neighbours' w_j of the same step: each
             * (w_i - w_j) is the exact negative of the neighbour's (w_j - w_i). */
            dat_real_t dw_sum = dat_zero();  /* sum_j (w_i - w_j) */
            dat_real_t sgn_sum = dat_zero(); /* sum_j sgn(w_i - w_j) */
            for (unsigned j = 0; j < cfg->num_neighbors; ++j) {
                const dat_real_t dw = dat_sub(w, (*neighbor_w)[j][k], &sat);
                dw_sum = dat_add(dw_sum, dw, &sat);
                sgn_sum = dat_add(sgn_sum, switching(agent, dw, &sat), &sat);
            }
            const dat_real_t beta_dw = dat_mul(cfg->beta, dw_sum, &sat);
            const dat_real_t gamma_sgn = dat_mul(cfg->gamma, sgn_sum, &sat);
            /* (vel-free-control): u_i = -alpha y + beta sum(w_i-w_j)
             *                         + gamma sum sgn(w_i-w_j) + a_i^r */
            u = dat_add(dat_add(dat_sub(beta_dw, alpha_y, &sat), gamma_sgn, &sat),
                        sensors->ar[k], &sat);
            /* (vel-free-fil-in): d/dt ups_i = y - beta sum(w_i-w_j)
             *                                - gamma sum sgn(w_i-w_j) - a_i^r */
            upsilon_dot = dat_sub(dat_sub(dat_sub(y, beta_dw, &sat), gamma_sgn, &sat),
                                  sensors->ar[k], &sat);
        } else {
            const dat_real_t beta_w = dat_mul(cfg->beta, w, &sat);
            const dat_real_t gamma_sgn = dat_mul(cfg->gamma, switching(agent, w, &sat), &sat);
            const dat_real_t kappa_r = dat_mul(cfg->kappa, sensors->r[k], &sat);
            const dat_real_t kappa_vr = dat_mul(cfg->kappa, sensors->vr[k], &sat);
            const dat_real_t kappa_ex =
                dat_mul(cfg->kappa, dat_sub(sensors->pos[k], sensors->r[k], &sat), &sat);
            const dat_real_t kappa_ev =
                dat_mul(cfg->kappa, dat_sub(sensors->vel[k], sensors->vr[k], &sat), &sat);
            /* (ini-free-control): u_i = -kappa (x_i-r_i) - kappa (v_i-v_i^r)
             *                   - alpha y + beta w_i + gamma sgn(w_i) + a_i^r */
            u = dat_neg(dat_add(kappa_ex, kappa_ev, &sat));
            u = dat_sub(u, alpha_y, &sat);
            u = dat_add(u, beta_w, &sat);
            u = dat_add(u, gamma_sgn, &sat);
            u = dat_add(u, sensors->ar[k], &sat);
            /* (ini-free-fil-in): d/dt ups_i = y - beta w_i - gamma sgn(w_i)
             *                    - kappa r_i - kappa v_i^r - a_i^r */
            upsilon_dot = dat_sub(y, beta_w, &sat);
            upsilon_dot = dat_sub(upsilon_dot, gamma_sgn, &sat);
            upsilon_dot = dat_sub(upsilon_dot, kappa_r, &sat);
            upsilon_dot = dat_sub(upsilon_dot, kappa_vr, &sat);
            upsilon_dot = dat_sub(upsilon_dot, sensors->ar[k], &sat);
        }
        u_out[k] = u;
        /* Forward Euler over one period: ups_i(k+1) = ups_i(k) + dt * d/dt ups_i(k). */
        next_upsilon[k] = dat_add(agent->upsilon[k], dat_mul(cfg->dt, upsilon_dot, &sat), &sat);
    }

    for (unsigned k = 0; k < DAT_MAX_DIM; ++k) {
        agent->upsilon[k] = next_upsilon[k];
        if (w_out != NULL) {
            w_out[k] = w_now[k];
        }
    }
    agent->saturations += sat;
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
    case DAT_ERR_EPS: return "boundary_eps must be finite and >= 0";
    case DAT_ERR_INIT: return "upsilon0 must be finite";
    case DAT_ERR_NONFINITE: return "non-finite step input";
    }
    return "unknown error";
}
