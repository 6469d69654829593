/* STM32G474RE: 512 KiB flash, of which the last 2 KiB page of bank 2
   (0x0807F800, dual-bank mode) holds the drive's learned-state record and is
   left out of the image; SRAM1 (80 KiB) and SRAM2 (16 KiB), contiguous from
   0x20000000 (the 32 KiB CCM SRAM is left unused). */
MEMORY
{
  FLASH : ORIGIN = 0x08000000, LENGTH = 510K
  RAM   : ORIGIN = 0x20000000, LENGTH = 96K
}
