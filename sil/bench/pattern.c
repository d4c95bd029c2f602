/*
 * dat-bench-pattern - the lockstep SIL's message pattern with nothing else:
 * no firmware core, no plant physics, no LCM type encoding, no validation.
 * It gives the floor and the baselines `make bench` compares dat-sil with.
 *
 *   dat-bench-pattern --mode raw|lcm-single|lcm-inbox --n N --steps S
 *                     [--phases 2|3] [--port-base P] [--yield | --yield-wait]
 *                     [--wait-once] [--sched normal|batch] [--pin none|seg]
 *
 * --yield: sched_yield() once before every blocking wait (as dtp does);
 * --yield-wait: only while waiting for the neighbours' FILTERs; --wait-once:
 * block in recvmmsg (MSG_WAITFORONE) instead of poll + recvmmsg; --sched
 * batch: every process under SCHED_BATCH; --pin seg: contiguous ring
 * segments per CPU.
 *
 * Processes: this one is the plant; it forks N agents (ring graph).  Step k:
 * the plant sends SENSOR(k) to every agent (240 bytes, as dat_sensor_t with
 * two neighbours); phases = 3 (Algorithm 1): each agent sends FILTER(k)
 * (70 bytes) to both neighbours and waits for theirs; then each agent sends
 * COMMAND(k) (110 bytes) to the plant, which waits for all N.  Join: agents
 * send HELLO until their first SENSOR arrives (no sleeps).
 *
 * Modes (all on 239.255.76.67, ttl 0):
 *   raw         plain UDP sockets, one inbox port per process, sendmmsg /
 *               recvmmsg in the calling thread: the floor.
 *   lcm-single  liblcm 1.3.1, one udpm group for everything (every process
 *               receives every message): the naive baseline.
 *   lcm-inbox   liblcm 1.3.1, one udpm URL (port) per process inbox, a
 *               send-only lcm_t per destination.
 * Prints one JSON line: mode, n, phases, steps, wall_s, us_per_step.
 * Every wait has a timeout (2 s): a lost message fails the run (exit 1).
 */
#include <arpa/inet.h>
#include <errno.h>
#include <getopt.h>
#include <lcm/lcm.h>
#include <netinet/in.h>
#include <poll.h>
#include <sched.h>
#include <signal.h>
#include <stdint.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <sys/prctl.h>
#include <sys/resource.h>
#include <sys/socket.h>
#include <sys/wait.h>
#include <time.h>
#include <unistd.h>

#include "transport.h"

#define GROUP "239.255.76.67"
#define MAXN 1000
#define SZ_SENSOR 240
#define SZ_FILTER 70
#define SZ_COMMAND 110
#define SZ_HELLO 40
#define TIMEOUT_MS 2000

enum { M_HELLO = 1, M_SENSOR, M_FILTER, M_COMMAND, M_END };

typedef struct {
    uint8_t type;
    uint8_t pad[3];
    int32_t from;
    int64_t step;
    int32_t run;  /* messages of another run are ignored */
} hdr_t;

enum { MODE_RAW, MODE_LCM_SINGLE, MODE_LCM_INBOX };

static int g_mode, g_n, g_phases = 3, g_base = 0, g_run, g_yield, g_batch, g_pin, g_waitone;
static int g_yield_now; /* yield before blocking in this wait (--yield: every wait; --yield-wait: see agent()) */
static long g_steps;

static double now_s(void)
{
    struct timespec ts;
    clock_gettime(CLOCK_MONOTONIC, &ts);
    return (double)ts.tv_sec + 1e-9 * (double)ts.tv_nsec;
}

static int port_plant(void) { return g_base; }
static int port_agent(int i) { return g_base + 2 + i; }

/* ---------------------------------------------------------------- endpoints */

typedef struct {
    int fd;                       /* raw */
    lcm_t *rx;                    /* lcm: receiving instance */
    lcm_t *tx_plant;              /* lcm-inbox: send-only to the plant */
    lcm_t *tx[MAXN];              /* lcm-inbox (plant: to each agent; agent: to neighbours by id) */
    /* received message queue (lcm callbacks put messages here) */
    unsigned char q[256][SZ_SENSOR];
    int qn, qh;
} ep_t;

static ep_t g_ep;

static int raw_socket(int port)
{
    int fd = socket(AF_INET, SOCK_DGRAM, 0);
    int one = 1, buf = 4 << 20;
    unsigned char ttl = 0, loop = 1;
    setsockopt(fd, SOL_SOCKET, SO_RCVBUF, &buf, sizeof buf);
    setsockopt(fd, SOL_SOCKET, SO_SNDBUF, &buf, sizeof buf);
    setsockopt(fd, IPPROTO_IP, IP_MULTICAST_TTL, &ttl, sizeof ttl);
    setsockopt(fd, IPPROTO_IP, IP_MULTICAST_LOOP, &loop, sizeof loop);
    setsockopt(fd, SOL_SOCKET, SO_REUSEADDR, &one, sizeof one);
    struct sockaddr_in a;
    memset(&a, 0, sizeof a);
    a.sin_family = AF_INET;
    a.sin_port = htons((uint16_t)port);
    a.sin_addr.s_addr = inet_addr(GROUP);
    if (bind(fd, (struct sockaddr *)&a, sizeof a) != 0) {
        perror("bind");
        exit(1);
    }
    struct ip_mreq mr;
    mr.imr_multiaddr.s_addr = inet_addr(GROUP);
    mr.imr_interface.s_addr = htonl(INADDR_ANY);
    if (setsockopt(fd, IPPROTO_IP, IP_ADD_MEMBERSHIP, &mr, sizeof mr) != 0) {
        perror("IP_ADD_MEMBERSHIP");
        exit(1);
    }
    return fd;
}

static void on_lcm(const lcm_recv_buf_t *rbuf, const char *channel, void *user)
{
    (void)channel;
    (void)user;
    if (g_ep.qn == 256 || rbuf->data_size < sizeof(hdr_t) || rbuf->data_size > SZ_SENSOR) {
        return;
    }
    int slot = (g_ep.qh + g_ep.qn) % 256;
    memcpy(g_ep.q[slot], rbuf->data, rbuf->data_size);
    g_ep.qn++;
}

static lcm_t *lcm_port(int port)
{
    char url[128];
    snprintf(url, sizeof url, "udpm://%s:%d?ttl=0&recv_buf_size=4194304", GROUP, port);
    lcm_t *l = lcm_create(url);
    if (!l) {
        fprintf(stderr, "lcm_create %s failed\n", url);
        exit(1);
    }
    return l;
}

static void chan(char *buf, size_t len, int type, int who)
{
    static const char *names[] = {"", "HELLO", "SENSOR", "FILTER", "COMMAND", "END"};
    if (type == M_HELLO) {
        snprintf(buf, len, "B%d_HELLO", g_run);
    } else {
        snprintf(buf, len, "B%d_%s_%d", g_run, names[type], who);
    }
}

/* self: -1 the plant, else the agent id.  Subscribes to what self reads. */
static void ep_open(int self, const int *nbr, int nnb)
{
    memset(&g_ep, 0, sizeof g_ep);
    char ch[64];
    if (g_mode == MODE_RAW) {
        g_ep.fd = raw_socket(self < 0 ? port_plant() : port_agent(self));
        return;
    }
    g_ep.rx = lcm_port(g_mode == MODE_LCM_SINGLE ? g_base : self < 0 ? port_plant() : port_agent(self));
    lcm_subscription_t *s;
    if (self < 0) {
        chan(ch, sizeof ch, M_HELLO, 0);
        s = lcm_subscribe(g_ep.rx, ch, on_lcm, NULL);
        lcm_subscription_set_queue_capacity(s, 10000);
        for (int i = 0; i < g_n; ++i) {
            chan(ch, sizeof ch, M_COMMAND, i);
            s = lcm_subscribe(g_ep.rx, ch, on_lcm, NULL);
            lcm_subscription_set_queue_capacity(s, 1000);
            if (g_mode == MODE_LCM_INBOX) {
                g_ep.tx[i] = lcm_port(port_agent(i));
            }
        }
    } else {
        chan(ch, sizeof ch, M_SENSOR, self);
        s = lcm_subscribe(g_ep.rx, ch, on_lcm, NULL);
        lcm_subscription_set_queue_capacity(s, 1000);
        chan(ch, sizeof ch, M_END, self);
        lcm_subscribe(g_ep.rx, ch, on_lcm, NULL);
        for (int j = 0; j < nnb && g_phases == 3; ++j) {
            chan(ch, sizeof ch, M_FILTER, nbr[j]);
            s = lcm_subscribe(g_ep.rx, ch, on_lcm, NULL);
            lcm_subscription_set_queue_capacity(s, 1000);
            if (g_mode == MODE_LCM_INBOX) {
                g_ep.tx[nbr[j]] = lcm_port(port_agent(nbr[j]));
            }
        }
        if (g_mode == MODE_LCM_INBOX) {
            g_ep.tx_plant = lcm_port(port_plant());
        }
    }
}

/* queues (raw: batch) a message of `type` from `from` to `to` (-1 the plant) */
static struct mmsghdr g_mm[MAXN + 8];
static struct iovec g_iov[MAXN + 8];
static struct sockaddr_in g_dst[MAXN + 8];
static unsigned char g_txbuf[MAXN + 8][SZ_SENSOR];
static int g_ntx;

static void ep_send(int type, int from, int to, int64_t step)
{
    size_t sz = type == M_SENSOR ? SZ_SENSOR : type == M_FILTER ? SZ_FILTER : type == M_COMMAND ? SZ_COMMAND : SZ_HELLO;
    unsigned char *b = g_txbuf[g_ntx];
    memset(b, 0x5a, sz);
    hdr_t h = {(uint8_t)type, {0}, from, step, g_run};
    memcpy(b, &h, sizeof h);
    if (g_mode == MODE_RAW) {
        memset(&g_dst[g_ntx], 0, sizeof g_dst[0]);
        g_dst[g_ntx].sin_family = AF_INET;
        g_dst[g_ntx].sin_port = htons((uint16_t)(to < 0 ? port_plant() : port_agent(to)));
        g_dst[g_ntx].sin_addr.s_addr = inet_addr(GROUP);
        g_iov[g_ntx].iov_base = b;
        g_iov[g_ntx].iov_len = sz;
        memset(&g_mm[g_ntx], 0, sizeof g_mm[0]);
        g_mm[g_ntx].msg_hdr.msg_name = &g_dst[g_ntx];
        g_mm[g_ntx].msg_hdr.msg_namelen = sizeof g_dst[0];
        g_mm[g_ntx].msg_hdr.msg_iov = &g_iov[g_ntx];
        g_mm[g_ntx].msg_hdr.msg_iovlen = 1;
        g_ntx++;
        return;
    }
    char ch[64];
    chan(ch, sizeof ch, type, type == M_SENSOR || type == M_END ? to : from);
    lcm_t *l = g_mode == MODE_LCM_SINGLE ? g_ep.rx : to < 0 ? g_ep.tx_plant : g_ep.tx[to];
    if (!l) {
        l = g_ep.rx;
    }
    lcm_publish(l, ch, b, (unsigned)sz);
}

static void ep_flush(void)
{
    int done = 0;
    while (g_mode == MODE_RAW && done < g_ntx) {
        int r = sendmmsg(g_ep.fd, g_mm + done, (unsigned)(g_ntx - done), 0);
        if (r < 0) {
            if (errno == EINTR || errno == EAGAIN) {
                continue;
            }
            perror("sendmmsg");
            exit(1);
        }
        done += r;
    }
    g_ntx = 0;
}

/* next received message header (payload ignored); 0 timeout */
static int ep_recv(hdr_t *h, int timeout_ms)
{
    if (g_mode == MODE_RAW) {
        static unsigned char rb[32][SZ_SENSOR];
        static struct mmsghdr mm[32];
        static struct iovec iov[32];
        static int n, next;
        if (next >= n) {
            for (int k = 0; k < 32; ++k) {
                iov[k].iov_base = rb[k];
                iov[k].iov_len = SZ_SENSOR;
                memset(&mm[k], 0, sizeof mm[k]);
                mm[k].msg_hdr.msg_iov = &iov[k];
                mm[k].msg_hdr.msg_iovlen = 1;
            }
            int r = recvmmsg(g_ep.fd, mm, 32, MSG_DONTWAIT, NULL);
            if (r <= 0 && g_yield_now) {
                sched_yield();
                r = recvmmsg(g_ep.fd, mm, 32, MSG_DONTWAIT, NULL);
            }
            if (r <= 0 && g_waitone) {
                /* block in recvmmsg itself (SO_RCVTIMEO bounds the wait) */
                static int set_ms = -1;
                if (set_ms != timeout_ms) {
                    struct timeval tv = {timeout_ms / 1000, (timeout_ms % 1000) * 1000};
                    setsockopt(g_ep.fd, SOL_SOCKET, SO_RCVTIMEO, &tv, sizeof tv);
                    set_ms = timeout_ms;
                }
                r = recvmmsg(g_ep.fd, mm, 32, MSG_WAITFORONE, NULL);
                if (r <= 0) {
                    return 0;
                }
            }
            if (r <= 0) {
                struct pollfd p = {g_ep.fd, POLLIN, 0};
                if (poll(&p, 1, timeout_ms) <= 0) {
                    return 0;
                }
                r = recvmmsg(g_ep.fd, mm, 32, MSG_DONTWAIT, NULL);
                if (r <= 0) {
                    return 0;
                }
            }
            n = r;
            next = 0;
        }
        memcpy(h, rb[next++], sizeof *h);
        if (h->run != g_run) {
            h->type = 0;
        }
        return 1;
    }
    while (g_ep.qn == 0) {
        if (lcm_handle_timeout(g_ep.rx, timeout_ms) <= 0) {
            return 0;
        }
    }
    memcpy(h, g_ep.q[g_ep.qh], sizeof *h);
    if (h->run != g_run) {
        h->type = 0;
    }
    g_ep.qh = (g_ep.qh + 1) % 256;
    g_ep.qn--;
    return 1;
}

/* ---------------------------------------------------------------- roles */

/* --pin seg: contiguous ring segments per CPU (agent i on CPU i*ncpu/n) */
static void pin_agent(int id)
{
    long ncpu = sysconf(_SC_NPROCESSORS_ONLN);
    if (!g_pin || ncpu < 2) {
        return;
    }
    cpu_set_t set;
    CPU_ZERO(&set);
    CPU_SET((int)((long)id * ncpu / g_n), &set);
    sched_setaffinity(0, sizeof set, &set);
}

static int agent(int id)
{
    prctl(PR_SET_PDEATHSIG, SIGKILL);
    pin_agent(id);
    int nbr[2] = {(id + g_n - 1) % g_n, (id + 1) % g_n};
    int nnb = g_n == 2 ? 1 : 2;
    ep_open(id, nbr, nnb);
    int64_t cur = -1;
    int have[2][2] = {{0}};  /* [parity][neighbour] */
    int joined = 0, waiting = 0;
    double last_hello = 0;
    for (;;) {
        if (!joined && now_s() - last_hello > 0.02) {
            ep_send(M_HELLO, id, -1, 0);
            ep_flush();
            last_hello = now_s();
        }
        hdr_t h;
        /* --yield-wait: yield only while waiting for the neighbours' FILTERs
         * (they come within the step); the next SENSOR comes only after all
         * N commands, so yielding for it just costs a context switch */
        g_yield_now = g_yield == 1 || (g_yield == 2 && waiting);
        if (!ep_recv(&h, joined ? TIMEOUT_MS : 20)) {
            if (joined) {
                fprintf(stderr, "bench agent %d: nothing for %d ms at step %lld\n", id, TIMEOUT_MS, (long long)cur);
                return 1;
            }
            continue;
        }
        if (h.type == M_END) {
            return 0;
        }
        if (h.type == M_SENSOR && h.step == cur + 1) {
            joined = 1;
            cur = h.step;
            if (g_phases == 3) {
                for (int j = 0; j < nnb; ++j) {
                    ep_send(M_FILTER, id, nbr[j], cur);
                }
                ep_flush();
                waiting = 1;
            } else {
                ep_send(M_COMMAND, id, -1, cur);
                ep_flush();
            }
        } else if (h.type == M_FILTER && (h.step == cur || h.step == cur + 1)) {
            int j = h.from == nbr[0] ? 0 : 1;
            have[h.step & 1][j] = 1;
        }
        if (waiting && have[cur & 1][0] && (nnb == 1 || have[cur & 1][1])) {
            have[cur & 1][0] = have[cur & 1][1] = 0;
            waiting = 0;
            ep_send(M_COMMAND, id, -1, cur);
            ep_flush();
        }
    }
}

/* A two-valued option: *flag = 0 for off, 1 for on; -1 (message printed) otherwise. */
static int choice(const char *opt, const char *arg, const char *off, const char *on, int *flag)
{
    if (strcmp(arg, on) == 0 || strcmp(arg, off) == 0) {
        *flag = strcmp(arg, on) == 0;
        return 0;
    }
    fprintf(stderr, "dat-bench-pattern: %s %s|%s, not '%s'\n", opt, off, on, arg);
    return -1;
}

int main(int argc, char **argv)
{
    static const struct option opts[] = {
        {"mode", 1, 0, 'm'}, {"n", 1, 0, 'n'}, {"steps", 1, 0, 's'}, {"phases", 1, 0, 'p'},
        {"port-base", 1, 0, 'b'}, {"yield", 0, 0, 'y'}, {"sched", 1, 0, 'S'}, {"pin", 1, 0, 'C'},
        {"wait-once", 0, 0, 'w'}, {"yield-wait", 0, 0, 'W'}, {"help", 0, 0, 'h'}, {0, 0, 0, 0},
    };
    static const char usage[] =
        "usage: dat-bench-pattern --mode raw|lcm-single|lcm-inbox --n N --steps S [--phases 2|3] [--port-base P]\n"
        "                         [--yield | --yield-wait] [--wait-once] [--sched normal|batch] [--pin none|seg]\n";
    const char *mode = NULL;
    int opt;
    while ((opt = getopt_long(argc, argv, "", opts, NULL)) != -1) {
        switch (opt) {
        case 'm': mode = optarg; break;
        case 'n': g_n = atoi(optarg); break;
        case 's': g_steps = atol(optarg); break;
        case 'p': g_phases = atoi(optarg); break;
        case 'b': g_base = atoi(optarg); break;
        case 'y': g_yield = 1; break;
        case 'S':
            if (choice("--sched", optarg, "normal", "batch", &g_batch) != 0) {
                return 2;
            }
            break;
        case 'C':
            if (choice("--pin", optarg, "none", "seg", &g_pin) != 0) {
                return 2;
            }
            break;
        case 'w': g_waitone = 1; break;
        case 'W': g_yield = 2; break;
        case 'h': fputs(usage, stdout); return 0;
        default: fputs(usage, stderr); return 2;
        }
    }
    if (!mode || g_n < 2 || g_n > MAXN || g_steps < 1 || (g_phases != 2 && g_phases != 3)) {
        fputs(usage, stderr);
        return 2;
    }
    g_mode = strcmp(mode, "raw") == 0 ? MODE_RAW : strcmp(mode, "lcm-single") == 0 ? MODE_LCM_SINGLE
             : strcmp(mode, "lcm-inbox") == 0 ? MODE_LCM_INBOX : -1;
    if (g_mode < 0) {
        fprintf(stderr, "dat-bench-pattern: unknown mode '%s'\n", mode);
        return 2;
    }
    g_run = (int)getpid();
    if (g_base == 0) {
        g_base = dtp_pick_base(g_run, g_n + 2);
        if (g_base < 0) {
            fprintf(stderr, "dat-bench-pattern: no free block of ports\n");
            return 1;
        }
    }
    signal(SIGPIPE, SIG_IGN);
    if (g_batch) {
        /* inherited by the agents forked below */
        struct sched_param sp = {0};
        if (sched_setscheduler(0, SCHED_BATCH, &sp) != 0) {
            perror("dat-bench-pattern: SCHED_BATCH");
            return 1;
        }
    }
    pid_t pids[MAXN];
    for (int i = 0; i < g_n; ++i) {
        pids[i] = fork();
        if (pids[i] == 0) {
            _exit(agent(i));
        }
    }
    ep_open(-1, NULL, 0);
    g_yield_now = g_yield != 0;
    /* join */
    static int joined[MAXN];
    int nj = 0;
    double tj = now_s();
    while (nj < g_n) {
        hdr_t h;
        if (ep_recv(&h, 100) && h.type == M_HELLO && h.from >= 0 && h.from < g_n && !joined[h.from]) {
            joined[h.from] = 1;
            nj++;
        }
        if (now_s() - tj > 30) {
            fprintf(stderr, "bench: only %d of %d agents joined\n", nj, g_n);
            return 1;
        }
    }
    double t0 = now_s();
    int rc = 0;
    static int got[MAXN];
    for (int64_t k = 0; k < g_steps && !rc; ++k) {
        for (int i = 0; i < g_n; ++i) {
            ep_send(M_SENSOR, -1, i, k);
            got[i] = 0;
        }
        ep_flush();
        int ng = 0;
        while (ng < g_n) {
            hdr_t h;
            if (!ep_recv(&h, TIMEOUT_MS)) {
                fprintf(stderr, "bench: step %lld: %d of %d commands after %d ms\n", (long long)k, ng, g_n, TIMEOUT_MS);
                rc = 1;
                break;
            }
            if (h.type == M_COMMAND && h.step == k && h.from >= 0 && h.from < g_n && !got[h.from]) {
                got[h.from] = 1;
                ng++;
            }
        }
    }
    double wall = now_s() - t0;
    for (int r = 0; r < 3; ++r) {
        for (int i = 0; i < g_n; ++i) {
            ep_send(M_END, -1, i, 0);
        }
        ep_flush();
    }
    for (int i = 0; i < g_n; ++i) {
        int st;
        double tw = now_s();
        while (waitpid(pids[i], &st, WNOHANG) == 0) {
            if (now_s() - tw > 1.0) {
                kill(pids[i], SIGKILL);
            }
            struct timespec ts = {0, 1000000};
            nanosleep(&ts, NULL);
        }
    }
    if (rc) {
        return rc;
    }
    /* CPU time (user + system) of this process (the plant) and of the agents, whole run */
    struct rusage ru_self, ru_kids;
    getrusage(RUSAGE_SELF, &ru_self);
    getrusage(RUSAGE_CHILDREN, &ru_kids);
#define RU_S(r) ((double)(r).ru_utime.tv_sec + 1e-6 * (double)(r).ru_utime.tv_usec + (double)(r).ru_stime.tv_sec + 1e-6 * (double)(r).ru_stime.tv_usec)
    printf("{\"mode\": \"%s\", \"n\": %d, \"phases\": %d, \"steps\": %ld, \"wall_s\": %.6f, \"us_per_step\": %.3f, "
           "\"plant_cpu_s\": %.3f, \"agents_cpu_s\": %.3f, \"agents_user_s\": %.3f}\n",
           mode, g_n, g_phases, g_steps, wall, 1e6 * wall / (double)g_steps, RU_S(ru_self), RU_S(ru_kids),
           (double)ru_kids.ru_utime.tv_sec + 1e-6 * (double)ru_kids.ru_utime.tv_usec);
    return 0;
}
