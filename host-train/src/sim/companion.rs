//! The companion of SCN mode and the pace it walks at.
//!
//! Recorded people walk at a median 1.50 m/s in ETH (1.40 Hotel, about 1.2 Zara, 0.7 students) and the robot
//! is limited to 0.7 m/s, so a companion replayed at its recorded speed is more than 2 m ahead of a full-speed
//! robot within about 2.5 s on ETH: faithful replay makes SCN nearly impossible there, yet the paper reports
//! only 5.7% lost companions. The default [`CompanionPace::CappedAtRobotLimit`] keeps the recorded *path* and
//! slows its *timing*: the companion advances along its recording at its recorded speed, never faster than
//! the robot's limit v̄_T, as a person walking with a slower robot does. [`CompanionPace::Recorded`] is the
//! faithful replay.

use rpl_core::Point;

#[derive(Clone, Copy, Debug, PartialEq, Eq, Default, clap::ValueEnum, serde::Serialize, serde::Deserialize)]
pub enum CompanionPace {
    /// The recording's own timing (the companion may walk at twice the robot's top speed).
    Recorded,
    /// The recorded path at min(recorded speed, v̄_T) (the default).
    #[default]
    CappedAtRobotLimit,
}

/// A companion walking a recorded path (positions 0.1 s apart in the recording).
#[derive(Clone, Debug)]
pub struct Walker {
    path: Vec<Point>,
    /// Progress in recording samples (fractional).
    tau: f32,
    pace: CompanionPace,
    cap: f32,
}

impl Walker {
    /// `cap` is the speed limit of the capped pace (m/s). `path` must not be empty.
    pub fn new(path: Vec<Point>, pace: CompanionPace, cap: f32) -> Self {
        assert!(!path.is_empty(), "a companion needs a path");
        Walker {
            path,
            tau: 0.0,
            pace,
            cap,
        }
    }

    pub fn position(&self) -> Point {
        self.position_at(self.tau)
    }

    fn position_at(&self, tau: f32) -> Point {
        let k = tau.floor() as usize;
        if k + 1 >= self.path.len() {
            return self.path[self.path.len() - 1];
        }
        let f = tau - k as f32;
        let (a, b) = (self.path[k], self.path[k + 1]);
        Point::new(a.x + f * (b.x - a.x), a.y + f * (b.y - a.y))
    }

    /// Whether the companion has reached the end of its path (it then stands there).
    pub fn finished(&self) -> bool {
        self.tau >= (self.path.len() - 1) as f32
    }

    /// Progress after one more step of `dt` seconds.
    fn next_tau(&self, dt: f32) -> f32 {
        let last = (self.path.len() - 1) as f32;
        if self.tau >= last {
            return self.tau;
        }
        let rate = match self.pace {
            CompanionPace::Recorded => 1.0,
            CompanionPace::CappedAtRobotLimit => {
                let k = self.tau.floor() as usize;
                let speed = self.path[k].distance(self.path[k + 1]) / dt;
                if speed > self.cap {
                    self.cap / speed
                } else {
                    1.0
                }
            }
        };
        (self.tau + rate).min(last)
    }

    /// Advances one step of `dt` seconds.
    pub fn advance(&mut self, dt: f32) {
        self.tau = self.next_tau(dt);
    }

    /// The companion's current velocity (m/s), for planners that use velocities.
    pub fn velocity(&self, dt: f32) -> Point {
        let (a, b) = (self.position(), self.position_at(self.next_tau(dt)));
        Point::new((b.x - a.x) / dt, (b.y - a.y) / dt)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn capped_pace_keeps_the_path_and_limits_the_speed() {
        // 1.5 m/s along x for 2 s.
        let path: Vec<Point> = (0..=20).map(|k| Point::new(0.15 * k as f32, 0.0)).collect();
        let mut fast = Walker::new(path.clone(), CompanionPace::Recorded, 0.7);
        let mut slow = Walker::new(path, CompanionPace::CappedAtRobotLimit, 0.7);
        for _ in 0..10 {
            fast.advance(0.1);
            slow.advance(0.1);
        }
        assert!((fast.position().x - 1.5).abs() < 1e-5);
        assert!((slow.position().x - 0.7).abs() < 1e-4, "{:?}", slow.position());
        assert_eq!(slow.position().y, 0.0);
        for _ in 0..100 {
            slow.advance(0.1);
        }
        assert!(slow.finished() && (slow.position().x - 3.0).abs() < 1e-5);
    }

    #[test]
    fn slow_walkers_keep_their_own_pace() {
        let path: Vec<Point> = (0..=20).map(|k| Point::new(0.05 * k as f32, 0.0)).collect();
        let mut w = Walker::new(path, CompanionPace::CappedAtRobotLimit, 0.7);
        for _ in 0..10 {
            w.advance(0.1);
        }
        assert!((w.position().x - 0.5).abs() < 1e-5);
    }
}
