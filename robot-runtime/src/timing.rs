//! The timing of the control period: per tick, the compute time of each phase (perception, the policy, the
//! filters, the recording) and, on the robot, the latency from the newest scan's arrival to the command's
//! write. Kept as fixed histograms (memory stays flat over any run length), summarised at the end of a run
//! (`rpl-robot run` prints it, the recording keeps it as `rpl.timing` metadata) and per tick on the
//! recording's `/timing` topic. Measured on the wall clock, so never part of what a replay compares.

use std::time::Duration;

/// A histogram of durations on log-spaced bins: [`Histogram::PER_DECADE`] bins per decade from 1 µs to 10 s
/// (a bin spans 4.7%), and the exact largest value. Percentiles are their bin's upper edge.
#[derive(Clone, Debug)]
pub struct Histogram {
    counts: [u32; Histogram::BINS],
    count: u64,
    max: Duration,
}

impl Default for Histogram {
    fn default() -> Self {
        Histogram {
            counts: [0; Histogram::BINS],
            count: 0,
            max: Duration::ZERO,
        }
    }
}

impl Histogram {
    pub const PER_DECADE: usize = 50;
    /// 1 µs to 10 s: seven decades.
    pub const BINS: usize = 7 * Histogram::PER_DECADE;

    /// The bin of `d` (below 1 µs: the first; above 10 s: the last).
    fn bin(d: Duration) -> usize {
        let us = d.as_secs_f64() * 1e6;
        if us <= 1.0 {
            return 0;
        }
        ((us.log10() * Self::PER_DECADE as f64).ceil() as usize).min(Self::BINS - 1)
    }

    /// The upper edge of bin `b`.
    fn edge(b: usize) -> Duration {
        Duration::from_secs_f64(10f64.powf(b as f64 / Self::PER_DECADE as f64) * 1e-6)
    }

    pub fn add(&mut self, d: Duration) {
        self.counts[Self::bin(d)] += 1;
        self.count += 1;
        self.max = self.max.max(d);
    }

    pub fn count(&self) -> u64 {
        self.count
    }

    /// Adds every value of `other` (as if each had been added here).
    pub fn merge(&mut self, other: &Histogram) {
        for (a, b) in self.counts.iter_mut().zip(other.counts.iter()) {
            *a += b;
        }
        self.count += other.count;
        self.max = self.max.max(other.max);
    }

    pub fn max(&self) -> Duration {
        self.max
    }

    /// The `q` quantile (0 to 1): the upper edge of the bin holding it, never above the largest value.
    pub fn quantile(&self, q: f64) -> Duration {
        if self.count == 0 {
            return Duration::ZERO;
        }
        let rank = ((q.clamp(0.0, 1.0) * self.count as f64).ceil() as u64).max(1);
        let mut seen = 0u64;
        for (b, &c) in self.counts.iter().enumerate() {
            seen += c as u64;
            if seen >= rank {
                return Self::edge(b).min(self.max);
            }
        }
        self.max
    }

    /// "p50 0.41 ms, p99 0.90 ms, max 1.32 ms".
    pub fn summary(&self) -> String {
        let ms = |d: Duration| d.as_secs_f64() * 1e3;
        format!(
            "p50 {:.3} ms, p99 {:.3} ms, max {:.3} ms",
            ms(self.quantile(0.5)),
            ms(self.quantile(0.99)),
            ms(self.max)
        )
    }
}

/// How long one tick's phases took in the controller ([`crate::control::Tick::phases`]).
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub struct Phases {
    /// Inputs to observation: people tracked, obstacle features, the observation built.
    pub perception: Duration,
    /// The policy's step (MLP + LSTM).
    pub policy: Duration,
    /// The safety filters (ORCA's shield, the search).
    pub filters: Duration,
}

impl Phases {
    /// The three phases together.
    pub fn total(&self) -> Duration {
        self.perception + self.policy + self.filters
    }
}

/// Every control period's timing over a run.
#[derive(Clone, Debug, Default)]
pub struct Timing {
    pub perception: Histogram,
    pub policy: Histogram,
    pub filters: Histogram,
    /// Writing the tick's messages to the recording (zero when not recording).
    pub record: Histogram,
    /// The whole tick's compute: the phases and the recording.
    pub compute: Histogram,
    /// On the robot: from the newest scan's arrival to the command written to the base.
    pub scan_to_command: Histogram,
}

impl Timing {
    /// Adds one tick's compute.
    pub fn add(&mut self, phases: Phases, record: Duration) {
        self.perception.add(phases.perception);
        self.policy.add(phases.policy);
        self.filters.add(phases.filters);
        self.record.add(record);
        self.compute.add(phases.total() + record);
    }

    /// Adds every tick of `other`.
    pub fn merge(&mut self, other: &Timing) {
        self.perception.merge(&other.perception);
        self.policy.merge(&other.policy);
        self.filters.merge(&other.filters);
        self.record.merge(&other.record);
        self.compute.merge(&other.compute);
        self.scan_to_command.merge(&other.scan_to_command);
    }

    /// The end-of-run summary, one line per measure.
    pub fn summary(&self) -> String {
        let mut lines = vec![format!(
            "control period compute over {} ticks: {}",
            self.compute.count(),
            self.compute.summary()
        )];
        for (name, h) in [
            ("perception", &self.perception),
            ("policy", &self.policy),
            ("filters", &self.filters),
            ("recording", &self.record),
        ] {
            lines.push(format!("  {name}: {}", h.summary()));
        }
        if self.scan_to_command.count() > 0 {
            lines.push(format!(
                "scan to command over {} ticks: {}",
                self.scan_to_command.count(),
                self.scan_to_command.summary()
            ));
        }
        lines.join("\n")
    }

    /// The summary as metadata entries (milliseconds), for the recording's `rpl.timing`.
    pub fn metadata(&self) -> std::collections::BTreeMap<String, String> {
        let mut m = std::collections::BTreeMap::new();
        for (name, h) in [
            ("compute", &self.compute),
            ("perception", &self.perception),
            ("policy", &self.policy),
            ("filters", &self.filters),
            ("record", &self.record),
            ("scan_to_command", &self.scan_to_command),
        ] {
            m.insert(format!("{name}_ticks"), h.count().to_string());
            for (q, label) in [(0.5, "p50"), (0.99, "p99")] {
                m.insert(
                    format!("{name}_{label}_ms"),
                    format!("{:.4}", h.quantile(q).as_secs_f64() * 1e3),
                );
            }
            m.insert(format!("{name}_max_ms"), format!("{:.4}", h.max().as_secs_f64() * 1e3));
        }
        m
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn quantiles_are_within_a_bin_of_the_truth() {
        let mut h = Histogram::default();
        // 1, 2, ..., 1000 µs.
        for us in 1..=1000u64 {
            h.add(Duration::from_micros(us));
        }
        assert_eq!(h.count(), 1000);
        assert_eq!(h.max(), Duration::from_micros(1000));
        for (q, truth) in [(0.5, 500.0), (0.9, 900.0), (0.99, 990.0)] {
            let got = h.quantile(q).as_secs_f64() * 1e6;
            assert!(got >= truth && got <= truth * 1.05, "q {q}: {got} µs against {truth}");
        }
        assert_eq!(h.quantile(1.0), h.max());
        assert_eq!(Histogram::default().quantile(0.5), Duration::ZERO);
        // Out of range: counted in the end bins, the max exact.
        h.add(Duration::from_secs(60));
        h.add(Duration::from_nanos(10));
        assert_eq!(h.max(), Duration::from_secs(60));
        assert_eq!(h.count(), 1002);
        let mut twice = h.clone();
        twice.merge(&h);
        assert_eq!((twice.count(), twice.max()), (2004, h.max()));
        assert_eq!(twice.quantile(0.5), h.quantile(0.5));
    }

    #[test]
    fn a_ticks_compute_is_its_phases_and_its_recording() {
        let mut t = Timing::default();
        let phases = Phases {
            perception: Duration::from_micros(300),
            policy: Duration::from_micros(100),
            filters: Duration::from_micros(500),
        };
        t.add(phases, Duration::from_micros(100));
        assert_eq!(t.compute.max(), Duration::from_micros(1000));
        assert!(t.summary().contains("over 1 ticks"));
        assert_eq!(t.metadata()["compute_max_ms"], "1.0000");
    }
}
