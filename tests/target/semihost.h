/*
 * semihost.h - ARM semihosting for the QEMU test images: console output
 * (SYS_WRITE0) and the exit status (SYS_EXIT_EXTENDED), which QEMU turns
 * into its own process exit code and so into make's pass/fail.
 */
#ifndef SEMIHOST_H
#define SEMIHOST_H

#include <stdint.h>

void sh_puts(const char *s);
void sh_put_u32(uint32_t v);
void sh_put_i32(int32_t v);
void sh_put_hex32(uint32_t v);
/* SYS_EXIT_EXTENDED with ADP_Stopped_ApplicationExit and the given code. */
__attribute__((noreturn)) void sh_exit(uint32_t code);

#endif /* SEMIHOST_H */
