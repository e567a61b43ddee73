/* The paper's model: QEMU mps2-an386 as in memory-4m.x, with RAM limited to the first 128 kB of
   the data SSRAM, a part with 128 kB of RAM (issue 27). cortex-m-rt puts the stack at RAM's
   top and .data/.bss at its start: the stack's peak must fit between them (the firmware
   prints both, `# ram_bytes`, and crates/sins-rig/tests/embedded_stream.rs checks them). */
MEMORY
{
  FLASH : ORIGIN = 0x00000000, LENGTH = 4M
  RAM   : ORIGIN = 0x20000000, LENGTH = 128K
}
