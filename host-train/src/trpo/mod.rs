//! PO-TRPO (Sec. IV, Algorithm 2): GAE advantages, a natural-gradient policy step under a mean-KL trust
//! region, and the value network fitted under its own trust region (Eqs. 33-34).
//!
//! One iteration, in the order of Algorithm 2 (after Algorithm 1 has collected the batch):
//! 1. advantages by GAE (Eqs. 31-32) with γ = 0.995, λ = 0.96 from the current value network, standardised;
//! 2. the policy step: the surrogate's gradient g (Eq. 35 at θ = θ⁻), the search direction x ≈ F⁻¹g by 10
//!    conjugate-gradient iterations on the Gaussian policy's Fisher-vector product F v = Jᵀ J v / σ² (J the
//!    Jacobian of the mean, computed by forward mode then backpropagation, on every 10th trajectory), scaled
//!    to the trust-region boundary and backtracked until the surrogate improves and the mean KL (Eq. 37)
//!    is at most ε = 0.01 / σ (a trial's forward pass stops once its partial KL sum already exceeds the
//!    bound: the same decisions and bits, 23-34% fewer line-search rows; `PolicyShard::trial_sums`);
//! 3. the value step: the same machinery on the regression of Eq. 33 with the constraint of Eq. 34
//!    (ε₁ = 0.1), whose Fisher is that of a Gaussian with the old fit's mean squared error as variance.
//!
//! Constants the paper leaves open, from rllab (the paper's framework): CG 10 iterations, damping 1e-5,
//! backtrack ratio 0.8, at most 15 backtracks; the Fisher on 10% of the batch (whole trajectories, every
//! 10th); one trust-region step of the value network per iteration (rllab's regressor with its CG
//! optimiser); targets of the value fit are the discounted returns (Eq. 33), bootstrapped with the value of
//! the last state for time-outs. σ decays linearly 0.5 → 0.05 over the first 100 iterations (Sec. V).

pub mod batch;
pub mod checkpoint;
pub mod ppo;
pub mod select;
pub mod shielded;
pub mod train;

use crate::cluster::{sum_shards_f32, Ranks};
use crate::nn::{dot, policy, value};
use batch::Trajectory;
use rayon::prelude::*;
use rpl_core::observation::OBS_DIM;
use rpl_core::policy::N_PARAMS;
use std::ops::Range;
use std::sync::Mutex;

/// The algorithm's constants (defaults: the paper's, and rllab's where the paper is silent).
#[derive(Clone, Copy, Debug, serde::Serialize, serde::Deserialize, PartialEq)]
pub struct TrpoConfig {
    pub gamma: f32,
    pub lambda: f32,
    /// ε·σ: the policy's KL bound is `kl_times_sigma / σ` (Sec. V: 0.01 / σ).
    pub kl_times_sigma: f32,
    /// ε₁ of Eq. 34.
    pub value_kl: f32,
    /// Value trust-region steps per iteration, each under ε₁ (the paper: one).
    pub value_steps: usize,
    pub cg_iterations: usize,
    pub cg_damping: f32,
    pub backtrack_ratio: f32,
    pub max_backtracks: usize,
    /// Every `fisher_every`-th trajectory is used for the Fisher-vector products.
    pub fisher_every: usize,
    pub sigma_start: f32,
    pub sigma_end: f32,
    pub sigma_decay_iterations: u32,
    /// How a sampled action's probability is computed (the paper: [`Likelihood::Gaussian`]).
    #[serde(default)]
    pub likelihood: Likelihood,
    /// W of the potential-based progress shaping (per metre; 0: none, the paper's reward): every step's reward
    /// gains γΦ(s') − Φ(s) with Φ(s) = −W·d_g(s) and Φ = 0 at a terminal state (Ng, Harada & Russell 1999:
    /// the optimal policy is unchanged). A departure from the paper. `log.csv`'s return stays the paper's.
    #[serde(default)]
    pub progress_shaping: f32,
    /// W of the companion term (per metre and step; 0: none, the paper's reward, which only ends an episode
    /// whose companion strays 2 m away): every step's reward loses W times how far the robot is outside the
    /// band from 0.5 m to [`TrpoConfig::companion_far`] around its walking companion after the step (the true
    /// state's companion distance; the synthesized companion of solo episodes is at 0.8 m, never outside). A
    /// departure from the paper. `log.csv`'s return stays the paper's.
    #[serde(default)]
    pub companion_term: f32,
    /// The companion term's far edge (m; default 1.5, the far edge of [`crate::rollout::COMPANY`]; runs begun
    /// before it was stored used 1.5).
    #[serde(default = "company_far")]
    pub companion_far: f32,
    /// Learn a state-independent log σ per action component with the policy (in the same trust region,
    /// starting at `sigma_start`) instead of the paper's schedule (Sec. V: 0.5 → 0.05 over 100 iterations).
    /// A departure from the paper; the KL bound is then `kl_times_sigma` / the mean σ.
    #[serde(default)]
    pub learn_sigma: bool,
    /// A cap on the policy's KL bound (None: the paper's `kl_times_sigma / σ` alone, which grows to 0.2 at
    /// σ = 0.05). A departure from the paper: with the paper's bound every late step moves to KL ≈ 0.16 and a
    /// long run drifts away from its peak (`docs/ablations.md`, "The trust region at low σ, and a cap on it").
    #[serde(default)]
    pub max_kl: Option<f32>,
    /// PPO's clipped surrogate as the policy step instead of the trust region ([`ppo`]; None: the paper's
    /// PO-TRPO). A departure from the paper.
    #[serde(default)]
    pub ppo: Option<ppo::Ppo>,
}

/// The probability of a sampled action in the policy-gradient surrogate.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, clap::ValueEnum, serde::Serialize, serde::Deserialize)]
pub enum Likelihood {
    /// The Gaussian density of the unclamped sample (the paper's, rllab's).
    #[default]
    Gaussian,
    /// The density of what the robot executes: a sample beyond a velocity limit is driven at the limit, so
    /// its probability is the Gaussian's mass beyond that limit (a censored Gaussian). Without this, the
    /// 72% of SCN steps whose mean speed lies above 0.7 m/s (issue 13) say nothing about slowing down: every
    /// sample is clamped to the same action, yet its Gaussian density rewards moving the mean toward it.
    /// The trust region keeps the Gaussian's KL and Fisher, which bound the censored one's from above
    /// (clamping is a function of the sample, and a function cannot increase a KL). A departure from the paper.
    Censored,
}

/// The velocity limits a sample is clamped to (Sec. III): v_T in [0, v̄_T], v_R in [−v̄_R, v̄_R].
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct ActionBounds {
    pub lo: [f32; 2],
    pub hi: [f32; 2],
}

impl ActionBounds {
    pub fn of(params: &rpl_core::Params) -> Self {
        ActionBounds {
            lo: [0.0, -params.v_r_max],
            hi: [params.v_t_max, params.v_r_max],
        }
    }
}

/// ln Q(z) = ln P(X > z) for a standard normal X, accurate in both tails.
fn ln_upper_tail(z: f64) -> f64 {
    if z < 30.0 {
        (0.5 * libm::erfc(z / core::f64::consts::SQRT_2)).ln()
    } else {
        // Asymptotic series (erfc underflows past z ≈ 37; the series' next term is below 2e-8 here): Q(z) ≈ φ(z)/z · (1 − 1/z² + 3/z⁴).
        let z2 = z * z;
        -0.5 * z2 - z.ln() - 0.5 * (2.0 * core::f64::consts::PI).ln() + (1.0 - 1.0 / z2 + 3.0 / (z2 * z2)).ln()
    }
}

/// φ(z)/Q(z), the standard normal's inverse Mills ratio.
fn inverse_mills(z: f64) -> f64 {
    (-0.5 * z * z - 0.5 * (2.0 * core::f64::consts::PI).ln() - ln_upper_tail(z)).exp()
}

impl Likelihood {
    /// ln p(a | μ, σ) of one action component, up to a constant that cancels in probability ratios.
    fn ln_p(self, a: f64, mu: f64, sigma: f64, lo: f64, hi: f64) -> f64 {
        match self {
            Likelihood::Censored if a >= hi => ln_upper_tail((hi - mu) / sigma),
            Likelihood::Censored if a <= lo => ln_upper_tail((mu - lo) / sigma),
            _ => -(a - mu).powi(2) / (2.0 * sigma * sigma),
        }
    }

    /// ln p(a | μ, σ) of one action component with σ's normalisation (−ln σ for a density; a censored mass
    /// has none), for ratios between different σ.
    fn ln_p_with_sigma(self, a: f64, mu: f64, sigma: f64, lo: f64, hi: f64) -> f64 {
        match self {
            Likelihood::Censored if a >= hi || a <= lo => self.ln_p(a, mu, sigma, lo, hi),
            _ => -(a - mu).powi(2) / (2.0 * sigma * sigma) - sigma.ln(),
        }
    }

    /// ∂ ln p(a | μ, σ) / ∂ln σ of one action component.
    fn d_ln_p_d_ln_sigma(self, a: f64, mu: f64, sigma: f64, lo: f64, hi: f64) -> f64 {
        match self {
            Likelihood::Censored if a >= hi => {
                let z = (hi - mu) / sigma;
                z * inverse_mills(z)
            }
            Likelihood::Censored if a <= lo => {
                let z = (mu - lo) / sigma;
                z * inverse_mills(z)
            }
            _ => (a - mu).powi(2) / (sigma * sigma) - 1.0,
        }
    }

    /// ∂ ln p(a | μ, σ) / ∂μ of one action component.
    fn d_ln_p(self, a: f64, mu: f64, sigma: f64, lo: f64, hi: f64) -> f64 {
        match self {
            Likelihood::Censored if a >= hi => inverse_mills((hi - mu) / sigma) / sigma,
            Likelihood::Censored if a <= lo => -inverse_mills((mu - lo) / sigma) / sigma,
            _ => (a - mu) / (sigma * sigma),
        }
    }
}

fn company_far() -> f32 {
    *crate::rollout::COMPANY.end()
}

impl Default for TrpoConfig {
    fn default() -> Self {
        TrpoConfig {
            gamma: 0.995,
            lambda: 0.96,
            kl_times_sigma: 0.01,
            value_kl: 0.1,
            value_steps: 1,
            cg_iterations: 10,
            cg_damping: 1e-5,
            backtrack_ratio: 0.8,
            max_backtracks: 15,
            fisher_every: 10,
            sigma_start: 0.5,
            sigma_end: 0.05,
            sigma_decay_iterations: 100,
            likelihood: Likelihood::Gaussian,
            progress_shaping: 0.0,
            companion_term: 0.0,
            companion_far: company_far(),
            learn_sigma: false,
            max_kl: None,
            ppo: None,
        }
    }
}

impl TrpoConfig {
    /// The policy step's KL bound from the paper's ε = `kl_times_sigma / σ` (computed by the caller), capped
    /// at [`TrpoConfig::max_kl`] when one is set.
    pub fn capped_kl(&self, paper_bound: f64) -> f64 {
        self.max_kl.map_or(paper_bound, |cap| paper_bound.min(cap as f64))
    }

    /// σ at iteration `it` (0-based).
    pub fn sigma(&self, it: u32) -> f32 {
        let f = (it as f32 / self.sigma_decay_iterations.max(1) as f32).min(1.0);
        self.sigma_start + (self.sigma_end - self.sigma_start) * f
    }
}

/// Conjugate gradient for A x = b (A symmetric positive definite through `apply`), `iters` iterations.
pub fn conjugate_gradient(apply: &mut dyn FnMut(&[f32]) -> Vec<f32>, b: &[f32], iters: usize) -> Vec<f32> {
    let mut x = vec![0.0f32; b.len()];
    let mut r = b.to_vec();
    let mut p = b.to_vec();
    let mut rr = dot(&r, &r);
    for _ in 0..iters {
        if rr < 1e-20 {
            break;
        }
        let ap = apply(&p);
        let pap = dot(&p, &ap);
        if pap <= 0.0 {
            break;
        }
        let alpha = (rr / pap) as f32;
        for i in 0..x.len() {
            x[i] += alpha * p[i];
            r[i] -= alpha * ap[i];
        }
        let rr_new = dot(&r, &r);
        let beta = (rr_new / rr) as f32;
        for i in 0..p.len() {
            p[i] = r[i] + beta * p[i];
        }
        rr = rr_new;
    }
    x
}

/// GAE (Eqs. 31-32) and the discounted returns of Eq. 33 for one trajectory, from the values of its states
/// s_0..s_T. The last state's value counts only for a time-out (a terminal state is worth 0).
pub fn gae(t: &Trajectory, values: &[f32], gamma: f32, lambda: f32) -> (Vec<f32>, Vec<f32>) {
    let n = t.len();
    let last = if t.truncated() { values[n] } else { 0.0 };
    let mut adv = vec![0.0f32; n];
    let mut ret = vec![0.0f32; n];
    let (mut a, mut r) = (0.0f32, last);
    for i in (0..n).rev() {
        let v_next = if i + 1 < n { values[i + 1] } else { last };
        let delta = t.rewards[i] + gamma * v_next - values[i];
        a = delta + gamma * lambda * a;
        r = t.rewards[i] + gamma * r;
        adv[i] = a;
        ret[i] = r;
    }
    (adv, ret)
}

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
    fn sum<T: Sync>(&self, parts: &[T], len: usize, part: impl Fn(&T) -> Vec<f64> + Sync + Send) -> Vec<f64> {
        let mine = parts.par_iter().map(part).collect();
        self.ranks.sum_shards(mine, self.shards, len)
    }

    fn sum_f32<T: Sync>(&self, parts: &[T], len: usize, part: impl Fn(&T) -> Vec<f32> + Sync + Send) -> Vec<f32> {
        let mine = parts.par_iter().map(part).collect();
        sum_shards_f32(self.ranks, mine, self.shards, len)
    }
}

/// A shard in the policy network's packed order, with its Fisher share and the forward pass at θ⁻.
struct PolicyShard {
    pack: policy::Packed,
    obs: Vec<f32>,
    actions: Vec<f32>,
    adv: Vec<f32>,
    mu_old: Vec<f32>,
    /// The forward pass at θ⁻ (what the gradient needs), then at each trial of the line search.
    cache: Mutex<policy::Cache>,
    sub_pack: policy::Packed,
    sub_cache: policy::Cache,
    /// The time steps of the line search's pieces ([`PolicyShard::trial_sums`]).
    pieces: Vec<Range<usize>>,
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
    fn new(theta: &[f32], part: &ShardPart<'_>, fisher_every: usize) -> Self {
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
    fn sums(&self, mu: &[f32], sigma: f32, likelihood: Likelihood, bounds: &ActionBounds) -> (f64, f64) {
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
    fn trial_sums(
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

    fn cache(&self) -> std::sync::MutexGuard<'_, policy::Cache> {
        self.cache.lock().unwrap_or_else(|poisoned| poisoned.into_inner())
    }

    /// The means (rows × 2) at a trial `theta` (after [`PolicyShard::backward`]: the cache moves on).
    fn mu(&self, theta: &[f32]) -> Vec<f32> {
        let mut cache = self.cache();
        policy::forward(theta, &self.pack, &self.obs, &mut cache);
        cache.mu.clone()
    }

    /// The gradient of Σ_rows dmu · μ at θ⁻.
    fn backward(&self, theta: &[f32], dmu: &[f32]) -> Vec<f32> {
        let mut g = vec![0.0f32; N_PARAMS];
        policy::backward(theta, &self.pack, &self.cache(), dmu, &mut g);
        g
    }

    /// Jᵀ J v on the Fisher share (without damping), the tangent of mean component k divided by `div(k)`.
    fn fisher(&self, theta: &[f32], v: &[f32], div: impl Fn(usize) -> f64) -> Vec<f32> {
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
fn trust_region_step(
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

/// What a value step did.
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
    use rpl_core::termination::Outcome;

    /// Trajectories of these lengths with pseudo-random observations and actions (zero states and rewards), for
    /// the policy step's tests.
    pub(super) fn synthetic_trajectories(lengths: &[usize]) -> Vec<Trajectory> {
        lengths
            .iter()
            .enumerate()
            .map(|(n, &len)| Trajectory {
                obs: (0..len)
                    .map(|t| core::array::from_fn(|k| noise(97 * n + 13 * t + k)))
                    .collect(),
                states: vec![[0.0; OBS_DIM]; len + 1],
                actions: (0..len)
                    .map(|t| [0.3 + 0.2 * noise(7 * t + n), 0.4 * noise(11 * t + n)])
                    .collect(),
                rewards: vec![0.0; len],
                outcome: Outcome::TimeOut,
                scene: 0,
                overrides: 0,
            })
            .collect()
    }

    /// The whole batch `trajs` as one shard, with pseudo-random advantages.
    pub(super) fn synthetic_part(trajs: &[Trajectory]) -> ShardPart<'_> {
        ShardPart {
            first: 0,
            trajs: trajs.iter().collect(),
            advs: trajs
                .iter()
                .enumerate()
                .map(|(n, t)| (0..t.len()).map(|k| 2.0 * noise(31 * k + n)).collect())
                .collect(),
        }
    }

    /// A fixed pseudo-random value in [-0.5, 0.5).
    pub(super) fn noise(k: usize) -> f32 {
        (((k * 2_654_435_761) % 1000) as f32 / 1000.0) - 0.5
    }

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

    #[test]
    fn conjugate_gradient_solves_a_small_system() {
        // A = [[4, 1], [1, 3]], b = [1, 2] -> x = [1/11, 7/11].
        let mut a = |v: &[f32]| vec![4.0 * v[0] + v[1], v[0] + 3.0 * v[1]];
        let x = conjugate_gradient(&mut a, &[1.0, 2.0], 10);
        assert!((x[0] - 1.0 / 11.0).abs() < 1e-6 && (x[1] - 7.0 / 11.0).abs() < 1e-6);
    }

    #[test]
    fn gae_of_a_terminal_and_a_truncated_episode() {
        let t = Trajectory {
            obs: vec![[0.0; OBS_DIM]; 2],
            states: vec![[0.0; OBS_DIM]; 3],
            actions: vec![[0.0; 2]; 2],
            rewards: vec![-1.0, 10.0],
            outcome: Outcome::ReachedGoal,
            scene: 0,
            overrides: 0,
        };
        let (adv, ret) = gae(&t, &[1.0, 2.0, 100.0], 0.5, 0.5);
        // δ1 = 10 + 0 - 2 = 8, δ0 = -1 + 0.5·2 - 1 = -1; A0 = -1 + 0.25·8 = 1.
        assert_eq!(adv, vec![1.0, 8.0]);
        assert_eq!(ret, vec![4.0, 10.0]);
        let cut = Trajectory {
            outcome: Outcome::TimeOut,
            ..t
        };
        let (adv, ret) = gae(&cut, &[1.0, 2.0, 100.0], 0.5, 0.5);
        // The last state is worth 100: δ1 = 10 + 50 - 2 = 58.
        assert_eq!(adv[1], 58.0);
        assert_eq!(ret, vec![-1.0 + 0.5 * 60.0, 60.0]);
    }

    #[test]
    fn the_censored_likelihood_and_its_gradient() {
        let (lo, hi, sigma) = (0.0, 0.7, 0.05);
        // The tail is continuous where its formula changes, and Q(0) = 1/2.
        assert!((ln_upper_tail(30.0 - 1e-9) - ln_upper_tail(30.0)).abs() < 1e-6);
        assert!((ln_upper_tail(0.0) - 0.5f64.ln()).abs() < 1e-12);
        assert!(ln_upper_tail(200.0).is_finite());
        let c = Likelihood::Censored;
        for (a, mu) in [
            (0.8, 0.75),
            (0.8, 0.6),
            (0.8, -3.0),
            (-0.1, 0.02),
            (-0.1, 0.9),
            (0.3, 0.31),
        ] {
            let h = 1e-6;
            let numeric = (c.ln_p(a, mu + h, sigma, lo, hi) - c.ln_p(a, mu - h, sigma, lo, hi)) / (2.0 * h);
            let exact = c.d_ln_p(a, mu, sigma, lo, hi);
            assert!(
                (numeric - exact).abs() < 1e-4 * exact.abs().max(1.0),
                "{a} {mu}: {numeric} vs {exact}"
            );
        }
        // A sample clamped at the top pulls the mean up, one at the bottom down, however far the mean is;
        // inside the limits it is the Gaussian's.
        assert!(c.d_ln_p(0.8, 0.2, sigma, lo, hi) > 0.0 && c.d_ln_p(-0.1, 0.5, sigma, lo, hi) < 0.0);
        // Far inside, the mass beyond the bound barely changes: a mean already above the limit has almost
        // nothing to gain from a clamped sample, unlike the Gaussian density's (a - μ)/σ² = 8.
        assert!(c.d_ln_p(0.8, 1.0, sigma, lo, hi) < 1e-3);
        assert_eq!(
            c.ln_p(0.3, 0.31, sigma, lo, hi),
            Likelihood::Gaussian.ln_p(0.3, 0.31, sigma, lo, hi)
        );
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

    #[test]
    fn sigma_schedule() {
        let c = TrpoConfig::default();
        assert_eq!(c.sigma(0), 0.5);
        assert!((c.sigma(50) - 0.275).abs() < 1e-6);
        assert!((c.sigma(100) - 0.05).abs() < 1e-6);
        assert!((c.sigma(1000) - 0.05).abs() < 1e-6);
    }
}
