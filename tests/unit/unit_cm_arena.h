/*
 * unit_cm_arena.h - forced in (-include) when lcm-gen's C code is compiled
 * for tests/unit/test_ports.c: sends the decoders' malloc/free to the test's
 * host stand-in of the Cortex-M port's LCM arena (lcm_arena.c, reset per
 * message by the task), as the firmware's -Wl,--wrap=malloc,--wrap=free does
 * on the target.
 */
#include <stdlib.h>
void *unit_cm_arena_malloc(size_t size);
void unit_cm_arena_free(void *ptr);
#define malloc(s) unit_cm_arena_malloc(s)
#define free(p) unit_cm_arena_free(p)
