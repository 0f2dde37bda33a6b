//! A training run: initialisation, iterations, the per-iteration log, atomic checkpoints and resumption.
//!
//! A run directory holds `config.json` (what was asked), `checkpoint.bin` (a magic, postcard, CRC-32: the
//! configuration, the iteration count and both networks' parameters; older files without the magic still
//! load), `log.csv` (one row per iteration), `returns.svg` (the
//! average discounted return per iteration, like Fig. 5) and `policy.rplw` (the latest policy). All
//! randomness derives from (seed, iteration, episode), so a resumed run continues bit-identically.

use super::batch::{self, Trajectory};
use super::{gae, normalise, policy_step, value_step, ActionBounds, Exploration, TrpoConfig};
use crate::nn::value;
use crate::planner::save_policy;
use crate::rollout::derive;
use crate::scene::{EpisodeConfig, Mode};
use crate::sim::companion::CompanionPace;
use crate::sim::crowd::Pedestrians;
use crate::sim::Simulator;
use rand::SeedableRng;
use rand_chacha::ChaCha8Rng;
use rand_distr::{Distribution, Uniform};
use rpl_core::observation::{index, Layout, OBS_DIM};
use rpl_core::policy::{layout, PolicyWeights, H1, H2, LSTM, N_PARAMS};
use rpl_core::rplw::Metadata;
use rpl_core::termination::Outcome;
use rpl_core::Params;
use std::io::Write;
use std::path::{Path, PathBuf};

/// Everything that defines a run.
#[derive(Clone, Debug, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct RunConfig {
    pub seed: u64,
    pub iterations: u32,
    pub batch_steps: usize,
    pub scenes: Vec<String>,
    pub mode: Mode,
    pub pace: CompanionPace,
    /// How the pedestrians move (replayed, the paper's; or reactive, a departure: `sim::crowd`).
    #[serde(default)]
    pub pedestrians: Pedestrians,
    /// The policy's observation (Eq. 11, the paper's; or with motion, a departure: `rpl_core::observation`).
    #[serde(default)]
    pub observation: Layout,
    pub trpo: TrpoConfig,
}

/// The state of a run after `iterations_done` iterations.
#[derive(Clone, Debug, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct Checkpoint {
    pub config: RunConfig,
    pub iterations_done: u32,
    pub policy: Vec<f32>,
    pub value: Vec<f32>,
    /// The learned log σ of (v_T, v_R) ([`TrpoConfig::learn_sigma`]); None: σ follows the schedule.
    pub log_sigma: Option<[f32; 2]>,
}

impl Checkpoint {
    /// The exploration σ of (v_T, v_R) for the next iteration.
    pub fn sigma(&self) -> [f32; 2] {
        match self.log_sigma {
            Some(l) => l.map(libm::expf),
            None => [self.config.trpo.sigma(self.iterations_done); 2],
        }
    }
}

/// One row of `log.csv`.
#[derive(Clone, Debug, Default)]
pub struct IterationLog {
    pub iteration: u32,
    pub avg_discounted_return: f64,
    pub episodes: usize,
    pub steps: usize,
    /// Rates of RG, LC, HC, HP, HO, TO in percent.
    pub rates: [f64; 6],
    pub mean_kl: f64,
    pub surrogate_gain: f64,
    pub line_search_steps: usize,
    pub accepted: bool,
    /// The exploration σ of v_T this iteration sampled with (the schedule's, or the learned one).
    pub sigma: f32,
    /// σ of v_R (the schedule gives both the same; added with the learned log σ, before `seconds`).
    pub sigma_r: f32,
    pub value_loss_before: f64,
    pub value_loss_after: f64,
    /// 1 − (the value network's squared error before its step) / (the variance of its targets): how much of
    /// the returns the baseline behind this iteration's advantages explains. (Added after the paper run of
    /// `docs/paper-run-seed0`, whose log has no such column.)
    pub value_explained_variance: f64,
    pub seconds: f64,
    /// [`crate::trpo::PolicyStep::predicted_kl`] (added 2026-12-16: logs written before lack the column; the
    /// wall-clock seconds stay the last column).
    pub predicted_kl: f64,
}

pub const CSV_HEADER: &str = "iteration,avg_discounted_return,episodes,steps,RG,LC,HC,HP,HO,TO,mean_kl,surrogate_gain,line_search_steps,accepted,sigma,value_loss_before,value_loss_after,value_explained_variance,predicted_kl,sigma_r,seconds";

impl IterationLog {
    pub fn csv_row(&self) -> String {
        let r = &self.rates;
        format!(
            "{},{:.4},{},{},{:.2},{:.2},{:.2},{:.2},{:.2},{:.2},{:.6e},{:.6e},{},{},{:.4},{:.6e},{:.6e},{:.4},{:.6e},{:.4},{:.3}",
            self.iteration,
            self.avg_discounted_return,
            self.episodes,
            self.steps,
            r[0],
            r[1],
            r[2],
            r[3],
            r[4],
            r[5],
            self.mean_kl,
            self.surrogate_gain,
            self.line_search_steps,
            self.accepted as u8,
            self.sigma,
            self.value_loss_before,
            self.value_loss_after,
            self.value_explained_variance,
            self.predicted_kl,
            self.sigma_r,
            self.seconds
        )
    }
}

/// Pedestrians' velocities are divided by this (m/s): brisk walking.
const PEDESTRIAN_SPEED_SCALE: f32 = 2.0;

/// The fixed input normalisation: distances by their ranges, angles by π, the robot's velocities by their
/// limits, pedestrians' by [`PEDESTRIAN_SPEED_SCALE`]; inputs `layout` does not use by 0.
fn input_scale(params: &Params, layout: Layout) -> [f32; OBS_DIM] {
    use index::*;
    let pi = core::f32::consts::PI;
    let mut s = [1.0 / pi; OBS_DIM];
    for (k, v) in s.iter_mut().enumerate().skip(PED_VEL) {
        *v = if k < layout.dim() {
            1.0 / PEDESTRIAN_SPEED_SCALE
        } else {
            0.0
        };
    }
    s[GOAL_D] = 0.1;
    s[V_T] = 1.0 / params.v_t_max;
    s[V_R] = 1.0 / params.v_r_max;
    for j in 0..rpl_core::N_PED {
        s[PED + 2 * j] = 1.0 / params.ped_range;
    }
    s[COM_D] = 1.0 / params.stray_distance;
    for at in [OBS_FRONT, OBS_LEFT_NEAR, OBS_RIGHT_NEAR, OBS_LEFT_FAR, OBS_RIGHT_FAR] {
        s[at] = 1.0 / params.obs_range;
    }
    s
}

fn xavier(rng: &mut ChaCha8Rng, out: &mut [f32], fan_in: usize, fan_out: usize, gain: f32) {
    let limit = gain * (6.0 / (fan_in + fan_out) as f32).sqrt();
    let u = Uniform::new(-limit, limit).expect("finite limits");
    for v in out {
        *v = u.sample(rng);
    }
}

/// Initial policy: Xavier-uniform weights, zero biases but a forget-gate bias of 1 (the usual LSTM
/// start), a head 100 times smaller than Xavier whose bias starts the robot at half speed straight ahead,
/// and the fixed input normalisation. The first layer's rows of inputs `observation` does not use stay 0 (and
/// the random draws are those of the paper's 21-input network for the paper layout).
pub fn init_policy(params: &Params, seed: u64, observation: Layout) -> Vec<f32> {
    let mut rng = ChaCha8Rng::seed_from_u64(derive(seed, u64::MAX, 1));
    let mut p = vec![0.0f32; N_PARAMS];
    let dim = observation.dim();
    p[layout::OBS_SCALE].copy_from_slice(&input_scale(params, observation));
    xavier(&mut rng, &mut p[layout::W1][..dim * H1], dim, H1, 1.0);
    xavier(&mut rng, &mut p[layout::W2], H1, H2, 1.0);
    xavier(&mut rng, &mut p[layout::W_LSTM], H2 + LSTM, LSTM, 1.0);
    p[layout::B_LSTM][LSTM..2 * LSTM].fill(1.0);
    xavier(&mut rng, &mut p[layout::W_HEAD], LSTM, 2, 0.01);
    p[layout::B_HEAD][0] = 0.5 * params.v_t_max;
    p
}

/// Initial value network: Xavier-uniform, the output layer 100 times smaller; as in [`init_policy`], the
/// first layer's rows of unused inputs stay 0.
pub fn init_value(seed: u64, observation: Layout) -> Vec<f32> {
    let mut rng = ChaCha8Rng::seed_from_u64(derive(seed, u64::MAX, 2));
    let mut p = vec![0.0f32; value::layout::N_PARAMS];
    let sizes = [observation.dim(), 256, 64, 16, 1];
    for l in 0..value::layout::LAYERS {
        let gain = if l + 1 == value::layout::LAYERS { 0.01 } else { 1.0 };
        let w = &mut p[value::layout::weights(l)];
        xavier(
            &mut rng,
            &mut w[..sizes[l] * sizes[l + 1]],
            sizes[l],
            sizes[l + 1],
            gain,
        );
    }
    p
}

/// The first bytes of a checkpoint file (version 5; versions 2 to 4 begin `RPLCKPT2` to `RPLCKPT4`, version 1
/// had none).
pub const CHECKPOINT_MAGIC: &[u8; 8] = b"RPLCKPT5";
/// The magic of version 4 (before the learned log σ).
pub const CHECKPOINT_MAGIC_V4: &[u8; 8] = b"RPLCKPT4";
/// The magic of version 3 (before the configuration was stored as JSON).
pub const CHECKPOINT_MAGIC_V3: &[u8; 8] = b"RPLCKPT3";
/// The magic of version 2 (before `RunConfig::pedestrians`).
pub const CHECKPOINT_MAGIC_V2: &[u8; 8] = b"RPLCKPT2";

/// Version 5's body: the configuration as JSON, so options added later (with a serde default) need no new
/// version; the networks as postcard; the learned log σ (empty when σ follows the schedule).
#[derive(serde::Serialize, serde::Deserialize)]
struct CheckpointFile {
    config_json: String,
    iterations_done: u32,
    policy: Vec<f32>,
    value: Vec<f32>,
    log_sigma: Vec<f32>,
}

/// Version 4's body (before the learned log σ).
#[derive(serde::Serialize, serde::Deserialize)]
struct CheckpointFileV4 {
    config_json: String,
    iterations_done: u32,
    policy: Vec<f32>,
    value: Vec<f32>,
}

/// The checkpoint layouts of versions 1 to 3, read so older runs can be resumed.
pub mod legacy {
    use super::*;

    /// The trainer's configuration of version 1 (before `value_steps`).
    #[derive(serde::Serialize, serde::Deserialize)]
    pub struct TrpoConfigV1 {
        pub gamma: f32,
        pub lambda: f32,
        pub kl_times_sigma: f32,
        pub value_kl: f32,
        pub cg_iterations: usize,
        pub cg_damping: f32,
        pub backtrack_ratio: f32,
        pub max_backtracks: usize,
        pub fisher_every: usize,
        pub sigma_start: f32,
        pub sigma_end: f32,
        pub sigma_decay_iterations: u32,
    }

    /// The trainer's configuration of versions 2 and 3 (before `likelihood` and `progress_shaping`).
    #[derive(serde::Serialize, serde::Deserialize)]
    pub struct TrpoConfigV2 {
        pub gamma: f32,
        pub lambda: f32,
        pub kl_times_sigma: f32,
        pub value_kl: f32,
        pub value_steps: usize,
        pub cg_iterations: usize,
        pub cg_damping: f32,
        pub backtrack_ratio: f32,
        pub max_backtracks: usize,
        pub fisher_every: usize,
        pub sigma_start: f32,
        pub sigma_end: f32,
        pub sigma_decay_iterations: u32,
    }

    impl From<TrpoConfigV1> for TrpoConfig {
        fn from(t: TrpoConfigV1) -> Self {
            TrpoConfigV2 {
                gamma: t.gamma,
                lambda: t.lambda,
                kl_times_sigma: t.kl_times_sigma,
                value_kl: t.value_kl,
                value_steps: 1,
                cg_iterations: t.cg_iterations,
                cg_damping: t.cg_damping,
                backtrack_ratio: t.backtrack_ratio,
                max_backtracks: t.max_backtracks,
                fisher_every: t.fisher_every,
                sigma_start: t.sigma_start,
                sigma_end: t.sigma_end,
                sigma_decay_iterations: t.sigma_decay_iterations,
            }
            .into()
        }
    }

    impl From<TrpoConfigV2> for TrpoConfig {
        fn from(t: TrpoConfigV2) -> Self {
            TrpoConfig {
                gamma: t.gamma,
                lambda: t.lambda,
                kl_times_sigma: t.kl_times_sigma,
                value_kl: t.value_kl,
                value_steps: t.value_steps,
                cg_iterations: t.cg_iterations,
                cg_damping: t.cg_damping,
                backtrack_ratio: t.backtrack_ratio,
                max_backtracks: t.max_backtracks,
                fisher_every: t.fisher_every,
                sigma_start: t.sigma_start,
                sigma_end: t.sigma_end,
                sigma_decay_iterations: t.sigma_decay_iterations,
                ..TrpoConfig::default()
            }
        }
    }

    /// Versions 1 and 2: the run configuration before `pedestrians` (all replayed), flat; version 1 also
    /// before `TrpoConfig::value_steps` ([`TrpoConfigV1`]).
    #[derive(serde::Serialize, serde::Deserialize)]
    pub struct CheckpointBefore3<T> {
        pub seed: u64,
        pub iterations: u32,
        pub batch_steps: usize,
        pub scenes: Vec<String>,
        pub mode: Mode,
        pub pace: CompanionPace,
        pub trpo: T,
        pub iterations_done: u32,
        pub policy: Vec<f32>,
        pub value: Vec<f32>,
    }

    pub type CheckpointV1 = CheckpointBefore3<TrpoConfigV1>;
    pub type CheckpointV2 = CheckpointBefore3<TrpoConfigV2>;

    impl<T: Into<TrpoConfig>> From<CheckpointBefore3<T>> for Checkpoint {
        fn from(c: CheckpointBefore3<T>) -> Self {
            Checkpoint {
                config: RunConfig {
                    seed: c.seed,
                    iterations: c.iterations,
                    batch_steps: c.batch_steps,
                    scenes: c.scenes,
                    mode: c.mode,
                    pace: c.pace,
                    pedestrians: Pedestrians::Replay,
                    observation: Layout::Paper,
                    trpo: c.trpo.into(),
                },
                iterations_done: c.iterations_done,
                policy: c.policy,
                value: c.value,
                log_sigma: None,
            }
        }
    }

    /// Version 3's run configuration (postcard, with `pedestrians`).
    #[derive(serde::Serialize, serde::Deserialize)]
    pub struct RunConfigV3 {
        pub seed: u64,
        pub iterations: u32,
        pub batch_steps: usize,
        pub scenes: Vec<String>,
        pub mode: Mode,
        pub pace: CompanionPace,
        pub pedestrians: Pedestrians,
        pub trpo: TrpoConfigV2,
    }

    #[derive(serde::Serialize, serde::Deserialize)]
    pub struct CheckpointV3 {
        pub config: RunConfigV3,
        pub iterations_done: u32,
        pub policy: Vec<f32>,
        pub value: Vec<f32>,
    }

    impl From<CheckpointV3> for Checkpoint {
        fn from(c: CheckpointV3) -> Self {
            let r = c.config;
            Checkpoint {
                config: RunConfig {
                    seed: r.seed,
                    iterations: r.iterations,
                    batch_steps: r.batch_steps,
                    scenes: r.scenes,
                    mode: r.mode,
                    pace: r.pace,
                    pedestrians: r.pedestrians,
                    observation: Layout::Paper,
                    trpo: r.trpo.into(),
                },
                iterations_done: c.iterations_done,
                policy: c.policy,
                value: c.value,
                log_sigma: None,
            }
        }
    }
}

impl Checkpoint {
    pub fn new(config: RunConfig, params: &Params) -> Self {
        let policy = init_policy(params, config.seed, config.observation);
        let value = init_value(config.seed, config.observation);
        let log_sigma = config
            .trpo
            .learn_sigma
            .then(|| [libm::logf(config.trpo.sigma_start); 2]);
        Checkpoint {
            config,
            iterations_done: 0,
            policy,
            value,
            log_sigma,
        }
    }

    /// The file: [`CHECKPOINT_MAGIC`], the postcard encoding, its CRC-32.
    pub fn save(&self, path: &Path) -> std::io::Result<()> {
        let file = CheckpointFile {
            config_json: serde_json::to_string(&self.config).map_err(std::io::Error::other)?,
            iterations_done: self.iterations_done,
            policy: self.policy.clone(),
            value: self.value.clone(),
            log_sigma: self.log_sigma.map_or_else(Vec::new, |l| l.to_vec()),
        };
        let mut bytes = CHECKPOINT_MAGIC.to_vec();
        bytes.extend(postcard::to_allocvec(&file).map_err(|e| std::io::Error::other(e.to_string()))?);
        let crc = rpl_core::rplw::crc32(&bytes);
        bytes.extend_from_slice(&crc.to_le_bytes());
        write_atomically(path, &bytes)
    }

    pub fn load(path: &Path) -> Result<Self, String> {
        let bytes = std::fs::read(path).map_err(|e| format!("cannot read {}: {e}", path.display()))?;
        if bytes.len() < 4 {
            return Err(format!("{}: truncated checkpoint", path.display()));
        }
        let (body, tail) = bytes.split_at(bytes.len() - 4);
        if rpl_core::rplw::crc32(body).to_le_bytes() != tail {
            return Err(format!("{}: checkpoint is corrupted (CRC-32 mismatch)", path.display()));
        }
        let not = |e: postcard::Error| format!("{}: not a checkpoint: {e}", path.display());
        let config = |json: &str| {
            serde_json::from_str::<RunConfig>(json)
                .map_err(|e| format!("{}: checkpoint's configuration: {e}", path.display()))
        };
        let ck: Checkpoint = if let Some(rest) = body.strip_prefix(CHECKPOINT_MAGIC) {
            let file: CheckpointFile = postcard::from_bytes(rest).map_err(not)?;
            let log_sigma = match file.log_sigma[..] {
                [] => None,
                [t, r] => Some([t, r]),
                _ => return Err(format!("{}: checkpoint's log σ is not 2 values", path.display())),
            };
            Checkpoint {
                config: config(&file.config_json)?,
                iterations_done: file.iterations_done,
                policy: file.policy,
                value: file.value,
                log_sigma,
            }
        } else if let Some(rest) = body.strip_prefix(CHECKPOINT_MAGIC_V4) {
            let file: CheckpointFileV4 = postcard::from_bytes(rest).map_err(not)?;
            Checkpoint {
                config: config(&file.config_json)?,
                iterations_done: file.iterations_done,
                policy: file.policy,
                value: file.value,
                log_sigma: None,
            }
        } else if let Some(rest) = body.strip_prefix(CHECKPOINT_MAGIC_V3) {
            postcard::from_bytes::<legacy::CheckpointV3>(rest).map_err(not)?.into()
        } else if let Some(rest) = body.strip_prefix(CHECKPOINT_MAGIC_V2) {
            postcard::from_bytes::<legacy::CheckpointV2>(rest).map_err(not)?.into()
        } else {
            // Written before the format had a magic (session 1's runs): no value_steps, which was one.
            postcard::from_bytes::<legacy::CheckpointV1>(body).map_err(not)?.into()
        };
        if ck.policy.len() != N_PARAMS || ck.value.len() != value::layout::N_PARAMS {
            return Err(format!("{}: checkpoint of other network sizes", path.display()));
        }
        Ok(ck)
    }
}

/// Writes via a temporary file in the same directory and a rename, so a crash leaves the old file or the new.
pub fn write_atomically(path: &Path, bytes: &[u8]) -> std::io::Result<()> {
    let tmp = path.with_extension("tmp");
    {
        let mut f = std::fs::File::create(&tmp)?;
        f.write_all(bytes)?;
        f.sync_all()?;
    }
    std::fs::rename(&tmp, path)
}

/// One PO-TRPO iteration (Algorithm 1's batch, then Algorithm 2), advancing `ck`.
pub fn iteration(ck: &mut Checkpoint, sims: &[Simulator<'_>]) -> IterationLog {
    let started = std::time::Instant::now();
    let cfg = ck.config.trpo;
    let it = ck.iterations_done;
    let sigma = ck.sigma();
    let mut weights = Box::new(PolicyWeights::zeroed());
    weights.flat.copy_from_slice(&ck.policy);
    // Group mates: the default (see GroupMates); a run's config keeps its original fields so checkpoints stay
    // readable.
    let episode_cfg = EpisodeConfig {
        mode: ck.config.mode,
        pace: ck.config.pace,
        pedestrians: ck.config.pedestrians,
        ..Default::default()
    };
    let iter_seed = derive(ck.config.seed, it as u64, 0);
    let mut trajs = batch::collect(
        sims,
        &episode_cfg,
        &weights,
        ck.config.observation,
        sigma,
        iter_seed,
        ck.config.batch_steps,
    );
    // Fig. 5's quantity, on the paper's reward whatever the shaping.
    let avg_discounted_return = average_discounted_return(&trajs, cfg.gamma);
    if cfg.progress_shaping != 0.0 {
        for t in &mut trajs {
            shape_progress(t, cfg.progress_shaping, cfg.gamma);
        }
    }

    // Values of every state s_0..s_T, then GAE per trajectory.
    let state_rows: usize = trajs.iter().map(|t| t.states.len()).sum();
    let mut xs = vec![0.0f32; state_rows * OBS_DIM];
    let mut at = 0;
    for t in &trajs {
        for s in &t.states {
            normalise(&ck.policy, s, &mut xs[at * OBS_DIM..(at + 1) * OBS_DIM]);
            at += 1;
        }
    }
    let mut vcache = value::Cache::default();
    value::forward(&ck.value, &xs, state_rows, &mut vcache);
    let values = vcache.values();
    let (mut advs, mut rets) = (Vec::with_capacity(trajs.len()), Vec::new());
    let mut fit_x = Vec::with_capacity(state_rows * OBS_DIM);
    let mut at = 0;
    for t in &trajs {
        let v = &values[at..at + t.states.len()];
        let (a, r) = gae(t, v, cfg.gamma, cfg.lambda);
        advs.push(a);
        rets.extend(r);
        fit_x.extend_from_slice(&xs[at * OBS_DIM..(at + t.len()) * OBS_DIM]);
        at += t.states.len();
    }
    standardise(&mut advs);

    let bounds = match sims.first() {
        Some(sim) => ActionBounds::of(&sim.params),
        None => ActionBounds::of(&Params::PAPER),
    };
    let exploration = match ck.log_sigma.as_mut() {
        Some(log_sigma) => Exploration::Learned(log_sigma),
        None => Exploration::Schedule(sigma[0]),
    };
    let step = policy_step(&mut ck.policy, exploration, &trajs, &advs, &cfg, &bounds);
    // How much of the targets' variance the baseline that made these advantages explains.
    let n = rets.len().max(1) as f64;
    let mean = rets.iter().map(|&r| r as f64).sum::<f64>() / n;
    let variance = rets.iter().map(|&r| (r as f64 - mean).powi(2)).sum::<f64>() / n;
    let mut vstep = value_step(&mut ck.value, &fit_x, &rets, &cfg);
    for _ in 1..cfg.value_steps {
        vstep.loss_after = value_step(&mut ck.value, &fit_x, &rets, &cfg).loss_after;
    }
    ck.iterations_done += 1;

    let steps: usize = trajs.iter().map(Trajectory::len).sum();
    IterationLog {
        iteration: it,
        avg_discounted_return,
        episodes: trajs.len(),
        steps,
        rates: outcome_rates(trajs.iter().map(|t| t.outcome)),
        mean_kl: step.mean_kl,
        surrogate_gain: step.surrogate_gain,
        line_search_steps: step.line_search_steps,
        accepted: step.accepted,
        sigma: sigma[0],
        sigma_r: sigma[1],
        value_loss_before: vstep.loss_before,
        value_loss_after: vstep.loss_after,
        value_explained_variance: if variance > 0.0 {
            1.0 - vstep.loss_before / variance
        } else {
            0.0
        },
        seconds: started.elapsed().as_secs_f64(),
        predicted_kl: step.predicted_kl,
    }
}

/// Adds the potential-based progress shaping γΦ(s_{t+1}) − Φ(s_t), Φ(s) = −w·d_g(s), to every reward (see
/// [`TrpoConfig::progress_shaping`]). A terminal state's Φ is 0; a time-out's last state is not terminal.
pub fn shape_progress(t: &mut Trajectory, w: f32, gamma: f32) {
    let phi = |s: &[f32; OBS_DIM]| -w * s[index::GOAL_D];
    let n = t.len();
    for i in 0..n {
        let next = if i + 1 == n && !t.truncated() {
            0.0
        } else {
            phi(&t.states[i + 1])
        };
        t.rewards[i] += gamma * next - phi(&t.states[i]);
    }
}

/// Advantages standardised over the whole batch (zero mean, unit standard deviation).
fn standardise(advs: &mut [Vec<f32>]) {
    let n: usize = advs.iter().map(Vec::len).sum();
    if n == 0 {
        return;
    }
    let mean = advs.iter().flatten().map(|&a| a as f64).sum::<f64>() / n as f64;
    let var = advs.iter().flatten().map(|&a| (a as f64 - mean).powi(2)).sum::<f64>() / n as f64;
    let sd = var.sqrt().max(1e-8);
    for a in advs.iter_mut().flatten() {
        *a = ((*a as f64 - mean) / sd) as f32;
    }
}

/// The mean over episodes of Σ γ^t r_t (Fig. 5's quantity).
pub fn average_discounted_return(trajs: &[Trajectory], gamma: f32) -> f64 {
    if trajs.is_empty() {
        return 0.0;
    }
    let total: f64 = trajs
        .iter()
        .map(|t| {
            t.rewards
                .iter()
                .rev()
                .fold(0.0f64, |acc, &r| r as f64 + gamma as f64 * acc)
        })
        .sum();
    total / trajs.len() as f64
}

/// Percent of each outcome in the order of [`OUTCOME_ORDER`].
pub fn outcome_rates(outcomes: impl Iterator<Item = Outcome>) -> [f64; 6] {
    let mut counts = [0usize; 6];
    let mut n = 0usize;
    for o in outcomes {
        counts[OUTCOME_ORDER.iter().position(|&x| x == o).unwrap_or(5)] += 1;
        n += 1;
    }
    counts.map(|c| if n > 0 { 100.0 * c as f64 / n as f64 } else { 0.0 })
}

/// The order of the rates in logs and reports: RG, LC, HC, HP, HO, TO.
pub const OUTCOME_ORDER: [Outcome; 6] = Outcome::ALL;

/// The files of a run directory.
pub struct RunDir {
    pub dir: PathBuf,
}

impl RunDir {
    pub fn checkpoint(&self) -> PathBuf {
        self.dir.join("checkpoint.bin")
    }
    pub fn log(&self) -> PathBuf {
        self.dir.join("log.csv")
    }
    pub fn policy(&self) -> PathBuf {
        self.dir.join("policy.rplw")
    }
    pub fn plot(&self) -> PathBuf {
        self.dir.join("returns.svg")
    }
    pub fn config(&self) -> PathBuf {
        self.dir.join("config.json")
    }

    /// The log's rows for iterations below `done` (a resumed run drops rows of an unfinished iteration).
    pub fn read_log(&self, done: u32) -> Result<Vec<String>, String> {
        let text = match std::fs::read_to_string(self.log()) {
            Ok(t) => t,
            Err(e) if e.kind() == std::io::ErrorKind::NotFound => return Ok(Vec::new()),
            Err(e) => return Err(format!("cannot read {}: {e}", self.log().display())),
        };
        Ok(text
            .lines()
            .skip(1)
            .filter(|l| {
                l.split(',')
                    .next()
                    .and_then(|i| i.parse::<u32>().ok())
                    .is_some_and(|i| i < done)
            })
            .map(str::to_owned)
            .collect())
    }

    /// Writes the checkpoint, the log, the plot and the policy file after an iteration.
    pub fn save(&self, ck: &Checkpoint, log_rows: &[String], params: &Params, datasets: &str) -> std::io::Result<()> {
        let mut csv = String::from(CSV_HEADER);
        csv.push('\n');
        for r in log_rows {
            csv.push_str(r);
            csv.push('\n');
        }
        write_atomically(&self.log(), csv.as_bytes())?;
        let points: Vec<(f32, f32)> = log_rows
            .iter()
            .filter_map(|r| {
                let mut c = r.split(',');
                Some((c.next()?.parse().ok()?, c.next()?.parse().ok()?))
            })
            .collect();
        let svg = crate::plot::line_chart_svg(
            &points,
            "Average discounted return per iteration (Fig. 5)",
            "iteration",
            "average discounted return",
        );
        write_atomically(&self.plot(), svg.as_bytes())?;
        let mut w = Box::new(PolicyWeights::zeroed());
        w.flat.copy_from_slice(&ck.policy);
        let note = format!(
            "rpl-train train, {} iterations of {} steps",
            ck.iterations_done, ck.config.batch_steps
        );
        let sigma = match ck.log_sigma {
            Some(l) => libm::expf(l[0]),
            None => ck.config.trpo.sigma(ck.iterations_done.saturating_sub(1)),
        };
        let meta = Metadata {
            seed: ck.config.seed,
            iteration: ck.iterations_done,
            sigma,
            datasets,
            note: &note,
        };
        save_policy(&self.policy(), &w, ck.config.observation, params, &meta)?;
        // The checkpoint last: once it says N iterations, every other file has them too.
        ck.save(&self.checkpoint())
    }
}

#[cfg(test)]
mod tests {
    use super::legacy::{CheckpointV1, TrpoConfigV1};
    use super::*;

    /// A file in the framing of versions 1-3: `magic` (none for version 1), postcard, CRC-32.
    fn framed(magic: &[u8], body: &impl serde::Serialize) -> Vec<u8> {
        let mut bytes = magic.to_vec();
        bytes.extend(postcard::to_allocvec(body).unwrap());
        let crc = rpl_core::rplw::crc32(&bytes);
        bytes.extend_from_slice(&crc.to_le_bytes());
        bytes
    }

    #[test]
    fn checkpoints_round_trip_and_older_versions_still_load() {
        let dir = std::env::temp_dir().join(format!("rpl-ckpt-{}", std::process::id()));
        std::fs::create_dir_all(&dir).unwrap();
        let config = RunConfig {
            seed: 3,
            iterations: 7,
            batch_steps: 100,
            scenes: vec!["corridor".into()],
            mode: Mode::Mixed,
            pace: CompanionPace::CappedAtRobotLimit,
            pedestrians: Pedestrians::Mixed,
            observation: Layout::Motion,
            trpo: TrpoConfig {
                value_steps: 4,
                likelihood: crate::trpo::Likelihood::Censored,
                progress_shaping: 100.0,
                learn_sigma: true,
                ..Default::default()
            },
        };
        let mut ck = Checkpoint::new(config, &Params::PAPER);
        assert_eq!(ck.sigma(), [0.5, 0.5]);
        ck.log_sigma = Some([-1.0, -2.0]);
        let path = dir.join("v5.bin");
        ck.save(&path).unwrap();
        assert_eq!(Checkpoint::load(&path).unwrap(), ck);
        // A version 4 file: the same without the log σ.
        let v4 = CheckpointFileV4 {
            config_json: serde_json::to_string(&RunConfig {
                trpo: TrpoConfig {
                    learn_sigma: false,
                    ..ck.config.trpo
                },
                ..ck.config.clone()
            })
            .unwrap(),
            iterations_done: 6,
            policy: ck.policy.clone(),
            value: ck.value.clone(),
        };
        std::fs::write(dir.join("v4.bin"), framed(CHECKPOINT_MAGIC_V4, &v4)).unwrap();
        let loaded = Checkpoint::load(&dir.join("v4.bin")).unwrap();
        assert_eq!(
            (loaded.log_sigma, loaded.iterations_done, loaded.sigma()),
            (None, 6, [0.5 + (0.05 - 0.5) * 0.06; 2])
        );
        let t = TrpoConfig::default();
        let v2_trpo = || legacy::TrpoConfigV2 {
            gamma: t.gamma,
            lambda: t.lambda,
            kl_times_sigma: t.kl_times_sigma,
            value_kl: t.value_kl,
            value_steps: 4,
            cg_iterations: t.cg_iterations,
            cg_damping: t.cg_damping,
            backtrack_ratio: t.backtrack_ratio,
            max_backtracks: t.max_backtracks,
            fisher_every: 3,
            sigma_start: t.sigma_start,
            sigma_end: t.sigma_end,
            sigma_decay_iterations: t.sigma_decay_iterations,
        };
        let older = TrpoConfig {
            value_steps: 4,
            fisher_every: 3,
            ..Default::default()
        };
        // A version 3 file: the configuration in postcard, people who react.
        let c = ck.config.clone();
        let v3 = legacy::CheckpointV3 {
            config: legacy::RunConfigV3 {
                seed: c.seed,
                iterations: c.iterations,
                batch_steps: c.batch_steps,
                scenes: c.scenes.clone(),
                mode: c.mode,
                pace: c.pace,
                pedestrians: Pedestrians::Reactive,
                trpo: v2_trpo(),
            },
            iterations_done: 5,
            policy: ck.policy.clone(),
            value: ck.value.clone(),
        };
        std::fs::write(dir.join("v3.bin"), framed(CHECKPOINT_MAGIC_V3, &v3)).unwrap();
        let loaded = Checkpoint::load(&dir.join("v3.bin")).unwrap();
        assert_eq!(loaded.config.pedestrians, Pedestrians::Reactive);
        assert_eq!((loaded.config.trpo, loaded.iterations_done), (older, 5));
        // A version 2 file: no pedestrians (replayed).
        let v2 = legacy::CheckpointV2 {
            seed: c.seed,
            iterations: c.iterations,
            batch_steps: c.batch_steps,
            scenes: c.scenes,
            mode: c.mode,
            pace: c.pace,
            trpo: v2_trpo(),
            iterations_done: 1,
            policy: ck.policy.clone(),
            value: ck.value.clone(),
        };
        std::fs::write(dir.join("v2.bin"), framed(CHECKPOINT_MAGIC_V2, &v2)).unwrap();
        let loaded = Checkpoint::load(&dir.join("v2.bin")).unwrap();
        assert_eq!(loaded.config.pedestrians, Pedestrians::Replay);
        assert_eq!((loaded.config.trpo, loaded.iterations_done), (older, 1));
        // A version 1 file: no magic, no value_steps.
        let v1 = CheckpointV1 {
            seed: 3,
            iterations: 7,
            batch_steps: 100,
            scenes: vec!["corridor".into()],
            mode: Mode::Mixed,
            pace: CompanionPace::CappedAtRobotLimit,
            trpo: TrpoConfigV1 {
                gamma: t.gamma,
                lambda: t.lambda,
                kl_times_sigma: t.kl_times_sigma,
                value_kl: t.value_kl,
                cg_iterations: t.cg_iterations,
                cg_damping: t.cg_damping,
                backtrack_ratio: t.backtrack_ratio,
                max_backtracks: t.max_backtracks,
                fisher_every: t.fisher_every,
                sigma_start: t.sigma_start,
                sigma_end: t.sigma_end,
                sigma_decay_iterations: t.sigma_decay_iterations,
            },
            iterations_done: 2,
            policy: ck.policy.clone(),
            value: ck.value.clone(),
        };
        let mut bytes = framed(b"", &v1);
        let old = dir.join("v1.bin");
        std::fs::write(&old, &bytes).unwrap();
        let loaded = Checkpoint::load(&old).unwrap();
        assert_eq!(loaded.config.trpo, TrpoConfig::default());
        assert_eq!((loaded.iterations_done, &loaded.policy), (2, &ck.policy));
        // Damage is an error, not a misread.
        bytes[20] ^= 1;
        std::fs::write(&old, &bytes).unwrap();
        assert!(Checkpoint::load(&old).unwrap_err().contains("corrupted"));
    }

    #[test]
    fn progress_shaping_telescopes() {
        // Goal distances 3, 2.5, 2 then the goal (terminal, Φ = 0): with γ = 1 the shaped rewards add W·3.
        let mut s = [[0.0f32; OBS_DIM]; 4];
        for (k, d) in [3.0, 2.5, 2.0, 0.7].into_iter().enumerate() {
            s[k][index::GOAL_D] = d;
        }
        let t = Trajectory {
            obs: s[..3].to_vec(),
            states: s.to_vec(),
            actions: vec![[0.0; 2]; 3],
            rewards: vec![-1.0, 0.0, 10.0],
            outcome: Outcome::ReachedGoal,
            scene: 0,
        };
        let mut shaped = t.clone();
        shape_progress(&mut shaped, 100.0, 1.0);
        assert_eq!(shaped.rewards, vec![-1.0 + 50.0, 50.0, 10.0 + 200.0]);
        // A time-out's last state keeps its potential: W·(3 − 0.7) in all.
        let mut cut = Trajectory {
            outcome: Outcome::TimeOut,
            ..t
        };
        shape_progress(&mut cut, 100.0, 1.0);
        let gained: f32 = cut.rewards.iter().sum::<f32>() - 9.0;
        assert!((gained - 230.0).abs() < 1e-3, "{gained}");
    }
}
