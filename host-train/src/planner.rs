//! What drives the robot in an episode.

use crate::orca::{self, Line, LineStore, Neighbour, Orca};
use crate::sim::{Episode, MeasuredPerson, Sensed};
use crate::world::ObstacleMap;
use rpl_core::observation::Layout;
use rpl_core::policy::{Inference, LstmState, PolicyWeights};
use rpl_core::q15::Q15Weights;
use rpl_core::rplw::{self, Policy, RplwError};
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
    /// (`rpl_train::sim::tracker`), and the companion by UWB.
    Robot,
}

/// The ORCA baseline's settings, with the command line's defaults ([`OrcaConfig::DEFAULT`]).
#[derive(Clone, Copy, Debug, PartialEq, clap::Args, serde::Serialize)]
pub struct OrcaConfig {
    /// ORCA: what the robot is told about the people.
    #[arg(hide_short_help = true, help_heading = crate::RESEARCH_HELP, long = "orca-sensing", value_enum, default_value_t = OrcaConfig::DEFAULT.sensing)]
    pub sensing: OrcaSensing,
    /// ORCA: the robot's radius (m).
    #[arg(hide_short_help = true, help_heading = crate::RESEARCH_HELP, long = "orca-radius", default_value_t = OrcaConfig::DEFAULT.radius)]
    pub radius: f32,
    /// ORCA: every person's radius (m).
    #[arg(hide_short_help = true, help_heading = crate::RESEARCH_HELP, long = "orca-person-radius", default_value_t = OrcaConfig::DEFAULT.person_radius)]
    pub person_radius: f32,
    /// ORCA: safety margin added to the radii, against people and walls (m).
    #[arg(hide_short_help = true, help_heading = crate::RESEARCH_HELP, long = "orca-margin", default_value_t = OrcaConfig::DEFAULT.margin)]
    pub margin: f32,
    /// ORCA: time horizon for people (s).
    #[arg(hide_short_help = true, help_heading = crate::RESEARCH_HELP, long = "orca-horizon", default_value_t = OrcaConfig::DEFAULT.time_horizon)]
    pub time_horizon: f32,
    /// ORCA: time horizon for walls (s).
    #[arg(hide_short_help = true, help_heading = crate::RESEARCH_HELP, long = "orca-horizon-obstacles", default_value_t = OrcaConfig::DEFAULT.time_horizon_obstacles)]
    pub time_horizon_obstacles: f32,
    /// ORCA: people farther than this are ignored (m).
    #[arg(hide_short_help = true, help_heading = crate::RESEARCH_HELP, long = "orca-neighbour-distance", default_value_t = OrcaConfig::DEFAULT.neighbour_distance)]
    pub neighbour_distance: f32,
    /// ORCA in SCN: head for a place beside the companion, LATERAL m to its side (the robot's) and AHEAD m
    /// ahead of it, instead of for the goal, until within 2 m of the goal (a departure from the paper's
    /// baseline, `Beside`; e.g. 0.8,0.5).
    #[arg(hide_short_help = true, help_heading = crate::RESEARCH_HELP, long = "orca-beside", value_name = "LATERAL,AHEAD", value_parser = Beside::parse)]
    #[serde(skip_serializing_if = "Option::is_none")]
    pub beside: Option<Beside>,
}

/// Where the companion-keeping ORCA (`--orca-beside`) heads in SCN: a place beside the companion as the robot
/// senses it, on the side the robot is on, moving with it. Why: the paper's ORCA heads for the goal and leaves
/// keeping the companion to chance; in SCN on replayed crowds the people who followed the replaced person
/// overtake the slowed pair in its lane, and a robot a little to its side is out of more of their way
/// (docs/baselines.md, 2026-12-17).
#[derive(Clone, Copy, Debug, PartialEq, serde::Serialize)]
pub struct Beside {
    /// To the companion's side, across its direction of travel (m).
    pub lateral: f32,
    /// Ahead of the companion along its direction of travel (m; negative: behind).
    pub ahead: f32,
}

impl Beside {
    /// Nearer the goal than this, ORCA heads for the goal itself (m).
    pub const GOAL_DISTANCE: f32 = 2.0;
    /// The place is approached as a proportional controller with this time constant (s).
    pub const TIME_CONSTANT: f32 = 1.0;
    /// A place nearer a wall than this is moved in towards the companion, 0.1 m at a time (m): the robot's
    /// radius and ORCA's margin, with room to spare.
    pub const WALL_CLEARANCE: f32 = 0.6;

    fn parse(s: &str) -> Result<Beside, String> {
        let bad = || format!("'{s}' is not LATERAL,AHEAD in metres (e.g. 0.8,0.5)");
        let (l, a) = s.split_once(',').ok_or_else(bad)?;
        let (lateral, ahead): (f32, f32) = (
            l.trim().parse().map_err(|_| bad())?,
            a.trim().parse().map_err(|_| bad())?,
        );
        if !(0.0..=2.0).contains(&lateral) || !(-2.0..=2.0).contains(&ahead) {
            return Err(format!("'{s}': LATERAL must be within 0-2 m and AHEAD within ±2 m"));
        }
        Ok(Beside { lateral, ahead })
    }

    /// The place `lateral` m beside a companion at `position` moving at `velocity` (on the side of `robot`) and
    /// [`Beside::ahead`] m ahead of it; a companion slower than 0.1 m/s is taken to face `goal`.
    pub fn place(&self, lateral: f32, robot: Point, position: Point, velocity: Point, goal: Point) -> Point {
        let unit = |x: f32, y: f32| {
            let n = orca::norm(Point::new(x, y)).max(1e-6);
            (x / n, y / n)
        };
        let (dx, dy) = if orca::norm(velocity) > 0.1 {
            unit(velocity.x, velocity.y)
        } else {
            unit(goal.x - position.x, goal.y - position.y)
        };
        let (nx, ny) = (-dy, dx);
        let side = if (robot.x - position.x) * nx + (robot.y - position.y) * ny >= 0.0 {
            1.0
        } else {
            -1.0
        };
        Point::new(
            position.x + side * lateral * nx + self.ahead * dx,
            position.y + side * lateral * ny + self.ahead * dy,
        )
    }

    /// The preferred velocity (world frame) of a robot at `robot` keeping `place` beside a companion moving at
    /// `velocity`: the companion's velocity plus the way to the place over [`Beside::TIME_CONSTANT`], at most
    /// `max_speed`.
    pub fn preferred_velocity(robot: Point, place: Point, velocity: Point, max_speed: f32) -> Point {
        let mut v = Point::new(
            (place.x - robot.x) / Self::TIME_CONSTANT + velocity.x,
            (place.y - robot.y) / Self::TIME_CONSTANT + velocity.y,
        );
        let n = orca::norm(v);
        if n > max_speed {
            v = Point::new(v.x * max_speed / n, v.y * max_speed / n);
        }
        v
    }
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
        beside: None,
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
        match (self.config.sensing, self.config.beside.is_some()) {
            (OrcaSensing::All, false) => "orca",
            (OrcaSensing::Robot, false) => "orca-robot-sensing",
            (OrcaSensing::All, true) => "orca-beside",
            (OrcaSensing::Robot, true) => "orca-beside-robot-sensing",
        }
    }

    fn reset(&mut self) {}

    fn act(&mut self, view: &View<'_>) -> Action {
        let v = self.velocity(view, self.preferred(view));
        let (v_t, v_r) = orca::to_unicycle(view.pose, v, view.params.dt, self.v_r_max);
        Action::new(v_t, v_r)
    }
}

impl OrcaPlanner {
    /// The velocity ORCA would take with nobody about: to the goal, or with `--orca-beside` in SCN to its
    /// place beside the companion (as the planner senses it) while farther than [`Beside::GOAL_DISTANCE`] from
    /// the goal.
    pub fn preferred(&self, view: &View<'_>) -> Point {
        let here = view.pose.position();
        let to_goal = orca::preferred_velocity(here, view.goal, self.orca.max_speed);
        let Some(beside) = self.config.beside else {
            return to_goal;
        };
        match self.people(view).iter().find(|p| p.is_companion) {
            Some(c) if here.distance(view.goal) > Beside::GOAL_DISTANCE => {
                // The widest place up to `lateral` clear of the walls, else the companion's own lane.
                let steps = (beside.lateral / 0.1).round() as u32;
                let place = (0..=steps)
                    .map(|k| beside.place(beside.lateral - 0.1 * k as f32, here, c.position, c.velocity, view.goal))
                    .find(|&p| view.map.nearest_distance(p) >= Beside::WALL_CLEARANCE)
                    .unwrap_or_else(|| beside.place(0.0, here, c.position, c.velocity, view.goal));
                Beside::preferred_velocity(here, place, c.velocity, self.orca.max_speed)
            }
            _ => to_goal,
        }
    }

    /// The people it is told of ([`OrcaSensing`]), the companion among them.
    fn people<'v>(&self, view: &View<'v>) -> &'v [MeasuredPerson] {
        match self.config.sensing {
            OrcaSensing::All => view.people,
            OrcaSensing::Robot => view.tracked,
        }
    }

    /// ORCA's new velocity (world frame) nearest to `preferred` among those free of collision, within the
    /// horizons, with the people it is told of ([`OrcaSensing`]) and the walls within reach.
    pub fn velocity(&self, view: &View<'_>, preferred: Point) -> Point {
        let neighbours: Vec<Neighbour> = self
            .people(view)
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
            "straight" => "straight-orca",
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
        crate::nn::simd::policy_step(self, state, obs)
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

/// Reads and checks a `.rplw` file.
pub fn load_policy(path: &Path) -> Result<Policy, PolicyFileError> {
    let bytes = std::fs::read(path).map_err(|source| PolicyFileError::Io {
        path: path.into(),
        source,
    })?;
    Policy::decode(&bytes).map_err(|source| PolicyFileError::Format {
        path: path.into(),
        source,
    })
}

/// The policy `rpl-robot` runs unless told otherwise ([`rpl_core::SHIPPED_POLICY`]), which `rpl-train sim`
/// and `eval` run when `--policy` is not given.
pub fn builtin_policy() -> Result<Policy, RplwError> {
    Policy::decode(rpl_core::SHIPPED_POLICY)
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

#[cfg(test)]
mod tests {
    use super::*;

    fn close(p: Point, x: f32, y: f32) -> bool {
        (p.x - x).abs() < 1e-5 && (p.y - y).abs() < 1e-5
    }

    #[test]
    fn the_place_beside_the_companion_is_on_the_robots_side_and_ahead() {
        let b = Beside::parse("0.8,0.5").unwrap();
        let (companion, walking) = (Point::new(1.0, 2.0), Point::new(0.6, 0.0));
        let goal = Point::new(20.0, 2.0);
        // Walking along +x: its left is +y.
        assert!(close(
            b.place(0.8, Point::new(0.8, 2.3), companion, walking, goal),
            1.5,
            2.8
        ));
        assert!(close(
            b.place(0.8, Point::new(0.8, 1.7), companion, walking, goal),
            1.5,
            1.2
        ));
        // Standing still, it is taken to face its goal (here along -y).
        let below = Point::new(1.0, -9.0);
        assert!(close(
            b.place(0.8, Point::new(1.5, 2.0), companion, Point::new(0.0, 0.05), below),
            1.8,
            1.5
        ));
        // At its place the robot walks with the companion; far from it, at most at its top speed, towards it.
        let at = b.place(0.8, Point::new(0.8, 2.3), companion, walking, goal);
        assert!(close(Beside::preferred_velocity(at, at, walking, 0.7), 0.6, 0.0));
        let v = Beside::preferred_velocity(Point::new(-3.0, 2.8), at, walking, 0.7);
        assert!((v.x.hypot(v.y) - 0.7).abs() < 1e-5 && v.x > 0.69);
    }

    #[test]
    fn a_bad_beside_option_is_refused() {
        for bad in ["0.8", "a,0.5", "0.8,b", "-0.1,0", "2.5,0", "0.8,3", ""] {
            assert!(Beside::parse(bad).is_err(), "{bad}");
        }
        assert_eq!(
            Beside::parse(" 1.2, -0.5").unwrap(),
            Beside {
                lateral: 1.2,
                ahead: -0.5
            }
        );
    }
}
