//! The DWM1001 UWB system (`../shared/protocols/uwb.md`), sans-IO: the TLV frames of `dwm_pos_get` and
//! `dwm_loc_get` (generic mode), and the shell's CSV lines (`lep`, `lec`, and a passive listener's
//! `POS,idx,id,x,y,z,qf,...` lines for several tags). Positions are in millimetres in the anchors' frame.
//!
//! Guarantees: nothing here panics on any input; the line decoder holds at most [`ListenerDecoder::MAX_LINE`]
//! bytes; a malformed line or frame is a typed error and the next one is read normally. TLV responses are read
//! in place (a view over the bytes, named byte positions in [`field`]), and lines into fixed-capacity
//! `heapless` values: the parse path allocates nothing.

// Lines and errors hold their text inline (that is what keeps parsing free of allocation), so they are large by
// design; boxing them would allocate again.
#![allow(clippy::large_enum_variant, clippy::result_large_err)]

/// A position and its quality factor (percent).
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct Position {
    pub x_mm: i32,
    pub y_mm: i32,
    pub z_mm: i32,
    pub quality: u8,
}

/// A tag's id as the listener prints it (4 hex digits; up to 16 characters kept).
pub type TagId = heapless::String<16>;
/// A shell line's text (lines are at most [`ListenerDecoder::MAX_LINE`] bytes).
pub type LineText = heapless::String<{ ListenerDecoder::MAX_LINE }>;
/// The most ranges a response or a line can hold (a `dwm_loc_get` TLV of 255 bytes holds at most 19).
pub const MAX_RANGES: usize = 20;
/// The ranges of one report, held without allocation.
pub type Ranges = heapless::Vec<AnchorRange, MAX_RANGES>;

/// `s`, cut at the capacity (on a character boundary).
fn text<const N: usize>(s: &str) -> heapless::String<N> {
    let mut out = heapless::String::new();
    for c in s.chars() {
        if out.push(c).is_err() {
            break;
        }
    }
    out
}

/// A range to an anchor, with the anchor's position when the tag reports it.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct AnchorRange {
    /// 16-bit short id in a tag's report, 64-bit id in an anchor's.
    pub id: u64,
    pub distance_mm: u32,
    pub quality: u8,
    pub anchor: Option<Position>,
}

/// What a malformed frame or line was.
#[derive(Clone, Debug, PartialEq, Eq, thiserror::Error)]
pub enum UwbError {
    #[error("TLV response too short ({0} bytes)")]
    Short(usize),
    #[error("TLV response does not start with the return value 40 01")]
    NoReturnValue,
    #[error("the module returned error code {0}")]
    Module(u8),
    #[error("TLV {kind:#04x} of length {len} does not fit the {remaining} remaining bytes")]
    Truncated { kind: u8, len: u8, remaining: usize },
    #[error("TLV {kind:#04x} has length {len}, expected {expected}")]
    WrongLength { kind: u8, len: u8, expected: usize },
    #[error("the response has no position")]
    NoPosition,
    #[error("malformed line '{line}': {reason}")]
    Line { line: LineText, reason: &'static str },
    #[error("more than {MAX_RANGES} ranges")]
    TooManyRanges,
    #[error("a line longer than {} bytes was dropped", ListenerDecoder::MAX_LINE)]
    LineTooLong,
    #[error("{0} received bytes were dropped: more than {max} waited to be read", max = ListenerDecoder::MAX_INPUT)]
    InputOverflow(usize),
}

/// TLV requests of the generic API.
pub mod request {
    /// `dwm_pos_get`.
    pub const POS_GET: [u8; 2] = [0x02, 0x00];
    /// `dwm_loc_get`.
    pub const LOC_GET: [u8; 2] = [0x0C, 0x00];

    /// `dwm_upd_rate_set`: update and stationary periods in units of 100 ms.
    pub fn upd_rate_set(update: u16, stationary: u16) -> [u8; 6] {
        let (u, s) = (update.to_le_bytes(), stationary.to_le_bytes());
        [0x03, 0x04, u[0], u[1], s[0], s[1]]
    }
}

/// The byte positions of the TLV values (`uwb.md` §3).
pub mod field {
    use core::ops::Range;
    /// A response begins with the return value TLV `40 01 code`.
    pub const RETURN_VALUE: [u8; 2] = [0x40, 0x01];
    pub const RETURN_CODE: usize = 2;
    pub const FIRST_TLV: usize = 3;
    /// Type 0x41, position: x, y, z (i32 mm), quality factor (percent).
    pub const POSITION_TYPE: u8 = 0x41;
    pub const POSITION_LEN: usize = 13;
    pub const X: Range<usize> = 0..4;
    pub const Y: Range<usize> = 4..8;
    pub const Z: Range<usize> = 8..12;
    pub const QUALITY: usize = 12;
}

fn i32_in(v: &[u8], r: core::ops::Range<usize>) -> i32 {
    i32::from_le_bytes([v[r.start], v[r.start + 1], v[r.start + 2], v[r.start + 3]])
}

/// A position TLV's value (exactly [`field::POSITION_LEN`] bytes, checked by the caller).
fn position(v: &[u8]) -> Position {
    Position {
        x_mm: i32_in(v, field::X),
        y_mm: i32_in(v, field::Y),
        z_mm: i32_in(v, field::Z),
        quality: v[field::QUALITY],
    }
}

/// The TLVs of a response after its return value (`40 01 00`), read in place: each item is (type, value), or
/// the error that ends the walk.
struct Tlvs<'a> {
    rest: &'a [u8],
}

/// The TLVs of a response, checked whole first (a damaged one anywhere is the response's error).
fn checked_tlvs(resp: &[u8]) -> Result<impl Iterator<Item = (u8, &[u8])>, UwbError> {
    for tlv in tlvs(resp)? {
        tlv?;
    }
    Ok(tlvs(resp)?.flatten())
}

fn tlvs(resp: &[u8]) -> Result<Tlvs<'_>, UwbError> {
    if resp.len() < field::FIRST_TLV {
        return Err(UwbError::Short(resp.len()));
    }
    if resp[..2] != field::RETURN_VALUE {
        return Err(UwbError::NoReturnValue);
    }
    if resp[field::RETURN_CODE] != 0 {
        return Err(UwbError::Module(resp[field::RETURN_CODE]));
    }
    Ok(Tlvs {
        rest: &resp[field::FIRST_TLV..],
    })
}

impl<'a> Iterator for Tlvs<'a> {
    type Item = Result<(u8, &'a [u8]), UwbError>;
    fn next(&mut self) -> Option<Self::Item> {
        let rest = self.rest;
        let (&kind, after) = rest.split_first()?;
        let Some((&len, value)) = after.split_first() else {
            self.rest = &[];
            return Some(Err(UwbError::Truncated {
                kind,
                len: 0,
                remaining: 0,
            }));
        };
        if value.len() < len as usize {
            self.rest = &[];
            return Some(Err(UwbError::Truncated {
                kind,
                len,
                remaining: value.len(),
            }));
        }
        self.rest = &value[len as usize..];
        Some(Ok((kind, &value[..len as usize])))
    }
}

/// The position of a `dwm_pos_get` (or the first part of a `dwm_loc_get`) response.
pub fn parse_pos_get(resp: &[u8]) -> Result<Position, UwbError> {
    for (kind, v) in checked_tlvs(resp)? {
        if kind == field::POSITION_TYPE {
            return if v.len() == field::POSITION_LEN {
                Ok(position(v))
            } else {
                Err(UwbError::WrongLength {
                    kind,
                    len: v.len() as u8,
                    expected: 13,
                })
            };
        }
    }
    Err(UwbError::NoPosition)
}

/// A `dwm_loc_get` response: the node's position and its ranges (a tag's to anchors with their positions,
/// 0x49; an anchor's to tags, 0x48).
pub fn parse_loc_get(resp: &[u8]) -> Result<(Option<Position>, Ranges), UwbError> {
    let mut pos = None;
    let mut ranges = Ranges::new();
    for (kind, v) in checked_tlvs(resp)? {
        match kind {
            field::POSITION_TYPE if v.len() == field::POSITION_LEN => pos = Some(position(v)),
            field::POSITION_TYPE => {
                return Err(UwbError::WrongLength {
                    kind,
                    len: v.len() as u8,
                    expected: 13,
                })
            }
            0x49 | 0x48 => {
                let item = if kind == 0x49 { 20 } else { 13 };
                let n = *v.first().ok_or(UwbError::WrongLength {
                    kind,
                    len: 0,
                    expected: 1,
                })? as usize;
                if v.len() != 1 + item * n {
                    return Err(UwbError::WrongLength {
                        kind,
                        len: v.len() as u8,
                        expected: 1 + item * n,
                    });
                }
                for k in 0..n {
                    let e = &v[1 + item * k..1 + item * (k + 1)];
                    let (id, at) = if kind == 0x49 {
                        (u16::from_le_bytes([e[0], e[1]]) as u64, 2)
                    } else {
                        (u64::from_le_bytes([e[0], e[1], e[2], e[3], e[4], e[5], e[6], e[7]]), 8)
                    };
                    ranges
                        .push(AnchorRange {
                            id,
                            distance_mm: u32::from_le_bytes([e[at], e[at + 1], e[at + 2], e[at + 3]]),
                            quality: e[at + 4],
                            anchor: (kind == 0x49).then(|| position(&e[at + 5..at + 18])),
                        })
                        .map_err(|_| UwbError::TooManyRanges)?;
                }
            }
            _ => {}
        }
    }
    Ok((pos, ranges))
}

/// A meaningful shell line.
#[derive(Clone, Debug, PartialEq, Eq)]
pub enum ShellLine {
    /// `lep`: the node's own position.
    Own(Position),
    /// A passive listener's report of one tag: slot index, the tag's 4-hex-digit id, position.
    Tag { index: u8, id: TagId, position: Position },
    /// `lec`: ranges to anchors (with their positions) and the position when the location engine runs.
    Ranges { ranges: Ranges, position: Option<Position> },
    /// Anything else (the prompt, echoes, banners, other commands' output).
    Other(LineText),
}

/// Metres with decimals ("2.55", "-0.03") to millimetres; None for nan or garbage.
fn mm(field: &str) -> Option<i32> {
    let v: f64 = field.trim().parse().ok()?;
    (v.is_finite() && v.abs() < 2.0e6).then(|| (v * 1000.0).round() as i32)
}

fn quality(field: &str) -> Option<u8> {
    field.trim().parse::<u8>().ok().filter(|&q| q <= 100)
}

/// Parses one shell line (without its terminator).
pub fn parse_line(line: &str) -> Result<ShellLine, UwbError> {
    let line = line.trim();
    let err = |reason: &'static str| UwbError::Line {
        line: text(line),
        reason,
    };
    // The longest line a listener sends (DIST with 15 anchors) has 97 fields.
    let mut f = heapless::Vec::<&str, 128>::new();
    for field in line.split(',') {
        f.push(field).map_err(|_| err("more than 128 fields"))?;
    }
    let pos_at = |k: usize| -> Option<Position> {
        Some(Position {
            x_mm: mm(f.get(k)?)?,
            y_mm: mm(f.get(k + 1)?)?,
            z_mm: mm(f.get(k + 2)?)?,
            quality: quality(f.get(k + 3)?)?,
        })
    };
    match f[0] {
        "POS" if f.len() == 5 => pos_at(1).map(ShellLine::Own).ok_or_else(|| err("bad POS fields")),
        "POS" if f.len() >= 7 => {
            let index = f[1].trim().parse::<u8>().map_err(|_| err("bad tag index"))?;
            let position = pos_at(3).ok_or_else(|| err("bad tag position"))?;
            Ok(ShellLine::Tag {
                index,
                id: text(f[2].trim()),
                position,
            })
        }
        "POS" => Err(err("a POS line with a wrong number of fields")),
        "DIST" => {
            let n: usize = f
                .get(1)
                .and_then(|s| s.trim().parse().ok())
                .ok_or_else(|| err("bad anchor count"))?;
            if n > 15 || f.len() < 2 + 6 * n {
                return Err(err("fewer fields than the anchor count needs"));
            }
            let mut ranges = Ranges::new();
            for k in 0..n {
                let a = &f[2 + 6 * k..2 + 6 * (k + 1)];
                let id = u64::from_str_radix(a[1].trim(), 16).map_err(|_| err("bad anchor id"))?;
                let (x, y, z, d) = (mm(a[2]), mm(a[3]), mm(a[4]), mm(a[5]));
                let (Some(x), Some(y), Some(z), Some(d)) = (x, y, z, d) else {
                    return Err(err("bad anchor fields"));
                };
                ranges
                    .push(AnchorRange {
                        id,
                        distance_mm: d.max(0) as u32,
                        quality: 100,
                        anchor: Some(Position {
                            x_mm: x,
                            y_mm: y,
                            z_mm: z,
                            quality: 100,
                        }),
                    })
                    .map_err(|_| UwbError::TooManyRanges)?;
            }
            let rest = &f[2 + 6 * n..];
            let position = match rest.first() {
                None => None,
                Some(&"POS") if rest.len() == 5 => Some(pos_at(2 + 6 * n + 1).ok_or_else(|| err("bad POS fields"))?),
                _ => return Err(err("unexpected fields after the anchors")),
            };
            Ok(ShellLine::Ranges { ranges, position })
        }
        _ => Ok(ShellLine::Other(text(line))),
    }
}

/// Emits a passive listener's line for one tag (metres with two decimals, z 0): what [`parse_line`] reads as
/// [`ShellLine::Tag`], and what the emulated DWM1001 sends.
pub fn emit_listener_line(index: u8, id: &str, x: f32, y: f32, quality: u8, out: &mut Vec<u8>) {
    use std::io::Write;
    // Writing into a Vec cannot fail.
    let _ = write!(out, "POS,{index},{id},{x:.2},{y:.2},0.00,{quality},1\r\n");
}

/// The stream decoder of the DWM1001's UART (shell or listener): LF-terminated lines (CR removed, at most
/// [`ListenerDecoder::MAX_LINE`] bytes), each parsed by [`parse_line`] when `next` reaches its end. A
/// [`crate::codec::Decoder`]; bytes wait in a bounded input ([`ListenerDecoder::MAX_INPUT`]; an overflow is
/// reported as [`UwbError::InputOverflow`]).
#[derive(Debug)]
pub struct ListenerDecoder {
    input: crate::codec::InputBuffer,
    line: heapless::Vec<u8, { ListenerDecoder::MAX_LINE }>,
    overflow: bool,
    /// The line under way lost bytes to an input overflow (already reported): drop it at its end.
    cut: bool,
}

impl Default for ListenerDecoder {
    fn default() -> Self {
        Self::new()
    }
}

impl ListenerDecoder {
    pub const MAX_LINE: usize = 512;
    /// The most received bytes held before `next` reads them (about a second of ten tags at 10 Hz).
    pub const MAX_INPUT: usize = 8 * 1024;

    pub fn new() -> Self {
        ListenerDecoder {
            input: crate::codec::InputBuffer::with_capacity(Self::MAX_INPUT),
            line: heapless::Vec::new(),
            overflow: false,
            cut: false,
        }
    }
}

impl crate::codec::Decoder for ListenerDecoder {
    type Event = ShellLine;
    type Error = UwbError;

    fn push(&mut self, bytes: &[u8]) {
        self.input.push(bytes);
    }

    fn next(&mut self) -> Option<Result<ShellLine, UwbError>> {
        let dropped = self.input.take_dropped();
        if dropped > 0 {
            // The bytes lost may have cut the line under way.
            self.line.clear();
            self.cut = true;
            return Some(Err(UwbError::InputOverflow(dropped)));
        }
        while let Some(b) = self.input.bytes_mut().pop_front() {
            match b {
                b'\n' => {
                    let event = if self.cut {
                        None
                    } else if self.overflow {
                        Some(Err(UwbError::LineTooLong))
                    } else if !self.line.is_empty() {
                        Some(parse_line(&String::from_utf8_lossy(&self.line)))
                    } else {
                        None
                    };
                    self.line.clear();
                    self.overflow = false;
                    self.cut = false;
                    if event.is_some() {
                        return event;
                    }
                }
                b'\r' => {}
                _ => {
                    if self.line.push(b).is_err() {
                        self.overflow = true;
                    }
                }
            }
        }
        None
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
    fn pos_get_of_the_guide() {
        let p = parse_pos_get(&hex("40 01 00 41 0D 79 00 00 00 32 00 00 00 FB 00 00 00 64")).unwrap();
        assert_eq!(
            p,
            Position {
                x_mm: 121,
                y_mm: 50,
                z_mm: 251,
                quality: 100
            }
        );
        assert_eq!(parse_pos_get(&hex("40 01 03")), Err(UwbError::Module(3)));
        assert_eq!(parse_pos_get(&hex("40 01 00")), Err(UwbError::NoPosition));
        assert!(matches!(
            parse_pos_get(&hex("40 01 00 41 0D 79 00")),
            Err(UwbError::Truncated { .. })
        ));
        assert_eq!(request::upd_rate_set(1, 1), [0x03, 0x04, 1, 0, 1, 0]);
    }

    #[test]
    fn loc_get_of_a_tag() {
        let frame = hex("40 01 00 41 0D F6 09 00 00 DA 07 00 00 AE 06 00 00 62 49 51 04 \
             51 11 28 19 00 00 64 88 13 00 00 40 1F 00 00 CA 08 00 00 64 \
             A8 0C 64 19 00 00 64 00 00 00 00 40 1F 00 00 CA 08 00 00 64 \
             1C 11 A8 0C 00 00 64 88 13 00 00 00 00 00 00 CA 08 00 00 64 \
             50 11 76 0C 00 00 64 00 00 00 00 00 00 00 00 CA 08 00 00 64");
        assert_eq!(frame.len(), 101);
        let (pos, ranges) = parse_loc_get(&frame).unwrap();
        assert_eq!(
            pos,
            Some(Position {
                x_mm: 2550,
                y_mm: 2010,
                z_mm: 1710,
                quality: 98
            })
        );
        assert_eq!(ranges.len(), 4);
        assert_eq!(
            (ranges[0].id, ranges[0].distance_mm, ranges[0].quality),
            (0x1151, 6440, 100)
        );
        assert_eq!(
            ranges[0].anchor,
            Some(Position {
                x_mm: 5000,
                y_mm: 8000,
                z_mm: 2250,
                quality: 100
            })
        );
        assert_eq!((ranges[3].id, ranges[3].distance_mm), (0x1150, 3190));
    }

    #[test]
    fn shell_lines_of_the_guide_and_listener() {
        assert_eq!(
            parse_line("POS,2.57,2.00,1.67,97").unwrap(),
            ShellLine::Own(Position {
                x_mm: 2570,
                y_mm: 2000,
                z_mm: 1670,
                quality: 97
            })
        );
        let lec = "DIST,4,AN0,1151,5.00,8.00,2.25,6.44,AN1,0CA8,0.00,8.00,2.25,6.50,AN2,111C,5.00,0.00,2.25,3.24,AN3,1150,0.00,0.00,2.25,3.19,POS,2.55,2.01,1.71,98";
        let ShellLine::Ranges { ranges, position } = parse_line(lec).unwrap() else {
            panic!()
        };
        assert_eq!(ranges.len(), 4);
        assert_eq!((ranges[1].id, ranges[1].distance_mm), (0x0CA8, 6500));
        assert_eq!(
            position,
            Some(Position {
                x_mm: 2550,
                y_mm: 2010,
                z_mm: 1710,
                quality: 98
            })
        );
        assert_eq!(
            parse_line("POS,1,0A3C,1.23,-4.56,7.89,20,86").unwrap(),
            ShellLine::Tag {
                index: 1,
                id: text("0A3C"),
                position: Position {
                    x_mm: 1230,
                    y_mm: -4560,
                    z_mm: 7890,
                    quality: 20
                }
            }
        );
        assert!(parse_line("POS,nan,2.00,1.67,97").is_err());
        assert!(parse_line("POS,1,2").is_err());
        assert!(parse_line("DIST,4,AN0,1151,5.00").is_err());
        assert_eq!(parse_line("dwm> lec").unwrap(), ShellLine::Other(text("dwm> lec")));
    }

    #[test]
    fn lines_split_and_stay_bounded() {
        use crate::codec::Decoder;
        let mut s = ListenerDecoder::new();
        let mut got = Vec::new();
        for bytes in [
            &b"POS,1,2"[..],
            b".00,3,4\r\n",
            &[b'x'; 1000],
            b"\nPOS,0.1,0.2,0.3,50\n",
        ] {
            s.push(bytes);
            got.extend(std::iter::from_fn(|| s.next()));
        }
        assert_eq!(
            got,
            vec![
                parse_line("POS,1,2.00,3,4"),
                Err(UwbError::LineTooLong),
                parse_line("POS,0.1,0.2,0.3,50")
            ]
        );
        assert!(got[0].is_ok() && got[2].is_ok());
    }

    #[test]
    fn an_input_overflow_is_reported_and_the_cut_line_dropped() {
        use crate::codec::Decoder;
        let mut d = ListenerDecoder::new();
        let line = b"POS,0,0001,1.00,2.00,0.00,90,1\r\n";
        let mut bytes = Vec::new();
        while bytes.len() < ListenerDecoder::MAX_INPUT + 10 {
            bytes.extend_from_slice(line);
        }
        d.push(&bytes);
        let dropped = bytes.len() - ListenerDecoder::MAX_INPUT;
        assert_eq!(d.next(), Some(Err(UwbError::InputOverflow(dropped))));
        let rest: Vec<_> = std::iter::from_fn(|| d.next()).collect();
        assert!(!rest.is_empty() && rest.iter().all(|l| matches!(l, Ok(ShellLine::Tag { .. }))));
        // The line the overflow cut is dropped, every later one is whole.
        let whole = ListenerDecoder::MAX_INPUT / line.len();
        assert!(rest.len() == whole || rest.len() == whole - 1, "{} lines", rest.len());
    }
}
