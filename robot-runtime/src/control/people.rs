//! The people around the robot: the leg tracker, fed each new scan once, and how old the scan behind its tracks
//! is at the tick.

use super::inputs::Inputs;
use super::COMPANION_GATE;
use crate::perception::{self, Tracker};
use rpl_core::tracking::Tracked;
use rpl_core::Point;

#[derive(Default)]
pub(super) struct People {
    pub(super) tracker: Tracker,
    /// The arrival time of the scan the tracker last took.
    scan_used: Option<f64>,
    /// At this tick, how long ago (s) the scan behind the tracks arrived: the filters see people moved on by it.
    pub(super) track_age: f32,
}

impl People {
    /// The scan not yet given to the tracker, as people in the odometry frame.
    pub(super) fn update(&mut self, inputs: &Inputs) {
        let Some((t, pts)) = &inputs.scan else { return };
        if self.scan_used == Some(*t) {
            return;
        }
        let dt = self.scan_used.map_or(0.1, |u| (*t - u) as f32).clamp(0.01, 1.0);
        self.scan_used = Some(*t);
        let seen_from = inputs.scan_pose;
        let people: Vec<Point> = perception::detect_people(pts)
            .into_iter()
            .map(|p| seen_from.to_world(p))
            .collect();
        self.tracker.update(&people, dt);
    }

    /// The tracks' age at the tick `t` (at most 0.2 s).
    pub(super) fn age_at(&mut self, t: f64) {
        self.track_age = self.scan_used.map_or(0.0, |s| (t - s) as f32).clamp(0.0, 0.2);
    }

    /// The tracked pedestrians (the companion's own laser track left out) and the companion: its laser track
    /// when the tracker has one within [`COMPANION_GATE`] of its UWB position `companion`, else that position,
    /// standing; every track moved on at its velocity by its scan's age.
    pub(super) fn and_companion(&self, companion: Option<Point>) -> (Vec<Tracked>, Option<Tracked>) {
        let own = perception::companion_track(&self.tracker, companion, COMPANION_GATE);
        // Tracks are as of their scan; the filters decide now: each moved on at its velocity by the scan's age.
        let now = |t: &perception::PersonTrack| Tracked {
            position: t.position_after(self.track_age),
            velocity: t.velocity(),
        };
        let people = self
            .tracker
            .confirmed()
            .filter(|t| Some(t.id) != own.map(|o| o.id))
            .map(now)
            .collect();
        let companion = match own {
            Some(t) => Some(now(t)),
            None => companion.map(|position| Tracked {
                position,
                velocity: Point::default(),
            }),
        };
        (people, companion)
    }
}
