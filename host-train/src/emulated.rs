//! host-train's world behind rpl-runtime's emulated devices ([`rpl_runtime::emulate::World`]): an episode of
//! the RPL simulator whose robot is the emulated Kobuki, seen by the emulated URG-04LX and DWM1001, so that
//! the robot's whole runtime can be run against a recorded crowd (`rpl-tools sim`).

use crate::scene::EpisodeSpec;
use crate::sim::{Episode, Simulator};
use crate::world::scan::Laser;
use crate::world::ObstacleMap;
use rpl_core::laser::{MAX_RANGE, N_BEAMS};
use rpl_core::{wrap_angle, Action, Point, Pose};
use rpl_runtime::emulate::{Walker, World};

/// One episode as the emulators' world.
pub struct EmulatedWorld<'s, 'a> {
    episode: Episode<'s, 'a>,
    /// The scene's walls indexed for the real sensor's 5.6 m (the simulator's index reaches 4 m).
    walls: ObstacleMap,
    laser: Laser,
    last: Pose,
}

impl<'s, 'a> EmulatedWorld<'s, 'a> {
    pub fn new(sim: &'s Simulator<'a>, spec: EpisodeSpec, noise_seed: u64) -> Self {
        let walls = ObstacleMap::new(sim.scene.map.segments().to_vec(), MAX_RANGE);
        let last = spec.start;
        EmulatedWorld {
            episode: Episode::new(sim, spec, noise_seed),
            walls,
            laser: Laser::new(MAX_RANGE),
            last,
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
        self.episode
            .step_to(robot, Action::new(v, w))
            .outcome
            .map(|o| format!("{} ({o:?}) after {} steps", o.code(), self.episode.step_index()))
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
