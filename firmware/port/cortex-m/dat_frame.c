/*
 * dat_frame.c - byte-stream framing of LCM payloads (see dat_frame.h).
 */
#include "dat_frame.h"

enum { RX_SYNC0, RX_SYNC1, RX_LEN0, RX_LEN1, RX_PAYLOAD, RX_CK0, RX_CK1 };

/* Fletcher-16: both sums modulo 255, the reduction deferred to the end. */
static inline void fletcher_add(uint32_t *s0, uint32_t *s1, uint8_t byte)
{
    *s0 += byte;
    *s1 += *s0;
}

void dat_frame_rx_init(dat_frame_rx_t *rx)
{
    rx->state = RX_SYNC0;
    rx->sum0 = 0;
    rx->sum1 = 0;
    rx->ck0 = 0;
    rx->len = 0;
    rx->pos = 0;
    rx->errors = 0;
}

uint16_t dat_frame_rx_feed(dat_frame_rx_t *rx, uint8_t byte)
{
    switch (rx->state) {
    case RX_SYNC0:
        if (byte == DAT_FRAME_SYNC0) {
            rx->state = RX_SYNC1;
        }
        break;
    case RX_SYNC1:
        rx->state = (byte == DAT_FRAME_SYNC1) ? RX_LEN0 : (byte == DAT_FRAME_SYNC0 ? RX_SYNC1 : RX_SYNC0);
        rx->sum0 = 0;
        rx->sum1 = 0;
        break;
    case RX_LEN0:
        rx->len = byte;
        fletcher_add(&rx->sum0, &rx->sum1, byte);
        rx->state = RX_LEN1;
        break;
    case RX_LEN1:
        rx->len = (uint16_t)(rx->len | ((uint16_t)byte << 8));
        fletcher_add(&rx->sum0, &rx->sum1, byte);
        rx->pos = 0;
        if (rx->len == 0 || rx->len > DAT_FRAME_MAX_PAYLOAD) {
            rx->errors++;
            rx->state = RX_SYNC0;
        } else {
            rx->state = RX_PAYLOAD;
        }
        break;
    case RX_PAYLOAD:
        rx->payload[rx->pos++] = byte;
        fletcher_add(&rx->sum0, &rx->sum1, byte);
        if (rx->pos == rx->len) {
            rx->state = RX_CK0;
        }
        break;
    case RX_CK0:
        rx->ck0 = byte;
        rx->state = RX_CK1;
        break;
    default: /* RX_CK1 */
        rx->state = RX_SYNC0;
        if (rx->ck0 == rx->sum0 % 255u && byte == rx->sum1 % 255u) {
            return rx->len;
        }
        rx->errors++;
        break;
    }
    return 0;
}

size_t dat_frame_seal(uint8_t *buf, size_t n)
{
    uint32_t s0 = 0;
    uint32_t s1 = 0;
    buf[0] = DAT_FRAME_SYNC0;
    buf[1] = DAT_FRAME_SYNC1;
    buf[2] = (uint8_t)(n & 0xFFu);
    buf[3] = (uint8_t)(n >> 8);
    for (size_t i = 2; i < DAT_FRAME_HEADER + n; ++i) {
        fletcher_add(&s0, &s1, buf[i]);
    }
    buf[DAT_FRAME_HEADER + n] = (uint8_t)(s0 % 255u);
    buf[DAT_FRAME_HEADER + n + 1] = (uint8_t)(s1 % 255u);
    return DAT_FRAME_OVERHEAD + n;
}
