//! The paper's evaluation (Sec. V, Tables II-III): trials on a held-out scene, the rates of every terminal
//! condition, the time to goal and the experiments' distance metrics.
//!
//! Trial k of a seed is the same episode (person, companion, noise) for every planner, so rows compare.
//! D_ped is the mean over trials (with a pedestrian present) of the smallest distance to a pedestrian;
//! D_com the mean over SCN trials of the largest distance to the companion; the time to goal is the mean
//! over trials that reached it. HP is split two ways: hits by a pedestrian behind the robot (bearing beyond
//! ±90°), and hits by one who had been outside the field of view for the second before (see
//! [`crate::rollout::UNSEEN_STEPS`]); most hits are both.

use crate::planner::Planner;
use crate::rollout::{episode_spec, outcome_rates, run_episode, CompanionSteps, EpisodeLog, NOISE};
use crate::scene::EpisodeConfig;
use crate::seed::derive;
use crate::sim::Simulator;
use rayon::prelude::*;
use rpl_core::termination::Outcome;

/// The figures of one evaluation.
#[derive(Clone, Debug, serde::Serialize)]
pub struct EvalReport {
    pub scene: String,
    pub planner: String,
    pub mode: String,
    pub companion_pace: String,
    pub pedestrians: String,
    pub seed: u64,
    pub trials: usize,
    /// Percent of trials.
    pub rg: f64,
    pub lc: f64,
    pub hc: f64,
    pub hp: f64,
    pub ho: f64,
    pub timeout: f64,
    /// Percent of trials that ended by a pedestrian coming from outside the field of view (part of `hp`).
    pub hp_from_outside_view: f64,
    /// Percent of trials that ended by a pedestrian hitting from behind, bearing beyond ±90° (part of `hp`).
    pub hp_from_behind: f64,
    /// Percent of trials that ended by a pedestrian who had entered the scene within the last second (part of
    /// `hp`; in the JSON report only).
    pub hp_by_newcomer: f64,
    pub mean_time_to_goal_s: Option<f64>,
    pub d_ped_m: Option<f64>,
    pub d_com_m: Option<f64>,
    /// Percent of SCN time (all trials' steps pooled) the robot was within 0.5-1.5 m of its walking companion
    /// ([`crate::rollout::COMPANY`]).
    pub company_pct: Option<f64>,
    /// Percent of SCN time within 0.5-1.5 m and beside the walking companion (45°-135° from their walking
    /// direction), behind them (beyond 135°); [`CompanionSteps`].
    pub beside_pct: Option<f64>,
    pub behind_pct: Option<f64>,
}

fn mean(v: impl Iterator<Item = f64>) -> Option<f64> {
    let (s, n) = v.fold((0.0, 0usize), |(s, n), x| (s + x, n + 1));
    (n > 0).then(|| s / n as f64)
}

/// Runs `trials` trials (0..trials of `seed`) with a fresh planner each, in parallel, calling `progress`
/// once per finished trial. Trials whose episode cannot be drawn are skipped.
pub fn run_trials<P: Planner, F: Fn() -> P + Sync>(
    sim: &Simulator<'_>,
    config: &EpisodeConfig,
    seed: u64,
    trials: u64,
    make_planner: F,
    progress: &(dyn Fn() + Sync),
) -> Vec<EpisodeLog> {
    run_trial_range(sim, config, seed, 0..trials, make_planner, progress)
}

/// [`run_trials`] of the trials `range` only (one process's share of an evaluation over MPI).
pub fn run_trial_range<P: Planner, F: Fn() -> P + Sync>(
    sim: &Simulator<'_>,
    config: &EpisodeConfig,
    seed: u64,
    range: std::ops::Range<u64>,
    make_planner: F,
    progress: &(dyn Fn() + Sync),
) -> Vec<EpisodeLog> {
    range
        .into_par_iter()
        .filter_map(|k| {
            let spec = episode_spec(sim.scene, sim, config, seed, k)?;
            let log = run_episode(sim, spec, derive(seed, k, NOISE), &mut make_planner());
            progress();
            Some(log)
        })
        .collect()
}

/// What a report says it is of.
#[derive(Clone, Copy, Debug, Default)]
pub struct Labels<'a> {
    pub scene: &'a str,
    pub planner: &'a str,
    pub mode: &'a str,
    pub pace: &'a str,
    pub pedestrians: &'a str,
    pub seed: u64,
}

/// What a report reads of one trial: [`EpisodeLog`] without its paths, small enough to send between processes.
#[derive(Clone, Copy, Debug, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct TrialResult {
    /// Index into [`Outcome::ALL`].
    outcome: u8,
    steps: u32,
    min_pedestrian_distance: f32,
    max_companion_distance: Option<f32>,
    companionship: Option<CompanionSteps>,
    hit_from_outside_view: Option<bool>,
    hit_from_behind: Option<bool>,
    hit_by_newcomer: Option<bool>,
    planner_seconds: f64,
}

impl TrialResult {
    pub fn of(l: &EpisodeLog) -> Self {
        TrialResult {
            outcome: Outcome::ALL.iter().position(|&o| o == l.outcome).unwrap_or(0) as u8,
            steps: l.steps,
            min_pedestrian_distance: l.min_pedestrian_distance,
            max_companion_distance: l.max_companion_distance,
            companionship: l.companionship,
            hit_from_outside_view: l.hit_from_outside_view,
            hit_from_behind: l.hit_from_behind,
            hit_by_newcomer: l.hit_by_newcomer,
            planner_seconds: l.planner_seconds,
        }
    }

    fn outcome(&self) -> Outcome {
        Outcome::ALL[self.outcome as usize % Outcome::ALL.len()]
    }

    /// Trials as bytes (postcard), and back; bytes from another build are a clear error.
    pub fn encode(results: &[TrialResult]) -> Vec<u8> {
        postcard::to_allocvec(results).unwrap_or_default()
    }

    pub fn decode(bytes: &[u8]) -> Result<Vec<TrialResult>, String> {
        let results: Vec<TrialResult> =
            postcard::from_bytes(bytes).map_err(|e| format!("a process's trial results do not read: {e}"))?;
        match results.iter().find(|r| r.outcome as usize >= Outcome::ALL.len()) {
            Some(r) => Err(format!("a process's trial has an unknown outcome code {}", r.outcome)),
            None => Ok(results),
        }
    }
}

/// The report of a set of trials.
pub fn report(logs: &[EpisodeLog], labels: &Labels<'_>, dt: f32) -> EvalReport {
    report_of(&logs.iter().map(TrialResult::of).collect::<Vec<_>>(), labels, dt)
}

/// [`report`] from the trials' results (in trial order).
pub fn report_of(logs: &[TrialResult], labels: &Labels<'_>, dt: f32) -> EvalReport {
    let Labels {
        scene,
        planner,
        mode,
        pace,
        pedestrians,
        seed,
    } = *labels;
    let r = outcome_rates(logs.iter().map(TrialResult::outcome));
    let n = logs.len().max(1) as f64;
    EvalReport {
        scene: scene.into(),
        planner: planner.into(),
        mode: mode.into(),
        companion_pace: pace.into(),
        pedestrians: pedestrians.into(),
        seed,
        trials: logs.len(),
        rg: r[0],
        lc: r[1],
        hc: r[2],
        hp: r[3],
        ho: r[4],
        timeout: r[5],
        hp_from_outside_view: 100.0 * logs.iter().filter(|l| l.hit_from_outside_view == Some(true)).count() as f64 / n,
        hp_from_behind: 100.0 * logs.iter().filter(|l| l.hit_from_behind == Some(true)).count() as f64 / n,
        hp_by_newcomer: 100.0 * logs.iter().filter(|l| l.hit_by_newcomer == Some(true)).count() as f64 / n,
        mean_time_to_goal_s: mean(
            logs.iter()
                .filter(|l| l.outcome() == Outcome::ReachedGoal)
                .map(|l| l.steps as f64 * dt as f64),
        ),
        d_ped_m: mean(
            logs.iter()
                .map(|l| l.min_pedestrian_distance as f64)
                .filter(|d| d.is_finite()),
        ),
        d_com_m: mean(logs.iter().filter_map(|l| l.max_companion_distance.map(|d| d as f64))),
        company_pct: company_share(logs, |c| c.in_company),
        beside_pct: company_share(logs, |c| c.beside),
        behind_pct: company_share(logs, |c| c.behind),
    }
}

/// Percent of all trials' companion steps that `part` counts; None without a walking companion.
fn company_share(logs: &[TrialResult], part: fn(&CompanionSteps) -> u32) -> Option<f64> {
    let (n, total) = logs
        .iter()
        .filter_map(|l| l.companionship.as_ref())
        .fold((0u64, 0u64), |(n, t), c| (n + part(c) as u64, t + c.total as u64));
    (total > 0).then(|| 100.0 * n as f64 / total as f64)
}

/// The planner's mean wall-clock decision time per step (ms) over `logs`.
pub fn decision_ms(logs: &[TrialResult]) -> f64 {
    let steps: u64 = logs.iter().map(|l| l.steps as u64).sum();
    1e3 * logs.iter().map(|l| l.planner_seconds).sum::<f64>() / steps.max(1) as f64
}

/// The paper's figures (Tables II and III) for the same mode: (row name, RG, LC, HC, HP, HO).
pub fn paper_rows(scn: bool) -> Vec<(&'static str, [Option<f64>; 5])> {
    if scn {
        vec![
            (
                "paper: policy (Table II)",
                [Some(77.0), Some(5.7), Some(6.7), Some(9.6), Some(1.0)],
            ),
            (
                "paper: RVO (Table II)",
                [Some(29.7), Some(47.0), Some(0.3), Some(23.0), Some(0.0)],
            ),
        ]
    } else {
        vec![
            (
                "paper: policy (Table III)",
                [Some(84.0), None, None, Some(13.7), Some(2.3)],
            ),
            (
                "paper: RVO (Table III)",
                [Some(80.0), None, None, Some(18.0), Some(2.0)],
            ),
        ]
    }
}

/// The report as a markdown table beside the paper's figures.
pub fn markdown(r: &EvalReport) -> String {
    let f = |v: Option<f64>| v.map_or("-".to_owned(), |x| format!("{x:.1}"));
    let mut s = format!(
        "{} trials on {} ({} mode, companion pace {}, pedestrians {}), seed {}\n\n| | RG | LC | HC | HP | HP from behind | HP unseen | HO | TO | time to goal (s) | D_ped (m) | D_com (m) | in company (%) | beside (%) | behind (%) |\n|---|---|---|---|---|---|---|---|---|---|---|---|---|---|---|\n",
        r.trials, r.scene, r.mode, r.companion_pace, r.pedestrians, r.seed
    );
    s += &format!(
        "| this run: {} | {:.1} | {:.1} | {:.1} | {:.1} | {:.1} | {:.1} | {:.1} | {:.1} | {} | {} | {} | {} | {} | {} |\n",
        r.planner,
        r.rg,
        r.lc,
        r.hc,
        r.hp,
        r.hp_from_behind,
        r.hp_from_outside_view,
        r.ho,
        r.timeout,
        f(r.mean_time_to_goal_s),
        r.d_ped_m.map_or("-".into(), |x| format!("{x:.2}")),
        r.d_com_m.map_or("-".into(), |x| format!("{x:.2}")),
        f(r.company_pct),
        f(r.beside_pct),
        f(r.behind_pct)
    );
    for (name, v) in paper_rows(r.mode == "scn") {
        s += &format!(
            "| {name} | {} | {} | {} | {} | - | - | {} | - | - | - | - | - | - | - |\n",
            f(v[0]),
            f(v[1]),
            f(v[2]),
            f(v[3]),
            f(v[4])
        );
    }
    s
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::planner::{builtin_policy, OrcaConfig, OrcaSensing, PolicyPlanner, ShieldedPolicy, Straight};
    use crate::scene::{corridor, Mode};
    use rpl_core::Params;

    /// The corridor scene and episodes in `mode`, the other options the defaults.
    fn corridor_in(mode: Mode) -> (crate::scene::Scene, EpisodeConfig) {
        let config = EpisodeConfig {
            mode,
            ..Default::default()
        };
        (corridor::scene(&Params::PAPER), config)
    }

    #[test]
    fn rates_add_up_and_evaluation_is_deterministic_across_threads() {
        let (scene, config) = corridor_in(Mode::Scn);
        let sim = Simulator::new(&scene, Params::PAPER);
        let run = |threads| {
            let pool = rayon::ThreadPoolBuilder::new().num_threads(threads).build().unwrap();
            pool.install(|| run_trials(&sim, &config, 3, 40, || Straight, &|| ()))
        };
        let (a, b) = (run(1), run(2));
        let labels = Labels {
            scene: "corridor",
            planner: "straight",
            mode: "scn",
            pace: "capped",
            pedestrians: "replay",
            seed: 3,
        };
        let (ra, rb) = (report(&a, &labels, 0.1), report(&b, &labels, 0.1));
        assert_eq!(serde_json::to_string(&ra).unwrap(), serde_json::to_string(&rb).unwrap());
        let sum = ra.rg + ra.lc + ra.hc + ra.hp + ra.ho + ra.timeout;
        assert!((sum - 100.0).abs() < 1e-9, "{sum}");
        assert!(ra.hp_from_outside_view <= ra.hp && ra.hp_from_behind <= ra.hp);
        assert_eq!(ra.trials, 40);
        assert!(ra.d_com_m.is_some());
        assert!(markdown(&ra).contains("paper: RVO (Table II)"));
    }

    /// The shipped policy alone and behind `filter` on 40 corridor solo trials: the first step is the policy's own
    /// (nobody is near at the start), the outcomes differ, and the filtered robot is hit by fewer people.
    fn check_filter<P: Planner, F: Fn(PolicyPlanner) -> P + Sync>(filter: F) {
        let shipped = builtin_policy().unwrap();
        let params = shipped.params;
        let scene = corridor::scene(&params);
        let sim = Simulator::new(&scene, params);
        let config = EpisodeConfig {
            mode: Mode::Solo,
            ..Default::default()
        };
        let bare = || PolicyPlanner::new(shipped.weights.clone(), shipped.layout);
        let (a, b) = (
            run_trials(&sim, &config, 1, 40, bare, &|| ()),
            run_trials(&sim, &config, 1, 40, || filter(bare()), &|| ()),
        );
        for (x, y) in a.iter().zip(&b) {
            assert_eq!(x.poses[1], y.poses[1]);
        }
        assert_ne!(
            a.iter().map(|l| l.outcome).collect::<Vec<_>>(),
            b.iter().map(|l| l.outcome).collect::<Vec<_>>()
        );
        let hits = |logs: &[EpisodeLog]| logs.iter().filter(|l| l.outcome == Outcome::HitPedestrian).count();
        assert!(hits(&b) < hits(&a), "filtered {} hits, bare {}", hits(&b), hits(&a));
    }

    /// ORCA beside the companion (`--orca-beside`) in the corridor's SCN trials, where a place 1.2 m to the
    /// companion's side is often inside a wall: the place moves in, and the robot walks beside the companion
    /// without touching a wall (without the clearance it hit one in 20 of these 30 trials).
    #[test]
    fn orca_beside_the_companion_keeps_its_place_clear_of_the_walls() {
        use crate::planner::{Beside, OrcaPlanner};
        let params = Params::PAPER;
        let (scene, config) = corridor_in(Mode::Scn);
        let sim = Simulator::new(&scene, params);
        let orca = |beside| OrcaConfig {
            sensing: OrcaSensing::Robot,
            beside,
            ..Default::default()
        };
        let run = |beside| run_trials(&sim, &config, 2, 30, || OrcaPlanner::new(&params, orca(beside)), &|| ());
        let count = |logs: &[EpisodeLog], o| logs.iter().filter(|l| l.outcome == o).count();
        let (plain, beside) = (
            run(None),
            run(Some(Beside {
                lateral: 1.2,
                ahead: 0.5,
            })),
        );
        assert_eq!(count(&beside, Outcome::HitObstacle), 0);
        assert!(count(&beside, Outcome::ReachedGoal) >= count(&plain, Outcome::ReachedGoal) - 2);
        assert_ne!(
            plain.iter().map(|l| l.poses.clone()).collect::<Vec<_>>(),
            beside.iter().map(|l| l.poses.clone()).collect::<Vec<_>>()
        );
    }

    #[test]
    fn the_shield_keeps_the_policys_command_until_orca_forbids_it_and_takes_hits_off_it() {
        let orca = OrcaConfig {
            sensing: OrcaSensing::Robot,
            ..Default::default()
        };
        check_filter(|policy| ShieldedPolicy::new(policy, &Params::PAPER, orca));
    }

    #[test]
    fn the_search_guard_keeps_the_policys_command_until_it_predicts_a_collision() {
        use crate::search::{GuardedPolicy, Knows};
        check_filter(|policy| GuardedPolicy::new(policy, 0.0, Knows::Map));
        // Knowing only what the robot has (the laser's walls, the straight line to the goal).
        check_filter(|policy| GuardedPolicy::new(policy, 0.0, Knows::Robot));
    }

    #[test]
    fn search_and_orca_with_reactive_people_are_deterministic_across_threads() {
        use crate::planner::{OrcaConfig, OrcaPlanner, OrcaSensing};
        use crate::search::{Foresight, SearchPlanner};
        use crate::sim::crowd::Pedestrians;
        let params = Params::PAPER;
        let scene = corridor::scene(&params);
        let sim = Simulator::new(&scene, params);
        let config = EpisodeConfig {
            mode: Mode::Scn,
            pedestrians: Pedestrians::Reactive,
            ..Default::default()
        };
        let orca = OrcaConfig {
            sensing: OrcaSensing::Robot,
            ..Default::default()
        };
        let run = |threads, search: bool| {
            let pool = rayon::ThreadPoolBuilder::new().num_threads(threads).build().unwrap();
            let logs = if search {
                pool.install(|| {
                    run_trials(
                        &sim,
                        &config,
                        5,
                        6,
                        || SearchPlanner::new(Foresight::TrueFuture, 0.0),
                        &|| (),
                    )
                })
            } else {
                pool.install(|| run_trials(&sim, &config, 5, 30, || OrcaPlanner::new(&params, orca), &|| ()))
            };
            logs.iter().map(|l| (l.poses.clone(), l.outcome)).collect::<Vec<_>>()
        };
        assert_eq!(run(1, true), run(2, true));
        assert_eq!(run(1, false), run(2, false));
    }
}
