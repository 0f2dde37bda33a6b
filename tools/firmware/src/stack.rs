//! The deepest stack use since start: the free stack is painted with a pattern at boot, and the lowest word
//! that no longer holds it marks how deep the stack has been.

const PAINT: u32 = 0xA5A5_A5A5;
/// Left unpainted below the stack pointer at the time of painting (the painting function's own frame).
const MARGIN: usize = 256;

extern "C" {
    // cortex-m-rt's linker script: the start of the free RAM after .bss (the heap start, unused here) and
    // the initial stack pointer at the top of RAM.
    static __sheap: u32;
    static _stack_start: u32;
}

fn bounds() -> (usize, usize) {
    // Only the symbols' addresses are taken, never their contents.
    (
        core::ptr::addr_of!(__sheap) as usize,
        core::ptr::addr_of!(_stack_start) as usize,
    )
}

/// Paints the free stack below the current stack pointer.
pub fn paint() {
    let (bottom, _) = bounds();
    let sp = cortex_m::register::msp::read() as usize;
    let mut p = bottom;
    while p + 4 <= sp - MARGIN {
        // SAFETY: [bottom, sp - MARGIN) is RAM between the end of .bss and the live stack: nothing uses it.
        unsafe { core::ptr::write_volatile(p as *mut u32, PAINT) };
        p += 4;
    }
}

/// The deepest stack use since [`paint`] (bytes from the top of RAM).
pub fn peak() -> u32 {
    let (bottom, top) = bounds();
    let mut p = bottom;
    // SAFETY: reads of RAM words between the end of .bss and the top of RAM.
    while p < top && unsafe { core::ptr::read_volatile(p as *const u32) } == PAINT {
        p += 4;
    }
    (top - p) as u32
}
