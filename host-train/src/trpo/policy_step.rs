//! Algorithm 2's policy step: the surrogate's gradient, conjugate gradient on the Fisher-vector product, the
//! step to the trust region's boundary backtracked until the surrogate improves within the mean-KL bound; and
//! the variant with a learned σ (a departure).

use super::batch::Trajectory;
use super::{conjugate_gradient, ActionBounds, Likelihood, TrpoConfig};
use crate::cluster::{sum_shards_f32, Ranks};
use crate::nn::{dot, policy};
use rayon::prelude::*;
use rpl_core::policy::N_PARAMS;
use std::ops::Range;
use std::sync::Mutex;

/// What a policy step did.
#[derive(Clone, Copy, Debug, Default)]
pub struct PolicyStep {
    /// The mean KL of the accepted step, measured on the whole batch.
    pub mean_kl: f64,
    /// The KL the trust region's quadratic model predicts for that step (½ β² xᵀF x, F on the
    /// `fisher_every` share of the batch): measured / predicted far from 1 says the Fisher's share is too small.
    pub predicted_kl: f64,
    pub surrogate_gain: f64,
    /// Backtracking steps taken (max_backtracks + 1 when no step was accepted).
    pub line_search_steps: usize,
    pub accepted: bool,
}

/// Rows of `trajs` (observations, actions, ...: whatever `get` reads of step t) in the packed order of `pack`.
pub fn packed_rows<T, const N: usize>(
    pack: &policy::Packed,
    trajs: &[&T],
    get: impl Fn(&T, usize) -> [f32; N],
) -> Vec<f32> {
    let mut out = vec![0.0f32; pack.rows() * N];
    for (j, &orig) in pack.order.iter().enumerate() {
        for t in 0..pack.lengths[j] {
            let row = pack.row(j, t);
            out[row * N..(row + 1) * N].copy_from_slice(&get(trajs[orig], t));
        }
    }
    out
}

/// This process's part of an iteration's batch, shard by shard ([`crate::cluster`]), with the whole batch's
/// sizes that the means divide by.
pub struct Batch<'a> {
    pub ranks: &'a dyn Ranks,
    /// The run's shard count (every process's, not only this one's).
    pub shards: usize,
    /// Steps in the whole batch.
    pub rows: usize,
    /// Steps of the Fisher's share of the whole batch (every `fisher_every`-th trajectory).
    pub fisher_rows: usize,
    /// This process's shards, in order.
    pub own: Vec<ShardPart<'a>>,
}

/// One shard: its trajectories, the batch index of the first, and their standardised advantages.
pub struct ShardPart<'a> {
    pub first: usize,
    pub trajs: Vec<&'a Trajectory>,
    pub advs: Vec<Vec<f32>>,
}

impl Batch<'_> {
    /// Σ over every shard of `part(shard)` (each `len` long), in shard order, on every process.
    pub(super) fn sum<T: Sync>(
        &self,
        parts: &[T],
        len: usize,
        part: impl Fn(&T) -> Vec<f64> + Sync + Send,
    ) -> Vec<f64> {
        let mine = parts.par_iter().map(part).collect();
        self.ranks.sum_shards(mine, self.shards, len)
    }

    pub(super) fn sum_f32<T: Sync>(
        &self,
        parts: &[T],
        len: usize,
        part: impl Fn(&T) -> Vec<f32> + Sync + Send,
    ) -> Vec<f32> {
        let mine = parts.par_iter().map(part).collect();
        sum_shards_f32(self.ranks, mine, self.shards, len)
    }
}

/// A shard in the policy network's packed order, with its Fisher share and the forward pass at θ⁻.
pub(super) struct PolicyShard {
    pub(super) pack: policy::Packed,
    pub(super) obs: Vec<f32>,
    pub(super) actions: Vec<f32>,
    pub(super) adv: Vec<f32>,
    pub(super) mu_old: Vec<f32>,
    /// The forward pass at θ⁻ (what the gradient needs), then at each trial of the line search.
    pub(super) cache: Mutex<policy::Cache>,
    pub(super) sub_pack: policy::Packed,
    pub(super) sub_cache: policy::Cache,
    /// The time steps of the line search's pieces ([`PolicyShard::trial_sums`]).
    pub(super) pieces: Vec<Range<usize>>,
}

/// Pieces a line-search trial's forward pass is cut into: a rejected trial stops after the piece where its
/// KL passes the bound.
const TRIAL_PIECES: usize = 8;

/// Consecutive ranges of time steps that together cover the packing, each of at least 1/`n` of its rows.
fn step_pieces(pack: &policy::Packed, n: usize) -> Vec<Range<usize>> {
    let want = pack.rows().div_ceil(n.max(1)).max(1);
    let mut pieces = Vec::new();
    let mut start = 0;
    for t in 0..pack.steps() {
        if pack.offsets[t + 1] - pack.offsets[start] >= want || t + 1 == pack.steps() {
            pieces.push(start..t + 1);
            start = t + 1;
        }
    }
    pieces
}

impl PolicyShard {
    pub(super) fn new(theta: &[f32], part: &ShardPart<'_>, fisher_every: usize) -> Self {
        let trajs = &part.trajs;
        let pack = policy::Packed::new(&trajs.iter().map(|t| t.len()).collect::<Vec<_>>());
        let obs = packed_rows(&pack, trajs, |t, i| t.obs[i]);
        let actions = packed_rows(&pack, trajs, |t, i| t.actions[i]);
        let mut adv = vec![0.0f32; pack.rows()];
        for (j, &orig) in pack.order.iter().enumerate() {
            for t in 0..pack.lengths[j] {
                adv[pack.row(j, t)] = part.advs[orig][t];
            }
        }
        let mut cache = policy::Cache::default();
        policy::forward(theta, &pack, &obs, &mut cache);
        // The Fisher's share: every `fisher_every`-th trajectory of the whole batch.
        let every = fisher_every.max(1);
        let sub: Vec<&Trajectory> = (0..trajs.len())
            .filter(|i| (part.first + i).is_multiple_of(every))
            .map(|i| trajs[i])
            .collect();
        let sub_pack = policy::Packed::new(&sub.iter().map(|t| t.len()).collect::<Vec<_>>());
        let sub_obs = packed_rows(&sub_pack, &sub, |t, i| t.obs[i]);
        let mut sub_cache = policy::Cache::default();
        policy::forward(theta, &sub_pack, &sub_obs, &mut sub_cache);
        PolicyShard {
            pieces: step_pieces(&pack, TRIAL_PIECES),
            pack,
            obs,
            actions,
            adv,
            mu_old: cache.mu.clone(),
            cache: Mutex::new(cache),
            sub_pack,
            sub_cache,
        }
    }

    /// This shard's [`surrogate_and_kl`] for the means `mu` (rows × 2) against θ⁻'s.
    pub(super) fn sums(&self, mu: &[f32], sigma: f32, likelihood: Likelihood, bounds: &ActionBounds) -> (f64, f64) {
        surrogate_and_kl(
            (0.0, 0.0),
            mu,
            &self.mu_old,
            &self.actions,
            &self.adv,
            sigma,
            likelihood,
            bounds,
        )
    }

    /// This shard's [`surrogate_and_kl`] at a trial `theta` (after [`PolicyShard::backward`]), its forward pass
    /// taken piece by piece. Once the KL summed so far, over the whole batch's `rows`, exceeds `max_kl`, the
    /// trial is rejected whatever the other rows hold (every KL term is non-negative, and adding one never
    /// rounds a sum down, so neither the shard's sum nor the batch's can come back under the bound): the rest
    /// is not computed and the KL is +∞. Otherwise the sums are the bits of one pass over all rows.
    pub(super) fn trial_sums(
        &self,
        theta: &[f32],
        sigma: f32,
        likelihood: Likelihood,
        bounds: &ActionBounds,
        rows: usize,
        max_kl: f64,
    ) -> (f64, f64) {
        let mut cache = self.cache();
        policy::forward_begin(&self.pack, &self.obs, &mut cache);
        let mut sums = (0.0, 0.0);
        for steps in &self.pieces {
            policy::forward_steps(theta, &self.pack, &self.obs, &mut cache, steps.clone());
            let r = self.pack.offsets[steps.start]..self.pack.offsets[steps.end];
            let r2 = 2 * r.start..2 * r.end;
            sums = surrogate_and_kl(
                sums,
                &cache.mu[r2.clone()],
                &self.mu_old[r2.clone()],
                &self.actions[r2],
                &self.adv[r],
                sigma,
                likelihood,
                bounds,
            );
            if sums.1 / rows as f64 > max_kl {
                return (sums.0, f64::INFINITY);
            }
        }
        sums
    }

    pub(super) fn cache(&self) -> std::sync::MutexGuard<'_, policy::Cache> {
        self.cache.lock().unwrap_or_else(|poisoned| poisoned.into_inner())
    }

    /// The means (rows × 2) at a trial `theta` (after [`PolicyShard::backward`]: the cache moves on).
    pub(super) fn mu(&self, theta: &[f32]) -> Vec<f32> {
        let mut cache = self.cache();
        policy::forward(theta, &self.pack, &self.obs, &mut cache);
        cache.mu.clone()
    }

    /// The gradient of Σ_rows dmu · μ at θ⁻.
    pub(super) fn backward(&self, theta: &[f32], dmu: &[f32]) -> Vec<f32> {
        let mut g = vec![0.0f32; N_PARAMS];
        policy::backward(theta, &self.pack, &self.cache(), dmu, &mut g);
        g
    }

    /// Jᵀ J v on the Fisher share (without damping), the tangent of mean component k divided by `div(k)`.
    pub(super) fn fisher(&self, theta: &[f32], v: &[f32], div: impl Fn(usize) -> f64) -> Vec<f32> {
        let jv = policy::tangent(theta, &self.sub_pack, &self.sub_cache, v);
        let seed: Vec<f32> = jv
            .iter()
            .enumerate()
            .map(|(k, x)| (*x as f64 / div(k)) as f32)
            .collect();
        let mut out = vec![0.0f32; N_PARAMS];
        policy::backward(theta, &self.sub_pack, &self.sub_cache, &seed, &mut out);
        out
    }
}

/// Σ over rows of the surrogate ratio · A and of KL(old ‖ new) of the Gaussians, for new means against old
/// ones (rows × 2), the ratio under `likelihood`, added row after row to the sums `from` ((0, 0) for these rows
/// alone; rows taken in pieces, in order, each from the sums before, give the bits of one call). (Sums: the
/// caller divides by the whole batch's rows.)
#[allow(clippy::too_many_arguments)]
fn surrogate_and_kl(
    from: (f64, f64),
    mu_new: &[f32],
    mu_old: &[f32],
    actions: &[f32],
    adv: &[f32],
    sigma: f32,
    likelihood: Likelihood,
    bounds: &ActionBounds,
) -> (f64, f64) {
    let s = sigma as f64;
    let rows = adv.len();
    let (mut sur, mut kl) = from;
    for i in 0..rows {
        let mut logratio = 0.0f64;
        let mut d2 = 0.0f64;
        for j in 0..2 {
            let (a, mn, mo) = (
                actions[2 * i + j] as f64,
                mu_new[2 * i + j] as f64,
                mu_old[2 * i + j] as f64,
            );
            logratio += match likelihood {
                // As the paper's runs computed it (their logs reproduce bit for bit).
                Likelihood::Gaussian => ((a - mo).powi(2) - (a - mn).powi(2)) / (2.0 * s * s),
                Likelihood::Censored => {
                    let (lo, hi) = (bounds.lo[j] as f64, bounds.hi[j] as f64);
                    likelihood.ln_p(a, mn, s, lo, hi) - likelihood.ln_p(a, mo, s, lo, hi)
                }
            };
            d2 += (mn - mo).powi(2);
        }
        sur += logratio.exp() * adv[i] as f64;
        kl += d2 / (2.0 * s * s);
    }
    (sur, kl)
}

/// [`surrogate_and_kl`] when σ changes too (a learned log σ): the Gaussians' KL(old ‖ new) per component is
/// ln(σ'/σ) + (σ² + (μ − μ')²)/(2σ'²) − ½.
#[allow(clippy::too_many_arguments)]
fn surrogate_and_kl_learned(
    mu_new: &[f32],
    mu_old: &[f32],
    s_new: [f64; 2],
    s_old: [f64; 2],
    actions: &[f32],
    adv: &[f32],
    likelihood: Likelihood,
    bounds: &ActionBounds,
) -> (f64, f64) {
    let rows = adv.len();
    let (mut sur, mut kl) = (0.0f64, 0.0f64);
    for i in 0..rows {
        let mut logratio = 0.0f64;
        for j in 0..2 {
            let (a, mn, mo) = (
                actions[2 * i + j] as f64,
                mu_new[2 * i + j] as f64,
                mu_old[2 * i + j] as f64,
            );
            let (lo, hi) = (bounds.lo[j] as f64, bounds.hi[j] as f64);
            logratio += likelihood.ln_p_with_sigma(a, mn, s_new[j], lo, hi)
                - likelihood.ln_p_with_sigma(a, mo, s_old[j], lo, hi);
            kl += (s_new[j] / s_old[j]).ln() + (s_old[j].powi(2) + (mo - mn).powi(2)) / (2.0 * s_new[j].powi(2)) - 0.5;
        }
        sur += logratio.exp() * adv[i] as f64;
    }
    (sur, kl)
}

/// The policy's exploration noise in a step: σ of the paper's schedule (the same for both components, fixed
/// in the step), or a learned log σ per component ([`TrpoConfig::learn_sigma`]) that the step moves too.
pub enum Exploration<'a> {
    Schedule(f32),
    Learned(&'a mut [f32; 2]),
}

/// The policy step of Algorithm 2 over the batch; updates `theta` in place (on every process alike). With a
/// learned σ the step also moves log σ, in the same natural-gradient direction and trust region (its Fisher
/// block is 2 per component, independent of the mean's).
pub fn policy_step(
    theta: &mut Vec<f32>,
    exploration: Exploration<'_>,
    batch: &Batch<'_>,
    cfg: &TrpoConfig,
    bounds: &ActionBounds,
) -> PolicyStep {
    let shards: Vec<PolicyShard> = batch
        .own
        .par_iter()
        .map(|part| PolicyShard::new(theta, part, cfg.fisher_every))
        .collect();
    let sigma = match exploration {
        Exploration::Schedule(sigma) => sigma,
        Exploration::Learned(log_sigma) => {
            return policy_step_learned_sigma(theta, log_sigma, batch, &shards, cfg, bounds)
        }
    };
    let rows = batch.rows;
    let s2 = sigma * sigma;
    // ∇ of mean(ratio · A) at θ⁻: A ∂ln p/∂μ / N per mean component (Gaussian: A (a - μ) / σ² / N).
    let g = batch.sum_f32(&shards, N_PARAMS, |s| {
        let dmu: Vec<f32> = (0..s.adv.len() * 2)
            .map(|k| match cfg.likelihood {
                Likelihood::Gaussian => s.adv[k / 2] * (s.actions[k] - s.mu_old[k]) / s2 / rows as f32,
                Likelihood::Censored => {
                    let (lo, hi) = (bounds.lo[k % 2] as f64, bounds.hi[k % 2] as f64);
                    let d = cfg
                        .likelihood
                        .d_ln_p(s.actions[k] as f64, s.mu_old[k] as f64, sigma as f64, lo, hi);
                    s.adv[k / 2] * d as f32 / rows as f32
                }
            })
            .collect();
        s.backward(theta, &dmu)
    });
    let sub_rows = batch.fisher_rows as f32;
    let theta_now = theta.clone();
    let mut fvp = |v: &[f32]| -> Vec<f32> {
        let f = batch.sum_f32(&shards, N_PARAMS, |s| {
            let jv = policy::tangent(&theta_now, &s.sub_pack, &s.sub_cache, v);
            // In f32, as every earlier run computed it (PolicyShard::fisher divides in f64, as the learned-σ step did).
            let seed: Vec<f32> = jv.iter().map(|x| x / (s2 * sub_rows)).collect();
            let mut out = vec![0.0f32; N_PARAMS];
            policy::backward(&theta_now, &s.sub_pack, &s.sub_cache, &seed, &mut out);
            out
        });
        f.iter().zip(v).map(|(f, v)| f + cfg.cg_damping * v).collect()
    };
    let max_kl = cfg.capped_kl((cfg.kl_times_sigma / sigma) as f64);
    let mean = |sums: Vec<f64>| (sums[0] / rows as f64, sums[1] / rows as f64);
    let sur_old = mean(batch.sum(&shards, 2, |s| {
        let (sur, kl) = s.sums(&s.mu_old, sigma, cfg.likelihood, bounds);
        vec![sur, kl]
    }))
    .0;
    let mut trial = theta.clone();
    let step = trust_region_step(&g, &mut fvp, max_kl, sur_old, cfg, |frac, x| {
        for i in 0..N_PARAMS {
            trial[i] = theta[i] + frac * x[i];
        }
        mean(batch.sum(&shards, 2, |s| {
            let (sur, kl) = s.trial_sums(&trial, sigma, cfg.likelihood, bounds, rows, max_kl);
            vec![sur, kl]
        }))
    });
    if step.accepted {
        *theta = trial;
    }
    step
}

/// One trust-region step (Algorithm 2's update, used by the policy and the value step alike): the search
/// direction x = F⁻¹g by conjugate gradients on the Fisher-vector product `fvp`, scaled to the trust region's
/// boundary (½β²xᵀFx = `max_kl`), then backtracked until `evaluate(β·ratio^k, x)` (the trial θ + β·ratio^k·x:
/// its objective and mean KL) improves on `objective_old` within `max_kl`. The trial `evaluate` saw last is
/// the accepted one. (Spinning Up's trpo.py, `cg` then `set_and_eval` in its backtracking loop.)
pub(super) fn trust_region_step(
    g: &[f32],
    fvp: &mut dyn FnMut(&[f32]) -> Vec<f32>,
    max_kl: f64,
    objective_old: f64,
    cfg: &TrpoConfig,
    mut evaluate: impl FnMut(f32, &[f32]) -> (f64, f64),
) -> PolicyStep {
    let x = conjugate_gradient(fvp, g, cfg.cg_iterations);
    let xfx = dot(&x, &fvp(&x));
    let rejected = PolicyStep {
        line_search_steps: cfg.max_backtracks + 1,
        ..Default::default()
    };
    if xfx.is_nan() || xfx <= 0.0 {
        return rejected;
    }
    let beta = (2.0 * max_kl / xfx).sqrt() as f32;
    for k in 0..=cfg.max_backtracks {
        let frac = beta * cfg.backtrack_ratio.powi(k as i32);
        let (objective, kl) = evaluate(frac, &x);
        if kl <= max_kl && objective > objective_old {
            return PolicyStep {
                mean_kl: kl,
                // The quadratic model's KL of this step, on the Fisher's share of the batch.
                predicted_kl: 0.5 * (frac as f64).powi(2) * xfx,
                surrogate_gain: objective - objective_old,
                line_search_steps: k,
                accepted: true,
            };
        }
    }
    rejected
}

/// [`policy_step`] with a learned log σ: the search direction and the step over (θ, log σ) together.
fn policy_step_learned_sigma(
    theta: &mut Vec<f32>,
    log_sigma: &mut [f32; 2],
    batch: &Batch<'_>,
    shards: &[PolicyShard],
    cfg: &TrpoConfig,
    bounds: &ActionBounds,
) -> PolicyStep {
    let rows = batch.rows;
    let s_old = [(log_sigma[0] as f64).exp(), (log_sigma[1] as f64).exp()];
    let lik = cfg.likelihood;
    let component = |s: &PolicyShard, k: usize| {
        let j = k % 2;
        (
            s.actions[k] as f64,
            s.mu_old[k] as f64,
            s_old[j],
            bounds.lo[j] as f64,
            bounds.hi[j] as f64,
        )
    };
    let n = N_PARAMS;
    // ∇ of mean(ratio · A) at the old parameters, for the means and for log σ.
    let g = batch.sum_f32(shards, n + 2, |s| {
        let dmu: Vec<f32> = (0..s.adv.len() * 2)
            .map(|k| {
                let (a, mu, sg, lo, hi) = component(s, k);
                (s.adv[k / 2] as f64 * lik.d_ln_p(a, mu, sg, lo, hi) / rows as f64) as f32
            })
            .collect();
        let mut g = s.backward(theta, &dmu);
        g.extend([0.0f32; 2]);
        for k in 0..s.adv.len() * 2 {
            let (a, mu, sg, lo, hi) = component(s, k);
            g[n + k % 2] += (s.adv[k / 2] as f64 * lik.d_ln_p_d_ln_sigma(a, mu, sg, lo, hi) / rows as f64) as f32;
        }
        g
    });
    // The Fisher: Jᵀ diag(1/σ²) J for the means (on the Fisher's share), 2 per component for log σ.
    let sub_rows = batch.fisher_rows as f64;
    let theta_now = theta.clone();
    let mut fvp = |v: &[f32]| -> Vec<f32> {
        let f = batch.sum_f32(shards, n, |s| {
            s.fisher(&theta_now, &v[..n], |k| s_old[k % 2].powi(2) * sub_rows)
        });
        let mut out: Vec<f32> = f.iter().zip(v).map(|(f, v)| f + cfg.cg_damping * v).collect();
        out.extend((0..2).map(|j| (2.0 + cfg.cg_damping) * v[n + j]));
        out
    };
    let max_kl = cfg.capped_kl(cfg.kl_times_sigma as f64 / (0.5 * (s_old[0] + s_old[1])));
    let mean = |sums: Vec<f64>| (sums[0] / rows as f64, sums[1] / rows as f64);
    let sur_old = mean(batch.sum(shards, 2, |s| {
        let (sur, kl) = surrogate_and_kl_learned(&s.mu_old, &s.mu_old, s_old, s_old, &s.actions, &s.adv, lik, bounds);
        vec![sur, kl]
    }))
    .0;
    let mut trial = theta.clone();
    let mut trial_log_sigma = *log_sigma;
    let step = trust_region_step(&g, &mut fvp, max_kl, sur_old, cfg, |frac, x| {
        for i in 0..n {
            trial[i] = theta[i] + frac * x[i];
        }
        trial_log_sigma = [log_sigma[0] + frac * x[n], log_sigma[1] + frac * x[n + 1]];
        let s_new = trial_log_sigma.map(|l| (l as f64).exp());
        mean(batch.sum(shards, 2, |s| {
            let mu = s.mu(&trial);
            let (sur, kl) = surrogate_and_kl_learned(&mu, &s.mu_old, s_new, s_old, &s.actions, &s.adv, lik, bounds);
            vec![sur, kl]
        }))
    });
    if step.accepted {
        *theta = trial;
        *log_sigma = trial_log_sigma;
    }
    step
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::trpo::tests::{synthetic_part, synthetic_trajectories};

    /// A trial evaluated in pieces gives the bits of one pass when its KL stays within the bound, and is stopped
    /// (KL +∞) exactly when the whole pass's mean KL exceeds it: for bounds on both sides of the true value.
    #[test]
    fn a_trial_in_pieces_is_rejected_exactly_when_the_whole_pass_would_be() {
        let lengths: Vec<usize> = (0..40).map(|i| 5 + (i * 7) % 31).collect();
        let trajs = synthetic_trajectories(&lengths);
        let part = synthetic_part(&trajs);
        let rows: usize = lengths.iter().sum();
        let theta = crate::nn::init::init_policy(&rpl_core::Params::PAPER, 2, rpl_core::observation::Layout::Paper);
        let shard = PolicyShard::new(&theta, &part, 10);
        assert!(shard.pieces.len() > 4, "{:?}", shard.pieces);
        let trial: Vec<f32> = theta
            .iter()
            .enumerate()
            .map(|(i, &v)| v + 0.02 * ((i % 13) as f32 - 6.0))
            .collect();
        let bounds = ActionBounds::of(&rpl_core::Params::PAPER);
        let (sigma, lik) = (0.1, Likelihood::Gaussian);
        let whole = shard.sums(&shard.mu(&trial), sigma, lik, &bounds);
        let mean_kl = whole.1 / rows as f64;
        assert!(mean_kl > 0.0);
        for max_kl in [mean_kl * 4.0, mean_kl, mean_kl * 0.999, mean_kl * 0.5, mean_kl * 0.01] {
            let (sur, kl) = shard.trial_sums(&trial, sigma, lik, &bounds, rows, max_kl);
            if mean_kl > max_kl {
                assert_eq!(kl, f64::INFINITY, "bound {max_kl} under the mean KL {mean_kl}");
            } else {
                assert_eq!((sur.to_bits(), kl.to_bits()), (whole.0.to_bits(), whole.1.to_bits()));
            }
        }
    }

    #[test]
    fn the_learned_sigma_gradient_and_kl() {
        // Four rows, actions inside and beyond the limits, means near them.
        let bounds = ActionBounds {
            lo: [0.0, -1.0],
            hi: [0.7, 1.0],
        };
        let mu = [0.65, 0.2, 0.3, -0.9, 0.69, 0.95, 0.1, 0.0];
        let actions = [0.8, 0.1, 0.25, -1.2, 0.71, 1.3, -0.05, 0.4];
        let adv = [1.0, -0.5, 2.0, 0.3];
        let s = [0.2f64, 0.3];
        // The means over the four rows (the function returns sums).
        let surrogate_and_kl_learned =
            |mn: &[f32], mo: &[f32], sn, so, a: &[f32], adv: &[f32], lik, b: &ActionBounds| {
                let (sur, kl) = super::surrogate_and_kl_learned(mn, mo, sn, so, a, adv, lik, b);
                (sur / 4.0, kl / 4.0)
            };
        for lik in [Likelihood::Gaussian, Likelihood::Censored] {
            let (sur0, kl0) = surrogate_and_kl_learned(&mu, &mu, s, s, &actions, &adv, lik, &bounds);
            assert!(kl0.abs() < 1e-12 && (sur0 - adv.iter().map(|&a| a as f64).sum::<f64>() / 4.0).abs() < 1e-12);
            for j in 0..2 {
                let h = 1e-5;
                let mut up = s;
                up[j] *= f64::exp(h);
                let mut down = s;
                down[j] *= f64::exp(-h);
                let f = |sn| surrogate_and_kl_learned(&mu, &mu, sn, s, &actions, &adv, lik, &bounds).0;
                let numeric = (f(up) - f(down)) / (2.0 * h);
                let exact: f64 = (0..4)
                    .map(|i| {
                        let k = 2 * i + j;
                        adv[i] as f64
                            * lik.d_ln_p_d_ln_sigma(
                                actions[k] as f64,
                                mu[k] as f64,
                                s[j],
                                bounds.lo[j] as f64,
                                bounds.hi[j] as f64,
                            )
                    })
                    .sum::<f64>()
                    / 4.0;
                assert!((numeric - exact).abs() < 1e-5, "{lik:?} {j}: {numeric} vs {exact}");
            }
            // The KL of a σ change alone: ln(σ'/σ) + σ²/(2σ'²) − ½ per component, averaged over rows.
            let (_, kl) = surrogate_and_kl_learned(&mu, &mu, [0.4, 0.3], s, &actions, &adv, lik, &bounds);
            assert!((kl - (2f64.ln() + 0.125 - 0.5)).abs() < 1e-12);
        }
    }
}
