//! The official (v, ω) → (speed, radius) conversion of kobuki_core's `DiffDrive::velocityCommands`.

use rpl_core::kinematics::{Acceleration, Action};

/// The Kobuki's wheel base ("bias"), m.
pub const WHEEL_BASE_M: f64 = 0.23;

/// Base Control's (speed mm/s, radius mm) for a translational velocity `vx` (m/s) and a rotational one
/// `wz` (rad/s, + = counter-clockwise), with the driver's special cases: radius 0 is a straight line, radius
/// 1 a rotation in place (speed = ω b / 2), otherwise the speed of the arc's outer side; values are clamped
/// to i16 and truncated toward zero like the driver's `static_cast<short>`. Non-finite inputs give (0, 0).
pub fn base_control(vx: f64, wz: f64) -> (i16, i16) {
    if !vx.is_finite() || !wz.is_finite() {
        return (0, 0);
    }
    const EPS: f64 = 0.0001;
    let (speed, radius) = if wz.abs() < EPS {
        (1000.0 * vx, 0.0)
    } else {
        let radius = vx * 1000.0 / wz;
        if vx.abs() < EPS || radius.abs() <= 1.0 {
            (1000.0 * WHEEL_BASE_M * wz / 2.0, 1.0)
        } else if radius > 0.0 {
            ((radius + 1000.0 * WHEEL_BASE_M / 2.0) * wz, radius)
        } else {
            ((radius - 1000.0 * WHEEL_BASE_M / 2.0) * wz, radius)
        }
    };
    // `as` saturates and truncates toward zero: the driver's bound() then static_cast<short>.
    (speed as i16, radius as i16)
}

/// The acceleration limits of kobuki_core's AccelerationLimiter (its defaults: `kobuki.md` §5): growing
/// and shrinking translational speed (m/s²), growing and shrinking rotational speed (rad/s²).
pub const ACCEL: (f32, f32) = ACCELERATION.v_t;
pub const ANG_ACCEL: (f32, f32) = ACCELERATION.v_r;
/// Both, as rpl-core's [`Acceleration`], which the search filter plans with.
pub const ACCELERATION: Acceleration = rpl_core::kinematics::KOBUKI_ACCELERATION;

/// One step of `dt` seconds from (v, ω) `from` towards `to` within [`ACCEL`] and [`ANG_ACCEL`]: "up" limits a
/// change that increases the value, "down" one that decreases it, per sign of the change as the limiter does.
pub fn limit_acceleration(from: (f32, f32), to: (f32, f32), dt: f32) -> (f32, f32) {
    let a = ACCELERATION.limit(Action::new(from.0, from.1), Action::new(to.0, to.1), dt);
    (a.v_t, a.v_r)
}

/// The inverse of [`base_control`], as the base executes a Base Control command: (v m/s, ω rad/s).
pub fn velocities(speed: i16, radius: i16) -> (f64, f64) {
    let (s, r) = (speed as f64, radius as f64);
    let half = 1000.0 * WHEEL_BASE_M / 2.0;
    match radius {
        0 => (s / 1000.0, 0.0),
        1 => (0.0, s / half),
        _ => {
            // speed = (R ± b/2) ω, the outer side's speed.
            let w = if r > 0.0 { s / (r + half) } else { s / (r - half) };
            (w * r / 1000.0, w)
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::kobuki::Command;

    #[test]
    fn the_spec_test_vectors() {
        let cases: [(f64, f64, i16, i16, &str); 10] = [
            (0.0, 0.0, 0, 0, "AA 55 06 01 04 00 00 00 00 03"),
            (0.2, 0.0, 200, 0, "AA 55 06 01 04 C8 00 00 00 CB"),
            (-0.3, 0.0, -300, 0, "AA 55 06 01 04 D4 FE 00 00 29"),
            (0.7, 0.0, 700, 0, "AA 55 06 01 04 BC 02 00 00 BD"),
            (0.0, 1.0, 115, 1, "AA 55 06 01 04 73 00 01 00 71"),
            (0.0, -1.0, -115, 1, "AA 55 06 01 04 8D FF 01 00 70"),
            (0.2, 0.5, 257, 400, "AA 55 06 01 04 01 01 90 01 92"),
            (0.2, -0.5, 257, -400, "AA 55 06 01 04 01 01 70 FE 8D"),
            (-0.2, 0.5, -257, -400, "AA 55 06 01 04 FF FE 70 FE 8C"),
            (0.1, 0.0001, 100, 32767, "AA 55 06 01 04 64 00 FF 7F E7"),
        ];
        for (vx, wz, speed, radius, packet) in cases {
            assert_eq!(base_control(vx, wz), (speed, radius), "({vx}, {wz})");
            let bytes: Vec<u8> = packet
                .split_whitespace()
                .map(|h| u8::from_str_radix(h, 16).unwrap())
                .collect();
            assert_eq!(Command::BaseControl { speed, radius }.to_bytes(), bytes);
        }
        assert_eq!(base_control(f64::NAN, 1.0), (0, 0));
    }

    #[test]
    fn velocities_invert_the_conversion() {
        for &(vx, wz) in &[
            (0.3, 0.0),
            (0.0, 1.0),
            (0.0, -0.5),
            (0.2, 0.5),
            (0.5, -0.3),
            (-0.2, 0.4),
        ] {
            let (s, r) = base_control(vx, wz);
            let (v, w) = velocities(s, r);
            // The command's integer millimetres lose up to 1 mm/s of speed.
            assert!(
                (v - vx).abs() < 3e-3 && (w - wz).abs() < 1e-2,
                "{vx} {wz} -> {s} {r} -> {v} {w}"
            );
        }
    }
}
