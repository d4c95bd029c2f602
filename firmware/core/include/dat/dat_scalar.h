/*
 * dat_scalar.h - the one scalar abstraction of the firmware core.
 *
 * Every arithmetic operation of the core goes through the inline functions
 * below, so that the arithmetic is chosen once, at compile time:
 *
 *   -DDAT_ARITH_DOUBLE   IEEE-754 binary64 (default for the host SIL)
 *   -DDAT_ARITH_FLOAT    IEEE-754 binary32 (Cortex-M4F with FPU)
 *   -DDAT_ARITH_FIXED    fixed point (see dat_fixed.h; Cortex-M0/M3)
 *
 * The seam is deliberately small: add, sub, mul, neg, sgn, sat, compare and
 * conversion from/to double (dat_from_double_sat also counts saturations).  Conversions from double are for the port and
 * for configuration only; the periodic step never touches double unless the
 * arithmetic itself is double.
 */
#ifndef DAT_SCALAR_H
#define DAT_SCALAR_H

#include <float.h>
#include <stddef.h>
#include <stdint.h>
#include <string.h>

/* IEEE-754 semantics are required, in dat.c and in every file that includes
 * dat.h (its inline functions are compiled with that file's flags): the
 * non-finite checks (x - x == 0, DAT_ERR_NONFINITE, DAT_ERR_OVERFLOW) and the
 * fixed build's NaN marker (dat_from_double(NaN) == DAT_FIXED_NAN) rest on
 * NaN and Inf behaving as IEEE says.  -ffast-math, -ffinite-math-only and
 * -Ofast let the compiler assume there are none: the checks then silently
 * fold to "finite" (a NaN command returned with DAT_OK).  They are refused. */
#if defined(__FAST_MATH__) || (defined(__FINITE_MATH_ONLY__) && __FINITE_MATH_ONLY__)
#error "dat: the core's NaN/Inf checks need IEEE-754 semantics; build the core and every file including dat.h without -ffast-math, -ffinite-math-only and -Ofast (or with -fno-fast-math after them)"
#endif

/* A compile-time check in C11 and C++ (dat.h may be included from C++:
 * _Static_assert is C's keyword, static_assert C++11's). */
#ifdef __cplusplus
#define DAT_STATIC_ASSERT(cond, msg) static_assert(cond, msg)
#else
#define DAT_STATIC_ASSERT(cond, msg) _Static_assert(cond, msg)
#endif

/* double must be IEEE-754 binary64 in every build: the ports and the
 * configuration hand the core doubles, and dat_from_double and friends rely
 * on it (fixed: exact scaling and rounding of every int32 times a power of
 * 2, 53 bits; float: the binary64 bit pattern; double: the arithmetic
 * itself).  Some targets' double is 32 bits (avr-gcc's and clang's AVR
 * default, -fshort-double, -mdouble=32): refused here instead of computing
 * silently with another precision. */
DAT_STATIC_ASSERT(FLT_RADIX == 2 && DBL_MANT_DIG == 53 && DBL_MAX_EXP == 1024 && DBL_MIN_EXP == -1021,
                  "dat: double must be IEEE-754 binary64 (DBL_MANT_DIG 53); this target's double is not "
                  "(e.g. AVR: build with -mdouble=64)");
#if defined(DAT_ARITH_FLOAT)
/* The float build's dat_real_t, its range clamp (FLT_MAX) and the host's
 * bit-exact replay assume IEEE-754 binary32. */
DAT_STATIC_ASSERT(FLT_MANT_DIG == 24 && FLT_MAX_EXP == 128 && FLT_MIN_EXP == -125,
                  "dat: DAT_ARITH_FLOAT needs float to be IEEE-754 binary32 (FLT_MANT_DIG 24)");
#endif

#if defined(DAT_ARITH_FIXED)
#include "dat/dat_fixed.h"
#else

#if defined(DAT_ARITH_FLOAT)
typedef float dat_real_t;
#define DAT_ARITH_NAME "float"
/* A compile-time constant: c converted from double, so DAT_R(c) ==
 * dat_from_double(c) bit for bit, as in the other builds; any arithmetic
 * constant works (DAT_R(400) too: the old c##f made 400f). */
#define DAT_R(c) ((dat_real_t)(c))
#else
#ifndef DAT_ARITH_DOUBLE
#define DAT_ARITH_DOUBLE 1
#endif
typedef double dat_real_t;
#define DAT_ARITH_NAME "double"
#define DAT_R(c) ((dat_real_t)(c))
#endif

/* Saturation counter type, as in the fixed build.  The floating-point
 * arithmetic itself never saturates; the only count here is the float
 * build's conversion of a finite double beyond +-FLT_MAX (below). */
typedef uint32_t dat_satcount_t;

/* double -> dat_real_t.  Double: exact.  Float: rounded to nearest; a finite
 * |v| > FLT_MAX, outside float's range (undefined behaviour in C11 6.3.1.5
 * without Annex F; with IEEE rounding it becomes +-Inf from FLT_MAX + 2^103
 * on), is clamped to +-FLT_MAX and counted in *sat (sat may be NULL), as the
 * fixed build clamps and counts beyond its format.  NaN and +-Inf pass
 * through unchanged (the ports refuse them before). */
static inline dat_real_t dat_from_double_sat(double v, dat_satcount_t *sat)
{
#if defined(DAT_ARITH_FLOAT)
    /* on the bits of the binary64 (|v| > FLT_MAX and finite: two integer
     * compares; a soft-double compare costs some 30 instructions on the
     * M4F, whose FPU is single precision); FLT_MAX = 0x47EFFFFFE0000000 */
    DAT_STATIC_ASSERT(sizeof(double) == sizeof(uint64_t), "double is IEEE-754 binary64");
    uint64_t bits;
    memcpy(&bits, &v, sizeof bits);
    const uint64_t mag = bits & 0x7FFFFFFFFFFFFFFFu;
    if (mag > 0x47EFFFFFE0000000u && mag < 0x7FF0000000000000u) {
        if (sat != NULL && *sat != UINT32_MAX) {
            ++*sat;
        }
        return (bits >> 63) ? -FLT_MAX : FLT_MAX;
    }
#else
    (void)sat;
#endif
    return (dat_real_t)v;
}
static inline dat_real_t dat_from_double(double v) { return dat_from_double_sat(v, NULL); }
static inline double dat_to_double(dat_real_t v) { return (double)v; }
static inline dat_real_t dat_add(dat_real_t a, dat_real_t b, dat_satcount_t *sat)
{
    (void)sat;
    return a + b;
}
static inline dat_real_t dat_sub(dat_real_t a, dat_real_t b, dat_satcount_t *sat)
{
    (void)sat;
    return a - b;
}
static inline dat_real_t dat_mul(dat_real_t a, dat_real_t b, dat_satcount_t *sat)
{
    (void)sat;
    return a * b;
}
static inline dat_real_t dat_neg(dat_real_t a) { return -a; }
/* 1/a; used at init only (boundary layer), never in the periodic step. */
static inline dat_real_t dat_recip(dat_real_t a, dat_satcount_t *sat)
{
    (void)sat;
    return (dat_real_t)1 / a;
}
static inline dat_real_t dat_zero(void) { return (dat_real_t)0; }
static inline int dat_gt(dat_real_t a, dat_real_t b) { return a > b; }
static inline int dat_is_finite(dat_real_t a)
{
    /* a - a is NaN for both NaN and +-Inf; comparisons with NaN are false. */
    return (a - a) == (dat_real_t)0;
}
/* Exact signum: +1 for a > 0, -1 for a < 0, 0 for a == 0 (and for NaN). */
static inline dat_real_t dat_sgn(dat_real_t a)
{
    return (a > (dat_real_t)0) ? (dat_real_t)1 : ((a < (dat_real_t)0) ? (dat_real_t)-1 : (dat_real_t)0);
}
/* The control period.  The floating-point builds keep it in dat_real_t;
 * the fixed build gives it its own, finer format (dat_fixed.h). */
typedef dat_real_t dat_dt_t;
static inline dat_dt_t dat_dt_from_double(double v) { return dat_from_double(v); } /* float: clamped, no UB */
static inline double dat_dt_to_double(dat_dt_t v) { return (double)v; }
/* cfg.dt -> dat_dt_t (exact here). */
static inline dat_dt_t dat_dt_from_real(dat_real_t v) { return v; }
/* A usable period: finite and > 0. */
static inline int dat_dt_valid(dat_dt_t v) { return (v - v) == (dat_dt_t)0 && v > (dat_dt_t)0; }
/* dt * a, the Euler increment. */
static inline dat_real_t dat_mul_dt(dat_dt_t dt, dat_real_t a, dat_satcount_t *sat)
{
    (void)sat;
    return dt * a;
}

/* The sensed relative positions x_i - x_j.  The floating-point builds keep
 * them in dat_real_t; the fixed build gives them a finer format of their own
 * (dat_fixed.h, docs/fixed-point.md), because they enter u amplified by
 * alpha beta.  Here every function is the dat_real_t one. */
typedef dat_real_t dat_relpos_t;
#define DAT_RP(c) DAT_R(c)
static inline dat_relpos_t dat_relpos_from_double_sat(double v, dat_satcount_t *sat)
{
    return dat_from_double_sat(v, sat);
}
static inline dat_relpos_t dat_relpos_from_double(double v) { return dat_from_double(v); }
static inline double dat_relpos_to_double(dat_relpos_t v) { return dat_to_double(v); }
/* a + b, the sum of relative positions y = sum_j (x_i - x_j) */
static inline dat_relpos_t dat_relpos_add(dat_relpos_t a, dat_relpos_t b, dat_satcount_t *sat)
{
    return dat_add(a, b, sat);
}
/* g * r for a gain g: alpha y */
static inline dat_real_t dat_mul_relpos(dat_real_t g, dat_relpos_t r, dat_satcount_t *sat)
{
    return dat_mul(g, r, sat);
}
/* g sum_j r_j (alpha y), formed edge by edge: acc = dat_zero(); acc =
 * dat_gain_edge_acc(acc, g, r_j, sat) for every j; dat_gain_edge_end(acc, g,
 * sat).  Here: the sum first, one product at the end (exactly g * (r_0 + r_1
 * + ...)); the fixed build rounds each edge's product instead (dat_fixed.h). */
static inline dat_real_t dat_gain_edge_acc(dat_real_t acc, dat_real_t g, dat_relpos_t r, dat_satcount_t *sat)
{
    (void)g;
    return dat_add(acc, r, sat);
}
static inline dat_real_t dat_gain_edge_end(dat_real_t acc, dat_real_t g, dat_satcount_t *sat)
{
    return dat_mul(g, acc, sat);
}
/* r as a dat_real_t (exact here) */
static inline dat_real_t dat_relpos_to_real(dat_relpos_t r, dat_satcount_t *sat)
{
    (void)sat;
    return r;
}

/* Non-finite input check, accumulated branch-free over many values:
 * acc = DAT_FINACC_INIT; acc = dat_finacc(acc, x)...; dat_finacc_ok(acc).
 * x - x is +0 for every finite x and NaN for NaN and +-Inf; 0 + NaN is NaN;
 * so acc stays exactly 0 iff every x was finite (two FPU instructions per
 * value; -ffast-math would break it, refused at the top of this file). */
typedef dat_real_t dat_finacc_t;
#define DAT_FINACC_INIT ((dat_finacc_t)0)
static inline dat_finacc_t dat_finacc(dat_finacc_t acc, dat_real_t x) { return acc + (x - x); }
static inline int dat_finacc_ok(dat_finacc_t acc) { return acc == (dat_finacc_t)0; }
/* The same check on a result of the step's arithmetic (u_i(k)): with finite
 * inputs a float/double result overflows to +-Inf (or becomes NaN) only when
 * the state has grown beyond the type's range (an unstable loop); fixed
 * point clamps instead and counts it (dat_fixed.h: the identity). */
#define DAT_CHECKS_RESULTS 1 /* dat_finacc_result checks something */
static inline dat_finacc_t dat_finacc_result(dat_finacc_t acc, dat_real_t x) { return dat_finacc(acc, x); }

/* Exact signum as an int (+1, -1, 0; 0 for NaN), and n * a for a small
 * integer n: a * (dat_real_t)n, so gamma * dat_mul_int(...) equals
 * gamma * (sum of dat_sgn values) exactly (small integers are exact). */
static inline int dat_sgn_int(dat_real_t a) { return (a > (dat_real_t)0) - (a < (dat_real_t)0); }
static inline dat_real_t dat_mul_int(dat_real_t a, int n, dat_satcount_t *sat)
{
    (void)sat;
    return a * (dat_real_t)n;
}

/* Boundary layer: sat(a * inv_eps) clamped to [-1, 1]. */
static inline dat_real_t dat_sat_unit(dat_real_t a, dat_real_t inv_eps, dat_satcount_t *sat)
{
    (void)sat;
    dat_real_t s = a * inv_eps;
    if (s > (dat_real_t)1) {
        return (dat_real_t)1;
    }
    if (s < (dat_real_t)-1) {
        return (dat_real_t)-1;
    }
    return s;
}
#endif /* !DAT_ARITH_FIXED */

#endif /* DAT_SCALAR_H */
