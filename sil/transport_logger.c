/*
 * dat-logger - records an LCM bus to an LCM event log, like lcm-logger, but
 * with the subscription queue and the socket receive buffer raised on
 * purpose, so that a busy 2-core machine does not make it drop messages.
 *
 *   dat-logger [--quiet] [--force] [--flush-interval=MS] [--channel=REGEX]
 *              --lcm-url=URL FILE
 *
 * (the subset of lcm-logger's command line that dat-sil uses; dat-sil
 * --logger /usr/bin/lcm-logger still runs lcm-logger instead).
 *
 * Why: lcm-logger 1.3.1 keeps liblcm's default subscription queue of 30
 * messages.  With the per-recipient transport the lockstep runs several
 * times faster, TRUTH comes every ~2 ms, and a scheduling stall of ~60 ms on
 * a loaded host overflowed that queue: 39 consecutive TRUTH messages were
 * lost in a paper-case-1 run (docs/transport.md).  Here the queue holds
 * 1,000,000 messages and the socket buffer is 4 MiB (the host's rmem_max).
 * Stops on SIGINT/SIGTERM after draining what was already received, flushes
 * and closes the log, so that it reads to its end.
 */
#include <errno.h>
#include <lcm/eventlog.h>
#include <lcm/lcm.h>
#include <signal.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <time.h>
#include <unistd.h>

#include "sil_util.h"

static volatile sig_atomic_t g_stop;
static lcm_eventlog_t *g_log;
static long g_events, g_write_errors;

static void on_signal(int sig)
{
    (void)sig;
    g_stop = 1;
}

static double now_s(void)
{
    struct timespec ts;
    clock_gettime(CLOCK_MONOTONIC, &ts);
    return (double)ts.tv_sec + 1e-9 * (double)ts.tv_nsec;
}

static void on_message(const lcm_recv_buf_t *rbuf, const char *channel, void *user)
{
    (void)user;
    lcm_eventlog_event_t ev;
    memset(&ev, 0, sizeof ev);
    ev.eventnum = g_events;
    ev.timestamp = rbuf->recv_utime;
    ev.channellen = (int32_t)strlen(channel);
    ev.datalen = (int32_t)rbuf->data_size;
    ev.channel = (char *)channel;
    ev.data = rbuf->data;
    if (lcm_eventlog_write_event(g_log, &ev) != 0) {
        g_write_errors++;
        return;
    }
    g_events++;
}

int main(int argc, char **argv)
{
    /* a closed stdout or stderr (a pipe into head, a closed terminal) must not
     * kill the run: writes to it fail with EPIPE and the run goes on */
    signal(SIGPIPE, SIG_IGN);
    const char *url = NULL, *channel = ".*", *path = NULL;
    int force = 0, quiet = 0;
    double flush_interval = 0.1;
    for (int k = 1; k < argc; ++k) {
        const char *a = argv[k];
        if (strcmp(a, "--quiet") == 0 || strcmp(a, "-q") == 0) {
            quiet = 1;
        } else if (strcmp(a, "--force") == 0 || strcmp(a, "-f") == 0) {
            force = 1;
        } else if (strncmp(a, "--flush-interval=", 17) == 0) {
            if (sil_opt_double("dat-logger", "--flush-interval", a + 17, 0, 1e6, &flush_interval) != 0) {
                return 2;
            }
            flush_interval /= 1000.0;
        } else if (strncmp(a, "--channel=", 10) == 0) {
            channel = a + 10;
        } else if (strncmp(a, "--lcm-url=", 10) == 0) {
            url = a + 10;
        } else if (a[0] == '-' || path) {
            fprintf(stderr, "dat-logger: unknown argument '%s'\n"
                            "usage: dat-logger [--quiet] [--force] [--flush-interval=MS] [--channel=REGEX] --lcm-url=URL FILE\n",
                    a);
            return 2;
        } else {
            path = a;
        }
    }
    if (!url || !path) {
        fprintf(stderr, "usage: dat-logger [--quiet] [--force] [--flush-interval=MS] [--channel=REGEX] --lcm-url=URL FILE\n");
        return 2;
    }
    if (!force && access(path, F_OK) == 0) {
        fprintf(stderr, "dat-logger: %s exists (use --force)\n", path);
        return 2;
    }
    char full_url[1024];
    if (!strstr(url, "recv_buf_size=")) {
        snprintf(full_url, sizeof full_url, "%s%crecv_buf_size=4194304", url, strchr(url, '?') ? '&' : '?');
    } else {
        snprintf(full_url, sizeof full_url, "%s", url);
    }
    struct sigaction sa;
    memset(&sa, 0, sizeof sa);
    sa.sa_handler = on_signal;
    sigaction(SIGINT, &sa, NULL);
    sigaction(SIGTERM, &sa, NULL);
    sigaction(SIGHUP, &sa, NULL);
    g_log = lcm_eventlog_create(path, "w");
    if (!g_log) {
        fprintf(stderr, "dat-logger: cannot write %s: %s\n", path, strerror(errno));
        return 1;
    }
    lcm_t *lcm = lcm_create(full_url);
    if (!lcm) {
        fprintf(stderr, "dat-logger: cannot create LCM on %s\n", full_url);
        lcm_eventlog_destroy(g_log);
        return 1;
    }
    lcm_subscription_t *sub = lcm_subscribe(lcm, channel, on_message, NULL);
    if (!sub) {
        fprintf(stderr, "dat-logger: cannot subscribe to '%s'\n", channel);
        return 1;
    }
    lcm_subscription_set_queue_capacity(sub, 1000000);
    double last_flush = now_s();
    while (!g_stop) {
        int r = lcm_handle_timeout(lcm, 50);
        if (r < 0 && errno != EINTR) {
            fprintf(stderr, "dat-logger: LCM receive error\n");
            break;
        }
        if (now_s() - last_flush >= flush_interval) {
            fflush(g_log->f);
            last_flush = now_s();
        }
    }
    /* drain what liblcm already holds, then close the log cleanly */
    double t0 = now_s();
    while (lcm_handle_timeout(lcm, 20) > 0 && now_s() - t0 < 2.0) {
    }
    lcm_eventlog_destroy(g_log);
    lcm_destroy(lcm);
    if (!quiet) {
        fprintf(stderr, "dat-logger: %ld events written to %s\n", g_events, path);
    }
    if (g_write_errors) {
        fprintf(stderr, "dat-logger: %ld events could not be written to %s\n", g_write_errors, path);
        return 1;
    }
    return 0;
}
