/*
 * dat-sil - the SIL launcher: validates a scenario, then starts the logger (dat-logger by default),
 * n firmware processes (dat-agent) and the plant (dat-plant), watches them
 * and stops them all.
 *
 *   dat-sil SCENARIO --out DIR [--bin-dir DIR] [--url URL] [--agent-timeout S (1, n/33 if larger)]
 *           [--logger-timeout S (5; 0: no watch)]
 *           [--progress S] [--logger PATH] [--port-base PORT] [--log-control]
 *           [--realtime [--rt-priority P]] [--retransmit-ms MS] [--faults SPEC]
 *           (--realtime runs agents and plant under SCHED_FIFO 10 when permitted;
 *           --rt-priority P chooses P, 0 normal priority)
 *           [--kill-agent I@K] [--restart-agent I@K]
 *           [--multi-host] (needed for a --url with ttl > 0: the multicast then leaves this host)
 *
 * Transport (docs/transport.md): every process has an inbox port on
 * 239.255.76.67 (ttl 0) in a block of n+2 ports chosen per run (--port-base,
 * default: a free block derived from the run id; a given one is reserved the
 * same way, and refused if in use), so two runs on one host do not hear
 * each other.  The run bus (--url: HELLO, TRUTH, EVENT) is always logged; the per-step control traffic only with --log-control (every sender
 * then also sends a copy to a tap port that a second logger records).  The
 * logger is dat-logger (lcm-logger with a large queue); --logger PATH runs
 * another one with lcm-logger's command line, e.g. /usr/bin/lcm-logger.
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
#include <limits.h>
#include <lcm/lcm.h>
#include <signal.h>
#include <stdarg.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <sys/prctl.h>
#include <sys/resource.h>
#include <sys/stat.h>
#include <sys/wait.h>
#include <time.h>
#include <unistd.h>

#include <lcm/eventlog.h>

#include "dat_event_t.h"
#include "agent_config.h"
#include "plant.h"
#include "scenario.h"
#include "numtext.h"
#include "sil_util.h"
#include "transport.h"

#define MAX_CHILDREN (SCN_MAX_AGENTS + 4) /* the agents, the plant, two loggers, one restarted agent */

typedef enum { KIND_LOGGER, KIND_PLANT, KIND_AGENT } child_kind_t;

typedef struct {
    pid_t pid;
    child_kind_t kind;
    int agent;
    int alive;
    int status;
    double started; /* sil_now() when it was spawned */
} child_t;

static scenario_t g_scn;
static child_t g_child[MAX_CHILDREN];
static int g_nchild;
static volatile sig_atomic_t g_signal;
static const char *g_rt_prio_s; /* --rt-priority, passed on to agents and plant */
static char g_plant_timeout_s[32] = "5"; /* the agents' --plant-timeout (main) */
static char g_join_timeout_s[32] = "120"; /* the agents' --join-timeout (main) */

static void on_signal(int sig) { g_signal = sig; }

/* The failure the launcher itself found (a process died or went silent, a
 * logger stopped): printed as "dat-sil: FAILED: ..." and, at the end, put
 * into summary.json when the plant could not know it (below). */
static char g_fail_msg[2400]; /* room for two paths of --out's length */
static const char *g_fail_status;

static void run_failed(const char *status, const char *fmt, ...) __attribute__((format(printf, 2, 3)));
static void run_failed(const char *status, const char *fmt, ...)
{
    va_list ap;
    va_start(ap, fmt);
    const int len = vsnprintf(g_fail_msg, sizeof g_fail_msg, fmt, ap);
    va_end(ap);
    if (len >= (int)sizeof g_fail_msg) { /* cut: not inside a UTF-8 character (summary.json stays UTF-8) */
        size_t n = sizeof g_fail_msg - 1;
        while (n > 0 && ((unsigned char)g_fail_msg[n - 1] & 0xC0) == 0x80) {
            n--;
        }
        if (n > 0 && (unsigned char)g_fail_msg[n - 1] >= 0xC0) {
            n--;
        }
        g_fail_msg[n] = 0;
    }
    g_fail_status = status;
    fprintf(stderr, "dat-sil: FAILED: %s\n", g_fail_msg);
}

/* summary.json is replaced whole: written to PATH.tmp, then renamed over it
 * (a reader never sees half a file); tmp holds the name (len >= 1200). */
static FILE *open_tmp(const char *path, char *tmp, size_t len)
{
    if (snprintf(tmp, len, "%s.tmp", path) >= (int)len) {
        return NULL;
    }
    return fopen(tmp, "w");
}

static void close_tmp(FILE *o, const char *tmp, const char *path)
{
    if (fclose(o) != 0 || rename(tmp, path) != 0) {
        unlink(tmp);
    }
}

/* summary.json (the plant's) of a run the launcher failed: if its status is
 * "ok" or "interrupted" (the plant was stopped by the launcher and cannot
 * know why), the launcher's status replaces it, and an "error" with the
 * launcher's message is added unless the plant wrote one. */
/* summary.json's text, NUL-terminated, in one static buffer that the next
 * call reuses, and its length; NULL if there is none or it cannot be read
 * whole (larger than the buffer, or unreadable). */
static char *summary_text(const char *path, size_t *len_out)
{
    FILE *f = fopen(path, "r");
    if (!f) {
        return NULL;
    }
    static char text[1 << 22];
    size_t len = fread(text, 1, sizeof text - 1, f);
    const int whole = feof(f) && !ferror(f);
    fclose(f);
    if (!whole) {
        return NULL;
    }
    text[len] = 0;
    *len_out = len;
    return text;
}

static void summary_mark_failed(const char *path, const char *status, const char *msg)
{
    size_t len;
    char *text = summary_text(path, &len);
    if (!text) {
        return; /* none, or larger than the buffer (or unreadable): left as the plant wrote it */
    }
    static const char key[] = "\n  \"status\": \"";
    char *s = strstr(text, key);
    char *end = strrchr(text, '}');
    if (!s || !end) {
        return;
    }
    char *v = s + sizeof key - 1, *q = strchr(v, '"');
    if (!q || !((q - v == 2 && strncmp(v, "ok", 2) == 0) || (q - v == 11 && strncmp(v, "interrupted", 11) == 0))) {
        return;
    }
    while (end > q && (end[-1] == '\n' || end[-1] == ' ')) {
        end--; /* the last value's end, before "\n}" */
    }
    char tmp[1200];
    FILE *o = open_tmp(path, tmp, sizeof tmp);
    if (!o) {
        return;
    }
    fwrite(text, 1, (size_t)(v - text), o);
    fputs(status, o);
    /* the rest, with dat_achieved false: the run did not complete as it should */
    static const char yes[] = "\n  \"dat_achieved\": true";
    const char *from = q, *a = strstr(q, yes);
    if (a && a < end) {
        fwrite(from, 1, (size_t)(a - from), o);
        fputs("\n  \"dat_achieved\": false", o);
        from = a + sizeof yes - 1;
    }
    fwrite(from, 1, (size_t)(end - from), o);
    if (!strstr(text, "\n  \"error\": ")) {
        fputs(",\n  \"error\": ", o);
        sil_json_string(o, msg);
    }
    fputs("\n}\n", o);
    close_tmp(o, tmp, path);
}

/* summary.json of a failed run whose plant wrote none (it was stopped, killed
 * or died before the end, or exited 0 without one): what the launcher knows,
 * so that every failed run (but one whose logger did not start: nothing else
 * was) has one, with its status and
 * message; no errors (null), dat_achieved false. */
static void summary_write_launcher(const char *path, int run, const char *status, const char *msg, int realtime,
                                   double wall_s)
{
    char tmp[1200];
    FILE *o = open_tmp(path, tmp, sizeof tmp);
    if (!o) {
        return;
    }
    fputs("{\n  \"scenario\": ", o);
    sil_json_string(o, g_scn.name);
    fputs(",\n  \"scenario_file\": ", o);
    sil_json_string(o, g_scn.path);
    fprintf(o, ",\n  \"run\": %d,\n  \"status\": ", run);
    sil_json_string(o, status);
    fprintf(o, ",\n  \"written_by\": \"dat-sil (the plant wrote no summary)\",\n  \"mode\": \"%s\"",
            realtime ? "realtime" : "lockstep");
    fprintf(o, ",\n  \"algorithm\": %d,\n  \"n\": %d,\n  \"p\": %d,\n  \"graph\": ", g_scn.algorithm, g_scn.n,
            g_scn.p);
    sil_json_string(o, g_scn.graph);
    fprintf(o, ",\n  \"inputs\": \"%s\"", scenario_inputs_name(&g_scn));
    fputs(",\n  \"dt\": ", o);
    sil_json_double(o, g_scn.dt);
    fputs(",\n  \"duration\": ", o);
    sil_json_double(o, g_scn.duration);
    fprintf(o, ",\n  \"steps\": %ld,\n  \"steps_done\": null,\n  \"wall_s\": ", g_scn.steps);
    sil_json_double(o, wall_s);
    fputs(",\n  \"rtf\": null,\n  \"max_pos_err\": null,\n  \"max_vel_err\": null,\n  \"dat_achieved\": false,"
          "\n  \"error\": ", o);
    sil_json_string(o, msg);
    fputs("\n}\n", o);
    close_tmp(o, tmp, path);
}

static const char *child_name(const child_t *c, char *buf, size_t len)
{
    if (c->kind == KIND_AGENT) {
        snprintf(buf, len, "agent %d (pid %d)", c->agent, (int)c->pid);
    } else {
        snprintf(buf, len, "%s (pid %d)", c->kind == KIND_PLANT ? "plant" : c->agent ? "logger (control tap)" : "logger (run bus)", (int)c->pid);
    }
    return buf;
}

static void describe_status(int status, char *buf, size_t len)
{
    const int code = WIFEXITED(status) ? WEXITSTATUS(status) : -1;
    if (code > 128 && code < 128 + 32 && code - 128 != SIGINT) {
        /* the project's programs exit 128 + N when stopped by signal N (130,
         * Ctrl-C, is the plant's "interrupted" and named so in its summary) */
        const char *abbrev = sigabbrev_np(code - 128);
        snprintf(buf, len, "exited with code %d (128 + %d: stopped by SIG%s)", code, code - 128, abbrev ? abbrev : "?");
    } else if (WIFEXITED(status)) {
        snprintf(buf, len, "exited with code %d", code);
    } else if (WIFSIGNALED(status)) {
        snprintf(buf, len, "was killed by signal %d (%s)", WTERMSIG(status), strsignal(WTERMSIG(status)));
    } else {
        snprintf(buf, len, "stopped (status %d)", status);
    }
}

static int g_keep_fd = -1; /* the one descriptor above 2 a child inherits (the tap report pipe) */

static pid_t spawn(char *const argv[], child_kind_t kind, int agent, const char *log_path)
{
    if (g_nchild >= MAX_CHILDREN) { /* cannot happen with the sizes above: refused, never written past */
        errno = EMFILE;
        return -1;
    }
    /* SIGINT, SIGTERM and SIGHUP are blocked across fork(): the child starts with
     * dat-sil's handler (on_signal), and one that arrived before it reset them
     * (dat-sil's SIGTERM when the run is stopped right after the fork, the child
     * not yet scheduled) was swallowed by that handler, so the child ran on until
     * SIGKILL after the grace. Now it stays pending until the child has its
     * default actions, and then stops it. */
    sigset_t stop_sigs, old_mask;
    sigemptyset(&stop_sigs);
    sigaddset(&stop_sigs, SIGINT);
    sigaddset(&stop_sigs, SIGTERM);
    sigaddset(&stop_sigs, SIGHUP);
    sigprocmask(SIG_BLOCK, &stop_sigs, &old_mask);
    const pid_t self = getpid();
    pid_t pid = fork();
    if (pid < 0) {
        const int e = errno;
        sigprocmask(SIG_SETMASK, &old_mask, NULL);
        errno = e;
        return -1;
    }
    if (pid == 0) {
        sil_on_stop_signals(SIG_DFL);
        sigprocmask(SIG_SETMASK, &old_mask, NULL); /* a pending stop signal acts here */
        prctl(PR_SET_PDEATHSIG, SIGKILL);
        if (getppid() != self) { /* dat-sil died before the prctl (its new parent may be a subreaper, not 1) */
            _exit(127);
        }
        /* own process group: Ctrl-C reaches the launcher only, which stops the
         * children in order (agents and plant first, the logger last) */
        setpgid(0, 0);
        /* ignored by dat-sil (its merge, its stderr): the project's agent and
         * plant decide for themselves (the tests see it if one does not); a
         * logger may be Debian's lcm-logger, which would die of a closed
         * stderr at its exit message, so it keeps SIGPIPE ignored */
        signal(SIGXFSZ, SIG_DFL);
        if (kind != KIND_LOGGER) {
            signal(SIGPIPE, SIG_DFL);
        }
        if (log_path) {
            int fd = open(log_path, O_WRONLY | O_CREAT | O_APPEND, 0644);
            if (fd >= 0) {
                dup2(fd, 1);
                close(fd);
            }
        }
        /* none of dat-sil's own descriptors (its LCM sockets and pipes, opened
         * without close-on-exec by liblcm) reach the child: every agent and
         * QEMU behind a dat-pil-agent held them. The one meant for the child
         * stays: the --log-control report pipe's write end (g_keep_fd). */
        if (g_keep_fd > 2) {
            for (int fd = 3; fd < g_keep_fd; ++fd) {
                close(fd);
            }
            closefrom(g_keep_fd + 1);
        } else {
            closefrom(3);
        }
        execv(argv[0], argv);
        fprintf(stderr, "dat-sil: cannot run %s: %s\n", argv[0], strerror(errno));
        _exit(127);
    }
    setpgid(pid, pid); /* also here, so that no signal to its group can come before the child's own setpgid */
    g_child[g_nchild].pid = pid;
    g_child[g_nchild].kind = kind;
    g_child[g_nchild].agent = agent;
    g_child[g_nchild].alive = 1;
    g_child[g_nchild].started = sil_now();
    g_nchild++;
    sigprocmask(SIG_SETMASK, &old_mask, NULL); /* the child is recorded: stop_workers reaches it */
    return pid;
}

/* The state letter of /proc/PID/stat (R, S, D, T, Z, ...), or '?'. */
static char proc_state(pid_t pid) { return sil_proc_state((int)pid); }

static int state_stopped(char st) { return st == 'T' || st == 't'; }

/* What a silent process's state letter says, for a failure message. */
static const char *silent_state(char st, const char *if_blocked, const char *if_running)
{
    return state_stopped(st) ? "stopped (SIGSTOP or a debugger)" : st == 'D' ? if_blocked : if_running;
}

/* The child of this kind and number (a logger's bus, -1 for the plant), alive
 * or not, or NULL; for the plant and the loggers, of which there is one each
 * (an agent may have a restarted successor). */
static child_t *child_of(child_kind_t kind, int index)
{
    for (int k = 0; k < g_nchild; ++k) {
        if (g_child[k].kind == kind && g_child[k].agent == index) {
            return &g_child[k];
        }
    }
    return NULL;
}

/* The last child of agent i (a restarted agent's successor, if any), or NULL. */
static child_t *agent_child(int i)
{
    child_t *c = NULL;
    for (int k = 0; k < g_nchild; ++k) {
        if (g_child[k].kind == KIND_AGENT && g_child[k].agent == i) {
            c = &g_child[k];
        }
    }
    return c;
}

/* What a silent agent is, after "; it ": its state (/proc), or how it ended
 * (reaped here if it is a zombie: it died while the plant waited for it). */
static void agent_state_words(child_t *a, char *buf, size_t len)
{
    char st = a->alive ? proc_state(a->pid) : '?';
    if (a->alive && st == 'Z') {
        int ws;
        if (waitpid(a->pid, &ws, 0) == a->pid) {
            a->alive = 0;
            a->status = ws;
        }
    }
    if (!a->alive) {
        describe_status(a->status, buf, len);
        return;
    }
    const char *awake = st == 'S'   ? "sleeping (alive, but it sends nothing)"
                        : st == 'R' ? "running, but it sends nothing"
                                    : "in an unknown state";
    snprintf(buf, len, "is %s", silent_state(st, "blocked in the kernel (state D)", awake));
}

/* The value of the top-level "key": "..." of a summary.json (a JSON string as
 * sil_json_string writes it: \" \\ and \u00XX escapes), into buf; 0 or -1. */
static int json_string_of(const char *text, const char *key, char *buf, size_t len)
{
    char pat[64];
    snprintf(pat, sizeof pat, "\n  \"%s\": \"", key);
    const char *v = strstr(text, pat);
    if (!v || len == 0) {
        return -1;
    }
    v += strlen(pat);
    size_t k = 0;
    while (*v && *v != '"' && k + 1 < len) {
        if (v[0] == '\\' && v[1] == 'u' && v[2] && v[3] && v[4] && v[5]) {
            char hex[5] = {v[2], v[3], v[4], v[5], 0};
            buf[k++] = (char)strtol(hex, NULL, 16); /* only control characters are written so */
            v += 6;
        } else if (v[0] == '\\' && v[1]) {
            buf[k++] = v[1];
            v += 2;
        } else {
            buf[k++] = *v++;
        }
    }
    buf[k] = 0;
    return 0;
}

/* The plant exited with code 3: it stopped the run for the agents' sake and
 * says why in its summary.json (status, error, and for "agent silent" which
 * agents: "silent"). The run fails with the plant's status (so the log's
 * abort EVENT agrees with the summary), naming each silent agent with its pid
 * and state (the plant cannot know them). 0, or -1 if there is no such
 * summary (then the plant is named as failed). */
/* The text of summary.json (a static buffer), or NULL if there is none. */
static const char *read_summary(const char *summary_path)
{
    FILE *f = fopen(summary_path, "r");
    if (!f) {
        return NULL;
    }
    static char text[1 << 22];
    const size_t len = fread(text, 1, sizeof text - 1, f);
    fclose(f);
    text[len] = 0;
    return text;
}

/* summary.json's status into buf ("" if there is no summary or no status). */
static void summary_status(const char *summary_path, char *buf, size_t len)
{
    const char *text = read_summary(summary_path);
    if (!text || json_string_of(text, "status", buf, len) != 0) {
        buf[0] = '\0';
    }
}

static int plant_stopped_run(const char *summary_path, pid_t plant_pid)
{
    const char *text = read_summary(summary_path);
    if (!text) {
        return -1;
    }
    static char status[64], error[400];
    if (json_string_of(text, "status", status, sizeof status) != 0 || strcmp(status, "ok") == 0 ||
        strcmp(status, "interrupted") == 0) {
        return -1;
    }
    if (json_string_of(text, "error", error, sizeof error) != 0) {
        snprintf(error, sizeof error, "(the plant gave no error)");
    }
    static const char key[] = "\n  \"silent\": {\"agents\": [";
    const char *sl = strcmp(status, "agent silent") == 0 ? strstr(text, key) : NULL;
    int at_join = 0;
    double timeout = 0;
    if (sl) {
        const char *aj = strstr(sl, "\"at_join\": "), *to = strstr(sl, "\"timeout_s\": ");
        at_join = aj && strncmp(aj + 11, "true", 4) == 0;
        timeout = to ? strtod(to + 13, NULL) : 0;
        sl += sizeof key - 1;
    }
    /* "agent 3 (pid N) went silent (no command for 1 s); it is stopped (SIGSTOP
     * or a debugger); and agent ..." */
    char msg[sizeof g_fail_msg];
    size_t k = 0;
    int named = 0, more = 0;
    while (sl && *sl != ']' && *sl) {
        char *end;
        const long i = strtol(sl, &end, 10);
        if (end == sl) {
            break;
        }
        sl = *end == ',' ? end + 2 : end;
        child_t *a = i >= 0 && i < g_scn.n ? agent_child((int)i) : NULL;
        if (!a) {
            continue;
        }
        if (named >= 8 || k + 200 >= sizeof msg) {
            more++;
            continue;
        }
        char words[128];
        agent_state_words(a, words, sizeof words);
        char what[64];
        if (at_join) {
            snprintf(what, sizeof what, "did not join within %g s", timeout);
        } else {
            snprintf(what, sizeof what, "went silent (no command for %g s)", timeout);
        }
        k += (size_t)snprintf(msg + k, sizeof msg - k, "%sagent %ld (pid %d) %s; it %s", named ? "; and " : "", i,
                              (int)a->pid, what, words);
        named++;
    }
    if (named == 0) {
        /* not one silent agent (they wait for neighbours), or an agent error: the plant's words */
        run_failed(status, "%s (found by the plant, pid %d, which stopped the run)", error, (int)plant_pid);
    } else if (more) {
        run_failed(status, "%s; and %d more (summary.json: silent)", msg, more);
    } else {
        run_failed(status, "%s", msg);
    }
    return 0;
}

/* The run fails because the logger lg (may be NULL) has not written a probe
 * (what) to path within `within` s (how: "" or why that bound): named with
 * its state, and continued if stopped, so that it can still drain and close
 * the log; then `then`. */
static void fail_silent_logger(const child_t *lg, const char *what, const char *path, double within,
                               const char *how, const char *then)
{
    char lname[64];
    const char st = lg ? proc_state(lg->pid) : '?';
    run_failed("log incomplete", "%s has not written %s to %s within %g s%s; it is %s; %s",
               lg ? child_name(lg, lname, sizeof lname) : "the logger", what, path, within, how,
               silent_state(st, "blocked in the kernel (state D: its disk?)", "running but not writing"), then);
    if (lg && state_stopped(st)) {
        kill(lg->pid, SIGCONT);
    }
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

/* Sends sig to a child's process group (each child leads its own: spawn), so
 * that what a --bin-dir wrapper started goes with it. Only while the child is
 * not reaped: its pid (a zombie's too) is then still ours and so is the group
 * -pid; after the reap the pid, and an emptied group's id, may be another
 * process's. */
static void signal_child(const child_t *c, int sig)
{
    if (!c->alive) {
        return;
    }
    if (kill(-c->pid, sig) != 0) {
        kill(c->pid, sig);
    }
}

/* What follows an agent's failed exit (agent child `a`), for SETTLE_S (plus,
 * for an exit 3, the spread of the agents' starts; SETTLE_END_S once another
 * agent exited 0) or until the plant has been reaped or every other agent has
 * exited with code 3: whether the plant then ended the run itself (exit 0 and
 * an "ok" summary: the agent exited after the end), and whether the other
 * agents exited with code 3 too (dat-agent's "no message from the plant": all
 * of them do when the plant went silent; one alone does not make the plant
 * silent). Short for an agent that dies mid-run, so that it is named before
 * the plant's own agent timeout names it only as silent. Children reaped here
 * keep their status (reap). */
#define SETTLE_S 0.5
#define SETTLE_END_S 2.5 /* once others exited 0 (the plant's EVENT end): > its 2 s wait for their statistics */
typedef struct {
    int plant_ended_ok;
    int plant_silent; /* other agents exited 3 too, and none otherwise */
    int plant_reaped_failed; /* the plant was reaped here with another exit than 0 or 3 */
} settle_t;

static settle_t settle_after(const child_t *a, const char *summary_path)
{
    /* The agents' clocks: since the last message from the plant during the
     * run (the same step for all), since each one's own start before step 0:
     * so the others' exits 3 may come as late as the spread of the starts */
    double first = a->started, last = a->started;
    for (int i = 0; i < g_scn.n; ++i) {
        const child_t *o = agent_child(i);
        if (o) {
            first = fmin(first, o->started);
            last = fmax(last, o->started);
        }
    }
    const int code3 = WIFEXITED(a->status) && WEXITSTATUS(a->status) == 3;
    const double t0 = sil_now();
    double wait_s = SETTLE_S + (code3 ? last - first : 0.0);
    for (;;) {
        const child_t *pl = child_of(KIND_PLANT, -1);
        int others = 0, others_done = 0, others_3 = 0, others_0 = 0;
        for (int i = 0; i < g_scn.n; ++i) {
            const child_t *o = agent_child(i); /* a restarted agent's successor */
            if (o && o != a) {
                others++;
                others_done += !o->alive;
                others_3 += !o->alive && WIFEXITED(o->status) && WEXITSTATUS(o->status) == 3;
                others_0 += !o->alive && WIFEXITED(o->status) && WEXITSTATUS(o->status) == 0;
            }
        }
        if (others_0 > 0) {
            /* the others exit 0 on the plant's EVENT end (or abort): wait for the plant's own exit */
            wait_s = fmax(wait_s, SETTLE_END_S);
        }
        const int plant_reaped = pl && !pl->alive;
        /* done early: the plant reaped, or every other agent exited 3 (silent plant) */
        if (plant_reaped || (others > 0 && others_3 == others) || sil_now() - t0 >= wait_s || g_signal) {
            settle_t r = {0, others == 0 || (others_3 > 0 && others_3 == others_done), 0};
            if (plant_reaped && WIFEXITED(pl->status) && WEXITSTATUS(pl->status) == 0) {
                char st[64];
                summary_status(summary_path, st, sizeof st);
                r.plant_ended_ok = strcmp(st, "ok") == 0;
            }
            r.plant_reaped_failed = plant_reaped && !(WIFEXITED(pl->status) && (WEXITSTATUS(pl->status) == 0 ||
                                                                                WEXITSTATUS(pl->status) == 3));
            return r;
        }
        if (reap() < 0) {
            sleep_ms(5);
        }
    }
}

/* Stops plant and agents (and what they started): SIGTERM, then SIGKILL after `grace` s. */
static void stop_workers(double grace)
{
    for (int k = 0; k < g_nchild; ++k) {
        if (g_child[k].kind != KIND_LOGGER) {
            signal_child(&g_child[k], SIGTERM);
            if (g_child[k].alive && state_stopped(proc_state(g_child[k].pid))) {
                /* a stopped process (SIGSTOP) takes SIGTERM only once continued: without this it
                 * waited out the grace for its SIGKILL (a debugger's 't' stop stays, and is killed) */
                signal_child(&g_child[k], SIGCONT);
            }
        }
    }
    double t0 = sil_now();
    while (alive_count(0) > 0 && sil_now() - t0 < grace) {
        if (reap() < 0) {
            sleep_ms(5);
        }
    }
    while (reap() >= 0) {
        /* those that exited at the end of the grace are not named below */
    }
    for (int k = 0; k < g_nchild; ++k) {
        if (g_child[k].kind != KIND_LOGGER && g_child[k].alive) {
            /* a child that ignores or swallows SIGTERM (or hangs in its exit) is named: that is a defect
             * of the child, not the run's result */
            char name[96];
            fprintf(stderr, "dat-sil: %s did not stop within %g s of SIGTERM: sent SIGKILL\n",
                    child_name(&g_child[k], name, sizeof name), grace);
            signal_child(&g_child[k], SIGKILL);
        }
    }
    while (alive_count(0) > 0) {
        if (reap() < 0) {
            sleep_ms(2);
        }
    }
}

/* Scans `path` from `*from` for `token`; moves *from on, keeping an overlap of
 * strlen(token) - 1 bytes so a token across two reads is found. */
static int log_scan(const char *path, long *from, const char *token)
{
    FILE *f = fopen(path, "rb");
    if (!f) {
        return 0;
    }
    static char buf[1 << 16];
    const size_t tl = strlen(token);
    int found = 0;
    while (!found && fseek(f, *from, SEEK_SET) == 0) {
        const size_t len = fread(buf, 1, sizeof buf, f);
        for (size_t k = 0; k + tl <= len && !found; ++k) {
            found = memcmp(buf + k, token, tl) == 0;
        }
        if (len < sizeof buf) {
            *from += len >= tl ? (long)(len - (tl - 1)) : 0;
            break;
        }
        *from += (long)(len - (tl - 1));
    }
    fclose(f);
    return found;
}

/* Whether the run bus's log (written by the logger as the run goes) holds the
 * plant's EVENT start of this run: the plant publishes it once every agent has
 * joined, right before SENSOR(0). 1 yes, 0 no, -1 the log cannot be read. */
static int log_has_event_now(const char *path, const char *event_channel, int run, int any_plant_kind)
{
    lcm_eventlog_t *in = lcm_eventlog_create(path, "r");
    if (!in) {
        return -1;
    }
    int found = 0;
    lcm_eventlog_event_t *ev;
    while (!found && (ev = lcm_eventlog_read_next_event(in)) != NULL) {
        dat_event_t e;
        if (strcmp(ev->channel, event_channel) == 0 && ev->datalen <= INT_MAX &&
            dat_event_t_decode(ev->data, 0, (int)ev->datalen, &e) >= 0) {
            found = e.run == run && e.kind &&
                    (strcmp(e.kind, "start") == 0 ||
                     (any_plant_kind && e.step >= 0 && (strcmp(e.kind, "end") == 0 || strcmp(e.kind, "abort") == 0)));
            dat_event_t_decode_cleanup(&e);
        }
        lcm_eventlog_free_event(ev);
    }
    lcm_eventlog_destroy(in);
    return found;
}

/* Whether the run-bus logger is dat-logger, which writes what it got every
 * 10 ms (--flush-interval): another one (--logger /usr/bin/lcm-logger) may keep
 * the start in its buffer until the end, so its log cannot say "not started". */
static int g_logger_flushes;

/* The same, given the logger its flush interval (10 ms) and some: an agent that
 * exits at step 0 does so a moment after the plant published its start. -1
 * (not known) with a logger of another kind. */
static int log_has_start(const char *path, const char *prefix, int run)
{
    static int seen; /* once in the log, the start stays there: not read again */
    if (!g_logger_flushes) {
        return -1;
    }
    if (seen) {
        return 1;
    }
    char channel[96];
    snprintf(channel, sizeof channel, "%sEVENT", prefix);
    int r = log_has_event_now(path, channel, run, 0);
    for (const double t0 = sil_now(); r == 0 && sil_now() - t0 < 0.3;) {
        sleep_ms(20);
        r = log_has_event_now(path, channel, run, 0);
    }
    seen = r == 1;
    return r;
}

/* log_has_start once per *memo (-2: not looked up yet) */
static int start_once(int *memo, const char *path, const char *prefix, int run)
{
    if (*memo == -2) {
        *memo = log_has_start(path, prefix, run);
    }
    return *memo;
}

static long file_size(const char *path)
{
    struct stat st;
    return stat(path, &st) == 0 ? (long)st.st_size : 0;
}

/* A probe logger_sync published: its token, and where the log stood when it
 * went out (it can only be found after that). */
typedef struct {
    char token[64];
    long from;
} probe_t;

/* Publishes probe events until the logger has written one to the log: then
 * everything published before it has been logged too.  *p: the probe.  With
 * stop_on_signal (the start), a Ctrl-C or SIGTERM ends the wait at once (-1).
 * With reaping, a logger that exits meanwhile ends it too (-1); without, no
 * child is reaped, for a caller whose own loop reaps them. */
static int logger_sync(lcm_t *lcm, const char *prefix, int run, const char *log_path, double timeout, probe_t *p,
                       int stop_on_signal, int reaping)
{
    static int seq;
    char *token = p->token, ch[160];
    snprintf(token, sizeof p->token, "logger-probe-%d-%d", run, ++seq);
    snprintf(ch, sizeof ch, "%sEVENT", prefix);
    dat_event_t ev = {.run = run, .step = -1, .kind = (char *)"probe", .reason = token};
    p->from = file_size(log_path);
    long from = p->from;
    double t0 = sil_now(), last = 0;
    while (sil_now() - t0 < timeout && !(stop_on_signal && g_signal)) {
        if (sil_now() - last > 0.05) {
            dat_event_t_publish(lcm, ch, &ev);
            last = sil_now();
        }
        sleep_ms(10);
        if (log_scan(log_path, &from, token)) {
            return 0;
        }
        int k = reaping ? reap() : -1;
        if (k >= 0 && g_child[k].kind == KIND_LOGGER) {
            return -1;
        }
    }
    return -1;
}

/* Whether the plant has published an EVENT of this run (start, end or abort;
 * dat-sil's own have step -1), as the log shows it once a fresh probe of
 * dat-sil's is in it, so that everything published before the probe has been
 * logged (a logger that lags is waited for, up to 2 s): 1 yes, 0 no, -1 not
 * known (another kind of logger, a probe not logged in time, an unreadable
 * log).  Children are not reaped here (the caller's loop does that).  Once
 * seen, remembered: the log is scanned (from its start, to the first plant
 * event) at most once per yes. */
static int plant_has_spoken(lcm_t *lcm, const char *path, const char *prefix, int run)
{
    static int seen;
    if (seen) {
        return 1;
    }
    if (!g_logger_flushes) {
        return -1;
    }
    probe_t probe;
    if (logger_sync(lcm, prefix, run, path, 2.0, &probe, 0, 0) != 0) {
        return -1;
    }
    char ch[160];
    snprintf(ch, sizeof ch, "%sEVENT", prefix);
    const int r = log_has_event_now(path, ch, run, 1);
    seen = r == 1;
    return r;
}

/* The loggers' watchdog during the run: a logger that is alive but has
 * stopped writing (stopped, hung on its disk) would lose the run's messages
 * once its socket buffer fills, and logger_sync would only notice at the end.
 * So every LOGWATCH_PERIOD_S a probe EVENT goes out on the logger's bus, and
 * each must be in its log within the --logger-timeout. The log is scanned
 * incrementally from where it stood when the probe was sent (a probe can only
 * come after that), a few times a second. */
#define LOGWATCH_PERIOD_S 1.0
#define LOGWATCH_SCAN_S 0.2
#define LOGWATCH_REPUBLISH_S 0.5 /* udpm is lossy: the same probe again */

typedef struct {
    lcm_t *lcm;
    const char *path;
    char channel[160];  /* <prefix>EVENT */
    char token[64];
    int pending;        /* a probe is out and not yet in the log */
    double sent;        /* when the pending probe was first sent */
    double published;   /* when it was last (re)published */
    double next_probe;  /* when to send the next one */
    double scanned_at;  /* when the log was last scanned */
    long scan_from;     /* file offset to scan from (overlap included) */
} logwatch_t;

/* One look at a logger; -1 if its pending probe is overdue (not called with
 * --logger-timeout 0: no probes at all then). */
static int logwatch_poll(logwatch_t *w, int run, double timeout, double now)
{
    static int seq;
    if (!w->pending && now >= w->next_probe) {
        snprintf(w->token, sizeof w->token, "logger-watch-%d-%d", run, ++seq);
        w->scan_from = file_size(w->path);
        w->pending = 1;
        w->sent = now;
        w->published = 0;
        w->scanned_at = now;
    }
    if (!w->pending) {
        return 0;
    }
    if (now - w->published >= LOGWATCH_REPUBLISH_S) {
        dat_event_t ev = {.run = run, .step = -1, .kind = (char *)"probe", .reason = w->token};
        dat_event_t_publish(w->lcm, w->channel, &ev);
        w->published = now;
    }
    if (now - w->scanned_at >= LOGWATCH_SCAN_S) {
        w->scanned_at = now;
        if (log_scan(w->path, &w->scan_from, w->token)) {
            w->pending = 0;
            w->next_probe = w->sent + LOGWATCH_PERIOD_S;
            return 0;
        }
    }
    return now - w->sent > timeout ? -1 : 0;
}

/* Stops the loggers (SIGINT, SIGKILL after 3 s). Returns the first one that
 * did not exit 0 when stopped (it says so when it could not write all
 * events: dat-logger exits 1), or NULL. */
static const child_t *stop_logger(void)
{
    const child_t *bad = NULL;
    for (int k = 0; k < g_nchild; ++k) {
        if (g_child[k].alive && g_child[k].kind == KIND_LOGGER) {
            signal_child(&g_child[k], SIGINT);
            double t0 = sil_now();
            while (g_child[k].alive && sil_now() - t0 < 3.0) {
                if (reap() < 0) {
                    sleep_ms(5);
                }
            }
            if (g_child[k].alive) {
                signal_child(&g_child[k], SIGKILL);
                while (g_child[k].alive) {
                    if (reap() < 0) {
                        sleep_ms(2);
                    }
                }
            }
            const int st = g_child[k].status;
            if (!bad && !(WIFEXITED(st) && WEXITSTATUS(st) == 0)) {
                bad = &g_child[k];
            }
        }
    }
    return bad;
}

/* Control messages (SENSOR/FILTER/COMMAND) found in the control part. */
typedef struct {
    long sensor, filter, command;
} ctl_count_t;

typedef struct {
    int64_t ts;
    off_t off;
    size_t pos; /* in the index: the run bus part first, then the control part */
    int part;
} log_ix_t;

static int log_ix_cmp(const void *a, const void *b)
{
    const log_ix_t *x = a, *y = b;
    if (x->ts != y->ts) {
        return x->ts < y->ts ? -1 : 1;
    }
    return x->pos < y->pos ? -1 : x->pos > y->pos;
}

static void count_control(const char *channel, ctl_count_t *c)
{
    const char *k = strrchr(channel, '_'); /* DAT_<run>_<KIND>_<i> */
    size_t n = k ? (size_t)(k - channel) : 0;
    if (n >= 7 && strncmp(channel + n - 7, "_SENSOR", 7) == 0) {
        c->sensor++;
    } else if (n >= 7 && strncmp(channel + n - 7, "_FILTER", 7) == 0) {
        c->filter++;
    } else if (n >= 8 && strncmp(channel + n - 8, "_COMMAND", 8) == 0) {
        c->command++;
    }
}

/* Writes the events of the logger parts (1 or 2) into out_path sorted by
 * their receive timestamp (stable: the run bus first on ties, then each
 * logger's order), then removes the parts.  Each logger writes in the order
 * it read its socket, which is not quite the kernel's timestamp order (two
 * cores enqueue datagrams; lcm-logger's liblcm stamps are not monotonic, see
 * dat-logger), so a merge that assumed each part sorted wrote a log that
 * jumped back in time; the whole index is sorted instead (32 bytes an event).
 * One part already in order is renamed, as before.  Event numbers are
 * renumbered.  The control messages of part 1 are counted into *ctl. */
static int merge_logs(int nparts, char part_path[][1100], const char *out_path, ctl_count_t *ctl)
{
    lcm_eventlog_t *in[2] = {NULL, NULL};
    log_ix_t *ix = NULL;
    size_t n = 0, cap = 0;
    int rc = 0, sorted = 1;
    memset(ctl, 0, sizeof *ctl);
    for (int k = 0; k < nparts && rc == 0; ++k) {
        in[k] = lcm_eventlog_create(part_path[k], "r");
        if (!in[k]) {
            rc = -1;
            break;
        }
        for (;;) {
            off_t off = ftello(in[k]->f);
            lcm_eventlog_event_t *ev = lcm_eventlog_read_next_event(in[k]);
            if (!ev) {
                break;
            }
            if (n == cap) {
                size_t c2 = cap ? 2 * cap : 65536;
                log_ix_t *p = realloc(ix, c2 * sizeof *p);
                if (!p) {
                    lcm_eventlog_free_event(ev);
                    errno = ENOMEM;
                    rc = -1;
                    break;
                }
                ix = p;
                cap = c2;
            }
            ix[n] = (log_ix_t){ev->timestamp, off, n, k};
            if (n > 0 && ix[n - 1].part == k && ev->timestamp < ix[n - 1].ts) {
                sorted = 0;
            }
            n++;
            if (k == 1) {
                count_control(ev->channel, ctl);
            }
            lcm_eventlog_free_event(ev);
        }
    }
    if (rc == 0 && nparts == 1 && sorted) {
        lcm_eventlog_destroy(in[0]);
        free(ix);
        return rename(part_path[0], out_path);
    }
    lcm_eventlog_t *out = rc == 0 ? lcm_eventlog_create(out_path, "w") : NULL;
    if (!out) {
        rc = -1;
    }
    if (rc == 0) {
        qsort(ix, n, sizeof *ix, log_ix_cmp);
    }
    for (size_t j = 0; j < n && rc == 0; ++j) {
        lcm_eventlog_event_t *ev = NULL;
        if (fseeko(in[ix[j].part]->f, ix[j].off, SEEK_SET) != 0 ||
            !(ev = lcm_eventlog_read_next_event(in[ix[j].part]))) {
            errno = errno ? errno : EIO;
            rc = -1;
            break;
        }
        if (lcm_eventlog_write_event(out, ev) != 0) {
            rc = -1;
        }
        lcm_eventlog_free_event(ev);
    }
    free(ix);
    for (int k = 0; k < 2; ++k) {
        if (in[k]) {
            lcm_eventlog_destroy(in[k]);
        }
    }
    if (out) {
        /* the last buffered events reach the file here: a full disk or a file
         * size limit (EFBIG: SIGXFSZ is ignored) is an error, not an "ok" log
         * with a torn tail */
        int e = 0;
        if (fflush(out->f) != 0 || ferror(out->f)) {
            e = errno ? errno : EIO;
            rc = -1;
        }
        lcm_eventlog_destroy(out);
        if (rc != 0) {
            unlink(out_path); /* the parts stay: "the run's log is left in ..." */
            errno = e ? e : errno;
        }
    }
    if (rc == 0) {
        for (int k = 0; k < nparts; ++k) {
            unlink(part_path[k]);
        }
    }
    return rc;
}

/* Adds "key": value (JSON text) as the last field of summary.json; nothing if
 * there is none or it cannot be read whole. */
static void summary_add_field(const char *path, const char *key, const char *value)
{
    size_t len;
    char *text = summary_text(path, &len);
    if (!text) {
        return;
    }
    char *end = strrchr(text, '}');
    if (!end) {
        return;
    }
    while (end > text && (end[-1] == '\n' || end[-1] == ' ')) {
        end--;
    }
    char tmp[1200];
    FILE *o = open_tmp(path, tmp, sizeof tmp);
    if (!o) {
        return;
    }
    fwrite(text, 1, (size_t)(end - text), o);
    fprintf(o, ",\n  \"%s\": %s\n}\n", key, value);
    close_tmp(o, tmp, path);
}

/* --log-control: the tap copies the processes sent (their reports in the
 * pipe) against the control messages in the log; a warning on stderr when
 * the log misses some, or when not every process reported; the JSON of
 * summary.json's control_log into json. */
static void ctl_json_and_warn(int tap_report[2], const ctl_count_t *ctl, int merged, char *json, size_t len)
{
    long sent = 0;
    int reports = 0, procs = 0;
    for (int k = 0; k < g_nchild; ++k) {
        procs += g_child[k].kind != KIND_LOGGER;
    }
    if (tap_report[0] >= 0) {
        static char buf[1 << 16];
        size_t have = 0;
        ssize_t r;
        while (have < sizeof buf - 1 && (r = read(tap_report[0], buf + have, sizeof buf - 1 - have)) > 0) {
            have += (size_t)r;
        }
        buf[have] = 0;
        for (char *line = buf; *line;) {
            char *nl = strchr(line, '\n');
            if (!nl) {
                break;
            }
            *nl = 0;
            int port;
            long n;
            if (sscanf(line, "dtp-tap %d %ld", &port, &n) == 2 && n >= 0) {
                sent += n;
                reports++;
            }
            line = nl + 1;
        }
        close(tap_report[0]);
        close(tap_report[1]);
    }
    const long logged = ctl->sensor + ctl->filter + ctl->command;
    const int known = tap_report[0] >= 0 && reports == procs && merged;
    if (known) {
        snprintf(json, len, "{\"sent\": %ld, \"logged\": %ld, \"lost\": %ld, \"logged_by_kind\": {\"SENSOR\": %ld, "
                 "\"FILTER\": %ld, \"COMMAND\": %ld}, \"processes\": %d, \"processes_reported\": %d}",
                 sent, logged, sent - logged, ctl->sensor, ctl->filter, ctl->command, procs, reports);
    } else {
        snprintf(json, len, "{\"sent\": null, \"logged\": %ld, \"lost\": null, \"logged_by_kind\": {\"SENSOR\": %ld, "
                 "\"FILTER\": %ld, \"COMMAND\": %ld}, \"processes\": %d, \"processes_reported\": %d}",
                 logged, ctl->sensor, ctl->filter, ctl->command, procs, reports);
    }
    if (!merged) {
        return; /* (the run failed on it: said above) */
    }
    if (!known) {
        fprintf(stderr, "dat-sil: --log-control: the log holds %ld control messages; how many were sent is unknown "
                "(%d of %d processes reported their count)\n", logged, reports, procs);
    } else if (logged < sent) {
        fprintf(stderr, "dat-sil: warning: --log-control: log.lcm misses %ld of the %ld control messages sent "
                "(%.2f %%: the control logger fell behind; summary.json control_log, dat-inspect shows the gaps)\n",
                sent - logged, sent, 100.0 * (double)(sent - logged) / (double)sent);
    }
}

static void fmt_list(char *buf, size_t len, const int *v, int n)
{
    size_t k = 0;
    buf[0] = '\0';
    for (int j = 0; j < n && k < len; ++j) {
        k += (size_t)snprintf(buf + k, len - k, "%s%d", j ? "," : "", v[j]);
    }
}

/* The usage lines (to stderr after a usage error); with full, for --help (to
 * stdout), what each option does and its default. */
static void usage(FILE *f, int full)
{
    fprintf(f, "usage: dat-sil SCENARIO --out DIR [--bin-dir DIR] [--url URL] [--agent-timeout S]\n"
               "               [--logger-timeout S]\n"
               "               [--progress S] [--logger PATH] [--port-base PORT] [--log-control]\n"
               "               [--realtime [--rt-priority P]] [--retransmit-ms MS] [--faults SPEC]\n"
               "               [--kill-agent I@K] [--restart-agent I@K] [--multi-host]\n");
    if (!full) {
        return;
    }
    fputs("\nRuns SCENARIO as n dat-agent processes and a dat-plant over LCM, lockstep (deterministic)\n"
          "unless --realtime; writes DIR/log.lcm (the run bus, by the logger) and DIR/summary.json.\n"
          "  --out DIR             run directory (created; refused while another run uses it)\n"
          "  --bin-dir DIR         where dat-agent, dat-plant and dat-logger are (default: dat-sil's own directory)\n"
          "  --url URL             run bus (default udpm://239.255.76.67:7667?ttl=0; ttl > 0 needs --multi-host)\n"
          "  --port-base PORT      first port of the n+2 inboxes (default: a free block chosen per run)\n"
          "  --agent-timeout S     how long the plant waits for an agent's answer (default and 0: 1 s, n/33 s if longer)\n"
          "  --logger-timeout S    a logger must log the launcher's probe within S (default 5; 0: no watch)\n"
          "  --retransmit-ms MS    re-send period of missing messages (default 10 in the plant, 5 in the agents)\n"
          "  --progress S          progress line every S s (default 1; 0: none)\n"
          "  --logger PATH         run-bus logger (default dat-logger; /usr/bin/lcm-logger works)\n"
          "  --log-control         also log every SENSOR/FILTER/COMMAND (not lossless at full speed)\n"
          "  --realtime            free-running: each agent on its own 1/dt timer, the plant on wall time\n"
          "  --rt-priority P       real-time mode's SCHED_FIFO priority (default 10 where permitted; 0: normal)\n"
          "  --faults SPEC         lockstep fault injection: drop=P,dup=P,reorder=P,delay=P:STEPS,seed=N\n"
          "  --kill-agent I@K      agent I kills itself at step K (the run fails naming it)\n"
          "  --restart-agent I@K   agent I is replaced at step K by a freshly initialised one (its command line\n"
          "                        checked first by the agent program, --check-only: refused, nothing starts)\n"
          "  --multi-host          allow a run bus with ttl > 0 (agents on other machines)\n"
          "Exit: 0 run completed (see dat_achieved in summary.json), 1 a process died or went silent (named),\n"
          "2 bad scenario or option (nothing started), 130 interrupted.\n",
          f);
}

/* "I@K" -> agent I, step K */
static int parse_at(const char *s, int *agent, long *step)
{
    char *end;
    errno = 0;
    long a = sil_strtol_digits(s, &end);
    if (end == s || *end != '@' || errno || a < 0 || a > INT_MAX) {
        return -1; /* (int)4294967296 would be agent 0; a number below n is checked where n is known */
    }
    const char *k = end + 1;
    long st = sil_strtol_digits(k, &end);
    if (end == k || *end || errno || st < 0) {
        return -1;
    }
    *agent = (int)a;
    *step = st;
    return 0;
}

/* real-time mode's default SCHED_FIFO priority (agents and plant) */
#define DEFAULT_RT_PRIO 10

static int valid_prio(const char *s)
{
    char *end;
    long p = sil_strtol_digits(s, &end);
    return end != s && !*end && p >= 0 && p <= 99;
}

/* Waits for the child pid (a short check of dat-sil's own, not one of the run's
 * processes) for at most seconds, and with stop_on_signal only until a signal
 * of the run's (g_signal) comes; then it is killed.  0: it ended (*st its
 * status), 1: it was killed at the limit, 2: for the signal. */
static int wait_child_for(pid_t pid, double seconds, int stop_on_signal, int *st)
{
    const double t0 = sil_now();
    pid_t w;
    while ((w = waitpid(pid, st, WNOHANG)) == 0 || (w < 0 && errno == EINTR)) {
        const int stop = stop_on_signal && g_signal;
        if (stop || sil_now() - t0 > seconds) {
            /* its process group (run_check's children have their own): a wrapper
             * script's own children too, which held our stderr open */
            if (kill(-pid, SIGKILL) != 0) {
                kill(pid, SIGKILL);
            }
            waitpid(pid, st, 0);
            return stop ? 2 : 1;
        }
        sleep_ms(1);
    }
    return 0;
}

/* Runs argv (argv[0] a path) as a short check of dat-sil's own: its stdout
 * to /dev/null, its stderr (its reason) ours, waited for by wait_child_for.
 * -1 if it could not be forked (errno), else wait_child_for's result. */
static int run_check(char *const argv[], double seconds, int *st)
{
    pid_t pid = fork();
    if (pid < 0) {
        return -1;
    }
    if (pid == 0) {
        /* a process group of its own, which is killed whole when it times out or
         * when it is done (a --bin-dir wrapper that did not exec its program left
         * that running, holding our stderr), and gone with dat-sil */
        setpgid(0, 0);
        prctl(PR_SET_PDEATHSIG, SIGKILL);
        int dn = open("/dev/null", O_WRONLY);
        if (dn >= 0) {
            dup2(dn, STDOUT_FILENO);
        }
        execv(argv[0], argv);
        fprintf(stderr, "dat-sil: cannot run %s: %s\n", argv[0], strerror(errno));
        _exit(127);
    }
    setpgid(pid, pid);
    const int r = wait_child_for(pid, seconds, 1, st);
    kill(-pid, SIGKILL); /* what the check left behind in its group (ESRCH: nothing) */
    return r;
}

/* May this process's children use SCHED_FIFO at prio?  A child tries it
 * (the launcher itself stays at normal priority); why: the reason if not. */
static int fifo_permitted(int prio, char *why, size_t len)
{
    pid_t pid = fork();
    if (pid < 0) {
        snprintf(why, len, "cannot test SCHED_FIFO: fork: %s", strerror(errno));
        return 0;
    }
    if (pid == 0) {
        char e[128];
        _exit(dtp_rt_priority(prio, e, sizeof e) == 0 ? 0 : 1);
    }
    int st = 0;
    wait_child_for(pid, 5.0, 0, &st);
    int ok = WIFEXITED(st) && WEXITSTATUS(st) == 0;
    if (!ok) {
        snprintf(why, len, "SCHED_FIFO is not permitted here");
    }
    return ok;
}

/* The directory of this executable (the default --bin-dir) into buf; -1 if unknown. */
static int own_dir(char *buf, size_t len)
{
    ssize_t l = readlink("/proc/self/exe", buf, len - 1);
    if (l <= 0) {
        return -1;
    }
    buf[l] = '\0';
    char *slash = strrchr(buf, '/');
    if (slash) {
        *slash = '\0';
    }
    return 0;
}

/* Is bin_dir another build's directory than this dat-sil's (e.g. this one is the
 * double build's and the agents the fixed build's)?  The same directory by
 * another path (a symlink, a relative path) is not. */
static int bin_dir_is_other_build(const char *bin_dir)
{
    char self[1024], own[PATH_MAX], other[PATH_MAX];
    if (!bin_dir) {
        return 0;
    }
    if (own_dir(self, sizeof self) != 0) {
        return 1; /* not known: checked as another build's, which costs one dat-scenario run */
    }
    return !realpath(self, own) || !realpath(bin_dir, other) || strcmp(own, other) != 0;
}

/* The agents and the plant of another build check their configuration in their
 * own arithmetic (alpha = 1e-5 rounds to 0 in fixed point): that build's
 * dat-scenario --check is that check, run before anything starts in place of
 * this build's (its message goes to stderr).  0: accepted; 1: there is no
 * dat-scenario in bin_dir (this build's check is to be made); -1: the reason
 * is in why (a refusal, or that it could not be run or did not end). */
#define BIN_DIR_CHECK_S 60.0
static int check_with_bin_dir(const char *bin_dir, const char *scn_path, char *why, size_t len)
{
    char scn_bin[1100];
    snprintf(scn_bin, sizeof scn_bin, "%s/dat-scenario", bin_dir);
    if (access(scn_bin, X_OK) != 0) {
        /* a directory of wrappers (a dat-agent that runs the real one in a namespace, under a
         * debugger, ...) may have none: this build's check, said so */
        fprintf(stderr, "dat-sil: note: --bin-dir %s has no dat-scenario (%s): the scenario is checked in this "
                "build's arithmetic\n", bin_dir, strerror(errno));
        return 1;
    }
    char *const argv[] = {scn_bin, (char *)"--check", (char *)scn_path, NULL};
    int st = 0;
    const int waited = run_check(argv, BIN_DIR_CHECK_S, &st);
    if (waited < 0) {
        snprintf(why, len, "cannot run %s: fork: %s", scn_bin, strerror(errno));
        return -1;
    }
    if (waited == 2 || (waited == 0 && WIFEXITED(st) && WEXITSTATUS(st) == 0)) {
        return 0; /* accepted, or a signal, which main reports */
    }
    if (waited == 1) {
        snprintf(why, len, "%s --check did not end within %.0f s", scn_bin, BIN_DIR_CHECK_S);
    } else if (WIFEXITED(st) && WEXITSTATUS(st) == 2) {
        snprintf(why, len, "the programs of --bin-dir %s (another build) refuse the scenario (their dat-scenario "
                 "--check, above)", bin_dir);
    } else {
        char how[96];
        describe_status(st, how, sizeof how);
        snprintf(why, len, "%s --check %s", scn_bin, how);
    }
    return -1;
}

#define MAX_ARGS 64

typedef struct {
    char *v[MAX_ARGS];
    int n;
} argv_t;

static void arg(argv_t *a, const char *s)
{
    if (a->n < MAX_ARGS - 1) {
        a->v[a->n++] = (char *)s;
        a->v[a->n] = NULL;
    }
}

/* the agent command line (strings live in static buffers per agent slot) */
static void agent_argv(argv_t *a, const char *agent_bin, int i, const char *run_s, const char *prefix,
                       const char *url, const char *base_s, const char *retransmit_s, int realtime,
                       int log_control, const char *faults, long kill_at, long exit_at, int rejoin)
{
    static char a_id[16], a_n[16], a_alg[8], a_p[8], a_nb[128], a_alpha[40], a_beta[40], a_gamma[40],
        a_kappa[40], a_dt[40], a_eps[40], a_ups[128], a_kill[32], a_exit[32];
    double x0[3], v0[3], r0[3], vr0[3], ups0[3];
    scenario_initial(&g_scn, i, x0, v0, r0, vr0, ups0);
    snprintf(a_id, sizeof a_id, "%d", i);
    snprintf(a_n, sizeof a_n, "%d", g_scn.n);
    snprintf(a_alg, sizeof a_alg, "%d", g_scn.algorithm);
    snprintf(a_p, sizeof a_p, "%d", g_scn.p);
    snprintf(a_alpha, sizeof a_alpha, "%.17g", g_scn.alpha);
    snprintf(a_beta, sizeof a_beta, "%.17g", g_scn.beta);
    snprintf(a_gamma, sizeof a_gamma, "%.17g", g_scn.gamma);
    snprintf(a_kappa, sizeof a_kappa, "%.17g", g_scn.algorithm == 2 ? g_scn.kappa : 0.0);
    snprintf(a_dt, sizeof a_dt, "%.17g", g_scn.dt);
    snprintf(a_eps, sizeof a_eps, "%.17g", g_scn.boundary_eps);
    fmt_list(a_nb, sizeof a_nb, g_scn.neighbors[i], g_scn.degree[i]);
    snprintf(a_ups, sizeof a_ups, "%.17g,%.17g,%.17g", ups0[0], ups0[1], ups0[2]);
    a->n = 0;
    const char *fixed[] = {agent_bin, "--id", a_id, "--n", a_n, "--algorithm", a_alg, "--p", a_p,
                           "--neighbors", a_nb, "--alpha", a_alpha, "--beta", a_beta, "--gamma", a_gamma,
                           "--kappa", a_kappa, "--dt", a_dt, "--eps", a_eps, "--upsilon0", a_ups,
                           "--run", run_s, "--prefix", prefix, "--url", url, "--port-base", base_s,
                           "--plant-timeout", g_plant_timeout_s, "--join-timeout", g_join_timeout_s};
    for (size_t k = 0; k < sizeof fixed / sizeof fixed[0]; ++k) {
        arg(a, fixed[k]);
    }
    if (retransmit_s) {
        arg(a, "--retransmit-ms");
        arg(a, retransmit_s);
    }
    if (dtp_url_ttl(url) > 0) { /* main() allowed it: --multi-host was given */
        arg(a, "--multi-host");
    }
    if (realtime) {
        arg(a, "--realtime");
    }
    if (g_rt_prio_s) {
        arg(a, "--rt-priority");
        arg(a, g_rt_prio_s);
    }
    if (log_control) {
        arg(a, "--log-control");
    }
    if (faults) {
        arg(a, "--faults");
        arg(a, faults);
    }
    if (kill_at >= 0) {
        snprintf(a_kill, sizeof a_kill, "%ld", kill_at);
        arg(a, "--kill-at-step");
        arg(a, a_kill);
    }
    if (exit_at >= 0) {
        snprintf(a_exit, sizeof a_exit, "%ld", exit_at);
        arg(a, "--exit-at-step");
        arg(a, a_exit);
    }
    if (rejoin) {
        arg(a, "--rejoin");
    }
}

/* A signal of the run's (g_signal) before anything was started: said so; 1 then. */
static int stopped_before_start(void)
{
    if (g_signal) {
        fprintf(stderr, "\ndat-sil: %s before the run started: nothing started\n", strsignal(g_signal));
    }
    return g_signal != 0;
}

/* An agent's command line checked before anything starts, by the agent
 * program itself (--check-only, exit 0 or 2 naming what it refuses): agent 0's
 * (the one a processor-in-the-loop --bin-dir replaces: dat-pil-agent refuses
 * --realtime, which it said only once the run had started) and, for
 * --restart-agent I@K, the fresh agent's (--rejoin; dat-pil-agent: a fresh
 * image waits for SENSOR(0), refused only when the restart came, with the run
 * half done). `what` names it ("agent 0", "--restart-agent 3@40"), `whose` the
 * command line ("its", "the restarted agent's"), `note` what is special in it
 * ("", "--rejoin; "). 0: accepted; 2: refused (said). */
static int check_agent_argv(argv_t *av, const char *agent_bin, int i, const char *what, const char *whose,
                            const char *note)
{
    arg(av, "--check-only");
    int st = 0;
    const int waited = run_check(av->v, 10.0, &st);
    if (waited < 0) {
        fprintf(stderr, "dat-sil: %s: cannot check %s command line: fork: %s; nothing started\n", what, whose,
                strerror(errno));
        return 2;
    }
    if (waited == 2) {
        return 0; /* a signal of the run's: main says it, nothing started */
    }
    if (waited == 1) {
        fprintf(stderr, "dat-sil: %s: %s --check-only did not answer within 10 s; nothing started\n", what, agent_bin);
        return 2;
    }
    if (!WIFEXITED(st) || WEXITSTATUS(st) != 0) {
        char how[96];
        describe_status(st, how, sizeof how);
        fprintf(stderr, "dat-sil: %s: agent %d's program %s refuses %s command line (%sit %s, above); nothing "
                        "started\n", what, i, agent_bin, whose, note, how);
        return 2;
    }
    return 0;
}

/* The run did not start (a wrong --logger, Ctrl-C while it started, a bus that
 * cannot be created): nothing but the loggers was, and nothing of the run is to
 * be left. The loggers are stopped, the buses closed (lcm_part[b] NULL: not
 * created), the partial logs go, and the output directory too when this run
 * made it (and it is empty).  The partial logs are this run's
 * (sil_claim_out_dir removed a previous run's) and hold at most dat-sil's
 * probes: with --log-control, the run bus's logger has logged its probe when
 * the control tap's fails (only empty ones went, so that one was left, and
 * with it the output directory). */
static void discard_unstarted(lcm_t *lcm_part[], char part_path[][1100], int nbus)
{
    stop_logger();
    for (int b = 0; b < nbus; ++b) {
        if (lcm_part[b]) {
            lcm_destroy(lcm_part[b]);
        }
        struct stat st;
        if (stat(part_path[b], &st) == 0 && S_ISREG(st.st_mode)) {
            unlink(part_path[b]);
        }
    }
    sil_undo_mkdirs(); /* the directory this run made for it, and its parents (none if it existed) */
}

int main(int argc, char **argv)
{
    /* closed standard fds: /dev/null, so that no file of the run becomes one */
    (void)sil_std_fds_open();
    /* a closed stdout or stderr (a pipe into head, a closed terminal) must not
     * kill the run: writes to it fail with EPIPE and the run goes on */
    signal(SIGPIPE, SIG_IGN);
    /* a file size limit (ulimit -f) makes writing the merged log fail with
     * EFBIG, which the run reports, instead of killing dat-sil mid-merge */
    signal(SIGXFSZ, SIG_IGN);
    /* Ctrl-C, SIGTERM, SIGHUP: from the first moment (before, a signal during the
     * checks of a large scenario killed dat-sil with 143 or 129 and no word); the
     * run looks at g_signal at each stage */
    sil_on_stop_signals(on_signal);
    const char *out_dir = NULL, *bin_dir = NULL, *url = "udpm://239.255.76.67:7667?ttl=0";
    const char *logger = NULL, *faults = NULL, *retransmit_s = NULL, *rt_prio_s = NULL;
    double agent_timeout = -1, progress = 1.0, logger_timeout = 5.0;
    int port_base = -1, log_control = 0, realtime = 0, multi_host = 0;
    int kill_agent = -1, restart_agent = -1;
    long kill_step = -1, restart_step = -1;
    static const struct option opts[] = {
        {"out", 1, 0, 'o'}, {"bin-dir", 1, 0, 'b'}, {"url", 1, 0, 'u'}, {"agent-timeout", 1, 0, 'T'},
        {"logger-timeout", 1, 0, 'W'},
        {"progress", 1, 0, 'p'}, {"logger", 1, 0, 'L'}, {"port-base", 1, 0, 'B'},
        {"log-control", 0, 0, 'l'}, {"multi-host", 0, 0, 'M'}, {"realtime", 0, 0, 't'}, {"rt-priority", 1, 0, 'Y'}, {"retransmit-ms", 1, 0, 'R'},
        {"faults", 1, 0, 'f'}, {"kill-agent", 1, 0, 'k'}, {"restart-agent", 1, 0, 'K'},
        {"help", 0, 0, 'h'}, {0, 0, 0, 0},
    };
    int opt;
    char err[SCN_ERR_LEN];
    unsigned char opt_seen[256] = {0};
    while ((opt = getopt_long(argc, argv, "", opts, NULL)) != -1) {
        if (sil_opt_once("dat-sil", opts, "kKf", opt, opt_seen) != 0) { /* --kill-agent, --restart-agent, --faults */
            return 2;
        }
        switch (opt) {
        case 'o': out_dir = optarg; break;
        case 'b': bin_dir = optarg; break;
        case 'u': url = optarg; break;
        case 'T':
            if (sil_opt_double("dat-sil", "--agent-timeout", optarg, 0, 1e6, &agent_timeout) != 0) { /* 0: the default */
                return 2;
            }
            if (agent_timeout > 0 && agent_timeout < 1e-3) { /* what dat-plant takes */
                fprintf(stderr, "dat-sil: --agent-timeout '%s': expected 0 (the default) or a number in 0.001..1e+06\n", optarg);
                return 2;
            }
            break;
        case 'W':
            if (sil_opt_double("dat-sil", "--logger-timeout", optarg, 0, 1e6, &logger_timeout) != 0) { /* 0: no watch */
                return 2;
            }
            break;
        case 'p':
            if (sil_opt_double("dat-sil", "--progress", optarg, 0, 1e6, &progress) != 0) { /* 0: no progress line */
                return 2;
            }
            break;
        case 'L': logger = optarg; break;
        case 'B':
            if (sil_opt_int("dat-sil", "--port-base", optarg, 1024, 65535, &port_base) != 0) {
                return 2;
            }
            break;
        case 'l': log_control = 1; break;
        case 'M': multi_host = 1; break;
        case 't': realtime = 1; break;
        case 'Y': rt_prio_s = optarg; break;
        case 'R': retransmit_s = optarg; break;
        case 'f': faults = optarg; break;
        case 'k':
            if (parse_at(optarg, &kill_agent, &kill_step) != 0) {
                fprintf(stderr, "dat-sil: --kill-agent '%s': expected AGENT@STEP\n", optarg);
                return 2;
            }
            break;
        case 'K':
            if (parse_at(optarg, &restart_agent, &restart_step) != 0) {
                fprintf(stderr, "dat-sil: --restart-agent '%s': expected AGENT@STEP\n", optarg);
                return 2;
            }
            break;
        case 'h': usage(stdout, 1); return 0;
        default: usage(stderr, 0); return 2;
        }
    }
    if (optind + 1 != argc || !out_dir) {
        usage(stderr, 0);
        return 2;
    }
    if (faults) {
        dtp_fault_t f;
        if (dtp_parse_faults(faults, &f, err, sizeof err) != 0) {
            fprintf(stderr, "dat-sil: --faults: %s\n", err);
            return 2;
        }
    }
    if (rt_prio_s && (!realtime || !valid_prio(rt_prio_s))) {
        fprintf(stderr, "dat-sil: --rt-priority needs --realtime and a priority in 0..99 (0: normal priority)\n");
        return 2;
    }
    if (realtime && (faults || kill_agent >= 0 || restart_agent >= 0)) {
        fprintf(stderr, "dat-sil: fault injection is for lockstep mode (not with --realtime)\n");
        return 2;
    }
    static char rt_default[8];
    char rt_line[256] = ""; /* printed with the run's first line, once nothing can refuse it */
    if (realtime) {
        /* real-time mode: SCHED_FIFO 10 by default when this process may use
         * it, normal priority with --rt-priority 0; one line says which */
        char why[128] = "";
        int explicit_prio = rt_prio_s != NULL;
        if (!explicit_prio) {
            snprintf(rt_default, sizeof rt_default, "%d", fifo_permitted(DEFAULT_RT_PRIO, why, sizeof why) ? DEFAULT_RT_PRIO : 0);
            rt_prio_s = rt_default;
        }
        int p = atoi(rt_prio_s);
        if (explicit_prio && p > 0 && !fifo_permitted(p, why, sizeof why)) {
            /* asked for by name, so not quietly replaced by normal priority (whose timing
             * the run would then report) */
            fprintf(stderr, "dat-sil: --rt-priority %d: %s; nothing started (SCHED_FIFO needs CAP_SYS_NICE or an "
                    "RLIMIT_RTPRIO of at least %d). --rt-priority 0 runs at normal priority; without --rt-priority "
                    "dat-sil uses SCHED_FIFO %d where it is permitted\n", p, why, p, DEFAULT_RT_PRIO);
            return 2;
        }
        if (p > 0) {
            snprintf(rt_line, sizeof rt_line,
                     "dat-sil: real-time mode: agents and plant under SCHED_FIFO priority %d (%s; --rt-priority 0: normal priority)\n",
                     p, explicit_prio ? "--rt-priority" : "default");
        } else {
            snprintf(rt_line, sizeof rt_line, "dat-sil: real-time mode: agents and plant at normal priority (SCHED_OTHER; %s)\n",
                     explicit_prio ? "--rt-priority 0" : why);
        }
        g_rt_prio_s = p > 0 ? rt_prio_s : NULL;
        rt_prio_s = g_rt_prio_s;
    }
    double retransmit_ms = 0;
    if (retransmit_s && sil_opt_double("dat-sil", "--retransmit-ms", retransmit_s, 0, 1e6, &retransmit_ms) != 0) {
        return 2;
    }
    if (retransmit_s && !(retransmit_ms >= 1)) {
        /* what dat-agent and dat-plant take: their waits are whole milliseconds, and
         * below 0.5 ms they rounded to 0, a busy poll that starved the run (0.001:
         * "agent(s) 0..9 still wait for neighbours", blamed on the agents) */
        fprintf(stderr, "dat-sil: --retransmit-ms '%s': expected a number in 1..1e+06 (ms)\n", retransmit_s);
        return 2;
    }
    const int ttl = dtp_url_ttl(url);
    if (dtp_url_port(url, err, sizeof err) < 0 || ttl < 0) {
        fprintf(stderr, "dat-sil: --url %s\n", ttl < 0 ? DTP_BAD_TTL : err);
        return 2;
    }
    if (ttl > 0 && !multi_host) {
        /* one typo or copied URL must not put the run's traffic on the network */
        fprintf(stderr, "dat-sil: --url ttl=%d would send the run's multicast off this host; nothing started "
                        "(add --multi-host if that is meant: agents on several hosts or network namespaces)\n", ttl);
        return 2;
    }
    if (ttl > 0) {
        fprintf(stderr, "dat-sil: warning: --url ttl=%d: the run's multicast leaves this host "
                        "(meant for agents on several hosts or network namespaces only)\n", ttl);
    }
    const char *scn_path = argv[optind];
    struct stat scn_st;
    if (stat(scn_path, &scn_st) == 0 && !S_ISREG(scn_st.st_mode)) {
        /* the plant (and --bin-dir's dat-scenario --check) read the file again: a pipe
         * (a <(...) process substitution, /dev/stdin) would reach them empty, after
         * the logger and the agents had started */
        if (S_ISDIR(scn_st.st_mode)) {
            fprintf(stderr, "dat-sil: %s: a directory, not a scenario file; nothing started\n", scn_path);
        } else {
            fprintf(stderr, "dat-sil: %s: not a regular file (%s); the plant reads the scenario again, so give "
                    "a file; nothing started\n", scn_path, S_ISFIFO(scn_st.st_mode) ? "a pipe"
                    : S_ISCHR(scn_st.st_mode) ? "a character device" : "a socket or device");
        }
        return 2;
    }
    if (scenario_load(scn_path, &g_scn, err, sizeof err) != 0) {
        fprintf(stderr, "%s\n", err);
        return 2;
    }
    if ((kill_agent >= g_scn.n) || (restart_agent >= g_scn.n) ||
        (kill_agent >= 0 && kill_step >= g_scn.steps) || (restart_agent >= 0 && restart_step >= g_scn.steps)) {
        fprintf(stderr, "dat-sil: --kill-agent/--restart-agent: agent must be < %d and step < %ld\n", g_scn.n,
                g_scn.steps);
        return 2;
    }
    if (kill_agent >= 0 && kill_agent == restart_agent) {
        fprintf(stderr, "dat-sil: --kill-agent and --restart-agent name the same agent\n");
        return 2;
    }
    /* every agent's configuration as its dat-agent will build it (this build's
     * arithmetic): a value it cannot hold is named with its line, before
     * anything starts */
    /* (with --bin-dir of another build, that build's check instead: below) */
    const int other_build = bin_dir_is_other_build(bin_dir);
    if (!other_build && sil_check_agent_configs(&g_scn, scn_path, err, sizeof err) != 0) {
        fprintf(stderr, "dat-sil: %s; nothing started\n", err);
        return 2;
    }
    if (plant_check_inputs(&g_scn, err, sizeof err) != 0) { /* a^r, r, v^r finite at every step */
        fprintf(stderr, "%s\n", err);
        return 2;
    }
    char bindir_buf[1024];
    if (!bin_dir) {
        /* default: the directory of this executable */
        if (own_dir(bindir_buf, sizeof bindir_buf) != 0) {
            fprintf(stderr, "dat-sil: cannot locate myself; give --bin-dir\n");
            return 2;
        }
        bin_dir = bindir_buf;
    }
    char agent_bin[1100], plant_bin[1100], logger_bin[1100];
    snprintf(agent_bin, sizeof agent_bin, "%s/dat-agent", bin_dir);
    snprintf(plant_bin, sizeof plant_bin, "%s/dat-plant", bin_dir);
    if (!logger) {
        /* dat-logger: lcm-logger's job with a deliberately large subscription
         * queue and socket buffer (sil/transport_logger.c, docs/transport.md) */
        snprintf(logger_bin, sizeof logger_bin, "%s/dat-logger", bin_dir);
        logger = logger_bin;
    }
    /* dat-logger's queue holds 10^6 messages: continued after a stop, it drains
     * its socket buffer without loss (lcm-logger's queue of 30 would not) */
    const int own_logger = logger == logger_bin;
    g_logger_flushes = own_logger;
    if (access(agent_bin, X_OK) || access(plant_bin, X_OK) || access(logger, X_OK)) {
        if (!own_logger && !access(agent_bin, X_OK) && !access(plant_bin, X_OK) && !logger[0]) {
            fprintf(stderr, "dat-sil: --logger: empty; give the logger's path, e.g. --logger /usr/bin/lcm-logger\n");
            return 2;
        }
        if (!own_logger && !access(agent_bin, X_OK) && !access(plant_bin, X_OK) && !strchr(logger, '/')) {
            /* --logger lcm-logger: a name, which is taken as a file here (PATH is not searched) */
            fprintf(stderr, "dat-sil: --logger %s: no such executable file here; give its path, e.g. "
                            "--logger /usr/bin/lcm-logger (PATH is not searched)\n", logger);
            return 2;
        }
        fprintf(stderr, "dat-sil: missing executable: %s\n",
                access(agent_bin, X_OK) ? agent_bin : access(plant_bin, X_OK) ? plant_bin : logger);
        return 2;
    }
    {
        /* a directory passes access(X_OK) (it can be searched), then cannot be run:
         * the logger's exit 127 after the start, exit 1, for what is a bad option */
        const char *progs[] = {agent_bin, plant_bin, logger};
        for (int k = 0; k < 3; ++k) {
            struct stat st;
            if (stat(progs[k], &st) == 0 && !S_ISREG(st.st_mode)) {
                fprintf(stderr, "dat-sil: %s%s is not a program (%s); nothing started\n", k == 2 && !own_logger
                        ? "--logger " : "", progs[k], S_ISDIR(st.st_mode) ? "a directory" : "not a regular file");
                return 2;
            }
        }
    }
    if (other_build) {
        char why[1400];
        const int rc = check_with_bin_dir(bin_dir, scn_path, why, sizeof why);
        if (rc < 0) {
            fprintf(stderr, "dat-sil: %s; nothing started\n", why);
            return 2;
        }
        if (rc > 0 && sil_check_agent_configs(&g_scn, scn_path, err, sizeof err) != 0) {
            fprintf(stderr, "dat-sil: %s; nothing started\n", err);
            return 2;
        }
    }
    {
        /* dat-sil's own descriptors: stdin/out/err, the inbox sockets it holds for
         * the run, and at most 6 more during a run (measured: the run bus, the
         * log it reads, the summary; n + 11 in all at n = 3, 10, 40), 11 with
         * --log-control (a second bus and log, the report pipe; n + 16), here
         * with a margin of 6.  Refused before anything is made, instead of found
         * out by an open that fails halfway (that read as a logger that did not
         * log, and left a half-made output directory) */
        struct rlimit rl;
        const int need = 3 + DTP_PORTS(g_scn.n) + (log_control ? 17 : 12);
        if (getrlimit(RLIMIT_NOFILE, &rl) == 0 && rl.rlim_cur != RLIM_INFINITY && (rlim_t)need > rl.rlim_cur &&
            (rl.rlim_max == RLIM_INFINITY || (rlim_t)need <= rl.rlim_max)) {
            /* the soft limit, up to the hard one, as a program that needs more may
             * (the run's processes inherit it) */
            const rlim_t was = rl.rlim_cur;
            rl.rlim_cur = (rlim_t)need;
            if (setrlimit(RLIMIT_NOFILE, &rl) == 0) {
                fprintf(stderr, "dat-sil: note: raised ulimit -n from %llu to %d (the run needs about that many "
                        "file descriptors)\n", (unsigned long long)was, need);
            }
        }
        if (getrlimit(RLIMIT_NOFILE, &rl) == 0 && rl.rlim_cur != RLIM_INFINITY && (rlim_t)need > rl.rlim_cur) {
            fprintf(stderr, "dat-sil: ulimit -n is %llu, and a run of n = %d%s needs about %d file descriptors in "
                    "dat-sil (the %d inbox sockets, the run bus, the logs); raise it (ulimit -n %d or more); nothing "
                    "started\n", (unsigned long long)rl.rlim_cur, g_scn.n, log_control ? " with --log-control" : "",
                    need, DTP_PORTS(g_scn.n), need);
            return 2;
        }
    }
    int run = (int)(getpid() & 0x7fffffff);
    if (port_base < 0) {
        port_base = dtp_pick_base(run, DTP_PORTS(g_scn.n));
        if (port_base < 0 && (errno == EMFILE || errno == ENFILE)) {
            const int e = errno;
            struct rlimit rl;
            char lim[32] = "unknown";
            if (getrlimit(RLIMIT_NOFILE, &rl) == 0 && rl.rlim_cur != RLIM_INFINITY) {
                snprintf(lim, sizeof lim, "%llu", (unsigned long long)rl.rlim_cur);
            }
            fprintf(stderr, "dat-sil: cannot open the %d sockets of the inboxes: %s (n = %d; ulimit -n is %s); "
                    "nothing started\n", DTP_PORTS(g_scn.n), strerror(e), g_scn.n, lim);
            return 2; /* nothing started (the output directory untouched): as a bad option */
        }
        if (port_base < 0) {
            fprintf(stderr, "dat-sil: no free block of %d ports for the inboxes: %s; nothing started\n",
                    DTP_PORTS(g_scn.n), strerror(errno));
            return 2;
        }
    } else if (port_base < 1024 || port_base + DTP_PORTS(g_scn.n) > 65536) {
        fprintf(stderr, "dat-sil: --port-base must leave room for %d ports in 1024..65535\n", DTP_PORTS(g_scn.n));
        return 2;
    } else {
        /* the user's block is reserved as a chosen one is: a block another run (or
         * program) uses is refused, as two runs sharing inboxes would reject each
         * other's messages by the thousand */
        int busy[20];
        const int nb = dtp_reserve_base(port_base, DTP_PORTS(g_scn.n), busy, 20);
        if (nb != 0) {
            char list[256] = "";
            size_t k = 0;
            for (int j = 0; j < nb && j < 20; ++j) {
                k += (size_t)snprintf(list + k, sizeof list - k, "%s%d", j ? ", " : "", busy[j]);
            }
            if (nb > 20) {
                snprintf(list + k, sizeof list - k, ", ...");
            }
            if (nb < 0) {
                fprintf(stderr, "dat-sil: --port-base %d: cannot reserve ports %d..%d: %s; nothing started\n",
                        port_base, port_base, port_base + DTP_PORTS(g_scn.n) - 1, strerror(errno));
            } else {
                fprintf(stderr, "dat-sil: --port-base %d: port(s) %s of the block %d..%d in use (another run, or "
                        "another program); nothing started (without --port-base dat-sil picks a free block)\n",
                        port_base, list, port_base, port_base + DTP_PORTS(g_scn.n) - 1);
            }
            return 2;
        }
    }
    char log_path[1100], summary_path[1100], part_path[2][1100];
    snprintf(log_path, sizeof log_path, "%s/log.lcm", out_dir);
    snprintf(part_path[0], sizeof part_path[0], "%s/.log-bus.lcm", out_dir);
    snprintf(part_path[1], sizeof part_path[1], "%s/.log-control.lcm", out_dir);
    snprintf(summary_path, sizeof summary_path, "%s/summary.json", out_dir);
    /* the directory is this run's (another run's in it is refused) and the
     * previous run's outputs go, log.lcm and derived ones (CSV, figures) too */
    if (stopped_before_start()) { /* during the checks above (a large scenario's input check takes a while) */
        return 130;
    }
    char prefix[64], chan_re[80], run_s[16], base_s[16];
    snprintf(prefix, sizeof prefix, "DAT_%d_", run);
    snprintf(chan_re, sizeof chan_re, "DAT_%d_.*", run);
    snprintf(run_s, sizeof run_s, "%d", run);
    snprintf(base_s, sizeof base_s, "%d", port_base);

    if (agent_timeout <= 0) {
        /* 1 s, longer for big swarms: 100 agent processes on 2 loaded cores
         * can leave one unscheduled for over a second (seen in make bench) */
        agent_timeout = g_scn.n / 33.0 > 1.0 ? g_scn.n / 33.0 : 1.0;
    }
    /* The agents' --plant-timeout: 5 s, or the plant's agent timeout + 2 s if
     * that is longer. While the plant waits for a silent agent, the agents
     * that have answered hear nothing from it; they must not give up before
     * the plant names the silent one (else a hung agent reads as a silent plant). */
    snprintf(g_plant_timeout_s, sizeof g_plant_timeout_s, "%g", agent_timeout + 2.0 > 5.0 ? agent_timeout + 2.0 : 5.0);
    /* The agents' --join-timeout (no message from the plant before step 0):
     * twice the plant's join timeout (10 s + 0.05 s per agent, dat-plant) + 5 s.
     * The plant names an agent that did not join first, even when the agents
     * started seconds before it (spawning 1000 of them takes that long); a
     * plant that hangs before step 0 is named after 26 s at n = 10, not 120 s. */
    snprintf(g_join_timeout_s, sizeof g_join_timeout_s, "%g", 2.0 * (10.0 + 0.05 * g_scn.n) + 5.0);
    {
        /* the command lines exactly as the agents will get them (below) */
        char what[64];
        argv_t cav;
        agent_argv(&cav, agent_bin, 0, run_s, prefix, url, base_s, retransmit_s, realtime, log_control, faults,
                   kill_agent == 0 ? kill_step : -1, restart_agent == 0 ? restart_step : -1, 0);
        if (check_agent_argv(&cav, agent_bin, 0, "agent 0", "its", "") != 0) {
            return 2;
        }
        if (restart_agent >= 0) {
            agent_argv(&cav, agent_bin, restart_agent, run_s, prefix, url, base_s, retransmit_s, realtime, log_control,
                       faults, -1, -1, 1);
            snprintf(what, sizeof what, "--restart-agent %d@%ld", restart_agent, restart_step);
            if (check_agent_argv(&cav, agent_bin, restart_agent, what, "the restarted agent's", "--rejoin; ") != 0) {
                return 2;
            }
        }
        if (stopped_before_start()) { /* during those checks */
            return 130;
        }
    }
    if (sil_claim_out_dir("dat-sil", out_dir, 1) != 0) {
        return 2;
    }
    const double run_t0 = sil_now();

    if (stopped_before_start()) { /* while the directory was taken: the one made for it goes */
        sil_undo_mkdirs();
        return 130;
    }

    char tap_url[128];
    snprintf(tap_url, sizeof tap_url, "udpm://%s:%d?ttl=%d", DTP_GROUP, DTP_PORT_TAP(port_base), dtp_url_ttl(url));
    int nbus = log_control ? 2 : 1;
    const char *bus_url[2] = {url, tap_url};
    lcm_t *lcm_part[2] = {NULL, NULL};
    for (int b = 0; b < nbus; ++b) {
        lcm_part[b] = lcm_create(bus_url[b]);
        if (!lcm_part[b]) {
            fprintf(stderr, "dat-sil: cannot create LCM on %s; nothing started\n", bus_url[b]);
            discard_unstarted(lcm_part, part_path, nbus); /* nothing of the run was written */
            return 1;
        }
    }
    fprintf(stderr, "dat-sil: %s: algorithm %d, n = %d, p = %d, %s graph, dt = %g s, %ld steps; run %d, ports %d..%d%s\n",
            g_scn.name, g_scn.algorithm, g_scn.n, g_scn.p, g_scn.graph, g_scn.dt, g_scn.steps, run, port_base,
            port_base + DTP_PORTS(g_scn.n) - 1, realtime ? ", real-time mode" : "");
    fputs(rt_line, stderr);

    /* 1. the loggers, and proof that each is receiving.  The run bus (HELLO,
     * TRUTH, EVENT) is low-rate, so its lcm-logger never falls behind; with
     * --log-control a second one records the tap port, where every process
     * sends a copy of its per-step SENSOR/FILTER/COMMAND traffic.  After the
     * run both logs are merged by time into log.lcm. */
    char lurl[2][600], lchan[120];
    snprintf(lchan, sizeof lchan, "--channel=%s", chan_re);
    for (int b = 0; b < nbus; ++b) {
        snprintf(lurl[b], sizeof lurl[b], "--lcm-url=%s", bus_url[b]);
        char *largv[] = {(char *)logger, (char *)"--quiet", (char *)"--force", (char *)"--flush-interval=10",
                         lchan, lurl[b], part_path[b], NULL};
        probe_t probe;
        int spawn_errno = 0;
        if (!g_signal && spawn(largv, KIND_LOGGER, b, NULL) < 0) {
            spawn_errno = errno ? errno : EAGAIN;
        }
        if (g_signal || spawn_errno ||
            logger_sync(lcm_part[b], prefix, run, part_path[b], 5.0, &probe, 1, 1) != 0) {
            const child_t *lg = child_of(KIND_LOGGER, b);
            if (g_signal) {
                /* Ctrl-C while the logger starts: it is stopped, nothing else is started
                 * (no summary.json: as when the logger does not start) */
                fprintf(stderr, "\ndat-sil: %s while starting the logger: stopping it; nothing else was started\n",
                        strsignal(g_signal));
                discard_unstarted(lcm_part, part_path, nbus);
                return 130;
            }
            if (spawn_errno) { /* fork failed: no logger to wait for */
                fprintf(stderr, "dat-sil: cannot start the logger (%s) for %s: %s\n", logger, lurl[b] + 10,
                        strerror(spawn_errno));
            } else if (lg && !lg->alive) { /* it exited (a wrong --logger, a log it cannot write) */
                char how[96];
                describe_status(lg->status, how, sizeof how);
                fprintf(stderr, "dat-sil: the logger (%s) %s before it logged anything on %s\n", logger, how,
                        lurl[b] + 10);
            } else {
                const char st = lg ? proc_state(lg->pid) : '?';
                fprintf(stderr, "dat-sil: the logger (%s) did not start logging %s within 5 s; it is %s\n", logger,
                        lurl[b] + 10, silent_state(st, "blocked in the kernel (state D: its disk?)",
                                                   st == 'S' ? "sleeping" : "running"));
            }
            discard_unstarted(lcm_part, part_path, nbus);
            return 1;
        }
    }

    /* 2. the agents, 3. the plant.  With --log-control each reports, when it
     * closes its endpoint, how many tap copies it sent (transport.h,
     * DTP_TAP_REPORT_ENV), into this pipe: the launcher then says how many
     * of them the control log holds. */
    int tap_report[2] = {-1, -1};
    if (log_control && pipe2(tap_report, O_CLOEXEC | O_NONBLOCK) == 0) {
        char fds[16];
        snprintf(fds, sizeof fds, "%d", tap_report[1]);
        fcntl(tap_report[1], F_SETFD, 0); /* the write end is inherited */
        g_keep_fd = tap_report[1];
        setenv(DTP_TAP_REPORT_ENV, fds, 1);
    }
    int failed = 0;
    argv_t av;
    /* a Ctrl-C or SIGTERM meanwhile: nothing more is started (the watch below stops the rest) */
    for (int i = 0; i < g_scn.n && !failed && !g_signal; ++i) {
        agent_argv(&av, agent_bin, i, run_s, prefix, url, base_s, retransmit_s, realtime, log_control, faults,
                   i == kill_agent ? kill_step : -1, i == restart_agent ? restart_step : -1, 0);
        if (spawn(av.v, KIND_AGENT, i, NULL) < 0) {
            /* summary.json says so too (the launcher's: no plant was started) */
            run_failed("start failed", "cannot start agent %d: %s", i, strerror(errno));
            failed = 1;
        }
    }
    char a_timeout[32], a_progress[32];
    snprintf(a_timeout, sizeof a_timeout, "%g", agent_timeout);
    snprintf(a_progress, sizeof a_progress, "%g", progress);
    argv_t pv = {{0}, 0};
    const char *pfixed[] = {plant_bin, scn_path, "--run", run_s, "--prefix", prefix, "--url", url,
                            "--port-base", base_s, "--out", out_dir, "--agent-timeout", a_timeout,
                            "--progress", a_progress};
    for (size_t k = 0; k < sizeof pfixed / sizeof pfixed[0]; ++k) {
        arg(&pv, pfixed[k]);
    }
    if (retransmit_s) {
        arg(&pv, "--retransmit-ms");
        arg(&pv, retransmit_s);
    }
    if (dtp_url_ttl(url) > 0) { /* main() allowed it: --multi-host was given */
        arg(&pv, "--multi-host");
    }
    if (realtime) {
        arg(&pv, "--realtime");
    }
    if (rt_prio_s) {
        arg(&pv, "--rt-priority");
        arg(&pv, rt_prio_s);
    }
    if (log_control) {
        arg(&pv, "--log-control");
    }
    if (faults) {
        arg(&pv, "--faults");
        arg(&pv, faults);
    }
    if (!failed && !g_signal && spawn(pv.v, KIND_PLANT, -1, NULL) < 0) {
        run_failed("start failed", "cannot start the plant: %s", strerror(errno));
        failed = 1;
    }

    /* 4. watch: the first unexpected exit fails the run, naming the process;
     * so does a logger that stops writing (logwatch_t) */
    int rc = failed ? 1 : 0, plant_done = 0, restarted = 0;
    struct {
        pid_t pid;
        int agent;
        double at;      /* s since the start of the run */
        double next_at; /* the next agent's exit with code 0, -1 until then */
    } early_exit = {0, -1, 0.0, -1.0};
    double plant_end = 0;
    double agents_done_at = -1; /* when the last agent exited with code 0 (-1: not all have) */
    logwatch_t watch[2];
    memset(watch, 0, sizeof watch);
    for (int b = 0; b < nbus; ++b) {
        watch[b].lcm = lcm_part[b];
        watch[b].path = part_path[b];
        snprintf(watch[b].channel, sizeof watch[b].channel, "%sEVENT", prefix);
        watch[b].next_probe = sil_now() + LOGWATCH_PERIOD_S;
    }
    while (!failed) {
        if (g_signal) {
            fprintf(stderr, "\ndat-sil: %s: stopping all processes\n", strsignal(g_signal));
            /* summary.json's error (and the log's EVENT abort) say which signal
             * (Ctrl-C, SIGTERM, SIGHUP), not only the plant's "interrupted" */
            snprintf(g_fail_msg, sizeof g_fail_msg, "dat-sil got signal %d (%s); every process was stopped",
                     (int)g_signal, strsignal(g_signal));
            g_fail_status = "interrupted";
            rc = 130;
            break;
        }
        int k = reap();
        if (k < 0) {
            if (plant_done && alive_count(0) == 0) {
                break;
            }
            int silent = -1;
            for (int b = 0; b < nbus && !plant_done && logger_timeout > 0 && silent < 0; ++b) {
                silent = logwatch_poll(&watch[b], run, logger_timeout, sil_now()) ? b : -1;
            }
            if (silent >= 0) {
                fail_silent_logger(child_of(KIND_LOGGER, silent), "the launcher's probe", part_path[silent], logger_timeout,
                                   " (--logger-timeout)", "stopping the run before its log loses messages");
                rc = 1;
                break;
            }
            if (!plant_done && agents_done_at >= 0) {
                /* every agent has exited 0 (the plant's EVENT end or abort, or
                 * wrappers before they joined, which the plant names after its
                 * join timeout): the plant must follow, with its summary, soon;
                 * without one it may still be waiting for the join */
                const double bound = access(summary_path, F_OK) == 0 ? 5.0 : strtod(g_join_timeout_s, NULL);
                const child_t *pl = child_of(KIND_PLANT, -1);
                if (pl && pl->alive && sil_now() - agents_done_at > bound) {
                    char st = proc_state(pl->pid);
                    run_failed("plant failed", "the plant (pid %d) has not exited %g s after every agent exited with "
                               "code 0; it is %s", (int)pl->pid, bound,
                               silent_state(st, "blocked in the kernel (state D)", st == 'S' ? "sleeping" : "running"));
                    rc = 1;
                    break;
                }
            }
            if (plant_done && sil_now() - plant_end > 2.0) {
                static int stopped[SCN_MAX_AGENTS];
                for (int i = 0; i < g_scn.n; ++i) {
                    stopped[i] = 1;
                }
                for (int j = 0; j < g_nchild; ++j) {
                    if (g_child[j].alive && g_child[j].kind == KIND_AGENT) {
                        stopped[g_child[j].agent] = 0;
                    }
                }
                char ids[256];
                sil_name_missing(ids, sizeof ids, stopped, g_scn.n);
                fprintf(stderr, "dat-sil: %d agent(s) did not stop within 2 s of the end (%s); killing them\n",
                        alive_count(0), ids);
                for (int j = 0; j < g_nchild; ++j) {
                    const char st = g_child[j].alive && g_child[j].kind == KIND_AGENT ? proc_state(g_child[j].pid) : 0;
                    if (state_stopped(st) || st == 'D') {
                        /* why it missed the end (in real time the plant held its last command meanwhile) */
                        char aname[64];
                        fprintf(stderr, "dat-sil: %s is %s\n", child_name(&g_child[j], aname, sizeof aname),
                                silent_state(st, "blocked in the kernel (state D)", ""));
                    }
                }
                break;
            }
            sleep_ms(plant_done ? 5 : 2);
            continue;
        }
        child_t *c = &g_child[k];
        int start_memo = -2; /* log_has_start for this exit: looked up once, when a branch below needs it */
        char name[64], how[96];
        child_name(c, name, sizeof name);
        describe_status(c->status, how, sizeof how);
        const double reaped_after = sil_now() - c->started; /* before the waits for the log below */
        if (c->kind == KIND_PLANT) {
            if (WIFEXITED(c->status) && WEXITSTATUS(c->status) == 0) {
                /* dat-plant exits 0 only after an "ok" summary: anything else (a
                 * wrapper's exit 0) fails the run now, while the log is open for
                 * the abort EVENT that says so */
                char st[64];
                summary_status(summary_path, st, sizeof st);
                if (strcmp(st, "ok") != 0) {
                    if (st[0]) {
                        run_failed("plant failed", "the plant (pid %d) exited with code 0, but its summary.json says "
                                   "status \"%s\"", (int)c->pid, st);
                    } else {
                        run_failed("plant failed", "the plant (pid %d) exited with code 0 but wrote no %s", (int)c->pid,
                                   summary_path);
                    }
                    rc = 1;
                    break;
                }
                plant_done = 1;
                plant_end = sil_now();
                continue;
            }
            if (!(WIFEXITED(c->status) && WEXITSTATUS(c->status) == 3 && plant_stopped_run(summary_path, c->pid) == 0)) {
                /* 130: the plant's code for SIGINT, SIGTERM or SIGHUP, which dat-sil had not sent */
                const int sig130 = WIFEXITED(c->status) && WEXITSTATUS(c->status) == 130;
                run_failed("plant failed", "the plant (pid %d) %s%s", (int)c->pid, how,
                           sig130 ? " (its code for SIGINT, SIGTERM or SIGHUP: a signal from outside dat-sil stopped it)"
                                  : "");
            }
            rc = 1;
            break;
        }
        if (c->kind == KIND_AGENT && WIFEXITED(c->status) && WEXITSTATUS(c->status) == 0 && !plant_done &&
            early_exit.pid == 0 && plant_has_spoken(lcm_part[0], part_path[0], prefix, run) == 0) {
            /* the first agent's exit 0, and the plant has published no start, end or
             * abort: not dat-agent's exit 0 (a --bin-dir wrapper's, another
             * program's). The plant would wait its whole join timeout (10 s + 0.05 s
             * per agent) for an agent that is already gone */
            run_failed("agent died", "%s exited with code 0 %.2f s after its start, before the run started and "
                       "with no end or abort from the plant (dat-agent exits 0 only for those)", name, reaped_after);
            rc = 1;
            break;
        }
        if (c->kind == KIND_AGENT && WIFEXITED(c->status) && WEXITSTATUS(c->status) == 0) {
            /* an agent exits 0 only on the plant's EVENT end/abort; the plant's
             * own exit status (reaped next) decides whether the run failed.
             * The first one is kept: if the run fails, it may be why (an
             * agent, or a wrapper, that exited 0 after the start) */
            if (early_exit.pid == 0) {
                early_exit.pid = c->pid;
                early_exit.agent = c->agent;
                early_exit.at = sil_now() - run_t0;
            } else if (early_exit.next_at < 0) {
                early_exit.next_at = sil_now() - run_t0;
            }
            int all_done = 1;
            for (int i = 0; i < g_scn.n; ++i) {
                const child_t *o = agent_child(i);
                all_done &= o && !o->alive && WIFEXITED(o->status) && WEXITSTATUS(o->status) == 0;
            }
            if (all_done) {
                agents_done_at = sil_now();
            }
            continue;
        }
        if (c->kind == KIND_AGENT && c->agent == restart_agent && !restarted && WIFEXITED(c->status) &&
            WEXITSTATUS(c->status) == 75 && start_once(&start_memo, part_path[0], prefix, run) != 0) {
            /* fault injection: the agent stopped at its step (so after the plant's
             * start: an exit 75 before it, e.g. a --bin-dir wrapper's, is not that
             * stop and fails the run below); a fresh one takes its place */
            restarted = 1;
            agent_argv(&av, agent_bin, c->agent, run_s, prefix, url, base_s, retransmit_s, realtime,
                       log_control, faults, -1, -1, 1);
            fprintf(stderr, "dat-sil: fault injection: restarting agent %d with fresh state at step %ld\n",
                    c->agent, restart_step);
            if (spawn(av.v, KIND_AGENT, c->agent, NULL) < 0) {
                run_failed("agent died", "cannot restart agent %d: %s", c->agent, strerror(errno));
                rc = 1;
                break;
            }
            continue;
        }
        /* dat-agent exits 3 at the earliest after the shorter of its two timeouts
         * (its own clock starts after the spawn); an exit 3 before that is not
         * dat-agent's plant timeout (a --bin-dir wrapper or another program that
         * uses code 3), and the plant must not be blamed for it */
        const double plant_to = strtod(g_plant_timeout_s, NULL), join_to = strtod(g_join_timeout_s, NULL);
        const double lived = sil_now() - c->started;
        const int too_soon_for_3 = c->kind == KIND_AGENT && lived < fmin(plant_to, join_to);
        const int code3 = WIFEXITED(c->status) && WEXITSTATUS(c->status) == 3;
        /* what the next moments say about it: the plant's end, the others' exits */
        const settle_t after = c->kind == KIND_AGENT ? settle_after(c, summary_path) : (settle_t){0, 0, 0};
        const int after_end = plant_done || after.plant_ended_ok;
        if (after.plant_reaped_failed) {
            /* the first failure is named below; this one is not lost */
            const child_t *pl = child_of(KIND_PLANT, -1);
            char phow[96];
            describe_status(pl->status, phow, sizeof phow);
            fprintf(stderr, "dat-sil: also: the plant (pid %d) %s\n", (int)pl->pid, phow);
        }
        if (c->kind == KIND_AGENT && !after_end && code3 && !too_soon_for_3 && after.plant_silent) {
            /* dat-agent's exit code 3: no message from the plant for its plant
             * timeout. The plant is alive (it has not been reaped), so it is
             * the silent one: name it as the cause, with its state. */
            const child_t *pl = child_of(KIND_PLANT, -1); /* alive: not reaped */
            char st = pl ? proc_state(pl->pid) : '?';
            const int started = start_once(&start_memo, part_path[0], prefix, run);
            char phase[200];
            snprintf(phase, sizeof phase, "%s", started > 0 ? "during the run (no message from the plant for its --plant-timeout"
                                                : started == 0 ? "before the run started (no message from the plant for its "
                                                                 "--join-timeout"
                                                               : "(no message from the plant for its --plant-timeout, or "
                                                                 "for its --join-timeout before step 0");
            run_failed("plant silent", "the plant (pid %d) went silent: %s %s %s); the plant is %s",
                    pl ? (int)pl->pid : -1, name, how, phase,
                    silent_state(st, "blocked in the kernel (state D)", "running but sends nothing"));
            rc = 1;
            break;
        }
        /* dat-agent's exit code 2: its command line was refused, before it could
         * join. The launcher does not see the join, so it says when the agent
         * exited rather than that it never joined (a wrapper may exit 2 later) */
        const int usage = c->kind == KIND_AGENT && WIFEXITED(c->status) && WEXITSTATUS(c->status) == 2;
        char when[320] = "";
        if (c->kind == KIND_AGENT && after_end) {
            snprintf(when, sizeof when, " after the end of the run (%.2f s after its start)", lived);
        } else if (usage) {
            snprintf(when, sizeof when, " %.2f s after its start (dat-agent's code for refused options, before it joins)",
                     lived);
        } else if (c->kind == KIND_AGENT) {
            const int started = start_once(&start_memo, part_path[0], prefix, run);
            snprintf(when, sizeof when, "%s", started > 0    ? " during the run"
                                              : started == 0 ? " before the run started, while the plant waited "
                                                               "for every agent to join"
                                                             : "");
            if (code3 && too_soon_for_3) {
                snprintf(when + strlen(when), sizeof when - strlen(when),
                         " (%.2f s after its start: too soon for dat-agent's plant timeout of %s s, so not its code 3)",
                         lived, g_plant_timeout_s);
            } else if (code3) {
                snprintf(when + strlen(when), sizeof when - strlen(when),
                         " (dat-agent's code for no message from the plant for its timeout, %s s, or %s s before "
                         "step 0; but the other agents did not exit so: the plant was not silent to them)",
                         g_plant_timeout_s, g_join_timeout_s);
            }
        }
        run_failed(c->kind == KIND_AGENT ? "agent died" : "logger died", "%s %s%s", name, how, when);
        rc = 1;
        break;
    }
    const double stopped_at = sil_now() - run_t0;
    stop_workers(rc == 0 ? 0.5 : 1.0);
    if (rc != 0 && g_fail_status) {
        /* the log says why the run failed, not only the plant's "interrupted"
         * (it was stopped by this launcher and cannot know why): an EVENT abort
         * of dat-sil's own, step -1, before the probe that proves it logged */
        char ch[160], why[sizeof g_fail_msg + 64];
        snprintf(ch, sizeof ch, "%sEVENT", prefix);
        snprintf(why, sizeof why, "dat-sil: %s: %s", g_fail_status, g_fail_msg);
        dat_event_t ev = {.run = run, .step = -1, .kind = (char *)"abort", .reason = why};
        dat_event_t_publish(lcm_part[0], ch, &ev);
    }
    for (int b = 0; b < nbus; ++b) {
        probe_t probe;
        int synced = logger_sync(lcm_part[b], prefix, run, part_path[b], 2.0, &probe, 0, 1) == 0;
        child_t *lg = child_of(KIND_LOGGER, b);
        if (!synced && rc == 0 && own_logger && lg && lg->alive && state_stopped(proc_state(lg->pid))) {
            /* A logger stopped (SIGSTOP, a debugger) drains nothing, so its socket
             * buffer only fills: if a probe sent while it was stopped reaches the
             * log once it is continued, nothing sent before it was dropped. New
             * probes would prove nothing here, so only the old one is looked for. */
            char lname[64];
            kill(lg->pid, SIGCONT);
            for (double t0 = sil_now(); !synced && sil_now() - t0 < 5.0; sleep_ms(20)) {
                synced = log_scan(part_path[b], &probe.from, probe.token);
            }
            fprintf(stderr, "dat-sil: %s was stopped at the end of the run; continued, it %s\n",
                    child_name(lg, lname, sizeof lname),
                    synced ? "logged the probe sent while it was stopped, so the log has everything before it"
                           : "did not log the probe sent while it was stopped within 5 s");
        }
        if (!synced && rc == 0) {
            /* as the watch during the run names it (a logger stopped in the
             * run's last --logger-timeout is only found here); a logger that
             * died (reaped by stop_workers, or a zombie still) is named so */
            if (lg && lg->alive && proc_state(lg->pid) == 'Z') {
                int ws;
                if (waitpid(lg->pid, &ws, 0) == lg->pid) {
                    lg->alive = 0;
                    lg->status = ws;
                }
            }
            if (lg && !lg->alive) {
                char lname[64], lhow[96];
                describe_status(lg->status, lhow, sizeof lhow);
                run_failed("logger died", "%s %s before the end of the run; the log misses messages of the run",
                           child_name(lg, lname, sizeof lname), lhow);
            } else {
                fail_silent_logger(lg, "the end-of-run probe", part_path[b], 2.0, "",
                                   "the log misses messages of the run");
            }
            rc = 1;
        }
    }
    const child_t *lbad = stop_logger();
    if (lbad) {
        char lname[64], lhow[96];
        child_name(lbad, lname, sizeof lname);
        describe_status(lbad->status, lhow, sizeof lhow);
        if (rc == 0) {
            run_failed("log incomplete", "%s %s when stopped at the end of the run (its messages above); the log may "
                       "miss messages of the run", lname, lhow);
            rc = 1;
        } else {
            fprintf(stderr, "dat-sil: also: %s %s when stopped\n", lname, lhow);
        }
    }
    for (int b = 0; b < nbus; ++b) {
        lcm_destroy(lcm_part[b]);
    }
    ctl_count_t ctl;
    int merged = merge_logs(nbus, part_path, log_path, &ctl);
    if (merged != 0 && nbus == 1 && access(part_path[0], F_OK) == 0 && rename(part_path[0], log_path) == 0) {
        /* the run bus alone, not in time order, and no room for a sorted copy */
        fprintf(stderr, "dat-sil: log.lcm is in the order the logger received its events, not sorted by their "
                        "timestamps (cannot write a sorted copy: %s)\n", strerror(errno));
        merged = 0;
    }
    if (merged != 0) {
        const int e = errno;
        run_failed("log incomplete", "cannot write %s (%s); the run's log is left in %s%s%s", log_path, strerror(e),
                   part_path[0], nbus == 2 ? " and " : "", nbus == 2 ? part_path[1] : "");
        rc = 1;
    }
    char ctl_json[512] = "";
    if (log_control) {
        ctl_json_and_warn(tap_report, &ctl, merged == 0, ctl_json, sizeof ctl_json);
    }
    if (rc != 0 && g_fail_status) {
        if (access(summary_path, F_OK) == 0) {
            summary_mark_failed(summary_path, g_fail_status, g_fail_msg);
        } else {
            summary_write_launcher(summary_path, run, g_fail_status, g_fail_msg, realtime, sil_now() - run_t0);
        }
    }
    if (ctl_json[0]) {
        summary_add_field(summary_path, "control_log", ctl_json);
    }
    if (rc != 0) {
        const double next = early_exit.next_at >= 0 ? early_exit.next_at : stopped_at;
        if (early_exit.pid != 0 && next - early_exit.at > 0.5) {
            /* alone, long before the next agent's exit (on the plant's EVENT
             * abort every agent exits within milliseconds of the others, also
             * when a real-time plant then waits for their statistics): maybe
             * the cause, which the plant names only as silent */
            fprintf(stderr, "dat-sil: note: agent %d (pid %d) exited with code 0 %.2f s after the start, %.2f s before "
                    "the run stopped\n", early_exit.agent, (int)early_exit.pid, early_exit.at,
                    stopped_at - early_exit.at);
        }
        fprintf(stderr, "dat-sil: outputs so far in %s%s\n", out_dir,
                merged == 0 ? " (log.lcm is closed and readable)" : "");
    }
    return rc;
}
