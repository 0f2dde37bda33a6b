//! The rpl-train command line.

use clap::{Parser, Subcommand};
use rpl_core::observation::Layout;
use rpl_core::Params;
use rpl_train::scene::registry;
use rpl_train::sim::human::HumanModel;
use std::path::PathBuf;

/// Prints a line to standard output; a closed pipe (`| head`) ends the program quietly instead of panicking.
macro_rules! out {
    ($($arg:tt)*) => {{
        use std::io::Write;
        if writeln!(std::io::stdout().lock(), $($arg)*).is_err() {
            std::process::exit(0);
        }
    }};
}

mod bench;
mod compare;
mod evaluate;
mod imitate;
mod planners;
mod train;
use evaluate::{eval, sim, sweep_orca, EvalArgs, FitCrowdArgs, SimArgs, SweepOrcaArgs};
use imitate::{imitate, ImitateArgs};
use std::process::ExitCode;
use train::{train, TrainArgs};

#[derive(Parser)]
#[command(
    name = "rpl-train",
    version,
    about = "RPL simulator, training and evaluation (Role Playing Learning, Sec. IV-V)",
    disable_help_flag = true
)]
struct Cli {
    #[command(subcommand)]
    command: Command,
    /// Print help (--help-all: with the research options too)
    #[arg(short, long, global = true, action = clap::ArgAction::HelpShort)]
    help: Option<bool>,
    /// Print help with the research options: the departures from the paper and the lab's switches
    #[arg(long, global = true, hide_short_help = true, action = clap::ArgAction::HelpLong)]
    help_all: Option<bool>,
}

fn finite_positive(s: &str) -> Result<f32, String> {
    match s.parse::<f32>() {
        Ok(x) if x.is_finite() && x > 0.0 => Ok(x),
        _ => Err(format!("{s:?} is not a positive number")),
    }
}

fn human_model_file(s: &str) -> Result<HumanModel, String> {
    HumanModel::read(std::path::Path::new(s))
}

fn observation_layout(s: &str) -> Result<Layout, String> {
    Layout::from_name(s).ok_or_else(|| format!("{s:?} is not an observation layout (paper, motion)"))
}

fn finite_non_negative(s: &str) -> Result<f32, String> {
    match s.parse::<f32>() {
        Ok(v) if v.is_finite() && v >= 0.0 => Ok(v),
        _ => Err(format!("{s:?} is not a finite number >= 0")),
    }
}

fn share(s: &str) -> Result<f32, String> {
    match s.parse::<f32>() {
        Ok(x) if (0.0..=1.0).contains(&x) => Ok(x),
        _ => Err(format!("{s:?} is not a share within 0-1")),
    }
}

#[derive(Subcommand)]
enum DatasetCommand {
    /// Per scene: trajectories, companions, duration, map size and occupancy, and how many samples fall on
    /// obstacles (the check that a map and its trajectories are aligned).
    Info {
        /// The crowd data directory (`../shared/datasets` beside the repository in CI).
        #[arg(long, env = "RPL_DATA_DIR")]
        data: PathBuf,
        #[arg(long)]
        json: bool,
    },
}

#[derive(Subcommand)]
enum Command {
    /// Train the policy with PO-TRPO (Algorithms 1-2); checkpoints after every iteration.
    Train(TrainArgs),
    /// Measure the trainer on the real network sizes: (a) surrogate forward+backward through time over a
    /// 50,000-step batch, (b) one Fisher-vector product on 5,000 steps, (c) one training iteration with its
    /// rollouts, (d) rollout steps per second.
    Bench {
        /// Use the paper's training scenes from this data directory for (c) and (d) (default: the corridor).
        #[arg(long)]
        data: Option<PathBuf>,
        #[arg(long, default_value_t = 0)]
        threads: usize,
        #[arg(long)]
        json: bool,
    },
    /// The paper's evaluation (Tables II-III): rates of RG, LC, HC, HP, HO and time-outs, time to goal, D_ped,
    /// D_com over `--trials` trials of a held-out scene.
    Eval(EvalArgs),
    /// Choose the ORCA baseline's settings: a grid of radii, margin, horizons and neighbour distance on the
    /// training scenes only (never ETH), both modes, ranked by the mean goal rate (docs/orca-sweep.md).
    SweepOrca(SweepOrcaArgs),
    /// The crowd data sets.
    Dataset {
        #[command(subcommand)]
        command: DatasetCommand,
    },
    /// Run and draw episodes of a scene (the embedded `corridor` needs no data).
    Sim(SimArgs),
    /// Compare planners in every world and mode over the same trials: report.html (tables, a chart per metric,
    /// trajectories), results.md (the README's results table), report.json.
    Compare(compare::CompareArgs),
    /// Fit the human-like people (`--pedestrians human`) to how the recorded people of the training scenes
    /// avoid each other, and compare it with constant velocity, ORCA and social force on them and on ETH
    /// (rpl_train::crowd_fit, docs/crowd-model.md).
    FitCrowd(FitCrowdArgs),
    /// Fit the policy to a planner by DAgger (a departure from the paper: a warm start for `train
    /// --init-policy`; rpl_train::imitate).
    Imitate(ImitateArgs),
}

fn run(cli: Cli) -> Result<(), String> {
    match cli.command {
        Command::Train(args) => {
            let pool = rayon::ThreadPoolBuilder::new()
                .num_threads(args.threads)
                .build()
                .map_err(|e| e.to_string())?;
            pool.install(|| train(args))
        }
        Command::Bench { data, threads, json } => {
            let pool = rayon::ThreadPoolBuilder::new()
                .num_threads(threads)
                .build()
                .map_err(|e| e.to_string())?;
            let threads_used = pool.current_num_threads();
            pool.install(|| bench::run(data.as_ref(), threads_used, json))
        }
        Command::SweepOrca(args) => sweep_orca(args),
        Command::Dataset {
            command: DatasetCommand::Info { data, json },
        } => dataset_info(&data, json),
        Command::Eval(args) => eval(args),
        Command::Sim(args) => sim(args),
        Command::Compare(args) => {
            let line = std::env::args().collect::<Vec<_>>().join(" ");
            compare::compare(args, &line)
        }
        Command::Imitate(args) => imitate(args),
        Command::FitCrowd(a) => {
            let pool = rayon::ThreadPoolBuilder::new()
                .num_threads(a.threads)
                .build()
                .map_err(|e| e.to_string())?;
            let options = rpl_train::crowd_fit::FitOptions {
                rounds: a.rounds,
                seed: a.seed,
                evaluate: a.evaluate,
                goal: a.goal,
                ks_weight: a.ks_weight,
                avoid: a.avoid,
                start: a.start,
                hold_out: a.hold_out,
                speed_berth: a.speed_berth,
                robot_impassive: a.robot_impassive,
            };
            pool.install(|| rpl_train::crowd_fit::command(&a.data, &a.out, &options))
        }
    }
}

/// `rpl-train dataset info`: the per-scene table (or JSON).
fn dataset_info(data: &std::path::Path, json: bool) -> Result<(), String> {
    let params = Params::PAPER;
    let mut rows = Vec::new();
    for def in registry::SCENES {
        let (scene, report) = def.load(data, &params).map_err(|e| e.to_string())?;
        rows.push(registry::SceneSummary::of(def, &scene, &report, params.dt));
    }
    if json {
        out!("{}", serde_json::to_string_pretty(&rows).map_err(|e| e.to_string())?);
    } else {
        out!("| scene | paper | role | people in file | trajectories | companions | duration (s) | median speed (m/s) | map (m) | occupied | samples on obstacles |");
        out!("|---|---|---|---|---|---|---|---|---|---|---|");
        for r in &rows {
            out!(
                "| {} | {} | {} | {} | {} | {} | {:.0} | {:.2} | {:.1} x {:.1} | {:.1}% | {:.2}% |",
                r.scene,
                r.paper_name,
                r.role,
                r.people_in_file,
                r.trajectories,
                r.companion_eligible,
                r.duration_s,
                r.median_speed_mps,
                r.map_width_m,
                r.map_height_m,
                100.0 * r.map_occupancy,
                100.0 * r.samples_on_obstacles
            );
        }
        out!("\nMC (the paper's motion-capture scene) is not public and not available.");
    }
    Ok(())
}

fn finite(x: f32) -> Option<f32> {
    x.is_finite().then_some(x)
}

fn fmt_m(x: Option<f32>) -> String {
    x.map_or("-".into(), |v| format!("{v:.2} m"))
}

fn main() -> ExitCode {
    rpl_train::machine::keep_freed_memory();
    match run(Cli::parse()) {
        Ok(()) => ExitCode::SUCCESS,
        Err(e) => {
            eprintln!("error: {e}");
            ExitCode::FAILURE
        }
    }
}
