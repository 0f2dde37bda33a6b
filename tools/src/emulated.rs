//! rpl-train's world behind rpl-runtime's emulated devices ([`rpl_runtime::emulate::World`]): an episode of
//! the RPL simulator whose robot is the emulated Kobuki, seen by the emulated URG-04LX and DWM1001, so that
//! the robot's whole runtime can be run against a recorded crowd (`rpl-tools sim`). It lives here, not in either
//! crate it joins, so that the trainer and the robot stay siblings over rpl-core (docs/ARCHITECTURE.md).

use rpl_core::laser::{MAX_RANGE, N_BEAMS};
use rpl_core::{wrap_angle, Action, Outcome, Point, Pose};
use rpl_runtime::emulate::{Walker, World};
use rpl_train::rollout::EpisodeLog;
use rpl_train::scene::EpisodeSpec;
use rpl_train::sim::{Episode, Simulator};
use rpl_train::world::scan::Laser;
use rpl_train::world::ObstacleMap;

/// One episode as the emulators' world.
pub struct EmulatedWorld<'s, 'a> {
    episode: Episode<'s, 'a>,
    /// The scene's walls indexed for the real sensor's 5.6 m (the simulator's index reaches 4 m).
    walls: ObstacleMap,
    laser: Laser,
    last: Pose,
    /// The robot's true pose at every step (the start included) and the companion's positions, for the plot.
    poses: Vec<Pose>,
    companion: Vec<Point>,
    min_pedestrian: f32,
}

impl<'s, 'a> EmulatedWorld<'s, 'a> {
    pub fn new(sim: &'s Simulator<'a>, spec: EpisodeSpec, noise_seed: u64) -> Self {
        let walls = ObstacleMap::new(sim.scene.map.segments().to_vec(), MAX_RANGE);
        let last = spec.start;
        let episode = Episode::new(sim, spec, noise_seed);
        let companion = episode.companion_position().into_iter().collect();
        EmulatedWorld {
            episode,
            walls,
            laser: Laser::new(MAX_RANGE),
            last,
            poses: vec![last],
            companion,
            min_pedestrian: f32::INFINITY,
        }
    }

    /// The run so far as an episode log (for [`rpl_train::plot::episode_svg`]); the outcome is the world's, or
    /// a time-out when the runtime stopped the robot first.
    pub fn log(&self) -> EpisodeLog {
        let sim = self.episode.simulator();
        let (spec, p) = (&self.episode.spec, &sim.params);
        let outcome = self.episode.outcome().unwrap_or(Outcome::TimeOut);
        let shortest = sim
            .walkable()
            .walking_distance(spec.start.position(), spec.goal, p.goal_radius);
        EpisodeLog {
            spec: self.episode.spec.clone(),
            poses: self.poses.clone(),
            companion: self.companion.clone(),
            outcome,
            steps: self.episode.step_index(),
            total_reward: 0.0,
            min_pedestrian_distance: self.min_pedestrian,
            max_companion_distance: None,
            companionship: None,
            hit_from_outside_view: None,
            hit_from_behind: None,
            hit_by_newcomer: None,
            hit: None,
            planner_seconds: 0.0,
            // Not counted on the emulated devices: the log is drawn, not evaluated.
            proximity: rpl_train::metrics::Proximity::default(),
            metrics: rpl_train::metrics::TrialMetrics::of(
                &self.poses,
                spec.goal,
                p.goal_radius,
                outcome == Outcome::ReachedGoal,
                p.dt,
                shortest,
            ),
        }
    }

    pub fn episode(&self) -> &Episode<'s, 'a> {
        &self.episode
    }
}

impl World for EmulatedWorld<'_, '_> {
    fn start(&self) -> Pose {
        self.episode.spec.start
    }

    fn advance(&mut self, robot: Pose) -> Option<String> {
        // The robot's velocity over the step, for the reward's action term.
        let dt = self.episode.simulator().params.dt;
        let v = self.last.position().distance(robot.position()) / dt;
        let w = wrap_angle(robot.phi - self.last.phi) / dt;
        self.last = robot;
        let outcome = self.episode.step_to(robot, Action::new(v, w)).outcome;
        self.poses.push(robot);
        self.companion.extend(self.episode.companion_position());
        self.min_pedestrian = self
            .min_pedestrian
            .min(self.episode.true_distances().nearest_pedestrian);
        outcome.map(|o| format!("{} ({o:?}) after {} steps", o.code(), self.episode.step_index()))
    }

    fn wall_ranges(&self, laser: Pose, ranges: &mut [f32; N_BEAMS]) {
        self.laser.scan(&self.walls, laser, ranges);
    }

    fn people(&self) -> Vec<Walker> {
        self.episode
            .pedestrian_velocities()
            .map(|(_, position, velocity)| Walker { position, velocity })
            .collect()
    }

    fn companion(&self) -> Option<Walker> {
        Some(Walker {
            position: self.episode.companion_position()?,
            velocity: self.episode.companion_velocity()?,
        })
    }

    fn goal(&self) -> Point {
        self.episode.spec.goal
    }
}
