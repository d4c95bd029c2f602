/* test_transport_faults.c - CMocka tests of sil/transport.c's fault injection.
 *
 * docs/transport.md: each fault decision is a hash of (seed, sender, kind,
 * step, destination, attempt), so a seed hits the same messages in every run
 * and every process.  Checked here without timing (the integration tests'
 * retransmissions make their counts timing-dependent):
 *   - the decisions of dtp_queue() equal a reference written from that
 *     description (splitmix64's finaliser chained over the tuple and a salt
 *     per fault kind, u = top 53 bits / 2^53, fault if u < P), message by
 *     message, for drop, delay, dup and reorder;
 *   - the same seed gives the same decisions in two endpoints, another seed
 *     other ones, another sender other ones;
 *   - the rates are near P;
 *   - when a held message goes: a reordered one right after the sender's next
 *     message and before dtp_recv blocks, a delayed one exactly STEPS steps
 *     later, the oldest one early (not discarded) when the hold buffer is full.
 * And the gaps a hand mutation audit found (section at the end): dup's second
 * copy, sequence numbers, dtp_queue's size limits, send errors, the tap's one
 * copy per message, bad packets counted, waits that end, dtp_url_port.
 * Nothing is sent (the endpoint has no socket; the send queue is looked at and
 * emptied), except by test_reordered_message_goes_before_the_sender_blocks and
 * test_bad_packets_are_counted_and_waits_end, which send to their own inbox (a
 * port dtp_pick_base reserves; DTP_GROUP, ttl 0). */
#include <arpa/inet.h>
#include <errno.h>
#include <netinet/in.h>
#include <setjmp.h>
#include <stdarg.h>
#include <stddef.h>
#include <stdint.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <sys/socket.h>
#include <time.h>
#include <unistd.h>

#include <cmocka.h>

#include "transport.h"

/* splitmix64's finaliser (Steele, Lea, Flood 2014) */
static uint64_t ref_mix(uint64_t z)
{
    z += 0x9e3779b97f4a7c15ull;
    z = (z ^ (z >> 30)) * 0xbf58476d1ce4e5b9ull;
    z = (z ^ (z >> 27)) * 0x94d049bb133111ebull;
    return z ^ (z >> 31);
}

static double ref_u(uint64_t seed, uint32_t sender, const dtp_tag_t *g, uint64_t salt)
{
    uint64_t h = ref_mix(seed);
    h = ref_mix(h ^ sender);
    h = ref_mix(h ^ (uint64_t)(uint32_t)g->kind);
    h = ref_mix(h ^ (uint64_t)g->step);
    h = ref_mix(h ^ (uint64_t)(uint32_t)g->dst);
    h = ref_mix(h ^ (uint64_t)(uint32_t)g->attempt);
    h = ref_mix(h ^ salt);
    return (double)(h >> 11) / 9007199254740992.0;
}

static dtp_t g_t; /* large: static */

static void endpoint(dtp_t *t, const dtp_fault_t *f, uint32_t sender)
{
    memset(t, 0, sizeof *t);
    t->fd = -1; /* never sends: the queue is emptied after each call */
    dtp_set_faults(t, f, sender);
}

/* what dtp_queue did to one message: 'd'rop, de'l'ay, 'r'eorder (+ dup: 'R'),
 * 'u'p (sent twice), 's'ent once */
static char queue_one(dtp_t *t, const dtp_tag_t *g)
{
    const long d0 = t->dropped, l0 = t->delayed, r0 = t->reordered, u0 = t->duplicated;
    assert_int_equal(dtp_queue(t, 40000, "DAT_1_SENSOR_0", "payload", 7, g), 0);
    t->tx_n = 0;
    t->held_n = 0;
    if (t->dropped != d0) {
        return 'd';
    }
    if (t->delayed != l0) {
        return 'l';
    }
    if (t->reordered != r0) {
        return t->duplicated != u0 ? 'R' : 'r';
    }
    return t->duplicated != u0 ? 'u' : 's';
}

static char ref_one(const dtp_fault_t *f, uint32_t sender, const dtp_tag_t *g)
{
    if (ref_u(f->seed, sender, g, 1) < f->drop) {
        return 'd';
    }
    if (f->delay_steps > 0 && ref_u(f->seed, sender, g, 2) < f->delay) {
        return 'l';
    }
    const int dup = ref_u(f->seed, sender, g, 3) < f->dup;
    if (ref_u(f->seed, sender, g, 4) < f->reorder) {
        return dup ? 'R' : 'r';
    }
    return dup ? 'u' : 's';
}

#define N_TAGS 4000

static dtp_tag_t tag_of(int k)
{
    /* kinds 1..3, steps 0.., destinations 0..4, attempts 0..2 */
    dtp_tag_t g = {1 + k % 3, (int64_t)(k / 15), (k / 3) % 5, (k / 7) % 3};
    return g;
}

static void decisions(const dtp_fault_t *f, uint32_t sender, char out[N_TAGS])
{
    endpoint(&g_t, f, sender);
    for (int k = 0; k < N_TAGS; ++k) {
        dtp_tag_t g = tag_of(k);
        out[k] = queue_one(&g_t, &g);
    }
}

static void test_decisions_are_the_documented_hash(void **state)
{
    (void)state;
    const dtp_fault_t f = {.drop = 0.1, .dup = 0.15, .reorder = 0.2, .delay = 0.1, .delay_steps = 3, .seed = 9};
    static char got[N_TAGS];
    decisions(&f, 7, got);
    int counts[128] = {0};
    for (int k = 0; k < N_TAGS; ++k) {
        dtp_tag_t g = tag_of(k);
        assert_int_equal(got[k], ref_one(&f, 7, &g));
        counts[(unsigned char)got[k]]++;
    }
    /* every outcome occurs, at about its rate (deterministic for this seed) */
    const double n = N_TAGS;
    assert_in_range(counts['d'], (long)(0.07 * n), (long)(0.13 * n));              /* 0.1 */
    assert_in_range(counts['l'], (long)(0.06 * n), (long)(0.12 * n));              /* 0.9 * 0.1 */
    assert_in_range(counts['r'] + counts['R'], (long)(0.13 * n), (long)(0.19 * n)); /* 0.81 * 0.2 */
    assert_true(counts['R'] > 0 && counts['u'] > 0 && counts['s'] > 0);
}

static void test_same_seed_same_decisions_other_seed_or_sender_others(void **state)
{
    (void)state;
    dtp_fault_t f = {.drop = 0.3, .seed = 12345};
    static char a[N_TAGS], b[N_TAGS], c[N_TAGS], d[N_TAGS];
    decisions(&f, 3, a);
    decisions(&f, 3, b);
    assert_memory_equal(a, b, N_TAGS);
    decisions(&f, 4, c); /* another sender */
    f.seed = 12346;      /* another seed */
    decisions(&f, 3, d);
    int diff_sender = 0, diff_seed = 0;
    for (int k = 0; k < N_TAGS; ++k) {
        diff_sender += a[k] != c[k];
        diff_seed += a[k] != d[k];
    }
    /* independent decisions at P = 0.3 differ in 2 * 0.3 * 0.7 = 42 % of the messages */
    assert_in_range(diff_sender, (long)(0.35 * N_TAGS), (long)(0.49 * N_TAGS));
    assert_in_range(diff_seed, (long)(0.35 * N_TAGS), (long)(0.49 * N_TAGS));
}

static void test_untagged_and_fault_free_messages_are_sent(void **state)
{
    (void)state;
    const dtp_fault_t f = {.drop = 1.0, .seed = 1};
    endpoint(&g_t, &f, 1);
    /* untagged (HELLO, EVENT): never hit */
    assert_int_equal(dtp_queue(&g_t, 40000, "DAT_1_HELLO", "x", 1, NULL), 0);
    assert_int_equal(g_t.dropped, 0);
    assert_int_equal(g_t.tx_n, 1);
    g_t.tx_n = 0;
    dtp_tag_t g = {1, 0, 0, 0};
    assert_int_equal(queue_one(&g_t, &g), 'd');
    const dtp_fault_t none = {.seed = 1};
    endpoint(&g_t, &none, 1);
    assert_int_equal(queue_one(&g_t, &g), 's');
}

/* ---- When held messages go (docs/transport.md: "reorder holds it and sends
 * it after the sender's next message (or when the sender is about to block,
 * so that a held message never stalls the lockstep); delay holds it until the
 * sender is STEPS steps further").  The send queue (tx_buf) is looked at
 * directly: it is flushed only when full (DTP_TX_BATCH) or by dtp_flush. */

#define CH "DAT_1_SENSOR_0"

/* the id of queued message k (payload "m<id>", after the header and the channel) */
static int queued_id(const dtp_t *t, int k)
{
    const unsigned char *b = t->tx_buf[k];
    const size_t off = 8 + sizeof CH; /* sizeof counts the NUL */
    assert_true(t->tx_len[k] > off + 1);
    assert_int_equal(b[off], 'm');
    return atoi((const char *)b + off + 1);
}

static void queue_id(dtp_t *t, int port, int id, const dtp_tag_t *g)
{
    char p[16];
    const int n = snprintf(p, sizeof p, "m%d", id);
    assert_int_equal(dtp_queue(t, port, CH, p, (size_t)n + 1, g), 0);
}

/* a tag (kind 1, step >= from) that f's reorder fault hits (want 1) or does not (want 0) */
static dtp_tag_t reorder_tag(const dtp_fault_t *f, uint32_t sender, int want, int from)
{
    for (int k = from; k < from + 1000; ++k) {
        dtp_tag_t g = {1, k, 0, 0};
        if ((ref_u(f->seed, sender, &g, 4) < f->reorder) == want) {
            return g;
        }
    }
    fail_msg("no such tag");
    dtp_tag_t none = {0, 0, 0, 0};
    return none;
}

static void test_reordered_message_goes_right_after_the_next_one(void **state)
{
    (void)state;
    const dtp_fault_t f = {.reorder = 0.5, .seed = 21};
    endpoint(&g_t, &f, 2);
    const dtp_tag_t a = reorder_tag(&f, 2, 1, 0);
    const dtp_tag_t b = reorder_tag(&f, 2, 0, (int)a.step + 1);
    queue_id(&g_t, 40000, 1, &a);
    assert_int_equal(g_t.reordered, 1);
    assert_int_equal(g_t.tx_n, 0); /* held */
    assert_int_equal(g_t.held_n, 1);
    queue_id(&g_t, 40000, 2, &b);
    /* the next message, then the held one (out of order), nothing left held */
    assert_int_equal(g_t.reordered, 1);
    assert_int_equal(g_t.tx_n, 2);
    assert_int_equal(queued_id(&g_t, 0), 2);
    assert_int_equal(queued_id(&g_t, 1), 1);
    assert_int_equal(g_t.held_n, 0);
}

static void check_delay(int steps)
{
    const dtp_fault_t f = {.delay = 1.0, .delay_steps = steps, .seed = 5}; /* every message */
    endpoint(&g_t, &f, 1);
    dtp_set_step(&g_t, 100);
    const dtp_tag_t g = {1, 100, 0, 0};
    queue_id(&g_t, 40000, 7, &g);
    assert_int_equal(g_t.delayed, 1);
    assert_int_equal(g_t.tx_n, 0);
    for (int s = 1; s < steps; ++s) {
        dtp_set_step(&g_t, 100 + s);
        assert_int_equal(g_t.tx_n, 0); /* still held */
        assert_int_equal(g_t.held_n, 1);
    }
    dtp_set_step(&g_t, 100 + steps); /* STEPS steps further: sent, not one step later */
    assert_int_equal(g_t.tx_n, 1);
    assert_int_equal(queued_id(&g_t, 0), 7);
    assert_int_equal(g_t.held_n, 0);
}

static void test_delayed_message_goes_exactly_steps_later(void **state)
{
    (void)state;
    check_delay(1);
    check_delay(3);
}

static void test_full_hold_buffer_sends_the_oldest_rather_than_lose_it(void **state)
{
    (void)state;
    const dtp_fault_t f = {.delay = 1.0, .delay_steps = 1000, .seed = 5};
    endpoint(&g_t, &f, 1);
    for (int k = 0; k < DTP_HOLD_MAX + 3; ++k) {
        const dtp_tag_t g = {1, k, 0, 0};
        queue_id(&g_t, 40000, k, &g);
    }
    assert_int_equal(g_t.delayed, DTP_HOLD_MAX + 3);
    assert_int_equal(g_t.held_n, DTP_HOLD_MAX);
    assert_int_equal(g_t.dropped, 0);
    /* the three oldest were sent early, in order, not discarded */
    assert_int_equal(g_t.tx_n, 3);
    for (int k = 0; k < 3; ++k) {
        assert_int_equal(queued_id(&g_t, k), k);
    }
    /* the held ones are the 256 newest, oldest first */
    for (int k = 0; k < DTP_HOLD_MAX; ++k) {
        const unsigned char *b = g_t.held[k].buf;
        assert_int_equal(atoi((const char *)b + 8 + sizeof CH + 1), k + 3);
    }
}

/* A real endpoint (its own inbox on DTP_GROUP, ttl 0, multicast loopback):
 * a message held by the reorder fault and addressed to itself must be sent
 * when dtp_recv is about to block, so the receive gets it (were it kept until
 * the sender's next message, a lockstep peer waiting for it would wait for
 * the retransmission). */
static void test_reordered_message_goes_before_the_sender_blocks(void **state)
{
    (void)state;
    static dtp_t t;
    char err[160];
    const int base = dtp_pick_base((int)getpid(), 1); /* a free port, reserved by this process */
    assert_true(base > 0);
    assert_int_equal(dtp_open(&t, base, err, sizeof err), 0);
    const dtp_fault_t f = {.reorder = 1.0, .seed = 3}; /* every tagged message */
    dtp_set_faults(&t, &f, 1);
    const dtp_tag_t g = {1, 0, 0, 0};
    queue_id(&t, base, 42, &g);
    assert_int_equal(dtp_flush(&t), 0);
    assert_int_equal(t.reordered, 1);
    assert_int_equal(t.held_n, 1);
    assert_int_equal(t.sent, 0);
    const char *ch;
    const void *data;
    size_t len;
    /* a look without waiting (timeout 0: the plant's and the real-time
     * agent's drain) is no wait: the message stays held */
    assert_int_equal(dtp_recv(&t, 0, &ch, &data, &len), 0);
    assert_int_equal(t.held_n, 1);
    assert_int_equal(t.sent, 0);
    int r = 0;
    /* 1 ms, the short (poll) path, then 50 ms, the SO_RCVTIMEO path: a
     * loopback datagram takes microseconds */
    r = dtp_recv(&t, 1, &ch, &data, &len);
    assert_int_equal(t.held_n, 0);
    assert_int_equal(t.sent, 1);
    if (r == 0) {
        r = dtp_recv(&t, 50, &ch, &data, &len);
    }
    assert_int_equal(r, 1);
    assert_string_equal(ch, CH);
    assert_int_equal(len, 4);
    assert_memory_equal(data, "m42", 4);
    /* the SO_RCVTIMEO path releases too */
    const dtp_tag_t g2 = {1, 1, 0, 0};
    queue_id(&t, base, 43, &g2);
    assert_int_equal(t.held_n, 1);
    r = dtp_recv(&t, DTP_RCVTIMEO_MIN_MS, &ch, &data, &len);
    assert_int_equal(t.held_n, 0);
    assert_int_equal(r, 1);
    assert_memory_equal(data, "m43", 4);
    dtp_close(&t);
}

/* ---- Gaps found by hand mutation testing of sil/transport.c (2026-12-24):
 * mutants that every test above and tests/integration/test_transport.py let
 * through.  Each test names the mutants it kills. */

/* dup sends the message twice, byte for byte (in the reorder branch: holds
 * two copies), and a dup-only fault spec turns fault injection on.  Kills: the
 * second copy never queued (only counted); only one copy held when reorder and
 * dup hit together; `dup > 0` left out of faults_on. */
static void test_dup_sends_two_identical_copies(void **state)
{
    (void)state;
    /* Fixture: every tagged message duplicated, nothing else */
    const dtp_fault_t f = {.dup = 1.0, .seed = 8};
    endpoint(&g_t, &f, 1);
    const dtp_tag_t g = {1, 0, 0, 0};
    /* Test */
    queue_id(&g_t, 40000, 5, &g);
    /* Assert: two identical datagrams to the same port, counted once */
    assert_int_equal(g_t.duplicated, 1);
    assert_int_equal(g_t.tx_n, 2);
    assert_int_equal(g_t.tx_len[0], g_t.tx_len[1]);
    assert_memory_equal(g_t.tx_buf[0], g_t.tx_buf[1], g_t.tx_len[0]);
    assert_int_equal(g_t.tx_port[0], 40000);
    assert_int_equal(g_t.tx_port[1], 40000);
    assert_int_equal(queued_id(&g_t, 0), 5);

    /* Fixture: reorder and dup hit every message */
    const dtp_fault_t fr = {.dup = 1.0, .reorder = 1.0, .seed = 8};
    endpoint(&g_t, &fr, 1);
    /* Test */
    queue_id(&g_t, 40000, 6, &g);
    /* Assert: both copies held, then both released before the sender blocks */
    assert_int_equal(g_t.reordered, 1);
    assert_int_equal(g_t.duplicated, 1);
    assert_int_equal(g_t.tx_n, 0);
    assert_int_equal(g_t.held_n, 2);
    assert_int_equal(g_t.held[0].len, g_t.held[1].len);
    assert_memory_equal(g_t.held[0].buf, g_t.held[1].buf, g_t.held[0].len);
    g_t.held_n = 0;
}

/* Consecutive messages carry consecutive sequence numbers after the LC02
 * magic, as lcm_publish does.  Kills: the sequence number never incremented. */
static void test_sequence_numbers_count_up(void **state)
{
    (void)state;
    /* Fixture */
    endpoint(&g_t, &(dtp_fault_t){.seed = 1}, 1);
    g_t.seq = 0xfffffffeu; /* and wrap around */
    /* Test */
    for (int k = 0; k < 3; ++k) {
        queue_id(&g_t, 40000, k, NULL);
    }
    /* Assert */
    assert_int_equal(g_t.tx_n, 3);
    const uint32_t want[3] = {0xfffffffeu, 0xffffffffu, 0};
    for (int k = 0; k < 3; ++k) {
        const unsigned char *b = g_t.tx_buf[k];
        assert_memory_equal(b, "LC02", 4);
        const uint32_t seq = (uint32_t)b[4] << 24 | (uint32_t)b[5] << 16 | (uint32_t)b[6] << 8 | b[7];
        assert_int_equal(seq, want[k]);
    }
    g_t.tx_n = 0;
}

/* dtp_queue's limits: a channel of 63 characters (LCM's maximum) and a
 * datagram of exactly DTP_MAX_PKT bytes go; one character or byte more is
 * refused with EMSGSIZE.  Kills: `> DTP_MAX_PKT` as `>=`; the channel length
 * check left out. */
static void test_queue_limits_channel_63_and_packet_max(void **state)
{
    (void)state;
    /* Fixture */
    static unsigned char payload[DTP_MAX_PKT];
    memset(payload, 0xa5, sizeof payload);
    char ch63[65], ch64[66];
    memset(ch63, 'C', 63);
    ch63[63] = '\0';
    memset(ch64, 'C', 64);
    ch64[64] = '\0';
    endpoint(&g_t, &(dtp_fault_t){.seed = 1}, 1);
    const size_t fit = DTP_MAX_PKT - 8 - sizeof CH; /* header, channel, NUL: exactly DTP_MAX_PKT */
    /* Test, Assert */
    assert_int_equal(dtp_queue(&g_t, 40000, CH, payload, fit, NULL), 0);
    assert_int_equal(g_t.tx_len[0], DTP_MAX_PKT);
    errno = 0;
    assert_int_equal(dtp_queue(&g_t, 40000, CH, payload, fit + 1, NULL), -1);
    assert_int_equal(errno, EMSGSIZE);
    assert_int_equal(dtp_queue(&g_t, 40000, ch63, "x", 1, NULL), 0);
    errno = 0;
    assert_int_equal(dtp_queue(&g_t, 40000, ch64, "x", 1, NULL), -1);
    assert_int_equal(errno, EMSGSIZE);
    assert_int_equal(g_t.tx_n, 2);
    g_t.tx_n = 0;
}

/* A send that fails is reported: dtp_flush returns -1 (and empties the
 * queue), and dtp_queue returns -1 when the full queue cannot be flushed.
 * The endpoint's socket is -1, so sendmmsg fails with EBADF and nothing is
 * sent.  Kills: a sendmmsg error ignored by dtp_flush; enqueue_raw ignoring
 * the failed flush of a full queue. */
static void test_send_errors_are_reported(void **state)
{
    (void)state;
    /* Fixture */
    endpoint(&g_t, &(dtp_fault_t){.seed = 1}, 1);
    /* Test, Assert: an explicit flush */
    queue_id(&g_t, 40000, 1, NULL);
    assert_int_equal(dtp_flush(&g_t), -1);
    assert_int_equal(g_t.tx_n, 0);
    assert_int_equal(g_t.sent, 0);
    /* Test, Assert: the flush of a full queue inside dtp_queue */
    for (int k = 0; k < DTP_TX_BATCH; ++k) {
        queue_id(&g_t, 40000, k, NULL);
    }
    char p[] = "m99";
    assert_int_equal(dtp_queue(&g_t, 40000, CH, p, sizeof p, NULL), -1);
    assert_int_equal(g_t.sent, 0);
    g_t.tx_n = 0;
}

static double now_s(void)
{
    struct timespec ts;
    clock_gettime(CLOCK_MONOTONIC, &ts);
    return (double)ts.tv_sec + (double)ts.tv_nsec * 1e-9;
}

/* A real endpoint on its own inbox (a port dtp_pick_base reserves): packets
 * that are not LC02 short messages are skipped and counted in bad, a good
 * one after them is received and counted in received, and a wait with
 * nothing to receive ends at its timeout (both paths: poll below
 * DTP_RCVTIMEO_MIN_MS, SO_RCVTIMEO from it).  The bad packets are sent with
 * a plain socket to DTP_GROUP with ttl 0 (loopback only), in order before the
 * good one.  Kills: received or bad not incremented; the magic not checked;
 * truncated datagrams (> DTP_MAX_PKT) accepted; a 9-byte packet (empty
 * channel, no payload) accepted; a channel over 63 characters accepted;
 * SO_RCVTIMEO's milliseconds taken as seconds; a wait that never times out. */
static void test_bad_packets_are_counted_and_waits_end(void **state)
{
    (void)state;
    /* Fixture */
    static dtp_t t;
    char err[160];
    alarm(60); /* a wait that never ends fails the test (SIGALRM) instead of hanging it */
    const int base = dtp_pick_base((int)getpid() + 7, 1);
    assert_true(base > 0);
    assert_int_equal(dtp_open(&t, base, err, sizeof err), 0);
    const int s = socket(AF_INET, SOCK_DGRAM, 0);
    assert_true(s >= 0);
    unsigned char ttl = 0, loop = 1;
    assert_int_equal(setsockopt(s, IPPROTO_IP, IP_MULTICAST_TTL, &ttl, sizeof ttl), 0);
    assert_int_equal(setsockopt(s, IPPROTO_IP, IP_MULTICAST_LOOP, &loop, sizeof loop), 0);
    struct sockaddr_in to;
    memset(&to, 0, sizeof to);
    to.sin_family = AF_INET;
    to.sin_port = htons((uint16_t)base);
    to.sin_addr.s_addr = inet_addr(DTP_GROUP);
    static unsigned char pkt[DTP_MAX_PKT + 100];
    const char *ch;
    const void *data;
    size_t len;

    /* Test, Assert: an empty inbox, each wait returns 0 after its timeout */
    /* 250 ms: SO_RCVTIMEO's whole seconds matter from 100 ms (a mutant that
     * takes tv_sec as timeout_ms / 100 waits 2.25 s) */
    const int waits[3] = {5, DTP_RCVTIMEO_MIN_MS + 10, 250};
    for (int k = 0; k < 3; ++k) {
        const double t0 = now_s();
        assert_int_equal(dtp_recv(&t, waits[k], &ch, &data, &len), 0);
        const double dt = now_s() - t0;
        assert_true(dt < 2.0); /* generous: a loaded host; the mutants wait 30 s or forever */
        /* and not shorter than asked (poll and SO_RCVTIMEO round up); the
         * 1 % is the clocks' slack, a mutant waits a tenth */
        assert_true(dt >= 0.99e-3 * waits[k]);
    }

    /* Fixture: four bad packets, then a good one */
    size_t n;
    /* 1. LC03 magic, otherwise a well-formed short message */
    n = 0;
    memcpy(pkt, "LC03\0\0\0\1" CH, 8 + sizeof CH);
    n = 8 + sizeof CH;
    memcpy(pkt + n, "bad1", 4);
    n += 4;
    assert_int_equal(sendto(s, pkt, n, 0, (struct sockaddr *)&to, sizeof to), (ssize_t)n);
    /* 2. 9 bytes: header and a NUL (empty channel, no payload) */
    memcpy(pkt, "LC02\0\0\0\2", 9);
    assert_int_equal(sendto(s, pkt, 9, 0, (struct sockaddr *)&to, sizeof to), 9);
    /* 3. longer than DTP_MAX_PKT: truncated on receipt */
    memcpy(pkt, "LC02\0\0\0\3" CH, 8 + sizeof CH);
    memset(pkt + 8 + sizeof CH, 'b', sizeof pkt - 8 - sizeof CH);
    assert_int_equal(sendto(s, pkt, sizeof pkt, 0, (struct sockaddr *)&to, sizeof to), (ssize_t)sizeof pkt);
    /* 4. a channel of 64 characters (LCM allows 63) */
    memcpy(pkt, "LC02\0\0\0\4", 8);
    memset(pkt + 8, 'C', 64);
    pkt[72] = '\0';
    memcpy(pkt + 73, "bad4", 4);
    assert_int_equal(sendto(s, pkt, 77, 0, (struct sockaddr *)&to, sizeof to), 77);
    /* 5. good */
    memcpy(pkt, "LC02\0\0\0\5" CH, 8 + sizeof CH);
    memcpy(pkt + 8 + sizeof CH, "good", 4);
    n = 8 + sizeof CH + 4;
    assert_int_equal(sendto(s, pkt, n, 0, (struct sockaddr *)&to, sizeof to), (ssize_t)n);

    /* Test: the first message received */
    int r = 0;
    for (int k = 0; k < 100 && r == 0; ++k) {
        r = dtp_recv(&t, 50, &ch, &data, &len);
    }
    /* Assert: it is the good one, after the four bad ones were counted */
    assert_int_equal(r, 1);
    assert_string_equal(ch, CH);
    assert_int_equal(len, 4);
    assert_memory_equal(data, "good", 4);
    assert_int_equal(t.bad, 4);
    assert_int_equal(t.received, 1);
    close(s);
    dtp_close(&t);
    alarm(0);
}

/* --log-control's tap (docs/transport.md): one copy per message, not per
 * destination; a retransmission (another attempt) is a new message, and so is
 * another channel with the same kind, step and attempt (the plant's SENSOR_i
 * to each agent).  Kills: channels compared by prefix; the attempt left out. */
static void test_tap_copies_once_per_message(void **state)
{
    (void)state;
    /* Fixture: tap port 40001, no faults, no socket (the queue is looked at) */
    endpoint(&g_t, &(dtp_fault_t){.seed = 1}, 1);
    g_t.tap_port = 40001;
    const dtp_tag_t s0 = {1, 4, 0, 0}, s1 = {1, 4, 1, 0};
    const dtp_tag_t f2 = {2, 4, 2, 0}, f3 = {2, 4, 3, 0}, f3again = {2, 4, 3, 1};
    /* Test: SENSOR_0 and SENSOR_1 of step 4; FILTER_0 to agents 2 and 3;
     * FILTER_0 to agent 3 once more (attempt 1) */
    assert_int_equal(dtp_queue(&g_t, 40002, "DAT_1_SENSOR_0", "s", 1, &s0), 0);
    assert_int_equal(dtp_queue(&g_t, 40003, "DAT_1_SENSOR_1", "s", 1, &s1), 0);
    assert_int_equal(dtp_queue(&g_t, 40004, "DAT_1_FILTER_0", "f", 1, &f2), 0);
    assert_int_equal(dtp_queue(&g_t, 40005, "DAT_1_FILTER_0", "f", 1, &f3), 0);
    assert_int_equal(dtp_queue(&g_t, 40005, "DAT_1_FILTER_0", "f", 1, &f3again), 0);
    /* Assert: a tap copy before each new message, none for the FILTER's second destination */
    const int ports[] = {40001, 40002, 40001, 40003, 40001, 40004, 40005, 40001, 40005};
    const int n = (int)(sizeof ports / sizeof ports[0]);
    assert_int_equal(g_t.tx_n, n);
    for (int k = 0; k < n; ++k) {
        assert_int_equal(g_t.tx_port[k], ports[k]);
    }
    assert_memory_equal(g_t.tx_buf[2] + 8, "DAT_1_SENSOR_1", sizeof "DAT_1_SENSOR_1");
    g_t.tx_n = 0;
}

/* dtp_url_port: the port of udpm://239.255.76.67:PORT, followed by nothing or
 * by options; anything else after the digits is refused.  Kills: trailing
 * characters after the port accepted. */
static void test_url_port_refuses_trailing_garbage(void **state)
{
    (void)state;
    /* Fixture */
    char err[160];
    /* Test, Assert */
    assert_int_equal(dtp_url_port("udpm://239.255.76.67:7667", err, sizeof err), 7667);
    assert_int_equal(dtp_url_port("udpm://239.255.76.67:7667?ttl=0", err, sizeof err), 7667);
    assert_int_equal(dtp_url_port("udpm://239.255.76.67:7667x", err, sizeof err), -1);
    assert_int_equal(dtp_url_port("udpm://239.255.76.67:7667/ttl=0", err, sizeof err), -1);
    assert_int_equal(dtp_url_port("udpm://239.255.76.67:0", err, sizeof err), -1);
    assert_int_equal(dtp_url_port("udpm://239.255.76.68:7667", err, sizeof err), -1);
}

/* dtp_url_port's and dtp_url_ttl's upper limits, exactly: port 65535 and ttl
 * 255 are taken, 65536 (htons: port 0) and 256 (unsigned char: ttl 0)
 * refused.  Kills: 'p > 65535' -> 'p > 65536'; 'v > 255' -> 'v > 256'. */
static void test_url_port_and_ttl_limits_are_exact(void **state)
{
    (void)state;
    /* Fixture */
    char err[160];
    /* Test, Assert */
    assert_int_equal(dtp_url_port("udpm://239.255.76.67:65535", err, sizeof err), 65535);
    assert_int_equal(dtp_url_port("udpm://239.255.76.67:65536", err, sizeof err), -1);
    assert_int_equal(dtp_url_ttl("udpm://239.255.76.67:7667?ttl=255"), 255);
    assert_int_equal(dtp_url_ttl("udpm://239.255.76.67:7667?ttl=256"), -1);
    assert_int_equal(dtp_url_ttl("udpm://239.255.76.67:7667?ttl=0&ttl=1"), -1); /* repeated */
}

/* dtp_parse_faults: delay=P:STEPS with STEPS in 1..1000 (the message says so).
 * Kills: 'd > 1000' -> 'd > 1001'. */
static void test_fault_delay_steps_limits_are_exact(void **state)
{
    (void)state;
    /* Fixture */
    dtp_fault_t f;
    char err[256];
    /* Test, Assert */
    assert_int_equal(dtp_parse_faults("delay=0.1:1000", &f, err, sizeof err), 0);
    assert_int_equal(f.delay_steps, 1000);
    assert_int_equal(dtp_parse_faults("delay=0.1:1", &f, err, sizeof err), 0);
    assert_int_equal(f.delay_steps, 1);
    assert_int_equal(dtp_parse_faults("delay=0.1:1001", &f, err, sizeof err), -1);
    assert_non_null(strstr(err, "STEPS in 1..1000"));
    assert_int_equal(dtp_parse_faults("delay=0.1:0", &f, err, sizeof err), -1);
}

/* tap_sent counts the copies sent to the tap port, not the other datagrams,
 * and dtp_close reports it on DTP_TAP_REPORT_ENV's descriptor ("dtp-tap PORT
 * SENT"), from which the launcher says how many the control log should hold.
 * One FILTER to two neighbours: one tap copy, three datagrams.  Sent for
 * real (send-only endpoint, to two ports dtp_pick_base reserves; DTP_GROUP,
 * ttl 0).  Kills: tap_sent counting the datagrams to other ports ('==' ->
 * '!='). */
static void test_tap_sent_counts_the_tap_copies_and_is_reported(void **state)
{
    (void)state;
    /* Fixture */
    static dtp_t t;
    char err[160];
    const int base = dtp_pick_base((int)getpid() + 13, 2);
    assert_true(base > 0);
    assert_int_equal(dtp_open(&t, -1, err, sizeof err), 0);
    t.tap_port = base + 1;
    int pfd[2];
    assert_int_equal(pipe(pfd), 0);
    char fdtext[16];
    snprintf(fdtext, sizeof fdtext, "%d", pfd[1]);
    assert_int_equal(setenv(DTP_TAP_REPORT_ENV, fdtext, 1), 0);
    const dtp_tag_t f2 = {2, 4, 2, 0}, f3 = {2, 4, 3, 0};
    /* Test */
    assert_int_equal(dtp_queue(&t, base, "DAT_1_FILTER_0", "f", 1, &f2), 0);
    assert_int_equal(dtp_queue(&t, base, "DAT_1_FILTER_0", "f", 1, &f3), 0);
    assert_int_equal(dtp_flush(&t), 0);
    /* Assert */
    assert_int_equal(t.sent, 3);
    assert_int_equal(t.tap_sent, 1);
    dtp_close(&t);
    unsetenv(DTP_TAP_REPORT_ENV);
    close(pfd[1]);
    char line[64] = {0};
    assert_true(read(pfd[0], line, sizeof line - 1) > 0);
    close(pfd[0]);
    assert_string_equal(line, "dtp-tap -1 1\n");
}

int main(void)
{
    const struct CMUnitTest tests[] = {
        cmocka_unit_test(test_decisions_are_the_documented_hash),
        cmocka_unit_test(test_same_seed_same_decisions_other_seed_or_sender_others),
        cmocka_unit_test(test_untagged_and_fault_free_messages_are_sent),
        cmocka_unit_test(test_reordered_message_goes_right_after_the_next_one),
        cmocka_unit_test(test_delayed_message_goes_exactly_steps_later),
        cmocka_unit_test(test_full_hold_buffer_sends_the_oldest_rather_than_lose_it),
        cmocka_unit_test(test_reordered_message_goes_before_the_sender_blocks),
        cmocka_unit_test(test_dup_sends_two_identical_copies),
        cmocka_unit_test(test_sequence_numbers_count_up),
        cmocka_unit_test(test_queue_limits_channel_63_and_packet_max),
        cmocka_unit_test(test_send_errors_are_reported),
        cmocka_unit_test(test_tap_copies_once_per_message),
        cmocka_unit_test(test_bad_packets_are_counted_and_waits_end),
        cmocka_unit_test(test_url_port_refuses_trailing_garbage),
        cmocka_unit_test(test_url_port_and_ttl_limits_are_exact),
        cmocka_unit_test(test_fault_delay_steps_limits_are_exact),
        cmocka_unit_test(test_tap_sent_counts_the_tap_copies_and_is_reported),
    };
    return cmocka_run_group_tests(tests, NULL, NULL);
}
