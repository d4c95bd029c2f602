/* dat_port_posix.c - see dat_port_posix.h */
#include "dat_port_posix.h"

#include <math.h>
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
        out->pos[k] = dat_from_double_sat(msg->pos[k], sat);
        out->vel[k] = dat_from_double_sat(msg->vel[k], sat);
        out->r[k] = dat_from_double_sat(msg->r[k], sat);
        out->vr[k] = dat_from_double_sat(msg->vr[k], sat);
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
