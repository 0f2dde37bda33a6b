//! The Hokuyo URG-04LX's scan geometry, shared by the simulated scan (host-train) and the driver
//! (robot-runtime), so both give rpl-core the same beam angles.
//!
//! SCIP 2.0 `PP` reply of the URG-04LX: 1024 steps per revolution (0.3515625 degrees), measurement from step
//! 44 to step 725 (682 beams), step 384 straight ahead, counter-clockwise seen from above. Angle of a step:
//! (step - 384) · 2π / 1024, so beams cover -119.53 to +119.88 degrees.

use core::f32::consts::TAU;

pub const STEPS_PER_REV: u16 = 1024;
pub const FIRST_STEP: u16 = 44;
pub const LAST_STEP: u16 = 725;
pub const FRONT_STEP: u16 = 384;
/// Beams of a full scan (steps 44..=725).
pub const N_BEAMS: usize = (LAST_STEP - FIRST_STEP + 1) as usize;
/// Angle between neighbouring beams (rad).
pub const STEP_ANGLE: f32 = TAU / STEPS_PER_REV as f32;
/// Shortest and longest range the URG-04LX reports (m); shorter readings are error codes.
pub const MIN_RANGE: f32 = 0.02;
pub const MAX_RANGE: f32 = 5.6;

/// The angle of a step in the robot's frame (rad; 0 ahead, positive to the left).
pub fn step_angle(step: u16) -> f32 {
    (step as f32 - FRONT_STEP as f32) * STEP_ANGLE
}

/// The angle of beam `i` of a full scan (i = 0 is step 44).
pub fn beam_angle(i: usize) -> f32 {
    step_angle(FIRST_STEP + i as u16)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn geometry_of_the_spec() {
        assert_eq!(N_BEAMS, 682);
        assert!((beam_angle(0) + 2.086214).abs() < 1e-6);
        assert_eq!(step_angle(FRONT_STEP), 0.0);
        assert!((beam_angle(N_BEAMS - 1) - 2.09235).abs() < 1e-6);
    }
}
