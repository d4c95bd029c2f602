/* test_summary.c - CMocka tests of sil/summary.c, the part of summary.json
 * that dat-plant and dat-batch share (sil_summary_common) and the warning of
 * fixed-point saturations (sil_warn_saturations): a plant_t set by hand to
 * the edge cases of each field (a step 0 that counts, a maximum equal to its
 * tolerance, a CPU time of 0, a command maximum of 0), and the fields' exact
 * text, null where a figure was never measured. */
#include <math.h>
#include <setjmp.h>
#include <stdarg.h>
#include <stddef.h>
#include <stdint.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <unistd.h>

#include <cmocka.h>

#include "plant.h"
#include "scenario.h"
#include "summary.h"
#include "unit_stderr.h"

static scenario_t scn;
static plant_t pl;
static plant_agent_t agents[SCN_MAX_AGENTS];
static int sat[SCN_MAX_AGENTS];
static char text[8192];

/* 3 agents, 2000 steps of 1 ms, the final window 0.5 s: window_first 1500 */
static void setup_run(int n)
{
    char src[512], err[SCN_ERR_LEN];
    snprintf(src, sizeof src,
             "name = edge\nalgorithm = 1\nn = %d\np = 2\nalpha = 20\ngamma = 5\nbeta = 400\nduration = 2\n"
             "error_window = 0.5\npos_tol = 0.01\nvel_tol = 0.1\nar = 0, 0\n",
             n);
    if (scenario_parse("e.scn", src, strlen(src), &scn, err, sizeof err) != 0) {
        fail_msg("parse: %s", err);
    }
    plant_init(&pl, &scn, agents);
    assert_int_equal(pl.window_first, 1500);
    memset(sat, 0, sizeof sat);
}

/* a completed run, every figure measured */
static void completed(void)
{
    setup_run(3);
    pl.step = 2000;
    pl.errs_step = pl.measured_step = 2000;
    pl.max_pos_err = 0.005;
    pl.max_vel_err = 0.05;
    pl.final_pos_err = 0.001;
    pl.final_vel_err = 0.002;
    pl.max_sum_drift = 1e-12;
    pl.max_abs_u = 3.5;
    pl.max_abs_u_step = 7;
    pl.max_abs_u_agent = 2;
    pl.max_abs_u_window = 0.25;
}

static const char *summary(const char *status, double wall, double cpu_s)
{
    FILE *f = tmpfile();
    assert_non_null(f);
    sil_summary_common(f, &scn, &pl, 12, status, "lockstep", "double", wall, cpu_s, sat);
    rewind(f);
    const size_t n = fread(text, 1, sizeof text - 1, f);
    text[n] = '\0';
    fclose(f);
    return text;
}

/* the value of "key" in text, up to the next ",\n" (or the end) */
static const char *field(const char *key)
{
    static char v[512];
    char pat[64];
    snprintf(pat, sizeof pat, "\n  \"%s\": ", key);
    const char *p = strstr(text, pat);
    if (p == NULL) {
        return NULL;
    }
    p += strlen(pat);
    const char *e = strstr(p, ",\n");
    const size_t len = e ? (size_t)(e - p) : strlen(p);
    snprintf(v, sizeof v, "%.*s", (int)len, p);
    return v;
}

static void test_completed_run(void **state)
{
    (void)state;
    completed();
    sat[0] = 1;
    sat[2] = 40;
    summary("ok", 4.0, 2.0);
    static const char head[] = "{\n  \"scenario\": \"edge\",\n  \"scenario_file\": \"e.scn\",\n  \"run\": 12,\n";
    assert_memory_equal(text, head, sizeof head - 1);
    static const char tail[] = ",\n  \"saturations_per_agent\": [1, 0, 40]"; /* the array closed, nothing after it */
    assert_true(strlen(text) > sizeof tail);
    assert_string_equal(text + strlen(text) - (sizeof tail - 1), tail);
    assert_string_equal(field("status"), "\"ok\"");
    assert_string_equal(field("steps"), "2000");
    assert_string_equal(field("steps_done"), "2000");
    assert_string_equal(field("wall_s"), "4");
    assert_string_equal(field("rtf"), "0.5");
    assert_string_equal(field("us_per_step"), "2000");
    assert_string_equal(field("cpu_s"), "2");
    assert_string_equal(field("rtf_cpu"), "1");
    assert_string_equal(field("error_window_s"), "0.5");
    assert_string_equal(field("max_pos_err"), "0.0050000000000000001");
    assert_string_equal(field("max_vel_err"), "0.050000000000000003");
    assert_string_equal(field("error_window_done_s"), "0.5");
    assert_string_equal(field("final_pos_err"), "0.001");
    assert_string_equal(field("final_vel_err"), "0.002");
    assert_string_equal(field("max_sum_drift"), "9.9999999999999998e-13");
    assert_string_equal(field("max_abs_u"), "3.5");
    assert_string_equal(field("max_abs_u_step"), "7");
    assert_string_equal(field("max_abs_u_agent"), "2");
    assert_string_equal(field("max_abs_u_window"), "0.25");
    assert_string_equal(field("dat_achieved"), "true");
    assert_string_equal(field("saturations"), "41");
    assert_string_equal(field("saturations_per_agent"), "[1, 0, 40]");
}

/* the criterion is <= at both tolerances, and needs status ok and finite states */
static void test_achieved_at_the_tolerances_and_only_if_ok(void **state)
{
    (void)state;
    completed();
    pl.max_pos_err = scn.pos_tol;
    pl.max_vel_err = scn.vel_tol;
    summary("ok", 1.0, -1.0);
    assert_string_equal(field("dat_achieved"), "true");
    summary("aborted", 1.0, -1.0);
    assert_string_equal(field("dat_achieved"), "false");
    summary("oka", 1.0, -1.0);
    assert_string_equal(field("dat_achieved"), "false");
    pl.nonfinite = 1;
    summary("ok", 1.0, -1.0);
    assert_string_equal(field("dat_achieved"), "false");
    pl.nonfinite = 0;
    pl.max_pos_err = nextafter(scn.pos_tol, 1.0);
    summary("ok", 1.0, -1.0);
    assert_string_equal(field("dat_achieved"), "false");
    pl.max_pos_err = scn.pos_tol;
    pl.max_vel_err = nextafter(scn.vel_tol, 1.0);
    summary("ok", 1.0, -1.0);
    assert_string_equal(field("dat_achieved"), "false");
}

/* a negative cpu_s leaves cpu_s and rtf_cpu out; 0 is a CPU time like any other */
static void test_cpu_time_zero_is_written(void **state)
{
    (void)state;
    completed();
    summary("ok", 1.0, -1.0);
    assert_null(field("cpu_s"));
    assert_null(field("rtf_cpu"));
    summary("ok", 0.0, 0.0);
    assert_string_equal(field("cpu_s"), "0");
    assert_string_equal(field("rtf_cpu"), "0");
    assert_string_equal(field("wall_s"), "0");
    assert_string_equal(field("rtf"), "0");
}

/* a run stopped at the first step of its window, measured there: its maxima
 * are over that one step (0 s of the window), not null */
static void test_stopped_at_the_windows_first_step(void **state)
{
    (void)state;
    completed();
    pl.step = pl.errs_step = pl.measured_step = 1500;
    summary("aborted", 1.0, -1.0);
    assert_string_equal(field("max_pos_err"), "0.0050000000000000001");
    assert_string_equal(field("max_vel_err"), "0.050000000000000003");
    assert_string_equal(field("error_window_done_s"), "0");
    /* one step later: 1 ms of it */
    pl.step = pl.errs_step = pl.measured_step = 1501;
    summary("aborted", 1.0, -1.0);
    assert_string_equal(field("error_window_done_s"), "0.001");
    /* one step before it: no error over the window */
    pl.step = pl.errs_step = pl.measured_step = 1499;
    summary("aborted", 1.0, -1.0);
    assert_string_equal(field("max_pos_err"), "null");
    assert_string_equal(field("max_vel_err"), "null");
    assert_string_equal(field("error_window_done_s"), "null");
    assert_string_equal(field("final_pos_err"), "0.001");
    assert_string_equal(field("max_abs_u_window"), "0.25");
}

/* a run that stopped after measuring step 0 only: its final errors and sum
 * drift are step 0's, its command maximum (at step 0) is one */
static void test_step_0_counts(void **state)
{
    (void)state;
    completed();
    pl.step = pl.errs_step = pl.measured_step = 0;
    pl.max_abs_u_step = 0;
    pl.max_abs_u_agent = 0;
    pl.max_abs_u_window = -1.0;
    summary("aborted", 1.0, -1.0);
    assert_string_equal(field("final_pos_err"), "0.001");
    assert_string_equal(field("final_vel_err"), "0.002");
    assert_string_equal(field("max_sum_drift"), "9.9999999999999998e-13");
    assert_string_equal(field("max_abs_u"), "3.5");
    assert_string_equal(field("max_abs_u_step"), "0");
    assert_string_equal(field("max_abs_u_agent"), "0");
    assert_string_equal(field("max_abs_u_window"), "null");
    assert_string_equal(field("us_per_step"), "0");
}

/* nothing measured, nothing applied: null, not 0 */
static void test_never_measured_is_null(void **state)
{
    (void)state;
    setup_run(3);
    summary("aborted", 1.0, -1.0);
    static const char *const keys[] = {"max_pos_err", "max_vel_err", "error_window_done_s", "final_pos_err",
                                       "final_vel_err", "max_sum_drift", "max_abs_u", "max_abs_u_step",
                                       "max_abs_u_agent", "max_abs_u_window"};
    for (size_t k = 0; k < sizeof keys / sizeof keys[0]; ++k) {
        const char *v = field(keys[k]);
        assert_non_null(v);
        if (strcmp(v, "null") != 0) {
            fail_msg("%s: %s, not null", keys[k], v);
        }
    }
    assert_string_equal(field("saturations_per_agent"), "[0, 0, 0]");
}

/* commands of 0 over the window (a run at rest) are a maximum of 0, not null */
static void test_window_commands_of_0(void **state)
{
    (void)state;
    completed();
    pl.max_abs_u_window = 0.0;
    summary("ok", 1.0, -1.0);
    assert_string_equal(field("max_abs_u_window"), "0");
}

/* ------------------------------------------------ sil_warn_saturations */

static const char *warn(const char *who)
{
    unit_capture_start();
    sil_warn_saturations(who, &scn, sat);
    return unit_capture_end();
}

#define WARN_TAIL "): values were clamped, so these figures are not the unclamped algorithm's ("
#define ALG1_NOTE "a clamped u breaks Algorithm 1's sum property for the rest of the run; "

static void test_no_saturations_no_warning(void **state)
{
    (void)state;
    setup_run(3);
    assert_string_equal(warn("plant"), "");
}

static void test_warning_names_up_to_5_agents(void **state)
{
    (void)state;
    setup_run(7);
    sat[1] = 3;
    assert_string_equal(warn("plant"), "plant: warning: 3 fixed-point saturations (agent 1: 3" WARN_TAIL ALG1_NOTE
                                       "docs/fixed-point.md, Saturation)\n");
    sat[0] = 1, sat[2] = 2, sat[4] = 4, sat[6] = 6;
    assert_string_equal(warn("dat-batch"), "dat-batch: warning: 16 fixed-point saturations (agent 0: 1, agent 1: 3, "
                                           "agent 2: 2, agent 4: 4, agent 6: 6" WARN_TAIL ALG1_NOTE
                                           "docs/fixed-point.md, Saturation)\n");
    sat[5] = 5;
    assert_string_equal(warn("plant"), "plant: warning: 21 fixed-point saturations (agent 0: 1, agent 1: 3, "
                                       "agent 2: 2, agent 4: 4, agent 5: 5, ..." WARN_TAIL ALG1_NOTE
                                       "docs/fixed-point.md, Saturation)\n");
    /* Algorithm 2: no sum property to name */
    scn.algorithm = 2;
    memset(sat, 0, sizeof sat);
    sat[3] = 5;
    assert_string_equal(warn("plant"), "plant: warning: 5 fixed-point saturations (agent 3: 5" WARN_TAIL
                                       "docs/fixed-point.md, Saturation)\n");
}

int main(void)
{
    const struct CMUnitTest tests[] = {
        cmocka_unit_test(test_completed_run),
        cmocka_unit_test(test_achieved_at_the_tolerances_and_only_if_ok),
        cmocka_unit_test(test_cpu_time_zero_is_written),
        cmocka_unit_test(test_stopped_at_the_windows_first_step),
        cmocka_unit_test(test_step_0_counts),
        cmocka_unit_test(test_never_measured_is_null),
        cmocka_unit_test(test_window_commands_of_0),
        cmocka_unit_test(test_no_saturations_no_warning),
        cmocka_unit_test(test_warning_names_up_to_5_agents),
    };
    return cmocka_run_group_tests(tests, NULL, NULL);
}
