/* test_transport_stats.c - CMocka tests of sil/transport.c's real-time
 * statistics that dat-agent reports in RTSTATS (docs/transport.md):
 *   - dtp_jitter_t: the p50/p99/max of the period jitter over a whole run in
 *     fixed memory, against the sorted samples (dat-agent used such a
 *     buffer before, over its first 65536 periods only), both by the
 *     nearest-rank rule: within half a bin (0.05 us) below the top bin, the
 *     maximum exact, a sample past 6553.6 us and one after 10^6 samples
 *     counted; p50 <= p99 <= max with 1, 2 and 3 samples;
 *   - dtp_count_missed: timerfd expirations beyond the first are missed
 *     periods, in their stretch bin. */
#include <setjmp.h>
#include <stdarg.h>
#include <stddef.h>
#include <math.h>
#include <stdint.h>
#include <stdlib.h>
#include <string.h>

#include <cmocka.h>

#include "transport.h"

static dtp_jitter_t g_j; /* 256 KB: not on the stack */

static int cmp_double(const void *x, const void *y)
{
    double a = *(const double *)x, b = *(const double *)y;
    return (a > b) - (a < b);
}

/* p50, p99, max by the nearest-rank rule (ceil(q n) - 1) from the sorted samples s[0..n) */
static void sorted_figures(double *s, size_t n, double out[3])
{
    qsort(s, n, sizeof *s, cmp_double);
    out[0] = s[(size_t)ceil(0.50 * (double)n) - 1];
    out[1] = s[(size_t)ceil(0.99 * (double)n - 1e-9) - 1];
    out[2] = s[n - 1];
}

/* what dat-agent reports in RTSTATS */
static void jitter_figures(const dtp_jitter_t *j, double out[3])
{
    out[0] = dtp_jitter_pct(j, 0.50);
    out[1] = dtp_jitter_pct(j, 0.99);
    out[2] = j->max_us;
}

static uint64_t g_rng = 0x1234567ull;
static double uniform(void) /* xorshift64*, [0, 1) */
{
    g_rng ^= g_rng >> 12;
    g_rng ^= g_rng << 25;
    g_rng ^= g_rng >> 27;
    return (double)((g_rng * 2685821657736338717ull) >> 11) / 9007199254740992.0;
}

static void test_jitter_figures_match_sorted_samples(void **state)
{
    (void)state;
    enum { N = 200000 };
    static double s[N];
    for (int trial = 0; trial < 3; ++trial) {
        memset(&g_j, 0, sizeof g_j);
        for (size_t k = 0; k < N; ++k) {
            /* mostly a few us, a tail to ~2 ms (trial 0, 1), or most above the top bin (trial 2) */
            double u = uniform();
            s[k] = trial == 2 ? 6000.0 + 1000.0 * u : u < 0.98 ? 8.0 * u : 2000.0 * u;
            dtp_jitter_add(&g_j, s[k]);
        }
        double want[3], got[3];
        sorted_figures(s, N, want);
        jitter_figures(&g_j, got);
        assert_int_equal(g_j.n, N);
        assert_true(got[2] == want[2]); /* the max: exact */
        for (int q = 0; q < 2; ++q) {
            if (want[q] < (double)DTP_JITTER_BINS / DTP_JITTER_PER_US) {
                assert_true(got[q] >= want[q] - 0.05 - 1e-9 && got[q] <= want[q] + 0.05 + 1e-9);
            } else { /* in the top bin: the max, an upper bound */
                assert_true(got[q] == want[2]);
            }
        }
    }
}

static void test_jitter_counts_the_whole_run(void **state)
{
    (void)state;
    /* the old buffer kept the first 65536 samples: a stall after them was lost */
    memset(&g_j, 0, sizeof g_j);
    for (long k = 0; k < 1000000; ++k) {
        dtp_jitter_add(&g_j, 3.0);
    }
    dtp_jitter_add(&g_j, 500000.0); /* a 0.5 s stall near the end */
    for (long k = 0; k < 10; ++k) {
        dtp_jitter_add(&g_j, 3.0);
    }
    assert_int_equal(g_j.n, 1000011);
    assert_true(g_j.max_us == 500000.0);
    assert_int_equal(g_j.bin[DTP_JITTER_BINS], 1);
    assert_true(dtp_jitter_rank(&g_j, g_j.n / 2) == 3.05); /* bin [3.0, 3.1): its middle */
    assert_true(dtp_jitter_rank(&g_j, g_j.n - 1) == 500000.0);
}

static void test_jitter_edges(void **state)
{
    (void)state;
    memset(&g_j, 0, sizeof g_j);
    dtp_jitter_add(&g_j, 0.0);
    assert_true(dtp_jitter_rank(&g_j, 0) == 0.0); /* one sample: the max, exact */
    dtp_jitter_add(&g_j, NAN);  /* NaN counts as 0 */
    dtp_jitter_add(&g_j, -1.0);                                      /* cannot happen (|x|): 0 */
    assert_int_equal(g_j.bin[0], 3);
    assert_true(g_j.max_us == 0.0);
    assert_true(dtp_jitter_rank(&g_j, 0) == 0.0); /* the bin's middle, not above the max */
    dtp_jitter_add(&g_j, (double)DTP_JITTER_BINS / DTP_JITTER_PER_US); /* the top bin's lower edge */
    assert_int_equal(g_j.bin[DTP_JITTER_BINS], 1);
    dtp_jitter_add(&g_j, (double)DTP_JITTER_BINS / DTP_JITTER_PER_US - 0.01); /* the last regular bin */
    assert_int_equal(g_j.bin[DTP_JITTER_BINS - 1], 1);
}

/* 1, 2, 3 samples: p50 <= p99 <= max (the old ranks n/2 and (n-1)*0.99 gave two
 * samples p50 = the larger, p99 = the smaller), and the nearest ranks themselves */
static void test_jitter_percentiles_of_few_samples(void **state)
{
    (void)state;
    const double samples[3] = {40.0, 2.0, 7.0};
    for (int n = 1; n <= 3; ++n) {
        memset(&g_j, 0, sizeof g_j);
        for (int k = 0; k < n; ++k) {
            dtp_jitter_add(&g_j, samples[k]);
        }
        double got[3];
        jitter_figures(&g_j, got);
        assert_true(got[0] <= got[1]);
        assert_true(got[1] <= got[2]);
        assert_true(got[2] == 40.0); /* the max, exact */
        assert_true(got[1] == 40.0); /* p99 of 1..3 samples: the largest */
    }
    assert_true(dtp_jitter_pct(&g_j, 0.50) == 7.05); /* 2, 7, 40: the middle one's bin */
    memset(&g_j, 0, sizeof g_j);
    dtp_jitter_add(&g_j, 40.0);
    dtp_jitter_add(&g_j, 2.0);
    assert_true(dtp_jitter_pct(&g_j, 0.50) == 2.05); /* of two: the smaller */
    assert_int_equal(dtp_nearest_rank(1, 0.5), 0);
    assert_int_equal(dtp_nearest_rank(2, 0.5), 0);
    assert_int_equal(dtp_nearest_rank(3, 0.5), 1);
    assert_int_equal(dtp_nearest_rank(2, 0.99), 1);
    assert_int_equal(dtp_nearest_rank(100, 0.99), 98);
    assert_int_equal(dtp_nearest_rank(101, 0.99), 99);
    assert_int_equal(dtp_nearest_rank(100, 1.0), 99);
    memset(&g_j, 0, sizeof g_j);
    assert_true(dtp_jitter_pct(&g_j, 0.99) == 0.0); /* no sample */
}

/* The largest rank is the maximum itself, also where the maximum is not its
 * bin's lower edge (40.0 above is: its bin's middle, capped at the maximum,
 * is 40.0 too): one sample of 40.09 us is p50 = p99 = 40.09, not its bin's
 * middle 40.05.  Kills: dtp_jitter_rank's 'r == j->n - 1' -> 'r == j->n'. */
static void test_the_largest_rank_is_the_exact_maximum(void **state)
{
    (void)state;
    /* Fixture */
    memset(&g_j, 0, sizeof g_j);
    dtp_jitter_add(&g_j, 40.09);
    /* Test, Assert */
    assert_true(dtp_jitter_pct(&g_j, 0.50) == 40.09);
    assert_true(dtp_jitter_pct(&g_j, 0.99) == 40.09);
    dtp_jitter_add(&g_j, 2.0);
    dtp_jitter_add(&g_j, 7.0);
    assert_true(dtp_jitter_rank(&g_j, 2) == 40.09);
    assert_true(dtp_jitter_rank(&g_j, 1) == 7.05); /* below the top: the bin's middle */
}

static void test_missed_periods_by_stretch(void **state)
{
    (void)state;
    int64_t missed = 0, by[DTP_STRETCH_BINS] = {0};
    dtp_count_missed(1, &missed, by); /* on time: nothing missed */
    assert_int_equal(missed, 0);
    dtp_count_missed(2, &missed, by);
    dtp_count_missed(3, &missed, by);
    assert_int_equal(missed, 1 + 2);
    assert_int_equal(by[0], 1); /* a stretch of 1 missed period */
    assert_int_equal(by[1], 2); /* a stretch of 2 ("2-4"), counted in periods */
    dtp_count_missed(51, &missed, by);
    assert_int_equal(by[DTP_STRETCH_BINS - 1], 50);
    assert_int_equal(missed, 53);
}

int main(void)
{
    const struct CMUnitTest tests[] = {
        cmocka_unit_test(test_jitter_figures_match_sorted_samples),
        cmocka_unit_test(test_jitter_counts_the_whole_run),
        cmocka_unit_test(test_jitter_edges),
        cmocka_unit_test(test_jitter_percentiles_of_few_samples),
        cmocka_unit_test(test_the_largest_rank_is_the_exact_maximum),
        cmocka_unit_test(test_missed_periods_by_stretch),
    };
    return cmocka_run_group_tests(tests, NULL, NULL);
}
