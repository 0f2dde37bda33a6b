//! Framing: the packet's layout, the checksum, the stream decoder, and the commands' parse and emit.
//!
//! A packet (`kobuki.md` §2): `AA 55`, the payload's length N, N payload bytes (sub-payloads `id len data`),
//! and the XOR checksum of the length byte and the payload.

use crate::codec::{Decoder, InputBuffer};

pub const HEADER: [u8; 2] = [0xAA, 0x55];
/// Smallest payload: one sub-payload with one data byte.
const MIN_PAYLOAD: usize = 3;
/// The largest payload (its length is one byte).
pub const MAX_PAYLOAD: usize = 255;

/// A packet's payload, held without allocation.
pub type Payload = heapless::Vec<u8, MAX_PAYLOAD>;

/// The byte positions of a packet.
pub mod field {
    use core::ops::Range;
    pub const HEADER: Range<usize> = 0..2;
    pub const LENGTH: usize = 2;
    /// The payload of a packet whose length byte is `n`.
    pub const fn payload(n: u8) -> Range<usize> {
        3..3 + n as usize
    }
    /// The checksum of a packet whose length byte is `n`.
    pub const fn checksum(n: u8) -> usize {
        3 + n as usize
    }
}

/// XOR of the bytes (the length byte and the payload).
pub fn checksum(bytes: &[u8]) -> u8 {
    bytes.iter().fold(0, |x, b| x ^ b)
}

/// Emits the packet around `payload` (at most [`MAX_PAYLOAD`] bytes: longer input is a caller's bug, and is cut).
pub fn emit_packet(payload: &[u8], out: &mut Vec<u8>) {
    let payload = &payload[..payload.len().min(MAX_PAYLOAD)];
    let n = payload.len() as u8;
    let start = out.len();
    out.extend_from_slice(&HEADER);
    out.push(n);
    out.extend_from_slice(payload);
    out.push(checksum(&out[start + field::LENGTH..]));
}

/// Something the stream did other than deliver a frame.
#[derive(Clone, Debug, PartialEq, Eq, thiserror::Error)]
pub enum FrameError {
    #[error("{0} bytes before a packet header were skipped")]
    Skipped(usize),
    #[error("packet with payload length {0} (the minimum is 3) discarded")]
    BadLength(u8),
    #[error("packet of {len} payload bytes failed its checksum (stored {stored:#04x}, computed {computed:#04x}); resynchronising")]
    Checksum { len: u8, stored: u8, computed: u8 },
    #[error("packet of {0} payload bytes passed its checksum but its sub-payloads do not fill it; resynchronising")]
    Structure(u8),
}

/// Finds frames in a byte stream. After a checksum failure it rescans from the byte after the rejected
/// header (not after the whole candidate, as the official driver does), so a real header inside a damaged
/// frame is not lost. The XOR checksum passes one damaged candidate in 256, so a candidate must also be
/// well-formed: its sub-payloads (`id len data`) must fill the payload exactly. (The driver checks the
/// checksum only; a stream fragment that passes both is still possible, and is reported by the decoder.)
#[derive(Debug)]
pub struct FrameFinder {
    input: InputBuffer,
}

impl Default for FrameFinder {
    fn default() -> Self {
        Self::new()
    }
}

impl FrameFinder {
    /// The most bytes held: more than two of the largest frames (3 + 255 + 1 bytes).
    pub const CAPACITY: usize = 1024;

    pub fn new() -> Self {
        FrameFinder {
            input: InputBuffer::with_capacity(Self::CAPACITY),
        }
    }

    /// Bytes held, waiting for the rest of a frame.
    pub fn pending(&self) -> usize {
        self.input.bytes().len()
    }
}

impl Decoder for FrameFinder {
    /// A frame whose checksum and structure hold: its payload.
    type Event = Payload;
    type Error = FrameError;

    /// Adds received bytes. If the buffer would exceed its capacity, the oldest bytes are dropped (they are
    /// reported as skipped by the next call to `next`).
    fn push(&mut self, bytes: &[u8]) {
        self.input.push(bytes);
    }

    fn next(&mut self) -> Option<Result<Payload, FrameError>> {
        let excess = self.input.take_dropped();
        if excess > 0 {
            return Some(Err(FrameError::Skipped(excess)));
        }
        let buf = self.input.bytes_mut();
        // Skip to the first possible header.
        let start = (0..buf.len()).find(|&i| buf[i] == HEADER[0] && (i + 1 >= buf.len() || buf[i + 1] == HEADER[1]));
        match start {
            None => {
                let n = buf.len();
                buf.clear();
                return (n > 0).then_some(Err(FrameError::Skipped(n)));
            }
            Some(s) if s > 0 => {
                buf.drain(..s);
                return Some(Err(FrameError::Skipped(s)));
            }
            Some(_) => {}
        }
        if buf.len() <= field::LENGTH {
            return None;
        }
        let len = buf[field::LENGTH];
        if (len as usize) < MIN_PAYLOAD {
            buf.drain(..1);
            return Some(Err(FrameError::BadLength(len)));
        }
        if buf.len() <= field::checksum(len) {
            return None;
        }
        let mut payload = Payload::new();
        for &b in buf.range(field::payload(len)) {
            // Cannot fail: a length byte counts at most MAX_PAYLOAD bytes.
            let _ = payload.push(b);
        }
        let stored = buf[field::checksum(len)];
        let computed = checksum(&payload) ^ len;
        // Under cargo-fuzz (`cfg(fuzzing)`) checksums pass, so that the fuzzer reaches the parsing behind them.
        if stored != computed && !cfg!(fuzzing) {
            buf.drain(..1);
            return Some(Err(FrameError::Checksum { len, stored, computed }));
        }
        if !sub_payloads_fill(&payload) {
            buf.drain(..1);
            return Some(Err(FrameError::Structure(len)));
        }
        buf.drain(..=field::checksum(len));
        Some(Ok(payload))
    }
}

/// Whether `id len data` sub-payloads fill the payload exactly.
fn sub_payloads_fill(payload: &[u8]) -> bool {
    let mut at = 0usize;
    while at < payload.len() {
        if at + 2 > payload.len() {
            return false;
        }
        at += 2 + payload[at + 1] as usize;
    }
    at == payload.len()
}

/// Commands to the base (`kobuki.md` §4), one sub-payload per packet as the official driver sends them.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Command {
    /// Id 1: speed (mm/s) and radius (mm), see [`super::base_control`].
    BaseControl { speed: i16, radius: i16 },
    /// Id 3: a tone, note = 1 / (f · 2.75 µs), duration in ms.
    Sound { note: u16, duration_ms: u8 },
    /// Id 4: a built-in sequence (0 on, 1 off, 2 recharge, 3 button, 4 error, 5 cleaning start, 6 end).
    SoundSequence(u8),
    /// Id 9: request hardware (0x1), firmware (0x2) versions and the unique id (0x8).
    RequestExtra(u16),
    /// Id 12: digital outputs, external power and LEDs, one 16-bit word.
    GeneralPurposeOutput(u16),
    /// Id 13: controller gains (×1000), type 0 factory / 1 user.
    SetControllerGain { kind: u8, p: u32, i: u32, d: u32 },
    /// Id 14: ask for the controller gains (answered by sub-payload 21).
    GetControllerGain,
}

impl Command {
    /// The official driver's start-up request: hardware and firmware versions and the unique id.
    pub const GET_VERSION_INFO: Command = Command::RequestExtra(0x000B);

    /// The sub-payload (id, data).
    fn sub_payload(&self) -> (u8, heapless::Vec<u8, 13>) {
        let parts: &[&[u8]] = match self {
            Command::BaseControl { speed, radius } => &[&speed.to_le_bytes(), &radius.to_le_bytes()],
            Command::Sound { note, duration_ms } => &[&note.to_le_bytes(), &[*duration_ms]],
            Command::SoundSequence(s) => &[&[*s]],
            Command::RequestExtra(flags) => &[&flags.to_le_bytes()],
            Command::GeneralPurposeOutput(w) => &[&w.to_le_bytes()],
            Command::SetControllerGain { kind, p, i, d } => {
                &[&[*kind], &p.to_le_bytes(), &i.to_le_bytes(), &d.to_le_bytes()]
            }
            Command::GetControllerGain => &[&[0]],
        };
        let mut data = heapless::Vec::new();
        for part in parts {
            // Cannot fail: the largest sub-payload (id 13) is 13 bytes.
            let _ = data.extend_from_slice(part);
        }
        (self.id(), data)
    }

    /// The sub-payload id.
    pub fn id(&self) -> u8 {
        match self {
            Command::BaseControl { .. } => 1,
            Command::Sound { .. } => 3,
            Command::SoundSequence(_) => 4,
            Command::RequestExtra(_) => 9,
            Command::GeneralPurposeOutput(_) => 12,
            Command::SetControllerGain { .. } => 13,
            Command::GetControllerGain => 14,
        }
    }

    /// Emits the packet (header, length, the one sub-payload, checksum) onto `out`.
    pub fn emit(&self, out: &mut Vec<u8>) {
        let (id, data) = self.sub_payload();
        let mut payload = heapless::Vec::<u8, 15>::new();
        // Cannot fail: 2 + 13 bytes at most.
        let _ = payload.extend_from_slice(&[id, data.len() as u8]);
        let _ = payload.extend_from_slice(&data);
        emit_packet(&payload, out);
    }

    /// The packet's bytes.
    pub fn to_bytes(&self) -> Vec<u8> {
        let mut out = Vec::with_capacity(20);
        self.emit(&mut out);
        out
    }

    /// Parses a command packet's payload (for replay and the emulator): exactly one known sub-payload.
    pub fn parse(payload: &[u8]) -> Result<Command, CommandError> {
        let (&id, rest) = payload.split_first().ok_or(CommandError::Empty)?;
        let (&n, data) = rest.split_first().ok_or(CommandError::Truncated { id })?;
        if data.len() != n as usize {
            return Err(CommandError::NotOneSubPayload {
                id,
                len: n,
                payload: payload.len(),
            });
        }
        let u16_at = |k: usize| u16::from_le_bytes([data[k], data[k + 1]]);
        let u32_at = |k: usize| u32::from_le_bytes([data[k], data[k + 1], data[k + 2], data[k + 3]]);
        Ok(match (id, n) {
            (1, 4) => Command::BaseControl {
                speed: u16_at(0) as i16,
                radius: u16_at(2) as i16,
            },
            (3, 3) => Command::Sound {
                note: u16_at(0),
                duration_ms: data[2],
            },
            (4, 1) => Command::SoundSequence(data[0]),
            (9, 2) => Command::RequestExtra(u16_at(0)),
            (12, 2) => Command::GeneralPurposeOutput(u16_at(0)),
            (13, 13) => Command::SetControllerGain {
                kind: data[0],
                p: u32_at(1),
                i: u32_at(5),
                d: u32_at(9),
            },
            (14, 1) => Command::GetControllerGain,
            _ => return Err(CommandError::Unknown { id, len: n }),
        })
    }
}

/// A command payload that does not parse.
#[derive(Clone, Debug, PartialEq, Eq, thiserror::Error)]
pub enum CommandError {
    #[error("empty command payload")]
    Empty,
    #[error("command sub-payload {id} has no length byte")]
    Truncated { id: u8 },
    #[error("command sub-payload {id} declares {len} bytes, but the payload of {payload} bytes is not exactly one sub-payload")]
    NotOneSubPayload { id: u8, len: u8, payload: usize },
    #[error("no command has id {id} with {len} data bytes")]
    Unknown { id: u8, len: u8 },
}

#[cfg(test)]
mod tests {
    use super::*;

    fn hex(s: &str) -> Vec<u8> {
        s.split_whitespace()
            .map(|h| u8::from_str_radix(h, 16).unwrap())
            .collect()
    }

    #[test]
    fn commands_encode_as_the_spec_vectors() {
        let cases = [
            (Command::GET_VERSION_INFO, "AA 55 04 09 02 0B 00 04"),
            (Command::GetControllerGain, "AA 55 03 0E 01 00 0C"),
            (
                Command::SetControllerGain {
                    kind: 1,
                    p: 100_000,
                    i: 100,
                    d: 2000,
                },
                "AA 55 0F 0D 0D 01 A0 86 01 00 64 00 00 00 D0 07 00 00 9A",
            ),
            (Command::SoundSequence(0), "AA 55 03 04 01 00 06"),
            (Command::SoundSequence(4), "AA 55 03 04 01 04 02"),
            (Command::GeneralPurposeOutput(0x00F0), "AA 55 04 0C 02 F0 00 FA"),
            (Command::GeneralPurposeOutput(0x01F0), "AA 55 04 0C 02 F0 01 FB"),
            (
                Command::Sound {
                    note: 364,
                    duration_ms: 100,
                },
                "AA 55 05 03 03 6C 01 64 0C",
            ),
            (
                Command::BaseControl {
                    speed: 100,
                    radius: -100,
                },
                "AA 55 06 01 04 64 00 9C FF 04",
            ),
        ];
        for (cmd, bytes) in cases {
            assert_eq!(cmd.to_bytes(), hex(bytes), "{cmd:?}");
            let b = cmd.to_bytes();
            assert_eq!(Command::parse(&b[3..b.len() - 1]), Ok(cmd));
        }
    }

    #[test]
    fn finder_resynchronises_after_damage() {
        let good = hex("AA 55 05 03 03 01 00 00 04");
        let mut f = FrameFinder::new();
        // Garbage, a damaged frame, a header inside it, and a good frame.
        let mut stream = hex("00 13 AA");
        stream.extend(hex("AA 55 05 03 03 01 00 00 05"));
        stream.extend(&good);
        f.push(&stream);
        let mut frames = 0;
        let mut errors = 0;
        while let Some(e) = f.next() {
            match e {
                Ok(p) => {
                    assert_eq!(p[..], hex("03 03 01 00 00"));
                    frames += 1;
                }
                Err(_) => errors += 1,
            }
        }
        assert_eq!(frames, 1);
        assert!(errors >= 2);
        assert_eq!(f.pending(), 0);
        // A frame split across pushes.
        f.push(&good[..4]);
        assert_eq!(f.next(), None);
        f.push(&good[4..]);
        assert_eq!(f.next().map(|r| r.map(|p| p.to_vec())), Some(Ok(hex("03 03 01 00 00"))));
    }
}
