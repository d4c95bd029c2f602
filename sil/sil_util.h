/* sil_util.h - small helpers shared by the SIL programs (host only). */
#ifndef SIL_UTIL_H
#define SIL_UTIL_H

#include <stdio.h>

/* Monotonic clock in seconds. */
double sil_now(void);

/* mkdir -p; returns 0 or -1 (errno set). */
int sil_mkdirs(const char *path);

/* Writes s as a JSON string literal (with quotes). */
void sil_json_string(FILE *f, const char *s);

/* Writes a double as JSON (non-finite values become null). */
void sil_json_double(FILE *f, double v);

#endif /* SIL_UTIL_H */
