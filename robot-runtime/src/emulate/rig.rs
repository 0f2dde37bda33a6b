//! The three emulated devices around a [`World`], on a 10 ms schedule, and the pseudo-terminals they speak
//! on. Shared by the simulated-clock run ([`super::lockstep`]) and the real-time one ([`super::realtime`]).
//!
//! The schedule of every 100 ms period, from its start t (ms): t: the world steps with the robot's pose
//! (once started); every 10 ms the base moves (acceleration limits, unicycle); t+10, t+30, ...: Kobuki
//! feedback (50 Hz); t+50: the URG-04LX's scan of the world (walls ray cast, people as two legs, range noise);
//! t+70: the DWM1001 listener's update of the robot's, the companion's and the goal's tags (UWB frame = world
//! frame). Commands from the runtime take effect on arrival.
//!
//! Limits: the laser sits at the robot's centre (as the runtime assumes); people do not react to the robot
//! (they replay their recordings, as in the simulator).

use super::base::Base;
use super::dwm::Listener;
use super::urg::Urg;
use super::{cast_legs, Walker, World};
use crate::control::Port;
use rand::SeedableRng;
use rand_chacha::ChaCha8Rng;
use rand_distr::{Distribution, StandardNormal};
use rpl_core::laser::N_BEAMS;
use rpl_core::Point;
use serialport::{SerialPort, TTYPort};
use std::time::Duration;

/// The UWB tags of an emulated run.
pub const ROBOT_TAG: &str = "1A01";
pub const COMPANION_TAG: &str = "2B02";
pub const GOAL_TAG: &str = "3C03";

/// The schedule's step (ms).
pub const STEP_MS: u64 = 10;
/// When in each 100 ms period the laser's scan is sent (ms): the control tick after it uses a scan this much
/// younger than the period.
pub const SCAN_AT_MS: u64 = 50;

/// Why an emulated run could not go on.
#[derive(Debug, thiserror::Error)]
pub enum RigError {
    #[error("pseudo-terminal: {0}")]
    Pty(String),
    #[error("the {port:?} pseudo-terminal: {error}")]
    Io { port: Port, error: std::io::Error },
    #[error(transparent)]
    Session(#[from] crate::session::SessionError),
}

/// A pseudo-terminal pair: the device's side (master) and the path a runtime opens (slave).
pub struct Pty {
    pub device: TTYPort,
    pub path: String,
    /// Held so the slave side stays open while the rig runs.
    _slave: TTYPort,
}

/// Marks `fd` close-on-exec. serialport 4.10's `TTYPort::pair` opens both sides without it, so every child
/// process (an `rpl-robot run` started beside the rig) would inherit them and keep the terminals alive after
/// the rig closes them: the runtime would then never see its ports go away (tested below).
fn close_on_exec(fd: std::os::fd::RawFd) -> Result<(), RigError> {
    use nix::fcntl::{fcntl, FcntlArg, FdFlag};
    fcntl(fd, FcntlArg::F_SETFD(FdFlag::FD_CLOEXEC))
        .map(|_| ())
        .map_err(|e| RigError::Pty(format!("close-on-exec: {e}")))
}

impl Pty {
    pub fn open() -> Result<Pty, RigError> {
        use std::os::fd::AsRawFd;
        let (mut device, slave) = TTYPort::pair().map_err(|e| RigError::Pty(e.to_string()))?;
        close_on_exec(device.as_raw_fd())?;
        close_on_exec(slave.as_raw_fd())?;
        let path = slave
            .name()
            .ok_or_else(|| RigError::Pty("the slave side has no path".into()))?;
        device
            .set_timeout(Duration::from_millis(20))
            .map_err(|e| RigError::Pty(e.to_string()))?;
        Ok(Pty {
            device,
            path,
            _slave: slave,
        })
    }

    /// Pseudo-terminals for the laser, the base and the UWB listener, in [`Port`] order.
    pub fn three() -> Result<[Pty; 3], RigError> {
        Ok([Pty::open()?, Pty::open()?, Pty::open()?])
    }
}

/// The emulated devices and their schedule.
pub struct Devices {
    urg: Urg,
    base: Base,
    dwm: Listener,
    laser_noise: ChaCha8Rng,
    ranges: Box<[f32; N_BEAMS]>,
    started: bool,
    t_ms: u64,
    /// The next scan's first so many steps report error code 1 (a fault, `super::faults`).
    corrupt_next_scan: Option<usize>,
}

/// What one 10 ms step of the schedule gave.
#[derive(Debug, Default)]
pub struct Step {
    /// The time reached (ms since start).
    pub t_ms: u64,
    /// A 100 ms boundary: the world stepped (if started) and a control period is due.
    pub period: bool,
    /// The world ended the episode in this step, and why.
    pub world_end: Option<String>,
    /// What the devices send at this time, per port.
    pub sends: Vec<(Port, Vec<u8>)>,
}

impl Devices {
    /// Devices for a robot starting at `world.start()`, their noise drawn from `seed`, UWB noise
    /// `uwb_sigma` m per axis.
    pub fn new<W: World>(world: &W, seed: u64, uwb_sigma: f32) -> Self {
        Devices {
            urg: Urg::new(),
            base: Base::new(world.start()),
            dwm: Listener::new(uwb_sigma, seed),
            laser_noise: ChaCha8Rng::seed_from_u64(seed ^ 0x4C41_5345_5200_0000),
            ranges: Box::new([f32::INFINITY; N_BEAMS]),
            started: false,
            t_ms: 0,
            corrupt_next_scan: None,
        }
    }

    /// Bytes from the runtime on `port`; returns the device's immediate answer.
    pub fn receive(&mut self, port: Port, bytes: &[u8]) -> Vec<u8> {
        match port {
            Port::Laser => self.urg.receive(bytes),
            Port::Base => self.base.receive(bytes),
            Port::Uwb => self.dwm.receive(bytes),
        }
    }

    /// Lets the world move from the next period on (until then the people stand where the episode starts them
    /// and nothing is judged, while the runtime starts its devices).
    pub fn start_world(&mut self) {
        self.started = true;
    }

    /// The next scan's first `beams` steps report error code 1 (a fault, `super::faults`).
    pub fn corrupt_next_scan(&mut self, beams: usize) {
        self.corrupt_next_scan = Some(beams);
    }

    /// The devices' clock (ms since start).
    pub fn t_ms(&self) -> u64 {
        self.t_ms
    }

    pub fn world_started(&self) -> bool {
        self.started
    }

    /// Whether the base has received a Base Control command.
    pub fn base_commanded(&self) -> bool {
        self.base.commanded()
    }

    /// The robot's true pose.
    pub fn robot(&self) -> rpl_core::Pose {
        self.base.pose()
    }

    /// The next 10 ms of the schedule.
    pub fn advance<W: World>(&mut self, world: &mut W) -> Step {
        self.t_ms += STEP_MS;
        let t = self.t_ms;
        self.base.advance(STEP_MS as f32 / 1000.0);
        let pose = self.base.pose();
        let mut step = Step {
            t_ms: t,
            period: t % 100 == 0,
            ..Step::default()
        };
        if step.period && self.started {
            step.world_end = world.advance(pose);
        }
        if t % 20 == 10 {
            step.sends.push((Port::Base, self.base.feedback()));
        }
        // The world moves in steps of 0.1 s, the devices measure in between: people are seen where they have
        // walked to since the step (the robot's pose is the base's, every 10 ms). Without this the laser saw
        // the world 50 ms late and the UWB tags 70 ms late, on top of the runtime's own latency.
        let since_step = (t % 100) as f32 / 1000.0;
        let started = self.started;
        let now = |w: Walker| match started {
            true => Walker {
                position: Point::new(
                    w.position.x + w.velocity.x * since_step,
                    w.position.y + w.velocity.y * since_step,
                ),
                ..w
            },
            false => w,
        };
        if t % 100 == SCAN_AT_MS {
            world.wall_ranges(pose, &mut self.ranges);
            let mut people = world.people();
            people.extend(world.companion());
            let people: Vec<Walker> = people.into_iter().map(now).collect();
            cast_legs(pose, &people, &mut self.ranges);
            for r in self.ranges.iter_mut().filter(|r| r.is_finite()) {
                // The URG-04LX's accuracy: ±10 mm to 1 m, ±1% beyond, taken as two standard deviations.
                let sigma = 0.005 * r.max(1.0);
                let n: f32 = StandardNormal.sample(&mut self.laser_noise);
                *r += sigma * n;
            }
            if let Some(beams) = self.corrupt_next_scan.take() {
                // 1 mm: below the URG-04LX's 20 mm, read as error code 1.
                self.ranges[..beams.min(N_BEAMS)].fill(0.001);
            }
            let scan = self.urg.scan((t & 0xFF_FFFF) as u32, &self.ranges);
            step.sends.push((Port::Laser, scan));
        }
        if t % 100 == 70 {
            let mut tags = vec![(ROBOT_TAG, pose.position())];
            if let Some(c) = world.companion() {
                tags.push((COMPANION_TAG, now(c).position));
            }
            tags.push((GOAL_TAG, world.goal()));
            step.sends.push((Port::Uwb, self.dwm.update(&tags)));
        }
        step.sends.retain(|(_, b)| !b.is_empty());
        step
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use nix::fcntl::{fcntl, FcntlArg, FdFlag};
    use std::os::fd::AsRawFd;

    fn inheritable(fd: std::os::fd::RawFd) -> bool {
        let flags = fcntl(fd, FcntlArg::F_GETFD).expect("F_GETFD");
        !FdFlag::from_bits_truncate(flags).contains(FdFlag::FD_CLOEXEC)
    }

    #[test]
    fn serialports_pair_is_inheritable_and_ours_is_not() {
        // The crate's flaw: if this starts failing, serialport sets close-on-exec itself and the workaround
        // in `Pty::open` can go.
        let (master, slave) = TTYPort::pair().expect("a pseudo-terminal");
        assert!(inheritable(master.as_raw_fd()) && inheritable(slave.as_raw_fd()));
        let pty = Pty::open().expect("a pseudo-terminal");
        assert!(!inheritable(pty.device.as_raw_fd()) && !inheritable(pty._slave.as_raw_fd()));
    }
}
