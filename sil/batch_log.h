/*
 * batch_log.h - dat-batch's run log: an LCM event log (lcm_eventlog_*, no
 * network) with the messages the SIL's run bus carries (HELLO, TRUTH,
 * EVENT) and, optionally, the control bus's (SENSOR, FILTER, COMMAND), on
 * the same channels <prefix><NAME>, so dat-export, dat-plot and dat-inspect
 * read it like a lockstep run's log.lcm.
 *
 * Could be shared later: the TRUTH filling here mirrors publish_truth() in
 * sil/plant_main.c (that one publishes on LCM instead of writing a file).
 */
#ifndef SIL_BATCH_LOG_H
#define SIL_BATCH_LOG_H

#include <stdint.h>

#include <lcm/eventlog.h>

#include "dat_command_t.h"
#include "dat_filter_t.h"
#include "dat_sensor_t.h"
#include "plant.h"
#include "scenario.h"

typedef struct {
    lcm_eventlog_t *log;     /* NULL: logging off (every call is a no-op) */
    char prefix[96];         /* channel prefix, "DAT_<run>_" */
    int32_t run;
    uint8_t *buf;            /* encode buffer, sized for the largest TRUTH */
    int buflen;
    long events;
    int failed;              /* a write failed (reported once) */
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

/* Closes the log; returns -1 if any write failed. */
int batch_log_close(batch_log_t *bl);

#endif /* SIL_BATCH_LOG_H */
