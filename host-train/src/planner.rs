//! What drives the robot in an episode.

use crate::orca::{self, Line, LineStore, Neighbour, Orca};
use crate::sim::{Episode, MeasuredPerson, Sensed};
use crate::world::ObstacleMap;
use rpl_core::observation::Layout;
use rpl_core::policy::{Inference, LstmState, PolicyWeights};
use rpl_core::q15::Q15Weights;
use rpl_core::rplw::{self, RplwError};
use rpl_core::shield::{self, Shield};
use rpl_core::tracking::Tracked;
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
    /// Every person, measured (noisy positions, track velocities), all around: what the paper gives ORCA.
    pub people: &'e [MeasuredPerson],
    /// What the robot's own tracker reports ([`crate::sim::tracker`]): people in its field of view and range,
    /// with filtered positions and velocities, and the companion.
    pub tracked: &'e [MeasuredPerson],
    /// The exact map: for the ORCA baseline only (the policy sees obstacles through its laser).
    pub map: &'e ObstacleMap,
    /// The episode itself: for the planner that knows everyone's true future (the ladder's upper bound) only.
    pub episode: &'e Episode<'e, 'e>,
}

impl<'e> View<'e> {
    /// What the robot's tracker reports, as its filters take it: the pedestrians, and the companion (in SCN).
    pub fn tracker_report(&self) -> (Vec<Tracked>, Option<Tracked>) {
        let tracked = |p: &MeasuredPerson| Tracked {
            position: p.position,
            velocity: p.velocity,
        };
        let people = self.tracked.iter().filter(|p| !p.is_companion).map(tracked).collect();
        (people, self.tracked.iter().find(|p| p.is_companion).map(tracked))
    }

    /// What a planner sees this step of `episode`, around the `sensed` of [`Episode::sense`].
    pub fn new(episode: &'e Episode<'e, 'e>, sensed: &'e Sensed) -> Self {
        let sim = episode.simulator();
        View {
            sensed,
            pose: episode.pose(),
            velocity: episode.velocity(),
            goal: episode.spec.goal,
            params: &sim.params,
            people: episode.measured_people(),
            tracked: episode.tracked_people(),
            map: &sim.scene.map,
            episode,
        }
    }
}

pub trait Planner {
    fn name(&self) -> &'static str;
    /// Called at the start of every episode.
    fn reset(&mut self);
    /// The action for this step (the simulator clamps it to the limits).
    fn act(&mut self, view: &View<'_>) -> Action;
    /// The observation layout it reads (what a recording of it writes on `/observation`).
    fn observation(&self) -> Layout {
        Layout::Paper
    }
}

impl Planner for Box<dyn Planner> {
    fn name(&self) -> &'static str {
        (**self).name()
    }
    fn observation(&self) -> Layout {
        (**self).observation()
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

/// ORCA's half-planes in a vector: the exact map may put any number of walls within reach.
#[derive(Default)]
pub struct VecLines(Vec<Line>);

impl LineStore for VecLines {
    fn clear(&mut self) {
        self.0.clear();
    }
    fn push(&mut self, line: Line) -> bool {
        self.0.push(line);
        true
    }
    fn lines(&self) -> &[Line] {
        &self.0
    }
}

/// What the ORCA baseline is told about the people.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Default, clap::ValueEnum, serde::Serialize, serde::Deserialize)]
pub enum OrcaSensing {
    /// Everyone's measured position and velocity, all around (the paper's comparison, Sec. V).
    #[default]
    All,
    /// Only what the robot's own laser tracker reports: its field of view, range, noise and filter
    /// ([`crate::sim::tracker`]), and the companion by UWB.
    Robot,
}

/// The ORCA baseline's settings, with the command line's defaults ([`OrcaConfig::DEFAULT`]).
#[derive(Clone, Copy, Debug, PartialEq, clap::Args, serde::Serialize)]
pub struct OrcaConfig {
    /// ORCA: what the robot is told about the people.
    #[arg(long = "orca-sensing", value_enum, default_value_t = OrcaConfig::DEFAULT.sensing)]
    pub sensing: OrcaSensing,
    /// ORCA: the robot's radius (m).
    #[arg(long = "orca-radius", default_value_t = OrcaConfig::DEFAULT.radius)]
    pub radius: f32,
    /// ORCA: every person's radius (m).
    #[arg(long = "orca-person-radius", default_value_t = OrcaConfig::DEFAULT.person_radius)]
    pub person_radius: f32,
    /// ORCA: safety margin added to the radii, against people and walls (m).
    #[arg(long = "orca-margin", default_value_t = OrcaConfig::DEFAULT.margin)]
    pub margin: f32,
    /// ORCA: time horizon for people (s).
    #[arg(long = "orca-horizon", default_value_t = OrcaConfig::DEFAULT.time_horizon)]
    pub time_horizon: f32,
    /// ORCA: time horizon for walls (s).
    #[arg(long = "orca-horizon-obstacles", default_value_t = OrcaConfig::DEFAULT.time_horizon_obstacles)]
    pub time_horizon_obstacles: f32,
    /// ORCA: people farther than this are ignored (m).
    #[arg(long = "orca-neighbour-distance", default_value_t = OrcaConfig::DEFAULT.neighbour_distance)]
    pub neighbour_distance: f32,
}

impl OrcaConfig {
    /// The defaults: the first row of the sweep on the training scenes (never ETH), `docs/orca-sweep.md`.
    pub const DEFAULT: OrcaConfig = OrcaConfig {
        sensing: OrcaSensing::All,
        radius: orca::baseline::RADIUS,
        person_radius: orca::baseline::PERSON_RADIUS,
        margin: orca::baseline::MARGIN,
        time_horizon: orca::baseline::TIME_HORIZON,
        time_horizon_obstacles: orca::baseline::TIME_HORIZON_OBSTACLES,
        neighbour_distance: orca::baseline::NEIGHBOUR_DISTANCE,
    };
}

impl Default for OrcaConfig {
    fn default() -> Self {
        OrcaConfig::DEFAULT
    }
}

/// The paper's baseline: ORCA with the robot, its companion and the pedestrians as agents (see [`crate::orca`]).
pub struct OrcaPlanner {
    pub orca: Orca,
    pub config: OrcaConfig,
    v_r_max: f32,
}

impl OrcaPlanner {
    pub fn new(params: &Params, config: OrcaConfig) -> Self {
        OrcaPlanner {
            orca: Orca {
                radius: config.radius,
                margin: config.margin,
                time_horizon: config.time_horizon,
                time_horizon_obstacles: config.time_horizon_obstacles,
                neighbour_distance: config.neighbour_distance,
                ..Orca::new(params.v_t_max, params.dt)
            },
            config,
            v_r_max: params.v_r_max,
        }
    }
}

impl Planner for OrcaPlanner {
    fn name(&self) -> &'static str {
        match self.config.sensing {
            OrcaSensing::All => "orca",
            OrcaSensing::Robot => "orca-robot-sensing",
        }
    }

    fn reset(&mut self) {}

    fn act(&mut self, view: &View<'_>) -> Action {
        let preferred = orca::preferred_velocity(view.pose.position(), view.goal, self.orca.max_speed);
        let v = self.velocity(view, preferred);
        let (v_t, v_r) = orca::to_unicycle(view.pose, v, view.params.dt, self.v_r_max);
        Action::new(v_t, v_r)
    }
}

impl OrcaPlanner {
    /// ORCA's new velocity (world frame) nearest to `preferred` among those free of collision, within the
    /// horizons, with the people it is told of ([`OrcaSensing`]) and the walls within reach.
    pub fn velocity(&self, view: &View<'_>, preferred: Point) -> Point {
        let people = match self.config.sensing {
            OrcaSensing::All => view.people,
            OrcaSensing::Robot => view.tracked,
        };
        let neighbours: Vec<Neighbour> = people
            .iter()
            .map(|p| Neighbour {
                position: p.position,
                velocity: p.velocity,
                radius: self.config.person_radius,
            })
            .collect();
        // A vector store: the exact map may put any number of walls within reach.
        let (mut lines, mut scratch) = (VecLines::default(), VecLines::default());
        self.orca.new_velocity_in(
            &mut lines,
            &mut scratch,
            view.pose.position(),
            view.velocity,
            preferred,
            &neighbours,
            &self.map_walls(view),
            None,
        )
    }

    /// The nearest point of every wall segment of the exact map within reach (the ORCA baseline's walls).
    pub fn map_walls(&self, view: &View<'_>) -> Vec<Point> {
        let here = view.pose.position();
        view.map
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
            .collect()
    }
}

/// A learned policy behind ORCA as a safety filter ([`rpl_core::shield`], a departure from the paper): the
/// policy's command unless ORCA, told of what the robot's tracker reports (people in its field of view, the
/// companion by UWB) and of the obstacle points of the policy's own laser features, forbids it. The same filter
/// rpl-robot runs. The planner behind the shield is the policy (`--planner policy-orca`) or, as a research
/// planner, the policy behind the search filter (`--planner policy-search-orca`: the search's command
/// through the shield).
pub struct ShieldedPolicy<P: Planner = PolicyPlanner> {
    pub policy: P,
    pub shield: Shield,
}

impl<P: Planner> ShieldedPolicy<P> {
    /// The policy behind a shield with the ORCA baseline's settings `config` (its `--orca-*` options but
    /// `--orca-sensing`: the shield sees what the robot sees).
    pub fn new(policy: P, params: &Params, config: OrcaConfig) -> Self {
        ShieldedPolicy {
            policy,
            shield: Shield {
                orca: OrcaPlanner::new(params, config).orca,
                person_radius: config.person_radius,
                wall_margin: shield::WALL_MARGIN,
            },
        }
    }
}

impl<P: Planner> Planner for ShieldedPolicy<P> {
    fn name(&self) -> &'static str {
        match self.policy.name() {
            "policy-search" => "policy-search-orca",
            _ => "policy-orca",
        }
    }

    fn reset(&mut self) {
        self.policy.reset();
    }

    fn act(&mut self, view: &View<'_>) -> Action {
        let wanted = self.policy.act(view);
        let (people, companion) = view.tracker_report();
        let obstacles = view.sensed.obs.obstacles();
        let around = shield::Surroundings {
            pose: view.pose,
            velocity: view.velocity,
            people: &people,
            companion,
            obstacles: &obstacles,
        };
        self.shield.filter(view.params, wanted, &around)
    }

    fn observation(&self) -> Layout {
        self.policy.observation()
    }
}

/// A trained policy run through rpl-core's inference, exactly as on the robot: the mean action.
/// In either number format: `PolicyPlanner<PolicyWeights>` (f32, the default) or
/// `PolicyPlanner<Q15Weights>` (the fixed-point arithmetic of a microcontroller without an FPU).
pub struct PolicyPlanner<P: Inference = PolicyWeights> {
    pub weights: Box<P>,
    /// The observation it was trained on (its file's).
    pub layout: Layout,
    state: P::State,
}

impl<P: Inference> PolicyPlanner<P> {
    pub fn new(weights: Box<P>, layout: Layout) -> Self {
        PolicyPlanner {
            weights,
            layout,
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
        P::step_here(&self.weights, &mut self.state, view.sensed.observation(self.layout))
    }

    fn observation(&self) -> Layout {
        self.layout
    }
}

/// The name a policy planner reports, and how this machine steps it, per number format.
pub trait NumberFormat: Inference {
    const PLANNER_NAME: &'static str;
    /// [`Inference::step`] with the same bits, in the widest vector unit where there is one.
    fn step_here(&self, state: &mut Self::State, obs: &rpl_core::observation::Observation) -> Action {
        self.step(state, obs)
    }
}

impl NumberFormat for PolicyWeights {
    const PLANNER_NAME: &'static str = "policy";
    fn step_here(&self, state: &mut LstmState, obs: &rpl_core::observation::Observation) -> Action {
        let mut mu = Action::new(0.0, 0.0);
        crate::nn::simd::policy_step(self, state, obs, &mut mu);
        mu
    }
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
    pub layout: Layout,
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
    decode_policy(&bytes).map_err(|source| PolicyFileError::Format {
        path: path.into(),
        source,
    })
}

/// The policy `rpl-robot` runs unless told otherwise ([`rpl_core::SHIPPED_POLICY`]), which `rpl-train sim`
/// and `eval` run when `--policy` is not given.
pub fn builtin_policy() -> Result<LoadedPolicy, RplwError> {
    decode_policy(rpl_core::SHIPPED_POLICY)
}

fn decode_policy(bytes: &[u8]) -> Result<LoadedPolicy, RplwError> {
    let mut weights = Box::new(PolicyWeights::zeroed());
    let info = rplw::decode(bytes, &mut weights)?;
    Ok(LoadedPolicy {
        weights,
        layout: info.layout,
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
    layout: Layout,
    params: &Params,
    meta: &rplw::Metadata<'_>,
) -> std::io::Result<()> {
    let mut bytes = vec![0u8; rplw::encoded_len(layout, params, meta)];
    let n =
        rplw::encode(weights, layout, params, meta, &mut bytes).map_err(|e| std::io::Error::other(e.to_string()))?;
    bytes.truncate(n);
    let tmp = path.with_extension("rplw.tmp");
    std::fs::write(&tmp, &bytes)?;
    std::fs::rename(&tmp, path)
}
