//! Collecting a batch of whole episodes with the stochastic policy (Algorithm 1's inner loops).
//!
//! Episode k of iteration i draws everything from seeds derived from (run seed, i, k): the scene, the
//! episode's setup, the sensor noise and the policy's action noise. Episodes run in parallel in fixed waves
//! and are kept in index order until the batch holds at least the requested number of steps, so the batch
//! is the same on any number of threads.

use crate::rollout::{derive, ACTIONS, NOISE, SETUP};
use crate::scene::EpisodeConfig;
use crate::sim::{Episode, Simulator};
use rand::SeedableRng;
use rand_chacha::ChaCha8Rng;
use rand_distr::{Distribution, StandardNormal};
use rayon::prelude::*;
use rpl_core::observation::{Layout, OBS_DIM};
use rpl_core::policy::{self, LstmState, PolicyWeights};
use rpl_core::termination::Outcome;
use rpl_core::Action;

/// Episodes started together; fixed, so the batch does not depend on the thread count.
pub const WAVE: u64 = 32;
const SCENE: u64 = 4;

/// One episode as the trainer needs it.
#[derive(Clone, Debug)]
pub struct Trajectory {
    /// Observations o_0..o_{T-1} (the policy's inputs).
    pub obs: Vec<[f32; OBS_DIM]>,
    /// True states s_0..s_T (the value network's inputs; s_T is the state the last step led to).
    pub states: Vec<[f32; OBS_DIM]>,
    /// The sampled actions a = μ + σε (before the simulator clamps them).
    pub actions: Vec<[f32; 2]>,
    pub rewards: Vec<f32>,
    pub outcome: Outcome,
    /// Index of the scene it ran in.
    pub scene: usize,
}

impl Trajectory {
    pub fn len(&self) -> usize {
        self.rewards.len()
    }

    pub fn is_empty(&self) -> bool {
        self.rewards.is_empty()
    }

    /// True when the episode was cut by the cap rather than ended by a condition of the paper.
    pub fn truncated(&self) -> bool {
        self.outcome == Outcome::TimeOut
    }
}

/// Runs episode `k` of iteration seed `iter_seed` with the policy `weights` and exploration noise `sigma`
/// (per action component: v_T, v_R).
pub fn run_episode(
    sims: &[Simulator<'_>],
    config: &EpisodeConfig,
    weights: &PolicyWeights,
    layout: Layout,
    sigma: [f32; 2],
    iter_seed: u64,
    k: u64,
) -> Option<Trajectory> {
    let scene = (derive(iter_seed, k, SCENE) % sims.len() as u64) as usize;
    let sim = &sims[scene];
    let mut setup = ChaCha8Rng::seed_from_u64(derive(iter_seed, k, SETUP));
    let spec = sim.scene.sample_episode(&sim.params, config, &mut setup)?;
    let mut ep = Episode::new(sim, spec, derive(iter_seed, k, NOISE));
    let mut act_rng = ChaCha8Rng::seed_from_u64(derive(iter_seed, k, ACTIONS));
    let mut lstm = LstmState::ZERO;
    let mut t = Trajectory {
        obs: Vec::new(),
        states: Vec::new(),
        actions: Vec::new(),
        rewards: Vec::new(),
        outcome: Outcome::TimeOut,
        scene,
    };
    loop {
        let sensed = ep.sense();
        let obs = sensed.observation(layout);
        t.obs.push(obs.0);
        t.states.push(sensed.state.0);
        let mu = policy::step(weights, &mut lstm, obs);
        let e0: f32 = StandardNormal.sample(&mut act_rng);
        let e1: f32 = StandardNormal.sample(&mut act_rng);
        let a = [mu.v_t + sigma[0] * e0, mu.v_r + sigma[1] * e1];
        t.actions.push(a);
        let r = ep.step(Action::new(a[0], a[1]));
        t.rewards.push(r.reward);
        if let Some(o) = r.outcome {
            t.outcome = o;
            t.states.push(ep.sense().state.0);
            return Some(t);
        }
    }
}

/// Episodes of iteration seed `iter_seed` in index order until they hold at least `min_steps` steps.
pub fn collect(
    sims: &[Simulator<'_>],
    config: &EpisodeConfig,
    weights: &PolicyWeights,
    layout: Layout,
    sigma: [f32; 2],
    iter_seed: u64,
    min_steps: usize,
) -> Vec<Trajectory> {
    let mut out: Vec<Trajectory> = Vec::new();
    let mut steps = 0usize;
    let mut next = 0u64;
    // A scene with no eligible person returns None for every episode; give up after many empty waves.
    let mut empty_waves = 0;
    while steps < min_steps && empty_waves < 100 {
        let wave: Vec<Option<Trajectory>> = (next..next + WAVE)
            .into_par_iter()
            .map(|k| run_episode(sims, config, weights, layout, sigma, iter_seed, k))
            .collect();
        next += WAVE;
        let before = out.len();
        for t in wave.into_iter().flatten() {
            if steps >= min_steps {
                break;
            }
            steps += t.len();
            out.push(t);
        }
        empty_waves = if out.len() == before { empty_waves + 1 } else { 0 };
    }
    out
}
