/*
 * dat_frame.h - framing of LCM messages on a byte stream.
 *
 * A frame is  0xD4 0x7A  len_lo len_hi  payload[len]  ck0 ck1
 * where payload is one lcm-gen encoded message (8-byte type hash first) and
 * ck0/ck1 are the two Fletcher-16 sums over len_lo, len_hi and the payload.
 * The receiver resynchronises on the next sync bytes after any error, looking
 * only at the bytes after the broken frame (the ones it took as its payload are
 * dropped, a good frame in them too), and Fletcher-16 does not see a byte that
 * turns 0x00 into 0xFF or back (README, "What the framing does not do").
 */
#ifndef DAT_FRAME_H
#define DAT_FRAME_H

#include <stddef.h>
#include <stdint.h>

#include "dat/dat_config.h"

#define DAT_FRAME_SYNC0 0xD4u
#define DAT_FRAME_SYNC1 0x7Au
#define DAT_FRAME_HEADER 4u  /* sync0 sync1 len_lo len_hi */
#define DAT_FRAME_TRAILER 2u /* Fletcher-16 */
#define DAT_FRAME_OVERHEAD (DAT_FRAME_HEADER + DAT_FRAME_TRAILER)

/* Largest payload: a dat_sensor_t with DAT_MAX_NEIGHBORS neighbours
 * (hash 8 + run 4 + step 8 + t 8 + agent 4 + dim 1 + num_neighbors 1
 *  + neighbor 4n + rel_pos 24n + pos, vel, r, vr, ar 5*24). */
#define DAT_FRAME_MAX_PAYLOAD (34u + 28u * DAT_MAX_NEIGHBORS + 120u)
/* A dat_filter_t's payload (hash 8 + run 4 + step 8 + agent 4 + dim 1 + w 24). */
#define DAT_FRAME_FILTER_PAYLOAD 49u
/* The Fletcher sums are reduced once per frame (the residues mod 255 are the
 * same as with a reduction per byte); sum1 < 255 (n+2)^2 / 2 must fit 32 bits. */
_Static_assert(DAT_FRAME_MAX_PAYLOAD + 2u < 5000u, "frame too long for deferred Fletcher reduction");

typedef struct {
    uint8_t state;     /* parser state, see dat_frame.c */
    uint8_t ck0;       /* received first check byte */
    uint32_t sum0;     /* Fletcher-16 running sums, reduced mod 255 only at the end */
    uint32_t sum1;
    uint16_t len;      /* payload length of the frame being received */
    uint16_t pos;      /* payload bytes received so far */
    uint32_t errors;   /* frames dropped: bad length or checksum */
    uint8_t payload[DAT_FRAME_MAX_PAYLOAD];
} dat_frame_rx_t;

void dat_frame_rx_init(dat_frame_rx_t *rx);

/* Feeds one received byte.  Returns the payload length (> 0) when a complete
 * frame with a valid checksum is in rx->payload, else 0. */
uint16_t dat_frame_rx_feed(dat_frame_rx_t *rx, uint8_t byte);

/* buf holds an encoded payload of n bytes at buf + DAT_FRAME_HEADER; writes
 * the header and the trailer around it and returns the frame length. */
size_t dat_frame_seal(uint8_t *buf, size_t n);

#endif /* DAT_FRAME_H */
