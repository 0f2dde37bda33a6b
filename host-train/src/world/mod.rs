//! The static world: obstacles as line segments, with a bucketed index for the two questions the
//! simulator asks every step (where does each laser beam end, how far is the nearest obstacle).
//!
//! Every map (a `map.png` with its homography, line and circle primitives, the corridor) is rasterised
//! into an [`grid::OccupancyGrid`] and its cell boundaries are turned into segments, so the simulated laser
//! sees exactly the grid's obstacles. Segments, not ray marching, make the scan cheap: each nearby segment
//! fills the beams it subtends with one ray-segment intersection each.

pub mod goal_field;
pub mod grid;
pub mod scan;

use crate::track::Track;
use grid::OccupancyGrid;
use rpl_core::Point;

/// A simulation environment E_j = (T_j, M_j).
#[derive(Clone, Debug)]
pub struct Scene {
    pub name: String,
    pub grid: OccupancyGrid,
    pub map: ObstacleMap,
    pub kind: SceneKind,
}

#[derive(Clone, Debug)]
pub enum SceneKind {
    /// Replayed crowd recordings: the robot takes a recorded person's place.
    Recorded {
        tracks: Vec<Track>,
        /// Per track: may this person be the companion ([`crate::scene::companion_eligible`])?
        companion_eligible: Vec<bool>,
        /// Groups of person ids who walk together (ETH's and Hotel's `groups.txt`).
        groups: Vec<Vec<u32>>,
    },
    /// The embedded corridor of the paper's experiments (Sec. VI), with scripted people.
    Corridor,
}

/// A wall piece from `a` to `b` (world frame, metres).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Segment {
    pub a: Point,
    pub b: Point,
}

impl Segment {
    pub fn new(a: Point, b: Point) -> Self {
        Segment { a, b }
    }

    /// Distance from `p` to the closest point of the segment.
    pub fn distance_to(&self, p: Point) -> f32 {
        rpl_core::geometry::segment_distance(self.a, self.b, p)
    }
}

/// Segments with, per square bucket, the list of segments that come within `reach` of any point of it.
#[derive(Clone, Debug)]
pub struct ObstacleMap {
    segments: Vec<Segment>,
    origin: Point,
    bucket: f32,
    nx: usize,
    ny: usize,
    /// Per bucket (row-major), indices into `segments`.
    near: Vec<Vec<u32>>,
    reach: f32,
}

impl ObstacleMap {
    /// Side of a bucket (m).
    pub const BUCKET: f32 = 0.5;

    /// Indexes `segments` for queries up to `reach` metres from a point (the scan's range and the nearest-
    /// obstacle query both stay within it). Points outside the segments' bounding box grown by `reach` see no
    /// obstacle.
    pub fn new(segments: Vec<Segment>, reach: f32) -> Self {
        let (mut lo, mut hi) = (
            Point::new(f32::INFINITY, f32::INFINITY),
            Point::new(f32::NEG_INFINITY, f32::NEG_INFINITY),
        );
        for s in &segments {
            for p in [s.a, s.b] {
                lo = Point::new(lo.x.min(p.x), lo.y.min(p.y));
                hi = Point::new(hi.x.max(p.x), hi.y.max(p.y));
            }
        }
        if segments.is_empty() {
            return ObstacleMap {
                segments,
                origin: Point::default(),
                bucket: Self::BUCKET,
                nx: 0,
                ny: 0,
                near: Vec::new(),
                reach,
            };
        }
        let bucket = Self::BUCKET;
        let origin = Point::new(lo.x - reach, lo.y - reach);
        let nx = (((hi.x + reach) - origin.x) / bucket).ceil() as usize + 1;
        let ny = (((hi.y + reach) - origin.y) / bucket).ceil() as usize + 1;
        let mut near = vec![Vec::new(); nx * ny];
        // A segment is near a bucket when it comes within reach of the bucket's centre plus half its diagonal.
        let grow = reach + bucket * core::f32::consts::FRAC_1_SQRT_2;
        for (i, s) in segments.iter().enumerate() {
            let bx0 = (((s.a.x.min(s.b.x) - grow) - origin.x) / bucket).floor().max(0.0) as usize;
            let by0 = (((s.a.y.min(s.b.y) - grow) - origin.y) / bucket).floor().max(0.0) as usize;
            let bx1 = ((((s.a.x.max(s.b.x) + grow) - origin.x) / bucket).ceil() as usize).min(nx - 1);
            let by1 = ((((s.a.y.max(s.b.y) + grow) - origin.y) / bucket).ceil() as usize).min(ny - 1);
            for by in by0..=by1 {
                for bx in bx0..=bx1 {
                    let c = Point::new(
                        origin.x + (bx as f32 + 0.5) * bucket,
                        origin.y + (by as f32 + 0.5) * bucket,
                    );
                    if s.distance_to(c) <= grow {
                        near[by * nx + bx].push(i as u32);
                    }
                }
            }
        }
        ObstacleMap {
            segments,
            origin,
            bucket,
            nx,
            ny,
            near,
            reach,
        }
    }

    pub fn segments(&self) -> &[Segment] {
        &self.segments
    }

    /// The query radius the index was built for.
    pub fn reach(&self) -> f32 {
        self.reach
    }

    /// Every segment that may come within `reach` of `p`.
    pub fn candidates(&self, p: Point) -> impl Iterator<Item = &Segment> + '_ {
        let bx = ((p.x - self.origin.x) / self.bucket).floor();
        let by = ((p.y - self.origin.y) / self.bucket).floor();
        let list: &[u32] = if bx >= 0.0 && by >= 0.0 && (bx as usize) < self.nx && (by as usize) < self.ny {
            &self.near[by as usize * self.nx + bx as usize]
        } else {
            &[]
        };
        list.iter().map(move |&i| &self.segments[i as usize])
    }

    /// Distance from `p` to the nearest obstacle, or +inf when none is within `reach`.
    pub fn nearest_distance(&self, p: Point) -> f32 {
        let d = self
            .candidates(p)
            .map(|s| s.distance_to(p))
            .fold(f32::INFINITY, f32::min);
        if d <= self.reach {
            d
        } else {
            f32::INFINITY
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn nearest_distance_matches_brute_force() {
        let segs: Vec<Segment> = (0..40)
            .map(|i| {
                let a = Point::new((i * 37 % 23) as f32 * 0.7 - 5.0, (i * 11 % 17) as f32 * 0.6 - 4.0);
                Segment::new(a, Point::new(a.x + 0.9, a.y - 0.4 + (i % 3) as f32 * 0.3))
            })
            .collect();
        let map = ObstacleMap::new(segs.clone(), 4.2);
        for i in 0..2000 {
            let p = Point::new((i % 50) as f32 * 0.37 - 9.0, (i / 50) as f32 * 0.41 - 8.0);
            let brute = segs.iter().map(|s| s.distance_to(p)).fold(f32::INFINITY, f32::min);
            let expect = if brute <= 4.2 { brute } else { f32::INFINITY };
            assert_eq!(map.nearest_distance(p), expect, "at {p:?}");
        }
    }
}
