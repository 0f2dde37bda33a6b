//! A training run, readable beside the paper's algorithms: [`train`] is the outer loop (resumable: it starts
//! from whatever iteration the checkpoint holds), [`iteration`] one PO-TRPO iteration (Algorithm 1's batch, then
//! Algorithm 2's updates), [`IterationLog`] its row of the log.
//!
//! A run directory ([`RunDir`]) holds `config.json` (what was asked), `checkpoint.bin` (the configuration, the
//! iteration count and both networks: [`super::checkpoint`]), `log.csv` (one row per iteration), `returns.svg`
//! (the average discounted return per iteration, like Fig. 5) and `policy.rplw` (the latest policy). All
//! randomness derives from (seed, iteration, episode), so a resumed run continues bit-identically.

use super::batch::{self, Trajectory};
use super::checkpoint::{write_atomically, Checkpoint, RunConfig};
use super::ppo::ppo_step;
use super::select::{self, Best};
use super::{gae, policy_step, value_steps, ActionBounds, Batch, Exploration, ShardPart, ValueRows};
use crate::cluster::{Ranks, Shards};
use crate::nn::value;
use crate::planner::save_policy;
use crate::rollout::outcome_rates;
use crate::scene::{registry, EpisodeConfig, Scene};
use crate::seed::derive;
use crate::sim::Simulator;
use rpl_core::observation::{index, OBS_DIM};
use rpl_core::policy::{layout, normalise, PolicyWeights};
use rpl_core::rplw::Metadata;
use std::path::{Path, PathBuf};

/// Trains the run in `run` from its checkpoint's iteration up to `ck.config.iterations`, saving every file of
/// the run after each iteration (so a stopped run loses at most the iteration under way), and calling
/// `progress` with each iteration's log. The scenes are read from `data` (the crowd data directory; None for
/// the embedded scenes only). Over several processes every rank calls it with the same checkpoint; rank 0
/// alone reads and writes the run's files.
pub fn train(
    run: &RunDir,
    ck: &mut Checkpoint,
    data: Option<&Path>,
    ranks: &dyn Ranks,
    mut progress: impl FnMut(&IterationLog),
) -> Result<(), String> {
    crate::cluster::check_size(ranks, ck.config.shards.max(1) as usize)?;
    let writer = ranks.rank() == 0;
    let params = ck.config.params;
    let speed = ck.config.crowd_speed;
    let scenes: Vec<Scene> = registry::load_scenes(&ck.config.scenes, &params, data)?
        .into_iter()
        // As recorded unless asked otherwise (and then exactly the scene as loaded).
        .map(|s| {
            if speed == 1.0 {
                s
            } else {
                s.with_crowd_speed(speed, params.dt)
            }
        })
        .collect();
    let sims: Vec<Simulator<'_>> = scenes.iter().map(|s| Simulator::new(s, params)).collect();
    let mut rows = if writer {
        run.read_log(ck.iterations_done)?
    } else {
        Vec::new()
    };
    while ck.iterations_done < ck.config.iterations {
        let log = iteration(ck, &sims, ranks)?;
        if writer {
            rows.push(log.csv_row());
            run.save(ck, &rows)
                .map_err(|e| format!("cannot save the run in {}: {e}", run.dir.display()))?;
            let every = ck.config.select_every;
            if every > 0 && ck.iterations_done.is_multiple_of(every) {
                run.select(ck, &sims)
                    .map_err(|e| format!("cannot keep the best policy in {}: {e}", run.dir.display()))?;
            }
        }
        progress(&log);
    }
    Ok(())
}

/// One row of `log.csv`.
#[derive(Clone, Debug, Default)]
pub struct IterationLog {
    pub iteration: u32,
    pub avg_discounted_return: f64,
    pub episodes: usize,
    pub steps: usize,
    /// Rates of RG, LC, HC, HP, HO, TO in percent.
    pub rates: [f64; 6],
    pub mean_kl: f64,
    pub surrogate_gain: f64,
    pub line_search_steps: usize,
    pub accepted: bool,
    /// The exploration σ of v_T this iteration sampled with (the schedule's, or the learned one).
    pub sigma: f32,
    /// σ of v_R (the schedule gives both the same; added with the learned log σ, before `seconds`).
    pub sigma_r: f32,
    pub value_loss_before: f64,
    pub value_loss_after: f64,
    /// 1 − (the value network's squared error before its step) / (the variance of its targets): how much of
    /// the returns the baseline behind this iteration's advantages explains. (Added after the paper run of
    /// `docs/paper-run-seed0`, whose log has no such column.)
    pub value_explained_variance: f64,
    pub seconds: f64,
    /// [`crate::trpo::PolicyStep::predicted_kl`] (added 2026-12-16: logs written before lack the column; the
    /// wall-clock seconds stay the last column).
    pub predicted_kl: f64,
    /// Percent of the batch's steps at which the robot's filters in the loop changed the sampled action
    /// ([`crate::trpo::shielded`]; 0 without them; added 2026-12-23, before `seconds`).
    pub override_pct: f64,
}

pub const CSV_HEADER: &str = "iteration,avg_discounted_return,episodes,steps,RG,LC,HC,HP,HO,TO,mean_kl,surrogate_gain,line_search_steps,accepted,sigma,value_loss_before,value_loss_after,value_explained_variance,predicted_kl,sigma_r,override_pct,seconds";

impl IterationLog {
    pub fn csv_row(&self) -> String {
        let r = &self.rates;
        format!(
            "{},{:.4},{},{},{:.2},{:.2},{:.2},{:.2},{:.2},{:.2},{:.6e},{:.6e},{},{},{:.4},{:.6e},{:.6e},{:.4},{:.6e},{:.4},{:.2},{:.3}",
            self.iteration,
            self.avg_discounted_return,
            self.episodes,
            self.steps,
            r[0],
            r[1],
            r[2],
            r[3],
            r[4],
            r[5],
            self.mean_kl,
            self.surrogate_gain,
            self.line_search_steps,
            self.accepted as u8,
            self.sigma,
            self.value_loss_before,
            self.value_loss_after,
            self.value_explained_variance,
            self.predicted_kl,
            self.sigma_r,
            self.override_pct,
            self.seconds
        )
    }
}

/// One PO-TRPO iteration (Algorithm 1's batch, then Algorithm 2), advancing `ck`, on the processes `ranks`
/// (every rank advances its copy alike).
pub fn iteration(ck: &mut Checkpoint, sims: &[Simulator<'_>], ranks: &dyn Ranks) -> Result<IterationLog, String> {
    let started = std::time::Instant::now();
    let cfg = ck.config.trpo;
    let it = ck.iterations_done;
    let sigma = ck.sigma();
    let mut weights = Box::new(PolicyWeights::zeroed());
    weights.flat.copy_from_slice(&ck.policy);
    // Group mates: the default (see GroupMates); a run's config keeps its original fields so checkpoints stay
    // readable.
    let episode_cfg = EpisodeConfig {
        mode: ck.config.mode,
        pace: ck.config.pace,
        pedestrians: ck.config.pedestrians,
        human: ck.config.human_model,
        ..Default::default()
    };
    let iter_seed = derive(ck.config.seed, it as u64, 0);
    let mut trajs = batch::collect(
        sims,
        &episode_cfg,
        &weights,
        ck.config.observation,
        sigma,
        iter_seed,
        ck.config.batch_steps,
        ranks,
        batch::InLoop {
            filters: ck.config.filters,
            penalty: ck.config.override_penalty,
        },
    )
    .map_err(|e| e.to_string())?;
    // Fig. 5's quantity, on the paper's reward whatever the shaping.
    let avg_discounted_return = average_discounted_return(&trajs, cfg.gamma);
    if cfg.progress_shaping != 0.0 {
        for t in &mut trajs {
            shape_progress(t, cfg.progress_shaping, cfg.gamma);
        }
    }
    if cfg.companion_term != 0.0 {
        for t in &mut trajs {
            keep_company(t, cfg.companion_term, cfg.companion_far);
        }
    }

    // The batch in shards (crate::cluster); this process computes its own.
    let lengths: Vec<usize> = trajs.iter().map(Trajectory::len).collect();
    let n_shards = ck.config.shards.max(1) as usize;
    let shards = Shards::split(&lengths, n_shards);
    let rows: usize = lengths.iter().sum();
    // Values of every state s_0..s_T, then GAE per trajectory.
    let parts: Vec<(ShardPart<'_>, ValueRows)> = shards
        .owned(ranks.rank(), ranks.size())
        .map(|s| {
            let range = shards.trajectories[s].clone();
            advantages(ck, &trajs, range.clone(), lengths[..range.start].iter().sum())
        })
        .collect();
    let (mut own, value_rows): (Vec<ShardPart<'_>>, Vec<ValueRows>) = parts.into_iter().unzip();
    standardise(&mut own, rows, ranks, n_shards);

    let bounds = ActionBounds::of(&ck.config.params);
    let exploration = match ck.log_sigma.as_mut() {
        Some(log_sigma) => Exploration::Learned(log_sigma),
        None => Exploration::Schedule(sigma[0]),
    };
    let every = cfg.fisher_every.max(1);
    let batch = Batch {
        ranks,
        shards: n_shards,
        rows,
        fisher_rows: lengths.iter().step_by(every).sum(),
        own,
    };
    let step = match (cfg.ppo, exploration) {
        (Some(ppo), Exploration::Schedule(sigma)) => {
            ppo_step(&mut ck.policy, sigma, &batch, &cfg, &ppo, &bounds, iter_seed)
        }
        (Some(_), Exploration::Learned(_)) => return Err("PPO with a learned σ is not supported".into()),
        (None, exploration) => policy_step(&mut ck.policy, exploration, &batch, &cfg, &bounds),
    };
    // How much of the targets' variance the baseline that made these advantages explains.
    let n = rows.max(1) as f64;
    let total = |f: &(dyn Fn(f64) -> f64 + Sync)| {
        let mine = value_rows
            .iter()
            .map(|v| vec![v.returns.iter().map(|&r| f(r as f64)).sum::<f64>()])
            .collect();
        ranks.sum_shards(mine, n_shards, 1)[0]
    };
    let mean = total(&|r| r) / n;
    let variance = total(&|r| (r - mean).powi(2)) / n;
    let vstep = value_steps(&mut ck.value, &value_rows, rows, ranks, n_shards, &cfg, cfg.value_steps);
    ck.iterations_done += 1;

    let steps: usize = trajs.iter().map(Trajectory::len).sum();
    Ok(IterationLog {
        iteration: it,
        avg_discounted_return,
        episodes: trajs.len(),
        steps,
        rates: outcome_rates(trajs.iter().map(|t| t.outcome)),
        mean_kl: step.mean_kl,
        surrogate_gain: step.surrogate_gain,
        line_search_steps: step.line_search_steps,
        accepted: step.accepted,
        sigma: sigma[0],
        sigma_r: sigma[1],
        value_loss_before: vstep.loss_before,
        value_loss_after: vstep.loss_after,
        value_explained_variance: if variance > 0.0 {
            1.0 - vstep.loss_before / variance
        } else {
            0.0
        },
        seconds: started.elapsed().as_secs_f64(),
        predicted_kl: step.predicted_kl,
        override_pct: 100.0 * trajs.iter().map(|t| t.overrides as f64).sum::<f64>() / steps.max(1) as f64,
    })
}

/// One shard's trajectories `range` (whose first step is row `first_row` of the batch): the values of their
/// states, their GAE advantages (not yet standardised), and the value step's rows.
fn advantages<'a>(
    ck: &Checkpoint,
    trajs: &'a [Trajectory],
    range: std::ops::Range<usize>,
    first_row: usize,
) -> (ShardPart<'a>, ValueRows) {
    let cfg = &ck.config.trpo;
    let shard = &trajs[range.clone()];
    let state_rows: usize = shard.iter().map(|t| t.states.len()).sum();
    let mut xs = vec![0.0f32; state_rows * OBS_DIM];
    let mut at = 0;
    for t in shard {
        for s in &t.states {
            normalise(
                &ck.policy[layout::OBS_SHIFT],
                &ck.policy[layout::OBS_SCALE],
                s,
                &mut xs[at * OBS_DIM..(at + 1) * OBS_DIM],
            );
            at += 1;
        }
    }
    let mut vcache = value::Cache::default();
    value::forward(&ck.value, &xs, state_rows, &mut vcache);
    let values = vcache.values();
    let (mut advs, mut rets) = (Vec::with_capacity(shard.len()), Vec::new());
    let mut fit_x = Vec::new();
    let mut at = 0;
    for t in shard {
        let v = &values[at..at + t.states.len()];
        let (a, r) = gae(t, v, cfg.gamma, cfg.lambda);
        advs.push(a);
        rets.extend(r);
        fit_x.extend_from_slice(&xs[at * OBS_DIM..(at + t.len()) * OBS_DIM]);
        at += t.states.len();
    }
    (
        ShardPart {
            first: range.start,
            trajs: shard.iter().collect(),
            advs,
        },
        ValueRows {
            first_row,
            x: fit_x,
            returns: rets,
        },
    )
}

/// Adds the potential-based progress shaping γΦ(s_{t+1}) − Φ(s_t), Φ(s) = −w·d_g(s), to every reward (see
/// [`super::TrpoConfig::progress_shaping`]). A terminal state's Φ is 0; a time-out's last state is not terminal.
pub fn shape_progress(t: &mut Trajectory, w: f32, gamma: f32) {
    let phi = |s: &[f32; OBS_DIM]| -w * s[index::GOAL_D];
    let n = t.len();
    for i in 0..n {
        let next = if i + 1 == n && !t.truncated() {
            0.0
        } else {
            phi(&t.states[i + 1])
        };
        t.rewards[i] += gamma * next - phi(&t.states[i]);
    }
}

/// Takes the companion term off every reward: `w` times how far the state after the step puts the walking
/// companion outside [`crate::rollout::COMPANY`] (see [`super::TrpoConfig::companion_term`]).
pub fn keep_company(t: &mut Trajectory, w: f32, far: f32) {
    let near = *crate::rollout::COMPANY.start();
    for (r, s) in t.rewards.iter_mut().zip(&t.states[1..]) {
        let d = s[index::COM_D];
        *r -= w * ((d - far).max(0.0) + (near - d).max(0.0));
    }
}

/// Advantages standardised over the whole batch (zero mean, unit standard deviation), from sums over shards.
fn standardise(own: &mut [ShardPart<'_>], n: usize, ranks: &dyn Ranks, shards: usize) {
    if n == 0 {
        return;
    }
    let total = |own: &[ShardPart<'_>], f: &dyn Fn(f64) -> f64| {
        let mine = own
            .iter()
            .map(|p| vec![p.advs.iter().flatten().map(|&a| f(a as f64)).sum::<f64>()])
            .collect();
        ranks.sum_shards(mine, shards, 1)[0]
    };
    let mean = total(own, &|a| a) / n as f64;
    let var = total(own, &|a| (a - mean).powi(2)) / n as f64;
    let sd = var.sqrt().max(1e-8);
    for a in own.iter_mut().flat_map(|p| p.advs.iter_mut()).flatten() {
        *a = ((*a as f64 - mean) / sd) as f32;
    }
}

/// The mean over episodes of Σ γ^t r_t (Fig. 5's quantity).
pub fn average_discounted_return(trajs: &[Trajectory], gamma: f32) -> f64 {
    if trajs.is_empty() {
        return 0.0;
    }
    let total: f64 = trajs
        .iter()
        .map(|t| {
            t.rewards
                .iter()
                .rev()
                .fold(0.0f64, |acc, &r| r as f64 + gamma as f64 * acc)
        })
        .sum();
    total / trajs.len() as f64
}

/// The files of a run directory.
pub struct RunDir {
    pub dir: PathBuf,
}

impl RunDir {
    pub fn checkpoint(&self) -> PathBuf {
        self.dir.join("checkpoint.bin")
    }
    pub fn log(&self) -> PathBuf {
        self.dir.join("log.csv")
    }
    pub fn best_policy(&self) -> PathBuf {
        self.dir.join("best-policy.rplw")
    }

    pub fn best(&self) -> PathBuf {
        self.dir.join("best.json")
    }

    /// Scores the checkpoint's policy ([`super::select`]) and keeps it as the best if it beats `best.json`.
    pub fn select(&self, ck: &Checkpoint, sims: &[Simulator<'_>]) -> std::io::Result<Option<Best>> {
        let mut w = Box::new(PolicyWeights::zeroed());
        w.flat.copy_from_slice(&ck.policy);
        let now = select::score(&w, ck.config.observation, sims, ck.iterations_done);
        let before: Option<Best> = std::fs::read(self.best())
            .ok()
            .and_then(|b| serde_json::from_slice(&b).ok());
        if before.is_some_and(|b| b.score >= now.score) {
            return Ok(None);
        }
        std::fs::copy(self.policy(), self.best_policy())?;
        let json = serde_json::to_vec_pretty(&now).map_err(std::io::Error::other)?;
        write_atomically(&self.best(), &json)?;
        Ok(Some(now))
    }

    pub fn policy(&self) -> PathBuf {
        self.dir.join("policy.rplw")
    }
    pub fn plot(&self) -> PathBuf {
        self.dir.join("returns.svg")
    }
    pub fn config(&self) -> PathBuf {
        self.dir.join("config.json")
    }

    /// The log's rows for iterations below `done` (a resumed run drops rows of an unfinished iteration).
    pub fn read_log(&self, done: u32) -> Result<Vec<String>, String> {
        let text = match std::fs::read_to_string(self.log()) {
            Ok(t) => t,
            Err(e) if e.kind() == std::io::ErrorKind::NotFound => return Ok(Vec::new()),
            Err(e) => return Err(format!("cannot read {}: {e}", self.log().display())),
        };
        Ok(text
            .lines()
            .skip(1)
            .filter(|l| {
                l.split(',')
                    .next()
                    .and_then(|i| i.parse::<u32>().ok())
                    .is_some_and(|i| i < done)
            })
            .map(str::to_owned)
            .collect())
    }

    /// A new run's directory: refused if it already holds a run; `config.json` written.
    pub fn create(dir: PathBuf, config: &RunConfig) -> Result<RunDir, String> {
        let run = RunDir { dir };
        if run.checkpoint().exists() {
            return Err(format!(
                "{} already holds a run: continue it with --resume {}",
                run.dir.display(),
                run.dir.display()
            ));
        }
        std::fs::create_dir_all(&run.dir).map_err(|e| format!("cannot create {}: {e}", run.dir.display()))?;
        let json = serde_json::to_string_pretty(config).map_err(|e| e.to_string())?;
        std::fs::write(run.config(), json).map_err(|e| format!("cannot write {}: {e}", run.config().display()))?;
        Ok(run)
    }

    /// Writes the checkpoint, the log, the plot and the policy file after an iteration.
    pub fn save(&self, ck: &Checkpoint, log_rows: &[String]) -> std::io::Result<()> {
        let mut csv = String::from(CSV_HEADER);
        csv.push('\n');
        for r in log_rows {
            csv.push_str(r);
            csv.push('\n');
        }
        write_atomically(&self.log(), csv.as_bytes())?;
        let points: Vec<(f32, f32)> = log_rows
            .iter()
            .filter_map(|r| {
                let mut c = r.split(',');
                Some((c.next()?.parse().ok()?, c.next()?.parse().ok()?))
            })
            .collect();
        let svg = crate::plot::line_chart_svg(
            &points,
            "Average discounted return per iteration (Fig. 5)",
            "iteration",
            "average discounted return",
        );
        write_atomically(&self.plot(), svg.as_bytes())?;
        let mut w = Box::new(PolicyWeights::zeroed());
        w.flat.copy_from_slice(&ck.policy);
        let note = format!(
            "rpl-train train, {} iterations of {} steps",
            ck.iterations_done, ck.config.batch_steps
        );
        let sigma = match ck.log_sigma {
            Some(l) => libm::expf(l[0]),
            None => ck.config.trpo.sigma(ck.iterations_done.saturating_sub(1)),
        };
        let datasets = ck.config.scenes.join(",");
        let meta = Metadata {
            seed: ck.config.seed,
            iteration: ck.iterations_done,
            sigma,
            datasets: &datasets,
            note: &note,
        };
        save_policy(&self.policy(), &w, ck.config.observation, &ck.config.params, &meta)?;
        // The checkpoint last: once it says N iterations, every other file has them too.
        ck.save(&self.checkpoint())
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use rpl_core::termination::Outcome;

    #[test]
    fn progress_shaping_telescopes() {
        // Goal distances 3, 2.5, 2 then the goal (terminal, Φ = 0): with γ = 1 the shaped rewards add W·3.
        let mut s = [[0.0f32; OBS_DIM]; 4];
        for (k, d) in [3.0, 2.5, 2.0, 0.7].into_iter().enumerate() {
            s[k][index::GOAL_D] = d;
        }
        let t = Trajectory {
            obs: s[..3].to_vec(),
            states: s.to_vec(),
            actions: vec![[0.0; 2]; 3],
            rewards: vec![-1.0, 0.0, 10.0],
            outcome: Outcome::ReachedGoal,
            scene: 0,
            overrides: 0,
        };
        let mut shaped = t.clone();
        shape_progress(&mut shaped, 100.0, 1.0);
        assert_eq!(shaped.rewards, vec![-1.0 + 50.0, 50.0, 10.0 + 200.0]);
        // A time-out's last state keeps its potential: W·(3 − 0.7) in all.
        let mut cut = Trajectory {
            outcome: Outcome::TimeOut,
            ..t
        };
        shape_progress(&mut cut, 100.0, 1.0);
        let gained: f32 = cut.rewards.iter().sum::<f32>() - 9.0;
        assert!((gained - 230.0).abs() < 1e-3, "{gained}");
    }

    #[test]
    fn the_companion_term_costs_the_distance_outside_the_band_after_each_step() {
        let mut s = [[0.0f32; OBS_DIM]; 4];
        for (k, d) in [1.0, 1.9, 1.2, 0.3].into_iter().enumerate() {
            s[k][index::COM_D] = d;
        }
        let mut t = Trajectory {
            obs: s[..3].to_vec(),
            states: s.to_vec(),
            actions: vec![[0.0; 2]; 3],
            rewards: vec![0.0; 3],
            outcome: Outcome::ReachedGoal,
            scene: 0,
            overrides: 0,
        };
        let mut tight = t.clone();
        keep_company(&mut t, 10.0, 1.5);
        keep_company(&mut tight, 10.0, 1.0);
        let want = [-4.0, 0.0, -2.0];
        let want_tight = [-9.0, -2.0, -2.0];
        assert!(
            tight.rewards.iter().zip(want_tight).all(|(r, w)| (r - w).abs() < 1e-5),
            "{:?}",
            tight.rewards
        );
        assert!(
            t.rewards.iter().zip(want).all(|(r, w)| (r - w).abs() < 1e-5),
            "{:?}",
            t.rewards
        );
    }
}
