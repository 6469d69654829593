/* STM32G474RE: 512 KiB flash; SRAM1 (80 KiB) and SRAM2 (16 KiB), contiguous
   from 0x20000000 (the 32 KiB CCM SRAM is left unused). */
MEMORY
{
  FLASH : ORIGIN = 0x08000000, LENGTH = 512K
  RAM   : ORIGIN = 0x20000000, LENGTH = 96K
}
