//! The whole runtime against the three emulated devices, through real serial I/O on a simulated clock.
//!
//! Each device is a pseudo-terminal pair: the emulator writes the device's bytes on the master side, the
//! runtime opens the slave side by its path with [`crate::serial::open`] as it opens a real port, and the
//! [`Session`] (controller and recording) gets every byte the way `rpl-robot run` gives it. The clock is
//! simulated so that a scenario is a pure function of the world, the policy and the seed: after writing a
//! device's bytes the rig reads them back on the other side before the clock moves on, and each message is
//! given its scheduled time. A run is therefore reproducible bit for bit, and as fast as the CPU allows.
//!
//! The schedule of every 100 ms period, from its start t (ms): t: the world steps with the robot's pose, then
//! the control tick, whose Base Control the base executes from then on; every 10 ms the base moves
//! (acceleration limits, unicycle); t+10, t+30, ...: Kobuki feedback (50 Hz); t+50: the URG-04LX's scan of
//! the world (walls ray cast, people as two legs, range noise); t+70: the DWM1001 listener's update of the
//! robot's, the companion's and the goal's tags (UWB frame = world frame).
//!
//! The world holds still until the runtime's policy takes over: until every device has answered and the robot
//! has crept the 0.5 m that align its UWB frame with odometry ([`crate::control`]), the people stand where
//! the episode starts them and nothing is judged; a real companion waits the same way. The episode then runs
//! from where the robot stands.
//!
//! Limits: the laser sits at the robot's centre (as the runtime assumes); people do not react to the robot
//! (they replay their recordings, as in the simulator).

use super::base::Base;
use super::dwm::Listener;
use super::urg::Urg;
use super::{cast_legs, World};
use crate::control::{Controller, Goal, Port, Setup, StopReason, Timeouts};
use crate::session::{Session, SessionError};
use crate::topics;
use rand::SeedableRng;
use rand_chacha::ChaCha8Rng;
use rand_distr::{Distribution, StandardNormal};
use rpl_core::laser::N_BEAMS;
use serde_json::json;
use serialport::{SerialPort, TTYPort};
use std::io::{Read, Seek, Write};
use std::time::{Duration, Instant};

/// The UWB tags of an emulated run.
pub const ROBOT_TAG: &str = "1A01";
pub const COMPANION_TAG: &str = "2B02";
pub const GOAL_TAG: &str = "3C03";

/// What an emulated run takes besides the world.
#[derive(Clone, Debug)]
pub struct Options {
    /// The policy file (.rplw) the runtime loads.
    pub policy: Vec<u8>,
    /// Seeds the devices' noise (laser ranges, UWB positions).
    pub seed: u64,
    /// The run ends after this long (s) if nothing else ends it.
    pub max_seconds: f64,
    /// The UWB position noise (m, per axis).
    pub uwb_sigma: f32,
}

/// How an emulated run went.
#[derive(Clone, Debug, PartialEq)]
pub struct Report {
    /// Simulated seconds until the robot stopped.
    pub seconds: f64,
    pub ticks: u64,
    /// Simulated seconds until the policy took over (start-up, then the creep that aligns the UWB frame).
    pub warm_up: f64,
    /// Why the simulated world ended the episode, if it did.
    pub world_end: Option<String>,
    /// Why the runtime stopped the robot.
    pub stop: Option<StopReason>,
    /// The nearest any person (companion excluded) came to the robot's centre (m).
    pub nearest_person: f32,
    /// The robot's final distance to the goal (m).
    pub goal_distance: f32,
}

/// Why an emulated run could not go on.
#[derive(Debug, thiserror::Error)]
pub enum RigError {
    #[error("pseudo-terminal: {0}")]
    Pty(String),
    #[error("the {port:?} pseudo-terminal: {error}")]
    Io { port: Port, error: std::io::Error },
    #[error(transparent)]
    Session(#[from] SessionError),
}

/// One device's pseudo-terminal pair.
struct Link {
    port: Port,
    device: TTYPort,
    host: Box<dyn SerialPort>,
    /// Held so the slave side stays open for the whole run.
    _slave: TTYPort,
}

impl Link {
    fn open(port: Port) -> Result<Link, RigError> {
        let (mut device, slave) = TTYPort::pair().map_err(|e| RigError::Pty(e.to_string()))?;
        let path = slave
            .name()
            .ok_or_else(|| RigError::Pty("the slave side has no path".into()))?;
        let host = crate::serial::open(&path, 115_200).map_err(RigError::Pty)?;
        device
            .set_timeout(Duration::from_millis(20))
            .map_err(|e| RigError::Pty(e.to_string()))?;
        Ok(Link {
            port,
            device,
            host,
            _slave: slave,
        })
    }

    /// Device → runtime: what the runtime's side read.
    fn pass_to_host(&mut self, bytes: &[u8]) -> Result<Vec<u8>, RigError> {
        pass(&mut self.device, &mut *self.host, bytes).map_err(|error| RigError::Io { port: self.port, error })
    }

    /// Runtime → device.
    fn pass_to_device(&mut self, bytes: &[u8]) -> Result<Vec<u8>, RigError> {
        pass(&mut *self.host, &mut self.device, bytes).map_err(|error| RigError::Io { port: self.port, error })
    }
}

/// Writes `bytes` on one side and reads exactly as many on the other, in pieces the terminal buffers hold;
/// the terminal must pass them unchanged (raw mode).
fn pass<A: Write + ?Sized, B: Read + ?Sized>(from: &mut A, to: &mut B, bytes: &[u8]) -> std::io::Result<Vec<u8>> {
    let mut got = Vec::with_capacity(bytes.len());
    let mut buf = [0u8; 1024];
    for piece in bytes.chunks(buf.len()) {
        from.write_all(piece)?;
        from.flush()?;
        let want = got.len() + piece.len();
        let deadline = Instant::now() + Duration::from_secs(5);
        while got.len() < want {
            match to.read(&mut buf[..want - got.len()]) {
                Ok(0) => return Err(std::io::ErrorKind::UnexpectedEof.into()),
                Ok(n) => got.extend_from_slice(&buf[..n]),
                Err(e) if matches!(e.kind(), std::io::ErrorKind::TimedOut | std::io::ErrorKind::Interrupted) => {
                    if Instant::now() > deadline {
                        return Err(std::io::Error::new(
                            std::io::ErrorKind::TimedOut,
                            format!("{} of {} bytes arrived", got.len(), bytes.len()),
                        ));
                    }
                }
                Err(e) => return Err(e),
            }
        }
    }
    if got != bytes {
        return Err(std::io::Error::other(
            "the terminal changed the bytes (not in raw mode?)",
        ));
    }
    Ok(got)
}

const MS: u64 = 1_000_000;

/// The three emulated devices on their links.
struct Devices {
    links: [Link; 3],
    urg: Urg,
    base: Base,
    dwm: Listener,
}

impl Devices {
    fn link(&mut self, port: Port) -> &mut Link {
        &mut self.links[port as usize]
    }

    /// Bytes the runtime sends on `port`: through the terminal to the device, whose replies come back.
    fn host_sends<W: Write + Seek>(
        &mut self,
        session: &mut Session<W>,
        port: Port,
        t_ns: u64,
        bytes: &[u8],
    ) -> Result<(), RigError> {
        let got = self.link(port).pass_to_device(bytes)?;
        let reply = match port {
            Port::Laser => self.urg.receive(&got),
            Port::Base => self.base.receive(&got),
            Port::Uwb => self.dwm.receive(&got),
        };
        // The device answers within a millisecond.
        self.device_sends(session, port, t_ns + MS, &reply)
    }

    /// Bytes a device sends: through the terminal to the runtime at `t_ns`.
    fn device_sends<W: Write + Seek>(
        &mut self,
        session: &mut Session<W>,
        port: Port,
        t_ns: u64,
        bytes: &[u8],
    ) -> Result<(), RigError> {
        if bytes.is_empty() {
            return Ok(());
        }
        let got = self.link(port).pass_to_host(bytes)?;
        session.received(port, t_ns, &got)?;
        Ok(())
    }
}

/// Runs the runtime against the emulated devices in `world` until the world ends the episode, the runtime
/// stops the robot, or `options.max_seconds`; records the run to `record` (replayable by `rpl-robot replay`,
/// with the world's truth on `/sim/truth`).
pub fn run<W: World, R: Write + Seek>(world: &mut W, options: &Options, record: Option<R>) -> Result<Report, RigError> {
    // Port as usize indexes `links`: keep the order of the enum.
    let links = [
        Link::open(Port::Laser)?,
        Link::open(Port::Base)?,
        Link::open(Port::Uwb)?,
    ];
    let setup = Setup {
        params: rpl_core::Params::PAPER,
        robot_tag: ROBOT_TAG.into(),
        companion_tag: world.companion().map(|_| COMPANION_TAG.into()),
        goal: Goal::Tag(GOAL_TAG.into()),
        // The operator places the robot and tells the runtime which way it faces.
        initial_heading: Some(world.start().phi),
        timeouts: Timeouts::default(),
    };
    let mut session = Session::new(setup, &options.policy, record)?;
    let start = world.start();
    let mut dev = Devices {
        links,
        urg: Urg::new(),
        base: Base::new(start),
        dwm: Listener::new(options.uwb_sigma, options.seed),
    };
    let mut laser_noise = ChaCha8Rng::seed_from_u64(options.seed ^ 0x4C41_5345_5200_0000);
    // Foxglove relates the world (truth) and odometry (the robot's belief) frames through the start pose.
    session.annotate(
        "/tf",
        &topics::FRAME_TRANSFORM,
        0,
        &json!({ "timestamp": topics::time(0), "parent_frame_id": "world", "child_frame_id": "odom",
            "translation": { "x": start.x, "y": start.y, "z": 0.0 },
            "rotation": topics::pose(0.0, 0.0, start.phi)["orientation"].clone() }),
    )?;
    for (port, bytes) in Controller::startup() {
        session.sent(port, 0, &bytes)?;
        dev.host_sends(&mut session, port, 0, &bytes)?;
    }
    let mut report = Report {
        seconds: 0.0,
        ticks: 0,
        world_end: None,
        stop: None,
        warm_up: 0.0,
        nearest_person: f32::INFINITY,
        goal_distance: start.position().distance(world.goal()),
    };
    let mut ranges = [f32::INFINITY; N_BEAMS];
    let mut started = false;
    let max_ms = (options.max_seconds.max(0.0) * 1000.0) as u64;
    for step in 1u64.. {
        let t_ms = 10 * step;
        let t_ns = t_ms * MS;
        dev.base.advance(0.01);
        let pose = dev.base.pose();
        if t_ms % 100 == 0 {
            let ended = if started { world.advance(pose) } else { None };
            if let Some(why) = ended {
                session.annotate(
                    "/sim/end",
                    &topics::STOP,
                    t_ns,
                    &json!({ "timestamp": topics::time(t_ns), "reason": why }),
                )?;
                session.stop(t_ns, format!("the simulated world ended the episode: {why}"))?;
                report.world_end = Some(why);
            } else if t_ms >= max_ms {
                session.stop(t_ns, "the emulated run's time limit".into())?;
            }
            record_truth(&mut session, world, pose, t_ns)?;
            for p in world.people() {
                report.nearest_person = report.nearest_person.min(pose.position().distance(p.position));
            }
            let tick = session.tick(t_ns)?;
            report.ticks += 1;
            if !started && tick.observation.is_some() {
                started = true;
                report.warm_up = t_ms as f64 / 1000.0;
            }
            for (port, bytes) in &tick.send {
                dev.host_sends(&mut session, *port, t_ns, bytes)?;
            }
            if tick.stopped.is_some() {
                report.stop = tick.stopped;
                report.seconds = t_ms as f64 / 1000.0;
                report.goal_distance = pose.position().distance(world.goal());
                break;
            }
        }
        if t_ms % 20 == 10 {
            let feedback = dev.base.feedback();
            dev.device_sends(&mut session, Port::Base, t_ns, &feedback)?;
        }
        if t_ms % 100 == 50 {
            world.wall_ranges(pose, &mut ranges);
            let mut people = world.people();
            people.extend(world.companion());
            cast_legs(pose, &people, &mut ranges);
            for r in ranges.iter_mut().filter(|r| r.is_finite()) {
                // The URG-04LX's accuracy: ±10 mm to 1 m, ±1% beyond, taken as two standard deviations.
                let sigma = 0.005 * r.max(1.0);
                let n: f32 = StandardNormal.sample(&mut laser_noise);
                *r += sigma * n;
            }
            let scan = dev.urg.scan((t_ms & 0xFF_FFFF) as u32, &ranges);
            dev.device_sends(&mut session, Port::Laser, t_ns, &scan)?;
        }
        if t_ms % 100 == 70 {
            let mut tags = vec![(ROBOT_TAG, pose.position())];
            if let Some(c) = world.companion() {
                tags.push((COMPANION_TAG, c.position));
            }
            tags.push((GOAL_TAG, world.goal()));
            let lines = dev.dwm.update(&tags);
            dev.device_sends(&mut session, Port::Uwb, t_ns, &lines)?;
        }
    }
    session.finish()?;
    Ok(report)
}

/// The world's truth at `t_ns`: people, companion, goal and the robot, in the world frame.
fn record_truth<W: World, R: Write + Seek>(
    session: &mut Session<R>,
    world: &W,
    robot: rpl_core::Pose,
    t_ns: u64,
) -> Result<(), RigError> {
    let people: Vec<_> = world
        .people()
        .iter()
        .map(|p| topics::cylinder(p.position.x, p.position.y, 0.2, topics::color(0.23, 0.44, 0.83, 0.5)))
        .chain(
            world
                .companion()
                .map(|c| topics::cylinder(c.position.x, c.position.y, 0.2, topics::color(0.94, 0.63, 0.0, 0.5))),
        )
        .chain([topics::cylinder(
            robot.x,
            robot.y,
            0.18,
            topics::color(0.2, 0.7, 0.3, 0.8),
        )])
        .collect();
    let g = world.goal();
    let goal = vec![topics::sphere(g.x, g.y, 0.3, topics::color(0.9, 0.2, 0.2, 0.5))];
    let scene = topics::scene_update(vec![topics::entity(t_ns, "world", "truth", people, goal, vec![])]);
    session.annotate("/sim/truth", &topics::SCENE_UPDATE, t_ns, &scene)?;
    Ok(())
}
