//! The simulated URG-04LX: 682 beams at the sensor's real angular step (rpl_core::laser), cast against the
//! obstacle map's segments by an angular sweep.

use super::ObstacleMap;
use rpl_core::laser::{beam_angle, N_BEAMS, STEP_ANGLE};
use rpl_core::{Polar, Pose};

/// Beam directions in the robot's frame, computed once.
#[derive(Clone, Debug)]
pub struct Laser {
    angles: [f32; N_BEAMS],
    dirs: [(f32, f32); N_BEAMS],
    /// Returns farther than this are "no return" (+inf).
    pub max_range: f32,
}

/// One scan: the range of every beam (m), +inf where nothing is within range.
pub type Ranges = [f32; N_BEAMS];

impl Laser {
    pub fn new(max_range: f32) -> Self {
        let angles: [f32; N_BEAMS] = core::array::from_fn(beam_angle);
        let dirs = core::array::from_fn(|i| (libm::cosf(angles[i]), libm::sinf(angles[i])));
        Laser {
            angles,
            dirs,
            max_range,
        }
    }

    pub fn angle(&self, beam: usize) -> f32 {
        self.angles[beam]
    }

    /// Casts every beam from `pose` against `map` (whose reach must cover `max_range`).
    pub fn scan(&self, map: &ObstacleMap, pose: Pose, out: &mut Ranges) {
        scan_widest(self, map, pose, out);
    }

    /// [`Laser::scan`]'s arithmetic, inlined into each vector unit's version of `scan_widest`.
    #[inline(always)]
    fn scan_in(&self, map: &ObstacleMap, pose: Pose, out: &mut Ranges) {
        out.fill(f32::INFINITY);
        let (c, s) = (libm::cosf(pose.phi), libm::sinf(pose.phi));
        let origin = pose.position();
        for seg in map.candidates(origin) {
            if seg.distance_to(origin) > self.max_range {
                continue;
            }
            let to_robot = |p: rpl_core::Point| {
                let (dx, dy) = (p.x - pose.x, p.y - pose.y);
                (dx * c + dy * s, -dx * s + dy * c)
            };
            let a = to_robot(seg.a);
            let b = to_robot(seg.b);
            let e = (b.0 - a.0, b.1 - a.1);
            let num = a.0 * e.1 - a.1 * e.0;
            let (aa, ab) = (libm::atan2f(a.1, a.0), libm::atan2f(b.1, b.0));
            let (lo, hi) = if aa <= ab { (aa, ab) } else { (ab, aa) };
            let mut fill = |lo: f32, hi: f32| {
                let first = ((lo - self.angles[0]) / STEP_ANGLE).ceil().max(0.0) as usize;
                let last = ((hi - self.angles[0]) / STEP_ANGLE).floor();
                if last < 0.0 {
                    return;
                }
                let last = (last as usize).min(N_BEAMS - 1);
                for i in first..=last {
                    let u = self.dirs[i];
                    let den = u.0 * e.1 - u.1 * e.0;
                    if den.abs() < 1e-12 {
                        continue; // the beam runs along the segment
                    }
                    let t = num / den;
                    if t >= 0.0 && t < out[i] {
                        out[i] = t;
                    }
                }
            };
            if hi - lo <= core::f32::consts::PI {
                fill(lo, hi);
            } else {
                // The segment passes behind the robot: its arc crosses ±π.
                fill(hi, core::f32::consts::PI);
                fill(-core::f32::consts::PI, lo);
            }
        }
        for r in out.iter_mut() {
            if *r > self.max_range {
                *r = f32::INFINITY;
            }
        }
    }

    /// The scan's returns as polar points (beams without a return are left out).
    pub fn points<'a>(&'a self, ranges: &'a Ranges) -> impl Iterator<Item = Polar> + 'a {
        ranges
            .iter()
            .zip(self.angles.iter())
            .filter(|(r, _)| r.is_finite())
            .map(|(&r, &a)| Polar::new(r, a))
    }
}

crate::nn::simd::widest! {
    /// [`Laser::scan`] in the widest vector unit the CPU has: the same IEEE operations per beam, so the same bits.
    pub fn scan_widest(laser: &Laser, map: &ObstacleMap, pose: Pose, out: &mut Ranges) {
        laser.scan_in(map, pose, out);
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::world::Segment;
    use rpl_core::Point;

    fn ranges_of(segs: Vec<Segment>, pose: Pose, max: f32) -> (Laser, Ranges) {
        let map = ObstacleMap::new(segs, max);
        let laser = Laser::new(max);
        let mut out = [0.0; N_BEAMS];
        laser.scan(&map, pose, &mut out);
        (laser, out)
    }

    /// The scan in the widest vector unit gives the baseline build's bits (random short walls, random poses).
    #[test]
    fn the_wide_scan_gives_the_bits_of_the_baseline() {
        use rand::{RngExt, SeedableRng};
        let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(5);
        let laser = Laser::new(5.6);
        for trial in 0..300 {
            let segs: Vec<Segment> = (0..rng.random_range(0..16))
                .map(|_| {
                    let a = Point::new(rng.random_range(-5.0..5.0), rng.random_range(-5.0..5.0));
                    Segment::new(
                        a,
                        Point::new(a.x + rng.random_range(-3.0..3.0), a.y + rng.random_range(-3.0..3.0)),
                    )
                })
                .collect();
            let map = ObstacleMap::new(segs, 5.6);
            let pose = Pose::new(rng.random_range(-1.0..1.0), 0.0, rng.random_range(-3.1..3.1));
            let (mut wide, mut base) = ([0.0; N_BEAMS], [0.0; N_BEAMS]);
            laser.scan(&map, pose, &mut wide);
            laser.scan_in(&map, pose, &mut base);
            assert_eq!(wide.map(f32::to_bits), base.map(f32::to_bits), "trial {trial}");
        }
    }

    #[test]
    fn a_wall_at_a_known_distance() {
        // Wall x = 2, robot at origin facing +x: beam at angle a sees 2 / cos a.
        let wall = Segment::new(Point::new(2.0, -10.0), Point::new(2.0, 10.0));
        let (laser, r) = ranges_of(vec![wall], Pose::new(0.0, 0.0, 0.0), 5.6);
        for i in 0..N_BEAMS {
            let a = laser.angle(i);
            let expect = 2.0 / a.cos();
            if a.cos() > 0.0 && expect <= 5.6 {
                assert!((r[i] - expect).abs() < 1e-4 * expect, "beam {i}: {} vs {expect}", r[i]);
            } else {
                assert!(r[i].is_infinite(), "beam {i} at {a}: {}", r[i]);
            }
        }
        // Turned to face away, the wall is in the blind 120 degrees except where the outermost beams (at
        // ±120° from the heading, 60° from the wall's normal) meet it at 2 / cos 60° = 4 m: beyond 3.9 m.
        let (_, r) = ranges_of(vec![wall], Pose::new(0.0, 0.0, core::f32::consts::PI), 3.9);
        assert!(r.iter().all(|x| x.is_infinite()));
    }

    #[test]
    fn a_circle_around_the_robot() {
        // A 64-gon of radius 1.5 centred 0.5 m ahead of the robot.
        let n = 64;
        let c = Point::new(0.5, 0.0);
        let pts: Vec<Point> = (0..n)
            .map(|k| {
                let t = k as f32 * core::f32::consts::TAU / n as f32;
                Point::new(c.x + 1.5 * t.cos(), c.y + 1.5 * t.sin())
            })
            .collect();
        let segs = (0..n).map(|k| Segment::new(pts[k], pts[(k + 1) % n])).collect();
        let (laser, r) = ranges_of(segs, Pose::new(0.0, 0.0, 0.0), 5.6);
        for (i, &ri) in r.iter().enumerate() {
            let a = laser.angle(i);
            // Ray from the origin hits the circle |t u - c| = R at t = u·c + sqrt((u·c)² - |c|² + R²).
            let uc = a.cos() * c.x;
            let t = uc + (uc * uc - 0.25 + 2.25).sqrt();
            // The polygon lies inside the circle by at most R (1 - cos(π/n)) = 1.8 mm radially; seen from
            // off-centre, obliquely, a beam's shortfall is at most about twice that.
            let sagitta = 1.5 * (1.0 - (core::f32::consts::PI / n as f32).cos());
            assert!(
                ri <= t + 1e-4 && ri >= t - 2.0 * sagitta - 1e-4,
                "beam {i}: {ri} vs {t}"
            );
        }
    }

    #[test]
    fn the_nearest_segment_occludes() {
        let near = Segment::new(Point::new(1.0, -0.2), Point::new(1.0, 0.2));
        let far = Segment::new(Point::new(3.0, -5.0), Point::new(3.0, 5.0));
        let (laser, r) = ranges_of(vec![far, near], Pose::new(0.0, 0.0, 0.0), 5.6);
        let front = (0..N_BEAMS).find(|&i| laser.angle(i) == 0.0).unwrap();
        assert!((r[front] - 1.0).abs() < 1e-5);
        let side = (0..N_BEAMS).find(|&i| laser.angle(i) > 0.5).unwrap();
        assert!((r[side] - 3.0 / laser.angle(side).cos()).abs() < 1e-3);
    }
}
