/*
 * link_membuf.h - dat_link.h over two memory buffers, for the QEMU test
 * images: the harness pushes the bytes the agent should receive and pops
 * what it sent.
 */
#ifndef LINK_MEMBUF_H
#define LINK_MEMBUF_H

#include <stddef.h>
#include <stdint.h>

/* Appends n bytes to the agent's receive side; returns 0 if they do not fit. */
int membuf_rx_push(const uint8_t *buf, size_t n);
/* Takes up to max bytes the agent has written; returns how many. */
size_t membuf_tx_pop(uint8_t *buf, size_t max);

#endif /* LINK_MEMBUF_H */
