/* truth_encode.c - see truth_encode.h */
#include "truth_encode.h"

#include <stddef.h>
#include <string.h>

/* LCM's wire format is big-endian. */
static inline uint8_t *put_u64(uint8_t *p, uint64_t v)
{
    v = __builtin_bswap64(v);
    memcpy(p, &v, 8);
    return p + 8;
}

static inline uint8_t *put_f64(uint8_t *p, double d)
{
    uint64_t v;
    memcpy(&v, &d, 8); /* the bits as they are: NaN payloads and -0 too, as lcm-gen's union */
    return put_u64(p, v);
}

static inline uint8_t *put_u32(uint8_t *p, uint32_t v)
{
    v = __builtin_bswap32(v);
    memcpy(p, &v, 4);
    return p + 4;
}

enum { HEADER = 8 + 4 + 8 + 8 + 4 + 1, ROW = 3 * 8 };

int truth_encoded_size(int n)
{
    return HEADER + 6 * n * ROW;
}

/* One [n][3] array of the agents' field at byte offset off in plant_agent_t
 * (x, v, r, vr, u or w: double[SCN_MAX_DIM]); zero: all zeros. */
static uint8_t *put_rows(uint8_t *p, const plant_agent_t *agents, int n, int dim, size_t off, int zero)
{
    for (int i = 0; i < n; ++i) {
        const double *f = (const double *)(const void *)((const char *)&agents[i] + off);
        for (int d = 0; d < 3; ++d) {
            p = put_f64(p, !zero && d < dim ? f[d] : 0.0);
        }
    }
    return p;
}

int truth_encode(uint8_t *buf, int maxlen, int64_t hash, int32_t run, int64_t step, double t, int n,
                 int dim, int final, const plant_agent_t *agents)
{
    if (n < 0 || dim < 1 || dim > SCN_MAX_DIM || maxlen < HEADER || n > (maxlen - HEADER) / (6 * ROW)) {
        return -1;
    }
    uint8_t *p = buf;
    p = put_u64(p, (uint64_t)hash);
    p = put_u32(p, (uint32_t)run);
    p = put_u64(p, (uint64_t)step);
    p = put_f64(p, t);
    p = put_u32(p, (uint32_t)n);
    *p++ = (uint8_t)dim;
    p = put_rows(p, agents, n, dim, offsetof(plant_agent_t, x), 0);
    p = put_rows(p, agents, n, dim, offsetof(plant_agent_t, v), 0);
    p = put_rows(p, agents, n, dim, offsetof(plant_agent_t, r), 0);
    p = put_rows(p, agents, n, dim, offsetof(plant_agent_t, vr), 0);
    p = put_rows(p, agents, n, dim, offsetof(plant_agent_t, u), final);
    p = put_rows(p, agents, n, dim, offsetof(plant_agent_t, w), final);
    return (int)(p - buf);
}
