//! The observation o of Eq. 11, built with Eqs. 12-18: 21 values in a fixed order.
//!
//! | index | value | equation |
//! |---|---|---|
//! | 0, 1 | d_g, φ_g (goal, exact) | 5-6 |
//! | 2, 3 | v_T, v_R (the current, clamped action) | 11 |
//! | 4..10 | (d̂_ped, φ̂_ped) of the 3 nearest pedestrians in the field of view, nearest first | 12-14 |
//! | 10, 11 | d̂_com, φ_com (always observed) | 18 |
//! | 12 | d̂^F_obs, the nearest obstacle within ±ε_ρ of straight ahead | 16 |
//! | 13, 14 | d̂^L⁻, φ̂^L⁻: nearest obstacle on the left (φ > ε_ρ) | 17 |
//! | 15, 16 | d̂^R⁻, φ̂^R⁻: nearest on the right (φ < -ε_ρ) | 17 |
//! | 17, 18 | d̂^L⁺, φ̂^L⁺: farthest on the left | 17 |
//! | 19, 20 | d̂^R⁺, φ̂^R⁺: farthest on the right | 17 |
//!
//! Inputs are *measured* polar coordinates: on the robot, the sensors' readings; in the simulator, the true
//! ones with the paper's noise added. For pedestrians and the companion that is σ = 0.01 d on each distance
//! (Eqs. 13, 18); for obstacles, Eqs. 16-17 add the noise d̃_obs to the result of the min and max, so the
//! simulator computes [`ObstacleFeatures::from_points`] on the true scan and then perturbs the five distances
//! (and [`Observation::from_parts`] assembles the result). Angles are expected in (-π, π], as
//! [`crate::geometry::Pose::polar_of`] and a laser's beam angles give them; points with a NaN or negative
//! distance are ignored.
//!
//! When nothing qualifies:
//! - a pedestrian slot is (d⁺_ped, π) (Eqs. 13-14);
//! - d^F_obs is d⁺_obs (free as far as the detector reaches);
//! - a left feature is (d⁺_obs, φ⁺_obs) and a right feature (d⁺_obs, φ⁻_obs): a point at the range limit on the
//!   edge of the field of view, which keeps every value inside the range the detector can report.

use crate::geometry::{wrap_angle, Polar};
use crate::kinematics::Action;
use crate::params::{Params, N_PED};
use core::f32::consts::PI;

/// The observation's length (Eq. 11).
pub const OBS_DIM: usize = 21;

/// Indices of the observation's slots.
pub mod index {
    pub const GOAL_D: usize = 0;
    pub const GOAL_PHI: usize = 1;
    pub const V_T: usize = 2;
    pub const V_R: usize = 3;
    /// Pedestrian j (0-based) is at `PED + 2j` (distance) and `PED + 2j + 1` (angle).
    pub const PED: usize = 4;
    pub const COM_D: usize = 10;
    pub const COM_PHI: usize = 11;
    pub const OBS_FRONT: usize = 12;
    pub const OBS_LEFT_NEAR: usize = 13;
    pub const OBS_RIGHT_NEAR: usize = 15;
    pub const OBS_LEFT_FAR: usize = 17;
    pub const OBS_RIGHT_FAR: usize = 19;
}

/// The nine obstacle features p̂_obs (Eq. 15).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct ObstacleFeatures {
    pub front: f32,
    pub left_near: Polar,
    pub right_near: Polar,
    pub left_far: Polar,
    pub right_far: Polar,
}

impl ObstacleFeatures {
    /// The features when no point qualifies (see the module docs).
    pub fn empty(params: &Params) -> Self {
        let left = Polar::new(params.obs_range, params.obs_fov_max);
        let right = Polar::new(params.obs_range, params.obs_fov_min);
        ObstacleFeatures {
            front: params.obs_range,
            left_near: left,
            right_near: right,
            left_far: left,
            right_far: right,
        }
    }

    /// Eqs. 16-17 over any set of measured obstacle points: those in the field of view [φ⁻_obs, φ⁺_obs] and
    /// within d⁺_obs count. Ties keep the first point given.
    pub fn from_points<I: IntoIterator<Item = Polar>>(params: &Params, points: I) -> Self {
        let mut f = ObstacleFeatures::empty(params);
        let (mut any_left, mut any_right) = (false, false);
        for p in points {
            if !(p.d >= 0.0 && p.d <= params.obs_range && p.phi >= params.obs_fov_min && p.phi <= params.obs_fov_max) {
                continue;
            }
            if p.phi > params.eps_rho {
                if !any_left || p.d < f.left_near.d {
                    f.left_near = p;
                }
                if !any_left || p.d > f.left_far.d {
                    f.left_far = p;
                }
                any_left = true;
            } else if p.phi < -params.eps_rho {
                if !any_right || p.d < f.right_near.d {
                    f.right_near = p;
                }
                if !any_right || p.d > f.right_far.d {
                    f.right_far = p;
                }
                any_right = true;
            }
            // |φ| ≤ ε_ρ: straight ahead (Eq. 16). The sets of Eqs. 16 and 17 do not overlap.
            if p.phi.abs() <= params.eps_rho && p.d < f.front {
                f.front = p.d;
            }
        }
        f
    }

    /// min(d^F, d^L⁻, d^R⁻), the quantity of the obstacle-collision condition (Eq. 22).
    pub fn nearest(&self) -> f32 {
        self.front.min(self.left_near.d).min(self.right_near.d)
    }
}

/// The `N_PED` nearest measured pedestrians inside the field of view [φ⁻_ped, φ⁺_ped] and within d⁺_ped,
/// nearest first (ties keep input order); the remaining slots are (d⁺_ped, π) (Eqs. 12-14).
pub fn nearest_pedestrians<I: IntoIterator<Item = Polar>>(params: &Params, pedestrians: I) -> [Polar; N_PED] {
    let unobserved = Polar::new(params.ped_range, PI);
    let mut slots = [unobserved; N_PED];
    let mut filled = 0usize;
    for p in pedestrians {
        if !params.sees_pedestrian(p) {
            continue;
        }
        let p = Polar::new(p.d, wrap_angle(p.phi));
        // Insertion into the sorted slots: find the first slot farther than p.
        let mut at = filled;
        while at > 0 && slots[at - 1].d > p.d {
            at -= 1;
        }
        if at >= N_PED {
            continue;
        }
        let end = filled.min(N_PED - 1);
        let mut k = end;
        while k > at {
            slots[k] = slots[k - 1];
            k -= 1;
        }
        slots[at] = p;
        filled = (filled + 1).min(N_PED);
    }
    slots
}

/// The observation vector o (Eq. 11).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Observation(pub [f32; OBS_DIM]);

impl Observation {
    /// Builds o from the goal (exact), the current action, the measured pedestrians, the measured companion
    /// and the measured obstacle points.
    pub fn build<P, Z>(
        params: &Params,
        goal: Polar,
        action: Action,
        pedestrians: P,
        companion: Polar,
        obstacles: Z,
    ) -> Self
    where
        P: IntoIterator<Item = Polar>,
        Z: IntoIterator<Item = Polar>,
    {
        Self::from_parts(
            goal,
            action,
            &nearest_pedestrians(params, pedestrians),
            companion,
            &ObstacleFeatures::from_points(params, obstacles),
        )
    }

    /// Assembles o from parts computed elsewhere.
    pub fn from_parts(
        goal: Polar,
        action: Action,
        peds: &[Polar; N_PED],
        companion: Polar,
        obs: &ObstacleFeatures,
    ) -> Self {
        use index::*;
        let mut o = [0.0f32; OBS_DIM];
        o[GOAL_D] = goal.d;
        o[GOAL_PHI] = wrap_angle(goal.phi);
        o[V_T] = action.v_t;
        o[V_R] = action.v_r;
        for (j, p) in peds.iter().enumerate() {
            o[PED + 2 * j] = p.d;
            o[PED + 2 * j + 1] = p.phi;
        }
        o[COM_D] = companion.d;
        o[COM_PHI] = wrap_angle(companion.phi);
        o[OBS_FRONT] = obs.front;
        for (at, p) in [
            (OBS_LEFT_NEAR, obs.left_near),
            (OBS_RIGHT_NEAR, obs.right_near),
            (OBS_LEFT_FAR, obs.left_far),
            (OBS_RIGHT_FAR, obs.right_far),
        ] {
            o[at] = p.d;
            o[at + 1] = p.phi;
        }
        Observation(o)
    }

    fn polar(&self, at: usize) -> Polar {
        Polar::new(self.0[at], self.0[at + 1])
    }

    pub fn goal(&self) -> Polar {
        self.polar(index::GOAL_D)
    }

    pub fn action(&self) -> Action {
        Action::new(self.0[index::V_T], self.0[index::V_R])
    }

    /// Pedestrian slot `j` in 0..N_PED, nearest first.
    pub fn pedestrian(&self, j: usize) -> Polar {
        self.polar(index::PED + 2 * j.min(N_PED - 1))
    }

    pub fn companion(&self) -> Polar {
        self.polar(index::COM_D)
    }

    pub fn obstacles(&self) -> ObstacleFeatures {
        use index::*;
        ObstacleFeatures {
            front: self.0[OBS_FRONT],
            left_near: self.polar(OBS_LEFT_NEAR),
            right_near: self.polar(OBS_RIGHT_NEAR),
            left_far: self.polar(OBS_LEFT_FAR),
            right_far: self.polar(OBS_RIGHT_FAR),
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn empty_features_are_the_documented_ones() {
        let params = Params::PAPER;
        let f = ObstacleFeatures::from_points(&params, core::iter::empty());
        assert_eq!(f.front, 4.0);
        assert_eq!(f.left_near, Polar::new(4.0, 2.0 * PI / 3.0));
        assert_eq!(f.left_far, Polar::new(4.0, 2.0 * PI / 3.0));
        assert_eq!(f.right_near, Polar::new(4.0, -2.0 * PI / 3.0));
        assert_eq!(f.right_far, Polar::new(4.0, -2.0 * PI / 3.0));
        // Points outside the range or the field of view, or not finite, do not qualify either.
        let out = [
            Polar::new(4.5, 0.0),
            Polar::new(1.0, 2.5),
            Polar::new(1.0, -2.5),
            Polar::new(f32::NAN, 0.3),
        ];
        assert_eq!(ObstacleFeatures::from_points(&params, out), f);
        let peds = nearest_pedestrians(&params, out);
        assert_eq!(peds, [Polar::new(4.0, PI); 3]);
    }

    #[test]
    fn features_of_a_corridor() {
        // Walls at y = ±0.78 (a 1.56 m corridor), the robot on the axis facing along it, a wall ahead at 3 m.
        let params = Params::PAPER;
        let mut pts = [Polar::default(); 683];
        for (i, p) in pts.iter_mut().enumerate() {
            let a = -2.0943951 + (i as f32) * 0.0061359233;
            let (s, c) = (libm::sinf(a), libm::cosf(a));
            let to_side = if s.abs() > 1e-6 { 0.78 / s.abs() } else { f32::INFINITY };
            let to_front = if c > 1e-6 { 3.0 / c } else { f32::INFINITY };
            *p = Polar::new(to_side.min(to_front).min(5.6), a);
        }
        let f = ObstacleFeatures::from_points(&params, pts);
        assert!((f.front - 3.0).abs() < 1e-3, "{f:?}");
        assert!((f.left_near.d - 0.78).abs() < 1e-3 && (f.left_near.phi - PI / 2.0).abs() < 0.01);
        assert!((f.right_near.d - 0.78).abs() < 1e-3 && (f.right_near.phi + PI / 2.0).abs() < 0.01);
        assert!(f.left_far.d <= 4.0 && f.left_far.d > 3.0 && f.left_far.phi > 0.0);
        assert!((f.nearest() - 0.78).abs() < 1e-3);
    }

    #[test]
    fn the_three_nearest_in_order() {
        let params = Params::PAPER;
        let peds = [
            Polar::new(3.0, 0.1),
            Polar::new(1.0, -0.5),
            Polar::new(0.5, 2.5), // behind: outside the field of view
            Polar::new(2.0, 1.0),
            Polar::new(1.5, -1.0),
        ];
        let s = nearest_pedestrians(&params, peds);
        assert_eq!(s, [Polar::new(1.0, -0.5), Polar::new(1.5, -1.0), Polar::new(2.0, 1.0)]);
        let o = Observation::build(
            &params,
            Polar::new(5.0, 0.2),
            Action::new(0.3, -0.1),
            peds,
            Polar::new(0.8, 0.2),
            [],
        );
        assert_eq!(o.pedestrian(0), Polar::new(1.0, -0.5));
        assert_eq!(o.pedestrian(2), Polar::new(2.0, 1.0));
        assert_eq!(o.goal(), Polar::new(5.0, 0.2));
        assert_eq!(o.action(), Action::new(0.3, -0.1));
        assert_eq!(o.companion(), Polar::new(0.8, 0.2));
        assert_eq!(o.obstacles(), ObstacleFeatures::empty(&params));
        assert_eq!(o.0[index::PED + 1], -0.5);
    }
}
