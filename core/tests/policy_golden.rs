//! Golden vectors of the policy step: a fixed pseudo-random network run over a fixed observation sequence.
//!
//! Two checks: an independent f64 implementation of the network (written from the layout docs, with libm's
//! f64 exp and tanh) agrees to 1e-4, and the exact output bits match the ones recorded when this test was
//! written, so any change of summation order, activation or layout shows up. The same bits are expected on
//! every target (tools runs this network on a Cortex-M3 under qemu).
use rpl_core::observation::{Observation, OBS_DIM};
use rpl_core::policy::{self, layout, LstmState, PolicyWeights, ACT, H1, H2, LSTM};

fn observation(t: usize) -> Observation {
    Observation(core::array::from_fn(|k| {
        let v = ((t * 31 + k * 17) % 29) as f32 / 7.0 - 2.0;
        if k % 2 == 1 {
            v * 0.7
        } else {
            v.abs()
        }
    }))
}

struct Reference {
    h: Vec<f64>,
    c: Vec<f64>,
}

fn dense_f64(w: &[f32], b: &[f32], x: &[f64], n: usize) -> Vec<f64> {
    (0..n)
        .map(|o| b[o] as f64 + (0..x.len()).map(|k| w[k * n + o] as f64 * x[k]).sum::<f64>())
        .collect()
}

impl Reference {
    fn step(&mut self, w: &PolicyWeights, obs: &Observation) -> [f64; 2] {
        let v = |r: core::ops::Range<usize>| &w.flat[r];
        let shift = v(layout::OBS_SHIFT);
        let scale = v(layout::OBS_SCALE);
        let x: Vec<f64> = (0..OBS_DIM)
            .map(|k| (obs.0[k] as f64 - shift[k] as f64) * scale[k] as f64)
            .collect();
        let h1: Vec<f64> = dense_f64(v(layout::W1), v(layout::B1), &x, H1)
            .into_iter()
            .map(f64::tanh)
            .collect();
        let mut xh: Vec<f64> = dense_f64(v(layout::W2), v(layout::B2), &h1, H2)
            .into_iter()
            .map(f64::tanh)
            .collect();
        xh.extend_from_slice(&self.h);
        let z = dense_f64(v(layout::W_LSTM), v(layout::B_LSTM), &xh, 4 * LSTM);
        let sig = |x: f64| 1.0 / (1.0 + (-x).exp());
        for u in 0..LSTM {
            let (i, f, g, o) = (
                sig(z[u]),
                sig(z[LSTM + u]),
                z[2 * LSTM + u].tanh(),
                sig(z[3 * LSTM + u]),
            );
            self.c[u] = f * self.c[u] + i * g;
            self.h[u] = o * self.c[u].tanh();
        }
        let mu = dense_f64(v(layout::W_HEAD), v(layout::B_HEAD), &self.h, ACT);
        [mu[0], mu[1]]
    }
}

/// The bits of (v_T, v_R) at steps 0, 5, 10, 15, recorded from this implementation (re-recorded when the
/// input grew from 21 to 27 values for the motion layout: the pseudo-random weights of a larger network differ).
const GOLDEN: [(u32, u32); 4] = [
    (0x3e28fdb0, 0x3e1f7a4f),
    (0x3e6a7c79, 0x3e839f34),
    (0x3e089a03, 0x3dc9acd4),
    (0x3e0fdcf1, 0x3e335222),
];

#[test]
fn the_policy_step_matches_an_f64_reference_and_its_golden_bits() {
    let mut w = Box::new(PolicyWeights::pseudorandom(2024, 1.5));
    // A non-trivial normalisation, so that part of the layout is exercised too.
    for k in 0..OBS_DIM {
        w.flat[layout::OBS_SHIFT][k] = 0.1 * k as f32;
        w.flat[layout::OBS_SCALE][k] = 1.0 / (1.0 + 0.05 * k as f32);
    }
    let mut state = LstmState::ZERO;
    let mut reference = Reference {
        h: vec![0.0; LSTM],
        c: vec![0.0; LSTM],
    };
    let mut got = Vec::new();
    for t in 0..20 {
        let obs = observation(t);
        let a = policy::step(&w, &mut state, &obs);
        let r = reference.step(&w, &obs);
        assert!(
            (a.v_t as f64 - r[0]).abs() < 1e-4 && (a.v_r as f64 - r[1]).abs() < 1e-4,
            "step {t}: {a:?} vs {r:?}"
        );
        if t % 5 == 0 {
            got.push((a.v_t.to_bits(), a.v_r.to_bits()));
        }
    }
    // The network must not be degenerate for this to mean anything.
    assert!(got.iter().any(|&(a, b)| a != got[0].0 || b != got[0].1));
    assert_eq!(got, GOLDEN, "golden bits changed: {got:#010x?}");
}
