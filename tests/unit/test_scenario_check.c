/* test_scenario_check.c - CMocka tests of the scenario checks that see more
 * than one line of a file: plant_check_inputs() (sil/plant.c: a_i^r, and r_i,
 * v_i^r as the plant integrates them, finite at every step k = 0..steps) and
 * scenario_parse()'s messages for bytes that are not printable ASCII (shown
 * as \xNN) and CR line endings (sil/scenario.c); also the plant's physics,
 * its figures (plant_measure) and sensing (plant_sensors) against values
 * worked out by hand; and scenario_parse()'s defaults, named graphs, exact limits
 * (degree, whole number of periods), repeated keys and the values of i and n. */
#include <math.h>
#include <setjmp.h>
#include <stdarg.h>
#include <stddef.h>
#include <stdint.h>
#include <stdio.h>
#include <string.h>

#include <cmocka.h>

#include "plant.h"
#include "scenario.h"

static scenario_t scn;
static char err[SCN_ERR_LEN];

#define HEAD "algorithm = 1\nn = 3\np = 2\nalpha = 20\ngamma = 5\nbeta = 400\n"

static int parse(const char *text) { return scenario_parse("s.scn", text, strlen(text), &scn, err, sizeof err); }

/* Parses HEAD + rest (must succeed) and returns plant_check_inputs(). */
static int inputs(const char *rest)
{
    char text[1024];
    snprintf(text, sizeof text, "%s%s", HEAD, rest);
    err[0] = '\0';
    if (parse(text) != 0) {
        fail_msg("parse failed: %s", err);
    }
    return plant_check_inputs(&scn, err, sizeof err);
}

static void test_finite_inputs_pass(void **state)
{
    (void)state;
    assert_int_equal(inputs("duration = 2\nar = 0.1*(sin(5*t) + mod(t,2))*i, 1e300\n"), 0);
    assert_int_equal(inputs("duration = 2\nr0 = 1e308, 0\nar = 0, 1/(2.0005-t)\n"), 0);
}

static void test_ar_not_finite_later(void **state)
{
    (void)state;
    assert_int_equal(inputs("duration = 2\nar = 0.1*i, 1/(t-1)\n"), -1);
    assert_string_equal(err, "s.scn:8: ar: component 1 is not finite at t = 1 s (step 1000) for agent 0 (i = 1)");
    assert_int_equal(inputs("duration = 2\nar = log(1-t), 0\n"), -1);
    assert_string_equal(err, "s.scn:8: ar: component 0 is not finite at t = 1 s (step 1000) for agent 0 (i = 1)");
    assert_int_equal(inputs("duration = 2\nar = sqrt(1.5-t), 0\n"), -1);
    assert_string_equal(err, "s.scn:8: ar: component 0 is not finite at t = 1.501 s (step 1501) for agent 0 (i = 1)");
    /* the last step, t = duration, counts too */
    assert_int_equal(inputs("duration = 2\nar = 0, 1/(2-t)\n"), -1);
    assert_string_equal(err, "s.scn:8: ar: component 1 is not finite at t = 2 s (step 2000) for agent 0 (i = 1)");
    /* the first agent at the first step, then its first component */
    assert_int_equal(inputs("duration = 2\nar = exp(400*i*t), 0\n"), -1);
    assert_string_equal(err, "s.scn:8: ar: component 0 is not finite at t = 0.592 s (step 592) for agent 2 (i = 3)");
    assert_int_equal(inputs("duration = 2\nar = 1/(t-1)^(i-1), 1/(t-1)^(3-i)\n"), -1);
    assert_string_equal(err, "s.scn:8: ar: component 1 is not finite at t = 1 s (step 1000) for agent 0 (i = 1)");
    /* at step 0 (the parser's check) in the same form: it left "at t = 0 s (step 0)" out */
    assert_int_equal(parse(HEAD "ar = log(-t), 0\n"), -1);
    assert_string_equal(err, "s.scn:7: ar: component 0 is not finite at t = 0 s (step 0) for agent 0 (i = 1)");
    assert_int_equal(parse(HEAD "ar = 0, 1e308*10*t\n"), -1);
    assert_string_equal(err, "s.scn:7: ar: component 1 is not finite at t = 0 s (step 0) for agent 0 (i = 1)");
    /* an initial value has no time: no "at t" */
    assert_int_equal(parse(HEAD "ar = 0, 0\nx0 = 0, 1/(i-2)\n"), -1);
    assert_string_equal(err, "s.scn:8: x0: component 1 is not finite for agent 1 (i = 2)");
}

static void test_integrated_overflow(void **state)
{
    (void)state;
    /* v^r = t * 1e308 passes DBL_MAX at t = 1.798 s (a^r stays finite) */
    assert_int_equal(inputs("duration = 2\nar = 1e308, 0\n"), -1);
    assert_string_equal(err, "s.scn:8: ar: the input velocity v^r (component 0), integrated from r0, vr0 and ar, "
                             "overflows at t = 1.798 s (step 1798) for agent 0 (i = 1)");
    /* r = r0 + t vr0 */
    assert_int_equal(inputs("duration = 1\nr0 = 0, 1.7e308\nvr0 = 0, 1e308\nar = 0, 0\n"), -1);
    assert_string_equal(err, "s.scn:10: ar: the input position r (component 1), integrated from r0, vr0 and ar, "
                             "overflows at t = 0.098 s (step 98) for agent 0 (i = 1)");
}

/* The check's r, v^r are the plant's, bit for bit (the same code: a plant with u = 0). */
static void test_same_values_as_the_plant(void **state)
{
    (void)state;
    static plant_agent_t ag[SCN_MAX_AGENTS];
    /* the step at which plant_advance's r first overflows is the one named */
    assert_int_equal(inputs("duration = 1\nr0 = 0, 1.7e308\nvr0 = 0, 0.5e308*i\nar = 0, 1e307\n"), -1);
    plant_t pl;
    plant_init(&pl, &scn, ag);
    while (isfinite(ag[0].r[1]) && isfinite(ag[1].r[1]) && isfinite(ag[2].r[1])) {
        plant_advance(&pl);
    }
    char want[64];
    snprintf(want, sizeof want, "(step %ld)", pl.step);
    assert_non_null(strstr(err, want));
    assert_non_null(strstr(err, isfinite(ag[2].r[1]) ? "for agent 1 (i = 2)" : "for agent 2 (i = 3)"));
}

/* inputs = held (default): r, v^r from a^r(t_k) held over each period;
 * inputs = continuous: from a^r(t), by two-point Gauss-Legendre per period,
 * exact for a^r quadratic (r) and cubic (v^r).  With a^r = 6 t, i.e. r = t^3,
 * v^r = 3 t^2 (r0 = vr0 = 0), and a^r = 6 t^2, i.e. r = t^4/2, v^r = 2 t^3:
 * continuous gives them to rounding; held gives the sums of the held samples,
 * v^r(t_k) = 3 t_k (t_k - dt), r(t_k) = t_k (t_k - dt) (t_k - dt/2) for the
 * first (summed in closed form below), which differ from the signal by the
 * O(dt) that the README's finding (sampled a^r) is about. */
static void test_input_models(void **state)
{
    (void)state;
    static plant_agent_t ag[SCN_MAX_AGENTS];
    const double dt = 0.001;
    for (int cont = 0; cont <= 1; ++cont) {
        char text[512];
        snprintf(text, sizeof text, "%sduration = 2\nar = 6*t, 6*t*t\n%s", HEAD, cont ? "inputs = continuous\n" : "");
        assert_int_equal(parse(text), 0);
        assert_int_equal(scn.inputs_continuous, cont);
        plant_t pl;
        plant_init(&pl, &scn, ag);
        while (pl.step < scn.steps) {
            plant_advance(&pl);
        }
        const double t = pl.t, k = (double)pl.step;
        assert_true(fabs(t - 2.0) < 1e-12);
        if (cont) {
            assert_true(fabs(ag[0].vr[0] - 3 * t * t) < 1e-11);
            assert_true(fabs(ag[0].r[0] - t * t * t) < 1e-11);
            assert_true(fabs(ag[0].vr[1] - 2 * t * t * t) < 1e-11); /* a^r = 6 t^2: v^r = 2 t^3 */
            assert_true(fabs(ag[0].r[1] - 0.5 * t * t * t * t) < 1e-10);
        } else {
            /* v_k = sum_{j<k} dt a_j = 6 dt^2 k(k-1)/2;
             * r_k = sum_{j<k} (dt v_j + dt^2/2 a_j) = dt^3 (k(k-1)(k-2) + 3 k(k-1)/2) */
            const double v = 3 * dt * dt * k * (k - 1);
            const double r = dt * dt * dt * (k * (k - 1) * (k - 2) + 1.5 * k * (k - 1));
            assert_true(fabs(ag[0].vr[0] - v) < 1e-11);
            assert_true(fabs(ag[0].r[0] - r) < 1e-11);
            assert_true(fabs(ag[0].vr[0] - 3 * t * t) > 5e-3); /* 3 t dt = 6e-3 below the signal's */
        }
    }
    /* a^r finite at every t_k but not between them: only the continuous model meets it */
    assert_int_equal(inputs("duration = 0.01\nar = log(0.5 - abs(sin(1000*pi*t))), 0\n"), 0);
    assert_int_equal(inputs("duration = 0.01\nar = log(0.5 - abs(sin(1000*pi*t))), 0\ninputs = continuous\n"), -1);
    assert_string_equal(err, "s.scn:8: ar: component 0 is not finite at t = 0.0002113248654 s (a quadrature node of "
                             "step 0's period, inputs = continuous) for agent 0 (i = 1)");
    /* only the second node of step 5's period (t = 0.0052113) is not finite; and of two agents, the one
     * whose non-finite value comes first in time is named (agent 1 at a node before agent 0 at t_6) */
    assert_int_equal(inputs("duration = 0.01\nar = log(abs(t-0.00522)-0.00005), 0\ninputs = continuous\n"), -1);
    assert_string_equal(err, "s.scn:8: ar: component 0 is not finite at t = 0.005211324865 s (a quadrature node of "
                             "step 5's period, inputs = continuous) for agent 0 (i = 1)");
    assert_int_equal(inputs("duration = 0.02\nar = log(abs(t-0.00575)-0.00005*max(0,1-abs(i-2))) + "
                            "log(abs(t-0.006)+(i-1)), 0\ninputs = continuous\n"),
                     -1);
    assert_string_equal(err, "s.scn:8: ar: component 0 is not finite at t = 0.005788675135 s (a quadrature node of "
                             "step 5's period, inputs = continuous) for agent 1 (i = 2)");
    /* a^r near DBL_MAX: v^r = 1e308 t overflows at 1.798 s in both models (the sum of the two nodes'
     * values overflowed at the first step) */
    assert_int_equal(inputs("duration = 2\nar = 1e308, 0\ninputs = continuous\n"), -1);
    assert_string_equal(err, "s.scn:8: ar: the input velocity v^r (component 0), integrated from r0, vr0 and ar, "
                             "overflows at t = 1.798 s (step 1798) for agent 0 (i = 1)");
    assert_int_equal(parse(HEAD "ar = 0, 0\ninputs = zoh\n"), -1);
    assert_string_equal(err, "s.scn:8: inputs: unknown input model 'zoh' (held, continuous)");
}

/* The plant's physics against closed forms: with u_i and a_i^r constant, the
 * zero-order hold is exact, x = x0 + v0 t + u t^2/2, v = v0 + u t, and so are
 * r, v^r (both input models).  A wrong coefficient of the hold (dt^2 for
 * dt^2/2) kept sum x - sum r at 0 and passed every other test.  Also a^r at
 * step 0 and at t_k of the 1-based agent number i. */
static void test_plant_against_closed_forms(void **state)
{
    (void)state;
    static plant_agent_t ag[SCN_MAX_AGENTS];
    for (int cont = 0; cont <= 1; ++cont) {
        char text[512];
        snprintf(text, sizeof text,
                 "%sduration = 1\nx0 = 0.5*i, 1\nv0 = i, -2\nr0 = -i, 3\nvr0 = 0.25, i\nar = 2*i, -1\n%s", HEAD,
                 cont ? "inputs = continuous\n" : "");
        assert_int_equal(parse(text), 0);
        plant_t pl;
        plant_init(&pl, &scn, ag);
        for (int i = 0; i < scn.n; ++i) {
            assert_true(ag[i].ar[0] == 2.0 * (i + 1) && ag[i].ar[1] == -1.0); /* step 0, i = id + 1 */
            ag[i].u[0] = 3.0;
            ag[i].u[1] = -(double)(i + 1);
        }
        while (pl.step < scn.steps) {
            plant_advance(&pl);
        }
        const double t = pl.t;
        for (int i = 0; i < scn.n; ++i) {
            const double ii = i + 1;
            const double x[2] = {0.5 * ii + ii * t + 1.5 * t * t, 1 - 2 * t - 0.5 * ii * t * t};
            const double v[2] = {ii + 3 * t, -2 - ii * t};
            const double r[2] = {-ii + 0.25 * t + ii * t * t, 3 + ii * t - 0.5 * t * t};
            const double vr[2] = {0.25 + 2 * ii * t, ii - t};
            for (int d = 0; d < 2; ++d) {
                assert_true(fabs(ag[i].x[d] - x[d]) < 1e-12 && fabs(ag[i].v[d] - v[d]) < 1e-12);
                assert_true(fabs(ag[i].r[d] - r[d]) < 1e-12 && fabs(ag[i].vr[d] - vr[d]) < 1e-12);
            }
            assert_true(ag[i].ar[0] == 2.0 * ii); /* at t_k too */
        }
    }
}

static void test_bytes_shown_as_hex(void **state)
{
    (void)state;
    assert_int_equal(parse("algorithm = 1\nn = 3\np = 2\nalpha = 20\xe9\n"), -1);
    assert_string_equal(err, "s.scn:4: alpha: bad number '20\\xe9'");
    assert_int_equal(parse("algorithm = 1\nn = 3\x1b[31m\n"), -1);
    assert_string_equal(err, "s.scn:2: n: bad integer '3\\x1b[31m'");
    assert_int_equal(parse("algorithm = 1\nn = 3\tx\n"), -1);
    assert_string_equal(err, "s.scn:2: n: bad integer '3\\x09x'");
    assert_int_equal(parse("k\xc3\xa9y = 1\n"), -1);
    assert_string_equal(err, "s.scn:1: unknown key 'k\\xc3\\xa9y'");
    /* a small buffer: cut before an escape, never inside one */
    char small[32];
    const char *text = "n = \xff\n";
    for (size_t len = 26; len <= 29; ++len) {
        assert_int_equal(scenario_parse("s.scn", text, strlen(text), &scn, small, len), -1);
        assert_string_equal(small, "s.scn:1: n: bad integer '");
    }
    assert_int_equal(scenario_parse("s.scn", text, strlen(text), &scn, small, 30), -1);
    assert_string_equal(small, "s.scn:1: n: bad integer '\\xff");
    assert_int_equal(scenario_parse("s.scn", text, strlen(text), &scn, small, sizeof small), -1);
    assert_string_equal(small, "s.scn:1: n: bad integer '\\xff'");
}

static void test_line_endings(void **state)
{
    (void)state;
    assert_int_equal(parse("# comment\ralgorithm = 1\rn = 3\rp = 2\r"), -1);
    assert_string_equal(err, "s.scn:1: line endings are CR only; use LF or CRLF");
    assert_int_equal(parse("algorithm = 1\nn = 3\rp = 2\n"), -1);
    assert_string_equal(err, "s.scn:2: carriage return (CR) inside the line (CR-only line endings?); use LF or CRLF");
    /* CRLF, and a CR at a line's end, are fine */
    const char *crlf = "algorithm = 1\r\nn = 3\r\np = 2\r\nalpha = 20\r\ngamma = 5\r\nbeta = 400\r\nar = 0, t # x\r\r\n";
    assert_int_equal(parse(crlf), 0);
    assert_int_equal(scn.n, 3);
}

/* edges: blanks around the '-' are allowed ("0 - 1" was refused), commas and
 * blanks separate; a pair without its '-' is still refused, naming it. */
static void test_edge_list_blanks(void **state)
{
    (void)state;
    assert_int_equal(parse(HEAD "ar = 0, 0\ngraph = edges\nedges = 0 - 1,1 -2\t, 2-\t0\n"), 0);
    assert_int_equal(scn.num_edges, 3);
    const int want[3][2] = {{0, 1}, {1, 2}, {2, 0}};
    for (int k = 0; k < 3; ++k) {
        assert_int_equal(scn.edges[k].a, want[k][0]);
        assert_int_equal(scn.edges[k].b, want[k][1]);
    }
    assert_int_equal(parse(HEAD "ar = 0, 0\ngraph = edges\nedges = 0-1, 1 2, 2-0\n"), -1);
    assert_string_equal(err, "s.scn:9: edges: expected 'a-b' (0-based agent ids), got '1 2'");
}

/* A malformed entry of an edge or neighbour list is quoted alone: the message
 * quoted the first entry (a valid one, '0-1', for "... 2-0-1") or the rest of
 * the line from the entry's second id ('1-2 1-2' for "0-1-2 1-2"). */
static void test_list_errors_quote_the_entry(void **state)
{
    (void)state;
    static const struct {
        const char *edges, *got;
    } cases[] = {
        {"0-1 1-2 2-0-1", "2-0-1"},
        {"0-1-2 1-2", "0-1-2"},
        {"0-1 1x2 2-0", "1x2"},
        {"0-1 abc 2-0", "abc"},
        {"0-1, 1 - x, 2-0", "1 - x"},
        {"0-1, 1 -", "1 -"},
        {"0-1, 1-, 2-0", "1-"},
        {"0-1 1 2-0", "1"},
        {"0-1 99999999999999999999-1", "99999999999999999999-1"},
        {"0-1 1-99999999999999999999 2-0", "1-99999999999999999999"},
        {"0-1 1-2-3-4-5-6-7-8-9-10-11-12-13-14-15-16-17-18-19-20-21-22-23-24-25",
         "1-2-3-4-5-6-7-8-9-10-11-12-13-14-15-16-17-18-19-20-21-22-23-..."},
    };
    for (size_t q = 0; q < sizeof cases / sizeof cases[0]; ++q) {
        char text[512], want[512];
        snprintf(text, sizeof text, HEAD "ar = 0, 0\ngraph = edges\nedges = %s\n", cases[q].edges);
        snprintf(want, sizeof want, "s.scn:9: edges: expected 'a-b' (0-based agent ids), got '%s'", cases[q].got);
        assert_int_equal(parse(text), -1);
        assert_string_equal(err, want);
    }
    assert_int_equal(parse(HEAD "ar = 0, 0\ngraph = edges\nneighbors.0 = 1 2x 3\n"), -1);
    assert_string_equal(err, "s.scn:9: neighbors.0: bad agent id '2x'");
}

/* The agent id in a neighbors.<i> key: an integer that is no agent's is out of range, as in the
 * lists (neighbors.-1 and neighbors.1000 were "expected neighbors.<agent id> = <ids>"); what is
 * not an integer is still that. */
static void test_neighbor_key_ids(void **state)
{
    (void)state;
    static const struct {
        const char *key, *want;
    } cases[] = {
        {"neighbors.-1", "s.scn:8: neighbors.-1: agent id -1 out of range"},
        {"neighbors.99999999999999999999", "s.scn:8: neighbors.99999999999999999999: agent id 99999999999999999999 out of range"},
        {"neighbors.1000", "s.scn:8: neighbors.1000: there is no agent 1000 (at most 1000 agents)"},
        {"neighbors.+1", "s.scn:8: neighbors.+1: expected neighbors.<agent id> = <ids>"},
        {"neighbors.1x", "s.scn:8: neighbors.1x: expected neighbors.<agent id> = <ids>"},
        {"neighbors.", "s.scn:8: neighbors.: expected neighbors.<agent id> = <ids>"},
    };
    for (size_t q = 0; q < sizeof cases / sizeof cases[0]; ++q) {
        char text[512];
        snprintf(text, sizeof text, HEAD "ar = 0, 0\n%s = 1\n", cases[q].key);
        assert_int_equal(parse(text), -1);
        assert_string_equal(err, cases[q].want);
    }
    /* an id below 1000 but not below n is named once n is known */
    assert_int_equal(parse(HEAD "ar = 0, 0\nneighbors.5 = 1\n"), -1);
    assert_string_equal(err, "s.scn:8: neighbors.5: there is no agent 5 (n = 3)");
}

/* Numeric keys take decimal numbers as the expressions write them (with a
 * sign): strtod's hexadecimal (alpha = 0x10 was 16, dt = 0x1p-10 was taken),
 * inf and nan are refused naming the key and the value. */
static void test_numbers_are_decimal(void **state)
{
    (void)state;
    static const char *const refused[] = {"0x10", "0X10", "-0x10", "0x1p-10", "0x1p99999", "inf", "-inf",
                                          "infinity", "nan", "NAN", "nan(1)"};
    for (size_t q = 0; q < sizeof refused / sizeof refused[0]; ++q) {
        char text[256], want[128];
        snprintf(text, sizeof text, "algorithm = 1\nn = 3\np = 2\nalpha = %s\n", refused[q]);
        snprintf(want, sizeof want, "s.scn:4: alpha: '%s' is not a decimal number", refused[q]);
        assert_int_equal(parse(text), -1);
        assert_string_equal(err, want);
    }
    static const struct {
        const char *text;
        double value;
    } taken[] = {{"20", 20}, {"+20", 20}, {".5", 0.5}, {"5.", 5}, {"1e3", 1e3}, {"1E+3", 1e3}, {"2.5e-3", 2.5e-3}};
    for (size_t q = 0; q < sizeof taken / sizeof taken[0]; ++q) {
        char text[256];
        snprintf(text, sizeof text, "algorithm = 1\nn = 3\np = 2\nalpha = %s\ngamma = 5\nbeta = 400\nar = 0, 0\n",
                 taken[q].text);
        assert_int_equal(parse(text), 0);
        assert_true(scn.alpha == taken[q].value);
    }
    assert_int_equal(parse("algorithm = 1\nn = 3\np = 2\nalpha = 1e\n"), -1);
    assert_string_equal(err, "s.scn:4: alpha: bad number '1e'");
    assert_int_equal(parse(HEAD "ar = 0, 0\ndt = 0x1p-10\n"), -1);
    assert_string_equal(err, "s.scn:8: dt: '0x1p-10' is not a decimal number");
}

/* upsilon0 = w0: ups_i(0) = alpha sum_{j in N_i} (x_i(0) - x_j(0)), so that
 * w_i(0) = ups_i(0) - alpha y_i(0) = 0; on the path 0 - 1 - 2 with x0 = (i^2, -i)
 * (i = 1..3: x = (1, -1), (4, -2), (9, -3)), alpha = 20. */
static void test_upsilon0_w0(void **state)
{
    (void)state;
    assert_int_equal(parse(HEAD "ar = 0, 0\ngraph = edges\nedges = 0-1, 1-2\nx0 = i*i, -i\n"
                                "upsilon0 = w0   # w_i(0) = 0\n"), 0);
    assert_true(scn.upsilon0_w0);
    const double want[3][2] = {{20.0 * (1 - 4), 20.0 * (-1 + 2)},
                               {20.0 * ((4 - 1) + (4 - 9)), 20.0 * ((-2 + 1) + (-2 + 3))},
                               {20.0 * (9 - 4), 20.0 * (-3 + 2)}};
    for (int i = 0; i < 3; ++i) {
        double x0[SCN_MAX_DIM], v0[SCN_MAX_DIM], r0[SCN_MAX_DIM], vr0[SCN_MAX_DIM], ups0[SCN_MAX_DIM];
        scenario_initial(&scn, i, x0, v0, r0, vr0, ups0);
        for (int d = 0; d < 2; ++d) {
            assert_true(ups0[d] == want[i][d]);
        }
        assert_true(ups0[2] == 0.0);
    }
    /* p may come after it; an expression is still one */
    assert_int_equal(parse("upsilon0 = w0\nalgorithm = 1\nn = 3\np = 1\nalpha = 2\ngamma = 5\nbeta = 400\n"
                           "ar = 0\nx0 = i\n"), 0);
    assert_true(scn.upsilon0_w0);
    assert_int_equal(parse(HEAD "ar = 0, 0\nupsilon0 = 1, 2\n"), 0);
    assert_false(scn.upsilon0_w0);
    assert_int_equal(parse(HEAD "ar = 0, 0\nupsilon0 = w0, 0\n"), -1);
    assert_non_null(strstr(err, "s.scn:8: upsilon0: component 0: "));
}

/* plant_measure()'s figures against values worked out by hand from their
 * definitions (plant.h, docs/summary.md), on states set directly (no
 * integration): n = 3, r_0 = 3 and v^r_2 = 6 in every component, the other r
 * and v^r 0, so avg r = 1, avg v^r = 2 and sum r = 3; each step k = 0..10
 * sets x_i = 1 + dx_i, v_i = 2 + dv_i with the offsets below, so that
 *   pos err(k) = max_{i,d} |dx_i[d]|,  vel err(k) = max_{i,d} |dv_i[d]|,
 *   drift(k) = max_d |sum_i dx_i[d]|  (sum x - sum r).
 * duration = 0.01 s (10 steps), error_window = 0.0029999995 s: 2.9999995
 * periods, 3 within the 1e-6 (docs/summary.md), so the window is k = 7..10.
 *   k = 0: dx_2[q] = 0.5                      pos 0.5, drift 0.5
 *   k = 2: dx_0[0] = dx_1[0] = 0.5, dx_2[q] = 0.25   drift max(1, 0.25) = 1
 *   k = 5: dv_2[q] = 8                        vel 8 (before the window)
 *   k = 6: dx_2[q] = 4, dx_1[q] = -4          pos 4 (before the window), drift 0
 *   k = 7: dx_2[q] = 2, dx_1[q] = -1.5, dx_0[q] = -0.5; dv_0[0] = 0.5   pos 2, vel 0.5
 *   k = 8: dx_0[0] = 1, dx_1[0] = -1          pos 1
 *   k = 9: dv_2[q] = 1.5                      vel 1.5
 *   k = 10: dx_2[q] = 0.125, dx_0[q] = -0.125; dv_1[0] = 0.25   pos 0.125, vel 0.25
 * (q = p - 1, the last component; the rest 0).  Expected: max_pos_err 2 (k = 7,
 * the window's first step, by the last agent's last component), max_vel_err
 * 1.5 (k = 9, likewise), final errors 0.125 and 0.25 (k = 10), max_sum_drift
 * 1 (k = 2, before the window; its 1-norm would be 1.25, that of the
 * averages 1/3).  Every value is a dyadic fraction: the sums are exact. */
static void test_measure_figures_by_hand(void **state)
{
    (void)state;
    static plant_agent_t ag[SCN_MAX_AGENTS];
    for (int p = 2; p <= 3; ++p) {
        // Fixture
        char text[512];
        snprintf(text, sizeof text,
                 "algorithm = 1\nn = 3\np = %d\nalpha = 20\ngamma = 5\nbeta = 400\nar = 0%s\n"
                 "duration = 0.01\nerror_window = 0.0029999995\n",
                 p, p == 3 ? ", 0, 0" : ", 0");
        assert_int_equal(parse(text), 0);
        plant_t pl;
        plant_init(&pl, &scn, ag);
        assert_int_equal(pl.window_first, 7);
        const int q = p - 1;

        // Test
        for (long k = 0; k <= 10; ++k) {
            double dx[3][SCN_MAX_DIM] = {{0}}, dv[3][SCN_MAX_DIM] = {{0}};
            switch (k) {
            case 0: dx[2][q] = 0.5; break;
            case 2: dx[0][0] = dx[1][0] = 0.5; dx[2][q] = 0.25; break;
            case 5: dv[2][q] = 8; break;
            case 6: dx[2][q] = 4; dx[1][q] = -4; break;
            case 7: dx[2][q] = 2; dx[1][q] = -1.5; dx[0][q] = -0.5; dv[0][0] = 0.5; break;
            case 8: dx[0][0] = 1; dx[1][0] = -1; break;
            case 9: dv[2][q] = 1.5; break;
            case 10: dx[2][q] = 0.125; dx[0][q] = -0.125; dv[1][0] = 0.25; break;
            default: break;
            }
            for (int i = 0; i < 3; ++i) {
                for (int d = 0; d < p; ++d) {
                    ag[i].r[d] = i == 0 ? 3.0 : 0.0;
                    ag[i].vr[d] = i == 2 ? 6.0 : 0.0;
                    ag[i].x[d] = 1.0 + dx[i][d];
                    ag[i].v[d] = 2.0 + dv[i][d];
                }
            }
            pl.step = k;
            plant_measure(&pl);
        }

        // Assert
        assert_false(pl.nonfinite);
        assert_true(pl.max_pos_err == 2.0);
        assert_true(pl.max_vel_err == 1.5);
        assert_true(pl.max_sum_drift == 1.0);
        assert_true(pl.avg_r[q] == 1.0 && pl.avg_vr[q] == 2.0);
        double pe, ve;
        plant_final_errors(&pl, &pe, &ve);
        assert_true(pe == 0.125 && ve == 0.25);
    }
}

/* plant_sensors(): rel_pos[j] is x_i - x_j of the j-th neighbour (plant.h),
 * not x_j - x_i; on the path 0 - 1 - 2 with x0 = (i^2, -i) (i = 1..3: x =
 * (1, -1), (4, -2), (9, -3)), agent 1's neighbours are 0 and 2. */
static void test_sensors_relative_positions(void **state)
{
    (void)state;
    static plant_agent_t ag[SCN_MAX_AGENTS];
    // Fixture
    assert_int_equal(parse(HEAD "ar = 0, 0\ngraph = edges\nedges = 0-1, 1-2\nx0 = i*i, -i\n"), 0);
    plant_t pl;
    plant_init(&pl, &scn, ag);
    double rel[SCN_MAX_DEGREE][SCN_MAX_DIM], pos[SCN_MAX_DIM], vel[SCN_MAX_DIM], r[SCN_MAX_DIM],
        vr[SCN_MAX_DIM], ar[SCN_MAX_DIM];

    // Test
    plant_sensors(&pl, 1, rel, pos, vel, r, vr, ar);

    // Assert
    assert_int_equal(scn.degree[1], 2);
    for (int j = 0; j < 2; ++j) {
        const int nb = scn.neighbors[1][j];
        const double want[2] = {4.0 - (nb + 1) * (nb + 1), -2.0 + (nb + 1)};
        assert_true(rel[j][0] == want[0] && rel[j][1] == want[1]);
    }
    assert_true(pos[0] == 4.0 && pos[1] == -2.0);
}

/* plant_sensors(): each of pos, vel, r, vr and ar is agent i's own field of
 * the current step, component by component (and 0 beyond p).  Only pos and
 * rel_pos were checked: vr filled from r, r from x, or ar from vr passed
 * every test (Algorithm 2 reads r and v^r, kappa (x - r) and kappa (v - v^r);
 * paper case 2 still "reaches consensus but not the average" with r = x). */
static void test_sensors_every_field(void **state)
{
    (void)state;
    static plant_agent_t ag[SCN_MAX_AGENTS];
    // Fixture: every field and component of agent 1 (i = 2) a different value
    assert_int_equal(parse(HEAD "x0 = i*i, -i\nv0 = 10+i, 20+i\nr0 = 30+i, 40+i\nvr0 = 50+i, 60+i\n"
                                "ar = 70+i, 80+i\n"),
                     0);
    plant_t pl;
    plant_init(&pl, &scn, ag);
    double rel[SCN_MAX_DEGREE][SCN_MAX_DIM], pos[SCN_MAX_DIM], vel[SCN_MAX_DIM], r[SCN_MAX_DIM],
        vr[SCN_MAX_DIM], ar[SCN_MAX_DIM];

    // Test
    plant_sensors(&pl, 1, rel, pos, vel, r, vr, ar);

    // Assert
    const double want[5][SCN_MAX_DIM] = {{4, -2, 0}, {12, 22, 0}, {32, 42, 0}, {52, 62, 0}, {72, 82, 0}};
    const double *got[5] = {pos, vel, r, vr, ar};
    static const char *const names[5] = {"pos", "vel", "r", "vr", "ar"};
    for (int f = 0; f < 5; ++f) {
        for (int d = 0; d < SCN_MAX_DIM; ++d) {
            if (got[f][d] != want[f][d]) {
                fail_msg("%s[%d] = %g, expected %g", names[f], d, got[f][d], want[f][d]);
            }
        }
    }
}

/* max_abs_u is reached first at step 1, by agents 1 and 2 alike (|u| = 2):
 * max_abs_u_step is the first step that reaches it and max_abs_u_agent the
 * lowest-numbered agent (docs/summary.md), so a tie at step 3 (agent 0) moves
 * neither; max_abs_u_window is over the window's steps 5..9 only (1.75 at its
 * first step, 5).  Every value is exact.  ">=" for ">" in either comparison of
 * keep_max_abs_u() passed test_batch.py, whose runs have no ties. */
static void test_max_abs_u_first_step_and_agent(void **state)
{
    (void)state;
    static plant_agent_t ag[SCN_MAX_AGENTS];
    // Fixture: 10 steps, window_first 5
    assert_int_equal(parse(HEAD "ar = 0, 0\nduration = 0.01\nerror_window = 0.005\n"), 0);
    plant_t pl;
    plant_init(&pl, &scn, ag);
    assert_int_equal(pl.window_first, 5);
    assert_int_equal(pl.max_abs_u_step, -1);

    // Test
    for (long k = 0; k < 10; ++k) {
        for (int i = 0; i < 3; ++i) {
            ag[i].u[0] = ag[i].u[1] = 0.0;
        }
        switch (k) {
        case 1: ag[1].u[1] = -2.0; ag[2].u[0] = 2.0; ag[0].u[0] = 0.5; break;
        case 3: ag[0].u[1] = 2.0; break;
        case 4: ag[2].u[1] = 1.875; break; /* before the window */
        case 5: ag[0].u[1] = -1.75; break;
        case 6: ag[2].u[0] = 1.5; break;
        case 9: ag[1].u[0] = ag[1].u[1] = 1.0; break;
        default: break;
        }
        plant_advance(&pl);
        plant_measure(&pl);
    }

    // Assert
    assert_true(pl.max_abs_u == 2.0);
    assert_int_equal(pl.max_abs_u_step, 1);
    assert_int_equal(pl.max_abs_u_agent, 1);
    assert_true(pl.max_abs_u_window == 1.75);
}

/* plant_final_errors() of a state measured before the final window (a run
 * that stopped there: summary.json's final_pos_err, final_vel_err) are that
 * state's errors, computed then: x = (i, 0), v = (0, i/2), r = v^r = 0, so
 * 3 and 1.5; not the 0 that final_pos_err starts from, which a cache taken
 * whenever errs_step <= step returned (read as perfect tracking). */
static void test_final_errors_before_the_window(void **state)
{
    (void)state;
    static plant_agent_t ag[SCN_MAX_AGENTS];
    // Fixture: window_first 8
    assert_int_equal(parse(HEAD "ar = 0, 0\nduration = 0.01\nerror_window = 0.002\nx0 = i, 0\nv0 = 0, 0.5*i\n"), 0);
    plant_t pl;
    plant_init(&pl, &scn, ag);
    assert_int_equal(pl.window_first, 8);

    // Test
    plant_measure(&pl);
    double pe = -1, ve = -1;
    plant_final_errors(&pl, &pe, &ve);

    // Assert
    assert_int_equal(pl.errs_step, -1); /* not measured then: computed by plant_final_errors */
    assert_true(pe == 3.0 && ve == 1.5);
}

/* The defaults of the keys a scenario may leave out (README, Scenario files, the table):
 * dt 0.001 s, duration 20 s (so 20000 steps), truth_every 10, error_window 5 s,
 * pos_tol 0.01, vel_tol 0.1, boundary_eps 0, graph ring, inputs held, and every initial
 * value 0; nothing else in the tests read them. */
static void test_defaults(void **state)
{
    (void)state;
    // Fixture
    const char *text = HEAD "ar = 0, 0\n";

    // Test
    const int rc = parse(text);

    // Assert
    assert_int_equal(rc, 0);
    assert_true(scn.dt == 0.001);
    assert_true(scn.duration == 20.0);
    assert_int_equal(scn.steps, 20000);
    assert_int_equal(scn.truth_every, 10);
    assert_true(scn.error_window == 5.0);
    assert_true(scn.pos_tol == 0.01);
    assert_true(scn.vel_tol == 0.1);
    assert_true(scn.boundary_eps == 0.0);
    assert_string_equal(scn.graph, "ring");
    assert_int_equal(scn.inputs_continuous, 0);
    assert_string_equal(scenario_inputs_name(&scn), "held");
    assert_false(scn.upsilon0_w0);
    double x0[SCN_MAX_DIM], v0[SCN_MAX_DIM], r0[SCN_MAX_DIM], vr0[SCN_MAX_DIM], ups0[SCN_MAX_DIM];
    scenario_initial(&scn, 2, x0, v0, r0, vr0, ups0);
    for (int d = 0; d < SCN_MAX_DIM; ++d) {
        assert_true(x0[d] == 0.0 && v0[d] == 0.0 && r0[d] == 0.0 && vr0[d] == 0.0 && ups0[d] == 0.0);
    }
}

/* The named graphs' edges, as sorted neighbour lists, for n = 5 (ids 0..4):
 *   ring:     i ~ i+1 and 4 ~ 0: 5 edges, every agent 2 neighbours, 0: {1, 4}
 *   path:     i ~ i+1: 4 edges, the ends 0 and 4 one neighbour each
 *   star:     0 ~ i: 4 edges, 0: {1, 2, 3, 4}, the others {0}
 *   complete: every pair: 10 edges, every agent the 4 others
 * and the ring of n = 2 is the one edge 0-1 (not 0-1 twice). */
static void test_named_graphs(void **state)
{
    (void)state;
    static const struct {
        const char *graph;
        int n, edges;
        int degree[5];
        int nb[5][4];
    } cases[] = {
        {"ring", 5, 5, {2, 2, 2, 2, 2}, {{1, 4}, {0, 2}, {1, 3}, {2, 4}, {0, 3}}},
        {"path", 5, 4, {1, 2, 2, 2, 1}, {{1}, {0, 2}, {1, 3}, {2, 4}, {3}}},
        {"star", 5, 4, {4, 1, 1, 1, 1}, {{1, 2, 3, 4}, {0}, {0}, {0}, {0}}},
        {"complete", 5, 10, {4, 4, 4, 4, 4}, {{1, 2, 3, 4}, {0, 2, 3, 4}, {0, 1, 3, 4}, {0, 1, 2, 4}, {0, 1, 2, 3}}},
        {"ring", 2, 1, {1, 1}, {{1}, {0}}},
    };
    for (size_t q = 0; q < sizeof cases / sizeof cases[0]; ++q) {
        // Fixture
        char text[256];
        snprintf(text, sizeof text, "algorithm = 1\nn = %d\np = 1\nalpha = 20\ngamma = 5\nbeta = 400\nar = 0\ngraph = %s\n",
                 cases[q].n, cases[q].graph);

        // Test
        const int rc = parse(text);

        // Assert
        if (rc != 0) {
            fail_msg("%s, n = %d: %s", cases[q].graph, cases[q].n, err);
        }
        assert_string_equal(scn.graph, cases[q].graph);
        assert_int_equal(scn.num_edges, cases[q].edges);
        for (int i = 0; i < cases[q].n; ++i) {
            assert_int_equal(scn.degree[i], cases[q].degree[i]);
            for (int k = 0; k < cases[q].degree[i]; ++k) {
                assert_int_equal(scn.neighbors[i][k], cases[q].nb[i][k]);
            }
        }
    }
}

/* The degree limit is exact: an agent may have SCN_MAX_DEGREE = 8 neighbours (the star of
 * n = 9, or 8 edges of agent 0), not 9 (n = 10: its edge 0-9 is refused, the line of graph). */
static void test_degree_limit_is_exact(void **state)
{
    (void)state;
    // Fixture
    const char *star9 = "algorithm = 1\nn = 9\np = 1\nalpha = 20\ngamma = 5\nbeta = 400\nar = 0\ngraph = star\n";
    const char *star10 = "algorithm = 1\nn = 10\np = 1\nalpha = 20\ngamma = 5\nbeta = 400\nar = 0\ngraph = star\n";
    const char *edges8 = "algorithm = 1\nn = 9\np = 1\nalpha = 20\ngamma = 5\nbeta = 400\nar = 0\n"
                         "edges = 1-0 0-2 0-3 0-4 0-5 0-6 0-7 8-0\n";
    const char *lists8 = "algorithm = 1\nn = 9\np = 1\nalpha = 20\ngamma = 5\nbeta = 400\nar = 0\n"
                         "neighbors.0 = 1 2 3 4 5 6 7 8\nneighbors.1 = 0\nneighbors.2 = 0\nneighbors.3 = 0\n"
                         "neighbors.4 = 0\nneighbors.5 = 0\nneighbors.6 = 0\nneighbors.7 = 0\nneighbors.8 = 0\n";

    // Test, Assert
    assert_int_equal(parse(star9), 0);
    assert_int_equal(scn.degree[0], 8);
    assert_int_equal(parse(edges8), 0);
    assert_int_equal(scn.degree[0], 8);
    assert_int_equal(scn.degree[8], 1);
    assert_int_equal(parse(lists8), 0);
    assert_int_equal(scn.degree[0], 8);
    assert_int_equal(parse(star10), -1);
    assert_string_equal(err, "s.scn:8: edge 0-9: agent 0 would have more than 8 neighbours (the firmware's DAT_MAX_NEIGHBORS)");
}

/* duration / dt must be within 1e-6 of a whole number >= 1: 1.0000001 s at dt = 0.001 s is
 * 1000.0001 periods (1e-4 off: refused, though a looser 1e-3 took it), 1.0000000001 s is
 * 1000.0000001 (1e-7 off: 1000 steps); 1e-7 s at dt = 1 s rounds to 0 periods (refused,
 * the ">= 1"), as does 0.4 s at dt = 1 s. */
static void test_whole_number_of_periods(void **state)
{
    (void)state;
    // Test, Assert
    assert_int_equal(parse(HEAD "ar = 0, 0\nduration = 1.0000001\n"), -1);
    assert_string_equal(err, "s.scn:8: duration 1 s is not a whole number (>= 1) of periods dt = 0.001 s");
    assert_int_equal(parse(HEAD "ar = 0, 0\nduration = 1.0000000001\n"), 0);
    assert_int_equal(scn.steps, 1000);
    assert_int_equal(parse(HEAD "ar = 0, 0\ndt = 1\nduration = 1e-7\n"), -1);
    assert_string_equal(err, "s.scn:9: duration 1e-07 s is not a whole number (>= 1) of periods dt = 1 s");
    assert_int_equal(parse(HEAD "ar = 0, 0\ndt = 1\nduration = 0.4\n"), -1);
    assert_string_equal(err, "s.scn:9: duration 0.4 s is not a whole number (>= 1) of periods dt = 1 s");
    assert_int_equal(parse(HEAD "ar = 0, 0\ndt = 1\nduration = 1\n"), 0);
    assert_int_equal(scn.steps, 1);
}

/* Every key but edges and neighbors.<i> (which may repeat over lines) is refused when set
 * a second time, naming the first line; the bad example covers only alpha.  HEAD's keys and
 * ar (lines 1-7) are refused at their repetition on line 8, the others at line 9. */
static void test_every_key_set_twice(void **state)
{
    (void)state;
    static const char *const again[] = {
        "name = a", "algorithm = 1", "n = 3", "p = 2", "graph = ring", "alpha = 20", "beta = 400",
        "gamma = 5", "dt = 0.001", "duration = 2", "truth_every = 10", "error_window = 1",
        "pos_tol = 0.01", "vel_tol = 0.1", "boundary_eps = 0", "x0 = 0, 0", "v0 = 0, 0", "r0 = 0, 0",
        "vr0 = 0, 0", "upsilon0 = 0, 0", "ar = 0, 0", "inputs = held",
    };
    for (size_t q = 0; q < sizeof again / sizeof again[0]; ++q) {
        // Fixture
        char text[512], want[256], key[32];
        snprintf(text, sizeof text, "%s\n%s\n%s\n", HEAD "ar = 0, 0", again[q], again[q]);
        const char *first = strstr(text, again[q]);
        int first_line = 1;
        for (const char *c = text; c < first; ++c) {
            first_line += *c == '\n';
        }
        snprintf(key, sizeof key, "%.*s", (int)strcspn(again[q], " "), again[q]);
        snprintf(want, sizeof want, "s.scn:%d: %s: set twice (first at line %d)", first_line < 8 ? 8 : 9, key,
                 first_line);

        // Test
        const int rc = parse(text);

        // Assert
        if (rc != -1) {
            fail_msg("%s twice was taken", again[q]);
        }
        assert_string_equal(err, want);
    }
}

/* The names in the expressions: i is the 1-based agent number (agent a has i = a + 1) and
 * n the number of agents, in every initial value and in a^r by both of its evaluations
 * (scenario_ar per agent, scenario_ar_component for all agents, the plant's).  n = 3, at
 * t = 0.5: agent a (i = a + 1) has
 *   x0 = (i, n) = (a + 1, 3)          v0 = (n*i, -n) = (3 (a + 1), -3)
 *   r0 = (n - i, 0) = (2 - a, 0)      vr0 = (n/i, 1) = (3 / (a + 1), 1)
 *   upsilon0 = (n^2, i) = (9, a + 1)  ar = (i + 10 n, n t) = (a + 31, 1.5). */
static void test_i_and_n_in_every_expression(void **state)
{
    (void)state;
    // Fixture
    const char *text = HEAD "x0 = i, n\nv0 = n*i, -n\nr0 = n - i, 0\nvr0 = n/i, 1\nupsilon0 = n^2, i\n"
                            "ar = i + 10*n, n*t\n";
    assert_int_equal(parse(text), 0);
    double col0[3], col1[3];

    // Test
    scenario_ar_component(&scn, 0, 0.5, col0);
    scenario_ar_component(&scn, 1, 0.5, col1);

    // Assert
    for (int a = 0; a < 3; ++a) {
        double x0[SCN_MAX_DIM], v0[SCN_MAX_DIM], r0[SCN_MAX_DIM], vr0[SCN_MAX_DIM], ups0[SCN_MAX_DIM], ar[SCN_MAX_DIM];
        scenario_initial(&scn, a, x0, v0, r0, vr0, ups0);
        scenario_ar(&scn, a, 0.5, ar);
        assert_true(x0[0] == a + 1 && x0[1] == 3.0);
        assert_true(v0[0] == 3.0 * (a + 1) && v0[1] == -3.0);
        assert_true(r0[0] == 2 - a && r0[1] == 0.0);
        assert_true(vr0[0] == 3.0 / (a + 1) && vr0[1] == 1.0);
        assert_true(ups0[0] == 9.0 && ups0[1] == a + 1);
        assert_true(ar[0] == a + 31 && ar[1] == 1.5);
        assert_true(col0[a] == a + 31 && col1[a] == 1.5);
    }
}

/* DEL (0x7f) is no printable character either: shown as \x7f, like the control characters. */
static void test_del_shown_as_hex(void **state)
{
    (void)state;
    assert_int_equal(parse("algorithm = 1\nn = 3\x7f\n"), -1);
    assert_string_equal(err, "s.scn:2: n: bad integer '3\\x7f'");
}

/* A text longer than the file limit (1 MiB) has no line to name: "s.scn: ", not "s.scn:0: ";
 * one of 1 MiB (1048576 empty lines) is read. */
static void test_too_large_text_has_no_line(void **state)
{
    (void)state;
    static char big[(1 << 20) + 1];
    memset(big, '\n', sizeof big);
    assert_int_equal(scenario_parse("s.scn", big, sizeof big, &scn, err, sizeof err), -1);
    assert_string_equal(err, "s.scn: file larger than 1048576 bytes");
    assert_int_equal(scenario_parse("s.scn", big, sizeof big - 1, &scn, err, sizeof err), -1);
    assert_string_equal(err, "s.scn:1048576: missing required key 'algorithm'");
}

/* truth_every takes 1..1000000, both ends included. */
static void test_truth_every_range_is_exact(void **state)
{
    (void)state;
    assert_int_equal(parse(HEAD "ar = 0, 0\ntruth_every = 1000000\n"), 0);
    assert_int_equal(scn.truth_every, 1000000);
    assert_int_equal(parse(HEAD "ar = 0, 0\ntruth_every = 1\n"), 0);
    assert_int_equal(scn.truth_every, 1);
    assert_int_equal(parse(HEAD "ar = 0, 0\ntruth_every = 1000001\n"), -1);
    assert_string_equal(err, "s.scn:8: truth_every: 1000001 is out of range 1..1000000");
    assert_int_equal(parse(HEAD "ar = 0, 0\ntruth_every = 0\n"), -1);
    assert_string_equal(err, "s.scn:8: truth_every: 0 is out of range 1..1000000");
}

/* An expression list of more than SCN_MAX_DIM = 3 components is refused as such at the 4th
 * (not stored past the array and then counted against p); a ')' without its '(' does not
 * split the list: the component quoted is the text up to the next top-level comma. */
static void test_vector_split(void **state)
{
    (void)state;
    assert_int_equal(parse(HEAD "x0 = 1, 2, 3, 4\n"), -1);
    assert_string_equal(err, "s.scn:7: x0: more than 3 components");
    assert_int_equal(parse(HEAD "ar = 0, 0\nx0 = 1), 2\n"), -1);
    assert_string_equal(err, "s.scn:8: x0: component 0: unexpected text after expression at column 2 of expression '1), 2'");
}

/* At most SCN_MAX_EDGES = 8000 edges, counted as they are read (duplicates too): the
 * 8001st, on line 16, is refused there. */
static void test_edge_count_limit(void **state)
{
    (void)state;
    static char text[40000];
    int o = snprintf(text, sizeof text, "%s", HEAD "ar = 0, 0\n");
    for (int line = 0; line < 8; ++line) {
        o += snprintf(text + o, sizeof text - (size_t)o, "edges =");
        for (int k = 0; k < 1000; ++k) {
            o += snprintf(text + o, sizeof text - (size_t)o, " 0-1");
        }
        o += snprintf(text + o, sizeof text - (size_t)o, "\n");
    }
    snprintf(text + o, sizeof text - (size_t)o, "edges = 0-1\n");
    assert_int_equal(parse(text), -1);
    assert_string_equal(err, "s.scn:16: edges: more than 8000 edges");
}

/* An id of an edge that no agent can have (< 0 or >= 1000) is out of range as it is read,
 * either end; 'edges = ,' holds no edge. */
static void test_edge_ids_in_range(void **state)
{
    (void)state;
    assert_int_equal(parse(HEAD "ar = 0, 0\nedges = 0-1000\n"), -1);
    assert_string_equal(err, "s.scn:8: edges: agent id out of range in 0-1000");
    assert_int_equal(parse(HEAD "ar = 0, 0\nedges = 1000-0\n"), -1);
    assert_string_equal(err, "s.scn:8: edges: agent id out of range in 1000-0");
    assert_int_equal(parse(HEAD "ar = 0, 0\nedges = -1-2\n"), -1);
    assert_string_equal(err, "s.scn:8: edges: agent id out of range in -1-2");
    assert_int_equal(parse(HEAD "ar = 0, 0\nedges = 0--1\n"), -1);
    assert_string_equal(err, "s.scn:8: edges: agent id out of range in 0--1");
    assert_int_equal(parse(HEAD "ar = 0, 0\nedges = ,\n"), -1);
    assert_string_equal(err, "s.scn:8: edges: empty edge list");
}

/* The ids in a neighbour list: 1000 (no agent's) is out of range as it is read. */
static void test_neighbor_list_ids_in_range(void **state)
{
    (void)state;
    assert_int_equal(parse(HEAD "ar = 0, 0\nneighbors.0 = 1 1000\n"), -1);
    assert_string_equal(err, "s.scn:8: neighbors.0: agent id 1000 out of range");
    assert_int_equal(parse(HEAD "ar = 0, 0\nneighbors.0 = -1\n"), -1);
    assert_string_equal(err, "s.scn:8: neighbors.0: agent id -1 out of range");
}

/* How the graph is given, and the lines named: edges and lists together (the line of the
 * first list), a named graph with explicit edges (the line of graph), a list for agent n
 * (its line, before any list is missing), a missing list (the last line, not graph's). */
static void test_graph_forms_conflict(void **state)
{
    (void)state;
    assert_int_equal(parse(HEAD "ar = 0, 0\nedges = 0-1 1-2\nneighbors.0 = 1\n"), -1);
    assert_string_equal(err, "s.scn:9: give the graph either as edges or as neighbors.<i> lists, not both");
    assert_int_equal(parse(HEAD "ar = 0, 0\ngraph = ring\nedges = 0-1 1-2\n"), -1);
    assert_string_equal(err, "s.scn:8: graph = ring conflicts with the explicit edges/neighbors given");
    assert_int_equal(parse(HEAD "ar = 0, 0\ngraph = star\nneighbors.0 = 1\nneighbors.1 = 0\n"), -1);
    assert_string_equal(err, "s.scn:8: graph = star conflicts with the explicit edges/neighbors given");
    assert_int_equal(parse(HEAD "ar = 0, 0\ngraph = edges\nedges = 0-1 1-2\n"), 0);
    assert_string_equal(scn.graph, "edges");
    assert_int_equal(parse(HEAD "ar = 0, 0\nneighbors.0 = 1\nneighbors.1 = 0 2\nneighbors.3 = 1\n"), -1);
    assert_string_equal(err, "s.scn:10: neighbors.3: there is no agent 3 (n = 3)");
    assert_int_equal(parse(HEAD "ar = 0, 0\ngraph = edges\nneighbors.0 = 1\nneighbors.1 = 0\n# end\n"), -1);
    assert_string_equal(err, "s.scn:11: neighbors.2 is missing (every agent 0..2 needs a neighbour list)");
}

/* An id twice in one neighbour list is refused at that list's line, in the
 * lower agent's list and in the higher one's (accepted before: only i < j
 * became edges, where a repeat was 'edge 0-1 is given twice'). */
static void test_neighbor_list_repeats_an_id(void **state)
{
    (void)state;
    assert_int_equal(parse(HEAD "ar = 0, 0\nneighbors.0 = 1 1 2\nneighbors.1 = 0\nneighbors.2 = 0\n"), -1);
    assert_string_equal(err, "s.scn:8: neighbors.0 lists 1 twice");
    assert_int_equal(parse(HEAD "ar = 0, 0\nneighbors.0 = 1 2\nneighbors.1 = 0 0\nneighbors.2 = 0\n"), -1);
    assert_string_equal(err, "s.scn:9: neighbors.1 lists 0 twice");
    assert_int_equal(parse(HEAD "ar = 0, 0\nneighbors.0 = 1 2\nneighbors.1 = 0 2\nneighbors.2 = 0 1 0\n"), -1);
    assert_string_equal(err, "s.scn:10: neighbors.2 lists 0 twice");
}

/* An edge between two agents that both have 8 neighbours names its first agent. */
static void test_degree_limit_names_the_first_full_agent(void **state)
{
    (void)state;
    assert_int_equal(parse("algorithm = 1\nn = 18\np = 1\nalpha = 20\ngamma = 5\nbeta = 400\nar = 0\n"
                           "edges = 0-2 0-3 0-4 0-5 0-6 0-7 0-8 0-9 1-10 1-11 1-12 1-13 1-14 1-15 1-16 1-17\n"
                           "edges = 1-0\n"), -1);
    assert_string_equal(err, "s.scn:9: edge 1-0: agent 1 would have more than 8 neighbours (the firmware's DAT_MAX_NEIGHBORS)");
    assert_int_equal(parse("algorithm = 1\nn = 18\np = 1\nalpha = 20\ngamma = 5\nbeta = 400\nar = 0\n"
                           "edges = 0-2 0-3 0-4 0-5 0-6 0-7 0-8 0-9 1-10 1-11 1-12 1-13 1-14 1-15 1-16 1-17\n"
                           "edges = 0-1\n"), -1);
    assert_string_equal(err, "s.scn:9: edge 0-1: agent 0 would have more than 8 neighbours (the firmware's DAT_MAX_NEIGHBORS)");
}

/* A disconnected graph given as lists is named at the first list's line. */
static void test_disconnected_lists_line(void **state)
{
    (void)state;
    assert_int_equal(parse("algorithm = 1\nn = 4\np = 2\nalpha = 20\ngamma = 5\nbeta = 400\nar = 0, 0\n"
                           "neighbors.0 = 1\nneighbors.1 = 0\nneighbors.2 = 3\nneighbors.3 = 2\n# end\n"), -1);
    assert_string_equal(err, "s.scn:8: graph is not connected (Assumption 2.1): agent 2 cannot be reached from agent 0 "
                             "(2 of 4 agents reachable)");
}

/* The text ends at len, whatever follows it in memory: a CR as its last byte is a bare CR
 * (CR-only endings) even if the byte after the text is an LF; a NUL inside a line is refused. */
static void test_text_bounds_and_nul(void **state)
{
    (void)state;
    const char *t = "algorithm = 1\r\n";
    assert_int_equal(scenario_parse("s.scn", t, strlen(t) - 1, &scn, err, sizeof err), -1);
    assert_string_equal(err, "s.scn:1: line endings are CR only; use LF or CRLF");
    const char nul[] = "algorithm = 1\nn = 3\0x\n";
    assert_int_equal(scenario_parse("s.scn", nul, sizeof nul - 1, &scn, err, sizeof err), -1);
    assert_string_equal(err, "s.scn:2: NUL byte in line");
}

/* A comment runs from the first '#' to the end of the line, '#'s in it included. */
static void test_comment_from_first_hash(void **state)
{
    (void)state;
    assert_int_equal(parse(HEAD "ar = 0, 0 # a comment # with two hashes\n"), 0);
    assert_int_equal(parse(HEAD "ar = 0, 0\nx0 = 1, 2 #x0 = 3, 4 # 5\n"), 0);
    double x0[SCN_MAX_DIM], v0[SCN_MAX_DIM], r0[SCN_MAX_DIM], vr0[SCN_MAX_DIM], ups0[SCN_MAX_DIM];
    scenario_initial(&scn, 0, x0, v0, r0, vr0, ups0);
    assert_true(x0[0] == 1.0 && x0[1] == 2.0);
}

/* Only "neighbors." starts a list key: neighborsX is an unknown key (neighbors alone is the
 * list key without its id). */
static void test_neighbors_key_prefix(void **state)
{
    (void)state;
    assert_int_equal(parse(HEAD "ar = 0, 0\nneighborsX = 1\n"), -1);
    assert_string_equal(err, "s.scn:8: unknown key 'neighborsX'");
    assert_int_equal(parse(HEAD "ar = 0, 0\nneighbors = 1\n"), -1);
    assert_string_equal(err, "s.scn:8: neighbors: expected neighbors.<agent id> = <ids>");
}

/* edges may be given over several lines (all of them count); a disconnected graph is named at
 * the first edges line. */
static void test_edges_over_several_lines(void **state)
{
    (void)state;
    const char *head4 = "algorithm = 1\nn = 4\np = 2\nalpha = 20\ngamma = 5\nbeta = 400\nar = 0, 0\n";
    char text[512];
    snprintf(text, sizeof text, "%sedges = 0-1\nedges = 1-2\nedges = 2-3 3-0\n", head4);
    assert_int_equal(parse(text), 0);
    assert_int_equal(scn.num_edges, 4);
    assert_int_equal(scn.degree[0], 2);
    snprintf(text, sizeof text, "%sedges = 0-1\nedges = 2-3\n", head4);
    assert_int_equal(parse(text), -1);
    assert_string_equal(err, "s.scn:8: graph is not connected (Assumption 2.1): agent 2 cannot be reached from agent 0 "
                             "(2 of 4 agents reachable)");
}

/* The name key takes letters, digits, '-', '_' and '.' (the default name's rule). */
static void test_name_key_characters(void **state)
{
    (void)state;
    assert_int_equal(parse(HEAD "ar = 0, 0\nname = my.case-2_b\n"), 0);
    assert_string_equal(scn.name, "my.case-2_b");
    assert_int_equal(parse(HEAD "ar = 0, 0\nname = my/case\n"), -1);
    assert_string_equal(err, "s.scn:8: name: only letters, digits, '-', '_' and '.' are allowed");
}

/* Every gain and time that must be > 0 refuses 0 at its line, naming itself. */
static void test_every_positive_key_refuses_zero(void **state)
{
    (void)state;
    static const char *const keys[] = {"alpha", "beta", "gamma", "kappa", "dt", "duration",
                                       "error_window", "pos_tol", "vel_tol"};
    for (size_t q = 0; q < sizeof keys / sizeof keys[0]; ++q) {
        char text[256], want[128];
        snprintf(text, sizeof text, "algorithm = 2\nn = 3\np = 2\nar = 0, 0\n%s = 0\n", keys[q]);
        snprintf(want, sizeof want, "s.scn:5: %s must be > 0 (got 0)", keys[q]);
        assert_int_equal(parse(text), -1);
        assert_string_equal(err, want);
    }
}

/* Each required key, left out, is named at the last line. */
static void test_every_required_key(void **state)
{
    (void)state;
    static const char *const lines[] = {"algorithm = 1", "n = 3", "p = 2", "alpha = 20", "beta = 400",
                                        "gamma = 5", "ar = 0, 0"};
    for (size_t drop = 0; drop < sizeof lines / sizeof lines[0]; ++drop) {
        char text[256] = "", want[128], key[16];
        for (size_t q = 0; q < sizeof lines / sizeof lines[0]; ++q) {
            if (q != drop) {
                strcat(text, lines[q]);
                strcat(text, "\n");
            }
        }
        snprintf(key, sizeof key, "%.*s", (int)strcspn(lines[drop], " "), lines[drop]);
        snprintf(want, sizeof want, "s.scn:6: missing required key '%s'", key);
        assert_int_equal(parse(text), -1);
        assert_string_equal(err, want);
    }
    assert_int_equal(parse(""), -1);
    assert_string_equal(err, "s.scn:1: missing required key 'algorithm'");
}

/* The initial values are checked for every agent, the last one (i = n) too. */
static void test_initial_values_checked_for_the_last_agent(void **state)
{
    (void)state;
    assert_int_equal(parse(HEAD "ar = 0, 0\nx0 = 0, 1/(i-3)\n"), -1);
    assert_string_equal(err, "s.scn:8: x0: component 1 is not finite for agent 2 (i = 3)");
}

/* A blank CRLF line ("\r\n" alone) is blank, not a stray CR. */
static void test_blank_crlf_line(void **state)
{
    (void)state;
    assert_int_equal(parse("algorithm = 1\r\n\r\nn = 3\r\np = 2\r\nalpha = 20\r\ngamma = 5\r\nbeta = 400\r\nar = 0, 0\r\n"), 0);
    assert_int_equal(scenario_key_line(&scn, "n"), 3); /* the blank line counts */
}

/* The default name is the file's name without a final ".scn" only: a.b.txt stays a.b.txt. */
static void test_default_name_strips_only_scn(void **state)
{
    (void)state;
    const char *text = HEAD "ar = 0, 0\n";
    assert_int_equal(scenario_parse("dir/a.b.txt", text, strlen(text), &scn, err, sizeof err), 0);
    assert_string_equal(scn.name, "a.b.txt");
    assert_int_equal(scenario_parse("dir/a.b.scn", text, strlen(text), &scn, err, sizeof err), 0);
    assert_string_equal(scn.name, "a.b");
}

/* Numbers in expressions take a signed exponent: 2.5e-3 and 4E+2. */
static void test_expression_number_exponents(void **state)
{
    (void)state;
    assert_int_equal(parse(HEAD "ar = 2.5e-3, 4E+2 - 1e2\n"), 0);
    double ar[SCN_MAX_DIM];
    scenario_ar(&scn, 0, 0.0, ar);
    assert_true(ar[0] == 2.5e-3 && ar[1] == 300.0);
}

/* More than 1e8 steps is named with the number of steps, whole or not: 100000000.7 periods
 * (dt = 1 s) are "100000001 steps" (not "not a whole number"), 2e9 periods are written out
 * (%.0f below 1e15, not 2e+09). */
static void test_too_many_steps_message(void **state)
{
    (void)state;
    assert_int_equal(parse(HEAD "ar = 0, 0\ndt = 1\nduration = 100000000.7\n"), -1);
    assert_string_equal(err, "s.scn:9: duration / dt = 100000001 steps is more than 1e8");
    assert_int_equal(parse(HEAD "ar = 0, 0\ndt = 1e-9\nduration = 2\n"), -1);
    assert_string_equal(err, "s.scn:9: duration / dt = 2000000000 steps is more than 1e8");
}

/* An integer beyond long's range is a bad integer, not a (clamped) value out of range;
 * n takes 2..1000, both ends included. */
static void test_integer_keys_limits(void **state)
{
    (void)state;
    assert_int_equal(parse("algorithm = 1\nn = 99999999999999999999\n"), -1);
    assert_string_equal(err, "s.scn:2: n: bad integer '99999999999999999999'");
    assert_int_equal(parse("algorithm = 1\nn = 1000\np = 2\nalpha = 20\ngamma = 5\nbeta = 400\nar = 0, 0\n"), 0);
    assert_int_equal(scn.n, 1000);
    assert_int_equal(parse("algorithm = 1\nn = 1001\n"), -1);
    assert_string_equal(err, "s.scn:2: n: 1001 is out of range 2..1000");
}

/* A malformed entry of exactly 60 characters is quoted whole; one of 61 is cut at 60 with "...";
 * commas separate the ids of a neighbour list as blanks do. */
static void test_entry_quote_limit_and_list_commas(void **state)
{
    (void)state;
    char e60[61], text[512], want[512];
    snprintf(e60, sizeof e60, "0-1-%s", "22222222222222222222222222222222222222222222222222222222");
    snprintf(text, sizeof text, HEAD "ar = 0, 0\nedges = 0-1 %s\n", e60);
    snprintf(want, sizeof want, "s.scn:8: edges: expected 'a-b' (0-based agent ids), got '%s'", e60);
    assert_int_equal(parse(text), -1);
    assert_string_equal(err, want);
    snprintf(text, sizeof text, HEAD "ar = 0, 0\nedges = 0-1 %s2\n", e60);
    snprintf(want, sizeof want, "s.scn:8: edges: expected 'a-b' (0-based agent ids), got '%s...'", e60);
    assert_int_equal(parse(text), -1);
    assert_string_equal(err, want);
    assert_int_equal(parse(HEAD "ar = 0, 0\nneighbors.0 = 1,2\nneighbors.1 = 0,\nneighbors.2 = 0\n"), 0);
    assert_int_equal(scn.degree[0], 2);
}

/* The name key takes up to 127 characters. */
static void test_name_length_limit(void **state)
{
    (void)state;
    char name[130], text[512];
    memset(name, 'a', 127);
    name[127] = '\0';
    snprintf(text, sizeof text, HEAD "ar = 0, 0\nname = %s\n", name);
    assert_int_equal(parse(text), 0);
    assert_string_equal(scn.name, name);
    snprintf(text, sizeof text, HEAD "ar = 0, 0\nname = %sa\n", name);
    assert_int_equal(parse(text), -1);
    assert_string_equal(err, "s.scn:8: name: longer than 127 characters");
}

int main(void)
{
    const struct CMUnitTest tests[] = {
        cmocka_unit_test(test_finite_inputs_pass),
        cmocka_unit_test(test_ar_not_finite_later),
        cmocka_unit_test(test_integrated_overflow),
        cmocka_unit_test(test_same_values_as_the_plant),
        cmocka_unit_test(test_input_models),
        cmocka_unit_test(test_plant_against_closed_forms),
        cmocka_unit_test(test_measure_figures_by_hand),
        cmocka_unit_test(test_sensors_relative_positions),
        cmocka_unit_test(test_sensors_every_field),
        cmocka_unit_test(test_max_abs_u_first_step_and_agent),
        cmocka_unit_test(test_final_errors_before_the_window),
        cmocka_unit_test(test_bytes_shown_as_hex),
        cmocka_unit_test(test_line_endings),
        cmocka_unit_test(test_edge_list_blanks),
        cmocka_unit_test(test_list_errors_quote_the_entry),
        cmocka_unit_test(test_neighbor_key_ids),
        cmocka_unit_test(test_numbers_are_decimal),
        cmocka_unit_test(test_upsilon0_w0),
        cmocka_unit_test(test_defaults),
        cmocka_unit_test(test_named_graphs),
        cmocka_unit_test(test_degree_limit_is_exact),
        cmocka_unit_test(test_whole_number_of_periods),
        cmocka_unit_test(test_every_key_set_twice),
        cmocka_unit_test(test_i_and_n_in_every_expression),
        cmocka_unit_test(test_del_shown_as_hex),
        cmocka_unit_test(test_too_large_text_has_no_line),
        cmocka_unit_test(test_truth_every_range_is_exact),
        cmocka_unit_test(test_vector_split),
        cmocka_unit_test(test_edge_count_limit),
        cmocka_unit_test(test_edge_ids_in_range),
        cmocka_unit_test(test_neighbor_list_ids_in_range),
        cmocka_unit_test(test_graph_forms_conflict),
        cmocka_unit_test(test_neighbor_list_repeats_an_id),
        cmocka_unit_test(test_degree_limit_names_the_first_full_agent),
        cmocka_unit_test(test_disconnected_lists_line),
        cmocka_unit_test(test_text_bounds_and_nul),
        cmocka_unit_test(test_comment_from_first_hash),
        cmocka_unit_test(test_neighbors_key_prefix),
        cmocka_unit_test(test_edges_over_several_lines),
        cmocka_unit_test(test_name_key_characters),
        cmocka_unit_test(test_every_positive_key_refuses_zero),
        cmocka_unit_test(test_every_required_key),
        cmocka_unit_test(test_initial_values_checked_for_the_last_agent),
        cmocka_unit_test(test_blank_crlf_line),
        cmocka_unit_test(test_default_name_strips_only_scn),
        cmocka_unit_test(test_expression_number_exponents),
        cmocka_unit_test(test_too_many_steps_message),
        cmocka_unit_test(test_integer_keys_limits),
        cmocka_unit_test(test_entry_quote_limit_and_list_commas),
        cmocka_unit_test(test_name_length_limit),
    };
    return cmocka_run_group_tests(tests, NULL, NULL);
}
