/*
 * fuzz_common.h - shared bits of the libFuzzer harnesses (tests/fuzz, docs/fuzzing.md).
 *
 * Each harness feeds one received buffer through what the receiving process
 * does with it: the lcm-gen decoder, the receiver's checks and, where that is
 * callable without LCM, the conversion into the firmware core and a core step.
 *
 * FUZZ_GUARD (default 1): the receiver first applies the shape checks of
 * firmware/port/posix/dat_lcm_guard.h.  Built with -DFUZZ_GUARD=0 the harness
 * is the receiver as it was before the guard (decode first): the reproducers
 * in tests/fuzz/repro/ show what that does (leaks, overreads).
 */
#ifndef FUZZ_COMMON_H
#define FUZZ_COMMON_H

#include <stddef.h>
#include <stdint.h>
#include <stdio.h>
#include <stdlib.h>

#ifndef FUZZ_GUARD
#define FUZZ_GUARD 1
#endif

/* The entry point; fuzz_dtp links several harnesses under other names. */
#ifndef FUZZ_ENTRY
#define FUZZ_ENTRY LLVMFuzzerTestOneInput
#endif
int FUZZ_ENTRY(const uint8_t *data, size_t size);

/* A harness's own invariant: a violation is a bug, reported like a crash. */
#define FUZZ_ASSERT(cond)                                                                 \
    do {                                                                                  \
        if (!(cond)) {                                                                    \
            fprintf(stderr, "%s:%d: fuzz invariant violated: %s\n", __FILE__, __LINE__, #cond); \
            abort();                                                                      \
        }                                                                                 \
    } while (0)

/* Results written here cannot be optimised away (with the checks that made them). */
__attribute__((unused)) static volatile int fuzz_sink;

/* Messages of at most this size are fed to the decoders as int lengths. */
#define FUZZ_MAX_MSG 65536u

#endif /* FUZZ_COMMON_H */
