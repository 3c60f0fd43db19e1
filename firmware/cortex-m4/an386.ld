/*
 * an386.ld -- linker script for the Arm MPS2+ AN386 (Cortex-M4F) as QEMU models it
 * (qemu-system-arm -M mps2-an386), and for the AN385 (Cortex-M3, -M mps2-an385), whose map is the same:
 *     0x00000000  4 MB  ZBT SSRAM1: code and read-only data; QEMU's -kernel loads the ELF here,
 *                       the core reads SP and the reset vector from 0x0 (VTOR = 0)
 *     0x20000000  4 MB  ZBT SSRAM2/3: data, bss, heap (growing up) and the main stack (growing
 *                       down from the top)
 *     0x21000000 16 MB  PSRAM: section .psram (NOLOAD, not zeroed by startup.c), for large buffers
 *                       that a program writes before it reads them (the PIL harness's records)
 * Used with startup.c (vector table, reset handler) and newlib nano + rdimon (semihosting):
 *     --specs=nano.specs --specs=rdimon.specs -nostartfiles -T an386.ld
 * rdimon's _sbrk needs `end` (the heap grows from there towards the stack pointer).
 */
MEMORY
{
    CODE (rx)  : ORIGIN = 0x00000000, LENGTH = 4M
    RAM  (rwx) : ORIGIN = 0x20000000, LENGTH = 4M
    PSRAM (rw) : ORIGIN = 0x21000000, LENGTH = 16M
}

ENTRY(Reset_Handler)

/* Bytes kept free for the main stack below the top of RAM; the heap may not grow into them. */
__stack_size = DEFINED(__stack_size) ? __stack_size : 0x10000;

SECTIONS
{
    .text :
    {
        KEEP(*(.isr_vector))
        *(.text .text.* .gnu.linkonce.t.*)
        *(.glue_7 .glue_7t .vfp11_veneer .v4_bx)
        *(.rodata .rodata.* .gnu.linkonce.r.*)
        . = ALIGN(4);
        KEEP(*(.init))
        KEEP(*(.fini))
        . = ALIGN(4);
        __preinit_array_start = .;
        KEEP(*(.preinit_array))
        __preinit_array_end = .;
        __init_array_start = .;
        KEEP(*(SORT(.init_array.*)))
        KEEP(*(.init_array))
        __init_array_end = .;
        __fini_array_start = .;
        KEEP(*(SORT(.fini_array.*)))
        KEEP(*(.fini_array))
        __fini_array_end = .;
        . = ALIGN(4);
    } > CODE

    .ARM.extab : { *(.ARM.extab* .gnu.linkonce.armextab.*) } > CODE
    .ARM.exidx :
    {
        __exidx_start = .;
        *(.ARM.exidx* .gnu.linkonce.armexidx.*)
        __exidx_end = .;
    } > CODE

    . = ALIGN(4);
    __etext = .;

    /* Initialised data: stored after the code (LMA), copied to RAM (VMA) by Reset_Handler. */
    .data : AT (__etext)
    {
        . = ALIGN(4);
        __data_start__ = .;
        *(.data .data.* .gnu.linkonce.d.*)
        . = ALIGN(4);
        __data_end__ = .;
    } > RAM
    __data_load__ = LOADADDR(.data);

    .bss (NOLOAD) :
    {
        . = ALIGN(4);
        __bss_start__ = .;
        *(.bss .bss.* .gnu.linkonce.b.*)
        *(COMMON)
        . = ALIGN(8);
        __bss_end__ = .;
    } > RAM

    . = ALIGN(8);
    end = .;                 /* start of the heap (newlib _sbrk) */
    __end__ = .;

    __stack_top = ORIGIN(RAM) + LENGTH(RAM);
    __stack_limit = __stack_top - __stack_size;
    ASSERT(end <= __stack_limit, "an386.ld: data + bss leave no room for the stack")

    .psram (NOLOAD) :
    {
        . = ALIGN(8);
        *(.psram .psram.*)
    } > PSRAM

    /DISCARD/ : { *(.note.GNU-stack) }
}
