/* STM32H7B3: 2 MiB flash, 128 KiB DTCM (data, bss, stack), 1 MiB AXI SRAM (the SLAM arena),
 * 128 KiB AHB SRAM (profile-slot bring-up backend, not cleared at reset). */
ENTRY(Reset_Handler)

MEMORY
{
    FLASH (rx)   : ORIGIN = 0x08000000, LENGTH = 2048K
    DTCM (rw)    : ORIGIN = 0x20000000, LENGTH = 128K
    AXISRAM (rw) : ORIGIN = 0x24000000, LENGTH = 1024K
    AHBSRAM (rw) : ORIGIN = 0x30000000, LENGTH = 128K
}

_estack = ORIGIN(DTCM) + LENGTH(DTCM);
_min_stack = 16K;

SECTIONS
{
    .isr_vector : { KEEP(*(.isr_vector)) } > FLASH
    .text : { *(.text*) *(.rodata*) . = ALIGN(8); } > FLASH
    .ARM.exidx : { *(.ARM.exidx*) } > FLASH
    _sidata = LOADADDR(.data);
    .data : { . = ALIGN(8); _sdata = .; *(.data*) . = ALIGN(8); _edata = .; } > DTCM AT > FLASH
    .bss (NOLOAD) : { . = ALIGN(8); _sbss = .; *(.bss*) *(COMMON) . = ALIGN(8); _ebss = .; } > DTCM
    .stack_check (NOLOAD) : { . = ALIGN(8); . = . + _min_stack; } > DTCM
    .arena (NOLOAD) : { *(.arena) } > AXISRAM
    .noinit (NOLOAD) : { *(.noinit) } > AHBSRAM
}
