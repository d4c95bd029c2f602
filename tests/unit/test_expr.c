/* test_expr.c - CMocka tests of sil/expr.c's block evaluation.
 *
 * expr_eval_range() evaluates an input-signal expression for a range of
 * agents at once (the plant uses it every step).  It must give exactly
 * expr_eval()'s values, bit for bit, for every operation and for i-dependent
 * and i-independent sub-expressions mixed in every way, across block edges
 * (counts 1, 31, 32, 33, 100, 1000), and NaN/Inf where expr_eval gives them. */
#include <math.h>
#include <setjmp.h>
#include <stdarg.h>
#include <stddef.h>
#include <stdint.h>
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

int main(void)
{
    const struct CMUnitTest tests[] = {
        cmocka_unit_test(test_range_equals_eval_bit_for_bit),
        cmocka_unit_test(test_range_from_another_first_agent),
        cmocka_unit_test(test_constant_expression),
    };
    return cmocka_run_group_tests(tests, NULL, NULL);
}
