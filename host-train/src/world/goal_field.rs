//! The walking distance to a goal around the map's obstacles: the search planners' estimate of what is left
//! after their horizon (a straight line would leave them stuck behind a wall that stands between the robot
//! and its goal).
//!
//! Dijkstra over an 8-connected grid of [`RESOLUTION`] cells, from every cell within the goal radius; a cell
//! is blocked when an occupied cell of the scene's grid lies within the clearance of its centre. Points off
//! the grid, or cut off from the goal, get the straight-line distance.

use super::grid::OccupancyGrid;
use rpl_core::Point;
use std::cmp::Reverse;
use std::collections::BinaryHeap;

/// Cell size of the field (m).
pub const RESOLUTION: f32 = 0.1;

/// Where the robot's centre may be on the field's grid: the cells clear of the scene's obstacles by a
/// clearance. The same for every goal of a scene, so it is made once ([`crate::sim::Simulator::walkable`]).
pub struct Walkable {
    cells: Cells,
    blocked: Vec<bool>,
}

/// The field's grid: [`RESOLUTION`] cells from `origin`, row by row.
#[derive(Clone, Copy)]
struct Cells {
    origin: Point,
    width: usize,
    height: usize,
}

impl Cells {
    /// The cell of `p`, if on the grid.
    fn of(&self, p: Point) -> Option<usize> {
        let (i, j) = (
            ((p.x - self.origin.x) / RESOLUTION).floor(),
            ((p.y - self.origin.y) / RESOLUTION).floor(),
        );
        (i >= 0.0 && j >= 0.0 && (i as usize) < self.width && (j as usize) < self.height)
            .then(|| j as usize * self.width + i as usize)
    }

    fn centre(&self, k: usize) -> Point {
        Point::new(
            self.origin.x + ((k % self.width) as f32 + 0.5) * RESOLUTION,
            self.origin.y + ((k / self.width) as f32 + 0.5) * RESOLUTION,
        )
    }

    fn len(&self) -> usize {
        self.width * self.height
    }
}

impl Walkable {
    pub fn new(grid: &OccupancyGrid, clearance: f32) -> Self {
        let origin = grid.origin;
        let hi = grid.max_corner();
        let width = ((hi.x - origin.x) / RESOLUTION).ceil().max(1.0) as usize;
        let height = ((hi.y - origin.y) / RESOLUTION).ceil().max(1.0) as usize;
        let mut blocked = vec![false; width * height];
        let reach = ((clearance + RESOLUTION) / RESOLUTION).ceil() as isize;
        let fine_w = ((hi.x - origin.x) / grid.resolution).round() as usize;
        let fine_h = ((hi.y - origin.y) / grid.resolution).round() as usize;
        for j in 0..fine_h {
            for i in 0..fine_w {
                if !grid.get(i, j) {
                    continue;
                }
                let c = grid.cell_centre(i, j);
                let (ci, cj) = (
                    ((c.x - origin.x) / RESOLUTION) as isize,
                    ((c.y - origin.y) / RESOLUTION) as isize,
                );
                for dj in -reach..=reach {
                    for di in -reach..=reach {
                        let (x, y) = (ci + di, cj + dj);
                        if x < 0 || y < 0 || x >= width as isize || y >= height as isize {
                            continue;
                        }
                        let centre = Point::new(
                            origin.x + (x as f32 + 0.5) * RESOLUTION,
                            origin.y + (y as f32 + 0.5) * RESOLUTION,
                        );
                        if centre.distance(c) <= clearance + 0.5 * grid.resolution {
                            blocked[y as usize * width + x as usize] = true;
                        }
                    }
                }
            }
        }
        Walkable {
            cells: Cells { origin, width, height },
            blocked,
        }
    }

    /// Whether the segment from `a` to `b` crosses no blocked cell (sampled at a quarter cell).
    fn clear(&self, a: Point, b: Point) -> bool {
        let n = (a.distance(b) / (0.25 * RESOLUTION)).ceil().max(1.0) as usize;
        (0..=n).all(|s| {
            let t = s as f32 / n as f32;
            let p = Point::new(a.x + (b.x - a.x) * t, a.y + (b.y - a.y) * t);
            self.cells.of(p).is_none_or(|k| !self.blocked[k])
        })
    }

    /// The cells next to `k` that are walkable, with the step's length.
    fn neighbours(&self, k: usize) -> impl Iterator<Item = (usize, f32)> + '_ {
        let Cells { width, height, .. } = self.cells;
        let (i, j) = ((k % width) as isize, (k / width) as isize);
        let diagonal = RESOLUTION * core::f32::consts::SQRT_2;
        [(1, 0), (-1, 0), (0, 1), (0, -1), (1, 1), (1, -1), (-1, 1), (-1, -1)]
            .into_iter()
            .filter_map(move |(di, dj)| {
                let (x, y) = (i + di, j + dj);
                if x < 0 || y < 0 || x >= width as isize || y >= height as isize {
                    return None;
                }
                let n = y as usize * width + x as usize;
                (!self.blocked[n]).then_some((n, if di != 0 && dj != 0 { diagonal } else { RESOLUTION }))
            })
    }

    /// The walking distance from `from` to the goal's edge: the straight line where it runs clear, else as
    /// [`GoalField::distance`] gives it (the 8-connected grid's, up to 8% longer than the shortest path), by A*
    /// from `from`'s cell alone (where the field's Dijkstra visits every cell).
    pub fn walking_distance(&self, from: Point, goal: Point, goal_radius: f32) -> f32 {
        let straight = (from.distance(goal) - goal_radius).max(0.0);
        let Some(start) = self.cells.of(from).filter(|&k| !self.blocked[k]) else {
            return straight;
        };
        if self.clear(from, goal) {
            return straight;
        }
        let at_goal = |k: usize| self.cells.centre(k).distance(goal) <= goal_radius;
        let h = |k: usize| (self.cells.centre(k).distance(goal) - goal_radius).max(0.0);
        let mut best = std::collections::HashMap::new();
        best.insert(start, 0.0f32);
        let mut heap = BinaryHeap::new();
        heap.push(Reverse(((h(start) * 1e6) as u64, start)));
        while let Some(Reverse((_, k))) = heap.pop() {
            let d = best[&k];
            if at_goal(k) {
                return d.max(straight);
            }
            for (n, step) in self.neighbours(k) {
                let nd = d + step;
                if best.get(&n).is_none_or(|&b| nd < b) {
                    best.insert(n, nd);
                    heap.push(Reverse((((nd + h(n)) * 1e6) as u64, n)));
                }
            }
        }
        straight
    }
}

pub struct GoalField {
    cells: Cells,
    goal: Point,
    /// Metres to the goal's edge per cell; +inf where blocked or unreachable.
    distance: Vec<f32>,
}

impl GoalField {
    /// The field towards `goal` over `walkable`: Dijkstra from every walkable cell within the goal radius.
    pub fn on(walkable: &Walkable, goal: Point, goal_radius: f32) -> Self {
        let cells = walkable.cells;
        let mut distance = vec![f32::INFINITY; cells.len()];
        // Distances in integer micrometres on the heap, so the order is total and the same everywhere.
        let mut heap = BinaryHeap::new();
        for k in 0..cells.len() {
            if !walkable.blocked[k] && cells.centre(k).distance(goal) <= goal_radius {
                distance[k] = 0.0;
                heap.push(Reverse((0u64, k)));
            }
        }
        while let Some(Reverse((d_um, k))) = heap.pop() {
            let d = d_um as f32 * 1e-6;
            if d > distance[k] {
                continue;
            }
            for (n, step) in walkable.neighbours(k) {
                let nd = d + step;
                if nd < distance[n] {
                    distance[n] = nd;
                    heap.push(Reverse(((nd * 1e6) as u64, n)));
                }
            }
        }
        GoalField { cells, goal, distance }
    }

    pub fn goal(&self) -> Point {
        self.goal
    }

    /// Metres from `p` to the goal's edge around the obstacles (see the module docs).
    pub fn distance(&self, p: Point, goal_radius: f32) -> f32 {
        let straight = (p.distance(self.goal) - goal_radius).max(0.0);
        match self.cells.of(p).map(|k| self.distance[k]) {
            Some(d) if d.is_finite() => d.max(straight),
            _ => straight,
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_distance_goes_around_a_wall() {
        let mut grid = OccupancyGrid::new(Point::new(0.0, 0.0), Point::new(10.0, 10.0), 0.05);
        // A wall x = 5, y in [0, 8]: from (3, 1) to (7, 1) the way is over its end at y = 8.
        grid.fill_segment(Point::new(5.0, 0.0), Point::new(5.0, 8.0), 0.05);
        let goal = Point::new(7.0, 1.0);
        let f = GoalField::on(&Walkable::new(&grid, 0.2), goal, 0.8);
        let around = 2.0 * (2.0f32.powi(2) + 7.3f32.powi(2)).sqrt() - 0.8;
        let d = f.distance(Point::new(3.0, 1.0), 0.8);
        assert!(d > 0.95 * around && d < 1.12 * around, "{d} vs {around}");
        // In open space it is about the straight line.
        let d = f.distance(Point::new(7.0, 4.0), 0.8);
        assert!((d - 2.2).abs() < 0.2, "{d}");
        // Off the grid: the straight line.
        assert_eq!(f.distance(Point::new(20.0, 1.0), 0.8), 13.0 - 0.8);
    }

    #[test]
    fn the_walking_distance_is_the_straight_line_in_the_open_and_the_fields_behind_a_wall() {
        let mut grid = OccupancyGrid::new(Point::new(0.0, 0.0), Point::new(10.0, 10.0), 0.05);
        grid.fill_segment(Point::new(5.0, 0.0), Point::new(5.0, 8.0), 0.05);
        let goal = Point::new(7.0, 1.0);
        let walkable = Walkable::new(&grid, 0.2);
        let f = GoalField::on(&walkable, goal, 0.8);
        // Behind the wall: the field's distance.
        for from in [Point::new(3.0, 1.0), Point::new(1.0, 9.5)] {
            let (a, b) = (walkable.walking_distance(from, goal, 0.8), f.distance(from, 0.8));
            assert!((a - b).abs() < 1e-3, "{from:?}: A* {a}, field {b}");
        }
        // In the open, off the grid, at the goal: the straight line.
        for from in [Point::new(7.0, 4.0), Point::new(20.0, 1.0), goal] {
            let d = walkable.walking_distance(from, goal, 0.8);
            assert_eq!(d, (from.distance(goal) - 0.8).max(0.0), "{from:?}");
        }
    }
}
