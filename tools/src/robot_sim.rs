//! `rpl-tools sim`: the robot's whole runtime (the same [`rpl_runtime::session::Session`] `rpl-robot run`
//! drives) against emulated URG-04LX, Kobuki and DWM1001 devices over pseudo-terminals, in an episode of
//! host-train's simulator ([`crate::emulated::EmulatedWorld`]), on a simulated clock
//! ([`rpl_runtime::emulate::lockstep`]). It lives here, not in `rpl-robot`, so that the robot's binary never
//! links the trainer (and rpl-train already depends on rpl-runtime for the shared MCAP topics).
//! With `--serve` the same devices run in real time for a separate `rpl-robot run` ([`serve`]).

use crate::emulated::EmulatedWorld;
use rpl_core::Params;
use rpl_runtime::control::{Filter, Goal, Setup};
use rpl_runtime::emulate::lockstep::{self, Options, Report};
use rpl_runtime::emulate::realtime::{self, Served};
use rpl_train::rollout::{self, NOISE};
use rpl_train::scene::{registry, EpisodeConfig, Scene};
use rpl_train::seed::derive;
use rpl_train::sim::Simulator;
use std::io::{Seek, Write};
use std::path::Path;
use std::sync::atomic::AtomicBool;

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
    /// What stands between the policy and the motors (`rpl-robot run --filter`).
    pub filter: Filter,
    /// What the runtime's safety filters see (`--filters-see`; research but for the default).
    pub filters_see: lockstep::FiltersSee,
    /// Research: measure the runtime's tracks against the truth (`--track-errors`).
    pub measure_tracks: bool,
    /// Faults injected between the devices and the runtime (`rpl-tools soak`; empty for `sim`).
    pub faults: Vec<rpl_runtime::emulate::faults::Fault>,
    /// A live view's queue (`--live`): every recorded message also goes there.
    pub live: Option<rpl_record::live::Tap>,
    /// Run at this speed on the wall clock (simulated seconds per second; `--speed` with `--live`); None: as
    /// fast as the CPU allows.
    pub pace: Option<f64>,
}

/// The scenario's episode in its simulator, handed to `f` with the scene and its time limit (s).
impl Scenario<'static> {
    /// Episode `episode` of `seed` in `scene` (an embedded one, or give `data`) as `rpl-robot` runs by default:
    /// the shipped policy behind both filters, the filters seeing the tracker, the DWM1001's 5 cm noise, no
    /// faults.
    pub fn shipped(scene: &str, seed: u64, episode: u64) -> Self {
        Scenario {
            scene: scene.into(),
            data: None,
            config: EpisodeConfig::default(),
            seed,
            episode,
            policy: rpl_core::SHIPPED_POLICY,
            uwb_sigma: 0.05,
            filter: Filter::OrcaSearch,
            filters_see: lockstep::FiltersSee::Tracker,
            measure_tracks: false,
            faults: Vec::new(),
            live: None,
            pace: None,
        }
    }
}

/// The lockstep run's options for `scenario`.
fn options(scenario: &Scenario<'_>, max_seconds: f64) -> Options {
    Options {
        policy: scenario.policy.to_vec(),
        seed: derive(scenario.seed, scenario.episode, DEVICES),
        max_seconds,
        uwb_sigma: scenario.uwb_sigma,
        filter: scenario.filter,
        filters_see: scenario.filters_see,
        measure_tracks: scenario.measure_tracks,
        faults: scenario.faults.clone(),
        live: scenario.live.clone(),
        pace: scenario.pace,
    }
}

fn with_world<T>(
    scenario: &Scenario<'_>,
    f: impl FnOnce(&mut EmulatedWorld<'_, '_>, &Scene, f64) -> T,
) -> Result<T, String> {
    let params = Params::PAPER;
    let scene = registry::load_scene(&scenario.scene, &params, scenario.data)?;
    let sim = Simulator::new(&scene, params);
    let (seed, k) = (scenario.seed, scenario.episode);
    let spec = rollout::episode_spec(&scene, &sim, &scenario.config, seed, k)
        .ok_or_else(|| format!("scene '{}' has no person who can stand in for the robot", scene.name))?;
    // The simulator's own limit, plus time for the start-up.
    let max_seconds = spec.max_steps as f64 * params.dt as f64 + 10.0;
    let mut world = EmulatedWorld::new(&sim, spec, derive(seed, k, NOISE));
    Ok(f(&mut world, &scene, max_seconds))
}

/// Runs `scenario` on the simulated clock, recording to `record`; returns the report and the run drawn as
/// SVG (the robot's true path among the people, like the paper's Fig. 4).
pub fn run<W: Write + Seek>(scenario: &Scenario<'_>, record: Option<W>) -> Result<(Report, String), String> {
    with_world(scenario, |world, scene, max_seconds| {
        let report = lockstep::run(world, &options(scenario, max_seconds), record).map_err(|e| e.to_string())?;
        let title = format!(
            "{} / rpl-robot on emulated devices / seed {} episode {}: {}",
            scene.name,
            scenario.seed,
            scenario.episode,
            report
                .world_end
                .clone()
                .or_else(|| report.stop.as_ref().map(|s| format!("stopped: {s:?}")))
                .unwrap_or_default()
        );
        let svg = rpl_train::plot::episode_svg(scene, &world.log(), &title);
        Ok((report, svg))
    })?
}

/// Runs `scenario` as [`run`] does, recording to `record`, and returns the timing of its control periods (no
/// drawing): the control period's bench (`cargo bench -p rpl-tools --bench control_period`).
pub fn run_timed<W: Write + Seek>(
    scenario: &Scenario<'_>,
    record: Option<W>,
) -> Result<(Report, rpl_runtime::timing::Timing), String> {
    with_world(scenario, |world, _, max_seconds| {
        lockstep::run_timed(world, &options(scenario, max_seconds), record).map_err(|e| e.to_string())
    })?
}

/// Serves `scenario`'s devices in real time; `ready` gets the `rpl-robot run` command line that drives them.
pub fn serve(scenario: &Scenario<'_>, stop: &AtomicBool, ready: impl FnOnce(&str)) -> Result<Served, String> {
    with_world(scenario, |world, _, max_seconds| {
        let setup = lockstep::setup(world, scenario.filter);
        realtime::serve(
            world,
            derive(scenario.seed, scenario.episode, DEVICES),
            scenario.uwb_sigma,
            max_seconds,
            stop,
            scenario.live.clone(),
            |paths| ready(&run_command(paths, &setup)),
        )
        .map_err(|e| e.to_string())
    })?
}

/// The `rpl-robot run` command line for the emulated ports and the rig's set-up.
pub fn run_command(paths: &[String; 3], setup: &Setup) -> String {
    let mut cmd = format!(
        "rpl-robot run --laser {} --base {} --uwb {} --robot-tag {}",
        paths[0], paths[1], paths[2], setup.robot_tag
    );
    if let Some(c) = &setup.companion_tag {
        cmd += &format!(" --companion-tag {c}");
    }
    if let Goal::Tag(g) = &setup.goal {
        cmd += &format!(" --goal-tag {g}");
    }
    if let Some(h) = setup.initial_heading {
        cmd += &format!(" --initial-heading {}", h.to_degrees());
    }
    cmd += &format!(" --filter {}", setup.filter.name());
    cmd + " --record run.mcap"
}
