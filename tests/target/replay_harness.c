/*
 * replay_harness.c - plant and neighbour side of the link for the replay.
 */
#include "replay_harness.h"

#include <string.h>

#include "cm_regs.h"
#include "dat_event_t.h"
#include "dat_filter_t.h"
#include "dat_sensor_t.h"
#include "link_membuf.h"
#include "replay_data.h"

void replay_case1_config(dat_cm_config_t *cfg)
{
    memset(cfg, 0, sizeof(*cfg));
    cfg->run = REPLAY_RUN;
    cfg->agent_id = 0;
    cfg->neighbor_id[0] = 1;
    cfg->neighbor_id[1] = 9;
    cfg->core.algorithm = DAT_ALG1_VEL_FREE;
    cfg->core.dim = 2;
    cfg->core.num_neighbors = 2;
    cfg->core.alpha = dat_from_double(20.0);
    cfg->core.beta = dat_from_double(400.0);
    cfg->core.gamma = dat_from_double(5.0);
    cfg->core.kappa = dat_from_double(1.0);
    cfg->core.dt = dat_from_double(REPLAY_DT);
    cfg->core.dt_fine = dat_dt_from_double(REPLAY_DT); /* as the production image */
    cfg->core.boundary_eps = dat_zero();
    for (unsigned k = 0; k < DAT_MAX_DIM; ++k) {
        cfg->core.upsilon0[k] = dat_zero();
    }
}

double replay_input(uint32_t k, unsigned i)
{
    double d;
    memcpy(&d, &dat_replay_in[k][i], sizeof(d));
    return d;
}

static uint8_t frame[DAT_FRAME_OVERHEAD + DAT_FRAME_MAX_PAYLOAD];

static int push_filter(uint32_t k, int32_t from, unsigned in0)
{
    dat_filter_t m;
    m.run = REPLAY_RUN;
    m.step = k;
    m.agent = from;
    m.dim = 2;
    m.w[0] = replay_input(k, in0);
    m.w[1] = replay_input(k, in0 + 1);
    m.w[2] = 0.0;
    const int n = dat_filter_t_encode(frame, DAT_FRAME_HEADER, DAT_FRAME_MAX_PAYLOAD, &m);
    return n > 0 && membuf_rx_push(frame, dat_frame_seal(frame, (size_t)n));
}

static int push_sensor(uint32_t k)
{
    int32_t neighbor[2] = {1, 9};
    double row0[3] = {replay_input(k, 0), replay_input(k, 1), 0.0};
    double row1[3] = {replay_input(k, 2), replay_input(k, 3), 0.0};
    double *rows[2] = {row0, row1};
    dat_sensor_t m;
    memset(&m, 0, sizeof(m));
    m.run = REPLAY_RUN;
    m.step = k;
    m.t = (double)k * REPLAY_DT;
    m.agent = 0;
    m.dim = 2;
    m.num_neighbors = 2;
    m.neighbor = neighbor;
    m.rel_pos = rows;
    m.ar[0] = replay_input(k, 4);
    m.ar[1] = replay_input(k, 5);
    const int n = dat_sensor_t_encode(frame, DAT_FRAME_HEADER, DAT_FRAME_MAX_PAYLOAD, &m);
    return n > 0 && membuf_rx_push(frame, dat_frame_seal(frame, (size_t)n));
}

int replay_push_sensor(uint32_t k) { return push_sensor(k); }

int replay_push_filters(uint32_t k) { return push_filter(k, 1, 6) && push_filter(k, 9, 8); }

int replay_push_event(int32_t run, const char *kind)
{
    dat_event_t m;
    m.run = run;
    m.step = 0;
    m.kind = (char *)kind;
    m.reason = (char *)"";
    const int n = dat_event_t_encode(frame, DAT_FRAME_HEADER, DAT_FRAME_MAX_PAYLOAD, &m);
    return n > 0 && membuf_rx_push(frame, dat_frame_seal(frame, (size_t)n));
}

int replay_push_step(uint32_t k, int filters_first)
{
    if (filters_first) {
        return push_filter(k, 1, 6) && push_filter(k, 9, 8) && push_sensor(k);
    }
    return push_sensor(k) && push_filter(k, 1, 6) && push_filter(k, 9, 8);
}

void replay_run_tick(void)
{
    SCB_ICSR = SCB_ICSR_PENDSTSET;
    cm_dsb_isb(); /* the SysTick exception is taken here */
}
