/*
 * scenario.h - the SIL scenario file: parse, validate, evaluate.
 *
 * Format (documented in README.md, "Scenario files"): one `key = value` per
 * line, `#` starts a comment.  Every error is reported as "file:line: message"
 * and parsing stops at the first one.
 */
#ifndef SIL_SCENARIO_H
#define SIL_SCENARIO_H

#include <stddef.h>
#include <stdint.h>

#include "expr.h"

#define SCN_MAX_AGENTS 1000
#define SCN_MAX_DIM 3
#define SCN_MAX_DEGREE 8 /* = the firmware's DAT_MAX_NEIGHBORS default */
#define SCN_MAX_EDGES 8000
#define SCN_ERR_LEN 512

typedef struct {
    int a, b; /* undirected edge a-b, 0-based agent ids */
} scn_edge_t;

typedef struct {
    char path[512];       /* the file it came from */
    char name[128];       /* scenario name (key `name`, default: file basename without .scn) */
    int algorithm;        /* 1 or 2 */
    int n;                /* agents */
    int p;                /* dimension */
    char graph[16];       /* "ring", "path", "complete", "star" or "edges" */
    int num_edges;
    scn_edge_t edges[SCN_MAX_EDGES];
    int degree[SCN_MAX_AGENTS];
    int neighbors[SCN_MAX_AGENTS][SCN_MAX_DEGREE]; /* sorted ascending */
    double alpha, beta, gamma, kappa;
    double dt;            /* control period, s (default 0.001) */
    double duration;      /* s (default 20) */
    long steps;           /* round(duration / dt) */
    int truth_every;      /* publish TRUTH every this many steps (default 10) */
    double error_window;  /* s, the final window of max_pos_err / max_vel_err (default 5) */
    double pos_tol;       /* dat_achieved needs max_pos_err <= pos_tol (default 1e-2) */
    double vel_tol;       /* ... and max_vel_err <= vel_tol (default 1e-1) */
    double boundary_eps;  /* 0 = exact sgn (default) */
    int upsilon0_w0;      /* upsilon0 = w0: ups_i(0) = alpha sum_j (x_i(0) - x_j(0)), w_i(0) = 0
                             (scenario_initial); 0: the upsilon0 expressions (default 0) */
    int inputs_continuous; /* key inputs: 0 = held (default): r_i, v_i^r are integrated from
                              a_i^r(t_k) held over each period; 1 = continuous: from a_i^r(t)
                              at every instant (plant.h) */
    /* Per-component expressions; x0..upsilon0 in (i, n), ar in (t, i, n). */
    expr_t x0[SCN_MAX_DIM], v0[SCN_MAX_DIM], r0[SCN_MAX_DIM], vr0[SCN_MAX_DIM];
    expr_t upsilon0[SCN_MAX_DIM], ar[SCN_MAX_DIM];
    int line_of_key[32];  /* where each key was set (0 = default), see scenario.c */
} scenario_t;

/* Parses and validates a scenario file.  Returns 0, or -1 with "file:line: message"
 * (or "file: message" where no line applies) in err. */
int scenario_load(const char *path, scenario_t *scn, char *err, size_t errlen);

/* Parses from a buffer (for tests and fuzzing); `path` is only used in messages. */
int scenario_parse(const char *path, const char *text, size_t len, scenario_t *scn,
                   char *err, size_t errlen);

/* The input model as the key inputs writes it: "held" or "continuous". */
const char *scenario_inputs_name(const scenario_t *scn);

/* The line of the file that set key (its name as written in a scenario file),
 * 0 where it kept its default or the name is not a key. */
int scenario_key_line(const scenario_t *scn, const char *key);

/* Evaluates agent i's (0-based) initial conditions and input acceleration. */
void scenario_initial(const scenario_t *scn, int i, double x0[SCN_MAX_DIM], double v0[SCN_MAX_DIM],
                      double r0[SCN_MAX_DIM], double vr0[SCN_MAX_DIM], double ups0[SCN_MAX_DIM]);
void scenario_ar(const scenario_t *scn, int i, double t, double ar[SCN_MAX_DIM]);
/* Component d of a_i^r(t) for agents i = 0..n-1 at once, into out[0..n);
 * equal to scenario_ar value by value (0 for d >= p). */
void scenario_ar_component(const scenario_t *scn, int d, double t, double *out);

#endif /* SIL_SCENARIO_H */
