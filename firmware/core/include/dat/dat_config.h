/*
 * dat_config.h - compile-time limits of the firmware core.
 *
 * lwIP-style: a user configuration header may be included first
 * (-DDAT_USER_CONFIG='"my_dat_config.h"'); every limit not set there gets
 * its default here.
 */
#ifndef DAT_CONFIG_H
#define DAT_CONFIG_H

#ifdef DAT_USER_CONFIG
#include DAT_USER_CONFIG
#endif

/* Largest dimension p of positions/velocities. */
#ifndef DAT_MAX_DIM
#define DAT_MAX_DIM 3
#endif

/* Largest number of neighbours |N_i| of one agent. */
#ifndef DAT_MAX_NEIGHBORS
#define DAT_MAX_NEIGHBORS 8
#endif

#if DAT_MAX_DIM < 1 || DAT_MAX_DIM > 3
#error "DAT_MAX_DIM must be 1..3"
#endif
#if DAT_MAX_NEIGHBORS < 1 || DAT_MAX_NEIGHBORS > 64
#error "DAT_MAX_NEIGHBORS must be 1..64"
#endif

#endif /* DAT_CONFIG_H */
