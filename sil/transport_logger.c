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
 *
 * A write that fails (a full disk; a file size limit: SIGXFSZ is ignored,
 * so write(2) fails with EFBIG) ends the logger at once with exit 1 and
 * "dat-logger: cannot write FILE: REASON", so that dat-sil fails the run
 * ("logger died") instead of noticing only when its probe is not logged.
 * The log is then cut back to the last whole event that reached it, and
 * what was still buffered is dropped (nothing is written after the cut).
 * A write error at the end (the last flush) is reported the same way.
 */
#include <errno.h>
#include <stdio_ext.h>
#include <sys/stat.h>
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
static long g_events;
static int g_write_errno; /* of the first write that failed; 0: none */
/* Where whole events end in the file: g_pos, the end of the last event
 * handed to stdio; g_synced, the end of what the last successful fflush
 * wrote; g_ends[0..g_nends), the ends of the events handed to stdio since
 * (the whole events among what a failed write left in the file). */
static off_t g_pos, g_synced;
static off_t *g_ends;
static size_t g_nends, g_cap_ends;

static void note_end(void)
{
    if (g_nends == g_cap_ends) {
        size_t cap = g_cap_ends ? 2 * g_cap_ends : 4096;
        off_t *p = realloc(g_ends, cap * sizeof *p);
        if (!p) {
            return; /* (out of memory: a cut after a failed write may keep fewer events) */
        }
        g_ends = p;
        g_cap_ends = cap;
    }
    g_ends[g_nends++] = g_pos;
}

static int flush_log(void)
{
    if (fflush(g_log->f) != 0) {
        g_write_errno = errno ? errno : EIO;
        return -1;
    }
    g_synced = g_pos;
    g_nends = 0;
    return 0;
}

/* After a failed write: the file is cut back to the last whole event that
 * reached it, and stdio's buffer is dropped, so that closing the log writes
 * nothing more.  Returns the events kept. */
static long cut_log(void)
{
    FILE *f = g_log->f;
    int fd = fileno(f);
    struct stat st;
    off_t keep = g_synced;
    long events = g_events - (long)g_nends;
    if (fstat(fd, &st) == 0 && S_ISREG(st.st_mode)) { /* (a pipe, a device: nothing to cut) */
        for (size_t k = 0; k < g_nends && g_ends[k] <= st.st_size; ++k) {
            keep = g_ends[k];
            events++;
        }
        if (keep < st.st_size && ftruncate(fd, keep) != 0) {
            fprintf(stderr, "dat-logger: cannot cut the log back to its last whole event (byte %lld): %s\n",
                    (long long)keep, strerror(errno));
        }
    }
    __fpurge(f);
    return events;
}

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
    if (g_write_errno) {
        return; /* (the logger is stopping: see main) */
    }
    errno = 0;
    if (lcm_eventlog_write_event(g_log, &ev) != 0) {
        g_write_errno = errno ? errno : EIO;
        return;
    }
    g_events++;
    g_pos += (off_t)(4 + 8 + 8 + 4 + 4) + ev.channellen + ev.datalen;
    note_end();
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
        } else if (strcmp(a, "--help") == 0 || strcmp(a, "-h") == 0) {
            printf("usage: dat-logger [-q|--quiet] [-f|--force] [--flush-interval=MS] [--channel=REGEX] --lcm-url=URL FILE\n"
                   "lcm-logger's job with a 10^6-message queue: records URL's messages (channels matching REGEX,\n"
                   "default all) to FILE (refused if it exists, unless --force), flushed every MS ms (default 100);\n"
                   "exits 1 at the first write error, naming FILE and the reason.\n");
            return 0;
        } else if (a[0] == '-' || path) {
            fprintf(stderr, "dat-logger: unknown argument '%s'\n"
                            "usage: dat-logger [-q|--quiet] [-f|--force] [--flush-interval=MS] [--channel=REGEX] --lcm-url=URL FILE\n",
                    a);
            return 2;
        } else {
            path = a;
        }
    }
    if (!url || !path) {
        fprintf(stderr, "usage: dat-logger [-q|--quiet] [-f|--force] [--flush-interval=MS] [--channel=REGEX] --lcm-url=URL FILE\n");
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
    sa.sa_handler = SIG_IGN; /* a file size limit: EFBIG, reported as any write error */
    sigaction(SIGXFSZ, &sa, NULL);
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
    while (!g_stop && !g_write_errno) {
        int r = lcm_handle_timeout(lcm, 50);
        if (r < 0 && errno != EINTR) {
            fprintf(stderr, "dat-logger: LCM receive error\n");
            break;
        }
        if (!g_write_errno && now_s() - last_flush >= flush_interval) {
            flush_log();
            last_flush = now_s();
        }
    }
    /* drain what liblcm already holds, then close the log cleanly */
    double t0 = now_s();
    while (!g_write_errno && lcm_handle_timeout(lcm, 20) > 0 && now_s() - t0 < 2.0) {
    }
    if (!g_write_errno) {
        flush_log();
    }
    if (g_write_errno) {
        /* at once: the run's messages from now on would be lost */
        fprintf(stderr, "dat-logger: cannot write %s: %s\n", path, strerror(g_write_errno));
        long kept = cut_log();
        fprintf(stderr, "dat-logger: stopped; %s keeps the %ld whole events written\n", path, kept);
        lcm_eventlog_destroy(g_log); /* (stdio's buffer purged: writes nothing) */
        lcm_destroy(lcm);
        free(g_ends);
        return 1;
    }
    lcm_eventlog_destroy(g_log); /* (flushed: only closes) */
    lcm_destroy(lcm);
    free(g_ends);
    if (!quiet) {
        fprintf(stderr, "dat-logger: %ld events written to %s\n", g_events, path);
    }
    return 0;
}
