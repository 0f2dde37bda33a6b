//! The policy network's inference (Fig. 3, Sec. V): observation normalisation, a feature MLP
//! 27 → 256 → 64 (tanh), an LSTM of 64 units, and a linear head to the Gaussian's mean μ = (v_T, v_R).
//! The input is [`crate::observation::OBS_DIM`] wide, the motion layout's; a paper-layout policy (Eq. 11's
//! 21 values) has zero normalisation scale and zero first-layer weights on the 6 motion inputs, which makes it
//! the paper's 21-input network.
//! σ is not a weight: the trainer samples around μ with its σ, evaluation and the robot use μ itself.
//!
//! # Weight layout
//! All 56,824 parameters live in one flat `[f32; N_PARAMS]` with named views ([`layout`]), in this order:
//!
//! | view | shape | meaning |
//! |---|---|---|
//! | `obs_shift`, `obs_scale` | 27, 27 | x = (o - shift) · scale, per observation slot |
//! | `w1`, `b1` | 27×256, 256 | first tanh layer |
//! | `w2`, `b2` | 256×64, 64 | second tanh layer |
//! | `w_lstm`, `b_lstm` | (64+64)×256, 256 | LSTM gates from [x; h_prev] |
//! | `w_head`, `b_head` | 64×2, 2 | mean μ from h |
//!
//! Matrices are stored input-major: the weight from input k to output o of a layer with n outputs is at
//! `w[k·n + o]`. Every output is summed in one fixed order, bias first and then inputs k = 0, 1, 2, ...,
//! which fixes its bits on every target; input-major storage lets the host vectorise across outputs without
//! changing that order.
//!
//! # LSTM
//! The 256 gate pre-activations are 4 blocks of 64 in the order **i, f, g, o** (input, forget, cell
//! candidate, output; PyTorch's order), z = b_lstm + W_lstm [x; h_prev] with the 64 inputs x before the
//! 64 recurrent h_prev; then i = σ(z_i), f = σ(z_f), g = tanh(z_g), o = σ(z_o), c = f·c_prev + i·g,
//! h = o·tanh(c). One bias per gate (PyTorch's b_ih + b_hh folded into one).
//!
//! A step allocates nothing: its scratch (about 1.7 KiB) is on the stack, the caller holds the LSTM state,
//! and the weights are borrowed (`&'static` when baked into flash).

use crate::kinematics::Action;
use crate::math::tanh_in_place;
use crate::observation::{Observation, OBS_DIM};

/// Width of the first feature layer.
pub const H1: usize = 256;
/// Width of the second feature layer.
pub const H2: usize = 64;
/// LSTM units.
pub const LSTM: usize = 64;
/// Outputs of the head: the mean (v_T, v_R).
pub const ACT: usize = 2;
/// LSTM gate pre-activations (4 gates).
pub const GATES: usize = 4 * LSTM;

/// Offsets and lengths of the named views into the flat parameter vector.
pub mod layout {
    use super::*;
    use core::ops::Range;

    const fn next(r: Range<usize>, len: usize) -> Range<usize> {
        r.end..r.end + len
    }

    pub const OBS_SHIFT: Range<usize> = 0..OBS_DIM;
    pub const OBS_SCALE: Range<usize> = next(OBS_SHIFT, OBS_DIM);
    pub const W1: Range<usize> = next(OBS_SCALE, OBS_DIM * H1);
    pub const B1: Range<usize> = next(W1, H1);
    pub const W2: Range<usize> = next(B1, H1 * H2);
    pub const B2: Range<usize> = next(W2, H2);
    pub const W_LSTM: Range<usize> = next(B2, (H2 + LSTM) * GATES);
    pub const B_LSTM: Range<usize> = next(W_LSTM, GATES);
    pub const W_HEAD: Range<usize> = next(B_LSTM, LSTM * ACT);
    pub const B_HEAD: Range<usize> = next(W_HEAD, ACT);
    /// The number of parameters.
    pub const N_PARAMS: usize = B_HEAD.end;
}

pub use layout::N_PARAMS;

/// The policy's parameters, one flat vector (see the module docs for the layout).
#[derive(Clone, PartialEq)]
#[repr(C)]
pub struct PolicyWeights {
    pub flat: [f32; N_PARAMS],
}

impl core::fmt::Debug for PolicyWeights {
    fn fmt(&self, f: &mut core::fmt::Formatter<'_>) -> core::fmt::Result {
        write!(f, "PolicyWeights({N_PARAMS} parameters)")
    }
}

impl PolicyWeights {
    /// All zero, with the identity normalisation (shift 0, scale 1).
    pub fn zeroed() -> Self {
        let mut w = PolicyWeights { flat: [0.0; N_PARAMS] };
        w.flat[layout::OBS_SCALE].fill(1.0);
        w
    }

    /// Deterministic pseudo-random weights, uniform in [-scale, scale) per layer fan-in (scale / sqrt(fan-in)),
    /// identity normalisation: for tests, golden vectors and benchmarks, not for training.
    pub fn pseudorandom(seed: u64, scale: f32) -> Self {
        use layout::*;
        let mut w = PolicyWeights::zeroed();
        let mut state = seed;
        let mut next = move || {
            // splitmix64
            state = state.wrapping_add(0x9E37_79B9_7F4A_7C15);
            let mut z = state;
            z = (z ^ (z >> 30)).wrapping_mul(0xBF58_476D_1CE4_E5B9);
            z = (z ^ (z >> 27)).wrapping_mul(0x94D0_49BB_1331_11EB);
            z ^= z >> 31;
            ((z >> 40) as f32 / (1u64 << 24) as f32) * 2.0 - 1.0
        };
        for (r, fan_in) in [
            (W1, OBS_DIM),
            (B1, OBS_DIM),
            (W2, H1),
            (B2, H1),
            (W_LSTM, H2 + LSTM),
            (B_LSTM, H2 + LSTM),
            (W_HEAD, LSTM),
            (B_HEAD, LSTM),
        ] {
            let s = scale / crate::math::sqrt(fan_in as f32);
            for v in w.view_mut(r) {
                *v = next() * s;
            }
        }
        w
    }

    pub fn view(&self, r: core::ops::Range<usize>) -> &[f32] {
        &self.flat[r]
    }

    pub fn view_mut(&mut self, r: core::ops::Range<usize>) -> &mut [f32] {
        &mut self.flat[r]
    }
}

/// The LSTM's memory, held by the caller from step to step; zero at the start of an episode.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct LstmState {
    pub h: [f32; LSTM],
    pub c: [f32; LSTM],
}

impl LstmState {
    pub const ZERO: LstmState = LstmState {
        h: [0.0; LSTM],
        c: [0.0; LSTM],
    };
}

impl Default for LstmState {
    fn default() -> Self {
        LstmState::ZERO
    }
}

/// Outputs per block of the dense kernel. Each output's sum is one chain of additions in k order (that order is
/// the bits), so a block is as many independent chains: 64 are four 16-lane AVX-512 registers (eight AVX2
/// ones), enough to hide the adder's latency, where 16 left one register waiting on itself.
const BLOCK: usize = 64;

/// `y[o] = b[o] + Σ_k x[k] · w[k·n + o]` with `n = y.len()`, summed bias first then k ascending for every o.
/// `w` is input-major (x.len() × n), `b` has n entries.
#[inline(always)]
pub fn dense(w: &[f32], b: &[f32], x: &[f32], y: &mut [f32]) {
    let n = y.len();
    debug_assert!(w.len() == x.len() * n && b.len() == n);
    let full = n / BLOCK * BLOCK;
    for o0 in (0..full).step_by(BLOCK) {
        let mut acc = [0.0f32; BLOCK];
        acc.copy_from_slice(&b[o0..o0 + BLOCK]);
        for (k, &xk) in x.iter().enumerate() {
            let row = &w[k * n + o0..k * n + o0 + BLOCK];
            for j in 0..BLOCK {
                acc[j] += row[j] * xk;
            }
        }
        y[o0..o0 + BLOCK].copy_from_slice(&acc);
    }
    for o in full..n {
        let mut acc = b[o];
        for (k, &xk) in x.iter().enumerate() {
            acc += w[k * n + o] * xk;
        }
        y[o] = acc;
    }
}

/// The policy's fixed input normalisation x = (o − shift)·scale, with the shift and scale its weights carry (set
/// at initialisation, never trained). The one definition: the step, the Q15 step, the trainer's batch forward
/// pass and the value network's inputs all call it.
#[inline(always)]
pub fn normalise(shift: &[f32], scale: &[f32], o: &[f32], x: &mut [f32]) {
    for k in 0..OBS_DIM {
        x[k] = (o[k] - shift[k]) * scale[k];
    }
}

/// A policy in some number format that can be stepped: the f32 [`PolicyWeights`], or the fixed-point weights of
/// the `q15` module (which implements it there: `q15` builds on this module, never the other way). A baked policy
/// is one of them, so code that steps `baked::POLICY` through this trait runs whichever format was baked.
pub trait Inference {
    /// The recurrent state, zero (`Default`) at the start of an episode.
    type State: Copy + Default;
    /// One step: the mean action for `obs`, advancing `state`.
    fn step(&self, state: &mut Self::State, obs: &Observation) -> Action;
}

impl Inference for PolicyWeights {
    type State = LstmState;
    fn step(&self, state: &mut LstmState, obs: &Observation) -> Action {
        step(self, state, obs)
    }
}

/// The intermediate values of one step, for inspection and for checking the trainer's forward pass.
#[derive(Clone, Copy, Debug)]
pub struct StepTrace {
    pub input: [f32; OBS_DIM],
    pub h1: [f32; H1],
    pub h2: [f32; H2],
    pub gates: [f32; GATES],
}

/// One policy step: the mean action μ (not clamped; see [`Action::clamped`]) for observation `obs`,
/// advancing `state`.
#[inline(always)]
pub fn step(weights: &PolicyWeights, state: &mut LstmState, obs: &Observation) -> Action {
    step_traced(weights, state, obs, None)
}

/// [`step`], optionally recording the intermediate values.
// Always inlined (as are dense and normalise) so that a caller compiled for a wider vector unit, the trainer's
// `nn::simd::policy_step`, runs the same operations in it; the bits do not change.
#[inline(always)]
pub fn step_traced(
    weights: &PolicyWeights,
    state: &mut LstmState,
    obs: &Observation,
    trace: Option<&mut StepTrace>,
) -> Action {
    use layout::*;
    let mut x = [0.0f32; OBS_DIM];
    normalise(weights.view(OBS_SHIFT), weights.view(OBS_SCALE), &obs.0, &mut x);

    let mut h1 = [0.0f32; H1];
    dense(weights.view(W1), weights.view(B1), &x, &mut h1);
    tanh_in_place(&mut h1);

    // [x; h_prev] for the LSTM: the 64 features first, then the 64 recurrent values.
    let mut xh = [0.0f32; H2 + LSTM];
    dense(weights.view(W2), weights.view(B2), &h1, &mut xh[..H2]);
    tanh_in_place(&mut xh[..H2]);
    xh[H2..].copy_from_slice(&state.h);

    let mut z = [0.0f32; GATES];
    dense(weights.view(W_LSTM), weights.view(B_LSTM), &xh, &mut z);
    let mut a = z;
    let (mut c, mut tc) = ([0.0f32; LSTM], [0.0f32; LSTM]);
    crate::lstm::forward(&mut a, Some(&state.c), &mut c, &mut tc, &mut state.h);
    state.c = c;

    let mut mu = [0.0f32; ACT];
    dense(weights.view(W_HEAD), weights.view(B_HEAD), &state.h, &mut mu);

    if let Some(t) = trace {
        t.input = x;
        t.h1 = h1;
        t.h2.copy_from_slice(&xh[..H2]);
        t.gates = z;
    }
    Action::new(mu[0], mu[1])
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn layout_is_contiguous_and_has_the_papers_size_plus_the_motion_inputs() {
        assert_eq!(
            layout::N_PARAMS,
            54 + 27 * 256 + 256 + 256 * 64 + 64 + 128 * 256 + 256 + 64 * 2 + 2
        );
        // The paper's 55,276 and, for 6 more inputs, their normalisation (2 × 6) and first-layer rows (6 × 256).
        assert_eq!(layout::N_PARAMS, 55_276 + 12 + 6 * 256);
    }

    #[test]
    fn dense_matches_a_plain_loop_with_the_same_order() {
        let (nin, nout) = (7usize, 37usize);
        let w: [f32; 7 * 37] = core::array::from_fn(|i| ((i * 7919) % 101) as f32 / 50.0 - 1.0);
        let b: [f32; 37] = core::array::from_fn(|i| i as f32 * 0.01);
        let x: [f32; 7] = core::array::from_fn(|i| 0.3 - i as f32 * 0.11);
        let mut y = [0.0f32; 37];
        dense(&w, &b, &x, &mut y);
        for o in 0..nout {
            let mut acc = b[o];
            for k in 0..nin {
                acc += w[k * nout + o] * x[k];
            }
            assert_eq!(y[o].to_bits(), acc.to_bits());
        }
    }

    #[test]
    fn zero_weights_give_zero_and_keep_state_zero() {
        extern crate std;
        let w = std::boxed::Box::new(PolicyWeights::zeroed());
        let mut s = LstmState::ZERO;
        let a = step(&w, &mut s, &Observation([1.0; OBS_DIM]));
        assert_eq!(a, Action::new(0.0, 0.0));
        // c = 0.5·0 + 0.5·tanh(0) = 0, h = 0.5·tanh(0) = 0.
        assert_eq!(s, LstmState::ZERO);
    }
}
