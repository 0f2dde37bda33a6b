//! The devices' side of the protocols, for tests and for running the robot without a robot.
//!
//! - The reply builders below: the bytes a URG-04LX, a Kobuki and a DWM1001 listener send, built from values.
//! - The emulated devices: [`urg::Urg`] (a SCIP 2.0 responder streaming scans), [`base::Base`] (a Kobuki
//!   executing Base Control within its acceleration limits, with 50 Hz feedback), [`dwm::Listener`] (a
//!   DWM1001 passive listener printing noisy tag positions).
//! - [`World`]: the small interface through which a simulated world (host-train's, in `rpl-train`) drives
//!   them; this crate never links the trainer.
//! - [`rig`]: the three emulators around a world on their 10 ms schedule, and their pseudo-terminals.
//! - [`lockstep`]: the whole runtime against the rig over pseudo-terminals, on a simulated clock
//!   (deterministic: `rpl-tools sim`).
//! - [`realtime`]: the rig in real time on pseudo-terminals, for a separate `rpl-robot run` to drive
//!   (`rpl-tools sim --serve`).

pub mod base;
pub mod dwm;
pub mod faults;
pub mod lockstep;
pub mod realtime;
pub mod rig;
pub mod urg;

use crate::hokuyo::{self, Request};
use crate::kobuki;
use rpl_core::laser::{beam_angle, N_BEAMS};
use rpl_core::{Point, Pose};

/// A person walking in the world: position (m) and velocity (m/s), in the world's frame.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Walker {
    pub position: Point,
    pub velocity: Point,
}

/// A simulated world as the emulated devices see it. Its frame is the UWB anchors' frame; it advances in
/// steps of [`World::STEP`] seconds.
pub trait World {
    /// The world's step (s): the crowd recordings' 0.1 s.
    const STEP: f64 = 0.1;
    /// Where the robot starts.
    fn start(&self) -> Pose;
    /// Advances one step with the robot at `robot`; `Some(reason)` when the episode has ended (reached the
    /// goal, a collision, the time limit).
    fn advance(&mut self, robot: Pose) -> Option<String>;
    /// The ranges (m) of the URG-04LX's 682 beams (`rpl_core::laser`) from `laser` to the walls, infinite
    /// where no wall is within the sensor's 5.6 m.
    fn wall_ranges(&self, laser: Pose, ranges: &mut [f32; N_BEAMS]);
    /// The pedestrians: every person but the robot and its companion.
    fn people(&self) -> Vec<Walker>;
    /// The companion (None: the robot walks alone).
    fn companion(&self) -> Option<Walker>;
    /// The goal.
    fn goal(&self) -> Point;
}

/// The laser's view of a person: two legs (radius 6 cm, 0.2 m apart across the walking direction; across the
/// world's x axis when standing).
pub const LEG_RADIUS: f32 = 0.06;
pub const LEG_OFFSET: f32 = 0.1;

/// Shortens `ranges` (beams from `laser`) where they hit a person's legs.
pub fn cast_legs(laser: Pose, people: &[Walker], ranges: &mut [f32; N_BEAMS]) {
    let origin = laser.position();
    let mut legs = Vec::with_capacity(2 * people.len());
    for p in people {
        let speed = libm::hypotf(p.velocity.x, p.velocity.y);
        let (ux, uy) = if speed > 0.05 {
            (p.velocity.x / speed, p.velocity.y / speed)
        } else {
            (1.0, 0.0)
        };
        // Perpendicular to the walking direction.
        let (nx, ny) = (-uy, ux);
        for side in [-1.0, 1.0] {
            let c = Point::new(
                p.position.x + side * LEG_OFFSET * nx,
                p.position.y + side * LEG_OFFSET * ny,
            );
            if origin.distance(c) < rpl_core::laser::MAX_RANGE + LEG_RADIUS {
                legs.push(c);
            }
        }
    }
    if legs.is_empty() {
        return;
    }
    for (i, r) in ranges.iter_mut().enumerate() {
        let a = laser.phi + beam_angle(i);
        let (dx, dy) = (libm::cosf(a), libm::sinf(a));
        for c in &legs {
            // Ray o + t d against the circle |x - c| = r: t = d·(c-o) - sqrt(r² - |(c-o) - (d·(c-o)) d|²).
            let (ox, oy) = (c.x - origin.x, c.y - origin.y);
            let along = ox * dx + oy * dy;
            if along <= 0.0 {
                continue;
            }
            let off2 = ox * ox + oy * oy - along * along;
            let r2 = LEG_RADIUS * LEG_RADIUS;
            if off2 < r2 {
                let t = along - libm::sqrtf(r2 - off2);
                if t > 0.0 && t < *r {
                    *r = t;
                }
            }
        }
    }
}

/// An MD scan reply of the URG-04LX for `request` (its echo), with the 24-bit `timestamp_ms` and one raw
/// value per step ([`hokuyo::emit_scan`]).
pub fn hokuyo_scan(request: &Request, timestamp_ms: u32, values_mm: &[u32]) -> Vec<u8> {
    let mut out = Vec::with_capacity(2200);
    hokuyo::emit_scan(request, timestamp_ms, values_mm, &mut out);
    out
}

/// A reply with only a status (`00P`, `0Ee`, ...) to a request line ([`hokuyo::emit_status`]).
pub fn hokuyo_status(request_line: &[u8], status: &[u8; 2]) -> Vec<u8> {
    let mut out = Vec::with_capacity(request_line.len() + 6);
    hokuyo::emit_status(request_line, status, &mut out);
    out
}

/// A Kobuki feedback packet with Basic Sensor Data and (when given) the inertial heading in 0.01°.
pub fn kobuki_feedback(timestamp_ms: u16, left: u16, right: u16, bumper: u8, heading: Option<i16>) -> Vec<u8> {
    let basic = kobuki::BasicSensorData {
        timestamp: timestamp_ms,
        bumper,
        left_encoder: left,
        right_encoder: right,
        // 15.7 V: a charged battery.
        battery: 157,
        ..Default::default()
    };
    let mut out = Vec::with_capacity(32);
    kobuki::emit_feedback(&basic, heading, &mut out);
    out
}

/// A DWM1001 passive listener's line for one tag ([`crate::uwb::emit_listener_line`]).
pub fn uwb_listener_line(index: u8, id: &str, x: f32, y: f32, quality: u8) -> Vec<u8> {
    let mut out = Vec::with_capacity(40);
    crate::uwb::emit_listener_line(index, id, x, y, quality, &mut out);
    out
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_person_ahead_is_two_legs_the_leg_detector_finds() {
        let mut ranges = [f32::INFINITY; N_BEAMS];
        let person = Walker {
            position: Point::new(2.0, 0.0),
            velocity: Point::new(-1.0, 0.0),
        };
        cast_legs(Pose::new(0.0, 0.0, 0.0), &[person], &mut ranges);
        let hits: Vec<f32> = ranges.iter().copied().filter(|r| r.is_finite()).collect();
        assert!(
            hits.len() > 6 && hits.iter().all(|&r| (1.93..2.0).contains(&r)),
            "{hits:?}"
        );
        let mm: Vec<u32> = ranges
            .iter()
            .map(|&r| if r.is_finite() { (r * 1000.0) as u32 } else { 5600 })
            .collect();
        let people = crate::perception::detect_people(&crate::perception::scan_points(&mm, 44, 5600));
        assert_eq!(people.len(), 1, "{people:?}");
        assert!(people[0].distance(Point::new(1.95, 0.0)) < 0.05, "{people:?}");
    }
}
