/*
 * link_membuf.c - memory-buffer transport for the replay and bench images.
 */
#include "link_membuf.h"

#include <string.h>

#include "dat_link.h"

#define RX_BYTES 1024u
#define TX_BYTES 512u

static uint8_t rx_buf[RX_BYTES];
static size_t rx_len, rx_pos;
static uint8_t tx_buf[TX_BYTES];
static size_t tx_len, tx_pos;

void dat_link_init(void)
{
    rx_len = rx_pos = tx_len = tx_pos = 0;
}

size_t dat_link_read(uint8_t *buf, size_t max)
{
    size_t n = rx_len - rx_pos;
    if (n > max) {
        n = max;
    }
    memcpy(buf, rx_buf + rx_pos, n);
    rx_pos += n;
    if (rx_pos == rx_len) {
        rx_pos = rx_len = 0;
    }
    return n;
}

void dat_link_write(const uint8_t *buf, size_t n)
{
    if (n > TX_BYTES - tx_len) {
        n = TX_BYTES - tx_len; /* truncated: the harness's frame check fails */
    }
    memcpy(tx_buf + tx_len, buf, n);
    tx_len += n;
}

int membuf_rx_push(const uint8_t *buf, size_t n)
{
    if (n > RX_BYTES - rx_len) {
        return 0;
    }
    memcpy(rx_buf + rx_len, buf, n);
    rx_len += n;
    return 1;
}

size_t membuf_tx_pop(uint8_t *buf, size_t max)
{
    size_t n = tx_len - tx_pos;
    if (n > max) {
        n = max;
    }
    memcpy(buf, tx_buf + tx_pos, n);
    tx_pos += n;
    if (tx_pos == tx_len) {
        tx_pos = tx_len = 0;
    }
    return n;
}
