/* sil_util.c - see sil_util.h */
#include "sil_util.h"

#include <errno.h>
#include <math.h>
#include <stdlib.h>
#include <string.h>
#include <sys/stat.h>
#include <time.h>

double sil_now(void)
{
    struct timespec ts;
    clock_gettime(CLOCK_MONOTONIC, &ts);
    return (double)ts.tv_sec + 1e-9 * (double)ts.tv_nsec;
}

int sil_mkdirs(const char *path)
{
    char buf[1024];
    size_t len = strlen(path);
    if (len == 0 || len >= sizeof buf) {
        errno = ENAMETOOLONG;
        return -1;
    }
    memcpy(buf, path, len + 1);
    for (char *p = buf + 1; *p; ++p) {
        if (*p == '/') {
            *p = '\0';
            if (mkdir(buf, 0777) != 0 && errno != EEXIST) {
                return -1;
            }
            *p = '/';
        }
    }
    if (mkdir(buf, 0777) != 0 && errno != EEXIST) {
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

/* the whole of text is one number (no overflow): 0, else -1 */
static int whole_double(const char *text, double *v)
{
    char *end;
    errno = 0;
    *v = strtod(text, &end);
    return end == text || *end != '\0' || errno != 0 ? -1 : 0;
}

int sil_opt_double(const char *prog, const char *opt, const char *text, double lo, double hi, double *out)
{
    double v;
    if (whole_double(text, &v) != 0 || !(v >= lo && v <= hi)) {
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
    const long v = strtol(text, &end, 10);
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
    if (whole_double(text, &v) != 0 || !isfinite(v)) {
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
            k += (size_t)snprintf(buf + k, len - k, "%s%d", shown ? ", " : "", i);
            if (++shown >= 20) {
                snprintf(buf + k, len - k, ", ...");
                break;
            }
        }
    }
}
