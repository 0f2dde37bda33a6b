//! `rpl-robot`: the robot's runtime. `run` drives the robot from the three serial devices at 10 Hz (and
//! records the run as MCAP); `replay` feeds a recording through the same pipeline and checks its commands.

use clap::{Parser, Subcommand};
use rpl_core::Point;
use rpl_runtime::control::{Controller, Filter, Goal, Port, Setup, Timeouts};
use rpl_runtime::serial::{self, Event};
use rpl_runtime::session::{self, Session};
use std::io::Write;
use std::path::PathBuf;
use std::process::ExitCode;
use std::sync::atomic::{AtomicBool, Ordering};
use std::sync::{mpsc, Arc};
use std::time::{Duration, Instant};

use rpl_runtime::DEFAULT_POLICY;

#[derive(Parser)]
#[command(
    name = "rpl-robot",
    version,
    about = "rpl on the robot: Hokuyo URG-04LX, Kobuki base, DWM1001 UWB"
)]
struct Cli {
    #[command(subcommand)]
    command: Command,
}

#[derive(Subcommand)]
enum Command {
    /// Drive the robot with the policy at 10 Hz. Stops (and says why) on a stale input, a bumper, cliff or
    /// wheel-drop event, a lost port, the goal, or Ctrl-C.
    Run {
        /// The Hokuyo's port (USB: /dev/ttyACM0).
        #[arg(long)]
        laser: String,
        /// The Kobuki's port (/dev/kobuki or /dev/ttyUSB0).
        #[arg(long)]
        base: String,
        /// The DWM1001 listener's port.
        #[arg(long)]
        uwb: String,
        /// The policy (.rplw); default: the shipped policy, built in (core/policies/distil-seed0.rplw: the
        /// PO-TRPO policy mixed-seed0 on the paper's public training scenes and ORCA in the corridor, imitated).
        #[arg(long)]
        policy: Option<PathBuf>,
        /// The robot's own UWB tag (4 hex digits).
        #[arg(long)]
        robot_tag: String,
        /// The companion's UWB tag; without it the paper's synthesized companion is used (no companion).
        #[arg(long)]
        companion_tag: Option<String>,
        /// The goal's UWB tag ...
        #[arg(long, conflicts_with = "goal")]
        goal_tag: Option<String>,
        /// ... or the goal's UWB-frame coordinates in metres, "x,y".
        #[arg(long)]
        goal: Option<String>,
        /// The robot's heading at start in the UWB frame (degrees, counter-clockwise from the anchors' x axis),
        /// if known: the policy then drives at once; without it the robot first creeps 0.5 m straight ahead
        /// to align odometry with the UWB frame.
        #[arg(long, allow_hyphen_values = true)]
        initial_heading: Option<f32>,
        /// What stands between the policy's command and the motors: `orca` (rpl_core::shield: ORCA among the
        /// tracked people, the companion and the laser's obstacle points, overriding the policy only where its
        /// command would collide within ORCA's horizons), `search` (the receding-horizon search as a predictive
        /// filter, rpl_core::search), `orca-search` (both, ORCA's first; the default) or `none` (the policy
        /// alone, the paper's).
        #[arg(long, value_enum, default_value = "orca-search")]
        filter: Filter,
        /// Record the run as MCAP.
        #[arg(long)]
        record: Option<PathBuf>,
    },
    /// Replay a recording through the same pipeline; with --check, exit 1 unless every command matches.
    Replay {
        file: PathBuf,
        #[arg(long)]
        check: bool,
    },
}

fn main() -> ExitCode {
    match run(Cli::parse()) {
        Ok(code) => code,
        Err(e) => {
            eprintln!("error: {e}");
            ExitCode::FAILURE
        }
    }
}

fn run(cli: Cli) -> Result<ExitCode, String> {
    match cli.command {
        Command::Replay { file, check } => {
            let bytes = std::fs::read(&file).map_err(|e| format!("cannot read {}: {e}", file.display()))?;
            let r = session::replay(&bytes).map_err(|e| format!("{}: {e}", file.display()))?;
            match &r.first_mismatch {
                None => {
                    println!(
                        "{}: {} control periods replayed, every command identical",
                        file.display(),
                        r.ticks
                    );
                    Ok(ExitCode::SUCCESS)
                }
                Some((t, recorded, produced)) => {
                    println!(
                        "{}: first differing command at t = {:.3} s: recorded {recorded:02x?}, replayed {produced:02x?}",
                        file.display(),
                        session::seconds(*t)
                    );
                    Ok(if check { ExitCode::FAILURE } else { ExitCode::SUCCESS })
                }
            }
        }
        Command::Run {
            laser,
            base,
            uwb,
            policy,
            robot_tag,
            companion_tag,
            goal_tag,
            goal,
            initial_heading,
            filter,
            record,
        } => {
            let goal = match (goal_tag, goal) {
                (Some(id), None) => Goal::Tag(id),
                (None, Some(xy)) => {
                    let (x, y) = xy.split_once(',').ok_or("--goal is x,y in metres")?;
                    let f = |s: &str| {
                        s.trim()
                            .parse::<f32>()
                            .map_err(|_| format!("--goal: '{s}' is not a number"))
                    };
                    Goal::Fixed(Point::new(f(x)?, f(y)?))
                }
                _ => return Err("give the goal: --goal-tag ID or --goal x,y".into()),
            };
            let policy_bytes = match &policy {
                Some(p) => std::fs::read(p).map_err(|e| format!("cannot read {}: {e}", p.display()))?,
                None => DEFAULT_POLICY.to_vec(),
            };
            let setup = Setup {
                robot_tag,
                companion_tag,
                goal,
                initial_heading: match initial_heading {
                    Some(d) if !d.is_finite() => return Err("--initial-heading must be a number of degrees".into()),
                    d => d.map(|d| rpl_core::wrap_angle(d.to_radians())),
                },
                filter,
                timeouts: Timeouts::default(),
            };
            // Every port first, so a missing or busy one is an error before anything moves.
            let ports = [
                (Port::Laser, laser, 115_200),
                (Port::Base, base, 115_200),
                (Port::Uwb, uwb, 115_200),
            ];
            let mut opened = Vec::new();
            for (p, path, baud) in ports {
                opened.push((p, serial::open(&path, baud)?));
            }
            let file = match &record {
                Some(path) => Some(std::io::BufWriter::new(
                    std::fs::File::create(path).map_err(|e| format!("cannot create {}: {e}", path.display()))?,
                )),
                None => None,
            };
            let mut session = Session::new(setup, &policy_bytes, file).map_err(|e| e.to_string())?;
            let stop = Arc::new(AtomicBool::new(false));
            {
                let stop = stop.clone();
                ctrlc::set_handler(move || stop.store(true, Ordering::SeqCst)).map_err(|e| e.to_string())?;
            }
            let start = Instant::now();
            let (tx, rx) = mpsc::channel();
            let mut writers = std::collections::HashMap::new();
            for (p, port) in opened {
                let reader = port
                    .try_clone()
                    .map_err(|e| format!("cannot read the {p:?} port: {e}"))?;
                serial::spawn_reader(reader, p, start, tx.clone());
                writers.insert(p, port);
            }
            let send = |writers: &mut std::collections::HashMap<Port, Box<dyn serialport::SerialPort>>,
                        p: Port,
                        bytes: &[u8]| {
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
            let period = Duration::from_millis(100);
            let mut next = start + period;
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
                if let Some(why) = external.take() {
                    session.stop(t_ns, why).map_err(|e| e.to_string())?;
                }
                let tick = session.tick(t_ns).map_err(|e| e.to_string())?;
                for (p, bytes) in &tick.send {
                    if let Err(e) = send(&mut writers, *p, bytes) {
                        external.get_or_insert(format!("cannot write to the {p:?} port: {e}"));
                    }
                }
                if tick.stopped != last_reason {
                    if let Some(why) = &tick.stopped {
                        eprintln!("stopped at t = {:.1} s: {why:?}", session::seconds(t_ns));
                    }
                    last_reason = tick.stopped.clone();
                }
                // A stop from outside ends the run once its zero command is sent; a safety stop keeps sending
                // zero until the operator ends the run.
                if matches!(tick.stopped, Some(rpl_runtime::control::StopReason::External(_))) {
                    break;
                }
                next += period;
            }
            session.finish().map_err(|e| e.to_string())?;
            if let Some(p) = record {
                eprintln!("recorded {}", p.display());
            }
            Ok(ExitCode::SUCCESS)
        }
    }
}
