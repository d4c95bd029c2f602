/*
 * dat-logger - records an LCM bus to an LCM event log, like lcm-logger, but
 * with the subscription queue and the socket receive buffer raised on
 * purpose, so that a busy 2-core machine does not make it drop messages.
 *
 *   dat-logger [--quiet] [--force] [--flush-interval=MS] [--channel=REGEX]
 *              --lcm-url=URL FILE
 *
 * (the subset of lcm-logger's command line that dat-sil uses; dat-sil
 * --logger /usr/bin/lcm-logger still runs lcm-logger instead).  A bad
 * argument (an unknown one, --flush-interval, a --channel that is not a
 * regular expression, a malformed udpm:// URL, an existing FILE without
 * --force) is exit 2, and a bus that cannot be opened exit 1, both before
 * FILE is created.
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
 * Receipt times: for a udpm:// URL the logger reads the socket itself
 * (recvmmsg in its one thread, no liblcm receive thread) and stamps every
 * event with the kernel's receive timestamp (SO_TIMESTAMPNS, CLOCK_REALTIME
 * as liblcm's), however far behind it is.  liblcm 1.3.1 took the kernel's
 * timestamp only for a receive buffer it had just allocated (its
 * recv_utime still 0); a recycled buffer kept its old recv_utime, so the
 * packet was stamped with the time its receive thread read it.  A logger
 * that fell behind (the control tap at full speed on 2 cores) so wrote
 * events stamped up to 0.7 s late, mixed with exact ones whenever liblcm
 * allocated new buffers: its own log was not in time order.  Datagrams the
 * kernel dropped because the socket buffer was full (SO_RXQ_OVFL) are
 * counted and reported on stderr at the end, --quiet or not.  Other URLs
 * (file://, memq://, ...) still go through liblcm.
 *
 * A write that fails (a full disk; a file size limit: SIGXFSZ is ignored,
 * so write(2) fails with EFBIG) ends the logger at once with exit 1 and
 * "dat-logger: cannot write FILE: REASON", so that dat-sil fails the run
 * ("logger died") instead of noticing only when its probe is not logged.
 * The log is then cut back to the last whole event that reached it, and
 * what was still buffered is dropped (nothing is written after the cut).
 * A write error at the end (the last flush) is reported the same way.
 */
#include <arpa/inet.h>
#include <errno.h>
#include <limits.h>
#include <linux/sock_diag.h> /* SK_MEMINFO_DROPS */
#include <netinet/in.h>
#include <poll.h>
#include <glib.h> /* GRegex: liblcm's channel regex, so the same --channel means the same */
#include <stdint.h>
#include <stdio_ext.h>
#include <sys/socket.h>
#include <sys/stat.h>
#include <lcm/eventlog.h>
#include <lcm/lcm.h>
#include <signal.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <time.h>
#include <unistd.h>

#include "numtext.h"
#include "sil_util.h"

static volatile sig_atomic_t g_stop;
static lcm_eventlog_t *g_evlog;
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
    if (fflush(g_evlog->f) != 0) {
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
    FILE *f = g_evlog->f;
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

static void log_event(int64_t utime, const char *channel, const void *data, size_t len)
{
    lcm_eventlog_event_t ev;
    memset(&ev, 0, sizeof ev);
    ev.eventnum = g_events;
    ev.timestamp = utime;
    ev.channellen = (int32_t)strlen(channel);
    ev.datalen = (int32_t)len;
    ev.channel = (char *)channel;
    ev.data = (void *)data;
    if (g_write_errno) {
        return; /* (the logger is stopping: see main) */
    }
    errno = 0;
    if (lcm_eventlog_write_event(g_evlog, &ev) != 0) {
        g_write_errno = errno ? errno : EIO;
        return;
    }
    g_events++;
    g_pos += (off_t)(4 + 8 + 8 + 4 + 4) + ev.channellen + ev.datalen;
    note_end();
}

static void on_message(const lcm_recv_buf_t *rbuf, const char *channel, void *user)
{
    (void)user;
    log_event(rbuf->recv_utime, channel, rbuf->data, rbuf->data_size);
}

/* ---- the udpm receiver: LCM's wire format read from the socket here ---- */

#define LC02 0x4c433032u /* short message: magic, seqno, channel NUL, payload */
#define LC03 0x4c433033u /* fragment: magic, seqno, size, offset, number, count, [channel NUL], data */
#define RX_BATCH 64
#define RX_PKT 65536
#define MAX_CHANNEL 63
#define NFRAG 16

typedef struct {
    int used;
    struct sockaddr_in from;
    uint32_t seqno, size, remaining;
    uint16_t count;
    uint64_t age;
    char channel[MAX_CHANNEL + 1];
    unsigned char *data;
    unsigned char *got; /* got[no]: fragment no arrived (a duplicate is not counted twice) */
} frag_t;

typedef struct {
    int fd;
    GRegex *re;
    uint32_t kernel_drops; /* SO_RXQ_OVFL: datagrams the socket dropped (buffer full) */
    long bad;              /* not LCM, truncated, malformed */
    uint64_t frag_age;
    int64_t stop_utime;    /* > 0 while draining: the stop's time (us, CLOCK_REALTIME as the stamps) */
    int past_stop;         /* a datagram received after stop_utime was read: the queue at the stop is drained */
    frag_t frag[NFRAG];
    unsigned char (*buf)[RX_PKT];
} udpm_rx_t;

static uint32_t rd32(const unsigned char *p)
{
    uint32_t v;
    memcpy(&v, p, 4);
    return ntohl(v);
}

/* udpm://ADDR:PORT?opt=v&...: the group, the port, recv_buf_size; -1 if the
 * URL is not udpm (liblcm then does the work), -2 a bad address or port, -3 a
 * bad recv_buf_size */
static int udpm_parse(const char *url, struct in_addr *group, int *port, int *rcvbuf)
{
    if (strncmp(url, "udpm://", 7) != 0) {
        return -1;
    }
    char host[256];
    const char *a = url + 7, *q = strchr(a, '?');
    size_t n = q ? (size_t)(q - a) : strlen(a);
    if (n >= sizeof host) {
        return -2;
    }
    memcpy(host, a, n);
    host[n] = 0;
    *port = 7667;
    char *colon = strchr(host, ':');
    if (colon) {
        *colon = 0;
        char *e;
        long p = sil_strtol_digits(colon + 1, &e);
        if (e == colon + 1 || *e || p <= 0 || p > 65535) {
            return -2;
        }
        *port = (int)p;
    }
    if (!host[0]) {
        snprintf(host, sizeof host, "239.255.76.67");
    }
    if (inet_aton(host, group) == 0) {
        return -2;
    }
    *rcvbuf = 0;
    for (const char *o = q; o; o = strchr(o + 1, '&')) {
        if (strncmp(o + 1, "recv_buf_size=", 14) == 0) {
            /* decimal digits, 1 .. INT_MAX bytes (atoi took "abc" for 0, the
             * kernel's default buffer, without a word) */
            char *e;
            errno = 0;
            const long b = sil_strtol_digits(o + 15, &e);
            if (e == o + 15 || (*e && *e != '&') || errno == ERANGE || b <= 0 || b > INT_MAX) {
                return -3;
            }
            *rcvbuf = (int)b;
        }
    }
    return 0;
}

static int udpm_open(udpm_rx_t *u, struct in_addr group, int port, int rcvbuf)
{
    int one = 1;
    u->fd = socket(AF_INET, SOCK_DGRAM | SOCK_CLOEXEC, 0);
    if (u->fd < 0) {
        return -1;
    }
    struct sockaddr_in addr;
    memset(&addr, 0, sizeof addr);
    addr.sin_family = AF_INET;
    addr.sin_addr = group; /* as liblcm: bound to the group, shared with every other listener */
    addr.sin_port = htons((uint16_t)port);
    struct ip_mreq mreq = {.imr_multiaddr = group, .imr_interface.s_addr = htonl(INADDR_ANY)};
    if (setsockopt(u->fd, SOL_SOCKET, SO_REUSEADDR, &one, sizeof one) != 0 ||
        (rcvbuf > 0 && setsockopt(u->fd, SOL_SOCKET, SO_RCVBUF, &rcvbuf, sizeof rcvbuf) != 0) ||
        setsockopt(u->fd, SOL_SOCKET, SO_TIMESTAMPNS, &one, sizeof one) != 0 ||
        setsockopt(u->fd, SOL_SOCKET, SO_RXQ_OVFL, &one, sizeof one) != 0 ||
        bind(u->fd, (struct sockaddr *)&addr, sizeof addr) != 0 ||
        setsockopt(u->fd, IPPROTO_IP, IP_ADD_MEMBERSHIP, &mreq, sizeof mreq) != 0) {
        return -1;
    }
    u->buf = malloc(sizeof *u->buf * RX_BATCH);
    return u->buf ? 0 : -1;
}

static void udpm_message(udpm_rx_t *u, int64_t utime, const char *channel, const void *data, size_t len)
{
    if (g_regex_match(u->re, channel, 0, NULL)) {
        log_event(utime, channel, data, len);
    }
}

/* one LC03 fragment (messages over 64 KB; none of the SIL's at n <= 100) */
static void udpm_fragment(udpm_rx_t *u, const struct sockaddr_in *from, int64_t utime, const unsigned char *p,
                          size_t len)
{
    if (len < 20) {
        u->bad++;
        return;
    }
    uint32_t seqno = rd32(p + 4), size = rd32(p + 8), off = rd32(p + 12);
    uint16_t no = (uint16_t)((p[16] << 8) | p[17]), count = (uint16_t)((p[18] << 8) | p[19]);
    const unsigned char *d = p + 20;
    size_t dl = len - 20;
    const char *channel = NULL;
    if (no == 0) {
        channel = (const char *)d;
        size_t cl = strnlen(channel, dl);
        if (cl == dl || cl > MAX_CHANNEL) {
            u->bad++;
            return;
        }
        d += cl + 1;
        dl -= cl + 1;
    }
    if (size > (64u << 20) || count == 0 || no >= count || off > size || dl > size - off) {
        u->bad++;
        return;
    }
    frag_t *f = NULL, *oldest = &u->frag[0];
    for (int k = 0; k < NFRAG; ++k) {
        frag_t *c = &u->frag[k];
        if (c->used && c->seqno == seqno && c->from.sin_addr.s_addr == from->sin_addr.s_addr &&
            c->from.sin_port == from->sin_port) {
            f = c;
            break;
        }
        if (!c->used || (oldest->used && c->age < oldest->age)) {
            oldest = c;
        }
    }
    if (f && (f->size != size || f->count != count)) {
        free(f->data);
        free(f->got);
        f->used = 0;
        f = NULL;
    }
    if (!f) {
        f = oldest; /* a message still incomplete when NFRAG newer ones started is given up */
        if (f->used) {
            free(f->data);
            free(f->got);
        }
        memset(f, 0, sizeof *f);
        f->data = malloc(size ? size : 1);
        f->got = calloc(count, 1);
        if (!f->data || !f->got) {
            free(f->data);
            free(f->got);
            memset(f, 0, sizeof *f);
            return;
        }
        f->used = 1;
        f->from = *from;
        f->seqno = seqno;
        f->size = size;
        f->count = count;
        f->remaining = count;
        f->age = ++u->frag_age;
    }
    if (f->got[no]) {
        return; /* a duplicated datagram: counting it would complete a message one fragment short */
    }
    f->got[no] = 1;
    if (channel) {
        snprintf(f->channel, sizeof f->channel, "%s", channel);
    }
    memcpy(f->data + off, d, dl);
    if (--f->remaining == 0) {
        if (f->channel[0]) {
            udpm_message(u, utime, f->channel, f->data, f->size); /* stamped at its last fragment, as liblcm */
        }
        free(f->data);
        free(f->got);
        f->used = 0;
    }
}

static int64_t realtime_us(void)
{
    struct timespec ts;
    clock_gettime(CLOCK_REALTIME, &ts);
    return (int64_t)ts.tv_sec * 1000000 + ts.tv_nsec / 1000;
}

/* Receives what is queued (waiting up to timeout_ms for the first datagram)
 * and logs it; the number of datagrams read, or -1 on a socket error. */
static int udpm_handle(udpm_rx_t *u, int timeout_ms)
{
    struct pollfd pf = {u->fd, POLLIN, 0};
    int r = poll(&pf, 1, timeout_ms);
    if (r <= 0) {
        return r < 0 && errno != EINTR ? -1 : 0;
    }
    static struct mmsghdr mm[RX_BATCH];
    static struct iovec iov[RX_BATCH];
    static struct sockaddr_in from[RX_BATCH];
    static char ctl[RX_BATCH][CMSG_SPACE(sizeof(struct timespec)) + CMSG_SPACE(sizeof(uint32_t)) + 64];
    for (int k = 0; k < RX_BATCH; ++k) {
        iov[k].iov_base = u->buf[k];
        iov[k].iov_len = RX_PKT;
        memset(&mm[k], 0, sizeof mm[k]);
        mm[k].msg_hdr.msg_name = &from[k];
        mm[k].msg_hdr.msg_namelen = sizeof from[k];
        mm[k].msg_hdr.msg_iov = &iov[k];
        mm[k].msg_hdr.msg_iovlen = 1;
        mm[k].msg_hdr.msg_control = ctl[k];
        mm[k].msg_hdr.msg_controllen = sizeof ctl[k];
    }
    r = recvmmsg(u->fd, mm, RX_BATCH, MSG_DONTWAIT, NULL);
    if (r < 0) {
        return (errno == EAGAIN || errno == EWOULDBLOCK || errno == EINTR) ? 0 : -1;
    }
    for (int k = 0; k < r; ++k) {
        struct msghdr *h = &mm[k].msg_hdr;
        int64_t utime = -1;
        for (struct cmsghdr *c = CMSG_FIRSTHDR(h); c; c = CMSG_NXTHDR(h, c)) {
            if (c->cmsg_level == SOL_SOCKET && c->cmsg_type == SCM_TIMESTAMPNS) {
                struct timespec ts;
                memcpy(&ts, CMSG_DATA(c), sizeof ts);
                utime = (int64_t)ts.tv_sec * 1000000 + ts.tv_nsec / 1000;
            } else if (c->cmsg_level == SOL_SOCKET && c->cmsg_type == SO_RXQ_OVFL) {
                uint32_t drops;
                memcpy(&drops, CMSG_DATA(c), sizeof drops);
                u->kernel_drops = drops; /* the socket's count so far */
            }
        }
        if (utime < 0) { /* (no timestamp: cannot happen with SO_TIMESTAMPNS set) */
            utime = realtime_us();
        }
        if (u->stop_utime > 0 && utime > u->stop_utime) {
            u->past_stop = 1;
        }
        const unsigned char *p = u->buf[k];
        size_t len = mm[k].msg_len;
        if ((h->msg_flags & MSG_TRUNC) || len < 8) {
            u->bad++;
            continue;
        }
        if (rd32(p) == LC02) {
            const char *channel = (const char *)p + 8;
            size_t cl = strnlen(channel, len - 8);
            if (cl == len - 8 || cl > MAX_CHANNEL) {
                u->bad++;
                continue;
            }
            udpm_message(u, utime, channel, p + 8 + cl + 1, len - 8 - cl - 1);
        } else if (rd32(p) == LC03) {
            udpm_fragment(u, &from[k], utime, p, len);
        } else {
            u->bad++;
        }
    }
    return r;
}

/* One receive of up to timeout_ms: through liblcm (not a udpm URL) or the
 * logger's own udpm receiver; > 0 if something was received. */
static int receive(lcm_t *lcm, udpm_rx_t *u, int timeout_ms)
{
    return lcm ? lcm_handle_timeout(lcm, timeout_ms) : udpm_handle(u, timeout_ms);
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
                   "lcm-logger's job: records URL's messages (channels matching REGEX, default all) to FILE\n"
                   "(refused if it exists, unless --force), flushed every MS ms (default 100); exits 1 at the first\n"
                   "write error, naming FILE and the reason.  A udpm:// URL is read from the socket itself (4 MiB\n"
                   "receive buffer, the kernel's receive timestamps, datagrams the kernel dropped counted on stderr);\n"
                   "other URLs through liblcm, with a 10^6-message subscription queue.\n");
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
    /* Every check of the arguments, then the bus, then the file: a bad --channel
     * or URL (exit 2) or a bus that cannot be opened (exit 1) leaves no file. */
    static udpm_rx_t u;
    struct in_addr group;
    int port = 0, rcvbuf = 0;
    const int own = udpm_parse(full_url, &group, &port, &rcvbuf);
    if (own == -2) {
        fprintf(stderr, "dat-logger: bad URL %s\n", url);
        return 2;
    }
    if (own == -3) {
        fprintf(stderr, "dat-logger: bad URL %s: recv_buf_size must be a whole number of bytes, 1 to %d\n", url,
                INT_MAX);
        return 2;
    }
    {
        /* liblcm's lcm_subscribe to the letter: GLib's regex of "^" RE "$" (so 'A|B'
         * also matches AX and XB, as lcm-logger's does, and '\\d' is a digit); the
         * udpm receiver uses it, and through liblcm it is checked here the same way */
        gchar *re = g_strdup_printf("^%s$", channel);
        GError *gerr = NULL;
        u.re = g_regex_new(re, (GRegexCompileFlags)0, (GRegexMatchFlags)0, &gerr);
        g_free(re);
        if (!u.re) {
            fprintf(stderr, "dat-logger: cannot subscribe to '%s' (not a regular expression: %s)\n", channel,
                    gerr ? gerr->message : "?");
            if (gerr) {
                g_error_free(gerr);
            }
            return 2;
        }
        if (own != 0) {
            g_regex_unref(u.re);
            u.re = NULL;
        }
    }
    sil_on_stop_signals(on_signal);
    signal(SIGXFSZ, SIG_IGN); /* a file size limit: EFBIG, reported as any write error */
    lcm_t *lcm = NULL;
    if (own == 0) {
        if (udpm_open(&u, group, port, rcvbuf) != 0) {
            fprintf(stderr, "dat-logger: cannot listen on %s: %s\n", url, strerror(errno));
            return 1;
        }
    } else {
        lcm = lcm_create(full_url);
        if (!lcm) {
            fprintf(stderr, "dat-logger: cannot create LCM on %s\n", full_url);
            return 1;
        }
        lcm_subscription_t *sub = lcm_subscribe(lcm, channel, on_message, NULL);
        if (!sub) {
            fprintf(stderr, "dat-logger: cannot subscribe to '%s'\n", channel);
            lcm_destroy(lcm);
            return 1;
        }
        lcm_subscription_set_queue_capacity(sub, 1000000);
    }
    g_evlog = lcm_eventlog_create(path, "w");
    if (!g_evlog) {
        fprintf(stderr, "dat-logger: cannot write %s: %s\n", path, strerror(errno));
        if (lcm) {
            lcm_destroy(lcm);
        }
        return 1;
    }
    double last_flush = sil_now();
    while (!g_stop && !g_write_errno) {
        int r = receive(lcm, &u, 50);
        if (r < 0 && errno != EINTR) {
            fprintf(stderr, "dat-logger: LCM receive error\n");
            break;
        }
        if (!g_write_errno && sil_now() - last_flush >= flush_interval) {
            flush_log();
            last_flush = sil_now();
        }
    }
    /* drain what was received before the stop, then close the log cleanly.
     * Own receiver: the queue is in receipt order, so the first datagram the
     * kernel stamped after the stop ends it (other programs' traffic on the
     * same group and port, which --channel filters out, kept it going for the
     * whole 2 s: every run's end took 2 s more while another run was on the
     * default URL).  liblcm: until nothing comes for 20 ms.  At most 2 s. */
    double t0 = sil_now();
    u.stop_utime = realtime_us();
    while (!g_write_errno && !u.past_stop && receive(lcm, &u, 20) > 0 && sil_now() - t0 < 2.0) {
    }
    if (!lcm) {
        /* the socket's own count: drops after the last datagram read are in
         * no datagram's SO_RXQ_OVFL */
        uint32_t mi[SK_MEMINFO_VARS];
        socklen_t ml = sizeof mi;
        if (getsockopt(u.fd, SOL_SOCKET, SO_MEMINFO, mi, &ml) == 0 && ml > SK_MEMINFO_DROPS * sizeof mi[0] &&
            mi[SK_MEMINFO_DROPS] > u.kernel_drops) {
            u.kernel_drops = mi[SK_MEMINFO_DROPS];
        }
    }
    if (!lcm && (u.kernel_drops || u.bad)) {
        /* said even with --quiet: the log misses these */
        fprintf(stderr, "dat-logger: %s: %lu datagram(s) dropped by the kernel (socket receive buffer full), "
                        "%ld not LCM or malformed; the log misses them\n",
                url, (unsigned long)u.kernel_drops, u.bad);
    }
    if (!g_write_errno) {
        flush_log();
    }
    if (g_write_errno) {
        /* at once: the run's messages from now on would be lost */
        fprintf(stderr, "dat-logger: cannot write %s: %s\n", path, strerror(g_write_errno));
        long kept = cut_log();
        fprintf(stderr, "dat-logger: stopped; %s keeps the %ld whole events written\n", path, kept);
        lcm_eventlog_destroy(g_evlog); /* (stdio's buffer purged: writes nothing) */
        if (lcm) {
            lcm_destroy(lcm);
        }
        free(g_ends);
        return 1;
    }
    lcm_eventlog_destroy(g_evlog); /* (flushed: only closes) */
    if (lcm) {
        lcm_destroy(lcm);
    }
    free(g_ends);
    if (!quiet) {
        fprintf(stderr, "dat-logger: %ld events written to %s\n", g_events, path);
    }
    return 0;
}
