/* STM32F405 as QEMU's netduinoplus2 models it: 1 MiB flash at 0x08000000 (aliased at 0, where the
   core fetches its vector table), 128 KiB SRAM at 0x20000000. */
MEMORY
{
  FLASH : ORIGIN = 0x08000000, LENGTH = 1024K
  RAM   : ORIGIN = 0x20000000, LENGTH = 128K
}
ENTRY(reset_handler);
_stack_top = ORIGIN(RAM) + LENGTH(RAM);

SECTIONS
{
  .vectors ORIGIN(FLASH) : { KEEP(*(.vectors)); } > FLASH
  .text : { *(.text .text.*); } > FLASH
  .rodata : { *(.rodata .rodata.*); . = ALIGN(4); } > FLASH
  .data : { _sdata = .; *(.data .data.*); . = ALIGN(4); _edata = .; } > RAM AT > FLASH
  _sidata = LOADADDR(.data);
  .bss (NOLOAD) : { _sbss = .; *(.bss .bss.*); *(COMMON); . = ALIGN(4); _ebss = .; } > RAM
  /DISCARD/ : { *(.ARM.exidx .ARM.exidx.*); }
}
