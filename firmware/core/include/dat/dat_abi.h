/*
 * dat_abi.h - the name of dat_init encodes the build's ABI (included by
 * dat.h, never directly).
 *
 * dat.c and the files that call it must agree on the arithmetic
 * (DAT_ARITH_*), on the limits that decide the structures' layout
 * (DAT_MAX_NEIGHBORS, DAT_MAX_DIM; with the defaults sizeof(dat_agent_t) is
 * 232 B in the double build, 136 B in the float and fixed ones) and, in the fixed build, on the
 * formats (DAT_FIXED_FRAC, DAT_FIXED_DT_FRAC, DAT_FIXED_RELPOS_FRAC: the same
 * bits mean other values).  A mismatch used to link silently and then
 * misbehave.  So dat.h renames dat_init, which every user calls first, to a
 * name that spells all of them out, e.g.
 *     dat_init_fixed_q15_dt31_rp20_n8_d3   (fixed, the defaults)
 *     dat_init_float_n8_d3                 (float, the defaults)
 *     dat_init_double_n8_d3
 * and a dat.c built with other settings than the application has no such
 * symbol: the link fails with "undefined reference to
 * `dat_init_<the application's flavour>'" (nm dat.o shows the other).
 * The source keeps calling dat_init(); a debugger or linker map shows the
 * long name.  The limits may be any preprocessor expressions (the digits
 * are found with #if, not by pasting the macros' text).
 */
#ifndef DAT_ABI_H
#define DAT_ABI_H

#define DAT_ABI_CAT_(a, b) a##b
#define DAT_ABI_XCAT_(a, b) DAT_ABI_CAT_(a, b)
/* two decimal digits (the tens digit empty when 0) */
#define DAT_ABI_NUM_(p) DAT_ABI_XCAT_(p##T_, p##O_)

/* DAT_MAX_NEIGHBORS 1..64, DAT_MAX_DIM 1..3 (dat_config.h) */
#if (DAT_MAX_NEIGHBORS) >= 60
#define DAT_ABI_NT_ 6
#elif (DAT_MAX_NEIGHBORS) >= 50
#define DAT_ABI_NT_ 5
#elif (DAT_MAX_NEIGHBORS) >= 40
#define DAT_ABI_NT_ 4
#elif (DAT_MAX_NEIGHBORS) >= 30
#define DAT_ABI_NT_ 3
#elif (DAT_MAX_NEIGHBORS) >= 20
#define DAT_ABI_NT_ 2
#elif (DAT_MAX_NEIGHBORS) >= 10
#define DAT_ABI_NT_ 1
#else
#define DAT_ABI_NT_
#endif
#if (DAT_MAX_NEIGHBORS) % 10 == 0
#define DAT_ABI_NO_ 0
#elif (DAT_MAX_NEIGHBORS) % 10 == 1
#define DAT_ABI_NO_ 1
#elif (DAT_MAX_NEIGHBORS) % 10 == 2
#define DAT_ABI_NO_ 2
#elif (DAT_MAX_NEIGHBORS) % 10 == 3
#define DAT_ABI_NO_ 3
#elif (DAT_MAX_NEIGHBORS) % 10 == 4
#define DAT_ABI_NO_ 4
#elif (DAT_MAX_NEIGHBORS) % 10 == 5
#define DAT_ABI_NO_ 5
#elif (DAT_MAX_NEIGHBORS) % 10 == 6
#define DAT_ABI_NO_ 6
#elif (DAT_MAX_NEIGHBORS) % 10 == 7
#define DAT_ABI_NO_ 7
#elif (DAT_MAX_NEIGHBORS) % 10 == 8
#define DAT_ABI_NO_ 8
#elif (DAT_MAX_NEIGHBORS) % 10 == 9
#define DAT_ABI_NO_ 9
#endif
#define DAT_ABI_DT_
#if (DAT_MAX_DIM) % 10 == 0
#define DAT_ABI_DO_ 0
#elif (DAT_MAX_DIM) % 10 == 1
#define DAT_ABI_DO_ 1
#elif (DAT_MAX_DIM) % 10 == 2
#define DAT_ABI_DO_ 2
#elif (DAT_MAX_DIM) % 10 == 3
#define DAT_ABI_DO_ 3
#elif (DAT_MAX_DIM) % 10 == 4
#define DAT_ABI_DO_ 4
#elif (DAT_MAX_DIM) % 10 == 5
#define DAT_ABI_DO_ 5
#elif (DAT_MAX_DIM) % 10 == 6
#define DAT_ABI_DO_ 6
#elif (DAT_MAX_DIM) % 10 == 7
#define DAT_ABI_DO_ 7
#elif (DAT_MAX_DIM) % 10 == 8
#define DAT_ABI_DO_ 8
#elif (DAT_MAX_DIM) % 10 == 9
#define DAT_ABI_DO_ 9
#endif

#if defined(DAT_ARITH_FIXED)
/* DAT_FIXED_FRAC 8..24, DAT_FIXED_DT_FRAC and DAT_FIXED_RELPOS_FRAC 8..31 (dat_fixed.h) */
#if (DAT_FIXED_FRAC) >= 20
#define DAT_ABI_QT_ 2
#elif (DAT_FIXED_FRAC) >= 10
#define DAT_ABI_QT_ 1
#else
#define DAT_ABI_QT_
#endif
#if (DAT_FIXED_FRAC) % 10 == 0
#define DAT_ABI_QO_ 0
#elif (DAT_FIXED_FRAC) % 10 == 1
#define DAT_ABI_QO_ 1
#elif (DAT_FIXED_FRAC) % 10 == 2
#define DAT_ABI_QO_ 2
#elif (DAT_FIXED_FRAC) % 10 == 3
#define DAT_ABI_QO_ 3
#elif (DAT_FIXED_FRAC) % 10 == 4
#define DAT_ABI_QO_ 4
#elif (DAT_FIXED_FRAC) % 10 == 5
#define DAT_ABI_QO_ 5
#elif (DAT_FIXED_FRAC) % 10 == 6
#define DAT_ABI_QO_ 6
#elif (DAT_FIXED_FRAC) % 10 == 7
#define DAT_ABI_QO_ 7
#elif (DAT_FIXED_FRAC) % 10 == 8
#define DAT_ABI_QO_ 8
#elif (DAT_FIXED_FRAC) % 10 == 9
#define DAT_ABI_QO_ 9
#endif
#if (DAT_FIXED_DT_FRAC) >= 30
#define DAT_ABI_TT_ 3
#elif (DAT_FIXED_DT_FRAC) >= 20
#define DAT_ABI_TT_ 2
#elif (DAT_FIXED_DT_FRAC) >= 10
#define DAT_ABI_TT_ 1
#else
#define DAT_ABI_TT_
#endif
#if (DAT_FIXED_DT_FRAC) % 10 == 0
#define DAT_ABI_TO_ 0
#elif (DAT_FIXED_DT_FRAC) % 10 == 1
#define DAT_ABI_TO_ 1
#elif (DAT_FIXED_DT_FRAC) % 10 == 2
#define DAT_ABI_TO_ 2
#elif (DAT_FIXED_DT_FRAC) % 10 == 3
#define DAT_ABI_TO_ 3
#elif (DAT_FIXED_DT_FRAC) % 10 == 4
#define DAT_ABI_TO_ 4
#elif (DAT_FIXED_DT_FRAC) % 10 == 5
#define DAT_ABI_TO_ 5
#elif (DAT_FIXED_DT_FRAC) % 10 == 6
#define DAT_ABI_TO_ 6
#elif (DAT_FIXED_DT_FRAC) % 10 == 7
#define DAT_ABI_TO_ 7
#elif (DAT_FIXED_DT_FRAC) % 10 == 8
#define DAT_ABI_TO_ 8
#elif (DAT_FIXED_DT_FRAC) % 10 == 9
#define DAT_ABI_TO_ 9
#endif
#if (DAT_FIXED_RELPOS_FRAC) >= 30
#define DAT_ABI_RT_ 3
#elif (DAT_FIXED_RELPOS_FRAC) >= 20
#define DAT_ABI_RT_ 2
#elif (DAT_FIXED_RELPOS_FRAC) >= 10
#define DAT_ABI_RT_ 1
#else
#define DAT_ABI_RT_
#endif
#if (DAT_FIXED_RELPOS_FRAC) % 10 == 0
#define DAT_ABI_RO_ 0
#elif (DAT_FIXED_RELPOS_FRAC) % 10 == 1
#define DAT_ABI_RO_ 1
#elif (DAT_FIXED_RELPOS_FRAC) % 10 == 2
#define DAT_ABI_RO_ 2
#elif (DAT_FIXED_RELPOS_FRAC) % 10 == 3
#define DAT_ABI_RO_ 3
#elif (DAT_FIXED_RELPOS_FRAC) % 10 == 4
#define DAT_ABI_RO_ 4
#elif (DAT_FIXED_RELPOS_FRAC) % 10 == 5
#define DAT_ABI_RO_ 5
#elif (DAT_FIXED_RELPOS_FRAC) % 10 == 6
#define DAT_ABI_RO_ 6
#elif (DAT_FIXED_RELPOS_FRAC) % 10 == 7
#define DAT_ABI_RO_ 7
#elif (DAT_FIXED_RELPOS_FRAC) % 10 == 8
#define DAT_ABI_RO_ 8
#elif (DAT_FIXED_RELPOS_FRAC) % 10 == 9
#define DAT_ABI_RO_ 9
#endif
#define DAT_ABI_ARITH_                                                                        \
    DAT_ABI_XCAT_(DAT_ABI_XCAT_(DAT_ABI_XCAT_(_fixed_q, DAT_ABI_NUM_(DAT_ABI_Q)),             \
                                DAT_ABI_XCAT_(_dt, DAT_ABI_NUM_(DAT_ABI_T))),                 \
                  DAT_ABI_XCAT_(_rp, DAT_ABI_NUM_(DAT_ABI_R)))
#elif defined(DAT_ARITH_FLOAT)
#define DAT_ABI_ARITH_ _float
#else
#define DAT_ABI_ARITH_ _double
#endif

#define DAT_ABI_SUFFIX_                                                                       \
    DAT_ABI_XCAT_(DAT_ABI_XCAT_(DAT_ABI_ARITH_, DAT_ABI_XCAT_(_n, DAT_ABI_NUM_(DAT_ABI_N))),  \
                  DAT_ABI_XCAT_(_d, DAT_ABI_NUM_(DAT_ABI_D)))
/* DAT_ABI_NAME(dat_init) = dat_init_double_n8_d3 etc. */
#define DAT_ABI_NAME(base) DAT_ABI_XCAT_(base, DAT_ABI_SUFFIX_)

#endif /* DAT_ABI_H */
