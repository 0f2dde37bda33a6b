//! Fixed-point inference of the policy, for controllers without an FPU (the Kobuki's Cortex-M3 class): the
//! same network as [`crate::policy`], in integers.
//!
//! # Number formats
//! - Weights: i16 with one power-of-two exponent per output row ("Q15 per row"): w ≈ q · 2^(e−15), e the
//!   smallest integer with max |w_row| · 2^(15−e) ≤ 32767, so each row uses the full 16 bits.
//! - Biases: i32 in Q16 (resolution 1.5e-5, range ±32768).
//! - The normalised observation: i32 in Q12 (resolution 2.4e-4, saturating at ±4096).
//! - Every activation after a tanh or a sigmoid, and the LSTM's h: i32 in Q15 (1.0 = 32768); the LSTM's
//!   cell c: i32 in Q15 (it may exceed 1).
//! - Sums: i64 accumulators (the Cortex-M3's SMLAL); no sum can overflow, so the order of summation does not
//!   matter and every target gives the same bits.
//! - tanh and σ: a table of tanh on [0, 8] every 1/64 (513 entries, Q15, built at compile time) with linear
//!   interpolation, argument in Q12; σ(x) = (1 + tanh(x/2)) / 2. Within 4.7e-5 of tanh and 3.9e-5 of σ
//!   (1.5 least significant bits; the tests sweep every argument in ±9.8).
//! - The observation's normalisation (21 values) and the head's conversion back to (v_T, v_R) are in f32
//!   (IEEE 754 on every target: soft-float on the Cortex-M3 gives the host's bits).
//!
//! Weights are stored output-major (each output's inputs contiguous), so an output is one run of
//! multiply-accumulates into a register on the microcontroller.

use crate::kinematics::Action;
use crate::observation::{Observation, OBS_DIM};
use crate::policy::{layout, normalise, Inference, PolicyWeights, ACT, GATES, H1, H2, LSTM};

/// Fraction bits of the normalised observation.
pub const Q_IN: i32 = 12;
/// Fraction bits of activations and of the LSTM state.
pub const Q_ACT: i32 = 15;
/// Fraction bits of biases.
pub const Q_BIAS: i32 = 16;
/// Fraction bits of the tanh table's argument.
const Q_ARG: i32 = 12;

/// One dense layer: `n_out` rows of `n_in` weights (output-major), a per-row exponent, and biases.
#[derive(Clone, PartialEq, Eq, Debug)]
pub struct QLayer<const N_IN: usize, const N_OUT: usize, const N_W: usize> {
    pub w: [i16; N_W],
    pub exp: [i8; N_OUT],
    pub b: [i32; N_OUT],
}

/// The policy's parameters in fixed point (see the module docs).
#[derive(Clone, PartialEq, Debug)]
pub struct Q15Weights {
    /// The observation normalisation, as in the f32 policy: x = (o − shift) · scale.
    pub obs_shift: [f32; OBS_DIM],
    pub obs_scale: [f32; OBS_DIM],
    pub l1: QLayer<OBS_DIM, H1, { OBS_DIM * H1 }>,
    pub l2: QLayer<H1, H2, { H1 * H2 }>,
    pub lstm: QLayer<{ H2 + LSTM }, GATES, { (H2 + LSTM) * GATES }>,
    pub head: QLayer<LSTM, ACT, { LSTM * ACT }>,
}

/// The LSTM's memory in fixed point (Q15); zero at the start of an episode.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct Q15State {
    pub h: [i32; LSTM],
    pub c: [i32; LSTM],
}

impl Q15State {
    pub const ZERO: Q15State = Q15State {
        h: [0; LSTM],
        c: [0; LSTM],
    };
}

impl Default for Q15State {
    fn default() -> Self {
        Q15State::ZERO
    }
}

/// `x · 2^k` for an f32 and a small integer k, exactly (a power of two is exact in f32 for |k| ≤ 126).
fn scaled(x: f32, k: i32) -> f32 {
    x * f32::from_bits(((k.clamp(-126, 127) + 127) as u32) << 23)
}

/// Rounds half away from zero and saturates to [lo, hi].
fn round_sat(v: f32, lo: i32, hi: i32) -> i32 {
    if v.is_nan() {
        return 0;
    }
    let r = if v >= 0.0 { v + 0.5 } else { v - 0.5 };
    // `as` truncates toward zero and saturates.
    (r as i32).clamp(lo, hi)
}

/// `v · 2^-s`, rounded to nearest (half up), for s of either sign.
#[inline(always)]
fn shift_round(v: i64, s: i32) -> i64 {
    if s > 0 {
        (v + (1i64 << (s - 1))) >> s
    } else {
        v << (-s)
    }
}

impl<const N_IN: usize, const N_OUT: usize, const N_W: usize> QLayer<N_IN, N_OUT, N_W> {
    /// Quantises an input-major f32 layer (rpl-core's layout).
    fn quantize(w: &[f32], b: &[f32]) -> Self {
        let mut out = QLayer {
            w: [0; N_W],
            exp: [0; N_OUT],
            b: [0; N_OUT],
        };
        for o in 0..N_OUT {
            let max = (0..N_IN).map(|k| w[k * N_OUT + o].abs()).fold(0.0f32, f32::max);
            // The smallest exponent whose scale keeps the row's largest weight within i16 (rows of zeros: -16).
            let mut e: i32 = -16;
            while e < 24 && scaled(max, 15 - e) > 32767.0 {
                e += 1;
            }
            out.exp[o] = e as i8;
            for k in 0..N_IN {
                out.w[o * N_IN + k] = round_sat(scaled(w[k * N_OUT + o], 15 - e), -32767, 32767) as i16;
            }
            out.b[o] = round_sat(scaled(b[o], Q_BIAS), i32::MIN + 1, i32::MAX);
        }
        out
    }

    /// Output `o`'s sum `b[o] + Σ_k w[o][k] · x[k]` with `x` in Q`q_in`: the accumulator and its fraction
    /// bits (15 − e_o + q_in).
    #[inline(always)]
    fn accumulate(&self, o: usize, x: &[i32; N_IN], q_in: i32) -> (i64, i32) {
        let frac = 15 - self.exp[o] as i32 + q_in;
        let row = &self.w[o * N_IN..(o + 1) * N_IN];
        let mut acc = shift_round(self.b[o] as i64, Q_BIAS - frac);
        for (&w, &xk) in row.iter().zip(x.iter()) {
            acc += w as i64 * xk as i64;
        }
        (acc, frac)
    }

    /// Every output's sum shifted to Q`q_out`.
    #[inline(always)]
    fn forward(&self, x: &[i32; N_IN], q_in: i32, q_out: i32, y: &mut [i32; N_OUT]) {
        for o in 0..N_OUT {
            let (acc, frac) = self.accumulate(o, x, q_in);
            y[o] = shift_round(acc, frac - q_out).clamp(i32::MIN as i64, i32::MAX as i64) as i32;
        }
    }
}

impl Q15Weights {
    /// The fixed-point version of `w`.
    pub fn quantize(w: &PolicyWeights) -> Self {
        use layout::*;
        let mut obs_shift = [0.0; OBS_DIM];
        let mut obs_scale = [0.0; OBS_DIM];
        obs_shift.copy_from_slice(w.view(OBS_SHIFT));
        obs_scale.copy_from_slice(w.view(OBS_SCALE));
        Q15Weights {
            obs_shift,
            obs_scale,
            l1: QLayer::quantize(w.view(W1), w.view(B1)),
            l2: QLayer::quantize(w.view(W2), w.view(B2)),
            lstm: QLayer::quantize(w.view(W_LSTM), w.view(B_LSTM)),
            head: QLayer::quantize(w.view(W_HEAD), w.view(B_HEAD)),
        }
    }
}

/// tanh(i/64) in Q15 for i = 0..=512, rounded, at most 32767.
const TANH_TABLE: [i16; 513] = {
    let mut t = [0i16; 513];
    let mut i = 0;
    while i < 513 {
        let v = const_tanh(i as f64 / 64.0) * 32768.0 + 0.5;
        t[i] = if v >= 32767.0 { 32767 } else { v as i16 };
        i += 1;
    }
    t
};

/// tanh for the table, evaluated by the compiler: e^(2x) by a Taylor series on 2x/256, squared 8 times.
const fn const_tanh(x: f64) -> f64 {
    let r = 2.0 * x / 256.0;
    let (mut term, mut sum, mut n) = (1.0f64, 1.0f64, 1);
    while n < 16 {
        term = term * r / n as f64;
        sum += term;
        n += 1;
    }
    let mut k = 0;
    while k < 8 {
        sum *= sum;
        k += 1;
    }
    (sum - 1.0) / (sum + 1.0)
}

/// tanh in Q15 of an argument with `6 + s` fraction bits: the table steps are 2^s argument units apart.
#[inline(always)]
fn tanh_table(x: i32, s: u32) -> i32 {
    let a = x.unsigned_abs();
    let i = (a >> s) as usize;
    let y = if i >= 512 {
        32767
    } else {
        let (lo, hi) = (TANH_TABLE[i] as i32, TANH_TABLE[i + 1] as i32);
        lo + (((hi - lo) * (a & ((1 << s) - 1)) as i32 + (1 << (s - 1))) >> s)
    };
    if x < 0 {
        -y
    } else {
        y
    }
}

/// tanh of a Q12 argument, in Q15.
#[inline(always)]
pub fn tanh_q(x: i32) -> i32 {
    tanh_table(x, 6)
}

/// The logistic function of a Q12 argument, in Q15: (1 + tanh(x/2)) / 2, with x/2 read as the same integer
/// in Q13 (no bit lost halving it).
#[inline(always)]
pub fn sigmoid_q(x: i32) -> i32 {
    (32768 + tanh_table(x, 7)) >> 1
}

const _: () = assert!(Q_ARG == 12 && Q_ACT == 15);

impl Inference for Q15Weights {
    type State = Q15State;
    fn step(&self, state: &mut Q15State, obs: &Observation) -> Action {
        step(self, state, obs)
    }
}

/// One policy step in fixed point: the mean action μ for `obs`, advancing `state`.
pub fn step(w: &Q15Weights, state: &mut Q15State, obs: &Observation) -> Action {
    let mut normalised = [0.0f32; OBS_DIM];
    normalise(&w.obs_shift, &w.obs_scale, &obs.0, &mut normalised);
    let lim = 1 << (Q_IN + 12);
    let x = normalised.map(|v| round_sat(scaled(v, Q_IN), -lim, lim));
    let mut h1 = [0i32; H1];
    w.l1.forward(&x, Q_IN, Q_ARG, &mut h1);
    for v in h1.iter_mut() {
        *v = tanh_q(*v);
    }
    let mut xh = [0i32; H2 + LSTM];
    let mut h2 = [0i32; H2];
    w.l2.forward(&h1, Q_ACT, Q_ARG, &mut h2);
    for (d, v) in xh[..H2].iter_mut().zip(h2) {
        *d = tanh_q(v);
    }
    xh[H2..].copy_from_slice(&state.h);
    let mut z = [0i32; GATES];
    w.lstm.forward(&xh, Q_ACT, Q_ARG, &mut z);
    for u in 0..LSTM {
        let i = sigmoid_q(z[u]) as i64;
        let f = sigmoid_q(z[LSTM + u]) as i64;
        let g = tanh_q(z[2 * LSTM + u]) as i64;
        let o = sigmoid_q(z[3 * LSTM + u]) as i64;
        let c = shift_round(f * state.c[u] as i64 + i * g, Q_ACT).clamp(-(1 << 30), 1 << 30) as i32;
        state.c[u] = c;
        let tc = tanh_q(c >> (Q_ACT - Q_ARG)) as i64;
        state.h[u] = shift_round(o * tc, Q_ACT) as i32;
    }
    // The head straight from its accumulator to f32: μ = acc · 2^-(15 − e + 15).
    let mut mu = [0.0f32; ACT];
    for o in 0..ACT {
        let (acc, frac) = w.head.accumulate(o, &state.h, Q_ACT);
        mu[o] = scaled(acc as f32, -frac);
    }
    Action::new(mu[0], mu[1])
}

#[cfg(test)]
mod tests {
    use super::*;
    extern crate std;
    use std::boxed::Box;

    #[test]
    fn the_tanh_table_and_interpolation_are_within_their_bound() {
        for (i, &t) in TANH_TABLE.iter().enumerate() {
            let exact = libm::tanh(i as f64 / 64.0) * 32768.0;
            assert!(
                (t as f64 - exact).abs() <= 0.5 + 1e-9 || t == 32767,
                "entry {i}: {t} vs {exact}"
            );
        }
        let (mut worst_t, mut worst_s) = (0.0f64, 0.0f64);
        for a in -40_000i32..40_000 {
            let y = tanh_q(a) as f64 / 32768.0;
            worst_t = worst_t.max((y - libm::tanh(a as f64 / 4096.0)).abs());
            let s = sigmoid_q(a) as f64 / 32768.0;
            worst_s = worst_s.max((s - 1.0 / (1.0 + libm::exp(-(a as f64) / 4096.0))).abs());
        }
        std::println!("worst tanh error {worst_t:.2e}, sigmoid {worst_s:.2e}");
        assert!(worst_t < 5e-5 && worst_s < 5e-5, "tanh {worst_t}, σ {worst_s}");
    }

    #[test]
    fn quantized_weights_are_within_half_a_step_of_the_floats() {
        let w = Box::new(PolicyWeights::pseudorandom(3, 1.0));
        let q = Box::new(Q15Weights::quantize(&w));
        let f = w.view(layout::W2);
        for o in 0..H2 {
            let step = libm::ldexpf(1.0, q.l2.exp[o] as i32 - 15);
            let row_max = (0..H1).map(|k| f[k * H2 + o].abs()).fold(0.0, f32::max);
            // The row's exponent is the tightest: one less would overflow i16.
            assert!(row_max <= 32767.0 * step && row_max > 32767.0 * step / 2.0, "row {o}");
            for k in 0..H1 {
                let back = q.l2.w[o * H1 + k] as f32 * step;
                assert!((back - f[k * H2 + o]).abs() <= step / 2.0 + 1e-12);
            }
        }
    }

    #[test]
    fn a_step_is_close_to_the_float_policys() {
        let w = Box::new(PolicyWeights::pseudorandom(5, 1.0));
        let q = Box::new(Q15Weights::quantize(&w));
        let (mut sf, mut sq) = (crate::policy::LstmState::ZERO, Q15State::ZERO);
        let mut worst = 0.0f32;
        for t in 0..200 {
            let obs = Observation(core::array::from_fn(|k| libm::sinf(t as f32 * 0.1 + k as f32) * 2.0));
            let a = crate::policy::step(&w, &mut sf, &obs);
            let b = step(&q, &mut sq, &obs);
            worst = worst.max((a.v_t - b.v_t).abs()).max((a.v_r - b.v_r).abs());
        }
        assert!(worst < 2e-3, "{worst}");
    }

    #[test]
    fn zero_weights_give_zero() {
        let q = Box::new(Q15Weights::quantize(&PolicyWeights::zeroed()));
        let mut s = Q15State::ZERO;
        assert_eq!(step(&q, &mut s, &Observation([1.0; OBS_DIM])), Action::new(0.0, 0.0));
        assert_eq!(s, Q15State::ZERO);
    }
}
