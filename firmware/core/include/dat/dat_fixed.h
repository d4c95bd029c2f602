/*
 * dat_fixed.h - the fixed-point arithmetic of the firmware core
 * (-DDAT_ARITH_FIXED; included by dat_scalar.h, never directly).
 *
 * Format: dat_real_t is a signed 32-bit Q16.15 number (DAT_FIXED_FRAC = 15
 * fraction bits, 16 integer bits, sign): LSB = 2^-15 = 3.0518e-5, range
 * +-65535.99997.  The format was chosen by the range analysis in
 * docs/fixed-point.md: the largest value the paper's scenarios produce is
 * |u| = 48051 (case 1, step 0), which needs 16 integer bits; everything else
 * gets the remaining 15 fraction bits.  Only this default is verified: the
 * code is written for -DDAT_FIXED_FRAC=n (it compiles for 8..24, the #error
 * below), but nothing builds or tests another n (the unit tests' edge values
 * are Q16.15's and fail for other n, and make test-numerics refuses a build
 * whose formats differ from docs/fixed-point.md's); another binary point needs
 * its analysis and tests first.  Likewise -DDAT_FIXED_DT_FRAC (only 31 is
 * built); -DDAT_FIXED_RELPOS_FRAC is tested for 15, 20 and 23 (mk/fixed.mk).
 * The control period has its own format, dat_dt_t = Q0.31 (below), used in the
 * one product dt * d/dt ups (dat_mul_dt), and so have the sensed relative
 * positions, dat_relpos_t = Q11.20 by default (5 bits finer than dat_real_t,
 * -DDAT_FIXED_RELPOS_FRAC=n, DAT_FIXED_FRAC..30; below).
 *
 * Rules (the tests in tests/unit/test_fixed_arith.c check each one):
 *  - Storage int32, products in int64 (one SMULL on Cortex-M3), no signed
 *    overflow anywhere: sums stay 32-bit with the overflow flag of
 *    __builtin_add_overflow / __builtin_sub_overflow (GCC, Clang), formed in
 *    int64 only by the portable fallback (-DDAT_FIXED_PORTABLE, other
 *    compilers); the >> of the fast product path acts on a negative int64
 *    (an arithmetic shift on GCC and Clang, see DAT_FIXED_DEFINE_MUL_), the
 *    portable path shifts magnitudes only.
 *  - The representable range is symmetric, [-DAT_FIXED_MAX, +DAT_FIXED_MAX]
 *    with DAT_FIXED_MAX = INT32_MAX.  Results outside it are clamped to the
 *    nearest bound and counted: one event per clamped result, added to *sat
 *    (when sat is not NULL).  INT32_MIN is never produced by arithmetic: it is
 *    DAT_FIXED_NAN, what dat_from_double() makes of NaN and +-Inf, so that
 *    the core's non-finite input checks work in this build too.
 *  - Rounding is to nearest, ties away from zero, applied to the magnitude:
 *    round(-x) == -round(x) exactly (dat_mul, dat_from_double, dat_recip,
 *    dat_sat_unit).  Algorithm 1's sum property rests on this: an edge term
 *    computed by agent i is the exact negative of the one computed by j.
 *  - dat_add, dat_sub and dat_neg are exact unless they saturate; dat_sgn is
 *    exact; dat_to_double is exact (every Q16.15 value is a double).
 */
#ifndef DAT_FIXED_H
#define DAT_FIXED_H

#include <math.h>   /* NAN */
#include <stddef.h> /* NULL */
#include <stdint.h>

#ifndef DAT_FIXED_FRAC
#define DAT_FIXED_FRAC 15
#endif
#if DAT_FIXED_FRAC < 8 || DAT_FIXED_FRAC > 24
#error "DAT_FIXED_FRAC must be 8..24"
#endif

typedef int32_t dat_real_t;
typedef uint32_t dat_satcount_t;

#define DAT_ARITH_NAME "fixed"
#define DAT_FIXED_ONE ((dat_real_t)1 << DAT_FIXED_FRAC)
#define DAT_FIXED_MAX ((dat_real_t)INT32_MAX)
#define DAT_FIXED_NAN ((dat_real_t)INT32_MIN)
/* The LSB as a double, for test tolerances. */
#define DAT_FIXED_LSB (1.0 / (double)(1L << DAT_FIXED_FRAC))
/* A compile-time constant (c a floating literal), rounded like dat_from_double;
 * the caller keeps c inside the range (no saturation here). */
#define DAT_R(c) ((dat_real_t)((c) * (double)(1L << DAT_FIXED_FRAC) + (((c) < 0) ? -0.5 : 0.5)))

/* Out-of-range results are rare: tell the compiler, so that the common
 * path is "adds; bvs; cmp; beq" (4 instructions on Cortex-M3) and the
 * saturation code sits out of line. */
#if defined(__GNUC__) || defined(__clang__)
#define DAT_FIXED_UNLIKELY_(c) __builtin_expect(!!(c), 0)
#else
#define DAT_FIXED_UNLIKELY_(c) (c)
#endif

/* Internal helpers (trailing underscore: not part of the seam). */
/* It does not stick at UINT32_MAX (the float build's dat_from_double_sat
 * does): every caller counts one step's or one conversion's events, at most
 * a few hundred, into a counter zeroed just before (a local, or dat_init's
 * agent->saturations for 1/eps) and adds a local with the sticking
 * dat_add_saturations. The extra compare does not fit the Cortex-M3
 * image's 16 KiB flash budget (make size: "image exceeds the flash budget"). */
static inline void dat_fixed_count_(dat_satcount_t *sat)
{
    if (sat != NULL) {
        ++*sat;
    }
}

/* Clamp an exact int64 result into [-DAT_FIXED_MAX, DAT_FIXED_MAX], counting
 * (one unsigned compare: v + MAX in [0, 2 MAX] iff v is in range). */
static inline dat_real_t dat_fixed_clamp_(int64_t v, dat_satcount_t *sat)
{
    if ((uint64_t)v + (uint64_t)DAT_FIXED_MAX > 2u * (uint64_t)DAT_FIXED_MAX) {
        dat_fixed_count_(sat);
        return (v < 0) ? -DAT_FIXED_MAX : DAT_FIXED_MAX;
    }
    return (dat_real_t)v;
}

/* Round a non-negative Q(2F) magnitude to QF (nearest, ties up = away from
 * zero once the sign is put back), clamping to DAT_FIXED_MAX with a count. */
static inline uint32_t dat_fixed_round_mag_(uint64_t m, dat_satcount_t *sat)
{
    m = (m + ((uint64_t)1 << (DAT_FIXED_FRAC - 1))) >> DAT_FIXED_FRAC;
    if (m > (uint64_t)DAT_FIXED_MAX) {
        dat_fixed_count_(sat);
        return (uint32_t)DAT_FIXED_MAX;
    }
    return (uint32_t)m;
}

static inline dat_real_t dat_fixed_apply_sign_(uint32_t m, int negative)
{
    /* m <= INT32_MAX, so both conversions and the negation are defined. */
    return negative ? -(dat_real_t)m : (dat_real_t)m;
}

/* A wrapped 32-bit sum/difference r, with the overflow flag of the exact
 * operation: the saturated result (counted).  With the symmetric range,
 * INT32_MIN itself is out of range too. */
static inline dat_real_t dat_fixed_fix_sum_(int overflow, dat_real_t r, dat_satcount_t *sat)
{
    if (overflow) {
        dat_fixed_count_(sat);
        /* on overflow the wrapped result has the wrong sign */
        return (r < 0) ? DAT_FIXED_MAX : -DAT_FIXED_MAX;
    }
    if (r == DAT_FIXED_NAN) {
        dat_fixed_count_(sat);
        return -DAT_FIXED_MAX;
    }
    return r;
}

/* -DDAT_FIXED_PORTABLE forces the fallback (the tests build it too). */
#if (defined(__GNUC__) || defined(__clang__)) && !defined(DAT_FIXED_PORTABLE)
#define DAT_FIXED_ADD_OVF_(a, b, r) __builtin_add_overflow((a), (b), (r))
#define DAT_FIXED_SUB_OVF_(a, b, r) __builtin_sub_overflow((a), (b), (r))
#else
/* Portable fallback: exact in int64; on overflow r gets the wrong sign,
 * like the wrapped result of the builtins. */
static inline int dat_fixed_ovf_(int64_t s, int32_t *r)
{
    if (s > INT32_MAX) {
        *r = -1;
        return 1;
    }
    if (s < INT32_MIN) {
        *r = 0;
        return 1;
    }
    *r = (int32_t)s;
    return 0;
}
#define DAT_FIXED_ADD_OVF_(a, b, r) dat_fixed_ovf_((int64_t)(a) + (int64_t)(b), (r))
#define DAT_FIXED_SUB_OVF_(a, b, r) dat_fixed_ovf_((int64_t)(a) - (int64_t)(b), (r))
#endif

/* ------------------------------------------------------------------ seam */

/* Wire double -> Q16.15: round to nearest (ties away from zero, so
 * dat_from_double(-x) == -dat_from_double(x)), saturate at +-DAT_FIXED_MAX
 * (counted in *sat when not NULL); NaN and +-Inf give DAT_FIXED_NAN. */
static inline int32_t dat_fixed_from_double_(double v, double scale, dat_satcount_t *sat)
{
    if (!(v - v == 0.0)) { /* NaN or +-Inf (NaN compares false) */
        return DAT_FIXED_NAN;
    }
    const int negative = v < 0.0;
    const double m = (negative ? -v : v) * scale; /* exact: scale is a power of 2 */
    if (m >= (double)DAT_FIXED_MAX + 0.5) {
        dat_fixed_count_(sat);
        return negative ? -DAT_FIXED_MAX : DAT_FIXED_MAX;
    }
    uint32_t q = (uint32_t)m;      /* truncation of 0 <= m < 2^31 - 0.5 */
    if (m - (double)q >= 0.5) {    /* the difference is exact */
        ++q;                       /* q <= INT32_MAX still */
    }
    return dat_fixed_apply_sign_(q, negative);
}

static inline dat_real_t dat_from_double_sat(double v, dat_satcount_t *sat)
{
    return dat_fixed_from_double_(v, (double)(1L << DAT_FIXED_FRAC), sat);
}

static inline dat_real_t dat_from_double(double v) { return dat_from_double_sat(v, NULL); }

/* Exact, for a value with lsb 2^-F (a double holds every int32 times a power
 * of 2); DAT_FIXED_NAN gives NaN.  Serves dat_to_double and
 * dat_relpos_to_double. */
static inline double dat_fixed_to_double_(int32_t v, double lsb)
{
    if (v == DAT_FIXED_NAN) {
        return (double)NAN;
    }
    return (double)v * lsb;
}

/* Exact: every Q16.15 value is a double.  DAT_FIXED_NAN gives NaN. */
static inline double dat_to_double(dat_real_t v) { return dat_fixed_to_double_(v, DAT_FIXED_LSB); }

static inline dat_real_t dat_add(dat_real_t a, dat_real_t b, dat_satcount_t *sat)
{
    dat_real_t r;
    const int overflow = DAT_FIXED_ADD_OVF_(a, b, &r);
    if (DAT_FIXED_UNLIKELY_(overflow) || DAT_FIXED_UNLIKELY_(r == DAT_FIXED_NAN)) {
        return dat_fixed_fix_sum_(overflow, r, sat);
    }
    return r;
}

static inline dat_real_t dat_sub(dat_real_t a, dat_real_t b, dat_satcount_t *sat)
{
    dat_real_t r;
    const int overflow = DAT_FIXED_SUB_OVF_(a, b, &r);
    if (DAT_FIXED_UNLIKELY_(overflow) || DAT_FIXED_UNLIKELY_(r == DAT_FIXED_NAN)) {
        return dat_fixed_fix_sum_(overflow, r, sat);
    }
    return r;
}

/* a * b: exact 64-bit product (one SMULL), rounded once to nearest with
 * ties away from zero, which for p = a b (in units of 2^-2F) is
 *     q = floor((p + 2^(F-1) - [p < 0]) / 2^F),
 * the exact negative of the rounding of -p; then clamped (counted).
 * GCC and Clang document >> of a negative value as an arithmetic shift (a
 * floor division) and int64 -> int32 conversion as modular; the fast path
 * relies on both (about 11 instructions on Cortex-M3).  -DDAT_FIXED_PORTABLE
 * and other compilers take the same floor by a logical shift of p + 2^62
 * (>= 0, as |p| <= 2^62); both paths give identical results (tested).
 * One definition serves the three products dat_mul, dat_mul_dt and
 * dat_mul_relpos: NAME(a, b) is the exact product shifted right by SHIFT bits
 * (its fraction bits minus Q16.15's), rounded so.  SHIFT is a constant in
 * each, so each compiles as if written out (the same M3 code as three written
 * copies; a run-time shift made the core 7 % slower on the M3, 535 against 500
 * instructions per step, measured 2026-12-13). */
#if (defined(__GNUC__) || defined(__clang__)) && !defined(DAT_FIXED_PORTABLE)
DAT_STATIC_ASSERT((-3 >> 1) == -2, "dat_fixed.h: arithmetic right shift expected");
#define DAT_FIXED_DEFINE_MUL_(NAME, TA, TB, SHIFT)                                             \
    static inline dat_real_t NAME(TA a, TB b, dat_satcount_t *sat)                              \
    {                                                                                           \
        const int64_t p = (int64_t)a * (int64_t)b;                                              \
        const int64_t q = (p + (((int64_t)1 << ((SHIFT) - 1)) - (p < 0))) >> (SHIFT);           \
        const dat_real_t lo = (dat_real_t)q;                                                    \
        if (q != (int64_t)lo || lo == DAT_FIXED_NAN) {                                          \
            dat_fixed_count_(sat);                                                              \
            return (p < 0) ? -DAT_FIXED_MAX : DAT_FIXED_MAX;                                    \
        }                                                                                       \
        return lo;                                                                              \
    }
#else
#define DAT_FIXED_DEFINE_MUL_(NAME, TA, TB, SHIFT)                                             \
    static inline dat_real_t NAME(TA a, TB b, dat_satcount_t *sat)                              \
    {                                                                                           \
        const int64_t p = (int64_t)a * (int64_t)b;                                              \
        const uint64_t t = (uint64_t)p + ((uint64_t)1 << 62) + ((uint64_t)1 << ((SHIFT) - 1)) - \
                           (uint64_t)(p < 0);                                                   \
        const int64_t q = (int64_t)(t >> (SHIFT)) - ((int64_t)1 << (62 - (SHIFT)));            \
        return dat_fixed_clamp_(q, sat);                                                        \
    }
#endif
DAT_FIXED_DEFINE_MUL_(dat_mul, dat_real_t, dat_real_t, DAT_FIXED_FRAC)

/* -a is exact in the symmetric range; DAT_FIXED_NAN stays DAT_FIXED_NAN. */
static inline dat_real_t dat_neg(dat_real_t a) { return (a == DAT_FIXED_NAN) ? a : -a; }

/* 1/a, rounded to nearest; init only (the boundary layer's 1/eps).
 * 1/0 and results beyond the range saturate (counted). */
static inline dat_real_t dat_recip(dat_real_t a, dat_satcount_t *sat)
{
    if (a == 0) {
        dat_fixed_count_(sat);
        return DAT_FIXED_MAX;
    }
    if (a == DAT_FIXED_NAN) {
        return DAT_FIXED_NAN;
    }
    const int negative = a < 0;
    const uint64_t m = (uint64_t)(negative ? -(int64_t)a : (int64_t)a);
    /* round(2^(2F) / m) = floor((2^(2F+1) + m) / (2m)), exact in uint64 */
    uint64_t q = (((uint64_t)1 << (2 * DAT_FIXED_FRAC + 1)) + m) / (2u * m);
    if (q > (uint64_t)DAT_FIXED_MAX) {
        dat_fixed_count_(sat);
        q = (uint64_t)DAT_FIXED_MAX;
    }
    return dat_fixed_apply_sign_((uint32_t)q, negative);
}

static inline dat_real_t dat_zero(void) { return 0; }
static inline int dat_gt(dat_real_t a, dat_real_t b) { return a > b; }
static inline int dat_is_finite(dat_real_t a) { return a != DAT_FIXED_NAN; }

/* Exact signum: +1, -1 or 0 (and 0 for DAT_FIXED_NAN, like NaN in float). */
static inline dat_real_t dat_sgn(dat_real_t a)
{
    return (a > 0) ? DAT_FIXED_ONE : ((a < 0 && a != DAT_FIXED_NAN) ? -DAT_FIXED_ONE : 0);
}

/* Boundary layer: sat(a * inv_eps) in [-1, 1].  The clamp to +-1 is the
 * function itself, not an overflow: it is never counted. */
static inline dat_real_t dat_sat_unit(dat_real_t a, dat_real_t inv_eps, dat_satcount_t *sat)
{
    (void)sat;
    const int64_t p = (int64_t)a * (int64_t)inv_eps;
    const int negative = p < 0;
    const uint64_t m = negative ? (uint64_t)0 - (uint64_t)p : (uint64_t)p;
    uint32_t q = (uint32_t)DAT_FIXED_ONE;
    if (m < ((uint64_t)DAT_FIXED_ONE << DAT_FIXED_FRAC)) {
        q = dat_fixed_round_mag_(m, NULL); /* <= DAT_FIXED_ONE, cannot clamp */
    }
    return dat_fixed_apply_sign_(q, negative);
}

/* ------------------------------------------------ the control period dt
 * dt gets its own format, Q0.DAT_FIXED_DT_FRAC (default Q0.31: LSB 2^-31 s
 * = 0.47 ns, 2^-32 s <= dt < 1 - 2^-32 s), because in Q16.15 dt = 1 ms is 33 LSB =
 * 1.00708 ms (+0.71 %), an error the Euler step of the filter integrates
 * (docs/fixed-point.md).  Used in one product only, dat_mul_dt. */
#ifndef DAT_FIXED_DT_FRAC
#define DAT_FIXED_DT_FRAC 31
#endif
#if DAT_FIXED_DT_FRAC < DAT_FIXED_FRAC || DAT_FIXED_DT_FRAC > 31
#error "DAT_FIXED_DT_FRAC must be DAT_FIXED_FRAC..31"
#endif
typedef int32_t dat_dt_t;
#define DAT_FIXED_DT_LSB (1.0 / (double)(1LL << DAT_FIXED_DT_FRAC))

/* Seconds -> Q0.DAT_FIXED_DT_FRAC, rounded to nearest (ties away from zero).
 * NaN, +-Inf and |v| that rounds beyond the format (from 2^(31 - F) s - half
 * an LSB, i.e. 1 - 2^-32 s) give DAT_FIXED_NAN, which dat_init rejects
 * (DAT_ERR_DT), as it rejects 0 (|v| < half an LSB, 2^-32 s). */
static inline dat_dt_t dat_dt_from_double(double v)
{
    if (!(v - v == 0.0)) {
        return DAT_FIXED_NAN;
    }
    const int negative = v < 0.0;
    const double m = (negative ? -v : v) * (double)(1LL << DAT_FIXED_DT_FRAC); /* exact */
    if (m >= (double)DAT_FIXED_MAX + 0.5) {
        return DAT_FIXED_NAN;
    }
    uint32_t q = (uint32_t)m;
    if (m - (double)q >= 0.5) {
        ++q;
    }
    return dat_fixed_apply_sign_(q, negative);
}

/* Exact (DAT_FIXED_NAN gives NaN). */
static inline double dat_dt_to_double(dat_dt_t v)
{
    if (v == DAT_FIXED_NAN) {
        return (double)NAN;
    }
    return (double)v * DAT_FIXED_DT_LSB;
}

/* A Q16.15 dt (cfg.dt) -> dat_dt_t, exact (a left shift); values <= 0 stay
 * <= 0 (rejected as dt), values beyond the format give DAT_FIXED_NAN. */
static inline dat_dt_t dat_dt_from_real(dat_real_t v)
{
    if (v <= 0) {
        return v;
    }
    if (v > (DAT_FIXED_MAX >> (DAT_FIXED_DT_FRAC - DAT_FIXED_FRAC))) {
        return DAT_FIXED_NAN;
    }
    return (dat_dt_t)((uint32_t)v << (DAT_FIXED_DT_FRAC - DAT_FIXED_FRAC));
}

/* A usable period: > 0 (DAT_FIXED_NAN is negative). */
static inline int dat_dt_valid(dat_dt_t v) { return v > 0; }

/* dt * a: exact 64-bit product, rounded once to Q16.15 (nearest, ties away
 * from zero, as dat_mul), clamped (counted).  With dt = dat_dt_from_real(d)
 * this equals dat_mul(d, a) bit for bit: the product is the same one shifted
 * left by DAT_FIXED_DT_FRAC - DAT_FIXED_FRAC bits, and the rounding
 * floor((p 2^s + 2^(F+s-1) - c) / 2^(F+s)) = floor((p + 2^(F-1) - c) / 2^F)
 * for c in {0, 1} (tested).  dat_mul's definition with the other shift. */
DAT_FIXED_DEFINE_MUL_(dat_mul_dt, dat_dt_t, dat_real_t, DAT_FIXED_DT_FRAC)

/* ------------------------------------------- the relative positions
 * The sensed relative positions x_i - x_j have their own format,
 * dat_relpos_t = Q(31-R).R with R = DAT_FIXED_RELPOS_FRAC (default 20:
 * Q11.20, LSB 2^-20 m = 0.95 um, range +-2048 m), because they enter u
 * amplified by alpha beta (w = ups - alpha y, u contains beta sum_j (w_i -
 * w_j)): in Q16.15 their LSB, 3.05e-5 m, made a velocity noise floor of about
 * 4e-3 m/s under the boundary layer (docs/fixed-point.md).  alpha y is the
 * Q16.15 sum of the edges' alpha (x_i - x_j), each rounded once from the exact
 * product (dat_mul_relpos, dat_gain_edge_acc); y, the filter input, is the
 * sum in this format (dat_relpos_add), rounded once to Q16.15
 * (dat_relpos_to_real).  Default R = DAT_FIXED_FRAC + 5 (at most 30), so the
 * range is +-2^(31-R) m: +-2048 m with the default Q16.15.
 * NaN and +-Inf give DAT_FIXED_NAN, as in dat_from_double. */
#ifndef DAT_FIXED_RELPOS_FRAC /* follows DAT_FIXED_FRAC: 5 bits finer, at most 30 */
#define DAT_FIXED_RELPOS_FRAC (DAT_FIXED_FRAC + 5 < 30 ? DAT_FIXED_FRAC + 5 : 30)
#endif
#if DAT_FIXED_RELPOS_FRAC < DAT_FIXED_FRAC || DAT_FIXED_RELPOS_FRAC > 30
#error "DAT_FIXED_RELPOS_FRAC must be DAT_FIXED_FRAC..30"
#endif
typedef int32_t dat_relpos_t;
#define DAT_FIXED_RELPOS_LSB (1.0 / (double)(1L << DAT_FIXED_RELPOS_FRAC))
/* A compile-time constant in the relative-position format (as DAT_R). */
#define DAT_RP(c) ((dat_relpos_t)((c) * (double)(1L << DAT_FIXED_RELPOS_FRAC) + (((c) < 0) ? -0.5 : 0.5)))

/* Metres -> dat_relpos_t, rounded and saturated exactly as dat_from_double_sat
 * (the same code with the other scale: nearest, ties away from zero;
 * +-DAT_FIXED_MAX counted in *sat). */
static inline dat_relpos_t dat_relpos_from_double_sat(double v, dat_satcount_t *sat)
{
    return dat_fixed_from_double_(v, (double)(1L << DAT_FIXED_RELPOS_FRAC), sat);
}

static inline dat_relpos_t dat_relpos_from_double(double v) { return dat_relpos_from_double_sat(v, NULL); }

/* Exact (DAT_FIXED_NAN gives NaN). */
static inline double dat_relpos_to_double(dat_relpos_t v) { return dat_fixed_to_double_(v, DAT_FIXED_RELPOS_LSB); }

/* a + b: dat_add's saturating sum (the format does not matter to it). */
static inline dat_relpos_t dat_relpos_add(dat_relpos_t a, dat_relpos_t b, dat_satcount_t *sat)
{
    return dat_add(a, b, sat);
}

/* g * r (g Q16.15, r in the relative-position format) -> Q16.15: exact 64-bit
 * product, rounded once (nearest, ties away from zero, as dat_mul), clamped
 * (counted).  dat_mul's definition with the other shift. */
DAT_FIXED_DEFINE_MUL_(dat_mul_relpos, dat_real_t, dat_relpos_t, DAT_FIXED_RELPOS_FRAC)

/* g sum_j r_j (alpha y) edge by edge (see dat_scalar.h): here each edge's
 * product is rounded to Q16.15 on its own (dat_mul_relpos, antisymmetric) and
 * the rounded products are summed, so that edge (i, j) contributes the exact
 * negative of edge (j, i) and sum_i alpha y_i = 0 exactly, for any alpha
 * (unless a sum saturates); with beta (and gamma, under the boundary layer)
 * integers, as the paper's, the rest of u's edge terms is exact too and the
 * sum property sum_i u_i = sum_i a_i^r of Algorithm 1 holds exactly.  (One
 * rounding of g times the exact sum would not cancel between agents: it made
 * case 1's max |sum x - sum r| 2.1e-4 instead of 7.0e-5 with eps = 0.07.) */
static inline dat_real_t dat_gain_edge_acc(dat_real_t acc, dat_real_t g, dat_relpos_t r, dat_satcount_t *sat)
{
    return dat_add(acc, dat_mul_relpos(g, r, sat), sat);
}
static inline dat_real_t dat_gain_edge_end(dat_real_t acc, dat_real_t g, dat_satcount_t *sat)
{
    (void)g;
    (void)sat;
    return acc;
}

/* r -> Q16.15, rounded to nearest (ties away from zero, on the magnitude);
 * never out of range (the format is coarser).  DAT_FIXED_NAN stays. */
static inline dat_real_t dat_relpos_to_real(dat_relpos_t r, dat_satcount_t *sat)
{
    (void)sat;
#if DAT_FIXED_RELPOS_FRAC == DAT_FIXED_FRAC
    return r;
#else
    if (r == DAT_FIXED_NAN) {
        return r;
    }
    const int negative = r < 0;
    const uint32_t m = negative ? (uint32_t)(-(int64_t)r) : (uint32_t)r;
    const uint32_t s = DAT_FIXED_RELPOS_FRAC - DAT_FIXED_FRAC;
    return dat_fixed_apply_sign_((m + ((uint32_t)1 << (s - 1))) >> s, negative);
#endif
}

/* ------------------------------------------- helpers of the periodic step */

/* Non-finite input check accumulated over many values (see dat_scalar.h):
 * here a flag, set by the marker DAT_FIXED_NAN. */
typedef uint32_t dat_finacc_t;
#define DAT_FINACC_INIT ((dat_finacc_t)0)
static inline dat_finacc_t dat_finacc(dat_finacc_t acc, dat_real_t x)
{
    if (DAT_FIXED_UNLIKELY_(x == DAT_FIXED_NAN)) {
        return 1u;
    }
    return acc;
}
static inline int dat_finacc_ok(dat_finacc_t acc) { return acc == 0u; }
/* A result of the step's arithmetic is never DAT_FIXED_NAN (every operation
 * clamps to +-DAT_FIXED_MAX and counts): nothing to check, no code. */
#define DAT_CHECKS_RESULTS 0 /* dat_finacc_result checks something */
static inline dat_finacc_t dat_finacc_result(dat_finacc_t acc, dat_real_t x)
{
    (void)x;
    return acc;
}

/* Exact signum as an int, and n * a for an integer n (exact, clamped and
 * counted): equals dat_mul(a, n * DAT_FIXED_ONE) bit for bit. */
static inline int dat_sgn_int(dat_real_t a) { return (a > 0) - (a < 0); }
static inline dat_real_t dat_mul_int(dat_real_t a, int n, dat_satcount_t *sat)
{
    return dat_fixed_clamp_((int64_t)a * (int64_t)n, sat);
}

#endif /* DAT_FIXED_H */
