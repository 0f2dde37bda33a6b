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

/// The bytes a decoder holds until `next` reads them: allocated once at its capacity and never grown. When a
/// push would overflow it, the oldest bytes are dropped (those a reader who falls behind would lose anyway) and
/// counted, for the decoder to report.
#[derive(Debug)]
pub struct InputBuffer {
    bytes: std::collections::VecDeque<u8>,
    capacity: usize,
    dropped: usize,
}

impl InputBuffer {
    pub fn with_capacity(capacity: usize) -> Self {
        InputBuffer {
            bytes: std::collections::VecDeque::with_capacity(capacity),
            capacity,
            dropped: 0,
        }
    }

    pub fn push(&mut self, new: &[u8]) {
        let new = if new.len() > self.capacity {
            self.dropped += new.len() - self.capacity;
            &new[new.len() - self.capacity..]
        } else {
            new
        };
        let overflow = (self.bytes.len() + new.len()).saturating_sub(self.capacity);
        self.bytes.drain(..overflow);
        self.dropped += overflow;
        self.bytes.extend(new);
    }

    /// How many bytes were dropped since the last call (and resets the count).
    pub fn take_dropped(&mut self) -> usize {
        core::mem::take(&mut self.dropped)
    }

    /// The held bytes, oldest first.
    pub fn bytes(&self) -> &std::collections::VecDeque<u8> {
        &self.bytes
    }

    pub fn bytes_mut(&mut self) -> &mut std::collections::VecDeque<u8> {
        &mut self.bytes
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_input_buffer_keeps_the_newest_bytes_and_counts_the_rest() {
        let mut b = InputBuffer::with_capacity(4);
        b.push(b"abc");
        b.push(b"de");
        assert_eq!(b.bytes().iter().copied().collect::<Vec<_>>(), b"bcde");
        assert_eq!(b.take_dropped(), 1);
        b.push(b"0123456");
        assert_eq!(b.bytes().iter().copied().collect::<Vec<_>>(), b"3456");
        assert_eq!((b.take_dropped(), b.take_dropped()), (7, 0));
        assert!(b.bytes().capacity() >= 4);
    }
}
