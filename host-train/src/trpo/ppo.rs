//! PPO's clipped surrogate (Schulman et al. 2017, "Proximal Policy Optimization Algorithms", Eq. 7) as the
//! policy step, in place of Algorithm 2's trust-region step: a departure from the paper (issue 13: what the
//! field has found to work for recurrent on-policy RL, on the same networks, rollouts, advantages and value
//! step). Each iteration takes `epochs` passes over the batch in `minibatches` groups of whole trajectories
//! (the LSTM is unrolled over each trajectory, as in the trust-region step), one Adam step per group on
//! −mean(min(r·A, clip(r, 1 − ε, 1 + ε)·A)), the gradient's norm clipped.
//!
//! As Spinning Up's PPO does, the passes stop early once a minibatch's mean KL from the batch's policy exceeds
//! 1.5 times a target, here the trust region's own bound (`kl_times_sigma / σ`, capped by `--max-kl`), so that
//! no step is larger than PO-TRPO's would be. (The first version took the ratio against the minibatch's own
//! current policy, always 1: an unclipped policy gradient whose steps reached KL 0.3-5 per iteration, against
//! PO-TRPO's 0.02-0.03; `docs/ablations.md`, "PPO in place of the trust region".)
//!
//! Decisions: the groups are drawn per epoch by a hash of (seed, epoch, trajectory index), so a run is the
//! same on any number of threads and processes; Adam's moments start afresh each iteration, so a checkpoint
//! (the networks alone) resumes a run exactly; σ follows the paper's schedule (a learned σ is not supported
//! here). The log's KL is the step's, measured on the whole batch, as for the trust-region step; its
//! `line_search_steps` column counts the Adam steps taken (epochs × minibatches unless stopped early).

use super::{ActionBounds, Batch, Likelihood, PolicyShard, PolicyStep, TrpoConfig};
use crate::nn::{policy, Adam};
use crate::seed::derive;
use rayon::prelude::*;
use rpl_core::policy::N_PARAMS;
use std::sync::{Mutex, MutexGuard};

/// PPO's constants (defaults: the paper's Mujoco settings where they apply: ε = 0.2, Adam 3·10⁻⁴; 4 epochs
/// of 4 minibatches, the gradient norm clipped at 0.5, as common PPO implementations for recurrent policies).
#[derive(Clone, Copy, Debug, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct Ppo {
    pub clip: f32,
    pub epochs: u32,
    pub minibatches: u32,
    pub learning_rate: f32,
    pub max_grad_norm: f32,
    /// Scale Adam's step size with σ (`learning_rate` · σ / σ_start): an Adam step moves the means by about
    /// the same amount whatever σ, so its KL grows as 1/σ², and without this the passes stopped early in 58-109
    /// of 150 iterations after steps of KL up to 1-5 (2026-12-16); with the step size following σ its KL stays
    /// level.
    #[serde(default)]
    pub learning_rate_follows_sigma: bool,
}

impl Default for Ppo {
    fn default() -> Self {
        Ppo {
            clip: 0.2,
            epochs: 4,
            minibatches: 4,
            learning_rate: 3e-4,
            max_grad_norm: 0.5,
            learning_rate_follows_sigma: false,
        }
    }
}

/// The stream of [`derive`] the minibatch groups are drawn from.
const GROUPS: u64 = 0x0050_504f;

/// The group (0..`m`) of the batch's trajectory `index` in `epoch`.
fn group(seed: u64, epoch: u32, index: usize, m: u32) -> u32 {
    (derive(seed, ((epoch as u64) << 32) | index as u64, GROUPS) % m.max(1) as u64) as u32
}

/// One shard's rows of one minibatch group, in the network's packed order, with the means at θ⁻.
struct Group {
    pack: policy::Packed,
    obs: Vec<f32>,
    actions: Vec<f32>,
    adv: Vec<f32>,
    mu_old: Vec<f32>,
    cache: policy::Cache,
}

impl Group {
    /// The trajectories of `shard` whose batch index `keep` accepts; their means at θ⁻ from `whole`, the
    /// shard's forward pass at θ⁻.
    fn new(shard: &super::ShardPart<'_>, whole: &PolicyShard, keep: impl Fn(usize) -> bool) -> Self {
        let picked: Vec<usize> = (0..shard.trajs.len()).filter(|&i| keep(shard.first + i)).collect();
        let trajs: Vec<_> = picked.iter().map(|&i| shard.trajs[i]).collect();
        let pack = policy::Packed::new(&trajs.iter().map(|t| t.len()).collect::<Vec<_>>());
        let obs = super::packed_rows(&pack, &trajs, |t, i| t.obs[i]);
        let actions = super::packed_rows(&pack, &trajs, |t, i| t.actions[i]);
        // Where each of the shard's trajectories sits in the whole shard's packed order.
        let mut in_whole = vec![0usize; shard.trajs.len()];
        for (j, &orig) in whole.pack.order.iter().enumerate() {
            in_whole[orig] = j;
        }
        let mut adv = vec![0.0f32; pack.rows()];
        let mut mu_old = vec![0.0f32; pack.rows() * 2];
        for (j, &orig) in pack.order.iter().enumerate() {
            let (i, jw) = (picked[orig], in_whole[picked[orig]]);
            for t in 0..pack.lengths[j] {
                let (row, row_whole) = (pack.row(j, t), whole.pack.row(jw, t));
                adv[row] = shard.advs[i][t];
                mu_old[2 * row..2 * row + 2].copy_from_slice(&whole.mu_old[2 * row_whole..2 * row_whole + 2]);
            }
        }
        Group {
            pack,
            obs,
            actions,
            adv,
            mu_old,
            cache: policy::Cache::default(),
        }
    }

    /// The gradient of −Σ min(r·A, clip(r)·A) over this group's rows at `theta` (the caller divides), then Σ
    /// KL(old ‖ theta) over them (the last element).
    fn gradient(&mut self, theta: &[f32], cfg: &TrpoConfig, ppo: &Ppo, sigma: f32, bounds: &ActionBounds) -> Vec<f64> {
        let mut g = vec![0.0f32; N_PARAMS];
        if self.pack.rows() == 0 {
            return vec![0.0; N_PARAMS + 1];
        }
        policy::forward(theta, &self.pack, &self.obs, &mut self.cache);
        let s = sigma as f64;
        let mut dmu = vec![0.0f32; self.adv.len() * 2];
        let mut kl = 0.0f64;
        for i in 0..self.adv.len() {
            let (mut logratio, mut d) = (0.0f64, [0.0f64; 2]);
            for j in 0..2 {
                let (a, mn, mo) = (
                    self.actions[2 * i + j] as f64,
                    self.cache.mu[2 * i + j] as f64,
                    self.mu_old[2 * i + j] as f64,
                );
                let (lo, hi) = (bounds.lo[j] as f64, bounds.hi[j] as f64);
                kl += (mn - mo).powi(2) / (2.0 * s * s);
                match cfg.likelihood {
                    Likelihood::Gaussian => {
                        logratio += ((a - mo).powi(2) - (a - mn).powi(2)) / (2.0 * s * s);
                        d[j] = (a - mn) / (s * s);
                    }
                    Likelihood::Censored => {
                        logratio += cfg.likelihood.ln_p(a, mn, s, lo, hi) - cfg.likelihood.ln_p(a, mo, s, lo, hi);
                        d[j] = cfg.likelihood.d_ln_p(a, mn, s, lo, hi);
                    }
                }
            }
            let (r, adv) = (logratio.exp(), self.adv[i] as f64);
            let eps = ppo.clip as f64;
            // min(r·A, clip(r)·A) follows r·A unless the ratio has left [1 − ε, 1 + ε] on the side A favours.
            let flat = (adv > 0.0 && r > 1.0 + eps) || (adv < 0.0 && r < 1.0 - eps);
            if flat {
                continue;
            }
            // ∂(r·A)/∂μ = A·r·∂ln p/∂μ; the step descends, so the sign is the objective's negative.
            for j in 0..2 {
                dmu[2 * i + j] = (-adv * r * d[j]) as f32;
            }
        }
        policy::backward(theta, &self.pack, &self.cache, &dmu, &mut g);
        g.iter().map(|&x| x as f64).chain([kl]).collect()
    }
}

fn lock(g: &Mutex<Group>) -> MutexGuard<'_, Group> {
    g.lock().unwrap_or_else(|poisoned| poisoned.into_inner())
}

/// One PPO policy step over the batch (σ of the schedule); updates `theta` in place, the same on every process.
pub fn ppo_step(
    theta: &mut [f32],
    sigma: f32,
    batch: &Batch<'_>,
    cfg: &TrpoConfig,
    ppo: &Ppo,
    bounds: &ActionBounds,
    seed: u64,
) -> PolicyStep {
    let whole: Vec<PolicyShard> = batch
        .own
        .par_iter()
        .map(|part| PolicyShard::new(theta, part, 1 << 30))
        .collect();
    let rows = batch.rows;
    let mean = |sums: Vec<f64>| (sums[0] / rows as f64, sums[1] / rows as f64);
    let sur_old = mean(batch.sum(&whole, 2, |s| {
        let (sur, kl) = s.sums(&s.mu_old, sigma, cfg.likelihood, bounds);
        vec![sur, kl]
    }))
    .0;
    let scale = if ppo.learning_rate_follows_sigma {
        sigma / cfg.sigma_start
    } else {
        1.0
    };
    let mut adam = Adam::new(N_PARAMS, ppo.learning_rate * scale);
    let m = ppo.minibatches.max(1);
    let target_kl = cfg.capped_kl((cfg.kl_times_sigma / sigma) as f64);
    let mut steps = 0usize;
    'passes: for epoch in 0..ppo.epochs {
        for k in 0..m {
            let theta_now = theta.to_vec();
            let groups: Vec<Mutex<Group>> = batch
                .own
                .par_iter()
                .zip(&whole)
                .map(|(part, w)| Mutex::new(Group::new(part, w, |idx| group(seed, epoch, idx, m) == k)))
                .collect();
            // The group's rows over every shard, then its gradient, summed in shard order.
            let group_rows = batch.sum(&groups, 1, |g| vec![lock(g).pack.rows() as f64])[0];
            if group_rows == 0.0 {
                continue;
            }
            let sums = batch.sum(&groups, N_PARAMS + 1, |g| {
                lock(g).gradient(&theta_now, cfg, ppo, sigma, bounds)
            });
            if sums[N_PARAMS] / group_rows > 1.5 * target_kl {
                break 'passes;
            }
            let mut g: Vec<f32> = sums[..N_PARAMS].iter().map(|&x| (x / group_rows) as f32).collect();
            let norm = g.iter().map(|&x| x as f64 * x as f64).sum::<f64>().sqrt() as f32;
            if !norm.is_finite() {
                continue;
            }
            if norm > ppo.max_grad_norm {
                let k = ppo.max_grad_norm / norm;
                g.iter_mut().for_each(|x| *x *= k);
            }
            adam.step(theta, &g);
            steps += 1;
        }
    }
    let (sur, kl) = mean(batch.sum(&whole, 2, |s| {
        let mu = s.mu(theta);
        let (sur, kl) = s.sums(&mu, sigma, cfg.likelihood, bounds);
        vec![sur, kl]
    }));
    PolicyStep {
        mean_kl: kl,
        predicted_kl: 0.0,
        surrogate_gain: sur - sur_old,
        // The Adam steps taken (epochs × minibatches unless the KL stopped the passes early).
        line_search_steps: steps,
        accepted: steps > 0,
    }
}

#[cfg(test)]
mod tests {
    use super::super::tests::{noise, synthetic_part, synthetic_trajectories};
    use super::*;
    use crate::nn::init::init_policy;
    use rpl_core::observation::Layout;

    /// −Σ min(r·A, clip(r)·A) over `g`'s rows at `theta` (Gaussian likelihood), as the step descends it.
    fn objective(g: &mut Group, theta: &[f32], sigma: f64, eps: f64) -> f64 {
        policy::forward(theta, &g.pack, &g.obs, &mut g.cache);
        (0..g.adv.len())
            .map(|i| {
                let lr: f64 = (0..2)
                    .map(|j| {
                        let (a, mn, mo) = (
                            g.actions[2 * i + j] as f64,
                            g.cache.mu[2 * i + j] as f64,
                            g.mu_old[2 * i + j] as f64,
                        );
                        ((a - mo).powi(2) - (a - mn).powi(2)) / (2.0 * sigma * sigma)
                    })
                    .sum();
                let (r, adv) = (lr.exp(), g.adv[i] as f64);
                -(r * adv).min(r.clamp(1.0 - eps, 1.0 + eps) * adv)
            })
            .sum()
    }

    #[test]
    fn the_clipped_objectives_gradient_matches_its_finite_difference() {
        let params = rpl_core::Params::PAPER;
        let theta = init_policy(&params, 3, Layout::Paper);
        let trajs = synthetic_trajectories(&[5, 8, 11]);
        let part = synthetic_part(&trajs);
        let whole = PolicyShard::new(&theta, &part, 1);
        let mut g = Group::new(&part, &whole, |_| true);
        // Away from θ⁻ (ratios not 1) but mostly inside the clip, where the objective is smooth.
        let sigma = 0.5f32;
        let dir: Vec<f32> = (0..N_PARAMS).map(|k| noise(k + 5)).collect();
        let at: Vec<f32> = theta.iter().zip(&dir).map(|(t, d)| t + 0.02 * d).collect();
        let cfg = TrpoConfig::default();
        let ppo = Ppo::default();
        let bounds = ActionBounds::of(&params);
        let grad = g.gradient(&at, &cfg, &ppo, sigma, &bounds);
        let analytic: f64 = grad[..N_PARAMS].iter().zip(&dir).map(|(g, d)| g * *d as f64).sum();
        let h = 1e-3f32;
        let plus: Vec<f32> = at.iter().zip(&dir).map(|(t, d)| t + h * d).collect();
        let minus: Vec<f32> = at.iter().zip(&dir).map(|(t, d)| t - h * d).collect();
        let eps = ppo.clip as f64;
        let numeric = (objective(&mut g, &plus, sigma as f64, eps) - objective(&mut g, &minus, sigma as f64, eps))
            / (2.0 * h as f64);
        assert!(analytic.abs() > 1e-3, "{analytic}");
        assert!(
            (analytic - numeric).abs() <= 0.02 * numeric.abs().max(1e-3),
            "{analytic} against {numeric}"
        );
        // The last element is Σ KL(old ‖ at): positive away from θ⁻.
        assert!(grad[N_PARAMS] > 0.0);
    }

    #[test]
    fn every_trajectory_falls_in_one_group_and_the_groups_change_by_epoch() {
        let m = 4;
        let g0: Vec<u32> = (0..200).map(|i| group(7, 0, i, m)).collect();
        let g1: Vec<u32> = (0..200).map(|i| group(7, 1, i, m)).collect();
        assert!(g0.iter().all(|&g| g < m));
        for k in 0..m {
            let n = g0.iter().filter(|&&g| g == k).count();
            assert!((30..=70).contains(&n), "group {k}: {n} of 200");
        }
        assert_ne!(g0, g1);
    }
}
