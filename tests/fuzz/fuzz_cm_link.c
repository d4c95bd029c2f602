/*
 * fuzz_cm_link - the Cortex-M port's receive path on the host: the input is
 * the byte stream arriving on the agent's link (dat_link_read), fed by
 * dat_cm_task_tick() through the frame parser (dat_frame.c) into
 * dat_cm_task_on_payload() (sensor/filter decode, checks, the core step in
 * the arithmetic of the build; fixed point as on the Cortex-M3 where
 * dat_fixed.h exists).
 *
 * Input: byte 0 selects the configuration (algorithm, latched or fixed run
 * id, p); the rest is the link stream, delivered in bursts whose lengths come
 * from the stream position, one burst per tick.  Every frame the task sends
 * is parsed back and decoded: it must be a valid frame of hello, filter or
 * command.
 *
 * Built with -DFUZZ_CM_PAYLOAD (target cm_payload) the input after bytes 0
 * (configuration) and 1 (split) is one or two payloads handed straight to dat_cm_task_on_payload(), the task's public
 * entry point for a received message, without the frame layer in front.
 *
 * lcm-gen's decoders allocate from the port's own arena (lcm_arena.c, linked
 * in; cm_arena_host.h sends their malloc there).
 */
#include <string.h>

#include "dat_cm.h"
#include "dat_command_t.h"
#include "dat_filter_t.h"
#include "dat_frame.h"
#include "dat_hello_t.h"
#include "dat_link.h"
#include "fuzz_common.h"


/* ------------------------------------------------------------ the link */
static const uint8_t *in_data;
static size_t in_len, in_pos, burst_left;
static dat_frame_rx_t tx_rx; /* parses what the task sends */
static unsigned frames_sent;

void dat_link_init(void) {}

size_t dat_link_read(uint8_t *buf, size_t max)
{
    size_t n = in_len - in_pos;
    if (n > burst_left) {
        n = burst_left;
    }
    if (n > max) {
        n = max;
    }
    memcpy(buf, in_data + in_pos, n);
    in_pos += n;
    burst_left -= n;
    return n;
}

static void check_sent_payload(const uint8_t *p, uint16_t len)
{
    FUZZ_ASSERT(len >= 8);
    dat_hello_t h;
    dat_filter_t f;
    dat_command_t c;
    if (dat_filter_t_decode(p, 0, len, &f) == (int)len || dat_command_t_decode(p, 0, len, &c) == (int)len) {
        return;
    }
    dat_lcm_arena_reset(); /* hello's neighbor[] comes from the arena too */
    FUZZ_ASSERT(dat_hello_t_decode(p, 0, len, &h) == (int)len);
    dat_lcm_arena_reset();
}

void dat_link_write(const uint8_t *buf, size_t n)
{
    size_t frames = 0;
    for (size_t i = 0; i < n; ++i) {
        uint16_t len = dat_frame_rx_feed(&tx_rx, buf[i]);
        if (len > 0) {
            check_sent_payload(tx_rx.payload, len);
            frames++;
        }
    }
    FUZZ_ASSERT(frames == 1 && tx_rx.errors == 0); /* one whole valid frame per write */
    frames_sent++;
}

static dat_cm_task_t task;

int LLVMFuzzerTestOneInput(const uint8_t *data, size_t size)
{
    if (size < 1 || size > FUZZ_MAX_MSG) {
        return 0;
    }
    const uint8_t sel = data[0];
    dat_cm_config_t cfg;
    memset(&cfg, 0, sizeof cfg);
    cfg.run = (sel & 2u) ? -1 : 7;
    cfg.agent_id = 0;
    cfg.neighbor_id[0] = 1;
    cfg.neighbor_id[1] = 3;
    cfg.core.algorithm = (sel & 1u) ? DAT_ALG2_INI_FREE : DAT_ALG1_VEL_FREE;
    cfg.core.dim = (uint8_t)(1u + (sel >> 2) % 3u);
    cfg.core.num_neighbors = 2;
    cfg.core.alpha = dat_from_double(20.0);
    cfg.core.beta = dat_from_double(400.0);
    cfg.core.gamma = dat_from_double(5.0);
    cfg.core.kappa = dat_from_double(1.0);
    cfg.core.dt = dat_from_double(0.001);
    cfg.core.boundary_eps = dat_from_double((sel & 16u) ? 0.01 : 0.0);
    FUZZ_ASSERT(dat_cm_task_init(&task, &cfg) == DAT_OK);
    dat_frame_rx_init(&tx_rx);
    frames_sent = 0;

#ifdef FUZZ_CM_PAYLOAD
    /* Byte 1: length of the first of two payloads (0: a single one), so that a
     * sensor of step 0 can move the task on before a filter arrives. */
    if (size < 2) {
        return 0;
    }
    const uint8_t *p1 = data + 2;
    size_t len = size - 2u;
    size_t l1 = (data[1] == 0 || data[1] > len) ? len : data[1];
    const uint8_t *p2 = p1 + l1;
    size_t l2 = len - l1;
    if (l1 > 0 && l1 <= 0xffffu) {
        uint8_t *copy = malloc(l1); /* exactly the payload: ASan sees any overread */
        memcpy(copy, p1, l1);
        dat_cm_task_on_payload(&task, copy, (uint16_t)l1);
        free(copy);
    }
    if (l2 > 0 && l2 <= 0xffffu) {
        dat_cm_task_on_payload(&task, p2, (uint16_t)l2);
    }
    FUZZ_ASSERT(task.cfg.core.num_neighbors == 2);
    return 0;
#endif
    in_data = data + 1;
    in_len = size - 1;
    in_pos = 0;
    unsigned ticks = 0;
    while (in_pos < in_len || ticks == 0) {
        /* burst: 1..64 bytes, from the data itself (deterministic) */
        burst_left = 1u + (in_pos < in_len ? in_data[in_pos] % 64u : 0u);
        dat_cm_task_tick(&task);
        ticks++;
        FUZZ_ASSERT(ticks <= in_len + 1u);
    }
    FUZZ_ASSERT(task.step >= 0);
    FUZZ_ASSERT(task.cfg.core.num_neighbors == 2);
    return 0;
}
