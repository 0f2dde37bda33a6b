//! The checkpoint of a training run: what defines the run ([`RunConfig`]) and its state after some iterations
//! ([`Checkpoint`]), and the file that holds them.
//!
//! `checkpoint.bin` is a magic (`RPLCKPT5`), the postcard encoding of `CheckpointFile` (the configuration as
//! JSON, so options added later with a serde default need no new version; both networks' parameters; the
//! learned log σ) and a CRC-32 of everything before it. Files of versions 1 to 4 still load ([`legacy`]), so
//! older runs can be resumed. Files are written atomically ([`write_atomically`]): a crash leaves the old file
//! or the new, never half of one.

use super::TrpoConfig;
use crate::nn::init::{init_policy, init_value};
use crate::nn::value;
use crate::scene::Mode;
use crate::sim::companion::CompanionPace;
use crate::sim::crowd::Pedestrians;
use crate::sim::human::HumanModel;
use rpl_core::observation::Layout;
use rpl_core::policy::N_PARAMS;
use rpl_core::Params;
use std::io::Write;
use std::path::Path;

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
    /// The human-like people's model (`--pedestrians human`, `mixed-human`; `--human-model FILE`). Runs begun
    /// before it was stored drove among the ORCA-rule fit, the human-like world of their time.
    #[serde(default = "orca_rule_fit")]
    pub human_model: HumanModel,
    /// The policy's observation (Eq. 11, the paper's; or with motion, a departure: `rpl_core::observation`).
    #[serde(default)]
    pub observation: Layout,
    /// The paper's constants the run trains with (ranges, fields of view, limits, rewards' radii): the one
    /// source of them, written into every policy file the run saves. Runs begun before it was stored used
    /// [`Params::PAPER`].
    #[serde(default = "paper_params")]
    pub params: Params,
    pub trpo: TrpoConfig,
    /// The shards every sum over the batch is taken over ([`crate::cluster`]): the run gives the same bits on
    /// any number of processes up to this. Runs begun before it was stored had one (their logs reproduce).
    #[serde(default = "one_shard")]
    pub shards: u32,
    /// The training scenes' people replayed this many times as fast (1: as recorded, the paper's; a departure
    /// otherwise: [`crate::scene::Scene::with_crowd_speed`]). Runs begun before it was stored used 1.
    #[serde(default = "as_recorded")]
    pub crowd_speed: f32,
    /// Keep the best policy by its training-scene score every this many iterations (0: never;
    /// [`super::select`]). It does not change the run; a resumed run may change it.
    #[serde(default)]
    pub select_every: u32,
    /// The policy file a warm-started run began from, with its checksum (a departure: `--init-policy`); None:
    /// the seed's random weights ([`init_policy`]).
    #[serde(default)]
    pub init_policy: Option<String>,
    /// Whether the robot's two safety filters stand in the training loop and how the learner takes their
    /// overrides (a departure: [`crate::trpo::shielded`]; runs begun before it was stored had none).
    #[serde(default)]
    pub filters: crate::trpo::shielded::Filters,
    /// With `filters: penalty`, the reward lost per unit of override.
    #[serde(default)]
    pub override_penalty: f32,
}

impl RunConfig {
    /// The paper's run over `scenes`: seed 0, 1200 iterations of 50,000 steps, mixed SCN and solo, the capped
    /// companion pace, replayed people, the paper's observation, Params and PO-TRPO constants, one shard, people
    /// at their recorded speed, no selection, no warm start and no filters in the loop.
    pub fn paper(scenes: Vec<String>) -> RunConfig {
        RunConfig {
            seed: 0,
            iterations: 1200,
            batch_steps: 50_000,
            scenes,
            mode: Mode::Mixed,
            pace: CompanionPace::default(),
            pedestrians: Pedestrians::default(),
            human_model: HumanModel::FITTED,
            observation: Layout::default(),
            params: Params::PAPER,
            trpo: TrpoConfig::default(),
            shards: 1,
            crowd_speed: 1.0,
            select_every: 0,
            init_policy: None,
            filters: crate::trpo::shielded::Filters::default(),
            override_penalty: 0.0,
        }
    }
}

fn orca_rule_fit() -> HumanModel {
    HumanModel::ORCA_RULE_FIT
}

fn as_recorded() -> f32 {
    1.0
}

fn paper_params() -> Params {
    Params::PAPER
}

fn one_shard() -> u32 {
    1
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
pub mod legacy;

impl Checkpoint {
    /// A new run's iteration 0: both networks initialised from the seed ([`init_policy`], [`init_value`]).
    pub fn new(config: RunConfig) -> Self {
        let policy = init_policy(&config.params, config.seed, config.observation);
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

    /// Writes [`Checkpoint::to_bytes`] atomically.
    pub fn save(&self, path: &Path) -> std::io::Result<()> {
        write_atomically(path, &self.to_bytes()?)
    }

    /// The file: [`CHECKPOINT_MAGIC`], the postcard encoding, its CRC-32.
    pub fn to_bytes(&self) -> std::io::Result<Vec<u8>> {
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
        Ok(bytes)
    }

    pub fn load(path: &Path) -> Result<Self, String> {
        let bytes = std::fs::read(path).map_err(|e| format!("cannot read {}: {e}", path.display()))?;
        Self::from_bytes(&bytes, path)
    }

    /// The inverse of [`Checkpoint::to_bytes`] (and the older formats); `path` names the source in errors.
    pub fn from_bytes(bytes: &[u8], path: &Path) -> Result<Self, String> {
        if bytes.len() < 4 {
            return Err(format!("{}: truncated checkpoint", path.display()));
        }
        let (body, tail) = bytes.split_at(bytes.len() - 4);
        // Under cargo-fuzz (`cfg(fuzzing)`) checksums pass, so that the fuzzer reaches the parsing behind them.
        if rpl_core::rplw::crc32(body).to_le_bytes() != tail && !cfg!(fuzzing) {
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
            // Written before the format had a magic (the runs of 2026-12-13): no value_steps, which was one.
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

#[cfg(test)]
mod tests {
    use super::legacy::{CheckpointV1, TrpoConfigV1};
    use super::*;
    use crate::trpo::Likelihood;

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
            human_model: HumanModel::FITTED,
            observation: Layout::Motion,
            params: Params::PAPER,
            trpo: TrpoConfig {
                value_steps: 4,
                likelihood: Likelihood::Censored,
                progress_shaping: 100.0,
                learn_sigma: true,
                max_kl: Some(0.02),
                ..Default::default()
            },
            shards: 3,
            crowd_speed: 1.3,
            select_every: 25,
            init_policy: None,
            filters: Default::default(),
            override_penalty: 0.0,
        };
        let mut ck = Checkpoint::new(config);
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
        // A run configuration from before the human-like model was stored drove among the ORCA-rule fit.
        let mut json = serde_json::to_value(&ck.config).unwrap();
        json.as_object_mut().unwrap().remove("human_model");
        let older_json: RunConfig = serde_json::from_value(json).unwrap();
        assert_eq!(older_json.human_model, HumanModel::ORCA_RULE_FIT);
        assert_ne!(HumanModel::ORCA_RULE_FIT, HumanModel::FITTED);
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
}
