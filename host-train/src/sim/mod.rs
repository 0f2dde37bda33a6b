//! The RPL simulator (Algorithm 1): one episode at a time, every observation, kinematic step, termination
//! and reward computed by rpl-core.
//!
//! A step of [`Episode::step`] runs, in order: the robot executes its (clamped) action for Δt (Eqs. 1-4);
//! the companion and the pedestrians move to the next step of their recordings; the termination conditions
//! (Eqs. 19-23) are judged on the new true state and the reward (Eq. 24) follows. The paper's pseudo-code
//! computes the reward before the others move and checks termination after; judging both on the same,
//! newest state keeps a pedestrian who walks into the robot from going unpunished for a step.
//!
//! Randomness: an episode is a pure function of its [`EpisodeSpec`] and its noise seed. The sensor noise is
//! drawn in a fixed order each step (one value per pedestrian present, in the spec's order, then the
//! companion, then the five obstacle distances), whatever the planner does, so the same seed gives every
//! planner the same noise at the same step.

pub mod base;
pub mod companion;
pub mod crowd;
pub mod human;
pub mod tracker;

use crate::track::Track;
use crate::world::scan::{Laser, Ranges};
use crate::world::Scene;
use companion::Walker;
use crowd::Crowd;
use rand::SeedableRng;
use rand_chacha::ChaCha8Rng;
use rand_distr::{Distribution, StandardNormal};
use rpl_core::laser::N_BEAMS;
use rpl_core::observation::{nearest_pedestrians, Layout, ObstacleFeatures, PedestrianSlots, TrackedPedestrian};
use rpl_core::termination::{self, Outcome, TrueDistances};
use rpl_core::{kinematics, Action, Observation, Params, Point, Polar, Pose};
use tracker::ViewTracker;

/// Everything that defines one episode before the robot moves.
#[derive(Clone, Debug)]
pub struct EpisodeSpec {
    pub start: Pose,
    pub goal: Point,
    /// The companion's path (0.1 s samples of its recording) in SCN mode; `None`: the synthesized companion.
    pub companion: Option<Vec<Point>>,
    pub pace: companion::CompanionPace,
    /// The other people, on the episode's clock (step 0 is the episode's start).
    pub pedestrians: Vec<Track>,
    /// The episode cap (steps).
    pub max_steps: u32,
    /// The recorded person the robot replaces, if any.
    pub person: Option<u32>,
    /// How the pedestrians move.
    pub crowd: crowd::Motion,
    /// How human-like pedestrians notice and avoid the robot ([`crowd::Motion::Human`]).
    pub human: human::HumanModel,
    /// What the robot's tracker is taken to see.
    pub tracker: tracker::TrackerModel,
    /// How the robot's base follows its commands.
    pub base: base::BaseModel,
}

/// The immutable part shared by every episode of a scene (Sync, so episodes run on many threads).
pub struct Simulator<'a> {
    pub scene: &'a Scene,
    pub params: Params,
    pub laser: Laser,
    /// The scene's walkable cells for the robot (the walking distance of the evaluation's metrics), made on
    /// first use.
    walkable: std::sync::OnceLock<crate::world::goal_field::Walkable>,
}

impl<'a> Simulator<'a> {
    pub fn new(scene: &'a Scene, params: Params) -> Self {
        Simulator {
            scene,
            params,
            laser: Laser::new(params.obs_range),
            walkable: std::sync::OnceLock::new(),
        }
    }

    /// Where the robot's centre may be: clear of the map's obstacles by the obstacle collision distance.
    pub fn walkable(&self) -> &crate::world::goal_field::Walkable {
        self.walkable
            .get_or_init(|| crate::world::goal_field::Walkable::new(&self.scene.grid, self.params.obs_collision))
    }
}

/// What the robot senses at one step.
#[derive(Clone, Copy, Debug)]
pub struct Sensed {
    /// The observation o (Eq. 11), with the paper's noise and fields of view: a paper-layout policy's input.
    pub obs: Observation,
    /// The motion layout's observation ([`Layout::Motion`]): the same goal, action, companion and obstacles;
    /// pedestrian slots from the model of the robot's tracker ([`tracker`]), kept per person, with velocities.
    pub motion: Observation,
    /// The true state s (Eq. 7): no noise, the three nearest pedestrians in every direction with their true
    /// velocities (robot frame; a paper-layout network's normalisation zeroes them), the true companion, and
    /// the obstacle features of the noise-free scan. The value network's input.
    pub state: Observation,
}

impl Sensed {
    /// The observation of `layout`.
    pub fn observation(&self, layout: Layout) -> &Observation {
        match layout {
            Layout::Paper => &self.obs,
            Layout::Motion => &self.motion,
        }
    }
}

/// A person as the robot measured them this step: position from the noisy range along the true bearing
/// (the paper's noise model), and the velocity of their track (the ORCA baseline is given velocities).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct MeasuredPerson {
    pub id: u32,
    pub position: Point,
    pub velocity: Point,
    pub is_companion: bool,
}

/// The result of one step.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct StepResult {
    pub reward: f32,
    pub outcome: Option<Outcome>,
}

/// A running episode.
pub struct Episode<'s, 'a> {
    sim: &'s Simulator<'a>,
    pub spec: EpisodeSpec,
    pose: Pose,
    action: Action,
    step: u32,
    companion: Option<Walker>,
    noise: ChaCha8Rng,
    ranges: Box<Ranges>,
    outcome: Option<Outcome>,
    measured: Vec<MeasuredPerson>,
    crowd: Crowd,
    tracker: ViewTracker,
    tracked: Vec<MeasuredPerson>,
    slots: PedestrianSlots,
}

impl<'s, 'a> Episode<'s, 'a> {
    pub fn new(sim: &'s Simulator<'a>, spec: EpisodeSpec, noise_seed: u64) -> Self {
        let companion = spec
            .companion
            .clone()
            .map(|p| Walker::new(p, spec.pace, sim.params.v_t_max));
        Episode {
            sim,
            pose: spec.start,
            action: Action::STOP,
            step: 0,
            companion,
            noise: ChaCha8Rng::seed_from_u64(noise_seed),
            ranges: Box::new([f32::INFINITY; N_BEAMS]),
            outcome: None,
            measured: Vec::new(),
            crowd: Crowd::new(spec.crowd, &spec.pedestrians, &spec.human, noise_seed),
            tracker: ViewTracker::default(),
            tracked: Vec::new(),
            slots: PedestrianSlots::default(),
            spec,
        }
    }

    pub fn pose(&self) -> Pose {
        self.pose
    }

    /// The velocities the robot moved at in the last step.
    pub fn last_action(&self) -> Action {
        self.action
    }

    pub fn step_index(&self) -> u32 {
        self.step
    }

    pub fn outcome(&self) -> Option<Outcome> {
        self.outcome
    }

    /// The walking companion's position (None for the synthesized companion).
    pub fn companion_position(&self) -> Option<Point> {
        self.companion.as_ref().map(Walker::position)
    }

    pub fn companion_velocity(&self) -> Option<Point> {
        self.companion.as_ref().map(|w| w.velocity(self.sim.params.dt))
    }

    /// The pedestrians present now, with their true positions.
    pub fn pedestrians(&self) -> impl Iterator<Item = (u32, Point)> + '_ {
        let now = self.step as i64;
        let tracks = &self.spec.pedestrians;
        (0..tracks.len()).filter_map(move |i| Some((tracks[i].id, self.crowd.position(tracks, i, now)?)))
    }

    /// Pedestrians' velocities now (m/s): their recordings', plus any change of their reactive offset.
    pub fn pedestrian_velocities(&self) -> impl Iterator<Item = (u32, Point, Point)> + '_ {
        let now = self.step as i64;
        let dt = self.sim.params.dt;
        let tracks = &self.spec.pedestrians;
        (0..tracks.len()).filter_map(move |i| {
            Some((
                tracks[i].id,
                self.crowd.position(tracks, i, now)?,
                self.crowd.velocity(tracks, i, now, dt)?,
            ))
        })
    }

    /// The pedestrians' motion model and state (for planners that know the true future).
    pub fn crowd(&self) -> &Crowd {
        &self.crowd
    }

    /// The walking companion (for planners that know the true future).
    pub fn companion(&self) -> Option<&Walker> {
        self.companion.as_ref()
    }

    /// The people as measured by the last [`Episode::sense`] (all of them: the ORCA baseline is given every
    /// agent, Sec. V), pedestrians first, then the walking companion.
    pub fn measured_people(&self) -> &[MeasuredPerson] {
        &self.measured
    }

    /// The people the robot's own tracker reports after the last [`Episode::sense`] ([`tracker`]): those in its
    /// field of view and range, with filtered positions and velocities, and the companion.
    pub fn tracked_people(&self) -> &[MeasuredPerson] {
        &self.tracked
    }

    /// The robot's velocity in the world frame (m/s) under its current action.
    pub fn velocity(&self) -> Point {
        self.action.velocity(self.pose.phi)
    }

    pub fn simulator(&self) -> &'s Simulator<'a> {
        self.sim
    }

    /// The latest laser scan (true ranges), valid after [`Episode::sense`].
    pub fn ranges(&self) -> &Ranges {
        &self.ranges
    }

    fn noisy(&mut self, d: f32) -> f32 {
        let z: f32 = StandardNormal.sample(&mut self.noise);
        (d + self.sim.params.noise_fraction * d * z).max(0.0)
    }

    /// Senses the current state: scans, then builds the observation and the true state.
    pub fn sense(&mut self) -> Sensed {
        let params = self.sim.params;
        let pose = self.pose;
        let goal = pose.polar_of(self.spec.goal);

        // Every pedestrian present: id, true polar position, true world velocity (read once per step).
        let truth: Vec<(u32, Polar, Point)> = self
            .pedestrian_velocities()
            .map(|(id, p, v)| (id, pose.polar_of(p), v))
            .collect();
        let noisy_peds: Vec<Polar> = truth.iter().map(|t| Polar::new(self.noisy(t.1.d), t.1.phi)).collect();
        self.measured.clear();
        for (q, &(id, _, v)) in noisy_peds.iter().zip(&truth) {
            self.measured.push(MeasuredPerson {
                id,
                position: pose.point_at(*q),
                velocity: v,
                is_companion: false,
            });
        }

        let (true_com, noisy_com) = match self.companion_position() {
            Some(p) => {
                let q = pose.polar_of(p);
                let noisy = Polar::new(self.noisy(q.d), q.phi);
                let velocity = self.companion_velocity().unwrap_or_default();
                self.measured.push(MeasuredPerson {
                    id: 0,
                    position: pose.point_at(noisy),
                    velocity,
                    is_companion: true,
                });
                (q, noisy)
            }
            // Synthesized companion (Sec. IV): d = d̂ = 0.8 at φ_g, drawn noise unused but still drawn.
            None => {
                let q = Polar::new(params.synthetic_companion_distance, goal.phi);
                let _ = self.noisy(1.0);
                (q, q)
            }
        };

        // The robot's tracker: people measured inside the detector's view and range (and, modelling occlusion,
        // not wholly hidden behind a nearer person), the companion by UWB.
        let occluding = self.spec.tracker == tracker::TrackerModel::Occluding;
        let all_around = self.spec.tracker == tracker::TrackerModel::AllAround;
        // Who could hide someone (only gathered when occlusion is modelled: this runs every step of training).
        let bodies: Vec<Polar> = match occluding {
            true => truth
                .iter()
                .map(|t| t.1)
                .chain(Some(true_com).filter(|_| self.companion.is_some()))
                .collect(),
            false => Vec::new(),
        };
        let seen = noisy_peds
            .iter()
            .zip(&self.measured)
            .zip(&truth)
            .filter(|((_, _), t)| !occluding || !tracker::occluded(t.1, bodies.iter().copied()))
            .map(|(pair, _)| pair)
            .filter(|(q, _)| params.sees_pedestrian(**q) || (all_around && q.d <= params.ped_range))
            .map(|(_, m)| (m.id, m.position, false))
            .chain(
                self.measured
                    .iter()
                    .filter(|m| m.is_companion)
                    .map(|m| (m.id, m.position, true)),
            );
        self.tracker.update(params.dt, seen);
        self.tracked.clear();
        self.tracked.extend(self.tracker.people());

        self.sim.laser.scan(&self.sim.scene.map, pose, &mut self.ranges);
        let true_obs = ObstacleFeatures::from_points(&params, self.sim.laser.points(&self.ranges));
        // Eqs. 16-17: the noise is added to the min and max (features with no point keep their defined value).
        let empty = ObstacleFeatures::empty(&params);
        let mut noisy_obs = true_obs;
        let noise: [f32; 5] = core::array::from_fn(|_| StandardNormal.sample(&mut self.noise));
        let perturb = |d: f32, none: f32, z: f32| {
            if d == none {
                d
            } else {
                (d + params.noise_fraction * d * z).max(0.0)
            }
        };
        noisy_obs.front = perturb(true_obs.front, empty.front, noise[0]);
        noisy_obs.left_near.d = perturb(true_obs.left_near.d, empty.left_near.d, noise[1]);
        noisy_obs.right_near.d = perturb(true_obs.right_near.d, empty.right_near.d, noise[2]);
        noisy_obs.left_far.d = perturb(true_obs.left_far.d, empty.left_far.d, noise[3]);
        noisy_obs.right_far.d = perturb(true_obs.right_far.d, empty.right_far.d, noise[4]);

        let obs = Observation::from_parts(
            goal,
            self.action,
            &nearest_pedestrians(&params, noisy_peds),
            noisy_com,
            &noisy_obs,
        );
        let tracked = self
            .tracked
            .iter()
            .filter(|m| !m.is_companion)
            .map(|m| TrackedPedestrian {
                id: m.id,
                at: pose.polar_of(m.position),
                velocity: pose.to_own_frame(m.velocity),
            });
        let motion = Observation::from_slots(
            goal,
            self.action,
            &self.slots.assign(&params, tracked),
            noisy_com,
            &noisy_obs,
        );
        // The state sees pedestrians in every direction (Eq. 12 without a field of view), nearest first.
        let everyone = truth.iter().map(|&(id, at, v)| TrackedPedestrian {
            id,
            at,
            velocity: pose.to_own_frame(v),
        });
        let nearest = PedestrianSlots::default().assign(&params, everyone);
        let state = Observation::from_slots(goal, self.action, &nearest, true_com, &true_obs);
        Sensed { obs, motion, state }
    }

    /// The distances the terminal conditions judge, on the true state now.
    pub fn true_distances(&self) -> TrueDistances {
        let here = self.pose.position();
        TrueDistances {
            goal: here.distance(self.spec.goal),
            nearest_pedestrian: self
                .pedestrians()
                .map(|(_, p)| here.distance(p))
                .fold(f32::INFINITY, f32::min),
            companion: self.companion_position().map(|p| here.distance(p)),
            nearest_obstacle: self.sim.scene.map.nearest_distance(here),
        }
    }

    /// Executes `action` (clamped to the limits first) for one period. Calling it after the episode ended
    /// returns the final outcome again with zero reward.
    pub fn step(&mut self, action: Action) -> StepResult {
        if let Some(o) = self.outcome {
            return StepResult {
                reward: 0.0,
                outcome: Some(o),
            };
        }
        let params = self.sim.params;
        let action = match self.spec.base.acceleration() {
            None => action.clamped(&params),
            Some(a) => a.limit(self.action, action.clamped(&params), params.dt),
        };
        let pose = kinematics::step(self.pose, action, params.dt);
        self.step_to(pose, action)
    }

    /// One period in which the robot moved to `pose` by itself (an emulated base executing its own commands)
    /// while doing about `action` (for the reward); the rest of the world steps as in [`Episode::step`].
    pub fn step_to(&mut self, pose: Pose, action: Action) -> StepResult {
        if let Some(o) = self.outcome {
            return StepResult {
                reward: 0.0,
                outcome: Some(o),
            };
        }
        let params = self.sim.params;
        let before = self.pose.position();
        self.crowd.advance(
            &self.spec.pedestrians,
            self.step as i64,
            before,
            action.velocity(self.pose.phi),
            params.dt,
        );
        self.pose = pose;
        self.action = action;
        if let Some(c) = self.companion.as_mut() {
            c.advance(params.dt);
        }
        self.step += 1;
        let outcome = termination::check(&params, &self.true_distances(), self.step >= self.spec.max_steps);
        self.outcome = outcome;
        StepResult {
            reward: termination::reward(&params, outcome, action),
            outcome,
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::sim::companion::CompanionPace;
    use crate::sim::crowd::Motion;
    use crate::track::Track;
    use crate::world::grid::OccupancyGrid;
    use crate::world::ObstacleMap;
    use crate::world::{Scene, SceneKind};
    use rpl_core::N_PED;

    #[test]
    fn the_motion_observation_follows_tracked_people_with_their_velocities() {
        // The robot stands at the origin facing +y; two people cross in front of it, 2 m and 3 m ahead, one
        // walking +x at 1.2 m/s and one -x at 0.9 m/s (in the robot's frame: to its right and to its left).
        let scene = Scene {
            name: "open".into(),
            grid: OccupancyGrid::new(Point::new(-10.0, -10.0), Point::new(10.0, 10.0), 0.05),
            map: ObstacleMap::new(Vec::new(), 4.0),
            kind: SceneKind::Corridor,
        };
        let walker = |id, y: f32, vx: f32| Track {
            id,
            start: 0,
            points: (0..60)
                .map(|k| Point::new(-1.8 * vx.signum() + 0.1 * vx * k as f32, y))
                .collect(),
        };
        let spec = EpisodeSpec {
            start: Pose::new(0.0, 0.0, core::f32::consts::FRAC_PI_2),
            goal: Point::new(0.0, 8.0),
            companion: None,
            pace: CompanionPace::CappedAtRobotLimit,
            pedestrians: vec![walker(4, 2.0, 1.2), walker(9, 3.0, -0.9)],
            max_steps: 300,
            person: None,
            crowd: Motion::Replay,
            human: crate::sim::human::HumanModel::FITTED,
            tracker: crate::sim::tracker::TrackerModel::Ideal,
            base: crate::sim::base::BaseModel::Ideal,
        };
        let sim = Simulator::new(&scene, Params::PAPER);
        let mut ep = Episode::new(&sim, spec, 3);
        let mut slot_of_4 = None;
        for k in 0..25 {
            let s = ep.sense();
            // The paper layout has no velocities; the state has the true ones, nearest first.
            assert_eq!(s.obs.pedestrian_velocity(0), Point::default());
            let v = s.state.pedestrian_velocity(0);
            assert!((v.x - 0.0).abs() < 1e-4 && (v.y + 1.2).abs() < 1e-4, "state {v:?}");
            if k < 2 {
                // Not yet confirmed by the tracker (3 measurements).
                assert_eq!(s.motion.pedestrian(0).d, Params::PAPER.ped_range);
            }
            if k >= 10 {
                // Each keeps one slot; the velocity estimate (the filter of noisy ranges: within 0.3 m/s) is the
                // walking velocity in the robot frame
                // frame (x ahead, y left): +x in the world is -y for a robot facing +y.
                let j = (0..N_PED)
                    .find(|&j| (s.motion.pedestrian(j).d - 2.0).abs() < 0.3)
                    .unwrap();
                assert_eq!(*slot_of_4.get_or_insert(j), j, "step {k}");
                let v = s.motion.pedestrian_velocity(j);
                assert!(v.x.abs() < 0.3 && (v.y + 1.2).abs() < 0.3, "step {k}: {v:?}");
                let other = (0..N_PED)
                    .find(|&i| (s.motion.pedestrian(i).d - 3.0).abs() < 0.4)
                    .unwrap();
                assert!((s.motion.pedestrian_velocity(other).y - 0.9).abs() < 0.3);
            }
            ep.step(Action::STOP);
        }
    }
}
