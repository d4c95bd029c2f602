/* summary.c - see summary.h */
#include "summary.h"

#include <math.h>

#include <string.h>

#include "sil_util.h"

/* ",\n  \"key\": value" */
static void num(FILE *f, const char *key, double v)
{
    fprintf(f, ",\n  \"%s\": ", key);
    sil_json_double(f, v);
}

void sil_warn_saturations(const char *who, const scenario_t *scn, const int *saturations)
{
    long total = 0;
    int agents = 0;
    for (int i = 0; i < scn->n; ++i) {
        total += saturations[i];
        agents += saturations[i] > 0;
    }
    if (total <= 0) {
        return;
    }
    char list[256];
    size_t len = 0;
    int shown = 0;
    list[0] = '\0';
    for (int i = 0; i < scn->n && shown < 5; ++i) {
        if (saturations[i] > 0) {
            int w = snprintf(list + len, sizeof list - len, "%sagent %d: %d", shown ? ", " : "", i, saturations[i]);
            len += w > 0 && (size_t)w < sizeof list - len ? (size_t)w : 0;
            shown++;
        }
    }
    fprintf(stderr,
            "%s: warning: %ld fixed-point saturations (%s%s): values were clamped, so these figures are not "
            "the unclamped algorithm's (%sdocs/fixed-point.md, Saturation)\n",
            who, total, list, agents > shown ? ", ..." : "",
            scn->algorithm == 1 ? "a clamped u breaks Algorithm 1's sum property for the rest of the run; " : "");
}

void sil_summary_common(FILE *f, const scenario_t *scn, const plant_t *pl, int run, const char *status,
                        const char *mode, const char *arith, double wall, double cpu_s, const int *saturations)
{
    int achieved = !pl->nonfinite && pl->max_pos_err <= scn->pos_tol && pl->max_vel_err <= scn->vel_tol &&
                   strcmp(status, "ok") == 0;
    long total_sat = 0;
    for (int i = 0; i < scn->n; ++i) {
        total_sat += saturations[i];
    }
    /* the window the errors are taken over: whole periods (plant_init: error_window rounded
     * down, at most the run), so that a completed run's error_window_done_s equals it */
    const double window = (double)(scn->steps - pl->window_first) * scn->dt;
    fputs("{\n  \"scenario\": ", f);
    sil_json_string(f, scn->name);
    fputs(",\n  \"scenario_file\": ", f);
    sil_json_string(f, scn->path);
    fprintf(f, ",\n  \"run\": %d,\n  \"status\": ", run);
    sil_json_string(f, status);
    fprintf(f, ",\n  \"mode\": \"%s\",\n  \"arith\": ", mode);
    sil_json_string(f, arith);
    fprintf(f, ",\n  \"algorithm\": %d,\n  \"n\": %d,\n  \"p\": %d,\n  \"graph\": ", scn->algorithm, scn->n, scn->p);
    sil_json_string(f, scn->graph);
    /* the input signals' model (scenario key inputs, plant.h): what avg r and
     * avg v^r of the errors below are */
    fprintf(f, ",\n  \"inputs\": \"%s\"", scenario_inputs_name(scn));
    num(f, "dt", scn->dt);
    num(f, "duration", scn->duration);
    fprintf(f, ",\n  \"steps\": %ld,\n  \"steps_done\": %ld,\n  \"wall_s\": ", scn->steps, pl->step);
    sil_json_double(f, wall);
    num(f, "rtf", wall > 0 ? (double)pl->step * scn->dt / wall : 0);
    num(f, "us_per_step", pl->step > 0 ? 1e6 * wall / (double)pl->step : 0);
    if (cpu_s >= 0) {
        /* CPU time: what the run costs when the machine is shared (wall_s and
         * rtf include the time other processes had the core) */
        num(f, "cpu_s", cpu_s);
        num(f, "rtf_cpu", cpu_s > 0 ? (double)pl->step * scn->dt / cpu_s : 0);
    }
    num(f, "error_window_s", window);
    /* a run that stopped before its final window has no errors over it: null,
     * not the 0 the maxima start from (which would read as perfect tracking);
     * so has one whose window is the whole run but that never measured a step
     * (an agent never joined, a signal during the join) */
    const int in_window = pl->errs_step >= pl->window_first; /* a step of the window measured (errs_step <= step) */
    num(f, "max_pos_err", in_window ? pl->max_pos_err : (double)NAN);
    num(f, "max_vel_err", in_window ? pl->max_vel_err : (double)NAN);
    /* how much of the window they are over: less than error_window_s for a run
     * that stopped inside its window (its maxima are then over a part of it) */
    num(f, "error_window_done_s", in_window ? (double)(pl->step - pl->window_first) * scn->dt : (double)NAN);
    double final_pos_err = (double)NAN, final_vel_err = (double)NAN; /* null: never measured (avg r unknown) */
    if (pl->measured_step >= 0) {
        plant_final_errors(pl, &final_pos_err, &final_vel_err);
    }
    num(f, "final_pos_err", final_pos_err);
    num(f, "final_vel_err", final_vel_err);
    num(f, "max_sum_drift", pl->measured_step >= 0 ? pl->max_sum_drift : (double)NAN);
    /* the commands the plant applied: what an actuator must deliver (null: none applied;
     * a non-finite one is null too) */
    const int applied = pl->max_abs_u_step >= 0;
    num(f, "max_abs_u", applied ? pl->max_abs_u : (double)NAN);
    if (applied) {
        fprintf(f, ",\n  \"max_abs_u_step\": %ld,\n  \"max_abs_u_agent\": %d", pl->max_abs_u_step,
                pl->max_abs_u_agent);
    } else {
        fputs(",\n  \"max_abs_u_step\": null,\n  \"max_abs_u_agent\": null", f);
    }
    num(f, "max_abs_u_window", pl->max_abs_u_window >= 0 ? pl->max_abs_u_window : (double)NAN);
    num(f, "pos_tol", scn->pos_tol);
    num(f, "vel_tol", scn->vel_tol);
    fprintf(f, ",\n  \"dat_achieved\": %s,\n", achieved ? "true" : "false");
    fprintf(f, "  \"dat_criterion\": \"run completed, all states finite, max_pos_err <= pos_tol and max_vel_err "
               "<= vel_tol over the final error window\",\n");
    fprintf(f, "  \"saturations\": %ld,\n  \"saturations_per_agent\": [", total_sat);
    for (int i = 0; i < scn->n; ++i) {
        fprintf(f, "%s%d", i ? ", " : "", saturations[i]);
    }
    fputc(']', f);
}
