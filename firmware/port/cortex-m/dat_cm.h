/*
 * dat_cm.h - the bare-metal Cortex-M port: one DAT agent as a SysTick-driven
 * periodic task talking LCM messages over a framed byte link (dat_link.h).
 *
 * Message flow per step k (Algorithm 1, the paper's two-phase step, dat.h):
 *   in:  dat_sensor_t (plant -> agent i), dat_filter_t w_j(k) (neighbours)
 *   out: dat_filter_t w_i(k) as soon as sensor k is in  (phase 1),
 *        dat_command_t u_i(k), w_i(k) once every w_j(k) is in (phase 2),
 *        dat_hello_t every DAT_CM_HELLO_TICKS ticks until sensor 0 arrives.
 * Neighbour filters may arrive before our own sensor message of the same
 * step; they are kept per neighbour slot until the step runs.
 *
 * As the POSIX port (firmware/port/posix/agent_main.c), the task answers a
 * repeated sensor message idempotently: a repeat of the step in progress
 * (still waiting for neighbours) gets our filter again and a dat_command_t
 * with status 1 ("alive, waiting for neighbours"; u = 0, w = w_i(k)); a
 * repeat of the step just done gets the same answer again: the filter (if it
 * went out: Algorithm 1, which alone communicates w) and the same command.
 * A message with a NaN or Inf in any of its doubles (also one the algorithm
 * does not read) is rejected: counted in `rejected`, not answered, not used;
 * of two FILTER(k) of one neighbour the first is kept; a FILTER of a
 * non-neighbour is rejected - the POSIX port's rules (README.md here,
 * "Messages the task rejects").
 * Wire values beyond the core's format are clamped and counted in the agent's
 * saturations (reported in every command).
 * A dat_event_t "end" or "abort" of our run stops the task (stopped = 1 or 2):
 * no more hellos, sensor and filter messages ignored.
 *
 * The task keeps all its state in dat_cm_task_t (caller-owned, no heap): the
 * only dynamic allocation, lcm-gen's decode of dat_sensor_t's variable-length
 * arrays, is served from a fixed arena reset per message (lcm_arena.c).
 */
#ifndef DAT_CM_H
#define DAT_CM_H

#include <stdint.h>

#include "dat/dat.h"
#include "dat_frame.h"
#include "dat_sensor_t.h"

#ifndef DAT_CM_HELLO_TICKS
#define DAT_CM_HELLO_TICKS 20u /* hello period in ticks (20 ms at 1 kHz) */
#endif

typedef struct {
    int32_t run;                              /* run id to accept; -1: latch the first sensor's */
    int32_t agent_id;                         /* i, 0-based */
    int32_t neighbor_id[DAT_MAX_NEIGHBORS];   /* N_i, ascending ids (the plant's rel_pos order) */
    dat_config_t core;                        /* core configuration (num_neighbors = |N_i|) */
} dat_cm_config_t;

typedef struct {
    dat_cm_config_t cfg;
    dat_agent_t agent;
    dat_sensors_t sensors;          /* step k's sensor data in the core's arithmetic */
    dat_neighbor_w_t neighbor_w;    /* w_j(k) by neighbour slot */
    dat_real_t w[DAT_MAX_DIM];      /* own w_i(k) (phase 1 result) */
    int64_t step;                   /* k, the step in progress */
    int32_t run;                    /* accepted run id (-1 until known) */
    uint32_t w_mask;                /* bit j: w_j(k) of neighbour slot j is in */
    int32_t w_run[DAT_MAX_NEIGHBORS]; /* the run of slot j's FILTER (any before the run is latched) */
    uint8_t w_sat[DAT_MAX_NEIGHBORS]; /* saturations of slot j's conversion while the run is not latched */
    uint8_t have_sensor;            /* phase 1 of step k done */
    int32_t status;                 /* dat_step of the last step done (dat_init before), for its repeats */
    int32_t rejected;               /* messages rejected (README.md, "Messages the task rejects"); sticks at INT32_MAX */
    uint32_t ticks;                 /* SysTick periods seen */
    dat_frame_rx_t rx;              /* incoming frame being assembled */
    uint8_t tx[DAT_FRAME_OVERHEAD + 96u]; /* outgoing frame (largest: dat_command_t, 85 B) */
    dat_sensor_t msg;               /* decoded sensor message (arrays in the LCM arena) */
    dat_real_t last_u[DAT_MAX_DIM]; /* u_i of the last step done (for a repeated sensor) */
    uint8_t last_filter;            /* its FILTER went out (w is that w_i) */
    uint8_t have_last;              /* a step is done: last_u, last_filter valid */
    uint8_t stopped;                /* 0 running, 1 EVENT end, 2 EVENT abort */
} dat_cm_task_t;

/* lcm-gen's fingerprint of dat_event_t (its __dat_event_t_get_hash(): the
 * base hash 0x2f4b1242f00f9841 rotated left by one).  The task reads events
 * in place, without lcm-gen's code, so it compares with this value instead
 * of linking the hash functions for it (80 B of the M3's flash);
 * tests/unit/test_ports.c checks it against lcm-gen's. */
#define DAT_CM_EVENT_HASH ((int64_t)0x5e962485e01f3082LL)

/* Command status "alive, waiting for the neighbours' filters" (POSIX port's). */
#define DAT_CM_STATUS_WAITING 1

/* Validates and stores cfg, resets the core.  Returns a dat_err_t. */
dat_err_t dat_cm_task_init(dat_cm_task_t *task, const dat_cm_config_t *cfg);

/* One period: drain the link, run whichever phase its messages allow. */
void dat_cm_task_tick(dat_cm_task_t *task);

/* Handles one received payload (an encoded LCM message); used by tick. */
void dat_cm_task_on_payload(dat_cm_task_t *task, const uint8_t *payload, uint16_t len);

/* dat_cm_port.c: the task instance driven by the tick (SysTick on MPS2,
 * TIMER1 on the nRF51, which has no SysTick). */
extern dat_cm_task_t dat_cm_the_task;
/* Initialises the task and starts the tick with the given period in core
 * clock cycles (0: the tick left stopped; it then runs only when pended by
 * software, dat_cm_pend_tick, as the replay image does). DAT_ERR_DT if the
 * period cannot be made exactly (SysTick: 1 cycle, which never ticks, or more
 * than 2^24 cycles; TIMER1: no prescaler 2^0..2^9 divides it into 16 bits). */
dat_err_t dat_cm_start(const dat_cm_config_t *cfg, uint32_t period_cycles);
/* Pends the tick exception (the task runs once, when it is taken). */
void dat_cm_pend_tick(void);

/* lcm_arena.c */
void dat_lcm_arena_reset(void);

/* startup_cm.c */
uint32_t dat_cm_stack_size(void);
uint32_t dat_cm_stack_used(void);             /* high-water mark from the stack paint */
void dat_cm_fault(uint32_t exception_number); /* weak; called on any unexpected exception */

#endif /* DAT_CM_H */
