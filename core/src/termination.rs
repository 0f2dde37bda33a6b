//! Termination (Eqs. 19-23) and reward (Eq. 24), judged on the true, noise-free state.
//!
//! Precedence when several conditions hold in the same step (the paper does not say): collisions first,
//! in the order pedestrian, companion, obstacle; then the goal; then a lost companion; then the episode cap.
//! A robot that touches someone as it arrives has collided, not arrived: counting it as a success would
//! overstate the success rate, and the reward is -10000 either way for every collision. The time-out is not
//! a condition of the paper: it truncates an episode (the trainer bootstraps its value) and carries the
//! ordinary step reward.

use crate::kinematics::Action;
use crate::params::Params;

/// How an episode ended.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash, PartialOrd, Ord)]
pub enum Outcome {
    /// Eq. 20: the nearest pedestrian is within 0.4 m (HP).
    HitPedestrian,
    /// Eq. 21: the companion is within 0.4 m (HC).
    HitCompanion,
    /// Eq. 22: an obstacle is within 0.2 m (HO).
    HitObstacle,
    /// Eq. 19: the goal is within 0.8 m (RG).
    ReachedGoal,
    /// Eq. 23: the companion is 2 m away or more (LC).
    LostCompanion,
    /// The simulator's episode cap (not in the paper).
    TimeOut,
}

impl Outcome {
    pub const ALL: [Outcome; 6] = [
        Outcome::ReachedGoal,
        Outcome::LostCompanion,
        Outcome::HitCompanion,
        Outcome::HitPedestrian,
        Outcome::HitObstacle,
        Outcome::TimeOut,
    ];

    /// The paper's abbreviation (Tables II-III), and TO for the time-out.
    pub fn code(self) -> &'static str {
        match self {
            Outcome::ReachedGoal => "RG",
            Outcome::LostCompanion => "LC",
            Outcome::HitCompanion => "HC",
            Outcome::HitPedestrian => "HP",
            Outcome::HitObstacle => "HO",
            Outcome::TimeOut => "TO",
        }
    }

    /// True for the conditions of the paper (the MDP ends); false for the time-out (a truncation).
    pub fn is_terminal(self) -> bool {
        self != Outcome::TimeOut
    }
}

/// The distances of the true state that the conditions look at.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct TrueDistances {
    /// d_g.
    pub goal: f32,
    /// min_j d^j_ped over every pedestrian (no field of view: it is the state); +inf when there is none.
    pub nearest_pedestrian: f32,
    /// d_com of a real companion; `None` for the synthesized one, which never triggers Eqs. 21 and 23.
    pub companion: Option<f32>,
    /// min(d^F, d^L⁻, d^R⁻) of the state, which covers every direction: the distance to the nearest obstacle
    /// point within d̄_obs; +inf when there is none.
    pub nearest_obstacle: f32,
}

/// The condition that ends the episode now, if any, with the precedence of the module docs.
/// `timed_out` says the episode cap has been reached.
pub fn check(params: &Params, s: &TrueDistances, timed_out: bool) -> Option<Outcome> {
    if s.nearest_pedestrian <= params.ped_collision {
        Some(Outcome::HitPedestrian)
    } else if s.companion.is_some_and(|d| d <= params.com_collision) {
        Some(Outcome::HitCompanion)
    } else if s.nearest_obstacle <= params.obs_collision {
        Some(Outcome::HitObstacle)
    } else if s.goal <= params.goal_radius {
        Some(Outcome::ReachedGoal)
    } else if s.companion.is_some_and(|d| d >= params.stray_distance) {
        Some(Outcome::LostCompanion)
    } else if timed_out {
        Some(Outcome::TimeOut)
    } else {
        None
    }
}

/// The reward of Eq. 24 for a step that took `action` and ended in `outcome` (None: the episode goes on).
pub fn reward(params: &Params, outcome: Option<Outcome>, action: Action) -> f32 {
    match outcome {
        Some(Outcome::ReachedGoal) => params.reward_goal,
        Some(o) if o.is_terminal() => params.reward_failure,
        _ => -params.rotation_penalty * action.v_r.abs(),
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    const FREE: TrueDistances = TrueDistances {
        goal: 5.0,
        nearest_pedestrian: f32::INFINITY,
        companion: Some(1.0),
        nearest_obstacle: 3.0,
    };

    #[test]
    fn each_condition_at_its_threshold() {
        let p = Params::PAPER;
        assert_eq!(check(&p, &FREE, false), None);
        assert_eq!(
            check(&p, &TrueDistances { goal: 0.8, ..FREE }, false),
            Some(Outcome::ReachedGoal)
        );
        assert_eq!(check(&p, &TrueDistances { goal: 0.81, ..FREE }, false), None);
        assert_eq!(
            check(
                &p,
                &TrueDistances {
                    nearest_pedestrian: 0.4,
                    ..FREE
                },
                false
            ),
            Some(Outcome::HitPedestrian)
        );
        assert_eq!(
            check(
                &p,
                &TrueDistances {
                    companion: Some(0.4),
                    ..FREE
                },
                false
            ),
            Some(Outcome::HitCompanion)
        );
        assert_eq!(
            check(
                &p,
                &TrueDistances {
                    companion: Some(2.0),
                    ..FREE
                },
                false
            ),
            Some(Outcome::LostCompanion)
        );
        assert_eq!(
            check(
                &p,
                &TrueDistances {
                    companion: Some(1.99),
                    ..FREE
                },
                false
            ),
            None
        );
        assert_eq!(
            check(
                &p,
                &TrueDistances {
                    nearest_obstacle: 0.2,
                    ..FREE
                },
                false
            ),
            Some(Outcome::HitObstacle)
        );
        assert_eq!(check(&p, &FREE, true), Some(Outcome::TimeOut));
        // The synthesized companion never collides nor strays.
        assert_eq!(
            check(
                &p,
                &TrueDistances {
                    companion: None,
                    ..FREE
                },
                false
            ),
            None
        );
    }

    #[test]
    fn precedence() {
        let p = Params::PAPER;
        let all = TrueDistances {
            goal: 0.1,
            nearest_pedestrian: 0.1,
            companion: Some(0.1),
            nearest_obstacle: 0.1,
        };
        assert_eq!(check(&p, &all, true), Some(Outcome::HitPedestrian));
        let s = TrueDistances {
            nearest_pedestrian: 1.0,
            ..all
        };
        assert_eq!(check(&p, &s, true), Some(Outcome::HitCompanion));
        let s = TrueDistances {
            companion: Some(1.0),
            ..s
        };
        assert_eq!(check(&p, &s, true), Some(Outcome::HitObstacle));
        let s = TrueDistances {
            nearest_obstacle: 1.0,
            ..s
        };
        assert_eq!(check(&p, &s, true), Some(Outcome::ReachedGoal));
        let s = TrueDistances {
            goal: 0.1,
            companion: Some(3.0),
            ..s
        };
        assert_eq!(check(&p, &s, true), Some(Outcome::ReachedGoal));
        let s = TrueDistances { goal: 3.0, ..s };
        assert_eq!(check(&p, &s, true), Some(Outcome::LostCompanion));
    }

    #[test]
    fn rewards_of_eq_24() {
        let p = Params::PAPER;
        let a = Action::new(0.5, -0.3);
        assert_eq!(reward(&p, Some(Outcome::ReachedGoal), a), 10_000.0);
        for o in [
            Outcome::HitPedestrian,
            Outcome::HitCompanion,
            Outcome::HitObstacle,
            Outcome::LostCompanion,
        ] {
            assert_eq!(reward(&p, Some(o), a), -10_000.0);
        }
        assert_eq!(reward(&p, None, a), -3.0);
        assert_eq!(reward(&p, Some(Outcome::TimeOut), a), -3.0);
    }
}
