//! Imitation of a planner (a departure from the paper: `rpl-train imitate`), to start PO-TRPO from a policy that
//! already dodges people (`rpl-train train --init-policy`) instead of from random weights.
//!
//! DAgger (Ross, Gordon and Bagnell, AISTATS 2011): in round 0 the expert planner drives; in every later round
//! the policy fitted so far drives (its mean action, as on the robot) while the expert says at every step what it
//! would have done there; every round's steps are kept. After each round rpl-core's network is fitted to the
//! expert's actions (clamped to the robot's limits) over all the steps so far: the mean squared error of the
//! mean action, backpropagated through time over whole episodes ([`crate::nn::policy`]), with Adam. The expert
//! sees what it is given (ORCA with the robot's sensor: the robot's tracker), the policy only its observation.
//!
//! Episode k of round r draws its scene, setup and noise from (seed, r, k) like a training iteration's, so a
//! run is the same on any number of threads. A run takes minutes, so it is not resumable: it is re-run.

use crate::nn::policy::{self as net, Packed};
use crate::nn::Adam;
use crate::planner::{Planner, View};
use crate::rollout::index_prefix;
use crate::rollout::outcome_rates;
use crate::scene::{EpisodeConfig, Mode};
use crate::seed::derive;
use crate::sim::companion::CompanionPace;
use crate::sim::crowd::Pedestrians;
use crate::sim::human::HumanModel;
use crate::sim::Simulator;
use crate::trpo::batch::start_episode;
use crate::trpo::select::{self, Best};
use crate::trpo::{packed_rows, ActionBounds};
use rand::seq::SliceRandom;
use rand::SeedableRng;
use rand_chacha::ChaCha8Rng;
use rayon::prelude::*;
use rpl_core::observation::{Layout, OBS_DIM};
use rpl_core::policy::{LstmState, PolicyWeights, ACT, N_PARAMS};
use rpl_core::termination::Outcome;
use rpl_core::Action;

/// Episodes run together; fixed, so a round's episodes do not depend on the thread count.
const WAVE: u64 = 32;
/// The stream of the epochs' shuffles.
const SHUFFLE: u64 = 5;

/// What defines an imitation run.
#[derive(Clone, Debug, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct ImitateConfig {
    pub seed: u64,
    /// DAgger rounds (round 0: the expert drives).
    pub rounds: u32,
    /// Steps collected per round (whole episodes, at least this many).
    pub steps_per_round: usize,
    /// Passes over all the steps so far after each round.
    pub epochs: u32,
    /// Episodes per gradient step.
    pub minibatch: usize,
    /// Adam's step size.
    pub learning_rate: f32,
    pub observation: Layout,
    /// The episodes' companion mode, companion pace and pedestrians (as a training run's).
    pub mode: Mode,
    pub pace: CompanionPace,
    pub pedestrians: Pedestrians,
    /// The human-like people's model (as a training run's).
    pub human_model: HumanModel,
    /// The expert planner's name (as `rpl-train eval --planner` and `--orca-sensing` spell it).
    pub expert: String,
    pub scenes: Vec<String>,
}

/// One episode's steps: the policy's observations and the expert's actions there.
#[derive(Clone, Debug)]
pub struct Demonstration {
    pub obs: Vec<[f32; OBS_DIM]>,
    /// The expert's (v_T, v_R), clamped to the robot's limits.
    pub actions: Vec<[f32; 2]>,
    /// How the episode ended (under whoever drove it).
    pub outcome: Outcome,
}

impl Demonstration {
    pub fn len(&self) -> usize {
        self.actions.len()
    }

    pub fn is_empty(&self) -> bool {
        self.actions.is_empty()
    }
}

/// Runs episode `k` of round seed `round_seed`, driven by the expert (`learner` None) or by the learner's mean
/// action, with the expert's action recorded at every step. None: the setup drew no eligible person.
pub fn demonstrate(
    sims: &[Simulator<'_>],
    config: &EpisodeConfig,
    learner: Option<&PolicyWeights>,
    layout: Layout,
    expert: &mut dyn Planner,
    round_seed: u64,
    k: u64,
) -> Option<Demonstration> {
    let (scene, mut ep) = start_episode(sims, config, round_seed, k)?;
    let bounds = ActionBounds::of(&sims[scene].params);
    expert.reset();
    let mut lstm = LstmState::ZERO;
    let mut d = Demonstration {
        obs: Vec::new(),
        actions: Vec::new(),
        outcome: Outcome::TimeOut,
    };
    loop {
        let sensed = ep.sense();
        let obs = sensed.observation(layout);
        let wanted = expert.act(&View::new(&ep, &sensed));
        let drive = match learner {
            Some(w) => crate::nn::simd::policy_step(w, &mut lstm, obs),
            None => wanted,
        };
        d.obs.push(obs.0);
        d.actions.push([
            wanted.v_t.clamp(bounds.lo[0], bounds.hi[0]),
            wanted.v_r.clamp(bounds.lo[1], bounds.hi[1]),
        ]);
        if let Some(o) = ep.step(Action::new(drive.v_t, drive.v_r)).outcome {
            d.outcome = o;
            return Some(d);
        }
    }
}

/// An expert that is a different planner in some scenes or modes (several teachers for one student, as in
/// policy distillation): `by_scene` by the scene's name or by the mode (`scn`, `solo`), `default` elsewhere.
pub struct SceneExperts {
    pub default: Box<dyn Planner>,
    pub by_scene: Vec<(String, Box<dyn Planner>)>,
}

impl Planner for SceneExperts {
    fn name(&self) -> &'static str {
        "scene-experts"
    }

    fn reset(&mut self) {
        self.default.reset();
        for (_, p) in &mut self.by_scene {
            p.reset();
        }
    }

    /// The expert named for the episode's scene, else for its mode (`scn`: with a walking companion, `solo`),
    /// else the default.
    fn act(&mut self, view: &View<'_>) -> Action {
        let scene = view.episode.simulator().scene.name.as_str();
        let mode = if view.episode.spec.companion.is_some() {
            "scn"
        } else {
            "solo"
        };
        let i = (self.by_scene.iter().position(|(name, _)| name == scene))
            .or_else(|| self.by_scene.iter().position(|(name, _)| name == mode));
        match i {
            Some(i) => self.by_scene[i].1.act(view),
            None => self.default.act(view),
        }
    }
}

/// Episodes of one round in index order until they hold at least `min_steps` steps (the index-order prefix, so
/// the same on any number of threads), each with a fresh expert from `make_expert`.
pub fn collect<E>(
    sims: &[Simulator<'_>],
    config: &EpisodeConfig,
    learner: Option<&PolicyWeights>,
    layout: Layout,
    make_expert: &E,
    round_seed: u64,
    min_steps: usize,
) -> Vec<Demonstration>
where
    E: Fn() -> Box<dyn Planner> + Sync,
{
    let wave = |next: u64| {
        Ok::<_, std::convert::Infallible>(
            (next..next + WAVE)
                .into_par_iter()
                .map(|k| demonstrate(sims, config, learner, layout, &mut *make_expert(), round_seed, k))
                .collect(),
        )
    };
    let Ok(demos) = index_prefix(min_steps, WAVE, Demonstration::len, wave);
    demos
}

/// The mean squared error of the mean action against the demonstrations' actions, per step and component
/// summed over the two, and (when `grad` is given) its gradient. `cache` holds the passes' buffers between calls.
pub fn loss(p: &[f32], demos: &[&Demonstration], cache: &mut net::Cache, grad: Option<&mut [f32]>) -> f64 {
    let pack = Packed::new(&demos.iter().map(|d| d.len()).collect::<Vec<_>>());
    let rows = pack.rows();
    if rows == 0 {
        return 0.0;
    }
    let obs = packed_rows(&pack, demos, |d, t| d.obs[t]);
    let target = packed_rows(&pack, demos, |d, t| d.actions[t]);
    net::forward(p, &pack, &obs, cache);
    let err: Vec<f32> = cache.mu.iter().zip(&target).map(|(m, a)| m - a).collect();
    let total = err.iter().map(|&e| e as f64 * e as f64).sum::<f64>() / rows as f64;
    if let Some(grad) = grad {
        let scale = 2.0 / rows as f32;
        let dmu: Vec<f32> = err.iter().map(|&e| scale * e).collect();
        debug_assert_eq!(dmu.len(), rows * ACT);
        net::backward(p, &pack, cache, &dmu, grad);
    }
    total
}

/// `epochs` passes over `demos` in minibatches of `minibatch` episodes (shuffled per epoch from `seed`), one
/// Adam step each; returns the mean minibatch loss of the last pass.
pub fn fit(p: &mut [f32], adam: &mut Adam, demos: &[Demonstration], epochs: u32, minibatch: usize, seed: u64) -> f64 {
    let mut grad = vec![0.0f32; N_PARAMS];
    let mut cache = net::Cache::default();
    let mut last = 0.0;
    for epoch in 0..epochs {
        let mut order: Vec<usize> = (0..demos.len()).collect();
        order.shuffle(&mut ChaCha8Rng::seed_from_u64(derive(seed, epoch as u64, SHUFFLE)));
        let (mut sum, mut batches) = (0.0, 0usize);
        for chunk in order.chunks(minibatch.max(1)) {
            let batch: Vec<&Demonstration> = chunk.iter().map(|&i| &demos[i]).collect();
            sum += loss(p, &batch, &mut cache, Some(&mut grad));
            adam.step(p, &grad);
            batches += 1;
        }
        last = sum / batches.max(1) as f64;
    }
    last
}

/// The variance of the demonstrations' actions, summed over the two components.
pub fn action_variance(demos: &[Demonstration]) -> f64 {
    let n = demos.iter().map(Demonstration::len).sum::<usize>().max(1) as f64;
    (0..ACT)
        .map(|c| {
            let values = || demos.iter().flat_map(|d| d.actions.iter().map(move |a| a[c] as f64));
            let mean = values().sum::<f64>() / n;
            values().map(|v| (v - mean) * (v - mean)).sum::<f64>() / n
        })
        .sum()
}

/// One round's row of `log.csv`.
#[derive(Clone, Debug)]
pub struct RoundLog {
    pub round: u32,
    /// "expert" or "policy": who drove this round's episodes.
    pub driver: &'static str,
    pub episodes: usize,
    pub steps: usize,
    /// Steps kept so far (every round's).
    pub dataset_steps: usize,
    /// Outcome rates of this round's episodes (RG, LC, HC, HP, HO, TO, percent), under its driver.
    pub rates: [f64; 6],
    /// The fit's loss on its last pass.
    pub loss: f64,
    /// The variance of the expert's actions over every step so far (summed over the two components): the loss
    /// of the best constant action, so 1 − loss / variance is the share of the expert's actions the fit explains.
    pub variance: f64,
    /// The fitted policy's training-scene score ([`select::score`]).
    pub score: Best,
    pub seconds: f64,
}

pub const CSV_HEADER: &str =
    "round,driver,episodes,steps,dataset_steps,RG,LC,HC,HP,HO,TO,loss,variance,score,score_rg,score_hp,seconds";

impl RoundLog {
    pub fn csv_row(&self) -> String {
        let r = &self.rates;
        format!(
            "{},{},{},{},{},{:.2},{:.2},{:.2},{:.2},{:.2},{:.2},{:.6e},{:.6e},{:.2},{:.2},{:.2},{:.3}",
            self.round,
            self.driver,
            self.episodes,
            self.steps,
            self.dataset_steps,
            r[0],
            r[1],
            r[2],
            r[3],
            r[4],
            r[5],
            self.loss,
            self.variance,
            self.score.score,
            self.score.rg,
            self.score.hp,
            self.seconds
        )
    }
}

/// The whole run: `config.rounds` DAgger rounds from the initial network `p` (fitted in place), calling
/// `after_round` with each round's log and the weights fitted so far (to save them).
pub fn imitate<E>(
    config: &ImitateConfig,
    sims: &[Simulator<'_>],
    p: &mut [f32],
    make_expert: &E,
    mut after_round: impl FnMut(&RoundLog, &PolicyWeights) -> Result<(), String>,
) -> Result<(), String>
where
    E: Fn() -> Box<dyn Planner> + Sync,
{
    let episode = &EpisodeConfig {
        mode: config.mode,
        pace: config.pace,
        pedestrians: config.pedestrians,
        human: config.human_model,
        ..Default::default()
    };
    let mut adam = Adam::new(p.len(), config.learning_rate);
    let mut demos: Vec<Demonstration> = Vec::new();
    let mut weights = Box::new(PolicyWeights::zeroed());
    weights.flat.copy_from_slice(p);
    for round in 0..config.rounds {
        let started = std::time::Instant::now();
        let round_seed = derive(config.seed, round as u64, 0);
        let learner = (round > 0).then_some(&*weights);
        let new = collect(
            sims,
            episode,
            learner,
            config.observation,
            make_expert,
            round_seed,
            config.steps_per_round,
        );
        if new.is_empty() {
            return Err("no episode could be set up on these scenes".into());
        }
        let rates = outcome_rates(new.iter().map(|d| d.outcome));
        let (episodes, steps) = (new.len(), new.iter().map(Demonstration::len).sum());
        demos.extend(new);
        let loss = fit(p, &mut adam, &demos, config.epochs, config.minibatch, round_seed);
        weights.flat.copy_from_slice(p);
        let score = select::score(&weights, config.observation, sims, round);
        let variance = action_variance(&demos);
        let log = RoundLog {
            round,
            driver: if round == 0 { "expert" } else { "policy" },
            episodes,
            steps,
            dataset_steps: demos.iter().map(Demonstration::len).sum(),
            rates,
            loss,
            variance,
            score,
            seconds: started.elapsed().as_secs_f64(),
        };
        after_round(&log, &weights)?;
    }
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::nn::init::init_policy;
    use crate::planner::Straight;
    use crate::scene::corridor;
    use rpl_core::Params;

    /// The gradient of [`loss`] against central differences on a few parameters of every layer.
    #[test]
    fn the_loss_gradient_matches_finite_differences() {
        let params = Params::PAPER;
        let scene = corridor::scene(&params);
        let sims = [Simulator::new(&scene, params)];
        let config = EpisodeConfig::default();
        let demos: Vec<Demonstration> = (0..3)
            .filter_map(|k| demonstrate(&sims, &config, None, Layout::Paper, &mut Straight, 7, k))
            .collect();
        assert!(demos.len() >= 2);
        let refs: Vec<&Demonstration> = demos.iter().collect();
        let mut p = init_policy(&params, 3, Layout::Paper);
        // A head large enough that every layer's gradient is well above f32 noise.
        for i in rpl_core::policy::layout::W_HEAD {
            p[i] *= 50.0;
        }
        let mut g = vec![0.0f32; N_PARAMS];
        loss(&p, &refs, &mut Default::default(), Some(&mut g));
        let checks = [
            rpl_core::policy::layout::W1.start + 5,
            rpl_core::policy::layout::W2.start + 100,
            rpl_core::policy::layout::W_LSTM.start + 333,
            rpl_core::policy::layout::B_LSTM.start + 70,
            rpl_core::policy::layout::W_HEAD.start + 3,
            rpl_core::policy::layout::B_HEAD.start,
        ];
        for &i in &checks {
            let h = 1e-2 * p[i].abs().max(0.05);
            let mut q = p.clone();
            q[i] = p[i] + h;
            let up = loss(&q, &refs, &mut Default::default(), None);
            q[i] = p[i] - h;
            let down = loss(&q, &refs, &mut Default::default(), None);
            let fd = (up - down) / (2.0 * h as f64);
            assert!(
                (fd - g[i] as f64).abs() <= 0.05 * fd.abs().max(1e-3),
                "parameter {i}: backprop {} against finite differences {fd}",
                g[i]
            );
        }
    }

    /// A planner that always answers the same action.
    struct Constant(f32);

    impl Planner for Constant {
        fn name(&self) -> &'static str {
            "constant"
        }
        fn reset(&mut self) {}
        fn act(&mut self, _: &View<'_>) -> Action {
            Action::new(self.0, 0.0)
        }
    }

    /// The per-scene expert answers with the corridor's planner in the corridor and the default elsewhere; by
    /// mode where no scene is named.
    #[test]
    fn scene_experts_dispatch_by_the_scene_name_then_the_mode() {
        let params = Params::PAPER;
        let scene = corridor::scene(&params);
        let sims = [Simulator::new(&scene, params)];
        let config = EpisodeConfig::default();
        let first_action = |expert: &mut dyn Planner| {
            let d = demonstrate(&sims, &config, None, Layout::Paper, expert, 3, 0).unwrap();
            d.actions[0][0]
        };
        let mut here = SceneExperts {
            default: Box::new(Constant(0.1)),
            by_scene: vec![("corridor".into(), Box::new(Constant(0.3)))],
        };
        let mut elsewhere = SceneExperts {
            default: Box::new(Constant(0.1)),
            by_scene: vec![("eth".into(), Box::new(Constant(0.3)))],
        };
        assert_eq!(first_action(&mut here), 0.3);
        assert_eq!(first_action(&mut elsewhere), 0.1);
        // By mode, the scene's expert first.
        let in_mode = |mode, by_scene: Vec<(&str, f32)>| {
            let mut e = SceneExperts {
                default: Box::new(Constant(0.1)),
                by_scene: by_scene
                    .into_iter()
                    .map(|(k, v)| (k.to_owned(), Box::new(Constant(v)) as Box<dyn Planner>))
                    .collect(),
            };
            let config = EpisodeConfig { mode, ..config };
            demonstrate(&sims, &config, None, Layout::Paper, &mut e, 3, 0)
                .unwrap()
                .actions[0][0]
        };
        assert_eq!(in_mode(Mode::Scn, vec![("scn", 0.3)]), 0.3);
        assert_eq!(in_mode(Mode::Solo, vec![("scn", 0.3)]), 0.1);
        assert_eq!(in_mode(Mode::Solo, vec![("scn", 0.3), ("solo", 0.2)]), 0.2);
        assert_eq!(in_mode(Mode::Scn, vec![("scn", 0.3), ("corridor", 0.2)]), 0.2);
    }

    /// Imitating the straight planner on the corridor: the fit drives the loss down, and DAgger's rounds
    /// give the same bits on one and two threads.
    #[test]
    fn imitating_a_planner_fits_it_and_is_the_same_on_any_thread_count() {
        let params = Params::PAPER;
        let scene = corridor::scene(&params);
        let sims = [Simulator::new(&scene, params)];
        let config = ImitateConfig {
            seed: 1,
            rounds: 2,
            steps_per_round: 600,
            epochs: 30,
            minibatch: 4,
            learning_rate: 3e-3,
            observation: Layout::Paper,
            mode: Mode::Mixed,
            pace: CompanionPace::default(),
            pedestrians: Pedestrians::Replay,
            human_model: HumanModel::FITTED,
            expert: "straight".into(),
            scenes: vec!["corridor".into()],
        };
        let make = || Box::new(Straight) as Box<dyn Planner>;
        let run = |threads: usize| {
            let pool = rayon::ThreadPoolBuilder::new().num_threads(threads).build().unwrap();
            pool.install(|| {
                let mut p = init_policy(&params, 1, Layout::Paper);
                let mut logs = Vec::new();
                imitate(&config, &sims, &mut p, &make, |log, _| {
                    logs.push(log.clone());
                    Ok(())
                })
                .unwrap();
                (p, logs)
            })
        };
        let (p1, logs1) = run(1);
        let (p2, logs2) = run(2);
        assert!(p1.iter().zip(&p2).all(|(a, b)| a.to_bits() == b.to_bits()));
        assert_eq!(logs1.len(), 2);
        assert_eq!(logs1[1].driver, "policy");
        assert!(logs1.iter().zip(&logs2).all(|(a, b)| a
            .csv_row()
            .split(',')
            .take(16)
            .eq(b.csv_row().split(',').take(16))));
        // Before any fit the network drives at half speed straight ahead: far from the straight planner's
        // full speed at the goal.
        let demos = collect(&sims, &EpisodeConfig::default(), None, Layout::Paper, &make, 99, 600);
        let refs: Vec<&Demonstration> = demos.iter().collect();
        let before = loss(
            &init_policy(&params, 1, Layout::Paper),
            &refs,
            &mut Default::default(),
            None,
        );
        let after = loss(&p1, &refs, &mut Default::default(), None);
        assert!(after < 0.2 * before, "loss {before} before the fit, {after} after");
    }
}
