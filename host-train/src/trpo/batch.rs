//! Collecting a batch of whole episodes with the stochastic policy (Algorithm 1's inner loops).
//!
//! Episode k of iteration i draws everything from seeds derived from (run seed, i, k): the scene, the
//! episode's setup, the sensor noise and the policy's action noise. Episodes run in parallel in fixed waves
//! and are kept in index order until the batch holds at least the requested number of steps, so the batch
//! is the same on any number of threads.

use super::shielded::{override_size, FilterStack, Filters};
use crate::cluster::Ranks;
use crate::nn::simd::STEP_BATCH;
use crate::planner::View;
use crate::rollout::{index_prefix, ACTIONS, NOISE, SETUP};
use crate::scene::EpisodeConfig;
use crate::seed::derive;
use crate::sim::Sensed;
use crate::sim::{Episode, Simulator};
use rand::SeedableRng;
use rand_chacha::ChaCha8Rng;
use rand_distr::{Distribution, StandardNormal};
use rayon::prelude::*;
use rpl_core::observation::{Layout, OBS_DIM};
use rpl_core::policy::{LstmState, PolicyWeights};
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
    /// Steps at which the robot's filters changed the sampled action ([`super::shielded`]; 0 without them).
    pub overrides: u32,
}

impl Trajectory {
    /// An empty trajectory in scene `scene` (its outcome set when it ends).
    fn new(scene: usize) -> Self {
        Trajectory {
            obs: Vec::new(),
            states: Vec::new(),
            actions: Vec::new(),
            rewards: Vec::new(),
            outcome: Outcome::TimeOut,
            scene,
            overrides: 0,
        }
    }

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

/// Episode `k` of iteration seed `iter_seed` at its start, with the index of its scene (None: its setup drew no
/// eligible person). The scene, the setup and the sensor noise come from seeds derived from (iter_seed, k).
pub fn start_episode<'s, 'a>(
    sims: &'s [Simulator<'a>],
    config: &EpisodeConfig,
    iter_seed: u64,
    k: u64,
) -> Option<(usize, Episode<'s, 'a>)> {
    let scene = (derive(iter_seed, k, SCENE) % sims.len() as u64) as usize;
    let sim = &sims[scene];
    let mut setup = ChaCha8Rng::seed_from_u64(derive(iter_seed, k, SETUP));
    let spec = sim.scene.sample_episode(&sim.params, config, &mut setup)?;
    Some((scene, Episode::new(sim, spec, derive(iter_seed, k, NOISE))))
}

/// Episodes a rollout task runs, [`STEP_BATCH`] at a time (a finished one's place goes to the next).
const GROUP: usize = 2 * STEP_BATCH;

/// One running episode of [`run_episodes`].
struct Running<'s, 'a> {
    /// Its place in the task's list.
    slot: usize,
    ep: Episode<'s, 'a>,
    act_rng: ChaCha8Rng,
    traj: Trajectory,
    /// The robot's filters, when they stand in the loop, and what the episode sensed this step (theirs too).
    filters: Option<FilterStack>,
    sensed: Option<Sensed>,
}

/// The robot's filters in the training loop ([`super::shielded`]).
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct InLoop {
    pub filters: Filters,
    /// With [`Filters::Penalty`]: the reward lost per unit of override (|Δv_T| + |Δv_R|).
    pub penalty: f32,
}

/// Runs episodes `ks` of iteration seed `iter_seed` with the policy `weights` and exploration noise `sigma` (per
/// action component: v_T, v_R) and returns their trajectories in the order of `ks`, up to [`STEP_BATCH`] of them
/// stepped together so that the policy's weights are read once per step for all of them
/// (`nn::simd::policy_steps`). Every episode draws from its own seeds and the policy gives each its own bits
/// (rpl-core's step's), so each trajectory is the one the episode gives run alone (`&[k]`; tested below).
#[allow(clippy::too_many_arguments)]
pub fn run_episodes(
    sims: &[Simulator<'_>],
    config: &EpisodeConfig,
    weights: &PolicyWeights,
    layout: Layout,
    sigma: [f32; 2],
    iter_seed: u64,
    ks: &[u64],
    in_loop: InLoop,
) -> Vec<Option<Trajectory>> {
    let mut done: Vec<Option<Trajectory>> = (0..ks.len()).map(|_| None).collect();
    let mut next = 0usize;
    let mut running: Vec<Running> = Vec::with_capacity(STEP_BATCH);
    let (mut lstm, mut obs, mut mu) = (Vec::new(), Vec::new(), Vec::new());
    loop {
        // Fill the free places with the next episodes that start (a setup with no eligible person stays None).
        while running.len() < STEP_BATCH && next < ks.len() {
            let (slot, k) = (next, ks[next]);
            next += 1;
            if let Some((scene, ep)) = start_episode(sims, config, iter_seed, k) {
                running.push(Running {
                    slot,
                    ep,
                    act_rng: ChaCha8Rng::seed_from_u64(derive(iter_seed, k, ACTIONS)),
                    traj: Trajectory::new(scene),
                    filters: in_loop
                        .filters
                        .in_loop()
                        .then(|| FilterStack::new(&sims[scene].params, layout)),
                    sensed: None,
                });
                lstm.push(LstmState::ZERO);
            }
        }
        if running.is_empty() {
            return done;
        }
        obs.clear();
        for r in running.iter_mut() {
            let sensed = r.ep.sense();
            let o = sensed.observation(layout);
            r.traj.obs.push(o.0);
            r.traj.states.push(sensed.state.0);
            obs.push(*o);
            if r.filters.is_some() {
                r.sensed = Some(sensed);
            }
        }
        mu.resize(running.len(), Action::new(0.0, 0.0));
        crate::nn::simd::policy_steps(weights, &mut lstm, &obs, &mut mu);
        let mut i = 0;
        while i < running.len() {
            let r = &mut running[i];
            let e0: f32 = StandardNormal.sample(&mut r.act_rng);
            let e1: f32 = StandardNormal.sample(&mut r.act_rng);
            let a = [mu[i].v_t + sigma[0] * e0, mu[i].v_r + sigma[1] * e1];
            let proposed = Action::new(a[0], a[1]);
            let (executed, moved) = match (r.filters.as_mut(), r.sensed.as_ref()) {
                (Some(f), Some(sensed)) => {
                    let executed = f.filter(&View::new(&r.ep, sensed), proposed);
                    let params = &r.ep.simulator().params;
                    (executed, override_size(params, proposed, executed))
                }
                _ => (proposed, 0.0),
            };
            if moved > 0.0 {
                r.traj.overrides += 1;
            }
            r.traj.actions.push(match in_loop.filters {
                Filters::Executed => [executed.v_t, executed.v_r],
                _ => a,
            });
            let step = r.ep.step(executed);
            let cost = match in_loop.filters {
                Filters::Penalty => in_loop.penalty * moved,
                _ => 0.0,
            };
            r.traj.rewards.push(step.reward - cost);
            match step.outcome {
                Some(o) => {
                    let mut r = running.swap_remove(i);
                    lstm.swap_remove(i);
                    mu.swap_remove(i);
                    r.traj.outcome = o;
                    r.traj.states.push(r.ep.sense().state.0);
                    done[r.slot] = Some(r.traj);
                }
                None => i += 1,
            }
        }
    }
}

/// Episodes of iteration seed `iter_seed` in index order until they hold at least `min_steps` steps.
///
/// Over several processes, each wave's episodes are dealt round-robin to the ranks and every rank receives
/// every trajectory; the batch is still the index-order prefix, so it is the same for any number of ranks
/// (a wave only sets how many episodes run past the prefix and are dropped).
#[allow(clippy::too_many_arguments)]
pub fn collect(
    sims: &[Simulator<'_>],
    config: &EpisodeConfig,
    weights: &PolicyWeights,
    layout: Layout,
    sigma: [f32; 2],
    iter_seed: u64,
    min_steps: usize,
    ranks: &dyn Ranks,
    in_loop: InLoop,
) -> Result<Vec<Trajectory>, WireError> {
    let (rank, size) = (ranks.rank() as u64, ranks.size() as u64);
    // As many episodes per wave as one process runs (so no more are run past the batch), at least one per rank.
    let wave_len = WAVE.max(size);
    index_prefix(min_steps, wave_len, Trajectory::len, |next| {
        let ks: Vec<u64> = (next + rank..next + wave_len).step_by(size as usize).collect();
        let mine: Vec<Option<Trajectory>> = ks
            .par_chunks(GROUP)
            .flat_map_iter(|ks| run_episodes(sims, config, weights, layout, sigma, iter_seed, ks, in_loop))
            .collect();
        if size == 1 {
            return Ok(mine);
        }
        // Rank r ran episodes next + r, next + r + size, ...: interleave the ranks' lists back.
        let lists = ranks
            .all_gather(&encode(&mine))
            .iter()
            .map(|b| decode(b))
            .collect::<Result<Vec<_>, _>>()?;
        let mut lists: Vec<std::vec::IntoIter<Option<Trajectory>>> = lists.into_iter().map(Vec::into_iter).collect();
        (0..wave_len as usize)
            .map(|i| lists[i % size as usize].next().ok_or(WireError::Short))
            .collect()
    })
}

/// A wave's trajectories as another rank sent them could not be read (a mismatched build, or a bug).
#[derive(Debug, thiserror::Error, PartialEq, Eq)]
pub enum WireError {
    #[error("a rank's trajectories end early (mismatched builds?)")]
    Short,
    #[error("a rank's trajectory has an unknown outcome code {0} (mismatched builds?)")]
    Outcome(u8),
    #[error("a rank's trajectories are followed by more bytes (mismatched builds?)")]
    Long,
    #[error("a rank's episode flag is {0}, neither 0 (no episode) nor 1 (mismatched builds?)")]
    Flag(u8),
}

/// Trajectories (or None for an episode that drew no setup) as bytes: their count, then per episode a flag,
/// the length, the scene, the outcome and the f32 arrays, little-endian.
pub fn encode(trajs: &[Option<Trajectory>]) -> Vec<u8> {
    let mut b = (trajs.len() as u32).to_le_bytes().to_vec();
    for t in trajs {
        let Some(t) = t else {
            b.push(0);
            continue;
        };
        b.push(1);
        b.extend_from_slice(&(t.len() as u32).to_le_bytes());
        b.extend_from_slice(&(t.scene as u32).to_le_bytes());
        b.push(Outcome::ALL.iter().position(|&o| o == t.outcome).unwrap_or(0) as u8);
        b.extend_from_slice(&t.overrides.to_le_bytes());
        let floats = t.obs.iter().flatten().chain(t.states.iter().flatten());
        for v in floats.chain(t.actions.iter().flatten()).chain(t.rewards.iter()) {
            b.extend_from_slice(&v.to_le_bytes());
        }
    }
    b
}

/// The inverse of [`encode`].
pub fn decode(mut b: &[u8]) -> Result<Vec<Option<Trajectory>>, WireError> {
    fn take<'a>(b: &mut &'a [u8], n: usize) -> Result<&'a [u8], WireError> {
        if b.len() < n {
            return Err(WireError::Short);
        }
        let (head, rest) = b.split_at(n);
        *b = rest;
        Ok(head)
    }
    fn u32_of(b: &mut &[u8]) -> Result<usize, WireError> {
        let h = take(b, 4)?;
        Ok(u32::from_le_bytes([h[0], h[1], h[2], h[3]]) as usize)
    }
    fn rows<const N: usize>(b: &mut &[u8], n: usize) -> Result<Vec<[f32; N]>, WireError> {
        let h = take(b, n * N * 4)?;
        Ok(h.chunks_exact(N * 4)
            .map(|r| core::array::from_fn(|j| f32::from_le_bytes([r[4 * j], r[4 * j + 1], r[4 * j + 2], r[4 * j + 3]])))
            .collect())
    }
    let count = u32_of(&mut b)?;
    let mut out = Vec::with_capacity(count.min(1 << 16));
    for _ in 0..count {
        match take(&mut b, 1)?[0] {
            0 => {
                out.push(None);
                continue;
            }
            1 => {}
            // Found by the `mpi_wire` fuzz target: any non-zero flag was read as an episode.
            flag => return Err(WireError::Flag(flag)),
        }
        let n = u32_of(&mut b)?;
        let scene = u32_of(&mut b)?;
        let code = take(&mut b, 1)?[0];
        let outcome = *Outcome::ALL.get(code as usize).ok_or(WireError::Outcome(code))?;
        let overrides = u32_of(&mut b)? as u32;
        let obs = rows::<OBS_DIM>(&mut b, n)?;
        let states = rows::<OBS_DIM>(&mut b, n + 1)?;
        let actions = rows::<2>(&mut b, n)?;
        let rewards = rows::<1>(&mut b, n)?.into_iter().map(|[r]| r).collect();
        out.push(Some(Trajectory {
            obs,
            states,
            actions,
            rewards,
            outcome,
            scene,
            overrides,
        }));
    }
    if !b.is_empty() {
        return Err(WireError::Long);
    }
    Ok(out)
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Calls `f` with the corridor's simulator, the default episodes and a seed's random policy.
    fn in_the_corridor(f: impl FnOnce(&[Simulator<'_>], &EpisodeConfig, &PolicyWeights)) {
        let params = rpl_core::Params::PAPER;
        let mut w = Box::new(PolicyWeights::zeroed());
        w.flat
            .copy_from_slice(&crate::nn::init::init_policy(&params, 5, Layout::Paper));
        let scene = crate::scene::corridor::scene(&params);
        f(&[Simulator::new(&scene, params)], &EpisodeConfig::default(), &w)
    }

    /// The robot's filters in the loop: what is executed is filtered (some steps overridden, the episodes change),
    /// what is learned from is the sampled action (`environment`, `penalty`) or the executed one (`executed`), and
    /// the penalty is taken off the rewards at the overridden steps only.
    #[test]
    fn the_filters_in_the_loop_change_what_is_executed_and_the_treatment_what_is_learned() {
        in_the_corridor(|sims, config, w| {
            let ks: Vec<u64> = (0..8).collect();
            let run = |filters, penalty| {
                let in_loop = InLoop { filters, penalty };
                run_episodes(sims, config, w, Layout::Paper, [0.3, 0.3], 11, &ks, in_loop)
                    .into_iter()
                    .map(|t| t.expect("corridor episodes start"))
                    .collect::<Vec<_>>()
            };
            let bare = run(Filters::None, 0.0);
            let env = run(Filters::Environment, 0.0);
            let pen = run(Filters::Penalty, 2.0);
            let exe = run(Filters::Executed, 0.0);
            assert!(bare.iter().all(|t| t.overrides == 0));
            assert!(env.iter().map(|t| t.overrides).sum::<u32>() > 0);
            // The same sampled first action; the episodes part once the filters override.
            for (b, e) in bare.iter().zip(&env) {
                assert_eq!(b.actions[0], e.actions[0]);
            }
            assert!(bare.iter().zip(&env).any(|(b, e)| b.actions != e.actions));
            for (e, p) in env.iter().zip(&pen) {
                // The same episodes (the penalty changes no action), cheaper by the penalty where overridden.
                assert_eq!((&e.actions, e.overrides), (&p.actions, p.overrides));
                let lost: Vec<bool> = e.rewards.iter().zip(&p.rewards).map(|(a, b)| b < a).collect();
                assert_eq!(lost.iter().filter(|&&l| l).count() as u32, e.overrides);
            }
            // Executed: the recorded actions are what the filters let through, within the limits.
            for (e, x) in env.iter().zip(&exe) {
                assert_eq!(e.overrides, x.overrides);
                assert!(x
                    .actions
                    .iter()
                    .all(|a| (0.0..=sims[0].params.v_t_max).contains(&a[0])
                        && a[1].abs() <= sims[0].params.v_r_max + 1e-6));
            }
            assert!(env.iter().zip(&exe).any(|(e, x)| e.actions != x.actions));
        });
    }

    /// Episodes stepped together (with places refilled as they end) are each the episode run alone, bit for bit.
    #[test]
    fn episodes_run_together_are_each_the_episode_run_alone() {
        in_the_corridor(|sims, config, w| {
            let ks: Vec<u64> = (3..3 + GROUP as u64 + 3).collect();
            let run = |ks: &[u64]| run_episodes(sims, config, w, Layout::Paper, [0.3, 0.3], 11, ks, InLoop::default());
            let together = run(&ks);
            assert_eq!(together.len(), ks.len());
            let mut lengths = Vec::new();
            for (&k, t) in ks.iter().zip(&together) {
                let alone = run(&[k]).pop().flatten();
                let (t, a) = (
                    t.as_ref().expect("corridor episodes start"),
                    alone.expect("corridor episodes start"),
                );
                let bits = |v: &[[f32; 2]]| v.iter().flatten().map(|x| x.to_bits()).collect::<Vec<_>>();
                assert_eq!(bits(&t.actions), bits(&a.actions), "episode {k}");
                assert_eq!(
                    (&t.obs, &t.states, &t.rewards),
                    (&a.obs, &a.states, &a.rewards),
                    "episode {k}"
                );
                assert_eq!((t.outcome, t.scene), (a.outcome, a.scene));
                lengths.push(t.len());
            }
            // Episodes of different lengths, so places were refilled while others ran.
            lengths.sort();
            assert!(lengths[0] < lengths[lengths.len() - 1], "{lengths:?}");
        });
    }

    #[test]
    fn trajectories_survive_the_wire_and_bad_bytes_are_refused() {
        let t = Trajectory {
            obs: vec![[0.25; OBS_DIM], [-1.0; OBS_DIM]],
            states: vec![[1.0; OBS_DIM], [2.0; OBS_DIM], [f32::MIN_POSITIVE; OBS_DIM]],
            actions: vec![[0.1, -0.2], [0.3, 0.4]],
            rewards: vec![-0.5, 10.0],
            outcome: Outcome::LostCompanion,
            scene: 3,
            overrides: 0,
        };
        let wire = encode(&[Some(t.clone()), None]);
        let back = decode(&wire).unwrap();
        assert_eq!(back.len(), 2);
        let u = back[0].as_ref().unwrap();
        assert!(back[1].is_none());
        assert_eq!(
            (u.obs.clone(), u.states.clone(), u.actions.clone()),
            (t.obs, t.states, t.actions)
        );
        assert_eq!((u.rewards.clone(), u.outcome, u.scene), (t.rewards, t.outcome, t.scene));
        for cut in [0, 3, 5, 9, 13, 14, wire.len() - 1] {
            assert_eq!(decode(&wire[..cut]).unwrap_err(), WireError::Short, "cut at {cut}");
        }
        let mut bad = wire.clone();
        bad[13] = 200;
        assert_eq!(decode(&bad).unwrap_err(), WireError::Outcome(200));
        assert_eq!(decode(&[wire.clone(), vec![0]].concat()).unwrap_err(), WireError::Long);
        // The first episode's flag (after the count) is 0 or 1; the `mpi_wire` fuzz target found 47 read as 1.
        let mut bad = wire.clone();
        bad[4] = 47;
        assert_eq!(decode(&bad).unwrap_err(), WireError::Flag(47));
    }
}
