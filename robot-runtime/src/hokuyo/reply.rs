//! SCIP 2.0 replies from a byte stream: `echo LF status+sum LF [data+sum LF]* LF`.
//!
//! Parsing allocates nothing: lines, the echo, the status, the scan's values and the parameters live in
//! fixed-capacity `heapless` buffers sized for the longest reply the parser accepts ([`ReplyParser::MAX_LINES`]
//! lines of at most [`ReplyParser::MAX_LINE`] bytes).

// Replies and errors hold their text and values inline (that is what keeps the parse path free of
// allocation), so they are large by design; boxing them would allocate again.
#![allow(clippy::large_enum_variant, clippy::result_large_err)]

use super::{checksum, decode, encode, Request};
use crate::codec::{Decoder, InputBuffer};

/// One line of a reply, without its LF.
pub type Line = heapless::Vec<u8, { ReplyParser::MAX_LINE }>;
/// Text of at most one line (an echo, a parameter's value).
pub type LineText = heapless::String<{ ReplyParser::MAX_LINE }>;
/// The most values a scan reply can carry: every data line full of 2-character values.
pub const MAX_VALUES: usize = ReplyParser::MAX_LINES * 64 / 2;
/// The most `key:value` lines of a VV/PP/II reply kept (the URG-04LX sends 5, 9 and 7).
pub const MAX_PARAMS: usize = 16;

/// A reply's meaning.
#[derive(Clone, Debug, PartialEq, Eq)]
pub enum ReplyBody {
    /// No data lines (acknowledgements, errors, BM/QT/RS, the MD start).
    Empty,
    /// A scan: the sensor's 24-bit timestamp (ms) and one raw value per step group (mm; below 20: error codes).
    Scan {
        timestamp_ms: u32,
        values: heapless::Vec<u32, MAX_VALUES>,
    },
    /// VV/PP/II `key:value` lines.
    Params(heapless::Vec<(heapless::String<16>, LineText), MAX_PARAMS>),
}

/// One reply.
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct Reply {
    /// The echoed command line.
    pub echo: LineText,
    /// The echoed command, when it is one this codec knows.
    pub request: Option<Request>,
    /// The status: two characters, or one for a SCIP 1.1 style reply.
    pub status: heapless::String<2>,
    pub body: ReplyBody,
}

impl Reply {
    /// Whether the status means success: `00`, `99` (scan data follows), and for the SCIP2.0 command also `0`
    /// and `0E` (a sensor already in SCIP 2.0 answers `0E`).
    pub fn is_ok(&self) -> bool {
        match self.status.as_str() {
            "00" | "99" => true,
            "0" | "0E" => self.request == Some(Request::Scip2),
            _ => false,
        }
    }

    /// The parameter `key` of a VV/PP/II reply.
    pub fn param(&self, key: &str) -> Option<&str> {
        match &self.body {
            ReplyBody::Params(p) => p.iter().find(|(k, _)| k == key).map(|(_, v)| v.as_str()),
            _ => None,
        }
    }
}

/// Bytes as text (invalid UTF-8 replaced, cut at the capacity): for echoes and parameters.
fn text<const N: usize>(bytes: &[u8]) -> heapless::String<N> {
    let mut out = heapless::String::new();
    for c in String::from_utf8_lossy(bytes).chars() {
        if out.push(c).is_err() {
            break;
        }
    }
    out
}

/// A reply that could not be decoded (it is skipped; the parser goes on with the next one).
#[derive(Clone, Debug, PartialEq, Eq, thiserror::Error)]
pub enum ScipError {
    #[error("a line longer than {} bytes", ReplyParser::MAX_LINE)]
    LineTooLong,
    #[error("a reply of more than {} lines", ReplyParser::MAX_LINES)]
    TooManyLines,
    #[error("{0} received bytes were dropped: more than {max} waited to be read", max = ReplyParser::MAX_INPUT)]
    InputOverflow(usize),
    #[error("reply to '{echo}': checksum mismatch on line {line}")]
    Checksum { echo: LineText, line: usize },
    #[error("reply to '{echo}': {reason}")]
    Malformed { echo: LineText, reason: &'static str },
    #[error("reply to '{echo}': {found} values where the request asks for {expected}")]
    ValueCount {
        echo: LineText,
        expected: usize,
        found: usize,
    },
}

/// Splits a byte stream into replies (a [`Decoder`]: `push` the bytes, then `next` until None). Bytes wait in
/// a bounded input buffer until `next` reads them, so a reply is parsed only when asked for.
#[derive(Debug)]
pub struct ReplyParser {
    input: InputBuffer,
    line: Line,
    lines: heapless::Vec<Line, { ReplyParser::MAX_LINES }>,
    damaged: Option<ScipError>,
}

impl Default for ReplyParser {
    fn default() -> Self {
        Self::new()
    }
}

impl ReplyParser {
    /// The longest line kept (the longest SCIP 2.0 line is 64 data characters + sum; parameter lines of II
    /// are longer, up to about 60 characters).
    pub const MAX_LINE: usize = 128;
    /// The most lines in a reply (a full 3-character scan has 36).
    pub const MAX_LINES: usize = 64;
    /// The most received bytes held before `next` reads them (seven full scans).
    pub const MAX_INPUT: usize = 16 * 1024;

    pub fn new() -> Self {
        ReplyParser {
            input: InputBuffer::with_capacity(Self::MAX_INPUT),
            line: Line::new(),
            lines: heapless::Vec::new(),
            damaged: None,
        }
    }

    fn damage_once(&mut self, e: ScipError) {
        if self.damaged.is_none() {
            self.damaged = Some(e);
        }
    }

    /// One byte; a reply (or error) when it completes one.
    fn byte(&mut self, b: u8) -> Option<Result<Reply, ScipError>> {
        match b {
            b'\n' => self.end_line(),
            b'\r' => None,
            _ => {
                if self.line.push(b).is_err() {
                    self.damage_once(ScipError::LineTooLong);
                }
                None
            }
        }
    }

    fn end_line(&mut self) -> Option<Result<Reply, ScipError>> {
        let line = core::mem::take(&mut self.line);
        if line.is_empty() {
            // An empty line ends a reply (a stray one between replies is ignored).
            if let Some(e) = self.damaged.take() {
                self.lines.clear();
                return Some(Err(e));
            }
            if self.lines.is_empty() {
                return None;
            }
            let reply = parse(&self.lines);
            self.lines.clear();
            return Some(reply);
        }
        // A known command's echo in the middle of a reply (and not a valid data line) means the reply's end
        // was lost: report it and start over with this line.
        if self.lines.len() >= 2 && Request::is_request(&line) && !checksum_ok(&line) {
            let e = self.damaged.take().unwrap_or_else(|| ScipError::Malformed {
                echo: text(&self.lines[0]),
                reason: "cut short by the next reply",
            });
            self.lines.clear();
            // Cannot fail: the list was just emptied.
            let _ = self.lines.push(line);
            return Some(Err(e));
        }
        if self.damaged.is_some() {
            return None;
        }
        if self.lines.push(line).is_err() {
            self.lines.clear();
            self.damage_once(ScipError::TooManyLines);
        }
        None
    }
}

fn checksum_ok(line: &[u8]) -> bool {
    line.split_last()
        .is_some_and(|(&sum, payload)| checksum(payload) == sum)
}

/// Checks a `payload + sum` line and returns the payload.
fn checked<'a>(line: &'a [u8], echo: &LineText, n: usize) -> Result<&'a [u8], ScipError> {
    match line.split_last() {
        // Under cargo-fuzz (`cfg(fuzzing)`) checksums pass, so that the fuzzer reaches the parsing behind them.
        Some((&sum, payload)) if checksum(payload) == sum || cfg!(fuzzing) => Ok(payload),
        _ => Err(ScipError::Checksum {
            echo: echo.clone(),
            line: n,
        }),
    }
}

/// Emits a scan reply to `request` (its echo; MD/MS answer `99`, GD/GS `00`), with the 24-bit `timestamp_ms`
/// and one raw value per step, in lines of 64 characters each followed by its checksum: what [`ReplyParser`] reads
/// back, and what the emulated URG-04LX sends.
pub fn emit_scan(request: &Request, timestamp_ms: u32, values_mm: &[u32], out: &mut Vec<u8>) {
    let width = request.scan_shape().map_or(3, |(e, _)| e.width());
    let status: &[u8] = if matches!(request, Request::Measure { .. }) {
        b"99b"
    } else {
        b"00P"
    };
    out.extend_from_slice(request.command().as_bytes());
    out.push(b'\n');
    out.extend_from_slice(status);
    out.push(b'\n');
    let ts = encode(timestamp_ms & 0xFF_FFFF, 4);
    out.extend_from_slice(&ts);
    out.push(checksum(&ts));
    out.push(b'\n');
    let data: Vec<u8> = values_mm.iter().flat_map(|&v| encode(v, width)).collect();
    for chunk in data.chunks(64) {
        out.extend_from_slice(chunk);
        out.push(checksum(chunk));
        out.push(b'\n');
    }
    out.push(b'\n');
}

/// Emits a reply with only a status (`00`, `0E`, ...) to a request line.
pub fn emit_status(request_line: &[u8], status: &[u8; 2], out: &mut Vec<u8>) {
    out.extend_from_slice(request_line);
    out.push(b'\n');
    out.extend_from_slice(status);
    out.push(checksum(status));
    out.extend_from_slice(b"\n\n");
}

impl Decoder for ReplyParser {
    type Event = Reply;
    type Error = ScipError;

    /// Holds the bytes for `next`; beyond [`ReplyParser::MAX_INPUT`] waiting bytes the oldest are dropped
    /// (reported by the next `next`).
    fn push(&mut self, bytes: &[u8]) {
        self.input.push(bytes);
    }

    /// The next complete reply (or error), if the held bytes complete one.
    fn next(&mut self) -> Option<Result<Reply, ScipError>> {
        let n = self.input.take_dropped();
        if n > 0 {
            // The bytes lost may have cut the reply under way.
            self.line.clear();
            self.lines.clear();
            self.damaged = None;
            return Some(Err(ScipError::InputOverflow(n)));
        }
        while let Some(b) = self.input.bytes_mut().pop_front() {
            if let Some(event) = self.byte(b) {
                return Some(event);
            }
        }
        None
    }
}

fn parse(lines: &[Line]) -> Result<Reply, ScipError> {
    let echo: LineText = text(&lines[0]);
    let malformed = |reason: &'static str| ScipError::Malformed {
        echo: echo.clone(),
        reason,
    };
    let request = Request::parse(&lines[0]).ok();
    let status_line = lines.get(1).ok_or_else(|| malformed("no status line"))?;
    let status = match status_line.len() {
        1 => text(status_line),
        3 => text(checked(status_line, &echo, 2)?),
        _ => return Err(malformed("the status line is not 1 or 3 characters")),
    };
    let data = &lines[2..];
    let body = match request {
        Some(_) if data.is_empty() => ReplyBody::Empty,
        Some(r @ (Request::Get { .. } | Request::Measure { .. })) => {
            let (encoding, expected) = r
                .scan_shape()
                .ok_or_else(|| malformed("a scan request with end before start"))?;
            let ts = checked(&data[0], &echo, 3)?;
            if ts.len() != 4 {
                return Err(malformed("the timestamp is not 4 characters"));
            }
            let timestamp_ms = decode(ts).ok_or_else(|| malformed("a timestamp character out of range"))?;
            // Values may straddle lines: decode over the lines' payloads as one character stream.
            let width = encoding.width();
            let mut values = heapless::Vec::new();
            let mut value = [0u8; 3];
            let mut have = 0;
            for (k, l) in data[1..].iter().enumerate() {
                for &c in checked(l, &echo, 4 + k)? {
                    value[have] = c;
                    have += 1;
                    if have == width {
                        let v = decode(&value[..width]).ok_or_else(|| malformed("a data character out of range"))?;
                        values.push(v).map_err(|_| ScipError::ValueCount {
                            echo: echo.clone(),
                            expected,
                            found: MAX_VALUES + 1,
                        })?;
                        have = 0;
                    }
                }
            }
            if have != 0 {
                return Err(malformed("the data is not a whole number of values"));
            }
            if values.len() != expected {
                return Err(ScipError::ValueCount {
                    echo: echo.clone(),
                    expected,
                    found: values.len(),
                });
            }
            ReplyBody::Scan { timestamp_ms, values }
        }
        Some(Request::Vv | Request::Pp | Request::Ii) => {
            let mut params = heapless::Vec::new();
            for (k, l) in data.iter().enumerate() {
                // `text;sum`, the sum over the text (some firmware may include the ';': accept both, as urg_c does).
                let ok = l.len() >= 2 && {
                    let (body, sum) = (&l[..l.len() - 2], l[l.len() - 1]);
                    l[l.len() - 2] == b';' && (checksum(body) == sum || checksum(&l[..l.len() - 1]) == sum)
                };
                if !ok {
                    return Err(ScipError::Checksum {
                        echo: echo.clone(),
                        line: 3 + k,
                    });
                }
                let body = &l[..l.len() - 2];
                let colon = body
                    .iter()
                    .position(|&c| c == b':')
                    .ok_or_else(|| malformed("a parameter line without ':'"))?;
                let (key, value) = (&body[..colon], &body[colon + 1..]);
                if key.len() > 16 {
                    return Err(malformed("a parameter name longer than 16 characters"));
                }
                params
                    .push((text(key), text(value)))
                    .map_err(|_| malformed("more parameter lines than kept"))?;
            }
            ReplyBody::Params(params)
        }
        Some(_) => return Err(malformed("data lines where none belong")),
        None => return Err(malformed("not a reply to a known command")),
    };
    Ok(Reply {
        echo,
        request,
        status,
        body,
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    fn replies(bytes: &[u8]) -> Vec<Result<Reply, ScipError>> {
        let mut p = ReplyParser::new();
        p.push(bytes);
        std::iter::from_fn(|| p.next()).collect()
    }

    #[test]
    fn the_md_example_of_the_spec() {
        let mut bytes = b"MD0384038601000\n00P\n\n".to_vec();
        bytes.extend_from_slice(&[
            0x4D, 0x44, 0x30, 0x33, 0x38, 0x34, 0x30, 0x33, 0x38, 0x36, 0x30, 0x31, 0x30, 0x30, 0x30, 0x0A, 0x39, 0x39,
            0x62, 0x0A, 0x30, 0x4E, 0x39, 0x30, 0x57, 0x0A, 0x30, 0x3F, 0x58, 0x30, 0x3F, 0x59, 0x31, 0x44, 0x68, 0x5C,
            0x0A, 0x0A,
        ]);
        let r = replies(&bytes);
        assert_eq!(r.len(), 2);
        let ack = r[0].as_ref().unwrap();
        assert_eq!((ack.status.as_str(), &ack.body), ("00", &ReplyBody::Empty));
        let scan = r[1].as_ref().unwrap();
        assert!(scan.is_ok());
        assert_eq!(
            scan.body,
            ReplyBody::Scan {
                timestamp_ms: 123_456,
                values: heapless::Vec::from_slice(&[1000, 1001, 5432]).unwrap()
            }
        );
    }

    #[test]
    fn mode_switch_and_laser_replies() {
        let r = replies(b"SCIP2.0\n0Ee\n\nBM\n02R\n\nQT\n00P\n\nSCIP2.0\n0\n\n");
        let r: Vec<Reply> = r.into_iter().map(Result::unwrap).collect();
        assert!(r[0].is_ok() && r[0].status == "0E");
        assert!(!r[1].is_ok() && r[1].status == "02");
        assert!(r[2].is_ok());
        assert!(r[3].is_ok() && r[3].status == "0");
    }

    #[test]
    fn a_reply_cut_short_by_the_next_is_reported() {
        // The first reply lost its terminating empty line.
        let r = replies(b"BM\n00P\nQT\n00P\n\n");
        assert_eq!(r.len(), 2);
        assert!(matches!(&r[0], Err(ScipError::Malformed { reason, .. }) if reason.contains("cut short")));
        assert!(r[1].as_ref().unwrap().is_ok());
    }

    #[test]
    fn damage_is_reported_and_skipped() {
        let good = b"QT\n00P\n\n";
        let mut bytes = b"GD0044072501\n00P\nZR3h8\n000\n\n".to_vec(); // bad timestamp sum
        bytes.extend_from_slice(good);
        bytes.extend_from_slice(&[b'x'; 300]);
        bytes.extend_from_slice(b"\n\n");
        bytes.extend_from_slice(good);
        let r = replies(&bytes);
        assert_eq!(r.len(), 4);
        assert!(matches!(r[0], Err(ScipError::Checksum { line: 3, .. })));
        assert!(r[1].as_ref().unwrap().is_ok());
        assert_eq!(r[2], Err(ScipError::LineTooLong));
        assert!(r[3].as_ref().unwrap().is_ok());
    }
}
