/* dat_port_posix.c - see dat_port_posix.h */
#include "dat_port_posix.h"

#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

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

/* v with the fewest significant digits (up to 17) that read back as v, so a
 * message never shows a refused value as one that would be accepted. */
static const char *shortest(double v, char buf[32])
{
    for (int digits = 6; digits <= 17; ++digits) {
        snprintf(buf, 32, "%.*g", digits, v);
        if (strtod(buf, NULL) == v) {
            break;
        }
    }
    return buf;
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
        char b[32], lim[32];
#if defined(DAT_ARITH_FIXED)
        /* the largest value, +-(2^31 - 1) LSB; what rounds beyond it is clamped */
        const char *rule = "|value| must round to at most";
#else
        /* FLT_MAX; anything beyond it is clamped (dat_from_double_sat) */
        const char *rule = "|value| must be at most";
#endif
        snprintf(err, errlen, "%s = %s is beyond the %s build's range (%s %s)", name, shortest(v, b),
                 DAT_ARITH_NAME, rule, shortest(dat_to_double(dat_from_double(1e300)), lim));
        return -1;
    }
    if (nonzero && v > 0.0 && !dat_gt(*out, dat_zero())) {
        char b[32];
        snprintf(err, errlen, "%s = %s rounds to 0 in the %s build", name, shortest(v, b), DAT_ARITH_NAME);
        return -1;
    }
    return 0;
}

/* dt in the period's own format (cfg.dt_fine, with which the core steps):
 * refused if it is not a usable period there (fixed point: Q0.DAT_FIXED_DT_FRAC,
 * from half its LSB, which rounds up to one, to just below 2^(31 - F) s). */
static int config_dt(double dt, dat_dt_t *out, char *err, size_t errlen)
{
    *out = dat_dt_from_double(dt);
    if (dt > 0.0 && !dat_dt_valid(*out)) {
        char b[32];
#if defined(DAT_ARITH_FIXED)
        /* exact bounds: half an LSB rounds up to one; from 2^(31-F) - half an
         * LSB it rounds beyond the int32 */
        char lo[32], hi[32];
        snprintf(err, errlen, "dt = %s s cannot be held by the fixed build's period format (Q%d.%d: %s s <= dt < %s s)",
                 shortest(dt, b), 31 - DAT_FIXED_DT_FRAC, DAT_FIXED_DT_FRAC, shortest(0.5 * DAT_FIXED_DT_LSB, lo),
                 shortest((double)(1LL << (31 - DAT_FIXED_DT_FRAC)) - 0.5 * DAT_FIXED_DT_LSB, hi));
#else
        snprintf(err, errlen, "dt = %s s rounds to 0 in the %s build", shortest(dt, b), DAT_ARITH_NAME);
#endif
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
    /* the period first: in fixed point its own format is the narrower one */
    if (config_dt(in->dt, &cfg->dt_fine, err, errlen) != 0) {
        if (field != NULL) {
            *field = "dt";
        }
        return -1;
    }
    const int alg2 = in->algorithm == DAT_ALG2_INI_FREE;
    const struct {
        const char *key, *name; /* the scenario key; the value's name in the message */
        double v;
        int nonzero, used;
        dat_real_t *out;
    } values[] = {
        {"alpha", "alpha", in->alpha, 1, 1, &cfg->alpha},
        {"beta", "beta", in->beta, 1, 1, &cfg->beta},
        {"gamma", "gamma", in->gamma, 1, 1, &cfg->gamma},
        {"kappa", "kappa", in->kappa, 1, alg2, &cfg->kappa}, /* Algorithm 2's gain only */
        {"dt", "dt", in->dt, 0, 1, &cfg->dt},                 /* what a core without dt_fine uses */
        {"boundary_eps", "boundary_eps", in->boundary_eps, 1, 1, &cfg->boundary_eps},
        {"upsilon0", "upsilon0[0]", in->upsilon0[0], 0, in->dim > 0, &cfg->upsilon0[0]},
        {"upsilon0", "upsilon0[1]", in->upsilon0[1], 0, in->dim > 1, &cfg->upsilon0[1]},
        {"upsilon0", "upsilon0[2]", in->upsilon0[2], 0, in->dim > 2, &cfg->upsilon0[2]},
    };
    for (size_t k = 0; k < sizeof values / sizeof values[0]; ++k) {
        if (config_value(values[k].name, values[k].v, values[k].nonzero, values[k].used, values[k].out, err,
                         errlen) != 0) {
            if (field != NULL) {
                *field = values[k].key;
            }
            return -1;
        }
    }
    return 0;
}
