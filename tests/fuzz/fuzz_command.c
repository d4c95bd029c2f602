/*
 * fuzz_command - dat_command_t as the plant receives it (sil/plant_main.c
 * on_command): decode, exact length, and the plant's checks (run, agent id in
 * range, p, step window, status, finite u and w) for a run of n = 4, p = 2,
 * run 7 at step 5 (the seeds').  on_command itself is static in plant_main.c;
 * its checks are repeated here and must be kept in step with it.
 */
#include <math.h>
#include <string.h>

#include "dat_command_t.h"
#include "fuzz_common.h"

enum { RUN = 7, N = 4, P = 2, STEP = 5 };

int FUZZ_ENTRY(const uint8_t *data, size_t size)
{
    if (size > FUZZ_MAX_MSG) {
        return 0;
    }
    dat_command_t m;
    int used = dat_command_t_decode(data, 0, (int)size, &m);
    if (used < 0 || used != (int)size) {
        if (used >= 0) {
            dat_command_t_decode_cleanup(&m);
        }
        return 0;
    }
    FUZZ_ASSERT(used == 85);
    int i = m.agent;
    if (m.run != RUN || i < 0 || i >= N || m.dim != P || m.step != STEP) {
        return 0;
    }
    if (m.status != 0) {
        return 0;
    }
    double u[3], w[3];
    for (int d = 0; d < 3; ++d) {
        if (!isfinite(m.u[d]) || !isfinite(m.w[d])) {
            return 0;
        }
    }
    for (int d = 0; d < 3; ++d) {
        u[d] = d < P ? m.u[d] : 0;
        w[d] = d < P ? m.w[d] : 0;
        FUZZ_ASSERT(isfinite(u[d]) && isfinite(w[d]));
        fuzz_sink += u[d] > w[d];
    }
    dat_command_t_decode_cleanup(&m);
    return 0;
}
