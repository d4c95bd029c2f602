/*
 * dat_cm_port.c - the SysTick-driven periodic task: SysTick_Handler runs one
 * period of the one agent task of this MCU.
 */
#include "cm_regs.h"
#include "dat_cm.h"

dat_cm_task_t dat_cm_the_task;

void SysTick_Handler(void);

void SysTick_Handler(void)
{
    dat_cm_task_tick(&dat_cm_the_task);
}

dat_err_t dat_cm_start(const dat_cm_config_t *cfg, uint32_t period_cycles)
{
    const dat_err_t err = dat_cm_task_init(&dat_cm_the_task, cfg);
    if (err != DAT_OK) {
        return err;
    }
    /* SysTick at the lowest priority: the link's receive interrupt must be
     * able to preempt a control step, or bytes are lost. */
    SCB_SHPR3 = (SCB_SHPR3 & 0x00FFFFFFu) | (0xFFu << 24);
    if (period_cycles > 0u && period_cycles - 1u <= SYST_MAX_RELOAD) {
        SYST_RVR = period_cycles - 1u;
        SYST_CVR = 0u;
        SYST_CSR = SYST_CSR_CLKSOURCE | SYST_CSR_TICKINT | SYST_CSR_ENABLE;
    }
    return DAT_OK;
}
