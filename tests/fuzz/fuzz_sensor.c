/*
 * fuzz_sensor - dat_sensor_t as the POSIX agent receives it (agent_main.c
 * on_sensor): decode, the exact-length check, dat_port_sensors_from_msg()
 * (the wire-to-core seam), and for an accepted message one core step.
 *
 * The port's checks run twice: against an identity taken from the message
 * itself (so that well-formed messages get through to the core) and against
 * a fixed identity (agent 0 of 4, neighbours 1 and 3, p = 2, run 7; the seeds
 * use it) so that the reject paths are exercised too.
 */
#include <math.h>
#include <string.h>

#include "dat/dat.h"
#include "dat_lcm_guard.h"
#include "dat_port_posix.h"
#include "dat_sensor_t.h"
#include "fuzz_common.h"

static void run_core(const dat_port_ident_t *id, const dat_sensors_t *s)
{
    const int algorithm = id->algorithm;
    dat_config_t cfg;
    memset(&cfg, 0, sizeof cfg);
    cfg.algorithm = algorithm == 2 ? DAT_ALG2_INI_FREE : DAT_ALG1_VEL_FREE;
    cfg.dim = (uint8_t)id->dim;
    cfg.num_neighbors = (uint8_t)id->num_neighbors;
    cfg.alpha = dat_port_real(20.0);
    cfg.beta = dat_port_real(400.0);
    cfg.gamma = dat_port_real(5.0);
    cfg.kappa = dat_port_real(1.0);
    cfg.dt = dat_port_real(0.001);
    cfg.boundary_eps = dat_port_real(algorithm == 2 ? 0.01 : 0.0);
    dat_agent_t agent;
    if (dat_init(&agent, &cfg) != DAT_OK) {
        /* the identity came from the message: num_neighbors 0 is not a valid core */
        FUZZ_ASSERT(id->num_neighbors == 0);
        return;
    }
    dat_real_t w[DAT_MAX_DIM], u[DAT_MAX_DIM];
    /* The port has checked every value for NaN/Inf; finite but huge values may
     * still overflow inside the core.  Phase 1 does not check its w_i (it may
     * be +-Inf then); dat_step must say so (DAT_ERR_OVERFLOW), not crash, and
     * never return OK with a non-finite u_i. */
    dat_err_t e = dat_filter_output(&agent, s, w);
    FUZZ_ASSERT(e == DAT_OK || e == DAT_ERR_NONFINITE);
    if (e != DAT_OK) {
        return;
    }
    dat_neighbor_w_t nw;
    memset(nw, 0, sizeof nw);
    for (int j = 0; j < id->num_neighbors; ++j) {
        memcpy(nw[j], s->rel_pos[j], sizeof nw[j]); /* any finite values */
    }
    e = dat_step(&agent, s, &nw, u, w);
    FUZZ_ASSERT(e == DAT_OK || e == DAT_ERR_OVERFLOW);
    for (int k = 0; e == DAT_OK && k < id->dim; ++k) {
        FUZZ_ASSERT(isfinite(dat_to_double(u[k])));
    }
}

int FUZZ_ENTRY(const uint8_t *data, size_t size)
{
    if (size > FUZZ_MAX_MSG) {
        return 0;
    }
#if FUZZ_GUARD
    if (!dat_lcm_sensor_ok(data, size, DAT_MAX_NEIGHBORS)) {
        return 0; /* rejected: decode */
    }
#endif
    dat_sensor_t msg;
    int used = dat_sensor_t_decode(data, 0, (int)size, &msg);
    if (used < 0) {
        return 0; /* rejected: decode (nothing to clean up, see dat_lcm_guard.h) */
    }
#if FUZZ_GUARD
    FUZZ_ASSERT(used == (int)size); /* the guard promised a consistent buffer */
#endif
    if (used != (int)size) {
        dat_sensor_t_decode_cleanup(&msg);
        return 0; /* rejected: trailing data */
    }

    /* 1. The identity of the message itself (ascending neighbours, as the core's slots). */
    dat_port_ident_t own;
    memset(&own, 0, sizeof own);
    own.run = msg.run;
    own.id = msg.agent;
    own.n = 1000; /* SCN_MAX_AGENTS */
    own.dim = msg.dim;
    own.num_neighbors = msg.num_neighbors;
    own.algorithm = 1 + (int)(msg.step & 1); /* both algorithms, by the step's parity */
    int shape_ok = msg.dim >= 1 && msg.dim <= DAT_MAX_DIM && msg.num_neighbors >= 0 &&
                   msg.num_neighbors <= DAT_MAX_NEIGHBORS;
    if (shape_ok) {
        for (int j = 0; j < msg.num_neighbors; ++j) {
            own.neighbor[j] = msg.neighbor[j];
        }
        dat_sensors_t s;
        dat_reject_t why = DAT_REJ_COUNT;
        if (dat_port_sensors_from_msg(&own, &msg, &s, &why) == 0) {
            run_core(&own, &s);
        } else {
            FUZZ_ASSERT(why == DAT_REJ_NONFINITE); /* the only check that can fail here */
        }
    }

    /* 2. A fixed identity: most messages are rejected, for one named reason. */
    dat_port_ident_t fixed = {.run = 7, .id = 0, .n = 4, .num_neighbors = 2, .neighbor = {1, 3}, .dim = 2,
                              .algorithm = 1 + (int)(msg.step & 1)};
    dat_sensors_t s2;
    dat_reject_t why2 = DAT_REJ_COUNT;
    if (dat_port_sensors_from_msg(&fixed, &msg, &s2, &why2) == 0) {
        FUZZ_ASSERT(msg.run == 7 && msg.agent == 0 && msg.dim == 2 && msg.num_neighbors == 2);
        run_core(&fixed, &s2);
    } else {
        FUZZ_ASSERT(why2 >= 0 && why2 < DAT_REJ_COUNT);
        FUZZ_ASSERT(dat_reject_names[why2] != NULL);
    }
    dat_sensor_t_decode_cleanup(&msg);
    return 0;
}
