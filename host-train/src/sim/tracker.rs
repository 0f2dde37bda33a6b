//! The simulator's model of the robot's people tracker: what a planner limited to the robot's own sensor
//! knows about the people around it.
//!
//! Each step the people inside the pedestrian detector's field of view and range (judged on the measured
//! position, as the observation is) are measured with the paper's noise (the same draws as the observation)
//! and fed to rpl-core's constant-velocity Kalman filter ([`rpl_core::tracking`], the filter of the robot's
//! leg tracker). As on the robot, a track is reported once it has been measured 3 times, coasts on its
//! prediction while unseen and is dropped after 5 steps without a measurement; a person who walks out of view
//! and back starts a new track with no velocity. The companion, located by UWB on the robot, is measured all
//! around. Decision: data association is perfect (a measurement carries its person's identity); the robot's
//! leg detector also misses and confuses people, which this model leaves out, so it is an optimistic model of
//! the robot's sensing, never a pessimistic one.

use super::MeasuredPerson;
use rpl_core::tracking::ConstantVelocity;
use rpl_core::{wrap_angle, Point, Polar};

/// What the model leaves out of the robot's view beside the field of view and range.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Default, clap::ValueEnum, serde::Serialize, serde::Deserialize)]
pub enum TrackerModel {
    /// Everyone in the field of view and range is measured (the model of 2026-12-13 to 2026-12-16).
    #[default]
    Ideal,
    /// As Ideal, but a pedestrian wholly hidden behind a nearer person (a pedestrian or the companion) is not
    /// measured: the laser sees the legs nearest it, as the robot's leg detector does (a research option;
    /// the companion, located by UWB, is always measured).
    Occluding,
    /// Everyone within the detector's range all around, as a second laser facing back would add (a research
    /// option, 2026-12-16: what the robot's blind 120° behind it costs).
    AllAround,
}

/// A person's half-width as the laser sees them (m): legs 0.2 m apart, 6 cm in radius (`rpl_runtime::emulate`).
pub const BODY_HALF_WIDTH: f32 = 0.16;

/// Whether a person at `target` (robot frame) is wholly hidden behind one of `others` nearer the robot.
pub fn occluded(target: Polar, others: impl Iterator<Item = Polar>) -> bool {
    let half = |d: f32| libm::asinf((BODY_HALF_WIDTH / d.max(BODY_HALF_WIDTH)).min(1.0));
    others
        .filter(|o| o.d < target.d)
        .any(|o| wrap_angle(target.phi - o.phi).abs() + half(target.d) <= half(o.d))
}

/// Measurements before a track is reported (rpl-runtime's `Tracker::CONFIRM`).
pub const CONFIRM: u32 = 3;
/// Steps without a measurement after which a track is dropped (rpl-runtime's `Tracker::DELETE_AFTER`).
pub const DELETE_AFTER: u32 = 5;

#[derive(Clone, Debug)]
struct Track {
    filter: ConstantVelocity,
    hits: u32,
    misses: u32,
    is_companion: bool,
}

/// Tracks keyed by person (the companion under its own key), sorted by key: a fixed order, and with the
/// handful of people in view a sorted Vec is cheaper than a map in the simulator's inner loop.
#[derive(Clone, Debug, Default)]
pub struct ViewTracker {
    tracks: Vec<((bool, u32), Track)>,
}

impl ViewTracker {
    /// One step: `dt` seconds after the last, with this step's measurements (id, position, is companion).
    pub fn update(&mut self, dt: f32, measured: impl Iterator<Item = (u32, Point, bool)>) {
        for (_, t) in &mut self.tracks {
            t.filter.predict(dt);
            t.misses += 1;
        }
        for (id, p, is_companion) in measured {
            let key = (is_companion, id);
            let k = match self.tracks.binary_search_by_key(&key, |e| e.0) {
                Ok(k) => k,
                Err(k) => {
                    let new = Track {
                        filter: ConstantVelocity::new(p),
                        hits: 0,
                        misses: 1,
                        is_companion,
                    };
                    self.tracks.insert(k, (key, new));
                    k
                }
            };
            let t = &mut self.tracks[k].1;
            if t.hits > 0 {
                t.filter.update(p);
            }
            t.hits += 1;
            t.misses = 0;
        }
        self.tracks.retain(|(_, t)| t.misses < DELETE_AFTER);
    }

    /// The confirmed tracks as measured people: pedestrians first (by id), then the companion.
    pub fn people(&self) -> impl Iterator<Item = MeasuredPerson> + '_ {
        self.tracks
            .iter()
            .filter(|(_, t)| t.hits >= CONFIRM)
            .map(|&((_, id), ref t)| MeasuredPerson {
                id,
                position: t.filter.position(),
                velocity: t.filter.velocity(),
                is_companion: t.is_companion,
            })
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_person_wholly_behind_a_nearer_one_is_hidden() {
        let front = Polar::new(1.0, 0.0);
        // 1 m behind them on the same bearing: hidden; the nearer is not hidden by the farther.
        assert!(occluded(Polar::new(2.0, 0.0), [front].into_iter()));
        assert!(!occluded(front, [Polar::new(2.0, 0.0)].into_iter()));
        // Beside the line of sight by more than the two half-widths allow: seen.
        assert!(!occluded(Polar::new(2.0, 0.2), [front].into_iter()));
        // Far behind, a small angular offset still hides them (the nearer person covers ±9°).
        assert!(occluded(Polar::new(4.0, 0.1), [front].into_iter()));
        assert!(!occluded(Polar::new(2.0, 0.0), std::iter::empty()));
    }

    #[test]
    fn tracks_are_confirmed_follow_their_person_and_are_dropped() {
        let mut t = ViewTracker::default();
        let at = |k: u32| Point::new(1.0 + 0.15 * k as f32, 0.5);
        for k in 0..3 {
            t.update(0.1, [(7, at(k), false)].into_iter());
            assert_eq!(t.people().count(), usize::from(k == 2), "step {k}");
        }
        for k in 3..40 {
            t.update(0.1, [(7, at(k), false)].into_iter());
        }
        let p = t.people().next().unwrap();
        assert!((p.velocity.x - 1.5).abs() < 0.05 && p.velocity.y.abs() < 0.05, "{p:?}");
        // Out of view: it coasts at its velocity for 4 steps, then is gone.
        for k in 40..44 {
            t.update(0.1, std::iter::empty());
            let p = t.people().next().unwrap();
            assert!((p.position.x - at(k).x).abs() < 0.05, "{p:?}");
        }
        t.update(0.1, std::iter::empty());
        assert_eq!(t.people().count(), 0);
    }
}
