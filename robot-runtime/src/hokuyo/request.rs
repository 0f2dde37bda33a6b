//! SCIP 2.0 commands.

/// How distances are encoded in a scan reply.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Encoding {
    /// `GS`/`MS`: 2 characters, 12 bits (values above 4095 cannot be represented).
    TwoChar,
    /// `GD`/`MD`: 3 characters, 18 bits.
    ThreeChar,
}

impl Encoding {
    pub fn width(self) -> usize {
        match self {
            Encoding::TwoChar => 2,
            Encoding::ThreeChar => 3,
        }
    }
}

/// A request to the sensor.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Request {
    /// Switch to SCIP 2.0 (the URG-04LX may boot in SCIP 1.1).
    Scip2,
    /// Version information.
    Vv,
    /// Sensor parameters.
    Pp,
    /// Status information.
    Ii,
    /// Laser on.
    Bm,
    /// Laser off (and stop MD/MS).
    Qt,
    /// Reset (laser off, default speed and bit rate, timer reset).
    Rs,
    /// One scan of steps start..=end in groups of `cluster`.
    Get {
        encoding: Encoding,
        start: u16,
        end: u16,
        cluster: u8,
    },
    /// Continuous scans: `interval` scans skipped between transmitted ones, `scans` of them (0: until QT).
    Measure {
        encoding: Encoding,
        start: u16,
        end: u16,
        cluster: u8,
        interval: u8,
        scans: u8,
    },
}

/// The character positions of the scan requests (`hokuyo_scip2.md` §3): `GD` / `GS` start end cluster (12
/// characters), `MD` / `MS` the same then interval and scan count (15).
pub mod field {
    use core::ops::Range;
    pub const COMMAND: Range<usize> = 0..2;
    pub const START: Range<usize> = 2..6;
    pub const END: Range<usize> = 6..10;
    pub const CLUSTER: Range<usize> = 10..12;
    pub const INTERVAL: Range<usize> = 12..13;
    pub const SCANS: Range<usize> = 13..15;
    /// The length of a GD/GS and of an MD/MS command line.
    pub const GET_LEN: usize = CLUSTER.end;
    pub const MEASURE_LEN: usize = SCANS.end;
}

/// A command line that is not a request this codec knows.
#[derive(Clone, Debug, PartialEq, Eq, thiserror::Error)]
pub enum RequestError {
    #[error("not a known SCIP 2.0 request: {0:?}")]
    Unknown(String),
}

impl Request {
    /// The full scan the runtime streams: MD 0044-0725, no grouping, every scan, until QT.
    pub const FULL_SCAN: Request = Request::Measure {
        encoding: Encoding::ThreeChar,
        start: 44,
        end: 725,
        cluster: 1,
        interval: 0,
        scans: 0,
    };

    /// The command line without its LF (as the sensor echoes it).
    pub fn command(&self) -> String {
        let letter = |e: Encoding| if e == Encoding::ThreeChar { 'D' } else { 'S' };
        match *self {
            Request::Scip2 => "SCIP2.0".into(),
            Request::Vv => "VV".into(),
            Request::Pp => "PP".into(),
            Request::Ii => "II".into(),
            Request::Bm => "BM".into(),
            Request::Qt => "QT".into(),
            Request::Rs => "RS".into(),
            Request::Get {
                encoding,
                start,
                end,
                cluster,
            } => format!("G{}{start:04}{end:04}{cluster:02}", letter(encoding)),
            Request::Measure {
                encoding,
                start,
                end,
                cluster,
                interval,
                scans,
            } => {
                format!(
                    "M{}{start:04}{end:04}{cluster:02}{interval:01}{scans:02}",
                    letter(encoding)
                )
            }
        }
    }

    /// The same MD/MS request with `scans` in its scan count (a streamed scan's echo carries the scans still
    /// to come there); other requests unchanged.
    pub fn with_scans(self, scans: u8) -> Request {
        match self {
            Request::Measure {
                encoding,
                start,
                end,
                cluster,
                interval,
                ..
            } => Request::Measure {
                encoding,
                start,
                end,
                cluster,
                interval,
                scans,
            },
            r => r,
        }
    }

    /// The bytes to send.
    pub fn to_bytes(&self) -> Vec<u8> {
        let mut b = self.command().into_bytes();
        b.push(b'\n');
        b
    }

    /// Parses a command line (without terminator); an error if it is not one of these requests. Scan echoes of
    /// MD/MS carry the remaining scan count in place of the requested one: parse gives that count.
    pub fn parse(line: &[u8]) -> Result<Request, RequestError> {
        let unknown = || RequestError::Unknown(String::from_utf8_lossy(line).into_owned());
        Self::parse_known(line).ok_or_else(unknown)
    }

    fn parse_known(line: &[u8]) -> Option<Request> {
        let s = std::str::from_utf8(line).ok()?;
        // Optional string characters after ';' are a tag, not part of the command.
        let s = s.split(';').next()?;
        let num = |r: core::ops::Range<usize>| -> Option<u32> {
            let t = s.get(r)?;
            t.bytes().all(|c| c.is_ascii_digit()).then(|| t.parse().ok()).flatten()
        };
        // GD/MD: 3-character values; GS/MS: 2-character.
        let encoding = || {
            if s.as_bytes().get(1) == Some(&b'D') {
                Encoding::ThreeChar
            } else {
                Encoding::TwoChar
            }
        };
        Some(match s {
            "SCIP2.0" => Request::Scip2,
            "VV" => Request::Vv,
            "PP" => Request::Pp,
            "II" => Request::Ii,
            "BM" => Request::Bm,
            "QT" => Request::Qt,
            "RS" => Request::Rs,
            _ if s.len() == field::GET_LEN && matches!(s.get(field::COMMAND), Some("GD" | "GS")) => Request::Get {
                encoding: encoding(),
                start: num(field::START)? as u16,
                end: num(field::END)? as u16,
                cluster: num(field::CLUSTER)? as u8,
            },
            _ if s.len() == field::MEASURE_LEN && matches!(s.get(field::COMMAND), Some("MD" | "MS")) => {
                Request::Measure {
                    encoding: encoding(),
                    start: num(field::START)? as u16,
                    end: num(field::END)? as u16,
                    cluster: num(field::CLUSTER)? as u8,
                    interval: num(field::INTERVAL)? as u8,
                    scans: num(field::SCANS)? as u8,
                }
            }
            _ => return None,
        })
    }

    /// Whether `line` is one of these requests (no allocation).
    pub fn is_request(line: &[u8]) -> bool {
        Self::parse_known(line).is_some()
    }

    /// The scan's encoding and its number of values, for scan requests.
    pub fn scan_shape(&self) -> Option<(Encoding, usize)> {
        let (encoding, start, end, cluster) = match *self {
            Request::Get {
                encoding,
                start,
                end,
                cluster,
            } => (encoding, start, end, cluster),
            Request::Measure {
                encoding,
                start,
                end,
                cluster,
                ..
            } => (encoding, start, end, cluster),
            _ => return None,
        };
        if end < start {
            return None;
        }
        let cc = cluster.max(1) as usize;
        Some((encoding, (end - start) as usize / cc + 1))
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn commands_round_trip() {
        assert_eq!(Request::FULL_SCAN.to_bytes(), b"MD0044072501000\n");
        let gd = Request::Get {
            encoding: Encoding::ThreeChar,
            start: 44,
            end: 725,
            cluster: 1,
        };
        assert_eq!(gd.to_bytes(), b"GD0044072501\n");
        for r in [
            Request::Scip2,
            Request::Vv,
            Request::Pp,
            Request::Ii,
            Request::Bm,
            Request::Qt,
            Request::Rs,
            gd,
            Request::FULL_SCAN,
        ] {
            assert_eq!(Request::parse(r.command().as_bytes()), Ok(r));
        }
        assert_eq!(gd.scan_shape(), Some((Encoding::ThreeChar, 682)));
        assert_eq!(
            Request::parse(b"GD00x4072501"),
            Err(RequestError::Unknown("GD00x4072501".into()))
        );
        assert_eq!(Request::parse(b"MD0044072501000;tag"), Ok(Request::FULL_SCAN));
    }
}
