/*
 * link_uart_nrf51.c - dat_link.h over the nRF51822's UART0 (micro:bit:
 * TXD P0.24, RXD P0.25; QEMU -M microbit models it, hw/char/nrf51_uart.c).
 *
 * As link_uart_cmsdk.c: the RX interrupt (IRQ 2, priority above SysTick)
 * moves every received byte (the UART's RX FIFO holds 6) into a ring buffer
 * that the periodic task drains; transmission polls EVENTS_TXDRDY.  At the
 * UART's fastest standard rate, 1 MBd (8N1), one ring agent's step (326 B
 * in, 146 B out, `make size`) takes 3.3 ms in: like the MPS2 UART, this link
 * does not carry paper case 1 at 1 kHz on hardware (QEMU does not model the
 * baud rate).  Register offsets: nRF51 Series Reference Manual v3.0,
 * chapter 29 (UART) and 13 (CLOCK).
 */
#include "cm_regs.h"
#include "dat_cm_board.h"
#include "dat_frame.h"
#include "dat_link.h"
#include "dat_link_ring.h"

#define NRF_CLOCK_BASE 0x40000000u
#define CLOCK_TASKS_HFCLKSTART CM_REG32(NRF_CLOCK_BASE + 0x000u)
#define CLOCK_EVENTS_HFCLKSTARTED CM_REG32(NRF_CLOCK_BASE + 0x100u)
#define NRF_GPIO_BASE 0x50000000u
#define GPIO_OUTSET CM_REG32(NRF_GPIO_BASE + 0x508u)
#define GPIO_DIRSET CM_REG32(NRF_GPIO_BASE + 0x518u)
#define GPIO_PIN_CNF(pin) CM_REG32(NRF_GPIO_BASE + 0x700u + 4u * (pin))
#define NRF_UART0_BASE 0x40002000u
#define UART0_TASKS_STARTRX CM_REG32(NRF_UART0_BASE + 0x000u)
#define UART0_TASKS_STARTTX CM_REG32(NRF_UART0_BASE + 0x008u)
#define UART0_EVENTS_RXDRDY CM_REG32(NRF_UART0_BASE + 0x108u)
#define UART0_EVENTS_TXDRDY CM_REG32(NRF_UART0_BASE + 0x11Cu)
#define UART0_EVENTS_ERROR CM_REG32(NRF_UART0_BASE + 0x124u)
#define UART0_INTENSET CM_REG32(NRF_UART0_BASE + 0x304u)
#define UART0_ERRORSRC CM_REG32(NRF_UART0_BASE + 0x480u)
#define UART0_ENABLE CM_REG32(NRF_UART0_BASE + 0x500u)
#define UART0_PSELRTS CM_REG32(NRF_UART0_BASE + 0x508u)
#define UART0_PSELTXD CM_REG32(NRF_UART0_BASE + 0x50Cu)
#define UART0_PSELCTS CM_REG32(NRF_UART0_BASE + 0x510u)
#define UART0_PSELRXD CM_REG32(NRF_UART0_BASE + 0x514u)
#define UART0_RXD CM_REG32(NRF_UART0_BASE + 0x518u)
#define UART0_TXD CM_REG32(NRF_UART0_BASE + 0x51Cu)
#define UART0_BAUDRATE CM_REG32(NRF_UART0_BASE + 0x524u)
#define UART0_CONFIG CM_REG32(NRF_UART0_BASE + 0x56Cu)
#define UART_ENABLE_ENABLED 4u
#define UART_INTEN_RXDRDY (1u << 2)
#define UART_PSEL_DISCONNECTED 0xFFFFFFFFu
/* the crystal's start-up is 0.8 ms typ.; bounded, so that a missing crystal
 * leaves the UART on the RC oscillator instead of hanging the start-up */
#define HFCLK_START_POLLS 100000u

static dat_link_ring_t ring;

void UART0RX_Handler(void);

void UART0RX_Handler(void)
{
    /* clear the event before reading RXD (RM 29.5): a byte that arrives
     * meanwhile raises it again */
    while (UART0_EVENTS_RXDRDY != 0u) {
        UART0_EVENTS_RXDRDY = 0u;
        dat_link_ring_push(&ring, (uint8_t)UART0_RXD);
    }
    if (UART0_EVENTS_ERROR != 0u) { /* overrun/framing: the frame checksum drops the bytes */
        UART0_EVENTS_ERROR = 0u;
        UART0_ERRORSRC = UART0_ERRORSRC; /* write 1 to clear */
    }
}

void dat_link_init(void)
{
    CLOCK_EVENTS_HFCLKSTARTED = 0u;
    CLOCK_TASKS_HFCLKSTART = 1u; /* the UART's baud rate needs the crystal, not the RC oscillator */
    for (uint32_t i = 0; i < HFCLK_START_POLLS && CLOCK_EVENTS_HFCLKSTARTED == 0u; ++i) {
    }
    GPIO_OUTSET = 1u << DAT_LINK_NRF51_TXD_PIN; /* TXD idles high */
    GPIO_DIRSET = 1u << DAT_LINK_NRF51_TXD_PIN;
    /* RXD a GPIO input with its input buffer connected, no pull (the reference manual's
     * UART pin table: RXD input, TXD output 1; PIN_CNF's reset value 2 has the buffer
     * disconnected), as Nordic's drivers set it. QEMU does not model it: untested on a chip. */
    GPIO_PIN_CNF(DAT_LINK_NRF51_RXD_PIN) = 0u;
    UART0_PSELTXD = DAT_LINK_NRF51_TXD_PIN;
    UART0_PSELRXD = DAT_LINK_NRF51_RXD_PIN;
    UART0_PSELRTS = UART_PSEL_DISCONNECTED;
    UART0_PSELCTS = UART_PSEL_DISCONNECTED;
    UART0_CONFIG = 0u; /* no parity, no flow control */
    UART0_BAUDRATE = DAT_LINK_NRF51_BAUDRATE;
    UART0_ENABLE = UART_ENABLE_ENABLED;
    UART0_EVENTS_RXDRDY = 0u;
    UART0_EVENTS_TXDRDY = 0u;
    UART0_INTENSET = UART_INTEN_RXDRDY;
    UART0_TASKS_STARTRX = 1u;
    UART0_TASKS_STARTTX = 1u;
    /* ARMv6-M: the NVIC priority registers take word accesses only */
    NVIC_IPR_WORD(CM_UART0_RX_IRQ / 4u) &= ~(0xFFu << (8u * (CM_UART0_RX_IRQ % 4u))); /* highest */
    NVIC_ISER0 = 1u << CM_UART0_RX_IRQ;
}

size_t dat_link_read(uint8_t *buf, size_t max)
{
    return dat_link_ring_read(&ring, buf, max);
}

void dat_link_write(const uint8_t *buf, size_t n)
{
    for (size_t i = 0; i < n; ++i) {
        UART0_TXD = buf[i];
        while (UART0_EVENTS_TXDRDY == 0u) {
        }
        UART0_EVENTS_TXDRDY = 0u;
    }
}
