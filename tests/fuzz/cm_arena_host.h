/*
 * cm_arena_host.h - forced in (-include) when the lcm-gen C code is compiled
 * for the fuzz_cm_link harness: sends the decoders' malloc/free to the host
 * stand-in of the Cortex-M port's LCM arena (fuzz_cm_link.c), as the
 * firmware's -Wl,--wrap=malloc,--wrap=free does on the target.
 */
#include <stdlib.h>
void *fuzz_cm_arena_malloc(size_t size);
void fuzz_cm_arena_free(void *ptr);
#define malloc(s) fuzz_cm_arena_malloc(s)
#define free(p) fuzz_cm_arena_free(p)
