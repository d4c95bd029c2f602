/*
 * link_uart_cmsdk.c - dat_link.h over the MPS2 CMSDK APB UART0.
 *
 * The CMSDK UART holds one received byte, so the RX interrupt (priority
 * above SysTick) moves every byte into a ring buffer that the periodic task
 * drains.  The ring holds one maximal sensor frame plus the neighbours'
 * filter frames of a step.  Transmission polls TX-full (the control step
 * sends at most one filter and one command frame, about 150 bytes).
 */
#include "cm_regs.h"
#include "dat_frame.h"
#include "dat_link.h"

#ifndef DAT_LINK_UART_BAUDDIV
#define DAT_LINK_UART_BAUDDIV 27u /* 25 MHz / 27 = 926 kBd, closest to 921600 */
#endif

#define RING_BYTES 512u /* power of two, >= max sensor frame + neighbour filter frames */
_Static_assert(RING_BYTES >= DAT_FRAME_MAX_PAYLOAD + DAT_FRAME_OVERHEAD + 2u * 64u,
               "UART ring too small for one step's frames");

static volatile uint8_t ring[RING_BYTES];
static volatile uint16_t ring_head; /* written by the ISR */
static volatile uint16_t ring_tail; /* written by the task */

void UART0RX_Handler(void);

void UART0RX_Handler(void)
{
    UART_INTCLR(MPS2_UART0_BASE) = UART_INT_RX;
    while (UART_STATE(MPS2_UART0_BASE) & UART_STATE_RXFULL) {
        const uint8_t byte = (uint8_t)UART_DATA(MPS2_UART0_BASE);
        const uint16_t next = (uint16_t)((ring_head + 1u) & (RING_BYTES - 1u));
        if (next != ring_tail) { /* else: overrun, the frame checksum will drop it */
            ring[ring_head] = byte;
            ring_head = next;
        }
    }
}

void dat_link_init(void)
{
    UART_BAUDDIV(MPS2_UART0_BASE) = DAT_LINK_UART_BAUDDIV;
    UART_CTRL(MPS2_UART0_BASE) = UART_CTRL_TXEN | UART_CTRL_RXEN | UART_CTRL_RXIRQEN;
    NVIC_IPR(MPS2_UART0_RX_IRQ) = 0x00u; /* highest */
    NVIC_ISER0 = 1u << MPS2_UART0_RX_IRQ;
}

size_t dat_link_read(uint8_t *buf, size_t max)
{
    size_t n = 0;
    while (n < max && ring_tail != ring_head) {
        buf[n++] = ring[ring_tail];
        ring_tail = (uint16_t)((ring_tail + 1u) & (RING_BYTES - 1u));
    }
    return n;
}

void dat_link_write(const uint8_t *buf, size_t n)
{
    for (size_t i = 0; i < n; ++i) {
        while (UART_STATE(MPS2_UART0_BASE) & UART_STATE_TXFULL) {
        }
        UART_DATA(MPS2_UART0_BASE) = buf[i];
    }
}
