//! Framing: the checksum, the stream parser and the command encoder.

use std::collections::VecDeque;

pub const HEADER: [u8; 2] = [0xAA, 0x55];
/// Smallest payload: one sub-payload with one data byte.
const MIN_PAYLOAD: usize = 3;

/// XOR of the bytes (the length byte and the payload).
pub fn checksum(bytes: &[u8]) -> u8 {
    bytes.iter().fold(0, |x, b| x ^ b)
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

/// What the finder found next.
#[derive(Clone, Debug, PartialEq, Eq)]
pub enum FrameEvent {
    /// A frame whose checksum holds: its payload.
    Frame(Vec<u8>),
    Error(FrameError),
}

/// Finds frames in a byte stream. After a checksum failure it rescans from the byte after the rejected
/// header (not after the whole candidate, as the official driver does), so a real header inside a damaged
/// frame is not lost. The XOR checksum passes one damaged candidate in 256, so a candidate must also be
/// well-formed: its sub-payloads (`id len data`) must fill the payload exactly. (The driver checks the
/// checksum only; a stream fragment that passes both is still possible, and is reported by the decoder.)
#[derive(Debug, Default)]
pub struct FrameFinder {
    buf: VecDeque<u8>,
}

impl FrameFinder {
    /// The most bytes held: more than two of the largest frames (3 + 255 + 1 bytes).
    pub const CAPACITY: usize = 1024;

    pub fn new() -> Self {
        FrameFinder {
            buf: VecDeque::with_capacity(Self::CAPACITY),
        }
    }

    /// Adds received bytes. If the buffer would exceed its capacity, the oldest bytes are dropped (they are
    /// reported as skipped by the next call to [`FrameFinder::next_event`]).
    pub fn push(&mut self, bytes: &[u8]) {
        self.buf.extend(bytes);
    }

    /// Bytes held, waiting for the rest of a frame.
    pub fn pending(&self) -> usize {
        self.buf.len()
    }

    /// The next frame or error, or None when more bytes are needed.
    pub fn next_event(&mut self) -> Option<FrameEvent> {
        if self.buf.len() > Self::CAPACITY {
            let excess = self.buf.len() - Self::CAPACITY;
            self.buf.drain(..excess);
            return Some(FrameEvent::Error(FrameError::Skipped(excess)));
        }
        // Skip to the first possible header.
        let start = (0..self.buf.len())
            .find(|&i| self.buf[i] == HEADER[0] && (i + 1 >= self.buf.len() || self.buf[i + 1] == HEADER[1]));
        match start {
            None => {
                let n = self.buf.len();
                self.buf.clear();
                return (n > 0).then_some(FrameEvent::Error(FrameError::Skipped(n)));
            }
            Some(s) if s > 0 => {
                self.buf.drain(..s);
                return Some(FrameEvent::Error(FrameError::Skipped(s)));
            }
            Some(_) => {}
        }
        if self.buf.len() < 3 {
            return None;
        }
        let len = self.buf[2];
        if (len as usize) < MIN_PAYLOAD {
            self.buf.drain(..1);
            return Some(FrameEvent::Error(FrameError::BadLength(len)));
        }
        let total = 3 + len as usize + 1;
        if self.buf.len() < total {
            return None;
        }
        let frame: Vec<u8> = self.buf.range(2..total).copied().collect();
        let stored = frame[frame.len() - 1];
        let computed = checksum(&frame[..frame.len() - 1]);
        if stored != computed {
            self.buf.drain(..1);
            return Some(FrameEvent::Error(FrameError::Checksum { len, stored, computed }));
        }
        let payload = &frame[1..frame.len() - 1];
        if !sub_payloads_fill(payload) {
            self.buf.drain(..1);
            return Some(FrameEvent::Error(FrameError::Structure(len)));
        }
        let payload = payload.to_vec();
        self.buf.drain(..total);
        Some(FrameEvent::Frame(payload))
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
    fn sub_payload(&self) -> (u8, Vec<u8>) {
        match *self {
            Command::BaseControl { speed, radius } => (1, [speed.to_le_bytes(), radius.to_le_bytes()].concat()),
            Command::Sound { note, duration_ms } => (3, [&note.to_le_bytes()[..], &[duration_ms]].concat()),
            Command::SoundSequence(s) => (4, vec![s]),
            Command::RequestExtra(flags) => (9, flags.to_le_bytes().to_vec()),
            Command::GeneralPurposeOutput(w) => (12, w.to_le_bytes().to_vec()),
            Command::SetControllerGain { kind, p, i, d } => (
                13,
                [&[kind][..], &p.to_le_bytes(), &i.to_le_bytes(), &d.to_le_bytes()].concat(),
            ),
            Command::GetControllerGain => (14, vec![0]),
        }
    }

    /// The packet's bytes.
    pub fn to_bytes(&self) -> Vec<u8> {
        let (id, data) = self.sub_payload();
        let mut out = vec![HEADER[0], HEADER[1], (data.len() + 2) as u8, id, data.len() as u8];
        out.extend_from_slice(&data);
        out.push(checksum(&out[2..]));
        out
    }

    /// Parses a command packet's payload (for replay and the emulator): exactly one known sub-payload.
    pub fn parse(payload: &[u8]) -> Option<Command> {
        let (&id, rest) = payload.split_first()?;
        let (&n, data) = rest.split_first()?;
        if data.len() != n as usize {
            return None;
        }
        let u16_at = |k: usize| u16::from_le_bytes([data[k], data[k + 1]]);
        let u32_at = |k: usize| u32::from_le_bytes([data[k], data[k + 1], data[k + 2], data[k + 3]]);
        Some(match (id, n) {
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
            _ => return None,
        })
    }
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
            assert_eq!(Command::parse(&b[3..b.len() - 1]), Some(cmd));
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
        while let Some(e) = f.next_event() {
            match e {
                FrameEvent::Frame(p) => {
                    assert_eq!(p, hex("03 03 01 00 00"));
                    frames += 1;
                }
                FrameEvent::Error(_) => errors += 1,
            }
        }
        assert_eq!(frames, 1);
        assert!(errors >= 2);
        assert_eq!(f.pending(), 0);
        // A frame split across pushes.
        f.push(&good[..4]);
        assert_eq!(f.next_event(), None);
        f.push(&good[4..]);
        assert_eq!(f.next_event(), Some(FrameEvent::Frame(hex("03 03 01 00 00"))));
    }
}
