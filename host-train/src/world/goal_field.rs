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

pub struct GoalField {
    origin: Point,
    width: usize,
    height: usize,
    goal: Point,
    /// Metres to the goal's edge per cell; +inf where blocked or unreachable.
    distance: Vec<f32>,
}

impl GoalField {
    pub fn new(grid: &OccupancyGrid, goal: Point, goal_radius: f32, clearance: f32) -> Self {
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
        let mut distance = vec![f32::INFINITY; width * height];
        // Distances in integer micrometres on the heap, so the order is total and the same everywhere.
        let mut heap = BinaryHeap::new();
        for j in 0..height {
            for i in 0..width {
                let centre = Point::new(
                    origin.x + (i as f32 + 0.5) * RESOLUTION,
                    origin.y + (j as f32 + 0.5) * RESOLUTION,
                );
                if !blocked[j * width + i] && centre.distance(goal) <= goal_radius {
                    distance[j * width + i] = 0.0;
                    heap.push(Reverse((0u64, j * width + i)));
                }
            }
        }
        let diagonal = RESOLUTION * core::f32::consts::SQRT_2;
        while let Some(Reverse((d_um, k))) = heap.pop() {
            let d = d_um as f32 * 1e-6;
            if d > distance[k] {
                continue;
            }
            let (i, j) = ((k % width) as isize, (k / width) as isize);
            for (di, dj) in [(1, 0), (-1, 0), (0, 1), (0, -1), (1, 1), (1, -1), (-1, 1), (-1, -1)] {
                let (x, y) = (i + di, j + dj);
                if x < 0 || y < 0 || x >= width as isize || y >= height as isize {
                    continue;
                }
                let n = y as usize * width + x as usize;
                if blocked[n] {
                    continue;
                }
                let step = if di != 0 && dj != 0 { diagonal } else { RESOLUTION };
                let nd = d + step;
                if nd < distance[n] {
                    distance[n] = nd;
                    heap.push(Reverse(((nd * 1e6) as u64, n)));
                }
            }
        }
        GoalField {
            origin,
            width,
            height,
            goal,
            distance,
        }
    }

    pub fn goal(&self) -> Point {
        self.goal
    }

    /// Metres from `p` to the goal's edge around the obstacles (see the module docs).
    pub fn distance(&self, p: Point, goal_radius: f32) -> f32 {
        let straight = (p.distance(self.goal) - goal_radius).max(0.0);
        let (i, j) = (
            ((p.x - self.origin.x) / RESOLUTION).floor(),
            ((p.y - self.origin.y) / RESOLUTION).floor(),
        );
        if i < 0.0 || j < 0.0 || i as usize >= self.width || j as usize >= self.height {
            return straight;
        }
        let d = self.distance[j as usize * self.width + i as usize];
        if d.is_finite() {
            d.max(straight)
        } else {
            straight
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
        let f = GoalField::new(&grid, goal, 0.8, 0.2);
        let around = 2.0 * (2.0f32.powi(2) + 7.3f32.powi(2)).sqrt() - 0.8;
        let d = f.distance(Point::new(3.0, 1.0), 0.8);
        assert!(d > 0.95 * around && d < 1.12 * around, "{d} vs {around}");
        // In open space it is about the straight line.
        let d = f.distance(Point::new(7.0, 4.0), 0.8);
        assert!((d - 2.2).abs() < 0.2, "{d}");
        // Off the grid: the straight line.
        assert_eq!(f.distance(Point::new(20.0, 1.0), 0.8), 13.0 - 0.8);
    }
}
