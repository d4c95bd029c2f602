/*
 * dat_cm_port.c - the periodic task: one period of the one agent task of
 * this MCU per tick exception. The tick is SysTick on MPS2 (M3, M4F) and
 * TIMER1 on the nRF51822 (M0), whose core has no SysTick (cm_regs.h).
 */
#include "cm_regs.h"
#include "dat_cm.h"

dat_cm_task_t dat_cm_the_task;

#if defined(DAT_CM_BOARD_NRF51)
void TickTimer_Handler(void);

void TickTimer_Handler(void)
{
    NRF_TIMER_EVENTS_COMPARE0(NRF_TIMER1_BASE) = 0u;
    /* read back: the clear reaches the peripheral before the exception
     * returns, or the interrupt is taken again at once */
    (void)NRF_TIMER_EVENTS_COMPARE0(NRF_TIMER1_BASE);
    dat_cm_task_tick(&dat_cm_the_task);
}

void dat_cm_pend_tick(void)
{
    NVIC_ISPR0 = 1u << CM_TICK_IRQ;
}

/* TIMER1 at period_cycles of the 16 MHz clock: the smallest prescaler that
 * divides the period exactly into a 16-bit compare value. */
static dat_err_t start_tick(uint32_t period_cycles)
{
    /* lowest priority (ARMv6-M: 2 bits, word access): the link's receive
     * interrupt must be able to preempt a control step, or bytes are lost;
     * enabled also without a period, for dat_cm_pend_tick */
    NVIC_IPR_WORD(CM_TICK_IRQ / 4u) |= 0xFFu << (8u * (CM_TICK_IRQ % 4u));
    NVIC_ISER0 = 1u << CM_TICK_IRQ;
    if (period_cycles == 0u) {
        return DAT_OK;
    }
    uint32_t prescaler = 0u;
    while (prescaler < NRF_TIMER_MAX_PRESCALER &&
           ((period_cycles >> prescaler) > NRF_TIMER_MAX_COUNT || (period_cycles & ((1u << prescaler) - 1u)) != 0u)) {
        prescaler++;
    }
    const uint32_t count = period_cycles >> prescaler;
    if (count == 0u || count > NRF_TIMER_MAX_COUNT || (count << prescaler) != period_cycles) {
        return DAT_ERR_DT; /* no exact 16-bit period: refused, not run at another rate */
    }
    NRF_TIMER_TASKS_STOP(NRF_TIMER1_BASE) = 1u;
    NRF_TIMER_MODE(NRF_TIMER1_BASE) = 0u;
    NRF_TIMER_BITMODE(NRF_TIMER1_BASE) = 0u;
    NRF_TIMER_PRESCALER(NRF_TIMER1_BASE) = prescaler;
    NRF_TIMER_CC0(NRF_TIMER1_BASE) = count; /* COMPARE0 at count, then CLEAR: a period of count ticks */
    NRF_TIMER_SHORTS(NRF_TIMER1_BASE) = 1u;
    NRF_TIMER_EVENTS_COMPARE0(NRF_TIMER1_BASE) = 0u;
    NRF_TIMER_INTENSET(NRF_TIMER1_BASE) = 1u << 16;
    NRF_TIMER_TASKS_CLEAR(NRF_TIMER1_BASE) = 1u;
    NRF_TIMER_TASKS_START(NRF_TIMER1_BASE) = 1u;
    return DAT_OK;
}
#else
void SysTick_Handler(void);

void SysTick_Handler(void)
{
    dat_cm_task_tick(&dat_cm_the_task);
}

void dat_cm_pend_tick(void)
{
    SCB_ICSR = SCB_ICSR_PENDSTSET;
}

static dat_err_t start_tick(uint32_t period_cycles)
{
    /* SysTick at the lowest priority: the link's receive interrupt must be
     * able to preempt a control step, or bytes are lost. */
    SCB_SHPR3 = (SCB_SHPR3 & 0x00FFFFFFu) | (0xFFu << 24);
    if (period_cycles == 0u) {
        return DAT_OK;
    }
    /* RVR = period - 1 in 1..2^24 - 1: a longer period does not fit SysTick's 24 bits,
     * and RVR = 0 (a period of 1 cycle) never fires (ARMv7-M ARM B3.3.1): both refused,
     * not run at another rate or not at all (period 1 wraps to 2^32 - 1 here) */
    if (period_cycles - 2u > SYST_MAX_RELOAD - 1u) {
        return DAT_ERR_DT;
    }
    SYST_RVR = period_cycles - 1u;
    SYST_CVR = 0u;
    SYST_CSR = SYST_CSR_CLKSOURCE | SYST_CSR_TICKINT | SYST_CSR_ENABLE;
    return DAT_OK;
}
#endif

dat_err_t dat_cm_start(const dat_cm_config_t *cfg, uint32_t period_cycles)
{
    const dat_err_t err = dat_cm_task_init(&dat_cm_the_task, cfg);
    if (err != DAT_OK) {
        return err;
    }
    return start_tick(period_cycles);
}
