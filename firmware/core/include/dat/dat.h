/*
 * dat.h - distributed average tracking (DAT) for double-integrator agents.
 *
 * Portable firmware core: no OS, no LCM, no malloc, no globals.  The caller
 * owns one dat_agent_t per agent, so any number of agents can live in one
 * process (the in-process batch mode does exactly that).
 *
 * Implements, exactly as printed in Ghapani, Ren, Chen, Song,
 * "Distributed Average Tracking for Double-integrator Multi-agent Systems
 * with Reduced Requirement on Velocity Measurements":
 *
 *   Algorithm 1 (Section III, velocity free, needs communication):
 *     (vel-free-fil-in)  d/dt ups_i = sum_j (x_i-x_j) - beta sum_j (w_i-w_j)
 *                                     - gamma sum_j sgn(w_i-w_j) - a_i^r
 *     (vel-free-fil)     w_i = ups_i - alpha sum_j (x_i-x_j)
 *     (vel-free-control) u_i = -alpha sum_j (x_i-x_j) + beta sum_j (w_i-w_j)
 *                              + gamma sum_j sgn(w_i-w_j) + a_i^r
 *
 *   Algorithm 2 (Section IV, initialization free, no communication):
 *     (ini-free-fil-in)  d/dt ups_i = sum_j (x_i-x_j) - beta w_i - gamma sgn(w_i)
 *                                     - kappa r_i - kappa v_i^r - a_i^r
 *     (ini-free-fil)     w_i = ups_i - alpha sum_j (x_i-x_j)
 *     (ini-free-control) u_i = -kappa (x_i-r_i) - kappa (v_i-v_i^r)
 *                              - alpha sum_j (x_i-x_j) + beta w_i
 *                              + gamma sgn(w_i) + a_i^r
 *
 * Discretisation (period dt, step k at time t_k = k dt):
 *   - All sensor data of step k are samples at t_k: x_i(t_k) - x_j(t_k),
 *     own x_i(t_k), v_i(t_k), r_i(t_k), v_i^r(t_k), a_i^r(t_k).
 *   - w_i(k) = ups_i(k) - alpha sum_j (x_i(t_k)-x_j(t_k))  (filter output).
 *   - Algorithm 1 pairs w_i(k) with the neighbours' w_j(k) OF THE SAME STEP:
 *     each edge term (w_i-w_j) is then exactly antisymmetric, so
 *     sum_i u_i(k) = sum_i a_i^r(t_k) holds at every step, which is what the
 *     second part of the proof of Theorem 3.3 (thm:DAC-vel-dynamic) rests on.  The port therefore
 *     runs a step in two phases: dat_filter_output() (publish w_i(k)), then,
 *     once every neighbour's w_j(k) is in, dat_step().
 *   - u_i(k) is held constant over [t_k, t_k+dt) by the plant (zero-order hold).
 *   - ups_i(k+1) = ups_i(k) + dt * (d/dt ups_i)(k)   (forward Euler).
 *
 * Optional boundary layer (off by default, then exactly the paper): every
 * sgn(s) is replaced by sat(s / eps), eps = cfg.boundary_eps > 0.
 *
 * Floating-point requirements (float and double builds): IEEE-754
 * semantics, no -ffast-math / -ffinite-math-only / -Ofast (refused by
 * dat_scalar.h), and no contraction of a * b + c into a fused multiply-add.
 * dat.c switches contraction off itself (its first lines: GCC and clang's
 * default -ffp-contract=on; clang's -ffp-contract=fast disregards that
 * pragma, do not use it), so that w_i(k) of dat_filter_output is bit for bit
 * the w_i(k) dat_step uses and the host and target builds agree.  The inline
 * functions of these headers are compiled with the flags of the file that
 * calls them: build such files with -ffp-contract=off too (GCC's -std=gnu11
 * and -std=gnu17 default to -ffp-contract=fast) where their float results
 * must match another build's bit for bit.
 *
 * Units: positions in m, velocities in m/s, accelerations in m/s^2, dt in s,
 * w and ups in the units the filter equations give them (m/s for Algorithm 1,
 * where ups_i integrates accelerations; likewise for Algorithm 2).
 */
#ifndef DAT_H
#define DAT_H

#include <stdint.h>

#include "dat/dat_config.h"
#include "dat/dat_scalar.h"
#include "dat/dat_abi.h"

#ifdef __cplusplus
extern "C" {
#endif

/* Error codes: 0 is success, negatives are errors (never printed by the core). */
typedef enum {
    DAT_OK = 0,
    DAT_ERR_NULL = -1,        /* a required pointer is NULL */
    DAT_ERR_ALGORITHM = -2,   /* algorithm is neither 1 nor 2 */
    DAT_ERR_DIM = -3,         /* p outside 1..DAT_MAX_DIM */
    DAT_ERR_NEIGHBORS = -4,   /* neighbour count outside 1..DAT_MAX_NEIGHBORS */
    DAT_ERR_GAIN = -5,        /* a gain the algorithm uses is not > 0 (or not finite) */
    DAT_ERR_DT = -6,          /* dt is not > 0 (or not finite) */
    DAT_ERR_EPS = -7,         /* boundary_eps is negative or not finite, or 1/boundary_eps is not */
    DAT_ERR_INIT = -8,        /* upsilon0 is not finite */
    DAT_ERR_NONFINITE = -9,   /* a step input is NaN or Inf: state left untouched */
    DAT_ERR_OVERFLOW = -10    /* float/double, dat_step: u_i(k) is not finite although the step's
                                 inputs are (the state has outgrown the type, e.g. an unstable
                                 loop): state left untouched; fixed point clamps and counts
                                 saturations instead */
} dat_err_t;

typedef enum {
    DAT_ALG1_VEL_FREE = 1, /* Section III: (vel-free-fil-in), (vel-free-fil), (vel-free-control) */
    DAT_ALG2_INI_FREE = 2  /* Section IV: (ini-free-fil-in), (ini-free-fil), (ini-free-control) */
} dat_algorithm_t;

typedef struct {
    dat_algorithm_t algorithm;
    uint8_t dim;             /* p, the dimension of x_i, 1..DAT_MAX_DIM */
    uint8_t num_neighbors;   /* |N_i|, 1..DAT_MAX_NEIGHBORS */
    dat_real_t alpha;        /* gain alpha > 0 (both algorithms) */
    dat_real_t beta;         /* gain beta > 0 (both algorithms) */
    dat_real_t gamma;        /* gain gamma > 0 (both algorithms) */
    dat_real_t kappa;        /* gain kappa > 0 (Algorithm 2 only; ignored by 1) */
    dat_real_t dt;           /* control period in s, > 0 */
    dat_real_t boundary_eps; /* 0: exact sgn (the paper); > 0: sat(s/eps) */
    dat_real_t upsilon0[DAT_MAX_DIM]; /* ups_i(0), the filter's initial state */
    /* Optional: the control period in the period's own format,
     * dat_dt_from_double(dt_seconds).  0 (what a zeroed config holds): the
     * core takes dt above (dat_dt_from_real(dt)).  It matters for the fixed
     * build only, where dt has a finer format than dat_real_t (Q0.31 instead
     * of Q16.15: 1 ms is 2147484 LSB, +1.64e-7 relative, instead of 33 LSB,
     * +0.71 %; half an LSB is 2.3e-7 of 1 ms); in the
     * floating-point builds dat_dt_t is dat_real_t and both give the same. */
    dat_dt_t dt_fine;
} dat_config_t;

/* One period's sensor data of agent i, all sampled at t_k. */
typedef struct {
    /* x_i - x_j, m, in neighbour order; dat_relpos_t: Q11.20 in the fixed
     * build (dat_fixed.h), dat_real_t in the floating-point builds */
    dat_relpos_t rel_pos[DAT_MAX_NEIGHBORS][DAT_MAX_DIM];
    dat_real_t pos[DAT_MAX_DIM]; /* x_i, m (Algorithm 2 only) */
    dat_real_t vel[DAT_MAX_DIM]; /* v_i, m/s (Algorithm 2 only) */
    dat_real_t r[DAT_MAX_DIM];   /* r_i, m (Algorithm 2 only) */
    dat_real_t vr[DAT_MAX_DIM];  /* v_i^r, m/s (Algorithm 2 only) */
    dat_real_t ar[DAT_MAX_DIM];  /* a_i^r, m/s^2 (both) */
} dat_sensors_t;

/* Caller-owned per-agent state. */
typedef struct {
    dat_config_t cfg;
    dat_real_t inv_eps;               /* 1/boundary_eps, when the boundary layer is on */
    dat_dt_t dt;                      /* the period used by the Euler step (cfg.dt_fine or cfg.dt) */
    dat_real_t upsilon[DAT_MAX_DIM];  /* ups_i(k), the filter state */
    uint32_t step;                    /* k: number of completed dat_step() calls */
    dat_satcount_t saturations;       /* fixed point: saturation events so far */
    /* Phase-1 results kept by dat_filter_output_keep() for dat_step() of the
     * same step k (internal; valid iff keep_valid and keep_step == step). */
    const dat_sensors_t *keep_sensors;
    uint32_t keep_step;
    uint8_t keep_valid;
    dat_satcount_t keep_sat;          /* saturation events of phase 1 */
    dat_real_t keep_y[DAT_MAX_DIM];   /* sum_j (x_i - x_j) */
    dat_real_t keep_ay[DAT_MAX_DIM];  /* alpha * that */
    dat_real_t keep_w[DAT_MAX_DIM];   /* w_i(k) */
} dat_agent_t;

/* Neighbours' filter outputs w_j(k), in the same order as rel_pos. */
typedef dat_real_t dat_neighbor_w_t[DAT_MAX_NEIGHBORS][DAT_MAX_DIM];

/* Checks a configuration; returns DAT_OK or the first violated rule. */
dat_err_t dat_config_validate(const dat_config_t *cfg);

/* Validates cfg, copies it into agent and resets the filter state.
 * Link-time ABI check: dat_init is a macro for a name that spells out the
 * arithmetic, DAT_MAX_NEIGHBORS, DAT_MAX_DIM and (fixed) the formats, e.g.
 * dat_init_fixed_q15_dt31_rp20_n8_d3 (dat_abi.h).  A dat.c built with other
 * settings than the calling file does not define it, so the link fails
 * ("undefined reference to `dat_init_float_n8_d3'") instead of the two
 * disagreeing on sizeof(dat_agent_t) or on what the bits mean.  Call it as
 * dat_init(); a debugger or map file shows the long name. */
#define dat_init DAT_ABI_NAME(dat_init)
dat_err_t dat_init(dat_agent_t *agent, const dat_config_t *cfg);

/* ups_i <- upsilon0, step <- 0, the saturation count <- 0, a kept phase 1
 * dropped (a fresh start with the same configuration). */
void dat_reset(dat_agent_t *agent);

/* Phase 1 of step k: w_i(k), the filter output, from ups_i(k) and this
 * period's relative positions ((vel-free-fil) / (ini-free-fil)).  Pure: the
 * state is not changed.  Returns DAT_ERR_NONFINITE if an input is NaN/Inf.
 * w_i(k) itself is not checked (the cost budget of the M4F step): in
 * float/double an overflowing state can make it +-Inf with finite inputs;
 * the receivers refuse such a FILTER, and dat_step of the same step then
 * refuses its u_i(k) (DAT_ERR_OVERFLOW), so no command with it goes out. */
dat_err_t dat_filter_output(const dat_agent_t *agent, const dat_sensors_t *sensors,
                            dat_real_t w_out[DAT_MAX_DIM]);

/* Phase 1 like dat_filter_output (same w_out, same checks, same result),
 * and it keeps sum_j (x_i - x_j), alpha times that and w_i(k) in the agent,
 * so that dat_step() of the same step k with the same sensors pointer does
 * not recompute them (nor re-check sensors' finiteness): the port calls this
 * and then dat_step().  dat_step() then uses the kept values, i.e. the w_i(k)
 * that was published; the caller must not change *sensors in between. */
dat_err_t dat_filter_output_keep(dat_agent_t *agent, const dat_sensors_t *sensors,
                                 dat_real_t w_out[DAT_MAX_DIM]);

/* Phase 2 of step k: u_i(k) ((vel-free-control) / (ini-free-control)) and
 * ups_i(k+1) by forward Euler of (vel-free-fil-in) / (ini-free-fil-in).
 * neighbor_w holds w_j(k) of the same step k (Algorithm 1; may be NULL for
 * Algorithm 2).  w_out (may be NULL) receives w_i(k).  On error the state is
 * left untouched and u_out is zeroed: DAT_ERR_NONFINITE for a non-finite
 * input, DAT_ERR_OVERFLOW (float/double) for finite inputs whose u_i(k) is
 * not finite, so a DAT_OK step's u_i(k) is always finite.  ups_i(k+1) is not
 * checked (the M4F budget): one that overflowed with a finite u_i(k) makes
 * the next step's u_i refused.  Every call, successful or not, uses
 * up a kept phase 1: the next dat_step runs phase 1 itself unless
 * dat_filter_output_keep is called again. */
dat_err_t dat_step(dat_agent_t *agent, const dat_sensors_t *sensors,
                   const dat_neighbor_w_t *neighbor_w, dat_real_t u_out[DAT_MAX_DIM],
                   dat_real_t w_out[DAT_MAX_DIM]);

/* agent->saturations += n, sticking at UINT32_MAX instead of wrapping (the
 * core adds each step's count so; a port adds its wire conversions' so). */
static inline void dat_add_saturations(dat_agent_t *agent, dat_satcount_t n)
{
    agent->saturations = n > UINT32_MAX - agent->saturations ? UINT32_MAX : agent->saturations + n;
}

/* The count as an int32_t message field (COMMAND's saturations): clamped to
 * INT32_MAX, never negative. */
static inline int32_t dat_saturations_i32(const dat_agent_t *agent)
{
    return agent->saturations > (dat_satcount_t)INT32_MAX ? INT32_MAX : (int32_t)agent->saturations;
}

/* A short static description of an error code (for ports that print). */
const char *dat_strerror(dat_err_t err);

#ifdef __cplusplus
}
#endif

#endif /* DAT_H */
