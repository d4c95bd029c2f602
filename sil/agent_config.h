/*
 * agent_config.h - agent i's firmware configuration from a scenario, built and
 * checked the way dat-agent builds and checks it from the command line that
 * dat-sil gives it (the same doubles: dat-sil passes them as %.17g text).
 * dat-sil calls it for every agent before it starts anything, so that a
 * scenario the firmware's arithmetic cannot hold is refused with the file's
 * line; dat-batch calls it to configure its cores.
 */
#ifndef SIL_AGENT_CONFIG_H
#define SIL_AGENT_CONFIG_H

#include <stddef.h>

#include "dat/dat.h"
#include "scenario.h"

/* Fills *cfg for agent i (0-based) and initialises *core with it
 * (dat_port_config, then dat_init).  Returns 0, or -1 with
 * "path:line: agent i: invalid configuration: ..." in err (the line of the
 * scenario key the refused value comes from, "path: ..." where it kept its
 * default). */
int sil_agent_config(const scenario_t *scn, const char *path, int i, dat_config_t *cfg, dat_agent_t *core,
                     char *err, size_t errlen);

/* sil_agent_config for every agent of the scenario, into a scratch core:
 * 0, or -1 with the first refusal in err (dat-sil and dat-scenario check a
 * scenario with it before they start or accept it). */
int sil_check_agent_configs(const scenario_t *scn, const char *path, char *err, size_t errlen);

#endif /* SIL_AGENT_CONFIG_H */
