//! An emulated Hokuyo URG-04LX: a SCIP 2.0 responder (`hokuyo_scip2.md`) that answers the host's requests and
//! streams MD/MS scans, one every 100 ms (the sensor's 600 rpm), from ranges the caller ray casts.

use super::{hokuyo_scan, hokuyo_status};
use crate::hokuyo::{Request, MAX_RANGE_MM, MIN_VALID_MM};
use rpl_core::laser::{FIRST_STEP, N_BEAMS};

/// The responder's state.
#[derive(Debug, Default)]
pub struct Urg {
    line: Vec<u8>,
    laser_on: bool,
    /// The active MD/MS request and the scans it still wants (None: until QT).
    streaming: Option<(Request, Option<u32>)>,
    /// A pending GD/GS request, answered with the next scan.
    single: Vec<Request>,
    /// Scans taken since the stream started (for MD/MS's `interval`: scans skipped between sent ones).
    taken: u32,
}

impl Urg {
    pub fn new() -> Self {
        Self::default()
    }

    /// Bytes from the host; returns the immediate replies.
    pub fn receive(&mut self, bytes: &[u8]) -> Vec<u8> {
        let mut out = Vec::new();
        for &b in bytes {
            if b == b'\n' || b == b'\r' {
                if !self.line.is_empty() {
                    let line = std::mem::take(&mut self.line);
                    out.extend(self.answer(&line));
                }
            } else if self.line.len() < 64 {
                self.line.push(b);
            }
        }
        out
    }

    fn answer(&mut self, line: &[u8]) -> Vec<u8> {
        let Ok(request) = Request::parse(line) else {
            // SCIP 2.0 answers an unknown command with status 0E.
            return hokuyo_status(line, b"0E");
        };
        match request {
            Request::Scip2 | Request::Vv | Request::Pp | Request::Ii => hokuyo_status(line, b"00"),
            Request::Bm => {
                let status = if self.laser_on { b"02" } else { b"00" };
                self.laser_on = true;
                hokuyo_status(line, status)
            }
            Request::Qt | Request::Rs => {
                self.laser_on = false;
                self.streaming = None;
                hokuyo_status(line, b"00")
            }
            Request::Get { .. } => {
                if !self.laser_on {
                    // GD/GS with the laser off: status 10 ("laser is off").
                    return hokuyo_status(line, b"10");
                }
                self.single.push(request);
                Vec::new()
            }
            Request::Measure { scans, .. } => {
                // MD/MS turns the laser on; the acknowledgement is the echo with status 00.
                self.laser_on = true;
                self.streaming = Some((request, (scans > 0).then_some(scans as u32)));
                self.taken = 0;
                hokuyo_status(line, b"00")
            }
        }
    }

    /// One completed scan at sensor time `timestamp_ms`: `ranges_m[i]` is beam i of a full scan (step 44 + i),
    /// infinite for no return. Returns the scan replies due (MD/MS stream and pending GD/GS).
    pub fn scan(&mut self, timestamp_ms: u32, ranges_m: &[f32; N_BEAMS]) -> Vec<u8> {
        let mut out = Vec::new();
        for request in std::mem::take(&mut self.single) {
            out.extend(hokuyo_scan(&request, timestamp_ms, &values(&request, ranges_m)));
        }
        if let Some((request, remaining)) = self.streaming {
            let Request::Measure { interval, .. } = request else {
                return out;
            };
            self.taken += 1;
            if (self.taken - 1) % (interval as u32 + 1) == 0 {
                // The echo carries the scans still to come (00 for an endless stream).
                let echo = match remaining {
                    Some(r) => request.with_scans((r - 1) as u8),
                    None => request,
                };
                out.extend(hokuyo_scan(&echo, timestamp_ms, &values(&request, ranges_m)));
                self.streaming = match remaining {
                    Some(1) => None,
                    Some(r) => Some((request, Some(r - 1))),
                    None => Some((request, None)),
                };
            }
        }
        out
    }
}

/// The values a scan request asks for: steps start..=end in groups of `cluster` (the group's nearest return,
/// as the sensor reports), mm; steps outside the measurement range give error code 0, the 2-character encoding
/// caps at 4095.
fn values(request: &Request, ranges_m: &[f32; N_BEAMS]) -> Vec<u32> {
    let (start, end, cluster, cap) = match *request {
        Request::Get {
            encoding,
            start,
            end,
            cluster,
        }
        | Request::Measure {
            encoding,
            start,
            end,
            cluster,
            ..
        } => (
            start,
            end,
            cluster.max(1),
            if encoding.width() == 2 { 4095 } else { MAX_RANGE_MM },
        ),
        _ => return Vec::new(),
    };
    let mm = |step: u16| -> Option<u32> {
        let i = step.checked_sub(FIRST_STEP)? as usize;
        let r = *ranges_m.get(i)?;
        // No return within reach: the sensor reports its maximum.
        Some(if r.is_finite() {
            ((r * 1000.0).round() as u32).clamp(MIN_VALID_MM, MAX_RANGE_MM)
        } else {
            MAX_RANGE_MM
        })
    };
    let steps: Vec<u16> = (start..=end).collect();
    steps
        .chunks(cluster as usize)
        .map(|g| g.iter().filter_map(|&s| mm(s)).min().map_or(0, |v| v.min(cap)))
        .collect()
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::codec::Decoder;
    use crate::hokuyo::{ReplyBody, ReplyParser};

    fn replies(bytes: &[u8]) -> Vec<crate::hokuyo::Reply> {
        let mut p = ReplyParser::new();
        p.push(bytes);
        std::iter::from_fn(|| p.next()).map(|r| r.unwrap()).collect()
    }

    #[test]
    fn the_runtime_start_up_gives_a_stream_of_full_scans() {
        let mut urg = Urg::new();
        let ack = urg.receive(b"SCIP2.0\nMD0044072501000\n");
        let acks = replies(&ack);
        assert_eq!(acks.len(), 2);
        assert!(acks.iter().all(|r| r.is_ok()));
        let mut ranges = [f32::INFINITY; N_BEAMS];
        ranges[340] = 1.2345;
        for k in 0..3 {
            let r = replies(&urg.scan(100 * k, &ranges));
            assert_eq!(r.len(), 1);
            let ReplyBody::Scan { timestamp_ms, values } = &r[0].body else {
                panic!("{r:?}")
            };
            assert_eq!(*timestamp_ms, 100 * k);
            assert_eq!(values.len(), N_BEAMS);
            assert_eq!(values[340], 1235);
            assert_eq!(values[0], MAX_RANGE_MM);
            assert_eq!(r[0].status, "99");
        }
        urg.receive(b"QT\n");
        assert!(urg.scan(400, &ranges).is_empty());
    }

    #[test]
    fn a_counted_ms_stream_with_interval_and_grouping_ends() {
        let mut urg = Urg::new();
        urg.receive(b"MS0044072503102\n");
        let ranges = [2.0; N_BEAMS];
        let sent: Vec<_> = (0..8).map(|k| replies(&urg.scan(k * 100, &ranges))).collect();
        // Every other scan is sent, two of them, then the stream ends.
        assert_eq!(sent.iter().map(Vec::len).collect::<Vec<_>>(), [1, 0, 1, 0, 0, 0, 0, 0]);
        let ReplyBody::Scan { values, .. } = &sent[0][0].body else {
            panic!()
        };
        assert_eq!(values.len(), N_BEAMS.div_ceil(3));
        assert_eq!(sent[0][0].echo, "MS0044072503101");
        assert_eq!(sent[2][0].echo, "MS0044072503100");
    }

    #[test]
    fn single_scans_need_the_laser_and_unknown_commands_are_refused() {
        let mut urg = Urg::new();
        assert_eq!(replies(&urg.receive(b"GD0044072501\n"))[0].status, "10");
        assert!(urg.receive(b"XX\n").starts_with(b"XX\n0E"));
        urg.receive(b"BM\n");
        urg.receive(b"GD0384038401\n");
        let r = replies(&urg.scan(5, &[0.5; N_BEAMS]));
        assert_eq!(
            r[0].body,
            ReplyBody::Scan {
                timestamp_ms: 5,
                values: heapless::Vec::from_slice(&[500]).unwrap()
            }
        );
    }
}
