/* The Joint model (feature `joint`; the paper's model links with memory-128k.x). QEMU mps2-an386
   (ARM AN386, Cortex-M4): 4 MB ZBT SSRAM1 at 0x0000_0000 (the code memory:
   QEMU loads the image there), 4 MB SSRAM2/3 at 0x2000_0000 (data). */
MEMORY
{
  FLASH : ORIGIN = 0x00000000, LENGTH = 4M
  RAM   : ORIGIN = 0x20000000, LENGTH = 4M
}
