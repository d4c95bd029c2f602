/*
 * dat-agent - one agent's firmware on POSIX: the portable core plus LCM.
 *
 * Lockstep step protocol (the agent's side; README "Step protocol"):
 *   1. receive SENSOR_<i> for step k (sensor data sampled at t_k)
 *   2. Algorithm 1: compute w_i(k) (dat_filter_output), publish FILTER_<i>(k),
 *      wait for FILTER_<j>(k) of every neighbour j (buffered if early)
 *   3. dat_step: u_i(k), ups_i(k+1); publish COMMAND_<i>(k)
 * Algorithm 2 skips step 2's communication.  Until step 0's sensor data
 * arrives the agent announces itself with HELLO every 20 ms (join handshake).
 * Idempotent retransmission: a repeated SENSOR(k) for a finished step k is
 * answered with the stored FILTER(k)/COMMAND(k); while waiting, the agent
 * re-publishes its FILTER(k) every retransmit period.  Nothing is computed
 * twice and no stale or missing value is ever used.
 */
#include <errno.h>
#include <getopt.h>
#include <lcm/lcm.h>
#include <math.h>
#include <poll.h>
#include <signal.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <sys/prctl.h>
#include <time.h>
#include <unistd.h>

#include "dat/dat.h"
#include "dat_command_t.h"
#include "dat_event_t.h"
#include "dat_filter_t.h"
#include "dat_hello_t.h"
#include "dat_port_posix.h"
#include "dat_sensor_t.h"

typedef enum { ST_JOINING, ST_WAIT_SENSOR, ST_WAIT_NEIGHBORS, ST_DONE } agent_state_t;

typedef struct {
    int valid[2];
    int64_t step[2];
    dat_real_t w[2][DAT_MAX_DIM];
} nbr_slot_t;

typedef struct {
    lcm_t *lcm;      /* control bus: SENSOR in, FILTER in/out, COMMAND out */
    lcm_t *bus;      /* run bus: HELLO out, EVENT in */
    dat_agent_t core;
    dat_port_ident_t id;
    char prefix[96];
    char ch_sensor[128], ch_command[128], ch_filter[128], ch_hello[128];
    agent_state_t state;
    int64_t cur_step;          /* the step being worked on / last finished */
    dat_sensors_t sensors;     /* of cur_step */
    dat_real_t w_own[DAT_MAX_DIM];
    dat_filter_t filter_msg;   /* stored for idempotent retransmission */
    dat_command_t command_msg;
    int have_filter, have_command;
    nbr_slot_t nbr[DAT_MAX_NEIGHBORS];
    uint32_t rejected[DAT_REJ_COUNT];
    uint32_t rejected_total;
    double last_plant_msg;     /* monotonic s */
    double last_progress;
    int stop;                  /* 1 end, 2 abort */
    int fatal;
} agent_t;

static volatile sig_atomic_t g_signal;

static void on_signal(int sig) { g_signal = sig; }

static double now_s(void)
{
    struct timespec ts;
    clock_gettime(CLOCK_MONOTONIC, &ts);
    return (double)ts.tv_sec + 1e-9 * (double)ts.tv_nsec;
}

static void reject(agent_t *a, dat_reject_t why)
{
    a->rejected[why]++;
    a->rejected_total++;
}

static void publish_filter(agent_t *a)
{
    /* Algorithm 2 communicates nothing: its w_i only travels in COMMAND, for logs. */
    if (a->have_filter && a->core.cfg.algorithm == DAT_ALG1_VEL_FREE) {
        dat_filter_t_publish(a->lcm, a->ch_filter, &a->filter_msg);
    }
}

static void publish_command(agent_t *a)
{
    if (a->have_command) {
        a->command_msg.rejected = (int32_t)a->rejected_total;
        dat_command_t_publish(a->lcm, a->ch_command, &a->command_msg);
    }
}

static int neighbors_ready(const agent_t *a, int64_t step)
{
    for (int j = 0; j < a->id.num_neighbors; ++j) {
        const nbr_slot_t *s = &a->nbr[j];
        int p = (int)(step & 1);
        if (!s->valid[p] || s->step[p] != step) {
            return 0;
        }
    }
    return 1;
}

static void finish_step(agent_t *a)
{
    dat_neighbor_w_t nw;
    memset(nw, 0, sizeof nw);
    int p = (int)(a->cur_step & 1);
    for (int j = 0; j < a->id.num_neighbors; ++j) {
        memcpy(nw[j], a->nbr[j].w[p], sizeof nw[j]);
    }
    dat_real_t u[DAT_MAX_DIM], w[DAT_MAX_DIM];
    dat_err_t err = dat_step(&a->core, &a->sensors, &nw, u, w);
    if (err != DAT_OK) {
        fprintf(stderr, "agent %d: step %lld: core error: %s\n", a->id.id, (long long)a->cur_step,
                dat_strerror(err));
        a->fatal = 1;
        return;
    }
    dat_port_command_to_msg(&a->id, a->cur_step, u, w, &a->command_msg);
    a->command_msg.status = 0;
    a->command_msg.saturations = (int32_t)a->core.saturations;
    a->have_command = 1;
    a->state = ST_DONE;
    a->last_progress = now_s();
    publish_command(a);
}

static void on_sensor(const lcm_recv_buf_t *rbuf, const char *channel, void *user)
{
    (void)channel;
    agent_t *a = user;
    dat_sensor_t msg;
    int used = dat_sensor_t_decode(rbuf->data, 0, (int)rbuf->data_size, &msg);
    if (used < 0) {
        reject(a, DAT_REJ_DECODE);
        return;
    }
    if (used != (int)rbuf->data_size) {
        dat_sensor_t_decode_cleanup(&msg);
        reject(a, DAT_REJ_DECODE);
        return;
    }
    dat_sensors_t s;
    dat_reject_t why;
    if (dat_port_sensors_from_msg(&a->id, &msg, &s, &why) != 0) {
        dat_sensor_t_decode_cleanup(&msg);
        reject(a, why);
        return;
    }
    int64_t k = msg.step;
    dat_sensor_t_decode_cleanup(&msg);

    int64_t expect = (a->state == ST_JOINING) ? 0 : a->cur_step + 1;
    if (a->state != ST_JOINING && k == a->cur_step) {
        /* a repeat of the current step: answer idempotently */
        a->last_plant_msg = now_s();
        publish_filter(a);
        if (a->state == ST_DONE) {
            publish_command(a);
        } else if (a->state == ST_WAIT_NEIGHBORS) {
            /* tell the plant we are alive but waiting for neighbours (status 1),
             * so that it can name the agent that is really silent */
            dat_command_t wait_msg;
            dat_real_t zero[DAT_MAX_DIM] = {0};
            dat_port_command_to_msg(&a->id, k, zero, a->w_own, &wait_msg);
            wait_msg.status = 1;
            wait_msg.rejected = (int32_t)a->rejected_total;
            dat_command_t_publish(a->lcm, a->ch_command, &wait_msg);
        }
        return;
    }
    if (k != expect || (a->state != ST_JOINING && a->state != ST_DONE)) {
        reject(a, DAT_REJ_STEP);
        return;
    }
    a->last_plant_msg = now_s();
    a->cur_step = k;
    a->sensors = s;
    a->have_filter = 0;
    a->have_command = 0;
    if (dat_filter_output(&a->core, &a->sensors, a->w_own) != DAT_OK) {
        fprintf(stderr, "agent %d: step %lld: non-finite sensor data\n", a->id.id, (long long)k);
        a->fatal = 1;
        return;
    }
    dat_port_filter_to_msg(&a->id, k, a->w_own, &a->filter_msg);
    a->have_filter = 1;
    a->last_progress = now_s();
    if (a->core.cfg.algorithm == DAT_ALG1_VEL_FREE) {
        a->state = ST_WAIT_NEIGHBORS;
        publish_filter(a);
        if (neighbors_ready(a, k)) {
            finish_step(a);
        }
    } else {
        finish_step(a);
    }
}

static void on_filter(const lcm_recv_buf_t *rbuf, const char *channel, void *user)
{
    (void)channel;
    agent_t *a = user;
    dat_filter_t msg;
    int used = dat_filter_t_decode(rbuf->data, 0, (int)rbuf->data_size, &msg);
    if (used < 0) {
        reject(a, DAT_REJ_DECODE);
        return;
    }
    dat_filter_t_decode_cleanup(&msg);
    if (used != (int)rbuf->data_size) {
        reject(a, DAT_REJ_DECODE);
        return;
    }
    dat_real_t w[DAT_MAX_DIM];
    dat_reject_t why;
    int slot = dat_port_w_from_msg(&a->id, &msg, w, &why);
    if (slot < 0) {
        reject(a, why);
        return;
    }
    /* A neighbour can be at most one step ahead of us (the plant starts
     * step k+1 only when every command of step k is in), or repeat a past
     * step; anything else is invalid. */
    int64_t base = a->state == ST_JOINING ? 0 : a->cur_step;
    if (msg.step < base - 1 || msg.step > base + 1) {
        reject(a, DAT_REJ_STEP);
        return;
    }
    if (msg.step < base) {
        return; /* a retransmission of the previous step: already used */
    }
    nbr_slot_t *s = &a->nbr[slot];
    int p = (int)(msg.step & 1);
    if (s->valid[p] && s->step[p] == msg.step) {
        return; /* duplicate */
    }
    s->valid[p] = 1;
    s->step[p] = msg.step;
    memcpy(s->w[p], w, sizeof s->w[p]);
    if (a->state == ST_WAIT_NEIGHBORS && msg.step == a->cur_step && neighbors_ready(a, a->cur_step)) {
        finish_step(a);
    }
}

static void on_event(const lcm_recv_buf_t *rbuf, const char *channel, void *user)
{
    (void)channel;
    agent_t *a = user;
    dat_event_t msg;
    if (dat_event_t_decode(rbuf->data, 0, (int)rbuf->data_size, &msg) < 0) {
        reject(a, DAT_REJ_DECODE);
        return;
    }
    if (msg.run == a->id.run) {
        if (strcmp(msg.kind, "end") == 0) {
            a->stop = 1;
        } else if (strcmp(msg.kind, "abort") == 0) {
            a->stop = 2;
        }
    } else {
        reject(a, DAT_REJ_RUN);
    }
    dat_event_t_decode_cleanup(&msg);
}

static void publish_hello(agent_t *a)
{
    dat_hello_t h;
    memset(&h, 0, sizeof h);
    h.run = a->id.run;
    h.agent = a->id.id;
    h.pid = (int32_t)getpid();
    h.algorithm = (int8_t)a->core.cfg.algorithm;
    h.dim = (int8_t)a->id.dim;
    h.num_neighbors = (int8_t)a->id.num_neighbors;
    h.neighbor = a->id.neighbor;
    h.arith = (char *)DAT_ARITH_NAME;
    dat_hello_t_publish(a->bus, a->ch_hello, &h);
}

static int parse_list(const char *s, double *out, int max)
{
    int n = 0;
    while (*s) {
        char *end;
        errno = 0;
        double v = strtod(s, &end);
        if (end == s || errno || n >= max) {
            return -1;
        }
        out[n++] = v;
        s = end;
        if (*s == ',') {
            s++;
        } else if (*s) {
            return -1;
        }
    }
    return n;
}

static void usage(void)
{
    fprintf(stderr,
            "usage: dat-agent --id I --n N --algorithm 1|2 --p P --neighbors j,k,... --alpha A --beta B\n"
            "                 --gamma G [--kappa K] --dt DT [--eps EPS] [--upsilon0 a,b,c] --run RUN\n"
            "                 [--prefix DAT_] [--url BUS_URL] [--control-url URL] [--plant-timeout S]\n"
            "                 [--retransmit-ms MS]\n");
}

int main(int argc, char **argv)
{
    static agent_t a;
    memset(&a, 0, sizeof a);
    double alpha = NAN, beta = NAN, gamma_ = NAN, kappa = 0, dt = NAN, eps = 0;
    double ups0[DAT_MAX_DIM] = {0}, nb[64];
    int id = -1, n = -1, alg = 0, p = 0, nnb = -1, run = -1;
    const char *prefix = "DAT_", *url = "udpm://239.255.76.67:7667?ttl=0";
    const char *control_url = "udpm://239.255.76.67:7668?ttl=0";
    double plant_timeout = 5.0, join_timeout = 120.0, retransmit = 0.005;
    static const struct option opts[] = {
        {"id", 1, 0, 'i'}, {"n", 1, 0, 'n'}, {"algorithm", 1, 0, 'a'}, {"p", 1, 0, 'p'},
        {"neighbors", 1, 0, 'N'}, {"alpha", 1, 0, 'A'}, {"beta", 1, 0, 'B'}, {"gamma", 1, 0, 'G'},
        {"kappa", 1, 0, 'K'}, {"dt", 1, 0, 'd'}, {"eps", 1, 0, 'e'}, {"upsilon0", 1, 0, 'U'},
        {"run", 1, 0, 'r'}, {"prefix", 1, 0, 'P'}, {"url", 1, 0, 'u'}, {"plant-timeout", 1, 0, 'T'},
        {"retransmit-ms", 1, 0, 'R'}, {"control-url", 1, 0, 'C'}, {"help", 0, 0, 'h'}, {0, 0, 0, 0},
    };
    int c;
    while ((c = getopt_long(argc, argv, "", opts, NULL)) != -1) {
        switch (c) {
        case 'i': id = atoi(optarg); break;
        case 'n': n = atoi(optarg); break;
        case 'a': alg = atoi(optarg); break;
        case 'p': p = atoi(optarg); break;
        case 'N': nnb = parse_list(optarg, nb, 64); break;
        case 'A': alpha = strtod(optarg, NULL); break;
        case 'B': beta = strtod(optarg, NULL); break;
        case 'G': gamma_ = strtod(optarg, NULL); break;
        case 'K': kappa = strtod(optarg, NULL); break;
        case 'd': dt = strtod(optarg, NULL); break;
        case 'e': eps = strtod(optarg, NULL); break;
        case 'U':
            if (parse_list(optarg, ups0, DAT_MAX_DIM) < 0) {
                fprintf(stderr, "dat-agent: bad --upsilon0 '%s'\n", optarg);
                return 2;
            }
            break;
        case 'r': run = atoi(optarg); break;
        case 'P': prefix = optarg; break;
        case 'u': url = optarg; break;
        case 'C': control_url = optarg; break;
        case 'T': plant_timeout = strtod(optarg, NULL); break;
        case 'R': retransmit = strtod(optarg, NULL) / 1000.0; break;
        case 'h': usage(); return 0;
        default: usage(); return 2;
        }
    }
    if (id < 0 || n < 2 || id >= n || nnb < 1 || run < 0 || optind != argc) {
        usage();
        return 2;
    }
    if (nnb > DAT_MAX_NEIGHBORS) {
        fprintf(stderr, "agent %d: %d neighbours, the firmware supports at most %d\n", id, nnb,
                DAT_MAX_NEIGHBORS);
        return 2;
    }
    dat_config_t cfg;
    memset(&cfg, 0, sizeof cfg);
    cfg.algorithm = (dat_algorithm_t)alg;
    cfg.dim = (uint8_t)(p > 0 && p <= 255 ? p : 0);
    cfg.num_neighbors = (uint8_t)nnb;
    cfg.alpha = dat_port_real(alpha);
    cfg.beta = dat_port_real(beta);
    cfg.gamma = dat_port_real(gamma_);
    cfg.kappa = dat_port_real(kappa);
    cfg.dt = dat_port_real(dt);
    cfg.boundary_eps = dat_port_real(eps);
    for (int k = 0; k < DAT_MAX_DIM; ++k) {
        cfg.upsilon0[k] = dat_port_real(ups0[k]);
    }
    dat_err_t err = dat_init(&a.core, &cfg);
    if (err != DAT_OK) {
        fprintf(stderr, "agent %d: invalid configuration: %s\n", id, dat_strerror(err));
        return 2;
    }
    a.id.run = run;
    a.id.id = id;
    a.id.n = n;
    a.id.dim = p;
    a.id.num_neighbors = nnb;
    for (int j = 0; j < nnb; ++j) {
        a.id.neighbor[j] = (int32_t)nb[j];
        if (a.id.neighbor[j] < 0 || a.id.neighbor[j] >= n || a.id.neighbor[j] == id ||
            (j > 0 && a.id.neighbor[j] <= a.id.neighbor[j - 1])) {
            fprintf(stderr, "agent %d: --neighbors must be ascending ids in 0..%d other than %d\n", id,
                    n - 1, id);
            return 2;
        }
    }
    snprintf(a.prefix, sizeof a.prefix, "%s", prefix);
    snprintf(a.ch_sensor, sizeof a.ch_sensor, "%sSENSOR_%d", prefix, id);
    snprintf(a.ch_command, sizeof a.ch_command, "%sCOMMAND_%d", prefix, id);
    snprintf(a.ch_filter, sizeof a.ch_filter, "%sFILTER_%d", prefix, id);
    snprintf(a.ch_hello, sizeof a.ch_hello, "%sHELLO", prefix);

    prctl(PR_SET_PDEATHSIG, SIGTERM); /* never outlive the launcher */
    signal(SIGTERM, on_signal);
    signal(SIGINT, on_signal);

    a.lcm = lcm_create(control_url);
    a.bus = lcm_create(url);
    if (!a.lcm || !a.bus) {
        fprintf(stderr, "agent %d: cannot create LCM on %s\n", id, a.lcm ? url : control_url);
        return 1;
    }
    lcm_subscription_t *sub = lcm_subscribe(a.lcm, a.ch_sensor, on_sensor, &a);
    lcm_subscription_set_queue_capacity(sub, 1000);
    char ch[160];
    snprintf(ch, sizeof ch, "%sEVENT", prefix);
    lcm_subscribe(a.bus, ch, on_event, &a);
    if (cfg.algorithm == DAT_ALG1_VEL_FREE) {
        for (int j = 0; j < nnb; ++j) {
            snprintf(ch, sizeof ch, "%sFILTER_%d", prefix, a.id.neighbor[j]);
            sub = lcm_subscribe(a.lcm, ch, on_filter, &a);
            lcm_subscription_set_queue_capacity(sub, 1000);
        }
    }

    a.state = ST_JOINING;
    a.cur_step = -1;
    double t0 = now_s(), last_hello = 0;
    a.last_plant_msg = t0;
    a.last_progress = t0;
    int rc = 0;
    while (!g_signal && !a.stop && !a.fatal) {
        double t = now_s();
        if (a.state == ST_JOINING && t - last_hello >= 0.02) {
            publish_hello(&a);
            last_hello = t;
        }
        struct pollfd pfd[2] = {{lcm_get_fileno(a.lcm), POLLIN, 0}, {lcm_get_fileno(a.bus), POLLIN, 0}};
        int r = poll(pfd, 2, a.state == ST_JOINING ? 20 : (int)(retransmit * 1000 + 0.5));
        if (r > 0 && (pfd[0].revents & POLLIN)) {
            r = lcm_handle(a.lcm);
        }
        if (r >= 0 && (pfd[1].revents & POLLIN)) {
            r = lcm_handle(a.bus);
        }
        if (r < 0 && errno != EINTR) {
            fprintf(stderr, "agent %d: LCM receive error\n", id);
            rc = 1;
            break;
        }
        t = now_s();
        if ((a.state == ST_WAIT_NEIGHBORS || a.state == ST_DONE) && t - a.last_progress >= retransmit) {
            /* our FILTER(k) may have been lost and a neighbour may still wait for it */
            publish_filter(&a);
            a.last_progress = t;
        }
        double limit = a.state == ST_JOINING ? join_timeout : plant_timeout;
        if (t - a.last_plant_msg > limit) {
            fprintf(stderr, "agent %d: no message from the plant for %.1f s (at step %lld); exiting\n",
                    id, limit, (long long)a.cur_step);
            rc = 3;
            break;
        }
    }
    if (a.fatal) {
        rc = 4;
    }
    if (a.rejected_total) {
        fprintf(stderr, "agent %d: rejected %u messages:", id, a.rejected_total);
        for (int k = 0; k < DAT_REJ_COUNT; ++k) {
            if (a.rejected[k]) {
                fprintf(stderr, " %s=%u", dat_reject_names[k], a.rejected[k]);
            }
        }
        fprintf(stderr, "\n");
    }
    lcm_destroy(a.lcm);
    lcm_destroy(a.bus);
    if (g_signal && !rc) {
        rc = 128 + (int)g_signal;
    }
    return rc;
}
