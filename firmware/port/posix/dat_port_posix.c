/* dat_port_posix.c - see dat_port_posix.h */
#include "dat_port_posix.h"

#include <math.h>
#include <stdio.h>
#include <string.h>

#if defined(DAT_ARITH_FIXED)
#define DAT_ARITH_FIXED_DT_NOTE " (Q0.31: below 1 s, at least 2^-31 s)"
#else
#define DAT_ARITH_FIXED_DT_NOTE ""
#endif

const char *const dat_reject_names[DAT_REJ_COUNT] = {
    "decode", "run", "agent", "neighbor", "dim", "step", "nonfinite",
};

static int finite3(const double v[3])
{
    return isfinite(v[0]) && isfinite(v[1]) && isfinite(v[2]);
}

int dat_port_sensors_from_msg_sat(const dat_port_ident_t *id, const dat_sensor_t *msg,
                                  dat_sensors_t *out, dat_satcount_t *sat, dat_reject_t *why)
{
    if (msg->run != id->run) {
        *why = DAT_REJ_RUN;
        return -1;
    }
    if (msg->agent != id->id) {
        *why = DAT_REJ_AGENT;
        return -1;
    }
    if (msg->dim != id->dim) {
        *why = DAT_REJ_DIM;
        return -1;
    }
    if (msg->num_neighbors != id->num_neighbors) {
        *why = DAT_REJ_NEIGHBOR;
        return -1;
    }
    for (int j = 0; j < id->num_neighbors; ++j) {
        if (msg->neighbor[j] != id->neighbor[j]) {
            *why = DAT_REJ_NEIGHBOR;
            return -1;
        }
        if (!finite3(msg->rel_pos[j])) {
            *why = DAT_REJ_NONFINITE;
            return -1;
        }
    }
    if (!finite3(msg->pos) || !finite3(msg->vel) || !finite3(msg->r) || !finite3(msg->vr) ||
        !finite3(msg->ar) || !isfinite(msg->t)) {
        *why = DAT_REJ_NONFINITE;
        return -1;
    }
    /* finite, but possibly beyond the core's format (fixed point: |x_i - x_j|
     * >= 2048 m in Q11.20, |v| >= 65536 in Q16.15): clamped, counted in *sat */
    memset(out, 0, sizeof *out);
    for (int k = 0; k < id->dim; ++k) {
        for (int j = 0; j < id->num_neighbors; ++j) {
            out->rel_pos[j][k] = dat_relpos_from_double_sat(msg->rel_pos[j][k], sat);
        }
        if (id->algorithm == DAT_ALG2_INI_FREE) { /* ini-free-fil-in, ini-free-control */
            out->pos[k] = dat_from_double_sat(msg->pos[k], sat);
            out->vel[k] = dat_from_double_sat(msg->vel[k], sat);
            out->r[k] = dat_from_double_sat(msg->r[k], sat);
            out->vr[k] = dat_from_double_sat(msg->vr[k], sat);
        }
        out->ar[k] = dat_from_double_sat(msg->ar[k], sat);
    }
    return 0;
}

int dat_port_w_from_msg_sat(const dat_port_ident_t *id, const dat_filter_t *msg,
                            dat_real_t w[DAT_MAX_DIM], dat_satcount_t *sat, dat_reject_t *why)
{
    if (msg->run != id->run) {
        *why = DAT_REJ_RUN;
        return -1;
    }
    if (msg->agent < 0 || msg->agent >= id->n) {
        *why = DAT_REJ_AGENT;
        return -1;
    }
    int slot = -1;
    for (int j = 0; j < id->num_neighbors; ++j) {
        if (id->neighbor[j] == msg->agent) {
            slot = j;
        }
    }
    if (slot < 0) {
        *why = DAT_REJ_NEIGHBOR;
        return -1;
    }
    if (msg->dim != id->dim) {
        *why = DAT_REJ_DIM;
        return -1;
    }
    if (!finite3(msg->w)) {
        *why = DAT_REJ_NONFINITE;
        return -1;
    }
    for (int k = 0; k < DAT_MAX_DIM; ++k) {
        w[k] = k < id->dim ? dat_from_double_sat(msg->w[k], sat) : dat_zero();
    }
    return slot;
}

void dat_port_filter_to_msg(const dat_port_ident_t *id, int64_t step, const dat_real_t w[DAT_MAX_DIM],
                            dat_filter_t *msg)
{
    memset(msg, 0, sizeof *msg);
    msg->run = id->run;
    msg->step = step;
    msg->agent = id->id;
    msg->dim = (int8_t)id->dim;
    for (int k = 0; k < id->dim && k < 3; ++k) {
        msg->w[k] = dat_to_double(w[k]);
    }
}

void dat_port_command_to_msg(const dat_port_ident_t *id, int64_t step, const dat_real_t u[DAT_MAX_DIM],
                             const dat_real_t w[DAT_MAX_DIM], dat_command_t *msg)
{
    memset(msg, 0, sizeof *msg);
    msg->run = id->run;
    msg->step = step;
    msg->agent = id->id;
    msg->dim = (int8_t)id->dim;
    for (int k = 0; k < id->dim && k < 3; ++k) {
        msg->u[k] = dat_to_double(u[k]);
        msg->w[k] = dat_to_double(w[k]);
    }
}

/* One configuration value: converted, and refused if the arithmetic clamps it
 * or (nonzero: a gain or boundary_eps) rounds a value > 0 to 0.  A value the
 * configuration does not use (used = 0) is converted and not checked. */
static int config_value(const char *name, double v, int nonzero, int used, dat_real_t *out, char *err,
                        size_t errlen)
{
    dat_satcount_t sat = 0;
    *out = dat_from_double_sat(v, &sat);
    if (!used) {
        return 0;
    }
    if (sat != 0) {
        snprintf(err, errlen, "%s = %.10g is beyond the %s build's range (|value| <= %.10g)", name, v,
                 DAT_ARITH_NAME, dat_to_double(dat_from_double(1e300)));
        return -1;
    }
    if (nonzero && v > 0.0 && !dat_gt(*out, dat_zero())) {
        snprintf(err, errlen, "%s = %.10g rounds to 0 in the %s build", name, v, DAT_ARITH_NAME);
        return -1;
    }
    return 0;
}

_Static_assert(DAT_MAX_DIM == 3, "dat_port_config lists upsilon0's components one by one");

int dat_port_config(const dat_port_config_t *in, dat_config_t *cfg, const char **field, char *err,
                    size_t errlen)
{
    memset(cfg, 0, sizeof *cfg);
    cfg->algorithm = in->algorithm;
    cfg->dim = (uint8_t)(in->dim > 0 && in->dim <= 255 ? in->dim : 0);
    cfg->num_neighbors = (uint8_t)(in->num_neighbors > 0 && in->num_neighbors <= 255 ? in->num_neighbors : 0);
    const int alg2 = in->algorithm == DAT_ALG2_INI_FREE;
    const struct {
        const char *name;
        double v;
        int nonzero, used;
        dat_real_t *out;
    } values[] = {
        {"alpha", in->alpha, 1, 1, &cfg->alpha},
        {"beta", in->beta, 1, 1, &cfg->beta},
        {"gamma", in->gamma, 1, 1, &cfg->gamma},
        {"kappa", in->kappa, 1, alg2, &cfg->kappa}, /* Algorithm 2's gain only */
        {"boundary_eps", in->boundary_eps, 1, 1, &cfg->boundary_eps},
        {"upsilon0", in->upsilon0[0], 0, in->dim > 0, &cfg->upsilon0[0]},
        {"upsilon0", in->upsilon0[1], 0, in->dim > 1, &cfg->upsilon0[1]},
        {"upsilon0", in->upsilon0[2], 0, in->dim > 2, &cfg->upsilon0[2]},
    };
    for (size_t k = 0; k < sizeof values / sizeof values[0]; ++k) {
        if (config_value(values[k].name, values[k].v, values[k].nonzero, values[k].used, values[k].out, err,
                         errlen) != 0) {
            if (field != NULL) {
                *field = values[k].name;
            }
            return -1;
        }
    }
    /* dt: the core steps with cfg.dt_fine, its own format (Q0.31 in fixed:
     * 0 < dt < 1 s); cfg.dt is what a core without dt_fine would use */
    cfg->dt = dat_from_double(in->dt);
    cfg->dt_fine = dat_dt_from_double(in->dt);
    if (in->dt > 0.0 && !dat_dt_valid(cfg->dt_fine)) {
        snprintf(err, errlen, "dt = %.10g s cannot be held by the %s build's period format%s", in->dt,
                 DAT_ARITH_NAME, DAT_ARITH_FIXED_DT_NOTE);
        if (field != NULL) {
            *field = "dt";
        }
        return -1;
    }
    return 0;
}
