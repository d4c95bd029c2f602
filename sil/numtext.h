/* numtext.h - the shapes of the numbers the SIL reads from text (scenario
 * files, command-line options, --faults), in one place (host only).
 *
 * Decimal only, nothing around them: strtod also reads hexadecimal (0x10,
 * 0x1p-10), inf, nan and leading blanks, strtol a '+' and leading blanks.
 * Header-only (static inline) because the programs that parse scenarios
 * (scenario.c) and faults (transport.c) are also built without sil_util.c. */
#ifndef SIL_NUMTEXT_H
#define SIL_NUMTEXT_H

#include <ctype.h>
#include <stddef.h>
#include <stdlib.h>

/* Length of the decimal number s starts with, 0 if it starts with none:
 * [+-] digits [. [digits]] or [+-] . digits, then [eE [+-] digits] (an 'e'
 * not followed by digits is not part of it, as strtod reads it). */
static inline size_t sil_decimal_span(const char *s)
{
    const char *p = s + (*s == '+' || *s == '-');
    int digits = 0;
    while (isdigit((unsigned char)*p)) {
        p++, digits++;
    }
    if (*p == '.') {
        p++;
        while (isdigit((unsigned char)*p)) {
            p++, digits++;
        }
    }
    if (!digits) {
        return 0;
    }
    const char *e = p;
    if (*e == 'e' || *e == 'E') {
        e++;
        e += *e == '+' || *e == '-';
        if (isdigit((unsigned char)*e)) {
            while (isdigit((unsigned char)*e)) {
                e++;
            }
            p = e;
        }
    }
    return (size_t)(p - s);
}

/* 1 if all of s is one decimal number (sil_decimal_span). */
static inline int sil_is_decimal(const char *s)
{
    const size_t n = sil_decimal_span(s);
    return n > 0 && s[n] == '\0';
}

/* strtol for an optional '-' and decimal digits, nothing before them.  Not
 * such a number: *end = s and 0 (errno untouched); else as strtol (base 10;
 * the caller zeroes errno to see ERANGE). */
static inline long sil_strtol_digits(const char *s, char **end)
{
    if (!isdigit((unsigned char)s[*s == '-'])) {
        *end = (char *)s;
        return 0;
    }
    return strtol(s, end, 10);
}

#endif
