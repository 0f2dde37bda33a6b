//! The whole runtime against the three emulated devices, through real serial I/O on a simulated clock.
//!
//! Each device is a pseudo-terminal pair: the emulator writes the device's bytes on the master side, the
//! runtime opens the slave side by its path with [`crate::serial::open`] as it opens a real port, and the
//! [`Session`] (controller and recording) gets every byte the way `rpl-robot run` gives it. The clock is
//! simulated so that a scenario is a pure function of the world, the policy and the seed: after writing a
//! device's bytes the rig reads them back on the other side before the clock moves on, and each message is
//! given its scheduled time ([`super::rig`]); the control period runs at each 100 ms boundary, right after
//! the world's step. A run is therefore reproducible bit for bit, and as fast as the CPU allows.
//!
//! The world holds still until the runtime's policy takes over (its first observation): until every device
//! has answered, the people stand where the episode starts them and nothing is judged; a real companion
//! waits the same way. The runtime is told the robot's initial heading (`--initial-heading`), so it needs no
//! alignment creep.

use super::rig::{Devices, Pty, RigError, COMPANION_TAG, GOAL_TAG, ROBOT_TAG, SCAN_AT_MS};
use super::World;
use crate::control::{Controller, Filter, Goal, Port, Setup, StopReason, Timeouts, Truth};
use crate::session::Session;
use rpl_core::Point;
use rpl_record as topics;
use serde_json::json;
use serialport::SerialPort;
use std::io::{Read, Seek, Write};
use std::time::{Duration, Instant};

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
    /// What stands between the policy and the motors ([`crate::control::Setup::filter`]).
    pub filter: Filter,
    /// What the safety filters see: the runtime's perception, or (research) the world's truth.
    pub filters_see: FiltersSee,
    /// Research: measure the tracker against the truth every period ([`Report::track_errors`]).
    pub measure_tracks: bool,
    /// Faults injected between the devices and the runtime (the soak; empty: none), on the devices' clock
    /// from the world's start.
    pub faults: Vec<super::faults::Fault>,
    /// A live view's queue: every recorded message also goes there (`rpl-tools sim --live`).
    pub live: Option<rpl_record::live::Tap>,
    /// Hold each control period until its simulated time has come on the wall clock at this speed (simulated
    /// seconds per second; for a live view). None: as fast as the CPU allows. The run's bits do not change.
    pub pace: Option<f64>,
}

/// What the runtime's safety filters are told of the people in an emulated run.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, clap::ValueEnum)]
pub enum FiltersSee {
    /// What the leg tracker and the UWB report (as on the robot).
    #[default]
    Tracker,
    /// Research ([`Controller::filters_see`]): the true people within the pedestrian detector's field of view
    /// and range (an ideal tracker), and the true companion.
    TruthInView,
    /// Research: every true person all around, and the true companion.
    TruthAllAround,
    /// Research: the tracker's people and companion, each with the true velocity of the person it follows.
    TrueVelocities,
    /// Research: as `TruthInView`, and the policy's observation takes the true people in view too.
    TruthInViewForThePolicyToo,
}

/// How an emulated run went.
#[derive(Clone, Debug, PartialEq)]
pub struct Report {
    /// Simulated seconds until the robot stopped.
    pub seconds: f64,
    pub ticks: u64,
    /// Simulated seconds until the policy took over (the devices' start-up).
    pub warm_up: f64,
    /// Why the simulated world ended the episode, if it did.
    pub world_end: Option<String>,
    /// Why the runtime stopped the robot.
    pub stop: Option<StopReason>,
    /// The nearest any person (companion excluded) came to the robot's centre (m).
    pub nearest_person: f32,
    /// The robot's final distance to the goal (m).
    pub goal_distance: f32,
    /// At every control period, each confirmed track of the runtime's tracker with a true person (companion
    /// included) within [`Truth::MATCH`]: the scans it has been detected in, the true person's speed and the
    /// error of the track's velocity (m/s; research, with [`Options::measure_tracks`], `rpl-tools sim
    /// --track-errors`; empty otherwise).
    pub track_errors: Vec<TrackError>,
    /// The faults that took effect ([`Options::faults`]), at the devices' time they did.
    pub faults: Vec<super::faults::Fault>,
    /// When the world started moving (ms on the devices' clock; faults count from there).
    pub world_start_ms: Option<u64>,
}

/// A confirmed track's velocity against its person's ([`Report::track_errors`]).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct TrackError {
    pub hits: u32,
    pub speed: f32,
    pub velocity_error: f32,
    pub position_error: f32,
}

/// One device's pseudo-terminal with the runtime's side opened as a serial port.
struct Link {
    port: Port,
    pty: Pty,
    host: Box<dyn SerialPort>,
}

impl Link {
    fn open(port: Port) -> Result<Link, RigError> {
        let pty = Pty::open()?;
        let host = crate::serial::open(&pty.path, 115_200).map_err(RigError::Pty)?;
        Ok(Link { port, pty, host })
    }

    /// Device → runtime: what the runtime's side read.
    fn pass_to_host(&mut self, bytes: &[u8]) -> Result<Vec<u8>, RigError> {
        pass(&mut self.pty.device, &mut *self.host, bytes).map_err(|error| RigError::Io { port: self.port, error })
    }

    /// Runtime → device.
    fn pass_to_device(&mut self, bytes: &[u8]) -> Result<Vec<u8>, RigError> {
        pass(&mut *self.host, &mut self.pty.device, bytes).map_err(|error| RigError::Io { port: self.port, error })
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

/// The devices on their links, and the session they talk to.
struct Bench<W: Write + Seek> {
    links: [Link; 3],
    devices: Devices,
    session: Session<W>,
}

impl<W: Write + Seek> Bench<W> {
    /// Bytes the runtime sends on `port` at `t_ns`: through the terminal to the device, whose answer comes
    /// back a millisecond later.
    fn host_sends(&mut self, port: Port, t_ns: u64, bytes: &[u8]) -> Result<(), RigError> {
        let got = self.links[port as usize].pass_to_device(bytes)?;
        let reply = self.devices.receive(port, &got);
        self.device_sends(port, t_ns + MS, &reply)
    }

    /// Bytes a device sends: through the terminal to the runtime at `t_ns`.
    fn device_sends(&mut self, port: Port, t_ns: u64, bytes: &[u8]) -> Result<(), RigError> {
        if bytes.is_empty() {
            return Ok(());
        }
        let got = self.links[port as usize].pass_to_host(bytes)?;
        self.session.received(port, t_ns, &got)?;
        Ok(())
    }
}

/// The runtime's set-up for an emulated world: the rig's tags, and the robot's true initial heading.
pub fn setup<W: World>(world: &W, filter: Filter) -> Setup {
    Setup {
        robot_tag: ROBOT_TAG.into(),
        companion_tag: world.companion().map(|_| COMPANION_TAG.into()),
        goal: Goal::Tag(GOAL_TAG.into()),
        // The operator places the robot and tells the runtime which way it faces.
        initial_heading: Some(world.start().phi),
        filter,
        timeouts: Timeouts::default(),
    }
}

/// Runs the runtime against the emulated devices in `world` until the world ends the episode, the runtime
/// stops the robot, or `options.max_seconds`; records the run to `record` (replayable by `rpl-robot replay`,
/// with the world's truth on `/sim/truth`).
pub fn run<W: World, R: Write + Seek>(world: &mut W, options: &Options, record: Option<R>) -> Result<Report, RigError> {
    run_timed(world, options, record).map(|(report, _)| report)
}

/// [`run`], and the timing of its control periods (wall clock: the compute only, no serial latency in
/// lockstep; the control period's bench, `rpl-tools`' `control_period`).
pub fn run_timed<W: World, R: Write + Seek>(
    world: &mut W,
    options: &Options,
    record: Option<R>,
) -> Result<(Report, crate::timing::Timing), RigError> {
    // Port as usize indexes `links`: keep the order of the enum.
    let links = [
        Link::open(Port::Laser)?,
        Link::open(Port::Base)?,
        Link::open(Port::Uwb)?,
    ];
    let start = world.start();
    let mut bench = Bench {
        links,
        devices: Devices::new(world, options.seed, options.uwb_sigma),
        session: Session::with_live(
            setup(world, options.filter),
            &options.policy,
            record,
            options.live.clone(),
        )?,
    };
    let paced_from = Instant::now();
    // Foxglove relates the world (truth) and odometry (the robot's belief) frames through the start pose.
    bench.session.annotate(
        "/tf",
        &topics::FRAME_TRANSFORM,
        0,
        &json!({ "timestamp": topics::time(0), "parent_frame_id": "world", "child_frame_id": "odom",
            "translation": { "x": start.x, "y": start.y, "z": 0.0 },
            "rotation": topics::pose(0.0, 0.0, start.phi)["orientation"].clone() }),
    )?;
    for (port, bytes) in Controller::startup() {
        bench.session.sent(port, 0, &bytes)?;
        bench.host_sends(port, 0, &bytes)?;
    }
    let mut report = Report {
        seconds: 0.0,
        ticks: 0,
        warm_up: 0.0,
        world_end: None,
        stop: None,
        nearest_person: f32::INFINITY,
        goal_distance: start.position().distance(world.goal()),
        track_errors: Vec::new(),
        faults: Vec::new(),
        world_start_ms: None,
    };
    let max_ms = (options.max_seconds.max(0.0) * 1000.0) as u64;
    let mut injector = super::faults::Injector::new(Vec::new(), options.seed);
    loop {
        if report.world_start_ms.is_some() {
            // The faults are scheduled from the world's start; the injector runs on the devices' clock. Each is
            // recorded on `/sim/fault` as it takes effect, so the recording explains the stop it causes.
            let before = injector.applied.len();
            injector.advance(bench.devices.t_ms() + 10);
            for f in &injector.applied[before..] {
                let t_ns = (f.at_ms.max(bench.devices.t_ms()) + injector.clock_offset_ms()) * MS;
                bench.session.annotate(
                    "/sim/fault",
                    &topics::FAULT,
                    t_ns,
                    &json!({ "timestamp": topics::time(t_ns), "fault": format!("{:?}", f.kind) }),
                )?;
            }
            if let Some(beams) = injector.take_laser_errors() {
                bench.devices.corrupt_next_scan(beams);
            }
        }
        let step = bench.devices.advance(world);
        // The runtime's clock: the devices' plus any jump injected.
        let t_ns = (step.t_ms + injector.clock_offset_ms()) * MS;
        let pose = bench.devices.robot();
        if step.period {
            if let Some(why) = step.world_end {
                bench.session.annotate(
                    "/sim/end",
                    &topics::STOP,
                    t_ns,
                    &json!({ "timestamp": topics::time(t_ns), "reason": why }),
                )?;
                bench
                    .session
                    .stop(t_ns, format!("the simulated world ended the episode: {why}"))?;
                report.world_end = Some(why);
            } else if step.t_ms >= max_ms {
                bench.session.stop(t_ns, "the emulated run's time limit".into())?;
            } else if let Some(port) = injector.take_lost() {
                // As `drive` does when a port's reader thread reports it lost.
                bench.session.stop(t_ns, super::faults::lost(port))?;
            }
            record_truth(&mut bench.session, world, pose, t_ns)?;
            for p in world.people() {
                report.nearest_person = report.nearest_person.min(pose.position().distance(p.position));
            }
            if options.filters_see != FiltersSee::Tracker {
                // The odometry frame is the world's seen from the start pose (the emulated base's odometry
                // is exact but for its encoders' resolution).
                let local = |w: super::Walker| rpl_core::tracking::Tracked {
                    position: start.to_local(w.position),
                    velocity: start.to_own_frame(w.velocity),
                };
                // The emulated episodes run with the paper's Params (`rpl-tools sim`), its detector's view.
                let params = rpl_core::Params::PAPER;
                let people = world
                    .people()
                    .into_iter()
                    .filter(|w| {
                        !matches!(
                            options.filters_see,
                            FiltersSee::TruthInView | FiltersSee::TruthInViewForThePolicyToo
                        ) || params.sees_pedestrian(pose.polar_of(w.position))
                    })
                    .map(local);
                let companion = world.companion().map(local);
                bench.session.controller.filters_see(match options.filters_see {
                    FiltersSee::TrueVelocities => Truth::Velocities(people.chain(companion).collect()),
                    FiltersSee::TruthInViewForThePolicyToo => Truth::Everything(people.collect(), companion),
                    _ => Truth::People(people.collect(), companion),
                });
            }
            if let Some(speed) = options.pace.filter(|s| *s > 0.0 && s.is_finite()) {
                let due = paced_from + Duration::from_secs_f64(step.t_ms as f64 / 1000.0 / speed);
                std::thread::sleep(due.saturating_duration_since(Instant::now()));
            }
            let tick = bench.session.tick(t_ns)?;
            if options.measure_tracks {
                measure_tracks(&bench.session.controller, world, start, &mut report.track_errors);
            }
            report.ticks += 1;
            if !bench.devices.world_started() && tick.observation.is_some() {
                bench.devices.start_world();
                report.warm_up = step.t_ms as f64 / 1000.0;
                report.world_start_ms = Some(step.t_ms);
                let faults = options
                    .faults
                    .iter()
                    .map(|f| super::faults::Fault {
                        at_ms: f.at_ms + step.t_ms,
                        kind: f.kind.clone(),
                    })
                    .collect();
                injector = super::faults::Injector::new(faults, options.seed);
            }
            for (port, bytes) in &tick.send {
                bench.host_sends(*port, t_ns, bytes)?;
            }
            if tick.stopped.is_some() {
                report.stop = tick.stopped;
                report.seconds = step.t_ms as f64 / 1000.0;
                report.goal_distance = pose.position().distance(world.goal());
                break;
            }
        }
        // In the devices' order (without faults, exactly what they sent), then what a delay releases on a port
        // that sent nothing now.
        for (port, bytes) in &step.sends {
            for chunk in injector.pass(*port, step.t_ms, bytes) {
                bench.device_sends(*port, t_ns, &chunk)?;
            }
        }
        for port in [Port::Laser, Port::Base, Port::Uwb] {
            if step.sends.iter().all(|(p, _)| *p != port) {
                for chunk in injector.release(port, step.t_ms) {
                    bench.device_sends(port, t_ns, &chunk)?;
                }
            }
        }
    }
    report.faults = std::mem::take(&mut injector.applied);
    let timing = bench.session.timing().clone();
    bench.session.finish()?;
    Ok((report, timing))
}

/// Each confirmed track of `controller` with a true person within [`Truth::MATCH`] of it, against that person
/// ([`Report::track_errors`]; odometry frame = the world seen from `start`).
fn measure_tracks<W: World>(controller: &Controller, world: &W, start: rpl_core::Pose, out: &mut Vec<TrackError>) {
    // The tracks are as of their scan, sent at SCAN_AT_MS of the period before: the truth walked back by the
    // scan's age.
    let age = (100 - SCAN_AT_MS) as f32 / 1000.0;
    let truth: Vec<super::Walker> = world.people().into_iter().chain(world.companion()).collect();
    for t in controller.people().iter().filter(|t| t.confirmed()) {
        let at = start.to_world(t.position());
        let nearest = truth
            .iter()
            .map(|w| {
                let then = Point::new(w.position.x - age * w.velocity.x, w.position.y - age * w.velocity.y);
                (then.distance(at), w.velocity)
            })
            .min_by(|a, b| a.0.total_cmp(&b.0));
        if let Some((d, v)) = nearest.filter(|n| n.0 <= Truth::MATCH) {
            out.push(TrackError {
                hits: t.hits(),
                speed: libm::hypotf(v.x, v.y),
                velocity_error: t.velocity().distance(start.to_own_frame(v)),
                position_error: d,
            });
        }
    }
}

/// The world's truth at `t_ns` on `/sim/truth`.
fn record_truth<W: World, R: Write + Seek>(
    session: &mut Session<R>,
    world: &W,
    robot: rpl_core::Pose,
    t_ns: u64,
) -> Result<(), RigError> {
    session.annotate("/sim/truth", &topics::SCENE_UPDATE, t_ns, &truth(world, robot, t_ns))?;
    Ok(())
}

/// The world's truth at `t_ns` (a SceneUpdate): people, companion, goal and the robot, in the world frame.
pub(super) fn truth<W: World>(world: &W, robot: rpl_core::Pose, t_ns: u64) -> serde_json::Value {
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
    topics::scene_update(vec![topics::entity(t_ns, "world", "truth", people, goal, vec![])])
}
