/*
 * test_fixed_arith.c - CMocka tests of the scalar seam (dat_scalar.h) against
 * a double reference.  One source, three builds (-DDAT_ARITH_FIXED / _FLOAT /
 * _DOUBLE, see mk/fixed.mk), each also under ASan+UBSan.
 *
 * The reference of an operation is the exact real result, formed in double
 * (sums and differences of two Q16.15 or binary32 values are exact in
 * binary64; products are checked for exactness with fma), then put through
 * dat_from_double_sat(), which rounds to nearest and saturates.  Tolerances:
 *   - add, sub, neg, sgn, to_double, the saturation counts: exact (0 LSB);
 *   - mul: exact whenever the double product is exact, otherwise within
 *     0.5 LSB of the true product (fixed) / correctly rounded (float);
 *   - recip, sat_unit: 0.5 LSB of the double reference (fixed), 1 ulp (float);
 *     at their edges (fixed build, test_recip_rounding, test_sat_unit_rounding)
 *     0 LSB from the correctly rounded reference, exact ties included: within
 *     0.5 LSB of the true value, ties away from zero.
 * Fixed-point-only cases (ties, +-1 LSB, carries, saturation) are compiled
 * in the fixed build only; the float and double builds check the same
 * identities where they are meaningful (exactness, antisymmetry, no count).
 */
#include <setjmp.h>
#include <stdarg.h>
#include <stddef.h>
#include <stdint.h>
#include <string.h>

#include <cmocka.h>
#include <float.h>
#include <math.h>

#include "dat/dat.h"
#include "unit_rng.h"

#if defined(DAT_ARITH_FIXED)
#define LSB (DAT_FIXED_LSB)
#define MAXV ((double)DAT_FIXED_MAX * LSB)
/* Half an LSB, the rounding bound of one product / conversion. */
#define HALF_LSB (0.5 * LSB)
#elif defined(DAT_ARITH_FLOAT)
#define LSB ((double)FLT_TRUE_MIN)
#define ULP_REL ((double)FLT_EPSILON) /* 1 ulp, relative */
#else
#define LSB (DBL_TRUE_MIN)
#define ULP_REL (DBL_EPSILON)
#endif

static dat_real_t R(double v) { return dat_from_double(v); }
static double D(dat_real_t v) { return dat_to_double(v); }
static dat_relpos_t RP(double v) { return dat_relpos_from_double(v); }
static double DP(dat_relpos_t v) { return dat_relpos_to_double(v); }

/* The reference: exact value -> the arithmetic's representation. */
static dat_real_t ref(double exact, dat_satcount_t *sat) { return dat_from_double_sat(exact, sat); }

#define assert_same(actual, expected)                                                         \
    do {                                                                                      \
        const double a_ = D(actual);                                                          \
        const double e_ = D(expected);                                                        \
        if (!(a_ == e_)) {                                                                    \
            print_error("%s = %.17g, expected exactly %.17g\n", #actual, a_, e_);             \
            fail();                                                                           \
        }                                                                                     \
    } while (0)

#define assert_within(actual, expected, tol)                                                  \
    do {                                                                                      \
        const double a_ = (actual);                                                           \
        const double e_ = (expected);                                                         \
        if (!(fabs(a_ - e_) <= (tol))) {                                                      \
            print_error("%s = %.17g, expected %.17g +- %.3g\n", #actual, a_, e_, (double)(tol)); \
            fail();                                                                           \
        }                                                                                     \
    } while (0)

/* Values representable in every build (dyadic, |v| < 2^15, <= 15 fraction
 * bits), plus the format's own edges in the fixed build. */
static const double values[] = {
    0.0, 1.0, -1.0, 0.5, -0.5, 3.0517578125e-05, -3.0517578125e-05, /* +-2^-15 */
    0.999969482421875, -0.999969482421875,                            /* 1 - 2^-15 */
    1.000030517578125, 2.0, -2.0, 400.0, -450.0, 0.125, -0.375, 20.0, 48051.0, -48051.0,
    1.5, 2.5, -2.5, 0.0009765625, 65535.0, -65535.0, 32768.0, -32768.0,
#if defined(DAT_ARITH_FIXED)
    32767.999969482421875, -32767.999969482421875, /* 30 significant bits */
    65535.999969482421875, -65535.999969482421875, /* +-DAT_FIXED_MAX */
    65535.99993896484375, -65535.99993896484375,   /* MAX - 1 LSB */
    65534.5, -0.000091552734375,
#endif
};
#define NVALUES (sizeof values / sizeof values[0])

/* ------------------------------------------------------------- conversions */

static void test_roundtrip_exact(void **state)
{
    (void)state;
    for (size_t i = 0; i < NVALUES; ++i) {
        dat_satcount_t sat = 0;
        const dat_real_t q = dat_from_double_sat(values[i], &sat);
        assert_true(D(q) == values[i]); /* representable values convert exactly both ways */
        assert_int_equal(sat, 0);
        assert_true(dat_is_finite(q));
    }
}

static void test_from_double_antisymmetric(void **state)
{
    (void)state;
    /* round(-x) == -round(x) for any x, including ties and non-representable values. */
    for (int i = -3000; i <= 3000; ++i) {
        const double x = (double)i * 0.1234567 * LSB * 3.0 + (double)i * 1e-3;
        assert_same(R(-x), dat_neg(R(x)));
    }
}

static void test_nonfinite(void **state)
{
    (void)state;
    assert_false(dat_is_finite(R((double)NAN)));
    assert_false(dat_is_finite(R((double)INFINITY)));
    assert_false(dat_is_finite(R(-(double)INFINITY)));
    assert_true(isnan(D(R((double)NAN))));
    assert_true(dat_is_finite(R(0.0)));
    assert_true(D(dat_sgn(R((double)NAN))) == 0.0); /* like sgn(NaN) == 0 in float */
    /* dat_neg of the non-finite value stays non-finite (dat_fixed.h: "DAT_FIXED_NAN
     * stays DAT_FIXED_NAN"; negating INT32_MIN would be -INT32_MAX or overflow) */
    assert_true(isnan(D(dat_neg(R((double)NAN)))));
    assert_false(dat_is_finite(dat_neg(R((double)NAN))));
#if defined(DAT_ARITH_FIXED)
    assert_int_equal(dat_neg(DAT_FIXED_NAN), DAT_FIXED_NAN);
    assert_int_equal(dat_neg(R((double)INFINITY)), DAT_FIXED_NAN);
#endif
}

#if defined(DAT_ARITH_FIXED)
static void test_from_double_ties_and_lsb(void **state)
{
    (void)state;
    /* round to nearest, ties away from zero (never to even) */
    static const struct { double in_lsb, out_lsb; } cases[] = {
        {0.0, 0}, {0.25, 0}, {0.4999999, 0}, {0.5, 1}, {0.75, 1}, {1.0, 1}, {1.4999999, 1},
        {1.5, 2}, {2.5, 3}, {3.5, 4}, {-0.5, -1}, {-0.4999999, 0}, {-1.5, -2}, {-2.5, -3},
        {32767.5, 32768}, {-32767.5, -32768},
    };
    for (size_t i = 0; i < sizeof cases / sizeof cases[0]; ++i) {
        assert_true(D(R(cases[i].in_lsb * LSB)) == cases[i].out_lsb * LSB);
    }
    /* just below a tie: 0.5 LSB - 1 ulp(double) rounds down */
    assert_int_equal(R(nextafter(0.5 * LSB, 0.0)), 0);
    assert_int_equal(R(nextafter(-0.5 * LSB, 0.0)), 0);
    assert_int_equal(R(nextafter(1.5 * LSB, 0.0)), 1);
    /* the LSB is what DAT_FIXED_LSB says */
    assert_int_equal(R(LSB), 1);
    assert_int_equal(R(-LSB), -1);
    assert_true(LSB == ldexp(1.0, -DAT_FIXED_FRAC));
}

static void test_from_double_saturates(void **state)
{
    (void)state;
    dat_satcount_t sat = 0;
    /* MAX + 0.49 LSB rounds to MAX: no saturation */
    assert_int_equal(dat_from_double_sat(MAXV + 0.49 * LSB, &sat), DAT_FIXED_MAX);
    assert_int_equal(sat, 0);
    /* MAX + 0.5 LSB would round to MAX + 1: saturates */
    assert_int_equal(dat_from_double_sat(MAXV + 0.5 * LSB, &sat), DAT_FIXED_MAX);
    assert_int_equal(sat, 1);
    assert_int_equal(dat_from_double_sat(-(MAXV + 0.5 * LSB), &sat), -DAT_FIXED_MAX);
    assert_int_equal(sat, 2);
    assert_int_equal(dat_from_double_sat(70000.0, &sat), DAT_FIXED_MAX);
    assert_int_equal(dat_from_double_sat(-1e300, &sat), -DAT_FIXED_MAX);
    assert_int_equal(sat, 4);
    /* INT32_MIN is never produced by saturation: it is the non-finite marker */
    assert_int_equal(dat_from_double_sat(-65536.0, &sat), -DAT_FIXED_MAX);
    assert_int_equal(sat, 5);
    /* NaN/Inf are not saturation events */
    (void)dat_from_double_sat((double)NAN, &sat);
    (void)dat_from_double_sat((double)INFINITY, &sat);
    assert_int_equal(sat, 5);
    /* NULL counter is allowed */
    assert_int_equal(dat_from_double(1e9), DAT_FIXED_MAX);
    assert_int_equal(dat_from_double(-1e9), -DAT_FIXED_MAX);
}
#else
/* The floating-point builds: float clamps a finite double beyond +-FLT_MAX
 * (it would become +-Inf) and counts it; double converts exactly.  Neither
 * counts anything else, NaN and +-Inf pass through uncounted. */
static void test_from_double_range(void **state)
{
    (void)state;
    dat_satcount_t sat = 0;
    assert_same(dat_from_double_sat((double)FLT_MAX, &sat), R((double)FLT_MAX));
    assert_int_equal(sat, 0);
#if defined(DAT_ARITH_FLOAT)
    /* the first double above FLT_MAX is clamped and counted (it is outside
     * float's range, though IEEE rounding would give FLT_MAX up to 2^103 above) */
    assert_true(dat_from_double_sat(nextafter((double)FLT_MAX, (double)INFINITY), &sat) == FLT_MAX);
    assert_int_equal(sat, 1);
    assert_true(dat_from_double_sat(-nextafter((double)FLT_MAX, (double)INFINITY), &sat) == -FLT_MAX);
    assert_int_equal(sat, 2);
    assert_true(dat_from_double_sat(nextafter((double)FLT_MAX, 0.0), &sat) == FLT_MAX); /* rounds, in range */
    assert_int_equal(sat, 2);
    sat = 0;
    assert_true(dat_from_double_sat(1e39, &sat) == FLT_MAX);
    assert_int_equal(sat, 1);
    assert_true(dat_from_double_sat(-1e300, &sat) == -FLT_MAX);
    assert_int_equal(sat, 2);
    assert_true(dat_from_double(1e39) == FLT_MAX); /* NULL counter */
    assert_true(dat_relpos_from_double_sat(-1e39, &sat) == -FLT_MAX);
    assert_int_equal(sat, 3);
    /* the count sticks at its maximum instead of wrapping to 0 */
    sat = UINT32_MAX - 1u;
    assert_true(dat_from_double_sat(1e39, &sat) == FLT_MAX);
    assert_true(sat == UINT32_MAX);
    assert_true(dat_from_double_sat(-1e39, &sat) == -FLT_MAX);
    assert_true(sat == UINT32_MAX);
    sat = 3;
#else
    assert_true(dat_from_double_sat(1e39, &sat) == 1e39);
    assert_true(dat_from_double_sat(-1e300, &sat) == -1e300);
    assert_int_equal(sat, 0);
#endif
    const dat_satcount_t before = sat;
    assert_true(isnan(D(dat_from_double_sat((double)NAN, &sat))));
    assert_true(isinf(D(dat_from_double_sat((double)INFINITY, &sat))));
    assert_true(D(dat_from_double_sat(-(double)INFINITY, &sat)) < 0.0);
    assert_int_equal(sat, before);
}
#endif

/* ----------------------------------------------------------------- add/sub */

static void test_add_sub_against_reference(void **state)
{
    (void)state;
    for (size_t i = 0; i < NVALUES; ++i) {
        for (size_t j = 0; j < NVALUES; ++j) {
            const dat_real_t a = R(values[i]);
            const dat_real_t b = R(values[j]);
            dat_satcount_t s_ref = 0, s_op = 0;
            /* the exact sum of two representable values is exact in double */
            assert_same(dat_add(a, b, &s_op), ref(D(a) + D(b), &s_ref));
            assert_same(dat_sub(a, b, &s_op), ref(D(a) - D(b), &s_ref));
            assert_int_equal(s_op, s_ref); /* saturation: exact, counted once per result */
            /* add/sub are antisymmetric and commutative as the reals are */
            assert_same(dat_add(a, b, NULL), dat_add(b, a, NULL));
            assert_same(dat_sub(a, b, NULL), dat_neg(dat_sub(b, a, NULL)));
            assert_same(dat_add(dat_neg(a), dat_neg(b), NULL), dat_neg(dat_add(a, b, NULL)));
        }
    }
}

#if defined(DAT_ARITH_FIXED)
static void test_add_sub_carry_edges(void **state)
{
    (void)state;
    dat_satcount_t sat = 0;
    const dat_real_t one = DAT_FIXED_ONE;
    /* carry from the fraction into the integer part, and borrows back */
    assert_int_equal(dat_add(one - 1, 1, &sat), one);
    assert_int_equal(dat_sub(one, 1, &sat), one - 1);
    assert_int_equal(dat_add(-1, 1, &sat), 0);
    assert_int_equal(dat_add(-one + 1, -1, &sat), -one);
    assert_int_equal(dat_add(0xFFFF, 1, &sat), 0x10000);          /* carry into bit 16 */
    assert_int_equal(dat_add(0x7FFFFF, 1, &sat), 0x800000);       /* into bit 23 */
    assert_int_equal(dat_add(INT32_MAX - 1, 1, &sat), INT32_MAX); /* up to MAX exactly */
    assert_int_equal(dat_sub(-INT32_MAX + 1, 1, &sat), -INT32_MAX);
    assert_int_equal(dat_add(INT32_MAX, -INT32_MAX, &sat), 0);
    assert_int_equal(sat, 0);
    /* must saturate: one event per clamped result */
    assert_int_equal(dat_add(DAT_FIXED_MAX, 1, &sat), DAT_FIXED_MAX);
    assert_int_equal(sat, 1);
    assert_int_equal(dat_add(-DAT_FIXED_MAX, -1, &sat), -DAT_FIXED_MAX); /* not INT32_MIN */
    assert_int_equal(sat, 2);
    assert_int_equal(dat_sub(-DAT_FIXED_MAX, 1, &sat), -DAT_FIXED_MAX);
    assert_int_equal(dat_sub(DAT_FIXED_MAX, -DAT_FIXED_MAX, &sat), DAT_FIXED_MAX);
    assert_int_equal(dat_add(DAT_FIXED_MAX, DAT_FIXED_MAX, &sat), DAT_FIXED_MAX);
    assert_int_equal(dat_sub(-DAT_FIXED_MAX, DAT_FIXED_MAX, &sat), -DAT_FIXED_MAX);
    assert_int_equal(sat, 6);
    /* 40000 + 40000 m/s^2 does not fit Q16.15 */
    assert_int_equal(dat_add(R(40000.0), R(40000.0), &sat), DAT_FIXED_MAX);
    assert_int_equal(sat, 7);
    /* NULL counter */
    assert_int_equal(dat_add(DAT_FIXED_MAX, DAT_FIXED_MAX, NULL), DAT_FIXED_MAX);
}
#endif

/* --------------------------------------------------------------------- mul */

static void check_mul(dat_real_t a, dat_real_t b)
{
    dat_satcount_t s_op = 0, s_ref = 0;
    const double exact = D(a) * D(b);
    const double resid = fma(D(a), D(b), -exact); /* 0 iff the double product is exact */
    const dat_real_t got = dat_mul(a, b, &s_op);
    const dat_real_t want = ref(exact, &s_ref);
    if (resid == 0.0) {
        assert_same(got, want);
        assert_int_equal(s_op, s_ref);
    } else {
#if defined(DAT_ARITH_FIXED)
        if (s_op == 0) {
            assert_within(D(got), exact, HALF_LSB + fabs(resid)); /* <= 0.5 LSB */
        } else {
            assert_true(fabs(exact) >= MAXV);
        }
#else
        assert_same(got, want); /* binary32 via binary64: correctly rounded */
#endif
    }
    /* antisymmetric: (-a) b == -(a b) == a (-b), exactly */
    assert_same(dat_mul(dat_neg(a), b, NULL), dat_neg(got));
    assert_same(dat_mul(a, dat_neg(b), NULL), dat_neg(got));
    assert_same(dat_mul(b, a, NULL), got);
}

static void test_mul_against_reference(void **state)
{
    (void)state;
    for (size_t i = 0; i < NVALUES; ++i) {
        for (size_t j = 0; j < NVALUES; ++j) {
            check_mul(R(values[i]), R(values[j]));
        }
    }
    /* non-dyadic gains and dt times typical signals */
    static const double g[] = {0.001, 0.1, 2.0, 5.0, 0.3, 1.0 / 3.0, 123.456};
    static const double x[] = {1e-4, -0.0789, 11.04, -51.67, 0.05612, 3.3333, -2.9626};
    for (size_t i = 0; i < sizeof g / sizeof g[0]; ++i) {
        for (size_t j = 0; j < sizeof x / sizeof x[0]; ++j) {
            check_mul(R(g[i]), R(x[j]));
        }
    }
}

static void test_mul_integer_gain_exact(void **state)
{
    (void)state;
    /* An integer-valued gain times any value is exact (no rounding): with the
     * paper's gains (20, 400, 5, 10, 450, 50, 2) every gain product is exact,
     * so Algorithm 1's per-agent sums cancel exactly across the graph. */
    static const double gains[] = {2.0, 5.0, 20.0, 50.0, 400.0, 450.0};
    for (size_t i = 0; i < sizeof gains / sizeof gains[0]; ++i) {
        for (int k = -500; k <= 500; ++k) {
            const dat_real_t v = R((double)k * 0.00123);
            dat_satcount_t sat = 0;
            const double exact = gains[i] * D(v);
#if defined(DAT_ARITH_FIXED)
            assert_true(D(dat_mul(R(gains[i]), v, &sat)) == exact);
#else
            assert_same(dat_mul(R(gains[i]), v, &sat), ref(exact, NULL)); /* rounded once */
#endif
            assert_int_equal(sat, 0);
        }
    }
}

#if defined(DAT_ARITH_FIXED)
static void test_mul_ties_and_saturation(void **state)
{
    (void)state;
    dat_satcount_t sat = 0;
    const dat_real_t half = R(0.5);
    /* ties away from zero, on the magnitude */
    assert_int_equal(dat_mul(half, 1, &sat), 1);   /* 0.5 LSB -> 1 */
    assert_int_equal(dat_mul(half, -1, &sat), -1); /* -0.5 LSB -> -1 */
    assert_int_equal(dat_mul(-half, -1, &sat), 1);
    assert_int_equal(dat_mul(half, 3, &sat), 2);   /* 1.5 -> 2 */
    assert_int_equal(dat_mul(half, 5, &sat), 3);   /* 2.5 -> 3, not 2 (to even) */
    assert_int_equal(dat_mul(half, -5, &sat), -3);
    assert_int_equal(dat_mul(R(0.25), 1, &sat), 0);   /* 0.25 LSB -> 0 */
    assert_int_equal(dat_mul(R(0.75), 1, &sat), 1);
    assert_int_equal(dat_mul(R(0.25), -1, &sat), 0);  /* no negative zero issue: 0 */
    assert_int_equal(dat_mul(1, 1, &sat), 0);         /* 2^-30 -> 0 */
    assert_int_equal(dat_mul(DAT_FIXED_ONE, DAT_FIXED_MAX, &sat), DAT_FIXED_MAX);
    assert_int_equal(dat_mul(-DAT_FIXED_ONE, DAT_FIXED_MAX, &sat), -DAT_FIXED_MAX);
    assert_int_equal(sat, 0);
    /* the largest products that still fit, and the smallest that do not */
    assert_int_equal(dat_mul(R(2.0), R(32767.999969482421875), &sat), DAT_FIXED_MAX - 1);
    assert_int_equal(sat, 0);
    assert_int_equal(dat_mul(R(2.0), R(32768.0), &sat), DAT_FIXED_MAX);
    assert_int_equal(sat, 1);
    assert_int_equal(dat_mul(R(-2.0), R(32768.0), &sat), -DAT_FIXED_MAX);
    assert_int_equal(sat, 2);
    assert_int_equal(dat_mul(R(400.0), R(164.0), &sat), DAT_FIXED_MAX); /* 65600 */
    assert_int_equal(dat_mul(DAT_FIXED_MAX, DAT_FIXED_MAX, &sat), DAT_FIXED_MAX);
    assert_int_equal(dat_mul(DAT_FIXED_MAX, -DAT_FIXED_MAX, &sat), -DAT_FIXED_MAX);
    assert_int_equal(sat, 5);
    /* 400 * 163.8 = 65520 fits */
    assert_int_equal(dat_mul(R(400.0), R(163.8), &sat), R(400.0 * D(R(163.8))));
    assert_int_equal(sat, 5);
}
#endif

/* ------------------------------------------------------------ sgn, neg, ... */

static void test_sgn_exact(void **state)
{
    (void)state;
    for (size_t i = 0; i < NVALUES; ++i) {
        const dat_real_t a = R(values[i]);
        const double want = values[i] > 0.0 ? 1.0 : (values[i] < 0.0 ? -1.0 : 0.0);
        assert_true(D(dat_sgn(a)) == want);
        assert_same(dat_sgn(dat_neg(a)), dat_neg(dat_sgn(a)));
        assert_true(D(dat_neg(a)) == -values[i]);
    }
    assert_true(D(dat_sgn(R(LSB))) == 1.0); /* the smallest positive value */
    assert_true(D(dat_sgn(R(-LSB))) == -1.0);
    assert_true(D(dat_sgn(dat_zero())) == 0.0);
    assert_true(dat_gt(R(LSB), dat_zero()));
    assert_false(dat_gt(dat_zero(), dat_zero()));
    assert_true(dat_gt(dat_zero(), R(-LSB)));
}

static void test_recip(void **state)
{
    (void)state;
    static const double e[] = {0.01, 0.05, 0.001, 0.5, 2.0, -0.01, 1.0, 0.3};
    for (size_t i = 0; i < sizeof e / sizeof e[0]; ++i) {
        dat_satcount_t sat = 0;
        const dat_real_t q = R(e[i]);
        const double want = 1.0 / D(q);
        const dat_real_t got = dat_recip(q, &sat);
        assert_int_equal(sat, 0);
#if defined(DAT_ARITH_FIXED)
        assert_within(D(got), want, HALF_LSB);
#else
        assert_within(D(got), want, fabs(want) * ULP_REL);
#endif
        assert_same(dat_recip(dat_neg(q), NULL), dat_neg(got));
    }
#if defined(DAT_ARITH_FIXED)
    dat_satcount_t sat = 0;
    assert_int_equal(dat_recip(0, &sat), DAT_FIXED_MAX); /* 1/0 saturates */
    assert_int_equal(sat, 1);
    assert_int_equal(dat_recip(1, &sat), (dat_real_t)1 << 30); /* 1/2^-15 = 32768: fits */
    assert_int_equal(sat, 1);
    assert_int_equal(dat_recip(-1, &sat), -((dat_real_t)1 << 30));
    assert_int_equal(dat_recip(DAT_FIXED_ONE, &sat), DAT_FIXED_ONE);
    assert_int_equal(sat, 1);
#endif
}

static void test_sat_unit(void **state)
{
    (void)state;
    const dat_real_t inv_eps = R(100.0); /* eps = 0.01 */
    static const double s[] = {0.0, 0.001, -0.001, 0.005, -0.0075, 0.01, -0.01,
                               0.02, -0.5, 40.0, -40.0, 30000.0, -30000.0};
    for (size_t i = 0; i < sizeof s / sizeof s[0]; ++i) {
        dat_satcount_t sat = 0;
        const dat_real_t a = R(s[i]);
        double want = D(a) * 100.0;
        want = want > 1.0 ? 1.0 : (want < -1.0 ? -1.0 : want);
        const dat_real_t got = dat_sat_unit(a, inv_eps, &sat);
#if defined(DAT_ARITH_FIXED)
        assert_within(D(got), want, HALF_LSB);
#else
        assert_within(D(got), want, ULP_REL);
#endif
        assert_true(D(got) <= 1.0 && D(got) >= -1.0);
        assert_int_equal(sat, 0); /* clamping to +-1 is the function, not an overflow */
        assert_same(dat_sat_unit(dat_neg(a), inv_eps, NULL), dat_neg(got));
    }
#if defined(DAT_ARITH_FIXED)
    /* a product far beyond the int32 range still gives exactly +-1, uncounted */
    dat_satcount_t sat = 0;
    assert_int_equal(dat_sat_unit(DAT_FIXED_MAX, DAT_FIXED_MAX, &sat), DAT_FIXED_ONE);
    assert_int_equal(dat_sat_unit(-DAT_FIXED_MAX, DAT_FIXED_MAX, &sat), -DAT_FIXED_ONE);
    assert_int_equal(dat_sat_unit(1, DAT_FIXED_ONE, &sat), 1); /* 1 LSB * 1 */
    assert_int_equal(sat, 0);
#endif
}

#if defined(DAT_ARITH_FIXED)
/* Rounding of dat_recip and dat_sat_unit at their edges.  Reference: the
 * double result, put through ref() (dat_from_double_sat: nearest, ties away
 * from zero).  Tolerance 0 LSB against that reference, i.e. within 0.5 LSB of
 * the exact value, ties away from zero:
 *   - dat_recip(a): 1.0 / D(a) is the correctly rounded double of 2^30 / a
 *     (in LSB); its error, below 2^-22 LSB, cannot move it across a rounding
 *     boundary of Q16.15, because 2^30 / m for 1 <= m <= 2^31 - 1 is never a
 *     tie and is at least 1 / (2m) LSB away from one, always more than that
 *     error (so the reference is exact);
 *   - dat_sat_unit(a, g): D(a) * D(g) is exact in double whenever it is below
 *     1 in magnitude (|a g| < 2^30 LSB^2), so the reference is exact, ties
 *     included; beyond it the result is +-1 exactly. */
static void check_recip_exact(dat_real_t a)
{
    dat_satcount_t sat = 0;
    const dat_real_t got = dat_recip(a, &sat);
    const dat_real_t want = ref(1.0 / D(a), NULL);
    if (got != want) {
        print_error("dat_recip(%ld LSB) = %ld LSB, expected %ld LSB (1/%.17g = %.17g)\n", (long)a, (long)got,
                    (long)want, D(a), 1.0 / D(a));
        fail();
    }
    assert_int_equal(sat, 0);
    assert_int_equal(dat_recip(dat_neg(a), NULL), dat_neg(got)); /* antisymmetric */
}

static void test_recip_rounding(void **state)
{
    (void)state;
    /* exact values: 2^30 / m, rounded to nearest (ties cannot occur) */
    assert_int_equal(dat_recip(6, NULL), 178956971);   /* 178956970.67: up, not truncated */
    assert_int_equal(dat_recip(5, NULL), 214748365);   /* 214748364.8 */
    assert_int_equal(dat_recip(3, NULL), 357913941);   /* 357913941.33: down */
    assert_int_equal(dat_recip(-6, NULL), -178956971); /* the magnitude is rounded */
    /* eps = 0.05 is 1638 LSB (0.0499878); 1/eps = 655520.04 LSB -> 655520 = 20.00488 */
    assert_int_equal(DAT_R(0.05), 1638);
    assert_int_equal(dat_recip(DAT_R(0.05), NULL), 655520);
    assert_int_equal(dat_recip(DAT_R(2.0), NULL), DAT_FIXED_ONE / 2); /* eps = 2: exact */
    assert_int_equal(dat_recip(DAT_FIXED_MAX, NULL), 1);          /* 2^30 / (2^31 - 1) = 0.50000000023 LSB: 1 */
    assert_int_equal(dat_recip(DAT_FIXED_MAX / 2, NULL), 1);      /* 2^30 / (2^30 - 1) = 1.000000001 LSB */
    assert_int_equal(dat_recip(DAT_FIXED_MAX / 2 + 2, NULL), 1);  /* 2^30 / (2^30 + 1) = 0.999999999 LSB */
    /* every small magnitude (fractions of both sides of 0.5), and edge values */
    for (dat_real_t m = 1; m <= 5000; ++m) {
        check_recip_exact(m);
    }
    static const dat_real_t edges[] = {
        DAT_FIXED_ONE - 1, DAT_FIXED_ONE + 1, 3 * DAT_FIXED_ONE, 7 * DAT_FIXED_ONE + 3,
        (dat_real_t)1 << 20, ((dat_real_t)1 << 20) + 1, 43691, 43690, 87381,
        (dat_real_t)1 << 29, ((dat_real_t)1 << 29) + 1, ((dat_real_t)1 << 30) - 1, (dat_real_t)1 << 30,
        ((dat_real_t)1 << 30) + 1, DAT_FIXED_MAX - 1, DAT_FIXED_MAX,
    };
    for (size_t i = 0; i < sizeof edges / sizeof edges[0]; ++i) {
        check_recip_exact(edges[i]);
    }
    uint64_t rng = 0x9e3779b97f4a7c15u;
    int above_half = 0;
    for (int i = 0; i < 20000; ++i) {
        const dat_real_t m = (dat_real_t)(unit_rng_next(&rng) % (uint64_t)DAT_FIXED_MAX) + 1;
        check_recip_exact(m);
        above_half += ((((uint64_t)1 << 30) % (uint64_t)m) * 2u >= (uint64_t)m);
    }
    assert_true(above_half > 1000); /* the draws do round up, not only down */
}

static void check_sat_unit_exact(dat_real_t a, dat_real_t g)
{
    dat_satcount_t sat = 0;
    const dat_real_t got = dat_sat_unit(a, g, &sat);
    double p = D(a) * D(g); /* exact when |p| < 1 (above); +-1 beyond */
    p = p > 1.0 ? 1.0 : (p < -1.0 ? -1.0 : p);
    const dat_real_t want = ref(p, NULL);
    if (got != want) {
        print_error("dat_sat_unit(%ld, %ld LSB) = %ld LSB, expected %ld LSB (%.17g * %.17g)\n", (long)a, (long)g,
                    (long)got, (long)want, D(a), D(g));
        fail();
    }
    assert_int_equal(sat, 0); /* the clamp to +-1 is the function: never counted */
    assert_int_equal(dat_sat_unit(dat_neg(a), g, NULL), dat_neg(got));
    assert_int_equal(dat_sat_unit(a, dat_neg(g), NULL), dat_neg(got));
}

static void test_sat_unit_rounding(void **state)
{
    (void)state;
    /* exact ties: p = (2k + 1) 2^14 LSB^2 rounds away from zero */
    assert_int_equal(dat_sat_unit(1, DAT_FIXED_ONE / 2, NULL), 1);  /* 0.5 LSB -> 1 */
    assert_int_equal(dat_sat_unit(-1, DAT_FIXED_ONE / 2, NULL), -1);
    assert_int_equal(dat_sat_unit(3, DAT_FIXED_ONE / 2, NULL), 2);  /* 1.5 LSB -> 2 */
    assert_int_equal(dat_sat_unit(5, DAT_FIXED_ONE / 2, NULL), 3);  /* 2.5 LSB -> 3, not 2 (even) */
    assert_int_equal(dat_sat_unit(-5, DAT_FIXED_ONE / 2, NULL), -3);
    /* just either side of a tie */
    assert_int_equal(dat_sat_unit(1, DAT_FIXED_ONE / 2 + 1, NULL), 1); /* 0.50003 LSB */
    assert_int_equal(dat_sat_unit(1, DAT_FIXED_ONE / 2 - 1, NULL), 0); /* 0.49997 LSB */
    /* not exact products, fraction above 0.5: rounded up, not truncated */
    assert_int_equal(dat_sat_unit(3, 3 * DAT_FIXED_ONE / 4, NULL), 2); /* 2.25 -> 2 */
    assert_int_equal(dat_sat_unit(7, 3 * DAT_FIXED_ONE / 4, NULL), 5); /* 5.25 -> 5 */
    assert_int_equal(dat_sat_unit(1, 3 * DAT_FIXED_ONE / 4, NULL), 1); /* 0.75 -> 1 */
    assert_int_equal(dat_sat_unit(DAT_R(0.01), 655520, NULL), 6562); /* 328 LSB * 20.00488: 6561.60 LSB */
    /* the clamp edge: |a g| just below, at and above 2^30 LSB^2 (= 1.0) */
    assert_int_equal(dat_sat_unit(DAT_FIXED_ONE - 1, DAT_FIXED_ONE, NULL), DAT_FIXED_ONE - 1);
    assert_int_equal(dat_sat_unit(DAT_FIXED_ONE, DAT_FIXED_ONE, NULL), DAT_FIXED_ONE);
    assert_int_equal(dat_sat_unit(DAT_FIXED_ONE + 1, DAT_FIXED_ONE, NULL), DAT_FIXED_ONE);
    assert_int_equal(dat_sat_unit(2 * DAT_FIXED_ONE - 1, DAT_FIXED_ONE / 2, NULL), DAT_FIXED_ONE); /* 32767.5 */
    assert_int_equal(dat_sat_unit(2 * DAT_FIXED_ONE - 3, DAT_FIXED_ONE / 2, NULL), DAT_FIXED_ONE - 1); /* 32766.5 */
    assert_int_equal(dat_sat_unit(-(2 * DAT_FIXED_ONE - 1), DAT_FIXED_ONE / 2, NULL), -DAT_FIXED_ONE);
    /* a grid of small operands (every rounding case) and the boundary layer's 1/eps */
    for (dat_real_t a = -300; a <= 300; ++a) {
        for (dat_real_t g = 0; g <= 3 * DAT_FIXED_ONE; g += 997) {
            check_sat_unit_exact(a, g);
        }
        check_sat_unit_exact(a, DAT_FIXED_ONE / 2);
        check_sat_unit_exact(a, 655520); /* 1/R(0.05) */
        check_sat_unit_exact(a, dat_recip(DAT_R(0.07), NULL));
    }
    static const dat_real_t big[] = {0, 1, DAT_FIXED_ONE, DAT_FIXED_MAX - 1, DAT_FIXED_MAX};
    for (size_t i = 0; i < sizeof big / sizeof big[0]; ++i) {
        for (size_t j = 0; j < sizeof big / sizeof big[0]; ++j) {
            check_sat_unit_exact(big[i], big[j]);
        }
    }
    uint64_t rng = 0x2545f4914f6cdd1du;
    for (int i = 0; i < 20000; ++i) {
        const uint64_t r = unit_rng_next(&rng);
        /* |a| up to 2^(r % 31), g up to 2^16 LSB: both sides of the clamp */
        const dat_real_t a = (dat_real_t)((r >> 8) % ((uint64_t)1 << (r % 31))) * ((r & 128) ? -1 : 1);
        const dat_real_t g = (dat_real_t)((r >> 40) % ((uint64_t)1 << 21));
        check_sat_unit_exact(a, g);
    }
}
#endif

/* --------------------------------------------- counting through the core */

static dat_config_t alg2_cfg(double beta)
{
    dat_config_t c;
    memset(&c, 0, sizeof c);
    c.algorithm = DAT_ALG2_INI_FREE;
    c.dim = 1;
    c.num_neighbors = 1;
    c.alpha = R(10.0);
    c.beta = R(beta);
    c.gamma = R(50.0);
    c.kappa = R(2.0);
    c.dt = R(0.0009765625);
    return c;
}

static void test_core_counts_saturations(void **state)
{
    (void)state;
    dat_agent_t ag;
    dat_config_t c = alg2_cfg(450.0);
    assert_int_equal(dat_init(&ag, &c), DAT_OK);
    dat_sensors_t s;
    memset(&s, 0, sizeof s);
    for (unsigned k = 0; k < DAT_MAX_DIM; ++k) {
        s.rel_pos[0][k] = s.pos[k] = s.vel[k] = s.r[k] = s.vr[k] = s.ar[k] = dat_zero();
    }
    dat_real_t u[DAT_MAX_DIM], w[DAT_MAX_DIM];
    /* in range: no event */
    s.rel_pos[0][0] = RP(2.0); /* w = -20, beta w = -9000 */
    assert_int_equal(dat_step(&ag, &s, NULL, u, w), DAT_OK);
    assert_int_equal(ag.saturations, 0);
    assert_within(D(w[0]), -20.0, 0.0);
    /* y = 200: alpha y = 2000, w = -2000 - ..., beta w ~ -9e5: beyond Q16.15 */
    dat_reset(&ag);
    s.rel_pos[0][0] = RP(200.0);
    assert_int_equal(dat_step(&ag, &s, NULL, u, w), DAT_OK);
#if defined(DAT_ARITH_FIXED)
    assert_true(ag.saturations > 0);
    assert_true(D(u[0]) == -MAXV); /* u = -2000 - 9e5 - 50: clamped, not wrapped */
    const dat_satcount_t once = ag.saturations;
    assert_int_equal(dat_step(&ag, &s, NULL, u, w), DAT_OK);
    assert_true(ag.saturations > once); /* the agent's count accumulates */
#else
    assert_int_equal(ag.saturations, 0);
    assert_within(D(u[0]), -2000.0 - 450.0 * 2000.0 - 50.0, 1e6 * ULP_REL);
#endif
}

/* One saturating operation of dat_step at a time, with an exact count: each
 * case's inputs make exactly one of the core's counted operations leave its
 * format (Q16.15: +-65536; the relative positions' sum: their own), derived
 * below with every other operation of the step in range, so that the count is
 * 1 in fixed point (2 where two operations of the same sign cannot be separated,
 * said so; float and double count none, and run the cases for DAT_OK only).  (The test above asks only "some"; an
 * operation whose count was dropped passed it.)  Every counted call of dat.c
 * that can saturate has a case; the ones that cannot are dt * d/dt ups
 * (|dt| < 1), gamma times a sign or a sat() in [-1, 1], the sum of at most 8
 * sat() values, and the calls whose sat the fixed build ignores (alpha y's
 * end, y's conversion, sat() itself).  dt = 2^-10 s; w_j =
 * w_i - dw for every neighbour j, but w_1 = w_i - dw1 when dw1 != 0; relative
 * positions at most 100 m (inside Q8.23 too), or rel_scale times the largest
 * relative position of the format (then ups0 is ups0 times it too). */
typedef struct {
    const char *what;
    int alg;
    unsigned nn;                          /* neighbours */
    double alpha, beta, gamma, kappa, ups0;
    double rel0, rel1;                    /* x_i - x_0, x_i - x_1; the other neighbours' 0 */
    double dw;                            /* w_i - w_j (Algorithm 1) */
    double pos, vel, r, vr, ar;
    double u;                             /* the fixed build's u_i, or NAN: not checked */
    double dw1;                           /* w_i - w_1 if != 0 (Algorithm 1) */
    double eps;                           /* boundary layer (0: sgn) */
    double rel_scale;                     /* != 0: rel0 = rel1 = rel_scale * the largest relative position */
    int expect;                           /* saturation events in fixed point (0: 1) */
} one_sat_case_t;

static const one_sat_case_t one_sat_cases[] = {
    /* y = -100, alpha y = -10000, w = 60000 + 10000 = 70000: clamped (1); beta w = 32768,
     * u = 10000 + 32768 + 50, d/dt ups = -100 - 32768 - 50, ups' = 60000 - 32: in range */
    {"w = ups - alpha y", 2, 1, 100, 0.5, 50, 2, 60000, -100, 0, 0, 0, 0, 0, 0, 0, 10000 + 32768 + 50, 0, 0, 0, 0},
    /* y = -100, w = -1150 + 1000 = -150, beta w = -67500: clamped (1); kappa (x - r) = -200,
     * u = 200 + 1000 - 65536 - 50, d/dt ups = -100 + 65536 + 50: in range */
    {"beta w (Algorithm 2)", 2, 1, 10, 450, 50, 2, -1150, -100, 0, 0, -100, 0, 0, 0, 0, NAN, 0, 0, 0, 0},
    /* w = 0, sgn 0; kappa (x - r) = 80000: clamped (1); kappa (v - v^r) = -200, u = -(65536 - 200) */
    {"kappa (x - r)", 2, 1, 10, 450, 50, 2, 0, 0, 0, 0, 40000, -100, 0, 0, 0, -(65536 - 200), 0, 0, 0, 0},
    /* w = 65500, beta w = 655.6 (beta 0.01 rounded), u = 705.6; d/dt ups = -705.6 + 60000,
     * ups' = 65500 + 57.9: clamped (1) */
    {"ups + dt d/dt ups (Algorithm 2)", 2, 1, 10, 0.01, 50, 2, 65500, 0, 0, 0, -30000, 0, -30000, 0, 0, NAN, 0, 0, 0, 0},
    /* 8 neighbours, w_j = w_i - 1 LSB: gamma sum sgn = 8 * 10000: clamped (1); beta sum dw = 400 * 8 LSB,
     * u = 0.1 - 200 + 65536, d/dt ups = 10 - 0.1 - 65536: in range */
    {"gamma sum sgn (w_i - w_j)", 1, 8, 20, 400, 10000, 0, 0, 10, 0, LSB, 0, 0, 0, 0, 0, NAN, 0, 0, 0, 0},
    /* w_i = -200, dw = 200: beta dw = 80000: clamped (1); u = 65536 - 200 + 5, d/dt ups = 10 - 65536 - 5 */
    {"beta sum (w_i - w_j)", 1, 1, 20, 400, 5, 0, 0, 10, 0, 200, 0, 0, 0, 0, 0, NAN, 0, 0, 0, 0},
    /* y = -100, alpha y = -2000, dw = 157.5, beta dw = 63000: u = 63000 + 2000 + 5 + 1000 = 66005:
     * clamped (1) in the last addition; d/dt ups = -100 - 63000 - 5 - 1000 = -64105: in range */
    {"u (Algorithm 1), + a^r", 1, 1, 20, 400, 5, 0, 0, -100, 0, 157.5, 0, 0, 0, 0, 1000, 65536, 0, 0, 0, 0},
    /* y = 100, alpha y = 20000, w_i = 0, dw = 150, beta dw = 60000: u = 40000 + 5 + 7000 in range;
     * d/dt ups = 100 - 60000 - 5 - 7000 = -66905: clamped (1); ups' = 20000 - 64 */
    {"d/dt ups (Algorithm 1)", 1, 1, 200, 400, 5, 0, 20000, 100, 0, 150, 0, 0, 0, 0, 7000, 47005, 0, 0, 0, 0},
    /* w_i = w_j = 65500: u = a^r = -60000, d/dt ups = 60000, ups' = 65500 + 58.6: clamped (1) */
    {"ups + dt d/dt ups (Algorithm 1)", 1, 1, 20, 400, 5, 0, 65500, 0, 0, 0, 0, 0, 0, 0, -60000, -60000, 0, 0, 0, 0},
    /* one edge: alpha (x_i - x_0) = 1000 * 100: clamped (1), alpha y = 65536; w = 65000 - 65536 = -536,
     * beta w = -134, gamma sgn = -50, kappa (x - r) = -2000: u = 2000 - 65536 - 134 - 50,
     * d/dt ups = 100 + 134 + 50: in range */
    {"alpha (x_i - x_j), one edge", 2, 1, 1000, 0.25, 50, 2, 65000, 100, 0, 0, -1000, 0, 0, 0, 0, NAN, 0, 0, 0, 0},
    /* two edges of 400 * 100 = 40000 each: their sum 80000 clamped (1); y = 200, the rest as above */
    {"sum of alpha (x_i - x_j)", 2, 2, 400, 0.25, 50, 2, 65000, 100, 100, 0, -1000, 0, 0, 0, 0, NAN, 0, 0, 0, 0},
    /* two neighbours at 0.75 of the largest relative position: their sum, 1.5 of it, clamped (1);
     * alpha = 0.25: alpha y = 0.375 of it = ups(0), w = 0; u = -alpha y, d/dt ups = y (the clamped
     * sum, at most 65536), ups' = ups + dt y: in range in every relative-position format */
    {"sum_j (x_i - x_j) (relative-position format)", 2, 2, 0.25, 450, 50, 2, 0.375, 0, 0, 0, 0, 0, 0, 0, 0, NAN,
     0, 0, 0.75, 0},
    /* w_i = 40000, w_0 = -40000: w_i - w_0 = 80000 clamped (1); beta (0.5) dw = 32768, u = 32768 + 5,
     * d/dt ups = -32768 - 5, ups' = 40000 - 32 */
    {"w_i - w_j", 1, 1, 20, 0.5, 5, 0, 40000, 0, 0, 80000, 0, 0, 0, 0, 0, 32768 + 5, 0, 0, 0, 0},
    /* two neighbours with w_i - w_j = 40000 each: their sum 80000 clamped (1); beta 0.5: 32768,
     * u = 32768 + 10, d/dt ups = -32778 */
    {"sum_j (w_i - w_j)", 1, 2, 20, 0.5, 5, 0, 40000, 0, 0, 40000, 0, 0, 0, 0, 0, 32768 + 10, 0, 0, 0, 0},
    /* beta sum dw = 400 * (200 - 50) = 60000, alpha y = -10000: 60000 + 10000 = 70000 clamped (1),
     * the signs cancel (gamma sgn 0), u = 65536 - 100; d/dt ups = -100 - 60000 + 100 */
    {"beta sum (w_i - w_j) - alpha y (Algorithm 1)", 1, 2, 100, 400, 5, 0, 0, -100, 0, 200, 0, 0, 0, 0, -100,
     65536 - 100, -50, 0, 0, 0},
    /* y = -100, alpha y = -2000, beta dw = 63000: 65000 + gamma sgn 1000 = 66000 clamped (1);
     * + a^r (-100) in range; d/dt ups = -100 - 63000 - 1000 + 100 = -64000 */
    {"... + gamma sum sgn (Algorithm 1)", 1, 1, 20, 400, 1000, 0, 0, -100, 0, 157.5, 0, 0, 0, 0, -100, 65536 - 100,
     0, 0, 0, 0},
    /* boundary layer eps = 1, 8 neighbours with dw = 1: sum sat = 8, gamma 10000 times it: clamped (1);
     * beta 0.001 dw_sum = 0.008, u = 0.008 - 200 + 65536, d/dt ups = 10 - 0.008 - 65536 */
    {"gamma sum sat((w_i - w_j) / eps)", 1, 8, 20, 0.001, 10000, 0, 0, 10, 0, 1, 0, 0, 0, 0, 0, NAN, 0, 1, 0, 0},
    /* w = 0; kappa r = 2 * 40000: clamped (1) (x = r: kappa (x - r) = 0); d/dt ups = -65536 */
    {"kappa r", 2, 1, 10, 450, 50, 2, 0, 0, 0, 0, 40000, 0, 40000, 0, 0, 0, 0, 0, 0, 0},
    /* w = 0; kappa (v - v^r) = 2 * 40000: clamped (1); u = -65536, d/dt ups = 0 */
    {"kappa (v - v^r)", 2, 1, 10, 450, 50, 2, 0, 0, 0, 0, 0, 40000, 0, 0, 0, -65536, 0, 0, 0, 0},
    /* w = 0; kappa (x - r) = -65000: u = 65000 + a^r 1000 = 66000 clamped (1); d/dt ups = -1000 */
    {"u (Algorithm 2), + a^r", 2, 1, 10, 450, 50, 2, 0, 0, 0, 0, -32500, 0, 0, 0, 1000, 65536, 0, 0, 0, 0},
    /* w = 0; x = r = -30000: kappa r = -60000; d/dt ups = 60000 - a^r (-6000) = 66000 clamped (1);
     * u = a^r = -6000 */
    {"d/dt ups (Algorithm 2), - a^r", 2, 1, 10, 450, 50, 2, 0, 0, 0, 0, -30000, 0, -30000, 0, -6000, -6000, 0, 0, 0, 0},
    /* w = 0; x = 0, v = v^r = 40000: kappa v^r = 80000 clamped (1); d/dt ups = -65536, u = 0 */
    {"kappa v^r", 2, 1, 10, 450, 50, 2, 0, 0, 0, 0, 0, 40000, 0, 40000, 0, 0, 0, 0, 0, 0},
    /* kappa 0.5; x - r = 40000 + 40000 clamped (1): kappa (x - r) = 32768, kappa r = -20000;
     * u = -32768, d/dt ups = 20000 */
    {"x - r", 2, 1, 10, 450, 50, 0.5, 0, 0, 0, 0, 40000, 0, -40000, 0, 0, NAN, 0, 0, 0, 0},
    /* the same for v - v^r */
    {"v - v^r", 2, 1, 10, 450, 50, 0.5, 0, 0, 0, 0, 0, 40000, 0, -40000, 0, NAN, 0, 0, 0, 0},
    /* kappa (x - r) = kappa (v - v^r) = 40000: their sum 80000 clamped (1); u = -65536, d/dt ups = 0 */
    {"kappa (x - r) + kappa (v - v^r)", 2, 1, 10, 450, 50, 2, 0, 0, 0, 0, 20000, 20000, 0, 0, 0, -65536, 0, 0, 0, 0},
    /* -kappa (x - r) = -60000, alpha y = 100 * 100: -70000 clamped (1); w = 0; d/dt ups = y = 100 */
    {"-kappa (...) - alpha y (Algorithm 2)", 2, 1, 100, 450, 50, 2, 10000, 100, 0, 0, 30000, 0, 0, 0, 0, -65536,
     0, 0, 0, 0},
    /* w = -100, beta 300: beta w = -30000, gamma sgn = -50; -40000 - 30000 clamped (1), and - 50 clamped
     * again (2): they have the same sign, so this one cannot be alone; d/dt ups = 30000 + 50 */
    {"... + beta w (Algorithm 2), then + gamma sgn", 2, 1, 10, 300, 50, 2, -100, 0, 0, 0, 20000, 0, 0, 0, 0, -65536,
     0, 0, 0, 2},
    /* -35500 - 30000 = -65500 in range, - 50: clamped (1); d/dt ups = 30050 */
    {"... + gamma sgn (Algorithm 2)", 2, 1, 10, 300, 50, 2, -100, 0, 0, 0, 17750, 0, 0, 0, 0, -65536, 0, 0, 0, 0},
    /* y = 100, alpha y = 1000, w = -131.2, beta 499: beta w = -65468.8; y - beta w = 65568.8 clamped (1),
     * + 50 clamped again (2, the same sign); kappa (x - r) = -2000: u = 2000 - 1000 - 65468.8 - 50 */
    {"y - beta w (Algorithm 2), then - gamma sgn", 2, 1, 10, 499, 50, 2, 868.8, 100, 0, 0, -1000, 0, 0, 0, 0, NAN,
     0, 0, 0, 2},
    /* w = -130.8, beta 500: y - beta w = 65500 in range, + 50: clamped (1); u = 2000 - 1000 - 65400 - 50 */
    {"... - gamma sgn (Algorithm 2)", 2, 1, 10, 500, 50, 2, 869.2, 100, 0, 0, -1000, 0, 0, 0, 0, NAN, 0, 0, 0, 0},
    /* w = -20: y - beta w - gamma sgn = 100 + 9000 + 50, - kappa r (-60000): 69150 clamped (1);
     * x = r: u = -1000 - 9000 - 50 */
    {"... - kappa r (Algorithm 2)", 2, 1, 10, 450, 50, 2, 980, 100, 0, 0, -30000, 0, -30000, 0, 0, -10050, 0, 0, 0, 0},
    /* the same through - kappa v^r (v = v^r = -30000) */
    {"... - kappa v^r (Algorithm 2)", 2, 1, 10, 450, 50, 2, 980, 100, 0, 0, 0, -30000, 0, -30000, 0, -10050, 0, 0, 0, 0},
    /* alpha 0.5, y = 100, w_i = 0, dw = -200 and 36.31: beta sum dw = -65476, the signs cancel;
     * y - beta sum dw = 65576 clamped (1), - a^r 1000; u = -65476 - 50 + 1000 (-65526 before a^r) */
    {"y - beta sum (w_i - w_j) (Algorithm 1)", 1, 2, 0.5, 400, 5, 0, 50, 100, 0, -200, 0, 0, 0, 0, 1000, NAN,
     36.31, 0, 0, 0},
    /* alpha 0.5, y = 100, w_i = 0, dw = -163.5: beta dw = -65400, gamma sgn = -60: y - beta dw = 65500,
     * + 60 clamped (1); u = -65400 - 50 - 60 = -65510 in range */
    {"... - gamma sum sgn (Algorithm 1)", 1, 1, 0.5, 400, 60, 0, 50, 100, 0, -163.5, 0, 0, 0, 0, 0, -65510, 0, 0, 0, 0},
    /* as "w_i - w_j" with the boundary layer eps = 1: sat(65536) = 1, gamma sat = 5 */
    {"w_i - w_j (boundary layer)", 1, 1, 20, 0.5, 5, 0, 40000, 0, 0, 80000, 0, 0, 0, 0, 0, 32768 + 5, 0, 1, 0, 0},
    /* as "sum_j (w_i - w_j)" with the boundary layer eps = 1: sum sat = 2, gamma sat = 10 */
    {"sum_j (w_i - w_j) (boundary layer)", 1, 2, 20, 0.5, 5, 0, 40000, 0, 0, 40000, 0, 0, 0, 0, 0, 32768 + 10, 0, 1, 0, 0},
};

static void test_core_counts_each_saturating_operation_once(void **state)
{
    (void)state;
#if defined(DAT_ARITH_FIXED)
    const double rel_max = (double)DAT_FIXED_MAX * DAT_FIXED_RELPOS_LSB; /* the largest relative position */
#else
    const double rel_max = 2048.0; /* any: nothing saturates here */
#endif
    for (size_t c = 0; c < sizeof one_sat_cases / sizeof one_sat_cases[0]; ++c) {
        const one_sat_case_t *t = &one_sat_cases[c];
        const double rel0 = t->rel_scale != 0 ? t->rel_scale * rel_max : t->rel0;
        const double rel1 = t->rel_scale != 0 ? t->rel_scale * rel_max : t->rel1;
        const double ups0 = t->rel_scale != 0 ? t->ups0 * rel_max : t->ups0;
        dat_config_t cfg;
        memset(&cfg, 0, sizeof cfg);
        cfg.algorithm = t->alg == 1 ? DAT_ALG1_VEL_FREE : DAT_ALG2_INI_FREE;
        cfg.dim = 1;
        cfg.num_neighbors = (uint8_t)t->nn;
        cfg.alpha = R(t->alpha);
        cfg.beta = R(t->beta);
        cfg.gamma = R(t->gamma);
        cfg.kappa = R(t->kappa);
        cfg.dt = R(0.0009765625);
        cfg.boundary_eps = R(t->eps);
        cfg.upsilon0[0] = R(ups0);
        dat_agent_t ag;
        assert_int_equal(dat_init(&ag, &cfg), DAT_OK);
        dat_sensors_t s;
        memset(&s, 0, sizeof s);
        for (unsigned j = 0; j < DAT_MAX_NEIGHBORS; ++j) {
            s.rel_pos[j][0] = RP(j == 0 ? rel0 : j == 1 ? rel1 : 0.0);
        }
        s.pos[0] = R(t->pos);
        s.vel[0] = R(t->vel);
        s.r[0] = R(t->r);
        s.vr[0] = R(t->vr);
        s.ar[0] = R(t->ar);
        /* w_i = ups0 - alpha y, exact for these values; w_j = w_i - dw */
        const double wi = ups0 - t->alpha * (rel0 + (t->nn > 1 ? rel1 : 0.0));
        dat_neighbor_w_t nw;
        memset(&nw, 0, sizeof nw);
        for (unsigned j = 0; j < DAT_MAX_NEIGHBORS; ++j) {
            nw[j][0] = R(wi - (j == 1 && t->dw1 != 0 ? t->dw1 : t->dw));
        }
        dat_real_t u[DAT_MAX_DIM], w[DAT_MAX_DIM];
        assert_int_equal(dat_step(&ag, &s, t->alg == 1 ? &nw : NULL, u, w), DAT_OK);
#if defined(DAT_ARITH_FIXED)
        const unsigned expect = t->expect ? (unsigned)t->expect : 1u;
        if (ag.saturations != expect) {
            print_error("%s: %u saturation events, expected exactly %u\n", t->what, (unsigned)ag.saturations, expect);
        }
        assert_int_equal(ag.saturations, expect);
        if (!isnan(t->u)) {
            const double want = fabs(t->u) >= MAXV ? copysign(MAXV, t->u) : t->u;
            if (!(fabs(D(u[0]) - want) <= 2.0 * LSB)) {
                print_error("%s: u = %.17g, expected %.17g\n", t->what, D(u[0]), want);
            }
            assert_true(fabs(D(u[0]) - want) <= 2.0 * LSB);
        }
#else
        /* float and double count no saturation events at all (dat_scalar.h): a count of 0 here
         * could not fail, so none is asserted; these builds check only that every case's
         * inputs are a valid step (DAT_OK above) */
        (void)w;
#endif
    }
}

/* ------------------------------------------- the period's format, dt * x */

/* Periods a controller uses, and format edges. */
static const double periods[] = {0.001, 0.002, 0.0005, 1.0 / 1024.0, 0.01, 0.1, 0.125, 0.5,
                                 1e-6, 0.0123456789, 0.75};
#define NPERIODS (sizeof periods / sizeof periods[0])

static void test_dt_from_double(void **state)
{
    (void)state;
#if defined(DAT_ARITH_FIXED)
    /* Q0.DAT_FIXED_DT_FRAC: round to nearest, ties away from zero, exact back */
    assert_int_equal(dat_dt_from_double(0.001), 2147484);          /* 0.001 * 2^31 = 2147483.648 */
    assert_int_equal(dat_dt_from_double(-0.001), -2147484);
    assert_int_equal(dat_dt_from_double(0.5), 1 << 30);
    assert_int_equal(dat_dt_from_double(1.5 * DAT_FIXED_DT_LSB), 2);  /* tie: away from zero */
    assert_int_equal(dat_dt_from_double(-1.5 * DAT_FIXED_DT_LSB), -2);
    assert_int_equal(dat_dt_from_double(0.49 * DAT_FIXED_DT_LSB), 0);
    assert_int_equal(dat_dt_from_double(1.0 - DAT_FIXED_DT_LSB), INT32_MAX); /* largest */
    /* beyond the format, NaN, Inf: the marker, which the core refuses */
    assert_int_equal(dat_dt_from_double(1.0), DAT_FIXED_NAN);
    assert_int_equal(dat_dt_from_double(1.0 - 0.4 * DAT_FIXED_DT_LSB), DAT_FIXED_NAN);
    /* the edge itself, 1 - 2^-32 s (2^31 - 0.5 LSB: rounds to 2^31), either sign */
    assert_int_equal(dat_dt_from_double(1.0 - 0.5 * DAT_FIXED_DT_LSB), DAT_FIXED_NAN);
    assert_int_equal(dat_dt_from_double(-(1.0 - 0.5 * DAT_FIXED_DT_LSB)), DAT_FIXED_NAN);
    assert_int_equal(dat_dt_from_double(-(1.0 - DAT_FIXED_DT_LSB)), -INT32_MAX);
    assert_int_equal(dat_dt_from_double(-2.0), DAT_FIXED_NAN);
    assert_int_equal(dat_dt_from_double((double)NAN), DAT_FIXED_NAN);
    assert_int_equal(dat_dt_from_double((double)INFINITY), DAT_FIXED_NAN);
    assert_false(dat_dt_valid(dat_dt_from_double(1.0)));
    assert_false(dat_dt_valid(0));
    assert_true(dat_dt_valid(dat_dt_from_double(0.001)));
    for (size_t i = 0; i < NPERIODS; ++i) {
        const dat_dt_t q = dat_dt_from_double(periods[i]);
        assert_within(dat_dt_to_double(q), periods[i], 0.5 * DAT_FIXED_DT_LSB);
        assert_int_equal(dat_dt_from_double(dat_dt_to_double(q)), q); /* exact round trip */
    }
    /* 1 ms: 1.64e-10 s off (0.352 LSB, 1.6e-7 relative), against 7.08e-3 in Q16.15 */
    assert_within(dat_dt_to_double(dat_dt_from_double(0.001)), 0.001, 0.5e-9);
    /* cfg.dt (Q16.15) -> the period's format: exact, and refused from 1 s on */
    assert_true(dat_dt_to_double(dat_dt_from_real(R(0.001))) == D(R(0.001)));
    assert_true(dat_dt_to_double(dat_dt_from_real(R(0.999969482421875))) == 0.999969482421875);
    assert_int_equal(dat_dt_from_real(R(1.0)), DAT_FIXED_NAN);
    assert_true(dat_dt_from_real(R(-0.5)) < 0);
#else
    for (size_t i = 0; i < NPERIODS; ++i) {
        assert_true(dat_dt_to_double(dat_dt_from_double(periods[i])) == (double)(dat_real_t)periods[i]);
        assert_true(dat_dt_from_real(R(periods[i])) == R(periods[i]));
        assert_true(dat_dt_valid(dat_dt_from_double(periods[i])));
    }
    assert_false(dat_dt_valid(dat_dt_from_double((double)NAN)));
    assert_false(dat_dt_valid(dat_dt_from_double((double)INFINITY)));
    assert_false(dat_dt_valid(dat_dt_from_double(-0.001)));
    assert_false(dat_dt_valid(dat_dt_from_double(0.0)));
#endif
}

/* dt * x against the exact product: long double holds the 31 x 31-bit
 * integer product exactly (64-bit significand on x86-64; otherwise the
 * check is within 1 LSB instead of 0.5). */
static void test_mul_dt_against_reference(void **state)
{
    (void)state;
    for (size_t i = 0; i < NPERIODS; ++i) {
        const dat_dt_t dt = dat_dt_from_double(periods[i]);
        for (size_t j = 0; j < NVALUES; ++j) {
            const dat_real_t x = R(values[j]);
            dat_satcount_t sat = 0;
            const dat_real_t p = dat_mul_dt(dt, x, &sat);
            assert_int_equal(sat, 0); /* |dt| < 1: |dt x| < |x|, never beyond the range */
            assert_same(dat_mul_dt(dt, dat_neg(x), NULL), dat_neg(p)); /* antisymmetric */
#if defined(DAT_ARITH_FIXED)
            const long double exact = (long double)dat_dt_to_double(dt) * (long double)values[j];
            const double tol = (LDBL_MANT_DIG >= 64) ? HALF_LSB : LSB;
            assert_within(D(p), (double)exact, tol);
#else
            assert_same(p, ref((double)dt * values[j], NULL)); /* one binary32/64 rounding */
#endif
        }
    }
}

/* With dt = dat_dt_from_real(d) the product equals dat_mul(d, x) bit for bit:
 * a configuration without cfg.dt_fine runs exactly as before (docs). */
static void test_mul_dt_equals_mul_for_real_dt(void **state)
{
    (void)state;
    static const double dts[] = {0.001, 0.0009765625, 0.125, 0.5, 0.999969482421875,
                                 3.0517578125e-05, 0.01};
    for (size_t i = 0; i < sizeof dts / sizeof dts[0]; ++i) {
        const dat_real_t d = R(dts[i]);
        const dat_dt_t dt = dat_dt_from_real(d);
        for (size_t j = 0; j < NVALUES; ++j) {
            assert_same(dat_mul_dt(dt, R(values[j]), NULL), dat_mul(d, R(values[j]), NULL));
        }
        for (int k = -4000; k <= 4000; ++k) { /* every rounding case of the low bits */
            const dat_real_t x = R((double)k * 0.0137 + (double)k * LSB);
            assert_same(dat_mul_dt(dt, x, NULL), dat_mul(d, x, NULL));
        }
    }
}

/* --------------------------------- the relative positions' format, alpha y */

/* Relative positions in every build: the values above, and the fixed
 * format's own edges (Q11.20 by default: LSB 2^-20, MAX 2048 - 2^-20). */
static const double relpos[] = {
    0.0, 1.0, -1.0, 0.5, -0.25, 1.8, -1.8, 3.0517578125e-05, -3.0517578125e-05, 0.0009765625,
    200.0, -200.0, 1000.0, -1500.0, 0.07, -0.123456789,
#if defined(DAT_ARITH_FIXED)
    DAT_FIXED_RELPOS_LSB, -DAT_FIXED_RELPOS_LSB, 2.0 * DAT_FIXED_RELPOS_LSB,
    (double)DAT_FIXED_MAX * DAT_FIXED_RELPOS_LSB, -(double)DAT_FIXED_MAX * DAT_FIXED_RELPOS_LSB,
    ((double)DAT_FIXED_MAX - 1.0) * DAT_FIXED_RELPOS_LSB,
#endif
};
#define NRELPOS (sizeof relpos / sizeof relpos[0])

/* Whether a relative position is inside the format (DAT_FIXED_RELPOS_FRAC up
 * to 30 leaves +-2 m only): the others are checked as saturating. */
static int relpos_in_range(double v)
{
#if defined(DAT_ARITH_FIXED)
    return fabs(v) <= (double)DAT_FIXED_MAX * DAT_FIXED_RELPOS_LSB;
#else
    (void)v;
    return 1;
#endif
}

static void test_relpos_conversions(void **state)
{
    (void)state;
    for (size_t i = 0; i < NRELPOS; ++i) {
        dat_satcount_t sat = 0;
        const dat_relpos_t q = dat_relpos_from_double_sat(relpos[i], &sat);
#if defined(DAT_ARITH_FIXED)
        if (!relpos_in_range(relpos[i])) {
            assert_int_equal(sat, 1); /* clamped, counted */
            assert_true(DP(q) == (relpos[i] < 0 ? -1.0 : 1.0) * (double)DAT_FIXED_MAX * DAT_FIXED_RELPOS_LSB);
            continue;
        }
#endif
        assert_int_equal(sat, 0);
        assert_true(dat_is_finite(q));
        /* round(-x) == -round(x) */
        assert_true(DP(dat_relpos_from_double(-relpos[i])) == -DP(q));
#if defined(DAT_ARITH_FIXED)
        assert_within(DP(q), relpos[i], 0.5 * DAT_FIXED_RELPOS_LSB); /* nearest */
#else
        assert_true(DP(q) == (double)(dat_real_t)relpos[i]); /* the arithmetic's own rounding */
#endif
    }
    assert_false(dat_is_finite(RP((double)NAN)));
    assert_false(dat_is_finite(RP((double)INFINITY)));
    assert_false(isfinite(DP(RP(-(double)INFINITY)))); /* NaN (fixed) or -Inf */
#if defined(DAT_ARITH_FIXED)
    /* +-1 LSB, ties away from zero, and saturation (counted), exactly */
    dat_satcount_t sat = 0;
    assert_int_equal(RP(DAT_FIXED_RELPOS_LSB), 1);
    assert_int_equal(RP(-DAT_FIXED_RELPOS_LSB), -1);
    assert_int_equal(RP(0.5 * DAT_FIXED_RELPOS_LSB), 1);
    assert_int_equal(RP(-0.5 * DAT_FIXED_RELPOS_LSB), -1);
    assert_int_equal(RP(1.5 * DAT_FIXED_RELPOS_LSB), 2);
    assert_int_equal(RP(2.5 * DAT_FIXED_RELPOS_LSB), 3);
    assert_int_equal(RP(0.49 * DAT_FIXED_RELPOS_LSB), 0);
    const double top = (double)DAT_FIXED_MAX * DAT_FIXED_RELPOS_LSB;
    assert_int_equal(dat_relpos_from_double_sat(top + 0.49 * DAT_FIXED_RELPOS_LSB, &sat), DAT_FIXED_MAX);
    assert_int_equal(sat, 0);
    assert_int_equal(dat_relpos_from_double_sat(top + 0.5 * DAT_FIXED_RELPOS_LSB, &sat), DAT_FIXED_MAX);
    assert_int_equal(sat, 1);
    assert_int_equal(dat_relpos_from_double_sat(-2.0 * top, &sat), -DAT_FIXED_MAX);
    assert_int_equal(sat, 2);
    assert_int_equal(DAT_RP(1.8), RP(1.8));
    assert_int_equal(DAT_RP(-0.07), RP(-0.07));
#endif
}

/* y = sum of relative positions: exact unless it saturates (counted) */
static void test_relpos_add(void **state)
{
    (void)state;
    for (size_t i = 0; i < NRELPOS; ++i) {
        for (size_t j = 0; j < NRELPOS; ++j) {
            if (!relpos_in_range(relpos[i]) || !relpos_in_range(relpos[j])) {
                continue;
            }
            const dat_relpos_t a = RP(relpos[i]), b = RP(relpos[j]);
            dat_satcount_t sat = 0;
            const dat_relpos_t s = dat_relpos_add(a, b, &sat);
            const double exact = DP(a) + DP(b); /* exact in binary64 */
#if defined(DAT_ARITH_FIXED)
            const double top = (double)DAT_FIXED_MAX * DAT_FIXED_RELPOS_LSB;
            if (fabs(exact) > top) {
                assert_true(DP(s) == (exact < 0 ? -top : top));
                assert_int_equal(sat, 1);
                continue;
            }
#endif
            assert_true(DP(s) == DP(dat_relpos_from_double(exact)));
            assert_int_equal(sat, 0);
        }
    }
}

/* alpha y: within 0.5 LSB of the exact product of the two stored values
 * (fixed; exact whenever the product is representable), one binary32/64
 * rounding in float/double; antisymmetric; saturation clamped and counted */
static void test_mul_relpos_against_reference(void **state)
{
    (void)state;
    static const double gains[] = {20.0, 10.0, 1.0, 0.5, 400.0, 3.25, -2.0, 0.0};
    for (size_t g = 0; g < sizeof gains / sizeof gains[0]; ++g) {
        for (size_t i = 0; i < NRELPOS; ++i) {
            if (!relpos_in_range(relpos[i])) {
                continue;
            }
            const dat_real_t a = R(gains[g]);
            const dat_relpos_t r = RP(relpos[i]);
            const long double exact = (long double)D(a) * (long double)DP(r);
            dat_satcount_t sat = 0;
            const dat_real_t p = dat_mul_relpos(a, r, &sat);
            assert_true(D(dat_mul_relpos(a, dat_neg(r), NULL)) == -D(p));
#if defined(DAT_ARITH_FIXED)
            if (fabsl(exact) >= (long double)MAXV + 0.5L * (long double)LSB) {
                assert_true(D(p) == (exact < 0 ? -MAXV : MAXV));
                assert_int_equal(sat, 1);
                continue;
            }
            assert_int_equal(sat, 0);
            const double tol = (LDBL_MANT_DIG >= 64) ? HALF_LSB : LSB;
            assert_within(D(p), (double)exact, tol);
#else
            assert_int_equal(sat, 0);
            assert_same(p, ref((double)exact, NULL));
#endif
        }
    }
#if defined(DAT_ARITH_FIXED)
    /* the point of the format (s = 5 by default): alpha times 3 LSB of Q11.20
     * is 60 / 32 = 1.875 LSB of Q16.15 and rounds to 2; with the positions in
     * Q16.15 it could only be 0 or 20 */
    const int s = DAT_FIXED_RELPOS_FRAC - DAT_FIXED_FRAC;
    assert_int_equal(dat_mul_relpos(R(20.0), 3, NULL), (dat_real_t)llround(60.0 / (double)(1L << s)));
    assert_int_equal(dat_mul_relpos(R(20.0), -3, NULL), -(dat_real_t)llround(60.0 / (double)(1L << s)));
    if (s > 0) { /* ties away from zero: 2^(s-1) LSB of the finer format times 1 = 0.5 LSB -> 1 */
        const dat_relpos_t half = (dat_relpos_t)1 << (s - 1);
        assert_int_equal(dat_mul_relpos(R(1.0), half, NULL), 1);
        assert_int_equal(dat_mul_relpos(R(1.0), -half, NULL), -1);
        assert_int_equal(dat_mul_relpos(R(1.0), half - 1, NULL), 0);
    }
#endif
}

/* y in dat_real_t for the filter input: nearest, ties away from zero */
static void test_relpos_to_real(void **state)
{
    (void)state;
    for (size_t i = 0; i < NRELPOS; ++i) {
        const dat_relpos_t r = RP(relpos[i]); /* saturated ones too: any value of the format */
        const dat_real_t y = dat_relpos_to_real(r, NULL);
        assert_true(D(y) == D(R(DP(r)))); /* = the direct conversion of the same value */
        assert_true(D(dat_relpos_to_real(dat_neg(r), NULL)) == -D(y));
    }
    assert_false(dat_is_finite(dat_relpos_to_real(RP((double)NAN), NULL)));
#if defined(DAT_ARITH_FIXED)
    const int s = DAT_FIXED_RELPOS_FRAC - DAT_FIXED_FRAC;
    if (s > 0) {
        const dat_relpos_t half = (dat_relpos_t)1 << (s - 1);
        assert_int_equal(dat_relpos_to_real(half, NULL), 1);      /* 0.5 LSB -> 1 */
        assert_int_equal(dat_relpos_to_real(-half, NULL), -1);
        assert_int_equal(dat_relpos_to_real(half - 1, NULL), 0);
        assert_int_equal(dat_relpos_to_real(3 * half, NULL), 2);  /* 1.5 -> 2 */
        assert_int_equal(dat_relpos_to_real(DAT_FIXED_MAX, NULL), (dat_real_t)(((int64_t)DAT_FIXED_MAX + half) >> s));
        assert_int_equal(dat_relpos_to_real(-DAT_FIXED_MAX, NULL), -(dat_real_t)(((int64_t)DAT_FIXED_MAX + half) >> s));
    }
#endif
}

/* ------------------------------------------ helpers of the periodic step */

static void test_mul_int_and_sgn_int(void **state)
{
    (void)state;
    for (size_t i = 0; i < NVALUES; ++i) {
        const dat_real_t a = R(values[i]);
        assert_true((double)dat_sgn_int(a) == D(dat_sgn(a)));
        for (int n = -64; n <= 64; ++n) {
            dat_satcount_t s1 = 0, s2 = 0;
            /* n * a equals a times the sum of n signs (the core's sgn count) */
            assert_same(dat_mul_int(a, n, &s1), dat_mul(a, R((double)n), &s2));
            assert_int_equal(s1, s2);
        }
    }
#if defined(DAT_ARITH_FIXED)
    dat_satcount_t sat = 0;
    assert_same(dat_mul_int(R(40000.0), 2, &sat), R(MAXV)); /* saturates, counted */
    assert_int_equal(sat, 1);
    assert_same(dat_mul_int(R(-40000.0), 2, &sat), R(-MAXV));
    assert_int_equal(sat, 2);
#endif
}

static void test_finacc(void **state)
{
    (void)state;
    dat_finacc_t acc = DAT_FINACC_INIT;
    for (size_t i = 0; i < NVALUES; ++i) {
        acc = dat_finacc(acc, R(values[i]));
    }
    assert_true(dat_finacc_ok(acc)); /* every finite value passes, including +-MAX */
    static const double bad[] = {(double)NAN, (double)INFINITY, -(double)INFINITY};
    for (size_t b = 0; b < 3; ++b) {
        for (size_t pos = 0; pos < 3; ++pos) { /* first, middle, last */
            dat_finacc_t a2 = DAT_FINACC_INIT;
            for (size_t i = 0; i < 3; ++i) {
                a2 = dat_finacc(a2, i == pos ? R(bad[b]) : R(values[i + 1]));
            }
            assert_false(dat_finacc_ok(a2));
        }
    }
}

int main(void)
{
    const struct CMUnitTest tests[] = {
        cmocka_unit_test(test_roundtrip_exact),
        cmocka_unit_test(test_from_double_antisymmetric),
        cmocka_unit_test(test_nonfinite),
#if defined(DAT_ARITH_FIXED)
        cmocka_unit_test(test_from_double_ties_and_lsb),
        cmocka_unit_test(test_from_double_saturates),
        cmocka_unit_test(test_add_sub_carry_edges),
        cmocka_unit_test(test_mul_ties_and_saturation),
        cmocka_unit_test(test_recip_rounding),
        cmocka_unit_test(test_sat_unit_rounding),
#else
        cmocka_unit_test(test_from_double_range),
#endif
        cmocka_unit_test(test_add_sub_against_reference),
        cmocka_unit_test(test_mul_against_reference),
        cmocka_unit_test(test_mul_integer_gain_exact),
        cmocka_unit_test(test_sgn_exact),
        cmocka_unit_test(test_recip),
        cmocka_unit_test(test_sat_unit),
        cmocka_unit_test(test_core_counts_saturations),
        cmocka_unit_test(test_core_counts_each_saturating_operation_once),
        cmocka_unit_test(test_dt_from_double),
        cmocka_unit_test(test_mul_dt_against_reference),
        cmocka_unit_test(test_mul_dt_equals_mul_for_real_dt),
        cmocka_unit_test(test_relpos_conversions),
        cmocka_unit_test(test_relpos_add),
        cmocka_unit_test(test_mul_relpos_against_reference),
        cmocka_unit_test(test_relpos_to_real),
        cmocka_unit_test(test_mul_int_and_sgn_int),
        cmocka_unit_test(test_finacc),
    };
    return cmocka_run_group_tests_name("fixed_arith (" DAT_ARITH_NAME ")", tests, NULL, NULL);
}
