/*
 * dat_port_posix.h - the POSIX port's seam between wire messages (LCM types,
 * doubles) and the firmware core (dat_real_t).  Every conversion of the POSIX
 * agent from or to the core's arithmetic happens here (this header and
 * dat_port_posix.c) and nowhere else, so a fixed-point build changes nothing
 * on the wire.  A finite wire value beyond the core's format is clamped (fixed
 * point only) and counted: the _sat functions add one event per clamped value
 * to *sat (NULL: not counted), which the agent adds to the saturation counter
 * of its core (agent->saturations, reported in COMMAND and the run summary)
 * for the messages it uses (docs/fixed-point.md).
 */
#ifndef DAT_PORT_POSIX_H
#define DAT_PORT_POSIX_H

#include <stddef.h>
#include <stdint.h>

#include "dat/dat.h"
#include "dat_command_t.h"
#include "dat_filter_t.h"
#include "dat_sensor_t.h"

/* Why a message was rejected (counted per reason, reported by the agent). */
typedef enum {
    DAT_REJ_DECODE = 0,   /* wrong fingerprint, truncated or trailing data */
    DAT_REJ_RUN,          /* run id of another run */
    DAT_REJ_AGENT,        /* agent id out of range / not the addressee */
    DAT_REJ_NEIGHBOR,     /* sender is not a neighbour, or neighbour list differs */
    DAT_REJ_DIM,          /* dim differs from the configured p */
    DAT_REJ_STEP,         /* step from the past or too far in the future */
    DAT_REJ_NONFINITE,    /* NaN or Inf in a value */
    DAT_REJ_COUNT
} dat_reject_t;

extern const char *const dat_reject_names[DAT_REJ_COUNT];

/* Identity of this agent on the wire. */
typedef struct {
    int32_t run;
    int32_t id;
    int32_t n;
    int num_neighbors;
    int32_t neighbor[DAT_MAX_NEIGHBORS]; /* ascending, the core's slot order */
    int dim;
    int algorithm; /* DAT_ALG2_INI_FREE: the sensors' pos, vel, r, vr are converted too */
} dat_port_ident_t;

/* Checks a sensor message for this agent; on success fills the core's sensor
 * struct (rel_pos in slot order), out-of-range values counted in *sat.  It
 * converts what the agent's algorithm reads: x_i - x_j and a_i^r, and for
 * Algorithm 2 also x_i, v_i, r_i, v_i^r (0 otherwise, neither converted nor
 * counted); every value must be finite all the same.
 * Returns -1 and sets *why on rejection (NaN or Inf: DAT_REJ_NONFINITE). */
int dat_port_sensors_from_msg_sat(const dat_port_ident_t *id, const dat_sensor_t *msg,
                                  dat_sensors_t *out, dat_satcount_t *sat, dat_reject_t *why);

/* Checks a neighbour's filter message; returns its slot (0..num_neighbors-1)
 * and fills w (out-of-range values counted in *sat), or -1 with *why. */
int dat_port_w_from_msg_sat(const dat_port_ident_t *id, const dat_filter_t *msg,
                            dat_real_t w[DAT_MAX_DIM], dat_satcount_t *sat, dat_reject_t *why);

/* The same without a counter (clamped, not counted). */
static inline int dat_port_sensors_from_msg(const dat_port_ident_t *id, const dat_sensor_t *msg,
                                            dat_sensors_t *out, dat_reject_t *why)
{
    return dat_port_sensors_from_msg_sat(id, msg, out, NULL, why);
}
static inline int dat_port_w_from_msg(const dat_port_ident_t *id, const dat_filter_t *msg,
                                      dat_real_t w[DAT_MAX_DIM], dat_reject_t *why)
{
    return dat_port_w_from_msg_sat(id, msg, w, NULL, why);
}

/* Fills the outgoing messages from the core's outputs. */
void dat_port_filter_to_msg(const dat_port_ident_t *id, int64_t step, const dat_real_t w[DAT_MAX_DIM],
                            dat_filter_t *msg);
void dat_port_command_to_msg(const dat_port_ident_t *id, int64_t step, const dat_real_t u[DAT_MAX_DIM],
                             const dat_real_t w[DAT_MAX_DIM], dat_command_t *msg);

/* Converts one value given as double to the core, unchecked (a configuration
 * from the command line or a scenario goes through dat_port_config below). */
static inline dat_real_t dat_port_real(double v) { return dat_from_double(v); }

/* A configuration as the command line (dat-agent) or the scenario
 * (dat-batch) gives it, in SI units: gains in their paper units, dt in s,
 * boundary_eps in m/s (w's unit), upsilon0 in w's unit. */
typedef struct {
    dat_algorithm_t algorithm;
    int dim;
    int num_neighbors;
    double alpha, beta, gamma, kappa; /* kappa: Algorithm 2 only */
    double dt;
    double boundary_eps;              /* 0: the exact sgn */
    double upsilon0[DAT_MAX_DIM];
} dat_port_config_t;

/* Fills *cfg from *in (every value through dat_from_double_sat, dt also into
 * its own format cfg.dt_fine) and checks that the arithmetic holds each value
 * the configuration uses: a finite value it clamps (fixed point: beyond
 * +-65535.99997 after rounding to the LSB; float: |v| > FLT_MAX), a gain or
 * boundary_eps > 0 that rounds to 0 (fixed point: < 2^-16), or a dt its
 * period format cannot hold (fixed point: Q0.31, dt < 2^-32 s or dt >=
 * 1 - 2^-32 s; it is checked first, in its own format) would make the
 * core run another configuration than the one asked for, without a word, so
 * it is refused here.  kappa is checked for Algorithm 2 only, upsilon0[k] for
 * k < dim only (the core does not read the others).  Returns 0, or -1 with a
 * message naming the value in err and (if field is not NULL) the scenario key
 * of the value in *field ("alpha", ..., "dt", "boundary_eps", "upsilon0").  dat_init()
 * still checks the rest (signs, counts, 1/eps). */
int dat_port_config(const dat_port_config_t *in, dat_config_t *cfg, const char **field, char *err,
                    size_t errlen);

#endif /* DAT_PORT_POSIX_H */
