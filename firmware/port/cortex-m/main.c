/*
 * main.c - the production image: agent DAT_CM_AGENT_ID of a DAT_CM_RING_N
 * agent ring (paper case 1 by default), Algorithm 1, p = 2, at
 * DAT_CM_RATE_HZ, on the board's UART0 link (link_uart_cmsdk.c on MPS2,
 * link_uart_nrf51.c on the nRF51).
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

/* The configuration: a zeroed static (.bss) with the fields set one by one;
 * an initialiser of a local would zero it with memset, whose 160 B the M3's
 * flash does not have (the task zeroes its state without it too). */
static dat_cm_config_t cfg;

int main(void)
{
    /* Paper case 1 gains (Algorithm 1): alpha 20, beta 400, gamma 5, dt = 1/rate. */
    cfg.run = -1;
    cfg.agent_id = DAT_CM_AGENT_ID;
    cfg.neighbor_id[0] = DAT_CM_NB_LO;
    cfg.neighbor_id[1] = DAT_CM_NB_HI;
    cfg.core.algorithm = DAT_ALG1_VEL_FREE;
    cfg.core.dim = 2;
    cfg.core.num_neighbors = 2;
    cfg.core.alpha = dat_from_double(20.0);
    cfg.core.beta = dat_from_double(400.0);
    cfg.core.gamma = dat_from_double(5.0);
    cfg.core.kappa = dat_from_double(1.0);
    cfg.core.dt = dat_from_double(1.0 / DAT_CM_RATE_HZ);
    cfg.core.dt_fine = dat_dt_from_double(1.0 / DAT_CM_RATE_HZ); /* Q0.31 in fixed point */
    cfg.core.boundary_eps = dat_zero();
    dat_link_init();
    /* the period in whole clock cycles: a rate that does not divide the clock would run
     * at another rate than asked (300 Hz on MPS2's 25 MHz: 300.0012 Hz) */
    _Static_assert(DAT_CM_RATE_HZ > 0u && CM_SYSCLK_HZ % DAT_CM_RATE_HZ == 0u,
                   "DAT_CM_RATE_HZ must divide the core clock CM_SYSCLK_HZ");
    if (dat_cm_start(&cfg, CM_SYSCLK_HZ / DAT_CM_RATE_HZ) != DAT_OK) {
        dat_cm_fault(0);
    }
    for (;;) {
        cm_wfi(); /* everything happens in the tick's handler and UART0RX_Handler */
    }
}
