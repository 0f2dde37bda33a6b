//! The checkpoint layouts of versions 1 to 3, read so older runs can be resumed.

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
                human_model: crate::sim::human::HumanModel::ORCA_RULE_FIT,
                observation: Layout::Paper,
                params: Params::PAPER,
                trpo: c.trpo.into(),
                shards: 1,
                crowd_speed: 1.0,
                select_every: 0,
                init_policy: None,
                filters: Default::default(),
                override_penalty: 0.0,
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
                human_model: crate::sim::human::HumanModel::ORCA_RULE_FIT,
                observation: Layout::Paper,
                params: Params::PAPER,
                trpo: r.trpo.into(),
                shards: 1,
                crowd_speed: 1.0,
                select_every: 0,
                init_policy: None,
                filters: Default::default(),
                override_penalty: 0.0,
            },
            iterations_done: c.iterations_done,
            policy: c.policy,
            value: c.value,
            log_sigma: None,
        }
    }
}
