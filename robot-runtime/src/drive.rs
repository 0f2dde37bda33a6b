//! The robot's 10 Hz loop over its three serial ports: what `rpl-robot run` does once its options are read.
//! Every port is opened before anything is sent, so a missing or busy one is an error before anything moves;
//! a reader thread per port timestamps what arrives ([`crate::serial`]); every 100 ms the [`Session`] ticks
//! and its commands go out. Stops from outside the controller (Ctrl-C, a lost or unwritable port) are applied,
//! and recorded, at the next period; the run then ends once its zero command is sent, also when a safety stop
//! came first. A safety stop (a stale input, a bumper, the goal) keeps sending zero until the operator ends the
//! run (Ctrl-C) or a port is lost.

use crate::control::{Controller, Port, StopReason};
use crate::serial::{self, Event};
use crate::session::{self, Session};
use serialport::SerialPort;
use std::collections::HashMap;
use std::io::{Seek, Write};
use std::sync::atomic::{AtomicBool, Ordering};
use std::sync::mpsc;
use std::time::{Duration, Instant};

/// The control period (the paper's 10 Hz).
pub const PERIOD: Duration = Duration::from_millis(100);

/// The devices' serial line rate (all three at 115,200 baud, 8N1).
pub const BAUD: u32 = 115_200;

/// The three devices' ports, open.
pub struct Ports(Vec<(Port, Box<dyn SerialPort>)>);

impl Ports {
    /// Opens the laser's, the base's and the UWB listener's ports, or says which one cannot be opened and why.
    pub fn open(laser: &str, base: &str, uwb: &str) -> Result<Self, String> {
        let mut opened = Vec::new();
        for (p, path) in [(Port::Laser, laser), (Port::Base, base), (Port::Uwb, uwb)] {
            opened.push((p, serial::open(path, BAUD)?));
        }
        Ok(Ports(opened))
    }
}

/// Drives `session` over `ports` at [`PERIOD`] until a stop from outside: `stop` set (Ctrl-C), a lost port or
/// one that cannot be written. `on_stop` is told of every new stop (the time in seconds and the reason) as the
/// controller reports it. The session is left to the caller to finish.
pub fn drive<W: Write + Seek>(
    session: &mut Session<W>,
    ports: Ports,
    stop: &AtomicBool,
    mut on_stop: impl FnMut(f64, &StopReason),
) -> Result<(), String> {
    let start = Instant::now();
    let (tx, rx) = mpsc::channel();
    let mut writers: HashMap<Port, Box<dyn SerialPort>> = HashMap::new();
    for (p, port) in ports.0 {
        let reader = port
            .try_clone()
            .map_err(|e| format!("cannot read the {p:?} port: {e}"))?;
        serial::spawn_reader(reader, p, start, tx.clone());
        writers.insert(p, port);
    }
    let send = |writers: &mut HashMap<Port, Box<dyn SerialPort>>, p: Port, bytes: &[u8]| {
        writers
            .get_mut(&p)
            .map_or(Ok(()), |w| w.write_all(bytes).and_then(|_| w.flush()))
    };
    for (p, bytes) in Controller::startup() {
        let t = start.elapsed().as_nanos() as u64;
        send(&mut writers, p, &bytes).map_err(|e| format!("cannot write to the {p:?} port: {e}"))?;
        session.sent(p, t, &bytes).map_err(|e| e.to_string())?;
        if p == Port::Uwb {
            // The DWM1001 shell wants its two carriage returns within a second, apart from the command.
            std::thread::sleep(Duration::from_millis(300));
        }
    }
    let mut next = start + PERIOD;
    let mut last_reason = None;
    // Stops from outside the loop, applied (and recorded) at the next period.
    let mut external: Option<String> = None;
    loop {
        let now = Instant::now();
        if now < next {
            match rx.recv_timeout(next - now) {
                Ok(Event::Bytes { port, t_ns, bytes }) => {
                    session.received(port, t_ns, &bytes).map_err(|e| e.to_string())?;
                    continue;
                }
                Ok(Event::Lost { port, error }) => {
                    external.get_or_insert(format!("lost the {port:?} port: {error}"));
                }
                Err(mpsc::RecvTimeoutError::Timeout) => {}
                Err(mpsc::RecvTimeoutError::Disconnected) => {
                    external.get_or_insert("every port closed".into());
                }
            }
            if Instant::now() < next {
                continue;
            }
        }
        if stop.load(Ordering::SeqCst) {
            external.get_or_insert("Ctrl-C".into());
        }
        let t_ns = (next - start).as_nanos() as u64;
        // A stop from outside ends the run at this period, whatever stop the controller already keeps (it keeps
        // the first: a robot stopped at its goal or for a stale input stays stopped for that reason).
        let ending = external.take();
        if let Some(why) = &ending {
            session.stop(t_ns, why.clone()).map_err(|e| e.to_string())?;
        }
        let tick = session.tick(t_ns).map_err(|e| e.to_string())?;
        for (p, bytes) in &tick.send {
            if let Err(e) = send(&mut writers, *p, bytes) {
                external.get_or_insert(format!("cannot write to the {p:?} port: {e}"));
            }
        }
        session
            .command_written(start.elapsed().as_nanos() as u64)
            .map_err(|e| e.to_string())?;
        if tick.stopped != last_reason {
            if let Some(why) = &tick.stopped {
                on_stop(session::seconds(t_ns), why);
            }
            last_reason = tick.stopped.clone();
        }
        if let Some(why) = ending {
            if !matches!(tick.stopped, Some(StopReason::External(_))) {
                // Stopped before for another reason: say why the run ends now.
                on_stop(session::seconds(t_ns), &StopReason::External(why));
            }
            return Ok(());
        }
        next += PERIOD;
    }
}
