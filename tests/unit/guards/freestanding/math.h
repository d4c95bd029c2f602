/* math.h - a stand-in for a freestanding target without a C library (see
 * string.h here; only NAN, which dat_fixed.h uses). */
#ifndef GUARDS_MATH_H
#define GUARDS_MATH_H
#define NAN (__builtin_nanf(""))
#endif
