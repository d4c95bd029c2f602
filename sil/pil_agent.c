/*
 * dat-pil-agent - processor-in-the-loop: the Cortex-M production image
 * (build/target/<t>/dat-firmware.elf, firmware/port/cortex-m/main.c) under
 * qemu-system-arm as one agent of a lockstep dat-sil run.
 *
 * It takes dat-agent's command line (dat-sil starts it through a --bin-dir
 * wrapper, mk/pil.mk) plus --target T --image ELF, refuses a configuration
 * the image was not built for (exit 2), starts QEMU with the image's UART0 on
 * a unix socket and bridges:
 *   inbox (SENSOR_<i>, FILTER_<j>, EVENT of the run)  -> frames to UART0
 *   frames from UART0 (dat_frame.h: D4 7A len16 payload fletcher16), by
 *   fingerprint: FILTER -> every neighbour's inbox, COMMAND -> the plant's
 *   inbox, HELLO -> the plant's inbox and the run bus (as dat-agent does;
 *   with the run id and this process's pid filled in: the image does not
 *   know its run before SENSOR(0) and has no pid).
 * The payloads of FILTER and COMMAND are forwarded byte for byte.
 * At EVENT end/abort it sends the end-of-run RTSTATS (its own rejections by
 * reason; the image's count travels in every COMMAND) and stops QEMU.
 *
 * QEMU is stopped whenever this program ends: the end of the run, SIGTERM /
 * SIGINT / SIGHUP, the plant silent, its own error; it is its child with
 * PR_SET_PDEATHSIG SIGKILL, so a SIGKILL of this process takes QEMU too.
 * A QEMU that dies, or an image that says nothing on UART0 for
 * --silence-timeout seconds while it should (joining: hellos every 20 ms;
 * after a SENSOR it was given: a FILTER or COMMAND), ends the run with exit 1
 * and a message naming it.
 *
 * Exit codes (dat-agent's): 0 the plant ended the run; 1 QEMU or transport
 * error; 2 usage, or a configuration the image was not built for; 3 no
 * message from the plant for --plant-timeout (--join-timeout before the
 * first SENSOR); 75 --exit-at-step; 128 + N stopped by signal N.
 */
#include <errno.h>
#include <fcntl.h>
#include <getopt.h>
#include <limits.h>
#include <math.h>
#include <poll.h>
#include <signal.h>
#include <stddef.h>
#include <stdint.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <sys/prctl.h>
#include <sys/socket.h>
#include <sys/stat.h>
#include <sys/un.h>
#include <sys/wait.h>
#include <time.h>
#include <unistd.h>

#include "dat_cm_board.h"
#include "dat_command_t.h"
#include "dat_event_t.h"
#include "dat_filter_t.h"
#include "dat_frame.h"
#include "dat_hello_t.h"
#include "dat_lcm_guard.h"
#include "dat_port_posix.h"
#include "dat_rtstats_t.h"
#include "dat_sensor_t.h"
#include "scenario.h"
#include "sil_util.h"
#include "transport.h"

/* The production image's configuration (firmware/port/cortex-m/main.c with
 * dat_cm_board.h's defaults; tests/pil/test_pil.py checks these
 * against main.c's text): agent DAT_CM_AGENT_ID of the DAT_CM_RING_N ring,
 * Algorithm 1, p = 2, alpha 20, beta 400, gamma 5, dt = 1 / DAT_CM_RATE_HZ,
 * boundary eps 0, upsilon(0) = 0 (its static cfg is zeroed). */
#define IMG_ALPHA 20.0
#define IMG_BETA 400.0
#define IMG_GAMMA 5.0
#define IMG_ALGORITHM 1
#define IMG_DIM 2
#define IMG_NB_A ((DAT_CM_AGENT_ID + 1) % DAT_CM_RING_N)
#define IMG_NB_B ((DAT_CM_AGENT_ID + DAT_CM_RING_N - 1) % DAT_CM_RING_N)
#define IMG_NB_LO (IMG_NB_A < IMG_NB_B ? IMG_NB_A : IMG_NB_B)
#define IMG_NB_HI (IMG_NB_A < IMG_NB_B ? IMG_NB_B : IMG_NB_A)

enum { KIND_FILTER = 2, KIND_COMMAND = 3 }; /* the fault-injection kinds dat-agent tags with */

typedef struct {
    const char *name;
    const char *arith;
    const char *machine[4];
} pil_target_t;

/* mk/cortexm.mk's CM_QEMU_<t> and CM_ARITH_<t> */
static const pil_target_t targets[] = {
    {"cortex-m4f", "float", {"-M", "mps2-an386", "-cpu", "cortex-m4"}},
    {"cortex-m3", "fixed", {"-M", "mps2-an385", "-cpu", "cortex-m3"}},
    {"cortex-m0", "fixed", {"-M", "microbit", NULL, NULL}},
};

#define OUTQ_MAX 65536 /* bytes waiting for QEMU to take them into UART0 */
#define CMD_STATUS_WAITING 1 /* dat_command_t.status: alive, waiting for neighbours (lcm_types/dat_command_t.lcm) */

typedef struct {
    dtp_t tp;
    int id, n, run, port_base, bus_port;
    int nb[2];
    char prefix[96];
    size_t prefix_len;
    char ch_filter[128], ch_command[128], ch_hello[128], ch_rtstats[128];
    pid_t qemu;
    int qemu_status, qemu_reaped;
    int uart;                       /* connected socket, QEMU's UART0 */
    char sock_path[64];             /* UART0's socket, abstract namespace (no file) */
    const pil_target_t *target;
    const char *image;
    unsigned char outq[OUTQ_MAX];
    size_t outq_len;
    dat_frame_rx_t rx;
    /* state */
    int joined;                     /* SENSOR(0) forwarded: the image no longer says hello */
    int stop;                       /* 1 end, 2 abort */
    int fatal;                      /* exit code of an error (1, 75) */
    double last_frame;              /* the image's last frame (or the connection) */
    double sensor_since;            /* a SENSOR forwarded and no frame since (0: none pending) */
    double last_plant_msg;
    int64_t filter_step, command_step;
    int64_t done_step;              /* the image's last COMMAND(k) that was not "waiting" (status 1) */
    int filter_attempt, command_attempt;
    int64_t kill_at, exit_at;
    uint32_t rejected[DAT_REJ_COUNT]; /* this bridge's own (not the image's) */
    long frames_in, frames_out, frame_errors, unknown_frames, hellos;
    int64_t image_rejected;         /* the image's count, from its last COMMAND */
    /* repeats held back (repeat_limit): the last forward per channel */
    struct {
        char channel[128];
        int64_t step;
        double t;
    } fwd[8];
    double repeat_s;
    long repeats_held;
    /* the image's last FILTER (as dat-agent, the bridge answers a neighbour's
     * repeated FILTER_j(k) with it: the image does not, and a neighbour that
     * lost it would wait for ever; the plant re-sends SENSOR(k) only to
     * agents without a COMMAND(k)) */
    unsigned char own_filter[DAT_FRAME_MAX_PAYLOAD];
    size_t own_filter_len;
    double retransmit_s, last_reply[2], last_retransmit;
    long filter_replies, filter_retransmits;
    /* the image's last COMMAND(done_step) that was not "waiting", and the
     * SENSOR(sensor_step) given to it (the newest step's first copy;
     * sensor_uniform: every copy given to it before its COMMAND was the same
     * bytes): a repeat of that SENSOR, byte for byte, is answered by the
     * bridge as the image would (answer_repeated_sensor) */
    unsigned char own_command[DAT_FRAME_MAX_PAYLOAD], last_sensor[DAT_FRAME_MAX_PAYLOAD];
    size_t own_command_len, last_sensor_len;
    int64_t sensor_step;
    int sensor_uniform;
    long sensor_replies;
    char ch_nb_filter[2][128];      /* the neighbours' FILTER channels */
    const char *qemu_args[16];
    int nqemu_args;
} pil_t;

static volatile sig_atomic_t g_signal;
static void on_signal(int sig) { g_signal = sig; }

static pil_t g;

static uint64_t be_u64(const uint8_t *p)
{
    uint64_t v = 0;
    for (int i = 0; i < 8; ++i) {
        v = (v << 8) | p[i];
    }
    return v;
}

/* -------------------------------------------------------------- QEMU */

/* Reaps QEMU if it has ended (1), 0 if it runs. */
static int qemu_ended(void)
{
    if (g.qemu <= 0 || g.qemu_reaped) {
        return g.qemu_reaped;
    }
    int st;
    pid_t r = waitpid(g.qemu, &st, WNOHANG);
    if (r == g.qemu) {
        g.qemu_status = st;
        g.qemu_reaped = 1;
    }
    return g.qemu_reaped;
}

static void describe_qemu_end(char *buf, size_t len)
{
    const int st = g.qemu_status;
    if (WIFEXITED(st)) {
        snprintf(buf, len, "exited with code %d", WEXITSTATUS(st));
    } else if (WIFSIGNALED(st)) {
        snprintf(buf, len, "was killed by signal %d", WTERMSIG(st));
    } else {
        snprintf(buf, len, "ended (status %d)", st);
    }
}

/* Stops QEMU (SIGKILL: it holds no state worth a clean exit) and reaps it. */
static void stop_qemu(void)
{
    if (g.qemu > 0 && !qemu_ended()) {
        kill(g.qemu, SIGKILL);
        int st = SIGKILL; /* as a wait status: killed by SIGKILL, if waitpid cannot say */
        while (waitpid(g.qemu, &st, 0) < 0 && errno == EINTR) {
        }
        g.qemu_status = st;
        g.qemu_reaped = 1;
    }
    if (g.uart >= 0) {
        close(g.uart);
        g.uart = -1;
    }
}

static void qemu_dead_message(const char *when)
{
    char how[64];
    describe_qemu_end(how, sizeof how);
    fprintf(stderr, "agent %d: QEMU (pid %d, %s, %s) %s %s; its messages, if any, are above\n", g.id, (int)g.qemu,
            g.target->name, g.image, how, when);
}

/* Listens on a fresh unix socket in the abstract namespace (no file: nothing
 * is left behind whatever ends this process; until 2026-12-24 a directory
 * under $TMPDIR, which a SIGKILL before QEMU connected left there), starts
 * QEMU connected to it as UART0's chardev (abstract=on) and accepts its
 * connection.  0, or -1 with the reason said. */
static int start_qemu(const char *qemu_bin, double timeout_s)
{
    /* a name no other process has: our pid and 64 bits of the clock and pid mixed */
    struct timespec ts;
    clock_gettime(CLOCK_REALTIME, &ts);
    uint64_t h = ((uint64_t)ts.tv_sec * 1000000000ull + (uint64_t)ts.tv_nsec) ^ ((uint64_t)getpid() << 40);
    h ^= h >> 33;
    h *= 0xff51afd7ed558ccdull;
    h ^= h >> 33;
    snprintf(g.sock_path, sizeof g.sock_path, "dat-pil-%d-%016llx", (int)getpid(), (unsigned long long)h);
    int ls = socket(AF_UNIX, SOCK_STREAM | SOCK_CLOEXEC, 0);
    struct sockaddr_un sa;
    memset(&sa, 0, sizeof sa);
    sa.sun_family = AF_UNIX;
    const size_t nl = strlen(g.sock_path);
    memcpy(sa.sun_path + 1, g.sock_path, nl); /* sun_path[0] = 0: abstract */
    const socklen_t sl = (socklen_t)(offsetof(struct sockaddr_un, sun_path) + 1 + nl); /* QEMU's tight=on */
    if (ls < 0 || bind(ls, (struct sockaddr *)&sa, sl) != 0 || listen(ls, 1) != 0) {
        fprintf(stderr, "agent %d: UART socket @%s: %s\n", g.id, g.sock_path, strerror(errno));
        if (ls >= 0) {
            close(ls);
        }
        return -1;
    }
    char chardev[200];
    snprintf(chardev, sizeof chardev, "socket,id=u0,path=%s,abstract=on", g.sock_path);
    const char *argv[40];
    int k = 0;
    argv[k++] = qemu_bin;
    for (int i = 0; i < 4 && g.target->machine[i]; ++i) {
        argv[k++] = g.target->machine[i];
    }
    const char *rest[] = {"-display", "none", "-monitor", "none", "-chardev", chardev, "-serial", "chardev:u0",
                          "-kernel", g.image};
    for (size_t i = 0; i < sizeof rest / sizeof rest[0]; ++i) {
        argv[k++] = rest[i];
    }
    for (int i = 0; i < g.nqemu_args; ++i) {
        argv[k++] = g.qemu_args[i];
    }
    argv[k] = NULL;
    const pid_t self = getpid();
    g.qemu = fork();
    if (g.qemu < 0) {
        fprintf(stderr, "agent %d: cannot start QEMU: fork: %s\n", g.id, strerror(errno));
        close(ls);
        return -1;
    }
    if (g.qemu == 0) {
        prctl(PR_SET_PDEATHSIG, SIGKILL); /* never outlive the bridge */
        if (getppid() != self) { /* the bridge died before the prctl (the new parent may be a subreaper, not 1) */
            _exit(127);
        }
        sil_on_stop_signals(SIG_DFL);
        int dn = open("/dev/null", O_RDWR);
        if (dn >= 0) {
            dup2(dn, STDIN_FILENO);
            dup2(dn, STDOUT_FILENO); /* -display none: it prints nothing there; stderr stays ours */
        }
        closefrom(3); /* the bridge's sockets (and what it inherited) are not QEMU's */
        execvp(qemu_bin, (char *const *)argv);
        fprintf(stderr, "agent %d: cannot run %s: %s\n", g.id, qemu_bin, strerror(errno));
        _exit(127);
    }
    const double t0 = sil_now();
    for (;;) {
        struct pollfd p = {ls, POLLIN, 0};
        int r = poll(&p, 1, 50);
        if (r > 0) {
            g.uart = accept4(ls, NULL, NULL, SOCK_NONBLOCK | SOCK_CLOEXEC);
            if (g.uart >= 0) {
                /* An abstract name has no file permissions: any local process
                 * can connect. Only the QEMU started here is UART0; another
                 * peer is shut out (said) and the wait goes on. */
                struct ucred cr;
                socklen_t crl = sizeof cr;
                if (getsockopt(g.uart, SOL_SOCKET, SO_PEERCRED, &cr, &crl) == 0 && cr.pid == g.qemu) {
                    break;
                }
                fprintf(stderr, "agent %d: a process other than QEMU (pid %d) connected to UART0's socket @%s: shut "
                                "out\n", g.id, crl == sizeof cr ? (int)cr.pid : -1, g.sock_path);
                close(g.uart);
                g.uart = -1;
            }
        }
        if (r < 0 && errno != EINTR) {
            fprintf(stderr, "agent %d: poll: %s\n", g.id, strerror(errno));
            close(ls);
            return -1;
        }
        if (qemu_ended()) {
            qemu_dead_message("before it connected UART0");
            close(ls);
            return -1;
        }
        if (g_signal) {
            close(ls);
            return -1;
        }
        if (sil_now() - t0 > timeout_s) {
            fprintf(stderr, "agent %d: QEMU (pid %d) did not connect UART0 to @%s within %g s; stopping it\n", g.id,
                    (int)g.qemu, g.sock_path, timeout_s);
            close(ls);
            return -1;
        }
    }
    close(ls); /* connected: the name is free again */
    return 0;
}

/* -------------------------------------------------------------- UART side */

/* UART0's connection is gone (QEMU closed it: `why`): QEMU is ending, or has.
 * Gives it a second to end, then names its end, or says it still runs. */
static void uart_lost(const char *why)
{
    for (int w = 0; w < 100 && !qemu_ended(); ++w) {
        usleep(10000);
    }
    if (qemu_ended()) {
        qemu_dead_message(g.joined ? "during the run" : "before the run started (before SENSOR(0))");
    } else {
        fprintf(stderr, "agent %d: QEMU (pid %d) closed UART0 (%s); stopping it\n", g.id, (int)g.qemu, why);
    }
}

static int uart_flush(void)
{
    while (g.outq_len > 0) {
        ssize_t w = write(g.uart, g.outq, g.outq_len);
        if (w < 0) {
            if (errno == EAGAIN || errno == EINTR) {
                return 0;
            }
            if (errno == EPIPE || errno == ECONNRESET) { /* as a read of 0 bytes: QEMU closed UART0 */
                uart_lost(strerror(errno));
                return -1;
            }
            fprintf(stderr, "agent %d: writing to QEMU's UART0: %s\n", g.id, strerror(errno));
            return -1;
        }
        memmove(g.outq, g.outq + w, g.outq_len - (size_t)w);
        g.outq_len -= (size_t)w;
    }
    return 0;
}

/* One LCM payload as a frame to the image.  0, or -1 (fatal, said). */
static int uart_send(const void *payload, size_t len)
{
    if (len > DAT_FRAME_MAX_PAYLOAD) {
        g.rejected[DAT_REJ_DECODE]++; /* longer than any message the image takes: not framed */
        return 0;
    }
    if (g.outq_len + DAT_FRAME_OVERHEAD + len > OUTQ_MAX) {
        fprintf(stderr, "agent %d: QEMU (pid %d) takes no UART0 input: %zu bytes are waiting for it; stopping it\n",
                g.id, (int)g.qemu, g.outq_len);
        return -1;
    }
    uint8_t *f = g.outq + g.outq_len;
    memcpy(f + DAT_FRAME_HEADER, payload, len);
    g.outq_len += dat_frame_seal(f, len);
    g.frames_out++;
    return uart_flush();
}

/* ---------------------------------------------------------- LCM side */

static void send_rtstats(void)
{
    dat_rtstats_t m;
    memset(&m, 0, sizeof m);
    m.run = g.run;
    m.agent = g.id;
    _Static_assert(DAT_REJ_COUNT == sizeof m.rejected / sizeof m.rejected[0], "dat_rtstats_t.rejected: one per reason");
    for (int k = 0; k < DAT_REJ_COUNT; ++k) {
        m.rejected[k] = (int32_t)g.rejected[k];
    }
    unsigned char buf[512];
    int len = dat_rtstats_t_encoded_size(&m);
    if (len > 0 && len <= (int)sizeof buf && dat_rtstats_t_encode(buf, 0, (int)sizeof buf, &m) >= 0) {
        for (int k = 0; k < 3; ++k) {
            dtp_queue(&g.tp, DTP_PORT_PLANT(g.port_base), g.ch_rtstats, buf, (size_t)len, NULL);
        }
        dtp_queue(&g.tp, g.bus_port, g.ch_rtstats, buf, (size_t)len, NULL);
        dtp_flush(&g.tp);
    }
}

static void on_event(const void *data, size_t len)
{
    dat_event_t msg;
    int used = dat_lcm_event_ok(data, len) ? dat_event_t_decode(data, 0, (int)len, &msg) : -1;
    if (used < 0) {
        g.rejected[DAT_REJ_DECODE]++;
        return;
    }
    if (used != (int)len || !msg.kind) {
        g.rejected[DAT_REJ_DECODE]++;
    } else if (msg.run == g.run) {
        g.last_plant_msg = sil_now();
        if (strcmp(msg.kind, "end") == 0) {
            g.stop = 1;
        } else if (strcmp(msg.kind, "abort") == 0) {
            g.stop = 2;
        }
    } else {
        g.rejected[DAT_REJ_RUN]++;
    }
    dat_event_t_decode_cleanup(&msg);
}

/* QEMU's UART0 takes a byte per main-loop round trip (the CMSDK UART holds
 * one received byte; measured ~60 us a byte here, ~20 ms for a step's 326 B):
 * slower than the lockstep's retransmissions (the plant's SENSOR(k) every
 * 10 ms, each neighbour's FILTER(k) every 5 ms while it waits), which piled
 * up in the socket faster than the image could read them and stalled the run.
 * So a repeat of the message last forwarded on a channel (same step) goes to
 * the image only if repeat_s has passed since: the image ignores a second
 * FILTER(k) of a neighbour and answers a repeated SENSOR(k) with what it sent
 * already, so only the timing of a recovery changes, not what is computed.
 * 1: forward it; 0: held back (counted). */
static int repeat_ok(const char *channel, int64_t step)
{
    const double t = sil_now();
    int slot = -1, oldest = 0;
    for (int i = 0; i < (int)(sizeof g.fwd / sizeof g.fwd[0]); ++i) {
        if (strcmp(g.fwd[i].channel, channel) == 0) {
            slot = i;
            break;
        }
        if (g.fwd[i].t < g.fwd[oldest].t) {
            oldest = i;
        }
    }
    if (slot >= 0 && g.fwd[slot].step == step && t - g.fwd[slot].t < g.repeat_s) {
        g.repeats_held++;
        return 0;
    }
    if (slot < 0) {
        slot = oldest;
        snprintf(g.fwd[slot].channel, sizeof g.fwd[slot].channel, "%s", channel);
    }
    g.fwd[slot].step = step;
    g.fwd[slot].t = t;
    return 1;
}

/* The image's last FILTER to the neighbours in mask (bit j: g.nb[j]), as one
 * attempt (dat-agent's send_filter_to). */
static void send_own_filter(unsigned mask)
{
    for (int j = 0; j < 2; ++j) {
        if (mask & (1u << j)) {
            dtp_tag_t tag = {KIND_FILTER, g.filter_step, g.nb[j], g.filter_attempt};
            dtp_queue(&g.tp, DTP_PORT_AGENT(g.port_base, g.nb[j]), g.ch_filter, g.own_filter, g.own_filter_len, &tag);
        }
    }
    g.filter_attempt++;
    dtp_flush(&g.tp);
}

/* A COMMAND(k) of the image's (its frame's bytes) to the plant, as one attempt. */
static void send_command(const void *p, size_t len, int64_t k)
{
    dtp_tag_t tag = {KIND_COMMAND, k, -1, g.command_attempt++};
    dtp_send(&g.tp, DTP_PORT_PLANT(g.port_base), g.ch_command, p, len, &tag);
}

/* Whether FILTER (channel) of step k or a later one has been given to the
 * image already. */
static int filter_seen(const char *channel, int64_t step)
{
    for (int i = 0; i < (int)(sizeof g.fwd / sizeof g.fwd[0]); ++i) {
        if (strcmp(g.fwd[i].channel, channel) == 0) {
            return step <= g.fwd[i].step;
        }
    }
    return 0;
}

/* The image's FILTER(k) again, to neighbour `who` (the channel's suffix),
 * if the image has sent it: dat-agent's answer to a repeated FILTER(k). */
static void reply_filter(const char *who, int64_t step)
{
    int j = -1;
    for (int k = 0; k < 2; ++k) {
        char id[16];
        snprintf(id, sizeof id, "%d", g.nb[k]);
        j = strcmp(who, id) == 0 ? k : j;
    }
    const double t = sil_now();
    if (j < 0 || step != g.filter_step || g.own_filter_len == 0 || t - g.last_reply[j] < g.retransmit_s) {
        return;
    }
    g.last_reply[j] = t;
    send_own_filter(1u << j);
    g.filter_replies++;
}

/* A waiting dat-agent re-sends its FILTER(k) every --retransmit-ms to the
 * neighbours whose FILTER(k) it lacks (they answer a repeat with theirs);
 * the image keeps no such timer (it repeats its FILTER(k) only to a repeated
 * SENSOR(k), which the plant sends every 10 ms and the bridge passes on every
 * --repeat-ms), so the bridge does it for it: while the image has sent
 * FILTER(k) and no COMMAND(k), to each neighbour whose FILTER_j(k) it has not
 * given the image. Without it a neighbour's lost FILTER(k) (a finished
 * neighbour keeps no timer either) was waited for ever under heavy loss. */
static int image_waits(void)
{
    /* FILTER(k), no COMMAND(k) but the "waiting" one, which the image sends to every repeated SENSOR(k)
     * while it waits: until 2026-12-24 that one ended the retransmission (command_step), and a step
     * whose SENSOR had been repeated once (after --repeat-ms) waited on the plant's repeats alone */
    return g.own_filter_len > 0 && g.filter_step >= 0 && g.done_step < g.filter_step;
}

static void retransmit_filter(double t)
{
    if (!image_waits() || t - g.last_retransmit < g.retransmit_s) {
        return;
    }
    g.last_retransmit = t;
    unsigned missing = 0;
    for (int j = 0; j < 2; ++j) {
        if (!filter_seen(g.ch_nb_filter[j], g.filter_step)) {
            missing |= 1u << j;
            g.filter_retransmits++;
        }
    }
    if (missing) {
        send_own_filter(missing);
    }
}

/* A SENSOR(k) given to the image: the first of a newer step is kept; one of
 * the same step that differs, before the image's COMMAND(k), makes which copy
 * the image used unknown (the bridge then answers no repeat of k). */
static void note_sensor(const void *data, size_t len, int64_t k)
{
    if (k > g.sensor_step && len <= sizeof g.last_sensor) {
        memcpy(g.last_sensor, data, len);
        g.last_sensor_len = len;
        g.sensor_step = k;
        g.sensor_uniform = 1;
    } else if (k == g.sensor_step && g.done_step < k &&
               (len != g.last_sensor_len || memcmp(data, g.last_sensor, len) != 0)) {
        g.sensor_uniform = 0;
    }
}

/* A repeated SENSOR(k) of a step the image has finished (the plant lost its
 * COMMAND(k)), the same bytes as the SENSOR(k) it was given: answered here
 * with what the image answers it with, its FILTER(k) to both neighbours and
 * its COMMAND(k) (dat_cm_task.c, on_sensor), without the ~20 ms of UART0 and
 * the --repeat-ms hold-back (a lost COMMAND of the image cost 100 ms a try,
 * and a few in a row under heavy loss took a step near the plant's 1 s
 * agent timeout). Only the COMMAND's count of rejected messages may be
 * older than the image's now. 1: answered. */
static int answer_repeated_sensor(const void *data, size_t len, int64_t k)
{
    if (k < 0 || k != g.done_step || k != g.sensor_step || !g.sensor_uniform || !g.own_command_len ||
        len != g.last_sensor_len || memcmp(data, g.last_sensor, len) != 0) {
        return 0;
    }
    if (g.filter_step == k && g.own_filter_len) {
        send_own_filter(3u);
    }
    send_command(g.own_command, g.own_command_len, k);
    g.sensor_replies++;
    return 1;
}

/* A message from the inbox: the image's messages go to UART0 (it checks
 * them itself, by the ports' common rule), the EVENT is read here too. */
static void on_lcm(const char *channel, const void *data, size_t len)
{
    if (strncmp(channel, g.prefix, g.prefix_len) != 0) {
        g.rejected[DAT_REJ_RUN]++;
        return;
    }
    const char *rest = channel + g.prefix_len;
    /* SENSOR, FILTER, EVENT: the step at byte 12 of each (after hash 8 and run 4) */
    const int64_t msg_step = len >= 20 ? (int64_t)be_u64((const uint8_t *)data + 12) : INT64_MIN;
    const int is_sensor = strncmp(rest, "SENSOR_", 7) == 0;
    if (is_sensor) {
        if (len >= 20) {
            const int64_t k = msg_step;
            if (k == g.kill_at) {
                fprintf(stderr, "agent %d: fault injection: killing myself (and so QEMU) at step %lld\n", g.id,
                        (long long)k);
                raise(SIGKILL);
            }
            if (k == g.exit_at) {
                fprintf(stderr, "agent %d: fault injection: exiting at step %lld\n", g.id, (long long)k);
                g.fatal = 75;
                return;
            }
            if (k == 0) {
                g.joined = 1;
            }
        }
        g.last_plant_msg = sil_now();
        if (answer_repeated_sensor(data, len, msg_step)) {
            return;
        }
        if (g.sensor_since == 0) {
            g.sensor_since = g.last_plant_msg;
        }
    } else if (strncmp(rest, "FILTER_", 7) == 0) {
        if (filter_seen(channel, msg_step)) {
            /* A repeat (or an older step) of a neighbour's FILTER already
             * given to the image: the image needs no second copy (the socket
             * loses nothing). The neighbour is still waiting, so it may lack
             * the image's FILTER(k): answered with it, as dat-agent does,
             * at most once per --retransmit-ms, to that neighbour only. */
            reply_filter(rest + 7, msg_step);
            return;
        }
    } else if (strcmp(rest, "EVENT") == 0) {
        on_event(data, len);
        if (!g.joined) {
            /* read here (an end or abort stops the bridge and QEMU), not
             * forwarded: the image rejects an EVENT before SENSOR(0) latched
             * its run, which dat-agent, knowing its run, takes (the start
             * event would count as the image's one rejection of every run) */
            return;
        }
    } else {
        g.rejected[DAT_REJ_DECODE]++; /* not a channel an agent reads */
        return;
    }
    if (repeat_ok(channel, msg_step)) {
        if (is_sensor) {
            note_sensor(data, len, msg_step);
        }
        if (uart_send(data, len) != 0) {
            g.fatal = 1;
        }
    }
}

/* the image's HELLO: checked against what dat-sil asked for, then sent with
 * the run id (the image's is -1 until SENSOR(0) latches it) and our pid */
static void on_image_hello(const uint8_t *p, uint16_t len)
{
    dat_hello_t h;
    if (!dat_lcm_hello_ok(p, len, DAT_MAX_NEIGHBORS) || dat_hello_t_decode(p, 0, len, &h) != (int)len) {
        fprintf(stderr, "agent %d: the image sent a HELLO that does not decode\n", g.id);
        g.unknown_frames++;
        return;
    }
    const int ok = h.agent == g.id && h.algorithm == IMG_ALGORITHM && h.dim == IMG_DIM && h.num_neighbors == 2 &&
                   h.neighbor[0] == g.nb[0] && h.neighbor[1] == g.nb[1] && strcmp(h.arith, g.target->arith) == 0;
    if (!ok) {
        fprintf(stderr,
                "agent %d: the image %s is not the agent asked for: its HELLO says agent %d, algorithm %d, p %d, "
                "%d neighbours (%d, %d), arithmetic %s; expected agent %d, algorithm %d, p %d, neighbours %d, %d, %s "
                "(--target %s)\n",
                g.id, g.image, h.agent, h.algorithm, h.dim, h.num_neighbors, h.num_neighbors > 0 ? h.neighbor[0] : -1,
                h.num_neighbors > 1 ? h.neighbor[1] : -1, h.arith, g.id, IMG_ALGORITHM, IMG_DIM, g.nb[0], g.nb[1],
                g.target->arith, g.target->name);
        g.fatal = 2;
    } else {
        h.run = g.run;
        h.pid = (int32_t)getpid();
        unsigned char buf[512];
        int n = dat_hello_t_encoded_size(&h);
        if (n > 0 && n <= (int)sizeof buf && dat_hello_t_encode(buf, 0, (int)sizeof buf, &h) >= 0) {
            dtp_queue(&g.tp, DTP_PORT_PLANT(g.port_base), g.ch_hello, buf, (size_t)n, NULL);
            dtp_queue(&g.tp, g.bus_port, g.ch_hello, buf, (size_t)n, NULL);
            dtp_flush(&g.tp);
            g.hellos++;
        }
    }
    dat_hello_t_decode_cleanup(&h);
}

static void on_frame(const uint8_t *p, uint16_t len)
{
    g.frames_in++;
    g.last_frame = sil_now();
    if (len < 8) {
        g.unknown_frames++;
        return;
    }
    const int64_t hash = (int64_t)be_u64(p);
    if ((hash == __dat_filter_t_get_hash() || hash == __dat_command_t_get_hash()) && len >= 20) {
        g.sensor_since = 0; /* an answer (a HELLO is not one: an image stuck before step 0 says hello) */
    }
    const int64_t k = len >= 20 ? (int64_t)be_u64(p + 12) : -1; /* FILTER, COMMAND: the step after hash and run */
    if (hash == __dat_filter_t_get_hash() && len >= 20) {
        if (k != g.filter_step) {
            g.filter_step = k;
            g.filter_attempt = 0;
            dtp_set_step(&g.tp, k);
        }
        memcpy(g.own_filter, p, len);
        g.own_filter_len = len;
        send_own_filter(3u);
    } else if (hash == __dat_command_t_get_hash() && len >= 20) {
        if (k != g.command_step) {
            g.command_step = k;
            g.command_attempt = 0;
        }
        dat_command_t c;
        if (dat_command_t_decode(p, 0, len, &c) == (int)len) {
            g.image_rejected = c.rejected;
            if (c.status != CMD_STATUS_WAITING && k >= g.done_step) {
                g.done_step = k;
                memcpy(g.own_command, p, len);
                g.own_command_len = len;
            }
        }
        send_command(p, len, k);
    } else if (hash == __dat_hello_t_get_hash()) {
        on_image_hello(p, len);
    } else {
        g.unknown_frames++;
    }
}

/* ---------------------------------------------------------- main */

static void usage(FILE *f)
{
    fprintf(f, "usage: dat-pil-agent --target cortex-m4f|cortex-m3|cortex-m0 --image ELF [--qemu PATH]\n"
               "                     [--silence-timeout S] [--connect-timeout S] [--repeat-ms MS]\n"
               "                     [--qemu-arg ARG]... DAT-AGENT-OPTIONS...\n"
               "  runs the Cortex-M production image under QEMU as one agent of a lockstep dat-sil run\n"
               "  (firmware/port/cortex-m/README.md, \"Processor in the loop\"); DAT-AGENT-OPTIONS as dat-agent's.\n");
}

/* a value differs from the image's: said, exit 2 */
static const char *g_check_path; /* --check-scenario FILE */
static scenario_t g_check_scn;   /* ... as loaded */

/* The line of the --check-scenario file that set what the option `what`
 * carries (0: a default, or no such key). */
static int check_line(const char *what)
{
    static const struct {
        const char *opt, *keys[3];
    } map[] = {
        {"--n", {"n"}}, {"--algorithm", {"algorithm"}}, {"--p", {"p"}},
        {"--neighbors", {"graph", "edges", "neighbors"}}, {"--alpha", {"alpha"}}, {"--beta", {"beta"}},
        {"--gamma", {"gamma"}}, {"--dt", {"dt"}}, {"--eps", {"boundary_eps"}}, {"--upsilon0", {"upsilon0"}},
    };
    int line = 0;
    for (size_t i = 0; i < sizeof map / sizeof map[0]; ++i) {
        if (strncmp(what, map[i].opt, strlen(map[i].opt)) == 0 &&
            (what[strlen(map[i].opt)] == '\0' || what[strlen(map[i].opt)] == ' ')) {
            for (int k = 0; k < 3 && map[i].keys[k]; ++k) {
                const int l = scenario_key_line(&g_check_scn, map[i].keys[k]);
                line = l > line ? l : line;
            }
        }
    }
    return line;
}

static int refuse(const char *what, const char *given, const char *image_has)
{
    char where[1200] = "";
    if (g_check_path) {
        const int line = check_line(what);
        if (line > 0) {
            snprintf(where, sizeof where, "%s:%d: ", g_check_path, line);
        } else {
            snprintf(where, sizeof where, "%s: ", g_check_path);
        }
    }
    fprintf(stderr, "%sagent %d: %s %s, but the image %s was built for %s (firmware/port/cortex-m/main.c, "
                    "dat_cm_board.h); nothing started\n", where, g.id, what, given, g.image, image_has);
    return 2;
}

static int check_double(const char *opt, double v, double want)
{
    if (v != want) {
        char a[64], b[64];
        snprintf(a, sizeof a, "%.17g", v);
        snprintf(b, sizeof b, "%s %.17g", opt, want);
        return refuse(opt, a, b);
    }
    return 0;
}

int main(int argc, char **argv)
{
    signal(SIGPIPE, SIG_IGN);
    g.uart = -1;
    g.id = -1;
    g.kill_at = g.exit_at = -1;
    g.filter_step = g.command_step = g.done_step = g.sensor_step = -1;
    double alpha = NAN, beta = NAN, gamma_ = NAN, dt = NAN, eps = 0, ups0[DAT_MAX_DIM] = {0}, nb[64];
    int n = -1, alg = 0, p = 0, nnb = -1, realtime = 0, log_control = 0, multi_host = 0, rejoin = 0, check_only = 0;
    const char *prefix = "DAT_", *url = "udpm://239.255.76.67:7667?ttl=0", *faults = NULL;
    const char *target = NULL, *qemu_bin = "qemu-system-arm";
    double plant_timeout = 5.0, join_timeout = 120.0, silence = 5.0, connect_timeout = 10.0, retransmit_ms = 5.0, ignored;
    g.run = -1;
    g.port_base = -1;
    g.repeat_s = 0.1;
    static const struct option opts[] = {
        {"id", 1, 0, 'i'}, {"n", 1, 0, 'n'}, {"algorithm", 1, 0, 'a'}, {"p", 1, 0, 'p'},
        {"neighbors", 1, 0, 'N'}, {"alpha", 1, 0, 'A'}, {"beta", 1, 0, 'B'}, {"gamma", 1, 0, 'G'},
        {"kappa", 1, 0, 'K'}, {"dt", 1, 0, 'd'}, {"eps", 1, 0, 'e'}, {"upsilon0", 1, 0, 'U'},
        {"run", 1, 0, 'r'}, {"prefix", 1, 0, 'P'}, {"url", 1, 0, 'u'}, {"plant-timeout", 1, 0, 'T'},
        {"join-timeout", 1, 0, 'J'}, {"retransmit-ms", 1, 0, 'R'}, {"port-base", 1, 0, 'b'},
        {"realtime", 0, 0, 't'}, {"rt-priority", 1, 0, 'Y'}, {"log-control", 0, 0, 'l'}, {"faults", 1, 0, 'f'},
        {"kill-at-step", 1, 0, 'k'}, {"exit-at-step", 1, 0, 'x'}, {"rejoin", 0, 0, 'j'},
        {"multi-host", 0, 0, 'M'}, {"target", 1, 0, 'X'}, {"check-scenario", 1, 0, 'Z'}, {"image", 1, 0, 'I'}, {"qemu", 1, 0, 'Q'},
        {"silence-timeout", 1, 0, 'S'}, {"connect-timeout", 1, 0, 'C'}, {"repeat-ms", 1, 0, 'W'},
        {"qemu-arg", 1, 0, 'q'}, {"check-only", 0, 0, 'O'}, {"help", 0, 0, 'h'}, {0, 0, 0, 0},
    };
    const char *P = "dat-pil-agent";
    int c;
    long step;
    while ((c = getopt_long(argc, argv, "", opts, NULL)) != -1) {
        int bad = 0;
        switch (c) {
        case 'i': bad = sil_opt_int(P, "--id", optarg, 0, 65535, &g.id); break;
        case 'n': bad = sil_opt_int(P, "--n", optarg, 2, 65535, &n); break;
        case 'a': bad = sil_opt_int(P, "--algorithm", optarg, 1, 2, &alg); break;
        case 'p': bad = sil_opt_int(P, "--p", optarg, 1, DAT_MAX_DIM, &p); break;
        case 'N':
            nnb = sil_parse_ids(optarg, nb, 64);
            if (nnb < 1) {
                fprintf(stderr, "%s: --neighbors '%s': expected agent ids separated by commas\n", P, optarg);
                bad = 1;
            }
            break;
        case 'A': bad = sil_opt_finite(P, "--alpha", optarg, &alpha); break;
        case 'B': bad = sil_opt_finite(P, "--beta", optarg, &beta); break;
        case 'G': bad = sil_opt_finite(P, "--gamma", optarg, &gamma_); break;
        case 'K': bad = sil_opt_finite(P, "--kappa", optarg, &ignored); break; /* Algorithm 2 only */
        case 'd': bad = sil_opt_finite(P, "--dt", optarg, &dt); break;
        case 'e': bad = sil_opt_finite(P, "--eps", optarg, &eps); break;
        case 'U':
            if (sil_parse_list(optarg, ups0, DAT_MAX_DIM) < 1) { /* '' too: 1 to 3 numbers */
                fprintf(stderr, "%s: bad --upsilon0 '%s'\n", P, optarg);
                return 2;
            }
            break;
        case 'r': bad = sil_opt_int(P, "--run", optarg, 0, INT32_MAX, &g.run); break;
        case 'P': prefix = optarg; break;
        case 'u': url = optarg; break;
        case 'T': bad = sil_opt_double(P, "--plant-timeout", optarg, 1e-3, 1e6, &plant_timeout); break;
        case 'J': bad = sil_opt_double(P, "--join-timeout", optarg, 1e-3, 1e6, &join_timeout); break;
        case 'R': bad = sil_opt_double(P, "--retransmit-ms", optarg, 1, 1e6, &retransmit_ms); break; /* the bridge's FILTER replies */
        case 'b': bad = sil_opt_int(P, "--port-base", optarg, 1024, 65535, &g.port_base); break;
        case 't': realtime = 1; break;
        case 'Y': bad = sil_opt_double(P, "--rt-priority", optarg, 0, 99, &ignored); break;
        case 'l': log_control = 1; break;
        case 'f': faults = optarg; break;
        case 'k': bad = sil_opt_long(P, "--kill-at-step", optarg, 0, LONG_MAX, &step); g.kill_at = step; break;
        case 'x': bad = sil_opt_long(P, "--exit-at-step", optarg, 0, LONG_MAX, &step); g.exit_at = step; break;
        case 'j': rejoin = 1; break;
        case 'M': multi_host = 1; break;
        case 'X': target = optarg; break;
        case 'Z': g_check_path = optarg; break;
        case 'O': check_only = 1; break;
        case 'I': g.image = optarg; break;
        case 'Q': qemu_bin = optarg; break;
        case 'S': bad = sil_opt_double(P, "--silence-timeout", optarg, 0.01, 1e6, &silence); break;
        case 'C': bad = sil_opt_double(P, "--connect-timeout", optarg, 0.01, 1e6, &connect_timeout); break;
        case 'W':
            bad = sil_opt_double(P, "--repeat-ms", optarg, 0, 1e6, &g.repeat_s);
            g.repeat_s /= 1000.0;
            break;
        case 'q':
            if (g.nqemu_args >= (int)(sizeof g.qemu_args / sizeof g.qemu_args[0])) {
                fprintf(stderr, "%s: at most %zu --qemu-arg\n", P, sizeof g.qemu_args / sizeof g.qemu_args[0]);
                bad = 1;
            } else {
                g.qemu_args[g.nqemu_args++] = optarg;
            }
            break;
        case 'h': usage(stdout); return 0;
        default: usage(stderr); return 2;
        }
        if (bad) {
            return 2;
        }
    }
    if (optind != argc) {
        fprintf(stderr, "%s: unexpected argument '%s'\n", P, argv[optind]);
        return 2;
    }
    if (g_check_path) {
        /* agent 0 of the scenario as dat-sil would start it (sil/launcher.c,
         * agent_argv: the same doubles), checked below and nothing started:
         * make pil runs this before dat-sil */
        char err[512];
        if (scenario_load(g_check_path, &g_check_scn, err, sizeof err) != 0) {
            fprintf(stderr, "%s\n", err);
            return 2;
        }
        double x0[SCN_MAX_DIM], v0[SCN_MAX_DIM], r0[SCN_MAX_DIM], vr0[SCN_MAX_DIM], u0[SCN_MAX_DIM];
        g.id = DAT_CM_AGENT_ID;
        scenario_initial(&g_check_scn, g.id, x0, v0, r0, vr0, u0);
        n = g_check_scn.n;
        alg = g_check_scn.algorithm;
        p = g_check_scn.p;
        nnb = g_check_scn.degree[g.id] < 64 ? g_check_scn.degree[g.id] : 64;
        for (int j = 0; j < nnb; ++j) {
            nb[j] = g_check_scn.neighbors[g.id][j];
        }
        alpha = g_check_scn.alpha;
        beta = g_check_scn.beta;
        gamma_ = g_check_scn.gamma;
        dt = g_check_scn.dt;
        eps = g_check_scn.boundary_eps;
        for (int k = 0; k < DAT_MAX_DIM && k < SCN_MAX_DIM; ++k) {
            ups0[k] = u0[k];
        }
        g.run = 0;
        g.port_base = 1024;
    }
    for (size_t k = 0; target && k < sizeof targets / sizeof targets[0]; ++k) {
        if (strcmp(target, targets[k].name) == 0) {
            g.target = &targets[k];
        }
    }
    const char *missing = !g.target ? "--target cortex-m4f|cortex-m3|cortex-m0"
                          : !g.image ? "--image ELF"
                          : g.id < 0 ? "--id I"
                          : n < 0 ? "--n N"
                          : nnb < 1 ? "--neighbors j,k"
                          : g.run < 0 ? "--run RUN"
                          : g.port_base < 0 ? "--port-base PORT"
                          : alg == 0 ? "--algorithm 1"
                          : p == 0 ? "--p P"
                          : isnan(alpha) ? "--alpha A"
                          : isnan(beta) ? "--beta B"
                          : isnan(gamma_) ? "--gamma G"
                          : isnan(dt) ? "--dt DT"
                                      : NULL;
    if (missing) {
        if (target && !g.target) {
            fprintf(stderr, "%s: --target %s: expected cortex-m4f, cortex-m3 or cortex-m0\n", P, target);
        } else {
            fprintf(stderr, "%s: %s is required\n", P, missing);
        }
        usage(stderr);
        return 2;
    }
    /* what the image cannot do */
    if (strcmp(g.target->arith, DAT_ARITH_NAME) != 0) {
        fprintf(stderr, "agent %d: the %s image computes in %s, this dat-pil-agent and its build's agents in %s: "
                        "use build/host-%s/dat-pil-agent (and that build's dat-agent for the others); nothing started\n",
                g.id, g.target->name, g.target->arith, DAT_ARITH_NAME, g.target->arith);
        return 2;
    }
    if (realtime) {
        fprintf(stderr, "agent %d: --realtime: the image runs the lockstep protocol only (it steps on SENSOR(k) of "
                        "its step); nothing started\n", g.id);
        return 2;
    }
    if (rejoin) {
        fprintf(stderr, "agent %d: --rejoin: a fresh image waits for SENSOR(0), it cannot join a run under way "
                        "(--restart-agent); nothing started\n", g.id);
        return 2;
    }
    char buf[64], want[64];
    snprintf(buf, sizeof buf, "%d", g.id);
    snprintf(want, sizeof want, "agent %d", DAT_CM_AGENT_ID);
    if (g.id != DAT_CM_AGENT_ID) {
        return refuse("--id", buf, want);
    }
    snprintf(buf, sizeof buf, "%d", n);
    snprintf(want, sizeof want, "a ring of %d agents", DAT_CM_RING_N);
    if (n != DAT_CM_RING_N) {
        return refuse("--n", buf, want);
    }
    snprintf(buf, sizeof buf, "%d", alg);
    if (alg != IMG_ALGORITHM) {
        return refuse("--algorithm", buf, "Algorithm 1");
    }
    snprintf(buf, sizeof buf, "%d", p);
    if (p != IMG_DIM) {
        return refuse("--p", buf, "p = 2");
    }
    g.nb[0] = IMG_NB_LO;
    g.nb[1] = IMG_NB_HI;
    if (nnb != 2 || nb[0] != g.nb[0] || nb[1] != g.nb[1]) {
        snprintf(want, sizeof want, "neighbours %d,%d", g.nb[0], g.nb[1]);
        for (int j = 0, o = 0; j < nnb && o < (int)sizeof buf - 12; ++j) {
            o += snprintf(buf + o, sizeof buf - (size_t)o, "%s%.17g", j ? "," : "", nb[j]);
        }
        return refuse("--neighbors", buf, want);
    }
    int rc = check_double("--alpha", alpha, IMG_ALPHA);
    rc = rc ? rc : check_double("--beta", beta, IMG_BETA);
    rc = rc ? rc : check_double("--gamma", gamma_, IMG_GAMMA);
    rc = rc ? rc : check_double("--dt", dt, 1.0 / DAT_CM_RATE_HZ);
    rc = rc ? rc : check_double("--eps", eps, 0.0);
    for (int k = 0; !rc && k < DAT_MAX_DIM; ++k) {
        rc = check_double("--upsilon0 (each component)", ups0[k], 0.0);
    }
    if (rc) {
        return rc;
    }
    if (g.port_base + DTP_PORTS(n) > 65536) {
        fprintf(stderr, "agent %d: --port-base must leave room for %d ports in 1024..65535\n", g.id, DTP_PORTS(n));
        return 2;
    }
    char err[256];
    g.bus_port = dtp_url_port(url, err, sizeof err);
    const int ttl = dtp_url_ttl(url);
    if (g.bus_port < 0 || ttl < 0) {
        fprintf(stderr, "agent %d: --url %s\n", g.id, g.bus_port < 0 ? err : DTP_BAD_TTL);
        return 2;
    }
    if (ttl > 0 && !multi_host) {
        fprintf(stderr, "agent %d: --url ttl=%d would send multicast off this host (add --multi-host if that is meant)\n",
                g.id, ttl);
        return 2;
    }
    dtp_fault_t fault;
    memset(&fault, 0, sizeof fault);
    if (faults && dtp_parse_faults(faults, &fault, err, sizeof err) != 0) {
        fprintf(stderr, "agent %d: --faults: %s\n", g.id, err);
        return 2;
    }
    if (access(g.image, R_OK) != 0) {
        fprintf(stderr, "agent %d: --image %s: %s (make firmware TARGET=%s builds it); nothing started\n", g.id,
                g.image, strerror(errno), g.target->name);
        return 2;
    }
    if (g_check_path) {
        printf("%s: agent 0 is the configuration of the %s image %s\n", g_check_path, g.target->name, g.image);
        return 0;
    }
    if (check_only) {
        return 0; /* --check-only (dat-agent's): the command line is one the image can run; nothing started */
    }
    snprintf(g.prefix, sizeof g.prefix, "%s", prefix);
    g.prefix_len = strlen(g.prefix);
    snprintf(g.ch_command, sizeof g.ch_command, "%sCOMMAND_%d", prefix, g.id);
    snprintf(g.ch_filter, sizeof g.ch_filter, "%sFILTER_%d", prefix, g.id);
    snprintf(g.ch_hello, sizeof g.ch_hello, "%sHELLO", prefix);
    snprintf(g.ch_rtstats, sizeof g.ch_rtstats, "%sRTSTATS_%d", prefix, g.id);
    for (int j = 0; j < 2; ++j) {
        snprintf(g.ch_nb_filter[j], sizeof g.ch_nb_filter[j], "%sFILTER_%d", prefix, g.nb[j]);
    }
    g.retransmit_s = retransmit_ms / 1000.0;
    dat_frame_rx_init(&g.rx);

    prctl(PR_SET_PDEATHSIG, SIGTERM); /* never outlive the launcher */
    sil_on_stop_signals(on_signal);

    if (dtp_open(&g.tp, DTP_PORT_AGENT(g.port_base, g.id), err, sizeof err) != 0) {
        fprintf(stderr, "agent %d: transport: %s\n", g.id, err);
        return 1;
    }
    if (ttl && dtp_set_ttl(&g.tp, ttl) != 0) {
        fprintf(stderr, "agent %d: cannot set ttl %d: %s\n", g.id, ttl, strerror(errno));
        dtp_close(&g.tp);
        return 1;
    }
    if (log_control) {
        g.tp.tap_port = DTP_PORT_TAP(g.port_base);
    }
    dtp_set_faults(&g.tp, &fault, (uint32_t)(g.id + 1));

    if (start_qemu(qemu_bin, connect_timeout) != 0) {
        stop_qemu();
        dtp_close(&g.tp);
        return g_signal ? 128 + (int)g_signal : 1;
    }
    fprintf(stderr, "agent %d: %s image %s under QEMU (pid %d)\n", g.id, g.target->name, g.image, (int)g.qemu);
    const double t0 = sil_now();
    g.last_frame = t0;
    g.last_plant_msg = t0;
    rc = 0;
    while (!g_signal && !g.stop && !g.fatal) {
        struct pollfd pf[2] = {{dtp_fd(&g.tp), POLLIN, 0}, {g.uart, (short)(POLLIN | (g.outq_len ? POLLOUT : 0)), 0}};
        /* a message held back by --faults reorder goes before we block, as dat-agent's do (dtp_recv with a
         * timeout): held until the bridge's next send, a COMMAND of the image waited for the plant's repeat */
        dtp_release_reordered(&g.tp);
        int r = poll(pf, 2, image_waits() ? (int)(g.retransmit_s * 1000 + 0.5) : 20); /* retransmit_filter's period */
        if (r < 0 && errno != EINTR) {
            fprintf(stderr, "agent %d: poll: %s\n", g.id, strerror(errno));
            rc = 1;
            break;
        }
        if (g_signal) {
            /* the wait a signal cut short judges neither the image, nor QEMU (dat-sil's SIGTERM goes to
             * the process group: QEMU ends by the same signal), nor the plant (agent_main.c) */
            break;
        }
        const char *ch;
        const void *d;
        size_t l;
        int got = 0;
        while (!g.fatal && (got = dtp_recv(&g.tp, 0, &ch, &d, &l)) > 0) {
            on_lcm(ch, d, l);
        }
        if (got < 0 && !g.fatal) {
            fprintf(stderr, "agent %d: receive error: %s\n", g.id, strerror(errno));
            rc = 1;
            break;
        }
        if (g.fatal) {
            break;
        }
        if (r > 0 && (pf[1].revents & (POLLIN | POLLHUP | POLLERR))) {
            uint8_t in[4096];
            ssize_t m;
            while ((m = read(g.uart, in, sizeof in)) > 0) {
                for (ssize_t i = 0; i < m; ++i) {
                    const uint16_t fl = dat_frame_rx_feed(&g.rx, in[i]);
                    if (fl > 0) {
                        on_frame(g.rx.payload, fl);
                    }
                }
            }
            g.frame_errors = (long)g.rx.errors;
            if (m == 0 || (m < 0 && errno != EAGAIN && errno != EINTR)) {
                if (g_signal) {
                    break; /* QEMU ends by the signal that stops the bridge */
                }
                uart_lost(m == 0 ? "end of file" : strerror(errno));
                rc = 1;
                break;
            }
        }
        if (g.fatal) {
            break;
        }
        if (g.outq_len && uart_flush() != 0) {
            rc = 1;
            break;
        }
        const double t = sil_now();
        if (g_signal) {
            break; /* as after the poll: a signal while the messages and frames were handled */
        }
        retransmit_filter(t);
        if (qemu_ended()) {
            qemu_dead_message(g.joined ? "during the run" : "before the run started (before SENSOR(0))");
            rc = 1;
            break;
        }
        if (!g.joined && t - g.last_frame > silence) {
            fprintf(stderr, "agent %d: QEMU (pid %d) runs, but the image sent nothing on UART0 for %.1f s (%s: a "
                            "HELLO every 20 ms until SENSOR(0)); stopping it\n", g.id, (int)g.qemu, t - g.last_frame,
                    g.hellos ? "after its hellos" : "no HELLO at all");
            rc = 1;
            break;
        }
        if (g.sensor_since > 0 && t - g.sensor_since > silence) {
            fprintf(stderr, "agent %d: QEMU (pid %d) runs, but the image has not answered the SENSOR given to it "
                            "%.1f s ago (nothing on UART0 since; %ld frames in, %ld out, %ld bad); stopping it\n",
                    g.id, (int)g.qemu, t - g.sensor_since, g.frames_in, g.frames_out, g.frame_errors);
            rc = 1;
            break;
        }
        const double limit = g.joined ? plant_timeout : join_timeout;
        if (t - g.last_plant_msg > limit) {
            fprintf(stderr, "agent %d: no message from the plant for %g s%s; exiting\n", g.id, limit,
                    g.joined ? "" : ", before its first SENSOR (--join-timeout)");
            rc = 3;
            break;
        }
    }
    if (g.stop == 2 && g.sensor_since > 0 && !qemu_ended()) {
        /* the plant gave up on this agent first (its agent timeout is shorter
         * than --silence-timeout): say that it is the image, and QEMU's state */
        const char st = sil_proc_state((int)g.qemu);
        fprintf(stderr, "agent %d: the run was aborted while the image had not answered the SENSOR given to it %.1f s "
                        "before (QEMU pid %d, %s, %s, is %s)\n", g.id, sil_now() - g.sensor_since, (int)g.qemu,
                g.target->name, g.image,
                st == 'T' || st == 't' ? "stopped (SIGSTOP or a debugger)"
                : st == 'R'            ? "running: the image is stuck or too slow"
                : st == 'D'            ? "blocked in the kernel (state D)"
                                       : "sleeping: the image does not answer");
    }
    if (g.stop) {
        uart_flush(); /* the EVENT to the image too (it stops), as far as QEMU takes it */
        send_rtstats();
    }
    if (g.fatal) {
        rc = g.fatal;
    }
    stop_qemu();
    fprintf(stderr, "agent %d: image frames in %ld, out %ld (%ld repeats held back), bad %ld, unknown %ld; the image "
                    "rejected %lld messages; %ld repeated FILTERs answered with the image's, %ld re-sent to a neighbour "
                    "whose FILTER was missing, %ld repeated SENSORs of a finished step answered with its COMMAND\n",
            g.id, g.frames_in, g.frames_out, g.repeats_held, g.frame_errors, g.unknown_frames,
            (long long)g.image_rejected, g.filter_replies, g.filter_retransmits, g.sensor_replies);
    uint32_t own = 0;
    for (int k = 0; k < DAT_REJ_COUNT; ++k) {
        own += g.rejected[k];
    }
    if (own) {
        fprintf(stderr, "agent %d: the bridge rejected %u messages:", g.id, own);
        for (int k = 0; k < DAT_REJ_COUNT; ++k) {
            if (g.rejected[k]) {
                fprintf(stderr, " %s=%u", dat_reject_names[k], g.rejected[k]);
            }
        }
        fprintf(stderr, "\n");
    }
    dtp_close(&g.tp);
    if (g_signal && !rc) {
        rc = 128 + (int)g_signal;
    }
    return rc;
}
