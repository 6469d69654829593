/* MPS2 AN386 (Cortex-M4F) as QEMU models it: 4 MiB ZBT SSRAM1 at 0 holds
   the image, 4 MiB ZBT SSRAM2/3 at 0x20000000 is the RAM. */
MEMORY
{
  FLASH : ORIGIN = 0x00000000, LENGTH = 4M
  RAM   : ORIGIN = 0x20000000, LENGTH = 4M
}
