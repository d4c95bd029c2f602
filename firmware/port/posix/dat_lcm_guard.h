/*
 * dat_lcm_guard.h - shape checks to run on a received buffer BEFORE handing it
 * to an lcm-gen 1.3.1 C decoder of a message with variable-length fields.
 *
 * Why (found by the libFuzzer harnesses, docs/fuzzing.md): the generated
 * decoders
 *   - malloc() each variable-length field as soon as its count is read, and on
 *     a later failure (truncated data) return -1 WITHOUT freeing: the caller
 *     cannot clean up (the rest of the struct is uninitialised), so every
 *     truncated dat_sensor_t / dat_hello_t / dat_event_t leaks;
 *   - pass a negative count straight to malloc (sizeof(int32_t) * -1 is about
 *     2^64): NULL with glibc, an abort under ASan (SAN=1 builds);
 *   - malloc() a string's wire length (up to 2^31) and never check that the
 *     string ends in '\0': strcmp()/printf("%s") on a decoded string then
 *     read past the heap block (length 0 gives a 0-byte block).
 * When the check below passes, every count and string length in the buffer
 * is consistent with its size, so the decoder can only fail on the type hash,
 * which it checks before allocating anything, and every string is
 * terminated.  A buffer that fails the check is rejected as a decode error.
 *
 * Layouts (big-endian, after the 8-byte type hash), from the .lcm files in lcm_types/:
 *   dat_sensor_t: run 4, step 8, t 8, agent 4, dim 1, num_neighbors 1,
 *                 neighbor 4n, rel_pos 24n, pos/vel/r/vr/ar 5*24
 *   dat_hello_t:  run 4, agent 4, pid 4, algorithm 1, dim 1, num_neighbors 1,
 *                 neighbor 4n, string arith
 *   dat_event_t:  run 4, step 8, string kind, string reason
 *   string:       int32 length L (including the '\0'), then L bytes
 * Header-only, no allocation; usable by the agent, the plant and the tests.
 */
#ifndef DAT_LCM_GUARD_H
#define DAT_LCM_GUARD_H

#include <stddef.h>
#include <stdint.h>

#define DAT_LCM_HASH_LEN 8u

/* Reads the int8 at buf[off]; 1 if off < len. */
static inline int dat_lcm_guard_i8_(const uint8_t *buf, size_t len, size_t off, int *v)
{
    if (off >= len) {
        return 0;
    }
    *v = (int)(int8_t)buf[off];
    return 1;
}

/* Checks one string at *pos (length field, bytes, final '\0'); advances *pos. */
static inline int dat_lcm_guard_string_(const uint8_t *buf, size_t len, size_t *pos)
{
    if (*pos > len || len - *pos < 4u) {
        return 0;
    }
    const uint32_t l = ((uint32_t)buf[*pos] << 24) | ((uint32_t)buf[*pos + 1] << 16) |
                       ((uint32_t)buf[*pos + 2] << 8) | (uint32_t)buf[*pos + 3];
    *pos += 4u;
    if (l < 1u || l > 0x7fffffffu || (size_t)l > len - *pos || buf[*pos + l - 1u] != 0u) {
        return 0;
    }
    *pos += l;
    return 1;
}

/* dat_sensor_t: 1 if len is exactly the size the buffer's num_neighbors
 * implies and 0 <= num_neighbors <= max_neighbors. */
static inline int dat_lcm_sensor_ok(const uint8_t *buf, size_t len, int max_neighbors)
{
    int n;
    if (!dat_lcm_guard_i8_(buf, len, DAT_LCM_HASH_LEN + 25u, &n) || n < 0 || n > max_neighbors) {
        return 0;
    }
    return len == DAT_LCM_HASH_LEN + 26u + 28u * (size_t)n + 120u;
}

/* dat_hello_t: counts in range, the string well formed, nothing after it. */
static inline int dat_lcm_hello_ok(const uint8_t *buf, size_t len, int max_neighbors)
{
    int n;
    if (!dat_lcm_guard_i8_(buf, len, DAT_LCM_HASH_LEN + 14u, &n) || n < 0 || n > max_neighbors) {
        return 0;
    }
    size_t pos = DAT_LCM_HASH_LEN + 15u + 4u * (size_t)n;
    if (pos > len || !dat_lcm_guard_string_(buf, len, &pos)) {
        return 0;
    }
    return pos == len;
}

/* dat_event_t: both strings well formed, nothing after them. */
static inline int dat_lcm_event_ok(const uint8_t *buf, size_t len)
{
    size_t pos = DAT_LCM_HASH_LEN + 12u;
    if (pos > len || !dat_lcm_guard_string_(buf, len, &pos) || !dat_lcm_guard_string_(buf, len, &pos)) {
        return 0;
    }
    return pos == len;
}

#endif /* DAT_LCM_GUARD_H */
