/*
 * fuzz_scenario - the scenario parser (sil/scenario.c, sil/expr.c) on
 * arbitrary text, through scenario_parse(), the buffer entry point that
 * scenario_load() (dat-scenario, dat-plant, dat-sil) calls after reading the
 * file.  Errors must come back as a return value with a "file:line: message"
 * or "file: message" text (the parser never exits).  For a valid scenario the
 * plant is set up from it (plant_init evaluates every initial-condition
 * expression) and a few steps are run with every agent's a^r evaluated, as
 * dat-plant does.
 */
#include <math.h>
#include <string.h>

#include "fuzz_common.h"
#include "plant.h"
#include "scenario.h"

static scenario_t scn;
static plant_agent_t agents[SCN_MAX_AGENTS];
static double rel[SCN_MAX_DEGREE][SCN_MAX_DIM];

int LLVMFuzzerTestOneInput(const uint8_t *data, size_t size)
{
    if (size > 65536) {
        return 0; /* the parser's own limit is 1 MiB; keep runs fast */
    }
    char err[SCN_ERR_LEN];
    memset(err, 0x55, sizeof err);
    int rc = scenario_parse("fuzz.scn", (const char *)data, size, &scn, err, sizeof err);
    if (rc != 0) {
        FUZZ_ASSERT(rc == -1);
        FUZZ_ASSERT(memchr(err, '\0', sizeof err) != NULL);
        FUZZ_ASSERT(strncmp(err, "fuzz.scn:", 9) == 0 && strlen(err) > 10);
        return 0;
    }
    FUZZ_ASSERT(scn.n >= 1 && scn.n <= SCN_MAX_AGENTS && scn.p >= 1 && scn.p <= SCN_MAX_DIM);
    FUZZ_ASSERT(scn.steps >= 1 && scn.dt > 0 && isfinite(scn.dt));
    for (int i = 0; i < scn.n; ++i) {
        FUZZ_ASSERT(scn.degree[i] >= 1 && scn.degree[i] <= SCN_MAX_DEGREE);
        for (int j = 0; j < scn.degree[i]; ++j) {
            int nb = scn.neighbors[i][j];
            FUZZ_ASSERT(nb >= 0 && nb < scn.n && nb != i);
            FUZZ_ASSERT(j == 0 || scn.neighbors[i][j - 1] < nb);
        }
    }
    plant_t pl;
    plant_init(&pl, &scn, agents);
    long steps = scn.steps < 3 ? scn.steps : 3;
    int nn = scn.n < 8 ? scn.n : 8;
    for (long k = 0; k < steps; ++k) {
        for (int i = 0; i < nn; ++i) {
            double pos[SCN_MAX_DIM], vel[SCN_MAX_DIM], r[SCN_MAX_DIM], vr[SCN_MAX_DIM], ar[SCN_MAX_DIM];
            plant_sensors(&pl, i, rel, pos, vel, r, vr, ar);
            double ar2[SCN_MAX_DIM];
            scenario_ar(&scn, i, pl.t, ar2);
        }
        plant_measure(&pl);
        plant_advance(&pl);
    }
    return 0;
}
