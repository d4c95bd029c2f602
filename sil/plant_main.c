/*
 * dat-plant - the SIL plant process: the agents' double-integrator physics,
 * their input signals and sensors, in deterministic lockstep with the agents.
 *
 * Step protocol (the plant's side; README "Step protocol"):
 *   join:   wait for HELLO from every agent (each agent has subscribed by then)
 *   step k: publish SENSOR_<i>(k) to every agent; wait for COMMAND_<i>(k) of
 *           every agent; publish TRUTH(k) every truth_every steps; integrate
 *           over [t_k, t_k+dt) with u_i(k) held; k <- k+1.
 *   end:    TRUTH(N) of the final state, summary.json, EVENT "end".
 * Lossless: a missing command after the retransmit period makes the plant
 * re-send that agent's SENSOR(k) (agents answer repeats idempotently).  An
 * agent silent for --agent-timeout is named and the run fails (exit 3).
 */
#include <errno.h>
#include <getopt.h>
#include <lcm/lcm.h>
#include <math.h>
#include <signal.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <sys/prctl.h>
#include <unistd.h>

#include "dat_command_t.h"
#include "dat_event_t.h"
#include "dat_hello_t.h"
#include "dat_sensor_t.h"
#include "dat_truth_t.h"
#include "plant.h"
#include "scenario.h"
#include "sil_util.h"

static scenario_t g_scn;
static plant_agent_t g_agents[SCN_MAX_AGENTS];
static volatile sig_atomic_t g_signal;

typedef struct {
    lcm_t *lcm;      /* control bus: SENSOR out, COMMAND in */
    lcm_t *bus;      /* run bus: HELLO in, TRUTH and EVENT out (what the run log must never lose) */
    int run;
    char prefix[96];
    plant_t pl;
    int joined[SCN_MAX_AGENTS];
    int num_joined;
    char arith[16];
    int have_cmd[SCN_MAX_AGENTS];
    int waiting[SCN_MAX_AGENTS];  /* said "waiting for neighbours" this step */
    int num_cmd;
    int saturations[SCN_MAX_AGENTS];
    int agent_rejected[SCN_MAX_AGENTS];
    long rejected;         /* commands/hellos the plant rejected */
    long retransmits;      /* SENSOR messages sent again */
    int agent_error;       /* agent id that reported a core error, or -1 */
    int agent_status;
} plant_ctx_t;

static void on_signal(int sig) { g_signal = sig; }

static void on_hello(const lcm_recv_buf_t *rbuf, const char *channel, void *user)
{
    (void)channel;
    plant_ctx_t *c = user;
    dat_hello_t h;
    if (dat_hello_t_decode(rbuf->data, 0, (int)rbuf->data_size, &h) < 0) {
        c->rejected++;
        return;
    }
    int ok = h.run == c->run && h.agent >= 0 && h.agent < g_scn.n && h.algorithm == g_scn.algorithm &&
             h.dim == g_scn.p && h.num_neighbors == g_scn.degree[h.agent];
    for (int j = 0; ok && j < h.num_neighbors; ++j) {
        ok = h.neighbor[j] == g_scn.neighbors[h.agent][j];
    }
    if (!ok) {
        c->rejected++;
    } else if (!c->joined[h.agent]) {
        c->joined[h.agent] = 1;
        c->num_joined++;
        snprintf(c->arith, sizeof c->arith, "%s", h.arith);
    }
    dat_hello_t_decode_cleanup(&h);
}

static void on_command(const lcm_recv_buf_t *rbuf, const char *channel, void *user)
{
    (void)channel;
    plant_ctx_t *c = user;
    dat_command_t m;
    int used = dat_command_t_decode(rbuf->data, 0, (int)rbuf->data_size, &m);
    if (used < 0 || used != (int)rbuf->data_size) {
        if (used >= 0) {
            dat_command_t_decode_cleanup(&m);
        }
        c->rejected++;
        return;
    }
    int i = m.agent;
    if (m.run != c->run || i < 0 || i >= g_scn.n || m.dim != g_scn.p) {
        c->rejected++;
        return;
    }
    if (m.step < c->pl.step) {
        return; /* an idempotent repeat of a finished step */
    }
    if (m.step > c->pl.step) {
        c->rejected++;
        return;
    }
    if (m.status == 1) {
        c->waiting[i] = 1; /* alive, waiting for its neighbours' FILTER */
        return;
    }
    if (m.status != 0) {
        c->agent_error = i;
        c->agent_status = m.status;
        return;
    }
    for (int d = 0; d < 3; ++d) {
        if (!isfinite(m.u[d]) || !isfinite(m.w[d])) {
            c->rejected++;
            return;
        }
    }
    if (c->have_cmd[i]) {
        return; /* duplicate */
    }
    for (int d = 0; d < SCN_MAX_DIM; ++d) {
        g_agents[i].u[d] = d < g_scn.p ? m.u[d] : 0;
        g_agents[i].w[d] = d < g_scn.p ? m.w[d] : 0;
    }
    c->saturations[i] = m.saturations;
    c->agent_rejected[i] = m.rejected;
    c->have_cmd[i] = 1;
    c->num_cmd++;
}

static void publish_event(plant_ctx_t *c, const char *kind, const char *reason)
{
    char ch[160];
    snprintf(ch, sizeof ch, "%sEVENT", c->prefix);
    dat_event_t ev = {.run = c->run, .step = c->pl.step, .kind = (char *)kind, .reason = (char *)reason};
    /* a few copies: the event is what lets agents stop at once */
    for (int k = 0; k < 3; ++k) {
        dat_event_t_publish(c->bus, ch, &ev);
    }
}

static void publish_sensor(plant_ctx_t *c, int i)
{
    static double rel[SCN_MAX_DEGREE][SCN_MAX_DIM];
    static double *rel_rows[SCN_MAX_DEGREE];
    dat_sensor_t m;
    memset(&m, 0, sizeof m);
    int32_t nb[SCN_MAX_DEGREE];
    plant_sensors(&c->pl, i, rel, m.pos, m.vel, m.r, m.vr, m.ar);
    for (int j = 0; j < g_scn.degree[i]; ++j) {
        nb[j] = g_scn.neighbors[i][j];
        rel_rows[j] = rel[j];
    }
    m.run = c->run;
    m.step = c->pl.step;
    m.t = c->pl.t;
    m.agent = i;
    m.dim = (int8_t)g_scn.p;
    m.num_neighbors = (int8_t)g_scn.degree[i];
    m.neighbor = nb;
    m.rel_pos = rel_rows;
    char ch[160];
    snprintf(ch, sizeof ch, "%sSENSOR_%d", c->prefix, i);
    dat_sensor_t_publish(c->lcm, ch, &m);
}

static void publish_truth(plant_ctx_t *c, int final)
{
    static double *rows[6][SCN_MAX_AGENTS];
    static double zero[SCN_MAX_AGENTS][SCN_MAX_DIM];
    for (int i = 0; i < g_scn.n; ++i) {
        rows[0][i] = g_agents[i].x;
        rows[1][i] = g_agents[i].v;
        rows[2][i] = g_agents[i].r;
        rows[3][i] = g_agents[i].vr;
        rows[4][i] = final ? zero[i] : g_agents[i].u;
        rows[5][i] = final ? zero[i] : g_agents[i].w;
    }
    dat_truth_t m = {
        .run = c->run, .step = c->pl.step, .t = c->pl.t, .n = g_scn.n, .dim = (int8_t)g_scn.p,
        .x = rows[0], .v = rows[1], .r = rows[2], .vr = rows[3], .u = rows[4], .w = rows[5],
    };
    char ch[160];
    snprintf(ch, sizeof ch, "%sTRUTH", c->prefix);
    dat_truth_t_publish(c->bus, ch, &m);
}

static void name_missing(char *buf, size_t len, const int *have, int n)
{
    size_t k = 0;
    int shown = 0;
    buf[0] = '\0';
    for (int i = 0; i < n && k + 16 < len; ++i) {
        if (!have[i]) {
            k += (size_t)snprintf(buf + k, len - k, "%s%d", shown ? ", " : "", i);
            if (++shown >= 20) {
                snprintf(buf + k, len - k, ", ...");
                break;
            }
        }
    }
}

static int write_summary(plant_ctx_t *c, const char *out_dir, double wall, const char *status)
{
    char path[1100];
    snprintf(path, sizeof path, "%s/summary.json", out_dir);
    char tmp[1110];
    snprintf(tmp, sizeof tmp, "%s.tmp", path);
    FILE *f = fopen(tmp, "w");
    if (!f) {
        fprintf(stderr, "plant: cannot write %s: %s\n", tmp, strerror(errno));
        return -1;
    }
    const plant_t *pl = &c->pl;
    int achieved = !pl->nonfinite && pl->max_pos_err <= g_scn.pos_tol && pl->max_vel_err <= g_scn.vel_tol &&
                   strcmp(status, "ok") == 0;
    long total_sat = 0, total_rej = c->rejected;
    for (int i = 0; i < g_scn.n; ++i) {
        total_sat += c->saturations[i];
        total_rej += c->agent_rejected[i];
    }
    double window = g_scn.error_window < g_scn.duration ? g_scn.error_window : g_scn.duration;
    fputs("{\n  \"scenario\": ", f);
    sil_json_string(f, g_scn.name);
    fputs(",\n  \"scenario_file\": ", f);
    sil_json_string(f, g_scn.path);
    fprintf(f, ",\n  \"status\": ");
    sil_json_string(f, status);
    fprintf(f, ",\n  \"mode\": \"lockstep\",\n  \"arith\": ");
    sil_json_string(f, c->arith);
    fprintf(f, ",\n  \"algorithm\": %d,\n  \"n\": %d,\n  \"p\": %d,\n  \"graph\": ", g_scn.algorithm, g_scn.n, g_scn.p);
    sil_json_string(f, g_scn.graph);
    fputs(",\n  \"dt\": ", f);
    sil_json_double(f, g_scn.dt);
    fputs(",\n  \"duration\": ", f);
    sil_json_double(f, g_scn.duration);
    fprintf(f, ",\n  \"steps\": %ld,\n  \"steps_done\": %ld,\n  \"wall_s\": ", g_scn.steps, pl->step);
    sil_json_double(f, wall);
    fputs(",\n  \"rtf\": ", f);
    sil_json_double(f, wall > 0 ? (double)pl->step * g_scn.dt / wall : 0);
    fputs(",\n  \"us_per_step\": ", f);
    sil_json_double(f, pl->step > 0 ? 1e6 * wall / (double)pl->step : 0);
    fputs(",\n  \"error_window_s\": ", f);
    sil_json_double(f, window);
    fputs(",\n  \"max_pos_err\": ", f);
    sil_json_double(f, pl->max_pos_err);
    fputs(",\n  \"max_vel_err\": ", f);
    sil_json_double(f, pl->max_vel_err);
    fputs(",\n  \"final_pos_err\": ", f);
    sil_json_double(f, pl->final_pos_err);
    fputs(",\n  \"final_vel_err\": ", f);
    sil_json_double(f, pl->final_vel_err);
    fputs(",\n  \"max_sum_drift\": ", f);
    sil_json_double(f, pl->max_sum_drift);
    fputs(",\n  \"pos_tol\": ", f);
    sil_json_double(f, g_scn.pos_tol);
    fputs(",\n  \"vel_tol\": ", f);
    sil_json_double(f, g_scn.vel_tol);
    fprintf(f, ",\n  \"dat_achieved\": %s,\n", achieved ? "true" : "false");
    fprintf(f, "  \"dat_criterion\": \"run completed, all states finite, max_pos_err <= pos_tol and max_vel_err <= vel_tol over the final error window\",\n");
    fprintf(f, "  \"saturations\": %ld,\n  \"saturations_per_agent\": [", total_sat);
    for (int i = 0; i < g_scn.n; ++i) {
        fprintf(f, "%s%d", i ? ", " : "", c->saturations[i]);
    }
    fprintf(f, "],\n  \"rejected\": %ld,\n  \"rejected_by_plant\": %ld,\n  \"rejected_per_agent\": [", total_rej, c->rejected);
    for (int i = 0; i < g_scn.n; ++i) {
        fprintf(f, "%s%d", i ? ", " : "", c->agent_rejected[i]);
    }
    fprintf(f, "],\n  \"retransmits\": %ld\n}\n", c->retransmits);
    if (fclose(f) != 0 || rename(tmp, path) != 0) {
        fprintf(stderr, "plant: cannot write %s: %s\n", path, strerror(errno));
        return -1;
    }
    return 0;
}

static void progress(const plant_ctx_t *c, double t0, double now, int tty, int final)
{
    double sim = c->pl.t, total = g_scn.duration, wall = now - t0;
    double rtf = wall > 0 ? sim / wall : 0;
    if (tty) {
        int width = 30, fill = (int)(width * sim / total + 0.5);
        fprintf(stderr, "\r[%.*s%*s] t = %6.2f / %.2f s  rtf %.2f", fill,
                "##############################", width - fill, "", sim, total, rtf);
        if (final) {
            fputc('\n', stderr);
        }
    } else {
        fprintf(stderr, "progress: t = %.2f / %.2f s, rtf %.2f\n", sim, total, rtf);
    }
}

int main(int argc, char **argv)
{
    static plant_ctx_t c;
    memset(&c, 0, sizeof c);
    c.agent_error = -1;
    const char *url = "udpm://239.255.76.67:7667?ttl=0", *prefix = "DAT_", *out_dir = NULL;
    const char *control_url = "udpm://239.255.76.67:7668?ttl=0";
    double join_timeout = -1, agent_timeout = 1.0, retransmit = 0.01, progress_period = 0;
    int run = -1;
    static const struct option opts[] = {
        {"run", 1, 0, 'r'}, {"prefix", 1, 0, 'P'}, {"url", 1, 0, 'u'}, {"out", 1, 0, 'o'},
        {"join-timeout", 1, 0, 'J'}, {"agent-timeout", 1, 0, 'T'}, {"retransmit-ms", 1, 0, 'R'},
        {"progress", 1, 0, 'p'}, {"control-url", 1, 0, 'C'}, {0, 0, 0, 0},
    };
    int opt;
    while ((opt = getopt_long(argc, argv, "", opts, NULL)) != -1) {
        switch (opt) {
        case 'r': run = atoi(optarg); break;
        case 'P': prefix = optarg; break;
        case 'u': url = optarg; break;
        case 'C': control_url = optarg; break;
        case 'o': out_dir = optarg; break;
        case 'J': join_timeout = strtod(optarg, NULL); break;
        case 'T': agent_timeout = strtod(optarg, NULL); break;
        case 'R': retransmit = strtod(optarg, NULL) / 1000.0; break;
        case 'p': progress_period = strtod(optarg, NULL); break;
        default:
            fprintf(stderr, "usage: dat-plant SCENARIO --run RUN --out DIR [--prefix P] [--url URL]\n"
                            "       [--control-url URL] [--join-timeout S] [--agent-timeout S] [--retransmit-ms MS] [--progress S]\n");
            return 2;
        }
    }
    if (optind + 1 != argc || run < 0 || !out_dir) {
        fprintf(stderr, "usage: dat-plant SCENARIO --run RUN --out DIR [options]\n");
        return 2;
    }
    char err[SCN_ERR_LEN];
    if (scenario_load(argv[optind], &g_scn, err, sizeof err) != 0) {
        fprintf(stderr, "%s\n", err);
        return 2;
    }
    if (join_timeout < 0) {
        join_timeout = 10.0 + 0.05 * g_scn.n;
    }
    prctl(PR_SET_PDEATHSIG, SIGTERM);
    signal(SIGTERM, on_signal);
    signal(SIGINT, on_signal);
    c.run = run;
    snprintf(c.prefix, sizeof c.prefix, "%s", prefix);
    snprintf(c.arith, sizeof c.arith, "unknown");
    plant_init(&c.pl, &g_scn, g_agents);

    c.lcm = lcm_create(control_url);
    c.bus = lcm_create(url);
    if (!c.lcm || !c.bus) {
        fprintf(stderr, "plant: cannot create LCM on %s\n", c.lcm ? url : control_url);
        return 1;
    }
    char ch[160];
    snprintf(ch, sizeof ch, "%sHELLO", prefix);
    lcm_subscription_t *s = lcm_subscribe(c.bus, ch, on_hello, &c);
    lcm_subscription_set_queue_capacity(s, 10000);
    for (int i = 0; i < g_scn.n; ++i) {
        snprintf(ch, sizeof ch, "%sCOMMAND_%d", prefix, i);
        s = lcm_subscribe(c.lcm, ch, on_command, &c);
        lcm_subscription_set_queue_capacity(s, 1000);
    }

    /* join handshake: every agent has said hello, i.e. has subscribed */
    double tj = sil_now();
    while (c.num_joined < g_scn.n && !g_signal) {
        lcm_handle_timeout(c.bus, 50);
        if (sil_now() - tj > join_timeout) {
            char miss[256];
            name_missing(miss, sizeof miss, c.joined, g_scn.n);
            fprintf(stderr, "plant: agent(s) %s did not join within %.1f s\n", miss, join_timeout);
            publish_event(&c, "abort", "join timeout");
            lcm_destroy(c.lcm);
            lcm_destroy(c.bus);
            return 3;
        }
    }
    publish_event(&c, "start", "");
    int tty = isatty(2);
    double t0 = sil_now(), last_progress = t0;
    const char *status = "ok";
    int rc = 0;
    for (;;) {
        plant_measure(&c.pl);
        if (c.pl.step >= g_scn.steps) {
            publish_truth(&c, 1);
            break;
        }
        if (g_signal) {
            status = "interrupted";
            rc = 130;
            break;
        }
        memset(c.have_cmd, 0, sizeof(int) * (size_t)g_scn.n);
        memset(c.waiting, 0, sizeof(int) * (size_t)g_scn.n);
        c.num_cmd = 0;
        for (int i = 0; i < g_scn.n; ++i) {
            publish_sensor(&c, i);
        }
        double ts = sil_now(), last_tx = ts;
        while (c.num_cmd < g_scn.n && c.agent_error < 0 && !g_signal) {
            int r = lcm_handle_timeout(c.lcm, (int)(retransmit * 1000 + 0.5));
            if (r < 0) {
                fprintf(stderr, "plant: LCM receive error\n");
                status = "lcm error";
                rc = 1;
                break;
            }
            double t = sil_now();
            if (c.num_cmd < g_scn.n && t - last_tx >= retransmit) {
                for (int i = 0; i < g_scn.n; ++i) {
                    if (!c.have_cmd[i]) {
                        publish_sensor(&c, i);
                        c.retransmits++;
                    }
                }
                last_tx = t;
            }
            if (c.num_cmd < g_scn.n && t - ts > agent_timeout) {
                /* name the silent ones: neither a command nor a "waiting" reply */
                static int heard[SCN_MAX_AGENTS];
                for (int i = 0; i < g_scn.n; ++i) {
                    heard[i] = c.have_cmd[i] || c.waiting[i];
                }
                char miss[256], wait[256];
                name_missing(miss, sizeof miss, heard, g_scn.n);
                for (int i = 0; i < g_scn.n; ++i) {
                    heard[i] = !c.waiting[i];
                }
                name_missing(wait, sizeof wait, heard, g_scn.n);
                if (miss[0]) {
                    fprintf(stderr, "plant: step %ld (t = %.3f s): no command from agent(s) %s within %.1f s%s%s%s\n",
                            c.pl.step, c.pl.t, miss, agent_timeout, wait[0] ? " (agent(s) " : "", wait,
                            wait[0] ? " are alive, waiting for neighbours)" : "");
                } else {
                    fprintf(stderr, "plant: step %ld (t = %.3f s): agent(s) %s still wait for neighbours after %.1f s\n",
                            c.pl.step, c.pl.t, wait, agent_timeout);
                }
                status = "agent silent";
                rc = 3;
                break;
            }
        }
        if (rc) {
            break;
        }
        if (g_signal) {
            status = "interrupted";
            rc = 130;
            break;
        }
        if (c.agent_error >= 0) {
            fprintf(stderr, "plant: step %ld: agent %d reported core error %d\n", c.pl.step, c.agent_error,
                    c.agent_status);
            status = "agent error";
            rc = 3;
            break;
        }
        if (c.pl.step % g_scn.truth_every == 0) {
            publish_truth(&c, 0);
        }
        plant_advance(&c.pl);
        if (progress_period > 0) {
            double t = sil_now();
            if (t - last_progress >= progress_period) {
                progress(&c, t0, t, tty, 0);
                last_progress = t;
            }
        }
    }
    double wall = sil_now() - t0;
    if (progress_period > 0 && rc == 0) {
        progress(&c, t0, sil_now(), tty, 1);
    }
    publish_event(&c, rc ? "abort" : "end", status);
    if (write_summary(&c, out_dir, wall, status) != 0 && rc == 0) {
        rc = 1;
    }
    lcm_destroy(c.lcm);
    lcm_destroy(c.bus);
    return rc;
}
