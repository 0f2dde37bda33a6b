//! What drives the robot in an episode.

use crate::sim::Sensed;
use rpl_core::policy::{self, LstmState, PolicyWeights};
use rpl_core::rplw::{self, RplwError};
use rpl_core::{Action, Params, Point, Pose};
use std::path::{Path, PathBuf};

/// What a planner may look at in one step.
pub struct View<'e> {
    pub sensed: &'e Sensed,
    pub pose: Pose,
    pub goal: Point,
    pub params: &'e Params,
}

pub trait Planner {
    fn name(&self) -> &'static str;
    /// Called at the start of every episode.
    fn reset(&mut self);
    /// The action for this step (the simulator clamps it to the limits).
    fn act(&mut self, view: &View<'_>) -> Action;
}

/// Straight at the goal, full speed when facing it, ignoring everyone: a floor for every other planner.
pub struct Straight;

impl Planner for Straight {
    fn name(&self) -> &'static str {
        "straight"
    }

    fn reset(&mut self) {}

    fn act(&mut self, view: &View<'_>) -> Action {
        let goal = view.sensed.obs.goal();
        // Turn at the limit until within 0.5 rad, proportionally after; drive only when roughly facing it.
        let v_r = (2.0 * goal.phi).clamp(-view.params.v_r_max, view.params.v_r_max);
        let v_t = view.params.v_t_max * libm::cosf(goal.phi).max(0.0);
        Action::new(v_t, v_r)
    }
}

/// A trained policy run through rpl-core's inference, exactly as on the robot: the mean action.
pub struct PolicyPlanner {
    pub weights: Box<PolicyWeights>,
    state: LstmState,
}

impl PolicyPlanner {
    pub fn new(weights: Box<PolicyWeights>) -> Self {
        PolicyPlanner {
            weights,
            state: LstmState::ZERO,
        }
    }
}

impl Planner for PolicyPlanner {
    fn name(&self) -> &'static str {
        "policy"
    }

    fn reset(&mut self) {
        self.state = LstmState::ZERO;
    }

    fn act(&mut self, view: &View<'_>) -> Action {
        policy::step(&self.weights, &mut self.state, &view.sensed.obs)
    }
}

/// Why a policy file could not be used.
#[derive(Debug, thiserror::Error)]
pub enum PolicyFileError {
    #[error("cannot read policy file {path}: {source}")]
    Io { path: PathBuf, source: std::io::Error },
    #[error("{path}: {source}")]
    Format { path: PathBuf, source: RplwError },
}

/// A policy file's contents.
pub struct LoadedPolicy {
    pub weights: Box<PolicyWeights>,
    pub params: Params,
    pub seed: u64,
    pub iteration: u32,
    pub sigma: f32,
    pub datasets: String,
    pub note: String,
    pub checksum: u32,
}

/// Reads and checks a `.rplw` file.
pub fn load_policy(path: &Path) -> Result<LoadedPolicy, PolicyFileError> {
    let bytes = std::fs::read(path).map_err(|source| PolicyFileError::Io {
        path: path.into(),
        source,
    })?;
    let mut weights = Box::new(PolicyWeights::zeroed());
    let info = rplw::decode(&bytes, &mut weights).map_err(|source| PolicyFileError::Format {
        path: path.into(),
        source,
    })?;
    Ok(LoadedPolicy {
        weights,
        params: info.params,
        seed: info.meta.seed,
        iteration: info.meta.iteration,
        sigma: info.meta.sigma,
        datasets: info.meta.datasets.to_owned(),
        note: info.meta.note.to_owned(),
        checksum: info.checksum,
    })
}

/// Writes a `.rplw` file atomically (a temporary file renamed into place).
pub fn save_policy(
    path: &Path,
    weights: &PolicyWeights,
    params: &Params,
    meta: &rplw::Metadata<'_>,
) -> std::io::Result<()> {
    let mut bytes = vec![0u8; rplw::encoded_len(params, meta)];
    let n = rplw::encode(weights, params, meta, &mut bytes).map_err(|e| std::io::Error::other(e.to_string()))?;
    bytes.truncate(n);
    let tmp = path.with_extension("rplw.tmp");
    std::fs::write(&tmp, &bytes)?;
    std::fs::rename(&tmp, path)
}
