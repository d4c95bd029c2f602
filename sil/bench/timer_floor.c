/*
 * dat-bench-timer - the real-time mode's floor: N processes, each running a
 * periodic task from its own timerfd at dt that does nothing, under the
 * policy dat-sil --realtime gives its agents and plant. The missed periods it
 * counts are what this machine's scheduling alone costs a 1 kHz task; `make
 * bench` reports them beside real-time mode's (sil/bench/bench_sil.py).
 *
 *   dat-bench-timer [--n N] [--duration S] [--dt DT] [--rt-priority P]
 *
 * --n 11 (default): the 10 agents' tasks and the plant's of paper case 1;
 * --duration 20 s, --dt 0.001 s; --rt-priority P > 0: SCHED_FIFO P where
 * permitted (as dat-sil's default, P = 10), 0: normal priority (default 10).
 * Every process also locks its memory and sets a 1 ns timer slack, as
 * dtp_rt_prepare() does for the agents.
 *
 * A process counts a period as missed as dat-agent does: a timerfd read that
 * returns e > 1 expirations missed e - 1 periods. Each missed stretch is also
 * sorted by its length (dtp_stretch_bin: 1, 2-4, 5-9, 10-49, >= 50 periods),
 * as dat-agent reports its own, which tells single late wakeups from
 * whole-machine stalls.
 *
 * Prints one JSON line. Exit 0 when every process reported, 1 otherwise
 * (naming the process), 2 on bad usage.
 */
#include <errno.h>
#include <math.h>
#include <poll.h>
#include <signal.h>
#include <stdint.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <sys/timerfd.h>
#include <sys/wait.h>
#include <time.h>
#include <unistd.h>

#include "transport.h"

typedef struct {
    int32_t ok;
    int32_t memory_locked;
    char policy[32];
    int64_t periods; /* periods run */
    int64_t missed;  /* periods not run */
    int64_t by_stretch[DTP_STRETCH_BINS];
    double max_late_us; /* largest |interval - dt| between two runs */
} timer_result_t;

static double now_s(void)
{
    struct timespec ts;
    clock_gettime(CLOCK_MONOTONIC, &ts);
    return (double)ts.tv_sec + 1e-9 * (double)ts.tv_nsec;
}

static void child(int wfd, double duration, double dt, int prio)
{
    timer_result_t r;
    memset(&r, 0, sizeof r);
    char err[128];
    if (prio > 0) {
        /* if not permitted: normal priority, as dat-sil then runs its agents */
        (void)dtp_rt_priority(prio, err, sizeof err);
    }
    r.memory_locked = dtp_rt_prepare(err, sizeof err) == 0;
    dtp_sched_name(r.policy, sizeof r.policy);
    const int tfd = timerfd_create(CLOCK_MONOTONIC, TFD_CLOEXEC | TFD_NONBLOCK);
    if (tfd < 0) {
        _exit(3);
    }
    const long ns = (long)(dt * 1e9 + 0.5);
    struct itimerspec its;
    its.it_interval.tv_sec = ns / 1000000000L;
    its.it_interval.tv_nsec = ns % 1000000000L;
    its.it_value = its.it_interval;
    timerfd_settime(tfd, 0, &its, NULL);
    const int64_t total = (int64_t)(duration / dt + 0.5);
    double last = now_s();
    while (r.periods + r.missed < total) {
        struct pollfd pfd = {tfd, POLLIN, 0};
        const int pr = poll(&pfd, 1, 1000);
        if (pr < 0 && errno != EINTR) {
            _exit(4);
        }
        uint64_t e = 0;
        if (pr > 0 && read(tfd, &e, sizeof e) == (ssize_t)sizeof e && e > 0) {
            /* a late last read can return expirations past the measured
             * duration: those periods are not in it (every period of the
             * duration is run or missed, no more: 901 of 900 under ASan) */
            const int64_t left = total - (r.periods + r.missed);
            if ((int64_t)e > left) {
                e = (uint64_t)left;
            }
            const double t = now_s();
            if (r.periods > 0) {
                const double late = fabs(t - last - dt) * 1e6;
                r.max_late_us = late > r.max_late_us ? late : r.max_late_us;
            }
            last = t;
            r.periods++;
            dtp_count_missed(e, &r.missed, r.by_stretch);
        }
    }
    r.ok = 1;
    if (write(wfd, &r, sizeof r) != (ssize_t)sizeof r) {
        _exit(5);
    }
    _exit(0);
}

static int parse(const char *opt, const char *s, double lo, double hi, double *out)
{
    char *end;
    errno = 0;
    const double v = strtod(s, &end);
    if (*s == '\0' || *end != '\0' || errno != 0 || !(v >= lo && v <= hi)) {
        fprintf(stderr, "dat-bench-timer: %s must be a number in [%g, %g] (got '%s')\n", opt, lo, hi, s);
        return -1;
    }
    *out = v;
    return 0;
}

int main(int argc, char **argv)
{
    double n = 11, duration = 20, dt = 0.001, prio = 10;
    for (int a = 1; a < argc; ++a) {
        const char *o = argv[a];
        if (a + 1 >= argc) {
            fprintf(stderr, "usage: dat-bench-timer [--n N] [--duration S] [--dt DT] [--rt-priority P]\n");
            return 2;
        }
        const char *v = argv[++a];
        int bad = strcmp(o, "--n") == 0            ? parse(o, v, 1, 1000, &n)
                  : strcmp(o, "--duration") == 0   ? parse(o, v, 0.01, 3600, &duration)
                  : strcmp(o, "--dt") == 0         ? parse(o, v, 1e-4, 1, &dt)
                  : strcmp(o, "--rt-priority") == 0 ? parse(o, v, 0, 99, &prio)
                                                   : (fprintf(stderr, "dat-bench-timer: unknown option %s\n", o), -1);
        if (bad) {
            return 2;
        }
    }
    const int N = (int)n;
    if (n != N || prio != (int)prio) {
        fprintf(stderr, "dat-bench-timer: --n and --rt-priority must be integers\n");
        return 2;
    }
    pid_t *pid = calloc((size_t)N, sizeof *pid);
    int *rfd = calloc((size_t)N, sizeof *rfd);
    timer_result_t *res = calloc((size_t)N, sizeof *res);
    if (pid == NULL || rfd == NULL || res == NULL) {
        fprintf(stderr, "dat-bench-timer: out of memory\n");
        return 1;
    }
    for (int i = 0; i < N; ++i) {
        int p[2];
        if (pipe(p) != 0) {
            fprintf(stderr, "dat-bench-timer: pipe: %s\n", strerror(errno));
            for (int k = 0; k < i; ++k) {
                kill(pid[k], SIGKILL);
            }
            return 1;
        }
        pid[i] = fork();
        if (pid[i] < 0) {
            fprintf(stderr, "dat-bench-timer: fork: %s\n", strerror(errno));
            for (int k = 0; k < i; ++k) {
                kill(pid[k], SIGKILL);
            }
            return 1;
        }
        if (pid[i] == 0) {
            close(p[0]);
            child(p[1], duration, dt, (int)prio);
        }
        close(p[1]);
        rfd[i] = p[0];
    }
    /* every child reports within its duration plus a margin, or it is named and killed */
    const double deadline = now_s() + duration + 10.0;
    int failed = 0;
    for (int i = 0; i < N; ++i) {
        struct pollfd pfd = {rfd[i], POLLIN, 0};
        const int left_ms = (int)((deadline - now_s()) * 1000);
        ssize_t got = -1;
        if (left_ms > 0 && poll(&pfd, 1, left_ms) > 0) {
            got = read(rfd[i], &res[i], sizeof res[i]);
        }
        if (got != (ssize_t)sizeof res[i] || !res[i].ok) {
            if (got < 0) {
                fprintf(stderr, "dat-bench-timer: process %d (pid %d) did not report within %.0f s\n", i,
                        (int)pid[i], duration + 10.0);
            } else {
                fprintf(stderr, "dat-bench-timer: process %d (pid %d) ended without reporting\n", i, (int)pid[i]);
            }
            kill(pid[i], SIGKILL);
            failed = 1;
        }
    }
    for (int i = 0; i < N; ++i) {
        waitpid(pid[i], NULL, 0);
    }
    if (failed) {
        return 1;
    }
    int64_t periods = 0, missed = 0, by_stretch[DTP_STRETCH_BINS] = {0};
    double max_late = 0;
    int locked = 1;
    for (int i = 0; i < N; ++i) {
        periods += res[i].periods;
        missed += res[i].missed;
        for (int b = 0; b < DTP_STRETCH_BINS; ++b) {
            by_stretch[b] += res[i].by_stretch[b];
        }
        max_late = res[i].max_late_us > max_late ? res[i].max_late_us : max_late;
        locked &= res[i].memory_locked;
    }
    printf("{\"n\": %d, \"duration_s\": %g, \"dt\": %g, \"policy\": \"%s\", \"memory_locked\": %s, "
           "\"periods\": %lld, \"missed\": %lld, \"missed_rate\": %.6g, \"max_late_us\": %.0f, \"missed_by_stretch\": {",
           N, duration, dt, res[0].policy, locked ? "true" : "false", (long long)periods, (long long)missed,
           periods + missed > 0 ? (double)missed / (double)(periods + missed) : 0.0, max_late);
    for (int b = 0; b < DTP_STRETCH_BINS; ++b) {
        printf("%s\"%s\": %lld", b ? ", " : "", dtp_stretch_names[b], (long long)by_stretch[b]);
    }
    printf("}, \"missed_rate_per_process\": [");
    for (int i = 0; i < N; ++i) {
        const double t = (double)(res[i].periods + res[i].missed);
        printf("%s%.6g", i ? ", " : "", t > 0 ? (double)res[i].missed / t : 0.0);
    }
    printf("]}\n");
    free(pid);
    free(rfd);
    free(res);
    return 0;
}
