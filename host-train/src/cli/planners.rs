//! The planners the command line names (`--planner`), their options, and the world they drive in.

use crate::human_model_file;
use clap::ValueEnum;
use rpl_core::q15::Q15Weights;
use rpl_core::rplw::Policy;
use rpl_core::Params;
use rpl_train::planner::{self, OrcaConfig, OrcaPlanner, Planner, PolicyPlanner, ShieldedPolicy, Straight};
use rpl_train::scene::{EpisodeConfig, GroupMates, Mode};
use rpl_train::search::{Foresight, GuardedPolicy, Knows, SearchPlanner};
use rpl_train::sim::companion::CompanionPace;
use rpl_train::sim::crowd::Pedestrians;
use rpl_train::sim::human::HumanModel;
use std::path::PathBuf;

#[derive(Clone, Copy, PartialEq, ValueEnum)]
pub enum PlannerKind {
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
    pub fn takes_policy(self) -> bool {
        matches!(
            self,
            PlannerKind::Policy | PlannerKind::PolicyQ15 | PlannerKind::PolicySearch
        ) || self.shields()
    }

    /// Whether the policy stands behind ORCA's shield (which always sees what the robot's tracker reports).
    pub fn shields(self) -> bool {
        matches!(
            self,
            PlannerKind::PolicyOrca | PlannerKind::PolicySearchOrca | PlannerKind::PolicyOrcaSearch
        )
    }
}

/// How an episode's world behaves, beside its companion mode.
#[derive(clap::Args)]
pub struct WorldArgs {
    #[arg(hide_short_help = true, help_heading = rpl_train::RESEARCH_HELP, long, value_enum, default_value = "capped-at-robot-limit")]
    pub pace: CompanionPace,
    /// The replayed person's group mates (ETH, Hotel): leave the scene or stay as pedestrians.
    #[arg(hide_short_help = true, help_heading = rpl_train::RESEARCH_HELP, long, value_enum, default_value = "leave")]
    pub group_mates: GroupMates,
    /// Pedestrians replayed as recorded (the paper's), reacting to the robot all around (rpl_train::sim::crowd,
    /// the optimistic bound), `human`: reacting as recorded people do (rpl_train::sim::human), or `mixed` /
    /// `mixed-human`: each episode replayed or the other kind with equal odds.
    #[arg(long, value_enum, default_value = "replay")]
    pub pedestrians: Pedestrians,
    /// The human-like people's model as JSON (`rpl-train fit-crowd` writes one; default: the fitted model
    /// built in, `docs/crowd-model.md`).
    #[arg(hide_short_help = true, help_heading = rpl_train::RESEARCH_HELP, long, value_parser = human_model_file)]
    pub human_model: Option<HumanModel>,
    /// The simulator's model of the robot's tracker: `ideal` sees everyone in the detector's view and range;
    /// `occluding` also hides a pedestrian wholly behind a nearer person (research); `all-around` sees
    /// everyone within the detector's range all around, as a second laser facing back would (research).
    #[arg(hide_short_help = true, help_heading = rpl_train::RESEARCH_HELP, long, value_enum, default_value = "ideal")]
    pub tracker_model: rpl_train::sim::tracker::TrackerModel,
    /// The simulator's robot base: `ideal` (velocities change at once, the paper's) or `kobuki` (within the
    /// Kobuki's acceleration limits, as on the robot; research).
    #[arg(hide_short_help = true, help_heading = rpl_train::RESEARCH_HELP, long, value_enum, default_value = "ideal")]
    pub base: rpl_train::sim::base::BaseModel,
}

impl WorldArgs {
    pub fn config(&self, mode: Mode) -> EpisodeConfig {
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

/// What the planners other than `straight` are made of (sim and eval alike).
#[derive(clap::Args)]
pub struct PlannerOptions {
    /// A .rplw policy file (for --planner policy and policy-q15; default: the built-in policy, the one
    /// rpl-robot runs).
    #[arg(long)]
    pub policy: Option<PathBuf>,
    #[command(flatten)]
    pub orca: OrcaConfig,
    #[command(flatten)]
    pub search: SearchOptions,
}

/// The search planners' options.
#[derive(clap::Args, Clone, Copy)]
pub struct SearchOptions {
    /// The search planners' margin beyond the collision distance from predicted people (m; not used by
    /// search-true-future).
    #[arg(hide_short_help = true, help_heading = rpl_train::RESEARCH_HELP, long, default_value_t = 0.0)]
    pub search_margin: f32,
    /// What policy-search's search knows beside the people: the exact map (walls, the walking distance to the
    /// goal) or only what the robot has (its laser's obstacle points, the straight-line distance).
    #[arg(hide_short_help = true, help_heading = rpl_train::RESEARCH_HELP, long, value_enum, default_value = "map")]
    pub search_knows: Knows,
}

/// The policy (for --planner policy) and the parameters to simulate with: a policy runs with the
/// parameters it was trained with, the other planners with the paper's.
pub fn planner_setup(kind: PlannerKind, policy: Option<&PathBuf>) -> Result<(Option<Policy>, Params), String> {
    if !kind.takes_policy() {
        return Ok((None, Params::PAPER));
    }
    let p = match policy {
        Some(path) => planner::load_policy(path).map_err(|e| e.to_string())?,
        None => planner::builtin_policy().map_err(|e| format!("the built-in policy: {e}"))?,
    };
    let params = p.params;
    Ok((Some(p), params))
}

pub fn make_planner(
    kind: PlannerKind,
    policy: Option<&Policy>,
    params: &Params,
    orca: OrcaConfig,
    search: SearchOptions,
) -> Box<dyn Planner> {
    match (kind, policy) {
        (PlannerKind::Policy, Some(p)) => Box::new(PolicyPlanner::new(p.weights.clone(), p.layout)),
        (PlannerKind::PolicyQ15, Some(p)) => {
            Box::new(PolicyPlanner::new(Box::new(Q15Weights::quantize(&p.weights)), p.layout))
        }
        (PlannerKind::Orca, _) => Box::new(OrcaPlanner::new(params, orca)),
        (PlannerKind::PolicyOrca, Some(p)) => Box::new(ShieldedPolicy::new(
            PolicyPlanner::new(p.weights.clone(), p.layout),
            params,
            orca,
        )),
        (PlannerKind::PolicySearch, Some(p)) => Box::new(GuardedPolicy::new(
            PolicyPlanner::new(p.weights.clone(), p.layout),
            search.search_margin,
            search.search_knows,
        )),
        (PlannerKind::PolicySearchOrca, Some(p)) => Box::new(ShieldedPolicy::new(
            GuardedPolicy::new(
                PolicyPlanner::new(p.weights.clone(), p.layout),
                search.search_margin,
                search.search_knows,
            ),
            params,
            orca,
        )),
        (PlannerKind::PolicyOrcaSearch, Some(p)) => Box::new(GuardedPolicy::as_on_the_robot(ShieldedPolicy::new(
            PolicyPlanner::new(p.weights.clone(), p.layout),
            params,
            orca,
        ))),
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
pub trait ValueEnumName {
    fn name(&self) -> String;
}

impl<T: ValueEnum> ValueEnumName for T {
    fn name(&self) -> String {
        self.to_possible_value()
            .map_or_else(String::new, |v| v.get_name().to_owned())
    }
}
