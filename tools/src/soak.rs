//! The soak: the robot's runtime against the emulated devices for a long simulated time with faults injected
//! on a seeded schedule (`rpl_runtime::emulate::faults`), run after run in the embedded corridor (an operator
//! restarts the robot after each stop). Every run is recorded (to memory) and replayed: its commands must be
//! the same, and its stop must be what its faults call for: the stop a stopping fault asks for, within its
//! bound, or, with only faults to carry on through, no stale-input or lost-port stop at all.

use crate::robot_sim::{run_timed, Scenario};
use rpl_runtime::control::{StopReason, Timeouts};
use rpl_runtime::emulate::faults::{self, Expected, Fault};
use rpl_runtime::session::replay;
use std::collections::BTreeMap;

/// What `rpl-tools soak` is asked for.
#[derive(Clone, Debug)]
pub struct SoakOptions {
    /// Stop once this many control periods have run (36,000: one hour).
    pub periods: u64,
    pub seed: u64,
    /// A fault to carry on through every this many ms on average.
    pub every_ms: u64,
    /// The share of runs given one fault that must stop the robot.
    pub stop_share: f64,
    /// Write every run's recording here as `run-K.mcap` (for `rpl-robot replay --check`, Foxglove).
    pub keep: Option<std::path::PathBuf>,
}

/// How the soak went.
#[derive(Clone, Debug, Default, serde::Serialize)]
pub struct SoakReport {
    pub runs: u64,
    pub periods: u64,
    /// Faults that took effect, by kind.
    pub faults: BTreeMap<String, u64>,
    /// Runs by how they ended.
    pub stops: BTreeMap<String, u64>,
    /// Runs whose replay gave every command again.
    pub replays_identical: u64,
    /// Runs whose stop was what their faults call for.
    pub as_expected: u64,
    /// What went wrong, per run (empty when the soak passed).
    pub failures: Vec<String>,
    /// Resident memory (KiB, Linux) after the first run, every 100 runs, and at the end: (runs done, KiB).
    pub rss_kib: Vec<(u64, u64)>,
}

impl SoakReport {
    pub fn passed(&self) -> bool {
        self.failures.is_empty() && self.runs > 0
    }
}

fn rss_kib() -> Option<u64> {
    let status = std::fs::read_to_string("/proc/self/status").ok()?;
    let line = status.lines().find(|l| l.starts_with("VmRSS:"))?;
    line.split_whitespace().nth(1)?.parse().ok()
}

/// A fault's kind without its numbers ("Silence(Uwb)").
fn kind_name(f: &Fault) -> String {
    let s = format!("{:?}", f.kind);
    let name = s.split([' ', '{']).next().unwrap_or_default().to_owned();
    let port = ["Laser", "Base", "Uwb"]
        .into_iter()
        .find(|p| s.contains(&format!("port: {p}")));
    match port {
        Some(p) => format!("{name}({p})"),
        None => name,
    }
}

fn stop_name(s: &Option<StopReason>) -> String {
    match s {
        None => "none (still running)".into(),
        Some(StopReason::External(why)) if why.starts_with("the simulated world ended") => "world ended".into(),
        Some(StopReason::External(why)) if why.starts_with("lost the") => "lost port".into(),
        Some(StopReason::External(why)) => why.clone(),
        Some(s) => format!("{s:?}"),
    }
}

/// Whether `stop` (at `stop_ms`) is what the run's `applied` faults call for; why not otherwise.
fn check(applied: &[Fault], stop: &Option<StopReason>, stop_ms: u64, to: &Timeouts) -> Result<(), String> {
    let stopping = applied.iter().find_map(|f| match f.expected(to) {
        Expected::Stop {
            reason,
            after_ms,
            within_ms,
        } => Some((f, reason, after_ms, within_ms)),
        Expected::CarryOn => None,
    });
    match stopping {
        Some((f, reason, after_ms, within_ms)) => {
            // The world may end the run (a collision, the goal) before the runtime could see the fault: before
            // its input's timeout had passed, and the period after.
            let ended_first = matches!(stop, Some(StopReason::GoalReached))
                || matches!(stop, Some(StopReason::External(w)) if !w.starts_with("lost the"));
            if ended_first && stop_ms < f.at_ms + after_ms + 100 {
                return Ok(());
            }
            if stop.as_ref() != Some(&reason) {
                return Err(format!(
                    "{:?} at {} ms called for {reason:?}, the run stopped: {stop:?}",
                    f.kind, f.at_ms
                ));
            }
            if stop_ms < f.at_ms || stop_ms > f.at_ms + within_ms {
                return Err(format!(
                    "{:?} at {} ms: stopped at {stop_ms} ms, not within {within_ms} ms",
                    f.kind, f.at_ms
                ));
            }
            Ok(())
        }
        None => match stop {
            Some(StopReason::StaleLaser | StopReason::StaleBase | StopReason::StaleUwb) => Err(format!(
                "stopped for {stop:?} at {stop_ms} ms with only faults to carry on through ({} of them)",
                applied.len()
            )),
            Some(StopReason::External(why)) if why.starts_with("lost the") => {
                Err(format!("stopped for a lost port with none lost: {why}"))
            }
            _ => Ok(()),
        },
    }
}

/// Runs the soak; `progress` is told the periods done after each run.
pub fn soak(options: &SoakOptions, mut progress: impl FnMut(u64)) -> Result<SoakReport, String> {
    let to = Timeouts::default();
    let mut report = SoakReport::default();
    let mut k = 0u64;
    while report.periods < options.periods {
        let run_seed = options.seed.wrapping_mul(1_000_003).wrapping_add(k);
        let scenario = Scenario {
            faults: faults::schedule(run_seed, 500, 120_000, options.every_ms, options.stop_share, 8_000, &to),
            ..Scenario::shipped("corridor", options.seed, k)
        };
        let mut recording = std::io::Cursor::new(Vec::new());
        let (run, _) = run_timed(&scenario, Some(&mut recording))?;
        let bytes = recording.into_inner();
        if let Some(dir) = &options.keep {
            let path = dir.join(format!("run-{k}.mcap"));
            std::fs::write(&path, &bytes).map_err(|e| format!("cannot write {}: {e}", path.display()))?;
        }
        report.runs += 1;
        report.periods += run.ticks;
        for f in &run.faults {
            *report.faults.entry(kind_name(f)).or_default() += 1;
        }
        *report.stops.entry(stop_name(&run.stop)).or_default() += 1;
        match replay(&bytes) {
            Ok(r) if r.first_mismatch.is_none() && r.ticks == run.ticks => report.replays_identical += 1,
            Ok(r) => report.failures.push(format!(
                "run {k}: the replay differs (ticks {} against {}, first mismatch {:?})",
                r.ticks,
                run.ticks,
                r.first_mismatch.map(|m| m.0)
            )),
            Err(e) => report
                .failures
                .push(format!("run {k}: the recording does not replay: {e}")),
        }
        let stop_ms = (run.seconds * 1000.0).round() as u64;
        match check(&run.faults, &run.stop, stop_ms, &to) {
            Ok(()) => report.as_expected += 1,
            Err(e) => report.failures.push(format!("run {k}: {e}")),
        }
        if k % 100 == 0 {
            report.rss_kib.extend(rss_kib().map(|r| (report.runs, r)));
        }
        progress(report.periods);
        k += 1;
    }
    report.rss_kib.extend(rss_kib().map(|r| (report.runs, r)));
    Ok(report)
}

#[cfg(test)]
mod tests {
    use super::*;
    use rpl_runtime::control::Port;
    use rpl_runtime::emulate::faults::Kind;

    #[test]
    fn a_stop_is_checked_against_the_fault_that_calls_for_it() {
        let to = Timeouts::default();
        let silence = Fault {
            at_ms: 5000,
            kind: Kind::Silence {
                port: Port::Base,
                ms: 600,
            },
        };
        let garbage = Fault {
            at_ms: 4000,
            kind: Kind::Garbage {
                port: Port::Laser,
                bytes: 10,
            },
        };
        let both = [garbage.clone(), silence];
        assert_eq!(check(&both, &Some(StopReason::StaleBase), 5300, &to), Ok(()));
        assert!(check(&both, &Some(StopReason::StaleLaser), 5300, &to).is_err());
        assert!(
            check(&both, &Some(StopReason::StaleBase), 9000, &to).is_err(),
            "too late"
        );
        assert!(check(&both, &Some(StopReason::GoalReached), 5300, &to).is_err());
        let carry_on = [garbage];
        assert_eq!(check(&carry_on, &Some(StopReason::GoalReached), 9000, &to), Ok(()));
        assert!(check(&carry_on, &Some(StopReason::StaleUwb), 9000, &to).is_err());
        assert_eq!(kind_name(&both[1]), "Silence(Base)");
    }

    /// A short soak: every run replays and stops as its faults call for (the hour's figures: docs/soak.md).
    #[test]
    fn a_short_soak_passes_and_meets_every_kind_of_fault() {
        let options = SoakOptions {
            periods: 4000,
            seed: 3,
            every_ms: 1500,
            stop_share: 0.6,
            keep: None,
        };
        let r = soak(&options, |_| {}).unwrap();
        assert!(r.passed(), "{:?}", r.failures);
        assert_eq!((r.replays_identical, r.as_expected), (r.runs, r.runs));
        assert!(r.periods >= 4000);
        for kind in [
            "Garbage",
            "Cut",
            "Duplicate",
            "Delay",
            "Silence",
            "LaserErrors",
            "ClockJump",
            "PortLost",
        ] {
            assert!(
                r.faults.keys().any(|k| k.starts_with(kind)),
                "no {kind} in {:?}",
                r.faults
            );
        }
        for stop in ["StaleLaser", "StaleBase", "StaleUwb", "lost port"] {
            assert!(r.stops.contains_key(stop), "no {stop} stop in {:?}", r.stops);
        }
    }
}
