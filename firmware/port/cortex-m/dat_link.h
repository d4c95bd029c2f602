/*
 * dat_link.h - the byte transport under the message link: the one platform
 * seam of the Cortex-M port (TinyUSB dcd.h style: plain functions, the port
 * implements them, the task calls them).
 *
 * Implementations:
 *   link_uart_cmsdk.c        MPS2 CMSDK APB UART0, RX interrupt into a ring
 *                            buffer (the production image)
 *   tests/target/link_membuf.c  memory buffers filled/drained by the replay
 *                            and bench images (QEMU, semihosting)
 */
#ifndef DAT_LINK_H
#define DAT_LINK_H

#include <stddef.h>
#include <stdint.h>

/* Prepares the transport (clocks, pins, interrupts).  Called once. */
void dat_link_init(void);

/* Non-blocking: moves up to max received bytes into buf; returns how many
 * (0 when nothing is waiting). */
size_t dat_link_read(uint8_t *buf, size_t max);

/* Sends n bytes; may block until the transport has accepted all of them. */
void dat_link_write(const uint8_t *buf, size_t n);

#endif /* DAT_LINK_H */
