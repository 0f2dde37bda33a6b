/* The lm3s6965evb board that qemu emulates (a Cortex-M3 with 256 KiB flash and 64 KiB RAM). The Kobuki's
   own controller class, an STM32F103 (512 KiB flash, 64 KiB RAM), has more flash and the same RAM. */
MEMORY
{
  FLASH : ORIGIN = 0x00000000, LENGTH = 256K
  RAM : ORIGIN = 0x20000000, LENGTH = 64K
}
