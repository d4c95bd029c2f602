/*
 * gen_seeds - writes the generated part of the fuzz seed corpus: valid encoded
 * messages for every decoder harness, built with the lcm-gen encoders, and
 * framed link streams for fuzz_cm_link.
 *   gen_seeds OUTDIR      -> OUTDIR/<target>/<name>
 * The identities match the harnesses': run 7, agent 0 of 4 on a ring
 * (neighbours 1 and 3), p = 2.
 */
#include <errno.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <sys/stat.h>

#include "dat_command_t.h"
#include "dat_event_t.h"
#include "dat_filter_t.h"
#include "dat_frame.h"
#include "dat_hello_t.h"
#include "dat_lcm_guard.h"
#include "dat_sensor_t.h"

static const char *outdir;
static int failures;

static void put(const char *target, const char *name, const void *buf, size_t n)
{
    /* every valid encoding must pass the receivers' shape check (dat_lcm_guard.h) */
    const uint8_t *b = buf;
    int guard_ok = strcmp(target, "sensor") == 0  ? dat_lcm_sensor_ok(b, n, 8)
                 : strcmp(target, "hello") == 0 ? dat_lcm_hello_ok(b, n, 8)
                 : strcmp(target, "event") == 0 ? dat_lcm_event_ok(b, n)
                                                : 1;
    if (!guard_ok) {
        fprintf(stderr, "gen_seeds: %s/%s: a valid encoding fails dat_lcm_guard.h\n", target, name);
        failures++;
    }
    char path[1024];
    snprintf(path, sizeof path, "%s/%s", outdir, target);
    if (mkdir(path, 0777) != 0 && errno != EEXIST) {
        fprintf(stderr, "gen_seeds: %s: %s\n", path, strerror(errno));
        failures++;
        return;
    }
    snprintf(path, sizeof path, "%s/%s/%s", outdir, target, name);
    FILE *f = fopen(path, "wb");
    if (!f || fwrite(buf, 1, n, f) != n || fclose(f) != 0) {
        fprintf(stderr, "gen_seeds: %s: write failed\n", path);
        failures++;
    }
}

static uint8_t buf[4096];

static int sensor(int64_t step, int agent, int dim, int nn, const int32_t *nb, double scale)
{
    double rows[8][3];
    double *rp[8];
    for (int j = 0; j < nn; ++j) {
        for (int d = 0; d < 3; ++d) {
            rows[j][d] = d < dim ? scale * (j + 1) * (d + 1) * 0.1 : 0.0;
        }
        rp[j] = rows[j];
    }
    dat_sensor_t m;
    memset(&m, 0, sizeof m);
    m.run = 7;
    m.step = step;
    m.t = (double)step * 0.001;
    m.agent = agent;
    m.dim = (int8_t)dim;
    m.num_neighbors = (int8_t)nn;
    m.neighbor = (int32_t *)nb;
    m.rel_pos = rp;
    for (int d = 0; d < dim; ++d) {
        m.pos[d] = scale * (d + 1);
        m.vel[d] = -scale * (d + 1);
        m.r[d] = 0.5 * scale;
        m.vr[d] = 0.25 * scale;
        m.ar[d] = 0.125 * scale;
    }
    return dat_sensor_t_encode(buf, 0, sizeof buf, &m);
}

static int filter(int64_t step, int agent, int dim, double w0)
{
    dat_filter_t m;
    memset(&m, 0, sizeof m);
    m.run = 7;
    m.step = step;
    m.agent = agent;
    m.dim = (int8_t)dim;
    for (int d = 0; d < dim; ++d) {
        m.w[d] = w0 * (d + 1);
    }
    return dat_filter_t_encode(buf, 0, sizeof buf, &m);
}

/* dtp packets: 2-byte length, then LC02 magic, sequence number, channel, payload. */
static size_t packet(uint8_t *out, size_t pos, uint32_t seq, const char *channel, int n)
{
    size_t cl = strlen(channel) + 1, l = 8 + cl + (size_t)n;
    out[pos++] = (uint8_t)(l >> 8);
    out[pos++] = (uint8_t)l;
    const uint8_t hdr[8] = {'L', 'C', '0', '2', (uint8_t)(seq >> 24), (uint8_t)(seq >> 16), (uint8_t)(seq >> 8),
                            (uint8_t)seq};
    memcpy(out + pos, hdr, 8);
    memcpy(out + pos + 8, channel, cl);
    memcpy(out + pos + 8 + cl, buf, (size_t)n);
    return pos + l;
}

/* Appends one frame of the message just encoded into buf to stream. */
static size_t frame(uint8_t *stream, size_t pos, int n)
{
    memcpy(stream + pos + DAT_FRAME_HEADER, buf, (size_t)n);
    return pos + dat_frame_seal(stream + pos, (size_t)n);
}

int main(int argc, char **argv)
{
    if (argc != 2) {
        fprintf(stderr, "usage: gen_seeds OUTDIR\n");
        return 2;
    }
    outdir = argv[1];
    if (mkdir(outdir, 0777) != 0 && errno != EEXIST) {
        fprintf(stderr, "gen_seeds: %s: %s\n", outdir, strerror(errno));
        return 1;
    }
    const int32_t ring[2] = {1, 3};
    const int32_t many[8] = {1, 2, 3, 4, 5, 6, 7, 8};
    int n;
    char name[64];

    /* sensor: the harness identity, other shapes, a step from far away */
    n = sensor(0, 0, 2, 2, ring, 1.0);   put("sensor", "ident-step0", buf, (size_t)n);
    n = sensor(1, 0, 2, 2, ring, -2.0);  put("sensor", "ident-step1", buf, (size_t)n);
    n = sensor(5, 2, 3, 8, many, 3.0);   put("sensor", "p3-eight-neighbours", buf, (size_t)n);
    n = sensor(9, 1, 1, 1, ring, 0.5);   put("sensor", "p1-one-neighbour", buf, (size_t)n);
    n = sensor(3, 0, 2, 0, ring, 1.0);   put("sensor", "no-neighbours", buf, (size_t)n);

    /* filter: both neighbours, a non-neighbour */
    n = filter(0, 1, 2, 0.5);  put("filter", "nbr1", buf, (size_t)n);
    n = filter(4, 3, 2, -0.5); put("filter", "nbr3", buf, (size_t)n);
    n = filter(4, 2, 2, 1.0);  put("filter", "not-nbr", buf, (size_t)n);

    /* command: the harness's step 5 */
    for (int i = 0; i < 4; ++i) {
        dat_command_t c;
        memset(&c, 0, sizeof c);
        c.run = 7;
        c.step = 5;
        c.agent = i;
        c.dim = 2;
        c.u[0] = 0.1 * i;
        c.u[1] = -0.1 * i;
        c.w[0] = 0.2 * i;
        c.status = i == 3 ? 1 : 0;
        n = dat_command_t_encode(buf, 0, sizeof buf, &c);
        snprintf(name, sizeof name, "agent%d", i);
        put("command", name, buf, (size_t)n);
    }

    /* event: the three kinds */
    const char *kinds[3][2] = {{"start", ""}, {"end", ""}, {"abort", "agent 2 silent for 1.0 s"}};
    for (int q = 0; q < 3; ++q) {
        dat_event_t e;
        e.run = 7;
        e.step = 10 * q;
        e.kind = (char *)kinds[q][0];
        e.reason = (char *)kinds[q][1];
        n = dat_event_t_encode(buf, 0, sizeof buf, &e);
        put("event", kinds[q][0], buf, (size_t)n);
    }

    /* hello: every agent of the 4-ring */
    const int32_t nbrs[4][2] = {{1, 3}, {0, 2}, {1, 3}, {0, 2}};
    const char *ariths[4] = {"double", "float", "fixed", "double"};
    for (int i = 0; i < 4; ++i) {
        dat_hello_t h;
        h.run = 7;
        h.agent = i;
        h.pid = 1000 + i;
        h.algorithm = 1;
        h.dim = 2;
        h.num_neighbors = 2;
        h.neighbor = (int32_t *)nbrs[i];
        h.arith = (char *)ariths[i];
        n = dat_hello_t_encode(buf, 0, sizeof buf, &h);
        snprintf(name, sizeof name, "agent%d", i);
        put("hello", name, buf, (size_t)n);
    }

    /* cm_link: config byte, then framed sensor/filter traffic for steps 0..2,
     * for each configuration byte the harness distinguishes */
    static uint8_t stream[8192];
    const uint8_t sels[6] = {0x00, 0x01, 0x02, 0x04, 0x08, 0x13};
    for (int q = 0; q < 6; ++q) {
        int dim = 1 + (sels[q] >> 2) % 3;
        size_t pos = 0;
        stream[pos++] = sels[q];
        for (int64_t k = 0; k < 3; ++k) {
            n = filter(k, 1, dim, 0.1 * (double)(k + 1)); pos = frame(stream, pos, n);
            n = sensor(k, 0, dim, 2, ring, 1.0 + (double)k);  pos = frame(stream, pos, n);
            n = filter(k, 3, dim, -0.2);                  pos = frame(stream, pos, n);
        }
        snprintf(name, sizeof name, "steps0-2-sel%02x", sels[q]);
        put("cm_link", name, stream, pos);
        dat_event_t e = {.run = 7, .step = 3, .kind = (char *)(q & 1 ? "abort" : "end"), .reason = (char *)"x"};
        n = dat_event_t_encode(buf, 0, sizeof buf, &e);
        pos = frame(stream, pos, n);
        snprintf(name, sizeof name, "steps0-2-event-sel%02x", sels[q]);
        put("cm_link", name, stream, pos);
    }
    /* dtp: one packet per channel the agent or the plant reads, then all together */
    {
        static uint8_t all[16384];
        size_t apos = 0;
        uint32_t seq = 1;
        struct { const char *ch; int kind; } pk[6] = {{"DAT_7_SENSOR_0", 0}, {"DAT_7_FILTER_1", 1},
            {"DAT_7_EVENT", 2}, {"DAT_7_HELLO", 3}, {"DAT_7_COMMAND_2", 4}, {"DAT_8_SENSOR_0", 0}};
        for (int q = 0; q < 6; ++q) {
            if (pk[q].kind == 0) {
                n = sensor(0, 0, 2, 2, ring, 1.0);
            } else if (pk[q].kind == 1) {
                n = filter(0, 1, 2, 0.5);
            } else if (pk[q].kind == 2) {
                dat_event_t e = {.run = 7, .step = 3, .kind = (char *)"end", .reason = (char *)""};
                n = dat_event_t_encode(buf, 0, sizeof buf, &e);
            } else if (pk[q].kind == 3) {
                dat_hello_t h = {.run = 7, .agent = 1, .pid = 1, .algorithm = 1, .dim = 2, .num_neighbors = 2,
                                 .neighbor = (int32_t *)nbrs[1], .arith = (char *)"double"};
                n = dat_hello_t_encode(buf, 0, sizeof buf, &h);
            } else {
                dat_command_t c = {.run = 7, .step = 5, .agent = 2, .dim = 2};
                n = dat_command_t_encode(buf, 0, sizeof buf, &c);
            }
            uint8_t one[1024];
            size_t l1 = packet(one, 0, seq, pk[q].ch, n);
            snprintf(name, sizeof name, "pkt-%s", pk[q].ch);
            put("dtp", name, one, l1);
            apos = packet(all, apos, seq++, pk[q].ch, n);
        }
        put("dtp", "six-packets", all, apos);
    }

    /* cm_payload: config byte, split byte, sensor of step 0 (+ a filter of step 0) */
    for (int q = 0; q < 6; ++q) {
        int dim = 1 + (sels[q] >> 2) % 3;
        size_t pos = 0;
        stream[pos++] = sels[q];
        n = sensor(0, 0, dim, 2, ring, 1.0);
        stream[pos++] = (uint8_t)n;
        memcpy(stream + pos, buf, (size_t)n);
        pos += (size_t)n;
        snprintf(name, sizeof name, "sensor-sel%02x", sels[q]);
        put("cm_payload", name, stream, pos);
        n = filter(0, 1, dim, 0.25);
        memcpy(stream + pos, buf, (size_t)n);
        pos += (size_t)n;
        snprintf(name, sizeof name, "sensor-filter-sel%02x", sels[q]);
        put("cm_payload", name, stream, pos);
        dat_event_t e = {.run = 7, .step = 0, .kind = (char *)"end", .reason = (char *)""};
        n = dat_event_t_encode(buf, 0, sizeof buf, &e);
        stream[1] = 0;
        memcpy(stream + 2, buf, (size_t)n);
        snprintf(name, sizeof name, "event-sel%02x", sels[q]);
        put("cm_payload", name, stream, 2u + (size_t)n);
    }
    return failures ? 1 : 0;
}
