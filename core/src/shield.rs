//! The safety filter around the learned policy (a departure from the paper; docs/results.md, "The shipped policy"):
//! the policy's command, as a velocity, is ORCA's preferred velocity ([`crate::orca`]); where no tracked person,
//! no obstacle point of the policy's own observation and, in SCN, no tether to the companion forbids it within
//! ORCA's horizons, the command goes to the motors unchanged, otherwise ORCA's nearest allowed velocity does, as
//! unicycle commands. The policy keeps its memory and its choice of path (on replayed ETH crowds: slow, out of
//! people's way); ORCA adds what the policy does not learn from the paper's observation, stepping aside for
//! the people its tracker sees coming (`docs/ablations.md`, "A safety filter around the policy", 2026-12-16).
//!
//! Everything it reads the robot has: the people of its laser tracker with their filtered velocities, the
//! companion by UWB, the obstacle features of its laser (Eq. 15), its pose and last command. rpl-train's
//! `planner::ShieldedPolicy` and rpl-robot's controller call the same [`Shield::filter`].

use crate::orca::{self, baseline, Neighbour, Orca, Tether, MAX_NEIGHBOURS};
use crate::tracking::Tracked;
use crate::{Action, ObstacleFeatures, Params, Point, Polar, Pose};

/// The shield's ORCA: by default the baseline's settings ([`orca::baseline`], swept on the training scenes).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Shield {
    pub orca: Orca,
    /// Every person's radius (m).
    pub person_radius: f32,
    /// How much nearer (m) than measured the walls are taken to be: ORCA lets the robot come up to its radius
    /// from a wall, which is where Eq. 22 already counts a hit, and a unicycle that turns to follow ORCA's
    /// velocity, and a base that accelerates within its limits, overshoot that.
    pub wall_margin: f32,
}

/// The tether keeps the companion this much (m) inside the distance at which it is lost (Eq. 23), reached within
/// [`TETHER_HORIZON`] (s). Set from the rule, not tuned: on ETH's first 100 SCN trials reaches of 1.6 and 1.8 m and
/// horizons of 0.5 and 1 s gave RG 48-50, within the noise of each other; without a tether ORCA's detours lost the
/// companion in 21% of ETH's SCN trials.
pub const TETHER_SLACK: f32 = 0.2;
/// [`Shield::wall_margin`]'s default: the robot keeps 0.4 m from walls, twice Eq. 22's hit distance. On the
/// emulated rig in the corridor (solo, seed 7, 100 episodes) 0.2 m turned 34 obstacle hits into 2 and raised RG
/// from 30 to 43; in the simulator (seed 7, 200 trials) RG stayed at 72.5-73.0 for 0, 0.1 and 0.2 m.
pub const WALL_MARGIN: f32 = 0.2;
pub const TETHER_HORIZON: f32 = 1.0;

/// How far (m/s) ORCA's velocity may lie from the policy's before the shield overrides it: ORCA returns the
/// preferred velocity itself when no constraint binds, so this only absorbs rounding.
const TOLERANCE: f32 = 1e-4;

/// What the shield is told of the robot and around it.
#[derive(Clone, Copy, Debug)]
pub struct Surroundings<'a> {
    /// The robot's pose and velocity (world frame).
    pub pose: Pose,
    pub velocity: Point,
    /// The tracked pedestrians (the nearest [`MAX_NEIGHBOURS`] count).
    pub people: &'a [Tracked],
    /// The walking companion in SCN (avoided too, and the tether's anchor); `None` in solo.
    pub companion: Option<Tracked>,
    /// The observation's obstacle features (Eq. 15, robot frame).
    pub obstacles: &'a ObstacleFeatures,
}

impl Shield {
    /// The ORCA baseline's settings ([`orca::baseline`]) and the default wall margin.
    pub fn new(params: &Params) -> Self {
        Shield {
            orca: Orca {
                radius: baseline::RADIUS,
                time_horizon: baseline::TIME_HORIZON,
                time_horizon_obstacles: baseline::TIME_HORIZON_OBSTACLES,
                neighbour_distance: baseline::NEIGHBOUR_DISTANCE,
                margin: baseline::MARGIN,
                ..Orca::new(params.v_t_max, params.dt)
            },
            person_radius: baseline::PERSON_RADIUS,
            wall_margin: WALL_MARGIN,
        }
    }

    /// The command to drive: `wanted` (the policy's, clamped to the limits) unless ORCA forbids it among `around`.
    pub fn filter(&self, params: &Params, wanted: Action, around: &Surroundings<'_>) -> Action {
        let Surroundings {
            pose,
            velocity,
            people,
            companion,
            obstacles,
        } = *around;
        let wanted = wanted.clamped(params);
        // The velocity the command asks for: v_T along the heading it turns to within the step.
        let preferred = wanted.velocity(pose.phi + wanted.v_r * params.dt);
        // The nearest people ORCA could consider, in their given order (so ORCA picks among them as among all),
        // then the companion.
        let (near, n_near) = orca::nearest(
            people.iter().map(|p| p.position),
            pose.position(),
            self.orca.neighbour_distance,
            MAX_NEIGHBOURS,
        );
        let mut chosen = near;
        chosen[..n_near].sort_unstable();
        let mut neighbours = [Neighbour {
            position: Point::default(),
            velocity: Point::default(),
            radius: self.person_radius,
        }; MAX_NEIGHBOURS + 1];
        let mut n = 0;
        for p in chosen[..n_near].iter().map(|&k| &people[k]).chain(companion.iter()) {
            neighbours[n].position = p.position;
            neighbours[n].velocity = p.velocity;
            n += 1;
        }
        let tether = companion.map(|c| Tether {
            companion: c.position,
            companion_velocity: c.velocity,
            reach: params.stray_distance - TETHER_SLACK,
            horizon: TETHER_HORIZON,
        });
        // The walls as the policy sees them: the obstacle points of Eq. 15 (a feature at the laser's range is none).
        let mut walls = [Point::default(); 5];
        let mut n_walls = 0;
        for q in obstacles.points(params) {
            walls[n_walls] = pose.point_at(Polar::new((q.d - self.wall_margin).max(0.0), q.phi));
            n_walls += 1;
        }
        let allowed = self.orca.new_velocity_tethered(
            pose.position(),
            velocity,
            preferred,
            &neighbours[..n],
            &walls[..n_walls],
            tether,
        );
        if orca::norm(orca::sub(allowed, preferred)) <= TOLERANCE {
            wanted
        } else {
            let (v_t, v_r) = orca::to_unicycle(pose, allowed, params.dt, params.v_r_max);
            Action::new(v_t, v_r)
        }
    }
}
