//! Running whole episodes, deterministic for a seed.
//!
//! Episode k of a run with seed S draws its setup from seed `derive(S, k, SETUP)` and its sensor noise from
//! `derive(S, k, NOISE)` ([`crate::seed::derive`]), so trial k is the same episode for every planner and on
//! any number of threads.

use crate::metrics::{Proximity, TrialMetrics};
use crate::planner::{Planner, View};
use crate::scene::{EpisodeConfig, EpisodeSpec, Scene};
use crate::seed::derive;
use crate::sim::{Episode, Simulator};
use rand::SeedableRng;
use rand_chacha::ChaCha8Rng;
use rpl_core::termination::Outcome;
use rpl_core::{Point, Pose};
use std::collections::HashMap;

pub const SETUP: u64 = 1;
pub const NOISE: u64 = 2;
pub const ACTIONS: u64 = 3;

/// Episode k's spec.
pub fn episode_spec(
    scene: &Scene,
    sim: &Simulator<'_>,
    config: &EpisodeConfig,
    seed: u64,
    k: u64,
) -> Option<EpisodeSpec> {
    let mut rng = ChaCha8Rng::seed_from_u64(derive(seed, k, SETUP));
    scene.sample_episode(&sim.params, config, &mut rng)
}

/// What happened in one episode.
#[derive(Clone, Debug)]
pub struct EpisodeLog {
    pub spec: EpisodeSpec,
    /// The robot's pose at every step, the start included.
    pub poses: Vec<Pose>,
    /// The walking companion's position at every step (empty for the synthesized companion).
    pub companion: Vec<Point>,
    pub outcome: Outcome,
    pub steps: u32,
    /// The sum of rewards.
    pub total_reward: f32,
    /// The smallest true distance to any pedestrian (m); +inf when none was present.
    pub min_pedestrian_distance: f32,
    /// The largest true distance to the walking companion (m); None for the synthesized companion.
    pub max_companion_distance: Option<f32>,
    /// Where the robot kept itself beside its walking companion, step by step; None for the synthesized companion.
    pub companionship: Option<CompanionSteps>,
    /// For a pedestrian hit: whether the pedestrian who hit had been outside the robot's field of view for
    /// the [`UNSEEN_STEPS`] steps before (overtaken from behind, which replayed people who do not react and
    /// walk twice the robot's speed do).
    pub hit_from_outside_view: Option<bool>,
    /// For a pedestrian hit: whether the pedestrian who hit was behind the robot (bearing beyond ±90°).
    pub hit_from_behind: Option<bool>,
    /// For a pedestrian hit: whether the pedestrian who hit had entered the scene within the last second
    /// (a recording that begins next to the robot: a person who appears there, whom no planner can avoid
    /// unless it knows the future).
    pub hit_by_newcomer: Option<bool>,
    /// For a pedestrian hit: how it happened (research diagnostics, `rpl-train sim --json`).
    pub hit: Option<Hit>,
    /// How near people came, step by step ([`crate::metrics`]).
    pub proximity: Proximity,
    /// The field's metrics of the robot's path ([`crate::metrics`]).
    pub metrics: TrialMetrics,
    /// Wall-clock seconds the planner spent deciding, over the whole episode (not deterministic: never part
    /// of a report that is compared across runs).
    pub planner_seconds: f64,
}

/// The geometry of a pedestrian hit, at the step it happened.
#[derive(Clone, Copy, Debug, PartialEq, serde::Serialize)]
pub struct Hit {
    /// Where the pedestrian was, in the robot's frame (m, rad).
    pub distance: f32,
    pub bearing: f32,
    /// The pedestrian's speed (m/s) and the angle of its velocity against the robot's heading (rad; 0: walking
    /// the robot's way).
    pub pedestrian_speed: f32,
    pub pedestrian_heading: f32,
    /// The robot's commanded speed at the hit and its mean speed over the second before (m/s).
    pub robot_speed: f32,
    pub robot_speed_last_second: f32,
    /// Steps since the pedestrian was last inside the detector's field of view; None: never seen.
    pub steps_unseen: Option<u32>,
    /// The companion in the robot's frame (m, rad), SCN only.
    pub companion: Option<(f32, f32)>,
}

/// How far from its walking companion the robot keeps company (m): nearer is crowding them, farther is not
/// walking with them (the paper's humans kept 1.0 m, its robot 1.05 m; Sec. V).
pub const COMPANY: core::ops::RangeInclusive<f32> = 0.5..=1.5;

/// A companion slower than this (m/s) is standing: nobody is beside or behind them.
pub const COMPANION_WALKING: f32 = 0.2;

/// The steps of an SCN episode by where the robot was against its walking companion: within [`COMPANY`] of
/// them, and then beside them (the robot's bearing from the companion's walking direction between 45° and
/// 135°, either side), behind (beyond 135°) or ahead (within 45°) while the companion walks.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, serde::Serialize, serde::Deserialize)]
pub struct CompanionSteps {
    /// Steps with a walking companion.
    pub total: u32,
    /// Steps within [`COMPANY`].
    pub in_company: u32,
    /// Steps within [`COMPANY`], the companion walking, the robot beside / behind / ahead of them.
    pub beside: u32,
    pub behind: u32,
    pub ahead: u32,
}

impl CompanionSteps {
    /// Counts one step: the robot at `robot`, the companion at `now`, having been at `before` one step of `dt`
    /// earlier.
    pub fn count(&mut self, robot: Point, now: Point, before: Point, dt: f32) {
        self.total += 1;
        let d = robot.distance(now);
        if !COMPANY.contains(&d) {
            return;
        }
        self.in_company += 1;
        let v = Point::new((now.x - before.x) / dt, (now.y - before.y) / dt);
        let speed = v.x.hypot(v.y);
        if speed < COMPANION_WALKING {
            return;
        }
        // cos of the robot's bearing from the companion's walking direction.
        let cos = ((robot.x - now.x) * v.x + (robot.y - now.y) * v.y) / (d * speed);
        let edge = core::f32::consts::FRAC_1_SQRT_2;
        if cos > edge {
            self.ahead += 1;
        } else if cos < -edge {
            self.behind += 1;
        } else {
            self.beside += 1;
        }
    }
}

/// Steps a pedestrian must have been out of the robot's view before a hit for the hit to count as coming
/// from outside the field of view (1 s).
pub const UNSEEN_STEPS: u32 = 10;

/// What happened at one step, for recorders: the state the planner saw and what it did.
pub struct StepRecord<'e> {
    pub step: u32,
    pub pose: Pose,
    pub sensed: &'e crate::sim::Sensed,
    /// The true laser ranges of this step.
    pub ranges: &'e crate::world::scan::Ranges,
    /// True positions of the pedestrians present.
    pub pedestrians: Vec<(u32, Point)>,
    pub companion: Option<Point>,
    /// The action the planner chose (before clamping).
    pub action: rpl_core::Action,
}

/// Runs one episode to its end with `planner`.
pub fn run_episode(sim: &Simulator<'_>, spec: EpisodeSpec, noise_seed: u64, planner: &mut dyn Planner) -> EpisodeLog {
    run_episode_observed(sim, spec, noise_seed, planner, &mut |_| {})
}

/// [`run_episode`], calling `on_step` at every step.
pub fn run_episode_observed(
    sim: &Simulator<'_>,
    spec: EpisodeSpec,
    noise_seed: u64,
    planner: &mut dyn Planner,
    on_step: &mut dyn FnMut(&StepRecord<'_>),
) -> EpisodeLog {
    planner.reset();
    let params = sim.params;
    let mut ep = Episode::new(sim, spec, noise_seed);
    let mut poses = vec![ep.pose()];
    let mut companion: Vec<Point> = ep.companion_position().into_iter().collect();
    let (mut total, mut min_ped, mut max_com) = (0.0f32, f32::INFINITY, None::<f32>);
    let mut companionship = ep.companion_position().map(|_| CompanionSteps::default());
    // The last step at which each pedestrian was inside the pedestrian detector's field of view.
    let mut last_seen: HashMap<u32, u32> = HashMap::new();
    let mut planner_seconds = 0.0;
    let mut proximity = Proximity::default();
    let outcome = loop {
        let pose = ep.pose();
        for (id, p) in ep.pedestrians() {
            let q = pose.polar_of(p);
            if params.sees_pedestrian(q) {
                last_seen.insert(id, ep.step_index());
            }
        }
        let sensed = ep.sense();
        let view = View::new(&ep, &sensed);
        let started = std::time::Instant::now();
        let action = planner.act(&view);
        planner_seconds += started.elapsed().as_secs_f64();
        on_step(&StepRecord {
            step: ep.step_index(),
            pose,
            sensed: &sensed,
            ranges: ep.ranges(),
            pedestrians: ep.pedestrians().collect(),
            companion: ep.companion_position(),
            action,
        });
        let before = ep.companion_position();
        let r = ep.step(action);
        total += r.reward;
        poses.push(ep.pose());
        let now = ep.companion_position();
        companion.extend(now);
        if let (Some(c), Some(now), Some(before)) = (companionship.as_mut(), now, before) {
            c.count(ep.pose().position(), now, before, params.dt);
        }
        let d = ep.true_distances();
        min_ped = min_ped.min(d.nearest_pedestrian);
        proximity.count(
            ep.pose().position(),
            ep.velocity(),
            ep.pedestrian_velocities().map(|(_, p, v)| (p, v)),
            params.ped_collision,
        );
        if let Some(c) = d.companion {
            max_com = Some(max_com.map_or(c, |m: f32| m.max(c)));
        }
        if let Some(o) = r.outcome {
            break o;
        }
    };
    let here = ep.pose();
    let hitter = (outcome == Outcome::HitPedestrian)
        .then(|| {
            ep.pedestrians()
                .min_by(|a, b| here.position().distance(a.1).total_cmp(&here.position().distance(b.1)))
        })
        .flatten();
    let now = ep.step_index();
    let hit_from_outside_view = (outcome == Outcome::HitPedestrian)
        .then(|| hitter.is_some_and(|(id, _)| last_seen.get(&id).is_none_or(|&s| now - s > UNSEEN_STEPS)));
    let hit_from_behind = (outcome == Outcome::HitPedestrian)
        .then(|| hitter.is_some_and(|(_, p)| here.polar_of(p).phi.abs() > core::f32::consts::FRAC_PI_2));
    let hit_by_newcomer = (outcome == Outcome::HitPedestrian).then(|| {
        hitter.is_some_and(|(id, _)| {
            ep.spec
                .pedestrians
                .iter()
                .any(|t| t.id == id && t.start > now as i64 - UNSEEN_STEPS as i64)
        })
    });
    let hit = hitter.and_then(|(id, p)| {
        let (_, _, v) = ep.pedestrian_velocities().find(|&(i, _, _)| i == id)?;
        let q = here.polar_of(p);
        let back = poses.len().saturating_sub(UNSEEN_STEPS as usize + 1);
        let travelled: f32 = poses[back..]
            .windows(2)
            .map(|w| w[0].position().distance(w[1].position()))
            .sum();
        let seconds = (poses.len() - 1 - back).max(1) as f32 * params.dt;
        Some(Hit {
            distance: q.d,
            bearing: q.phi,
            pedestrian_speed: libm::hypotf(v.x, v.y),
            pedestrian_heading: rpl_core::geometry::wrap_angle(libm::atan2f(v.y, v.x) - here.phi),
            robot_speed: ep.last_action().v_t,
            robot_speed_last_second: travelled / seconds,
            steps_unseen: last_seen.get(&id).map(|&s| now - s),
            companion: ep.companion_position().map(|c| {
                let q = here.polar_of(c);
                (q.d, q.phi)
            }),
        })
    });
    let shortest = sim
        .walkable()
        .walking_distance(ep.spec.start.position(), ep.spec.goal, params.goal_radius);
    let metrics = TrialMetrics::of(
        &poses,
        ep.spec.goal,
        params.goal_radius,
        outcome == Outcome::ReachedGoal,
        params.dt,
        shortest,
    );
    EpisodeLog {
        hit,
        proximity,
        metrics,
        steps: ep.step_index(),
        spec: ep.spec,
        poses,
        companion,
        outcome,
        total_reward: total,
        min_pedestrian_distance: min_ped,
        max_companion_distance: max_com,
        companionship,
        hit_from_outside_view,
        hit_from_behind,
        hit_by_newcomer,
        planner_seconds,
    }
}

/// The index-order prefix of episodes 0, 1, 2, ... that first holds at least `min_steps` steps, run in waves of
/// `wave_len` episodes: `wave(first)` runs episodes `first..first + wave_len` in index order (None for one whose
/// setup drew no eligible person). However a wave is run (threads, processes), the prefix is the same; episodes
/// past it are dropped. A scene with no eligible person gives None for every episode, so it gives up after 100
/// waves in a row without one.
pub fn index_prefix<T, E>(
    min_steps: usize,
    wave_len: u64,
    steps_of: impl Fn(&T) -> usize,
    mut wave: impl FnMut(u64) -> Result<Vec<Option<T>>, E>,
) -> Result<Vec<T>, E> {
    let (mut out, mut steps, mut next, mut empty_waves) = (Vec::new(), 0usize, 0u64, 0);
    while steps < min_steps && empty_waves < 100 {
        let episodes = wave(next)?;
        next += wave_len;
        let before = out.len();
        for t in episodes.into_iter().flatten() {
            if steps >= min_steps {
                break;
            }
            steps += steps_of(&t);
            out.push(t);
        }
        empty_waves = if out.len() == before { empty_waves + 1 } else { 0 };
    }
    Ok(out)
}

/// Runs episodes `0..count` of a run with seed `seed` on `threads` threads (0: rayon's default), one fresh
/// planner per episode from `make_planner`, and returns their logs in episode order. The result does not
/// depend on the number of threads: every episode is a pure function of (scene, seed, k, planner).
pub fn run_batch<P, F>(
    sim: &Simulator<'_>,
    config: &EpisodeConfig,
    seed: u64,
    count: u64,
    threads: usize,
    make_planner: F,
) -> Result<Vec<EpisodeLog>, rayon::ThreadPoolBuildError>
where
    P: Planner,
    F: Fn() -> P + Sync,
{
    use rayon::prelude::*;
    let pool = rayon::ThreadPoolBuilder::new().num_threads(threads).build()?;
    Ok(pool.install(|| {
        (0..count)
            .into_par_iter()
            .filter_map(|k| {
                let spec = episode_spec(sim.scene, sim, config, seed, k)?;
                let mut planner = make_planner();
                Some(run_episode(sim, spec, derive(seed, k, NOISE), &mut planner))
            })
            .collect()
    }))
}

/// Percent of each outcome in the order of [`OUTCOME_ORDER`].
pub fn outcome_rates(outcomes: impl Iterator<Item = Outcome>) -> [f64; 6] {
    let mut counts = [0usize; 6];
    let mut n = 0usize;
    for o in outcomes {
        counts[OUTCOME_ORDER.iter().position(|&x| x == o).unwrap_or(5)] += 1;
        n += 1;
    }
    counts.map(|c| if n > 0 { 100.0 * c as f64 / n as f64 } else { 0.0 })
}

/// The order of the rates in logs and reports: RG, LC, HC, HP, HO, TO.
pub const OUTCOME_ORDER: [Outcome; 6] = Outcome::ALL;

#[cfg(test)]
mod tests {
    use super::*;
    use crate::planner::Straight;
    use crate::scene::corridor;
    use rpl_core::Params;

    #[test]
    fn corridor_batches_are_the_same_on_one_and_two_threads() {
        let params = Params::PAPER;
        let scene = corridor::scene(&params);
        let sim = Simulator::new(&scene, params);
        let config = EpisodeConfig::default();
        let a = run_batch(&sim, &config, 5, 16, 1, || Straight).unwrap();
        let b = run_batch(&sim, &config, 5, 16, 2, || Straight).unwrap();
        assert_eq!(a.len(), 16);
        for (x, y) in a.iter().zip(b.iter()) {
            assert_eq!(
                (x.outcome, x.steps, x.total_reward.to_bits()),
                (y.outcome, y.steps, y.total_reward.to_bits())
            );
            assert_eq!(x.poses, y.poses);
        }
        // Different seeds give different episodes.
        let c = run_batch(&sim, &config, 6, 16, 2, || Straight).unwrap();
        assert!(a.iter().zip(c.iter()).any(|(x, z)| x.poses != z.poses));
    }

    #[test]
    fn the_robot_is_counted_beside_behind_or_ahead_of_its_walking_companion() {
        let dt = 0.1;
        // The companion walks +x at 1 m/s, now at the origin.
        let (now, before) = (Point::new(0.0, 0.0), Point::new(-0.1, 0.0));
        let mut c = CompanionSteps::default();
        c.count(Point::new(0.0, 1.0), now, before, dt); // beside, left
        c.count(Point::new(0.2, -1.0), now, before, dt); // beside, right
        c.count(Point::new(-1.0, 0.2), now, before, dt); // behind
        c.count(Point::new(1.2, 0.0), now, before, dt); // ahead
        c.count(Point::new(0.0, 2.0), now, before, dt); // too far
        c.count(Point::new(0.0, 0.3), now, before, dt); // too near
        c.count(Point::new(0.0, 1.0), now, now, dt); // in company of a companion who stands
        assert_eq!(
            c,
            CompanionSteps {
                total: 7,
                in_company: 5,
                beside: 2,
                behind: 1,
                ahead: 1
            }
        );
    }
}
