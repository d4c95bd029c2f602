/*
 * expr.h - tiny arithmetic expressions for scenario files.
 *
 * Grammar:  expr := term (('+'|'-') term)*      term := unary (('*'|'/') unary)*
 *           unary := '-' unary | power          power := atom ('^' unary)?
 *           atom := number | name | func '(' expr (',' expr)* ')' | '(' expr ')'
 * Names: t (time, s), i (agent number, 1-based as in the paper), n, pi.
 * Functions: sin cos tan exp log sqrt abs floor sgn (1 arg); mod min max pow (2 args).
 * mod(a, b) = a - b*floor(a/b) (the paper's mod(t, 2) for t >= 0).
 * Compiled to a fixed-size RPN program: no allocation at evaluation time.
 */
#ifndef SIL_EXPR_H
#define SIL_EXPR_H

#include <stddef.h>

#define EXPR_MAX_OPS 256 /* operations (numbers, names, operators, calls) per expression */
#define EXPR_SRC_LEN 256

typedef struct {
    int op;       /* see expr.c */
    double value; /* for constants */
} expr_op_t;

typedef struct {
    int nops;
    expr_op_t ops[EXPR_MAX_OPS];
    char src[EXPR_SRC_LEN];
    unsigned vars_used; /* bit mask: 1 = t, 2 = i, 4 = n */
    /* ops[0 .. pre_end) use no i and never underflow the stack, checked when
     * compiled: expr_eval_range runs them once per call without checks
     * (0: not known; its block code then runs every op, with its checks) */
    int pre_end;
} expr_t;

enum { EXPR_VAR_T = 1u, EXPR_VAR_I = 2u, EXPR_VAR_N = 4u };

/* Compiles src[0..len) into e.  Returns 0, or -1 with a message in err. */
int expr_compile(const char *src, size_t len, expr_t *e, char *err, size_t errlen);

/* Evaluates e at (t, i, n). */
double expr_eval(const expr_t *e, double t, double i, double n);

/* Evaluates e at (t, i, n) for i = i0, i0 + 1, ..., i0 + count - 1 and stores
 * the k-th value in out[k].  Gives exactly expr_eval's values (the
 * same operations on the same operands, in the same order), but evaluates the
 * parts that do not depend on i (e.g. sin(5*t)) once per block of
 * EXPR_BLOCK agents instead of once per agent.  No allocation. */
#define EXPR_BLOCK 32
void expr_eval_range(const expr_t *e, double t, int i0, int count, double n, double *out);

/* Sets e to the constant c. */
void expr_const(expr_t *e, double c);

#endif /* SIL_EXPR_H */
