/*
 * unit_arith.h - tolerances and helpers of the core unit tests that depend on
 * the arithmetic the core is built with (-DDAT_ARITH_DOUBLE / _FLOAT / _FIXED).
 *
 * One test source, several builds (mk/unit.mk builds test_dat_core.c once per
 * arithmetic).  Rules the tests follow so that a fixed-point build works with
 * the same source:
 *   - every input value is built with dat_from_double() (R() below), never a
 *     float literal used directly as dat_real_t;
 *   - every output is compared after dat_to_double() (D() below);
 *   - NaN/Inf cases only where the arithmetic can represent them
 *     (UNIT_HAVE_NONFINITE: float, double, and fixed point when dat_fixed.h
 *     provides its NaN sentinel DAT_FIXED_NAN).
 *
 * Hand-computed cases use dyadic values (0.5, 0.25, 0.125, ...), exact in
 * every arithmetic, so TOL_ABS only absorbs what a format cannot represent.
 */
#ifndef UNIT_ARITH_H
#define UNIT_ARITH_H

#include <float.h>
#include <math.h>

#include "dat/dat.h"

#if defined(DAT_ARITH_FIXED)
/* One LSB of the fixed format, as a double.  dat_fixed.h defines
 * DAT_FIXED_LSB; without it, measure it at run time (the smallest positive
 * value dat_from_double() of a power of two yields). */
#ifdef DAT_FIXED_LSB
#define UNIT_LSB ((double)(DAT_FIXED_LSB))
#else
static inline double unit_runtime_lsb(void)
{
    double lsb = 1.0;
    for (int e = 0; e < 80; ++e) {
        double v = dat_to_double(dat_from_double(ldexp(1.0, -e)));
        if (!(v > 0.0)) {
            break;
        }
        lsb = v;
    }
    return lsb;
}
#define UNIT_LSB (unit_runtime_lsb())
#endif
/* Hand-computed single step: a few roundings of products, 4 LSB. */
#define TOL_ABS (4.0 * UNIT_LSB)
/* Sum over n agents of u_i - a_i^r: each agent contributes a few rounded
 * products (alpha*y, beta*sum dw, gamma*sum sgn), so 4 LSB per agent. */
#define TOL_SUM(n, scale) (4.0 * (double)(n) * UNIT_LSB)
/* The smallest positive / negative values the format holds. */
#define UNIT_TINY (UNIT_LSB)
#define UNIT_TINY_NORMAL (UNIT_LSB)
/* dat_fixed.h maps NaN/Inf to a sentinel (DAT_FIXED_NAN) that the core's
 * finiteness checks reject; without one, fixed point holds no NaN/Inf. */
#ifdef DAT_FIXED_NAN
#define UNIT_HAVE_NONFINITE 1
#else
#define UNIT_HAVE_NONFINITE 0
#endif

#elif defined(DAT_ARITH_FLOAT)
#define TOL_ABS 1e-6
/* Relative to scale = sum_i (|u_i| + |a_i^r|) + 1. */
#define TOL_SUM(n, scale) (1e-5 * (scale))
#define UNIT_TINY ((double)FLT_TRUE_MIN)
#define UNIT_TINY_NORMAL ((double)FLT_MIN)
#define UNIT_HAVE_NONFINITE 1

#else /* double */
#define TOL_ABS 1e-12
/* Relative to scale = sum_i (|u_i| + |a_i^r|) + 1. */
#define TOL_SUM(n, scale) (1e-9 * (scale))
#define UNIT_TINY (DBL_TRUE_MIN)
#define UNIT_TINY_NORMAL (DBL_MIN)
#define UNIT_HAVE_NONFINITE 1
#endif

#if UNIT_HAVE_NONFINITE
#define UNIT_NAN ((double)NAN)
#define UNIT_INF ((double)INFINITY)
#endif

static inline dat_real_t R(double v) { return dat_from_double(v); }
/* the same for a relative position (its own format in the fixed build) */
static inline dat_relpos_t RP(double v) { return dat_relpos_from_double(v); }
static inline double D(dat_real_t v) { return dat_to_double(v); }

/* assert |actual - expected| <= tol, printing both on failure (CMocka 1.1.5
 * has no assert_double_equal).  Reports the caller's line. */
#define assert_near(actual, expected, tol)                                                    \
    do {                                                                                      \
        const double a_ = (actual);                                                           \
        const double e_ = (expected);                                                         \
        const double t_ = (tol);                                                              \
        if (!(fabs(a_ - e_) <= t_)) {                                                         \
            print_error("%s = %.17g, expected %.17g (|diff| %.3g > tol %.3g)\n", #actual, a_, \
                        e_, fabs(a_ - e_), t_);                                               \
            fail();                                                                           \
        }                                                                                     \
    } while (0)

/* Exact equality of two doubles (NaN never equal), with both printed. */
#define assert_exact(actual, expected)                                                    \
    do {                                                                                  \
        const double a_ = (actual);                                                       \
        const double e_ = (expected);                                                     \
        if (!(a_ == e_)) {                                                                \
            print_error("%s = %.17g, expected exactly %.17g\n", #actual, a_, e_);         \
            fail();                                                                       \
        }                                                                                 \
    } while (0)

#endif /* UNIT_ARITH_H */
