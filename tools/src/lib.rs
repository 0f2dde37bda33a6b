//! rpl-tools: what an operator or a firmware engineer runs besides training and the robot.
//!
//! - [`bake`]: a `.rplw` policy file as Rust source with `static` weights (exact bits), its `Params` and its
//!   checksum, so a firmware build embeds the policy in flash with no loader and no RAM copy.
//! - [`info`]: what a policy file holds, and whether it is intact.
//! - [`firmware`]: the Cortex-M3 firmware on qemu: its serial protocol, and instructions per policy step.
//! - [`elf`]: flash and RAM use of a firmware ELF.
//! - [`mcapinfo`]: recordings: channels, counts, time span, recovery of killed runs; a topic as JSON lines.
//! - [`quant`]: the fixed-point policy's action error against f32 over recorded observation sequences.
//! - [`decode`]: raw device captures (Hokuyo, Kobuki, DWM1001) as JSON lines.
//! - [`emulated`] (feature `sim`): rpl-train's simulator episode as the world of rpl-runtime's device emulators,
//!   the one place the trainer and the robot meet.
//! - [`robot_sim`] (feature `sim`, on by default): the robot's runtime against emulated devices in
//!   rpl-train's world.
//! - [`soak`] (feature `sim`): run after run of the runtime against the emulated devices with faults injected,
//!   each replayed and its stop checked against its faults.

pub mod bake;
pub mod decode;
pub mod elf;
#[cfg(feature = "sim")]
pub mod emulated;
pub mod firmware;
pub mod info;
pub mod mcapinfo;
pub mod quant;
#[cfg(feature = "sim")]
pub mod robot_sim;
#[cfg(feature = "sim")]
pub mod soak;
