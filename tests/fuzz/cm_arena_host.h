/*
 * cm_arena_host.h - forced in (-include) when the lcm-gen C code is compiled
 * for a host build of the Cortex-M task (the fuzz_cm_link harness,
 * tests/unit/test_ports.c): sends the decoders' malloc/free to the port's own
 * LCM arena (firmware/port/cortex-m/lcm_arena.c, linked in), as the
 * firmware's -Wl,--wrap=malloc,--wrap=free does on the target.
 */
#include <stdlib.h>
void *__wrap_malloc(size_t size);
void __wrap_free(void *ptr);
#define malloc(s) __wrap_malloc(s)
#define free(p) __wrap_free(p)
