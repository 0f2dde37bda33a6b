//! The Kobuki base protocol (`../shared/protocols/kobuki.md`): 115200 baud, packets
//! `AA 55 len payload checksum` with the payload a sequence of sub-payloads `id len data`, checksum the XOR
//! of the length byte and the payload; the base streams feedback at 50 Hz and takes one command per packet.
//!
//! - [`FrameFinder`]: finds frames in a byte stream, resynchronising after lost or damaged bytes.
//! - [`Feedback::parse`]: a frame's payload into its typed sub-payloads.
//! - [`Command`]: the commands, encoded as the official driver does; [`base_control`] converts (v, ω).
//!
//! Guarantees: no function here panics on any input; the finder holds at most [`FrameFinder::CAPACITY`]
//! bytes.

mod convert;
mod feedback;
mod frame;

pub use convert::{base_control, limit_acceleration, velocities, ACCEL, ANG_ACCEL, WHEEL_BASE_M};
pub use feedback::{BasicSensorData, Feedback, FeedbackError, GyroSamples, SubPayload, Version};
pub use frame::{checksum, Command, FrameError, FrameEvent, FrameFinder, HEADER};
