/*
 * startup_cm.c - reset and exception entry for Cortex-M3 / Cortex-M4F.
 *
 * Reset_Handler: enable the FPU (M4F builds, before any floating-point
 * instruction can run), copy .data from its load image in flash, zero .bss,
 * paint the unused stack with a pattern (so the test images can report the
 * stack high-water mark), then call main().  No C library start-up
 * (-nostartfiles): the firmware has no constructors and no heap.
 */
#include <stdint.h>

#include "cm_regs.h"
#include "dat_cm.h"

extern uint32_t __data_load[], __data_start[], __data_end[];
extern uint32_t __bss_start[], __bss_end[];
extern uint32_t __stack_bottom[], __stack_top[];

int main(void);
void Reset_Handler(void);
void Default_Handler(void);

#define CM_STACK_PAINT 0xA5C3A5C3u

/* Exception handlers: weak aliases, so a port file overrides only what it uses. */
void NMI_Handler(void) __attribute__((weak, alias("Default_Handler")));
void HardFault_Handler(void) __attribute__((weak, alias("Default_Handler")));
void MemManage_Handler(void) __attribute__((weak, alias("Default_Handler")));
void BusFault_Handler(void) __attribute__((weak, alias("Default_Handler")));
void UsageFault_Handler(void) __attribute__((weak, alias("Default_Handler")));
void SVC_Handler(void) __attribute__((weak, alias("Default_Handler")));
void DebugMon_Handler(void) __attribute__((weak, alias("Default_Handler")));
void PendSV_Handler(void) __attribute__((weak, alias("Default_Handler")));
void SysTick_Handler(void) __attribute__((weak, alias("Default_Handler")));
void UART0RX_Handler(void) __attribute__((weak, alias("Default_Handler")));

typedef void (*cm_handler_t)(void);

/* 16 system vectors + the first 16 MPS2 interrupts (IRQ 0 = UART0 RX). */
typedef struct {
    uint32_t *initial_sp;
    cm_handler_t vector[15 + 16];
} cm_vector_table_t;

__attribute__((section(".isr_vector"), used))
const cm_vector_table_t cm_vector_table = {
    .initial_sp = __stack_top,
    .vector = {
        Reset_Handler, NMI_Handler, HardFault_Handler, MemManage_Handler,
        BusFault_Handler, UsageFault_Handler, 0, 0, 0, 0,
        SVC_Handler, DebugMon_Handler, 0, PendSV_Handler, SysTick_Handler,
        /* IRQ 0.. */
        UART0RX_Handler, Default_Handler, Default_Handler, Default_Handler,
        Default_Handler, Default_Handler, Default_Handler, Default_Handler,
        Default_Handler, Default_Handler, Default_Handler, Default_Handler,
        Default_Handler, Default_Handler, Default_Handler, Default_Handler,
    },
};

/* The port's fault policy; the test images override it to report and exit. */
__attribute__((weak)) void dat_cm_fault(uint32_t exception_number)
{
    (void)exception_number;
    for (;;) {
        cm_wfi();
    }
}

void Default_Handler(void)
{
    uint32_t ipsr;
    __asm volatile("mrs %0, ipsr" : "=r"(ipsr));
    dat_cm_fault(ipsr & 0x1FFu);
}

void Reset_Handler(void)
{
#if defined(__ARM_FP)
    /* CP10 and CP11 full access (ARMv7-M B3.2.20): the FPU is off at reset. */
    SCB_CPACR |= (0xFu << 20);
    cm_dsb_isb();
#endif
    for (volatile uint32_t *src = __data_load, *dst = __data_start; dst < __data_end;) {
        *dst++ = *src++;
    }
    for (volatile uint32_t *dst = __bss_start; dst < __bss_end;) {
        *dst++ = 0u;
    }
    /* Paint the stack below the current frame (64 bytes of margin). */
    const uint32_t sp = cm_get_sp() - 64u;
    for (volatile uint32_t *p = __stack_bottom; (uint32_t)p < sp;) {
        *p++ = CM_STACK_PAINT;
    }
    (void)main();
    for (;;) {
        cm_wfi();
    }
}

uint32_t dat_cm_stack_size(void)
{
    return (uint32_t)((uintptr_t)__stack_top - (uintptr_t)__stack_bottom);
}

uint32_t dat_cm_stack_used(void)
{
    const uint32_t *p = __stack_bottom;
    while (p < __stack_top && *p == CM_STACK_PAINT) {
        ++p;
    }
    return (uint32_t)((uintptr_t)__stack_top - (uintptr_t)p);
}
