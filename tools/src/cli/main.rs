//! The rpl-tools command line.

use clap::{Parser, Subcommand, ValueEnum};
use rpl_tools::bake::{self, Format};
use std::path::PathBuf;
use std::process::ExitCode;

#[cfg(feature = "sim")]
mod sim;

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
    Sim(Box<sim::SimArgs>),
    /// The soak: run after run of the robot's runtime against the emulated devices in the corridor with faults
    /// injected on a seeded schedule (garbage, cut, repeated and delayed frames, silent devices, laser error
    /// codes, clock jumps, lost ports); each run replayed and its stop checked against its faults
    /// (docs/soak.md). Fails unless every run passes.
    #[cfg(feature = "sim")]
    Soak {
        /// Control periods to run (36,000: one simulated hour).
        #[arg(long, default_value_t = 36_000)]
        periods: u64,
        #[arg(long, default_value_t = 1)]
        seed: u64,
        /// A fault to carry on through every this many ms on average.
        #[arg(long, default_value_t = 1500)]
        every_ms: u64,
        /// The share of runs given one fault that must stop the robot.
        #[arg(long, default_value_t = 0.5)]
        stop_share: f64,
        /// Print the report as JSON.
        #[arg(long)]
        json: bool,
        /// Write every run's recording into this directory (run-K.mcap).
        #[arg(long)]
        keep: Option<std::path::PathBuf>,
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
        Command::Sim(args) => sim::run(*args),
        #[cfg(feature = "sim")]
        Command::Soak {
            periods,
            seed,
            every_ms,
            stop_share,
            json,
            keep,
        } => {
            if let Some(dir) = &keep {
                std::fs::create_dir_all(dir).map_err(|e| format!("cannot create {}: {e}", dir.display()))?;
            }
            if !(0.0..=1.0).contains(&stop_share) {
                return Err("--stop-share must be between 0 and 1".into());
            }
            let options = rpl_tools::soak::SoakOptions {
                periods,
                seed,
                every_ms: every_ms.max(100),
                stop_share,
                keep,
            };
            let bar = indicatif::ProgressBar::new(periods);
            let started = std::time::Instant::now();
            let r = rpl_tools::soak::soak(&options, |done| bar.set_position(done.min(periods)))?;
            bar.finish_and_clear();
            if json {
                emit(&serde_json::to_string_pretty(&r).map_err(|e| e.to_string())?);
            } else {
                emit(&format!(
                    "{} runs, {} control periods ({:.1} simulated hours) in {:.0} s; replays identical {}/{}, stops as their faults call for {}/{}",
                    r.runs, r.periods, r.periods as f64 / 36_000.0, started.elapsed().as_secs_f64(),
                    r.replays_identical, r.runs, r.as_expected, r.runs
                ));
                emit(&format!("faults: {:?}", r.faults));
                emit(&format!("stops: {:?}", r.stops));
                emit(&format!("resident memory (runs done, KiB): {:?}", r.rss_kib));
                for f in &r.failures {
                    emit(&format!("FAILED {f}"));
                }
            }
            if r.passed() {
                Ok(())
            } else {
                Err(format!("the soak failed in {} of {} runs", r.failures.len(), r.runs))
            }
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
pub(crate) fn emit(line: &str) {
    use std::io::Write;
    let mut out = std::io::stdout().lock();
    if writeln!(out, "{line}").is_err() {
        std::process::exit(0);
    }
}
