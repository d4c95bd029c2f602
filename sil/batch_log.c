/* batch_log.c - see batch_log.h */
#include "batch_log.h"

#include <errno.h>
#include <pthread.h>
#include <sched.h>
#include <signal.h>
#include <stdatomic.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <sys/time.h>
#include <unistd.h>

#include "dat_event_t.h"
#include "dat_hello_t.h"
#include "dat_truth_t.h"
#include "truth_encode.h"

typedef struct {
    pthread_t thread;
    pthread_mutex_t mu;              /* only for sleeping and waking the writer */
    pthread_cond_t wake;
    /* each on its own cache line: the two threads write different ones */
    _Alignas(64) atomic_uint head;   /* slots published (the run's thread writes it) */
    _Alignas(64) atomic_uint tail;   /* slots written (the writer writes it) */
    _Alignas(64) atomic_int writer_asleep;
    atomic_int stop;
    atomic_int failed;               /* a write failed (reported once) */
    atomic_int failed_errno;         /* its errno (0: encoding failed), set before failed */
    _Alignas(64) unsigned tail_seen; /* the run's thread's last read of tail */
} batch_log_impl_t;

/* head is published every min(8, nslots / 2) slots (and whenever the
 * writer may be waiting for it), not for every message: each publication
 * costs the run a cache line taken back from the writer's core. */
static unsigned publish_every(const batch_log_t *bl)
{
    unsigned half = (unsigned)bl->nslots / 2;
    return half < 8 ? half : 8;
}

static batch_log_impl_t g_impl; /* one log per process */

static int64_t utime_now(void)
{
    struct timeval tv;
    gettimeofday(&tv, NULL);
    return (int64_t)tv.tv_sec * 1000000 + tv.tv_usec;
}

/* Writes one queued event on <prefix><name> (the writer thread, or inline).
 * A TRUTH is encoded straight into the log's buffer: the bytes of
 * dat_truth_t_encode() on the rows publish_truth() in plant_main.c fills
 * (components d >= dim are 0 there as here: the plant never sets them; u
 * and w are 0 at the final step). */
static int write_slot(batch_log_t *bl, batch_log_slot_t *sl)
{
    const int truth = sl->len <= 0;
    const size_t maxdata = truth ? (size_t)truth_encoded_size(bl->n) : (size_t)sl->len;
    uint8_t *data = evlog_begin(bl->log, bl->prefix, bl->prefix_len, sl->name, strlen(sl->name), maxdata);
    if (!data) {
        return -1;
    }
    int len = sl->len;
    if (truth) {
        len = truth_encode(data, (int)maxdata, bl->truth_hash, bl->run, sl->step, sl->t, bl->n, sl->dim,
                           sl->final, sl->agents);
        if (len < 0) {
            errno = 0; /* "encoding failed" */
            return -1;
        }
    } else {
        memcpy(data, sl->buf, (size_t)len);
    }
    evlog_end(bl->log, sl->timestamp, (size_t)len);
    return 0;
}

static void note_failure(batch_log_t *bl, int err)
{
    batch_log_impl_t *im = bl->impl;
    int expect = 0; /* the first failure is the one reported (and kept for the summary) */
    if (atomic_compare_exchange_strong(&im->failed_errno, &expect, err ? err : -1)) {
        fprintf(stderr, "dat-batch: cannot write the log: %s\n", err ? strerror(err) : "encoding failed");
    }
    atomic_store(&im->failed, 1); /* after failed_errno: a reader that sees failed sees why */
}

const char *batch_log_failure(const batch_log_t *bl)
{
    const batch_log_impl_t *im = bl->impl;
    if (!im || !atomic_load(&im->failed)) {
        return NULL;
    }
    int e = atomic_load(&im->failed_errno);
    return e > 0 ? strerror(e) : "encoding failed";
}

static int has_failed(const batch_log_t *bl)
{
    batch_log_impl_t *im = bl->impl;
    return atomic_load_explicit(&im->failed, memory_order_relaxed);
}

/* Wakes the writer if it sleeps. */
static void wake_writer(batch_log_impl_t *im)
{
    if (atomic_load(&im->writer_asleep)) {
        pthread_mutex_lock(&im->mu);
        pthread_cond_signal(&im->wake);
        pthread_mutex_unlock(&im->mu);
    }
}

static void *writer(void *arg)
{
    batch_log_t *bl = arg;
    batch_log_impl_t *im = bl->impl;
    sigset_t all;
    sigfillset(&all);
    pthread_sigmask(SIG_BLOCK, &all, NULL); /* SIGINT/SIGTERM go to the run's thread */
    unsigned tail = 0;
    for (;;) {
        unsigned head = atomic_load_explicit(&im->head, memory_order_acquire);
        if (head == tail) {
            if (atomic_load(&im->stop)) {
                break; /* everything is written */
            }
            /* sleep until woken; the flag is set before head is read again
             * (both sequentially consistent), so a producer that queues after
             * that read sees the flag and wakes us; the timeout is a backstop */
            pthread_mutex_lock(&im->mu);
            atomic_store(&im->writer_asleep, 1);
            if (atomic_load(&im->head) == tail && !atomic_load(&im->stop)) {
                struct timespec ts;
                clock_gettime(CLOCK_REALTIME, &ts);
                ts.tv_nsec += 20 * 1000000L;
                if (ts.tv_nsec >= 1000000000L) {
                    ts.tv_sec++;
                    ts.tv_nsec -= 1000000000L;
                }
                pthread_cond_timedwait(&im->wake, &im->mu, &ts);
            }
            atomic_store(&im->writer_asleep, 0);
            pthread_mutex_unlock(&im->mu);
            continue;
        }
        batch_log_slot_t *sl = &bl->slot[tail % (unsigned)bl->nslots];
        errno = 0;
        if (write_slot(bl, sl) != 0) {
            note_failure(bl, errno);
        }
        atomic_store_explicit(&im->tail, ++tail, memory_order_release);
    }
    return NULL;
}

/* The slot to fill next (waits while all are queued), or NULL if a write
 * has failed (the caller returns -1: the run stops with "log error"). */
static batch_log_slot_t *acquire(batch_log_t *bl)
{
    if (has_failed(bl)) {
        return NULL;
    }
    if (!bl->threaded) {
        return &bl->slot[0];
    }
    batch_log_impl_t *im = bl->impl;
    while (bl->head - im->tail_seen >= (unsigned)bl->nslots) {
        im->tail_seen = atomic_load_explicit(&im->tail, memory_order_acquire);
        if (bl->head - im->tail_seen < (unsigned)bl->nslots) {
            break;
        }
        atomic_store(&im->head, bl->head); /* all slots queued: the writer is behind */
        wake_writer(im);
        if (has_failed(bl)) {
            return NULL;
        }
        sched_yield();
    }
    return &bl->slot[bl->head % (unsigned)bl->nslots];
}

/* Queues the filled slot (or writes it now, without the thread). */
static int commit(batch_log_t *bl, batch_log_slot_t *sl, const char *name, int len)
{
    size_t nl = strlen(name);
    memcpy(sl->name, name, nl < sizeof sl->name ? nl + 1 : sizeof sl->name);
    sl->name[sizeof sl->name - 1] = '\0';
    sl->len = len;
    sl->timestamp = utime_now(); /* as lcm-logger stamps what it receives */
    bl->events++;
    if (!bl->threaded) {
        errno = 0;
        if (write_slot(bl, sl) != 0) {
            note_failure(bl, errno);
            return -1;
        }
        return 0;
    }
    batch_log_impl_t *im = bl->impl;
    bl->head++;
    if (bl->head % publish_every(bl) == 0) {
        atomic_store(&im->head, bl->head); /* seq_cst: see writer() */
        /* a sleeping writer does not move tail: reading it then costs little */
        if (atomic_load(&im->writer_asleep) &&
            bl->head - atomic_load_explicit(&im->tail, memory_order_relaxed) >= (unsigned)bl->nslots / 2) {
            wake_writer(im);
        }
    }
    return 0;
}

static size_t line_up(size_t bytes)
{
    return bytes == 0 ? 64 : (bytes + 63) / 64 * 64;
}

static void free_slots(batch_log_t *bl)
{
    for (int k = 0; k < BATCH_LOG_MAX_SLOTS; ++k) {
        free(bl->slot[k].buf);
        free(bl->slot[k].agents);
        bl->slot[k].buf = NULL;
        bl->slot[k].agents = NULL;
    }
}

int batch_log_open(batch_log_t *bl, const char *path, int32_t run, int n)
{
    memset(bl, 0, sizeof *bl);
    bl->impl = &g_impl;
    bl->run = run;
    bl->n = n;
    snprintf(bl->prefix, sizeof bl->prefix, "DAT_%d_", (int)run);
    if (!path) {
        return 0;
    }
    /* a slot's buf holds what is encoded when queued: HELLO, EVENT and the
     * control messages, all small (at most 8 neighbours; strings are ours
     * and short; an encoder that finds no room fails, and the run with it).
     * TRUTH (6 arrays of n x 3 doubles) is encoded by the writer straight
     * into the log's buffer. */
    bl->buflen = 4096;
    bl->truth_hash = __dat_truth_t_get_hash();
    const size_t snap = (size_t)n * sizeof(plant_agent_t);
    size_t per_slot = (size_t)bl->buflen + snap;
    size_t fit = ((size_t)16 << 20) / per_slot;
    bl->nslots = fit < 4 ? 4 : fit > BATCH_LOG_MAX_SLOTS ? BATCH_LOG_MAX_SLOTS : (int)fit;
    for (int k = 0; k < bl->nslots; ++k) {
        /* whole cache lines: what the writer writes (buf) and what the run's
         * thread writes (agents) share none */
        bl->slot[k].buf = aligned_alloc(64, line_up((size_t)bl->buflen));
        bl->slot[k].agents = aligned_alloc(64, line_up(snap));
        if (!bl->slot[k].buf || !bl->slot[k].agents) {
            fprintf(stderr, "dat-batch: out of memory for the log buffers\n");
            free_slots(bl);
            return -1;
        }
        /* touched now, so that their page faults (one per 4 KiB page, about
         * 450 at n = 10) are taken here and not in the run */
        memset(bl->slot[k].buf, 0, (size_t)bl->buflen);
        memset(bl->slot[k].agents, 0, snap);
    }
    unlink(path);
    /* the events are built in a 1 MiB buffer (at least two of the largest):
     * a write(2) per MiB; evlog_open touches it, so its page faults are
     * taken here too */
    static evlog_t g_evlog;
    const size_t truth_len = (size_t)truth_encoded_size(n);
    const size_t maxev = EVLOG_HEADER + sizeof bl->prefix + sizeof bl->slot[0].name +
                         (truth_len > (size_t)bl->buflen ? truth_len : (size_t)bl->buflen);
    const size_t cap = (size_t)1 << 20 > 2 * maxev ? (size_t)1 << 20 : 2 * maxev;
    if (evlog_open(&g_evlog, path, cap) != 0) {
        fprintf(stderr, "dat-batch: cannot create %s: %s\n", path, strerror(errno));
        free_slots(bl);
        return -1;
    }
    bl->log = &g_evlog;
    bl->prefix_len = strlen(bl->prefix);
    const char *inl = getenv("DAT_BATCH_LOG_INLINE"); /* 1: no writer thread (for comparisons) */
    if (inl && strcmp(inl, "1") == 0) {
        return 0;
    }
    if (pthread_mutex_init(&g_impl.mu, NULL) == 0 && pthread_cond_init(&g_impl.wake, NULL) == 0 &&
        pthread_create(&g_impl.thread, NULL, writer, bl) == 0) {
        bl->threaded = 1;
    } else {
        fprintf(stderr, "dat-batch: no log writer thread; writing the log inline\n");
    }
    return 0;
}

int batch_log_hello(batch_log_t *bl, const scenario_t *scn, int i, const char *arith)
{
    if (!bl->log) {
        return 0;
    }
    int32_t nb[SCN_MAX_DEGREE];
    for (int j = 0; j < scn->degree[i]; ++j) {
        nb[j] = scn->neighbors[i][j];
    }
    batch_log_slot_t *sl = acquire(bl);
    if (!sl) {
        return -1;
    }
    dat_hello_t h;
    memset(&h, 0, sizeof h);
    h.run = bl->run;
    h.agent = i;
    h.pid = (int32_t)getpid();
    h.algorithm = (int8_t)scn->algorithm;
    h.dim = (int8_t)scn->p;
    h.num_neighbors = (int8_t)scn->degree[i];
    h.neighbor = nb;
    h.arith = (char *)arith;
    int len = dat_hello_t_encode(sl->buf, 0, bl->buflen, &h);
    return len <= 0 ? -1 : commit(bl, sl, "HELLO", len);
}

int batch_log_truth(batch_log_t *bl, const plant_t *pl, int final)
{
    if (!bl->log) {
        return 0;
    }
    batch_log_slot_t *sl = acquire(bl);
    if (!sl) {
        return -1;
    }
    sl->dim = pl->scn->p;
    memcpy(sl->agents, pl->agents, (size_t)bl->n * sizeof *pl->agents);
    sl->step = pl->step;
    sl->t = pl->t;
    sl->final = final;
    return commit(bl, sl, "TRUTH", 0); /* encoded by the writer */
}

int batch_log_event(batch_log_t *bl, int64_t step, const char *kind, const char *reason)
{
    if (!bl->log) {
        return 0;
    }
    batch_log_slot_t *sl = acquire(bl);
    if (!sl) {
        return -1;
    }
    dat_event_t ev = {.run = bl->run, .step = step, .kind = (char *)kind, .reason = (char *)reason};
    int len = dat_event_t_encode(sl->buf, 0, bl->buflen, &ev);
    return len <= 0 ? -1 : commit(bl, sl, "EVENT", len);
}

enum { CTL_SENSOR, CTL_FILTER, CTL_COMMAND };

/* A control message of agent i on <KIND>_<i>, encoded by its lcm-gen encoder. */
static int log_control(batch_log_t *bl, int kind, int i, const void *m)
{
    static const char *const names[] = {"SENSOR", "FILTER", "COMMAND"};
    if (!bl->log) {
        return 0;
    }
    batch_log_slot_t *sl = acquire(bl);
    if (!sl) {
        return -1;
    }
    int len = -1;
    switch (kind) {
    case CTL_SENSOR: len = dat_sensor_t_encode(sl->buf, 0, bl->buflen, m); break;
    case CTL_FILTER: len = dat_filter_t_encode(sl->buf, 0, bl->buflen, m); break;
    case CTL_COMMAND: len = dat_command_t_encode(sl->buf, 0, bl->buflen, m); break;
    }
    char name[32];
    snprintf(name, sizeof name, "%s_%d", names[kind], i);
    return len <= 0 ? -1 : commit(bl, sl, name, len);
}

int batch_log_sensor(batch_log_t *bl, int i, const dat_sensor_t *m) { return log_control(bl, CTL_SENSOR, i, m); }
int batch_log_filter(batch_log_t *bl, int i, const dat_filter_t *m) { return log_control(bl, CTL_FILTER, i, m); }
int batch_log_command(batch_log_t *bl, int i, const dat_command_t *m) { return log_control(bl, CTL_COMMAND, i, m); }

int batch_log_flush(batch_log_t *bl)
{
    if (!bl->log) {
        return 0;
    }
    if (bl->threaded) {
        batch_log_impl_t *im = bl->impl;
        atomic_store(&im->head, bl->head);
        while (atomic_load_explicit(&im->tail, memory_order_acquire) != bl->head) {
            wake_writer(im);
            sched_yield();
        }
    }
    /* the writer is idle now: nothing is queued, and its buffer is ours */
    if (evlog_flush(bl->log) != 0) {
        note_failure(bl, errno);
    }
    return has_failed(bl) ? -1 : 0;
}

int batch_log_close(batch_log_t *bl)
{
    int rc = 0;
    if (bl->log) {
        rc = batch_log_flush(bl);
        if (bl->threaded) {
            batch_log_impl_t *im = bl->impl;
            atomic_store(&im->stop, 1); /* seq_cst, before wake_writer reads the flag: see writer() */
            wake_writer(im);
            pthread_join(im->thread, NULL);
            bl->threaded = 0;
        }
        if (evlog_close(bl->log) != 0 && rc == 0) {
            note_failure(bl, errno);
            rc = -1;
        }
        bl->log = NULL;
    }
    free_slots(bl);
    return rc;
}
