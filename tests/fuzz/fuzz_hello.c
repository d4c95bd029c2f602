/*
 * fuzz_hello - dat_hello_t as the plant receives it (sil/plant_main.c
 * on_hello): decode, the plant's checks (run, agent id, algorithm, p, the
 * neighbour list of that agent in the scenario) and the copy of `arith`
 * with snprintf("%s").  The scenario is a 4-agent ring (neighbours of i:
 * i-1, i+1 mod 4, ascending), algorithm 1, p = 2, run 7, as in the seeds.
 * on_hello is static in plant_main.c; its checks are repeated here.
 */
#include <stdio.h>
#include <string.h>

#include "dat/dat_config.h"
#include "dat_hello_t.h"
#include "dat_lcm_guard.h"
#include "fuzz_common.h"

enum { RUN = 7, N = 4, P = 2, ALG = 1 };
static const int degree[N] = {2, 2, 2, 2};
static const int neighbors[N][2] = {{1, 3}, {0, 2}, {1, 3}, {0, 2}};

int FUZZ_ENTRY(const uint8_t *data, size_t size)
{
    if (size > FUZZ_MAX_MSG) {
        return 0;
    }
#if FUZZ_GUARD
    if (!dat_lcm_hello_ok(data, size, DAT_MAX_NEIGHBORS)) {
        return 0;
    }
#endif
    dat_hello_t h;
    int used = dat_hello_t_decode(data, 0, (int)size, &h);
    if (used < 0) {
        return 0;
    }
#if FUZZ_GUARD
    FUZZ_ASSERT(used == (int)size);
#endif
    int ok = h.run == RUN && h.agent >= 0 && h.agent < N && h.algorithm == ALG && h.dim == P &&
             h.num_neighbors == degree[h.agent];
    for (int j = 0; ok && j < h.num_neighbors; ++j) {
        ok = h.neighbor[j] == neighbors[h.agent][j];
    }
    char arith[16];
    /* the plant copies arith for every hello it accepts; do it for all to reach the string */
    int len = snprintf(arith, sizeof arith, "%s", h.arith);
    FUZZ_ASSERT(len >= 0 && (size_t)len < size);
    fuzz_sink = ok + arith[0];
    dat_hello_t_decode_cleanup(&h);
    return 0;
}
