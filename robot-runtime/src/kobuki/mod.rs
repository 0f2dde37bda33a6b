//! The Kobuki base protocol (`../shared/protocols/kobuki.md`): 115200 baud, packets
//! `AA 55 len payload checksum` with the payload a sequence of sub-payloads `id len data`, checksum the XOR
//! of the length byte and the payload; the base streams feedback at 50 Hz and takes one command per packet.
//!
//! - [`FrameFinder`]: finds frames in a byte stream, resynchronising after lost or damaged bytes (a
//!   [`crate::codec::Decoder`]); [`FeedbackDecoder`] decodes them into [`Feedback`].
//! - [`Feedback::parse`]: a frame's payload into its typed sub-payloads, without allocating; the emit side
//!   ([`BasicSensorData::emit`], [`emit_feedback`]) is what the emulated base sends.
//! - [`Command`]: the commands, emitted as the official driver does and parsed back (replay, emulator);
//!   [`base_control`] converts (v, ω).
//!
//! Guarantees: no function here panics on any input; the finder holds at most [`FrameFinder::CAPACITY`]
//! bytes.

mod convert;
mod feedback;
mod frame;

pub use convert::{base_control, limit_acceleration, velocities, ACCEL, ACCELERATION, ANG_ACCEL, WHEEL_BASE_M};
pub use feedback::{
    basic, emit_feedback, emit_inertial, inertial, BaseError, BasicSensorData, Feedback, FeedbackDecoder,
    FeedbackError, GyroSamples, SubPayload, Version, MAX_SUB_PAYLOADS,
};
pub use frame::{
    checksum, emit_packet, field, Command, CommandError, FrameError, FrameFinder, Payload, HEADER, MAX_PAYLOAD,
};
