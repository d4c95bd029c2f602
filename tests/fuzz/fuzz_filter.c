/*
 * fuzz_filter - dat_filter_t as the POSIX agent receives it (agent_main.c
 * on_filter): decode, exact length, dat_port_w_from_msg() against the
 * identity agent 0 of 4 with neighbours 1 and 3, p = 2, run 7 (the seeds'),
 * and the conversion of w into the core's arithmetic.
 */
#include <math.h>
#include <string.h>

#include "dat/dat.h"
#include "dat_filter_t.h"
#include "dat_port_posix.h"
#include "fuzz_common.h"

int FUZZ_ENTRY(const uint8_t *data, size_t size)
{
    if (size > FUZZ_MAX_MSG) {
        return 0;
    }
    dat_filter_t msg;
    int used = dat_filter_t_decode(data, 0, (int)size, &msg);
    if (used < 0) {
        return 0;
    }
    dat_filter_t_decode_cleanup(&msg); /* fixed-size type: nothing allocated */
    if (used != (int)size) {
        return 0;
    }
    FUZZ_ASSERT(used == 49); /* hash 8, run 4, step 8, agent 4, dim 1, w 24 */
    const dat_port_ident_t id = {.run = 7, .id = 0, .n = 4, .num_neighbors = 2, .neighbor = {1, 3}, .dim = 2};
    dat_real_t w[DAT_MAX_DIM];
    dat_reject_t why = DAT_REJ_COUNT;
    int slot = dat_port_w_from_msg(&id, &msg, w, &why);
    if (slot < 0) {
        FUZZ_ASSERT(slot == -1 && why >= 0 && why < DAT_REJ_COUNT);
        return 0;
    }
    FUZZ_ASSERT(slot < id.num_neighbors && id.neighbor[slot] == msg.agent);
    FUZZ_ASSERT(msg.run == id.run && msg.dim == id.dim);
    for (int k = 0; k < DAT_MAX_DIM; ++k) {
        /* accepted values are finite, and the unused component is zero */
        FUZZ_ASSERT(isfinite(dat_to_double(w[k])));
        if (k >= id.dim) {
            FUZZ_ASSERT(dat_to_double(w[k]) == 0.0);
        }
    }
    return 0;
}
