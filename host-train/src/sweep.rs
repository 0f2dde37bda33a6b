//! The sweep that chooses the ORCA baseline's defaults, on the training scenes only (ETH is held out for
//! evaluation and never tunes anything): every setting of a small grid over radii, margin, horizons and
//! neighbour distance, in both companion modes, ranked by the mean goal rate over scenes and modes (ties: the
//! lower mean pedestrian-hit rate). `rpl-train sweep-orca` runs it; its table is `docs/orca-sweep.md`.

use crate::eval::{report, run_trials};
use crate::planner::{OrcaConfig, OrcaPlanner, OrcaSensing};
use crate::scene::{EpisodeConfig, Mode};
use crate::sim::Simulator;

/// One setting's figures.
#[derive(Clone, Debug, serde::Serialize)]
pub struct SweepRow {
    pub config: OrcaConfig,
    /// Per scene and mode (scenes in order, SCN then solo): (RG, HP) in percent.
    pub cells: Vec<(f64, f64)>,
    pub mean_rg: f64,
    pub mean_hp: f64,
}

/// The grid: robot radius, person radius, margin, time horizon, obstacle horizon, neighbour distance.
pub fn grid(sensing: OrcaSensing) -> Vec<OrcaConfig> {
    let mut out = Vec::new();
    for radius in [0.2, 0.3, 0.4] {
        for person_radius in [0.25, 0.3, 0.4] {
            for margin in [0.0, 0.1] {
                for time_horizon in [1.0, 2.0, 3.0, 5.0] {
                    for time_horizon_obstacles in [0.5, 1.0] {
                        for neighbour_distance in [4.0, 10.0] {
                            out.push(OrcaConfig {
                                sensing,
                                radius,
                                person_radius,
                                margin,
                                time_horizon,
                                time_horizon_obstacles,
                                neighbour_distance,
                                beside: None,
                            });
                        }
                    }
                }
            }
        }
    }
    out
}

/// Runs every setting on every simulator in both modes; rows best first.
pub fn run(
    sims: &[Simulator<'_>],
    configs: &[OrcaConfig],
    trials: u64,
    seed: u64,
    progress: &(dyn Fn() + Sync),
) -> Vec<SweepRow> {
    let mut rows: Vec<SweepRow> = configs
        .iter()
        .map(|&config| {
            let mut cells = Vec::new();
            for sim in sims {
                for mode in [Mode::Scn, Mode::Solo] {
                    let episodes = EpisodeConfig {
                        mode,
                        ..Default::default()
                    };
                    let params = sim.params;
                    let logs = run_trials(
                        sim,
                        &episodes,
                        seed,
                        trials,
                        || OrcaPlanner::new(&params, config),
                        &|| (),
                    );
                    let r = report(&logs, &Default::default(), params.dt);
                    cells.push((r.rg, r.hp));
                }
            }
            progress();
            let n = cells.len().max(1) as f64;
            SweepRow {
                config,
                mean_rg: cells.iter().map(|c| c.0).sum::<f64>() / n,
                mean_hp: cells.iter().map(|c| c.1).sum::<f64>() / n,
                cells,
            }
        })
        .collect();
    // A stable sort on exact figures: the order of the grid breaks the remaining ties.
    rows.sort_by(|a, b| b.mean_rg.total_cmp(&a.mean_rg).then(a.mean_hp.total_cmp(&b.mean_hp)));
    rows
}

/// The first `top` rows as a markdown table, with the rows of `also` (for example the previous defaults)
/// wherever they rank.
pub fn markdown(rows: &[SweepRow], scenes: &[String], top: usize, also: &[OrcaConfig]) -> String {
    let mut s = String::from("| rank | radius | person radius | margin | horizon | obstacle horizon | neighbours within | mean RG | mean HP |");
    for sc in scenes {
        s += &format!(" {sc} SCN RG/HP | {sc} solo RG/HP |");
    }
    s += "\n|";
    s += &"---|".repeat(9 + 2 * scenes.len());
    s += "\n";
    for (rank, r) in rows.iter().enumerate() {
        if rank >= top && !also.contains(&r.config) {
            continue;
        }
        let c = r.config;
        s += &format!(
            "| {} | {} | {} | {} | {} | {} | {} | {:.1} | {:.1} |",
            rank + 1,
            c.radius,
            c.person_radius,
            c.margin,
            c.time_horizon,
            c.time_horizon_obstacles,
            c.neighbour_distance,
            r.mean_rg,
            r.mean_hp
        );
        for (rg, hp) in &r.cells {
            s += &format!(" {rg:.1} / {hp:.1} |");
        }
        s += "\n";
    }
    s
}
