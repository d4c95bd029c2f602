/* test_truth_encode.c - CMocka tests of sil/truth_encode.c.
 *
 * dat-batch's log writer encodes TRUTH with truth_encode() instead of
 * lcm-gen's dat_truth_t_encode() (which stores each double byte by byte).
 * The bytes must be the same: here both encode the message publish_truth()
 * (sil/plant_main.c) builds from the same agents, for n = 0, 1, 10, 1000,
 * every dim, final or not, with random bit patterns (NaNs with payloads,
 * infinities, -0, subnormals) in every field, the components d >= dim
 * included (the encoder must write 0 there, as publish_truth's rows hold). */
#include <math.h>
#include <setjmp.h>
#include <stdarg.h>
#include <stddef.h>
#include <stdint.h>
#include <stdlib.h>
#include <string.h>

#include <cmocka.h>

#include "dat_truth_t.h"
#include "truth_encode.h"
#include "unit_rng.h"

#define MAX_N 1000

static uint64_t rng = 0x9e3779b97f4a7c15u;

static uint64_t next_u64(void) { return unit_rng_next(&rng); }

/* Random doubles: half arbitrary bit patterns, half special values. */
static double any_double(void)
{
    static const double special[] = {0.0, -0.0, 1.0, -1.5, 1e-310, -4.9e-324, 1.7976931348623157e308};
    uint64_t r = next_u64();
    if (r & 1) {
        double d;
        uint64_t bits = next_u64();
        memcpy(&d, &bits, sizeof d);
        return d;
    }
    switch ((r >> 1) % 10) {
    case 0: return INFINITY;
    case 1: return -INFINITY;
    case 2: return NAN;
    default: return special[(r >> 8) % (sizeof special / sizeof special[0])];
    }
}

static plant_agent_t agents[MAX_N];
static uint8_t ref[16 + 6 * MAX_N * 24 + 64], got[sizeof ref];

static void fill_agents(int n)
{
    for (int i = 0; i < n; ++i) {
        double *f = (double *)(void *)&agents[i];
        for (size_t k = 0; k < sizeof agents[i] / sizeof(double); ++k) {
            f[k] = any_double();
        }
    }
}

/* The message publish_truth() fills: rows of the agents' fields, components
 * d >= dim 0, u and w 0 at the final step. */
static int reference(int32_t run, int64_t step, double t, int n, int dim, int final)
{
    static double rows[6][MAX_N][3];
    static double *ptr[6][MAX_N];
    for (int i = 0; i < n; ++i) {
        const double *src[6] = {agents[i].x, agents[i].v, agents[i].r, agents[i].vr, agents[i].u, agents[i].w};
        for (int a = 0; a < 6; ++a) {
            for (int d = 0; d < 3; ++d) {
                rows[a][i][d] = d < dim && !(final && a >= 4) ? src[a][d] : 0.0;
            }
            ptr[a][i] = rows[a][i];
        }
    }
    dat_truth_t m = {.run = run, .step = step, .t = t, .n = n, .dim = (int8_t)dim,
                     .x = ptr[0], .v = ptr[1], .r = ptr[2], .vr = ptr[3], .u = ptr[4], .w = ptr[5]};
    return dat_truth_t_encode(ref, 0, (int)sizeof ref, &m);
}

static void check(int n, int dim, int final)
{
    fill_agents(n);
    const int32_t run = (int32_t)next_u64();
    const int64_t step = (int64_t)next_u64();
    const double t = any_double();
    int want = reference(run, step, t, n, dim, final);
    assert_true(want > 0);
    memset(got, 0xa5, sizeof got);
    int len = truth_encode(got, (int)sizeof got, __dat_truth_t_get_hash(), run, step, t, n, dim, final, agents);
    assert_int_equal(len, want);
    assert_int_equal(len, truth_encoded_size(n));
    if (memcmp(got, ref, (size_t)len) != 0) {
        int k = 0;
        while (got[k] == ref[k]) {
            ++k;
        }
        fail_msg("n=%d dim=%d final=%d: byte %d differs (0x%02x, lcm-gen 0x%02x)", n, dim, final, k, got[k],
                 ref[k]);
    }
    assert_int_equal(got[len], 0xa5); /* nothing written past the end */
}

static void test_same_bytes_as_lcm_gen(void **state)
{
    (void)state;
    static const int ns[] = {0, 1, 2, 10, 37, MAX_N};
    for (size_t k = 0; k < sizeof ns / sizeof ns[0]; ++k) {
        for (int dim = 1; dim <= 3; ++dim) {
            for (int final = 0; final <= 1; ++final) {
                for (int rep = 0; rep < 20; ++rep) {
                    check(ns[k], dim, final);
                }
            }
        }
    }
}

static void test_decodes_with_lcm_gen(void **state)
{
    (void)state;
    fill_agents(3);
    agents[1].x[0] = 1.25;
    agents[2].w[1] = -0.0;
    int len = truth_encode(got, (int)sizeof got, __dat_truth_t_get_hash(), 7, 42, 0.042, 3, 2, 0, agents);
    assert_true(len > 0);
    dat_truth_t m;
    assert_int_equal(dat_truth_t_decode(got, 0, len, &m), len);
    assert_int_equal(m.run, 7);
    assert_int_equal(m.step, 42);
    assert_true(m.t == 0.042);
    assert_int_equal(m.n, 3);
    assert_int_equal(m.dim, 2);
    assert_true(m.x[1][0] == 1.25);
    assert_true(m.x[1][2] == 0.0); /* d >= dim */
    assert_true(signbit(m.w[2][1]));
    dat_truth_t_decode_cleanup(&m);
}

static void test_refuses_what_does_not_fit(void **state)
{
    (void)state;
    fill_agents(10);
    const int need = truth_encoded_size(10);
    assert_int_equal(truth_encode(got, need - 1, 0, 0, 0, 0.0, 10, 2, 0, agents), -1);
    assert_int_equal(truth_encode(got, need, 0, 0, 0, 0.0, 10, 2, 0, agents), need);
    assert_int_equal(truth_encode(got, 3, 0, 0, 0, 0.0, 0, 2, 0, agents), -1);
    assert_int_equal(truth_encode(got, need, 0, 0, 0, 0.0, 10, 0, 0, agents), -1);
    assert_int_equal(truth_encode(got, need, 0, 0, 0, 0.0, 10, 4, 0, agents), -1);
    assert_int_equal(truth_encode(got, need, 0, 0, 0, 0.0, -1, 2, 0, agents), -1);
}

/* The smallest buffer that holds the message is enough, for n = 0 too (the
 * header alone, 33 bytes) and n = 1; one byte less is not.  Kills
 * truth_encode's 'maxlen < HEADER' -> 'maxlen <= HEADER', which survived
 * make test-sil-unit before. */
static void test_exact_buffer_is_enough(void **state)
{
    (void)state;
    fill_agents(1);
    for (int n = 0; n <= 1; ++n) {
        const int need = truth_encoded_size(n);
        memset(got, 0xa5, sizeof got);
        assert_int_equal(truth_encode(got, need, __dat_truth_t_get_hash(), 2, 3, 0.5, n, 3, 0, agents), need);
        assert_int_equal(got[need], 0xa5);
        dat_truth_t m;
        assert_int_equal(dat_truth_t_decode(got, 0, need, &m), need);
        assert_int_equal(m.n, n);
        dat_truth_t_decode_cleanup(&m);
        assert_int_equal(truth_encode(got, need - 1, __dat_truth_t_get_hash(), 2, 3, 0.5, n, 3, 0, agents), -1);
    }
    assert_int_equal(truth_encoded_size(0), 33);
}

int main(void)
{
    const struct CMUnitTest tests[] = {
        cmocka_unit_test(test_same_bytes_as_lcm_gen),
        cmocka_unit_test(test_decodes_with_lcm_gen),
        cmocka_unit_test(test_refuses_what_does_not_fit),
        cmocka_unit_test(test_exact_buffer_is_enough),
    };
    return cmocka_run_group_tests(tests, NULL, NULL);
}
