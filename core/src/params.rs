//! Every constant of the paper (Sec. III and V) in one value.
//!
//! A policy file records the `Params` it was trained with (see [`crate::rplw`]), so a policy is never run
//! with other parameters than it saw in training. Defaults are the paper's values; where the paper leaves a
//! constant open, the default is chosen for the Hokuyo URG-04LX the paper's robot carries (range 0.02-5.6 m,
//! 4 m guaranteed, 0.3516 degrees per step over 240 degrees) and the choice is explained on the field.

use crate::geometry::{wrap_angle, Polar};
use core::f32::consts::PI;
use serde::{Deserialize, Serialize};

/// The number of pedestrians in the observation (paper: n_ped = 3). Fixed, because the observation's size is.
pub const N_PED: usize = 3;

/// The paper's constants. All lengths in metres, angles in radians, times in seconds.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub struct Params {
    /// Control period Δt (Sec. V: 0.1 s, the robot's 10 Hz loop).
    pub dt: f32,
    /// Upper limit of the translational velocity, v̄_T (Sec. V: 0.7 m/s); the lower limit is 0.
    pub v_t_max: f32,
    /// Limit of the rotational velocity's magnitude, v̄_R (Sec. V: π/3 rad/s).
    pub v_r_max: f32,

    /// Pedestrian detector's field of view, φ⁻_ped (Sec. V: -2π/3).
    pub ped_fov_min: f32,
    /// Pedestrian detector's field of view, φ⁺_ped (Sec. V: 2π/3).
    pub ped_fov_max: f32,
    /// Pedestrian detection range d⁺_ped, also the distance of an unobserved slot (Eqs. 13-14). Open in the
    /// paper. Default 4.0 m: the URG-04LX's guaranteed range; beyond it a leg is a handful of returns at
    /// 0.35 degrees spacing (a 0.1 m leg at 4 m spans 4 beams) and leg detectors lose it.
    pub ped_range: f32,

    /// Obstacle detector's field of view, φ⁻_obs (Sec. V: -2π/3, the laser's 240 degrees).
    pub obs_fov_min: f32,
    /// Obstacle detector's field of view, φ⁺_obs (Sec. V: 2π/3).
    pub obs_fov_max: f32,
    /// Obstacle range d⁺_obs = d̄_obs (Assumption 1, Eq. 8). Open in the paper. Default 4.0 m: the
    /// URG-04LX's guaranteed range (it reports up to 5.6 m, with a reflectivity-dependent reach past 4 m).
    pub obs_range: f32,
    /// Half-width ε_ρ of the "straight ahead" sector of d^F_obs (Eq. 9), which also separates left from
    /// right (Eqs. 10). Open in the paper ("a small constant"). Default 2.5 degrees: 15 beams of the
    /// URG-04LX, and at the 4 m range limit the sector is ±0.175 m wide, the Kobuki's half-width (0.177 m),
    /// so d^F_obs sees what the robot would drive into.
    pub eps_rho: f32,

    /// Goal reached when d_g ≤ this (Eq. 19: 0.8 m).
    pub goal_radius: f32,
    /// Pedestrian hit when the nearest pedestrian is at most this far (Eq. 20: 0.4 m).
    pub ped_collision: f32,
    /// Companion hit when d_com ≤ this (Eq. 21: 0.4 m).
    pub com_collision: f32,
    /// Obstacle hit when min(d^F, d^L⁻, d^R⁻) ≤ this (Eq. 22: 0.2 m).
    pub obs_collision: f32,
    /// Companion lost when d_com ≥ this (Eq. 23: 2 m).
    pub stray_distance: f32,

    /// Reward for reaching the goal (Eq. 24: +10000).
    pub reward_goal: f32,
    /// Reward for a collision or a lost companion (Eq. 24: -10000).
    pub reward_failure: f32,
    /// Weight of the turning penalty -k|v_R| on every other step (Eq. 24: k = 10).
    pub rotation_penalty: f32,

    /// Distance of the synthesized companion in non-SCN mode (Sec. IV: 0.8 m, at angle φ_g).
    pub synthetic_companion_distance: f32,
    /// Standard deviation of the range noise as a fraction of the true range (Eqs. 25-27: σ = 0.01 d).
    pub noise_fraction: f32,
}

impl Params {
    /// The paper's values, with the open ones chosen as documented on each field.
    pub const PAPER: Params = Params {
        dt: 0.1,
        v_t_max: 0.7,
        v_r_max: PI / 3.0,
        ped_fov_min: -2.0 * PI / 3.0,
        ped_fov_max: 2.0 * PI / 3.0,
        ped_range: 4.0,
        obs_fov_min: -2.0 * PI / 3.0,
        obs_fov_max: 2.0 * PI / 3.0,
        obs_range: 4.0,
        eps_rho: 2.5 * PI / 180.0,
        goal_radius: 0.8,
        ped_collision: 0.4,
        com_collision: 0.4,
        obs_collision: 0.2,
        stray_distance: 2.0,
        reward_goal: 10_000.0,
        reward_failure: -10_000.0,
        rotation_penalty: 10.0,
        synthetic_companion_distance: 0.8,
        noise_fraction: 0.01,
    };
}

impl Params {
    /// Whether the pedestrian detector sees a person at `q` (robot frame): within d⁺_ped and inside its field
    /// of view [φ⁻_ped, φ⁺_ped] (Eq. 12), the angle wrapped first.
    pub fn sees_pedestrian(&self, q: Polar) -> bool {
        let phi = wrap_angle(q.phi);
        q.d >= 0.0 && q.d <= self.ped_range && phi >= self.ped_fov_min && phi <= self.ped_fov_max
    }
}

impl Default for Params {
    fn default() -> Self {
        Params::PAPER
    }
}
