//! Training what is deployed (a departure from the paper, `rpl-train train --filters`): the policy's sampled
//! action goes through the robot's two safety filters, ORCA's shield and then the search
//! (`--planner policy-orca-search`, what `rpl-robot` drives), and the simulator executes the filtered one.
//! Alshiekh et al. (2018) call this a post-posed shield.
//!
//! How the learner takes an override is the choice [`Filters`] names: the filters as part of the environment
//! (the gradient follows the sampled action's likelihood, the reward that of the executed one), the same with a
//! penalty on each override, or the executed action recorded as the one taken (its likelihood under the
//! policy).

use crate::planner::{OrcaConfig, OrcaSensing, Planner, ShieldedPolicy, View};
use crate::search::GuardedPolicy;
use rpl_core::observation::Layout;
use rpl_core::{Action, Params};

/// Whether the robot's filters stand in the training loop, and how the learner takes their overrides.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, serde::Serialize, serde::Deserialize, clap::ValueEnum)]
#[serde(rename_all = "kebab-case")]
pub enum Filters {
    /// The paper's: the sampled action is executed.
    #[default]
    None,
    /// The filtered action is executed; the learner sees the sampled one (the filters are part of the world).
    Environment,
    /// As `environment`, and every step costs `--override-penalty` times how far the filters moved the action
    /// (|Δv_T| + |Δv_R|, in m/s and rad/s).
    Penalty,
    /// The filtered action is executed and recorded as the action taken: the gradient follows its likelihood.
    Executed,
}

impl Filters {
    pub fn in_loop(self) -> bool {
        self != Filters::None
    }
}

/// The action a filter is asked to pass: a planner that proposes what it is told.
pub struct Proposal {
    pub action: Action,
    pub layout: Layout,
}

impl Planner for Proposal {
    fn name(&self) -> &'static str {
        "policy"
    }

    fn reset(&mut self) {}

    fn act(&mut self, _view: &View<'_>) -> Action {
        self.action
    }

    fn observation(&self) -> Layout {
        self.layout
    }
}

/// The shipped robot's two filters around a [`Proposal`], configured as `--planner policy-orca-search` is by
/// default (the shield sees what the robot's tracker reports).
pub struct FilterStack {
    stack: GuardedPolicy<ShieldedPolicy<Proposal>>,
}

impl FilterStack {
    pub fn new(params: &Params, layout: Layout) -> Self {
        let orca = OrcaConfig {
            sensing: OrcaSensing::Robot,
            ..OrcaConfig::DEFAULT
        };
        let proposal = Proposal {
            action: Action::new(0.0, 0.0),
            layout,
        };
        FilterStack {
            stack: GuardedPolicy::as_on_the_robot(ShieldedPolicy::new(proposal, params, orca)),
        }
    }

    /// What the filters let the robot do of `proposed` this step.
    pub fn filter(&mut self, view: &View<'_>, proposed: Action) -> Action {
        self.stack.policy.policy.action = proposed;
        self.stack.act(view)
    }
}

/// How far the filters moved `proposed` (clamped to the limits, as the simulator takes it) to `executed`:
/// |Δv_T| + |Δv_R|.
pub fn override_size(params: &Params, proposed: Action, executed: Action) -> f32 {
    let p = proposed.clamped(params);
    let e = executed.clamped(params);
    (p.v_t - e.v_t).abs() + (p.v_r - e.v_r).abs()
}
