/*
 * startup.c -- vector table, reset handler and fault handlers for a Cortex-M4F on the Arm MPS2+
 * AN386 (QEMU: -M mps2-an386), or a Cortex-M3 on the AN385 (-M mps2-an385, built with
 * -mcpu=cortex-m3 -mfloat-abi=soft), linked with an386.ld and newlib nano + rdimon (semihosting):
 *
 *     arm-none-eabi-gcc -mcpu=cortex-m4 -mthumb -mfpu=fpv4-sp-d16 -mfloat-abi=hard ... \
 *         --specs=nano.specs --specs=rdimon.specs -nostartfiles -T an386.ld startup.c main.c
 *
 * newlib's own rdimon startup (crt0) does not work on this board: it expects to be loaded at
 * 0x8000 without a vector table and takes its stack from a semihosting call QEMU answers with
 * unusable addresses. This file replaces it:
 *   Reset_Handler: enables the FPU when built for one (CPACR, before any floating-point
 *   instruction can run), copies .data, zeroes .bss, enables the configurable fault exceptions
 *   and the divide-by-zero trap, opens the semihosting console (initialise_monitor_handles), runs the C init arrays, then
 *   exit(main()) -- main's return value becomes QEMU's exit status.
 *   Every fault / NMI / unexpected interrupt prints a diagnosis on the semihosting console and
 *   ends the program with exit status 128 + exception number (NMI 130, HardFault 131,
 *   MemManage 132, BusFault 133, UsageFault 134, ...): a crash can never look like a pass.
 * The handlers are weak: a firmware overrides e.g. SysTick_Handler by defining it.
 */
#include <stddef.h>
#include <stdint.h>
#include <stdlib.h>

int main(void);
extern void initialise_monitor_handles(void);

/* Symbols of an386.ld. */
extern uint32_t __stack_top;
extern uint32_t __data_start__, __data_end__, __data_load__;
extern uint32_t __bss_start__, __bss_end__;
extern void (*__preinit_array_start[])(void);
extern void (*__preinit_array_end[])(void);
extern void (*__init_array_start[])(void);
extern void (*__init_array_end[])(void);

void Reset_Handler(void);
void startup_fault_entry(void);
void startup_fault_report(const uint32_t *frame, uint32_t exc_return);

#define SCB_CPACR (*(volatile uint32_t *)0xE000ED88u)
#define SCB_SHCSR (*(volatile uint32_t *)0xE000ED24u)
#define SCB_CCR   (*(volatile uint32_t *)0xE000ED14u)
#define SCB_CFSR  (*(volatile uint32_t *)0xE000ED28u)
#define SCB_HFSR  (*(volatile uint32_t *)0xE000ED2Cu)
#define SCB_MMFAR (*(volatile uint32_t *)0xE000ED34u)
#define SCB_BFAR  (*(volatile uint32_t *)0xE000ED38u)

#define SHCSR_MEMFAULTENA (1u << 16)
#define SHCSR_BUSFAULTENA (1u << 17)
#define SHCSR_USGFAULTENA (1u << 18)
#define CCR_DIV_0_TRP     (1u << 4)

/* ---- semihosting, used directly by the fault path (independent of newlib's state) ---- */

#define SH_SYS_WRITE0        0x04u
#define SH_SYS_EXIT          0x18u
#define SH_SYS_EXIT_EXTENDED 0x20u
#define ADP_Stopped_ApplicationExit     0x20026u
#define ADP_Stopped_RunTimeErrorUnknown 0x20023u

static uint32_t semihost(uint32_t op, const void *arg)
{
    register uint32_t r0 __asm__("r0") = op;
    register const void *r1 __asm__("r1") = arg;
    __asm__ volatile("bkpt 0xab" : "+r"(r0) : "r"(r1) : "memory");
    return r0;
}

static void startup_exit_failure(uint32_t code)
{
    const uint32_t block[2] = {ADP_Stopped_ApplicationExit, code};
    semihost(SH_SYS_EXIT_EXTENDED, block);                        /* QEMU exits with `code` */
    semihost(SH_SYS_EXIT, (const void *)ADP_Stopped_RunTimeErrorUnknown);  /* exits with 1 */
    for (;;) {
    }
}

/* ---- reset ---- */

static void startup_c(void) __attribute__((noreturn, noinline, used));
static void startup_c(void)
{
    uint32_t *dst;
    const uint32_t *src;
    size_t i, n;

    for (src = &__data_load__, dst = &__data_start__; dst < &__data_end__;) {
        *dst++ = *src++;
    }
    for (dst = &__bss_start__; dst < &__bss_end__;) {
        *dst++ = 0u;
    }
    /* Report MemManage / BusFault / UsageFault as themselves rather than as HardFault, and trap
     * an integer division by zero instead of silently returning 0. */
    SCB_SHCSR |= SHCSR_MEMFAULTENA | SHCSR_BUSFAULTENA | SHCSR_USGFAULTENA;
    SCB_CCR |= CCR_DIV_0_TRP;
    __asm__ volatile("dsb\n\tisb" ::: "memory");

    initialise_monitor_handles();

    n = (size_t)(__preinit_array_end - __preinit_array_start);
    for (i = 0; i < n; ++i) {
        __preinit_array_start[i]();
    }
    n = (size_t)(__init_array_end - __init_array_start);
    for (i = 0; i < n; ++i) {
        __init_array_start[i]();
    }
    exit(main());
}

/* The first code to run. Written in assembly so that no floating-point instruction (the
 * compiler may use s-registers, e.g. to spill) can execute before CPACR grants CP10/CP11. */
__attribute__((naked, noreturn)) void Reset_Handler(void)
{
    __asm__ volatile(
#if defined(__ARM_FP)               /* built for an FPU (the M4F); a soft-float build has none to enable */
        "ldr   r0, =0xE000ED88   \n\t"  /* CPACR */
        "ldr   r1, [r0]          \n\t"
        "orr   r1, r1, #(0xF << 20) \n\t"  /* CP10, CP11: full access */
        "str   r1, [r0]          \n\t"
        "dsb                     \n\t"
        "isb                     \n\t"
#endif
        "ldr   r0, =__stack_top  \n\t"  /* also when entered by a debugger, not through reset */
        "mov   sp, r0            \n\t"
        "b     startup_c         \n\t"
        ".ltorg                  \n\t");
}

/* ---- faults ---- */

static char *put_str(char *p, const char *s)
{
    while (*s != '\0') {
        *p++ = *s++;
    }
    return p;
}

static char *put_hex(char *p, uint32_t v)
{
    int k;
    *p++ = '0';
    *p++ = 'x';
    for (k = 28; k >= 0; k -= 4) {
        *p++ = "0123456789abcdef"[(v >> k) & 0xFu];
    }
    return p;
}

static char *put_dec(char *p, uint32_t v)
{
    char tmp[10];
    int n = 0;
    do {
        tmp[n++] = (char)('0' + v % 10u);
        v /= 10u;
    } while (v != 0u);
    while (n > 0) {
        *p++ = tmp[--n];
    }
    return p;
}

/* All fault vectors come here: pass the stacked exception frame (MSP or PSP, from EXC_RETURN
 * bit 2) and EXC_RETURN to the C reporter. */
__attribute__((naked)) void startup_fault_entry(void)
{
    __asm__ volatile(
        "tst   lr, #4            \n\t"
        "ite   eq                \n\t"
        "mrseq r0, msp           \n\t"
        "mrsne r0, psp           \n\t"
        "mov   r1, lr            \n\t"
        "b     startup_fault_report \n\t");
}

void startup_fault_report(const uint32_t *frame, uint32_t exc_return)
{
    static char msg[320];
    static const char *const names[16] = {
        "?", "Reset", "NMI", "HardFault", "MemManage", "BusFault", "UsageFault", "?",
        "?", "?", "?", "SVCall", "DebugMonitor", "?", "PendSV", "SysTick",
    };
    uint32_t ipsr;
    char *p = msg;
    __asm__ volatile("mrs %0, ipsr" : "=r"(ipsr));
    ipsr &= 0x1FFu;

    p = put_str(p, "\n*** FAULT: ");
    if (ipsr < 16u) {
        p = put_str(p, names[ipsr]);
    } else {
        p = put_str(p, "IRQ");
        p = put_dec(p, ipsr - 16u);
    }
    p = put_str(p, " (exception ");
    p = put_dec(p, ipsr);
    p = put_str(p, ") pc=");
    p = put_hex(p, frame[6]);
    p = put_str(p, " lr=");
    p = put_hex(p, frame[5]);
    p = put_str(p, " xpsr=");
    p = put_hex(p, frame[7]);
    p = put_str(p, " sp=");
    p = put_hex(p, (uint32_t)(uintptr_t)frame);
    p = put_str(p, " exc_return=");
    p = put_hex(p, exc_return);
    p = put_str(p, "\n*** CFSR=");
    p = put_hex(p, SCB_CFSR);
    p = put_str(p, " HFSR=");
    p = put_hex(p, SCB_HFSR);
    p = put_str(p, " MMFAR=");
    p = put_hex(p, SCB_MMFAR);
    p = put_str(p, " BFAR=");
    p = put_hex(p, SCB_BFAR);
    p = put_str(p, "\n*** exit status ");
    p = put_dec(p, 128u + ipsr);
    p = put_str(p, "\n");
    *p = '\0';
    semihost(SH_SYS_WRITE0, msg);
    startup_exit_failure(128u + ipsr);
}

void Default_Handler(void) __attribute__((alias("startup_fault_entry")));
void NMI_Handler(void) __attribute__((weak, alias("startup_fault_entry")));
void HardFault_Handler(void) __attribute__((weak, alias("startup_fault_entry")));
void MemManage_Handler(void) __attribute__((weak, alias("startup_fault_entry")));
void BusFault_Handler(void) __attribute__((weak, alias("startup_fault_entry")));
void UsageFault_Handler(void) __attribute__((weak, alias("startup_fault_entry")));
void SVC_Handler(void) __attribute__((weak, alias("startup_fault_entry")));
void DebugMon_Handler(void) __attribute__((weak, alias("startup_fault_entry")));
void PendSV_Handler(void) __attribute__((weak, alias("startup_fault_entry")));
void SysTick_Handler(void) __attribute__((weak, alias("startup_fault_entry")));

/* 16 system exceptions + 96 external interrupts (more than the AN386 NVIC has); none is enabled,
 * so any that fires is unexpected and ends the program as a fault. */
#define STARTUP_N_IRQ 96
typedef void (*startup_vector)(void);

__attribute__((section(".isr_vector"), used))
const startup_vector startup_vectors[16 + STARTUP_N_IRQ] = {
    (startup_vector)(uintptr_t)&__stack_top,  /* initial main stack pointer */
    Reset_Handler,
    NMI_Handler,
    HardFault_Handler,
    MemManage_Handler,
    BusFault_Handler,
    UsageFault_Handler,
    0, 0, 0, 0,                               /* reserved */
    SVC_Handler,
    DebugMon_Handler,
    0,                                        /* reserved */
    PendSV_Handler,
    SysTick_Handler,
    [16 ... 16 + STARTUP_N_IRQ - 1] = Default_Handler,
};
