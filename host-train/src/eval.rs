//! The paper's evaluation (Sec. V, Tables II-III): trials on a held-out scene, the rates of every terminal
//! condition, the time to goal and the experiments' distance metrics.
//!
//! Trial k of a seed is the same episode (person, companion, noise) for every planner, so rows compare.
//! D_ped is the mean over trials (with a pedestrian present) of the smallest distance to a pedestrian;
//! D_com the mean over SCN trials of the largest distance to the companion; the time to goal is the mean
//! over trials that reached it. HP is split two ways: hits by a pedestrian behind the robot (bearing beyond
//! ±90°), and hits by one who had been outside the field of view for the second before (see
//! [`crate::rollout::UNSEEN_STEPS`]); most hits are both.

use crate::metrics::{Proximity, Spread, TrialMetrics};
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
    /// The field's metrics, mean and spread over trials ([`crate::metrics`], `docs/metrics.md`).
    pub metrics: FieldMetrics,
}

/// The field's metrics of a set of trials: each one's mean, spread and range over the trials it is defined
/// for (`docs/metrics.md`).
#[derive(Clone, Debug, serde::Serialize)]
pub struct FieldMetrics {
    /// Percent of trials that did not reach the goal and failed to progress ([`TrialMetrics::failed_to_progress`]).
    pub failed_to_progress_pct: f64,
    /// Trials that reached the goal.
    pub time_to_goal_s: Option<Spread>,
    pub path_length_m: Option<Spread>,
    /// Path length over the walking distance, trials that reached the goal.
    pub path_length_ratio: Option<Spread>,
    pub spl: Option<Spread>,
    pub mean_speed: Option<Spread>,
    pub max_speed: Option<Spread>,
    pub mean_acceleration: Option<Spread>,
    pub max_acceleration: Option<Spread>,
    pub mean_jerk: Option<Spread>,
    pub max_jerk: Option<Spread>,
    pub heading_change_rad: Option<Spread>,
    pub path_irregularity: Option<Spread>,
    pub stalled_s: Option<Spread>,
    /// Trials with a pedestrian present.
    pub min_person_distance_m: Option<Spread>,
    /// Percent of a trial's steps with someone within [`crate::metrics::INTIMATE`] / [`crate::metrics::PERSONAL`].
    pub intimate_pct: Option<Spread>,
    pub personal_pct: Option<Spread>,
    /// Trials where someone was ever on a collision course within [`crate::metrics::TTC_HORIZON_S`].
    pub min_ttc_s: Option<Spread>,
    /// SCN trials: the largest distance to the companion, and the percent of a trial's walking-companion steps in
    /// company and beside them.
    pub d_com_m: Option<Spread>,
    pub company_pct: Option<Spread>,
    pub beside_pct: Option<Spread>,
}

impl FieldMetrics {
    pub fn of(logs: &[TrialResult], dt: f32) -> FieldMetrics {
        let reached = |l: &&TrialResult| l.outcome() == Outcome::ReachedGoal;
        let all = |f: fn(&TrialMetrics) -> f32| Spread::of(logs.iter().map(|l| f(&l.metrics) as f64));
        let share = |part: u32, total: u32| (total > 0).then(|| 100.0 * part as f64 / total as f64);
        let proximity = |f: fn(&Proximity) -> Option<f64>| Spread::of(logs.iter().filter_map(|l| f(&l.proximity)));
        let company = |f: fn(&CompanionSteps) -> u32| {
            Spread::of(logs.iter().filter_map(|l| {
                let c = l.companionship.as_ref()?;
                share(f(c), c.total)
            }))
        };
        let n = logs.len().max(1) as f64;
        FieldMetrics {
            failed_to_progress_pct: 100.0 * logs.iter().filter(|l| l.metrics.failed_to_progress).count() as f64 / n,
            time_to_goal_s: Spread::of(logs.iter().filter(reached).map(|l| l.steps as f64 * dt as f64)),
            path_length_m: all(|m| m.path_length_m),
            path_length_ratio: Spread::of(
                logs.iter()
                    .filter(reached)
                    .filter(|l| l.metrics.shortest_m > 0.0)
                    .map(|l| (l.metrics.path_length_m / l.metrics.shortest_m) as f64),
            ),
            spl: all(|m| m.spl),
            mean_speed: all(|m| m.mean_speed),
            max_speed: all(|m| m.max_speed),
            mean_acceleration: all(|m| m.mean_acceleration),
            max_acceleration: all(|m| m.max_acceleration),
            mean_jerk: all(|m| m.mean_jerk),
            max_jerk: all(|m| m.max_jerk),
            heading_change_rad: all(|m| m.heading_change_rad),
            path_irregularity: Spread::of(logs.iter().filter_map(|l| l.metrics.path_irregularity.map(f64::from))),
            stalled_s: all(|m| m.stalled_s),
            min_person_distance_m: Spread::of(logs.iter().map(|l| l.min_pedestrian_distance as f64)),
            intimate_pct: proximity(|p| (p.steps > 0).then(|| 100.0 * p.intimate as f64 / p.steps as f64)),
            personal_pct: proximity(|p| (p.steps > 0).then(|| 100.0 * p.personal as f64 / p.steps as f64)),
            min_ttc_s: proximity(|p| p.min_ttc_s.map(f64::from)),
            d_com_m: Spread::of(logs.iter().filter_map(|l| l.max_companion_distance.map(f64::from))),
            company_pct: company(|c| c.in_company),
            beside_pct: company(|c| c.beside),
        }
    }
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
    proximity: Proximity,
    metrics: TrialMetrics,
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
            proximity: l.proximity,
            metrics: l.metrics,
        }
    }

    /// The trials as JSON, one object per trial in trial order: its outcome's code, steps and metrics.
    pub fn per_trial_json(results: &[TrialResult]) -> serde_json::Value {
        serde_json::Value::Array(
            results
                .iter()
                .enumerate()
                .map(|(k, r)| {
                    serde_json::json!({
                        "trial": k,
                        "outcome": r.outcome().code(),
                        "steps": r.steps,
                        "min_person_distance_m": r.min_pedestrian_distance.is_finite().then_some(r.min_pedestrian_distance),
                        "d_com_m": r.max_companion_distance,
                        "companionship": r.companionship,
                        "proximity": r.proximity,
                        "metrics": r.metrics,
                    })
                })
                .collect(),
        )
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
        metrics: FieldMetrics::of(logs, dt),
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

/// One of the field's per-trial metrics as reports show it: its name, its unit ("" for none), the digits a table
/// gives it, and where it is in [`FieldMetrics`].
pub struct FieldMetric {
    pub name: &'static str,
    pub unit: &'static str,
    pub digits: usize,
    pub of: fn(&FieldMetrics) -> Option<Spread>,
}

impl FieldMetric {
    /// The name with its unit, "name (unit)".
    pub fn label(&self) -> String {
        if self.unit.is_empty() {
            self.name.to_owned()
        } else {
            format!("{} ({})", self.name, self.unit)
        }
    }
}

const fn metric(
    name: &'static str,
    unit: &'static str,
    digits: usize,
    of: fn(&FieldMetrics) -> Option<Spread>,
) -> FieldMetric {
    FieldMetric { name, unit, digits, of }
}

/// Every per-trial metric of [`FieldMetrics`], in the order reports list them (`eval`'s table, `compare`'s
/// charts).
pub const FIELD_METRICS: [FieldMetric; 20] = [
    metric("time to goal", "s", 1, |m| m.time_to_goal_s),
    metric("path length", "m", 2, |m| m.path_length_m),
    metric("path length / walking distance", "", 2, |m| m.path_length_ratio),
    metric("SPL", "", 2, |m| m.spl),
    metric("mean speed", "m/s", 2, |m| m.mean_speed),
    metric("max speed", "m/s", 2, |m| m.max_speed),
    metric("mean acceleration", "m/s²", 2, |m| m.mean_acceleration),
    metric("max acceleration", "m/s²", 2, |m| m.max_acceleration),
    metric("mean jerk", "m/s³", 1, |m| m.mean_jerk),
    metric("max jerk", "m/s³", 1, |m| m.max_jerk),
    metric("heading change", "rad", 2, |m| m.heading_change_rad),
    metric("path irregularity", "rad/m", 2, |m| m.path_irregularity),
    metric("time stalled", "s", 1, |m| m.stalled_s),
    metric("min distance to a person", "m", 2, |m| m.min_person_distance_m),
    metric("someone within 0.45 m", "% of time", 1, |m| m.intimate_pct),
    metric("someone within 1.2 m", "% of time", 1, |m| m.personal_pct),
    metric("min time to collision", "s", 2, |m| m.min_ttc_s),
    metric("D_com", "m", 2, |m| m.d_com_m),
    metric("in company", "% of time", 1, |m| m.company_pct),
    metric("beside the companion", "% of time", 1, |m| m.beside_pct),
];

/// The field's metrics as a markdown table: mean ± standard deviation over the trials each is defined for.
pub fn metrics_markdown(m: &FieldMetrics) -> String {
    let mut s = format!(
        "\n| metric (docs/metrics.md) | mean ± sd over trials |\n|---|---|\n| failed to progress (% of trials) | {:.1} |\n",
        m.failed_to_progress_pct
    );
    for metric in &FIELD_METRICS {
        let d = metric.digits;
        let value = (metric.of)(m).map_or("-".to_owned(), |v| {
            format!("{:.*} ± {:.*} (n {})", d, v.mean, d, v.sd, v.n)
        });
        s += &format!("| {} | {value} |\n", metric.label());
    }
    s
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
    s += &metrics_markdown(&r.metrics);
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
    fn field_metrics_pool_hand_made_trials_as_defined() {
        use rpl_core::{Point, Pose};
        let goal = Point::new(5.0, 0.0);
        let walk = |steps: usize| -> Vec<Pose> { (0..=steps).map(|k| Pose::new(0.05 * k as f32, 0.0, 0.0)).collect() };
        let trial = |outcome: Outcome, poses: &[Pose], proximity: Proximity| TrialResult {
            outcome: Outcome::ALL.iter().position(|&o| o == outcome).unwrap() as u8,
            steps: (poses.len() - 1) as u32,
            min_pedestrian_distance: 1.0,
            max_companion_distance: Some(1.2),
            companionship: Some(CompanionSteps {
                total: 10,
                in_company: 5,
                beside: 2,
                behind: 3,
                ahead: 0,
            }),
            hit_from_outside_view: None,
            hit_from_behind: None,
            hit_by_newcomer: None,
            planner_seconds: 0.0,
            proximity,
            metrics: TrialMetrics::of(poses, goal, 0.0, outcome == Outcome::ReachedGoal, 0.1, 5.0),
        };
        let near = Proximity {
            steps: 10,
            intimate: 1,
            personal: 4,
            min_ttc_s: Some(2.0),
        };
        // Reached: 100 steps at 0.5 m/s, 5 m. Timed out: standing still for 15 s.
        let logs = [
            trial(Outcome::ReachedGoal, &walk(100), near),
            trial(Outcome::TimeOut, &[Pose::new(0.0, 0.0, 0.0); 151], Proximity::default()),
        ];
        let m = FieldMetrics::of(&logs, 0.1);
        assert_eq!(m.failed_to_progress_pct, 50.0);
        let time = m.time_to_goal_s.unwrap();
        assert!((time.mean - 10.0).abs() < 1e-5 && time.n == 1);
        assert!((m.spl.unwrap().mean - 0.5).abs() < 1e-6, "SPL 1 and 0");
        assert!((m.path_length_ratio.unwrap().mean - 1.0).abs() < 1e-5);
        assert!((m.path_length_m.unwrap().max - 5.0).abs() < 1e-4);
        assert!((m.stalled_s.unwrap().max - 15.0).abs() < 1e-4);
        assert_eq!(
            m.intimate_pct.unwrap().mean,
            10.0,
            "a trial without steps near anyone has none"
        );
        assert_eq!(m.intimate_pct.unwrap().n, 1);
        assert_eq!(m.personal_pct.unwrap().mean, 40.0);
        assert_eq!((m.min_ttc_s.unwrap().mean, m.min_ttc_s.unwrap().n), (2.0, 1));
        assert_eq!((m.company_pct.unwrap().mean, m.beside_pct.unwrap().mean), (50.0, 20.0));
        assert!((m.d_com_m.unwrap().mean - 1.2).abs() < 1e-6);
        assert_eq!(
            (
                m.min_person_distance_m.unwrap().mean,
                m.min_person_distance_m.unwrap().n
            ),
            (1.0, 2)
        );
        assert_eq!(
            m.path_irregularity.unwrap().mean,
            0.0,
            "straight at the goal, and standing still"
        );
        assert_eq!(m.path_irregularity.unwrap().n, 1, "no path, no irregularity");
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
    /// (nobody is near at the start), the outcomes differ, and (`fewer_hits`) the filtered robot is hit by fewer
    /// people.
    fn check_filter<P: Planner, F: Fn(PolicyPlanner) -> P + Sync>(filter: F, fewer_hits: bool) {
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
        if fewer_hits {
            assert!(hits(&b) < hits(&a), "filtered {} hits, bare {}", hits(&b), hits(&a));
        }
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
    fn the_shield_keeps_the_policys_command_until_orca_forbids_it() {
        let orca = OrcaConfig {
            sensing: OrcaSensing::Robot,
            ..Default::default()
        };
        // Not fewer hits: ORCA's filter alone, with the robot's sensor, does not take hits off in the corridor
        // alone (300 trials of seed 1, `rpl-train eval --scene corridor --planner policy-orca --orca-sensing
        // robot --mode solo`: HP 26.7 → 32.3 % for distil-seed0, 22.0 → 26.7 % for companion-seed0, 22.3 → 26.3 %
        // for companion-solo-seed0); behind it the search does (policy-orca-search: 1.7, 2.0 and 2.0 %).
        check_filter(|policy| ShieldedPolicy::new(policy, &Params::PAPER, orca), false);
    }

    #[test]
    fn the_search_guard_keeps_the_policys_command_until_it_predicts_a_collision() {
        use crate::search::{GuardedPolicy, Knows};
        check_filter(|policy| GuardedPolicy::new(policy, 0.0, Knows::Map), true);
        // Knowing only what the robot has (the laser's walls, the straight line to the goal).
        check_filter(|policy| GuardedPolicy::new(policy, 0.0, Knows::Robot), true);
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
