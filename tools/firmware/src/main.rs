//! The policy on a Cortex-M3: the baked weights live in flash; each observation frame received on the serial
//! line (`rpl_core::link`) is answered with one policy step's action.
//!
//! The board is qemu's `lm3s6965evb` (a Cortex-M3 with a PL011 UART0), where the tests run it; the policy is
//! baked in f32 (default) or in fixed point (`--features q15`), and the same code steps either through
//! `rpl_core::policy::Inference`. The policy is the shipped one (rpl-robot's built-in policy) unless
//! `RPL_FIRMWARE_POLICY` names a `.rplw` file: `RPL_FIRMWARE_POLICY=$PWD/../../runs/RUN/policy.rplw cargo build
//! --release --features q15 --target-dir target/q15`. Porting to the Kobuki's STM32F103 class means its USART in place of
//! [`uart`] and its memory map in `memory.x` (512 KiB flash, 64 KiB RAM; this build uses 256 KiB / 64 KiB).
#![no_std]
#![no_main]

mod stack;
mod uart;

use cortex_m_rt::entry;
use rpl_core::link::{Decoder, LinkError, Message, MAX_FRAME};
use rpl_core::policy::Inference;

#[allow(dead_code)] // PARAMS: the firmware runs the policy only; the host side checks them.
mod baked {
    include!(concat!(env!("OUT_DIR"), "/policy.rs"));
}

/// The baked format, as the `I` reply says it: 0 f32, 1 Q15.
const FORMAT: u8 = if cfg!(feature = "q15") { 1 } else { 0 };

/// Called right before and after each policy step, so that an instruction trace can be cut into steps
/// (`rpl-tools firmware-instructions`). Their bodies differ so that the linker does not fold them into one.
#[inline(never)]
#[no_mangle]
pub extern "C" fn rpl_step_begin() {
    cortex_m::asm::nop();
}

#[inline(never)]
#[no_mangle]
pub extern "C" fn rpl_step_end() {
    cortex_m::asm::nop();
    cortex_m::asm::nop();
}

#[entry]
fn main() -> ! {
    stack::paint();
    serve(&baked::POLICY)
}

fn serve<P: Inference>(policy: &P) -> ! {
    let mut serial = uart::Uart0::new();
    let mut decoder = Decoder::new(true);
    let mut state = P::State::default();
    let mut frame = [0u8; MAX_FRAME];
    loop {
        decoder.push(serial.read());
        while let Some(received) = decoder.next_frame() {
            let reply = match received {
                Ok(Message::Observation(o)) => {
                    rpl_step_begin();
                    let a = policy.step(&mut state, &o);
                    rpl_step_end();
                    Message::Action(a)
                }
                Ok(Message::Reset) => {
                    state = P::State::default();
                    Message::Done
                }
                Ok(Message::Info) => Message::InfoReply {
                    checksum: baked::CHECKSUM,
                    format: FORMAT,
                },
                Ok(Message::Stack) => Message::StackReply { bytes: stack::peak() },
                Ok(Message::Quit) if cfg!(feature = "qemu") => exit(),
                Ok(_) => Message::Error(LinkError::UnknownKind as u8),
                Err(e) => Message::Error(e as u8),
            };
            let n = reply.encode(&mut frame);
            serial.write(&frame[..n]);
        }
    }
}

/// Ends the program under qemu (semihosting).
fn exit() -> ! {
    cortex_m_semihosting::debug::exit(cortex_m_semihosting::debug::EXIT_SUCCESS);
    loop {
        cortex_m::asm::wfi();
    }
}

#[panic_handler]
fn panic(_: &core::panic::PanicInfo) -> ! {
    cortex_m_semihosting::debug::exit(cortex_m_semihosting::debug::EXIT_FAILURE);
    loop {
        cortex_m::asm::wfi();
    }
}
