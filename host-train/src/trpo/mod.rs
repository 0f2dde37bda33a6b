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
//!
//! Where each piece lives: this module the constants, GAE and conjugate gradient; [`policy_step`](mod@policy_step) step 2 (and its
//! learned-σ variant), [`value_step`](mod@value_step) step 3, [`likelihood`] the action's probability (the paper's Gaussian or
//! the censored one), [`ppo`] PPO's step in place of step 2; [`batch`] Algorithm 1's batch, [`train`] the run.

pub mod batch;
pub mod checkpoint;
pub mod likelihood;
pub mod policy_step;
pub mod ppo;
pub mod select;
pub mod shielded;
pub mod train;
pub mod value_step;

pub use likelihood::{ActionBounds, Likelihood};
pub use policy_step::*;
pub use value_step::*;

use crate::nn::dot;
use batch::Trajectory;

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

#[cfg(test)]
mod tests {
    use super::*;
    use rpl_core::observation::OBS_DIM;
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
    fn sigma_schedule() {
        let c = TrpoConfig::default();
        assert_eq!(c.sigma(0), 0.5);
        assert!((c.sigma(50) - 0.275).abs() < 1e-6);
        assert!((c.sigma(100) - 0.05).abs() < 1e-6);
        assert!((c.sigma(1000) - 0.05).abs() < 1e-6);
    }
}
