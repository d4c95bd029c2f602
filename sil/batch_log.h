/*
 * batch_log.h - dat-batch's run log: an LCM event log (eventlog_write.h, no
 * network) with the messages the SIL's run bus carries (HELLO, TRUTH,
 * EVENT) and, optionally, the control bus's (SENSOR, FILTER, COMMAND), on
 * the same channels <prefix><NAME>, so dat-export, dat-plot and dat-inspect
 * read it like a lockstep run's log.lcm.
 *
 * TRUTH is encoded by truth_encode() (the bytes of lcm-gen's encoder on
 * the message publish_truth() in sil/plant_main.c fills).
 */
#ifndef SIL_BATCH_LOG_H
#define SIL_BATCH_LOG_H

#include <stdint.h>

#include "eventlog_write.h"

#include "dat_command_t.h"
#include "dat_filter_t.h"
#include "dat_sensor_t.h"
#include "plant.h"
#include "scenario.h"

/* One queued event: encoded already (HELLO, EVENT, control messages), or a
 * TRUTH to encode from a copy of the agents' state. */
typedef struct {
    /* on cache lines of its own (sizeof is 128): the run's thread fills one
     * slot while the writer reads the one before */
    _Alignas(64) char name[32]; /* channel name after the prefix */
    int64_t timestamp;       /* us, wall clock when queued */
    int len;                 /* encoded bytes in buf (0: a TRUTH to encode) */
    uint8_t *buf;            /* buflen bytes */
    plant_agent_t *agents;   /* TRUTH: the n agents as they were (a copy of pl->agents) */
    int64_t step;
    double t;
    int dim;
    int final;
} batch_log_slot_t;

#define BATCH_LOG_MAX_SLOTS 256

typedef struct {
    evlog_t *log;            /* NULL: logging off (every call is a no-op) */
    char prefix[96];         /* channel prefix, "DAT_<run>_" */
    size_t prefix_len;
    int32_t run;
    int n;
    int buflen;              /* per slot: HELLO, EVENT, control messages (not TRUTH) */
    int64_t truth_hash;      /* dat_truth_t's fingerprint (lcm-gen) */
    /* The writer thread encodes TRUTH and writes every event in the order
     * queued, so that the file's bytes are those of writing them inline but
     * the run does not wait for the encoding and the write (a second core
     * does it).  The queue is a single-producer single-consumer ring without
     * locks; the writer is woken (a condition variable) when half the slots
     * are queued and at a flush, not for every message.  Without the thread
     * (it could not be started, or DAT_BATCH_LOG_INLINE=1) the same happens
     * inline.  State shared with the thread is in impl (batch_log.c). */
    batch_log_slot_t slot[BATCH_LOG_MAX_SLOTS];
    int nslots;              /* 4..256: as many as fit in 16 MiB */
    /* written by the run's thread per event: a cache line apart from what
     * the writer reads (everything above, fixed after batch_log_open) */
    _Alignas(64) unsigned head; /* slots queued so far (the run's thread only) */
    long events;
    int threaded;
    void *impl;
} batch_log_t;

/* Opens path for writing (truncates).  path NULL: logging off.  Returns 0 or
 * -1 with a message on stderr. */
int batch_log_open(batch_log_t *bl, const char *path, int32_t run, int n);

/* HELLO of agent i as dat-agent sends it (pid: this process). */
int batch_log_hello(batch_log_t *bl, const scenario_t *scn, int i, const char *arith);

/* TRUTH of the plant's current step; final: u and w are written as 0 (as the
 * plant does for TRUTH(N), for which no command exists). */
int batch_log_truth(batch_log_t *bl, const plant_t *pl, int final);

/* EVENT kind/reason at the plant's current step. */
int batch_log_event(batch_log_t *bl, int64_t step, const char *kind, const char *reason);

/* The control bus's messages of agent i (--log-control): SENSOR_<i>(k),
 * FILTER_<i>(k), COMMAND_<i>(k), as dat-plant and dat-agent publish them. */
int batch_log_sensor(batch_log_t *bl, int i, const dat_sensor_t *m);
int batch_log_filter(batch_log_t *bl, int i, const dat_filter_t *m);
int batch_log_command(batch_log_t *bl, int i, const dat_command_t *m);

/* Waits until everything queued is written and flushed; returns -1 if any
 * write failed.  dat-batch calls it before it stops the run's clock. */
int batch_log_flush(batch_log_t *bl);

/* Closes the log (after a flush); returns -1 if any write failed. */
int batch_log_close(batch_log_t *bl);

/* Why the first write failed (strerror of its errno, or "encoding failed"),
 * NULL if none did; for summary.json's error. */
const char *batch_log_failure(const batch_log_t *bl);

#endif /* SIL_BATCH_LOG_H */
