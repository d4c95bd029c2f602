/*
 * dat_link_ring.h - the receive ring of the UART links (link_uart_cmsdk.c,
 * link_uart_nrf51.c): the RX interrupt pushes every received byte, the
 * periodic task drains it through dat_link_read.  Single producer (the ISR),
 * single consumer (the task): head is written only by the ISR, tail only by
 * the task, each a halfword (one access on every Cortex-M).
 */
#ifndef DAT_LINK_RING_H
#define DAT_LINK_RING_H

#include <stddef.h>
#include <stdint.h>

#include "dat_frame.h"

/* a power of two; holds DAT_LINK_RING_BYTES - 1 bytes (one slot tells full from empty):
 * the largest sensor frame and a ring agent's two filter frames, 384 + 2 * 55 = 494 B */
#define DAT_LINK_RING_BYTES 512u
_Static_assert(DAT_LINK_RING_BYTES - 1u >= DAT_FRAME_MAX_PAYLOAD + DAT_FRAME_OVERHEAD +
                                              2u * (DAT_FRAME_FILTER_PAYLOAD + DAT_FRAME_OVERHEAD),
               "UART ring too small for one step's frames");
_Static_assert((DAT_LINK_RING_BYTES & (DAT_LINK_RING_BYTES - 1u)) == 0u, "UART ring: a power of two");

typedef struct {
    volatile uint8_t buf[DAT_LINK_RING_BYTES];
    volatile uint16_t head; /* written by the ISR */
    volatile uint16_t tail; /* written by the task */
} dat_link_ring_t;

/* In the RX interrupt: one received byte (dropped when the ring is full: an
 * overrun, which the frame checksum then drops). */
static inline void dat_link_ring_push(dat_link_ring_t *r, uint8_t byte)
{
    const uint16_t next = (uint16_t)((r->head + 1u) & (DAT_LINK_RING_BYTES - 1u));
    if (next != r->tail) {
        r->buf[r->head] = byte;
        r->head = next;
    }
}

/* In the task: up to max bytes out of the ring (dat_link_read). */
static inline size_t dat_link_ring_read(dat_link_ring_t *r, uint8_t *buf, size_t max)
{
    size_t n = 0;
    while (n < max && r->tail != r->head) {
        buf[n++] = r->buf[r->tail];
        r->tail = (uint16_t)((r->tail + 1u) & (DAT_LINK_RING_BYTES - 1u));
    }
    return n;
}

#endif /* DAT_LINK_RING_H */
