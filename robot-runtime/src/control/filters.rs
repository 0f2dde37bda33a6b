//! The safety filters between the policy's command and the motors ([`super::Filter`]), and what they are told of
//! the people: the tracker's, or on emulated devices (research) the emulated world's truth.

use super::people::People;
use rpl_core::observation::ObstacleFeatures;
use rpl_core::search;
use rpl_core::shield::{self, Shield};
use rpl_core::tracking::Tracked;
use rpl_core::{Action, Params, Point, Pose};

/// What an emulated world tells the safety filters of the people ([`super::Controller::filters_see`]; research,
/// with the `emulators` feature only).
#[cfg(feature = "emulators")]
#[derive(Clone, Debug, PartialEq)]
pub enum Truth {
    /// These people and companion instead of the tracker's and the UWB's.
    People(Vec<Tracked>, Option<Tracked>),
    /// As `People`, and the policy's observation takes these people too (in place of the tracker's).
    Everything(Vec<Tracked>, Option<Tracked>),
    /// The tracker's people and companion, each with the velocity of the nearest of these within
    /// [`Truth::MATCH`] (a ghost keeps its own).
    Velocities(Vec<Tracked>),
}

#[cfg(feature = "emulators")]
impl Truth {
    /// How near (m) a true person must be to a track to lend it their velocity.
    pub const MATCH: f32 = 0.5;
}

/// What the filters decide from at a tick, in the odometry frame.
pub(super) struct Situation<'a> {
    pub(super) params: &'a Params,
    /// The command of the tick before (the robot moves at it).
    pub(super) last: Action,
    pub(super) people: &'a People,
    pub(super) odom: Pose,
    /// The companion's UWB position.
    pub(super) companion: Option<Point>,
    pub(super) obstacles: &'a ObstacleFeatures,
}

pub(super) struct Filters {
    /// The ORCA filter (used with [`super::Filter::Orca`] and [`super::Filter::OrcaSearch`]).
    shield: Shield,
    /// Research on emulated devices only ([`super::Controller::filters_see`]).
    #[cfg(feature = "emulators")]
    pub(super) truth: Option<Truth>,
}

impl Filters {
    pub(super) fn new(params: &Params) -> Self {
        Filters {
            shield: Shield::new(params),
            #[cfg(feature = "emulators")]
            truth: None,
        }
    }

    /// `wanted` behind the shield, everything in the odometry frame: the tracked pedestrians with their filtered
    /// velocities, the companion ([`Filters::people_and_companion`]), the laser's obstacle features, the robot
    /// moving at its last command.
    pub(super) fn shielded(&self, at: &Situation<'_>, wanted: Action) -> Action {
        let (people, companion) = self.people_and_companion(at.people, at.companion);
        let around = shield::Surroundings {
            pose: at.odom,
            velocity: at.last.velocity(at.odom.phi),
            people: &people,
            companion,
            obstacles: at.obstacles,
        };
        self.shield.filter(at.params, wanted, &around)
    }

    /// `wanted` behind the search filter towards `goal`, in the odometry frame as [`Filters::shielded`].
    pub(super) fn searched(&self, at: &Situation<'_>, goal: Point, wanted: Action) -> Action {
        let (people, companion) = self.people_and_companion(at.people, at.companion);
        // The rollouts move within the Kobuki's acceleration limits from the velocity last commanded: without
        // them the search counted on stopping or swerving at once (`docs/ablations.md`, "The robot's perception
        // on the emulated devices").
        let world = search::RobotWorld::new(at.params, at.odom, goal, &people, companion, at.obstacles, 0.0)
            .with_companion_margin(search::COMPANION_MARGIN)
            .with_acceleration(crate::kobuki::ACCELERATION);
        search::plan(&world, search::Node::moving(at.odom, at.last, ()), Some(wanted))
    }

    /// The people and the companion the filters are told of: the tracker's ([`People::and_companion`]; UWB names
    /// the companion, the laser places it: the DWM1001's fixes scatter by 0.1-0.2 m between periods where the leg
    /// tracker's filtered position is within a few cm, and behind its companion the search filter took the UWB
    /// scatter for room and ran into them, `docs/ablations.md`, "The robot's perception on the emulated
    /// devices"), or the truth of an emulated world.
    fn people_and_companion(&self, tracked: &People, companion: Option<Point>) -> (Vec<Tracked>, Option<Tracked>) {
        #[cfg(feature = "emulators")]
        if let Some(Truth::People(people, companion) | Truth::Everything(people, companion)) = &self.truth {
            return (people.clone(), *companion);
        }
        #[cfg_attr(not(feature = "emulators"), allow(unused_mut))]
        let (mut people, mut companion) = tracked.and_companion(companion);
        #[cfg(feature = "emulators")]
        if let Some(Truth::Velocities(truth)) = &self.truth {
            for t in people.iter_mut().chain(companion.as_mut()) {
                let nearest = truth
                    .iter()
                    .map(|p| (p.position.distance(t.position), p.velocity))
                    .min_by(|a, b| a.0.total_cmp(&b.0));
                if let Some((d, v)) = nearest {
                    if d <= Truth::MATCH {
                        t.velocity = v;
                    }
                }
            }
        }
        (people, companion)
    }

    /// The people an emulated world tells the policy of, in place of the tracker's ([`Truth::Everything`]).
    #[cfg(feature = "emulators")]
    pub(super) fn truth_for_the_policy(&self) -> Option<&[Tracked]> {
        match &self.truth {
            Some(Truth::Everything(people, _)) => Some(people),
            _ => None,
        }
    }

    /// Without the emulators nothing but the robot's own sensors tells the policy of the people.
    #[cfg(not(feature = "emulators"))]
    pub(super) fn truth_for_the_policy(&self) -> Option<&[Tracked]> {
        None
    }
}
