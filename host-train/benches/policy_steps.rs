//! The rollouts' policy inference: one episode's step at a time (`nn::simd::policy_step`) against
//! `STEP_BATCH` episodes stepped together (`nn::simd::policy_steps`), per episode-step, on one core, in the
//! widest vector unit the CPU has (`RPL_ISA=avx2|portable` for a narrower one). Both give rpl-core's bits.
use criterion::{criterion_group, criterion_main, Criterion, Throughput};
use rpl_core::observation::{Layout, Observation, OBS_DIM};
use rpl_core::policy::{LstmState, PolicyWeights};
use rpl_core::Action;
use rpl_train::nn::simd::{policy_step, policy_steps, STEP_BATCH};

fn bench(c: &mut Criterion) {
    let mut w = Box::new(PolicyWeights::zeroed());
    let theta = rpl_train::nn::init::init_policy(&rpl_core::Params::PAPER, 3, Layout::Motion);
    w.flat.copy_from_slice(&theta);
    let n = 4 * STEP_BATCH;
    let obs: Vec<Observation> = (0..n)
        .map(|e| Observation(core::array::from_fn(|k| libm::sinf(0.37 * (k + OBS_DIM * e) as f32))))
        .collect();
    let mut group = c.benchmark_group("policy");
    group.throughput(Throughput::Elements(n as u64));
    let mut states = vec![LstmState::ZERO; n];
    group.bench_function("one_episode_at_a_time", |b| {
        b.iter(|| {
            let mut sum = 0.0;
            for (s, o) in states.iter_mut().zip(&obs) {
                sum += policy_step(&w, s, o).v_t;
            }
            sum
        })
    });
    let mut mu = vec![Action::new(0.0, 0.0); n];
    group.bench_function("episodes_together", |b| {
        b.iter(|| policy_steps(&w, &mut states, &obs, &mut mu))
    });
    group.finish();
}

criterion_group!(benches, bench);
criterion_main!(benches);
