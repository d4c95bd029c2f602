/*
 * main.c - the production image: agent DAT_CM_AGENT_ID of a DAT_CM_RING_N
 * agent ring (paper case 1 by default), Algorithm 1, p = 2, at
 * DAT_CM_RATE_HZ, on the MPS2 UART0 link.
 */
#include "cm_regs.h"
#include "dat_cm.h"
#include "dat_cm_board.h"
#include "dat_link.h"

#if DAT_CM_RING_N < 3
#error "DAT_CM_RING_N: a ring needs at least 3 agents (two distinct neighbours)"
#endif
/* N_i on the ring, ascending as the plant lists it in SENSOR */
#define DAT_CM_NB_A ((DAT_CM_AGENT_ID + 1) % DAT_CM_RING_N)
#define DAT_CM_NB_B ((DAT_CM_AGENT_ID + DAT_CM_RING_N - 1) % DAT_CM_RING_N)
#define DAT_CM_NB_LO (DAT_CM_NB_A < DAT_CM_NB_B ? DAT_CM_NB_A : DAT_CM_NB_B)
#define DAT_CM_NB_HI (DAT_CM_NB_A < DAT_CM_NB_B ? DAT_CM_NB_B : DAT_CM_NB_A)

int main(void)
{
    /* Paper case 1 gains (Algorithm 1): alpha 20, beta 400, gamma 5, dt = 1/rate. */
    dat_cm_config_t cfg = {
        .run = -1,
        .agent_id = DAT_CM_AGENT_ID,
        .neighbor_id = {DAT_CM_NB_LO, DAT_CM_NB_HI},
        .core = {
            .algorithm = DAT_ALG1_VEL_FREE,
            .dim = 2,
            .num_neighbors = 2,
            .alpha = dat_from_double(20.0),
            .beta = dat_from_double(400.0),
            .gamma = dat_from_double(5.0),
            .kappa = dat_from_double(1.0),
            .dt = dat_from_double(1.0 / DAT_CM_RATE_HZ),
            .dt_fine = dat_dt_from_double(1.0 / DAT_CM_RATE_HZ), /* Q0.31 in fixed point */
            .boundary_eps = dat_zero(),
        },
    };
    dat_link_init();
    if (dat_cm_start(&cfg, MPS2_SYSCLK_HZ / DAT_CM_RATE_HZ) != DAT_OK) {
        dat_cm_fault(0);
    }
    for (;;) {
        cm_wfi(); /* everything happens in SysTick_Handler and UART0RX_Handler */
    }
}
