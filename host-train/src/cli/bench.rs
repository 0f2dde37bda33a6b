//! `rpl-train bench`: the trainer's speed on the real network sizes.

use rpl_core::observation::OBS_DIM;
use rpl_core::policy::N_PARAMS;
use rpl_core::Params;
use rpl_train::cluster::OneProcess;
use rpl_train::nn::policy;
use rpl_train::scene::{corridor, registry, EpisodeConfig, Scene};
use rpl_train::sim::Simulator;
use rpl_train::trpo::batch;
use rpl_train::trpo::checkpoint::{Checkpoint, RunConfig};
use rpl_train::trpo::train::iteration;
use std::path::PathBuf;
use std::time::Instant;

fn pseudo(n: usize, seed: u64) -> Vec<f32> {
    let mut s = seed;
    (0..n)
        .map(|_| {
            s = s.wrapping_mul(6364136223846793005).wrapping_add(1442695040888963407);
            (s >> 40) as f32 / (1u64 << 24) as f32 * 2.0 - 1.0
        })
        .collect()
}

/// The best of `n` timings of `f`, in seconds.
fn best_of(n: usize, mut f: impl FnMut()) -> f64 {
    (0..n)
        .map(|_| {
            let t = Instant::now();
            f();
            t.elapsed().as_secs_f64()
        })
        .fold(f64::INFINITY, f64::min)
}

pub fn run(data: Option<&PathBuf>, threads: usize, json: bool) -> Result<(), String> {
    let params = Params::PAPER;
    let theta = {
        let mut p = rpl_train::nn::init::init_policy(&params, 1, rpl_core::observation::Layout::Paper);
        // Break the small head so every layer carries real signal.
        for (v, r) in p.iter_mut().zip(pseudo(N_PARAMS, 3)) {
            *v += 0.01 * r;
        }
        p
    };
    // (a) 250 trajectories of 200 steps.
    let pack = policy::Packed::new(&[200; 250]);
    let obs = pseudo(pack.rows() * OBS_DIM, 5);
    let dmu = pseudo(pack.rows() * 2, 6);
    let mut cache = policy::Cache::default();
    let mut grad = vec![0.0f32; N_PARAMS];
    let a = best_of(5, || {
        policy::forward(&theta, &pack, &obs, &mut cache);
        policy::backward(&theta, &pack, &cache, &dmu, &mut grad);
    });
    // (b) one Fisher-vector product on 25 trajectories of 200 steps (10% of the batch).
    let sub = policy::Packed::new(&[200; 25]);
    let sub_obs = pseudo(sub.rows() * OBS_DIM, 7);
    let mut sub_cache = policy::Cache::default();
    policy::forward(&theta, &sub, &sub_obs, &mut sub_cache);
    let v = pseudo(N_PARAMS, 8);
    let b = best_of(5, || {
        let jv = policy::tangent(&theta, &sub, &sub_cache, &v);
        policy::backward(&theta, &sub, &sub_cache, &jv, &mut grad);
    });
    // (c), (d): one iteration of 50,000 steps, and the rollouts alone.
    let scenes: Vec<Scene> = match data {
        Some(dir) => registry::training_scenes()
            .map(|d| d.load(dir, &params).map(|(s, _)| s))
            .collect::<Result<_, _>>()
            .map_err(|e| e.to_string())?,
        None => vec![corridor::scene(&params)],
    };
    let names: Vec<String> = scenes.iter().map(|s| s.name.clone()).collect();
    let sims: Vec<Simulator<'_>> = scenes.iter().map(|s| Simulator::new(s, params)).collect();
    let config = RunConfig {
        seed: 1,
        iterations: 1,
        ..RunConfig::paper(names.clone())
    };
    let ck = Checkpoint::new(config);
    let mut weights = Box::new(rpl_core::PolicyWeights::zeroed());
    weights.flat.copy_from_slice(&ck.policy);
    let t = Instant::now();
    let trajs = batch::collect(
        &sims,
        &EpisodeConfig::default(),
        &weights,
        rpl_core::observation::Layout::Paper,
        [0.5; 2],
        99,
        50_000,
        &OneProcess,
        Default::default(),
    )
    .map_err(|e| e.to_string())?;
    let rollout_s = t.elapsed().as_secs_f64();
    let rollout_steps: usize = trajs.iter().map(|t| t.len()).sum();
    // The same first iteration three times from the same checkpoint: the best of three.
    let mut c = f64::INFINITY;
    for _ in 0..3 {
        let mut fresh = ck.clone();
        let t = Instant::now();
        iteration(&mut fresh, &sims, &OneProcess)?;
        c = c.min(t.elapsed().as_secs_f64());
    }
    let d = rollout_steps as f64 / rollout_s;
    // (e) What one iteration would send over MPI: its shard sums (8 shards) and its batch's trajectories.
    let counted = rpl_train::cluster::Counted::default();
    let mut sharded = ck.clone();
    sharded.config.shards = 8;
    iteration(&mut sharded, &sims, &counted)?;
    let wire_bytes = batch::encode(&trajs.iter().cloned().map(Some).collect::<Vec<_>>()).len();
    let (sums, summed) = (counted.sums.get(), counted.summed_values.get());
    let machine = rpl_train::machine::Machine::this();
    let gflops = rpl_train::machine::gemm_gflops(1024);
    if json {
        let v = serde_json::json!({
            "machine": machine,
            "gemm_1024_gflops": gflops,
            "threads": threads,
            "scenes": names,
            "surrogate_forward_backward_50k_steps_s": a,
            "fisher_vector_product_5k_steps_s": b,
            "training_iteration_s": c,
            "rollout_steps_per_s": d,
            "shard_sums_per_iteration": sums,
            "summed_values_per_iteration": summed,
            "trajectory_bytes_per_iteration": wire_bytes,
        });
        out!("{v}");
    } else {
        out!("machine: {}", machine.summary());
        out!("matrix product (rpl_train::nn::gemm, 1024 x 1024 x 1024 f32, {threads} threads): {gflops:.1} GFLOP/s");
        out!("threads: {threads}, scenes: {}", names.join(","));
        out!("(a) surrogate forward + backward through time, 50,000 steps (250 x 200; best of 5): {a:.3} s");
        out!("(b) Fisher-vector product, 5,000 steps (10% of the batch; best of 5): {b:.4} s");
        out!("(c) one training iteration (50,000 steps, rollouts included; best of 3): {c:.2} s");
        out!("(d) rollouts: {d:.0} steps/s ({rollout_steps} steps in {rollout_s:.2} s)");
        out!(
            "(e) per iteration over MPI: {sums} shard sums of {summed} values in all, and {:.1} MB of trajectories",
            wire_bytes as f64 / 1e6
        );
    }
    Ok(())
}
