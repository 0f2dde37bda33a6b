//! rpl-train: the host side of rpl. It links rpl-core with std for the simulator over real crowd data
//! (Algorithm 1), training, baselines and evaluation. Module map:
//!
//! - [`cluster`]: training and evaluation over several processes (MPI) with the bits of one: sums over shards.
//! - [`data`]: loaders of the original crowd files (EWAP obsmat, UCY vsp) and their maps.
//! - [`world`]: obstacles as segments with a bucketed index; the simulated URG-04LX scan; the occupancy grid.
//! - [`track`]: a person's trajectory on a scene's 0.1 s clock.
//! - [`scene`]: scenes (recorded crowds, the embedded corridor) and how an episode is drawn (Algorithm 1).
//! - [`sim`]: the episode loop: sensing with the paper's noise, rpl-core's kinematics, termination, reward.
//! - [`machine`]: the CPU a figure was measured on (name, vector features, matrix product rate).
//! - [`crowd_fit`]: the human-like people fitted to how the recorded people avoid each other.
//! - [`metrics`]: the field's metrics of social navigation per trial (path, motion, proximity; `docs/metrics.md`).
//! - [`eval`]: the paper's evaluation (Tables II-III): rates, time to goal, D_ped, D_com.
//! - [`nn`]: the trainable policy and value networks (forward, backward through time, forward-mode).
//! - [`orca`]: the ORCA (RVO2) baseline planner.
//! - [`planner`]: what drives the robot in an episode: straight to the goal, ORCA, a policy file.
//! - [`planners`]: every planner by name (`--planner`), built from a policy file and the options.
//! - [`search`]: the ceiling ladder: receding-horizon search planners from the true future to the robot's view.
//! - [`sweep`]: the sweep on the training scenes that chooses the ORCA baseline's defaults.
//! - [`record`]: episodes as MCAP files (Foxglove topics).
//! - [`rollout`]: running whole episodes, deterministic for a seed; their outcome rates.
//! - [`seed`]: the seed of each random stream, from a run's seed, an index and a purpose.
//! - [`trpo`]: PO-TRPO (Algorithm 2): batches, GAE, the policy and value trust-region steps, training runs.
//! - [`plot`]: episodes drawn like the paper's Fig. 4.
//! - [`report`]: `rpl-train compare`'s report: the results table, a table per world, charts, drawings, as HTML.

/// The help heading of every research option (a departure from the paper or a lab switch): such an option is
/// declared `#[arg(hide_short_help = true, help_heading = RESEARCH_HELP, ...)]`, so `rpl-train CMD --help` shows
/// the options an operator or a researcher reproducing the paper needs and `--help-all` shows every option.
pub const RESEARCH_HELP: &str = "Research options (shown by --help-all)";

pub mod cluster;
pub mod crowd_fit;
pub mod data;
pub mod eval;
pub mod imitate;
pub mod machine;
pub mod metrics;
pub mod nn;
/// ORCA lives in rpl-core (the robot runs it as the policy's safety filter, [`rpl_core::shield`]).
pub use rpl_core::orca;
pub mod planner;
pub mod planners;
pub mod plot;
pub mod record;
pub mod report;
pub mod rollout;
pub mod scene;
pub mod search;
pub mod seed;
pub mod sim;
pub mod sweep;
pub mod track;
pub mod trpo;
pub mod world;
