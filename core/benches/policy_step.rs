//! One policy step of the full network (MLP 21-256-64, LSTM 64, head 2) on the host, in f32 and in Q15.
use criterion::{criterion_group, criterion_main, Criterion};
use rpl_core::observation::{Observation, OBS_DIM};
use rpl_core::policy::{step, LstmState, PolicyWeights};
use rpl_core::q15::{self, Q15State, Q15Weights};
use std::hint::black_box;

fn bench_step(c: &mut Criterion) {
    let weights = Box::new(PolicyWeights::pseudorandom(7, 1.0));
    let obs: Vec<Observation> = (0..64)
        .map(|t| Observation(core::array::from_fn(|k| ((t * OBS_DIM + k) % 17) as f32 * 0.25 - 2.0)))
        .collect();
    let mut state = LstmState::ZERO;
    let mut t = 0usize;
    c.bench_function("policy_step_full_network", |b| {
        b.iter(|| {
            t = (t + 1) % obs.len();
            black_box(step(black_box(&weights), &mut state, black_box(&obs[t])))
        })
    });
    let q = Box::new(Q15Weights::quantize(&weights));
    let mut qstate = Q15State::ZERO;
    c.bench_function("policy_step_full_network_q15", |b| {
        b.iter(|| {
            t = (t + 1) % obs.len();
            black_box(q15::step(black_box(&q), &mut qstate, black_box(&obs[t])))
        })
    });
}

criterion_group!(benches, bench_step);
criterion_main!(benches);
