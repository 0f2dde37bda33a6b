//! The embedded default scene: the corridor of the paper's experiments (Sec. VI), 1.56 m wide, with a goal
//! 7 m ahead and two oncoming pedestrians; in SCN mode a companion starts just ahead of the robot and walks
//! to the goal. Needs no data files.
//!
//! Layout (metres): the corridor runs along +x between walls at y = ±0.78, closed at x = -1.5 and x = 12.
//! The robot starts near (0, 0) facing +x and its goal is near (7, 0). The people are scripted from the
//! episode's seed: the pedestrians walk straight towards -x at 0.9-1.3 m/s in a lane 0.2-0.45 m off the axis
//! (the second 1.5-3.5 s after the first) and, like replayed people, do not react; the companion walks
//! a straight lane on the right at 0.5-0.8 m/s from 0.6 m ahead of the robot to the goal, and in SCN
//! mode the pedestrians keep to the left lane.
//!
//! Grid resolution 0.04 m, so both walls fall on cell boundaries exactly 1.56 m apart.

use super::{EpisodeSpec, Scene, SceneKind};
use crate::sim::companion::CompanionPace;
use crate::track::Track;
use crate::world::grid::OccupancyGrid;
use crate::world::ObstacleMap;
use rand::{Rng, RngExt};
use rpl_core::{Params, Point, Pose};

pub const HALF_WIDTH: f32 = 0.78;
pub const X_MIN: f32 = -1.5;
pub const X_MAX: f32 = 12.0;
pub const RESOLUTION: f32 = 0.04;
const WALL: f32 = 0.2;

/// The corridor scene with its map.
pub fn scene(params: &Params) -> Scene {
    let lo = Point::new(X_MIN - WALL, -HALF_WIDTH - WALL);
    let hi = Point::new(X_MAX + WALL, HALF_WIDTH + WALL);
    let mut grid = OccupancyGrid::new(lo, hi, RESOLUTION);
    grid.fill_where(lo, hi, |p| p.y.abs() > HALF_WIDTH || p.x < X_MIN || p.x > X_MAX);
    let map = ObstacleMap::new(grid.boundary_segments(), params.obs_range);
    Scene {
        name: "corridor".into(),
        grid,
        map,
        kind: SceneKind::Corridor,
    }
}

fn straight_track(id: u32, start: i64, from: Point, to: Point, speed: f32, dt: f32) -> Track {
    let len = from.distance(to);
    let n = (len / (speed * dt)).floor() as usize + 1;
    let points = (0..n)
        .map(|k| {
            let f = (k as f32 * speed * dt / len).min(1.0);
            Point::new(from.x + f * (to.x - from.x), from.y + f * (to.y - from.y))
        })
        .collect();
    Track { id, start, points }
}

pub(super) fn sample_episode<R: Rng>(params: &Params, scn: bool, pace: CompanionPace, rng: &mut R) -> EpisodeSpec {
    let dt = params.dt;
    let y0 = rng.random_range(-0.3f32..0.3);
    let start = Pose::new(0.0, y0, 0.0);
    let goal = Point::new(7.0, rng.random_range(-0.3f32..0.3));
    let lane = |rng: &mut R| {
        let off = rng.random_range(0.2f32..0.45);
        if scn || rng.random_bool(0.5) {
            off
        } else {
            -off
        }
    };
    let x_first = rng.random_range(8.0f32..10.0);
    let (lane1, lane2) = (lane(rng), lane(rng));
    let (speed1, speed2) = (rng.random_range(0.9f32..1.3), rng.random_range(0.9f32..1.3));
    let delay = (rng.random_range(1.5f32..3.5) / dt).round() as i64;
    let end_x = X_MIN + 0.3;
    let pedestrians = vec![
        straight_track(1, 0, Point::new(x_first, lane1), Point::new(end_x, lane1), speed1, dt),
        straight_track(
            2,
            delay,
            Point::new(x_first, lane2),
            Point::new(end_x, lane2),
            speed2,
            dt,
        ),
    ];
    let companion = scn.then(|| {
        let yc = rng.random_range(-0.45f32..-0.2);
        let speed = rng.random_range(0.5f32..0.8);
        straight_track(0, 0, Point::new(0.6, yc), Point::new(goal.x, yc), speed, dt).points
    });
    EpisodeSpec {
        start,
        goal,
        companion,
        pace,
        pedestrians,
        max_steps: 200,
        person: None,
        crowd: crate::sim::crowd::Motion::Replay,
        human: crate::sim::human::HumanModel::FITTED,
        tracker: crate::sim::tracker::TrackerModel::Ideal,
        base: crate::sim::base::BaseModel::Ideal,
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_corridor_is_1_56_m_wide() {
        let s = scene(&Params::PAPER);
        let d = s.map.nearest_distance(Point::new(3.0, 0.0));
        assert!((d - 0.78).abs() < 1e-4, "{d}");
        let d = s.map.nearest_distance(Point::new(3.0, 0.5));
        assert!((d - 0.28).abs() < 1e-4, "{d}");
        assert!(s.grid.is_occupied(Point::new(3.0, 0.8)) && !s.grid.is_occupied(Point::new(3.0, 0.76)));
    }
}
