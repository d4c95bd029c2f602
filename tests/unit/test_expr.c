/* test_expr.c - CMocka tests of sil/expr.c's block evaluation.
 *
 * expr_eval_range() evaluates an input-signal expression for a range of
 * agents at once (the plant uses it every step).  It must give exactly
 * expr_eval()'s values, bit for bit, for every operation and for i-dependent
 * and i-independent sub-expressions mixed in every way, across block edges
 * (counts 1, 31, 32, 33, 100, 1000), and NaN/Inf where expr_eval gives them;
 * and expr_eval against hand-computed values of the documented semantics. */
#include <math.h>
#include <setjmp.h>
#include <stdarg.h>
#include <stddef.h>
#include <stdint.h>
#include <stdio.h>
#include <string.h>

#include <cmocka.h>

#include "expr.h"

static const char *const exprs[] = {
    "0.1*(sin(5*t) + mod(t,2))*i",          /* paper case 1 */
    "0.1*(cos(5*t) + mod(t,2))*i",
    "0.1*sin(t)*i", "0.1*cos(t)*i",          /* paper case 2 */
    "1.5", "t", "i", "n", "pi*i/n",
    "-i + t", "i - t*i", "t/i", "i/t", "i^2 - t^0.5", "pow(i, t) - pow(t, i)",
    "sin(i*t) + cos(i) + tan(t/i)", "exp(-t*i) + log(i + t)", "sqrt(i*t) + abs(t - i)",
    "floor(t*i) + sgn(i - 3) + sgn(t - 1)", "mod(i, 3) + mod(t, i) + mod(i*t, 0.7)",
    "min(i, t) + max(t, 2*i) - min(3, 4) + max(t, 1)",
    "-(-(-i))", "((i))*((t))+((1))", "log(i - 5)", "1/(i - 7)", "sqrt(t - i)",
    "i*i*i*i*i*i*i*i*i*i*i*i*i*i*i*i*i*i*i*i", "sin(sin(sin(i)))*cos(cos(t))",
    /* every operation in the part before the first i (run unchecked, compiled
     * once), with i last, and the same without i at all */
    "-tan(t) + exp(-t) * log(t + 1) - sqrt(t) / abs(-t - 1) + floor(t) * sgn(t - 1) + t^0.5"
    " - pow(t, 2) + min(t, 1) - max(t, 2) + mod(t, 0.3) - n/t + i",
    "-tan(t) + exp(-t) * log(t + 1) - sqrt(t) / abs(-t - 1) + floor(t) * sgn(t - 1) + t^0.5"
    " - pow(t, 2) + min(t, 1) - max(t, 2) + mod(t, 0.3) - n/t",
};

static void same_bits(double a, double b, const char *src, int i, double t)
{
    if (memcmp(&a, &b, sizeof a) != 0 && !(isnan(a) && isnan(b))) {
        fail_msg("%s at i=%d t=%g: range %.17g, eval %.17g", src, i, t, a, b);
    }
}

static void test_range_equals_eval_bit_for_bit(void **state)
{
    (void)state;
    static double out[1000];
    const int counts[] = {1, 31, 32, 33, 100, 1000};
    const double ts[] = {0.0, 0.001, 1.999, 2.0, 7.25, 19.999};
    size_t checked = 0;
    for (size_t e = 0; e < sizeof exprs / sizeof exprs[0]; ++e) {
        expr_t x;
        char err[256];
        assert_int_equal(expr_compile(exprs[e], strlen(exprs[e]), &x, err, sizeof err), 0);
        for (size_t c = 0; c < sizeof counts / sizeof counts[0]; ++c) {
            for (size_t k = 0; k < sizeof ts / sizeof ts[0]; ++k) {
                const int n = counts[c];
                for (int j = 0; j < n; ++j) {
                    out[j] = -12345.0;
                }
                expr_eval_range(&x, ts[k], 1, n, (double)n, out);
                for (int j = 0; j < n; ++j) {
                    same_bits(out[j], expr_eval(&x, ts[k], (double)(j + 1), (double)n), exprs[e], j + 1, ts[k]);
                    checked++;
                }
            }
        }
    }
    assert_true(checked > 100000);
}

static void test_range_from_another_first_agent(void **state)
{
    (void)state;
    expr_t x;
    char err[256];
    const char *src = "0.1*(sin(5*t) + mod(t,2))*i";
    assert_int_equal(expr_compile(src, strlen(src), &x, err, sizeof err), 0);
    double out[40];
    expr_eval_range(&x, 3.5, 17, 40, 100.0, out);
    for (int j = 0; j < 40; ++j) {
        same_bits(out[j], expr_eval(&x, 3.5, 17.0 + j, 100.0), src, 17 + j, 3.5);
    }
    /* and it is the expression's value, not something equal by accident */
    assert_true(fabs(out[0] - 0.1 * (sin(17.5) + 1.5) * 17) < 1e-12);
}

static void test_constant_expression(void **state)
{
    (void)state;
    expr_t x;
    expr_const(&x, -2.5);
    double out[70];
    expr_eval_range(&x, 1.0, 1, 70, 70.0, out);
    for (int j = 0; j < 70; ++j) {
        assert_true(out[j] == -2.5);
    }
}

/* src compiled into *e, or the test fails naming src and the compiler's message */
static void compile_or_fail(const char *src, expr_t *e)
{
    char err[200];
    if (expr_compile(src, strlen(src), e, err, sizeof err) != 0) {
        fail_msg("%s: %s", src, err);
    }
}

typedef struct {
    const char *src;
    double want;
} value_case_t;

/* each case's value at t = 0.5, i = 3, n = 10, within 1e-15 relative (absolute
 * below 1) */
static void assert_values(const value_case_t *cases, size_t count)
{
    for (size_t k = 0; k < count; ++k) {
        expr_t e;
        compile_or_fail(cases[k].src, &e);
        const double got = expr_eval(&e, 0.5, 3.0, 10.0);
        if (fabs(got - cases[k].want) > 1e-15 * fmax(1.0, fabs(cases[k].want))) {
            fail_msg("%s = %.17g, want %.17g", cases[k].src, got, cases[k].want);
        }
    }
}

/* The documented semantics (README, Expressions), against values worked out by
 * hand rather than by another path of the same evaluator: mod(a,b) = a - b
 * floor(a/b) (the sign of b, unlike C's fmod), ^ right-associative and binding
 * tighter than unary minus, sgn(0) = 0; at t = 0.5, i = 3, n = 10. */
static void test_documented_values(void **state)
{
    (void)state;
    static const value_case_t cases[] = {
        {"mod(7, 3)", 1.0},        {"mod(-1, 2)", 1.0},     {"mod(5, -3)", -1.0},   {"mod(-5, -3)", -2.0},
        {"mod(2.5, 2)", 0.5},      {"mod(t, 2)", 0.5},      {"mod(4, 2)", 0.0},     {"-2^2", -4.0},
        {"2^3^2", 512.0},          {"(2^3)^2", 64.0},       {"-i^2", -9.0},         {"2*-3", -6.0},
        {"--2", 2.0},              {"sgn(0)", 0.0},         {"sgn(-t)", -1.0},      {"sgn(i)", 1.0},
        {"floor(-0.5)", -1.0},     {"abs(-t)", 0.5},        {"min(-1, -2)", -2.0},  {"max(t, i)", 3.0},
        {"pow(2, -1)", 0.5},       {"1e3 + .5", 1000.5},    {"i/n", 0.3},           {"10 - 2 - 3", 5.0},
        {"8 / 4 / 2", 1.0},        {"1 + 2 * 3", 7.0},      {"sqrt(16) + exp(0)", 5.0},
        {"0.1*(sin(5*t) + mod(t,2))*i", 0.1 * (0.59847214410395655 + 0.5) * 3.0}, /* sin(2.5) */
        /* every function at a worked-out value (t = 0.5; decimal expansions, not libm calls:
         * a tan evaluated as atan, log as log10 or cos as sin passed the tests that only
         * compared the evaluator with itself) */
        {"sin(t)", 0.47942553860420301},   {"cos(t)", 0.87758256189037276},  {"tan(t)", 0.54630248984379051},
        {"exp(1)", 2.7182818284590452},    {"log(2)", 0.69314718055994531},  {"sqrt(2)", 1.4142135623730951},
        {"pi", 3.1415926535897932},        {"floor(2.7)", 2.0},              {"abs(-1.25)", 1.25},
        {"pow(t, 3)", 0.125},              {"cos(5*t)", -0.80114361554693370}, /* cos(2.5) */
        /* a unary minus in an exponent (right operand of ^) */
        {"2^-1", 0.5},                     {"(t+1)^-1", 0.66666666666666667}, {"2^-t*4", 2.8284271247461901},
    };
    assert_values(cases, sizeof cases / sizeof cases[0]);
}

/* The documented limit (README, Scenario files): EXPR_MAX_OPS = 256 operations per expression.
 * A sum of 36 sines, 0.1*sin(1*t) + ... (7 operations a term, 251 in all), compiles and gives
 * the sum; one more term is refused by name. (The limit was 96: 14 such terms failed, with
 * "expression too long".) The range evaluation, whose arrays are EXPR_MAX_OPS long, agrees. */
static void test_long_expressions_up_to_the_limit(void **state)
{
    (void)state;
    char src[2048];
    for (int terms = 36; terms <= 37; ++terms) {
        size_t len = 0;
        for (int j = 1; j <= terms; ++j) {
            len += (size_t)snprintf(src + len, sizeof src - len, "%s0.1*sin(%d*t)", j > 1 ? " + " : "", j);
        }
        expr_t e;
        char err[400];
        const int rc = expr_compile(src, len, &e, err, sizeof err);
        if (terms == 36) {
            if (rc != 0) {
                fail_msg("%d terms: %s", terms, err);
            }
            assert_int_equal(e.nops, 7 * terms - 1);
            double want = 0;
            for (int j = 1; j <= terms; ++j) {
                want += 0.1 * sin(j * 0.5);
            }
            assert_true(fabs(expr_eval(&e, 0.5, 3.0, 10.0) - want) < 1e-14);
            double out[40];
            expr_eval_range(&e, 0.5, 1, 40, 10.0, out);
            for (int k = 0; k < 40; ++k) {
                assert_memory_equal(&out[k], &out[0], sizeof out[0]);
            }
        } else {
            assert_int_equal(rc, -1);
            assert_non_null(strstr(err, "expression has more than 256 operations"));
        }
    }
}

/* The limit is exact: EXPR_MAX_OPS = 256 operations compile, 257 do not.  The sums of sines
 * above have 251 and 258 operations, so a limit of 255 or 257 passed them.  "-1 + 1 + ... + 1"
 * with k ones is 2k operations (a number and an operator per term, and the unary minus):
 * k = 128 is 256 = -1 + 127 = 126; "1 + 1 + ... + 1" with 129 ones is 257. */
static void test_operation_limit_is_exact(void **state)
{
    (void)state;
    // Fixture
    char at_limit[1024], over[1024];
    size_t la = (size_t)snprintf(at_limit, sizeof at_limit, "-1");
    size_t lo = (size_t)snprintf(over, sizeof over, "1");
    for (int k = 1; k < 128; ++k) {
        la += (size_t)snprintf(at_limit + la, sizeof at_limit - la, "+1");
    }
    for (int k = 1; k < 129; ++k) {
        lo += (size_t)snprintf(over + lo, sizeof over - lo, "+1");
    }
    expr_t e;
    char err[400];

    // Test
    const int rc_at = expr_compile(at_limit, la, &e, err, sizeof err);
    if (rc_at != 0) {
        fail_msg("256 operations: %s", err);
    }
    const int nops_at = e.nops;
    const double v_at = expr_eval(&e, 0.0, 1.0, 1.0);
    const int rc_over = expr_compile(over, lo, &e, err, sizeof err);

    // Assert
    assert_int_equal(nops_at, 256);
    assert_true(v_at == 126.0);
    assert_int_equal(rc_over, -1);
    assert_non_null(strstr(err, "expression has more than 256 operations"));
}

/* The documented nesting limit (README, Scenario files): 31 levels of parentheses or
 * calls compile, 32 are refused ("expression nested too deeply"); a limit one lower (30
 * levels) passed every other test.  And a chain of unary minuses, each of which is one
 * level of the parser's recursion as half a parenthesis is: 62 compile, 63 do not (the
 * bound that keeps the recursion's stack use fixed; not a documented figure). */
static void test_nesting_limit_is_exact(void **state)
{
    (void)state;
    static const struct {
        const char *open, *close;
        int levels;
        int ok;
        double want;
    } cases[] = {
        {"(", ")", 31, 1, 2.0},       {"(", ")", 32, 0, 0.0},
        {"abs(", ")", 31, 1, 2.0},    {"abs(", ")", 32, 0, 0.0},
        {"min(9, ", ")", 31, 1, 2.0}, {"min(9, ", ")", 32, 0, 0.0},
        {"-", "", 62, 1, 2.0},        {"-", "", 63, 0, 0.0},
    };
    for (size_t q = 0; q < sizeof cases / sizeof cases[0]; ++q) {
        // Fixture
        char src[1024];
        size_t len = 0;
        for (int k = 0; k < cases[q].levels; ++k) {
            len += (size_t)snprintf(src + len, sizeof src - len, "%s", cases[q].open);
        }
        len += (size_t)snprintf(src + len, sizeof src - len, "2");
        for (int k = 0; k < cases[q].levels; ++k) {
            len += (size_t)snprintf(src + len, sizeof src - len, "%s", cases[q].close);
        }
        expr_t e;
        char err[1400];

        // Test
        const int rc = expr_compile(src, len, &e, err, sizeof err);

        // Assert
        if (cases[q].ok) {
            if (rc != 0) {
                fail_msg("%d x '%s': %s", cases[q].levels, cases[q].open, err);
            }
            assert_true(expr_eval(&e, 0.0, 1.0, 1.0) == cases[q].want);
        } else {
            if (rc != -1) {
                fail_msg("%d x '%s' compiled", cases[q].levels, cases[q].open);
            }
            assert_non_null(strstr(err, "expression nested too deeply"));
        }
    }
}

/* pi is the double nearest to pi, 3.141592653589793115997963... = 0x1.921fb54442d18p+1,
 * exactly: the documented values' 1e-15 relative tolerance is 7 ulp there, which a pi cut
 * to 15 digits (3.14159265358979) passed. */
static void test_pi_exact(void **state)
{
    (void)state;
    // Fixture
    expr_t e;
    char err[200];
    assert_int_equal(expr_compile("pi", 2, &e, err, sizeof err), 0);

    // Test
    const double got = expr_eval(&e, 0.0, 1.0, 1.0);

    // Assert
    const uint64_t want_bits = 0x400921FB54442D18u;
    uint64_t got_bits;
    memcpy(&got_bits, &got, sizeof got_bits);
    if (got_bits != want_bits) {
        fail_msg("pi = %.17g (bits %016llx), want 3.1415926535897931 (bits %016llx)", got,
                 (unsigned long long)got_bits, (unsigned long long)want_bits);
    }
}

/* A unary plus is no operation: +2 = 2, -+2 = -2, 2*+3 = 6, 2^+t = sqrt(2) at t = 0.5;
 * a plus that negated, or was taken as a minus, passed every other test. */
static void test_unary_plus(void **state)
{
    (void)state;
    static const value_case_t cases[] = {
        {"+2", 2.0}, {"-+2", -2.0}, {"2*+3", 6.0}, {"+-+i", -3.0}, {"2^+t", 1.4142135623730951},
    };
    assert_values(cases, sizeof cases / sizeof cases[0]);
}

/* min and max of a NaN operand are NaN, in either place, so that the check of the
 * inputs over the run (scenario.c) refuses them; they dropped a NaN first operand. */
static void test_min_max_keep_nan(void **state)
{
    (void)state;
    static const char *const srcs[] = {"min(log(-1), 1)", "min(1, log(-1))", "max(log(-1), 1)",
                                       "max(1, log(-1))", "min(sqrt(t - i), i)", "max(0/0, -i)"};
    for (size_t k = 0; k < sizeof srcs / sizeof srcs[0]; ++k) {
        // Fixture
        expr_t e;
        compile_or_fail(srcs[k], &e);

        // Test
        const double got = expr_eval(&e, 0.5, 3.0, 10.0);
        double range[4];
        expr_eval_range(&e, 0.5, 1, 4, 10.0, range);

        // Assert
        if (!isnan(got)) {
            fail_msg("%s = %.17g, want NaN", srcs[k], got);
        }
        for (int j = 0; j < 4; ++j) {
            if (!isnan(range[j])) {
                fail_msg("%s at i = %d: %.17g in a range, want NaN", srcs[k], j + 1, range[j]);
            }
        }
    }
}

int main(void)
{
    const struct CMUnitTest tests[] = {
        cmocka_unit_test(test_range_equals_eval_bit_for_bit),
        cmocka_unit_test(test_range_from_another_first_agent),
        cmocka_unit_test(test_constant_expression),
        cmocka_unit_test(test_documented_values),
        cmocka_unit_test(test_long_expressions_up_to_the_limit),
        cmocka_unit_test(test_operation_limit_is_exact),
        cmocka_unit_test(test_nesting_limit_is_exact),
        cmocka_unit_test(test_pi_exact),
        cmocka_unit_test(test_unary_plus),
        cmocka_unit_test(test_min_max_keep_nan),
    };
    return cmocka_run_group_tests(tests, NULL, NULL);
}
