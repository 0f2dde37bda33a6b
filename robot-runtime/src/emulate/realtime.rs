//! The emulated devices in real time, on pseudo-terminals that a separate `rpl-robot run` opens as it would
//! open the real devices: the robot's own binary, threads, serial ports and clock, against a simulated world.
//!
//! The rig runs its 10 ms schedule ([`super::rig`]) on the wall clock. Bytes nobody reads are dropped after
//! a millisecond, as on a serial line with nothing attached. The world starts moving with the first Base
//! Control command (the runtime is up); the run ends when the world ends the episode, after `max_seconds`,
//! or when `stop` is set, and the pseudo-terminals close with it (the runtime then stops for a lost port).
//! Not deterministic: that is [`super::lockstep`]'s job.

use super::rig::{Devices, Pty, RigError, STEP_MS};
use super::World;
use crate::control::Port;
use crate::session::SessionError;
use serialport::SerialPort;
use std::io::{Read, Write};
use std::sync::atomic::{AtomicBool, Ordering};
use std::time::{Duration, Instant};

/// How a real-time run ended.
#[derive(Clone, Debug, PartialEq)]
pub struct Served {
    /// Seconds from the start of serving.
    pub seconds: f64,
    /// Seconds until the world started (the runtime's first Base Control).
    pub world_started: Option<f64>,
    pub world_end: Option<String>,
    /// The nearest any pedestrian came to the robot (m).
    pub nearest_person: f32,
    /// The robot's final distance to the goal (m).
    pub goal_distance: f32,
}

/// Serves `world` in real time (its truth, each control period, to a live view if `live` is given); `ready`
/// is given the laser's, the base's and the UWB listener's port paths
/// once they exist.
pub fn serve<W: World>(
    world: &mut W,
    seed: u64,
    uwb_sigma: f32,
    max_seconds: f64,
    stop: &AtomicBool,
    live: Option<rpl_record::live::Tap>,
    ready: impl FnOnce(&[String; 3]),
) -> Result<Served, RigError> {
    // The world's truth for a viewer, on the serving clock (ns since the start); no file.
    let mut truth = rpl_record::Recorder::<std::io::Cursor<Vec<u8>>>::open(None, live).map_err(SessionError::from)?;
    let mut ptys = Pty::three()?;
    for p in ptys.iter_mut() {
        p.device
            .set_timeout(Duration::from_millis(1))
            .map_err(|e| RigError::Pty(e.to_string()))?;
    }
    ready(&[ptys[0].path.clone(), ptys[1].path.clone(), ptys[2].path.clone()]);
    let mut devices = Devices::new(world, seed, uwb_sigma);
    let ports = [Port::Laser, Port::Base, Port::Uwb];
    let start = Instant::now();
    let mut served = Served {
        seconds: 0.0,
        world_started: None,
        world_end: None,
        nearest_person: f32::INFINITY,
        goal_distance: world.start().position().distance(world.goal()),
    };
    let mut buf = [0u8; 4096];
    let mut next = start;
    while !stop.load(Ordering::SeqCst) && start.elapsed().as_secs_f64() < max_seconds {
        next += Duration::from_millis(STEP_MS);
        // What the runtime sent since the last step, answered at once.
        for (pty, &port) in ptys.iter_mut().zip(&ports) {
            loop {
                match pty.device.read(&mut buf) {
                    Ok(0) => break,
                    Ok(n) => {
                        let reply = devices.receive(port, &buf[..n]);
                        send(pty, port, &reply)?;
                    }
                    Err(e) if matches!(e.kind(), std::io::ErrorKind::TimedOut | std::io::ErrorKind::WouldBlock) => {
                        break
                    }
                    Err(e) if e.kind() == std::io::ErrorKind::Interrupted => {}
                    Err(e) if nobody_attached(&e) => break,
                    Err(error) => return Err(RigError::Io { port, error }),
                }
            }
        }
        if !devices.world_started() && devices.base_commanded() {
            devices.start_world();
            served.world_started = Some(start.elapsed().as_secs_f64());
        }
        let step = devices.advance(world);
        for (port, bytes) in &step.sends {
            send(&mut ptys[*port as usize], *port, bytes)?;
        }
        if step.period {
            let pose = devices.robot();
            for p in world.people() {
                served.nearest_person = served.nearest_person.min(pose.position().distance(p.position));
            }
            served.goal_distance = pose.position().distance(world.goal());
            if let Some(r) = truth.as_mut() {
                let t_ns = start.elapsed().as_nanos() as u64;
                r.write(
                    "/sim/truth",
                    &rpl_record::SCENE_UPDATE,
                    t_ns,
                    &super::lockstep::truth(world, pose, t_ns),
                )
                .map_err(SessionError::from)?;
            }
        }
        if let Some(why) = step.world_end {
            if let Some(r) = truth.as_mut() {
                let t_ns = start.elapsed().as_nanos() as u64;
                let end = serde_json::json!({ "timestamp": rpl_record::time(t_ns), "reason": why });
                r.write("/sim/end", &rpl_record::STOP, t_ns, &end)
                    .map_err(SessionError::from)?;
            }
            served.world_end = Some(why);
            break;
        }
        let now = Instant::now();
        if next > now {
            std::thread::sleep(next - now);
        }
    }
    served.seconds = start.elapsed().as_secs_f64();
    Ok(served)
}

/// A pty master reads and writes EIO while no one holds its slave open: no runtime attached yet (or any more).
fn nobody_attached(e: &std::io::Error) -> bool {
    e.raw_os_error() == Some(nix::libc::EIO)
}

/// Writes a device's bytes; what the terminal cannot take within the port's 1 ms timeout is dropped (no one
/// is reading), as a serial line drops what nobody receives.
fn send(pty: &mut Pty, port: Port, bytes: &[u8]) -> Result<(), RigError> {
    if bytes.is_empty() {
        return Ok(());
    }
    match pty.device.write_all(bytes).and_then(|_| pty.device.flush()) {
        Ok(()) => Ok(()),
        Err(e) if matches!(e.kind(), std::io::ErrorKind::TimedOut | std::io::ErrorKind::WouldBlock) => Ok(()),
        Err(e) if nobody_attached(&e) => Ok(()),
        Err(error) => Err(RigError::Io { port, error }),
    }
}
