/* string.h - a stand-in for a freestanding target without a C library
 * (core_build_guards.sh compiles the core for clang --target=avr, whose
 * double is 32 bits; only the declarations dat_scalar.h uses). */
#ifndef GUARDS_STRING_H
#define GUARDS_STRING_H
#include <stddef.h>
void *memcpy(void *dst, const void *src, size_t n);
void *memset(void *dst, int c, size_t n);
#endif
