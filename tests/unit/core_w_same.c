/*
 * core_w_same.c - dat.h's promise that dat_step uses the w_i(k) that
 * dat_filter_output returns, checked bit for bit on 20000 steps of random
 * inputs, both algorithms (tests/unit/core_build_guards.sh builds it with
 * flags that allow FMA contraction, e.g. gcc -std=gnu11 -O2 -mfma, where two
 * inlined copies of phase 1 were contracted differently).  Prints the number
 * of steps whose w differ; exit status 0 iff none.
 */
#include <stdio.h>
#include <string.h>

#include "dat/dat.h"

static uint64_t rng = 0x9E3779B97F4A7C15u;
static double uniform(void) /* in [-1, 1) */
{
    rng ^= rng << 13;
    rng ^= rng >> 7;
    rng ^= rng << 17;
    return (double)(rng >> 11) * (2.0 / 9007199254740992.0) - 1.0;
}

static unsigned run(dat_algorithm_t alg, unsigned steps)
{
    dat_config_t cfg;
    memset(&cfg, 0, sizeof cfg);
    cfg.algorithm = alg;
    cfg.dim = 2;
    cfg.num_neighbors = 2;
    cfg.alpha = dat_from_double(1.3);
    cfg.beta = dat_from_double(3.7);
    cfg.gamma = dat_from_double(2.1);
    cfg.kappa = dat_from_double(1.9);
    cfg.dt = dat_from_double(0.001);
    dat_agent_t agent;
    if (dat_init(&agent, &cfg) != DAT_OK) {
        printf("dat_init failed\n");
        return steps;
    }
    unsigned differ = 0;
    for (unsigned k = 0; k < steps; ++k) {
        dat_sensors_t s;
        dat_neighbor_w_t nw;
        memset(&s, 0, sizeof s);
        memset(&nw, 0, sizeof nw);
        for (unsigned d = 0; d < cfg.dim; ++d) {
            for (unsigned j = 0; j < cfg.num_neighbors; ++j) {
                s.rel_pos[j][d] = dat_relpos_from_double(3.0 * uniform());
                nw[j][d] = dat_from_double(2.0 * uniform());
            }
            s.pos[d] = dat_from_double(uniform());
            s.vel[d] = dat_from_double(uniform());
            s.r[d] = dat_from_double(uniform());
            s.vr[d] = dat_from_double(uniform());
            s.ar[d] = dat_from_double(uniform());
        }
        dat_real_t w1[DAT_MAX_DIM], w2[DAT_MAX_DIM], u[DAT_MAX_DIM];
        memset(w1, 0, sizeof w1);
        memset(w2, 0, sizeof w2);
        if (dat_filter_output(&agent, &s, w1) != DAT_OK ||
            dat_step(&agent, &s, alg == DAT_ALG1_VEL_FREE ? (const dat_neighbor_w_t *)&nw : NULL, u, w2) !=
                DAT_OK) {
            printf("step %u refused\n", k);
            return steps;
        }
        differ += memcmp(w1, w2, sizeof w1) != 0;
    }
    return differ;
}

int main(void)
{
    const unsigned n = 20000;
    const unsigned d1 = run(DAT_ALG1_VEL_FREE, n);
    const unsigned d2 = run(DAT_ALG2_INI_FREE, n);
    printf("w of dat_filter_output != w of dat_step (" DAT_ARITH_NAME "): algorithm 1 %u of %u steps, "
           "algorithm 2 %u of %u\n", d1, n, d2, n);
    return (d1 == 0 && d2 == 0) ? 0 : 1;
}
