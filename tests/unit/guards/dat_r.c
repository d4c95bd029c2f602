/* dat_r.c - DAT_R(c) and DAT_RP(c) for integer and floating constants, in
 * every arithmetic (core_build_guards.sh): static initialisers, equal to
 * dat_from_double(c) / dat_relpos_from_double(c) bit for bit.  DAT_R(400)
 * did not compile in the float build (c##f made 400f). */
#include <stdio.h>
#include <string.h>

#include "dat/dat.h"

static const dat_real_t r[] = {DAT_R(400), DAT_R(0.05), DAT_R(-0.07), DAT_R(1.5e-3), DAT_R(-3), DAT_R(2.0)};
static const double rv[] = {400, 0.05, -0.07, 1.5e-3, -3, 2.0};
static const dat_relpos_t rp[] = {DAT_RP(400), DAT_RP(1.8), DAT_RP(-0.07)};
static const double rpv[] = {400, 1.8, -0.07};

int main(void)
{
    int bad = 0;
    for (size_t k = 0; k < sizeof r / sizeof r[0]; ++k) {
        const dat_real_t want = dat_from_double(rv[k]);
        bad += memcmp(&r[k], &want, sizeof want) != 0;
    }
    for (size_t k = 0; k < sizeof rp / sizeof rp[0]; ++k) {
        const dat_relpos_t want = dat_relpos_from_double(rpv[k]);
        bad += memcmp(&rp[k], &want, sizeof want) != 0;
    }
    printf("DAT_R/DAT_RP (" DAT_ARITH_NAME "): %d of %zu differ from dat_from_double\n", bad,
           sizeof r / sizeof r[0] + sizeof rp / sizeof rp[0]);
    return bad != 0;
}
