//! The trainer's element-wise kernels and the choice of vector unit ([`Isa`]) they and the matrix products
//! run on: each kernel is compiled for AVX-512, for AVX2 + FMA and for the baseline x86_64, and the widest the
//! CPU has is chosen at run time.
//!
//! Each kernel is rpl-core's own code (its tanh, sigmoid and LSTM cell, inlined into every version), so the
//! wider versions only run more lanes of the same IEEE operations in the same order: no reassociation, and no
//! fused multiply-add (Rust never contracts `a * b + c` on its own). Every version therefore gives the bits
//! of the baseline, which are the robot's (tested below against rpl-core called directly).
//!
//! Until session 12 the `multiversion` crate chose the version; it deliberately skips AVX-512 on CPUs where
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
                match Isa::best() {
                    // SAFETY: Isa::best() names a version only when the CPU has its features.
                    Isa::Avx512 => return unsafe { wide512($($arg),*) },
                    Isa::Avx2 => return unsafe { wide256($($arg),*) },
                    Isa::Portable => {}
                }
            }
            $body
        }
    };
}

widest! {
    /// v = tanh(v) element by element.
    pub fn tanh(v: &mut [f32]) {
        rpl_core::math::tanh_in_place(v);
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

    // A trained-looking network (the initialisation with every weight moved) stepped through episodes of
    // varied observations: the wide step and rpl-core's baseline step agree bit for bit, action and state.
    #[test]
    fn the_wide_policy_step_gives_the_bits_of_rpl_core() {
        use rpl_core::observation::{Layout, OBS_DIM};
        for layout in [Layout::Paper, Layout::Motion] {
            let mut w = Box::new(PolicyWeights::zeroed());
            let theta = crate::nn::init::init_policy(&rpl_core::Params::PAPER, 7, layout);
            let noise = inputs(theta.len(), 9);
            for ((v, &t), &r) in w.flat.iter_mut().zip(&theta).zip(&noise) {
                *v = t + 0.02 * r;
            }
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
