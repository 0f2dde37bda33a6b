//! The rpl-tools command line.

use clap::{Parser, Subcommand, ValueEnum};
use rpl_tools::bake::{self, Format};
use std::path::PathBuf;
use std::process::ExitCode;

#[derive(Parser)]
#[command(name = "rpl-tools", version, about = "rpl operator and firmware tools")]
struct Cli {
    #[command(subcommand)]
    command: Command,
}

#[derive(Clone, Copy, ValueEnum)]
enum FormatArg {
    F32,
    Q15,
}

#[derive(Subcommand)]
enum Command {
    /// Bake a .rplw policy into Rust source with static weight arrays (exact bits), Params and checksum.
    Bake {
        policy: PathBuf,
        #[arg(long)]
        out: PathBuf,
        #[arg(long, value_enum, default_value = "f32")]
        format: FormatArg,
    },
    /// Decode a raw byte capture of a device: one JSON object per message and line.
    Decode {
        #[arg(value_enum)]
        device: Device,
        file: PathBuf,
        /// JSON lines (the only output format; the flag is accepted for scripts that pass it).
        #[arg(long)]
        json: bool,
        /// Kobuki: the capture is of packets sent to the base (commands), not of its feedback.
        #[arg(long)]
        commands: bool,
    },
    /// Flash and static RAM use of a firmware ELF (thumbv7m), against a budget.
    FirmwareSize {
        elf: PathBuf,
        /// Flash available (bytes); the default is the Kobuki controller class's 512 KiB.
        #[arg(long, default_value_t = 512 * 1024)]
        flash: u64,
        #[arg(long, default_value_t = 64 * 1024)]
        ram: u64,
    },
    /// Instructions per policy step of a firmware ELF (tools/firmware) on qemu's Cortex-M3, from qemu's
    /// instruction trace, and its deepest stack use. Needs qemu-system-arm.
    FirmwareInstructions {
        elf: PathBuf,
        /// Policy steps to measure (the first starts from a zero state).
        #[arg(long, default_value_t = 3)]
        steps: usize,
    },
    /// MCAP recordings.
    Mcap {
        #[command(subcommand)]
        command: McapCommand,
    },
    /// Run the robot's runtime against emulated URG-04LX, Kobuki and DWM1001 devices (pseudo-terminals) in
    /// an episode of the simulator, on a simulated clock; the recording replays with `rpl-robot replay`.
    #[cfg(feature = "sim")]
    Sim {
        /// `corridor` (embedded, no data needed) or a recorded scene (eth, hotel, zara01, ...).
        #[arg(long, default_value = "corridor")]
        scene: String,
        /// The crowd data directory (for the recorded scenes).
        #[arg(long, env = "RPL_DATA_DIR")]
        data: Option<PathBuf>,
        /// The policy (.rplw); default: the one built into rpl-robot.
        #[arg(long)]
        policy: Option<PathBuf>,
        #[arg(long, value_enum, default_value = "mixed")]
        mode: rpl_train::scene::Mode,
        #[arg(long, value_enum, default_value = "capped-at-robot-limit")]
        pace: rpl_train::sim::companion::CompanionPace,
        #[arg(long, value_enum, default_value = "leave")]
        group_mates: rpl_train::scene::GroupMates,
        /// Pedestrians replayed as recorded (the paper's) or reacting to the robot.
        #[arg(long, value_enum, default_value = "replay")]
        pedestrians: rpl_train::sim::crowd::Pedestrians,
        #[arg(long, default_value_t = 1)]
        seed: u64,
        /// Which episode of the seed (numbered as by `rpl-train sim`).
        #[arg(long, default_value_t = 0)]
        episode: u64,
        /// The DWM1001's position noise (m per axis).
        #[arg(long, default_value_t = 0.05)]
        uwb_sigma: f32,
        /// What stands between the policy and the motors, as `rpl-robot run --filter`.
        #[arg(long, value_enum, default_value = "orca-search")]
        filter: rpl_runtime::control::Filter,
        /// What the runtime's safety filters see: what its leg tracker and UWB report (as on the robot), or
        /// (research) the emulated world's true people in the detector's view or all around and the true
        /// companion, or the tracker's tracks with true velocities; the policy sees the tracker's but for
        /// `truth-in-view-for-the-policy-too`.
        #[arg(long, value_enum, default_value = "tracker")]
        filters_see: rpl_runtime::emulate::lockstep::FiltersSee,
        /// Append the runtime's track errors to this CSV file (research): per control period and confirmed
        /// track near a true person, `hits,speed,velocity_error,position_error` (scans, m/s, m/s, m).
        #[arg(long, conflicts_with = "serve")]
        track_errors: Option<PathBuf>,
        /// Record the run (MCAP: raw bytes of every port, decoded topics, the world's truth on /sim/truth).
        #[arg(long, conflicts_with = "serve")]
        record: Option<PathBuf>,
        /// Draw the run as SVG (the robot's true path among the people, like the paper's Fig. 4).
        #[arg(long, conflicts_with = "serve")]
        plot: Option<PathBuf>,
        /// Serve the emulated devices in real time on pseudo-terminals for a separate `rpl-robot run` (the
        /// command to give it is printed), until the world ends the episode or Ctrl-C.
        #[arg(long)]
        serve: bool,
    },
    /// Policy files.
    Weights {
        #[command(subcommand)]
        command: WeightsCommand,
    },
}

#[derive(Clone, Copy, ValueEnum)]
enum Device {
    Hokuyo,
    Kobuki,
    Uwb,
}

#[derive(Subcommand)]
enum McapCommand {
    /// Channels, message counts, time span, metadata and attachments (JSON); a killed run's file is read up
    /// to its last complete chunk.
    Info { file: PathBuf },
    /// One topic's messages as JSON lines.
    Dump { file: PathBuf, topic: String },
}

#[derive(Subcommand)]
enum WeightsCommand {
    /// Sizes, Params, metadata and checksum status of a .rplw file (JSON). Exits 1 when the file is invalid.
    Info { file: PathBuf },
    /// The Q15 policy's action error against the f32 policy over the /observation sequences of recordings
    /// (one episode per file), as JSON: mean and maximum |Δv_T| (m/s) and |Δv_R| (rad/s).
    Q15Error {
        policy: PathBuf,
        #[arg(required = true)]
        recordings: Vec<PathBuf>,
    },
}

fn run(cli: Cli) -> Result<(), String> {
    match cli.command {
        Command::Bake { policy, out, format } => {
            let bytes = std::fs::read(&policy).map_err(|e| format!("cannot read {}: {e}", policy.display()))?;
            let name = policy
                .file_name()
                .map(|n| n.to_string_lossy().into_owned())
                .unwrap_or_default();
            let format = match format {
                FormatArg::F32 => Format::F32,
                FormatArg::Q15 => Format::Q15,
            };
            let src = bake::bake(&bytes, &name, format).map_err(|e| format!("{}: {e}", policy.display()))?;
            std::fs::write(&out, src).map_err(|e| format!("cannot write {}: {e}", out.display()))?;
            eprintln!("baked {} into {}", policy.display(), out.display());
            Ok(())
        }
        Command::FirmwareSize { elf, flash, ram } => {
            let bytes = std::fs::read(&elf).map_err(|e| format!("cannot read {}: {e}", elf.display()))?;
            let u = rpl_tools::elf::usage(&bytes).map_err(|e| format!("{}: {e}", elf.display()))?;
            emit(&format!(
                "flash {} of {flash} bytes ({:.1}%), static RAM {} of {ram} bytes ({:.1}%), plus the stack",
                u.flash,
                100.0 * u.flash as f64 / flash as f64,
                u.ram,
                100.0 * u.ram as f64 / ram as f64
            ));
            if u.flash > flash || u.ram > ram {
                return Err("the firmware does not fit".into());
            }
            Ok(())
        }
        Command::FirmwareInstructions { elf, steps } => {
            let p = rpl_tools::firmware::profile(&elf, steps)?;
            let max = p.step_instructions.iter().copied().max().unwrap_or(0);
            emit(&format!(
                "{}: {} policy, instructions per step {:?}; at most {max}, at least {:.1} ms at 72 MHz; deepest stack {} bytes",
                elf.display(),
                p.format,
                p.step_instructions,
                max as f64 / 72e3,
                p.stack_bytes
            ));
            Ok(())
        }
        Command::Mcap { command } => match command {
            McapCommand::Info { file } => {
                let bytes = std::fs::read(&file).map_err(|e| format!("cannot read {}: {e}", file.display()))?;
                let v = rpl_tools::mcapinfo::info(&bytes);
                emit(&serde_json::to_string_pretty(&v).map_err(|e| e.to_string())?.to_string());
                if v["status"] == "invalid" {
                    return Err(format!("{} is not an MCAP file", file.display()));
                }
                Ok(())
            }
            McapCommand::Dump { file, topic } => {
                let bytes = std::fs::read(&file).map_err(|e| format!("cannot read {}: {e}", file.display()))?;
                for v in rpl_tools::mcapinfo::dump(&bytes, &topic).map_err(|e| format!("{}: {e}", file.display()))? {
                    emit(&format!("{v}"));
                }
                Ok(())
            }
        },
        Command::Decode {
            device,
            file,
            json: _,
            commands,
        } => {
            let bytes = std::fs::read(&file).map_err(|e| format!("cannot read {}: {e}", file.display()))?;
            let values = match device {
                Device::Hokuyo => rpl_tools::decode::hokuyo(&bytes),
                Device::Kobuki => rpl_tools::decode::kobuki(&bytes, commands),
                Device::Uwb => rpl_tools::decode::dwm(&bytes),
            };
            for v in values {
                emit(&format!("{v}"));
            }
            Ok(())
        }
        #[cfg(feature = "sim")]
        Command::Sim {
            scene,
            data,
            policy,
            mode,
            pace,
            group_mates,
            pedestrians,
            seed,
            episode,
            uwb_sigma,
            filter,
            filters_see,
            track_errors,
            record,
            plot,
            serve,
        } => {
            let policy_bytes = match &policy {
                Some(p) => std::fs::read(p).map_err(|e| format!("cannot read {}: {e}", p.display()))?,
                None => rpl_core::SHIPPED_POLICY.to_vec(),
            };
            let scenario = rpl_tools::robot_sim::Scenario {
                scene,
                data: data.as_deref(),
                config: rpl_train::scene::EpisodeConfig {
                    mode,
                    pace,
                    group_mates,
                    pedestrians,
                    ..Default::default()
                },
                seed,
                episode,
                policy: &policy_bytes,
                uwb_sigma,
                filter,
                filters_see,
                measure_tracks: track_errors.is_some(),
            };
            if serve {
                let stop = std::sync::Arc::new(std::sync::atomic::AtomicBool::new(false));
                let flag = stop.clone();
                ctrlc::set_handler(move || flag.store(true, std::sync::atomic::Ordering::SeqCst))
                    .map_err(|e| e.to_string())?;
                let served = rpl_tools::robot_sim::serve(&scenario, &stop, |cmd| {
                    emit(&format!("emulated devices ready; drive them with:\n  {cmd}"));
                })?;
                emit(&format!(
                    "{} episode {episode} (seed {seed}), real time: {:.1} s; world started at {}; world: {}; nearest pedestrian {:.2} m; goal {:.2} m away at the end",
                    scenario.scene,
                    served.seconds,
                    served.world_started.map_or("never (no Base Control arrived)".into(), |t| format!("{t:.1} s")),
                    served.world_end.as_deref().unwrap_or("still running"),
                    served.nearest_person,
                    served.goal_distance
                ));
                return Ok(());
            }
            let file = match &record {
                Some(path) => Some(std::io::BufWriter::new(
                    std::fs::File::create(path).map_err(|e| format!("cannot create {}: {e}", path.display()))?,
                )),
                None => None,
            };
            let (r, svg) = rpl_tools::robot_sim::run(&scenario, file)?;
            if let Some(p) = &plot {
                std::fs::write(p, svg).map_err(|e| format!("cannot write {}: {e}", p.display()))?;
            }
            if let Some(path) = &track_errors {
                use std::io::Write as _;
                let mut f = std::fs::OpenOptions::new()
                    .create(true)
                    .append(true)
                    .open(path)
                    .map_err(|e| format!("cannot open {}: {e}", path.display()))?;
                let lines: String = r
                    .track_errors
                    .iter()
                    .map(|e| {
                        format!(
                            "{},{:.3},{:.3},{:.3}\n",
                            e.hits, e.speed, e.velocity_error, e.position_error
                        )
                    })
                    .collect();
                f.write_all(lines.as_bytes())
                    .map_err(|e| format!("cannot write {}: {e}", path.display()))?;
            }
            emit(&format!(
                "{} episode {episode} (seed {seed}): {:.1} s ({:.1} s device start-up), {} control periods; world: {}; runtime: {}; nearest pedestrian {:.2} m; goal {:.2} m away at the end",
                scenario.scene,
                r.seconds,
                r.warm_up,
                r.ticks,
                r.world_end.as_deref().unwrap_or("still running"),
                r.stop.map_or("running".to_string(), |s| format!("{s:?}")),
                r.nearest_person,
                r.goal_distance
            ));
            if let Some(p) = record {
                eprintln!(
                    "recorded {} (check: rpl-robot replay {} --check)",
                    p.display(),
                    p.display()
                );
            }
            Ok(())
        }
        Command::Weights {
            command: WeightsCommand::Q15Error { policy, recordings },
        } => {
            let bytes = std::fs::read(&policy).map_err(|e| format!("cannot read {}: {e}", policy.display()))?;
            let mut w = Box::new(rpl_core::PolicyWeights::zeroed());
            rpl_core::rplw::decode(&bytes, &mut w).map_err(|e| format!("{}: {e}", policy.display()))?;
            let mut episodes = Vec::new();
            for r in &recordings {
                let rec = std::fs::read(r).map_err(|e| format!("cannot read {}: {e}", r.display()))?;
                episodes.push(rpl_tools::quant::observations(&rec).map_err(|e| format!("{}: {e}", r.display()))?);
            }
            let e = rpl_tools::quant::compare(&w, &episodes);
            if e.steps == 0 {
                return Err("the recordings hold no /observation messages".into());
            }
            emit(&serde_json::to_string_pretty(&e.to_json()).map_err(|e| e.to_string())?);
            Ok(())
        }
        Command::Weights {
            command: WeightsCommand::Info { file },
        } => {
            let bytes = std::fs::read(&file).map_err(|e| format!("cannot read {}: {e}", file.display()))?;
            let v = rpl_tools::info::describe(&bytes);
            emit(&serde_json::to_string_pretty(&v).map_err(|e| e.to_string())?.to_string());
            if v["status"] == "ok" {
                Ok(())
            } else {
                Err(format!("{} is not a valid policy file", file.display()))
            }
        }
    }
}

fn main() -> ExitCode {
    match run(Cli::parse()) {
        Ok(()) => ExitCode::SUCCESS,
        Err(e) => {
            eprintln!("error: {e}");
            ExitCode::FAILURE
        }
    }
}

/// Prints a line to standard output; a closed pipe (`| head`) ends the program quietly instead of panicking.
fn emit(line: &str) {
    use std::io::Write;
    let mut out = std::io::stdout().lock();
    if writeln!(out, "{line}").is_err() {
        std::process::exit(0);
    }
}
