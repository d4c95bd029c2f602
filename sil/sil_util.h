/* sil_util.h - small helpers shared by the SIL programs (host only). */
#ifndef SIL_UTIL_H
#define SIL_UTIL_H

#include <stdio.h>

/* Monotonic clock in seconds. */
double sil_now(void);

/* mkdir -p; returns 0 or -1 (errno set; ENOTDIR if path exists but is not a
 * directory). */
int sil_mkdirs(const char *path);

/* An option of `once` (getopt_long vals, e.g. "kK") given a second time:
 * "PROG: --NAME given twice; give it once" on stderr and -1; 0 otherwise.
 * For the options whose repeats a user would expect to add up (two
 * --kill-agent) but that hold one value; any other repeated option keeps the
 * convention that the last one counts (make sil's SIL_ARGS overrides the
 * --bin-dir it passes).  seen: 256 flags, zeroed by the caller. */
struct option;
int sil_opt_once(const char *prog, const struct option *opts, const char *once, int val, unsigned char seen[256]);

/* Removes the directories the last sil_mkdirs made (deepest first, each only
 * if empty): a run refused after it made its --out leaves no directory. */
void sil_undo_mkdirs(void);

/* Writes s as a JSON string literal (with quotes). */
void sil_json_string(FILE *f, const char *s);

/* Writes a double as JSON (non-finite values become null). */
void sil_json_double(FILE *f, double v);

/* Strict numbers from the command line, so that a typo is an error instead
 * of a silent 0 (what atoi/strtod would make of "abc", "1x" or "12ab"): the
 * whole of text must be a number in lo..hi, else
 *   "PROG: OPT 'TEXT': expected a number in LO..HI"   (sil_opt_double)
 *   "PROG: OPT 'TEXT': expected an integer in LO..HI" (sil_opt_long)
 * goes to stderr and the result is -1 (*out untouched); 0 on success. */
int sil_opt_double(const char *prog, const char *opt, const char *text, double lo, double hi, double *out);

/* A comma-separated list of decimal numbers ("1,9", "0,0,0"; no spaces, no 0x, inf or nan) into out[0..max-1]:
 * their count, or -1 for an empty entry, a non-number, an out-of-range value or
 * more than max of them. */
int sil_parse_list(const char *s, double *out, int max);

/* A comma-separated list of agent ids ("0,2"): digits only, each in 0..65535, as
 * --id takes one; their count, or -1 as sil_parse_list. */
int sil_parse_ids(const char *s, double *out, int max);

/* The state letter of process pid from /proc/pid/stat ('R', 'S', 'D', 'T',
 * 'Z', ...), or '?' if it cannot be read. */
char sil_proc_state(int pid);
int sil_opt_long(const char *prog, const char *opt, const char *text, long lo, long hi, long *out);
/* sil_opt_long into an int (lo..hi within int's range) */
int sil_opt_int(const char *prog, const char *opt, const char *text, long lo, long hi, int *out);
/* The same for any finite number ("expected a finite number"): the caller's
 * own checks (e.g. dat_init's for gains) then say what it must be. */
int sil_opt_finite(const char *prog, const char *opt, const char *text, double *out);

/* "0, 3, 7": the agents i < n with !have[i], comma-separated, at most 20 of
 * them (then ", ..." if there are more), into buf ("" if none). */
void sil_name_missing(char *buf, size_t len, const int *have, int n);

/* Takes DIR (--out) for this run: creates it (mkdir -p), takes an exclusive
 * lock on the directory itself (flock, held until the process exits) and
 * removes the previous run's outputs there: summary.json (and a killed
 * run's summary.json.tmp), dat-sil's part logs .log-bus.lcm and
 * .log-control.lcm (left by a killed dat-sil), what is made from the log
 * afterwards (dat-export's trajectory.csv, dat-plot's figures), and log.lcm
 * if remove_log.  A directory in use by another run (dat-sil or dat-batch)
 * or an output that cannot be removed is refused with "PROG: ...; nothing
 * started" on stderr.  Returns 0, or 2 (bad output directory). */
int sil_claim_out_dir(const char *prog, const char *dir, int remove_log);

/* Opens /dev/null on each of fds 0, 1, 2 that is closed (`prog <&- >&- 2>&-`),
 * so that the files a run opens cannot become its stdin, stdout or stderr
 * (and receive its messages). Returns a bit mask of the fds that were closed
 * (bit 1: stdout). Call first in main. */
int sil_std_fds_open(void);

/* The stop signals of the programs (Ctrl-C SIGINT, SIGTERM, SIGHUP of a closed
 * terminal) all to `handler` (or SIG_DFL), with sigaction and no flags: a
 * blocking call returns with EINTR, so the program sees its flag at once. */
void sil_on_stop_signals(void (*handler)(int));

#endif /* SIL_UTIL_H */
