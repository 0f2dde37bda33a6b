//! The fit: coordinate descent over the regular profile's parameters on a grid each, then the profiles' shares,
//! on the objective of the training scenes (mean ADE plus the weighted KS of the minimum distances).

use super::*;
use crate::sim::human::{Avoidance, HumanModel, HumanParams};

/// The fit's objective for `walker` over `windows`: per scene, the mean ADE (m) plus the KS statistic of the
/// minimum distances against the recording's (the two criteria in their own units: a KS gap of 0.1
/// weighs as 10 cm of ADE), averaged over the scenes so that each counts alike (students003's dense crowd has
/// the most windows). ADE alone is best served by people who hardly avoid anyone (measured: range 1 m, delay
/// 1.2 s, clearance 0.2 m, and 19.9% of minimum distances under 0.4 m against the recording's 13.3%). Returns
/// the objective and the pooled ADE and KS. `ks_weight` weighs the KS term (1: the shipped fit's).
fn objective(
    scenes: &[FitScene],
    windows: &[(usize, Window)],
    walker: &Walker,
    seed: u64,
    dt: f32,
    ks_weight: f64,
) -> (f64, f64, f32) {
    let r = run(scenes, windows, walker, seed, dt);
    let pooled = row(String::new(), &r);
    let mut j = 0.0;
    for s in 0..scenes.len() {
        let mine: Vec<WindowResult> = r
            .iter()
            .zip(windows)
            .filter(|(_, w)| w.0 == s)
            .map(|(x, _)| x.clone())
            .collect();
        let row = row(String::new(), &mine);
        j += row.ade_m + ks_weight * row.ks_min_distance as f64;
    }
    (j / scenes.len().max(1) as f64, pooled.ade_m, pooled.ks_min_distance)
}

/// One parameter of the regular profile, the values the fit tries, how to set it, and the avoidance rules it
/// belongs to (empty: it shapes every rule).
type Knob = (
    &'static str,
    &'static [f32],
    fn(&mut HumanParams, f32),
    &'static [Avoidance],
);

const ORCA: &[Avoidance] = &[Avoidance::Orca];
const SOCIAL_FORCE: &[Avoidance] = &[Avoidance::SocialForce];
const TTC: &[Avoidance] = &[Avoidance::TimeToCollision];
/// The rules that keep a clearance between centres.
const CLEARANCE: &[Avoidance] = &[Avoidance::Orca, Avoidance::TimeToCollision];

const KNOBS: &[Knob] = &[
    (
        "relax_s",
        &[0.2, 0.3, 0.5, 0.8, 1.2, 2.0, 3.0],
        |p, x| p.relax_s = x,
        &[],
    ),
    (
        "fov_deg",
        &[90.0, 120.0, 160.0, 200.0, 240.0, 360.0],
        |p, x| p.fov_deg = x,
        &[],
    ),
    ("range", &[0.5, 1.0, 1.5, 2.0, 3.0, 4.0, 6.0], |p, x| p.range = x, &[]),
    ("lookahead_s", &[0.0, 0.5, 1.0, 2.0, 3.0], |p, x| p.lookahead_s = x, &[]),
    ("delay_s", &[0.0, 0.2, 0.4, 0.8, 1.2], |p, x| p.delay_s = x, &[]),
    (
        "clearance",
        &[0.2, 0.3, 0.4, 0.5, 0.6, 0.8],
        |p, x| p.clearance = x,
        CLEARANCE,
    ),
    (
        "free_clearance",
        &[0.0, 0.6, 0.8, 1.0, 1.3],
        |p, x| p.free_clearance = x,
        CLEARANCE,
    ),
    (
        SPEED_BERTH,
        &[0.0, 0.1, 0.2, 0.3],
        |p, x| p.clearance_per_speed = x,
        TTC,
    ),
    ("horizon", &[1.0, 2.0, 3.0, 5.0], |p, x| p.horizon = x, &[]),
    ("force", &[0.5, 1.0, 2.1, 3.0, 5.0], |p, x| p.force = x, SOCIAL_FORCE),
    ("force", &[0.5, 1.0, 1.5, 3.0, 5.0], |p, x| p.force = x, TTC),
    (
        "force_range",
        &[0.15, 0.2, 0.3, 0.5, 0.8],
        |p, x| p.force_range = x,
        SOCIAL_FORCE,
    ),
    (
        "responsibility",
        &[0.25, 0.5, 0.75, 1.0],
        |p, x| p.responsibility = x,
        ORCA,
    ),
];

/// The knob of the clearance's growth with walking speed: fitted only when asked (`--speed-berth`), so that
/// the fits made before it was added are made again by their own commands.
const SPEED_BERTH: &str = "clearance_per_speed";

/// The scared profile's clearance and range relative to the regular one's.
const SCARED: &[(f32, f32)] = &[(1.5, 1.5), (2.0, 1.5), (2.5, 2.0)];
/// The impassive and scared shares tried.
const SHARES: &[f32] = &[0.0, 0.1, 0.2, 0.3];

/// How the fit went, for its record.
#[derive(Clone, Debug, serde::Serialize)]
pub struct FitLog {
    /// Per trial: what was tried, the objective, the mean ADE and the KS of minimum distances.
    pub trials: Vec<(String, f64, f64, f32)>,
}

/// Fits the model on `windows` (the training scenes'), starting from `start`: per round, coordinate descent
/// over the regular profile's parameters (with `speed_berth`, the clearance's growth with speed too), then a
/// grid over the impassive and scared shares and the scared profile's factors, each trial scored by the
/// objective (per scene, ADE plus the KS of minimum distances) with the profiles drawn.
#[allow(clippy::too_many_arguments)]
pub fn fit(
    scenes: &[FitScene],
    windows: &[(usize, Window)],
    start: HumanModel,
    seed: u64,
    dt: f32,
    rounds: usize,
    ks_weight: f64,
    speed_berth: bool,
    progress: &dyn Fn(&str),
) -> (HumanModel, FitLog) {
    let mut model = HumanModel {
        shares: [1.0, 0.0, 0.0],
        ..start
    };
    // Rounded to the centimetre, so that the model's file and its constant are the same numbers.
    let cm = |x: f32| (x * 100.0).round() / 100.0;
    let scared_of = |m: &HumanModel, (c, r): (f32, f32)| HumanParams {
        clearance: cm(m.regular.clearance * c),
        free_clearance: cm(m.regular.free_clearance * c),
        force_range: cm(m.regular.force_range * c),
        range: cm(m.regular.range * r),
        ..m.regular
    };
    let mut trials = Vec::new();
    let mut factors = SCARED[0];
    let mut best = objective(scenes, windows, &Walker::Human(model, None), seed, dt, ks_weight).0;
    let mut consider = |m: HumanModel, what: String, model: &mut HumanModel, best: &mut f64| {
        let (j, ade, k) = objective(scenes, windows, &Walker::Human(m, None), seed, dt, ks_weight);
        progress(&format!("{what}: {j:.4} (ADE {ade:.4} m, KS {k:.3}; best {best:.4})"));
        trials.push((what, j, ade, k));
        if j < *best {
            *best = j;
            *model = m;
            true
        } else {
            false
        }
    };
    for _ in 0..rounds {
        let avoid = model.regular.avoid;
        let knobs = KNOBS
            .iter()
            .filter(|k| k.3.is_empty() || k.3.contains(&avoid))
            .filter(|k| speed_berth || k.0 != SPEED_BERTH);
        for (name, values, set, _) in knobs {
            for &x in values.iter() {
                let mut m = model;
                set(&mut m.regular, x);
                if m.regular == model.regular {
                    continue;
                }
                m.scared = scared_of(&m, factors);
                consider(m, format!("{name} = {x}"), &mut model, &mut best);
            }
        }
        for &f in SCARED {
            for &imp in SHARES {
                for &sc in SHARES {
                    let mut m = model;
                    m.scared = scared_of(&m, f);
                    m.shares = [1.0 - imp - sc, imp, sc];
                    if m == model {
                        continue;
                    }
                    if consider(
                        m,
                        format!("shares {:?}, scared x{:?}", m.shares, f),
                        &mut model,
                        &mut best,
                    ) {
                        factors = f;
                    }
                }
            }
        }
    }
    (model, FitLog { trials })
}
