//! `rpl-train train`: a PO-TRPO run, new or resumed, with its settings.

use crate::{finite_non_negative, finite_positive, observation_layout};
use rpl_core::observation::Layout;
use rpl_train::planner;
use rpl_train::scene::{registry, Mode};
use rpl_train::sim::companion::CompanionPace;
use rpl_train::sim::crowd::Pedestrians;
use rpl_train::trpo::checkpoint::RunConfig;
use rpl_train::trpo::shielded::Filters;
use std::path::PathBuf;

/// The episodes a training or imitation run draws, beside its scenes (each a new run's setting).
#[derive(clap::Args)]
pub struct RunEpisodeArgs {
    /// SCN, solo or mixed (each episode either with equal odds; the default).
    #[arg(long, value_enum)]
    pub mode: Option<Mode>,
    /// The companion's pace (default capped-at-robot-limit).
    #[arg(hide_short_help = true, help_heading = rpl_train::RESEARCH_HELP, long, value_enum)]
    pub pace: Option<CompanionPace>,
    /// Pedestrians replayed as recorded (the paper's, the default), reacting to the robot all around
    /// (rpl_train::sim::crowd), `human`: reacting as recorded people do (rpl_train::sim::human, the fitted model),
    /// or `mixed` / `mixed-human`: each episode replayed or the other kind with equal odds.
    #[arg(long, value_enum)]
    pub pedestrians: Option<Pedestrians>,
    /// The human-like people's model as JSON (`rpl-train fit-crowd` writes one; default: the fitted model built
    /// in, `docs/crowd-model.md`).
    #[arg(hide_short_help = true, help_heading = rpl_train::RESEARCH_HELP, long, value_parser = crate::human_model_file)]
    pub human_model: Option<rpl_train::sim::human::HumanModel>,
}

/// The options of `rpl-train train`.
#[derive(clap::Args)]
pub struct TrainArgs {
    /// The crowd data directory (not needed for --scenes corridor).
    #[arg(long, env = "RPL_DATA_DIR")]
    pub data: Option<PathBuf>,
    /// The run directory to create.
    #[arg(long, required_unless_present = "resume")]
    pub out: Option<PathBuf>,
    /// Continue the run in this directory (bit-identically); --iterations may raise its target.
    #[arg(long, conflicts_with = "out")]
    pub resume: Option<PathBuf>,
    /// Training scenes, comma-separated (default: the paper's public ones; `corridor` needs no data).
    #[arg(long, value_delimiter = ',')]
    pub scenes: Option<Vec<String>>,
    /// The iterations to reach (default 1200; a resumed run may raise its target).
    #[arg(long)]
    pub iterations: Option<u32>,
    /// Steps per iteration's batch (default 50,000, the paper's). A new run's setting.
    #[arg(hide_short_help = true, help_heading = rpl_train::RESEARCH_HELP, long)]
    pub batch_steps: Option<usize>,
    /// The seed that fixes the whole run (default 0). A new run's setting.
    #[arg(long)]
    pub seed: Option<u64>,
    /// Worker threads (0: one per core). The run is the same for any number.
    #[arg(long, default_value_t = 0)]
    pub threads: usize,
    #[command(flatten)]
    pub episodes: RunEpisodeArgs,
    /// Value-network trust-region steps per iteration, each under ε₁ (default 1, the paper's). A new
    /// run's setting: a resumed run keeps its own.
    #[arg(hide_short_help = true, help_heading = rpl_train::RESEARCH_HELP, long, value_parser = clap::value_parser!(u32).range(1..=100))]
    pub value_steps: Option<u32>,
    /// The Fisher-vector products on every N-th trajectory (default 10, rllab's 10%; 1: the whole batch). A
    /// new run's setting.
    #[arg(hide_short_help = true, help_heading = rpl_train::RESEARCH_HELP, long, value_parser = clap::value_parser!(u32).range(1..=1000))]
    pub fisher_every: Option<u32>,
    /// The probability of a sampled action: `gaussian` (the paper's) or `censored` (a clamped sample's is
    /// the mass beyond the limit; rpl_train::trpo::Likelihood). A new run's setting.
    #[arg(hide_short_help = true, help_heading = rpl_train::RESEARCH_HELP, long, value_enum)]
    pub likelihood: Option<rpl_train::trpo::Likelihood>,
    /// The policy's observation: `paper` (Eq. 11's 21 values, the default) or `motion` (with each
    /// pedestrian slot's velocity, slots kept per tracked person; rpl_core::observation). A new run's setting.
    #[arg(hide_short_help = true, help_heading = rpl_train::RESEARCH_HELP, long, value_parser = observation_layout)]
    pub observation: Option<Layout>,
    /// W of the potential-based progress shaping γΦ(s') − Φ(s), Φ = −W·d_g (per metre; default 0, the
    /// paper's reward). A new run's setting.
    #[arg(hide_short_help = true, help_heading = rpl_train::RESEARCH_HELP, long, value_parser = finite_non_negative)]
    pub progress_shaping: Option<f32>,
    /// W of the companion term: every step costs W per metre the robot is outside 0.5-1.5 m of its walking
    /// companion (default 0, the paper's reward; rpl_train::trpo::TrpoConfig::companion_term). A new run's
    /// setting.
    #[arg(hide_short_help = true, help_heading = rpl_train::RESEARCH_HELP, long, value_parser = finite_non_negative)]
    pub companion_term: Option<f32>,
    /// The companion term's far edge (m; default 1.5): the band it keeps the robot in runs from 0.5 m to this.
    /// A new run's setting.
    #[arg(hide_short_help = true, help_heading = rpl_train::RESEARCH_HELP, long, requires = "companion_term", value_parser = finite_positive)]
    pub companion_far: Option<f32>,
    /// Learn a state-independent log σ per action component (from 0.5) instead of the paper's schedule
    /// (rpl_train::trpo::TrpoConfig::learn_sigma). A new run's setting.
    #[arg(hide_short_help = true, help_heading = rpl_train::RESEARCH_HELP, long)]
    pub learn_sigma: bool,
    /// Cap the policy step's KL bound at E (default: none, the paper's 0.01/σ, which reaches 0.2 at σ = 0.05;
    /// rpl_train::trpo::TrpoConfig::max_kl). A new run's setting.
    #[arg(hide_short_help = true, help_heading = rpl_train::RESEARCH_HELP, long, value_parser = finite_positive)]
    pub max_kl: Option<f32>,
    /// The policy step: PPO's clipped surrogate with Adam (rpl_train::trpo::ppo; a departure from the paper)
    /// instead of PO-TRPO's trust region. A new run's setting.
    #[arg(hide_short_help = true, help_heading = rpl_train::RESEARCH_HELP, long)]
    pub ppo: bool,
    /// With --ppo: Adam's step size (default 3e-4). A new run's setting.
    #[arg(hide_short_help = true, help_heading = rpl_train::RESEARCH_HELP, long, requires = "ppo", value_parser = finite_positive)]
    pub ppo_learning_rate: Option<f32>,
    /// With --ppo: passes over the batch per iteration (default 4). A new run's setting.
    #[arg(hide_short_help = true, help_heading = rpl_train::RESEARCH_HELP, long, requires = "ppo", value_parser = clap::value_parser!(u32).range(1..=100))]
    pub ppo_epochs: Option<u32>,
    /// With --ppo: Adam's step size follows σ (LR · σ / σ_start; rpl_train::trpo::ppo::Ppo). A new run's
    /// setting.
    #[arg(hide_short_help = true, help_heading = rpl_train::RESEARCH_HELP, long, requires = "ppo")]
    pub ppo_lr_follows_sigma: bool,
    /// Shards every sum over the batch is taken over (rpl_train::cluster): the run gives the same bits on any
    /// number of MPI processes up to N (default 1: the trainer's arithmetic before shards). A new run's setting.
    #[arg(long, value_parser = clap::value_parser!(u32).range(1..=4096))]
    pub shards: Option<u32>,
    /// Replay the training scenes' people F times as fast along their recorded paths (default 1, as
    /// recorded; a departure from the paper: rpl_train::scene::Scene::with_crowd_speed). A new run's setting.
    #[arg(hide_short_help = true, help_heading = rpl_train::RESEARCH_HELP, long, value_parser = crowd_speed_factor)]
    pub crowd_speed: Option<f32>,
    /// Every K iterations, score the policy on the training scenes (rpl_train::trpo::select) and keep the best
    /// so far as RUN/best-policy.rplw with RUN/best.json (default: never). It does not change the run.
    #[arg(hide_short_help = true, help_heading = rpl_train::RESEARCH_HELP, long)]
    pub select_every: Option<u32>,
    /// Start the policy from this .rplw file (e.g. `rpl-train imitate`'s) instead of random weights (a
    /// departure from the paper); its observation layout and parameters must be the run's. A new run's setting.
    #[arg(hide_short_help = true, help_heading = rpl_train::RESEARCH_HELP, long)]
    pub init_policy: Option<PathBuf>,
    /// The exploration σ at iteration 0 (default 0.5, the paper's), falling linearly to 0.05 at iteration 100;
    /// a warm-started policy may begin at 0.05. A new run's setting.
    #[arg(hide_short_help = true, help_heading = rpl_train::RESEARCH_HELP, long, value_parser = sigma_value)]
    pub sigma_start: Option<f32>,
    /// Train behind the robot's two safety filters (a departure from the paper, rpl_train::trpo::shielded):
    /// none (the paper's), environment (the filtered action executed, the sampled one learned from), penalty
    /// (and --override-penalty per unit the filters move the action) or executed (the filtered action learned
    /// from). A new run's setting.
    #[arg(hide_short_help = true, help_heading = rpl_train::RESEARCH_HELP, long, value_enum)]
    pub filters: Option<Filters>,
    /// With --filters penalty: the reward lost per unit of override, |Δv_T| + |Δv_R| (default 1).
    #[arg(hide_short_help = true, help_heading = rpl_train::RESEARCH_HELP, long)]
    pub override_penalty: Option<f32>,
}

pub fn sigma_value(s: &str) -> Result<f32, String> {
    match s.parse::<f32>() {
        Ok(v) if (0.01..=2.0).contains(&v) => Ok(v),
        _ => Err(format!("'{s}' is not a σ from 0.01 to 2")),
    }
}

pub fn crowd_speed_factor(s: &str) -> Result<f32, String> {
    match s.parse::<f32>() {
        Ok(v) if (0.5..=2.0).contains(&v) => Ok(v),
        _ => Err(format!("'{s}' is not a speed factor from 0.5 to 2")),
    }
}

pub fn train(args: TrainArgs) -> Result<(), String> {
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

impl TrainArgs {
    /// `base` with every run setting these options give (a new run's defaults, or a resumed run's own), so that
    /// a new option is declared once and set here once.
    fn settings_on(&self, base: RunConfig) -> Result<RunConfig, String> {
        let mut c = base;
        let t = &mut c.trpo;
        macro_rules! set {
            ($field:expr, $option:expr) => {
                if let Some(v) = $option {
                    $field = v;
                }
            };
        }
        set!(c.seed, self.seed);
        set!(c.iterations, self.iterations);
        set!(c.batch_steps, self.batch_steps);
        set!(c.scenes, self.scenes.clone());
        set!(c.mode, self.episodes.mode);
        set!(c.pace, self.episodes.pace);
        set!(c.pedestrians, self.episodes.pedestrians);
        set!(c.human_model, self.episodes.human_model);
        set!(c.observation, self.observation);
        set!(c.shards, self.shards);
        set!(c.crowd_speed, self.crowd_speed);
        set!(c.select_every, self.select_every);
        set!(t.value_steps, self.value_steps.map(|v| v as usize));
        set!(t.fisher_every, self.fisher_every.map(|v| v as usize));
        set!(t.likelihood, self.likelihood);
        set!(t.progress_shaping, self.progress_shaping);
        set!(t.companion_term, self.companion_term);
        set!(t.companion_far, self.companion_far);
        set!(t.sigma_start, self.sigma_start);
        t.learn_sigma |= self.learn_sigma;
        set!(t.max_kl, self.max_kl.map(Some));
        if self.ppo {
            let d = t.ppo.unwrap_or_default();
            t.ppo = Some(rpl_train::trpo::ppo::Ppo {
                learning_rate: self.ppo_learning_rate.unwrap_or(d.learning_rate),
                epochs: self.ppo_epochs.unwrap_or(d.epochs),
                learning_rate_follows_sigma: self.ppo_lr_follows_sigma || d.learning_rate_follows_sigma,
                ..d
            });
        }
        if t.ppo.is_some() && t.learn_sigma {
            return Err("--ppo takes σ from the paper's schedule; --learn-sigma is not supported with it".into());
        }
        // The penalty treatment's default weight is 1, unless the run already has one.
        match (self.override_penalty, self.filters) {
            (Some(w), _) => c.override_penalty = w,
            (None, Some(Filters::Penalty)) if c.filters != Filters::Penalty => c.override_penalty = 1.0,
            _ => {}
        }
        set!(c.filters, self.filters);
        Ok(c)
    }
}

/// The command-line option behind a run setting's place in `config.json` (`trpo.max_kl` is `--max-kl`).
pub fn option_of(path: &[&str]) -> String {
    match path {
        ["human_model", ..] => "--human-model".into(),
        [.., "ppo", "learning_rate_follows_sigma"] => "--ppo-lr-follows-sigma".into(),
        [.., "ppo", field] => format!("--ppo-{}", field.replace('_', "-")),
        [.., field] => format!("--{}", field.replace('_', "-")),
        [] => "an option".into(),
    }
}

/// The settings (as their options) in which two run configurations differ.
pub fn differing_settings(a: &RunConfig, b: &RunConfig) -> Vec<String> {
    fn walk(a: &serde_json::Value, b: &serde_json::Value, path: &mut Vec<String>, out: &mut Vec<String>) {
        match (a, b) {
            (serde_json::Value::Object(x), serde_json::Value::Object(y)) => {
                for (k, v) in x {
                    path.push(k.clone());
                    walk(v, y.get(k).unwrap_or(&serde_json::Value::Null), path, out);
                    path.pop();
                }
            }
            _ if a != b => out.push(option_of(&path.iter().map(String::as_str).collect::<Vec<_>>())),
            _ => {}
        }
    }
    let (mut path, mut out) = (Vec::new(), Vec::new());
    match (serde_json::to_value(a), serde_json::to_value(b)) {
        (Ok(x), Ok(y)) => walk(&x, &y, &mut path, &mut out),
        _ => out.push("a setting that cannot be written as JSON".into()),
    }
    out.dedup();
    out
}

/// A new run's settings where no option says otherwise: the paper's, on its public training scenes.
fn defaults() -> RunConfig {
    RunConfig::paper(registry::training_scene_names())
}

/// Opens the run to resume (checking that no new-run option differs) or creates a new one.
pub fn open_run(
    processes: usize,
    args: TrainArgs,
) -> Result<(rpl_train::trpo::train::RunDir, rpl_train::trpo::checkpoint::Checkpoint), String> {
    use rpl_train::trpo::checkpoint::Checkpoint;
    use rpl_train::trpo::train::RunDir;
    match &args.resume {
        Some(dir) => {
            let run = RunDir { dir: dir.clone() };
            let mut ck = Checkpoint::load(&run.checkpoint())?;
            if args.init_policy.is_some() {
                return Err(format!(
                    "{} is a run already begun: --init-policy starts a new run only",
                    run.dir.display()
                ));
            }
            let wanted = args.settings_on(ck.config.clone())?;
            // What a resumed run may change: its target and how often it keeps its best policy.
            let kept = RunConfig {
                iterations: ck.config.iterations,
                select_every: ck.config.select_every,
                ..wanted.clone()
            };
            if let Some(option) = differing_settings(&kept, &ck.config).first() {
                return Err(format!(
                    "{} was started with another {option} ({}); a resumed run keeps its settings",
                    run.dir.display(),
                    run.config().display()
                ));
            }
            ck.config = wanted;
            Ok((run, ck))
        }
        None => {
            let dir = args.out.clone().ok_or("--out RUN is needed for a new run")?;
            let config = args.settings_on(defaults())?;
            // Checked before the run's directory is made (a resumed run is checked by train::train).
            if processes > config.shards as usize {
                return Err(format!(
                    "{processes} processes for a run of {} shards: each process needs at least one shard \
                     (start the run with --shards {processes} or more, or use fewer processes)",
                    config.shards
                ));
            }
            // A warm start: the file's weights replace the seed's random policy (the value network stays random).
            let start = match &args.init_policy {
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

#[cfg(test)]
mod tests {
    use super::*;
    use clap::Parser;

    fn settings(args: &[&str]) -> RunConfig {
        let cli = crate::Cli::parse_from(["rpl-train", "train", "--out", "RUN"].iter().chain(args));
        let crate::Command::Train(a) = cli.command else {
            panic!("not a train command")
        };
        a.settings_on(defaults()).expect("valid settings")
    }

    #[test]
    fn a_setting_that_differs_is_named_by_its_option() {
        let base = settings(&[]);
        assert!(differing_settings(&base, &base).is_empty());
        for (args, option) in [
            (&["--max-kl", "0.02"][..], "--max-kl"),
            (&["--companion-term", "20"], "--companion-term"),
            (&["--seed", "3"], "--seed"),
            (&["--pedestrians", "human"], "--pedestrians"),
            (&["--ppo"], "--ppo"),
            (&["--filters", "penalty"], "--filters"),
        ] {
            let other = settings(args);
            assert_eq!(
                differing_settings(&other, &base).first().map(String::as_str),
                Some(option),
                "{args:?}"
            );
        }
        let orca_rule = concat!(env!("CARGO_MANIFEST_DIR"), "/../docs/crowd-model/orca-rule/model.json");
        let other = settings(&["--human-model", orca_rule]);
        assert_eq!(other.human_model, rpl_train::sim::human::HumanModel::ORCA_RULE_FIT);
        assert_eq!(differing_settings(&other, &base), ["--human-model"]);
        let (a, b) = (
            settings(&["--ppo"]),
            settings(&["--ppo", "--ppo-learning-rate", "0.001"]),
        );
        assert_eq!(differing_settings(&a, &b), ["--ppo-learning-rate"]);
    }

    #[test]
    fn the_penalty_treatment_weighs_one_unless_told() {
        assert_eq!(settings(&["--filters", "penalty"]).override_penalty, 1.0);
        assert_eq!(
            settings(&["--filters", "penalty", "--override-penalty", "3"]).override_penalty,
            3.0
        );
        assert_eq!(settings(&["--filters", "environment"]).override_penalty, 0.0);
    }
}
