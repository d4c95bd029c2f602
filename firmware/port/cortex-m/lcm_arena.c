/*
 * lcm_arena.c - the heap of lcm-gen's decoders, without a heap.
 *
 * lcm-gen's C decode of a message with variable-length arrays (dat_sensor_t:
 * neighbor[n], rel_pos[n][3]) calls malloc() through lcm_malloc().  The
 * firmware links with -Wl,--wrap=malloc,--wrap=free so those calls land
 * here: a bump allocator over a static arena sized for one dat_sensor_t with
 * DAT_MAX_NEIGHBORS neighbours, reset by the task before every decode.  free()
 * is a no-op.  Nothing else in the image may allocate; the mk file checks
 * that newlib's allocator (_malloc_r) is absent from every image.
 */
#include <stddef.h>
#include <stdint.h>

#include "dat/dat_config.h"
#include "dat_cm.h"

void *__wrap_malloc(size_t size);
void __wrap_free(void *ptr);

/* neighbor: 4n (int32), rel_pos row pointers: n pointers (4n on the target,
 * 8n on a 64-bit host, where the unit tests and fuzz harnesses link this same
 * file), rel_pos rows: 24n, each rounded to 8. */
#define ARENA_R8(x) (((x) + 7u) & ~(size_t)7u)
#define ARENA_BYTES (ARENA_R8(4u * DAT_MAX_NEIGHBORS) + ARENA_R8(sizeof(double *) * DAT_MAX_NEIGHBORS) + \
                     24u * DAT_MAX_NEIGHBORS)

static uint64_t arena[(ARENA_BYTES + 7u) / 8u];
static size_t arena_used;

void dat_lcm_arena_reset(void)
{
    arena_used = 0;
}

void *__wrap_malloc(size_t size)
{
    const size_t rounded = ARENA_R8(size);
    /* size > sizeof(arena) first: near SIZE_MAX the rounding wraps to 0 */
    if (size == 0 || size > sizeof(arena) || rounded > sizeof(arena) - arena_used) {
        return NULL;
    }
    void *p = (uint8_t *)arena + arena_used;
    arena_used += rounded;
    return p;
}

void __wrap_free(void *ptr)
{
    (void)ptr;
}
