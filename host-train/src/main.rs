//! The rpl-train command line.

use clap::{Parser, Subcommand, ValueEnum};
use rpl_core::observation::Layout;
use rpl_core::q15::Q15Weights;
use rpl_core::Params;
use rpl_train::planner::{self, OrcaConfig, OrcaPlanner, Planner, PolicyPlanner, ShieldedPolicy, Straight};
use rpl_train::rollout::{self, NOISE};
use rpl_train::scene::{registry, EpisodeConfig, GroupMates, Mode};
use rpl_train::search::{Foresight, GuardedPolicy, Knows, SearchPlanner};
use rpl_train::seed::derive;
use rpl_train::sim::companion::CompanionPace;
use rpl_train::sim::crowd::Pedestrians;
use rpl_train::sim::human::HumanModel;
use rpl_train::sim::Simulator;
use rpl_train::trpo::shielded::Filters;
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
use std::process::ExitCode;

#[derive(Parser)]
#[command(
    name = "rpl-train",
    version,
    about = "RPL simulator, training and evaluation (Role Playing Learning, Sec. IV-V)"
)]
struct Cli {
    #[command(subcommand)]
    command: Command,
}

#[derive(Clone, Copy, PartialEq, ValueEnum)]
enum PlannerKind {
    /// Straight at the goal, ignoring everyone.
    Straight,
    /// A trained .rplw policy through rpl-core's inference (--policy FILE).
    Policy,
    /// The same policy quantised to fixed point (rpl_core::q15: what `rpl-tools bake --format q15` puts on
    /// a microcontroller without an FPU).
    PolicyQ15,
    /// The paper's baseline: ORCA (RVO2) with every person as an agent and the exact map (--orca-* options;
    /// --orca-sensing robot limits it to the robot's own tracker).
    Orca,
    /// The ceiling ladder (rpl_train::search): a receding-horizon search that knows everyone's true future.
    SearchTrueFuture,
    /// The search, knowing the true future of the people the robot's tracker reports (and the companion's), nothing
    /// of anyone else: the bound of prediction with the robot's sensor.
    SearchTrueFutureView,
    /// The search, predicting everyone all around at constant velocity (what ORCA is given).
    SearchCvAll,
    /// The search, predicting at constant velocity only what the robot's own tracker reports.
    SearchCvView,
    /// The search, taking the people the robot's tracker reports to stand still.
    SearchStandingView,
    /// The policy (--policy FILE) behind ORCA as a safety filter (rpl_core::shield, a departure from the
    /// paper), told of what the robot's tracker and laser report: the policy's command unless ORCA forbids
    /// it, then ORCA's nearest allowed velocity (rpl-robot --filter orca).
    PolicyOrca,
    /// A research planner (not on the robot): the policy (--policy FILE) behind the search as a predictive
    /// safety filter (rpl_train::search::GuardedPolicy; constant-velocity prediction of what the robot's tracker
    /// reports, --search-margin M).
    PolicySearch,
    /// A research planner: the policy behind the search filter (as policy-search), then behind ORCA's
    /// (as policy-orca).
    PolicySearchOrca,
    /// What rpl-robot drives: the policy behind ORCA's filter (as policy-orca), then behind the search's
    /// (as policy-search, told what the robot knows whatever --search-knows and --search-margin say, keeping
    /// rpl_core::search::COMPANION_MARGIN from the companion).
    PolicyOrcaSearch,
    /// The filters alone: straight at the goal behind the same two filters as policy-orca-search (the
    /// baseline that shows the network's share of the shipped robot).
    StraightOrcaSearch,
    /// ORCA (its --orca-* options; --orca-sensing robot: with the robot's sensor) behind the search filter as
    /// on the robot.
    OrcaSearch,
}

impl PlannerKind {
    /// Whether it runs a .rplw policy (--policy FILE, or the built-in one).
    fn takes_policy(self) -> bool {
        matches!(
            self,
            PlannerKind::Policy | PlannerKind::PolicyQ15 | PlannerKind::PolicySearch
        ) || self.shields()
    }

    /// Whether the policy stands behind ORCA's shield (which always sees what the robot's tracker reports).
    fn shields(self) -> bool {
        matches!(
            self,
            PlannerKind::PolicyOrca | PlannerKind::PolicySearchOrca | PlannerKind::PolicyOrcaSearch
        )
    }
}

/// How an episode's world behaves, beside its companion mode.
#[derive(clap::Args)]
struct WorldArgs {
    #[arg(long, value_enum, default_value = "capped-at-robot-limit")]
    pace: CompanionPace,
    /// The replayed person's group mates (ETH, Hotel): leave the scene or stay as pedestrians.
    #[arg(long, value_enum, default_value = "leave")]
    group_mates: GroupMates,
    /// Pedestrians replayed as recorded (the paper's), reacting to the robot all around (rpl_train::sim::crowd,
    /// the optimistic bound), `human`: reacting as recorded people do (rpl_train::sim::human), or `mixed` /
    /// `mixed-human`: each episode replayed or the other kind with equal odds.
    #[arg(long, value_enum, default_value = "replay")]
    pedestrians: Pedestrians,
    /// The human-like people's model as JSON (`rpl-train fit-crowd` writes one; default: the fitted model
    /// built in, `docs/crowd-model.md`).
    #[arg(long, value_parser = human_model_file)]
    human_model: Option<HumanModel>,
    /// The simulator's model of the robot's tracker: `ideal` sees everyone in the detector's view and range;
    /// `occluding` also hides a pedestrian wholly behind a nearer person (research); `all-around` sees
    /// everyone within the detector's range all around, as a second laser facing back would (research).
    #[arg(long, value_enum, default_value = "ideal")]
    tracker_model: rpl_train::sim::tracker::TrackerModel,
    /// The simulator's robot base: `ideal` (velocities change at once, the paper's) or `kobuki` (within the
    /// Kobuki's acceleration limits, as on the robot; research).
    #[arg(long, value_enum, default_value = "ideal")]
    base: rpl_train::sim::base::BaseModel,
}

impl WorldArgs {
    fn config(&self, mode: Mode) -> EpisodeConfig {
        EpisodeConfig {
            mode,
            pace: self.pace,
            group_mates: self.group_mates,
            pedestrians: self.pedestrians,
            human: self.human_model.unwrap_or_default(),
            tracker: self.tracker_model,
            base: self.base,
        }
    }
}

/// The options of `rpl-train train`.
#[derive(clap::Args)]
struct TrainArgs {
    /// The crowd data directory (not needed for --scenes corridor).
    #[arg(long, env = "RPL_DATA_DIR")]
    data: Option<PathBuf>,
    /// The run directory to create.
    #[arg(long, required_unless_present = "resume")]
    out: Option<PathBuf>,
    /// Continue the run in this directory (bit-identically); --iterations may raise its target.
    #[arg(long, conflicts_with = "out")]
    resume: Option<PathBuf>,
    /// Training scenes, comma-separated (default: the paper's public ones; `corridor` needs no data).
    #[arg(long, value_delimiter = ',')]
    scenes: Option<Vec<String>>,
    #[arg(long)]
    iterations: Option<u32>,
    #[arg(long, default_value_t = 50_000)]
    batch_steps: usize,
    #[arg(long, default_value_t = 0)]
    seed: u64,
    /// Worker threads (0: one per core). The run is the same for any number.
    #[arg(long, default_value_t = 0)]
    threads: usize,
    #[arg(long, value_enum, default_value = "mixed")]
    mode: Mode,
    #[arg(long, value_enum, default_value = "capped-at-robot-limit")]
    pace: CompanionPace,
    /// Pedestrians replayed as recorded (the paper's), reacting to the robot all around (rpl_train::sim::crowd),
    /// `human`: reacting as recorded people do (rpl_train::sim::human, the fitted model), or `mixed` /
    /// `mixed-human`: each episode replayed or the other kind with equal odds.
    #[arg(long, value_enum, default_value = "replay")]
    pedestrians: Pedestrians,
    /// Value-network trust-region steps per iteration, each under ε₁ (default 1, the paper's). A new
    /// run's setting: a resumed run keeps its own.
    #[arg(long, value_parser = clap::value_parser!(u32).range(1..=100))]
    value_steps: Option<u32>,
    /// The Fisher-vector products on every N-th trajectory (default 10, rllab's 10%; 1: the whole batch). A
    /// new run's setting.
    #[arg(long, value_parser = clap::value_parser!(u32).range(1..=1000))]
    fisher_every: Option<u32>,
    /// The probability of a sampled action: `gaussian` (the paper's) or `censored` (a clamped sample's is
    /// the mass beyond the limit; rpl_train::trpo::Likelihood). A new run's setting.
    #[arg(long, value_enum)]
    likelihood: Option<rpl_train::trpo::Likelihood>,
    /// The policy's observation: `paper` (Eq. 11's 21 values, the default) or `motion` (with each
    /// pedestrian slot's velocity, slots kept per tracked person; rpl_core::observation). A new run's setting.
    #[arg(long, value_parser = observation_layout)]
    observation: Option<Layout>,
    /// W of the potential-based progress shaping γΦ(s') − Φ(s), Φ = −W·d_g (per metre; default 0, the
    /// paper's reward). A new run's setting.
    #[arg(long, value_parser = finite_non_negative)]
    progress_shaping: Option<f32>,
    /// W of the companion term: every step costs W per metre the robot is outside 0.5-1.5 m of its walking
    /// companion (default 0, the paper's reward; rpl_train::trpo::TrpoConfig::companion_term). A new run's
    /// setting.
    #[arg(long, value_parser = finite_non_negative)]
    companion_term: Option<f32>,
    /// Learn a state-independent log σ per action component (from 0.5) instead of the paper's schedule
    /// (rpl_train::trpo::TrpoConfig::learn_sigma). A new run's setting.
    #[arg(long)]
    learn_sigma: bool,
    /// Cap the policy step's KL bound at E (default: none, the paper's 0.01/σ, which reaches 0.2 at σ = 0.05;
    /// rpl_train::trpo::TrpoConfig::max_kl). A new run's setting.
    #[arg(long, value_parser = finite_positive)]
    max_kl: Option<f32>,
    /// The policy step: PPO's clipped surrogate with Adam (rpl_train::trpo::ppo; a departure from the paper)
    /// instead of PO-TRPO's trust region. A new run's setting.
    #[arg(long)]
    ppo: bool,
    /// With --ppo: Adam's step size (default 3e-4). A new run's setting.
    #[arg(long, requires = "ppo", value_parser = finite_positive)]
    ppo_learning_rate: Option<f32>,
    /// With --ppo: passes over the batch per iteration (default 4). A new run's setting.
    #[arg(long, requires = "ppo", value_parser = clap::value_parser!(u32).range(1..=100))]
    ppo_epochs: Option<u32>,
    /// With --ppo: Adam's step size follows σ (LR · σ / σ_start; rpl_train::trpo::ppo::Ppo). A new run's
    /// setting.
    #[arg(long, requires = "ppo")]
    ppo_lr_follows_sigma: bool,
    /// Shards every sum over the batch is taken over (rpl_train::cluster): the run gives the same bits on any
    /// number of MPI processes up to N (default 1: the trainer's arithmetic before shards). A new run's setting.
    #[arg(long, value_parser = clap::value_parser!(u32).range(1..=4096))]
    shards: Option<u32>,
    /// Replay the training scenes' people F times as fast along their recorded paths (default 1, as
    /// recorded; a departure from the paper: rpl_train::scene::Scene::with_crowd_speed). A new run's setting.
    #[arg(long, value_parser = crowd_speed_factor)]
    crowd_speed: Option<f32>,
    /// Every K iterations, score the policy on the training scenes (rpl_train::trpo::select) and keep the best
    /// so far as RUN/best-policy.rplw with RUN/best.json (default: never). It does not change the run.
    #[arg(long)]
    select_every: Option<u32>,
    /// Start the policy from this .rplw file (e.g. `rpl-train imitate`'s) instead of random weights (a
    /// departure from the paper); its observation layout and parameters must be the run's. A new run's setting.
    #[arg(long)]
    init_policy: Option<PathBuf>,
    /// The exploration σ at iteration 0 (default 0.5, the paper's), falling linearly to 0.05 at iteration 100;
    /// a warm-started policy may begin at 0.05. A new run's setting.
    #[arg(long, value_parser = sigma_value)]
    sigma_start: Option<f32>,
    /// Train behind the robot's two safety filters (a departure from the paper, rpl_train::trpo::shielded):
    /// none (the paper's), environment (the filtered action executed, the sampled one learned from), penalty
    /// (and --override-penalty per unit the filters move the action) or executed (the filtered action learned
    /// from). A new run's setting.
    #[arg(long, value_enum)]
    filters: Option<Filters>,
    /// With --filters penalty: the reward lost per unit of override, |Δv_T| + |Δv_R| (default 1).
    #[arg(long)]
    override_penalty: Option<f32>,
}

fn sigma_value(s: &str) -> Result<f32, String> {
    match s.parse::<f32>() {
        Ok(v) if (0.01..=2.0).contains(&v) => Ok(v),
        _ => Err(format!("'{s}' is not a σ from 0.01 to 2")),
    }
}

fn scene_expert(s: &str) -> Result<(String, PlannerKind), String> {
    let (scene, planner) = s.split_once('=').ok_or_else(|| format!("'{s}' is not SCENE=PLANNER"))?;
    let kind = PlannerKind::from_str(planner, false)?;
    Ok((scene.to_owned(), kind))
}

/// The options of `rpl-train imitate`.
#[derive(clap::Args)]
struct ImitateArgs {
    /// The crowd data directory (not needed for --scenes corridor).
    #[arg(long, env = "RPL_DATA_DIR")]
    data: Option<PathBuf>,
    /// The run directory to create (config.json, log.csv, policy.rplw).
    #[arg(long)]
    out: PathBuf,
    /// Training scenes, comma-separated (default: the paper's public ones; `corridor` needs no data).
    #[arg(long, value_delimiter = ',')]
    scenes: Option<Vec<String>>,
    /// The planner to imitate (--orca-sensing robot: ORCA given the robot's own tracker; policy: --policy F).
    #[arg(long, value_enum, default_value = "orca")]
    expert: PlannerKind,
    /// Another expert in one scene or one mode, SCENE=PLANNER or scn|solo=PLANNER (repeatable; e.g. corridor=orca,
    /// scn=orca), with the same planner options; a scene's expert before a mode's.
    #[arg(long, value_parser = scene_expert)]
    expert_in: Vec<(String, PlannerKind)>,
    #[command(flatten)]
    planner_options: PlannerOptions,
    #[arg(long, value_enum, default_value = "mixed")]
    mode: Mode,
    #[arg(long, value_enum, default_value = "capped-at-robot-limit")]
    pace: CompanionPace,
    /// Pedestrians replayed as recorded, reacting to the robot, human-like, or mixed (as `train --pedestrians`).
    #[arg(long, value_enum, default_value = "replay")]
    pedestrians: Pedestrians,
    #[arg(long, value_parser = observation_layout, default_value = "paper")]
    observation: Layout,
    #[arg(long, default_value_t = 0)]
    seed: u64,
    /// DAgger rounds (round 0: the expert drives; later ones: the policy fitted so far).
    #[arg(long, default_value_t = 6)]
    rounds: u32,
    #[arg(long, default_value_t = 50_000)]
    steps_per_round: usize,
    /// Passes over every step so far after each round.
    #[arg(long, default_value_t = 10)]
    epochs: u32,
    /// Episodes per gradient step.
    #[arg(long, default_value_t = 16)]
    minibatch: usize,
    #[arg(long, default_value_t = 1e-3)]
    learning_rate: f32,
    /// Worker threads (0: one per core). The run is the same for any number.
    #[arg(long, default_value_t = 0)]
    threads: usize,
}

fn crowd_speed_factor(s: &str) -> Result<f32, String> {
    match s.parse::<f32>() {
        Ok(v) if (0.5..=2.0).contains(&v) => Ok(v),
        _ => Err(format!("'{s}' is not a speed factor from 0.5 to 2")),
    }
}

/// A new run's shard count unless --shards says otherwise.
const DEFAULT_SHARDS: u32 = 1;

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

/// What the planners other than `straight` are made of (sim and eval alike).
#[derive(clap::Args)]
struct PlannerOptions {
    /// A .rplw policy file (for --planner policy and policy-q15; default: the built-in policy, the one
    /// rpl-robot runs).
    #[arg(long)]
    policy: Option<PathBuf>,
    #[command(flatten)]
    orca: OrcaConfig,
    #[command(flatten)]
    search: SearchOptions,
}

/// The search planners' options.
#[derive(clap::Args, Clone, Copy)]
struct SearchOptions {
    /// The search planners' margin beyond the collision distance from predicted people (m; not used by
    /// search-true-future).
    #[arg(long, default_value_t = 0.0)]
    search_margin: f32,
    /// What policy-search's search knows beside the people: the exact map (walls, the walking distance to the
    /// goal) or only what the robot has (its laser's obstacle points, the straight-line distance).
    #[arg(long, value_enum, default_value = "map")]
    search_knows: Knows,
}

#[derive(clap::Args)]
struct EvalArgs {
    #[arg(long, env = "RPL_DATA_DIR")]
    data: Option<PathBuf>,
    #[arg(long, default_value = "eth")]
    scene: String,
    #[arg(long, value_enum)]
    planner: PlannerKind,
    #[command(flatten)]
    planner_options: PlannerOptions,
    /// scn (a walking companion, Table II) or solo (the synthesized companion, Table III).
    #[arg(long, value_enum)]
    mode: Mode,
    #[command(flatten)]
    world: WorldArgs,
    #[arg(long, default_value_t = 300)]
    trials: u64,
    #[arg(long, default_value_t = 0)]
    seed: u64,
    #[arg(long, default_value_t = 0)]
    threads: usize,
    /// Print one JSON object instead of the markdown table.
    #[arg(long)]
    json: bool,
    /// Draw the first four trials as SVG into this directory (like Fig. 4).
    #[arg(long)]
    plots: Option<PathBuf>,
}

#[derive(clap::Args)]
struct SweepOrcaArgs {
    #[arg(long, env = "RPL_DATA_DIR")]
    data: PathBuf,
    #[arg(long, default_value_t = 300)]
    trials: u64,
    #[arg(long, default_value_t = 0)]
    seed: u64,
    #[arg(long, value_enum, default_value = "all")]
    sensing: planner::OrcaSensing,
    /// Rows of the table (the best first).
    #[arg(long, default_value_t = 20)]
    top: usize,
    #[arg(long, default_value_t = 0)]
    threads: usize,
}

/// The options of `rpl-train fit-crowd`.
#[derive(clap::Args)]
struct FitCrowdArgs {
    #[arg(long, env = "RPL_DATA_DIR")]
    data: PathBuf,
    /// Where to write model.json (for --human-model), fit.json and table.md.
    #[arg(long)]
    out: PathBuf,
    /// Rounds of coordinate descent over the regular profile's parameters.
    #[arg(long, default_value_t = 2)]
    rounds: usize,
    /// The seed of the profiles drawn per window.
    #[arg(long, default_value_t = 0)]
    seed: u64,
    #[arg(long, default_value_t = 0)]
    threads: usize,
    /// Where each window's person heads for (window-end: the fit's protocol).
    #[arg(long, value_enum, default_value = "window-end")]
    goal: rpl_train::crowd_fit::GoalKind,
    /// Only evaluate this model file (no fit): its rows beside the baselines'.
    #[arg(long, value_parser = human_model_file)]
    evaluate: Option<HumanModel>,
    /// The objective's weight of the KS term of minimum distances against the ADE (m).
    #[arg(long, default_value_t = 1.0)]
    ks_weight: f64,
    /// The avoidance rule to fit.
    #[arg(long, value_enum, default_value = "orca")]
    avoid: rpl_train::sim::human::Avoidance,
    /// Leave this training scene out of the fit and report it on its own (choosing the fit's options without
    /// looking at ETH).
    #[arg(long)]
    hold_out: Option<String>,
}

#[derive(clap::Args)]
struct SimArgs {
    #[arg(long, default_value = "corridor")]
    scene: String,
    /// The crowd data directory (for the recorded scenes).
    #[arg(long, env = "RPL_DATA_DIR")]
    data: Option<PathBuf>,
    /// Default: what rpl-robot drives, the built-in policy behind its safety filters.
    #[arg(long, value_enum, default_value = "policy-orca-search")]
    planner: PlannerKind,
    #[command(flatten)]
    planner_options: PlannerOptions,
    #[arg(long, value_enum, default_value = "mixed")]
    mode: Mode,
    #[command(flatten)]
    world: WorldArgs,
    #[arg(long, default_value_t = 1)]
    seed: u64,
    #[arg(long, default_value_t = 1)]
    episodes: u64,
    /// Draw the first episode as SVG to this file (like Fig. 4).
    #[arg(long)]
    plot: Option<PathBuf>,
    /// Record the first episode as MCAP (Foxglove topics: laser, poses, people, observation, action).
    #[arg(long)]
    record: Option<PathBuf>,
    /// Print one JSON object per episode instead of a line of text.
    #[arg(long)]
    json: bool,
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
                hold_out: a.hold_out,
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

fn eval(args: EvalArgs) -> Result<(), String> {
    use rpl_train::eval::TrialResult;
    let EvalArgs {
        data,
        scene,
        planner,
        planner_options: PlannerOptions { policy, orca, search },
        mode,
        world,
        trials,
        seed,
        threads,
        json,
        plots,
    } = args;
    if mode == Mode::Mixed {
        return Err("--mode is scn or solo for an evaluation (Tables II and III)".into());
    }
    let (weights, params) = planner_setup(planner, policy.as_ref())?;
    let scene = registry::load_scene(&scene, &params, data.as_deref())?;
    let sim = Simulator::new(&scene, params);
    let config = world.config(mode);
    let pool = rayon::ThreadPoolBuilder::new()
        .num_threads(threads)
        .build()
        .map_err(|e| e.to_string())?;
    // Over MPI each process runs a contiguous share of the trials and rank 0 reports them all, in trial
    // order: the same report as one process.
    let processes = rpl_train::cluster::world()?;
    let ranks = processes.as_ref();
    let share = rpl_train::cluster::owned(trials as usize, ranks.rank(), ranks.size());
    let share = share.start as u64..share.end as u64;
    let bar = if ranks.rank() == 0 {
        indicatif::ProgressBar::new(share.end - share.start)
    } else {
        indicatif::ProgressBar::hidden()
    };
    let tick = || bar.inc(1);
    let make = || make_planner(planner, weights.as_ref(), &params, orca, search);
    let logs = pool.install(|| rpl_train::eval::run_trial_range(&sim, &config, seed, share, make, &tick));
    bar.finish_and_clear();
    let mine: Vec<TrialResult> = logs.iter().map(TrialResult::of).collect();
    let results = if ranks.size() == 1 {
        mine
    } else {
        let mut all = Vec::new();
        for bytes in ranks.all_gather(&TrialResult::encode(&mine)) {
            all.extend(TrialResult::decode(&bytes)?);
        }
        all
    };
    if ranks.rank() != 0 {
        return Ok(());
    }
    let mode_name = if mode == Mode::Scn { "scn" } else { "solo" };
    let name_of = |v: &dyn ValueEnumName| v.name();
    let planner_name = make_planner(planner, weights.as_ref(), &params, orca, search).name();
    let labels = rpl_train::eval::Labels {
        scene: &scene.name,
        planner: planner_name,
        mode: mode_name,
        pace: &name_of(&world.pace),
        pedestrians: &name_of(&world.pedestrians),
        seed,
    };
    let r = rpl_train::eval::report_of(&results, &labels, params.dt);
    let decision_ms = rpl_train::eval::decision_ms(&results);
    if json {
        let mut v = serde_json::to_value(&r).map_err(|e| e.to_string())?;
        v["decision_ms_per_step"] = serde_json::json!(decision_ms);
        // The shield always sees what the robot's tracker reports, whatever --orca-sensing says.
        let used = match planner {
            PlannerKind::Orca => Some(orca),
            p if p.shields() => Some(OrcaConfig {
                sensing: planner::OrcaSensing::Robot,
                ..orca
            }),
            _ => None,
        };
        if let Some(config) = used {
            v["orca"] = serde_json::to_value(config).map_err(|e| e.to_string())?;
        }
        out!("{v}");
    } else {
        print!("{}", rpl_train::eval::markdown(&r));
        out!("\nplanner decision time: {decision_ms:.3} ms per step (wall clock, this machine)");
    }
    if let Some(dir) = plots {
        std::fs::create_dir_all(&dir).map_err(|e| format!("cannot create {}: {e}", dir.display()))?;
        for (k, log) in logs.iter().take(4).enumerate() {
            let path = dir.join(format!("{}-{}-{}-trial{k}.svg", scene.name, planner_name, mode_name));
            let title = format!(
                "{} / {planner_name} / {mode_name} / seed {seed} trial {k}: {}",
                scene.name,
                log.outcome.code()
            );
            std::fs::write(&path, rpl_train::plot::episode_svg(&scene, log, &title))
                .map_err(|e| format!("cannot write {}: {e}", path.display()))?;
        }
    }
    Ok(())
}

fn sweep_orca(args: SweepOrcaArgs) -> Result<(), String> {
    let SweepOrcaArgs {
        data,
        trials,
        seed,
        sensing,
        top,
        threads,
    } = args;
    let params = Params::PAPER;
    let names: Vec<String> = registry::training_scenes().map(|s| s.name.to_owned()).collect();
    let scenes = registry::load_scenes(&names, &params, Some(&data))?;
    let sims: Vec<Simulator<'_>> = scenes.iter().map(|s| Simulator::new(s, params)).collect();
    let configs = rpl_train::sweep::grid(sensing);
    let pool = rayon::ThreadPoolBuilder::new()
        .num_threads(threads)
        .build()
        .map_err(|e| e.to_string())?;
    let bar = indicatif::ProgressBar::new(configs.len() as u64);
    let rows = pool.install(|| rpl_train::sweep::run(&sims, &configs, trials, seed, &|| bar.inc(1)));
    bar.finish_and_clear();
    let previous = OrcaConfig {
        sensing,
        radius: 0.2,
        person_radius: 0.25,
        margin: 0.0,
        time_horizon: 2.0,
        time_horizon_obstacles: 1.0,
        neighbour_distance: 4.0,
        beside: None,
    };
    let defaults = OrcaConfig {
        sensing,
        ..OrcaConfig::default()
    };
    out!(
        "{} settings, {trials} trials per scene and mode, seed {seed}, sensing {}:\n",
        configs.len(),
        sensing.name()
    );
    out!(
        "{}",
        rpl_train::sweep::markdown(&rows, &names, top, &[previous, defaults])
    );
    Ok(())
}

fn sim(args: SimArgs) -> Result<(), String> {
    let SimArgs {
        scene,
        data,
        planner,
        planner_options: PlannerOptions { policy, orca, search },
        mode,
        world,
        seed,
        episodes,
        plot,
        record,
        json,
    } = args;
    let (weights, params) = planner_setup(planner, policy.as_ref())?;
    let mut planner = make_planner(planner, weights.as_ref(), &params, orca, search);
    let scene = registry::load_scene(&scene, &params, data.as_deref())?;
    let sim = Simulator::new(&scene, params);
    let config = world.config(mode);
    for k in 0..episodes {
        let spec = rollout::episode_spec(&scene, &sim, &config, seed, k)
            .ok_or_else(|| format!("scene '{}' has no person who can stand in for the robot", scene.name))?;
        let scn = spec.companion.is_some();
        let log = match (&record, k) {
            (Some(path), 0) => {
                let file = std::fs::File::create(path).map_err(|e| format!("cannot create {}: {e}", path.display()))?;
                let desc = format!(
                    "scene {}, planner {}, seed {seed}, episode 0",
                    scene.name,
                    planner.name()
                );
                let log = rpl_train::record::record_episode(
                    &sim,
                    spec,
                    derive(seed, k, NOISE),
                    planner.as_mut(),
                    std::io::BufWriter::new(file),
                    &desc,
                )?;
                eprintln!("wrote {}", path.display());
                log
            }
            _ => rollout::run_episode(&sim, spec, derive(seed, k, NOISE), planner.as_mut()),
        };
        let time = log.steps as f32 * params.dt;
        if json {
            let v = serde_json::json!({
                "scene": scene.name, "planner": planner.name(), "seed": seed, "episode": k,
                "mode": if scn { "scn" } else { "solo" }, "outcome": log.outcome.code(),
                "steps": log.steps, "time_s": time, "return": log.total_reward,
                "min_pedestrian_distance_m": finite(log.min_pedestrian_distance),
                "max_companion_distance_m": log.max_companion_distance,
                "hit": log.hit,
            });
            out!("{v}");
        } else {
            out!(
                    "episode {k}: {} {} after {time:.1} s ({} steps), return {:.1}, nearest pedestrian {}, farthest companion {}",
                    if scn { "SCN" } else { "solo" },
                    log.outcome.code(),
                    log.steps,
                    log.total_reward,
                    fmt_m(finite(log.min_pedestrian_distance)),
                    fmt_m(log.max_companion_distance),
                );
        }
        if k == 0 {
            if let Some(path) = &plot {
                let title = format!(
                    "{} / {} / seed {seed} episode 0: {} in {time:.1} s",
                    scene.name,
                    planner.name(),
                    log.outcome.code()
                );
                std::fs::write(path, rpl_train::plot::episode_svg(&scene, &log, &title))
                    .map_err(|e| format!("cannot write {}: {e}", path.display()))?;
                eprintln!("wrote {}", path.display());
            }
        }
    }
    Ok(())
}

/// A policy's weights and the observation it takes.
type PolicyOf = (Box<rpl_core::PolicyWeights>, Layout);

/// The policy (for --planner policy) and the parameters to simulate with: a policy runs with the
/// parameters it was trained with, the other planners with the paper's.
fn planner_setup(kind: PlannerKind, policy: Option<&PathBuf>) -> Result<(Option<PolicyOf>, Params), String> {
    if !kind.takes_policy() {
        return Ok((None, Params::PAPER));
    }
    let p = match policy {
        Some(path) => planner::load_policy(path).map_err(|e| e.to_string())?,
        None => planner::builtin_policy().map_err(|e| format!("the built-in policy: {e}"))?,
    };
    Ok((Some((p.weights, p.layout)), p.params))
}

fn make_planner(
    kind: PlannerKind,
    policy: Option<&PolicyOf>,
    params: &Params,
    orca: OrcaConfig,
    search: SearchOptions,
) -> Box<dyn Planner> {
    match (kind, policy) {
        (PlannerKind::Policy, Some((w, layout))) => Box::new(PolicyPlanner::new(w.clone(), *layout)),
        (PlannerKind::PolicyQ15, Some((w, layout))) => {
            Box::new(PolicyPlanner::new(Box::new(Q15Weights::quantize(w)), *layout))
        }
        (PlannerKind::Orca, _) => Box::new(OrcaPlanner::new(params, orca)),
        (PlannerKind::PolicyOrca, Some((w, layout))) => Box::new(ShieldedPolicy::new(
            PolicyPlanner::new(w.clone(), *layout),
            params,
            orca,
        )),
        (PlannerKind::PolicySearch, Some((w, layout))) => Box::new(GuardedPolicy::new(
            PolicyPlanner::new(w.clone(), *layout),
            search.search_margin,
            search.search_knows,
        )),
        (PlannerKind::PolicySearchOrca, Some((w, layout))) => Box::new(ShieldedPolicy::new(
            GuardedPolicy::new(
                PolicyPlanner::new(w.clone(), *layout),
                search.search_margin,
                search.search_knows,
            ),
            params,
            orca,
        )),
        (PlannerKind::PolicyOrcaSearch, Some((w, layout))) => Box::new(GuardedPolicy::as_on_the_robot(
            ShieldedPolicy::new(PolicyPlanner::new(w.clone(), *layout), params, orca),
        )),
        (PlannerKind::StraightOrcaSearch, _) => Box::new(GuardedPolicy::as_on_the_robot(ShieldedPolicy::new(
            Straight, params, orca,
        ))),
        (PlannerKind::OrcaSearch, _) => Box::new(GuardedPolicy::as_on_the_robot(OrcaPlanner::new(params, orca))),
        (PlannerKind::SearchTrueFuture, _) => Box::new(SearchPlanner::new(Foresight::TrueFuture, search.search_margin)),
        (PlannerKind::SearchCvAll, _) => {
            Box::new(SearchPlanner::new(Foresight::ConstantVelocityAll, search.search_margin))
        }
        (PlannerKind::SearchCvView, _) => Box::new(SearchPlanner::new(
            Foresight::ConstantVelocityView,
            search.search_margin,
        )),
        (PlannerKind::SearchTrueFutureView, _) => {
            Box::new(SearchPlanner::new(Foresight::TrueFutureView, search.search_margin))
        }
        (PlannerKind::SearchStandingView, _) => {
            Box::new(SearchPlanner::new(Foresight::StandingView, search.search_margin))
        }
        _ => Box::new(Straight),
    }
}

/// The command-line spelling of an option's value.
trait ValueEnumName {
    fn name(&self) -> String;
}

impl<T: ValueEnum> ValueEnumName for T {
    fn name(&self) -> String {
        self.to_possible_value()
            .map_or_else(String::new, |v| v.get_name().to_owned())
    }
}

fn imitate(args: ImitateArgs) -> Result<(), String> {
    use rpl_train::imitate::{self, ImitateConfig, CSV_HEADER};
    let ImitateArgs {
        data,
        out,
        scenes,
        expert,
        expert_in,
        planner_options: PlannerOptions { policy, orca, search },
        mode,
        pace,
        pedestrians,
        observation,
        seed,
        rounds,
        steps_per_round,
        epochs,
        minibatch,
        learning_rate,
        threads,
    } = args;
    let kinds = || std::iter::once(expert).chain(expert_in.iter().map(|(_, k)| *k));
    let wants_policy = kinds().any(PlannerKind::takes_policy);
    let params = Params::PAPER;
    // A policy expert: --policy's file, or the built-in policy (as for sim and eval).
    let expert_policy = if wants_policy {
        planner_setup(PlannerKind::Policy, policy.as_ref())?.0
    } else {
        None
    };
    let scenes = scenes.unwrap_or_else(|| registry::training_scenes().map(|s| s.name.to_owned()).collect());
    let loaded = registry::load_scenes(&scenes, &params, data.as_deref())?;
    let sims: Vec<Simulator<'_>> = loaded.iter().map(|s| Simulator::new(s, params)).collect();
    let sensing =
        if kinds().any(|k| k == PlannerKind::Orca || k.shields()) && orca.sensing == planner::OrcaSensing::Robot {
            " --orca-sensing robot"
        } else {
            ""
        };
    let policy_file = match (&policy, wants_policy) {
        (Some(path), true) => format!(" --policy {}", path.display()),
        (None, true) => " (the built-in policy)".to_owned(),
        _ => String::new(),
    };
    let elsewhere: String = expert_in
        .iter()
        .map(|(s, k)| format!(" --expert-in {s}={}", k.name()))
        .collect();
    let config = ImitateConfig {
        seed,
        rounds,
        steps_per_round,
        epochs,
        minibatch,
        learning_rate,
        observation,
        mode,
        pace,
        pedestrians,
        expert: format!("{}{elsewhere}{sensing}{policy_file}", expert.name()),
        scenes,
    };
    if out.join("log.csv").exists() {
        return Err(format!("{} already holds an imitation run", out.display()));
    }
    std::fs::create_dir_all(&out).map_err(|e| format!("cannot create {}: {e}", out.display()))?;
    let json = serde_json::to_string_pretty(&config).map_err(|e| e.to_string())?;
    std::fs::write(out.join("config.json"), json).map_err(|e| format!("cannot write config.json: {e}"))?;
    let pool = rayon::ThreadPoolBuilder::new()
        .num_threads(threads)
        .build()
        .map_err(|e| e.to_string())?;
    let bar = indicatif::ProgressBar::new(rounds as u64);
    bar.set_style(
        indicatif::ProgressStyle::with_template("{elapsed_precise} [{bar:30}] {pos}/{len} rounds, eta {eta} {msg}")
            .map_err(|e| e.to_string())?,
    );
    let one = |kind| make_planner(kind, expert_policy.as_ref(), &params, orca, search);
    let make = || -> Box<dyn Planner> {
        if expert_in.is_empty() {
            one(expert)
        } else {
            Box::new(imitate::SceneExperts {
                default: one(expert),
                by_scene: expert_in.iter().map(|(s, k)| (s.clone(), one(*k))).collect(),
            })
        }
    };
    let mut p = rpl_train::nn::init::init_policy(&params, seed, observation);
    let mut rows = vec![CSV_HEADER.to_owned()];
    let datasets = config.scenes.join(",");
    let note = format!("rpl-train imitate --expert {} (DAgger)", config.expert);
    pool.install(|| {
        imitate::imitate(&config, &sims, &mut p, &make, |log, weights| {
            rows.push(log.csv_row());
            let mut csv = rows.join("\n");
            csv.push('\n');
            rpl_train::trpo::checkpoint::write_atomically(&out.join("log.csv"), csv.as_bytes())
                .map_err(|e| format!("cannot write log.csv: {e}"))?;
            let meta = rpl_core::rplw::Metadata {
                seed,
                iteration: log.round,
                sigma: 0.0,
                datasets: &datasets,
                note: &note,
            };
            planner::save_policy(&out.join("policy.rplw"), weights, observation, &params, &meta)
                .map_err(|e| format!("cannot write policy.rplw: {e}"))?;
            bar.set_message(format!(
                "{} drove: RG {:.1}% HP {:.1}%; loss {:.4}; fitted policy's score {:.1} (RG {:.1} HP {:.1})",
                log.driver, log.rates[0], log.rates[3], log.loss, log.score.score, log.score.rg, log.score.hp
            ));
            bar.inc(1);
            Ok(())
        })
    })?;
    bar.finish();
    eprintln!(
        "imitation run in {}: policy {}",
        out.display(),
        out.join("policy.rplw").display()
    );
    Ok(())
}

fn train(args: TrainArgs) -> Result<(), String> {
    let data = args.data.clone();
    use rpl_train::trpo::checkpoint::Checkpoint;
    use rpl_train::trpo::train::{self, RunDir};
    let world = rpl_train::cluster::world()?;
    let ranks = world.as_ref();
    // Rank 0 opens or creates the run; the others receive its checkpoint (or its error).
    let opened = if ranks.rank() == 0 {
        Some(open_run(ranks.size(), args))
    } else {
        None
    };
    let mut message = match &opened {
        Some(Ok((_, ck))) => [vec![1u8], ck.to_bytes().map_err(|e| e.to_string())?].concat(),
        Some(Err(e)) => [vec![0u8], e.as_bytes().to_vec()].concat(),
        None => Vec::new(),
    };
    ranks.broadcast(&mut message);
    let (run, mut ck) = match opened {
        Some(result) => result?,
        None => match message.split_first() {
            Some((1, bytes)) => (
                RunDir {
                    dir: PathBuf::from("(rank 0's run)"),
                },
                Checkpoint::from_bytes(bytes, std::path::Path::new("rank 0's checkpoint"))?,
            ),
            _ => {
                return Err(format!(
                    "rank 0 could not open the run: {}",
                    String::from_utf8_lossy(message.get(1..).unwrap_or(&[]))
                ))
            }
        },
    };
    let bar = if ranks.rank() == 0 {
        indicatif::ProgressBar::new(ck.config.iterations as u64)
    } else {
        indicatif::ProgressBar::hidden()
    };
    bar.set_style(
        indicatif::ProgressStyle::with_template("{elapsed_precise} [{bar:30}] {pos}/{len} iterations, eta {eta} {msg}")
            .map_err(|e| e.to_string())?,
    );
    bar.set_position(ck.iterations_done as u64);
    train::train(&run, &mut ck, data.as_deref(), ranks, |log| {
        bar.set_message(format!(
            "return {:.0}, RG {:.1}% LC {:.1}% HC {:.1}% HP {:.1}% HO {:.1}%, {:.1} s/it",
            log.avg_discounted_return,
            log.rates[0],
            log.rates[1],
            log.rates[2],
            log.rates[3],
            log.rates[4],
            log.seconds
        ));
        bar.inc(1);
    })?;
    bar.finish();
    if ranks.rank() == 0 {
        eprintln!(
            "run in {}: {} iterations on {} process(es); policy {}",
            run.dir.display(),
            ck.iterations_done,
            ranks.size(),
            run.policy().display()
        );
    }
    Ok(())
}

/// Opens the run to resume (checking that no new-run option differs) or creates a new one.
fn open_run(
    processes: usize,
    args: TrainArgs,
) -> Result<(rpl_train::trpo::train::RunDir, rpl_train::trpo::checkpoint::Checkpoint), String> {
    let TrainArgs {
        data: _,
        out,
        resume,
        scenes,
        iterations,
        batch_steps,
        seed,
        threads: _,
        mode,
        pace,
        pedestrians,
        value_steps,
        fisher_every,
        likelihood,
        progress_shaping,
        companion_term,
        observation,
        learn_sigma,
        max_kl,
        ppo,
        ppo_learning_rate,
        ppo_epochs,
        ppo_lr_follows_sigma,
        shards,
        crowd_speed,
        select_every,
        init_policy,
        sigma_start,
        filters,
        override_penalty,
    } = args;
    let ppo = ppo.then(|| {
        let d = rpl_train::trpo::ppo::Ppo::default();
        rpl_train::trpo::ppo::Ppo {
            learning_rate: ppo_learning_rate.unwrap_or(d.learning_rate),
            epochs: ppo_epochs.unwrap_or(d.epochs),
            learning_rate_follows_sigma: ppo_lr_follows_sigma,
            ..d
        }
    });
    if ppo.is_some() && learn_sigma {
        return Err("--ppo takes σ from the paper's schedule; --learn-sigma is not supported with it".into());
    }
    use rpl_train::trpo::checkpoint::{Checkpoint, RunConfig};
    use rpl_train::trpo::train::RunDir;
    use rpl_train::trpo::TrpoConfig;
    match resume {
        Some(dir) => {
            let run = RunDir { dir };
            let mut ck = Checkpoint::load(&run.checkpoint())?;
            let t = &ck.config.trpo;
            let kept = [
                (
                    "--fisher-every",
                    fisher_every.is_some_and(|v| v as usize != t.fisher_every),
                ),
                (
                    "--value-steps",
                    value_steps.is_some_and(|v| v as usize != t.value_steps),
                ),
                ("--likelihood", likelihood.is_some_and(|v| v != t.likelihood)),
                (
                    "--progress-shaping",
                    progress_shaping.is_some_and(|v| v != t.progress_shaping),
                ),
                (
                    "--companion-term",
                    companion_term.is_some_and(|v| v != t.companion_term),
                ),
                ("--observation", observation.is_some_and(|v| v != ck.config.observation)),
                ("--learn-sigma", learn_sigma && !t.learn_sigma),
                ("--max-kl", max_kl.is_some_and(|v| Some(v) != t.max_kl)),
                ("--ppo", ppo.is_some_and(|v| Some(v) != t.ppo)),
                ("--filters", filters.is_some_and(|v| v != ck.config.filters)),
                (
                    "--override-penalty",
                    override_penalty.is_some_and(|v| v != ck.config.override_penalty),
                ),
                ("--shards", shards.is_some_and(|v| v != ck.config.shards)),
                ("--crowd-speed", crowd_speed.is_some_and(|v| v != ck.config.crowd_speed)),
                ("--init-policy", init_policy.is_some()),
                ("--sigma-start", sigma_start.is_some_and(|v| v != t.sigma_start)),
            ];
            if let Some((option, _)) = kept.iter().find(|(_, differs)| *differs) {
                return Err(format!(
                    "{} was started with another {option} ({}); a resumed run keeps its settings",
                    run.dir.display(),
                    run.config().display()
                ));
            }
            if let Some(n) = iterations {
                ck.config.iterations = n;
            }
            if let Some(k) = select_every {
                ck.config.select_every = k;
            }
            Ok((run, ck))
        }
        None => {
            let dir = out.ok_or("--out RUN is needed for a new run")?;
            // Checked before the run's directory is made (a resumed run is checked by train::train).
            let shards = shards.unwrap_or(DEFAULT_SHARDS);
            if processes > shards as usize {
                return Err(format!(
                    "{processes} processes for a run of {shards} shards: each process needs at least one shard \
                     (start the run with --shards {processes} or more, or use fewer processes)"
                ));
            }
            let scenes = scenes.unwrap_or_else(|| registry::training_scenes().map(|s| s.name.to_owned()).collect());
            let config = RunConfig {
                seed,
                iterations: iterations.unwrap_or(1200),
                batch_steps,
                scenes,
                mode,
                pace,
                pedestrians,
                observation: observation.unwrap_or_default(),
                params: Params::PAPER,
                shards,
                crowd_speed: crowd_speed.unwrap_or(1.0),
                select_every: select_every.unwrap_or(0),
                init_policy: None,
                filters: filters.unwrap_or_default(),
                override_penalty: override_penalty.unwrap_or(match filters {
                    Some(Filters::Penalty) => 1.0,
                    _ => 0.0,
                }),
                trpo: TrpoConfig {
                    value_steps: value_steps.unwrap_or(1) as usize,
                    fisher_every: fisher_every.map_or(TrpoConfig::default().fisher_every, |n| n as usize),
                    likelihood: likelihood.unwrap_or_default(),
                    progress_shaping: progress_shaping.unwrap_or(0.0),
                    companion_term: companion_term.unwrap_or(0.0),
                    learn_sigma,
                    max_kl,
                    ppo,
                    sigma_start: sigma_start.unwrap_or(TrpoConfig::default().sigma_start),
                    ..Default::default()
                },
            };
            // A warm start: the file's weights replace the seed's random policy (the value network stays random).
            let start = match &init_policy {
                Some(path) => {
                    let p = planner::load_policy(path).map_err(|e| e.to_string())?;
                    if p.layout != config.observation || p.params != config.params {
                        return Err(format!(
                            "{} was trained with another observation or other parameters ({} observation) than this \
                             run ({} observation, the paper's parameters)",
                            path.display(),
                            p.layout.name(),
                            config.observation.name()
                        ));
                    }
                    Some((format!("{} (checksum {:#010x})", path.display(), p.checksum), p.weights))
                }
                None => None,
            };
            let config = RunConfig {
                init_policy: start.as_ref().map(|(what, _)| what.clone()),
                ..config
            };
            let run = RunDir::create(dir, &config)?;
            let mut ck = Checkpoint::new(config);
            if let Some((_, weights)) = start {
                ck.policy.copy_from_slice(&weights.flat);
            }
            // Iteration 0's checkpoint, so a run stopped in its first iteration resumes (and shows its start).
            ck.save(&run.checkpoint())
                .map_err(|e| format!("cannot write {}: {e}", run.checkpoint().display()))?;
            Ok((run, ck))
        }
    }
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
