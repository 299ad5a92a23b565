/* Memory of QEMU's mps2-an386 board (Arm MPS2, AN386 FPGA image: a
   Cortex-M4 with FPU). QEMU maps 4 MiB of ZBT SSRAM1 at 0x0000_0000, where
   the vector table is read at reset, and 4 MiB of ZBT SSRAM2/3 at
   0x2000_0000 (hw/arm/mps2.c). The firmware is linked for the budget of a
   small microcontroller inside them, 64 KiB of code and 64 KiB of RAM, so a
   build that outgrows it fails to link. */
MEMORY
{
  FLASH : ORIGIN = 0x00000000, LENGTH = 64K
  RAM   : ORIGIN = 0x20000000, LENGTH = 64K
}
