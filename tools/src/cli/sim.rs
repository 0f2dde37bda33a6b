//! `rpl-tools sim`: the robot's runtime against emulated devices in an episode of rpl-train's simulator.

use crate::emit;
use std::path::PathBuf;

/// The options of `rpl-tools sim`.
#[derive(clap::Args)]
pub struct SimArgs {
    /// `corridor` (embedded, no data needed) or a recorded scene (eth, hotel, zara01, ...).
    #[arg(long, default_value = "corridor")]
    scene: String,
    /// The crowd data directory (for the recorded scenes).
    #[arg(long, env = "RPL_DATA_DIR")]
    data: Option<PathBuf>,
    /// The policy (.rplw); default: the one built into rpl-robot.
    #[arg(long)]
    policy: Option<PathBuf>,
    #[arg(long, value_enum, default_value = "mixed")]
    mode: rpl_train::scene::Mode,
    #[arg(long, value_enum, default_value = "capped-at-robot-limit")]
    pace: rpl_train::sim::companion::CompanionPace,
    #[arg(long, value_enum, default_value = "leave")]
    group_mates: rpl_train::scene::GroupMates,
    /// Pedestrians replayed as recorded (the paper's) or reacting to the robot.
    #[arg(long, value_enum, default_value = "replay")]
    pedestrians: rpl_train::sim::crowd::Pedestrians,
    #[arg(long, default_value_t = 1)]
    seed: u64,
    /// Which episode of the seed (numbered as by `rpl-train sim`).
    #[arg(long, default_value_t = 0)]
    episode: u64,
    /// The DWM1001's position noise (m per axis).
    #[arg(long, default_value_t = 0.05)]
    uwb_sigma: f32,
    /// What stands between the policy and the motors, as `rpl-robot run --filter`.
    #[arg(long, value_enum, default_value = "orca-search")]
    filter: rpl_runtime::control::Filter,
    /// What the runtime's safety filters see: what its leg tracker and UWB report (as on the robot), or
    /// (research) the emulated world's true people in the detector's view or all around and the true
    /// companion, or the tracker's tracks with true velocities; the policy sees the tracker's but for
    /// `truth-in-view-for-the-policy-too`.
    #[arg(long, value_enum, default_value = "tracker")]
    filters_see: rpl_runtime::emulate::lockstep::FiltersSee,
    /// Append the runtime's track errors to this CSV file (research): per control period and confirmed
    /// track near a true person, `hits,speed,velocity_error,position_error` (scans, m/s, m/s, m).
    #[arg(long, conflicts_with = "serve")]
    track_errors: Option<PathBuf>,
    /// Record the run (MCAP: raw bytes of every port, decoded topics, the world's truth on /sim/truth).
    #[arg(long, conflicts_with = "serve")]
    record: Option<PathBuf>,
    /// Draw the run as SVG (the robot's true path among the people, like the paper's Fig. 4).
    #[arg(long, conflicts_with = "serve")]
    plot: Option<PathBuf>,
    /// Serve the emulated devices in real time on pseudo-terminals for a separate `rpl-robot run` (the
    /// command to give it is printed), until the world ends the episode or Ctrl-C.
    #[arg(long)]
    serve: bool,
    /// The run (with --serve: the simulated world's truth) live in Foxglove; with --live the emulated run
    /// keeps to the wall clock at --speed (its recording is the same bits).
    #[command(flatten)]
    live: rpl_live::LiveArgs,
}

pub fn run(args: SimArgs) -> Result<(), String> {
    let SimArgs {
        scene,
        data,
        policy,
        mode,
        pace,
        group_mates,
        pedestrians,
        seed,
        episode,
        uwb_sigma,
        filter,
        filters_see,
        track_errors,
        record,
        plot,
        serve,
        live,
    } = args;
    let policy_bytes = match &policy {
        Some(p) => std::fs::read(p).map_err(|e| format!("cannot read {}: {e}", p.display()))?,
        None => rpl_core::SHIPPED_POLICY.to_vec(),
    };
    let mut scenario = rpl_tools::robot_sim::Scenario {
        scene,
        data: data.as_deref(),
        config: rpl_train::scene::EpisodeConfig {
            mode,
            pace,
            group_mates,
            pedestrians,
            ..Default::default()
        },
        seed,
        episode,
        policy: &policy_bytes,
        uwb_sigma,
        filter,
        filters_see,
        measure_tracks: track_errors.is_some(),
        faults: Vec::new(),
        live: None,
        pace: None,
    };
    let stop = std::sync::Arc::new(std::sync::atomic::AtomicBool::new(false));
    if serve || live.live.is_some() {
        let flag = stop.clone();
        ctrlc::set_handler(move || flag.store(true, std::sync::atomic::Ordering::SeqCst)).map_err(|e| e.to_string())?;
    }
    let topics: Vec<rpl_record::Topic> = if serve {
        rpl_record::EMULATED_TOPICS.to_vec()
    } else {
        [rpl_record::ROBOT_TOPICS, rpl_record::EMULATED_TOPICS].concat()
    };
    let viewer = live.start("rpl-tools sim", &topics, &stop)?;
    if stop.load(std::sync::atomic::Ordering::SeqCst) {
        return Err("interrupted before a viewer came".into());
    }
    if let Some(v) = &viewer {
        scenario.live = Some(v.tap());
        // Serving already keeps to the wall clock.
        scenario.pace = (!serve).then_some(live.speed);
    }
    let result = run_scenario(&scenario, serve, &stop, record, plot, track_errors, episode, seed);
    if let Some(v) = viewer {
        let counts = v.finish();
        emit(&format!(
            "live view: {} messages, {} dropped by a full queue",
            counts.pushed, counts.dropped
        ));
    }
    result
}

#[allow(clippy::too_many_arguments)]
fn run_scenario(
    scenario: &rpl_tools::robot_sim::Scenario<'_>,
    serve: bool,
    stop: &std::sync::atomic::AtomicBool,
    record: Option<PathBuf>,
    plot: Option<PathBuf>,
    track_errors: Option<PathBuf>,
    episode: u64,
    seed: u64,
) -> Result<(), String> {
    if serve {
        let served = rpl_tools::robot_sim::serve(scenario, stop, |cmd| {
            emit(&format!("emulated devices ready; drive them with:\n  {cmd}"));
        })?;
        emit(&format!(
            "{} episode {episode} (seed {seed}), real time: {:.1} s; world started at {}; world: {}; nearest pedestrian {:.2} m; goal {:.2} m away at the end",
            scenario.scene,
            served.seconds,
            served.world_started.map_or("never (no Base Control arrived)".into(), |t| format!("{t:.1} s")),
            served.world_end.as_deref().unwrap_or("still running"),
            served.nearest_person,
            served.goal_distance
        ));
        return Ok(());
    }
    let file = match &record {
        Some(path) => Some(std::io::BufWriter::new(
            std::fs::File::create(path).map_err(|e| format!("cannot create {}: {e}", path.display()))?,
        )),
        None => None,
    };
    let (r, svg) = rpl_tools::robot_sim::run(scenario, file)?;
    if let Some(p) = &plot {
        std::fs::write(p, svg).map_err(|e| format!("cannot write {}: {e}", p.display()))?;
    }
    if let Some(path) = &track_errors {
        use std::io::Write as _;
        let mut f = std::fs::OpenOptions::new()
            .create(true)
            .append(true)
            .open(path)
            .map_err(|e| format!("cannot open {}: {e}", path.display()))?;
        let lines: String = r
            .track_errors
            .iter()
            .map(|e| {
                format!(
                    "{},{:.3},{:.3},{:.3}\n",
                    e.hits, e.speed, e.velocity_error, e.position_error
                )
            })
            .collect();
        f.write_all(lines.as_bytes())
            .map_err(|e| format!("cannot write {}: {e}", path.display()))?;
    }
    emit(&format!(
        "{} episode {episode} (seed {seed}): {:.1} s ({:.1} s device start-up), {} control periods; world: {}; runtime: {}; nearest pedestrian {:.2} m; goal {:.2} m away at the end",
        scenario.scene,
        r.seconds,
        r.warm_up,
        r.ticks,
        r.world_end.as_deref().unwrap_or("still running"),
        r.stop.map_or("running".to_string(), |s| format!("{s:?}")),
        r.nearest_person,
        r.goal_distance
    ));
    if let Some(p) = record {
        eprintln!(
            "recorded {} (check: rpl-robot replay {} --check)",
            p.display(),
            p.display()
        );
    }
    Ok(())
}
