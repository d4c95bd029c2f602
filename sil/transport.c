/* transport.c - see transport.h and docs/transport.md */
#include "transport.h"
#include "numtext.h"

#include <arpa/inet.h>
#include <ctype.h>
#include <errno.h>
#include <netinet/in.h>
#include <math.h>
#include <poll.h>
#include <sched.h>
#include <sys/mman.h>
#include <sys/prctl.h>
#include <sys/resource.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <sys/socket.h>
#include <unistd.h>

#define LC02_MAGIC 0x4c433032u
#define LCM_MAX_CHANNEL 63

static uint64_t mix64(uint64_t z)
{
    z += 0x9e3779b97f4a7c15ull;
    z = (z ^ (z >> 30)) * 0xbf58476d1ce4e5b9ull;
    z = (z ^ (z >> 27)) * 0x94d049bb133111ebull;
    return z ^ (z >> 31);
}

/* a uniform double in [0, 1) from the fault seed, the sender, the tag and a salt */
static double fault_u(const dtp_t *t, const dtp_tag_t *g, uint64_t salt)
{
    uint64_t h = mix64(t->fault.seed);
    h = mix64(h ^ t->sender);
    h = mix64(h ^ (uint64_t)(uint32_t)g->kind);
    h = mix64(h ^ (uint64_t)g->step);
    h = mix64(h ^ (uint64_t)(uint32_t)g->dst);
    h = mix64(h ^ (uint64_t)(uint32_t)g->attempt);
    h = mix64(h ^ salt);
    return (double)(h >> 11) * (1.0 / 9007199254740992.0);
}

int dtp_open(dtp_t *t, int rx_port, char *err, size_t errlen)
{
    memset(t, 0, sizeof *t);
    t->fd = -1;
    t->rx_port = rx_port;
    int fd = socket(AF_INET, SOCK_DGRAM | SOCK_CLOEXEC, 0);
    if (fd < 0) {
        snprintf(err, errlen, "socket: %s", strerror(errno));
        return -1;
    }
    int one = 1, buf = DTP_SOCKBUF;
    unsigned char ttl = 0, loop = 1;
    setsockopt(fd, SOL_SOCKET, SO_RCVBUF, &buf, sizeof buf);
    setsockopt(fd, SOL_SOCKET, SO_SNDBUF, &buf, sizeof buf);
    if (setsockopt(fd, IPPROTO_IP, IP_MULTICAST_TTL, &ttl, sizeof ttl) != 0 ||
        setsockopt(fd, IPPROTO_IP, IP_MULTICAST_LOOP, &loop, sizeof loop) != 0) {
        snprintf(err, errlen, "multicast options: %s", strerror(errno));
        close(fd);
        return -1;
    }
    if (rx_port >= 0) {
        if (setsockopt(fd, SOL_SOCKET, SO_REUSEADDR, &one, sizeof one) != 0) {
            snprintf(err, errlen, "SO_REUSEADDR: %s", strerror(errno));
            close(fd);
            return -1;
        }
        struct sockaddr_in a;
        memset(&a, 0, sizeof a);
        a.sin_family = AF_INET;
        a.sin_port = htons((uint16_t)rx_port);
        a.sin_addr.s_addr = inet_addr(DTP_GROUP); /* only this group's datagrams */
        if (bind(fd, (struct sockaddr *)&a, sizeof a) != 0) {
            snprintf(err, errlen, "bind %s:%d: %s", DTP_GROUP, rx_port, strerror(errno));
            close(fd);
            return -1;
        }
        struct ip_mreq mr;
        mr.imr_multiaddr.s_addr = inet_addr(DTP_GROUP);
        mr.imr_interface.s_addr = htonl(INADDR_ANY);
        if (setsockopt(fd, IPPROTO_IP, IP_ADD_MEMBERSHIP, &mr, sizeof mr) != 0) {
            snprintf(err, errlen, "join %s: %s", DTP_GROUP, strerror(errno));
            close(fd);
            return -1;
        }
    }
    t->fd = fd;
    t->group = inet_addr(DTP_GROUP);
    t->seq = (uint32_t)getpid() << 16; /* like liblcm: any start value */
    const char *y = getenv("DAT_DTP_YIELD");
    t->yield = y ? atoi(y) != 0 : 1;
    t->rcvtimeo_ms = 0; /* SO_RCVTIMEO unset: blocking receives wait forever until set */
    return 0;
}

void dtp_close(dtp_t *t)
{
    if (t->fd >= 0) {
        dtp_flush(t);
        close(t->fd);
        t->fd = -1;
        const char *env = t->tap_port > 0 ? getenv(DTP_TAP_REPORT_ENV) : NULL;
        if (env && *env) {
            char *e;
            long fd = strtol(env, &e, 10);
            if (!*e && fd > 2 && fd < INT32_MAX) {
                char line[64];
                int n = snprintf(line, sizeof line, "dtp-tap %d %ld\n", t->rx_port, t->tap_sent);
                /* one write (< PIPE_BUF: atomic among the run's processes); a
                 * full or closed pipe loses the report, which the launcher says */
                if (write((int)fd, line, (size_t)n) != n) {
                    /* not counted by the launcher: it says the count is unknown */
                }
            }
        }
    }
}

int dtp_fd(const dtp_t *t) { return t->fd; }

void dtp_set_faults(dtp_t *t, const dtp_fault_t *f, uint32_t sender)
{
    t->fault = *f;
    t->sender = sender;
    t->faults_on = f->drop > 0 || f->dup > 0 || f->reorder > 0 || (f->delay > 0 && f->delay_steps > 0);
}

/* puts an encoded packet on the send queue */
static int enqueue_raw(dtp_t *t, int port, const unsigned char *pkt, size_t len)
{
    if (t->tx_n == DTP_TX_BATCH && dtp_flush(t) != 0) {
        return -1;
    }
    memcpy(t->tx_buf[t->tx_n], pkt, len);
    t->tx_len[t->tx_n] = len;
    t->tx_port[t->tx_n] = port;
    t->tx_n++;
    return 0;
}

static void hold(dtp_t *t, int port, const unsigned char *pkt, size_t len, int64_t release)
{
    if (t->held_n == DTP_HOLD_MAX) {
        /* full: release the oldest now rather than lose it (a fault injector
         * must not inject losses it was not asked for) */
        enqueue_raw(t, t->held[0].port, t->held[0].buf, t->held[0].len);
        memmove(&t->held[0], &t->held[1], sizeof t->held[0] * (DTP_HOLD_MAX - 1));
        t->held_n--;
    }
    dtp_held_t *h = &t->held[t->held_n++];
    h->port = port;
    h->len = len;
    memcpy(h->buf, pkt, len);
    h->release_step = release;
}

/* releases held messages: reordered ones (release_step -1) if `reordered`,
 * delayed ones whose step has come */
static void release(dtp_t *t, int reordered)
{
    int k = 0;
    for (int j = 0; j < t->held_n; ++j) {
        dtp_held_t *h = &t->held[j];
        int go = h->release_step < 0 ? reordered : h->release_step <= t->step;
        if (go) {
            enqueue_raw(t, h->port, h->buf, h->len);
        } else {
            if (k != j) {
                t->held[k] = *h;
            }
            k++;
        }
    }
    t->held_n = k;
}

void dtp_release_reordered(dtp_t *t)
{
    if (t->held_n) {
        release(t, 1);
        dtp_flush(t);
    }
}

void dtp_set_step(dtp_t *t, int64_t step)
{
    t->step = step;
    if (t->held_n) {
        release(t, 0);
    }
}

int dtp_queue(dtp_t *t, int port, const char *channel, const void *data, size_t len, const dtp_tag_t *tag)
{
    size_t cl = strlen(channel);
    if (cl > LCM_MAX_CHANNEL || 8 + cl + 1 + len > DTP_MAX_PKT) {
        errno = EMSGSIZE;
        return -1;
    }
    unsigned char pkt[DTP_MAX_PKT];
    uint32_t magic = htonl(LC02_MAGIC), seq = htonl(t->seq++);
    memcpy(pkt, &magic, 4);
    memcpy(pkt + 4, &seq, 4);
    memcpy(pkt + 8, channel, cl + 1);
    memcpy(pkt + 8 + cl + 1, data, len);
    size_t plen = 8 + cl + 1 + len;
    if (tag && t->tap_port > 0) {
        /* one copy per message, not per destination */
        const int again = t->tap_have && tag->kind == t->tap_kind && tag->step == t->tap_step &&
                          tag->attempt == t->tap_attempt && strcmp(channel, t->tap_channel) == 0;
        if (!again) {
            if (enqueue_raw(t, t->tap_port, pkt, plen) != 0) {
                return -1;
            }
            t->tap_have = 1;
            t->tap_kind = tag->kind;
            t->tap_step = tag->step;
            t->tap_attempt = tag->attempt;
            memcpy(t->tap_channel, channel, cl + 1);
        }
    }
    if (tag && t->faults_on) {
        if (fault_u(t, tag, 1) < t->fault.drop) {
            t->dropped++;
            return 0;
        }
        if (t->fault.delay_steps > 0 && fault_u(t, tag, 2) < t->fault.delay) {
            t->delayed++;
            hold(t, port, pkt, plen, t->step + t->fault.delay_steps);
            return 0;
        }
        int dup = fault_u(t, tag, 3) < t->fault.dup;
        if (fault_u(t, tag, 4) < t->fault.reorder) {
            /* held and sent after the next message (or when the sender waits) */
            t->reordered++;
            hold(t, port, pkt, plen, -1);
            if (dup) {
                t->duplicated++;
                hold(t, port, pkt, plen, -1);
            }
            return 0;
        }
        if (enqueue_raw(t, port, pkt, plen) != 0) {
            return -1;
        }
        if (dup) {
            t->duplicated++;
            if (enqueue_raw(t, port, pkt, plen) != 0) {
                return -1;
            }
        }
        /* a message sent after a held one: the held one now goes, out of order */
        release(t, 1);
        return 0;
    }
    return enqueue_raw(t, port, pkt, plen);
}

int dtp_flush(dtp_t *t)
{
    static struct mmsghdr mm[DTP_TX_BATCH];
    static struct iovec iov[DTP_TX_BATCH];
    static struct sockaddr_in dst[DTP_TX_BATCH];
    int done = 0;
    while (done < t->tx_n) {
        int m = t->tx_n - done;
        for (int k = 0; k < m; ++k) {
            memset(&dst[k], 0, sizeof dst[k]);
            dst[k].sin_family = AF_INET;
            dst[k].sin_port = htons((uint16_t)t->tx_port[done + k]);
            dst[k].sin_addr.s_addr = t->group;
            iov[k].iov_base = t->tx_buf[done + k];
            iov[k].iov_len = t->tx_len[done + k];
            memset(&mm[k], 0, sizeof mm[k]);
            mm[k].msg_hdr.msg_name = &dst[k];
            mm[k].msg_hdr.msg_namelen = sizeof dst[k];
            mm[k].msg_hdr.msg_iov = &iov[k];
            mm[k].msg_hdr.msg_iovlen = 1;
        }
        int r = sendmmsg(t->fd, mm, (unsigned)m, 0);
        if (r < 0) {
            if (errno == EINTR) {
                continue;
            }
            if (errno == EAGAIN || errno == ENOBUFS) {
                /* the send buffer is full: wait until it drains (bounded) */
                struct pollfd p = {t->fd, POLLOUT, 0};
                if (poll(&p, 1, 1000) <= 0) {
                    t->tx_n = 0;
                    return -1;
                }
                continue;
            }
            t->tx_n = 0;
            return -1;
        }
        if (t->tap_port > 0) {
            for (int k = 0; k < r; ++k) {
                t->tap_sent += t->tx_port[done + k] == t->tap_port;
            }
        }
        done += r;
        t->sent += r;
    }
    t->tx_n = 0;
    return 0;
}

int dtp_send(dtp_t *t, int port, const char *channel, const void *data, size_t len, const dtp_tag_t *tag)
{
    if (dtp_queue(t, port, channel, data, len, tag) != 0) {
        return -1;
    }
    return dtp_flush(t);
}

static int fill(dtp_t *t, int flags)
{
    static struct mmsghdr mm[DTP_RX_BATCH];
    static struct iovec iov[DTP_RX_BATCH];
    static const dtp_t *ready;
    if (ready != t) {
        /* set up once per endpoint (recvmmsg only writes msg_len and msg_flags) */
        for (int k = 0; k < DTP_RX_BATCH; ++k) {
            iov[k].iov_base = t->rx_buf[k];
            iov[k].iov_len = DTP_MAX_PKT;
            memset(&mm[k], 0, sizeof mm[k]);
            mm[k].msg_hdr.msg_iov = &iov[k];
            mm[k].msg_hdr.msg_iovlen = 1;
        }
        ready = t;
    }
    int r = recvmmsg(t->fd, mm, DTP_RX_BATCH, flags, NULL);
    if (r < 0) {
        return (errno == EAGAIN || errno == EWOULDBLOCK || errno == EINTR) ? 0 : -1;
    }
    for (int k = 0; k < r; ++k) {
        t->rx_len[k] = mm[k].msg_len;
        t->rx_trunc[k] = (mm[k].msg_hdr.msg_flags & MSG_TRUNC) != 0;
    }
    t->rx_n = r;
    t->rx_next = 0;
    return r;
}

int dtp_recv(dtp_t *t, int timeout_ms, const char **channel, const void **data, size_t *len)
{
    if (t->rx_port < 0) {
        return 0;
    }
    int waited = 0, yielded = 0;
    for (;;) {
        while (t->rx_next < t->rx_n) {
            int k = t->rx_next++;
            unsigned char *b = t->rx_buf[k];
            size_t l = t->rx_len[k];
            uint32_t magic;
            if (t->rx_trunc[k] || l < 10) {
                t->bad++;
                continue;
            }
            memcpy(&magic, b, 4);
            if (ntohl(magic) != LC02_MAGIC) {
                t->bad++; /* a fragmented (LC03) or foreign packet: not ours */
                continue;
            }
            const unsigned char *nul = memchr(b + 8, '\0', l - 8 < LCM_MAX_CHANNEL + 1 ? l - 8 : LCM_MAX_CHANNEL + 1);
            if (!nul) {
                t->bad++;
                continue;
            }
            *channel = (const char *)(b + 8);
            *data = nul + 1;
            *len = l - (size_t)(nul + 1 - b);
            t->received++;
            return 1;
        }
        int r = fill(t, MSG_DONTWAIT);
        if (r < 0) {
            return -1;
        }
        if (r > 0) {
            continue;
        }
        if (waited || timeout_ms == 0) {
            return 0;
        }
        if (t->yield && !yielded) {
            /* nothing yet: let the peers that will send to us run first, so
             * that one wakeup picks up several messages (measured: fewer
             * context switches per step on 2 cores, docs/transport.md) */
            yielded = 1;
            sched_yield();
            continue;
        }
        /* about to block: nothing may stay held back by the reorder fault */
        dtp_release_reordered(t);
        if (timeout_ms < DTP_RCVTIMEO_MIN_MS) {
            /* a short (or infinite, < 0) wait: poll, whose timeout is a
             * high-resolution timer; SO_RCVTIMEO counts in scheduler ticks
             * (4 ms at HZ = 250), which made every 1 ms retransmission wait
             * 4-8 ms (a paper case 1 run with 1 % drops: 13 s -> 58 s) */
            struct pollfd p = {t->fd, POLLIN, 0};
            int pr = poll(&p, 1, timeout_ms);
            if (pr < 0 && errno != EINTR) {
                return -1;
            }
            if (pr <= 0) {
                return 0;
            }
            waited = 1;
            continue;
        }
        /* block in recvmmsg itself (MSG_WAITFORONE: wait for the first
         * datagram, then take what else is there), bounded by SO_RCVTIMEO:
         * one system call per wait instead of poll + recvmmsg */
        if (t->rcvtimeo_ms != timeout_ms) {
            struct timeval tv = {timeout_ms / 1000, (timeout_ms % 1000) * 1000};
            if (setsockopt(t->fd, SOL_SOCKET, SO_RCVTIMEO, &tv, sizeof tv) != 0) {
                return -1;
            }
            t->rcvtimeo_ms = timeout_ms;
        }
        r = fill(t, MSG_WAITFORONE);
        if (r < 0) {
            return -1;
        }
        waited = 1; /* 0 datagrams: the timeout passed (or a signal came) */
    }
}

int dtp_url_port(const char *url, char *err, size_t errlen)
{
    const char *pre = "udpm://" DTP_GROUP ":";
    size_t pl = strlen(pre);
    if (strncmp(url, pre, pl) != 0) {
        snprintf(err, errlen, "'%s': only udpm://%s:PORT URLs are supported", url, DTP_GROUP);
        return -1;
    }
    char *end;
    long p = sil_strtol_digits(url + pl, &end);
    if (end == url + pl || (*end && *end != '?') || p < 1 || p > 65535) {
        snprintf(err, errlen, "'%s': bad port", url);
        return -1;
    }
    return (int)p;
}

int dtp_rt_priority(int prio, char *err, size_t errlen)
{
    struct sched_param sp;
    memset(&sp, 0, sizeof sp);
    sp.sched_priority = prio;
    if (sched_setscheduler(0, SCHED_FIFO | SCHED_RESET_ON_FORK, &sp) != 0) {
        snprintf(err, errlen, "SCHED_FIFO priority %d: %s", prio, strerror(errno));
        return -1;
    }
    return 0;
}

/* touches 64 KiB of stack, so that the periodic task never faults it in */
static __attribute__((noinline)) void prefault_stack(void)
{
    volatile unsigned char buf[64 << 10];
    for (size_t k = 0; k < sizeof buf; k += 4096) {
        buf[k] = 0;
    }
}

int dtp_rt_prepare(char *err, size_t errlen)
{
    prctl(PR_SET_TIMERSLACK, 1UL, 0UL, 0UL, 0UL);
    if (mlockall(MCL_CURRENT | MCL_FUTURE) != 0) {
        snprintf(err, errlen, "mlockall: %s", strerror(errno));
        return -1;
    }
    prefault_stack();
    return 0;
}

const char *const dtp_stretch_names[DTP_STRETCH_BINS] = {"1", "2-4", "5-9", "10-49", ">=50"};

int dtp_stretch_bin(uint64_t m)
{
    return m < 2 ? 0 : m < 5 ? 1 : m < 10 ? 2 : m < 50 ? 3 : 4;
}

void dtp_count_missed(uint64_t expirations, int64_t *missed, int64_t by_stretch[DTP_STRETCH_BINS])
{
    if (expirations > 1) {
        *missed += (int64_t)(expirations - 1);
        by_stretch[dtp_stretch_bin(expirations - 1)] += (int64_t)(expirations - 1);
    }
}

const char *dtp_sched_name(char *buf, size_t len)
{
    int pol = sched_getscheduler(0);
    struct sched_param sp;
    memset(&sp, 0, sizeof sp);
    sched_getparam(0, &sp);
    pol &= ~SCHED_RESET_ON_FORK;
    const char *name = pol == SCHED_FIFO ? "SCHED_FIFO" : pol == SCHED_RR ? "SCHED_RR" : pol == SCHED_BATCH ? "SCHED_BATCH"
                       : pol == SCHED_IDLE ? "SCHED_IDLE" : pol == SCHED_OTHER ? "SCHED_OTHER" : "unknown";
    if (pol == SCHED_FIFO || pol == SCHED_RR) {
        snprintf(buf, len, "%s %d", name, sp.sched_priority);
    } else {
        snprintf(buf, len, "%s", name);
    }
    return buf;
}

void dtp_jitter_add(dtp_jitter_t *j, double us)
{
    if (!(us >= 0)) {
        us = 0; /* |x| is >= 0; a NaN (no clock) counts as no jitter */
    }
    const double k = us * DTP_JITTER_PER_US; /* 3.0 us: bin 30 (3.0 / 0.1 would be 29.999...) */
    j->bin[k < DTP_JITTER_BINS ? (size_t)k : DTP_JITTER_BINS]++;
    j->n++;
    j->max_us = us > j->max_us ? us : j->max_us;
}

double dtp_jitter_rank(const dtp_jitter_t *j, int64_t r)
{
    if (r == j->n - 1) {
        return j->max_us; /* the largest sample is kept exactly */
    }
    int64_t cum = 0;
    for (size_t k = 0; k < DTP_JITTER_BINS; ++k) {
        cum += j->bin[k];
        if (cum > r) {
            const double mid = ((double)k + 0.5) / DTP_JITTER_PER_US;
            return mid < j->max_us ? mid : j->max_us;
        }
    }
    return j->max_us;
}

int64_t dtp_nearest_rank(int64_t n, double q)
{
    /* ceil(q n) - 1; the 1e-9 keeps a q n that is whole in decimal but a little above it in
     * binary from going one rank up (0.07 * 100 is 7.000000000000001: ceil 8) */
    int64_t r = (int64_t)ceil(q * (double)n - 1e-9) - 1;
    return r < 0 ? 0 : r > n - 1 ? n - 1 : r;
}

double dtp_jitter_pct(const dtp_jitter_t *j, double q)
{
    return j->n > 0 ? dtp_jitter_rank(j, dtp_nearest_rank(j->n, q)) : 0.0;
}

int dtp_url_ttl(const char *url)
{
    /* every option is looked at: liblcm takes the last of repeated options, so
     * "?ttl=0&ttl=1" would pass a check of the first one and send with ttl 1;
     * a repeated ttl is refused (-1) */
    const char *q = strchr(url, '?');
    int ttl = 0, seen = 0;
    while (q) {
        q++;
        if (strncmp(q, "ttl=", 4) == 0) {
            char *end;
            long v = sil_strtol_digits(q + 4, &end);
            if (seen++ || end == q + 4 || (*end && *end != '&') || v < 0 || v > 255) {
                return -1;
            }
            ttl = (int)v;
        }
        q = strchr(q, '&');
    }
    return ttl;
}

int dtp_set_ttl(dtp_t *t, int ttl)
{
    unsigned char v = (unsigned char)ttl;
    return setsockopt(t->fd, IPPROTO_IP, IP_MULTICAST_TTL, &v, sizeof v);
}

/* Binds every port of the block exclusively (no SO_REUSEADDR: this fails if
 * any socket, e.g. another run's inbox or reservation, holds one of them),
 * then keeps the sockets as the run's reservation: SO_REUSEADDR is set after
 * bind, so this run's inboxes (which use it) can bind the ports too, while
 * another launcher's exclusive probe still fails.  IP_MULTICAST_ALL = 0: the
 * reservation receives no multicast traffic.  Returns 1 (fds kept) or 0. */
static int reserve_block(int base, int nports, int *fds)
{
    int nfd = 0, ok = 1;
    for (int p = base; p < base + nports && ok; ++p) {
        int fd = socket(AF_INET, SOCK_DGRAM | SOCK_CLOEXEC, 0);
        if (fd < 0) {
            ok = -1; /* not about this block (EMFILE: no descriptor left) */
            break;
        }
        fds[nfd++] = fd;
        int zero = 0, one = 1;
        setsockopt(fd, IPPROTO_IP, IP_MULTICAST_ALL, &zero, sizeof zero);
        struct sockaddr_in a;
        memset(&a, 0, sizeof a);
        a.sin_family = AF_INET;
        a.sin_port = htons((uint16_t)p);
        a.sin_addr.s_addr = htonl(INADDR_ANY);
        if (bind(fd, (struct sockaddr *)&a, sizeof a) != 0 ||
            setsockopt(fd, SOL_SOCKET, SO_REUSEADDR, &one, sizeof one) != 0) {
            ok = 0;
        }
    }
    if (ok != 1) {
        const int e = errno;
        for (int k = 0; k < nfd; ++k) {
            close(fds[k]);
        }
        errno = e;
    }
    return ok;
}

int dtp_pick_base(int run, int nports)
{
    /* blocks of 1024 ports from 10240: slots 0..52 (up to port 64511) */
    const int first = 10240, stride = 1024, slots = 53;
    static int fds[1024];
    if (nports > stride) {
        errno = E2BIG;
        return -1;
    }
    for (int k = 0; k < slots; ++k) {
        int slot = (int)(((unsigned)run + (unsigned)k) % (unsigned)slots);
        int base = first + slot * stride;
        int r = reserve_block(base, nports, fds);
        if (r == 1) {
            return base; /* held until this process exits */
        }
        if (r < 0) {
            return -1; /* errno from socket() */
        }
    }
    errno = EADDRINUSE;
    return -1;
}

int dtp_reserve_base(int base, int nports, int *busy, int max_busy)
{
    static int fds[1024];
    if (nports > (int)(sizeof fds / sizeof fds[0])) {
        errno = E2BIG;
        return -1;
    }
    for (int attempt = 0; attempt < 2; ++attempt) {
        const int r = reserve_block(base, nports, fds);
        if (r != 0) {
            return r == 1 ? 0 : -1; /* reserved (held until this process exits), or errno from socket() */
        }
        /* which ports are in use: each probed alone (exclusive bind, closed again) */
        int nb = 0;
        for (int p = base; p < base + nports; ++p) {
            int fd = socket(AF_INET, SOCK_DGRAM | SOCK_CLOEXEC, 0);
            if (fd < 0) {
                return -1;
            }
            struct sockaddr_in a;
            memset(&a, 0, sizeof a);
            a.sin_family = AF_INET;
            a.sin_port = htons((uint16_t)p);
            a.sin_addr.s_addr = htonl(INADDR_ANY);
            if (bind(fd, (struct sockaddr *)&a, sizeof a) != 0) {
                if (nb < max_busy) {
                    busy[nb] = p;
                }
                nb++;
            }
            close(fd);
        }
        if (nb > 0) {
            return nb;
        }
        /* freed meanwhile: once more */
    }
    errno = EADDRINUSE;
    return -1;
}

int dtp_parse_faults(const char *spec, dtp_fault_t *f, char *err, size_t errlen)
{
    memset(f, 0, sizeof *f);
    char buf[256];
    if (strlen(spec) >= sizeof buf) {
        snprintf(err, errlen, "fault spec too long");
        return -1;
    }
    const size_t len = strlen(spec);
    if (len == 0 || spec[0] == ',' || spec[len - 1] == ',' || strstr(spec, ",,")) {
        /* strtok_r would skip the empty entries: '' and 'drop=0.1,' meant nothing */
        snprintf(err, errlen, "fault spec '%s': %s (drop=P, dup=P, reorder=P, delay=P:STEPS, seed=N, "
                 "comma-separated)", spec, len == 0 ? "empty" : "an empty entry");
        return -1;
    }
    strcpy(buf, spec);
    static const char *const keys[] = {"seed", "drop", "dup", "reorder", "delay"};
    unsigned seen = 0;
    for (char *save = NULL, *tok = strtok_r(buf, ",", &save); tok; tok = strtok_r(NULL, ",", &save)) {
        char *eq = strchr(tok, '=');
        if (!eq) {
            snprintf(err, errlen, "fault '%s': expected key=value", tok);
            return -1;
        }
        *eq = '\0';
        const char *key = tok, *val = eq + 1;
        for (unsigned k = 0; k < sizeof keys / sizeof keys[0]; ++k) {
            if (strcmp(key, keys[k]) == 0) {
                if (seen & (1u << k)) { /* the later one silently won */
                    snprintf(err, errlen, "fault '%s' given twice", key);
                    return -1;
                }
                seen |= 1u << k;
            }
        }
        char *end;
        errno = 0;
        if (strcmp(key, "seed") == 0) {
            unsigned long long s = strtoull(val, &end, 10);
            /* strtoull takes "-1" (as 2^64 - 1), " 1" and "+1": digits only */
            if (!isdigit((unsigned char)val[0]) || end == val || *end || errno) {
                snprintf(err, errlen, "fault seed '%s': expected an unsigned integer", val);
                return -1;
            }
            f->seed = s;
            continue;
        }
        double *prob = strcmp(key, "drop") == 0      ? &f->drop
                       : strcmp(key, "dup") == 0     ? &f->dup
                       : strcmp(key, "reorder") == 0 ? &f->reorder
                                                     : NULL;
        if (!prob && strcmp(key, "delay") != 0) {
            snprintf(err, errlen, "fault '%s=%s': unknown (drop=P, dup=P, reorder=P, delay=P:STEPS, seed=N)", key, val);
            return -1;
        }
        /* a decimal number without a sign, as in the scenario files (1e-3 too,
         * numtext.h): strtod also takes 0x0.1, inf, nan and leading blanks */
        const size_t shape = val[0] == '+' || val[0] == '-' ? 0 : sil_decimal_span(val);
        double v = strtod(val, &end);
        if (end > val + shape) {
            end = (char *)val + shape; /* stop where the decimal number stops: refused below */
        }
        /* drop and delay with P = 1 hit every message: no step could ever complete */
        const int every_ok = prob == &f->dup || prob == &f->reorder;
        const int p_ok = end != val && !errno && v >= 0 && (every_ok ? v <= 1 : v < 1);
        if (prob) {
            if (!p_ok || *end) {
                snprintf(err, errlen, "fault %s='%s': expected a probability in [0, 1%s", key, val,
                         every_ok ? "]" : ") (at 1 every message is lost: no step could complete)");
                return -1;
            }
            *prob = v;
            continue;
        }
        long d = 0;
        char *e2 = end;
        if (p_ok && *end == ':') {
            errno = 0;
            d = sil_strtol_digits(end + 1, &e2);
        }
        if (!p_ok || *end != ':' || e2 == end + 1 || *e2 || errno || d < 1 || d > 1000) {
            snprintf(err, errlen, "fault delay '%s': expected P:STEPS with P in [0, 1) and STEPS in 1..1000 (at P = 1 "
                     "every message is held: no step could complete)", val);
            return -1;
        }
        f->delay = v;
        f->delay_steps = (int)d;
    }
    return 0;
}
