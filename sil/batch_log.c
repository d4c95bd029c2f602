/* batch_log.c - see batch_log.h */
#include "batch_log.h"

#include <errno.h>
#include <pthread.h>
#include <signal.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <sys/time.h>
#include <unistd.h>

#include "dat_event_t.h"
#include "dat_hello_t.h"
#include "dat_truth_t.h"

typedef struct {
    pthread_t thread;
    pthread_mutex_t mu;
    pthread_cond_t not_empty, not_full; /* not_full is also "one more written" */
} batch_log_impl_t;

static int64_t utime_now(void)
{
    struct timeval tv;
    gettimeofday(&tv, NULL);
    return (int64_t)tv.tv_sec * 1000000 + tv.tv_usec;
}

/* Encodes a queued TRUTH: the same rows as publish_truth() in plant_main.c. */
static int encode_truth(batch_log_t *bl, batch_log_slot_t *sl)
{
    double *rows[6][SCN_MAX_AGENTS];
    static const double zero[SCN_MAX_DIM];
    for (int i = 0; i < bl->n; ++i) {
        plant_agent_t *a = &sl->agents[i];
        rows[0][i] = a->x;
        rows[1][i] = a->v;
        rows[2][i] = a->r;
        rows[3][i] = a->vr;
        rows[4][i] = sl->final ? (double *)zero : a->u;
        rows[5][i] = sl->final ? (double *)zero : a->w;
    }
    dat_truth_t m = {
        .run = bl->run, .step = sl->step, .t = sl->t, .n = bl->n, .dim = (int8_t)sl->dim,
        .x = rows[0], .v = rows[1], .r = rows[2], .vr = rows[3], .u = rows[4], .w = rows[5],
    };
    return dat_truth_t_encode(sl->buf, 0, bl->buflen, &m);
}

/* Writes one queued event on <prefix><name> (the writer thread, or inline). */
static int write_slot(batch_log_t *bl, batch_log_slot_t *sl)
{
    int len = sl->len > 0 ? sl->len : encode_truth(bl, sl);
    char ch[160];
    snprintf(ch, sizeof ch, "%s%s", bl->prefix, sl->name);
    lcm_eventlog_event_t ev;
    memset(&ev, 0, sizeof ev);
    ev.timestamp = sl->timestamp;
    ev.channellen = (int32_t)strlen(ch);
    ev.channel = ch;
    ev.datalen = len;
    ev.data = sl->buf;
    if (len < 0 || lcm_eventlog_write_event(bl->log, &ev) != 0) {
        return -1;
    }
    return 0;
}

static void note_failure(batch_log_t *bl, int err)
{
    if (!bl->failed) {
        fprintf(stderr, "dat-batch: cannot write the log: %s\n", err ? strerror(err) : "encoding failed");
    }
    bl->failed = 1;
}

static void *writer(void *arg)
{
    batch_log_t *bl = arg;
    batch_log_impl_t *im = bl->impl;
    sigset_t all;
    sigfillset(&all);
    pthread_sigmask(SIG_BLOCK, &all, NULL); /* SIGINT/SIGTERM go to the run's thread */
    pthread_mutex_lock(&im->mu);
    for (;;) {
        while (bl->count == 0 && !bl->stop) {
            bl->writer_idle = 1;
            pthread_cond_wait(&im->not_empty, &im->mu);
            bl->writer_idle = 0;
        }
        if (bl->count == 0) {
            break; /* stop, and everything is written */
        }
        batch_log_slot_t *sl = &bl->slot[(bl->head - bl->count + bl->nslots) % bl->nslots];
        pthread_mutex_unlock(&im->mu);
        errno = 0;
        int rc = write_slot(bl, sl);
        int err = errno;
        pthread_mutex_lock(&im->mu);
        if (rc != 0) {
            note_failure(bl, err);
        }
        bl->count--;
        pthread_cond_broadcast(&im->not_full);
    }
    pthread_mutex_unlock(&im->mu);
    return NULL;
}

/* The slot to fill next (waits while all are queued), or NULL if a write
 * has failed (the caller returns -1: the run stops with "log error"). */
static batch_log_slot_t *acquire(batch_log_t *bl)
{
    if (!bl->threaded) {
        return bl->failed ? NULL : &bl->slot[0];
    }
    batch_log_impl_t *im = bl->impl;
    pthread_mutex_lock(&im->mu);
    while (bl->count == bl->nslots && !bl->failed) {
        pthread_cond_wait(&im->not_full, &im->mu);
    }
    batch_log_slot_t *sl = bl->failed ? NULL : &bl->slot[bl->head];
    pthread_mutex_unlock(&im->mu);
    return sl;
}

/* Queues the filled slot (or writes it now, without the thread). */
static int commit(batch_log_t *bl, batch_log_slot_t *sl, const char *name, int len)
{
    snprintf(sl->name, sizeof sl->name, "%s", name);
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
    pthread_mutex_lock(&im->mu);
    bl->head = (bl->head + 1) % bl->nslots;
    bl->count++;
    if (bl->writer_idle && bl->count >= bl->nslots / 2) {
        pthread_cond_signal(&im->not_empty);
    }
    pthread_mutex_unlock(&im->mu);
    return 0;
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
    bl->run = run;
    bl->n = n;
    snprintf(bl->prefix, sizeof bl->prefix, "DAT_%d_", (int)run);
    if (!path) {
        return 0;
    }
    /* TRUTH: 6 arrays of n x 3 doubles plus a small header; HELLO and EVENT
     * are far smaller (strings are ours and short) */
    bl->buflen = 6 * 3 * 8 * n + 4096;
    size_t per_slot = (size_t)bl->buflen + (size_t)n * sizeof(plant_agent_t);
    size_t fit = ((size_t)16 << 20) / per_slot;
    bl->nslots = fit < 4 ? 4 : fit > BATCH_LOG_MAX_SLOTS ? BATCH_LOG_MAX_SLOTS : (int)fit;
    for (int k = 0; k < bl->nslots; ++k) {
        bl->slot[k].buf = malloc((size_t)bl->buflen);
        bl->slot[k].agents = malloc((size_t)n * sizeof(plant_agent_t));
        if (!bl->slot[k].buf || !bl->slot[k].agents) {
            fprintf(stderr, "dat-batch: out of memory for the log buffers\n");
            free_slots(bl);
            return -1;
        }
    }
    unlink(path);
    bl->log = lcm_eventlog_create(path, "w");
    if (!bl->log) {
        fprintf(stderr, "dat-batch: cannot create %s: %s\n", path, strerror(errno));
        free_slots(bl);
        return -1;
    }
    /* a 256 KiB stdio buffer: a write(2) per 256 KiB instead of per 4 KiB */
    static char iobuf[256 << 10];
    setvbuf(bl->log->f, iobuf, _IOFBF, sizeof iobuf);
    static batch_log_impl_t impl; /* one log per process */
    bl->impl = &impl;
    const char *inl = getenv("DAT_BATCH_LOG_INLINE"); /* 1: no writer thread (for comparisons) */
    if (inl && strcmp(inl, "1") == 0) {
        return 0;
    }
    if (pthread_mutex_init(&impl.mu, NULL) == 0 && pthread_cond_init(&impl.not_empty, NULL) == 0 &&
        pthread_cond_init(&impl.not_full, NULL) == 0 && pthread_create(&impl.thread, NULL, writer, bl) == 0) {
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
    memcpy(sl->agents, pl->agents, (size_t)bl->n * sizeof(plant_agent_t));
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
        pthread_mutex_lock(&im->mu);
        if (bl->count > 0) {
            pthread_cond_signal(&im->not_empty); /* it may be waiting for more */
        }
        while (bl->count > 0) {
            pthread_cond_wait(&im->not_full, &im->mu);
        }
        pthread_mutex_unlock(&im->mu);
    }
    /* the writer is idle now: nothing is queued */
    if (fflush(bl->log->f) != 0 || ferror(bl->log->f)) {
        note_failure(bl, errno);
    }
    return bl->failed ? -1 : 0;
}

int batch_log_close(batch_log_t *bl)
{
    int rc = 0;
    if (bl->log) {
        rc = batch_log_flush(bl); /* flush first: lcm_eventlog_destroy's fclose reports nothing */
        if (bl->threaded) {
            batch_log_impl_t *im = bl->impl;
            pthread_mutex_lock(&im->mu);
            bl->stop = 1;
            pthread_cond_signal(&im->not_empty);
            pthread_mutex_unlock(&im->mu);
            pthread_join(im->thread, NULL);
            bl->threaded = 0;
        }
        lcm_eventlog_destroy(bl->log);
        bl->log = NULL;
    }
    free_slots(bl);
    return rc;
}
