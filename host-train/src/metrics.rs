//! The field's metrics of social navigation, per trial (`docs/metrics.md`: each definition with its source):
//! Francis et al., "Principles and Guidelines for Evaluating Social Robot Navigation Algorithms" (THRI 2025),
//! Table 1, and SocNavBench's suite (Biswas et al. 2022). The paper's own rates (RG, LC, HC, HP, HO, TO), D_ped
//! and D_com stay in [`crate::eval`]; these come beside them.
//!
//! During an episode [`Proximity`] counts, step by step, how near people come and how soon they would
//! collide; at its end [`TrialMetrics::of`] reads the robot's path, given the walking distance from its start to
//! its goal ([`crate::world::goal_field::Walkable::walking_distance`]).

use rpl_core::geometry::wrap_angle;
use rpl_core::{Point, Pose};

/// Hall's intimate distance (m): someone this near is inside the robot's intimate space (Francis et al.,
/// Table 1, "personal space intrusion"; centre to centre here, as the paper's collision distances).
pub const INTIMATE: f32 = 0.45;

/// Hall's personal distance (m).
pub const PERSONAL: f32 = 1.2;

/// Below this speed (m/s) the robot is stalled.
pub const STALLED_SPEED: f32 = 0.05;

/// The window (s) and the progress (m, straight-line distance to the goal's edge) of the failure to progress: a
/// trial that does not reach its goal and somewhere gains less than this over this long has failed to progress.
pub const PROGRESS_WINDOW_S: f32 = 10.0;
pub const PROGRESS_MIN_M: f32 = 0.5;

/// How far ahead (s) a time to collision counts; a later one is no threat.
pub const TTC_HORIZON_S: f32 = 10.0;

/// What the people did near the robot over an episode, counted step by step.
#[derive(Clone, Copy, Debug, Default, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct Proximity {
    pub steps: u32,
    /// Steps with someone within [`INTIMATE`] / [`PERSONAL`].
    pub intimate: u32,
    pub personal: u32,
    /// The smallest time to collision (s) at the step's velocities, within [`TTC_HORIZON_S`]; None: no one was
    /// ever on a collision course.
    pub min_ttc_s: Option<f32>,
}

impl Proximity {
    /// Counts one step: the robot at `robot` moving at `velocity`, the people at their positions and
    /// velocities, a collision at `collision` m between centres.
    pub fn count(
        &mut self,
        robot: Point,
        velocity: Point,
        people: impl Iterator<Item = (Point, Point)>,
        collision: f32,
    ) {
        self.steps += 1;
        let (mut intimate, mut personal) = (false, false);
        for (p, v) in people {
            let d = robot.distance(p);
            intimate |= d <= INTIMATE;
            personal |= d <= PERSONAL;
            if let Some(t) = time_to_collision(robot, velocity, p, v, collision) {
                if t <= TTC_HORIZON_S {
                    self.min_ttc_s = Some(self.min_ttc_s.map_or(t, |m| m.min(t)));
                }
            }
        }
        self.intimate += intimate as u32;
        self.personal += personal as u32;
    }
}

/// The time (s) until two discs moving at constant velocities come within `collision` m of each other, centre
/// to centre: 0 when they already are, None when they never will.
pub fn time_to_collision(a: Point, va: Point, b: Point, vb: Point, collision: f32) -> Option<f32> {
    let (dx, dy) = (b.x - a.x, b.y - a.y);
    let (ux, uy) = (vb.x - va.x, vb.y - va.y);
    let c = dx * dx + dy * dy - collision * collision;
    if c <= 0.0 {
        return Some(0.0);
    }
    // |d + u t|² = R²: u·u t² + 2 d·u t + c = 0, the first root with t ≥ 0.
    let (qa, qb) = (ux * ux + uy * uy, dx * ux + dy * uy);
    if qa <= 0.0 || qb >= 0.0 {
        return None;
    }
    let disc = qb * qb - qa * c;
    (disc >= 0.0).then(|| (-qb - disc.sqrt()) / qa)
}

/// One trial's metrics of the robot's path (`docs/metrics.md`).
#[derive(Clone, Copy, Debug, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct TrialMetrics {
    /// The robot's path length (m).
    pub path_length_m: f32,
    /// The walking distance from the start to the goal's edge around the map's obstacles (m;
    /// [`crate::world::goal_field`]).
    pub shortest_m: f32,
    /// Success weighted by path length (Anderson et al. 2018): shortest / max(path, shortest) when the goal was
    /// reached, else 0.
    pub spl: f32,
    /// Speed (m/s), mean and largest, over the steps.
    pub mean_speed: f32,
    pub max_speed: f32,
    /// Acceleration and jerk (m/s², m/s³): the magnitudes of the finite differences of the velocity vector.
    pub mean_acceleration: f32,
    pub max_acceleration: f32,
    pub mean_jerk: f32,
    pub max_jerk: f32,
    /// The cumulative heading change (rad): every turn, either way.
    pub heading_change_rad: f32,
    /// Path irregularity (Guzzi et al. 2013; rad/m): the turning beyond the least needed to face the goal from
    /// the start, per metre of path.
    pub path_irregularity: Option<f32>,
    /// Seconds below [`STALLED_SPEED`].
    pub stalled_s: f32,
    /// Not at the goal and less than [`PROGRESS_MIN_M`] of progress over some [`PROGRESS_WINDOW_S`].
    pub failed_to_progress: bool,
}

impl TrialMetrics {
    /// The metrics of `poses` (one per step of `dt`, the start first) towards `goal` (reached within
    /// `goal_radius`); `shortest_m` is the walking distance from the start to the goal's edge.
    pub fn of(poses: &[Pose], goal: Point, goal_radius: f32, reached: bool, dt: f32, shortest_m: f32) -> TrialMetrics {
        let steps: Vec<(f32, f32)> = poses
            .windows(2)
            .map(|w| ((w[1].x - w[0].x) / dt, (w[1].y - w[0].y) / dt))
            .collect();
        let speeds: Vec<f32> = steps.iter().map(|v| v.0.hypot(v.1)).collect();
        let diff = |v: &[(f32, f32)]| -> Vec<(f32, f32)> {
            v.windows(2)
                .map(|w| ((w[1].0 - w[0].0) / dt, (w[1].1 - w[0].1) / dt))
                .collect()
        };
        let accelerations = diff(&steps);
        let jerks = diff(&accelerations);
        let norm = |v: &[(f32, f32)]| -> Vec<f32> { v.iter().map(|a| a.0.hypot(a.1)).collect() };
        let (mean_acceleration, max_acceleration) = mean_max(&norm(&accelerations));
        let (mean_jerk, max_jerk) = mean_max(&norm(&jerks));
        let (mean_speed, max_speed) = mean_max(&speeds);
        let path_length_m: f32 = speeds.iter().sum::<f32>() * dt;
        let heading_change_rad: f32 = poses.windows(2).map(|w| wrap_angle(w[1].phi - w[0].phi).abs()).sum();
        let least_turn = poses.first().map_or(0.0, |p| p.polar_of(goal).phi.abs());
        let path_irregularity =
            (path_length_m > 0.0).then(|| (heading_change_rad - least_turn).max(0.0) / path_length_m);
        let spl = if reached {
            shortest_m / path_length_m.max(shortest_m).max(f32::MIN_POSITIVE)
        } else {
            0.0
        };
        let stalled_s = speeds.iter().filter(|&&s| s < STALLED_SPEED).count() as f32 * dt;
        let window = (PROGRESS_WINDOW_S / dt).round() as usize;
        let failed_to_progress = !reached && {
            let left: Vec<f32> = poses
                .iter()
                .map(|p| (p.position().distance(goal) - goal_radius).max(0.0))
                .collect();
            left.len() > window && left.windows(window + 1).any(|w| w[0] - w[window] < PROGRESS_MIN_M)
        };
        TrialMetrics {
            path_length_m,
            shortest_m,
            spl,
            mean_speed,
            max_speed,
            mean_acceleration,
            max_acceleration,
            mean_jerk,
            max_jerk,
            heading_change_rad,
            path_irregularity,
            stalled_s,
            failed_to_progress,
        }
    }
}

/// The mean and the largest of `v` (0, 0 when empty).
fn mean_max(v: &[f32]) -> (f32, f32) {
    if v.is_empty() {
        return (0.0, 0.0);
    }
    (
        v.iter().sum::<f32>() / v.len() as f32,
        v.iter().copied().fold(0.0, f32::max),
    )
}

/// The mean and spread of one metric over trials.
#[derive(Clone, Copy, Debug, PartialEq, serde::Serialize)]
pub struct Spread {
    pub mean: f64,
    /// The standard deviation over trials (n − 1; 0 for one trial).
    pub sd: f64,
    pub min: f64,
    pub max: f64,
    /// Trials the metric is defined for.
    pub n: usize,
}

impl Spread {
    /// None when no trial defines the metric.
    pub fn of(values: impl Iterator<Item = f64>) -> Option<Spread> {
        let v: Vec<f64> = values.filter(|x| x.is_finite()).collect();
        if v.is_empty() {
            return None;
        }
        let n = v.len();
        let mean = v.iter().sum::<f64>() / n as f64;
        let sd = if n > 1 {
            (v.iter().map(|x| (x - mean) * (x - mean)).sum::<f64>() / (n - 1) as f64).sqrt()
        } else {
            0.0
        };
        Some(Spread {
            mean,
            sd,
            min: v.iter().copied().fold(f64::INFINITY, f64::min),
            max: v.iter().copied().fold(f64::NEG_INFINITY, f64::max),
            n,
        })
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    const DT: f32 = 0.1;

    /// A straight line along x at `speed` for `steps` steps.
    fn line(speed: f32, steps: usize) -> Vec<Pose> {
        (0..=steps)
            .map(|k| Pose::new(k as f32 * speed * DT, 0.0, 0.0))
            .collect()
    }

    #[test]
    fn a_straight_walk_at_constant_speed_is_smooth_and_as_short_as_can_be() {
        let poses = line(0.5, 100); // 5 m in 10 s
        let goal = Point::new(5.8, 0.0);
        let m = TrialMetrics::of(&poses, goal, 0.8, true, DT, 5.0);
        assert!((m.path_length_m - 5.0).abs() < 1e-3, "{m:?}");
        assert!((m.shortest_m - 5.0).abs() < 1e-3);
        assert!((m.spl - 1.0).abs() < 1e-3);
        assert!((m.mean_speed - 0.5).abs() < 1e-4 && (m.max_speed - 0.5).abs() < 1e-4);
        assert!(m.max_acceleration < 1e-3 && m.max_jerk < 1e-2);
        assert_eq!(m.heading_change_rad, 0.0);
        assert_eq!(m.path_irregularity, Some(0.0));
        assert_eq!(m.stalled_s, 0.0);
        assert!(!m.failed_to_progress);
    }

    #[test]
    fn a_detour_halves_spl_and_a_failure_scores_none() {
        // Out 2.5 m and back along x, then 5 m to the goal: 10 m for a 5 m walk.
        let mut poses: Vec<Pose> = (0..=25).map(|k| Pose::new(-0.1 * k as f32, 0.0, 0.0)).collect();
        poses.extend((1..=75).map(|k| Pose::new(-2.5 + 0.1 * k as f32, 0.0, 0.0)));
        let goal = Point::new(5.0, 0.0);
        let m = TrialMetrics::of(&poses, goal, 0.0, true, DT, 5.0);
        assert!((m.path_length_m - 10.0).abs() < 1e-3, "{m:?}");
        assert!((m.spl - 0.5).abs() < 1e-3);
        assert_eq!(TrialMetrics::of(&poses, goal, 0.0, false, DT, 5.0).spl, 0.0);
    }

    #[test]
    fn turning_is_counted_either_way_and_irregularity_beyond_the_least_turn() {
        // Facing the goal's side (90° off), the robot turns +90° then −90° then +90°: 270° of turning, 90° needed.
        let goal = Point::new(0.0, 10.0);
        let mut poses = vec![Pose::new(0.0, 0.0, 0.0)];
        for (k, phi) in [90.0f32, 0.0, 90.0].iter().enumerate() {
            poses.push(Pose::new(0.0, 0.1 * (k + 1) as f32, phi.to_radians()));
        }
        let m = TrialMetrics::of(&poses, goal, 0.0, false, DT, 10.0);
        let half_pi = core::f32::consts::FRAC_PI_2;
        assert!((m.heading_change_rad - 3.0 * half_pi).abs() < 1e-4, "{m:?}");
        assert!((m.path_irregularity.unwrap() - 2.0 * half_pi / 0.3).abs() < 1e-3);
    }

    #[test]
    fn accelerations_and_jerk_of_a_speed_step() {
        // 0 m/s for 5 steps, then 1 m/s: one step of 10 m/s², a jerk of ±100 m/s³ around it.
        let mut poses: Vec<Pose> = (0..=5).map(|_| Pose::new(0.0, 0.0, 0.0)).collect();
        poses.extend((1..=5).map(|k| Pose::new(0.1 * k as f32, 0.0, 0.0)));
        let m = TrialMetrics::of(&poses, Point::new(9.0, 0.0), 0.0, false, DT, 9.0);
        assert!((m.max_acceleration - 10.0).abs() < 1e-3, "{m:?}");
        assert!((m.max_jerk - 100.0).abs() < 1e-2);
        assert!((m.mean_acceleration - 10.0 / 9.0).abs() < 1e-3);
        assert!((m.stalled_s - 0.5).abs() < 1e-5);
    }

    #[test]
    fn standing_still_short_of_the_goal_fails_to_progress() {
        let poses: Vec<Pose> = (0..=150).map(|_| Pose::new(0.0, 0.0, 0.0)).collect();
        let goal = Point::new(3.0, 0.0);
        let m = TrialMetrics::of(&poses, goal, 0.0, false, DT, 3.0);
        assert!(m.failed_to_progress);
        assert!((m.stalled_s - 15.0).abs() < 1e-4);
        // Walking on at 0.1 m/s is 1 m every 10 s: progress.
        let slow = line(0.1, 150);
        assert!(!TrialMetrics::of(&slow, Point::new(30.0, 0.0), 0.0, false, DT, 30.0).failed_to_progress);
    }

    #[test]
    fn time_to_collision_of_a_head_on_approach() {
        // 3 m apart closing at 1.5 m/s, colliding at 0.4 m: (3 − 0.4) / 1.5 s.
        let t = time_to_collision(
            Point::new(0.0, 0.0),
            Point::new(0.5, 0.0),
            Point::new(3.0, 0.0),
            Point::new(-1.0, 0.0),
            0.4,
        );
        assert!((t.unwrap() - 2.6 / 1.5).abs() < 1e-5);
        // Walking apart, or passing 1 m to the side: never.
        assert_eq!(
            time_to_collision(
                Point::new(0.0, 0.0),
                Point::new(-0.5, 0.0),
                Point::new(3.0, 0.0),
                Point::new(1.0, 0.0),
                0.4
            ),
            None
        );
        assert_eq!(
            time_to_collision(
                Point::new(0.0, 0.0),
                Point::new(1.0, 0.0),
                Point::new(3.0, 1.0),
                Point::new(-1.0, 0.0),
                0.4
            ),
            None
        );
        assert_eq!(
            time_to_collision(
                Point::new(0.0, 0.0),
                Point::new(0.0, 0.0),
                Point::new(0.3, 0.0),
                Point::new(0.0, 0.0),
                0.4
            ),
            Some(0.0)
        );
    }

    #[test]
    fn proximity_counts_the_steps_someone_is_near() {
        let mut p = Proximity::default();
        let robot = Point::new(0.0, 0.0);
        let still = Point::new(0.0, 0.0);
        p.count(robot, still, [(Point::new(0.4, 0.0), still)].into_iter(), 0.4);
        p.count(robot, still, [(Point::new(1.0, 0.0), still)].into_iter(), 0.4);
        p.count(robot, still, [(Point::new(2.0, 0.0), still)].into_iter(), 0.4);
        p.count(robot, still, std::iter::empty(), 0.4);
        assert_eq!((p.steps, p.intimate, p.personal), (4, 1, 2));
        assert_eq!(p.min_ttc_s, Some(0.0));
        let mut q = Proximity::default();
        q.count(
            robot,
            Point::new(1.0, 0.0),
            [(Point::new(5.0, 0.0), still)].into_iter(),
            0.4,
        );
        assert!((q.min_ttc_s.unwrap() - 4.6).abs() < 1e-5);
        let mut far = Proximity::default();
        far.count(
            robot,
            Point::new(0.1, 0.0),
            [(Point::new(5.0, 0.0), still)].into_iter(),
            0.4,
        );
        assert_eq!(far.min_ttc_s, None, "46 s away is beyond the horizon");
    }

    #[test]
    fn spread_of_a_known_sample() {
        let s = Spread::of([1.0, 2.0, 3.0, 4.0].into_iter()).unwrap();
        assert_eq!((s.mean, s.min, s.max, s.n), (2.5, 1.0, 4.0, 4));
        assert!((s.sd - (5.0f64 / 3.0).sqrt()).abs() < 1e-12);
        assert_eq!(Spread::of(std::iter::empty()), None);
        assert_eq!(Spread::of([f64::INFINITY].into_iter()), None);
    }
}
