/* agent_config.c - see agent_config.h */
#include "agent_config.h"

#include <stdio.h>

#include "dat_port_posix.h"

/* The scenario key behind a dat_init() error, where one key is behind it
 * ("" otherwise: the message names no line). */
static const char *init_error_key(dat_err_t e)
{
    switch (e) {
    case DAT_ERR_DT:
        return "dt";
    case DAT_ERR_EPS:
        return "boundary_eps";
    case DAT_ERR_INIT:
        return "upsilon0";
    default:
        return "";
    }
}

int sil_agent_config(const scenario_t *scn, const char *path, int i, dat_config_t *cfg, dat_agent_t *core,
                     char *err, size_t errlen)
{
    double x0[SCN_MAX_DIM], v0[SCN_MAX_DIM], r0[SCN_MAX_DIM], vr0[SCN_MAX_DIM], ups0[SCN_MAX_DIM];
    scenario_initial(scn, i, x0, v0, r0, vr0, ups0);
    const dat_port_config_t pcfg = {
        .algorithm = (dat_algorithm_t)scn->algorithm,
        .dim = scn->p,
        .num_neighbors = scn->degree[i],
        .alpha = scn->alpha,
        .beta = scn->beta,
        .gamma = scn->gamma,
        .kappa = scn->algorithm == 2 ? scn->kappa : 0.0,
        .dt = scn->dt,
        .boundary_eps = scn->boundary_eps,
        .upsilon0 = {ups0[0], ups0[1], ups0[2]},
    };
    const char *field = "";
    char why[160];
    int rc = dat_port_config(&pcfg, cfg, &field, why, sizeof why);
    if (rc == 0) {
        const dat_err_t e = dat_init(core, cfg);
        if (e != DAT_OK) {
            snprintf(why, sizeof why, "%s", dat_strerror(e));
            field = init_error_key(e);
            rc = -1;
        }
    }
    if (rc != 0) {
        const int line = scenario_key_line(scn, field);
        if (line > 0) {
            snprintf(err, errlen, "%s:%d: agent %d (i = %d): invalid configuration: %s", path, line, i, i + 1, why);
        } else {
            snprintf(err, errlen, "%s: agent %d (i = %d): invalid configuration: %s", path, i, i + 1, why);
        }
    }
    return rc;
}

int sil_check_agent_configs(const scenario_t *scn, const char *path, char *err, size_t errlen)
{
    static dat_agent_t core; /* scratch: only dat_init's verdict is kept */
    for (int i = 0; i < scn->n; ++i) {
        dat_config_t cfg;
        if (sil_agent_config(scn, path, i, &cfg, &core, err, errlen) != 0) {
            return -1;
        }
    }
    return 0;
}
