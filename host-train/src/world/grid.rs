//! The world-frame occupancy grid every map is rasterised into, and its conversion to wall segments.
//!
//! Resolution: 0.05 m per cell by default ([`OccupancyGrid::DEFAULT_RESOLUTION`]), finer than the tightest
//! threshold it feeds (the 0.2 m obstacle collision of Eq. 22) and than the `map.png` pixels of ETH and Hotel
//! (0.034-0.069 m per pixel), so rasterising loses nothing the simulation can notice.

use super::Segment;
use rpl_core::Point;

/// A grid of square cells in the world frame; cell (i, j) covers
/// [x0 + i·res, x0 + (i+1)·res) × [y0 + j·res, y0 + (j+1)·res).
#[derive(Clone, Debug, PartialEq)]
pub struct OccupancyGrid {
    pub origin: Point,
    pub resolution: f32,
    pub width: usize,
    pub height: usize,
    cells: Vec<bool>,
}

impl OccupancyGrid {
    pub const DEFAULT_RESOLUTION: f32 = 0.05;

    /// An empty grid covering [lo, hi] at `resolution`.
    pub fn new(lo: Point, hi: Point, resolution: f32) -> Self {
        let width = (((hi.x - lo.x) / resolution).ceil().max(1.0)) as usize;
        let height = (((hi.y - lo.y) / resolution).ceil().max(1.0)) as usize;
        OccupancyGrid {
            origin: lo,
            resolution,
            width,
            height,
            cells: vec![false; width * height],
        }
    }

    /// The cell containing `p`, if inside the grid.
    pub fn cell_of(&self, p: Point) -> Option<(usize, usize)> {
        let i = ((p.x - self.origin.x) / self.resolution).floor();
        let j = ((p.y - self.origin.y) / self.resolution).floor();
        (i >= 0.0 && j >= 0.0 && (i as usize) < self.width && (j as usize) < self.height)
            .then_some((i as usize, j as usize))
    }

    pub fn cell_centre(&self, i: usize, j: usize) -> Point {
        Point::new(
            self.origin.x + (i as f32 + 0.5) * self.resolution,
            self.origin.y + (j as f32 + 0.5) * self.resolution,
        )
    }

    pub fn get(&self, i: usize, j: usize) -> bool {
        self.cells[j * self.width + i]
    }

    pub fn set(&mut self, i: usize, j: usize, occupied: bool) {
        self.cells[j * self.width + i] = occupied;
    }

    /// Whether the point lies on an occupied cell (outside the grid is free).
    pub fn is_occupied(&self, p: Point) -> bool {
        self.cell_of(p).is_some_and(|(i, j)| self.get(i, j))
    }

    /// The share of occupied cells.
    pub fn occupancy(&self) -> f64 {
        self.cells.iter().filter(|&&c| c).count() as f64 / self.cells.len() as f64
    }

    /// The world point of the grid's far corner.
    pub fn max_corner(&self) -> Point {
        Point::new(
            self.origin.x + self.width as f32 * self.resolution,
            self.origin.y + self.height as f32 * self.resolution,
        )
    }

    /// Marks every cell whose centre is within `half_width` (at least half a cell) of the segment a-b.
    pub fn fill_segment(&mut self, a: Point, b: Point, half_width: f32) {
        let r = half_width.max(0.5 * self.resolution);
        self.fill_where(
            Point::new(a.x.min(b.x) - r, a.y.min(b.y) - r),
            Point::new(a.x.max(b.x) + r, a.y.max(b.y) + r),
            |p| Segment::new(a, b).distance_to(p) <= r,
        );
    }

    /// Marks every cell whose centre is within `radius` of `c`.
    pub fn fill_circle(&mut self, c: Point, radius: f32) {
        let r = radius.max(0.5 * self.resolution);
        self.fill_where(Point::new(c.x - r, c.y - r), Point::new(c.x + r, c.y + r), |p| {
            p.distance(c) <= r
        });
    }

    /// Marks the cells in the box [lo, hi] whose centre satisfies `inside`.
    pub fn fill_where(&mut self, lo: Point, hi: Point, inside: impl Fn(Point) -> bool) {
        let clamp_i = |v: f32, n: usize| ((v / self.resolution).floor().max(0.0) as usize).min(n);
        let (i0, i1) = (
            clamp_i(lo.x - self.origin.x, self.width),
            clamp_i(hi.x - self.origin.x + self.resolution, self.width),
        );
        let (j0, j1) = (
            clamp_i(lo.y - self.origin.y, self.height),
            clamp_i(hi.y - self.origin.y + self.resolution, self.height),
        );
        for j in j0..j1 {
            for i in i0..i1 {
                if inside(self.cell_centre(i, j)) {
                    self.set(i, j, true);
                }
            }
        }
    }

    /// The boundaries between occupied and free cells as axis-aligned segments, each a maximal straight run
    /// (cells outside the grid count as free, so obstacles at the border are closed).
    pub fn boundary_segments(&self) -> Vec<Segment> {
        let occ = |i: isize, j: isize| {
            i >= 0
                && j >= 0
                && (i as usize) < self.width
                && (j as usize) < self.height
                && self.get(i as usize, j as usize)
        };
        let (w, h) = (self.width as isize, self.height as isize);
        let res = self.resolution;
        let (x0, y0) = (self.origin.x, self.origin.y);
        let mut out = Vec::new();
        // Vertical edges at x = x0 + bx·res lie between cells bx-1 and bx; horizontal ones likewise in y.
        edge_runs(
            w,
            h,
            |bx, j| (occ(bx - 1, j) != occ(bx, j)).then(|| occ(bx, j)),
            |bx, j0, j1| {
                let x = x0 + bx as f32 * res;
                out.push(Segment::new(
                    Point::new(x, y0 + j0 as f32 * res),
                    Point::new(x, y0 + j1 as f32 * res),
                ));
            },
        );
        edge_runs(
            h,
            w,
            |by, i| (occ(i, by - 1) != occ(i, by)).then(|| occ(i, by)),
            |by, i0, i1| {
                let y = y0 + by as f32 * res;
                out.push(Segment::new(
                    Point::new(x0 + i0 as f32 * res, y),
                    Point::new(x0 + i1 as f32 * res, y),
                ));
            },
        );
        out
    }
}

/// For each grid line `line` in 0..=lines, the maximal runs of `k` in 0..len along it where `edge(line, k)`
/// is `Some(side)` with the same side (which neighbour is occupied), reported as `emit(line, first, end)`.
fn edge_runs(
    lines: isize,
    len: isize,
    edge: impl Fn(isize, isize) -> Option<bool>,
    mut emit: impl FnMut(isize, isize, isize),
) {
    for line in 0..=lines {
        let mut run: Option<(isize, bool)> = None;
        for k in 0..=len {
            let here = if k < len { edge(line, k) } else { None };
            match (run, here) {
                (Some((_, side)), Some(s)) if s == side => {}
                _ => {
                    if let Some((first, _)) = run {
                        emit(line, first, k);
                    }
                    run = here.map(|s| (k, s));
                }
            }
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_block_has_four_boundary_segments() {
        let mut g = OccupancyGrid::new(Point::new(0.0, 0.0), Point::new(1.0, 1.0), 0.1);
        g.fill_where(Point::new(0.2, 0.3), Point::new(0.5, 0.6), |_| true);
        let segs = g.boundary_segments();
        assert_eq!(segs.len(), 4, "{segs:?}");
        let total: f32 = segs.iter().map(|s| s.a.distance(s.b)).sum();
        // Cells 2..=5 × 3..=6 are filled (the box's edges fall on cell boundaries, inclusive of the last).
        assert!(total > 1.0 && total < 2.0, "{total}");
        assert!(g.is_occupied(Point::new(0.35, 0.45)));
        assert!(!g.is_occupied(Point::new(0.95, 0.95)));
    }

    #[test]
    fn filled_segment_and_circle() {
        let mut g = OccupancyGrid::new(Point::new(-1.0, -1.0), Point::new(1.0, 1.0), 0.05);
        g.fill_segment(Point::new(-0.5, 0.0), Point::new(0.5, 0.0), 0.05);
        assert!(g.is_occupied(Point::new(0.0, 0.01)) && !g.is_occupied(Point::new(0.0, 0.2)));
        g.fill_circle(Point::new(0.0, -0.6), 0.2);
        assert!(g.is_occupied(Point::new(0.1, -0.6)) && !g.is_occupied(Point::new(0.3, -0.6)));
        assert!(g.occupancy() > 0.0 && g.occupancy() < 0.1);
    }
}
