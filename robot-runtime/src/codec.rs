//! The one shape of the three devices' stream decoders (Hokuyo replies, Kobuki feedback, DWM1001 listener
//! lines): bytes go in as the port delivers them, in pieces of any size, and decoded messages or typed errors
//! come out, so the control loop, the emulators and the tools read every device alike:
//!
//! ```text
//! decoder.push(bytes);
//! while let Some(event) = decoder.next() { match event { Ok(message) => …, Err(damage) => … } }
//! ```
//!
//! An error reports damage the decoder has already stepped over (it resynchronises by itself); `next` gives
//! None when it needs more bytes. Buffers are bounded: a stream that never frames is dropped, and reported.

/// A sans-IO stream decoder.
pub trait Decoder {
    /// What a complete, intact message decodes to.
    type Event;
    /// What damage in the stream is reported as.
    type Error;
    /// Adds received bytes.
    fn push(&mut self, bytes: &[u8]);
    /// The next message or error, or None when more bytes are needed.
    fn next(&mut self) -> Option<Result<Self::Event, Self::Error>>;
}
