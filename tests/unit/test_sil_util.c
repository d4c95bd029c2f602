/* test_sil_util.c - CMocka tests of sil/sil_util.c's text handling: the
 * strict command-line numbers (sil_opt_double, sil_opt_long, sil_opt_int,
 * sil_opt_finite: their ranges, inclusive at both ends, and their messages),
 * the lists of --neighbors and --upsilon0 (sil_parse_list, sil_parse_ids),
 * the JSON of summary.json (sil_json_string, sil_json_double), the list of
 * missing agents in the plant's and dat-sil's messages (sil_name_missing) and
 * the options that may be given once (sil_opt_once), each against the exact
 * text it must produce. */
#include <getopt.h>
#include <limits.h>
#include <math.h>
#include <setjmp.h>
#include <stdarg.h>
#include <stddef.h>
#include <stdint.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <errno.h>
#include <sys/stat.h>
#include <unistd.h>

#include <cmocka.h>

#include "sil_util.h"
#include "unit_stderr.h"

/* ------------------------------------------------ numbers */

/* sil_opt_double: 0 and the value, or -1, *out untouched, and its message */
static int opt_double(const char *text, double lo, double hi, double *out, const char **msg)
{
    unit_capture_start();
    const int r = sil_opt_double("prog", "--x", text, lo, hi, out);
    *msg = unit_capture_end();
    return r;
}

static void test_opt_double_range_is_inclusive(void **state)
{
    (void)state;
    const char *msg;
    double v = -7.0;
    assert_int_equal(opt_double("0.001", 1e-3, 1e6, &v, &msg), 0);
    assert_true(v == 1e-3);
    assert_string_equal(msg, "");
    assert_int_equal(opt_double("1e6", 1e-3, 1e6, &v, &msg), 0);
    assert_true(v == 1e6);
    assert_int_equal(opt_double("1000000", 1e-3, 1e6, &v, &msg), 0);
    assert_true(v == 1e6);
    assert_int_equal(opt_double("-2.5", -2.5, -2.5, &v, &msg), 0);
    assert_true(v == -2.5);
}

static void test_opt_double_refusals_say_the_range(void **state)
{
    (void)state;
    const char *msg;
    static const char *const bad[] = {"0.0009", "1000000.1", "", "1x", "0x10", "inf", "nan", " 5", "1e999", "-"};
    for (size_t k = 0; k < sizeof bad / sizeof bad[0]; ++k) {
        double v = -7.0;
        assert_int_equal(opt_double(bad[k], 1e-3, 1e6, &v, &msg), -1);
        assert_true(v == -7.0); /* untouched */
        char want[128];
        snprintf(want, sizeof want, "prog: --x '%s': expected a number in 0.001..1e+06\n", bad[k]);
        assert_string_equal(msg, want);
    }
}

/* A number below the smallest normal double (strtod's ERANGE underflow) is refused
 * as the scenario files refuse it, with their words; it was "expected a number in
 * 0..1e+06" for a value within the range, "expected a finite number" for a finite
 * one. The smallest normal double itself is taken. */
static void test_options_refuse_underflow_in_the_scenario_files_words(void **state)
{
    (void)state;
    const char *msg;
    double v = -7.0;
    assert_int_equal(opt_double("1e-310", 0.0, 1e6, &v, &msg), -1);
    assert_string_equal(msg, "prog: --x '1e-310': below the smallest normal double, 2.2250738585072014e-308\n");
    assert_true(v == -7.0);
    assert_int_equal(opt_double("2.2250738585072014e-308", 0.0, 1e6, &v, &msg), 0);
    assert_true(v == 2.2250738585072014e-308);
    static const char *const tiny[] = {"1e-400", "-1e-310"};
    for (size_t k = 0; k < sizeof tiny / sizeof tiny[0]; ++k) {
        unit_capture_start();
        const int r = sil_opt_finite("prog", "--eps", tiny[k], &v);
        char want[128];
        snprintf(want, sizeof want, "prog: --eps '%s': below the smallest normal double, 2.2250738585072014e-308\n",
                 tiny[k]);
        assert_string_equal(unit_capture_end(), want);
        assert_int_equal(r, -1);
    }
    assert_true(v == 2.2250738585072014e-308);
}

static int opt_long(const char *text, long lo, long hi, long *out, const char **msg)
{
    unit_capture_start();
    const int r = sil_opt_long("prog", "--k", text, lo, hi, out);
    *msg = unit_capture_end();
    return r;
}

static void test_opt_long_range_is_inclusive(void **state)
{
    (void)state;
    const char *msg;
    long v = -7;
    assert_int_equal(opt_long("0", 0, 65535, &v, &msg), 0);
    assert_int_equal(v, 0);
    assert_int_equal(opt_long("65535", 0, 65535, &v, &msg), 0);
    assert_int_equal(v, 65535);
    assert_string_equal(msg, "");
    assert_int_equal(opt_long("9223372036854775807", 0, LONG_MAX, &v, &msg), 0);
    assert_true(v == LONG_MAX);
    assert_int_equal(opt_long("-3", -3, -1, &v, &msg), 0);
    assert_int_equal(v, -3);
}

static void test_opt_long_refusals_say_the_range(void **state)
{
    (void)state;
    const char *msg;
    long v = -7;
    assert_int_equal(opt_long("65536", 0, 65535, &v, &msg), -1);
    assert_string_equal(msg, "prog: --k '65536': expected an integer in 0..65535\n");
    assert_int_equal(opt_long("1023", 1024, 65535, &v, &msg), -1);
    assert_string_equal(msg, "prog: --k '1023': expected an integer in 1024..65535\n");
    /* the empty text is no 0, even where 0 is in range */
    assert_int_equal(opt_long("", 0, 65535, &v, &msg), -1);
    assert_string_equal(msg, "prog: --k '': expected an integer in 0..65535\n");
    /* beyond long: strtol's ERANGE, not LONG_MAX */
    assert_int_equal(opt_long("9223372036854775808", 0, LONG_MAX, &v, &msg), -1);
    assert_string_equal(msg, "prog: --k '9223372036854775808': expected an integer in 0..9223372036854775807\n");
    assert_int_equal(opt_long("-9223372036854775809", LONG_MIN, 0, &v, &msg), -1);
    static const char *const bad[] = {"+1", " 1", "1.5", "1e3", "0x10", "12ab", "-", "--1"};
    for (size_t k = 0; k < sizeof bad / sizeof bad[0]; ++k) {
        assert_int_equal(opt_long(bad[k], -100000, 100000, &v, &msg), -1);
    }
    assert_int_equal(v, -7); /* untouched by any of them */
}

static void test_opt_int_stores_the_value(void **state)
{
    (void)state;
    int v = -7;
    assert_int_equal(sil_opt_int("prog", "--id", "65535", 0, 65535, &v), 0);
    assert_int_equal(v, 65535);
    assert_int_equal(sil_opt_int("prog", "--run", "2147483647", 0, INT_MAX, &v), 0);
    assert_int_equal(v, INT_MAX);
    unit_capture_start();
    const int r = sil_opt_int("prog", "--id", "65536", 0, 65535, &v);
    assert_string_equal(unit_capture_end(), "prog: --id '65536': expected an integer in 0..65535\n");
    assert_int_equal(r, -1);
    assert_int_equal(v, INT_MAX);
}

static void test_opt_finite(void **state)
{
    (void)state;
    double v = -7.0;
    assert_int_equal(sil_opt_finite("prog", "--dt", "-1.5e-3", &v), 0);
    assert_true(v == -1.5e-3);
    assert_int_equal(sil_opt_finite("prog", "--dt", "1.7976931348623157e308", &v), 0);
    assert_true(v == 1.7976931348623157e308);
    static const char *const bad[] = {"inf", "-inf", "nan", "1e309", "-1e309", "0x1p3", "1ms", ""};
    for (size_t k = 0; k < sizeof bad / sizeof bad[0]; ++k) {
        unit_capture_start();
        const int r = sil_opt_finite("prog", "--dt", bad[k], &v);
        char want[128];
        snprintf(want, sizeof want, "prog: --dt '%s': expected a finite number\n", bad[k]);
        assert_string_equal(unit_capture_end(), want);
        assert_int_equal(r, -1);
    }
    assert_true(v == 1.7976931348623157e308);
}

/* ------------------------------------------------ lists */

static void test_parse_list_counts_and_bounds(void **state)
{
    (void)state;
    double out[4] = {9, 9, 9, 9};
    assert_int_equal(sil_parse_list("1.5,-2,3e1", out, 3), 3);
    assert_true(out[0] == 1.5 && out[1] == -2.0 && out[2] == 30.0);
    assert_true(out[3] == 9.0);
    /* one more than max: refused, nothing written past out[max - 1] */
    out[3] = 9.0;
    assert_int_equal(sil_parse_list("1,2,3,4", out, 3), -1);
    assert_true(out[3] == 9.0);
    assert_int_equal(sil_parse_list("7", out, 1), 1);
    assert_true(out[0] == 7.0);
    assert_int_equal(sil_parse_list("7,8", out, 1), -1);
    assert_int_equal(sil_parse_list("0,0,0", out, 3), 3);
}

static void test_parse_list_refuses_what_is_not_decimal(void **state)
{
    (void)state;
    double out[8];
    /* strtod would read these (hexadecimal, inf, blanks, a number that goes on); an empty
     * entry, also the last one ("1,", which was taken for the end of the list) */
    static const char *const bad[] = {"0x10", "1,0x1", "inf", "nan,1", " 1", "1, 2", "1,,2", ",1",
                                      "1 2", "1-2", "1+2", "1.5.5", "1e", "1,2e", "1x", ".", "1,", "1,2,",
                                      ","};
    for (size_t k = 0; k < sizeof bad / sizeof bad[0]; ++k) {
        if (sil_parse_list(bad[k], out, 8) != -1) {
            fail_msg("sil_parse_list(\"%s\") was not refused", bad[k]);
        }
    }
}

static void test_parse_ids(void **state)
{
    (void)state;
    double out[4];
    assert_int_equal(sil_parse_ids("0,65535", out, 4), 2);
    assert_true(out[0] == 0.0 && out[1] == 65535.0);
    assert_int_equal(sil_parse_ids("65536", out, 4), -1);
    assert_int_equal(sil_parse_ids("4294967297", out, 4), -1);
    /* sil_parse_list takes these; an id is digits only */
    assert_int_equal(sil_parse_ids("+1", out, 4), -1);
    assert_int_equal(sil_parse_ids("1.0", out, 4), -1);
    assert_int_equal(sil_parse_ids("-1", out, 4), -1);
    assert_int_equal(sil_parse_ids("1e1", out, 4), -1);
    assert_int_equal(sil_parse_ids("1,2,3,4,5", out, 4), -1);
    assert_int_equal(sil_parse_ids("0,2,", out, 4), -1); /* an empty last id */
}

/* ------------------------------------------------ JSON */

static const char *json(void (*write)(FILE *, const void *), const void *arg)
{
    static char buf[256];
    FILE *f = tmpfile();
    assert_non_null(f);
    write(f, arg);
    rewind(f);
    const size_t n = fread(buf, 1, sizeof buf - 1, f);
    buf[n] = '\0';
    fclose(f);
    return buf;
}

static void write_string(FILE *f, const void *s) { sil_json_string(f, s); }
static void write_double(FILE *f, const void *v) { sil_json_double(f, *(const double *)v); }

static void test_json_string_escapes(void **state)
{
    (void)state;
    assert_string_equal(json(write_string, "a b~"), "\"a b~\"");
    assert_string_equal(json(write_string, "q\"b\\s/"), "\"q\\\"b\\\\s/\"");
    assert_string_equal(json(write_string, "\x01\t\n\x1f\x7f"), "\"\\u0001\\u0009\\u000a\\u001f\x7f\"");
    assert_string_equal(json(write_string, "\xc3\xa9"), "\"\xc3\xa9\""); /* UTF-8 as it is */
    assert_string_equal(json(write_string, ""), "\"\"");
}

static void test_json_double_round_trips_and_nonfinite_is_null(void **state)
{
    (void)state;
    const double v[] = {0.1, 1.0 / 3.0, -2.5, 0.0, 1e300, 4.9e-324};
    const char *want[] = {"0.10000000000000001", "0.33333333333333331", "-2.5", "0", "1.0000000000000001e+300",
                          "4.9406564584124654e-324"};
    for (size_t k = 0; k < sizeof v / sizeof v[0]; ++k) {
        const char *got = json(write_double, &v[k]);
        assert_string_equal(got, want[k]);
        assert_true(strtod(got, NULL) == v[k]);
    }
    const double nonfinite[] = {INFINITY, -INFINITY, NAN, -NAN};
    for (size_t k = 0; k < sizeof nonfinite / sizeof nonfinite[0]; ++k) {
        assert_string_equal(json(write_double, &nonfinite[k]), "null");
    }
}

/* ------------------------------------------------ sil_name_missing */

static void test_name_missing_lists_the_absent(void **state)
{
    (void)state;
    char buf[256];
    int have[40];
    memset(have, 0, sizeof have);
    have[1] = 1;
    sil_name_missing(buf, sizeof buf, have, 3);
    assert_string_equal(buf, "0, 2");
    have[0] = have[2] = 1;
    sil_name_missing(buf, sizeof buf, have, 3);
    assert_string_equal(buf, "");
    memset(have, 0, sizeof have);
    have[0] = 1;
    sil_name_missing(buf, sizeof buf, have, 2);
    assert_string_equal(buf, "1");
    /* at most 20 of them, then ", ..." */
    memset(have, 0, sizeof have);
    sil_name_missing(buf, sizeof buf, have, 40);
    assert_string_equal(buf, "0, 1, 2, 3, 4, 5, 6, 7, 8, 9, 10, 11, 12, 13, 14, 15, 16, 17, 18, 19, ...");
    /* exactly 20: all of them, no ", ..." for more that are not there */
    sil_name_missing(buf, sizeof buf, have, 20);
    assert_string_equal(buf, "0, 1, 2, 3, 4, 5, 6, 7, 8, 9, 10, 11, 12, 13, 14, 15, 16, 17, 18, 19");
    have[39] = 1;
    sil_name_missing(buf, sizeof buf, have, 40); /* 21 and more */
    assert_string_equal(buf, "0, 1, 2, 3, 4, 5, 6, 7, 8, 9, 10, 11, 12, 13, 14, 15, 16, 17, 18, 19, ...");
    memset(have, 1, sizeof have);
    have[3] = have[25] = 0;
    sil_name_missing(buf, sizeof buf, have, 40);
    assert_string_equal(buf, "3, 25");
    memset(have, 0, sizeof have);
    sil_name_missing(buf, sizeof buf, have, 19);
    assert_string_equal(buf, "0, 1, 2, 3, 4, 5, 6, 7, 8, 9, 10, 11, 12, 13, 14, 15, 16, 17, 18");
}

static void test_name_missing_stays_in_its_buffer(void **state)
{
    (void)state;
    char big[64];
    int have[30];
    memset(have, 0, sizeof have);
    memset(big, 'x', sizeof big);
    sil_name_missing(big, 24, have, 30); /* stops while an entry still fits */
    assert_string_equal(big, "0, 1, 2, 3");
    for (size_t k = 24; k < sizeof big; ++k) {
        assert_int_equal(big[k], 'x');
    }
}

/* ------------------------------------------------ sil_opt_once */

static void test_opt_once(void **state)
{
    (void)state;
    static const struct option opts[] = {
        {"kill-agent", required_argument, 0, 'k'}, {"faults", required_argument, 0, 'f'},
        {"verbose", no_argument, 0, 'v'}, {"bin-dir", required_argument, 0, 'b'}, {0, 0, 0, 0},
    };
    unsigned char seen[256];
    memset(seen, 0, sizeof seen);
    unit_capture_start();
    assert_int_equal(sil_opt_once("dat-sil", opts, "kfv", 'k', seen), 0);
    assert_int_equal(sil_opt_once("dat-sil", opts, "kfv", 'f', seen), 0);
    assert_int_equal(sil_opt_once("dat-sil", opts, "kfv", 'b', seen), 0); /* not in once: the last counts */
    assert_int_equal(sil_opt_once("dat-sil", opts, "kfv", 'b', seen), 0);
    assert_int_equal(sil_opt_once("dat-sil", opts, "kfv", 'v', seen), 0); /* a flag: twice is once */
    assert_int_equal(sil_opt_once("dat-sil", opts, "kfv", 'v', seen), 0);
    assert_int_equal(sil_opt_once("dat-sil", opts, "kfv", '?', seen), 0);
    assert_string_equal(unit_capture_end(), "");
    unit_capture_start();
    assert_int_equal(sil_opt_once("dat-sil", opts, "kfv", 'f', seen), -1);
    assert_string_equal(unit_capture_end(), "dat-sil: --faults given twice; give it once\n");
    unit_capture_start();
    assert_int_equal(sil_opt_once("dat-sil", opts, "kfv", 'k', seen), -1);
    assert_string_equal(unit_capture_end(), "dat-sil: --kill-agent given twice; give it once\n");
}

/* ------------------------------------------------ sil_mkdirs, sil_proc_state */

static char tmpdir[256];

static void make_tmpdir(void)
{
    snprintf(tmpdir, sizeof tmpdir, "%s/sil-util-XXXXXX", getenv("TMPDIR") ? getenv("TMPDIR") : "/tmp");
    assert_non_null(mkdtemp(tmpdir));
}

static void test_mkdirs_makes_the_path_and_refuses_a_file(void **state)
{
    (void)state;
    make_tmpdir();
    char path[512], file[512];
    snprintf(path, sizeof path, "%s/a/b/c", tmpdir);
    assert_int_equal(sil_mkdirs(path), 0);
    struct stat st;
    assert_int_equal(stat(path, &st), 0);
    assert_true(S_ISDIR(st.st_mode));
    assert_int_equal(sil_mkdirs(path), 0); /* there already: fine */
    /* an existing file is no directory: ENOTDIR, also as a parent */
    snprintf(file, sizeof file, "%s/f", tmpdir);
    FILE *f = fopen(file, "w");
    assert_non_null(f);
    fclose(f);
    errno = 0;
    assert_int_equal(sil_mkdirs(file), -1);
    assert_int_equal(errno, ENOTDIR);
    snprintf(path, sizeof path, "%s/f/sub", tmpdir);
    assert_int_equal(sil_mkdirs(path), -1);
    assert_int_equal(errno, ENOTDIR);
    /* a refused run's directories go again (deepest first), the existing ones stay */
    snprintf(path, sizeof path, "%s/x/y", tmpdir);
    assert_int_equal(sil_mkdirs(path), 0);
    sil_undo_mkdirs();
    assert_int_equal(stat(path, &st), -1);
    snprintf(path, sizeof path, "%s/x", tmpdir);
    assert_int_equal(stat(path, &st), -1);
    assert_int_equal(stat(tmpdir, &st), 0);
    unlink(file);
    snprintf(path, sizeof path, "rm -rf '%s'", tmpdir);
    assert_int_equal(system(path), 0);
}

/* a path of 1024 characters or more does not fit sil_mkdirs' 1024-byte buffer:
 * ENAMETOOLONG before anything is made (the -san build sees a copy past it) */
static void test_mkdirs_path_too_long(void **state)
{
    (void)state;
    make_tmpdir();
    static char path[1100];
    for (size_t n = 1024; n <= 1025; ++n) {
        const int k = snprintf(path, sizeof path, "%s/", tmpdir);
        memset(path + k, 'a', n - (size_t)k);
        path[n] = '\0';
        errno = 0;
        assert_int_equal(sil_mkdirs(path), -1);
        assert_int_equal(errno, ENAMETOOLONG);
    }
    errno = 0;
    assert_int_equal(sil_mkdirs(""), -1);
    assert_int_equal(errno, ENAMETOOLONG);
    assert_int_equal(rmdir(tmpdir), 0); /* nothing was made in it */
}

static void test_proc_state(void **state)
{
    (void)state;
    assert_int_equal(sil_proc_state(getpid()), 'R'); /* this process, reading its own stat */
    assert_int_equal(sil_proc_state(-5), '?');
    assert_int_equal(sil_proc_state(0x3fffffff), '?'); /* beyond pid_max */
}

int main(void)
{
    const struct CMUnitTest tests[] = {
        cmocka_unit_test(test_opt_double_range_is_inclusive),
        cmocka_unit_test(test_opt_double_refusals_say_the_range),
        cmocka_unit_test(test_options_refuse_underflow_in_the_scenario_files_words),
        cmocka_unit_test(test_opt_long_range_is_inclusive),
        cmocka_unit_test(test_opt_long_refusals_say_the_range),
        cmocka_unit_test(test_opt_int_stores_the_value),
        cmocka_unit_test(test_opt_finite),
        cmocka_unit_test(test_parse_list_counts_and_bounds),
        cmocka_unit_test(test_parse_list_refuses_what_is_not_decimal),
        cmocka_unit_test(test_parse_ids),
        cmocka_unit_test(test_json_string_escapes),
        cmocka_unit_test(test_json_double_round_trips_and_nonfinite_is_null),
        cmocka_unit_test(test_name_missing_lists_the_absent),
        cmocka_unit_test(test_name_missing_stays_in_its_buffer),
        cmocka_unit_test(test_opt_once),
        cmocka_unit_test(test_mkdirs_makes_the_path_and_refuses_a_file),
        cmocka_unit_test(test_mkdirs_path_too_long),
        cmocka_unit_test(test_proc_state),
    };
    return cmocka_run_group_tests(tests, NULL, NULL);
}
