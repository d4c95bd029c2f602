/*
 * replay_main.c - the QEMU replay test image.
 *
 * Replays the recorded paper case 1 inputs of agent 0 (gen_replay.c) through
 * the whole port - frames on the link, lcm-gen decode, the SysTick task, the
 * core, lcm-gen encode - and checks every filter and command message the
 * agent sends against the host build of the same core in the same
 * arithmetic, bit for bit; then the protocol phase (a repeated sensor while
 * waiting and when done, EVENT end, see dat_cm.h).  Exit code (SYS_EXIT_EXTENDED): 0 pass, 1 mismatch,
 * 2 protocol error, 3 fault.
 */
#include <string.h>

#include "cm_regs.h"
#include "dat_cm.h"
#include "dat_command_t.h"
#include "dat_filter_t.h"
#include "dat_link.h"
#include "link_membuf.h"
#include "replay_data.h"
#include "replay_harness.h"
#include "semihost.h"

static dat_frame_rx_t out_rx;
static uint32_t mismatches, protocol_errors, filters_seen, commands_seen;
static uint32_t max_ulp; /* largest distance in units of the last place (float) or LSB (fixed) */

/* Distance of two values of the core's arithmetic in ULP / LSB: the bit
 * patterns mapped to a monotonic integer line. */
static uint32_t ulp_distance(dat_replay_bits_t a, dat_replay_bits_t b)
{
#if defined(DAT_ARITH_FIXED)
    const int64_t d = (int64_t)a - (int64_t)b;
#else
    const int64_t ia = ((int32_t)a < 0) ? -(int64_t)(a & 0x7FFFFFFFu) : (int64_t)a;
    const int64_t ib = ((int32_t)b < 0) ? -(int64_t)(b & 0x7FFFFFFFu) : (int64_t)b;
    const int64_t d = ia - ib;
#endif
    const int64_t m = d < 0 ? -d : d;
    return m > (int64_t)UINT32_MAX ? UINT32_MAX : (uint32_t)m;
}

static uint64_t dbits(double d)
{
    uint64_t b;
    memcpy(&b, &d, sizeof(b));
    return b;
}

/* The message carries dat_to_double(x): compare with the expected x exactly. */
static void check(uint32_t k, const char *what, double got, dat_replay_bits_t want_bits)
{
    dat_real_t want;
    memcpy(&want, &want_bits, sizeof(want));
    if (dbits(got) != dbits(dat_to_double(want))) {
        dat_real_t got_r = dat_from_double(got);
        dat_replay_bits_t got_bits;
        memcpy(&got_bits, &got_r, sizeof(got_bits));
        const uint32_t ulp = ulp_distance(got_bits, want_bits);
        max_ulp = ulp > max_ulp ? ulp : max_ulp;
        if (mismatches < 8) {
            sh_puts("MISMATCH step ");
            sh_put_u32(k);
            sh_puts(" ");
            sh_puts(what);
            sh_puts(": target ");
            sh_put_hex32((uint32_t)got_bits);
            sh_puts(" host ");
            sh_put_hex32((uint32_t)want_bits);
            sh_puts("\n");
        }
        mismatches++;
    }
}

/* The next complete frame the port sent (its payload is out_rx.payload), as
 * its length, or 0 when everything sent so far is consumed. */
static uint16_t next_output_frame(void)
{
    static uint8_t chunk[64];
    static size_t n, i;
    for (;;) {
        while (i < n) {
            const uint16_t len = dat_frame_rx_feed(&out_rx, chunk[i++]);
            if (len != 0) {
                return len;
            }
        }
        n = membuf_tx_pop(chunk, sizeof(chunk));
        i = 0;
        if (n == 0) {
            return 0;
        }
    }
}

static void drain_outputs(uint32_t k)
{
    uint16_t len;
    while ((len = next_output_frame()) > 0) {
        dat_filter_t f;
        dat_command_t c;
        if (dat_filter_t_decode(out_rx.payload, 0, len, &f) > 0) {
            filters_seen++;
            if (f.step != (int64_t)k || f.agent != 0 || f.run != REPLAY_RUN) {
                protocol_errors++;
            }
            check(k, "filter w[0]", f.w[0], replay_expected(k, 0));
            check(k, "filter w[1]", f.w[1], replay_expected(k, 1));
        } else if (dat_command_t_decode(out_rx.payload, 0, len, &c) > 0) {
            commands_seen++;
            if (c.step != (int64_t)k || c.agent != 0 || c.status != 0 || c.rejected != 0) {
                protocol_errors++;
            }
            check(k, "command w[0]", c.w[0], replay_expected(k, 0));
            check(k, "command w[1]", c.w[1], replay_expected(k, 1));
            check(k, "command u[0]", c.u[0], replay_expected(k, 2));
            check(k, "command u[1]", c.u[1], replay_expected(k, 3));
        } else {
            protocol_errors++; /* e.g. a hello: the plant was already running */
        }
    }
}

/* ---------------------------------------------------------------- protocol phase
 * After the replay: the POSIX port's idempotent answers to a repeated sensor
 * message (status 1 while waiting for neighbours, the same command once done)
 * and EVENT end.  Outputs collected here, checked against the host values. */
#define PROTO_MAX 4
static dat_filter_t proto_f[PROTO_MAX];
static dat_command_t proto_c[PROTO_MAX];
static uint32_t proto_nf, proto_nc, proto_other;

static void proto_tick(void)
{
    proto_nf = proto_nc = proto_other = 0;
    replay_run_tick();
    uint16_t len;
    while ((len = next_output_frame()) > 0) {
        if (proto_nf < PROTO_MAX && dat_filter_t_decode(out_rx.payload, 0, len, &proto_f[proto_nf]) > 0) {
            proto_nf++;
        } else if (proto_nc < PROTO_MAX &&
                   dat_command_t_decode(out_rx.payload, 0, len, &proto_c[proto_nc]) > 0) {
            proto_nc++;
        } else {
            proto_other++;
        }
    }
}

static void proto_expect(int ok, const char *what)
{
    if (!ok) {
        sh_puts("PROTOCOL ");
        sh_puts(what);
        sh_puts("\n");
        protocol_errors++;
    }
}

/* Step k = last replay step, run in parts; then a repeat of it; then EVENT. */
static void protocol_phase(uint32_t k)
{
    const dat_real_t zero = dat_zero();
    /* sensor alone: the filter w(k), no command yet */
    proto_expect(replay_push_sensor(k), "push");
    proto_tick();
    proto_expect(proto_nf == 1 && proto_nc == 0 && proto_other == 0, "sensor alone: one filter");
    /* the same sensor again while waiting: filter again + command status 1, u = 0 */
    proto_expect(replay_push_sensor(k), "push");
    proto_tick();
    proto_expect(proto_nf == 1 && proto_nc == 1 && proto_other == 0, "repeat while waiting: filter + command");
    if (proto_nf == 1 && proto_nc == 1) {
        const dat_command_t *c = &proto_c[0];
        proto_expect(c->step == (int64_t)k && c->status == DAT_CM_STATUS_WAITING, "waiting: status 1");
        proto_expect(c->u[0] == dat_to_double(zero) && c->u[1] == dat_to_double(zero), "waiting: u = 0");
        check(k, "waiting filter w[0]", proto_f[0].w[0], replay_expected(k, 0));
        check(k, "waiting command w[0]", c->w[0], replay_expected(k, 0));
        check(k, "waiting command w[1]", c->w[1], replay_expected(k, 1));
    }
    /* the neighbours' filters: the step runs, command status 0 */
    proto_expect(replay_push_filters(k), "push");
    proto_tick();
    proto_expect(proto_nf == 0 && proto_nc == 1 && proto_other == 0, "filters: one command");
    if (proto_nc == 1) {
        proto_expect(proto_c[0].status == 0 && proto_c[0].step == (int64_t)k, "step done: status 0");
        check(k, "command u[0]", proto_c[0].u[0], replay_expected(k, 2));
        check(k, "command u[1]", proto_c[0].u[1], replay_expected(k, 3));
    }
    /* the sensor of the step just done again: the same filter and command */
    proto_expect(replay_push_sensor(k), "push");
    proto_tick();
    proto_expect(proto_nf == 1 && proto_nc == 1 && proto_other == 0, "repeat when done: filter + command");
    if (proto_nf == 1 && proto_nc == 1) {
        proto_expect(proto_c[0].status == 0 && proto_c[0].step == (int64_t)k, "repeat: status 0, step k");
        check(k, "repeat filter w[1]", proto_f[0].w[1], replay_expected(k, 1));
        check(k, "repeat command u[0]", proto_c[0].u[0], replay_expected(k, 2));
        check(k, "repeat command u[1]", proto_c[0].u[1], replay_expected(k, 3));
    }
    /* EVENT end of another run: rejected, nothing stops; of our run: stopped */
    const int32_t rejected0 = dat_cm_the_task.rejected;
    proto_expect(replay_push_event(REPLAY_RUN + 1, "end"), "push");
    proto_tick();
    proto_expect(dat_cm_the_task.stopped == 0 && dat_cm_the_task.rejected == rejected0 + 1,
                 "event of another run: rejected");
    proto_expect(replay_push_event(REPLAY_RUN, "end"), "push");
    proto_tick();
    proto_expect(dat_cm_the_task.stopped == 1, "event end: stopped");
    /* after the end: a sensor of the next step is ignored (no output, not counted) */
    proto_expect(replay_push_sensor(k), "push");
    proto_tick();
    proto_expect(proto_nf == 0 && proto_nc == 0 && proto_other == 0 &&
                     dat_cm_the_task.rejected == rejected0 + 1,
                 "after end: ignored");
}

/* what, then got: a register's value, or (error) a dat_err_t */
static void tick_fail(const char *what, uint32_t period, uint32_t got, int error)
{
    sh_puts("replay: dat_cm_start(period ");
    sh_put_u32(period);
    sh_puts(" cycles): ");
    sh_puts(what);
    sh_puts(" ");
    if (error) {
        sh_put_i32((int32_t)got);
    } else {
        sh_put_u32(got);
    }
    sh_puts("\n");
    sh_exit(2);
}

#if !defined(DAT_CM_BOARD_NRF51)
/* SysTick: period_cycles -> RVR = period - 1, counting on the processor clock,
 * interrupt on, at the lowest priority; periods it cannot make refused. All
 * with interrupts masked, the timer stopped after each start and its
 * exception unpended at the end (a failure is printed, not an interrupt storm). */
__attribute__((noinline)) static void tick_config_checks(const dat_cm_config_t *cfg)
{
    /* the implemented priority bits: PendSV's byte (31:24 is SysTick's) written all ones */
    const uint32_t shpr3 = SCB_SHPR3;
    SCB_SHPR3 = shpr3 | 0x00FF0000u;
    const uint32_t prio_mask = (SCB_SHPR3 >> 16) & 0xFFu;
    SCB_SHPR3 = shpr3 & 0x00FFFFFFu; /* SysTick at the highest: dat_cm_start must lower it */
    __asm volatile("cpsid i" ::: "memory");
    /* 1 cycle: RVR 0 never fires; 2^24 + 1: RVR beyond 24 bits */
    static const uint32_t refused[] = {1u, (1u << 24) + 1u, 0x80000000u, 0xFFFFFFFFu};
    for (unsigned k = 0; k < sizeof refused / sizeof refused[0]; ++k) {
        const dat_err_t e = dat_cm_start(cfg, refused[k]);
        SYST_CSR = 0u;
        if (e != DAT_ERR_DT) {
            tick_fail("a period SysTick cannot make, not refused: error", refused[k], (uint32_t)e, 1);
        }
    }
    static const uint32_t made[] = {2u, CM_SYSCLK_HZ / 1000u, 1u << 24};
    for (unsigned k = 0; k < sizeof made / sizeof made[0]; ++k) {
        const dat_err_t e = dat_cm_start(cfg, made[k]);
        const uint32_t rvr = SYST_RVR, csr = SYST_CSR;
        SYST_CSR = 0u;
        if (e != DAT_OK) {
            tick_fail("refused: error", made[k], (uint32_t)e, 1);
        }
        if (rvr != made[k] - 1u) {
            tick_fail("SYST_RVR is", made[k], rvr, 0);
        }
        const uint32_t want = SYST_CSR_CLKSOURCE | SYST_CSR_TICKINT | SYST_CSR_ENABLE;
        if ((csr & 7u) != want) {
            tick_fail("SYST_CSR (bits 2:0) is", made[k], csr & 7u, 0);
        }
        if (((SCB_SHPR3 >> 24) & 0xFFu) != prio_mask) {
            tick_fail("SysTick's priority is not the lowest: SHPR3[31:24] is", made[k], SCB_SHPR3 >> 24, 0);
        }
        SCB_SHPR3 &= 0x00FFFFFFu;
    }
    SCB_ICSR = 1u << 25; /* PENDSTCLR */
    __asm volatile("cpsie i" ::: "memory");
    SCB_SHPR3 = shpr3;
}
#else
/* TIMER1: period_cycles of the 16 MHz clock -> the smallest prescaler that makes
 * it an exact 16-bit compare value (1 cycle is CC0 = 1: a period TIMER1 makes,
 * unlike SysTick); periods it cannot make refused. All with interrupts masked,
 * the timer stopped after each start and its interrupt unpended at the end. */
__attribute__((noinline)) static void tick_config_checks(const dat_cm_config_t *cfg)
{
    __asm volatile("cpsid i" ::: "memory");
    static const uint32_t refused[] = {0xFFFFu + 2u, 0x10000u << 9, (0xFFFFu << 9) + 256u, 0xFFFFFFFFu};
    for (unsigned k = 0; k < sizeof refused / sizeof refused[0]; ++k) {
        const dat_err_t e = dat_cm_start(cfg, refused[k]);
        NRF_TIMER_TASKS_STOP(NRF_TIMER1_BASE) = 1u;
        if (e != DAT_ERR_DT) {
            tick_fail("a period TIMER1 cannot make, not refused: error", refused[k], (uint32_t)e, 1);
        }
    }
    /* period, prescaler, compare */
    static const uint32_t made[][3] = {
        {1u, 0u, 1u},          {CM_SYSCLK_HZ / 1000u, 0u, 16000u}, {0xFFFFu, 0u, 0xFFFFu},
        {0x10000u, 1u, 0x8000u}, {0x1FFFEu, 1u, 0xFFFFu},          {0xFFFFu << 9, 9u, 0xFFFFu},
    };
    for (unsigned k = 0; k < sizeof made / sizeof made[0]; ++k) {
        const dat_err_t e = dat_cm_start(cfg, made[k][0]);
        const uint32_t pre = NRF_TIMER_PRESCALER(NRF_TIMER1_BASE), cc = NRF_TIMER_CC0(NRF_TIMER1_BASE);
        const uint32_t shorts = NRF_TIMER_SHORTS(NRF_TIMER1_BASE);
        NRF_TIMER_TASKS_STOP(NRF_TIMER1_BASE) = 1u;
        NRF_TIMER_EVENTS_COMPARE0(NRF_TIMER1_BASE) = 0u;
        if (e != DAT_OK) {
            tick_fail("refused: error", made[k][0], (uint32_t)e, 1);
        }
        if (pre != made[k][1]) {
            tick_fail("PRESCALER is", made[k][0], pre, 0);
        }
        if (cc != made[k][2]) {
            tick_fail("CC0 is", made[k][0], cc, 0);
        }
        if ((shorts & 1u) != 1u) {
            tick_fail("SHORTS (COMPARE0 -> CLEAR) is", made[k][0], shorts, 0);
        }
    }
    CM_REG32(0xE000E280u) = 1u << CM_TICK_IRQ; /* NVIC_ICPR0: unpend */
    __asm volatile("cpsie i" ::: "memory");
}
#endif

int main(void)
{
    dat_cm_config_t cfg;
    replay_case1_config(&cfg);
    dat_link_init();
    dat_frame_rx_init(&out_rx);
    tick_config_checks(&cfg);
    if (dat_cm_start(&cfg, 0) != DAT_OK) {
        sh_puts("replay: dat_cm_start failed\n");
        sh_exit(2);
    }
    /* the last step is run by protocol_phase, in parts */
    for (uint32_t k = 0; k + 1u < DAT_REPLAY_STEPS; ++k) {
        /* Every third step the neighbours' filters arrive before the sensor. */
        if (!replay_push_step(k, k % 3u == 1u)) {
            sh_puts("replay: link buffer full\n");
            sh_exit(2);
        }
        replay_run_tick();
        drain_outputs(k);
    }
    if (filters_seen != DAT_REPLAY_STEPS - 1u || commands_seen != DAT_REPLAY_STEPS - 1u ||
        dat_cm_the_task.rejected != 0 || dat_cm_the_task.rx.errors != 0 || out_rx.errors != 0) {
        protocol_errors++;
    }
    protocol_phase(DAT_REPLAY_STEPS - 1u);
    filters_seen += 1u; /* the last step's, checked by protocol_phase */
    commands_seen += 1u;
    sh_puts("replay (" DAT_REPLAY_ARITH ", " DAT_ARITH_NAME " core): steps ");
    sh_put_u32(DAT_REPLAY_STEPS);
    sh_puts(" filters ");
    sh_put_u32(filters_seen);
    sh_puts(" commands ");
    sh_put_u32(commands_seen);
    sh_puts(" mismatches ");
    sh_put_u32(mismatches);
    sh_puts(" protocol_errors ");
    sh_put_u32(protocol_errors);
    sh_puts(" max_ulp ");
    sh_put_u32(max_ulp);
    sh_puts(" saturations ");
    sh_put_u32((uint32_t)dat_cm_the_task.agent.saturations);
    sh_puts("\nstack: used ");
    sh_put_u32(dat_cm_stack_used());
    sh_puts(" of ");
    sh_put_u32(dat_cm_stack_size());
    sh_puts(" bytes\n");
    const int pass = mismatches == 0 && protocol_errors == 0;
    sh_puts(pass ? "replay: PASS (bit-exact with the host build)\n" : "replay: FAIL\n");
    sh_exit(pass ? 0u : (mismatches ? 1u : 2u));
}
