//! Model selection over a run's iterations (a departure from the paper: `--select-every K`). Every K iterations
//! the run's deterministic policy is scored on its training scenes the way `docs/ablations/choose.py` chooses a
//! policy to ship — the mean RG minus the mean HP over the scenes × SCN and solo × replayed and reacting people —
//! on [`TRIALS`] trials per cell (seed [`SEED`], the same trials every time, so iterations compare), and the
//! best so far is kept as `best-policy.rplw` beside `best.json`. Held-out scenes are never looked at, and the
//! training itself is untouched (the trials have their own seeds): a run's bits are the same with or without it.

use crate::eval::run_trials;
use crate::planner::PolicyPlanner;
use crate::rollout::outcome_rates;
use crate::scene::{EpisodeConfig, Mode};
use crate::sim::crowd::Pedestrians;
use crate::sim::Simulator;
use rpl_core::observation::Layout;
use rpl_core::policy::PolicyWeights;

/// Trials per scene, mode and kind of pedestrians (choose.py uses 300 once; this runs every K iterations).
pub const TRIALS: u64 = 30;
/// The evaluation seed of every selection (the trials are the same at every iteration).
pub const SEED: u64 = 0;

/// The best iteration so far, as `best.json` holds it.
#[derive(Clone, Copy, Debug, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct Best {
    pub iteration: u32,
    /// Mean RG minus mean HP, percentage points.
    pub score: f64,
    pub rg: f64,
    pub hp: f64,
    pub trials_per_cell: u64,
    pub seed: u64,
}

/// The score of `weights` on `sims` (see the module's text), with the iteration it belongs to.
pub fn score(weights: &PolicyWeights, layout: Layout, sims: &[Simulator<'_>], iteration: u32) -> Best {
    let (mut rg, mut hp, mut cells) = (0.0, 0.0, 0.0);
    for sim in sims {
        for mode in [Mode::Scn, Mode::Solo] {
            for pedestrians in [Pedestrians::Replay, Pedestrians::Reactive] {
                let config = EpisodeConfig {
                    mode,
                    pedestrians,
                    ..Default::default()
                };
                let make = || PolicyPlanner::new(Box::new(weights.clone()), layout);
                let logs = run_trials(sim, &config, SEED, TRIALS, make, &|| ());
                let rates = outcome_rates(logs.iter().map(|l| l.outcome));
                rg += rates[0];
                hp += rates[3];
                cells += 1.0;
            }
        }
    }
    let (rg, hp) = (rg / f64::max(cells, 1.0), hp / f64::max(cells, 1.0));
    Best {
        iteration,
        score: rg - hp,
        rg,
        hp,
        trials_per_cell: TRIALS,
        seed: SEED,
    }
}
