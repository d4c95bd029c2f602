/* abi_app.c - an application that calls dat_init (core_build_guards.sh links
 * it against a dat.o built with other settings and expects the link to fail). */
#include <string.h>

#include "dat/dat.h"

int main(void)
{
    static dat_agent_t agent;
    dat_config_t cfg;
    memset(&cfg, 0, sizeof cfg);
    return dat_init(&agent, &cfg) == DAT_ERR_ALGORITHM ? 0 : 1;
}
