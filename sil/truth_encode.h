/*
 * truth_encode.h - dat_truth_t (lcm_types/dat_truth_t.lcm) encoded straight
 * from a snapshot of the plant's agents, for dat-batch's log writer.
 *
 * The bytes are those of lcm-gen's dat_truth_t_encode() on the message that
 * publish_truth() (sil/plant_main.c) fills from the same agents: the
 * fingerprint, run, step, t, n, dim, then x, v, r, v^r, u, w as [n][3]
 * big-endian doubles, components d >= dim as 0, and u, w as 0 at the final
 * step.  lcm-gen's encoder does this through a row-pointer message and a
 * byte-by-byte store per double; this one swaps each double once.
 * tests/unit/test_truth_encode.c compares the two on random states
 * (every dim, final or not, NaN, infinities, -0).
 */
#ifndef SIL_TRUTH_ENCODE_H
#define SIL_TRUTH_ENCODE_H

#include <stdint.h>

#include "plant.h"

/* Encoded size of a dat_truth_t with n agents, fingerprint included. */
int truth_encoded_size(int n);

/* Encodes into buf (maxlen bytes); hash is __dat_truth_t_get_hash() of the
 * lcm-gen code.  Returns the length, or -1 if it does not fit or n or dim is
 * out of range (n >= 0, 1 <= dim <= SCN_MAX_DIM). */
int truth_encode(uint8_t *buf, int maxlen, int64_t hash, int32_t run, int64_t step, double t, int n,
                 int dim, int final, const plant_agent_t *agents);

#endif /* SIL_TRUTH_ENCODE_H */
