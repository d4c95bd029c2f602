/*
 * dat-sil - the SIL launcher: validates a scenario, then starts lcm-logger,
 * n firmware processes (dat-agent) and the plant (dat-plant), watches them
 * and stops them all.
 *
 *   dat-sil SCENARIO --out DIR [--bin-dir DIR] [--url URL] [--agent-timeout S]
 *           [--progress S] [--logger PATH]
 *
 * Exit codes: 0 the run completed (whether or not DAT was achieved: see
 * summary.json); 2 bad scenario or usage (nothing was started); 1 a process
 * failed or died (it is named); 130 interrupted (Ctrl-C / SIGTERM).
 * Every child is killed before the launcher exits, and each child also dies
 * with the launcher (PR_SET_PDEATHSIG), so no process is left behind.  The
 * logger is always stopped with SIGINT, so log.lcm is closed cleanly and
 * reads to its end.
 */
#include <errno.h>
#include <fcntl.h>
#include <getopt.h>
#include <lcm/lcm.h>
#include <signal.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <sys/prctl.h>
#include <sys/stat.h>
#include <sys/wait.h>
#include <time.h>
#include <unistd.h>

#include <lcm/eventlog.h>

#include "dat_event_t.h"
#include "scenario.h"
#include "sil_util.h"

#define MAX_CHILDREN (SCN_MAX_AGENTS + 2)

typedef enum { KIND_LOGGER, KIND_PLANT, KIND_AGENT } child_kind_t;

typedef struct {
    pid_t pid;
    child_kind_t kind;
    int agent;
    int alive;
    int status;
} child_t;

static scenario_t g_scn;
static child_t g_child[MAX_CHILDREN];
static int g_nchild;
static volatile sig_atomic_t g_signal;

static void on_signal(int sig) { g_signal = sig; }

static const char *child_name(const child_t *c, char *buf, size_t len)
{
    if (c->kind == KIND_AGENT) {
        snprintf(buf, len, "agent %d (pid %d)", c->agent, (int)c->pid);
    } else {
        snprintf(buf, len, "%s (pid %d)", c->kind == KIND_PLANT ? "plant" : c->agent ? "lcm-logger (control bus)" : "lcm-logger (run bus)", (int)c->pid);
    }
    return buf;
}

static void describe_status(int status, char *buf, size_t len)
{
    if (WIFEXITED(status)) {
        snprintf(buf, len, "exited with code %d", WEXITSTATUS(status));
    } else if (WIFSIGNALED(status)) {
        snprintf(buf, len, "was killed by signal %d (%s)", WTERMSIG(status), strsignal(WTERMSIG(status)));
    } else {
        snprintf(buf, len, "stopped (status %d)", status);
    }
}

static pid_t spawn(char *const argv[], child_kind_t kind, int agent, const char *log_path)
{
    pid_t pid = fork();
    if (pid < 0) {
        return -1;
    }
    if (pid == 0) {
        prctl(PR_SET_PDEATHSIG, SIGKILL);
        if (getppid() == 1) {
            _exit(127);
        }
        /* own process group: Ctrl-C reaches the launcher only, which stops the
         * children in order (agents and plant first, the logger last) */
        setpgid(0, 0);
        signal(SIGINT, SIG_DFL);
        signal(SIGTERM, SIG_DFL);
        if (log_path) {
            int fd = open(log_path, O_WRONLY | O_CREAT | O_APPEND, 0644);
            if (fd >= 0) {
                dup2(fd, 1);
                close(fd);
            }
        }
        execv(argv[0], argv);
        fprintf(stderr, "dat-sil: cannot run %s: %s\n", argv[0], strerror(errno));
        _exit(127);
    }
    g_child[g_nchild].pid = pid;
    g_child[g_nchild].kind = kind;
    g_child[g_nchild].agent = agent;
    g_child[g_nchild].alive = 1;
    g_nchild++;
    return pid;
}

/* Reaps exited children; returns the index of one that exited, or -1. */
static int reap(void)
{
    int st;
    pid_t pid = waitpid(-1, &st, WNOHANG);
    if (pid <= 0) {
        return -1;
    }
    for (int k = 0; k < g_nchild; ++k) {
        if (g_child[k].pid == pid) {
            g_child[k].alive = 0;
            g_child[k].status = st;
            return k;
        }
    }
    return -1;
}

static int alive_count(int include_logger)
{
    int n = 0;
    for (int k = 0; k < g_nchild; ++k) {
        n += g_child[k].alive && (include_logger || g_child[k].kind != KIND_LOGGER);
    }
    return n;
}

static void sleep_ms(int ms)
{
    struct timespec ts = {ms / 1000, (long)(ms % 1000) * 1000000L};
    nanosleep(&ts, NULL);
}

/* Stops plant and agents: SIGTERM, then SIGKILL after `grace` s. */
static void stop_workers(double grace)
{
    for (int k = 0; k < g_nchild; ++k) {
        if (g_child[k].alive && g_child[k].kind != KIND_LOGGER) {
            kill(g_child[k].pid, SIGTERM);
        }
    }
    double t0 = sil_now();
    while (alive_count(0) > 0 && sil_now() - t0 < grace) {
        if (reap() < 0) {
            sleep_ms(5);
        }
    }
    for (int k = 0; k < g_nchild; ++k) {
        if (g_child[k].alive && g_child[k].kind != KIND_LOGGER) {
            kill(g_child[k].pid, SIGKILL);
        }
    }
    while (alive_count(0) > 0) {
        if (reap() < 0) {
            sleep_ms(2);
        }
    }
}

/* Does the tail of the log contain `token`? */
static int log_has(const char *log_path, const char *token)
{
    FILE *f = fopen(log_path, "rb");
    if (!f) {
        return 0;
    }
    static char buf[1 << 16];
    fseek(f, 0, SEEK_END);
    long size = ftell(f);
    long from = size > (long)sizeof buf ? size - (long)sizeof buf : 0;
    fseek(f, from, SEEK_SET);
    size_t len = fread(buf, 1, sizeof buf, f);
    fclose(f);
    size_t tl = strlen(token);
    for (size_t k = 0; k + tl <= len; ++k) {
        if (memcmp(buf + k, token, tl) == 0) {
            return 1;
        }
    }
    return 0;
}

/* Publishes probe events until the logger has written one to the log: then
 * everything published before it has been logged too. */
static int logger_sync(lcm_t *lcm, const char *prefix, int run, const char *log_path, double timeout)
{
    static int seq;
    char token[64], ch[160];
    snprintf(token, sizeof token, "logger-probe-%d-%d", run, ++seq);
    snprintf(ch, sizeof ch, "%sEVENT", prefix);
    dat_event_t ev = {.run = run, .step = -1, .kind = (char *)"probe", .reason = token};
    double t0 = sil_now(), last = 0;
    while (sil_now() - t0 < timeout) {
        if (sil_now() - last > 0.05) {
            dat_event_t_publish(lcm, ch, &ev);
            last = sil_now();
        }
        sleep_ms(10);
        if (log_has(log_path, token)) {
            return 0;
        }
        int k = reap();
        if (k >= 0 && g_child[k].kind == KIND_LOGGER) {
            return -1;
        }
    }
    return -1;
}

static void stop_logger(void)
{
    for (int k = 0; k < g_nchild; ++k) {
        if (g_child[k].alive && g_child[k].kind == KIND_LOGGER) {
            kill(g_child[k].pid, SIGINT);
            double t0 = sil_now();
            while (g_child[k].alive && sil_now() - t0 < 3.0) {
                if (reap() < 0) {
                    sleep_ms(5);
                }
            }
            if (g_child[k].alive) {
                kill(g_child[k].pid, SIGKILL);
                while (g_child[k].alive) {
                    if (reap() < 0) {
                        sleep_ms(2);
                    }
                }
            }
        }
    }
}

/* Merges two lcm-logger logs by receive time (stable: the run bus first on
 * ties) into one, then removes the parts.  Event numbers are renumbered. */
static int merge_logs(const char *a_path, const char *b_path, const char *out_path)
{
    lcm_eventlog_t *in[2] = {lcm_eventlog_create(a_path, "r"), lcm_eventlog_create(b_path, "r")};
    lcm_eventlog_t *out = lcm_eventlog_create(out_path, "w");
    int rc = (in[0] && in[1] && out) ? 0 : -1;
    lcm_eventlog_event_t *ev[2] = {NULL, NULL};
    for (int k = 0; k < 2 && rc == 0; ++k) {
        ev[k] = lcm_eventlog_read_next_event(in[k]);
    }
    while (rc == 0 && (ev[0] || ev[1])) {
        int k = !ev[0] ? 1 : !ev[1] ? 0 : (ev[1]->timestamp < ev[0]->timestamp);
        if (lcm_eventlog_write_event(out, ev[k]) != 0) {
            rc = -1;
        }
        lcm_eventlog_free_event(ev[k]);
        ev[k] = lcm_eventlog_read_next_event(in[k]);
    }
    for (int k = 0; k < 2; ++k) {
        if (ev[k]) {
            lcm_eventlog_free_event(ev[k]);
        }
        if (in[k]) {
            lcm_eventlog_destroy(in[k]);
        }
    }
    if (out) {
        lcm_eventlog_destroy(out);
    }
    if (rc == 0) {
        unlink(a_path);
        unlink(b_path);
    }
    return rc;
}

static void fmt_list(char *buf, size_t len, const int *v, int n)
{
    size_t k = 0;
    buf[0] = '\0';
    for (int j = 0; j < n && k < len; ++j) {
        k += (size_t)snprintf(buf + k, len - k, "%s%d", j ? "," : "", v[j]);
    }
}

static void usage(void)
{
    fprintf(stderr, "usage: dat-sil SCENARIO --out DIR [--bin-dir DIR] [--url URL] [--agent-timeout S]\n"
                    "               [--progress S] [--logger PATH]\n");
}

int main(int argc, char **argv)
{
    const char *out_dir = NULL, *bin_dir = NULL, *url = "udpm://239.255.76.67:7667?ttl=0";
    const char *control_url = "udpm://239.255.76.67:7668?ttl=0";
    const char *logger = "/usr/bin/lcm-logger";
    double agent_timeout = 1.0, progress = 1.0;
    static const struct option opts[] = {
        {"out", 1, 0, 'o'}, {"bin-dir", 1, 0, 'b'}, {"url", 1, 0, 'u'}, {"agent-timeout", 1, 0, 'T'},
        {"progress", 1, 0, 'p'}, {"logger", 1, 0, 'L'}, {"control-url", 1, 0, 'C'}, {"help", 0, 0, 'h'},
        {0, 0, 0, 0},
    };
    int opt;
    while ((opt = getopt_long(argc, argv, "", opts, NULL)) != -1) {
        switch (opt) {
        case 'o': out_dir = optarg; break;
        case 'b': bin_dir = optarg; break;
        case 'u': url = optarg; break;
        case 'C': control_url = optarg; break;
        case 'T': agent_timeout = strtod(optarg, NULL); break;
        case 'p': progress = strtod(optarg, NULL); break;
        case 'L': logger = optarg; break;
        case 'h': usage(); return 0;
        default: usage(); return 2;
        }
    }
    if (optind + 1 != argc || !out_dir) {
        usage();
        return 2;
    }
    const char *scn_path = argv[optind];
    char err[SCN_ERR_LEN];
    if (scenario_load(scn_path, &g_scn, err, sizeof err) != 0) {
        fprintf(stderr, "%s\n", err);
        return 2;
    }
    char bindir_buf[1024];
    if (!bin_dir) {
        /* default: the directory of this executable */
        ssize_t l = readlink("/proc/self/exe", bindir_buf, sizeof bindir_buf - 1);
        if (l <= 0) {
            fprintf(stderr, "dat-sil: cannot locate myself; give --bin-dir\n");
            return 2;
        }
        bindir_buf[l] = '\0';
        char *slash = strrchr(bindir_buf, '/');
        if (slash) {
            *slash = '\0';
        }
        bin_dir = bindir_buf;
    }
    char agent_bin[1100], plant_bin[1100];
    snprintf(agent_bin, sizeof agent_bin, "%s/dat-agent", bin_dir);
    snprintf(plant_bin, sizeof plant_bin, "%s/dat-plant", bin_dir);
    if (access(agent_bin, X_OK) || access(plant_bin, X_OK) || access(logger, X_OK)) {
        fprintf(stderr, "dat-sil: missing executable: %s\n",
                access(agent_bin, X_OK) ? agent_bin : access(plant_bin, X_OK) ? plant_bin : logger);
        return 2;
    }
    if (sil_mkdirs(out_dir) != 0) {
        fprintf(stderr, "dat-sil: cannot create %s: %s\n", out_dir, strerror(errno));
        return 2;
    }
    char log_path[1100], summary_path[1100], part_path[2][1100];
    snprintf(log_path, sizeof log_path, "%s/log.lcm", out_dir);
    snprintf(part_path[0], sizeof part_path[0], "%s/.log-bus.lcm", out_dir);
    snprintf(part_path[1], sizeof part_path[1], "%s/.log-control.lcm", out_dir);
    unlink(part_path[0]);
    unlink(part_path[1]);
    snprintf(summary_path, sizeof summary_path, "%s/summary.json", out_dir);
    unlink(log_path);
    unlink(summary_path);

    int run = (int)(getpid() & 0x7fffffff);
    char prefix[64], chan_re[80], run_s[16];
    snprintf(prefix, sizeof prefix, "DAT_%d_", run);
    snprintf(chan_re, sizeof chan_re, "DAT_%d_.*", run);
    snprintf(run_s, sizeof run_s, "%d", run);

    struct sigaction sa;
    memset(&sa, 0, sizeof sa);
    sa.sa_handler = on_signal;
    sigaction(SIGINT, &sa, NULL);
    sigaction(SIGTERM, &sa, NULL);
    sigaction(SIGHUP, &sa, NULL);

    lcm_t *lcm_part[2] = {lcm_create(url), lcm_create(control_url)};
    if (!lcm_part[0] || !lcm_part[1]) {
        fprintf(stderr, "dat-sil: cannot create LCM on %s\n", lcm_part[0] ? control_url : url);
        return 1;
    }
    fprintf(stderr, "dat-sil: %s: algorithm %d, n = %d, p = %d, %s graph, dt = %g s, %ld steps; run %d\n",
            g_scn.name, g_scn.algorithm, g_scn.n, g_scn.p, g_scn.graph, g_scn.dt, g_scn.steps, run);

    /* 1. the loggers, one per bus, and proof that each is receiving.  The run
     * bus (HELLO, TRUTH, EVENT) is low-rate, so its lcm-logger never falls
     * behind; the control bus carries the per-step SENSOR/FILTER/COMMAND
     * traffic.  After the run both logs are merged by time into log.lcm. */
    char lurl[2][600], lchan[120];
    snprintf(lurl[0], sizeof lurl[0], "--lcm-url=%s", url);
    snprintf(lurl[1], sizeof lurl[1], "--lcm-url=%s", control_url);
    snprintf(lchan, sizeof lchan, "--channel=%s", chan_re);
    for (int b = 0; b < 2; ++b) {
        char *largv[] = {(char *)logger, (char *)"--quiet", (char *)"--force", (char *)"--flush-interval=10",
                         lchan, lurl[b], part_path[b], NULL};
        if (spawn(largv, KIND_LOGGER, b, NULL) < 0 ||
            logger_sync(lcm_part[b], prefix, run, part_path[b], 5.0) != 0) {
            fprintf(stderr, "dat-sil: lcm-logger did not start logging %s within 5 s\n", lurl[b] + 10);
            stop_logger();
            lcm_destroy(lcm_part[0]);
            lcm_destroy(lcm_part[1]);
            return 1;
        }
    }

    /* 2. the agents, 3. the plant */
    char a_id[16], a_n[16], a_alg[8], a_p[8], a_nb[128], a_alpha[40], a_beta[40], a_gamma[40],
        a_kappa[40], a_dt[40], a_eps[40], a_ups[128];
    snprintf(a_n, sizeof a_n, "%d", g_scn.n);
    snprintf(a_alg, sizeof a_alg, "%d", g_scn.algorithm);
    snprintf(a_p, sizeof a_p, "%d", g_scn.p);
    snprintf(a_alpha, sizeof a_alpha, "%.17g", g_scn.alpha);
    snprintf(a_beta, sizeof a_beta, "%.17g", g_scn.beta);
    snprintf(a_gamma, sizeof a_gamma, "%.17g", g_scn.gamma);
    snprintf(a_kappa, sizeof a_kappa, "%.17g", g_scn.algorithm == 2 ? g_scn.kappa : 0.0);
    snprintf(a_dt, sizeof a_dt, "%.17g", g_scn.dt);
    snprintf(a_eps, sizeof a_eps, "%.17g", g_scn.boundary_eps);
    int failed = 0;
    for (int i = 0; i < g_scn.n && !failed; ++i) {
        double x0[3], v0[3], r0[3], vr0[3], ups0[3];
        scenario_initial(&g_scn, i, x0, v0, r0, vr0, ups0);
        snprintf(a_id, sizeof a_id, "%d", i);
        fmt_list(a_nb, sizeof a_nb, g_scn.neighbors[i], g_scn.degree[i]);
        snprintf(a_ups, sizeof a_ups, "%.17g,%.17g,%.17g", ups0[0], ups0[1], ups0[2]);
        char *aargv[] = {agent_bin, (char *)"--id", a_id, (char *)"--n", a_n, (char *)"--algorithm", a_alg,
                         (char *)"--p", a_p, (char *)"--neighbors", a_nb, (char *)"--alpha", a_alpha,
                         (char *)"--beta", a_beta, (char *)"--gamma", a_gamma, (char *)"--kappa", a_kappa,
                         (char *)"--dt", a_dt, (char *)"--eps", a_eps, (char *)"--upsilon0", a_ups,
                         (char *)"--run", run_s, (char *)"--prefix", prefix, (char *)"--url", (char *)url,
                         (char *)"--control-url", (char *)control_url, NULL};
        if (spawn(aargv, KIND_AGENT, i, NULL) < 0) {
            fprintf(stderr, "dat-sil: cannot start agent %d: %s\n", i, strerror(errno));
            failed = 1;
        }
    }
    char a_timeout[32], a_progress[32];
    snprintf(a_timeout, sizeof a_timeout, "%g", agent_timeout);
    snprintf(a_progress, sizeof a_progress, "%g", progress);
    char *pargv[] = {plant_bin, (char *)scn_path, (char *)"--run", run_s, (char *)"--prefix", prefix,
                     (char *)"--url", (char *)url, (char *)"--control-url", (char *)control_url,
                     (char *)"--out", (char *)out_dir,
                     (char *)"--agent-timeout", a_timeout, (char *)"--progress", a_progress, NULL};
    if (!failed && spawn(pargv, KIND_PLANT, -1, NULL) < 0) {
        fprintf(stderr, "dat-sil: cannot start the plant: %s\n", strerror(errno));
        failed = 1;
    }

    /* 4. watch: the first unexpected exit fails the run, naming the process */
    int rc = failed ? 1 : 0, plant_done = 0;
    double plant_end = 0;
    while (!failed) {
        if (g_signal) {
            fprintf(stderr, "\ndat-sil: %s: stopping all processes\n", strsignal(g_signal));
            rc = 130;
            break;
        }
        int k = reap();
        if (k < 0) {
            if (plant_done && alive_count(0) == 0) {
                break;
            }
            if (plant_done && sil_now() - plant_end > 2.0) {
                fprintf(stderr, "dat-sil: %d agent(s) did not stop within 2 s of the end; killing them\n",
                        alive_count(0));
                break;
            }
            sleep_ms(5);
            continue;
        }
        child_t *c = &g_child[k];
        char name[64], how[96];
        child_name(c, name, sizeof name);
        describe_status(c->status, how, sizeof how);
        if (c->kind == KIND_PLANT) {
            if (WIFEXITED(c->status) && WEXITSTATUS(c->status) == 0) {
                plant_done = 1;
                plant_end = sil_now();
                continue;
            }
            fprintf(stderr, "dat-sil: FAILED: the plant %s\n", how);
            rc = 1;
            break;
        }
        if (c->kind == KIND_AGENT && WIFEXITED(c->status) && WEXITSTATUS(c->status) == 0) {
            /* an agent exits 0 only on the plant's EVENT end/abort; the plant's
             * own exit status (reaped next) decides whether the run failed */
            continue;
        }
        fprintf(stderr, "dat-sil: FAILED: %s %s%s\n", name, how,
                c->kind == KIND_AGENT ? (plant_done ? " after the end" : " during the run") : "");
        rc = 1;
        break;
    }
    stop_workers(rc == 0 ? 0.5 : 1.0);
    for (int b = 0; b < 2; ++b) {
        if (logger_sync(lcm_part[b], prefix, run, part_path[b], 2.0) != 0 && rc == 0) {
            fprintf(stderr, "dat-sil: FAILED: lcm-logger on %s stopped logging\n", lurl[b] + 10);
            rc = 1;
        }
    }
    stop_logger();
    lcm_destroy(lcm_part[0]);
    lcm_destroy(lcm_part[1]);
    if (merge_logs(part_path[0], part_path[1], log_path) != 0) {
        fprintf(stderr, "dat-sil: FAILED: cannot merge the bus logs into %s\n", log_path);
        rc = 1;
    }
    if (rc == 0 && access(summary_path, R_OK) != 0) {
        fprintf(stderr, "dat-sil: FAILED: the plant wrote no %s\n", summary_path);
        rc = 1;
    }
    if (rc != 0) {
        fprintf(stderr, "dat-sil: outputs so far in %s (log.lcm is closed and readable)\n", out_dir);
    }
    return rc;
}
