/* batch_log.c - see batch_log.h */
#include "batch_log.h"

#include <errno.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <sys/time.h>
#include <unistd.h>

#include "dat_event_t.h"
#include "dat_hello_t.h"
#include "dat_truth_t.h"

static int64_t utime_now(void)
{
    struct timeval tv;
    gettimeofday(&tv, NULL);
    return (int64_t)tv.tv_sec * 1000000 + tv.tv_usec;
}

/* Writes one encoded message on <prefix><name>, timestamped now (as
 * lcm-logger stamps what it receives). */
static int write_msg(batch_log_t *bl, const char *name, int len)
{
    char ch[160];
    snprintf(ch, sizeof ch, "%s%s", bl->prefix, name);
    lcm_eventlog_event_t ev;
    memset(&ev, 0, sizeof ev);
    ev.timestamp = utime_now();
    ev.channellen = (int32_t)strlen(ch);
    ev.channel = ch;
    ev.datalen = len;
    ev.data = bl->buf;
    if (lcm_eventlog_write_event(bl->log, &ev) != 0) {
        if (!bl->failed) {
            fprintf(stderr, "dat-batch: cannot write the log: %s\n", strerror(errno));
        }
        bl->failed = 1;
        return -1;
    }
    bl->events++;
    return 0;
}

int batch_log_open(batch_log_t *bl, const char *path, int32_t run, int n)
{
    memset(bl, 0, sizeof *bl);
    bl->run = run;
    snprintf(bl->prefix, sizeof bl->prefix, "DAT_%d_", (int)run);
    if (!path) {
        return 0;
    }
    /* TRUTH: 6 arrays of n x 3 doubles plus a small header; HELLO and EVENT
     * are far smaller (strings are ours and short) */
    bl->buflen = 6 * 3 * 8 * n + 4096;
    bl->buf = malloc((size_t)bl->buflen);
    if (!bl->buf) {
        fprintf(stderr, "dat-batch: out of memory for the log buffer\n");
        return -1;
    }
    unlink(path);
    bl->log = lcm_eventlog_create(path, "w");
    if (!bl->log) {
        fprintf(stderr, "dat-batch: cannot create %s: %s\n", path, strerror(errno));
        free(bl->buf);
        bl->buf = NULL;
        return -1;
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
    int len = dat_hello_t_encode(bl->buf, 0, bl->buflen, &h);
    return len < 0 ? -1 : write_msg(bl, "HELLO", len);
}

int batch_log_truth(batch_log_t *bl, const plant_t *pl, int final)
{
    if (!bl->log) {
        return 0;
    }
    /* the same rows as publish_truth() in plant_main.c */
    static double *rows[6][SCN_MAX_AGENTS];
    static double zero[SCN_MAX_AGENTS][SCN_MAX_DIM];
    const scenario_t *scn = pl->scn;
    for (int i = 0; i < scn->n; ++i) {
        plant_agent_t *a = &pl->agents[i];
        rows[0][i] = a->x;
        rows[1][i] = a->v;
        rows[2][i] = a->r;
        rows[3][i] = a->vr;
        rows[4][i] = final ? zero[i] : a->u;
        rows[5][i] = final ? zero[i] : a->w;
    }
    dat_truth_t m = {
        .run = bl->run, .step = pl->step, .t = pl->t, .n = scn->n, .dim = (int8_t)scn->p,
        .x = rows[0], .v = rows[1], .r = rows[2], .vr = rows[3], .u = rows[4], .w = rows[5],
    };
    int len = dat_truth_t_encode(bl->buf, 0, bl->buflen, &m);
    return len < 0 ? -1 : write_msg(bl, "TRUTH", len);
}

int batch_log_event(batch_log_t *bl, int64_t step, const char *kind, const char *reason)
{
    if (!bl->log) {
        return 0;
    }
    dat_event_t ev = {.run = bl->run, .step = step, .kind = (char *)kind, .reason = (char *)reason};
    int len = dat_event_t_encode(bl->buf, 0, bl->buflen, &ev);
    return len < 0 ? -1 : write_msg(bl, "EVENT", len);
}

int batch_log_sensor(batch_log_t *bl, int i, const dat_sensor_t *m)
{
    if (!bl->log) {
        return 0;
    }
    char name[32];
    snprintf(name, sizeof name, "SENSOR_%d", i);
    int len = dat_sensor_t_encode(bl->buf, 0, bl->buflen, m);
    return len < 0 ? -1 : write_msg(bl, name, len);
}

int batch_log_filter(batch_log_t *bl, int i, const dat_filter_t *m)
{
    if (!bl->log) {
        return 0;
    }
    char name[32];
    snprintf(name, sizeof name, "FILTER_%d", i);
    int len = dat_filter_t_encode(bl->buf, 0, bl->buflen, m);
    return len < 0 ? -1 : write_msg(bl, name, len);
}

int batch_log_command(batch_log_t *bl, int i, const dat_command_t *m)
{
    if (!bl->log) {
        return 0;
    }
    char name[32];
    snprintf(name, sizeof name, "COMMAND_%d", i);
    int len = dat_command_t_encode(bl->buf, 0, bl->buflen, m);
    return len < 0 ? -1 : write_msg(bl, name, len);
}

int batch_log_close(batch_log_t *bl)
{
    int rc = bl->failed ? -1 : 0;
    if (bl->log) {
        /* flush first: lcm_eventlog_destroy's fclose reports nothing */
        if (fflush(bl->log->f) != 0 || ferror(bl->log->f)) {
            fprintf(stderr, "dat-batch: cannot write the log: %s\n", strerror(errno));
            rc = -1;
        }
        lcm_eventlog_destroy(bl->log);
        bl->log = NULL;
    }
    free(bl->buf);
    bl->buf = NULL;
    return rc;
}
