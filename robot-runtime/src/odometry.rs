//! The robot's pose: odometry from the Kobuki's encoders and gyro, and its alignment with the UWB frame.
//!
//! Odometry follows kobuki_core's `DiffDrive::update` (`kobuki.md` §7): wrap-safe 16-bit tick differences,
//! ds = r (Δl + Δr) θ_tick / 2 and dθ = r (Δr - Δl) θ_tick / b, composed as a move of ds along the current
//! heading then a turn of dθ; with a gyro the heading is the gyro's (angle / 100 degrees, minus the first
//! angle seen), as kobuki_node's `use_imu_heading` does.

use rpl_core::{wrap_angle, Point, Pose};

/// Wheel radius (m).
pub const WHEEL_RADIUS: f64 = 0.035;
/// Wheel base (m).
pub const WHEEL_BASE: f64 = 0.23;
/// Radians of wheel per encoder tick.
pub const TICK_TO_RAD: f64 = 0.002_436_916_871_363_93;

/// The 16-bit difference b - a, wrap-safe.
pub fn tick_delta(a: u16, b: u16) -> i16 {
    b.wrapping_sub(a) as i16
}

/// Dead reckoning in the odometry frame (its origin and axes are the robot's at start).
#[derive(Clone, Debug, Default)]
pub struct Odometry {
    last: Option<(u16, u16)>,
    gyro_zero: Option<i16>,
    pub x: f64,
    pub y: f64,
    pub heading: f64,
}

impl Odometry {
    /// One feedback packet's encoders, and its inertial angle (0.01°) when present.
    pub fn update(&mut self, left: u16, right: u16, gyro_angle: Option<i16>) {
        let (dl, dr) = match self.last {
            Some((l, r)) => (tick_delta(l, left) as f64, tick_delta(r, right) as f64),
            None => (0.0, 0.0),
        };
        self.last = Some((left, right));
        let ds = WHEEL_RADIUS * (TICK_TO_RAD * dl + TICK_TO_RAD * dr) / 2.0;
        let dtheta = WHEEL_RADIUS * (TICK_TO_RAD * dr - TICK_TO_RAD * dl) / WHEEL_BASE;
        self.x += ds * self.heading.cos();
        self.y += ds * self.heading.sin();
        self.heading = match gyro_angle {
            Some(a) => {
                let zero = *self.gyro_zero.get_or_insert(a);
                // The i16 difference wraps like the angle itself (±327.68° range of the field).
                wrap_angle_f64((a.wrapping_sub(zero) as f64 / 100.0).to_radians())
            }
            None => wrap_angle_f64(self.heading + dtheta),
        };
    }

    pub fn pose(&self) -> Pose {
        Pose::new(self.x as f32, self.y as f32, self.heading as f32)
    }
}

fn wrap_angle_f64(a: f64) -> f64 {
    let mut w = a % std::f64::consts::TAU;
    if w > std::f64::consts::PI {
        w -= std::f64::consts::TAU;
    } else if w <= -std::f64::consts::PI {
        w += std::f64::consts::TAU;
    }
    w
}

/// Aligns odometry's heading with the UWB frame.
///
/// Estimator: each time the robot has moved at least [`FrameAligner::MIN_BASELINE`] m in odometry since the
/// last reference, the direction of its UWB displacement minus that of its odometry displacement over the
/// same interval is one sample of the frame rotation; the estimate is the circular mean of the samples,
/// weighted by the baseline length (longer baselines average out more of UWB's ~10 cm noise). Until the
/// first sample there is no estimate, and the runtime does not drive by UWB (the goal and companion bearings
/// would be wrong).
#[derive(Clone, Debug, Default)]
pub struct FrameAligner {
    reference: Option<(Point, Point)>,
    sum_sin: f64,
    sum_cos: f64,
}

impl FrameAligner {
    pub const MIN_BASELINE: f32 = 0.5;

    /// An aligner that starts from a known rotation (the robot's UWB-frame heading at start: odometry's
    /// heading is 0 there), weighted as one sample over a 1 m baseline.
    pub fn starting_at(rotation: f32) -> Self {
        FrameAligner {
            reference: None,
            sum_sin: libm::sin(rotation as f64),
            sum_cos: libm::cos(rotation as f64),
        }
    }

    /// A simultaneous odometry position and UWB position of the robot.
    pub fn observe(&mut self, odom: Point, uwb: Point) {
        match self.reference {
            None => self.reference = Some((odom, uwb)),
            Some((o0, u0)) => {
                let base = o0.distance(odom);
                if base < Self::MIN_BASELINE {
                    return;
                }
                let a_odo = libm::atan2f(odom.y - o0.y, odom.x - o0.x);
                let a_uwb = libm::atan2f(uwb.y - u0.y, uwb.x - u0.x);
                let d = wrap_angle(a_uwb - a_odo) as f64;
                self.sum_sin += base as f64 * d.sin();
                self.sum_cos += base as f64 * d.cos();
                self.reference = Some((odom, uwb));
            }
        }
    }

    /// The rotation from the odometry frame to the UWB frame, once estimated.
    pub fn rotation(&self) -> Option<f32> {
        (self.sum_sin != 0.0 || self.sum_cos != 0.0).then(|| self.sum_sin.atan2(self.sum_cos) as f32)
    }

    /// The robot's pose in the UWB frame: its tag's position and the aligned odometry heading.
    pub fn pose_in_uwb(&self, tag: Point, odometry_heading: f32) -> Option<Pose> {
        self.rotation()
            .map(|r| Pose::new(tag.x, tag.y, wrap_angle(odometry_heading + r)))
    }
}

/// A UWB position (mm) as a world point (m).
pub fn uwb_point(p: &crate::uwb::Position) -> Point {
    Point::new(p.x_mm as f32 / 1000.0, p.y_mm as f32 / 1000.0)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn worked_examples_of_the_spec() {
        assert_eq!(tick_delta(65532, 4), 8);
        assert_eq!(tick_delta(4, 65532), -8);
        let mut o = Odometry::default();
        o.update(1000, 2000, None);
        o.update(1044, 2044, None);
        assert!((o.x - 0.003_753).abs() < 1e-6 && o.heading == 0.0, "{}", o.x);
        let mut o = Odometry::default();
        o.update(1000, 1000, None);
        o.update(900, 1100, None);
        assert!((o.heading - 0.074_167).abs() < 1e-5, "{}", o.heading);
        // Wrapping encoders: forward across 65535 -> 0.
        let mut o = Odometry::default();
        o.update(65530, 65530, None);
        o.update(10, 10, None);
        assert!((o.x - 16.0 * WHEEL_RADIUS * TICK_TO_RAD).abs() < 1e-9);
    }

    #[test]
    fn the_gyro_sets_the_heading_from_its_first_angle() {
        let mut o = Odometry::default();
        o.update(0, 0, Some(-6245));
        assert_eq!(o.heading, 0.0);
        o.update(0, 0, Some(-6245 + 9000));
        assert!((o.heading - std::f64::consts::FRAC_PI_2).abs() < 1e-9);
    }

    #[test]
    fn the_frame_rotation_is_recovered_from_motion() {
        // The UWB frame is the odometry frame turned by 0.7 rad and shifted.
        let (rot, shift) = (0.7f32, Point::new(3.0, -2.0));
        let to_uwb = |p: Point| {
            Point::new(
                rot.cos() * p.x - rot.sin() * p.y + shift.x,
                rot.sin() * p.x + rot.cos() * p.y + shift.y,
            )
        };
        let mut a = FrameAligner::default();
        assert_eq!(a.rotation(), None);
        for k in 0..40 {
            let t = k as f32 * 0.1;
            let odom = Point::new(t, 0.3 * t * t);
            // ±5 cm of UWB noise, alternating.
            let noise = if k % 2 == 0 { 0.05 } else { -0.05 };
            let u = to_uwb(odom);
            a.observe(odom, Point::new(u.x + noise, u.y - noise));
        }
        let r = a.rotation().unwrap();
        assert!((r - rot).abs() < 0.05, "{r}");
        let pose = a.pose_in_uwb(Point::new(1.0, 1.0), 0.1).unwrap();
        assert!((pose.phi - 0.8).abs() < 0.05);
        let goal = Pose::new(0.0, 0.0, 0.0).polar_of(Point::new(0.0, 2.0));
        assert!((goal.d - 2.0).abs() < 1e-6 && (goal.phi - core::f32::consts::FRAC_PI_2).abs() < 1e-6);
    }
}
