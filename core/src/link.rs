//! The serial protocol between a host and a policy running on a microcontroller (`tools/firmware`):
//! observation in, action out, one policy step per observation.
//!
//! A frame is `A5 5A kind len payload[len] crc_lo crc_hi`, the CRC-16/CCITT-FALSE (IBM-3740) of `kind`, `len`
//! and the payload. Numbers are little-endian.
//!
//! | kind | from | payload | meaning |
//! |---|---|---|---|
//! | `O` | host | 21 × f32 | an observation: the device steps the policy and answers `A` |
//! | `A` | device | 2 × f32 | the action (v_T, v_R), the policy's mean |
//! | `R` | host | - | a new episode: the recurrent state is zeroed; answered `K` |
//! | `K` | device | - | done |
//! | `I` | host | - | which policy: answered `I` with the policy file's CRC-32 (u32) and its format (u8: 0 f32, 1 Q15) |
//! | `S` | host | - | resources: answered `S` with the deepest stack use since start (u32 bytes) |
//! | `E` | device | u8 | the last frame was refused: 1 bad checksum, 2 wrong length for its kind, 3 unknown kind, 4 a NaN or infinite value |
//! | `Q` | host | - | (emulator builds only) end the program |
//!
//! [`Decoder`] finds frames in any byte stream: it skips bytes until a sync pair, and after a bad checksum
//! it resumes one byte after the refused frame's sync, so no valid frame behind garbage is lost. It never
//! panics, never recurses, and holds at most [`MAX_FRAME`] bytes.

use crate::observation::{Observation, OBS_DIM};
use crate::Action;

pub const SYNC: [u8; 2] = [0xA5, 0x5A];
/// The longest frame: sync, kind, len, 255 payload bytes, CRC.
pub const MAX_FRAME: usize = 2 + 2 + 255 + 2;
const CRC: crc::Crc<u16> = crc::Crc::<u16>::new(&crc::CRC_16_IBM_3740);

pub const OBSERVATION: u8 = b'O';
pub const ACTION: u8 = b'A';
pub const RESET: u8 = b'R';
pub const DONE: u8 = b'K';
pub const INFO: u8 = b'I';
pub const ERROR: u8 = b'E';
pub const STACK: u8 = b'S';
pub const QUIT: u8 = b'Q';

/// Why a frame was refused (the code of an `E` reply).
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum LinkError {
    Checksum = 1,
    Length = 2,
    UnknownKind = 3,
    /// An observation or action holding a NaN or an infinity: refused, so that it reaches neither the policy
    /// nor its LSTM state (which would keep it for every later step).
    NotFinite = 4,
}

fn finite(values: &[f32]) -> Result<(), LinkError> {
    if values.iter().all(|v| v.is_finite()) {
        Ok(())
    } else {
        Err(LinkError::NotFinite)
    }
}

/// A decoded message.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum Message {
    Observation(Observation),
    Action(Action),
    Reset,
    Done,
    Info,
    InfoReply { checksum: u32, format: u8 },
    Stack,
    StackReply { bytes: u32 },
    Error(u8),
    Quit,
}

impl Message {
    /// The frame's bytes into `out` (at least [`MAX_FRAME`] long); returns its length.
    pub fn encode(&self, out: &mut [u8; MAX_FRAME]) -> usize {
        let mut payload = [0u8; 4 * OBS_DIM];
        let (kind, n) = match *self {
            Message::Observation(o) => {
                for (c, v) in payload.chunks_exact_mut(4).zip(o.0) {
                    c.copy_from_slice(&v.to_le_bytes());
                }
                (OBSERVATION, 4 * OBS_DIM)
            }
            Message::Action(a) => {
                payload[..4].copy_from_slice(&a.v_t.to_le_bytes());
                payload[4..8].copy_from_slice(&a.v_r.to_le_bytes());
                (ACTION, 8)
            }
            Message::Reset => (RESET, 0),
            Message::Done => (DONE, 0),
            Message::Info => (INFO, 0),
            Message::InfoReply { checksum, format } => {
                payload[..4].copy_from_slice(&checksum.to_le_bytes());
                payload[4] = format;
                (INFO, 5)
            }
            Message::Stack => (STACK, 0),
            Message::StackReply { bytes } => {
                payload[..4].copy_from_slice(&bytes.to_le_bytes());
                (STACK, 4)
            }
            Message::Error(code) => {
                payload[0] = code;
                (ERROR, 1)
            }
            Message::Quit => (QUIT, 0),
        };
        out[..2].copy_from_slice(&SYNC);
        out[2] = kind;
        out[3] = n as u8;
        out[4..4 + n].copy_from_slice(&payload[..n]);
        let crc = CRC.checksum(&out[2..4 + n]);
        out[4 + n..6 + n].copy_from_slice(&crc.to_le_bytes());
        6 + n
    }

    /// A frame's kind and payload as a message; `to_device` says which side sent it (`I` is both a request
    /// and its reply).
    pub fn parse(kind: u8, payload: &[u8], to_device: bool) -> Result<Message, LinkError> {
        let len = |n: usize| {
            if payload.len() == n {
                Ok(())
            } else {
                Err(LinkError::Length)
            }
        };
        let f32_at = |k: usize| f32::from_le_bytes([payload[k], payload[k + 1], payload[k + 2], payload[k + 3]]);
        Ok(match (kind, to_device) {
            (OBSERVATION, true) => {
                len(4 * OBS_DIM)?;
                let o = Observation(core::array::from_fn(|k| f32_at(4 * k)));
                finite(&o.0)?;
                Message::Observation(o)
            }
            (RESET, true) => len(0).map(|_| Message::Reset)?,
            (INFO, true) => len(0).map(|_| Message::Info)?,
            (QUIT, true) => len(0).map(|_| Message::Quit)?,
            (STACK, true) => len(0).map(|_| Message::Stack)?,
            (STACK, false) => {
                len(4)?;
                Message::StackReply {
                    bytes: u32::from_le_bytes([payload[0], payload[1], payload[2], payload[3]]),
                }
            }
            (ACTION, false) => {
                len(8)?;
                finite(&[f32_at(0), f32_at(4)])?;
                Message::Action(Action::new(f32_at(0), f32_at(4)))
            }
            (DONE, false) => len(0).map(|_| Message::Done)?,
            (INFO, false) => {
                len(5)?;
                Message::InfoReply {
                    checksum: u32::from_le_bytes([payload[0], payload[1], payload[2], payload[3]]),
                    format: payload[4],
                }
            }
            (ERROR, false) => {
                len(1)?;
                Message::Error(payload[0])
            }
            _ => return Err(LinkError::UnknownKind),
        })
    }
}

/// Finds frames in a byte stream (see the module docs).
#[derive(Clone, Debug)]
pub struct Decoder {
    buf: [u8; MAX_FRAME],
    len: usize,
    to_device: bool,
}

impl Decoder {
    /// A decoder of what the host sends (`to_device`) or of what the device answers.
    pub const fn new(to_device: bool) -> Self {
        Decoder {
            buf: [0; MAX_FRAME],
            len: 0,
            to_device,
        }
    }

    /// One received byte; then call [`Decoder::next_frame`] until it gives None.
    pub fn push(&mut self, byte: u8) {
        if self.len == MAX_FRAME {
            // Only when `next_frame` was not called: keep the newest bytes.
            self.drop_front(1);
        }
        self.buf[self.len] = byte;
        self.len += 1;
    }

    /// The next complete frame in the bytes pushed so far: its message or why it was refused.
    pub fn next_frame(&mut self) -> Option<Result<Message, LinkError>> {
        loop {
            // Align on the sync pair.
            if self.len >= 1 && self.buf[0] != SYNC[0] || self.len >= 2 && self.buf[1] != SYNC[1] {
                self.drop_front(1);
                continue;
            }
            if self.len < 4 {
                return None;
            }
            let n = self.buf[3] as usize;
            if self.len < 6 + n {
                return None;
            }
            let crc = u16::from_le_bytes([self.buf[4 + n], self.buf[5 + n]]);
            // Under cargo-fuzz (`cfg(fuzzing)`) checksums pass, so that the fuzzer reaches the parsing behind them.
            if CRC.checksum(&self.buf[2..4 + n]) != crc && !cfg!(fuzzing) {
                // Perhaps that sync was not one: the next call looks again from one byte later.
                self.drop_front(1);
                return Some(Err(LinkError::Checksum));
            }
            let r = Message::parse(self.buf[2], &self.buf[4..4 + n], self.to_device);
            self.drop_front(6 + n);
            return Some(r);
        }
    }

    fn drop_front(&mut self, k: usize) {
        self.buf.copy_within(k..self.len, 0);
        self.len -= k;
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    extern crate std;
    use std::vec::Vec;

    fn frames(d: &mut Decoder, bytes: &[u8]) -> Vec<Result<Message, LinkError>> {
        let mut out = Vec::new();
        for &b in bytes {
            d.push(b);
            while let Some(r) = d.next_frame() {
                out.push(r);
            }
        }
        out
    }

    /// Found by the `link` fuzz target: a NaN observation was accepted and would have reached the policy.
    #[test]
    fn observations_and_actions_that_are_not_finite_are_refused() {
        let mut out = [0u8; MAX_FRAME];
        for bad in [f32::NAN, f32::INFINITY, f32::NEG_INFINITY] {
            let mut obs = Observation([0.5; OBS_DIM]);
            obs.0[7] = bad;
            let n = Message::Observation(obs).encode(&mut out);
            assert_eq!(frames(&mut Decoder::new(true), &out[..n]), [Err(LinkError::NotFinite)]);
            let n = Message::Action(Action { v_t: 0.1, v_r: bad }).encode(&mut out);
            assert_eq!(frames(&mut Decoder::new(false), &out[..n]), [Err(LinkError::NotFinite)]);
        }
    }

    #[test]
    fn messages_round_trip_through_garbage() {
        let obs = Observation(core::array::from_fn(|k| k as f32 * 0.25 - 1.0));
        let mut out = [0u8; MAX_FRAME];
        let mut stream = Vec::from(&b"\x00\xA5\x13junk"[..]);
        for m in [
            Message::Reset,
            Message::Observation(obs),
            Message::Info,
            Message::Stack,
            Message::Quit,
        ] {
            let n = m.encode(&mut out);
            stream.extend_from_slice(&out[..n]);
            stream.extend_from_slice(b"\xA5");
        }
        let got = frames(&mut Decoder::new(true), &stream);
        assert_eq!(
            got,
            [
                Ok(Message::Reset),
                Ok(Message::Observation(obs)),
                Ok(Message::Info),
                Ok(Message::Stack),
                Ok(Message::Quit)
            ]
        );
        let mut d = Decoder::new(false);
        for m in [
            Message::Action(Action::new(0.5, -0.25)),
            Message::Done,
            Message::InfoReply {
                checksum: 0xDEADBEEF,
                format: 1,
            },
            Message::StackReply { bytes: 4242 },
            Message::Error(2),
        ] {
            let n = m.encode(&mut out);
            assert_eq!(frames(&mut d, &out[..n]), [Ok(m)]);
        }
    }

    #[test]
    fn damage_is_refused_and_the_next_frame_still_decodes() {
        let mut out = [0u8; MAX_FRAME];
        let n = Message::Observation(Observation([0.5; OBS_DIM])).encode(&mut out);
        let mut d = Decoder::new(true);
        for i in 2..n {
            let mut bad = out;
            bad[i] ^= 0x40;
            let mut stream = Vec::from(&bad[..n]);
            let mut reset = [0u8; MAX_FRAME];
            let m = Message::Reset.encode(&mut reset);
            stream.extend_from_slice(&reset[..m]);
            let got = frames(&mut d, &stream);
            assert!(got.contains(&Ok(Message::Reset)), "flip at {i}: {got:?}");
            assert!(
                !got.iter().any(|r| matches!(r, Ok(Message::Observation(_)))),
                "flip at {i}"
            );
            // A damaged length byte may leave the decoder waiting for a longer frame: flush it.
            frames(&mut d, &[0u8; MAX_FRAME]);
        }
        // A frame of the wrong length or kind is refused with its reason.
        let mut wrong = [0u8; MAX_FRAME];
        let n = Message::Action(Action::new(1.0, 1.0)).encode(&mut wrong);
        assert_eq!(
            frames(&mut Decoder::new(true), &wrong[..n]),
            [Err(LinkError::UnknownKind)]
        );
    }
}
