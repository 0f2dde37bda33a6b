//! Where on held-out ETH a crowd model's minimum distances part from the recording's, and whether its KS
//! statistic differs from the published social force's by more than the windows' own spread
//! (`docs/crowd-model.md`): the distribution functions at 0.1 m steps, the KS gap's place, and a bootstrap
//! over windows (resampled alike for both models, seeded) of the difference of the two KS statistics.
//!
//! `cargo run --release -p rpl-train --example crowd_ks -- DATA MODEL.json [SEED]`

use rand::{RngExt, SeedableRng};
use rand_chacha::ChaCha8Rng;
use rpl_core::Params;
use rpl_train::crowd_fit::{all_windows, ks, run, FitScene, GoalKind, Walker};
use rpl_train::scene::registry;
use rpl_train::sim::human::HumanModel;
use std::process::ExitCode;

/// The share of `v` at or below `x`.
fn cdf(v: &[f32], x: f32) -> f64 {
    v.iter().filter(|&&d| d <= x).count() as f64 / v.len().max(1) as f64
}

fn go(args: &[String]) -> Result<(), String> {
    let [data, model, rest @ ..] = args else {
        return Err("usage: crowd_ks DATA MODEL.json [SEED]".into());
    };
    let seed: u64 = match rest.first() {
        Some(s) => s.parse().map_err(|e| format!("{s}: {e}"))?,
        None => 0,
    };
    let model = HumanModel::read(std::path::Path::new(model))?;
    let params = Params::PAPER;
    let def = registry::find("eth").ok_or("eth is not registered")?;
    let (scene, _) = def
        .load(std::path::Path::new(data), &params)
        .map_err(|e| format!("eth: {e}"))?;
    let scenes = vec![FitScene::new(&scene)];
    let windows = all_windows(&scenes, params.dt, GoalKind::WindowEnd);
    let sf = run(&scenes, &windows, &Walker::SocialForce, seed, params.dt);
    let fitted = run(&scenes, &windows, &Walker::Human(model, None), seed, params.dt);
    // Windows where someone was present: (recording, social force, model).
    let mins: Vec<(f32, f32, f32)> = sf
        .iter()
        .zip(&fitted)
        .filter_map(|(a, b)| Some((a.min_distance?.1, a.min_distance?.0, b.min_distance?.0)))
        .collect();
    let rec: Vec<f32> = mins.iter().map(|m| m.0).collect();
    let sfm: Vec<f32> = mins.iter().map(|m| m.1).collect();
    let fm: Vec<f32> = mins.iter().map(|m| m.2).collect();
    println!("{} windows with someone present", mins.len());
    println!("distance (m) | recording | social force | model | model - recording");
    for k in 2..=25 {
        let x = k as f32 * 0.1;
        let (r, s, m) = (cdf(&rec, x), cdf(&sfm, x), cdf(&fm, x));
        println!("{x:.1} | {r:.3} | {s:.3} | {m:.3} | {:+.3}", m - r);
    }
    let (k_sf, k_m) = (ks(&sfm, &rec), ks(&fm, &rec));
    println!("KS: social force {k_sf:.3}, model {k_m:.3}");
    let mut rng = ChaCha8Rng::seed_from_u64(1);
    let mut diffs: Vec<f32> = (0..2000)
        .map(|_| {
            let pick: Vec<usize> = (0..mins.len()).map(|_| rng.random_range(0..mins.len())).collect();
            let r: Vec<f32> = pick.iter().map(|&i| rec[i]).collect();
            let s: Vec<f32> = pick.iter().map(|&i| sfm[i]).collect();
            let m: Vec<f32> = pick.iter().map(|&i| fm[i]).collect();
            ks(&m, &r) - ks(&s, &r)
        })
        .collect();
    diffs.sort_by(f32::total_cmp);
    let q = |p: f64| diffs[((diffs.len() - 1) as f64 * p).round() as usize];
    let below = diffs.iter().filter(|&&d| d < 0.0).count() as f64 / diffs.len() as f64;
    println!(
        "model KS - social force KS over 2000 bootstrap resamples of the windows: median {:+.3}, 95% interval {:+.3} to {:+.3}; below 0 in {:.1}%",
        q(0.5),
        q(0.025),
        q(0.975),
        100.0 * below
    );
    Ok(())
}

fn main() -> ExitCode {
    let args: Vec<String> = std::env::args().skip(1).collect();
    match go(&args) {
        Ok(()) => ExitCode::SUCCESS,
        Err(e) => {
            eprintln!("crowd_ks: {e}");
            ExitCode::FAILURE
        }
    }
}
