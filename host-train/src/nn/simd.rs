//! The trainer's element-wise kernels and the choice of vector unit ([`Isa`]) they and the matrix products
//! run on: each kernel is compiled for AVX-512, for AVX2 + FMA and for the baseline x86_64, and the widest the
//! CPU has is chosen at run time.
//!
//! Each kernel is rpl-core's own code (its tanh, sigmoid and LSTM cell, inlined into every version), so the
//! wider versions only run more lanes of the same IEEE operations in the same order: no reassociation, and no
//! fused multiply-add (Rust never contracts `a * b + c` on its own). Every version therefore gives the bits
//! of the baseline, which are the robot's (tested below against rpl-core called directly).
//!
//! Until 2026-12-17 the `multiversion` crate chose the version; it deliberately skips AVX-512 on CPUs where
//! AVX-512 lowers the clock (it requires the Ice Lake extensions), so on a Skylake-SP Xeon these kernels ran
//! in AVX2 while the matrix products ran in AVX-512 anyway. The choice is now this module's, the same for both.

use rpl_core::observation::Observation;
use rpl_core::policy::{LstmState, PolicyWeights};
use rpl_core::Action;

/// The vector unit the trainer's kernels run on.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Isa {
    /// AVX-512 (F, BW, VL).
    Avx512,
    /// AVX2 + FMA.
    Avx2,
    /// Plain Rust for the baseline target (element-wise kernels: SSE2 on x86_64).
    Portable,
}

impl Isa {
    /// The widest this CPU has, or a narrower one named by `RPL_ISA` (`avx2`, `portable`; for measuring one
    /// against another in one run: the bits are the same).
    pub fn best() -> Isa {
        static BEST: std::sync::OnceLock<Isa> = std::sync::OnceLock::new();
        *BEST.get_or_init(|| {
            let cpu = Isa::detected();
            match std::env::var("RPL_ISA").ok().as_deref() {
                Some("portable") => Isa::Portable,
                Some("avx2") if cpu != Isa::Portable => Isa::Avx2,
                _ => cpu,
            }
        })
    }

    fn detected() -> Isa {
        #[cfg(target_arch = "x86_64")]
        {
            use std::arch::is_x86_feature_detected as has;
            if has!("avx512f") && has!("avx512bw") && has!("avx512vl") && has!("avx2") && has!("fma") {
                return Isa::Avx512;
            }
            if has!("avx2") && has!("fma") {
                return Isa::Avx2;
            }
        }
        Isa::Portable
    }

    /// Every one this CPU can run (for the tests).
    pub fn available() -> Vec<Isa> {
        let cpu = Isa::detected();
        [Isa::Avx512, Isa::Avx2, Isa::Portable]
            .into_iter()
            .filter(|&i| match cpu {
                Isa::Avx512 => true,
                Isa::Avx2 => i != Isa::Avx512,
                Isa::Portable => i == Isa::Portable,
            })
            .collect()
    }
}

/// A kernel compiled three times (AVX-512, AVX2 + FMA, baseline), run in the version [`Isa::best`] names.
macro_rules! widest {
    ($(#[$meta:meta])* pub fn $name:ident($($arg:ident: $ty:ty),* $(,)?) $body:block) => {
        $(#[$meta])*
        pub fn $name($($arg: $ty),*) {
            #[cfg(target_arch = "x86_64")]
            {
                #[target_feature(enable = "avx512f,avx512bw,avx512vl,avx2,fma")]
                fn wide512($($arg: $ty),*) $body
                #[target_feature(enable = "avx2,fma")]
                fn wide256($($arg: $ty),*) $body
                match $crate::nn::simd::Isa::best() {
                    // SAFETY: Isa::best() names a version only when the CPU has its features.
                    $crate::nn::simd::Isa::Avx512 => return unsafe { wide512($($arg),*) },
                    $crate::nn::simd::Isa::Avx2 => return unsafe { wide256($($arg),*) },
                    $crate::nn::simd::Isa::Portable => {}
                }
            }
            $body
        }
    };
}
pub(crate) use widest;

widest! {
    /// v = tanh(v) element by element: rpl-core's tanh, 32 elements at a time, four vectors' independent chains
    /// in one block for the out-of-order core to overlap (one vector per loop turn waits on its ~30 dependent
    /// operations; the 27 → 256 layer with its tanh ran 17% faster, `cargo bench -p rpl-train --bench
    /// gemm_shapes`, AMD EPYC, 2026-12-17).
    pub fn tanh(v: &mut [f32]) {
        let (arrays, rest) = v.as_chunks_mut::<32>();
        for c in arrays {
            for x in c.iter_mut() {
                *x = rpl_core::math::tanh(*x);
            }
        }
        rpl_core::math::tanh_in_place(rest);
    }
}

widest! {
    /// d = d ⊙ (1 − y²), the backward (and tangent) of y = tanh(z).
    pub fn tanh_grad(y: &[f32], d: &mut [f32]) {
        for (d, &y) in d.iter_mut().zip(y) {
            *d *= 1.0 - y * y;
        }
    }
}

widest! {
    /// s += each row of the row-major block `m` (rows of `s.len()` values), in f64, row by row.
    pub fn add_rows(m: &[f32], s: &mut [f64]) {
        for r in m.chunks_exact(s.len()) {
            for (a, &v) in s.iter_mut().zip(r) {
                *a += v as f64;
            }
        }
    }
}

widest! {
    /// [`rpl_core::lstm::forward`] of one row.
    pub fn lstm_forward(a: &mut [f32], c_prev: Option<&[f32]>, c: &mut [f32], tc: &mut [f32], h: &mut [f32]) {
        rpl_core::lstm::forward(a, c_prev, c, tc, h);
    }
}

widest! {
    /// [`rpl_core::lstm::backward`] of one row.
    pub fn lstm_backward(
        a: &[f32],
        tc: &[f32],
        c_prev: Option<&[f32]>,
        dh: &[f32],
        dc_next: &[f32],
        dz: &mut [f32],
        dc_to_prev: &mut [f32],
    ) {
        rpl_core::lstm::backward(a, tc, c_prev, dh, dc_next, dz, dc_to_prev);
    }
}

widest! {
    /// [`rpl_core::lstm::tangent`] of one row.
    pub fn lstm_tangent(a: &[f32], tc: &[f32], prev: Option<(&[f32], &[f32])>, dz: &[f32], dc: &mut [f32], dh: &mut [f32]) {
        rpl_core::lstm::tangent(a, tc, prev, dz, dc, dh);
    }
}

widest! {
    /// [`policy_step`] into `mu` (the form the macro compiles).
    pub fn policy_step_into(weights: &PolicyWeights, state: &mut LstmState, obs: &Observation, mu: &mut Action) {
        *mu = rpl_core::policy::step(weights, state, obs);
    }
}

/// [`rpl_core::policy::step`] (the robot's inference of one step: the mean action, the LSTM state advanced) in
/// the widest vector unit, with its bits, for the simulator's episodes. Its dense layers are matrix-vector
/// products over blocks of 64 outputs, which the baseline build runs 4 lanes wide.
pub fn policy_step(weights: &PolicyWeights, state: &mut LstmState, obs: &Observation) -> Action {
    let mut mu = Action::new(0.0, 0.0);
    policy_step_into(weights, state, obs, &mut mu);
    mu
}

/// Episodes stepped together by [`policy_steps`]: each weight row is read once for all of them.
pub const STEP_BATCH: usize = 4;

/// Outputs per block of [`dense_batch`]: with [`STEP_BATCH`] samples, 16 AVX-512 accumulators.
const BATCH_BLOCK: usize = 64;

/// rpl-core's `dense` (y = W x + b, `w` row-major by input) for `B` inputs at once: each output of each sample is
/// the same chain of additions in input order as rpl-core's (that order is the bits); only the weight row is
/// shared between the samples.
#[inline(always)]
fn dense_batch<const B: usize, const NIN: usize, const NOUT: usize>(
    w: &[f32],
    bias: &[f32],
    x: &[[f32; NIN]; B],
    y: &mut [[f32; NOUT]; B],
) {
    let (w, bias) = (&w[..NIN * NOUT], &bias[..NOUT]);
    let full = NOUT / BATCH_BLOCK * BATCH_BLOCK;
    for o0 in (0..full).step_by(BATCH_BLOCK) {
        let mut acc = [[0.0f32; BATCH_BLOCK]; B];
        for a in acc.iter_mut() {
            a.copy_from_slice(&bias[o0..o0 + BATCH_BLOCK]);
        }
        for k in 0..NIN {
            let row = &w[k * NOUT + o0..][..BATCH_BLOCK];
            for s in 0..B {
                let xk = x[s][k];
                for j in 0..BATCH_BLOCK {
                    acc[s][j] += row[j] * xk;
                }
            }
        }
        for s in 0..B {
            y[s][o0..o0 + BATCH_BLOCK].copy_from_slice(&acc[s]);
        }
    }
    for o in full..NOUT {
        for s in 0..B {
            let mut a = bias[o];
            for k in 0..NIN {
                a += w[k * NOUT + o] * x[s][k];
            }
            y[s][o] = a;
        }
    }
}

/// rpl-core's `policy::step_traced` for `B` episodes at once, each with the bits of its own step.
#[inline(always)]
fn steps_of<const B: usize>(weights: &PolicyWeights, states: &mut [LstmState], obs: &[Observation], mu: &mut [Action]) {
    use rpl_core::observation::OBS_DIM;
    use rpl_core::policy::{layout::*, ACT, GATES, H1, H2, LSTM};
    let mut x = [[0.0f32; OBS_DIM]; B];
    for s in 0..B {
        rpl_core::policy::normalise(weights.view(OBS_SHIFT), weights.view(OBS_SCALE), &obs[s].0, &mut x[s]);
    }
    let mut h1 = [[0.0f32; H1]; B];
    dense_batch(weights.view(W1), weights.view(B1), &x, &mut h1);
    let mut h2 = [[0.0f32; H2]; B];
    for s in 0..B {
        rpl_core::math::tanh_in_place(&mut h1[s]);
    }
    dense_batch(weights.view(W2), weights.view(B2), &h1, &mut h2);
    // [x; h_prev] for the LSTM: the 64 features first, then the 64 recurrent values.
    let mut xh = [[0.0f32; H2 + LSTM]; B];
    for s in 0..B {
        rpl_core::math::tanh_in_place(&mut h2[s]);
        xh[s][..H2].copy_from_slice(&h2[s]);
        xh[s][H2..].copy_from_slice(&states[s].h);
    }
    let mut z = [[0.0f32; GATES]; B];
    dense_batch(weights.view(W_LSTM), weights.view(B_LSTM), &xh, &mut z);
    let mut h = [[0.0f32; LSTM]; B];
    for s in 0..B {
        let (mut c, mut tc) = ([0.0f32; LSTM], [0.0f32; LSTM]);
        rpl_core::lstm::forward(&mut z[s], Some(&states[s].c), &mut c, &mut tc, &mut states[s].h);
        states[s].c = c;
        h[s] = states[s].h;
    }
    let mut out = [[0.0f32; ACT]; B];
    dense_batch(weights.view(W_HEAD), weights.view(B_HEAD), &h, &mut out);
    for s in 0..B {
        mu[s] = Action::new(out[s][0], out[s][1]);
    }
}

widest! {
    /// [`policy_steps`] in the form the macro compiles.
    pub fn policy_steps_into(weights: &PolicyWeights, states: &mut [LstmState], obs: &[Observation], mu: &mut [Action]) {
        let n = states.len().min(obs.len()).min(mu.len());
        let mut i = 0;
        while i + STEP_BATCH <= n {
            let r = i..i + STEP_BATCH;
            steps_of::<STEP_BATCH>(weights, &mut states[r.clone()], &obs[r.clone()], &mut mu[r]);
            i += STEP_BATCH;
        }
        while i < n {
            mu[i] = rpl_core::policy::step(weights, &mut states[i], &obs[i]);
            i += 1;
        }
    }
}

/// One policy step for each of several episodes (`states[i]`, `obs[i]` → `mu[i]`), with the bits of
/// [`rpl_core::policy::step`] for each: the rollouts' episodes stepped together, so that each weight is loaded
/// once for [`STEP_BATCH`] of them instead of once per episode.
pub fn policy_steps(weights: &PolicyWeights, states: &mut [LstmState], obs: &[Observation], mu: &mut [Action]) {
    assert!(
        states.len() == obs.len() && obs.len() == mu.len(),
        "one state, observation and action per episode"
    );
    policy_steps_into(weights, states, obs, mu);
}

#[cfg(test)]
mod tests {
    use super::*;
    use rpl_core::policy::{GATES, LSTM};

    /// Values over the ranges the networks see, and the edges: 0, ±1e-30, saturation, the clamp of exp.
    fn inputs(n: usize, seed: u32) -> Vec<f32> {
        let edges = [
            0.0, -0.0, 1e-30, -1e-30, 9.5, -9.5, 10.0, -10.0, 44.0, -44.0, 90.0, -90.0,
        ];
        (0..n)
            .map(|i| {
                if i < edges.len() {
                    edges[i]
                } else {
                    libm::sinf(0.731 * (i as f32 + seed as f32)) * 6.0
                }
            })
            .collect()
    }

    type CellForward = dyn Fn(&mut [f32], Option<&[f32]>, &mut [f32], &mut [f32], &mut [f32]);

    fn bits(v: &[f32]) -> Vec<u32> {
        v.iter().map(|x| x.to_bits()).collect()
    }

    // On a machine with AVX-512 or AVX2 these compare the wide versions with rpl-core's code compiled for the
    // baseline; on others both sides are the baseline.
    #[test]
    fn the_wide_kernels_give_the_bits_of_rpl_core() {
        let x = inputs(4099, 1);
        let mut ours = x.clone();
        tanh(&mut ours);
        let mut core = x.clone();
        rpl_core::math::tanh_in_place(&mut core);
        assert_eq!(bits(&ours), bits(&core));

        let y = inputs(4099, 2);
        let (mut d, mut want) = (x.clone(), x.clone());
        tanh_grad(&y, &mut d);
        for (w, &y) in want.iter_mut().zip(&y) {
            *w *= 1.0 - y * y;
        }
        assert_eq!(bits(&d), bits(&want));

        let m = inputs(64 * 33, 3);
        let mut s = vec![0.5f64; 64];
        add_rows(&m, &mut s);
        let mut want = vec![0.5f64; 64];
        for r in m.chunks_exact(64) {
            for (a, &v) in want.iter_mut().zip(r) {
                *a += v as f64;
            }
        }
        assert_eq!(s, want);

        for k in 0..8u32 {
            let z = inputs(GATES, 10 + k);
            let c_prev = inputs(LSTM, 20 + k);
            let prev = (k > 0).then_some(&c_prev[..]);
            let run = |f: &CellForward| {
                let (mut a, mut c, mut tc, mut h) = (z.clone(), vec![0.0; LSTM], vec![0.0; LSTM], vec![0.0; LSTM]);
                f(&mut a, prev, &mut c, &mut tc, &mut h);
                (a, c, tc, h)
            };
            let (a, c, tc, h) = run(&|a, p, c, tc, h| lstm_forward(a, p, c, tc, h));
            let want = run(&|a, p, c, tc, h| rpl_core::lstm::forward(a, p, c, tc, h));
            assert_eq!(
                (bits(&a), bits(&c), bits(&tc), bits(&h)),
                (bits(&want.0), bits(&want.1), bits(&want.2), bits(&want.3))
            );

            let (dh, dc_next) = (inputs(LSTM, 30 + k), inputs(LSTM, 40 + k));
            let (mut dz, mut out) = (vec![0.0; GATES], vec![0.0; LSTM]);
            lstm_backward(&a, &tc, prev, &dh, &dc_next, &mut dz, &mut out);
            let (mut dz_w, mut out_w) = (vec![0.0; GATES], vec![0.0; LSTM]);
            rpl_core::lstm::backward(&a, &tc, prev, &dh, &dc_next, &mut dz_w, &mut out_w);
            assert_eq!((bits(&dz), bits(&out)), (bits(&dz_w), bits(&out_w)));

            let dc_prev = inputs(LSTM, 50 + k);
            let tprev = prev.map(|p| (p, &dc_prev[..]));
            let (mut dc, mut dhh) = (vec![0.0; LSTM], vec![0.0; LSTM]);
            lstm_tangent(&a, &tc, tprev, &dz, &mut dc, &mut dhh);
            let (mut dc_w, mut dh_w) = (vec![0.0; LSTM], vec![0.0; LSTM]);
            rpl_core::lstm::tangent(&a, &tc, tprev, &dz, &mut dc_w, &mut dh_w);
            assert_eq!((bits(&dc), bits(&dhh)), (bits(&dc_w), bits(&dh_w)));
        }
    }

    /// A trained-looking network: the initialisation (seed `init`) with every weight moved by `inputs(.., noise)`.
    fn trained_looking(layout: rpl_core::observation::Layout, init: u64, noise: u32) -> Box<PolicyWeights> {
        let mut w = Box::new(PolicyWeights::zeroed());
        let theta = crate::nn::init::init_policy(&rpl_core::Params::PAPER, init, layout);
        let noise = inputs(theta.len(), noise);
        for ((v, &t), &r) in w.flat.iter_mut().zip(&theta).zip(&noise) {
            *v = t + 0.02 * r;
        }
        w
    }

    // Episodes stepped together (full batches and a remainder) give each episode rpl-core's own bits.
    #[test]
    fn policy_steps_together_give_each_episode_the_bits_of_rpl_core() {
        use rpl_core::observation::{Layout, OBS_DIM};
        for layout in [Layout::Paper, Layout::Motion] {
            let w = trained_looking(layout, 11, 5);
            let n = 2 * STEP_BATCH + 3;
            let mut ours = vec![LstmState::ZERO; n];
            let mut core = vec![LstmState::ZERO; n];
            let mut mu = vec![Action::new(0.0, 0.0); n];
            for step in 0..100 {
                let obs: Vec<Observation> = (0..n)
                    .map(|e| {
                        let o = inputs(OBS_DIM, 1000 + 37 * e as u32 + step);
                        Observation(core::array::from_fn(|k| o[k] * 0.5))
                    })
                    .collect();
                policy_steps(&w, &mut ours, &obs, &mut mu);
                for e in 0..n {
                    let want = rpl_core::policy::step(&w, &mut core[e], &obs[e]);
                    assert_eq!(
                        (mu[e].v_t.to_bits(), mu[e].v_r.to_bits()),
                        (want.v_t.to_bits(), want.v_r.to_bits()),
                        "episode {e}, step {step}"
                    );
                    assert_eq!(
                        (bits(&ours[e].h), bits(&ours[e].c)),
                        (bits(&core[e].h), bits(&core[e].c))
                    );
                }
            }
        }
    }

    // A trained-looking network (the initialisation with every weight moved) stepped through episodes of
    // varied observations: the wide step and rpl-core's baseline step agree bit for bit, action and state.
    #[test]
    fn the_wide_policy_step_gives_the_bits_of_rpl_core() {
        use rpl_core::observation::{Layout, OBS_DIM};
        for layout in [Layout::Paper, Layout::Motion] {
            let w = trained_looking(layout, 7, 9);
            let (mut ours, mut core) = (LstmState::ZERO, LstmState::ZERO);
            for step in 0..300 {
                let o = inputs(OBS_DIM, 1000 + step);
                let obs = Observation(core::array::from_fn(|k| o[k] * 0.5));
                let mu = policy_step(&w, &mut ours, &obs);
                let want = rpl_core::policy::step(&w, &mut core, &obs);
                assert_eq!(
                    (mu.v_t.to_bits(), mu.v_r.to_bits()),
                    (want.v_t.to_bits(), want.v_r.to_bits())
                );
                assert_eq!((bits(&ours.h), bits(&ours.c)), (bits(&core.h), bits(&core.c)));
            }
        }
    }
}
