//! Algorithm 2's value step: the regression of Eq. 33 under the trust region of Eq. 34, by the policy step's
//! machinery (conjugate gradient on a Gaussian's Fisher with the old fit's error as variance).

use super::{trust_region_step, TrpoConfig};
use crate::cluster::{sum_shards_f32, Ranks};
use crate::nn::value;
use rayon::prelude::*;
use rpl_core::observation::OBS_DIM;
use std::sync::Mutex;

#[derive(Clone, Copy, Debug, Default)]
pub struct ValueStep {
    /// Mean squared error (in return units²) before and after.
    pub loss_before: f64,
    pub loss_after: f64,
    /// Whether the (last) step moved ζ.
    pub accepted: bool,
}

/// One shard's regression rows for the value step: normalised states (rows × OBS_DIM), their targets, and the
/// batch row index of the first (the Fisher takes every `fisher_every`-th row of the whole batch).
pub struct ValueRows {
    pub first_row: usize,
    pub x: Vec<f32>,
    pub returns: Vec<f32>,
}

/// A shard's rows with the forward pass at ζ⁻.
struct ValueShard<'a> {
    rows: &'a ValueRows,
    y: Vec<f32>,
    v_old: Vec<f32>,
    /// The forward pass at ζ⁻ (for the gradient), then at each trial of the line search.
    cache: Mutex<value::Cache>,
    /// The Fisher's share of the rows (every fisher_every-th of the batch), and its forward pass at ζ⁻.
    sub_x: Vec<f32>,
    sub_cache: value::Cache,
}

impl ValueShard<'_> {
    fn cache(&self) -> std::sync::MutexGuard<'_, value::Cache> {
        self.cache.lock().unwrap_or_else(|poisoned| poisoned.into_inner())
    }

    /// Makes ζ this shard's ζ⁻: its forward passes and old values at ζ (`cached`: the rows' pass is already
    /// at ζ, the accepted trial of the step before).
    fn at(&mut self, zeta: &[f32], cached: bool) {
        let cache = self.cache.get_mut().unwrap_or_else(|poisoned| poisoned.into_inner());
        if !cached {
            value::forward(zeta, &self.rows.x, self.y.len(), cache);
        }
        self.v_old = cache.values().iter().map(|v| v / value::OUTPUT_SCALE).collect();
        value::forward(zeta, &self.sub_x, self.sub_x.len() / OBS_DIM, &mut self.sub_cache);
    }

    /// The values (in units of OUTPUT_SCALE) at a trial ζ.
    fn values(&self, zeta: &[f32]) -> Vec<f32> {
        let mut cache = self.cache();
        value::forward(zeta, &self.rows.x, self.y.len(), &mut cache);
        cache.values().iter().map(|v| v / value::OUTPUT_SCALE).collect()
    }
}

/// `steps` value steps (Eqs. 33-34, each a trust-region step from where the last one left ζ) on this process's
/// shards `parts` of a batch of `rows` rows in `shards` shards: the loss before the first and after the last.
/// A step's forward pass at ζ is the accepted trial's of the step before (the line search evaluates the
/// accepted trial last), so it is not run again: the same bits as `steps` separate steps, one batch forward
/// pass fewer per step after the first.
pub fn value_steps(
    zeta: &mut Vec<f32>,
    parts: &[ValueRows],
    rows: usize,
    ranks: &dyn Ranks,
    shards: usize,
    cfg: &TrpoConfig,
    steps: usize,
) -> ValueStep {
    let every = cfg.fisher_every.max(1);
    let mut local: Vec<ValueShard<'_>> = parts
        .par_iter()
        .map(|p| {
            let n = p.returns.len();
            let sub: Vec<usize> = (0..n).filter(|l| (p.first_row + l) % every == 0).collect();
            let sub_x: Vec<f32> = sub
                .iter()
                .flat_map(|&r| p.x[r * OBS_DIM..(r + 1) * OBS_DIM].iter().copied())
                .collect();
            let mut shard = ValueShard {
                rows: p,
                y: p.returns.iter().map(|r| r / value::OUTPUT_SCALE).collect(),
                v_old: Vec::new(),
                cache: Mutex::new(value::Cache::default()),
                sub_x,
                sub_cache: value::Cache::default(),
            };
            shard.at(zeta, false);
            shard
        })
        .collect();
    let first = value_step(zeta, &local, rows, ranks, shards, cfg);
    let mut last = first;
    // A zero loss leaves ζ where it is: every further step would too.
    for _ in 1..steps {
        if last.loss_before <= 0.0 {
            break;
        }
        local.par_iter_mut().for_each(|s| s.at(zeta, last.accepted));
        last = value_step(zeta, &local, rows, ranks, shards, cfg);
    }
    ValueStep {
        loss_after: last.loss_after,
        accepted: last.accepted,
        ..first
    }
}

/// One value step from ζ on shards whose forward passes are at ζ.
fn value_step(
    zeta: &mut Vec<f32>,
    local: &[ValueShard<'_>],
    rows: usize,
    ranks: &dyn Ranks,
    shards: usize,
    cfg: &TrpoConfig,
) -> ValueStep {
    let sum = |len: usize, part: &(dyn Fn(&ValueShard<'_>) -> Vec<f64> + Sync)| -> Vec<f64> {
        ranks.sum_shards(local.par_iter().map(part).collect(), shards, len)
    };
    let sq = |a: &[f32], b: &[f32]| a.iter().zip(b).map(|(a, b)| ((a - b) as f64).powi(2)).sum::<f64>();
    let loss_old = sum(1, &|s| vec![sq(&s.v_old, &s.y)])[0] / rows as f64;
    let scale2 = (value::OUTPUT_SCALE as f64).powi(2);
    let mut out = ValueStep {
        loss_before: loss_old * scale2,
        loss_after: loss_old * scale2,
        accepted: false,
    };
    if loss_old <= 0.0 {
        return out;
    }
    let n_params = zeta.len();
    // Descent direction of the loss: -∇ mean((v - y)²).
    let zeta_now = zeta.clone();
    let g = sum_shards_f32(
        ranks,
        local
            .par_iter()
            .map(|s| {
                let dv: Vec<f32> = s
                    .v_old
                    .iter()
                    .zip(&s.y)
                    .map(|(v, y)| -2.0 * (v - y) / rows as f32)
                    .collect();
                let mut g = vec![0.0f32; n_params];
                value::backward(&zeta_now, &s.cache(), &dv, &mut g);
                g
            })
            .collect(),
        shards,
        n_params,
    );
    // The Fisher of N(v, σ²) with σ² the old mean squared error, on every fisher_every-th row.
    let sub_rows = (0..rows).step_by(cfg.fisher_every.max(1)).count();
    let denom = (loss_old * sub_rows as f64) as f32;
    let mut fvp = |v: &[f32]| -> Vec<f32> {
        let f = sum_shards_f32(
            ranks,
            local
                .par_iter()
                .map(|s| {
                    let jv = value::tangent(&zeta_now, &s.sub_cache, v);
                    let seed: Vec<f32> = jv.iter().map(|j| j / denom).collect();
                    let mut buf = vec![0.0f32; n_params];
                    value::backward(&zeta_now, &s.sub_cache, &seed, &mut buf);
                    buf
                })
                .collect(),
            shards,
            n_params,
        );
        f.iter().zip(v).map(|(f, v)| f + cfg.cg_damping * v).collect()
    };
    // The policy's trust-region step, maximising −loss under ε₁.
    let mut trial = zeta.clone();
    let mut loss = loss_old;
    let step = trust_region_step(&g, &mut fvp, cfg.value_kl as f64, -loss_old, cfg, |frac, d| {
        for i in 0..n_params {
            trial[i] = zeta[i] + frac * d[i];
        }
        let sums = sum(2, &|s| {
            let v = s.values(&trial);
            vec![sq(&v, &s.y), sq(&v, &s.v_old)]
        });
        loss = sums[0] / rows as f64;
        let kl = sums[1] / rows as f64 / (2.0 * loss_old);
        (-loss, kl)
    });
    if step.accepted {
        *zeta = trial;
        out.loss_after = loss * scale2;
        out.accepted = true;
    }
    out
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Steps taken together (each step's forward pass at ζ taken from the step before's accepted trial) give the
    /// bits of the same steps taken one call at a time, over two shards.
    #[test]
    fn value_steps_together_give_the_bits_of_steps_one_at_a_time() {
        let parts: Vec<ValueRows> = (0..2)
            .map(|s| {
                let n = 700;
                ValueRows {
                    first_row: s * n,
                    x: (0..n * OBS_DIM)
                        .map(|i| ((i + 31 * s) * 37 % 101) as f32 / 50.0 - 1.0)
                        .collect(),
                    returns: (0..n).map(|r| (((r + s) * 13 % 29) as f32 - 14.0) * 40.0).collect(),
                }
            })
            .collect();
        let rows = 1400;
        let cfg = TrpoConfig::default();
        let start = crate::nn::init::init_value(5, rpl_core::observation::Layout::Paper);
        let mut together = start.clone();
        let all = value_steps(&mut together, &parts, rows, &crate::cluster::OneProcess, 2, &cfg, 3);
        let mut apart = start.clone();
        let first = value_steps(&mut apart, &parts, rows, &crate::cluster::OneProcess, 2, &cfg, 1);
        let mut last = first;
        for _ in 0..2 {
            last = value_steps(&mut apart, &parts, rows, &crate::cluster::OneProcess, 2, &cfg, 1);
        }
        assert!(all.accepted && all.loss_after < all.loss_before, "{all:?}");
        assert_ne!(together, start);
        let bits = |v: &[f32]| v.iter().map(|x| x.to_bits()).collect::<Vec<_>>();
        assert_eq!(bits(&together), bits(&apart));
        assert_eq!(all.loss_before.to_bits(), first.loss_before.to_bits());
        assert_eq!(all.loss_after.to_bits(), last.loss_after.to_bits());
    }
}
