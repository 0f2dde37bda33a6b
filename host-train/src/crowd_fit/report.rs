//! `rpl-train fit-crowd`: the scenes loaded, the fit run, and its table, `model.json` and `fit.json` written.

use super::*;
use crate::sim::human::{Avoidance, HumanModel, Profile};

/// The rows of every model over `windows`.
pub fn table_rows(
    scenes: &[FitScene],
    windows: &[(usize, Window)],
    model: &HumanModel,
    seed: u64,
    dt: f32,
) -> Vec<FitRow> {
    let walkers = [
        Walker::ConstantVelocity,
        Walker::Orca,
        Walker::SocialForce,
        Walker::Human(*model, Some(Profile::Regular)),
        Walker::Human(*model, None),
    ];
    let mut rows = Vec::new();
    for (k, w) in walkers.iter().enumerate() {
        let r = run(scenes, windows, w, seed, dt);
        if k == 0 {
            rows.push(recording_row(&r));
        }
        rows.push(row(w.name(), &r));
    }
    rows
}

/// The rows as a Markdown table.
pub fn markdown(rows: &[FitRow]) -> String {
    let mut out = String::from(
        "| model | ADE (m) | FDE (m) | ADE, someone within 2 m (m) | KS, min distance | KS, passing distance | min distance < 0.4 m | median min distance (m) |\n|---|---|---|---|---|---|---|---|\n",
    );
    for r in rows {
        out += &format!(
            "| {} | {:.3} | {:.3} | {:.3} | {:.3} | {:.3} | {:.1}% | {:.2} |\n",
            r.model,
            r.ade_m,
            r.fde_m,
            r.ade_interacting_m,
            r.ks_min_distance,
            r.ks_passing_distance,
            100.0 * r.under_0_4_m,
            r.median_min_distance_m
        );
    }
    if let Some(r) = rows.first() {
        out += &format!(
            "\n{} windows of 4.8 s, {} with someone within 2 m in the recording, {} crossing pairs.\n",
            r.windows, r.interacting_windows, r.passing_pairs
        );
    }
    out
}

/// `rpl-train fit-crowd`: fits on the training scenes (or takes `evaluate`), then writes the tables on the
/// training scenes and on ETH held out, `model.json` and `fit.json` into `out`.
/// What `rpl-train fit-crowd` is asked to do.
#[derive(Clone, Debug)]
pub struct FitOptions {
    /// Rounds of coordinate descent.
    pub rounds: usize,
    /// The seed of the profiles drawn per window.
    pub seed: u64,
    /// Only evaluate this model (no fit).
    pub evaluate: Option<HumanModel>,
    pub goal: GoalKind,
    /// The objective's weight of the KS term (1: the shipped fit's).
    pub ks_weight: f64,
    /// The avoidance rule fitted (its other parameters start from [`HumanModel::START`]'s).
    pub avoid: Avoidance,
    /// Where the fit starts (None: [`HumanModel::START`] avoiding by `avoid`).
    pub start: Option<HumanModel>,
    /// A training scene left out of the fit and reported on its own: the fit's choices validated without
    /// looking at ETH.
    pub hold_out: Option<String>,
    /// Also fit how the clearance grows with walking speed ([`HumanParams::clearance_per_speed`], the
    /// time-to-collision rule only); otherwise it stays the start's.
    ///
    /// [`HumanParams::clearance_per_speed`]: crate::sim::human::HumanParams::clearance_per_speed
    pub speed_berth: bool,
    /// Written into the fitted model as [`HumanModel::robot_impassive`] (a choice, not fitted; None: the
    /// start's).
    pub robot_impassive: Option<f32>,
}

pub fn command(data: &std::path::Path, out: &std::path::Path, options: &FitOptions) -> Result<(), String> {
    use crate::scene::registry;
    let FitOptions {
        rounds,
        seed,
        evaluate,
        goal,
        ks_weight,
        avoid,
        start,
        ref hold_out,
        speed_berth,
        robot_impassive,
    } = *options;
    let params = rpl_core::Params::PAPER;
    let dt = params.dt;
    let load = |names: &[String]| -> Result<Vec<FitScene>, String> {
        Ok(registry::load_scenes(names, &params, Some(data))?
            .iter()
            .map(FitScene::new)
            .collect())
    };
    let mut train_names = registry::training_scene_names();
    if let Some(name) = hold_out {
        let before = train_names.len();
        train_names.retain(|n| n != name);
        if train_names.len() == before {
            return Err(format!(
                "--hold-out {name}: not a training scene (one of {})",
                registry::training_scenes()
                    .map(|s| s.name)
                    .collect::<Vec<_>>()
                    .join(", ")
            ));
        }
    }
    let train = load(&train_names)?;
    let eth = load(&["eth".to_owned()])?;
    let held = match hold_out {
        Some(name) => Some(load(std::slice::from_ref(name))?),
        None => None,
    };
    let train_windows = all_windows(&train, dt, goal);
    let eth_windows = all_windows(&eth, dt, goal);
    std::fs::create_dir_all(out).map_err(|e| format!("cannot create {}: {e}", out.display()))?;
    let bar = indicatif::ProgressBar::new_spinner();
    let (model, log) = match evaluate {
        Some(m) => (m, None),
        None => {
            let (m, l) = fit(
                &train,
                &train_windows,
                start.unwrap_or(HumanModel::START.avoiding(avoid)),
                seed,
                dt,
                rounds,
                ks_weight,
                speed_berth,
                &|msg: &str| {
                    bar.set_message(msg.to_owned());
                    bar.tick();
                },
            );
            let m = HumanModel {
                robot_impassive: robot_impassive.unwrap_or(m.robot_impassive),
                ..m
            };
            (m, Some(l))
        }
    };
    bar.finish_and_clear();
    let train_rows = table_rows(&train, &train_windows, &model, seed, dt);
    // Per training scene (each scene's windows alone).
    let per_scene: Vec<(String, Vec<FitRow>)> = (0..train.len())
        .map(|s| {
            let mine: Vec<(usize, Window)> = train_windows.iter().filter(|w| w.0 == s).cloned().collect();
            (train[s].name.clone(), table_rows(&train, &mine, &model, seed, dt))
        })
        .collect();
    let eth_rows = table_rows(&eth, &eth_windows, &model, seed, dt);
    let held_rows = held.as_ref().map(|h| {
        let windows = all_windows(h, dt, goal);
        table_rows(h, &windows, &model, seed, dt)
    });
    let model_json = serde_json::to_string_pretty(&model).map_err(|e| e.to_string())?;
    let mut table = format!(
        "Training scenes ({}):\n\n{}\nETH, held out:\n\n{}",
        train_names.join(", "),
        markdown(&train_rows),
        markdown(&eth_rows)
    );
    if let (Some(name), Some(rows)) = (hold_out, &held_rows) {
        table += &format!("\nHeld out from the fit, {name}:\n\n{}", markdown(rows));
    }
    for (name, rows) in &per_scene {
        table += &format!("\nTraining scene {name}:\n\n{}", markdown(rows));
    }
    let fit_json = serde_json::json!({
        "model": model,
        "log": log,
        "seed": seed,
        "goal": goal,
        "training": train_rows,
        "per_training_scene": per_scene,
        "eth": eth_rows,
    });
    let mut fit_json = fit_json;
    if ks_weight != 1.0 {
        fit_json["ks_weight"] = serde_json::json!(ks_weight);
    }
    if let (Some(name), Some(rows)) = (hold_out, held_rows) {
        fit_json["held_out"] = serde_json::json!({ "scene": name, "rows": rows });
    }
    let write = |name: &str, text: &str| {
        let path = out.join(name);
        std::fs::write(&path, text).map_err(|e| format!("cannot write {}: {e}", path.display()))
    };
    write("model.json", &model_json)?;
    write(
        "fit.json",
        &serde_json::to_string_pretty(&fit_json).map_err(|e| e.to_string())?,
    )?;
    write("table.md", &table)?;
    println!("{model_json}\n\n{table}");
    Ok(())
}
