/* summary.c - see summary.h */
#include "summary.h"

#include <string.h>

#include "sil_util.h"

void sil_summary_common(FILE *f, const scenario_t *scn, const plant_t *pl, const char *status, const char *mode,
                        const char *arith, double wall, double cpu_s, const int *saturations)
{
    int achieved = !pl->nonfinite && pl->max_pos_err <= scn->pos_tol && pl->max_vel_err <= scn->vel_tol &&
                   strcmp(status, "ok") == 0;
    long total_sat = 0;
    for (int i = 0; i < scn->n; ++i) {
        total_sat += saturations[i];
    }
    double window = scn->error_window < scn->duration ? scn->error_window : scn->duration;
    fputs("{\n  \"scenario\": ", f);
    sil_json_string(f, scn->name);
    fputs(",\n  \"scenario_file\": ", f);
    sil_json_string(f, scn->path);
    fprintf(f, ",\n  \"status\": ");
    sil_json_string(f, status);
    fprintf(f, ",\n  \"mode\": \"%s\",\n  \"arith\": ", mode);
    sil_json_string(f, arith);
    fprintf(f, ",\n  \"algorithm\": %d,\n  \"n\": %d,\n  \"p\": %d,\n  \"graph\": ", scn->algorithm, scn->n, scn->p);
    sil_json_string(f, scn->graph);
    fputs(",\n  \"dt\": ", f);
    sil_json_double(f, scn->dt);
    fputs(",\n  \"duration\": ", f);
    sil_json_double(f, scn->duration);
    fprintf(f, ",\n  \"steps\": %ld,\n  \"steps_done\": %ld,\n  \"wall_s\": ", scn->steps, pl->step);
    sil_json_double(f, wall);
    fputs(",\n  \"rtf\": ", f);
    sil_json_double(f, wall > 0 ? (double)pl->step * scn->dt / wall : 0);
    fputs(",\n  \"us_per_step\": ", f);
    sil_json_double(f, pl->step > 0 ? 1e6 * wall / (double)pl->step : 0);
    if (cpu_s >= 0) {
        /* CPU time: what the run costs when the machine is shared (wall_s and
         * rtf include the time other processes had the core) */
        fputs(",\n  \"cpu_s\": ", f);
        sil_json_double(f, cpu_s);
        fputs(",\n  \"rtf_cpu\": ", f);
        sil_json_double(f, cpu_s > 0 ? (double)pl->step * scn->dt / cpu_s : 0);
    }
    fputs(",\n  \"error_window_s\": ", f);
    sil_json_double(f, window);
    fputs(",\n  \"max_pos_err\": ", f);
    sil_json_double(f, pl->max_pos_err);
    fputs(",\n  \"max_vel_err\": ", f);
    sil_json_double(f, pl->max_vel_err);
    fputs(",\n  \"final_pos_err\": ", f);
    sil_json_double(f, pl->final_pos_err);
    fputs(",\n  \"final_vel_err\": ", f);
    sil_json_double(f, pl->final_vel_err);
    fputs(",\n  \"max_sum_drift\": ", f);
    sil_json_double(f, pl->max_sum_drift);
    fputs(",\n  \"pos_tol\": ", f);
    sil_json_double(f, scn->pos_tol);
    fputs(",\n  \"vel_tol\": ", f);
    sil_json_double(f, scn->vel_tol);
    fprintf(f, ",\n  \"dat_achieved\": %s,\n", achieved ? "true" : "false");
    fprintf(f, "  \"dat_criterion\": \"run completed, all states finite, max_pos_err <= pos_tol and max_vel_err "
               "<= vel_tol over the final error window\",\n");
    fprintf(f, "  \"saturations\": %ld,\n  \"saturations_per_agent\": [", total_sat);
    for (int i = 0; i < scn->n; ++i) {
        fprintf(f, "%s%d", i ? ", " : "", saturations[i]);
    }
    fputc(']', f);
}
