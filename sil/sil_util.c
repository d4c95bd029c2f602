/* sil_util.c - see sil_util.h */
#include "sil_util.h"
#include "numtext.h"

#include <errno.h>
#include <getopt.h>
#include <fcntl.h>
#include <math.h>
#include <signal.h>
#include <stdlib.h>
#include <string.h>
#include <sys/file.h>
#include <sys/stat.h>
#include <time.h>
#include <unistd.h>

double sil_now(void)
{
    struct timespec ts;
    clock_gettime(CLOCK_MONOTONIC, &ts);
    return (double)ts.tv_sec + 1e-9 * (double)ts.tv_nsec;
}

/* The directories the last sil_mkdirs made, deepest last (for sil_undo_mkdirs):
 * ends in buf, each an offset of its '\0' in g_made_path. */
static char g_made_path[1024];
static size_t g_made_end[64];
static int g_made;

static void made(const char *buf, size_t len)
{
    if (g_made < (int)(sizeof g_made_end / sizeof g_made_end[0])) {
        memcpy(g_made_path, buf, len + 1);
        g_made_end[g_made++] = len;
    }
}

int sil_opt_once(const char *prog, const struct option *opts, const char *once, int val, unsigned char seen[256])
{
    if (val <= 0 || val > 255 || !strchr(once, val)) {
        return 0;
    }
    for (const struct option *o = opts; o->name; ++o) {
        if (o->val == val && o->has_arg != no_argument) {
            if (seen[val]) {
                fprintf(stderr, "%s: --%s given twice; give it once\n", prog, o->name);
                return -1;
            }
            seen[val] = 1;
            return 0;
        }
    }
    return 0;
}

void sil_undo_mkdirs(void)
{
    const int e = errno;
    while (g_made > 0) {
        g_made_path[g_made_end[--g_made]] = '\0';
        if (rmdir(g_made_path) != 0 && errno != ENOENT) { /* not empty (a file in it): it stays, and so do its parents */
            g_made = 0;
        }
    }
    errno = e;
}

int sil_mkdirs(const char *path)
{
    char buf[1024];
    size_t len = strlen(path);
    g_made = 0;
    if (len == 0 || len >= sizeof buf) {
        errno = ENAMETOOLONG;
        return -1;
    }
    memcpy(buf, path, len + 1);
    for (char *p = buf + 1; *p; ++p) {
        if (*p == '/') {
            *p = '\0';
            if (mkdir(buf, 0777) == 0) {
                made(buf, (size_t)(p - buf));
            } else if (errno != EEXIST) {
                sil_undo_mkdirs();
                return -1;
            }
            *p = '/';
        }
    }
    if (mkdir(buf, 0777) == 0) {
        made(buf, len);
    } else if (errno != EEXIST) {
        sil_undo_mkdirs();
        return -1;
    }
    struct stat st; /* an existing path must be a directory, not a file */
    if (stat(buf, &st) != 0) {
        return -1;
    }
    if (!S_ISDIR(st.st_mode)) {
        errno = ENOTDIR;
        return -1;
    }
    return 0;
}

void sil_json_string(FILE *f, const char *s)
{
    fputc('"', f);
    for (; *s; ++s) {
        unsigned char c = (unsigned char)*s;
        if (c == '"' || c == '\\') {
            fprintf(f, "\\%c", c);
        } else if (c < 0x20) {
            fprintf(f, "\\u%04x", c);
        } else {
            fputc(c, f);
        }
    }
    fputc('"', f);
}

void sil_json_double(FILE *f, double v)
{
    if (isfinite(v)) {
        fprintf(f, "%.17g", v);
    } else {
        fputs("null", f);
    }
}

/* the whole of text is one number a double holds: 0; -1 if not a number or beyond the
 * double range; -2 if below the smallest normal double (refused, as the scenario
 * files refuse it, scenario.c parse_double), with the message said here */
static int whole_double(const char *prog, const char *opt, const char *text, double *v)
{
    if (!sil_is_decimal(text)) { /* as the scenario files (numtext.h) */
        return -1;
    }
    char *end;
    errno = 0;
    *v = strtod(text, &end);
    if (end == text || *end != '\0') {
        return -1;
    }
    if (errno == ERANGE && fabs(*v) < 1.0) {
        fprintf(stderr, "%s: %s '%s': below the smallest normal double, 2.2250738585072014e-308\n", prog, opt, text);
        return -2;
    }
    return errno != 0 ? -1 : 0;
}

int sil_opt_double(const char *prog, const char *opt, const char *text, double lo, double hi, double *out)
{
    double v;
    const int r = whole_double(prog, opt, text, &v);
    if (r == -2) {
        return -1;
    }
    if (r != 0 || !(v >= lo && v <= hi)) {
        fprintf(stderr, "%s: %s '%s': expected a number in %g..%g\n", prog, opt, text, lo, hi);
        return -1;
    }
    *out = v;
    return 0;
}

int sil_opt_long(const char *prog, const char *opt, const char *text, long lo, long hi, long *out)
{
    char *end;
    errno = 0;
    const long v = sil_strtol_digits(text, &end);
    if (end == text || *end != '\0' || errno != 0 || v < lo || v > hi) {
        fprintf(stderr, "%s: %s '%s': expected an integer in %ld..%ld\n", prog, opt, text, lo, hi);
        return -1;
    }
    *out = v;
    return 0;
}

int sil_opt_int(const char *prog, const char *opt, const char *text, long lo, long hi, int *out)
{
    long v;
    if (sil_opt_long(prog, opt, text, lo, hi, &v) != 0) {
        return -1;
    }
    *out = (int)v;
    return 0;
}

int sil_opt_finite(const char *prog, const char *opt, const char *text, double *out)
{
    double v;
    const int r = whole_double(prog, opt, text, &v);
    if (r == -2) {
        return -1;
    }
    if (r != 0 || !isfinite(v)) {
        fprintf(stderr, "%s: %s '%s': expected a finite number\n", prog, opt, text);
        return -1;
    }
    *out = v;
    return 0;
}

void sil_name_missing(char *buf, size_t len, const int *have, int n)
{
    size_t k = 0;
    int shown = 0;
    buf[0] = '\0';
    for (int i = 0; i < n && k + 16 < len; ++i) {
        if (!have[i]) {
            if (shown == 20) { /* a 21st: ", ..." (after exactly 20 there is none to hint at) */
                snprintf(buf + k, len - k, ", ...");
                break;
            }
            k += (size_t)snprintf(buf + k, len - k, "%s%d", shown ? ", " : "", i);
            shown++;
        }
    }
}

/* sil_claim_out_dir's list (log.lcm apart); the CSV and the figures are
 * what make sil and make batch derive from the log (dat-export, dat-plot) */
static const char *const run_outputs[] = {".log-bus.lcm", ".log-control.lcm", "summary.json", "summary.json.tmp",
                                          "trajectory.csv", "positions.png", "velocities.png", "tracking_error.png",
                                          "filter.png", "control.png", "positions.pdf", "velocities.pdf",
                                          "tracking_error.pdf", "filter.pdf", "control.pdf", NULL}; /* dat-plot [--pdf] */

/* DAT_OUT_LOCK_FD=N: descriptor N is open on dir and its caller (make sil's
 * recipe) holds the directory's lock through it, for the run and for what it
 * does with the outputs afterwards.  flock through that open file succeeds
 * where a new open() of dir would conflict with the caller's lock.  The
 * variable is removed (the run's processes do not see it) and N is not
 * passed on to them.  -1 if unset, not a number or not an open descriptor. */
static int passed_lock_fd(void)
{
    const char *v = getenv("DAT_OUT_LOCK_FD");
    if (!v || !*v) {
        return -1;
    }
    char *end;
    errno = 0;
    long fd = strtol(v, &end, 10);
    unsetenv("DAT_OUT_LOCK_FD");
    if (*end || errno || fd < 0 || fd > 65535 || fcntl((int)fd, F_SETFD, FD_CLOEXEC) != 0) {
        return -1;
    }
    return (int)fd;
}

static int same_file(int fd, int other)
{
    struct stat a, b;
    return fstat(fd, &a) == 0 && fstat(other, &b) == 0 && a.st_dev == b.st_dev && a.st_ino == b.st_ino;
}

static int remove_previous(const char *prog, const char *dir, const char *name)
{
    char path[1200];
    snprintf(path, sizeof path, "%s/%s", dir, name);
    if (unlink(path) != 0 && errno != ENOENT) {
        fprintf(stderr, "%s: cannot remove the previous %s: %s; nothing started\n", prog, path, strerror(errno));
        return -1;
    }
    return 0;
}

static int claim_out_dir(const char *prog, const char *dir, int remove_log);
static int g_locked_by_other; /* claim_out_dir found the directory locked by another run */

int sil_claim_out_dir(const char *prog, const char *dir, int remove_log)
{
    const int r = claim_out_dir(prog, dir, remove_log);
    if (r != 0 && !g_locked_by_other) {
        /* refused: no directory of this run's is left (a path too long, not writable);
         * but one another run holds is that run's, even if this one made it first */
        sil_undo_mkdirs();
    }
    return r;
}

static int claim_out_dir(const char *prog, const char *dir, int remove_log)
{
    const int passed = passed_lock_fd();
    if (dir[0] == '\0') {
        fprintf(stderr, "%s: --out is empty: give the run's directory; nothing started\n", prog);
        return 2;
    }
    if (sil_mkdirs(dir) != 0) {
        fprintf(stderr, "%s: cannot create %s: %s; nothing started\n", prog, dir, strerror(errno));
        return 2;
    }
    /* the lock is on the directory itself: no file to leave behind or to be
     * another user's, and anyone who may read the directory can take it.
     * Never closed: it is the process's until it exits (not inherited by the
     * programs it starts: O_CLOEXEC). */
    int fd = open(dir, O_RDONLY | O_DIRECTORY | O_CLOEXEC);
    if (fd < 0) {
        fprintf(stderr, "%s: cannot open %s: %s; nothing started\n", prog, dir, strerror(errno));
        return 2;
    }
    int locked = flock(fd, LOCK_EX | LOCK_NB) == 0;
    int e = locked ? 0 : errno;
    if (!locked && e == EWOULDBLOCK && passed >= 0 && same_file(passed, fd)) {
        /* held: by the caller through the descriptor it passed (then this
         * succeeds), or by another run (then it fails too) */
        locked = flock(passed, LOCK_EX | LOCK_NB) == 0;
        e = locked ? 0 : errno;
    }
    if (!locked) {
        if (e == EWOULDBLOCK) {
            g_locked_by_other = 1;
            fprintf(stderr, "%s: %s is in use by another run (a dat-sil or dat-batch writes into it); nothing started\n",
                    prog, dir);
        } else {
            fprintf(stderr, "%s: cannot lock %s: %s; nothing started\n", prog, dir, strerror(e));
        }
        close(fd);
        return 2;
    }
    /* a directory this user cannot write in (another user's, a read-only
     * mount) would fail the run after its start, at the first log write:
     * found here with a file made and removed again */
    char probe[1100];
    if (snprintf(probe, sizeof probe, "%s/.dat-write-probe-XXXXXX", dir) >= (int)sizeof probe) {
        fprintf(stderr, "%s: %s: the path is too long (at most %zu characters); nothing started\n", prog, dir,
                sizeof probe - 40);
        close(fd);
        return 2;
    }
    const int pfd = mkostemp(probe, O_CLOEXEC); /* a unique name: a stale probe of a crashed run is no obstacle */
    if (pfd < 0) {
        fprintf(stderr, "%s: cannot write in %s: %s; nothing started\n", prog, dir, strerror(errno));
        close(fd);
        return 2;
    }
    close(pfd);
    unlink(probe);
    /* the previous run's outputs go first; one that cannot be removed (a
     * directory of that name, no permission) would be left to fail the run at
     * its end, or be taken for this run's */
    if (remove_log && remove_previous(prog, dir, "log.lcm") != 0) {
        return 2;
    }
    for (int k = 0; run_outputs[k]; ++k) {
        if (remove_previous(prog, dir, run_outputs[k]) != 0) {
            return 2;
        }
    }
    return 0;
}

int sil_std_fds_open(void)
{
    int closed = 0;
    for (int fd = 0; fd <= 2; ++fd) {
        if (fcntl(fd, F_GETFD) < 0 && errno == EBADF) {
            closed |= 1 << fd;
        }
    }
    for (;;) {
        const int fd = open("/dev/null", O_RDWR);
        if (fd < 0) {
            break;
        }
        if (fd > 2) {
            close(fd);
            break;
        }
    }
    return closed;
}

void sil_on_stop_signals(void (*handler)(int))
{
    struct sigaction sa;
    memset(&sa, 0, sizeof sa);
    sa.sa_handler = handler;
    sigaction(SIGINT, &sa, NULL);
    sigaction(SIGTERM, &sa, NULL);
    sigaction(SIGHUP, &sa, NULL);
}

int sil_parse_list(const char *s, double *out, int max)
{
    int n = 0;
    while (*s) {
        char *end;
        errno = 0;
        const size_t span = sil_decimal_span(s); /* decimal only, as the options' numbers */
        double v = strtod(s, &end);
        if (span == 0 || end != s + span || errno || n >= max) {
            return -1;
        }
        out[n++] = v;
        s = end;
        if (*s == ',' && s[1]) { /* "1,": an empty last entry, as "1,,2" */
            s++;
        } else if (*s) {
            return -1;
        }
    }
    return n;
}

int sil_parse_ids(const char *s, double *out, int max)
{
    if (s[strspn(s, "0123456789,")] != '\0') { /* an id as --id takes it: digits */
        return -1;
    }
    const int n = sil_parse_list(s, out, max);
    for (int j = 0; j < n; ++j) {
        if (out[j] > 65535.0) { /* as --id; 4294967297 would not fit an int32_t */
            return -1;
        }
    }
    return n;
}

char sil_proc_state(int pid)
{
    char path[64], buf[512];
    snprintf(path, sizeof path, "/proc/%d/stat", pid);
    FILE *f = fopen(path, "r");
    if (!f) {
        return '?';
    }
    size_t len = fread(buf, 1, sizeof buf - 1, f);
    fclose(f);
    buf[len] = 0;
    const char *rp = strrchr(buf, ')'); /* the command name may hold spaces and ')' */
    return rp && rp[1] == ' ' && rp[2] ? rp[2] : '?';
}
