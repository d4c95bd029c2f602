/*
 * transport.h - dtp, the SIL's per-recipient control transport.
 *
 * A minimal endpoint that speaks LCM's udpm wire format (the "LC02" short
 * message: 4-byte magic 0x4c433032, 4-byte sequence number, both big-endian,
 * the NUL-terminated channel name, then the LCM-encoded payload) on the
 * multicast group 239.255.76.67, ttl = 0, with send and receive done in the
 * calling thread (no receive thread, no notify pipe).  Each process owns one
 * inbox port, so it receives only what is addressed to it; lcm-logger and
 * lcm-spy on udpm://239.255.76.67:<port>?ttl=0 hear and decode an inbox as
 * any LCM bus.  See docs/transport.md.
 *
 * Fault injection (issue 6) sits in the send path: every tagged send is
 * dropped, duplicated, delayed or reordered according to a seeded hash of
 * (seed, sender, tag), so a given seed hits the same messages in every run.
 */
#ifndef SIL_TRANSPORT_H
#define SIL_TRANSPORT_H

#include <stddef.h>
#include <stdint.h>

#define DTP_GROUP "239.255.76.67"
#define DTP_MAX_PKT 1024          /* control messages are < 500 B (SENSOR with 8 neighbours: ~420 B); small slots keep each process's working set small */
#define DTP_RX_BATCH 32
#define DTP_TX_BATCH 64
#define DTP_HOLD_MAX 256          /* messages held back by fault injection */
#define DTP_SOCKBUF (4 << 20)     /* requested SO_RCVBUF / SO_SNDBUF (rmem_max here) */

/* Port layout of one run (per-run base, see dtp_pick_base). */
#define DTP_PORT_PLANT(base) (base)
#define DTP_PORT_TAP(base) ((base) + 1)
#define DTP_PORT_AGENT(base, i) ((base) + 2 + (i))
#define DTP_PORTS(n) ((n) + 2)

typedef struct {
    double drop;        /* probability a tagged message is not sent */
    double dup;         /* probability it is sent twice */
    double reorder;     /* probability it is held and sent after the next one */
    double delay;       /* probability it is held for delay_steps steps */
    int delay_steps;
    uint64_t seed;
} dtp_fault_t;

/* What a tagged message is, for fault injection: a message kind, its step,
 * its destination and which attempt (0 first, 1 first retransmission, ...). */
typedef struct {
    int kind;
    int64_t step;
    int dst;
    int attempt;
} dtp_tag_t;

typedef struct {
    int port;
    size_t len;
    unsigned char buf[DTP_MAX_PKT];
    int64_t release_step;  /* -1: release after the next send */
} dtp_held_t;

typedef struct {
    int fd;
    uint32_t group;       /* DTP_GROUP, network order */
    int rx_port;          /* -1: send only */
    int tap_port;         /* > 0: every tagged message also goes there (control log), once: */
    int tap_have;         /* the last tapped message (kind, step, attempt, channel); a send of */
    int tap_kind, tap_attempt; /* the same message to another destination (a FILTER to its */
    int64_t tap_step;     /* second neighbour) is not tapped again */
    char tap_channel[64];
    uint32_t seq;
    uint32_t sender;      /* identity in the fault hash */
    int64_t step;         /* sender's step, releases delayed messages */
    dtp_fault_t fault;
    int faults_on;
    int yield;            /* sched_yield once before blocking (DAT_DTP_YIELD=0 turns it off) */
    int rcvtimeo_ms;      /* SO_RCVTIMEO currently set (0: none); dtp_recv blocks in recvmmsg */
    /* receive batch */
    int rx_n, rx_next;
    unsigned char rx_buf[DTP_RX_BATCH][DTP_MAX_PKT];
    size_t rx_len[DTP_RX_BATCH];
    int rx_trunc[DTP_RX_BATCH];
    /* send queue (sendmmsg) */
    int tx_n;
    int tx_port[DTP_TX_BATCH];
    size_t tx_len[DTP_TX_BATCH];
    unsigned char tx_buf[DTP_TX_BATCH][DTP_MAX_PKT];
    /* held back by fault injection */
    int held_n;
    dtp_held_t held[DTP_HOLD_MAX];
    /* counters */
    long sent, received, bad, dropped, duplicated, reordered, delayed;
    long tap_sent;        /* of sent: the copies to tap_port (dtp_close reports them, see below) */
} dtp_t;

/* dat-sil --log-control passes its children DAT_DTP_TAP_REPORT_FD=N, the
 * write end of a pipe: dtp_close of an endpoint with a tap port writes one
 * line "dtp-tap PORT SENT\n" there (PORT: its inbox, SENT: tap_sent), so that
 * the launcher can compare the control messages logged with those sent. */
#define DTP_TAP_REPORT_ENV "DAT_DTP_TAP_REPORT_FD"

/* Opens an endpoint; rx_port < 0 makes it send-only.  Returns 0, or -1 with
 * a message in err. */
int dtp_open(dtp_t *t, int rx_port, char *err, size_t errlen);
/* Flushes and closes; with a tap port, reports tap_sent (DTP_TAP_REPORT_ENV). */
void dtp_close(dtp_t *t);
int dtp_fd(const dtp_t *t);

/* Enables fault injection for tagged sends. */
void dtp_set_faults(dtp_t *t, const dtp_fault_t *f, uint32_t sender);
/* Advances the sender's step (releases messages delayed until then). */
void dtp_set_step(dtp_t *t, int64_t step);

/* Queues one LCM message for port (flushed by dtp_flush or when the queue
 * is full).  tag NULL: never subject to fault injection (run control).
 * Returns 0, or -1 if it does not fit a short message. */
int dtp_queue(dtp_t *t, int port, const char *channel, const void *data, size_t len, const dtp_tag_t *tag);
/* Sends everything queued (one sendmmsg); returns 0 or -1 (errno). */
int dtp_flush(dtp_t *t);
/* dtp_queue + dtp_flush. */
int dtp_send(dtp_t *t, int port, const char *channel, const void *data, size_t len, const dtp_tag_t *tag);

/* Receives the next LCM message addressed to this endpoint, waiting up to
 * timeout_ms (0: do not wait).  Returns 1 with *channel, *data, *len set
 * (valid until the next call), 0 on timeout, -1 on a socket error.  Packets
 * that are not LC02 short messages (or truncated) are counted in t->bad and
 * skipped.  A wait of DTP_RCVTIMEO_MIN_MS or more blocks in recvmmsg itself
 * (SO_RCVTIMEO, which counts in scheduler ticks); a shorter one polls first
 * (a high-resolution timeout, one system call more). */
#define DTP_RCVTIMEO_MIN_MS 20
int dtp_recv(dtp_t *t, int timeout_ms, const char **channel, const void **data, size_t *len);

/* Releases messages held for reordering (called when the endpoint is about
 * to wait, so that a held message cannot stall the lockstep). */
void dtp_release_reordered(dtp_t *t);

/* Port of udpm://239.255.76.67:PORT?... ; -1 (and a message) if the URL is
 * not of that form (dtp speaks to that group only). */
int dtp_url_port(const char *url, char *err, size_t errlen);

/* Real-time mode: SCHED_FIFO at prio (1..99) for this process (not
 * inherited by children).  0, or -1 with a message (e.g. not permitted). */
int dtp_rt_priority(int prio, char *err, size_t errlen);
/* Real-time mode: locks all memory, present and future (mlockall), prefaults
 * the stack and sets the timer slack to 1 ns (SCHED_OTHER's default is
 * 50 us), so that neither page faults nor slack delay the periodic task.
 * 0, or -1 with a message (the slack is set in any case). */
int dtp_rt_prepare(char *err, size_t errlen);
/* "SCHED_FIFO 10", "SCHED_OTHER", ...: this process's policy as it is. */
const char *dtp_sched_name(char *buf, size_t len);

/* Missed periods sorted by the length of the stretch they were missed in (a
 * timerfd read of e > 1 expirations missed a stretch of e - 1 periods): bins
 * 1, 2-4, 5-9, 10-49, >= 50 periods.  Single late wakeups fall into the first
 * bins, whole-machine stalls into the last. */
#define DTP_STRETCH_BINS 5
extern const char *const dtp_stretch_names[DTP_STRETCH_BINS];
int dtp_stretch_bin(uint64_t missed);
/* Counts a timerfd read of `expirations` (> 0): its expirations - 1 missed
 * periods into *missed and into their stretch bin of by_stretch. */
void dtp_count_missed(uint64_t expirations, int64_t *missed, int64_t by_stretch[DTP_STRETCH_BINS]);

/* Period jitter |actual period - dt| (us) of a real-time task over the whole
 * run, in fixed memory: 0.1 us bins up to 6553.6 us, one bin above, the exact
 * maximum. Nothing is allocated per sample, so a run of any length is counted
 * whole (a sample buffer of the first 65536 periods, before 2026-12-14, left
 * out everything after 65.5 s at 1 kHz). */
#define DTP_JITTER_BINS 65536
#define DTP_JITTER_PER_US 10 /* bins per us: 0.1 us each */
typedef struct {
    uint32_t bin[DTP_JITTER_BINS + 1]; /* [DTP_JITTER_BINS]: at or above 6553.6 us */
    int64_t n;
    double max_us;
} dtp_jitter_t;
void dtp_jitter_add(dtp_jitter_t *j, double us);
/* The sample of rank r (0-based, in ascending order; r < n) to within half a
 * bin (0.05 us): its bin's middle; in the top bin, the maximum (an upper
 * bound); rank n-1, the maximum (exact). Nondecreasing in r. */
double dtp_jitter_rank(const dtp_jitter_t *j, int64_t r);
/* The nearest-rank rule for the q-quantile (0 < q <= 1) of n >= 1 samples:
 * rank ceil(q n) - 1 (0-based), in 0..n-1. One rule for every percentile, so
 * that p50 <= p99 <= max for any n (the old ranks n/2 and (n-1)*0.99 gave
 * p50 the maximum and p99 the minimum of two samples). */
int64_t dtp_nearest_rank(int64_t n, double q);
/* The q-quantile of the jitter by that rule (0 with no sample). */
double dtp_jitter_pct(const dtp_jitter_t *j, double q);

/* The ttl=N of an LCM URL (0 if absent, -1 if malformed or given more than once:
 * liblcm would take the last).  ttl 0 keeps every
 * datagram on this host; the multi-host setup (issue 6) uses ttl 1. */
int dtp_url_ttl(const char *url);
/* What every program says when dtp_url_ttl refuses a URL. */
#define DTP_BAD_TTL "bad ttl (expected ttl=N once, N in 0..255)"
/* Sets the endpoint's multicast ttl (dtp_open sets 0); 0 or -1. */
int dtp_set_ttl(dtp_t *t, int ttl);

/* Chooses a free block of nports ports for a run and reserves it for as
 * long as this process lives (exclusive probe binds, kept open with
 * SO_REUSEADDR set afterwards so that the run's own inboxes can bind; a
 * block another run uses or holds is skipped).  Returns the base, or -1
 * with errno EADDRINUSE (every block is in use) or socket()'s (EMFILE: not
 * enough descriptors for nports sockets). */
int dtp_pick_base(int run, int nports);
/* Reserves the block of nports ports from base (a user's --port-base) the
 * same way, for as long as this process lives.  Returns 0 (reserved), the
 * number of ports in use (> 0: the first max_busy of them in busy[]; nothing
 * reserved), or -1 with errno (socket()'s, e.g. EMFILE). */
int dtp_reserve_base(int base, int nports, int *busy, int max_busy);

/* Parses "drop=0.01,dup=0.01,reorder=0.01,delay=0.01:3,seed=7" into f;
 * returns 0 or -1 with a message. */
int dtp_parse_faults(const char *spec, dtp_fault_t *f, char *err, size_t errlen);

#endif /* SIL_TRANSPORT_H */
