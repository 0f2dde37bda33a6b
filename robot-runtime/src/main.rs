//! `rpl-robot`: the robot's runtime. `run` drives the robot from the three serial devices at 10 Hz (and
//! records the run as MCAP); `replay` feeds a recording through the same pipeline and checks its commands.

use clap::{Parser, Subcommand};
use rpl_core::Point;
use rpl_runtime::control::{Filter, Goal, Setup, Timeouts};
use rpl_runtime::drive::Ports;
use rpl_runtime::session::{self, Session};
use std::path::{Path, PathBuf};
use std::process::ExitCode;
use std::sync::atomic::{AtomicBool, Ordering};
use std::sync::Arc;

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

// Parsed once at start: the size of a variant does not matter.
#[allow(clippy::large_enum_variant)]
#[derive(Subcommand)]
enum Command {
    /// Drive the robot with the policy at 10 Hz. Stops (and says why) on a stale input, a bumper, cliff or
    /// wheel-drop event, a lost port, the goal, or Ctrl-C.
    Run(RunArgs),
    /// Replay a recording through the same pipeline; with --check, exit 1 unless every command matches.
    Replay {
        file: PathBuf,
        #[arg(long)]
        check: bool,
        /// Then play the recording to Foxglove at its pace on HOST:PORT (Foxglove WebSocket), under Foxglove's
        /// playback controls, from the first viewer's subscription until Ctrl-C. Needs the `live` feature.
        #[arg(long, value_name = "HOST:PORT")]
        live: Option<String>,
        /// With --live: the playback speed (1: as recorded).
        #[arg(long, default_value_t = 1.0, requires = "live")]
        speed: f64,
    },
}

#[derive(clap::Args)]
struct RunArgs {
    /// The Hokuyo's port (USB: /dev/ttyACM0).
    #[arg(long)]
    laser: String,
    /// The Kobuki's port (/dev/kobuki or /dev/ttyUSB0).
    #[arg(long)]
    base: String,
    /// The DWM1001 listener's port.
    #[arg(long)]
    uwb: String,
    /// The policy (.rplw); default: the shipped policy, built in (core/policies/companion-solo-seed0.rplw:
    /// a student of three networks: companion-keeping with a companion, trained behind the filters alone, the
    /// earlier shipped one in the corridor).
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
    /// Stream the run to Foxglove as it runs on HOST:PORT (Foxglove WebSocket; the same topics as the
    /// recording). The loop never waits for a viewer. Needs the `live` feature (`cargo build --release -p
    /// rpl-runtime --features live`).
    #[arg(long, value_name = "HOST:PORT")]
    live: Option<String>,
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
        Command::Replay {
            file,
            check,
            live,
            speed,
        } => {
            let code = replay(&file, check)?;
            match live {
                Some(addr) => live::play(&file, &addr, speed).map(|()| code),
                None => Ok(code),
            }
        }
        Command::Run(args) => drive(args).map(|()| ExitCode::SUCCESS),
    }
}

fn replay(file: &Path, check: bool) -> Result<ExitCode, String> {
    let bytes = std::fs::read(file).map_err(|e| format!("cannot read {}: {e}", file.display()))?;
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

/// The goal from `--goal-tag ID` or `--goal x,y`.
fn goal(tag: Option<String>, xy: Option<String>) -> Result<Goal, String> {
    match (tag, xy) {
        (Some(id), None) => Ok(Goal::Tag(id)),
        (None, Some(xy)) => {
            let (x, y) = xy.split_once(',').ok_or("--goal is x,y in metres")?;
            let f = |s: &str| {
                s.trim()
                    .parse::<f32>()
                    .map_err(|_| format!("--goal: '{s}' is not a number"))
            };
            Ok(Goal::Fixed(Point::new(f(x)?, f(y)?)))
        }
        _ => Err("give the goal: --goal-tag ID or --goal x,y".into()),
    }
}

fn drive(args: RunArgs) -> Result<(), String> {
    let policy_bytes = match &args.policy {
        Some(p) => std::fs::read(p).map_err(|e| format!("cannot read {}: {e}", p.display()))?,
        None => DEFAULT_POLICY.to_vec(),
    };
    let setup = Setup {
        goal: goal(args.goal_tag, args.goal)?,
        robot_tag: args.robot_tag,
        companion_tag: args.companion_tag,
        initial_heading: match args.initial_heading {
            Some(d) if !d.is_finite() => return Err("--initial-heading must be a number of degrees".into()),
            d => d.map(|d| rpl_core::wrap_angle(d.to_radians())),
        },
        filter: args.filter,
        timeouts: Timeouts::default(),
    };
    let ports = Ports::open(&args.laser, &args.base, &args.uwb)?;
    let file = match &args.record {
        Some(path) => Some(std::io::BufWriter::new(
            std::fs::File::create(path).map_err(|e| format!("cannot create {}: {e}", path.display()))?,
        )),
        None => None,
    };
    let viewer = match &args.live {
        Some(addr) => Some(live::serve(addr)?),
        None => None,
    };
    let mut session = Session::with_live(setup, &policy_bytes, file, live::tap(&viewer)).map_err(|e| e.to_string())?;
    let stop = Arc::new(AtomicBool::new(false));
    {
        let stop = stop.clone();
        ctrlc::set_handler(move || stop.store(true, Ordering::SeqCst)).map_err(|e| e.to_string())?;
    }
    rpl_runtime::drive::drive(&mut session, ports, &stop, |t, why| {
        eprintln!("stopped at t = {t:.1} s: {why:?}")
    })?;
    eprintln!("{}", session.timing().summary());
    if let Some(counts) = live::finish(viewer) {
        // What a slow viewer cost it (messages, not commands): recorded beside the run's timing.
        let entries = [("pushed", counts.pushed), ("dropped", counts.dropped)]
            .into_iter()
            .map(|(k, v)| (k.to_owned(), v.to_string()))
            .collect();
        session.metadata("rpl.live", entries).map_err(|e| e.to_string())?;
        eprintln!(
            "live view: {} messages, {} dropped by a full queue",
            counts.pushed, counts.dropped
        );
    }
    session.finish().map_err(|e| e.to_string())?;
    if let Some(p) = args.record {
        eprintln!("recorded {}", p.display());
    }
    Ok(())
}

/// The live view (`--live`): rpl_runtime::live with the `live` feature.
#[cfg(feature = "live")]
use rpl_runtime::live;

/// Without the `live` feature `--live` says how to get it.
#[cfg(not(feature = "live"))]
mod live {
    use std::path::Path;

    const MISSING: &str = "this rpl-robot was built without the live view: build it with `cargo build --release -p rpl-runtime --features live`";

    pub enum Viewer {}

    pub fn serve(_addr: &str) -> Result<Viewer, String> {
        Err(MISSING.into())
    }

    pub fn tap(_viewer: &Option<Viewer>) -> Option<rpl_record::live::Tap> {
        None
    }

    pub fn finish(_viewer: Option<Viewer>) -> Option<rpl_record::live::Counts> {
        None
    }

    pub fn play(_file: &Path, _addr: &str, _speed: f64) -> Result<(), String> {
        Err(MISSING.into())
    }
}
