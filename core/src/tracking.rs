//! The constant-velocity Kalman filter of a tracked person: the robot's leg tracker (rpl-runtime's
//! `perception::Tracker`) and the simulator's model of that tracker (rpl-train's `sim::tracker`) both filter
//! measured positions through it, so a planner given "what the robot's tracker sees" gets the same velocity
//! estimates in simulation as on the robot.
//!
//! Each axis is filtered independently: state (position, velocity), white-acceleration process noise of
//! spectral density [`Q`] and measurement noise [`R`] (the DWM1001's and the leg detector's few centimetres).

use crate::Point;

/// Process noise: acceleration spectral density (m²/s³).
pub const Q: f32 = 2.0;
/// Measurement noise variance (m²): σ = 5 cm.
pub const R: f32 = 0.05 * 0.05;

/// One axis: state (position, velocity), covariance P.
#[derive(Clone, Copy, Debug, PartialEq)]
struct Axis {
    p: f32,
    v: f32,
    cov: [[f32; 2]; 2],
}

impl Axis {
    fn new(p: f32) -> Self {
        Axis {
            p,
            v: 0.0,
            cov: [[R, 0.0], [0.0, 1.0]],
        }
    }

    fn predict(&mut self, dt: f32) {
        self.p += self.v * dt;
        let c = self.cov;
        let (dt2, dt3) = (dt * dt, dt * dt * dt);
        self.cov = [
            [
                c[0][0] + dt * (c[0][1] + c[1][0]) + dt2 * c[1][1] + Q * dt3 / 3.0,
                c[0][1] + dt * c[1][1] + Q * dt2 / 2.0,
            ],
            [c[1][0] + dt * c[1][1] + Q * dt2 / 2.0, c[1][1] + Q * dt],
        ];
    }

    fn update(&mut self, z: f32) {
        let s = self.cov[0][0] + R;
        let (k0, k1) = (self.cov[0][0] / s, self.cov[1][0] / s);
        let y = z - self.p;
        self.p += k0 * y;
        self.v += k1 * y;
        let c = self.cov;
        self.cov = [
            [(1.0 - k0) * c[0][0], (1.0 - k0) * c[0][1]],
            [c[1][0] - k1 * c[0][0], c[1][1] - k1 * c[0][1]],
        ];
    }
}

/// A person as a tracker reports them: position and filtered velocity (world frame; m, m/s). What the policy's
/// filters ([`crate::shield`], [`crate::search::RobotWorld`]) are told of the people and the companion.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Tracked {
    pub position: Point,
    pub velocity: Point,
}

/// A person's position and velocity in the plane, filtered at constant velocity.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct ConstantVelocity {
    x: Axis,
    y: Axis,
}

impl ConstantVelocity {
    /// A new filter at a first measured position, at rest (velocity variance 1 m²/s²).
    pub fn new(at: Point) -> Self {
        ConstantVelocity {
            x: Axis::new(at.x),
            y: Axis::new(at.y),
        }
    }

    /// Moves the estimate `dt` seconds ahead.
    pub fn predict(&mut self, dt: f32) {
        self.x.predict(dt);
        self.y.predict(dt);
    }

    /// Corrects the estimate with a measured position.
    pub fn update(&mut self, z: Point) {
        self.x.update(z.x);
        self.y.update(z.y);
    }

    pub fn position(&self) -> Point {
        Point::new(self.x.p, self.y.p)
    }

    pub fn velocity(&self) -> Point {
        Point::new(self.x.v, self.y.v)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_walker_at_constant_velocity_is_followed() {
        let mut f = ConstantVelocity::new(Point::new(1.0, 2.0));
        for k in 1..30 {
            f.predict(0.1);
            f.update(Point::new(1.0 + 0.12 * k as f32, 2.0 - 0.05 * k as f32));
        }
        let v = f.velocity();
        assert!((v.x - 1.2).abs() < 0.02 && (v.y + 0.5).abs() < 0.02, "{v:?}");
        let p = f.position();
        assert!((p.x - (1.0 + 0.12 * 29.0)).abs() < 0.01, "{p:?}");
    }
}
