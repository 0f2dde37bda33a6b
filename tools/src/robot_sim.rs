//! `rpl-tools sim`: the robot's whole runtime (the same [`rpl_runtime::session::Session`] `rpl-robot run`
//! drives) against emulated URG-04LX, Kobuki and DWM1001 devices over pseudo-terminals, in an episode of
//! host-train's simulator ([`rpl_train::emulated::EmulatedWorld`]), on a simulated clock
//! ([`rpl_runtime::emulate::lockstep`]). It lives here, not in `rpl-robot`, so that the robot's binary never
//! links the trainer (and rpl-train already depends on rpl-runtime for the shared MCAP topics).

use rpl_core::Params;
use rpl_runtime::emulate::lockstep::{self, Options, Report};
use rpl_train::emulated::EmulatedWorld;
use rpl_train::rollout::{self, derive, NOISE};
use rpl_train::scene::{registry, EpisodeConfig};
use rpl_train::sim::Simulator;
use std::io::{Seek, Write};
use std::path::Path;

/// The seed stream of the emulated devices' noise (beside rpl-train's SETUP, NOISE and ACTIONS).
pub const DEVICES: u64 = 4;

/// What to emulate.
#[derive(Clone, Debug)]
pub struct Scenario<'p> {
    pub scene: String,
    pub data: Option<&'p Path>,
    pub config: EpisodeConfig,
    pub seed: u64,
    /// Which episode of the seed (as `rpl-train sim` numbers them).
    pub episode: u64,
    pub policy: &'p [u8],
    /// UWB position noise (m per axis).
    pub uwb_sigma: f32,
}

/// Runs `scenario`, recording to `record`.
pub fn run<W: Write + Seek>(scenario: &Scenario<'_>, record: Option<W>) -> Result<Report, String> {
    let params = Params::PAPER;
    let scene = registry::load_scene(&scenario.scene, &params, scenario.data)?;
    let sim = Simulator::new(&scene, params);
    let (seed, k) = (scenario.seed, scenario.episode);
    let spec = rollout::episode_spec(&scene, &sim, &scenario.config, seed, k)
        .ok_or_else(|| format!("scene '{}' has no person who can stand in for the robot", scene.name))?;
    // The simulator's own limit, plus time for the start-up and the UWB alignment.
    let max_seconds = spec.max_steps as f64 * params.dt as f64 + 10.0;
    let mut world = EmulatedWorld::new(&sim, spec, derive(seed, k, NOISE));
    let options = Options {
        policy: scenario.policy.to_vec(),
        seed: derive(seed, k, DEVICES),
        max_seconds,
        uwb_sigma: scenario.uwb_sigma,
    };
    lockstep::run(&mut world, &options, record).map_err(|e| e.to_string())
}
