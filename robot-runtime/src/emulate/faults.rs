//! Faults injected between the emulated devices and the runtime on a seeded schedule (the soak: `rpl-tools
//! soak`): bursts of garbage, frames cut, duplicated or delayed, a device that falls silent (a laser that stops
//! answering, UWB dropouts, a base that stops answering), laser error codes, a clock that jumps, a port that
//! vanishes. Each fault says what the runtime must do about it ([`Fault::expected`]): carry on (the decoders
//! step over damage, an input a little late is not stale), or stop and say why within a bound.
//!
//! The faults change the bytes before the runtime reads them, so they are in the recording and a replay
//! reproduces the run's commands; the schedule is a pure function of the seed.

use crate::control::{Port, StopReason, Timeouts};
use rand::{RngExt, SeedableRng};
use rand_chacha::ChaCha8Rng;

/// One fault, from `at_ms` (the devices' clock) on.
#[derive(Clone, Debug, PartialEq)]
pub struct Fault {
    pub at_ms: u64,
    pub kind: Kind,
}

/// What goes wrong.
#[derive(Clone, Debug, PartialEq, Eq)]
pub enum Kind {
    /// `bytes` random bytes before the port's next chunk.
    Garbage { port: Port, bytes: usize },
    /// The port's next chunk loses its second half.
    Cut { port: Port },
    /// The port's next chunk arrives twice.
    Duplicate { port: Port },
    /// The port's chunks are held back `ms` (then delivered, in order).
    Delay { port: Port, ms: u64 },
    /// Nothing arrives from the port for `ms`.
    Silence { port: Port, ms: u64 },
    /// The next scan reports error code 1 (no echo) on `beams` consecutive steps.
    LaserErrors { beams: usize },
    /// The runtime's clock jumps ahead by `ms` (a laptop that froze). At a period's boundary, before its tick,
    /// every input is then old: the robot stops for the laser (checked first). Between a period's inputs and
    /// its tick, inputs that arrive after the jump carry the new clock and are fresh: the robot carries on
    /// (the schedule draws jumps on boundaries, the case that must stop).
    ClockJump { ms: u64 },
    /// The port vanishes (as a serial reader thread reports it): the run ends.
    PortLost { port: Port },
}

/// What the runtime must do about a fault.
#[derive(Clone, Debug, PartialEq)]
pub enum Expected {
    /// Carry on: no stop because of it.
    CarryOn,
    /// Stop for `reason` within `within_ms` of the fault, not before `after_ms` (an input's timeout).
    Stop {
        reason: StopReason,
        after_ms: u64,
        within_ms: u64,
    },
}

impl Fault {
    /// What the runtime must do, with the run's timeouts. A fault that stalls a port past its timeout stops
    /// the robot for that input; one shorter than it does not (within a margin of one period either way, so
    /// the schedule never draws a length near a timeout).
    pub fn expected(&self, to: &Timeouts) -> Expected {
        let timeout_ms = |p: Port| timeout_ms(to, p);
        let stale = |p: Port| match p {
            Port::Laser => StopReason::StaleLaser,
            Port::Base => StopReason::StaleBase,
            Port::Uwb => StopReason::StaleUwb,
        };
        match &self.kind {
            Kind::Delay { port, ms } | Kind::Silence { port, ms } if *ms > timeout_ms(*port) => Expected::Stop {
                reason: stale(*port),
                after_ms: timeout_ms(*port),
                within_ms: *ms + 200,
            },
            // Every input is old at once: the laser is checked first.
            Kind::ClockJump { ms } if *ms > timeout_ms(Port::Laser) => Expected::Stop {
                reason: StopReason::StaleLaser,
                after_ms: 0,
                within_ms: 200,
            },
            Kind::PortLost { port } => Expected::Stop {
                reason: StopReason::External(lost(*port)),
                after_ms: 0,
                within_ms: 200,
            },
            _ => Expected::CarryOn,
        }
    }
}

/// `port`'s input timeout in ms.
fn timeout_ms(to: &Timeouts, port: Port) -> u64 {
    (1000.0 * to.of(port)) as u64
}

/// The reason a lost port is stopped for (as `drive` says it).
pub fn lost(port: Port) -> String {
    format!("lost the {port:?} port: injected fault")
}

/// A run's faults: the ones to carry on through every `every_ms` on average from `from_ms` to `until_ms`,
/// and with probability `stop_share` one that must stop the robot, within `stop_within_ms` of `from_ms` (a run
/// in the corridor lasts about 10 s), drawn from `seed`.
pub fn schedule(
    seed: u64,
    from_ms: u64,
    until_ms: u64,
    every_ms: u64,
    stop_share: f64,
    stop_within_ms: u64,
    to: &Timeouts,
) -> Vec<Fault> {
    let mut rng = ChaCha8Rng::seed_from_u64(seed);
    let ports = [Port::Laser, Port::Base, Port::Uwb];
    let mut faults = Vec::new();
    let mut at = from_ms;
    loop {
        at += rng.random_range(every_ms / 2..=every_ms * 3 / 2).max(100);
        if at >= until_ms {
            break;
        }
        let port = ports[rng.random_range(0..3)];
        // Lengths well short of the port's timeout: by two periods (a laser silence can swallow two scans).
        let short =
            |rng: &mut ChaCha8Rng, p: Port| rng.random_range(10..=timeout_ms(to, p).saturating_sub(200).max(20));
        let kind = match rng.random_range(0..6) {
            0 => Kind::Garbage {
                port,
                bytes: rng.random_range(1..=300),
            },
            1 => Kind::Cut { port },
            2 => Kind::Duplicate { port },
            3 => Kind::Delay {
                port,
                ms: short(&mut rng, port),
            },
            4 => Kind::Silence {
                port,
                ms: short(&mut rng, port),
            },
            _ => Kind::LaserErrors {
                beams: rng.random_range(1..=682),
            },
        };
        faults.push(Fault { at_ms: at, kind });
    }
    let stop_by = (from_ms + stop_within_ms).min(until_ms);
    if rng.random_bool(stop_share) && stop_by > from_ms + 1000 {
        let at_ms = rng.random_range(from_ms + 1000..stop_by);
        let port = ports[rng.random_range(0..3)];
        let long = |p: Port| timeout_ms(to, p) + 300;
        let kind = match rng.random_range(0..4) {
            0 => Kind::Silence { port, ms: long(port) },
            1 => Kind::Delay { port, ms: long(port) },
            2 => Kind::ClockJump {
                ms: rng.random_range(500..=5000),
            },
            _ => Kind::PortLost { port },
        };
        // A clock jump on a period's boundary (the world starts on one): the tick sees every input old.
        let at_ms = match kind {
            Kind::ClockJump { .. } => at_ms - at_ms % 100,
            _ => at_ms,
        };
        // Nothing else from the stopping fault on: its stop is the one to check.
        faults.retain(|f| f.at_ms < at_ms);
        faults.push(Fault { at_ms, kind });
    }
    faults
}

/// Applies a schedule to the bytes the devices send.
#[derive(Debug)]
pub struct Injector {
    pending: std::collections::VecDeque<Fault>,
    rng: ChaCha8Rng,
    /// Per port: silent until, held until (ms), and the held chunks.
    silent_until: [u64; 3],
    held_until: [u64; 3],
    held: [Vec<Vec<u8>>; 3],
    /// One-shot faults waiting for the port's next chunk.
    next_chunk: Vec<Kind>,
    laser_errors: Option<usize>,
    clock_ms: u64,
    lost: Option<Port>,
    /// Every fault applied, with the time it took effect.
    pub applied: Vec<Fault>,
}

impl Injector {
    pub fn new(faults: Vec<Fault>, seed: u64) -> Self {
        Injector {
            pending: faults.into(),
            rng: ChaCha8Rng::seed_from_u64(seed ^ 0x5EED_FA17),
            silent_until: [0; 3],
            held_until: [0; 3],
            held: Default::default(),
            next_chunk: Vec::new(),
            laser_errors: None,
            clock_ms: 0,
            lost: None,
            applied: Vec::new(),
        }
    }

    /// The faults due at `t_ms` take effect.
    pub fn advance(&mut self, t_ms: u64) {
        while self.pending.front().is_some_and(|f| f.at_ms <= t_ms) {
            let Some(f) = self.pending.pop_front() else { break };
            match &f.kind {
                Kind::Silence { port, ms } => self.silent_until[*port as usize] = t_ms + ms,
                Kind::Delay { port, ms } => self.held_until[*port as usize] = t_ms + ms,
                Kind::LaserErrors { beams } => self.laser_errors = Some(*beams),
                Kind::ClockJump { ms } => self.clock_ms += ms,
                Kind::PortLost { port } => self.lost = Some(*port),
                k => self.next_chunk.push(k.clone()),
            }
            self.applied.push(f);
        }
    }

    /// How far the runtime's clock is ahead of the devices' (ms).
    pub fn clock_offset_ms(&self) -> u64 {
        self.clock_ms
    }

    /// A port lost since the last call (once).
    pub fn take_lost(&mut self) -> Option<Port> {
        self.lost.take()
    }

    /// Error codes on how many steps of the next scan (once).
    pub fn take_laser_errors(&mut self) -> Option<usize> {
        self.laser_errors.take()
    }

    /// What the runtime receives at `t_ms` of `bytes` the device sent on `port` then: none, changed, twice,
    /// or later (with what a delay releases now).
    pub fn pass(&mut self, port: Port, t_ms: u64, bytes: &[u8]) -> Vec<Vec<u8>> {
        let p = port as usize;
        let mut out = Vec::new();
        if t_ms < self.silent_until[p] {
            return out;
        }
        let mut chunk = bytes.to_vec();
        let mut twice = false;
        if let Some(k) = self.next_chunk.iter().position(|k| chunk_port(k) == Some(port)) {
            match self.next_chunk.remove(k) {
                Kind::Garbage { bytes, .. } => {
                    let mut g: Vec<u8> = (0..bytes).map(|_| self.rng.random()).collect();
                    g.extend_from_slice(&chunk);
                    chunk = g;
                }
                Kind::Cut { .. } => chunk.truncate(chunk.len() / 2),
                Kind::Duplicate { .. } => twice = true,
                _ => {}
            }
        }
        if t_ms < self.held_until[p] {
            self.held[p].push(chunk.clone());
            if twice {
                self.held[p].push(chunk);
            }
            return out;
        }
        out.append(&mut self.release(port, t_ms));
        if twice {
            out.push(chunk.clone());
        }
        out.push(chunk);
        out
    }

    /// The chunks held on `port` whose delay has ended by `t_ms`.
    pub fn release(&mut self, port: Port, t_ms: u64) -> Vec<Vec<u8>> {
        let p = port as usize;
        if t_ms < self.held_until[p] {
            return Vec::new();
        }
        std::mem::take(&mut self.held[p])
    }
}

fn chunk_port(k: &Kind) -> Option<Port> {
    match k {
        Kind::Garbage { port, .. } | Kind::Cut { port } | Kind::Duplicate { port } => Some(*port),
        _ => None,
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_schedule_is_a_function_of_its_seed_and_stopping_faults_come_last() {
        let to = Timeouts::default();
        let a = schedule(7, 3000, 60_000, 1000, 1.0, 50_000, &to);
        assert_eq!(a, schedule(7, 3000, 60_000, 1000, 1.0, 50_000, &to));
        assert_ne!(a, schedule(8, 3000, 60_000, 1000, 1.0, 50_000, &to));
        let carry_on = schedule(7, 3000, 60_000, 1000, 0.0, 50_000, &to);
        assert!(carry_on.len() > 40, "{}", carry_on.len());
        assert!(carry_on.iter().all(|f| f.expected(&to) == Expected::CarryOn));
        let stops: Vec<_> = a.iter().filter(|f| f.expected(&to) != Expected::CarryOn).collect();
        assert_eq!(stops.len(), 1, "{stops:?}");
        assert_eq!(a.last(), Some(stops[0]));
        assert!(a.windows(2).all(|w| w[0].at_ms <= w[1].at_ms));
    }

    #[test]
    fn the_injector_silences_holds_cuts_and_repeats() {
        let mut i = Injector::new(
            vec![
                Fault {
                    at_ms: 10,
                    kind: Kind::Silence {
                        port: Port::Uwb,
                        ms: 100,
                    },
                },
                Fault {
                    at_ms: 10,
                    kind: Kind::Cut { port: Port::Base },
                },
                Fault {
                    at_ms: 10,
                    kind: Kind::Duplicate { port: Port::Laser },
                },
                Fault {
                    at_ms: 20,
                    kind: Kind::Delay {
                        port: Port::Base,
                        ms: 50,
                    },
                },
            ],
            1,
        );
        i.advance(10);
        assert!(i.pass(Port::Uwb, 10, b"abc").is_empty());
        assert_eq!(i.pass(Port::Base, 10, b"abcd"), vec![b"ab".to_vec()]);
        assert_eq!(i.pass(Port::Laser, 10, b"xy"), vec![b"xy".to_vec(), b"xy".to_vec()]);
        assert_eq!(i.pass(Port::Laser, 11, b"z"), vec![b"z".to_vec()]);
        i.advance(20);
        assert!(i.pass(Port::Base, 30, b"1").is_empty());
        assert!(i.pass(Port::Base, 50, b"2").is_empty());
        assert_eq!(
            i.pass(Port::Base, 70, b"3"),
            vec![b"1".to_vec(), b"2".to_vec(), b"3".to_vec()]
        );
        assert_eq!(i.pass(Port::Uwb, 110, b"u"), vec![b"u".to_vec()]);
        assert_eq!(i.applied.len(), 4);
    }
}
