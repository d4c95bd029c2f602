/* scenario.c - see scenario.h; the format is documented in README.md. */
#include "scenario.h"
#include "numtext.h"

#include <ctype.h>
#include <errno.h>
#include <math.h>
#include <stdarg.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

enum {
    K_NAME, K_ALGORITHM, K_N, K_P, K_GRAPH, K_EDGES, K_NEIGHBORS, K_ALPHA, K_BETA, K_GAMMA,
    K_KAPPA, K_DT, K_DURATION, K_TRUTH_EVERY, K_ERROR_WINDOW, K_POS_TOL, K_VEL_TOL,
    K_BOUNDARY_EPS, K_X0, K_V0, K_R0, K_VR0, K_UPSILON0, K_AR, K_INPUTS, K_COUNT
};

static const char *const key_names[K_COUNT] = {
    "name", "algorithm", "n", "p", "graph", "edges", "neighbors", "alpha", "beta", "gamma",
    "kappa", "dt", "duration", "truth_every", "error_window", "pos_tol", "vel_tol",
    "boundary_eps", "x0", "v0", "r0", "vr0", "upsilon0", "ar", "inputs",
};

#define SCN_MAX_FILE (1 << 20)
#define SCN_MAX_LINE 4096

typedef struct {
    const char *path;
    char *err;
    size_t errlen;
    int failed;
    /* per-expression-key component count and line, checked once p is known */
    int ncomp[K_COUNT];
    /* neighbour lists as written (graph = lists): -1 terminated, with their lines */
    int lists_given;
    int list_line[SCN_MAX_AGENTS];
    int list_len[SCN_MAX_AGENTS];
    int list[SCN_MAX_AGENTS][SCN_MAX_DEGREE + 1];
    int edge_line[SCN_MAX_EDGES];
    int last_line;
} ctx_t;

/* Copies src to dst[0..dstlen) with every byte that is not printable ASCII
 * (control characters, CR, tab, DEL, bytes >= 0x80: Latin-1, UTF-8) written as
 * \xNN, so that a message quoting the file is one clean line; cut at a whole
 * character (an escape is never split). */
static void escape_bytes(char *dst, size_t dstlen, const char *src)
{
    if (dstlen == 0) {
        return;
    }
    size_t o = 0;
    for (const unsigned char *q = (const unsigned char *)src; *q; ++q) {
        char one[5];
        size_t l = 1;
        if (*q >= 0x20 && *q < 0x7f) {
            one[0] = (char)*q;
        } else {
            snprintf(one, sizeof one, "\\x%02x", (unsigned)*q);
            l = 4;
        }
        if (o + l >= dstlen) {
            break;
        }
        memcpy(dst + o, one, l);
        o += l;
    }
    dst[o] = '\0';
}

static int errf(ctx_t *c, int line, const char *fmt, ...)
{
    if (c->failed) {
        return -1;
    }
    c->failed = 1;
    int k = line > 0 ? snprintf(c->err, c->errlen, "%s:%d: ", c->path, line)
                     : snprintf(c->err, c->errlen, "%s: ", c->path);
    if (k < 0) {
        k = 0;
    }
    if ((size_t)k < c->errlen) {
        char msg[SCN_ERR_LEN];
        va_list ap;
        va_start(ap, fmt);
        vsnprintf(msg, sizeof msg, fmt, ap);
        va_end(ap);
        escape_bytes(c->err + k, c->errlen - (size_t)k, msg); /* the file's bytes as \xNN */
    }
    return -1;
}

static int parse_double(ctx_t *c, int line, const char *key, const char *v, double *out)
{
    char *end = NULL;
    errno = 0;
    double d = strtod(v, &end);
    if (end != v && *end == '\0' && !sil_is_decimal(v)) { /* 0x10, 0x1p-10, inf, nan: strtod's, not ours */
        return errf(c, line, "%s: '%s' is not a decimal number", key, v);
    }
    if (end != v && *end == '\0' && errno == ERANGE) { /* a number, but not one a double holds */
        return errf(c, line, "%s: '%s' is %s", key, v,
                    fabs(d) < 1.0 ? "below the smallest normal double, 2.2250738585072014e-308"
                                   : "beyond the double range");
    }
    if (end == v || *end != '\0' || !isfinite(d)) {
        return errf(c, line, "%s: bad number '%s'", key, v);
    }
    *out = d;
    return 0;
}

static int parse_int(ctx_t *c, int line, const char *key, const char *v, long lo, long hi, int *out)
{
    char *end = NULL;
    errno = 0;
    long x = sil_strtol_digits(v, &end);
    if (end == v || *end != '\0' || errno == ERANGE) {
        return errf(c, line, "%s: bad integer '%s'", key, v);
    }
    if (x < lo || x > hi) {
        return errf(c, line, "%s: %ld is out of range %ld..%ld", key, x, lo, hi);
    }
    *out = (int)x;
    return 0;
}

/* Splits a component list at top-level commas and compiles each part. */
static int parse_vector(ctx_t *c, int line, int key, const char *v, expr_t out[SCN_MAX_DIM],
                        int allow_t)
{
    int comp = 0, depth = 0;
    const char *start = v;
    for (const char *s = v;; ++s) {
        if (*s == '(') {
            depth++;
        } else if (*s == ')') {
            depth--;
        }
        if (*s == '\0' || (*s == ',' && depth == 0)) {
            if (comp >= SCN_MAX_DIM) {
                return errf(c, line, "%s: more than %d components", key_names[key], SCN_MAX_DIM);
            }
            char msg[300];
            const char *b = start, *e = s;
            while (b < e && isspace((unsigned char)*b)) {
                b++;
            }
            while (e > b && isspace((unsigned char)e[-1])) {
                e--;
            }
            if (expr_compile(b, (size_t)(e - b), &out[comp], msg, sizeof msg) != 0) {
                return errf(c, line, "%s: component %d: %s", key_names[key], comp, msg);
            }
            if (!allow_t && (out[comp].vars_used & EXPR_VAR_T)) {
                return errf(c, line, "%s: component %d: initial values cannot depend on t",
                            key_names[key], comp);
            }
            comp++;
            if (*s == '\0') {
                break;
            }
            start = s + 1;
        }
    }
    c->ncomp[key] = comp;
    return 0;
}

static int add_edge(ctx_t *c, scenario_t *scn, int line, int a, int b)
{
    if (scn->num_edges >= SCN_MAX_EDGES) {
        return errf(c, line, "edges: more than %d edges", SCN_MAX_EDGES);
    }
    c->edge_line[scn->num_edges] = line;
    scn->edges[scn->num_edges].a = a;
    scn->edges[scn->num_edges].b = b;
    scn->num_edges++;
    return 0;
}

/* The end of the word at s: the first blank, comma or NUL (what separates the
 * entries of an edge or neighbour list). */
static const char *word_end(const char *s)
{
    while (*s && *s != ' ' && *s != '\t' && *s != ',') {
        s++;
    }
    return s;
}

static const char *skip_blanks(const char *s)
{
    while (*s == ' ' || *s == '\t') {
        s++;
    }
    return s;
}

/* Refuses the malformed list entry [tok, tok_end), quoted (at most 60 characters). */
static int bad_entry(ctx_t *c, int line, const char *what, const char *tok, const char *tok_end)
{
    const int len = (int)(tok_end - tok);
    return errf(c, line, "%s'%.*s%s'", what, len > 60 ? 60 : len, tok, len > 60 ? "..." : "");
}

static int parse_edges(ctx_t *c, scenario_t *scn, int line, const char *v)
{
    static const char what[] = "edges: expected 'a-b' (0-based agent ids), got ";
    const char *s = v;
    int any = 0;
    while (*s) {
        while (*s == ' ' || *s == '\t' || *s == ',') {
            s++;
        }
        if (!*s) {
            break;
        }
        char *end;
        errno = 0;
        long a = sil_strtol_digits(s, &end);
        const int a_range = errno;
        const char *dash = skip_blanks(end); /* "0 - 1" as "0-1" */
        if (end == s || *dash != '-') {
            /* the entry: its word ("1x2", "abc"), or a pair of numbers without the '-' ("1 2") */
            const char *tok_end = word_end(s);
            if (end != s && tok_end == end && isdigit((unsigned char)*dash)) {
                const char *w = dash;
                while (isdigit((unsigned char)*w)) {
                    w++;
                }
                if (w == word_end(dash)) {
                    tok_end = w;
                }
            }
            return bad_entry(c, line, what, s, tok_end);
        }
        /* the entry, if it is malformed: up to the end of the word after the '-' */
        const char *b_start = skip_blanks(dash + 1);
        const char *tok_end = word_end(b_start);
        errno = 0;
        long b = sil_strtol_digits(b_start, &end);
        if (a_range || end == b_start || errno || (*end && *end != ' ' && *end != '\t' && *end != ',')) {
            return bad_entry(c, line, what, s, tok_end);
        }
        if (a < 0 || b < 0 || a >= SCN_MAX_AGENTS || b >= SCN_MAX_AGENTS) {
            return errf(c, line, "edges: agent id out of range in %ld-%ld", a, b);
        }
        if (add_edge(c, scn, line, (int)a, (int)b) != 0) {
            return -1;
        }
        any = 1;
        s = end;
    }
    if (!any) {
        return errf(c, line, "edges: empty edge list");
    }
    return 0;
}

static int parse_neighbor_list(ctx_t *c, int line, const char *key, const char *v)
{
    /* key is "neighbors.<i>" */
    const char *dot = key + strlen("neighbors");
    char *end;
    errno = 0;
    long i = *dot == '.' ? sil_strtol_digits(dot + 1, &end) : 0;
    if (*dot != '.' || end == dot + 1 || *end) {
        return errf(c, line, "%s: expected neighbors.<agent id> = <ids>", key);
    }
    /* an id that is an integer but not an agent's is out of range, as in the lists and edges
     * (neighbors.-1 was "expected neighbors.<agent id>", neighbors.1000 too) */
    if (errno || i < 0) {
        return errf(c, line, "%s: agent id %s out of range", key, dot + 1);
    }
    if (i >= SCN_MAX_AGENTS) {
        return errf(c, line, "%s: there is no agent %s (at most %d agents)", key, dot + 1, SCN_MAX_AGENTS);
    }
    if (c->list_line[i]) {
        return errf(c, line, "%s: set twice (first at line %d)", key, c->list_line[i]);
    }
    c->list_line[i] = line;
    c->lists_given = 1;
    int len = 0;
    const char *s = v;
    while (*s) {
        while (*s == ' ' || *s == '\t' || *s == ',') {
            s++;
        }
        if (!*s) {
            break;
        }
        long j = sil_strtol_digits(s, &end);
        if (end == s || (*end && *end != ' ' && *end != '\t' && *end != ',')) {
            char what[SCN_ERR_LEN];
            snprintf(what, sizeof what, "%s: bad agent id ", key);
            return bad_entry(c, line, what, s, word_end(s));
        }
        if (len >= SCN_MAX_DEGREE) {
            return errf(c, line, "%s: agent %ld has more than %d neighbours (the firmware's DAT_MAX_NEIGHBORS)",
                        key, i, SCN_MAX_DEGREE);
        }
        if (j < 0 || j >= SCN_MAX_AGENTS) {
            return errf(c, line, "%s: agent id %ld out of range", key, j);
        }
        c->list[i][len++] = (int)j;
        s = end;
    }
    c->list_len[i] = len;
    return 0;
}

static void trim(char **s)
{
    char *a = *s;
    while (*a && isspace((unsigned char)*a)) {
        a++;
    }
    char *e = a + strlen(a);
    while (e > a && isspace((unsigned char)e[-1])) {
        *--e = '\0';
    }
    *s = a;
}

static int build_graph(ctx_t *c, scenario_t *scn)
{
    const int n = scn->n;
    const int gline = scn->line_of_key[K_GRAPH] ? scn->line_of_key[K_GRAPH] : c->last_line;
    int explicit_edges = scn->num_edges > 0;
    if (explicit_edges && c->lists_given) {
        return errf(c, scn->line_of_key[K_NEIGHBORS], "give the graph either as edges or as neighbors.<i> lists, not both");
    }
    if (explicit_edges || c->lists_given) {
        if (scn->line_of_key[K_GRAPH] && strcmp(scn->graph, "edges") != 0) {
            return errf(c, scn->line_of_key[K_GRAPH], "graph = %s conflicts with the explicit edges/neighbors given", scn->graph);
        }
        snprintf(scn->graph, sizeof scn->graph, "edges");
    }
    if (c->lists_given) {
        /* a list for an agent that does not exist first (its line is the
         * error), then every agent needs a list; lists must be symmetric */
        for (int i = 0; i < SCN_MAX_AGENTS; ++i) {
            if (c->list_line[i] && i >= n) {
                return errf(c, c->list_line[i], "neighbors.%d: there is no agent %d (n = %d)", i, i, n);
            }
        }
        for (int i = 0; i < n; ++i) {
            if (!c->list_line[i]) {
                return errf(c, c->last_line, "neighbors.%d is missing (every agent 0..%d needs a neighbour list)", i, n - 1);
            }
        }
        for (int i = 0; i < n; ++i) {
            for (int k = 0; k < c->list_len[i]; ++k) {
                int j = c->list[i][k];
                if (j >= n) {
                    return errf(c, c->list_line[i], "neighbors.%d: agent %d does not exist (n = %d)", i, j, n);
                }
                if (j == i) {
                    return errf(c, c->list_line[i], "neighbors.%d: self edge %d-%d", i, i, i);
                }
                /* in either agent's list (only i < j's become edges, so a
                 * repeat in the higher agent's list was not seen) */
                for (int m = 0; m < k; ++m) {
                    if (c->list[i][m] == j) {
                        return errf(c, c->list_line[i], "neighbors.%d lists %d twice", i, j);
                    }
                }
                int back = 0;
                for (int m = 0; m < c->list_len[j]; ++m) {
                    back |= c->list[j][m] == i;
                }
                if (!back) {
                    return errf(c, c->list_line[i],
                                "graph is not symmetric: agent %d lists %d as a neighbour but neighbors.%d (line %d) does not list %d",
                                i, j, j, c->list_line[j], i);
                }
                if (i < j && add_edge(c, scn, c->list_line[i], i, j) != 0) {
                    return -1;
                }
            }
        }
    } else if (!explicit_edges) {
        if (strcmp(scn->graph, "edges") == 0) {
            return errf(c, gline, "graph = edges but no edges given");
        }
        for (int i = 0; i < n; ++i) {
            if (strcmp(scn->graph, "ring") == 0) {
                if (n == 2 && i == 1) {
                    break;
                }
                add_edge(c, scn, gline, i, (i + 1) % n);
            } else if (strcmp(scn->graph, "path") == 0) {
                if (i + 1 < n) {
                    add_edge(c, scn, gline, i, i + 1);
                }
            } else if (strcmp(scn->graph, "star") == 0) {
                if (i > 0) {
                    add_edge(c, scn, gline, 0, i);
                }
            } else { /* complete */
                for (int j = i + 1; j < n; ++j) {
                    if (add_edge(c, scn, gline, i, j) != 0) {
                        return -1;
                    }
                }
            }
        }
        if (c->failed) {
            return -1;
        }
    }
    memset(scn->degree, 0, sizeof scn->degree);
    for (int e = 0; e < scn->num_edges; ++e) {
        int a = scn->edges[e].a, b = scn->edges[e].b;
        int line = c->edge_line[e];
        if (a >= n || b >= n) {
            return errf(c, line, "edge %d-%d: agent %d does not exist (n = %d, ids are 0..%d)", a, b,
                        a >= n ? a : b, n, n - 1);
        }
        if (a == b) {
            return errf(c, line, "edge %d-%d: self edges are not allowed", a, b);
        }
        for (int k = 0; k < scn->degree[a]; ++k) {
            if (scn->neighbors[a][k] == b) {
                return errf(c, line, "edge %d-%d is given twice", a, b);
            }
        }
        if (scn->degree[a] >= SCN_MAX_DEGREE || scn->degree[b] >= SCN_MAX_DEGREE) {
            return errf(c, line, "edge %d-%d: agent %d would have more than %d neighbours (the firmware's DAT_MAX_NEIGHBORS)",
                        a, b, scn->degree[a] >= SCN_MAX_DEGREE ? a : b, SCN_MAX_DEGREE);
        }
        scn->neighbors[a][scn->degree[a]++] = b;
        scn->neighbors[b][scn->degree[b]++] = a;
    }
    /* sort neighbour lists (the slot order the firmware and the plant share) */
    for (int i = 0; i < n; ++i) {
        for (int x = 1; x < scn->degree[i]; ++x) {
            int v = scn->neighbors[i][x], y = x - 1;
            while (y >= 0 && scn->neighbors[i][y] > v) {
                scn->neighbors[i][y + 1] = scn->neighbors[i][y];
                y--;
            }
            scn->neighbors[i][y + 1] = v;
        }
    }
    /* connectivity (Assumption 2.1, conn-graph): breadth-first search from agent 0 */
    static int seen[SCN_MAX_AGENTS], queue[SCN_MAX_AGENTS];
    memset(seen, 0, sizeof seen);
    int head = 0, tail = 0, count = 1;
    seen[0] = 1;
    queue[tail++] = 0;
    while (head < tail) {
        int i = queue[head++];
        for (int k = 0; k < scn->degree[i]; ++k) {
            int j = scn->neighbors[i][k];
            if (!seen[j]) {
                seen[j] = 1;
                count++;
                queue[tail++] = j;
            }
        }
    }
    if (count < n) {
        int first = 0;
        while (seen[first]) {
            first++;
        }
        int line = scn->line_of_key[K_EDGES] ? scn->line_of_key[K_EDGES]
                 : scn->line_of_key[K_NEIGHBORS] ? scn->line_of_key[K_NEIGHBORS] : gline;
        return errf(c, line, "graph is not connected (Assumption 2.1): agent %d cannot be reached from agent 0 (%d of %d agents reachable)",
                    first, count, n);
    }
    return 0;
}

int scenario_parse(const char *path, const char *text, size_t len, scenario_t *scn, char *err,
                   size_t errlen)
{
    static ctx_t c; /* large; the parser is not re-entrant */
    memset(&c, 0, sizeof c);
    memset(scn, 0, sizeof *scn);
    c.path = path;
    c.err = err;
    c.errlen = errlen;
    if (errlen > 0) {
        err[0] = '\0';
    }
    snprintf(scn->path, sizeof scn->path, "%s", path);
    {
        const char *base = strrchr(path, '/');
        base = base ? base + 1 : path;
        snprintf(scn->name, sizeof scn->name, "%s", base);
        char *dot = strrchr(scn->name, '.');
        if (dot && strcmp(dot, ".scn") == 0) {
            *dot = '\0';
        }
        /* the rule of the name key, which summary.json and the result line
         * (scenario=NAME, split on spaces) rely on: 'my case.scn' is my_case */
        for (char *q = scn->name; *q; ++q) {
            if (!isalnum((unsigned char)*q) && *q != '-' && *q != '_' && *q != '.') {
                *q = '_';
            }
        }
        if (!scn->name[0]) { /* a file named .scn */
            snprintf(scn->name, sizeof scn->name, "scenario");
        }
    }
    snprintf(scn->graph, sizeof scn->graph, "ring");
    scn->dt = 0.001;
    scn->duration = 20.0;
    scn->truth_every = 10;
    scn->error_window = 5.0;
    scn->pos_tol = 1e-2;
    scn->vel_tol = 1e-1;
    for (int k = 0; k < SCN_MAX_DIM; ++k) {
        expr_const(&scn->x0[k], 0);
        expr_const(&scn->v0[k], 0);
        expr_const(&scn->r0[k], 0);
        expr_const(&scn->vr0[k], 0);
        expr_const(&scn->upsilon0[k], 0);
        expr_const(&scn->ar[k], 0);
    }

    if (len > SCN_MAX_FILE) {
        return errf(&c, 0, "file larger than %d bytes", SCN_MAX_FILE);
    }
    static char linebuf[SCN_MAX_LINE + 2];
    size_t pos = 0;
    int lineno = 0;
    if (len >= 3 && memcmp(text, "\xEF\xBB\xBF", 3) == 0) {
        pos = 3; /* a UTF-8 byte order mark (some editors write one): not part of line 1 */
    }
    {
        /* CR-only line endings (a CR not followed by LF, and no LF but maybe
         * a last one): the whole file would be one "line 1", which the checks
         * below would call too long or a line with a stray CR */
        int bare_cr = 0, inner_lf = 0;
        for (size_t q = pos; q < len; ++q) {
            bare_cr |= text[q] == '\r' && (q + 1 == len || text[q + 1] != '\n');
            inner_lf |= text[q] == '\n' && q + 1 < len;
        }
        if (bare_cr && !inner_lf) {
            return errf(&c, 1, "line endings are CR only; use LF or CRLF");
        }
    }
    while (pos < len) {
        size_t end = pos;
        while (end < len && text[end] != '\n') {
            end++;
        }
        lineno++;
        size_t l = end - pos;
        if (l > SCN_MAX_LINE) {
            return errf(&c, lineno, "line longer than %d characters", SCN_MAX_LINE);
        }
        memcpy(linebuf, text + pos, l);
        linebuf[l] = '\0';
        pos = end + 1;
        if (memchr(linebuf, 0, l) != NULL) {
            return errf(&c, lineno, "NUL byte in line");
        }
        {
            /* a CR before the line's last non-blank character: a stray CR (CR-only
             * line endings are refused above); one at the end (CRLF) is blank
             * and trimmed below */
            size_t last = l;
            while (last > 0 && isspace((unsigned char)linebuf[last - 1])) {
                last--;
            }
            if (memchr(linebuf, '\r', last) != NULL) {
                return errf(&c, lineno, "carriage return (CR) inside the line (CR-only line endings?); use LF or CRLF");
            }
        }
        char *hash = strchr(linebuf, '#');
        if (hash) {
            *hash = '\0';
        }
        char *s = linebuf;
        trim(&s);
        if (!*s) {
            continue;
        }
        char *eq = strchr(s, '=');
        if (!eq) {
            return errf(&c, lineno, "expected 'key = value', got '%.60s'", s);
        }
        *eq = '\0';
        char *key = s, *val = eq + 1;
        trim(&key);
        trim(&val);
        int k = -1;
        for (int q = 0; q < K_COUNT; ++q) {
            if (strcmp(key, key_names[q]) == 0) {
                k = q;
            }
        }
        if (k < 0 && strncmp(key, "neighbors.", 10) == 0) {
            k = K_NEIGHBORS;
        }
        if (k < 0) {
            return errf(&c, lineno, "unknown key '%.60s'", key);
        }
        if (!*val) {
            return errf(&c, lineno, "%s: empty value", key);
        }
        if (k != K_EDGES && k != K_NEIGHBORS && scn->line_of_key[k]) {
            return errf(&c, lineno, "%s: set twice (first at line %d)", key, scn->line_of_key[k]);
        }
        if (!scn->line_of_key[k]) {
            scn->line_of_key[k] = lineno;
        }
        int rc = 0;
        switch (k) {
        case K_NAME:
            for (const char *q = val; *q; ++q) {
                if (!isalnum((unsigned char)*q) && *q != '-' && *q != '_' && *q != '.') {
                    return errf(&c, lineno, "name: only letters, digits, '-', '_' and '.' are allowed");
                }
            }
            if (strlen(val) >= sizeof scn->name) {
                return errf(&c, lineno, "name: longer than %zu characters", sizeof scn->name - 1);
            }
            snprintf(scn->name, sizeof scn->name, "%s", val);
            break;
        case K_ALGORITHM: rc = parse_int(&c, lineno, key, val, 1, 2, &scn->algorithm); break;
        case K_N: rc = parse_int(&c, lineno, key, val, 2, SCN_MAX_AGENTS, &scn->n); break;
        case K_P: rc = parse_int(&c, lineno, key, val, 1, SCN_MAX_DIM, &scn->p); break;
        case K_GRAPH:
            if (strcmp(val, "ring") && strcmp(val, "path") && strcmp(val, "complete") &&
                strcmp(val, "star") && strcmp(val, "edges")) {
                return errf(&c, lineno, "graph: unknown graph '%.30s' (ring, path, complete, star, edges)", val);
            }
            snprintf(scn->graph, sizeof scn->graph, "%s", val);
            break;
        case K_EDGES: rc = parse_edges(&c, scn, lineno, val); break;
        case K_NEIGHBORS: rc = parse_neighbor_list(&c, lineno, key, val); break;
        case K_ALPHA: rc = parse_double(&c, lineno, key, val, &scn->alpha); break;
        case K_BETA: rc = parse_double(&c, lineno, key, val, &scn->beta); break;
        case K_GAMMA: rc = parse_double(&c, lineno, key, val, &scn->gamma); break;
        case K_KAPPA: rc = parse_double(&c, lineno, key, val, &scn->kappa); break;
        case K_DT: rc = parse_double(&c, lineno, key, val, &scn->dt); break;
        case K_DURATION: rc = parse_double(&c, lineno, key, val, &scn->duration); break;
        case K_TRUTH_EVERY: rc = parse_int(&c, lineno, key, val, 1, 1000000, &scn->truth_every); break;
        case K_ERROR_WINDOW: rc = parse_double(&c, lineno, key, val, &scn->error_window); break;
        case K_POS_TOL: rc = parse_double(&c, lineno, key, val, &scn->pos_tol); break;
        case K_VEL_TOL: rc = parse_double(&c, lineno, key, val, &scn->vel_tol); break;
        case K_BOUNDARY_EPS: rc = parse_double(&c, lineno, key, val, &scn->boundary_eps); break;
        case K_X0: rc = parse_vector(&c, lineno, k, val, scn->x0, 0); break;
        case K_V0: rc = parse_vector(&c, lineno, k, val, scn->v0, 0); break;
        case K_R0: rc = parse_vector(&c, lineno, k, val, scn->r0, 0); break;
        case K_VR0: rc = parse_vector(&c, lineno, k, val, scn->vr0, 0); break;
        case K_UPSILON0:
            /* w0: ups_i(0) = alpha sum_j (x_i(0) - x_j(0)), so that w_i(0) = 0 (scenario_initial) */
            scn->upsilon0_w0 = strcmp(val, "w0") == 0; /* its component count is p's: set below */
            rc = scn->upsilon0_w0 ? 0 : parse_vector(&c, lineno, k, val, scn->upsilon0, 0);
            break;
        case K_AR: rc = parse_vector(&c, lineno, k, val, scn->ar, 1); break;
        case K_INPUTS:
            if (strcmp(val, "held") == 0) {
                scn->inputs_continuous = 0;
            } else if (strcmp(val, "continuous") == 0) {
                scn->inputs_continuous = 1;
            } else {
                return errf(&c, lineno, "inputs: unknown input model '%.30s' (held, continuous)", val);
            }
            break;
        default: break;
        }
        if (rc != 0) {
            return -1;
        }
        /* range checks that need only this key */
        switch (k) {
        case K_ALPHA: case K_BETA: case K_GAMMA: case K_KAPPA: case K_DT: case K_DURATION:
        case K_ERROR_WINDOW: case K_POS_TOL: case K_VEL_TOL: {
            double v = k == K_ALPHA ? scn->alpha : k == K_BETA ? scn->beta : k == K_GAMMA ? scn->gamma
                     : k == K_KAPPA ? scn->kappa : k == K_DT ? scn->dt : k == K_DURATION ? scn->duration
                     : k == K_ERROR_WINDOW ? scn->error_window : k == K_POS_TOL ? scn->pos_tol : scn->vel_tol;
            if (!(v > 0)) {
                return errf(&c, lineno, "%s must be > 0 (got %g)", key, v);
            }
            break;
        }
        case K_BOUNDARY_EPS:
            if (scn->boundary_eps < 0) {
                return errf(&c, lineno, "boundary_eps must be >= 0 (0 = exact sgn; got %g)", scn->boundary_eps);
            }
            break;
        default: break;
        }
    }
    c.last_line = lineno > 0 ? lineno : 1;

    /* required keys */
    static const int required[] = {K_ALGORITHM, K_N, K_P, K_ALPHA, K_BETA, K_GAMMA, K_AR};
    for (size_t q = 0; q < sizeof required / sizeof required[0]; ++q) {
        if (!scn->line_of_key[required[q]]) {
            return errf(&c, c.last_line, "missing required key '%s'", key_names[required[q]]);
        }
    }
    if (scn->algorithm == 2 && !scn->line_of_key[K_KAPPA]) {
        return errf(&c, c.last_line, "missing required key 'kappa' (algorithm 2 uses it)");
    }
    if (scn->algorithm == 1 && scn->line_of_key[K_KAPPA]) {
        return errf(&c, scn->line_of_key[K_KAPPA], "kappa: algorithm 1 has no gain kappa");
    }
    if (scn->upsilon0_w0) {
        c.ncomp[K_UPSILON0] = scn->p; /* w0 has no components of its own: as many as p */
    }
    /* component counts must equal p */
    static const int vec_keys[] = {K_X0, K_V0, K_R0, K_VR0, K_UPSILON0, K_AR};
    for (size_t q = 0; q < sizeof vec_keys / sizeof vec_keys[0]; ++q) {
        int k = vec_keys[q];
        if (scn->line_of_key[k] && c.ncomp[k] != scn->p) {
            return errf(&c, scn->line_of_key[k], "%s: %d component(s) given, p = %d needs %d",
                        key_names[k], c.ncomp[k], scn->p, scn->p);
        }
    }
    /* duration must be a whole number of periods */
    double steps = scn->duration / scn->dt;
    if (steps > 100000000.5) { /* before llround: beyond long's range it has no meaningful result */
        return errf(&c, scn->line_of_key[K_DURATION] ? scn->line_of_key[K_DURATION] : c.last_line,
                    steps < 1e15 ? "duration / dt = %.0f steps is more than 1e8" : "duration / dt = %.3g steps is more than 1e8",
                    steps);
    }
    scn->steps = (long)llround(steps);
    /* within 1e-6 of a period (the division's rounding is below 1e-7 periods at 1e8 steps);
     * a tolerance relative to the number of steps let 20 s at dt = 0.00126 s (15873.016
     * periods) run as 15873 periods, 19.99998 s, while the summary said 20 */
    if (scn->steps < 1 || fabs(steps - (double)scn->steps) > 1e-6) {
        int line = scn->line_of_key[K_DURATION] ? scn->line_of_key[K_DURATION] : scn->line_of_key[K_DT];
        return errf(&c, line ? line : c.last_line, "duration %g s is not a whole number (>= 1) of periods dt = %g s",
                    scn->duration, scn->dt);
    }
    /* (no second 1e8 check: steps <= 1e8 + 0.5 rounds to at most 1e8 + 1, and that one
     * is 0.5 from steps, refused just above as not a whole number of periods) */
    if (build_graph(&c, scn) != 0) {
        return -1;
    }
    /* every initial value must be finite for every agent, and a^r at t = 0 (step 0) */
    for (int i = 0; i < scn->n; ++i) {
        for (size_t q = 0; q < sizeof vec_keys / sizeof vec_keys[0]; ++q) {
            int k = vec_keys[q];
            const expr_t *e = k == K_X0 ? scn->x0 : k == K_V0 ? scn->v0 : k == K_R0 ? scn->r0
                            : k == K_VR0 ? scn->vr0 : k == K_UPSILON0 ? scn->upsilon0 : scn->ar;
            for (int d = 0; d < scn->p; ++d) {
                double v = expr_eval(&e[d], 0.0, (double)(i + 1), (double)scn->n);
                if (!isfinite(v)) {
                    /* a^r in plant_check_inputs()'s form for a later step (sil/plant.h) */
                    return errf(&c, scn->line_of_key[k] ? scn->line_of_key[k] : c.last_line,
                                "%s: component %d is not finite %sfor agent %d (i = %d)", key_names[k], d,
                                k == K_AR ? "at t = 0 s (step 0) " : "", i, i + 1);
                }
            }
        }
    }
    return 0;
}

int scenario_load(const char *path, scenario_t *scn, char *err, size_t errlen)
{
    FILE *f = fopen(path, "rb");
    if (!f) {
        snprintf(err, errlen, "%s: cannot open: %s", path, strerror(errno));
        return -1;
    }
    static char buf[SCN_MAX_FILE + 1];
    size_t len = fread(buf, 1, sizeof buf, f);
    int bad = ferror(f);
    fclose(f);
    if (bad) {
        snprintf(err, errlen, "%s: read error: %s", path, strerror(errno));
        return -1;
    }
    if (len > SCN_MAX_FILE) {
        snprintf(err, errlen, "%s: file larger than %d bytes", path, SCN_MAX_FILE);
        return -1;
    }
    return scenario_parse(path, buf, len, scn, err, errlen);
}

const char *scenario_inputs_name(const scenario_t *scn)
{
    return scn->inputs_continuous ? "continuous" : "held";
}

int scenario_key_line(const scenario_t *scn, const char *key)
{
    for (int k = 0; k < K_COUNT; ++k) {
        if (strcmp(key, key_names[k]) == 0) {
            return scn->line_of_key[k];
        }
    }
    return 0;
}

void scenario_initial(const scenario_t *scn, int i, double x0[SCN_MAX_DIM], double v0[SCN_MAX_DIM],
                      double r0[SCN_MAX_DIM], double vr0[SCN_MAX_DIM], double ups0[SCN_MAX_DIM])
{
    for (int d = 0; d < SCN_MAX_DIM; ++d) {
        int on = d < scn->p;
        double ii = (double)(i + 1), nn = (double)scn->n;
        x0[d] = on ? expr_eval(&scn->x0[d], 0, ii, nn) : 0;
        v0[d] = on ? expr_eval(&scn->v0[d], 0, ii, nn) : 0;
        r0[d] = on ? expr_eval(&scn->r0[d], 0, ii, nn) : 0;
        vr0[d] = on ? expr_eval(&scn->vr0[d], 0, ii, nn) : 0;
        ups0[d] = on && !scn->upsilon0_w0 ? expr_eval(&scn->upsilon0[d], 0, ii, nn) : 0;
    }
    if (scn->upsilon0_w0) {
        /* upsilon0 = w0: ups_i(0) = alpha sum_{j in N_i} (x_i(0) - x_j(0)), what agent i
         * can compute from its own relative positions at t = 0, so that its filter output
         * w_i(0) = ups_i(0) - alpha y_i(0) starts at 0 (the paper leaves ups_i(0) free:
         * (vel-free-fil), (ini-free-fil)).  Summed in the plant's neighbour order, as the
         * double core sums its rel_pos, then times alpha: w_i(0) is exactly 0 in the
         * double build; the float and fixed builds round ups_i(0) and alpha y_i(0) each
         * their own way (a residue of a few ulp / 1 LSB, whose sgn still counts) */
        double y[SCN_MAX_DIM] = {0};
        for (int j = 0; j < scn->degree[i]; ++j) {
            double xj[SCN_MAX_DIM];
            const double jj = (double)(scn->neighbors[i][j] + 1), nn = (double)scn->n;
            for (int d = 0; d < scn->p; ++d) {
                xj[d] = expr_eval(&scn->x0[d], 0, jj, nn);
                y[d] += x0[d] - xj[d];
            }
        }
        for (int d = 0; d < scn->p; ++d) {
            ups0[d] = scn->alpha * y[d];
        }
    }
}

void scenario_ar(const scenario_t *scn, int i, double t, double ar[SCN_MAX_DIM])
{
    for (int d = 0; d < SCN_MAX_DIM; ++d) {
        ar[d] = d < scn->p ? expr_eval(&scn->ar[d], t, (double)(i + 1), (double)scn->n) : 0;
    }
}

void scenario_ar_component(const scenario_t *scn, int d, double t, double *out)
{
    if (d < scn->p) {
        expr_eval_range(&scn->ar[d], t, 1, scn->n, (double)scn->n, out);
    } else {
        for (int i = 0; i < scn->n; ++i) {
            out[i] = 0;
        }
    }
}
