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
