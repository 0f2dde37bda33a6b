//! The unicycle (synchro-drive) motion model, Eqs. 1-4, and the velocity limits.

use crate::geometry::{wrap_angle, Point, Pose};
use crate::params::Params;

/// The action a = [v_T, v_R]: translational (m/s) and rotational (rad/s, positive turns left) velocity.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct Action {
    pub v_t: f32,
    pub v_r: f32,
}

impl Action {
    pub const STOP: Action = Action { v_t: 0.0, v_r: 0.0 };

    pub const fn new(v_t: f32, v_r: f32) -> Self {
        Action { v_t, v_r }
    }

    /// The world-frame velocity (m/s) of driving at v_T along `heading` (rad): the robot's velocity as the
    /// planners and the reacting people see it.
    pub fn velocity(self, heading: f32) -> Point {
        Point::new(self.v_t * libm::cosf(heading), self.v_t * libm::sinf(heading))
    }

    /// Clamps to 0 ≤ v_T ≤ v̄_T and |v_R| ≤ v̄_R (Sec. III). A NaN component becomes 0, so a broken network
    /// output can never reach the motors as anything but "stop" on that axis.
    pub fn clamped(self, params: &Params) -> Action {
        let fix = |v: f32, lo: f32, hi: f32| if v.is_nan() { 0.0 } else { v.clamp(lo, hi) };
        Action {
            v_t: fix(self.v_t, 0.0, params.v_t_max),
            v_r: fix(self.v_r, -params.v_r_max, params.v_r_max),
        }
    }
}

/// A base's acceleration limits: (growing, shrinking) translational speed (m/s²) and rotational speed (rad/s²),
/// "growing" meaning a change that increases the value (as kobuki_core's AccelerationLimiter reads them).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Acceleration {
    pub v_t: (f32, f32),
    pub v_r: (f32, f32),
}

/// The Kobuki's: kobuki_core's AccelerationLimiter defaults (`../shared/protocols/kobuki.md` §5), which the
/// runtime obeys and the simulator can model (`rpl-train --base kobuki`).
pub const KOBUKI_ACCELERATION: Acceleration = Acceleration {
    v_t: (0.5, 0.6),
    v_r: (3.5, 4.2),
};

impl Acceleration {
    /// The velocities `dt` seconds after `from`, moving towards `to` within the limits.
    pub fn limit(self, from: Action, to: Action, dt: f32) -> Action {
        let step = |a: f32, b: f32, (up, down): (f32, f32)| {
            let d = b - a;
            if d >= 0.0 {
                a + d.min(up * dt)
            } else {
                a + d.max(-down * dt)
            }
        };
        Action::new(step(from.v_t, to.v_t, self.v_t), step(from.v_r, to.v_r, self.v_r))
    }
}

/// sin(u)/u, accurate near 0 (where the quotient loses all digits).
fn sinc(u: f32) -> f32 {
    if u.abs() < 1e-3 {
        // Taylor: the next term, u^4/120, is below 1e-14.
        1.0 - u * u / 6.0
    } else {
        libm::sinf(u) / u
    }
}

/// One control period of constant velocities: the exact arc of Eqs. 1-2 (v_R ≠ 0) and the straight line
/// of Eqs. 3-4 (v_R = 0; the paper prints them without Δt, which is a typo: Δx = v_T Δt cos φ).
///
/// Both cases are one formula: with θ = v_R Δt, the identity sin(φ+θ) - sin φ = 2 cos(φ+θ/2) sin(θ/2) turns
/// Eq. 1 into Δx = v_T Δt · sinc(θ/2) · cos(φ + θ/2) (and Eq. 2 likewise with sin), which tends to Eq. 3
/// as v_R → 0 without dividing by v_R. The action is used as given; clamp it first.
pub fn step(pose: Pose, action: Action, dt: f32) -> Pose {
    let theta = action.v_r * dt;
    let half = 0.5 * theta;
    let chord = action.v_t * dt * sinc(half);
    let mid = pose.phi + half;
    Pose {
        x: pose.x + chord * libm::cosf(mid),
        y: pose.y + chord * libm::sinf(mid),
        phi: wrap_angle(pose.phi + theta),
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use core::f32::consts::PI;

    #[test]
    fn straight_motion() {
        let p = step(Pose::new(1.0, 2.0, 0.0), Action::new(0.5, 0.0), 0.1);
        assert_eq!(p, Pose::new(1.05, 2.0, 0.0));
        let p = step(Pose::new(0.0, 0.0, PI / 2.0), Action::new(0.7, 0.0), 0.1);
        assert!(p.x.abs() < 1e-7 && (p.y - 0.07).abs() < 1e-7);
    }

    #[test]
    fn matches_the_arc_formula_of_eqs_1_2() {
        let (v, w, dt) = (0.6f64, 0.9f64, 0.1f64);
        let phi = 0.3f64;
        let dx = -v * (phi.sin() - (phi + w * dt).sin()) / w;
        let dy = v * (phi.cos() - (phi + w * dt).cos()) / w;
        let p = step(
            Pose::new(0.0, 0.0, phi as f32),
            Action::new(v as f32, w as f32),
            dt as f32,
        );
        assert!((p.x as f64 - dx).abs() < 1e-7 && (p.y as f64 - dy).abs() < 1e-7);
        assert!((p.phi as f64 - (phi + w * dt)).abs() < 1e-7);
    }

    #[test]
    fn a_full_circle_returns_to_its_start() {
        // v_R = π/3 turns 2π in 6 s = 60 steps; radius v_T / v_R.
        let mut p = Pose::new(3.0, -1.0, 0.2);
        let a = Action::new(0.7, PI / 3.0);
        let mut max_dist = 0.0f32;
        for _ in 0..60 {
            p = step(p, a, 0.1);
            max_dist = max_dist.max(libm::hypotf(p.x - 3.0, p.y + 1.0));
        }
        assert!(libm::hypotf(p.x - 3.0, p.y + 1.0) < 1e-5, "{p:?}");
        assert!((wrap_angle(p.phi - 0.2)).abs() < 1e-5);
        // The diameter of the circle is 2 v_T / v_R.
        assert!((max_dist - 2.0 * 0.7 / (PI / 3.0)).abs() < 1e-3, "{max_dist}");
    }

    #[test]
    fn continuous_across_zero_rotation() {
        let start = Pose::new(0.0, 0.0, 1.0);
        let zero = step(start, Action::new(0.7, 0.0), 0.1);
        for w in [1e-7f32, -1e-7, 1e-5, -1e-5, 1e-3, -1e-3, 2.1e-2] {
            let p = step(start, Action::new(0.7, w), 0.1);
            let gap = libm::hypotf(p.x - zero.x, p.y - zero.y);
            // The lateral offset of an arc of length s and curvature w/v is s²w/(2v).
            let expected = 0.07f32 * 0.07 * w.abs() / (2.0 * 0.7) + 1e-7;
            assert!(gap <= expected * 1.01 + 1e-7, "w = {w}: gap {gap}, expected {expected}");
        }
    }

    #[test]
    fn clamping_to_the_limits() {
        let params = Params::PAPER;
        assert_eq!(Action::new(1.0, 2.0).clamped(&params), Action::new(0.7, PI / 3.0));
        assert_eq!(Action::new(-0.2, -2.0).clamped(&params), Action::new(0.0, -PI / 3.0));
        assert_eq!(Action::new(0.3, 0.1).clamped(&params), Action::new(0.3, 0.1));
        assert_eq!(Action::new(f32::NAN, f32::NAN).clamped(&params), Action::STOP);
        assert_eq!(
            Action::new(f32::INFINITY, f32::NEG_INFINITY).clamped(&params),
            Action::new(0.7, -PI / 3.0)
        );
    }
}
