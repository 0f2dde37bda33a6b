//! An emulated Kobuki base (`kobuki.md`): executes Base Control commands within the base's acceleration
//! limits, moves a unicycle, and reports 50 Hz feedback with encoders and the gyro's heading from that motion.

use super::kobuki_feedback;
use crate::codec::Decoder;
use crate::kobuki::{checksum, limit_acceleration, velocities, Command, FrameFinder};
use crate::odometry::{TICK_TO_RAD, WHEEL_BASE, WHEEL_RADIUS};
use rpl_core::{kinematics, Action, Pose};

/// The emulated base's state.
#[derive(Debug)]
pub struct Base {
    frames: FrameFinder,
    pose: Pose,
    /// Commanded and executed (v m/s, ω rad/s).
    target: (f32, f32),
    velocity: (f32, f32),
    /// Wheel travel in encoder ticks, unwrapped; the feedback sends them mod 2^16.
    ticks: (f64, f64),
    /// The gyro's integrated heading (rad) since power-on.
    heading: f64,
    time_s: f64,
    commanded: bool,
}

impl Base {
    /// A base at `pose` (the world's frame), at rest.
    pub fn new(pose: Pose) -> Self {
        Base {
            frames: FrameFinder::new(),
            pose,
            target: (0.0, 0.0),
            velocity: (0.0, 0.0),
            ticks: (0.0, 0.0),
            heading: 0.0,
            time_s: 0.0,
            commanded: false,
        }
    }

    /// The true pose.
    pub fn pose(&self) -> Pose {
        self.pose
    }

    /// Whether a Base Control command has arrived.
    pub fn commanded(&self) -> bool {
        self.commanded
    }

    /// The executed (v, ω).
    pub fn velocity(&self) -> (f32, f32) {
        self.velocity
    }

    /// Command packets from the host; returns the replies (the version information when asked).
    pub fn receive(&mut self, bytes: &[u8]) -> Vec<u8> {
        self.frames.push(bytes);
        let mut out = Vec::new();
        while let Some(frame) = self.frames.next() {
            let Ok(payload) = frame else { continue };
            match Command::parse(&payload) {
                Ok(Command::BaseControl { speed, radius }) => {
                    let (v, w) = velocities(speed, radius);
                    self.target = (v as f32, w as f32);
                    self.commanded = true;
                }
                Ok(Command::RequestExtra(flags)) => out.extend(version_reply(flags)),
                _ => {}
            }
        }
        out
    }

    /// Moves for `dt` seconds: the executed velocity approaches the commanded one within the acceleration
    /// limits, then the unicycle moves (exact step, Eqs. 1-4) and the wheels and the gyro follow.
    pub fn advance(&mut self, dt: f32) {
        self.velocity = limit_acceleration(self.velocity, self.target, dt);
        let (v, w) = self.velocity;
        self.pose = kinematics::step(self.pose, Action::new(v, w), dt);
        let per_tick = WHEEL_RADIUS * TICK_TO_RAD;
        let half = WHEEL_BASE / 2.0;
        let (v, w, dt) = (v as f64, w as f64, dt as f64);
        self.ticks.0 += (v - w * half) * dt / per_tick;
        self.ticks.1 += (v + w * half) * dt / per_tick;
        self.heading += w * dt;
        self.time_s += dt;
    }

    /// The feedback packet now: Basic Sensor Data (timestamp, no bumper, encoders) and the Inertial Sensor's
    /// heading (0.01°, wrapped to ±180°).
    pub fn feedback(&self) -> Vec<u8> {
        let wrap16 = |t: f64| (t.round().rem_euclid(65536.0)) as u16;
        let ms = wrap16(self.time_s * 1000.0);
        let deg = (self.heading.to_degrees() + 180.0).rem_euclid(360.0) - 180.0;
        let heading = (deg * 100.0).round().clamp(-18000.0, 17999.0) as i16;
        kobuki_feedback(ms, wrap16(self.ticks.0), wrap16(self.ticks.1), 0, Some(heading))
    }
}

/// The answer to Request Extra: hardware version (id 10), firmware version (id 11) and unique id (id 19), as
/// asked by the flags (0x1, 0x2, 0x8). Values of a Kobuki with firmware 1.2.0.
fn version_reply(flags: u16) -> Vec<u8> {
    let mut payload = Vec::new();
    if flags & 0x1 != 0 {
        payload.extend_from_slice(&[10, 4, 0, 0, 1, 0]);
    }
    if flags & 0x2 != 0 {
        payload.extend_from_slice(&[11, 4, 0, 2, 1, 0]);
    }
    if flags & 0x8 != 0 {
        payload.extend_from_slice(&[19, 12]);
        payload.extend_from_slice(&[0x52, 0x50, 0x4C, 0x00, 0x45, 0x4D, 0x55, 0x00, 0x01, 0x00, 0x00, 0x00]);
    }
    if payload.is_empty() {
        return Vec::new();
    }
    let mut out = vec![0xAA, 0x55, payload.len() as u8];
    out.extend_from_slice(&payload);
    out.push(checksum(&out[2..]));
    out
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::kobuki::{base_control, Feedback, SubPayload};
    use crate::odometry::Odometry;

    fn frames(bytes: &[u8]) -> Vec<Feedback> {
        let mut f = crate::kobuki::FeedbackDecoder::new();
        f.push(bytes);
        std::iter::from_fn(|| f.next()).filter_map(Result::ok).collect()
    }

    #[test]
    fn odometry_of_the_feedback_follows_the_emulated_motion() {
        let mut base = Base::new(Pose::new(1.0, 2.0, 0.5));
        let (speed, radius) = base_control(0.3, 0.4);
        base.receive(&Command::BaseControl { speed, radius }.to_bytes());
        let mut odo = Odometry::default();
        let mut seen = 0;
        for k in 0..500 {
            base.advance(0.01);
            if k % 2 == 1 {
                let fb = &frames(&base.feedback())[0];
                let b = fb.basic().unwrap();
                odo.update(b.left_encoder, b.right_encoder, fb.inertial().map(|(a, _)| a));
                seen += 1;
            }
        }
        assert_eq!(seen, 250);
        // Odometry starts at the base's start pose as its origin: compare in that frame.
        let truth = base.pose();
        let (dx, dy) = (truth.x - 1.0, truth.y - 2.0);
        let (c, s) = (0.5f32.cos(), 0.5f32.sin());
        let local = (c * dx + s * dy, -s * dx + c * dy);
        let o = odo.pose();
        assert!(
            (o.x - local.0).abs() < 0.01 && (o.y - local.1).abs() < 0.01,
            "{o:?} vs {local:?}"
        );
        assert!((rpl_core::wrap_angle(truth.phi - 0.5) - o.phi).abs() < 0.01);
        // It reached the commanded velocity within the limits: 0.3 m/s needs 0.6 s at 0.5 m/s².
        let (v, w) = base.velocity();
        assert!((v - 0.3).abs() < 2e-3 && (w - 0.4).abs() < 1e-2, "{v} {w}");
    }

    #[test]
    fn acceleration_is_limited_and_versions_are_answered() {
        let mut base = Base::new(Pose::new(0.0, 0.0, 0.0));
        base.receive(&Command::BaseControl { speed: 700, radius: 0 }.to_bytes());
        base.advance(0.1);
        assert!((base.velocity().0 - 0.05).abs() < 1e-6);
        let reply = frames(&base.receive(&Command::GET_VERSION_INFO.to_bytes()));
        assert_eq!(reply.len(), 1);
        assert!(reply[0]
            .items
            .iter()
            .any(|s| matches!(s, SubPayload::FirmwareVersion(v) if v.major == 1 && v.minor == 2)));
    }
}
