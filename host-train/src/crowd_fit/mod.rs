//! Fitting the human-like people ([`crate::sim::human`]) to the recordings, and the table that compares the
//! fitted model with three baselines (`rpl-train fit-crowd`; `docs/crowd-model.md`).
//!
//! The protocol: a model drives one recorded person at a time for 4.8 s (48 steps, the field's prediction
//! horizon) among the others replayed, from the person's recorded position and velocity (over the 0.4 s
//! before) towards their last recorded position at the median speed of their recording, and is compared
//! with what the person did. Windows start every 2.4 s along each recording (the first 0.4 s after the
//! person's first point). Everyone else present is avoided, except the person's group mates (the data set's
//! groups where it has them, and anyone who walked with them over the 0.8 s before: closer than 1.5 m at a
//! speed differing by less than 0.4 m/s on average): people do not avoid their own company, and every model
//! gets the same neighbours.
//!
//! Measured per window: the displacement error averaged over the 48 steps (ADE) and at the last (FDE); the
//! minimum distance to anyone avoided, against the recording's over the same window (a two-sample
//! Kolmogorov-Smirnov statistic between the two distributions); and the passing distance of each pair that
//! crosses (the other present throughout, the recorded closest approach within 3 m and strictly inside the
//! window), against the recording's (KS again).
//!
//! The models: constant velocity; plain ORCA as the field's simulators run people (CrowdNav's settings:
//! radius 0.3 m, time horizon 5 s, neighbours within 10 m, the preferred speed as the top speed, the
//! reciprocal half of the avoidance); the social force model of Helbing & Molnár (1995) with its published
//! parameters (V⁰ = 2.1 m²/s², σ = 0.3 m, Δt = 2 s, τ = 0.5 s, a 200° view outside which forces count half);
//! and the human-like model with its profiles, fitted here by coordinate descent on the ADE of the training
//! windows, then its profile shares by which profile best explains each window where they differ.

use crate::scene::{Scene, SceneKind};
use crate::sim::human::{
    social_force, Awareness, HumanModel, HumanParams, Profile, SOCIAL_FORCE_RANGE, SOCIAL_FORCE_STEP,
    SOCIAL_FORCE_STRENGTH,
};
use crate::track::Track;
use rayon::prelude::*;
use rpl_core::Point;

mod fit;
mod report;
pub use fit::{fit, FitLog};
pub use report::{command, markdown, table_rows, FitOptions};

/// Steps of a window (4.8 s at 0.1 s).
pub const HORIZON: usize = 48;
/// Steps between windows' starts (2.4 s).
pub const STRIDE: usize = 24;
/// Steps of recording before a window's start from which its initial velocity is taken (0.4 s).
pub const HISTORY: usize = 4;
/// A window is interacting when someone avoided came this close in the recording (m).
pub const INTERACTING_WITHIN: f32 = 2.0;
/// A pair passes when its recorded closest approach is within this (m).
pub const PASSING_WITHIN: f32 = 3.0;

/// One recorded scene made ready for the fit: its tracks and who is present at each step.
pub struct FitScene {
    pub name: String,
    tracks: Vec<Track>,
    groups: Vec<Vec<u32>>,
    first: i64,
    present: Vec<Vec<u32>>,
}

impl FitScene {
    pub fn new(scene: &Scene) -> Self {
        let (tracks, groups) = match &scene.kind {
            SceneKind::Recorded { tracks, groups, .. } => (tracks.clone(), groups.clone()),
            SceneKind::Corridor => (Vec::new(), Vec::new()),
        };
        let first = tracks.iter().map(|t| t.start).min().unwrap_or(0);
        let last = tracks.iter().map(Track::end).max().unwrap_or(0);
        let mut present = vec![Vec::new(); (last - first + 1).max(0) as usize];
        for (i, t) in tracks.iter().enumerate() {
            for k in t.start..=t.end() {
                present[(k - first) as usize].push(i as u32);
            }
        }
        FitScene {
            name: scene.name.clone(),
            tracks,
            groups,
            first,
            present,
        }
    }

    fn present_at(&self, step: i64) -> &[u32] {
        let k = step - self.first;
        if k < 0 {
            return &[];
        }
        self.present.get(k as usize).map_or(&[], |v| v.as_slice())
    }

    /// Every window of this scene, each heading for `goal`.
    pub fn windows(&self, dt: f32, goal: GoalKind) -> Vec<Window> {
        let mut out = Vec::new();
        for (i, t) in self.tracks.iter().enumerate() {
            let mut speeds: Vec<f32> = t.points.windows(2).map(|w| w[0].distance(w[1]) / dt).collect();
            if speeds.is_empty() {
                continue;
            }
            speeds.sort_by(f32::total_cmp);
            let speed = speeds[speeds.len() / 2];
            let destination = t.points[t.points.len() - 1];
            let mut t0 = t.start + HISTORY as i64;
            while t0 + HORIZON as i64 <= t.end() {
                let end = t.at(t0 + HORIZON as i64).unwrap_or(destination);
                out.push(Window {
                    subject: i,
                    t0,
                    goal: match goal {
                        GoalKind::Destination => destination,
                        GoalKind::WindowEnd => end,
                    },
                    speed: match goal {
                        GoalKind::Destination => speed,
                        // The window's own pace: its recorded path length over 4.8 s.
                        GoalKind::WindowEnd => {
                            let k0 = (t0 - t.start) as usize;
                            let len: f32 = t.points[k0..=k0 + HORIZON]
                                .windows(2)
                                .map(|w| w[0].distance(w[1]))
                                .sum();
                            len / (HORIZON as f32 * dt)
                        }
                    },
                    mates: self.mates(i, t0, dt),
                });
                t0 += STRIDE as i64;
            }
        }
        out
    }

    /// Who walks with person `i` at `t0` (see the module docs).
    fn mates(&self, i: usize, t0: i64, dt: f32) -> Vec<u32> {
        let me = &self.tracks[i];
        let known: Vec<u32> = self
            .groups
            .iter()
            .filter(|g| g.contains(&me.id))
            .flatten()
            .copied()
            .filter(|&id| id != me.id)
            .collect();
        let mut out = Vec::new();
        for &j in self.present_at(t0) {
            let other = &self.tracks[j as usize];
            if j as usize == i {
                continue;
            }
            if known.contains(&other.id) {
                out.push(j);
                continue;
            }
            let (mut d, mut dv, mut n) = (0.0f32, 0.0f32, 0);
            for k in t0 - 8..=t0 {
                let (Some(a), Some(b), Some(va), Some(vb)) =
                    (me.at(k), other.at(k), me.velocity_at(k, dt), other.velocity_at(k, dt))
                else {
                    continue;
                };
                d += a.distance(b);
                dv += va.distance(vb);
                n += 1;
            }
            if n > 0 && d / (n as f32) < 1.5 && dv / (n as f32) < 0.4 {
                out.push(j);
            }
        }
        out
    }
}

/// Where a window's person heads for.
#[derive(Clone, Copy, Debug, PartialEq, Eq, clap::ValueEnum, serde::Serialize)]
pub enum GoalKind {
    /// Where they are at the window's end, at the window's recorded pace: the models differ only in how they
    /// walk there among the others (the fit's protocol: the simulator's people follow their recording, so
    /// only the avoidance is simulated).
    WindowEnd,
    /// Their last recorded position, at the median speed of their whole recording.
    Destination,
}

/// One person's 4.8 s to predict.
#[derive(Clone, Debug)]
pub struct Window {
    pub subject: usize,
    pub t0: i64,
    pub goal: Point,
    /// The preferred speed: the median of the recording's.
    pub speed: f32,
    /// The others this person does not avoid.
    pub mates: Vec<u32>,
}

/// A model of how one person walks among others.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum Walker {
    ConstantVelocity,
    /// Plain ORCA with CrowdNav's settings.
    Orca,
    /// Helbing & Molnár's social force model.
    SocialForce,
    /// The human-like model; every person of one profile when `Some`, else drawn with the model's shares.
    Human(HumanModel, Option<Profile>),
}

impl Walker {
    pub fn name(&self) -> String {
        match self {
            Walker::ConstantVelocity => "constant velocity".into(),
            Walker::Orca => "ORCA (CrowdNav's settings)".into(),
            Walker::SocialForce => "social force (Helbing & Molnár 1995)".into(),
            Walker::Human(_, None) => "human-like, fitted (profiles drawn)".into(),
            Walker::Human(_, Some(p)) => format!("human-like, fitted, every person {p:?}").to_lowercase(),
        }
    }
}

/// What one window gave.
#[derive(Clone, Debug, Default)]
pub struct WindowResult {
    pub ade: f32,
    pub fde: f32,
    /// The model's and the recording's minimum distance to anyone avoided (None: nobody present).
    pub min_distance: Option<(f32, f32)>,
    /// Per crossing pair: the model's and the recording's passing distance.
    pub passing: Vec<(f32, f32)>,
}

impl WindowResult {
    /// Whether someone avoided came within [`INTERACTING_WITHIN`] in the recording.
    pub fn interacting(&self) -> bool {
        self.min_distance.is_some_and(|m| m.1 < INTERACTING_WITHIN)
    }
}

/// The velocity towards `goal` at `speed`, slowing only in the last step so as to stop on it (not
/// `rpl_core::orca::preferred_velocity`, which slows within a second: a window's person reaches the window's end
/// at their pace).
fn towards(here: Point, goal: Point, speed: f32, dt: f32) -> Point {
    let (dx, dy) = (goal.x - here.x, goal.y - here.y);
    let d = dx.hypot(dy);
    if d < 1e-6 {
        return Point::default();
    }
    let s = speed.min(d / dt);
    Point::new(dx / d * s, dy / d * s)
}

/// Simulates window `w` of `scene` with `walker`; `draw` is the window's key for a drawn profile.
pub fn simulate(scene: &FitScene, w: &Window, walker: &Walker, seed: u64, draw: u32, dt: f32) -> WindowResult {
    let me = &scene.tracks[w.subject];
    let (Some(start), Some(before)) = (me.at(w.t0), me.at(w.t0 - HISTORY as i64)) else {
        return WindowResult::default();
    };
    let span = HISTORY as f32 * dt;
    let mut v = Point::new((start.x - before.x) / span, (start.y - before.y) / span);
    let mut here = start;
    let profile = match walker {
        Walker::Human(m, p) => Some(p.unwrap_or_else(|| m.profile_of(seed, draw))),
        _ => None,
    };
    let params: Option<HumanParams> = match (walker, profile) {
        (Walker::Human(m, _), Some(p)) => m.params(p).copied(),
        _ => None,
    };
    let mut aware: Vec<(u32, Awareness)> = Vec::new();
    let mut neighbours = Vec::new();
    let mut predicted = [Point::default(); HORIZON];
    let avoided = |j: u32| j as usize != w.subject && !w.mates.contains(&j);
    for (k, slot) in predicted.iter_mut().enumerate() {
        let t = w.t0 + k as i64;
        let preferred = towards(here, w.goal, w.speed, dt);
        let others = scene.present_at(t).iter().copied().filter(|&j| avoided(j));
        v = match walker {
            Walker::ConstantVelocity => v,
            Walker::Orca => {
                neighbours.clear();
                for j in others {
                    let o = &scene.tracks[j as usize];
                    if let (Some(p), Some(ov)) = (o.at(t), o.velocity_at(t, dt)) {
                        neighbours.push(crate::orca::Neighbour {
                            position: p,
                            velocity: ov,
                            radius: 0.3,
                        });
                    }
                }
                let agent = crate::orca::Orca {
                    radius: 0.3,
                    time_horizon: 5.0,
                    neighbour_distance: 10.0,
                    max_neighbours: 10,
                    ..crate::orca::Orca::new(w.speed.max(0.05), dt)
                };
                agent.new_velocity(here, v, preferred, &neighbours, &[])
            }
            Walker::SocialForce => {
                const TAU: f32 = 0.5;
                let e = {
                    let n = preferred.x.hypot(preferred.y);
                    if n > 0.0 {
                        Point::new(preferred.x / n, preferred.y / n)
                    } else {
                        Point::default()
                    }
                };
                let mut a = Point::new((preferred.x - v.x) / TAU, (preferred.y - v.y) / TAU);
                for j in others {
                    let o = &scene.tracks[j as usize];
                    let (Some(p), Some(ov)) = (o.at(t), o.velocity_at(t, dt)) else {
                        continue;
                    };
                    if here.distance(p) > 10.0 {
                        continue;
                    }
                    let f = social_force(
                        here,
                        e,
                        p,
                        ov,
                        SOCIAL_FORCE_STRENGTH,
                        SOCIAL_FORCE_RANGE,
                        SOCIAL_FORCE_STEP,
                    );
                    a = Point::new(a.x + f.x, a.y + f.y);
                }
                let mut nv = Point::new(v.x + a.x * dt, v.y + a.y * dt);
                let top = 1.3 * w.speed;
                let s = nv.x.hypot(nv.y);
                if s > top && s > 0.0 {
                    nv = Point::new(nv.x * top / s, nv.y * top / s);
                }
                nv
            }
            Walker::Human(m, _) => match &params {
                // Impassive: walks as if nobody were there, with the regular relaxation.
                None => m.regular.next_velocity(here, v, preferred, &[], dt),
                Some(p) => {
                    neighbours.clear();
                    let crowded = scene
                        .present_at(t)
                        .iter()
                        .filter(|&&j| j as usize != w.subject)
                        .filter_map(|&j| scene.tracks[j as usize].at(t))
                        .filter(|q| q.distance(here) <= crate::sim::human::CROWDED_WITHIN)
                        .count();
                    let p = &p.among(crowded);
                    for j in others {
                        let o = &scene.tracks[j as usize];
                        let (Some(q), Some(ov)) = (o.at(t), o.velocity_at(t, dt)) else {
                            continue;
                        };
                        let slot = match aware.iter().position(|a| a.0 == j) {
                            Some(s) => s,
                            None => {
                                aware.push((j, Awareness::default()));
                                aware.len() - 1
                            }
                        };
                        if aware[slot].1.update(p, here, v, q, ov, dt) {
                            neighbours.push(p.neighbour(q, ov));
                        }
                    }
                    p.next_velocity(here, v, preferred, &neighbours, dt)
                }
            },
        };
        here = Point::new(here.x + v.x * dt, here.y + v.y * dt);
        *slot = here;
    }
    score(scene, w, &predicted)
}

/// Compares a prediction with the recording.
fn score(scene: &FitScene, w: &Window, predicted: &[Point; HORIZON]) -> WindowResult {
    let me = &scene.tracks[w.subject];
    let mut ade = 0.0;
    let mut fde = 0.0;
    for (k, p) in predicted.iter().enumerate() {
        let Some(r) = me.at(w.t0 + 1 + k as i64) else {
            return WindowResult::default();
        };
        let e = p.distance(r);
        ade += e;
        fde = e;
    }
    let avoided = |j: u32| j as usize != w.subject && !w.mates.contains(&j);
    let (mut min_model, mut min_rec) = (f32::INFINITY, f32::INFINITY);
    // Per other present throughout: the two distance series' minima and where the recorded one falls.
    let mut pairs: Vec<(u32, f32, f32, usize, usize)> = Vec::new();
    for (k, p) in predicted.iter().enumerate() {
        let t = w.t0 + 1 + k as i64;
        let Some(r) = me.at(t) else { continue };
        for &j in scene.present_at(t) {
            if !avoided(j) {
                continue;
            }
            let Some(q) = scene.tracks[j as usize].at(t) else {
                continue;
            };
            let (dm, dr) = (p.distance(q), r.distance(q));
            min_model = min_model.min(dm);
            min_rec = min_rec.min(dr);
            match pairs.iter_mut().find(|e| e.0 == j) {
                Some(e) => {
                    e.1 = e.1.min(dm);
                    if dr < e.2 {
                        e.2 = dr;
                        e.3 = k;
                    }
                    e.4 += 1;
                }
                None => pairs.push((j, dm, dr, k, 1)),
            }
        }
    }
    let passing = pairs
        .iter()
        .filter(|e| e.4 == HORIZON && e.2 < PASSING_WITHIN && e.3 > 0 && e.3 < HORIZON - 1)
        .map(|e| (e.1, e.2))
        .collect();
    WindowResult {
        ade: ade / HORIZON as f32,
        fde,
        min_distance: min_model.is_finite().then_some((min_model, min_rec)),
        passing,
    }
}

/// The two-sample Kolmogorov-Smirnov statistic: the largest gap between the empirical distribution functions.
pub fn ks(a: &[f32], b: &[f32]) -> f32 {
    if a.is_empty() || b.is_empty() {
        return f32::NAN;
    }
    let mut a = a.to_vec();
    let mut b = b.to_vec();
    a.sort_by(f32::total_cmp);
    b.sort_by(f32::total_cmp);
    let (mut i, mut j, mut gap) = (0usize, 0usize, 0.0f32);
    while i < a.len() && j < b.len() {
        let x = a[i].min(b[j]);
        while i < a.len() && a[i] <= x {
            i += 1;
        }
        while j < b.len() && b[j] <= x {
            j += 1;
        }
        gap = gap.max((i as f32 / a.len() as f32 - j as f32 / b.len() as f32).abs());
    }
    gap
}

/// A model's figures over a set of windows.
#[derive(Clone, Debug, serde::Serialize)]
pub struct FitRow {
    pub model: String,
    pub windows: usize,
    pub ade_m: f64,
    pub fde_m: f64,
    /// ADE over the windows where someone avoided came within 2 m in the recording.
    pub ade_interacting_m: f64,
    pub interacting_windows: usize,
    pub ks_min_distance: f32,
    pub ks_passing_distance: f32,
    pub passing_pairs: usize,
    /// Share of windows whose minimum distance is under 0.4 m (the recording's beside it in the table).
    pub under_0_4_m: f64,
    pub median_min_distance_m: f32,
    /// The minimum distances' 10th, 25th, 50th, 75th and 90th percentiles (m).
    pub min_distance_quantiles_m: [f32; 5],
}

/// Every window of `scenes`, with its scene's index.
pub fn all_windows(scenes: &[FitScene], dt: f32, goal: GoalKind) -> Vec<(usize, Window)> {
    scenes
        .iter()
        .enumerate()
        .flat_map(|(s, sc)| sc.windows(dt, goal).into_iter().map(move |w| (s, w)))
        .collect()
}

/// Each window's result with `walker` (in parallel; the same for any thread count).
pub fn run(scenes: &[FitScene], windows: &[(usize, Window)], walker: &Walker, seed: u64, dt: f32) -> Vec<WindowResult> {
    windows
        .par_iter()
        .enumerate()
        .map(|(k, (s, w))| simulate(&scenes[*s], w, walker, seed, k as u32, dt))
        .collect()
}

fn median(v: &mut [f32]) -> f32 {
    if v.is_empty() {
        return f32::NAN;
    }
    v.sort_by(f32::total_cmp);
    v[v.len() / 2]
}

/// The 10th, 25th, 50th, 75th and 90th percentiles of sorted `v`.
fn quantiles(v: &[f32]) -> [f32; 5] {
    if v.is_empty() {
        return [f32::NAN; 5];
    }
    [0.1, 0.25, 0.5, 0.75, 0.9].map(|q| v[((v.len() - 1) as f32 * q).round() as usize])
}

/// The row of `results`.
pub fn row(model: String, results: &[WindowResult]) -> FitRow {
    let n = results.len().max(1) as f64;
    let interacting: Vec<&WindowResult> = results.iter().filter(|r| r.interacting()).collect();
    let (model_min, rec_min): (Vec<f32>, Vec<f32>) = results.iter().filter_map(|r| r.min_distance).unzip();
    let (model_pass, rec_pass): (Vec<f32>, Vec<f32>) = results.iter().flat_map(|r| r.passing.iter().copied()).unzip();
    let mut m = model_min.clone();
    FitRow {
        model,
        windows: results.len(),
        ade_m: results.iter().map(|r| r.ade as f64).sum::<f64>() / n,
        fde_m: results.iter().map(|r| r.fde as f64).sum::<f64>() / n,
        ade_interacting_m: interacting.iter().map(|r| r.ade as f64).sum::<f64>() / interacting.len().max(1) as f64,
        interacting_windows: interacting.len(),
        ks_min_distance: ks(&model_min, &rec_min),
        ks_passing_distance: ks(&model_pass, &rec_pass),
        passing_pairs: model_pass.len(),
        under_0_4_m: model_min.iter().filter(|&&d| d < 0.4).count() as f64 / model_min.len().max(1) as f64,
        median_min_distance_m: median(&mut m),
        min_distance_quantiles_m: quantiles(&m),
    }
}

/// The recording's own row (its minimum distances against themselves: KS 0).
pub fn recording_row(results: &[WindowResult]) -> FitRow {
    let mut rec: Vec<f32> = results.iter().filter_map(|r| r.min_distance.map(|m| m.1)).collect();
    let passing = results.iter().map(|r| r.passing.len()).sum();
    FitRow {
        model: "the recordings".into(),
        windows: results.len(),
        ade_m: 0.0,
        fde_m: 0.0,
        ade_interacting_m: 0.0,
        interacting_windows: results.iter().filter(|r| r.interacting()).count(),
        ks_min_distance: 0.0,
        ks_passing_distance: 0.0,
        passing_pairs: passing,
        under_0_4_m: rec.iter().filter(|&&d| d < 0.4).count() as f64 / rec.len().max(1) as f64,
        median_min_distance_m: median(&mut rec),
        min_distance_quantiles_m: quantiles(&rec),
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::sim::human::Avoidance;

    #[test]
    fn holding_out_a_scene_that_is_not_a_training_scene_is_a_clear_error() {
        let options = FitOptions {
            rounds: 1,
            seed: 0,
            evaluate: None,
            goal: GoalKind::WindowEnd,
            ks_weight: 1.0,
            avoid: Avoidance::Orca,
            start: None,
            hold_out: Some("eth".into()),
            speed_berth: false,
            robot_impassive: None,
        };
        let e = command(
            std::path::Path::new("/nonexistent"),
            std::path::Path::new("/nonexistent"),
            &options,
        )
        .unwrap_err();
        assert!(e.contains("--hold-out eth: not a training scene"), "{e}");
    }

    #[test]
    fn ks_is_the_largest_gap_between_distribution_functions() {
        assert_eq!(ks(&[1.0, 2.0, 3.0], &[1.0, 2.0, 3.0]), 0.0);
        assert_eq!(ks(&[1.0, 2.0], &[3.0, 4.0]), 1.0);
        // F_a jumps to 1/2 at 1, F_b stays 0 until 1.5: gap 1/2; at 2 both reach 1 and 1/2.
        assert!((ks(&[1.0, 2.0], &[1.5, 2.5]) - 0.5).abs() < 1e-6);
    }

    /// Two people on a crossing course: the subject walks +x along y = 0, the other -x along y = 0.2
    /// (recorded as if nobody gave way), so a model that does not avoid passes 0.2 m from them.
    fn head_on() -> FitScene {
        let me = Track {
            id: 1,
            start: 0,
            points: (0..80).map(|k| Point::new(-4.0 + 0.12 * k as f32, 0.0)).collect(),
        };
        let other = Track {
            id: 2,
            start: 0,
            points: (0..80).map(|k| Point::new(4.0 - 0.12 * k as f32, 0.2)).collect(),
        };
        let tracks = vec![me, other];
        let mut present = vec![Vec::new(); 80];
        for p in present.iter_mut() {
            p.extend([0u32, 1]);
        }
        FitScene {
            name: "head-on".into(),
            tracks,
            groups: Vec::new(),
            first: 0,
            present,
        }
    }

    #[test]
    fn constant_velocity_reproduces_a_straight_walk_and_avoiding_models_keep_away() {
        let scene = head_on();
        let windows = scene.windows(0.1, GoalKind::Destination);
        let w = windows
            .iter()
            .find(|w| w.subject == 0 && w.t0 == 4 + STRIDE as i64)
            .unwrap()
            .clone();
        let cv = simulate(&scene, &w, &Walker::ConstantVelocity, 0, 0, 0.1);
        assert!(cv.ade < 1e-4, "{}", cv.ade);
        let (m, r) = cv.min_distance.unwrap();
        assert!((m - r).abs() < 1e-3 && r < 0.25, "{m} {r}");
        for walker in [
            Walker::Orca,
            Walker::SocialForce,
            Walker::Human(HumanModel::START, Some(Profile::Regular)),
        ] {
            let res = simulate(&scene, &w, &walker, 0, 0, 0.1);
            let (m, _) = res.min_distance.unwrap();
            assert!(m > 0.3, "{}: {m}", walker.name());
        }
        // Human-like people avoiding by the social force, noticing everyone within 10 m at once, walk as the
        // social-force baseline does.
        let mut sf = HumanModel::START.avoiding(Avoidance::SocialForce);
        sf.regular = HumanParams {
            fov_deg: 360.0,
            range: 10.0,
            delay_s: 0.0,
            relax_s: 0.5,
            horizon: SOCIAL_FORCE_STEP,
            ..sf.regular
        };
        let baseline = simulate(&scene, &w, &Walker::SocialForce, 0, 0, 0.1);
        let human = simulate(&scene, &w, &Walker::Human(sf, Some(Profile::Regular)), 0, 0, 0.1);
        let (b, h) = (baseline.min_distance.unwrap().0, human.min_distance.unwrap().0);
        assert!(b > 0.3 && (b - h).abs() < 1e-3, "{b} {h}");
        // Impassive people walk through as if nobody were there.
        let imp = simulate(
            &scene,
            &w,
            &Walker::Human(HumanModel::START, Some(Profile::Impassive)),
            0,
            0,
            0.1,
        );
        assert!(imp.min_distance.unwrap().0 < 0.25);
        // The pair crosses inside the window: one passing distance.
        assert_eq!(cv.passing.len(), 1);
    }

    #[test]
    fn walking_mates_are_not_avoided() {
        let me = Track {
            id: 1,
            start: 0,
            points: (0..80).map(|k| Point::new(0.12 * k as f32, 0.0)).collect(),
        };
        let mate = Track {
            id: 2,
            start: 0,
            points: (0..80).map(|k| Point::new(0.12 * k as f32, 0.6)).collect(),
        };
        let mut scene = head_on();
        scene.tracks = vec![me, mate];
        let w = &scene.windows(0.1, GoalKind::Destination)[1];
        assert_eq!(w.mates, vec![1]);
        assert!(simulate(&scene, w, &Walker::Orca, 0, 0, 0.1).min_distance.is_none());
    }
}
