//! What drives the robot in an episode.

use crate::orca::{self, Neighbour, Orca};
use crate::sim::{MeasuredPerson, Sensed};
use crate::world::ObstacleMap;
use rpl_core::policy::{Inference, PolicyWeights};
use rpl_core::q15::Q15Weights;
use rpl_core::rplw::{self, RplwError};
use rpl_core::{Action, Params, Point, Pose};
use std::path::{Path, PathBuf};

/// What a planner may look at in one step.
pub struct View<'e> {
    pub sensed: &'e Sensed,
    pub pose: Pose,
    /// The robot's velocity in the world frame.
    pub velocity: Point,
    pub goal: Point,
    pub params: &'e Params,
    /// Every person, measured (noisy positions, velocities): for the ORCA baseline only.
    pub people: &'e [MeasuredPerson],
    /// The exact map: for the ORCA baseline only (the policy sees obstacles through its laser).
    pub map: &'e ObstacleMap,
}

pub trait Planner {
    fn name(&self) -> &'static str;
    /// Called at the start of every episode.
    fn reset(&mut self);
    /// The action for this step (the simulator clamps it to the limits).
    fn act(&mut self, view: &View<'_>) -> Action;
}

impl Planner for Box<dyn Planner> {
    fn name(&self) -> &'static str {
        (**self).name()
    }
    fn reset(&mut self) {
        (**self).reset()
    }
    fn act(&mut self, view: &View<'_>) -> Action {
        (**self).act(view)
    }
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

/// The paper's baseline: ORCA with the robot, its companion and the pedestrians as agents (see [`crate::orca`]).
pub struct OrcaPlanner {
    pub orca: Orca,
    /// The radius ORCA gives every person (m).
    pub person_radius: f32,
}

impl OrcaPlanner {
    pub fn new(params: &Params) -> Self {
        OrcaPlanner {
            orca: Orca::new(params.v_t_max, params.dt),
            person_radius: 0.25,
        }
    }
}

impl Planner for OrcaPlanner {
    fn name(&self) -> &'static str {
        "orca"
    }

    fn reset(&mut self) {}

    fn act(&mut self, view: &View<'_>) -> Action {
        let here = view.pose.position();
        let neighbours: Vec<Neighbour> = view
            .people
            .iter()
            .map(|p| Neighbour {
                position: p.position,
                velocity: p.velocity,
                radius: self.person_radius,
            })
            .collect();
        // The nearest point of every wall segment within reach.
        let walls: Vec<Point> = view
            .map
            .candidates(here)
            .filter(|s| s.distance_to(here) <= self.orca.neighbour_distance)
            .map(|s| {
                let (ex, ey) = (s.b.x - s.a.x, s.b.y - s.a.y);
                let len2 = ex * ex + ey * ey;
                let t = if len2 > 0.0 {
                    (((here.x - s.a.x) * ex + (here.y - s.a.y) * ey) / len2).clamp(0.0, 1.0)
                } else {
                    0.0
                };
                Point::new(s.a.x + t * ex, s.a.y + t * ey)
            })
            .collect();
        let preferred = orca::preferred_velocity(here, view.goal, self.orca.max_speed);
        let v = self
            .orca
            .new_velocity(here, view.velocity, preferred, &neighbours, &walls);
        let (v_t, v_r) = orca::to_unicycle(view.pose, v);
        Action::new(v_t, v_r)
    }
}

/// A trained policy run through rpl-core's inference, exactly as on the robot: the mean action.
/// In either number format: `PolicyPlanner<PolicyWeights>` (f32, the default) or
/// `PolicyPlanner<Q15Weights>` (the fixed-point arithmetic of a microcontroller without an FPU).
pub struct PolicyPlanner<P: Inference = PolicyWeights> {
    pub weights: Box<P>,
    state: P::State,
}

impl<P: Inference> PolicyPlanner<P> {
    pub fn new(weights: Box<P>) -> Self {
        PolicyPlanner {
            weights,
            state: P::State::default(),
        }
    }
}

impl<P: Inference + NumberFormat> Planner for PolicyPlanner<P> {
    fn name(&self) -> &'static str {
        P::PLANNER_NAME
    }

    fn reset(&mut self) {
        self.state = P::State::default();
    }

    fn act(&mut self, view: &View<'_>) -> Action {
        self.weights.step(&mut self.state, &view.sensed.obs)
    }
}

/// The name a policy planner reports, per number format.
pub trait NumberFormat {
    const PLANNER_NAME: &'static str;
}

impl NumberFormat for PolicyWeights {
    const PLANNER_NAME: &'static str = "policy";
}

impl NumberFormat for Q15Weights {
    const PLANNER_NAME: &'static str = "policy-q15";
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
