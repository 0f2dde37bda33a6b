//! A person's trajectory on a scene's 0.1 s clock.

use rpl_core::Point;

/// Positions at consecutive 0.1 s steps, the first at scene step `start`.
#[derive(Clone, Debug, PartialEq)]
pub struct Track {
    /// The data set's person id.
    pub id: u32,
    pub start: i64,
    pub points: Vec<Point>,
}

impl Track {
    /// The last step with a position.
    pub fn end(&self) -> i64 {
        self.start + self.points.len() as i64 - 1
    }

    /// The position at scene step `step`, if the person is in the scene then.
    pub fn at(&self, step: i64) -> Option<Point> {
        let k = step - self.start;
        (k >= 0).then(|| self.points.get(k as usize).copied()).flatten()
    }

    /// The velocity at `step` by a central difference (one-sided at the ends), m/s.
    pub fn velocity_at(&self, step: i64, dt: f32) -> Option<Point> {
        let here = self.at(step)?;
        let (a, ta) = self.at(step - 1).map_or((here, step), |p| (p, step - 1));
        let (b, tb) = self.at(step + 1).map_or((here, step), |p| (p, step + 1));
        let span = (tb - ta) as f32 * dt;
        Some(if span > 0.0 {
            Point::new((b.x - a.x) / span, (b.y - a.y) / span)
        } else {
            Point::default()
        })
    }

    /// Length of the path (m).
    pub fn length(&self) -> f32 {
        self.points.windows(2).map(|w| w[0].distance(w[1])).sum()
    }

    /// The track replayed `factor` times as fast on the same clock (factor 1.3: a person walking 1.3 times their
    /// recorded speed along the recorded path): scene step k shows where they were at recorded time k·factor,
    /// linearly interpolated between the recorded steps. A training-data augmentation (`--crowd-speed`).
    pub fn time_scaled(&self, factor: f32) -> Track {
        let f = factor as f64;
        let first = (self.start as f64 / f).ceil() as i64;
        let last = (self.end() as f64 / f).floor() as i64;
        let points = (first..=last)
            .filter_map(|k| {
                let t = k as f64 * f - self.start as f64;
                let i = t.floor().max(0.0) as usize;
                let a = *self.points.get(i)?;
                let b = self.points.get(i + 1).copied().unwrap_or(a);
                let w = (t - i as f64).clamp(0.0, 1.0) as f32;
                Some(Point::new(a.x + (b.x - a.x) * w, a.y + (b.y - a.y) * w))
            })
            .collect();
        Track {
            id: self.id,
            start: first,
            points,
        }
    }

    /// The same track `offset` steps earlier on the clock (so scene step `offset` becomes step 0).
    pub fn shifted(&self, offset: i64) -> Track {
        Track {
            id: self.id,
            start: self.start - offset,
            points: self.points.clone(),
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_time_scaled_track_walks_the_same_path_faster() {
        let t = Track {
            id: 1,
            start: 10,
            points: (0..21).map(|i| Point::new(0.1 * i as f32, 0.0)).collect(),
        };
        let fast = t.time_scaled(2.0);
        assert_eq!((fast.start, fast.points.len()), (5, 11));
        assert!((fast.velocity_at(8, 0.1).unwrap().x - 2.0).abs() < 1e-4);
        assert_eq!(fast.points.first(), t.points.first());
        assert!(fast.points.last().unwrap().distance(*t.points.last().unwrap()) < 1e-5);
        let slow = t.time_scaled(0.5);
        assert_eq!((slow.start, slow.points.len()), (20, 41));
        assert!((slow.points[1].x - 0.05).abs() < 1e-6);
        assert_eq!(t.time_scaled(1.0), t);
    }

    #[test]
    fn positions_and_velocities() {
        let t = Track {
            id: 1,
            start: 10,
            points: vec![Point::new(0.0, 0.0), Point::new(0.1, 0.0), Point::new(0.3, 0.0)],
        };
        assert_eq!(t.end(), 12);
        assert_eq!(t.at(9), None);
        assert_eq!(t.at(11), Some(Point::new(0.1, 0.0)));
        assert_eq!(t.at(13), None);
        let v = t.velocity_at(11, 0.1).unwrap();
        assert!((v.x - 1.5).abs() < 1e-5);
        let v0 = t.velocity_at(10, 0.1).unwrap();
        assert!((v0.x - 1.0).abs() < 1e-5);
        assert!((t.length() - 0.3).abs() < 1e-6);
        assert_eq!(t.shifted(10).at(0), Some(Point::new(0.0, 0.0)));
    }
}
