/*
 * summary.h - the part of summary.json that the lockstep plant (dat-plant)
 * and the in-process batch (dat-batch) share, written by one function so the
 * two stay field for field the same (test_batch.py compares them).
 */
#ifndef SIL_SUMMARY_H
#define SIL_SUMMARY_H

#include <stdio.h>

#include "plant.h"
#include "scenario.h"

/* Writes "{" and the common fields, from "scenario" through
 * "saturations_per_agent" (the array closed), without a trailing comma or
 * newline.  run: the run number of every message in the run's log (its
 * channels' prefix DAT_<run>_), so that a tool can tell a summary.json of
 * another run next to a log; mode: "lockstep", "realtime" or "batch"; wall: the run's wall time
 * in s; cpu_s: the process's CPU time in s, or a negative value to leave
 * cpu_s/rtf_cpu out; saturations[i]: agent i's count. */
/* If any agent's saturation count is > 0 (fixed point clamped values), one
 * stderr line "WHO: warning: N fixed-point saturations (agent i: c, ...)"
 * saying the figures are not those of the unclamped algorithm: summary.json
 * has the counts, but a clamped run reads like a clean one otherwise. */
void sil_warn_saturations(const char *who, const scenario_t *scn, const int *saturations);

void sil_summary_common(FILE *f, const scenario_t *scn, const plant_t *pl, int run, const char *status,
                        const char *mode, const char *arith, double wall, double cpu_s, const int *saturations);

#endif /* SIL_SUMMARY_H */
