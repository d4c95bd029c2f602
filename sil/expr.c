/* expr.c - see expr.h */
#include "expr.h"

#include <ctype.h>
#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

enum {
    OP_CONST = 1, OP_T, OP_I, OP_N, OP_ADD, OP_SUB, OP_MUL, OP_DIV, OP_POW, OP_NEG,
    OP_SIN, OP_COS, OP_TAN, OP_EXP, OP_LOG, OP_SQRT, OP_ABS, OP_FLOOR, OP_SGN,
    OP_MOD, OP_MIN, OP_MAX, OP_POWF
};

typedef struct {
    const char *s;
    size_t len, pos;
    expr_t *e;
    char *err;
    size_t errlen;
    int failed;
    int depth;
} parser_t;

static const struct { const char *name; int op; int nargs; } funcs[] = {
    {"sin", OP_SIN, 1}, {"cos", OP_COS, 1}, {"tan", OP_TAN, 1}, {"exp", OP_EXP, 1},
    {"log", OP_LOG, 1}, {"sqrt", OP_SQRT, 1}, {"abs", OP_ABS, 1}, {"floor", OP_FLOOR, 1},
    {"sgn", OP_SGN, 1}, {"mod", OP_MOD, 2}, {"min", OP_MIN, 2}, {"max", OP_MAX, 2},
    {"pow", OP_POWF, 2},
};

static void fail(parser_t *p, const char *msg)
{
    if (!p->failed) {
        p->failed = 1;
        snprintf(p->err, p->errlen, "%s at column %zu of expression '%.*s'", msg, p->pos + 1,
                 (int)p->len, p->s);
    }
}

#define DAT_STR_(x) #x
#define DAT_XSTR_(x) DAT_STR_(x)

static void emit(parser_t *p, int op, double v)
{
    if (p->failed) {
        return;
    }
    if (p->e->nops >= EXPR_MAX_OPS) {
        fail(p, "expression has more than " DAT_XSTR_(EXPR_MAX_OPS) " operations (numbers, names, operators, calls: the limit)");
        return;
    }
    p->e->ops[p->e->nops].op = op;
    p->e->ops[p->e->nops].value = v;
    p->e->nops++;
}

static void skip_ws(parser_t *p)
{
    while (p->pos < p->len && isspace((unsigned char)p->s[p->pos])) {
        p->pos++;
    }
}

static int peek(parser_t *p)
{
    skip_ws(p);
    return p->pos < p->len ? (unsigned char)p->s[p->pos] : -1;
}

static void parse_expr(parser_t *p);

static void parse_atom(parser_t *p)
{
    int c = peek(p);
    if (p->failed) {
        return;
    }
    if (c == '(') {
        p->pos++;
        parse_expr(p);
        if (peek(p) != ')') {
            fail(p, "expected ')'");
            return;
        }
        p->pos++;
        return;
    }
    if (c >= 0 && (isdigit(c) || c == '.')) {
        char buf[64];
        size_t start = p->pos, k = 0;
        while (p->pos < p->len && k < sizeof buf - 1) {
            char ch = p->s[p->pos];
            int exp_sign = (ch == '+' || ch == '-') && k > 0 && (buf[k - 1] == 'e' || buf[k - 1] == 'E');
            if (!(isdigit((unsigned char)ch) || ch == '.' || ch == 'e' || ch == 'E' || exp_sign)) {
                break;
            }
            buf[k++] = ch;
            p->pos++;
        }
        buf[k] = '\0';
        char *end = NULL;
        double v = strtod(buf, &end);
        if (end == buf || *end != '\0' || !isfinite(v)) {
            p->pos = start;
            fail(p, "bad number");
            return;
        }
        emit(p, OP_CONST, v);
        return;
    }
    if (c >= 0 && (isalpha(c) || c == '_')) {
        char name[32];
        size_t k = 0, start = p->pos;
        while (p->pos < p->len && (isalnum((unsigned char)p->s[p->pos]) || p->s[p->pos] == '_')) {
            if (k < sizeof name - 1) {
                name[k++] = p->s[p->pos];
            }
            p->pos++;
        }
        name[k] = '\0';
        if (strcmp(name, "t") == 0) {
            p->e->vars_used |= EXPR_VAR_T;
            emit(p, OP_T, 0);
            return;
        }
        if (strcmp(name, "i") == 0) {
            p->e->vars_used |= EXPR_VAR_I;
            emit(p, OP_I, 0);
            return;
        }
        if (strcmp(name, "n") == 0) {
            p->e->vars_used |= EXPR_VAR_N;
            emit(p, OP_N, 0);
            return;
        }
        if (strcmp(name, "pi") == 0) {
            emit(p, OP_CONST, 3.14159265358979323846);
            return;
        }
        for (size_t f = 0; f < sizeof funcs / sizeof funcs[0]; ++f) {
            if (strcmp(name, funcs[f].name) == 0) {
                if (peek(p) != '(') {
                    fail(p, "expected '(' after function name");
                    return;
                }
                p->pos++;
                for (int a = 0; a < funcs[f].nargs; ++a) {
                    if (a > 0) {
                        if (peek(p) != ',') {
                            fail(p, "expected ',' (function takes more arguments)");
                            return;
                        }
                        p->pos++;
                    }
                    parse_expr(p);
                }
                if (peek(p) != ')') {
                    fail(p, funcs[f].nargs == 1 ? "expected ')' (function takes 1 argument)"
                                                : "expected ')' (function takes 2 arguments)");
                    return;
                }
                p->pos++;
                emit(p, funcs[f].op, 0);
                return;
            }
        }
        p->pos = start;
        fail(p, "unknown name (known: t, i, n, pi, sin, cos, tan, exp, log, sqrt, abs, floor, sgn, mod, min, max, pow)");
        return;
    }
    fail(p, c < 0 ? "unexpected end of expression" : "unexpected character");
}

static void parse_unary(parser_t *p);

static void parse_power(parser_t *p)
{
    parse_atom(p);
    if (!p->failed && peek(p) == '^') {
        p->pos++;
        parse_unary(p);
        emit(p, OP_POW, 0);
    }
}

static void parse_unary(parser_t *p)
{
    if (++p->depth > 64) {
        fail(p, "expression nested too deeply");
        return;
    }
    int c = peek(p);
    if (c == '-') {
        p->pos++;
        parse_unary(p);
        emit(p, OP_NEG, 0);
    } else if (c == '+') {
        p->pos++;
        parse_unary(p);
    } else {
        parse_power(p);
    }
    p->depth--;
}

static void parse_term(parser_t *p)
{
    parse_unary(p);
    for (;;) {
        int c = peek(p);
        if (p->failed || (c != '*' && c != '/')) {
            return;
        }
        p->pos++;
        parse_unary(p);
        emit(p, c == '*' ? OP_MUL : OP_DIV, 0);
    }
}

static void parse_expr(parser_t *p)
{
    if (++p->depth > 64) {
        fail(p, "expression nested too deeply");
        return;
    }
    parse_term(p);
    for (;;) {
        int c = peek(p);
        if (p->failed || (c != '+' && c != '-')) {
            break;
        }
        p->pos++;
        parse_term(p);
        emit(p, c == '+' ? OP_ADD : OP_SUB, 0);
    }
    p->depth--;
}

static int is_unary(int op);

/* Sets e->pre_end: the ops before the first use of i, if the stack never
 * underflows over them and every op is one expr_eval_range's unchecked
 * prefix knows. */
static void find_prefix(expr_t *e)
{
    int k = 0, depth = 0;
    for (; k < e->nops && e->ops[k].op != OP_I; ++k) {
        const int op = e->ops[k].op;
        if (op == OP_CONST || op == OP_T || op == OP_N) {
            depth++;
        } else if (is_unary(op)) {
            if (depth < 1) {
                break;
            }
        } else if ((op >= OP_ADD && op <= OP_POW) || (op >= OP_MOD && op <= OP_POWF)) {
            if (depth < 2) {
                break;
            }
            depth--;
        } else {
            break;
        }
    }
    e->pre_end = k == e->nops || e->ops[k].op == OP_I ? k : 0;
}

int expr_compile(const char *src, size_t len, expr_t *e, char *err, size_t errlen)
{
    memset(e, 0, sizeof *e);
    parser_t p = {src, len, 0, e, err, errlen, 0, 0};
    size_t copy = len < EXPR_SRC_LEN - 1 ? len : EXPR_SRC_LEN - 1;
    memcpy(e->src, src, copy);
    e->src[copy] = '\0';
    if (peek(&p) < 0) {
        fail(&p, "empty expression");
        return -1;
    }
    parse_expr(&p);
    if (!p.failed && peek(&p) >= 0) {
        fail(&p, "unexpected text after expression");
    }
    if (!p.failed) {
        find_prefix(e);
    }
    return p.failed ? -1 : 0;
}

void expr_const(expr_t *e, double c)
{
    memset(e, 0, sizeof *e);
    e->nops = 1;
    e->ops[0].op = OP_CONST;
    e->ops[0].value = c;
    snprintf(e->src, sizeof e->src, "%.17g", c);
    find_prefix(e);
}

static double unary(int op, double a);
static double binary(int op, double a, double b);

double expr_eval(const expr_t *e, double t, double i, double n)
{
    double st[EXPR_MAX_OPS];
    int sp = 0;
    for (int k = 0; k < e->nops; ++k) {
        const expr_op_t *o = &e->ops[k];
        double a, b;
        switch (o->op) {
        case OP_CONST: st[sp++] = o->value; break;
        case OP_T: st[sp++] = t; break;
        case OP_I: st[sp++] = i; break;
        case OP_N: st[sp++] = n; break;
        default:
            if (is_unary(o->op)) {
                st[sp - 1] = unary(o->op, st[sp - 1]);
            } else {
                b = st[--sp];
                a = st[sp - 1];
                st[sp - 1] = binary(o->op, a, b);
            }
            break;
        }
    }
    return sp == 1 ? st[0] : (double)NAN;
}

/* One operation of expr_eval on scalars (the single definition of the
 * arithmetic, shared by expr_eval_range so both give identical values). */
static inline double unary(int op, double a)
{
    switch (op) {
    case OP_NEG: return -a;
    case OP_SIN: return sin(a);
    case OP_COS: return cos(a);
    case OP_TAN: return tan(a);
    case OP_EXP: return exp(a);
    case OP_LOG: return log(a);
    case OP_SQRT: return sqrt(a);
    case OP_ABS: return fabs(a);
    case OP_FLOOR: return floor(a);
    case OP_SGN: return (a > 0) - (a < 0);
    default: return NAN;
    }
}

static inline double binary(int op, double a, double b)
{
    switch (op) {
    case OP_ADD: return a + b;
    case OP_SUB: return a - b;
    case OP_MUL: return a * b;
    case OP_DIV: return a / b;
    case OP_POW:
    case OP_POWF: return pow(a, b);
    case OP_MOD: return a - b * floor(a / b);
    /* a NaN operand gives NaN, whichever it is (a < b alone dropped a NaN a:
     * min(log(-1), 1) was 1, and the check of the inputs never saw it) */
    case OP_MIN: return (a < b || isnan(a)) ? a : b;
    case OP_MAX: return (a > b || isnan(a)) ? a : b;
    default: return NAN;
    }
}

static int is_unary(int op) { return op >= OP_NEG && op <= OP_SGN; }

/* The block forms of binary(): the four arithmetic operators as plain loops
 * (the same operation on the same operands, so the same values), the rest
 * through binary() per element.  a[j] = a[j] op b[j]: */
static void block_vv(int op, double *a, const double *b, int m)
{
    switch (op) {
    case OP_ADD: for (int j = 0; j < m; ++j) { a[j] = a[j] + b[j]; } break;
    case OP_SUB: for (int j = 0; j < m; ++j) { a[j] = a[j] - b[j]; } break;
    case OP_MUL: for (int j = 0; j < m; ++j) { a[j] = a[j] * b[j]; } break;
    case OP_DIV: for (int j = 0; j < m; ++j) { a[j] = a[j] / b[j]; } break;
    default: for (int j = 0; j < m; ++j) { a[j] = binary(op, a[j], b[j]); } break;
    }
}

/* a[j] = a[j] op b */
static void block_vs(int op, double *a, double b, int m)
{
    switch (op) {
    case OP_ADD: for (int j = 0; j < m; ++j) { a[j] = a[j] + b; } break;
    case OP_SUB: for (int j = 0; j < m; ++j) { a[j] = a[j] - b; } break;
    case OP_MUL: for (int j = 0; j < m; ++j) { a[j] = a[j] * b; } break;
    case OP_DIV: for (int j = 0; j < m; ++j) { a[j] = a[j] / b; } break;
    default: for (int j = 0; j < m; ++j) { a[j] = binary(op, a[j], b); } break;
    }
}

/* a[j] = s op b[j] */
static void block_sv(int op, double *a, double s, const double *b, int m)
{
    switch (op) {
    case OP_ADD: for (int j = 0; j < m; ++j) { a[j] = s + b[j]; } break;
    case OP_SUB: for (int j = 0; j < m; ++j) { a[j] = s - b[j]; } break;
    case OP_MUL: for (int j = 0; j < m; ++j) { a[j] = s * b[j]; } break;
    case OP_DIV: for (int j = 0; j < m; ++j) { a[j] = s / b[j]; } break;
    default: for (int j = 0; j < m; ++j) { a[j] = binary(op, s, b[j]); } break;
    }
}

void expr_eval_range(const expr_t *e, double t, int i0, int count, double n, double *out)
{
    /* stack slot k holds a value uniform over the block (vec[k] == 0: s[k])
     * or one value per agent of the block (vec[k] == 1: v[k][0..m)) */
    double s[EXPR_MAX_OPS];
    double v[EXPR_MAX_OPS][EXPR_BLOCK];
    unsigned char vec[EXPR_MAX_OPS];
    /* the ops before the first use of i do not depend on i: they run once
     * per call, on scalars, as in expr_eval (e.g. 0.1*(sin(5*t)+mod(t,2)) of
     * 0.1*(sin(5*t)+mod(t,2))*i); every block starts from their stack */
    double pre[EXPR_MAX_OPS];
    int k0 = 0, psp = 0;
    if (e->pre_end > 0) {
        /* checked when compiled (find_prefix): one dispatch per op, the
         * same unary()/binary() arithmetic with the op a constant.  Without
         * a known prefix (i first, or a program that underflows) the block
         * code below runs every op from the start, with its checks. */
#define PRE_UNARY(OP) case OP: pre[psp - 1] = unary(OP, pre[psp - 1]); break;
#define PRE_BINARY(OP) case OP: --psp; pre[psp - 1] = binary(OP, pre[psp - 1], pre[psp]); break;
        for (k0 = 0; k0 < e->pre_end; ++k0) {
            const expr_op_t *o = &e->ops[k0];
            switch (o->op) {
            case OP_CONST: pre[psp++] = o->value; break;
            case OP_T: pre[psp++] = t; break;
            case OP_N: pre[psp++] = n; break;
            PRE_UNARY(OP_NEG) PRE_UNARY(OP_SIN) PRE_UNARY(OP_COS) PRE_UNARY(OP_TAN) PRE_UNARY(OP_EXP)
            PRE_UNARY(OP_LOG) PRE_UNARY(OP_SQRT) PRE_UNARY(OP_ABS) PRE_UNARY(OP_FLOOR) PRE_UNARY(OP_SGN)
            PRE_BINARY(OP_ADD) PRE_BINARY(OP_SUB) PRE_BINARY(OP_MUL) PRE_BINARY(OP_DIV) PRE_BINARY(OP_POW)
            PRE_BINARY(OP_MOD) PRE_BINARY(OP_MIN) PRE_BINARY(OP_MAX) PRE_BINARY(OP_POWF)
            default: pre[psp++] = (double)NAN; break; /* not reached: find_prefix knows every op */
            }
        }
#undef PRE_UNARY
#undef PRE_BINARY
    }
    /* the common form f(t) * i: what remains is "i, *" on the one value f(t);
     * the block code below would compute the same s * b[j] */
    if (psp == 1 && k0 + 2 == e->nops && e->ops[k0].op == OP_I && e->ops[k0 + 1].op == OP_MUL) {
        for (int j = 0; j < count; ++j) {
            out[j] = pre[0] * (double)(i0 + j);
        }
        return;
    }
    for (int base = 0; base < count; base += EXPR_BLOCK) {
        int m = count - base < EXPR_BLOCK ? count - base : EXPR_BLOCK;
        int sp = psp, bad = 0;
        for (int k = 0; k < psp; ++k) {
            s[k] = pre[k];
            vec[k] = 0;
        }
        for (int k = k0; k < e->nops && !bad; ++k) {
            const expr_op_t *o = &e->ops[k];
            switch (o->op) {
            case OP_CONST: vec[sp] = 0; s[sp++] = o->value; break;
            case OP_T: vec[sp] = 0; s[sp++] = t; break;
            case OP_N: vec[sp] = 0; s[sp++] = n; break;
            case OP_I:
                vec[sp] = 1;
                for (int j = 0; j < m; ++j) {
                    v[sp][j] = (double)(i0 + base + j);
                }
                sp++;
                break;
            default:
                if (is_unary(o->op)) {
                    if (sp < 1) {
                        bad = 1;
                    } else if (!vec[sp - 1]) {
                        s[sp - 1] = unary(o->op, s[sp - 1]);
                    } else {
                        for (int j = 0; j < m; ++j) {
                            v[sp - 1][j] = unary(o->op, v[sp - 1][j]);
                        }
                    }
                    break;
                }
                if (sp < 2) {
                    bad = 1;
                    break;
                }
                --sp;
                int a = sp - 1, b = sp;
                if (!vec[a] && !vec[b]) {
                    s[a] = binary(o->op, s[a], s[b]);
                } else if (vec[a] && vec[b]) {
                    block_vv(o->op, v[a], v[b], m);
                } else if (vec[a]) {
                    block_vs(o->op, v[a], s[b], m);
                } else {
                    block_sv(o->op, v[a], s[a], v[b], m);
                    vec[a] = 1;
                }
                break;
            }
        }
        for (int j = 0; j < m; ++j) {
            out[base + j] = bad || sp != 1 ? (double)NAN : vec[0] ? v[0][j] : s[0];
        }
    }
}
