/* unit_rng.h - the unit tests' random numbers: xorshift64, deterministic, so
 * a failure repeats.  Each test file keeps its own state (its seed). */
#ifndef TESTS_UNIT_RNG_H
#define TESTS_UNIT_RNG_H

#include <stdint.h>

static inline uint64_t unit_rng_next(uint64_t *state)
{
    uint64_t x = *state;
    x ^= x << 13;
    x ^= x >> 7;
    x ^= x << 17;
    return *state = x;
}

#endif /* TESTS_UNIT_RNG_H */
