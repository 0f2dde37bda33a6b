//! The policy on a Cortex-M3: the baked weights live in flash, one `rpl_core::policy::step` per observation.
//!
//! This build runs a fixed observation sequence and prints each action's bits over semihosting, so a host
//! test (rpl-tests, `cortex_m.rs`) can compare them with x86_64's bit for bit; it then exits qemu.
#![no_std]
#![no_main]

use cortex_m_rt::entry;
use cortex_m_semihosting::{debug, hprintln};
use rpl_core::observation::Observation;
use rpl_core::policy::{step, LstmState};

#[allow(dead_code)] // PARAMS: the firmware runs the policy only; the host side checks them.
mod baked {
    include!(concat!(env!("OUT_DIR"), "/policy.rs"));
}

/// The test sequence (the same formula as rpl-tests' `cortex_m.rs`).
fn observation(t: usize) -> Observation {
    Observation(core::array::from_fn(|k| {
        ((t * 31 + k * 17) % 29) as f32 / 7.0 - 2.0 + (k % 3) as f32 * 0.125
    }))
}

#[entry]
fn main() -> ! {
    let mut state = LstmState::ZERO;
    hprintln!("rpl-firmware checksum {:08x}", baked::CHECKSUM);
    for t in 0..40 {
        let a = step(&baked::POLICY, &mut state, &observation(t));
        hprintln!("step {} {:08x} {:08x}", t, a.v_t.to_bits(), a.v_r.to_bits());
    }
    debug::exit(debug::EXIT_SUCCESS);
    loop {
        cortex_m::asm::wfi();
    }
}

#[panic_handler]
fn panic(_: &core::panic::PanicInfo) -> ! {
    debug::exit(debug::EXIT_FAILURE);
    loop {
        cortex_m::asm::wfi();
    }
}
