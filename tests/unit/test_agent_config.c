/* test_agent_config.c - CMocka tests of sil/agent_config.c (the agents'
 * configurations from a scenario, checked before a run starts), built with
 * the core and the POSIX port in float (-DDAT_ARITH_FLOAT): there a
 * boundary_eps whose reciprocal overflows passes dat_port_config and reaches
 * dat_init, and an upsilon0 beyond FLT_MAX is refused, so each kind of
 * refusal has a case.  The messages are checked whole: the scenario line of
 * the key behind the refusal ("path: ..." without one where the value kept
 * its default), the agent's 0-based id and its 1-based i. */
#include <math.h>
#include <setjmp.h>
#include <stdarg.h>
#include <stddef.h>
#include <stdint.h>
#include <stdio.h>
#include <string.h>

#include <cmocka.h>

#include "agent_config.h"
#include "scenario.h"

#if !defined(DAT_ARITH_FLOAT)
#error "test_agent_config is a float build's test (see its head comment)"
#endif

static scenario_t scn;
static char err[SCN_ERR_LEN], msg[512];

/* lines 1..6 */
#define HEAD "algorithm = 1\nn = 4\np = 2\nalpha = 20\ngamma = 5\nbeta = 400\n"

static void parse(const char *rest)
{
    char text[1024];
    snprintf(text, sizeof text, "%s%s", HEAD, rest);
    if (scenario_parse("s.scn", text, strlen(text), &scn, err, sizeof err) != 0) {
        fail_msg("parse failed: %s", err);
    }
}

static int check_all(void)
{
    msg[0] = '\0';
    return sil_check_agent_configs(&scn, "s.scn", msg, sizeof msg);
}

static void test_valid_scenario_configures_every_agent(void **state)
{
    (void)state;
    parse("dt = 0.002\nboundary_eps = 0.5\nar = 0, 0\n");
    assert_int_equal(check_all(), 0);
    assert_string_equal(msg, "");
    dat_config_t cfg;
    static dat_agent_t core;
    assert_int_equal(sil_agent_config(&scn, "s.scn", 3, &cfg, &core, msg, sizeof msg), 0);
    assert_int_equal(cfg.algorithm, DAT_ALG1_VEL_FREE);
    assert_int_equal(cfg.dim, 2);
    assert_int_equal(cfg.num_neighbors, 2); /* ring */
    assert_true(dat_to_double(cfg.alpha) == 20.0 && dat_to_double(cfg.beta) == 400.0);
    assert_true(dat_to_double(cfg.gamma) == 5.0 && dat_to_double(cfg.kappa) == 0.0);
    assert_true(dat_to_double(cfg.boundary_eps) == 0.5);
    assert_true(dat_to_double(cfg.dt) == (double)0.002f);
}

/* a float boundary_eps > 0 whose 1/eps is beyond FLT_MAX: dat_init's refusal,
 * at boundary_eps's line.  Kills init_error_key's 'return "boundary_eps"'
 * -> 'return ""' (the message lost its line). */
static void test_dat_init_refusal_names_the_keys_line(void **state)
{
    (void)state;
    parse("ar = 0, 0\nboundary_eps = 1e-39\n");
    assert_int_equal(check_all(), -1);
    assert_string_equal(msg, "s.scn:8: agent 0 (i = 1): invalid configuration: boundary_eps must be finite and "
                             ">= 0, and 1/boundary_eps finite");
}

/* The same refusal for a value that kept its default (no line of the file is
 * behind it; set here by hand): "path: ...", not "path:0: ...".  Kills
 * 'line > 0' -> 'line >= 0'. */
static void test_refusal_without_a_line(void **state)
{
    (void)state;
    parse("ar = 0, 0\n");
    assert_int_equal(scenario_key_line(&scn, "boundary_eps"), 0);
    scn.boundary_eps = 1e-39;
    assert_int_equal(check_all(), -1);
    assert_string_equal(msg, "s.scn: agent 0 (i = 1): invalid configuration: boundary_eps must be finite and >= 0, "
                             "and 1/boundary_eps finite");
}

/* dt <= 0 reaches dat_init (dat_port_config checks the format of a dt > 0 only):
 * its message is at dt's line.  The parser refuses dt <= 0 in a file; set here
 * by hand.  Kills init_error_key's 'return "dt"' -> 'return ""'. */
static void test_dt_refusal_names_dts_line(void **state)
{
    (void)state;
    parse("dt = 0.001\nar = 0, 0\n");
    scn.dt = 0.0;
    assert_int_equal(check_all(), -1);
    assert_string_equal(msg, "s.scn:7: agent 0 (i = 1): invalid configuration: dt must be finite and > 0");
}

/* Only the last agent's upsilon0 (4e38 for i = 4) is beyond FLT_MAX: every
 * agent is checked, and the message names agent 3, i = 4.  Kills the loop's
 * 'i < scn->n' -> 'i < scn->n - 1' in sil_check_agent_configs. */
static void test_last_agent_is_checked_too(void **state)
{
    (void)state;
    parse("ar = 0, 0\nupsilon0 = i*1e38, 0\n");
    assert_int_equal(check_all(), -1);
    assert_string_equal(msg, "s.scn:8: agent 3 (i = 4): invalid configuration: upsilon0[0] = 4e+38 is beyond the "
                             "float build's range (|value| must be at most 3.4028234663852886e+38)");
    dat_config_t cfg;
    static dat_agent_t core;
    assert_int_equal(sil_agent_config(&scn, "s.scn", 2, &cfg, &core, msg, sizeof msg), 0);
    assert_true(dat_to_double(cfg.upsilon0[0]) == (double)3e38f);
}

int main(void)
{
    const struct CMUnitTest tests[] = {
        cmocka_unit_test(test_valid_scenario_configures_every_agent),
        cmocka_unit_test(test_dat_init_refusal_names_the_keys_line),
        cmocka_unit_test(test_refusal_without_a_line),
        cmocka_unit_test(test_dt_refusal_names_dts_line),
        cmocka_unit_test(test_last_agent_is_checked_too),
    };
    return cmocka_run_group_tests(tests, NULL, NULL);
}
