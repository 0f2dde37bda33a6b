//! UART0 of the LM3S6965 (an ARM PL011), polled. qemu's model needs no set-up; on the real chip the UART
//! and GPIO A clocks and pins would be enabled first (RCGC1, RCGC2, GPIOAFSEL).

const BASE: usize = 0x4000_C000;
const DR: usize = BASE;
const FR: usize = BASE + 0x18;
/// Flag register: receive FIFO empty, transmit FIFO full.
const RXFE: u32 = 1 << 4;
const TXFF: u32 = 1 << 5;

pub struct Uart0 {
    _private: (),
}

impl Uart0 {
    pub fn new() -> Self {
        Uart0 { _private: () }
    }

    fn flags(&self) -> u32 {
        // SAFETY: FR is UART0's flag register on this chip, always readable.
        unsafe { core::ptr::read_volatile(FR as *const u32) }
    }

    /// The next received byte (waits for it).
    pub fn read(&mut self) -> u8 {
        while self.flags() & RXFE != 0 {}
        // SAFETY: DR is UART0's data register; reading it pops the receive FIFO, which is not empty.
        (unsafe { core::ptr::read_volatile(DR as *const u32) } & 0xFF) as u8
    }

    pub fn write(&mut self, bytes: &[u8]) {
        for &b in bytes {
            while self.flags() & TXFF != 0 {}
            // SAFETY: writing DR queues one byte for transmission; the FIFO has room.
            unsafe { core::ptr::write_volatile(DR as *mut u32, b as u32) }
        }
    }
}
