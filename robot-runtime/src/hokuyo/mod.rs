//! The Hokuyo URG-04LX's SCIP 2.0 protocol (`../shared/protocols/hokuyo_scip2.md`), sans-IO.
//!
//! - [`Request`]: the commands (SCIP2.0, VV, PP, II, BM, QT, RS, GD/GS, MD/MS) as bytes, and parsed back (for
//!   the emulator and replay).
//! - [`ReplyParser`]: replies from a byte stream: the echo, the status, every line's checksum, the timestamp and
//!   the 2- or 3-character encoded distances (concatenated across lines before decoding), or the `key:value`
//!   lines of VV/PP/II. Raw values below 20 mm are error codes and are kept as they are.
//! - [`TimestampUnwrapper`]: the 24-bit millisecond timer, unwrapped.
//!
//! Guarantees: no function here panics on any input; the parser holds at most [`ReplyParser::MAX_LINE`] bytes
//! of a line and [`ReplyParser::MAX_LINES`] lines of a reply, and a damaged reply is reported as an error and
//! skipped up to the empty line that ends it.

mod reply;
mod request;

pub use reply::{emit_scan, emit_status, Reply, ReplyBody, ReplyParser, ScipError};
pub use request::{Encoding, Request, RequestError};

/// The SCIP line checksum: (Σ bytes & 0x3F) + 0x30.
pub fn checksum(payload: &[u8]) -> u8 {
    (payload.iter().fold(0u8, |a, &c| a.wrapping_add(c)) & 0x3F) + 0x30
}

/// Decodes SCIP's 6-bit characters (big-endian); None if a character is outside `0`..=`o`.
pub fn decode(chars: &[u8]) -> Option<u32> {
    chars.iter().try_fold(0u32, |v, &c| {
        (0x30..=0x6F).contains(&c).then(|| (v << 6) | (c - 0x30) as u32)
    })
}

/// Encodes `value` in `width` 6-bit characters (the emulator's side). Values too large are saturated.
pub fn encode(value: u32, width: usize) -> Vec<u8> {
    let max = if width >= 5 {
        u32::MAX
    } else {
        (1u32 << (6 * width)) - 1
    };
    let v = value.min(max);
    (0..width).rev().map(|k| ((v >> (6 * k)) & 0x3F) as u8 + 0x30).collect()
}

/// Distances below this are error codes, not distances (mm).
pub const MIN_VALID_MM: u32 = 20;
/// The URG-04LX's DMAX (mm): farther returns are reported as this value, so it means "no return".
pub const MAX_RANGE_MM: u32 = 5600;

/// Unwraps the sensor's 24-bit millisecond timestamp into a monotonic count (hokuyo_node's rule: a smaller
/// value than the last one is a wrap).
#[derive(Clone, Copy, Debug, Default)]
pub struct TimestampUnwrapper {
    last: Option<u32>,
    wraps: u64,
}

impl TimestampUnwrapper {
    pub fn unwrap(&mut self, t: u32) -> u64 {
        let t = t & 0xFF_FFFF;
        if self.last.is_some_and(|l| t < l) {
            self.wraps += 1;
        }
        self.last = Some(t);
        (self.wraps << 24) | t as u64
    }

    /// Forget the history (after an RS, which resets the sensor's timer).
    pub fn reset(&mut self) {
        *self = TimestampUnwrapper::default();
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn checksums_and_encodings_of_the_spec() {
        for (payload, sum) in [
            ("Hokuyo", b'o'),
            ("00", b'P'),
            ("99", b'b'),
            ("02", b'R'),
            ("0E", b'e'),
            ("ZR3h", b'7'),
            ("DMIN:20", b'4'),
        ] {
            assert_eq!(checksum(payload.as_bytes()), sum, "{payload}");
        }
        assert_eq!(decode(b"CB"), Some(1234));
        assert_eq!(decode(b"1Dh"), Some(5432));
        assert_eq!(decode(b"m2@0"), Some(16_000_000));
        assert_eq!(decode(b"ZR3h"), Some(11_149_560));
        assert_eq!(decode(b"0\x7f"), None);
        assert_eq!(encode(5432, 3), b"1Dh");
        assert_eq!(encode(1234, 2), b"CB");
        assert_eq!(encode(16_000_000, 4), b"m2@0");
        assert_eq!(encode(5000, 2), b"oo");
    }

    #[test]
    fn timestamps_unwrap() {
        let mut u = TimestampUnwrapper::default();
        assert_eq!(u.unwrap(0xFF_FFF0), 0xFF_FFF0);
        assert_eq!(u.unwrap(0x10), (1 << 24) | 0x10);
        assert_eq!(u.unwrap(0x20), (1 << 24) | 0x20);
        u.reset();
        assert_eq!(u.unwrap(5), 5);
    }
}
