//! The trainable policy: rpl-core's network (normalisation, MLP 21-256-64 tanh, LSTM 64, linear head), run
//! over a batch of whole trajectories at once, with backpropagation through time and a forward-mode pass
//! for the Fisher-vector product.
//!
//! Trajectories are packed time-major, longest first (like PyTorch's PackedSequence): the rows of step t
//! are those of every trajectory longer than t, so the trajectories alive at step t are a prefix of those
//! alive at t-1 and every recurrent product is one contiguous block. The feed-forward layers and the LSTM's
//! input half run on all rows at once as large matrix products; only the recurrent half goes step by step.
//!
//! Parameters: the flat vector of [`rpl_core::policy::layout`]. The observation normalisation (shift and
//! scale, [`rpl_core::policy::normalise`]) is set at initialisation and never trained: its gradient is defined
//! as zero. The LSTM cell is rpl-core's ([`rpl_core::lstm`]: forward, backward and tangent side by side), so the
//! robot's step and the three passes here are one cell.
//!
//! Agreement with rpl-core's forward: not bit-exact, since the matrix kernels sum in blocks and with fused
//! multiply-adds where the CPU has them, while rpl-core sums each output bias-first in input order; the
//! tests bound the difference of the mean action at 1e-5 over 100 steps.

use super::gemm::{gemm, Mat};
use super::{column_sums, dense_backward, dense_forward, dense_tangent, simd, tanh_grad, tanh_rows};
use rayon::prelude::*;
use rpl_core::observation::OBS_DIM;
use rpl_core::policy::{layout, normalise, ACT, GATES, H1, H2, LSTM, N_PARAMS};
use std::ops::Range;

/// Time-major packing of trajectories of given lengths.
#[derive(Clone, Debug)]
pub struct Packed {
    /// Packed position j -> index of the trajectory in the caller's order (longest first, ties by index).
    pub order: Vec<usize>,
    /// `offsets[t]..offsets[t + 1]` are the rows of step t.
    pub offsets: Vec<usize>,
    /// Length of each trajectory in packed order.
    pub lengths: Vec<usize>,
}

impl Packed {
    pub fn new(lengths: &[usize]) -> Self {
        let mut order: Vec<usize> = (0..lengths.len()).collect();
        order.sort_by(|&a, &b| lengths[b].cmp(&lengths[a]).then(a.cmp(&b)));
        let sorted: Vec<usize> = order.iter().map(|&i| lengths[i]).collect();
        let t_max = sorted.first().copied().unwrap_or(0);
        let mut offsets = Vec::with_capacity(t_max + 1);
        let mut at = 0;
        for t in 0..t_max {
            offsets.push(at);
            at += sorted.iter().take_while(|&&l| l > t).count();
        }
        offsets.push(at);
        Packed {
            order,
            offsets,
            lengths: sorted,
        }
    }

    pub fn rows(&self) -> usize {
        *self.offsets.last().unwrap_or(&0)
    }

    pub fn steps(&self) -> usize {
        self.offsets.len() - 1
    }

    /// Rows of step t.
    pub fn step_rows(&self, t: usize) -> Range<usize> {
        self.offsets[t]..self.offsets[t + 1]
    }

    /// The row of packed trajectory j at step t.
    pub fn row(&self, j: usize, t: usize) -> usize {
        self.offsets[t] + j
    }
}

/// Activations of a forward pass, kept for the backward and tangent passes.
#[derive(Default)]
pub struct Cache {
    pub rows: usize,
    x: Vec<f32>,
    h1: Vec<f32>,
    h2: Vec<f32>,
    /// Gate activations i, f, g, o per row.
    gates: Vec<f32>,
    c: Vec<f32>,
    tc: Vec<f32>,
    /// h_{t-1} of each row (zero at t = 0).
    h_prev: Vec<f32>,
    h: Vec<f32>,
    /// The mean action per row.
    pub mu: Vec<f32>,
    /// Buffers of the backward pass, kept between calls (fresh 100 MB allocations cost page faults).
    scratch: std::sync::Mutex<Scratch>,
}

#[derive(Default)]
struct Scratch {
    dh: Vec<f32>,
    dz: Vec<f32>,
    carry: Vec<f32>,
    dh2: Vec<f32>,
    dh1: Vec<f32>,
}

fn view(p: &[f32], r: Range<usize>) -> &[f32] {
    &p[r]
}

/// The first half (inputs) and the second half (recurrent) of the LSTM matrix.
fn lstm_x(p: &[f32]) -> &[f32] {
    &p[layout::W_LSTM.start..layout::W_LSTM.start + H2 * GATES]
}
fn lstm_h(p: &[f32]) -> &[f32] {
    &p[layout::W_LSTM.start + H2 * GATES..layout::W_LSTM.end]
}

/// Forward over `obs` (rows × 21, packed order).
pub fn forward(p: &[f32], pack: &Packed, obs: &[f32], cache: &mut Cache) {
    let rows = pack.rows();
    assert_eq!(obs.len(), rows * OBS_DIM);
    let resize = |v: &mut Vec<f32>, n: usize| v.resize(n, 0.0);
    cache.rows = rows;
    resize(&mut cache.x, rows * OBS_DIM);
    resize(&mut cache.h1, rows * H1);
    resize(&mut cache.h2, rows * H2);
    resize(&mut cache.gates, rows * GATES);
    resize(&mut cache.c, rows * LSTM);
    resize(&mut cache.tc, rows * LSTM);
    resize(&mut cache.h_prev, rows * LSTM);
    resize(&mut cache.h, rows * LSTM);
    resize(&mut cache.mu, rows * ACT);

    let (shift, scale) = (view(p, layout::OBS_SHIFT), view(p, layout::OBS_SCALE));
    for (x, o) in cache.x.chunks_exact_mut(OBS_DIM).zip(obs.chunks_exact(OBS_DIM)) {
        normalise(shift, scale, o, x);
    }
    // h1 = tanh(x W1 + b1), h2 = tanh(h1 W2 + b2)   [rows × 256], [rows × 64]
    dense_forward(&cache.x, rows, view(p, layout::W1), view(p, layout::B1), &mut cache.h1);
    tanh_rows(&mut cache.h1);
    dense_forward(&cache.h1, rows, view(p, layout::W2), view(p, layout::B2), &mut cache.h2);
    tanh_rows(&mut cache.h2);
    // z = b + h2 Wx for all rows at once; the recurrent part h_{t-1} Wh is added step by step.  [rows × 256]
    dense_forward(&cache.h2, rows, lstm_x(p), view(p, layout::B_LSTM), &mut cache.gates);
    let wh = lstm_h(p);
    for t in 0..pack.steps() {
        let r = pack.step_rows(t);
        let b = r.len();
        if t > 0 {
            let prev = pack.offsets[t - 1];
            cache.h_prev[r.start * LSTM..r.end * LSTM].copy_from_slice(&cache.h[prev * LSTM..(prev + b) * LSTM]);
            let (hp, z) = (
                &cache.h_prev[r.start * LSTM..r.end * LSTM],
                &mut cache.gates[r.start * GATES..r.end * GATES],
            );
            gemm(1.0, Mat::new(hp, b, LSTM), Mat::new(wh, LSTM, GATES), 1.0, z, GATES);
        } else {
            cache.h_prev[r.start * LSTM..r.end * LSTM].fill(0.0);
        }
        // The gates and the cell of every trajectory alive at t, in parallel over rows.
        let (c_before, c_rest) = cache.c.split_at_mut(r.start * LSTM);
        let c_prev: Option<&[f32]> =
            (t > 0).then(|| &c_before[pack.offsets[t - 1] * LSTM..(pack.offsets[t - 1] + b) * LSTM]);
        let rows_g = &mut cache.gates[r.start * GATES..r.end * GATES];
        let rows_tc = &mut cache.tc[r.start * LSTM..r.end * LSTM];
        let rows_h = &mut cache.h[r.start * LSTM..r.end * LSTM];
        rows_g
            .par_chunks_mut(GATES)
            .zip(c_rest[..b * LSTM].par_chunks_mut(LSTM))
            .zip(rows_tc.par_chunks_mut(LSTM))
            .zip(rows_h.par_chunks_mut(LSTM))
            .enumerate()
            .with_min_len(16)
            .for_each(|(j, (((g, c), tc), h))| {
                let c_prev = c_prev.map(|p| &p[j * LSTM..(j + 1) * LSTM]);
                simd::lstm_forward(g, c_prev, c, tc, h);
            });
    }
    // mu = h W_head + b_head   [rows × 2]
    dense_forward(
        &cache.h,
        rows,
        view(p, layout::W_HEAD),
        view(p, layout::B_HEAD),
        &mut cache.mu,
    );
}

/// Backward: the gradient (written into `grad`, length N_PARAMS) of Σ_rows dmu · mu.
pub fn backward(p: &[f32], pack: &Packed, cache: &Cache, dmu: &[f32], grad: &mut [f32]) {
    let rows = cache.rows;
    assert!(grad.len() == N_PARAMS && dmu.len() == rows * ACT);
    grad.fill(0.0);
    let mut guard = cache.scratch.lock().unwrap_or_else(|poisoned| poisoned.into_inner());
    let Scratch {
        dh,
        dz,
        carry: dc_carry,
        dh2,
        dh1,
    } = &mut *guard;
    // dh, dz, dh2 and dh1 are overwritten in full below; the carry must start at zero.
    dh.resize(rows * LSTM, 0.0);
    dz.resize(rows * GATES, 0.0);
    dh2.resize(rows * H2, 0.0);
    dh1.resize(rows * H1, 0.0);
    dc_carry.clear();
    dc_carry.resize(rows * LSTM, 0.0);
    {
        let (dw, db) = split2(grad, layout::W_HEAD, layout::B_HEAD);
        dense_backward(&cache.h, rows, view(p, layout::W_HEAD), dmu, dw, db, Some(&mut dh[..]));
    }
    // Through time: dz per row, the recurrent dh and dc carried from step t to t-1.
    let wh = lstm_h(p);
    for t in (0..pack.steps()).rev() {
        let r = pack.step_rows(t);
        let b = r.len();
        let prev = if t > 0 { pack.offsets[t - 1] } else { 0 };
        let c_prev: &[f32] = if t > 0 {
            &cache.c[prev * LSTM..(prev + b) * LSTM]
        } else {
            &[]
        };
        // dc·f of each row, carried to the same trajectory's row at t-1.
        let mut carry_out = vec![0.0f32; b * LSTM];
        dz[r.start * GATES..r.end * GATES]
            .par_chunks_mut(GATES)
            .zip(carry_out.par_chunks_mut(LSTM))
            .zip(cache.gates[r.start * GATES..r.end * GATES].par_chunks(GATES))
            .zip(cache.tc[r.start * LSTM..r.end * LSTM].par_chunks(LSTM))
            .zip(dh[r.start * LSTM..r.end * LSTM].par_chunks(LSTM))
            .zip(dc_carry[r.start * LSTM..r.end * LSTM].par_chunks(LSTM))
            .enumerate()
            .with_min_len(16)
            .for_each(|(j, (((((z, out), g), tc), dhr), carry))| {
                let c_prev = (t > 0).then(|| &c_prev[j * LSTM..(j + 1) * LSTM]);
                simd::lstm_backward(g, tc, c_prev, dhr, carry, z, out);
            });
        if t > 0 {
            dc_carry[prev * LSTM..(prev + b) * LSTM].copy_from_slice(&carry_out);
        }
        if t > 0 {
            // dh_{t-1} += dz_t Whᵀ for the trajectories alive at t.
            let prev = pack.offsets[t - 1];
            let b = r.len();
            let mut add = vec![0.0f32; b * LSTM];
            gemm(
                1.0,
                Mat::new(&dz[r.start * GATES..r.end * GATES], b, GATES),
                Mat::new(wh, LSTM, GATES).t(),
                0.0,
                &mut add,
                LSTM,
            );
            for (d, a) in dh[prev * LSTM..(prev + b) * LSTM].iter_mut().zip(&add) {
                *d += a;
            }
        }
    }
    // LSTM weights: rows 0..64 of W_lstm from h2, rows 64..128 from h_prev; one bias.
    {
        let w = &mut grad[layout::W_LSTM];
        let (wx, whg) = w.split_at_mut(H2 * GATES);
        gemm(
            1.0,
            Mat::new(&cache.h2, rows, H2).t(),
            Mat::new(dz, rows, GATES),
            0.0,
            wx,
            GATES,
        );
        gemm(
            1.0,
            Mat::new(&cache.h_prev, rows, LSTM).t(),
            Mat::new(dz, rows, GATES),
            0.0,
            whg,
            GATES,
        );
        column_sums(dz, rows, GATES, &mut grad[layout::B_LSTM]);
        gemm(
            1.0,
            Mat::new(dz, rows, GATES),
            Mat::new(lstm_x(p), H2, GATES).t(),
            0.0,
            &mut dh2[..],
            H2,
        );
    }
    tanh_grad(&cache.h2, &mut dh2[..]);
    {
        let (dw, db) = split2(grad, layout::W2, layout::B2);
        dense_backward(&cache.h1, rows, view(p, layout::W2), dh2, dw, db, Some(&mut dh1[..]));
    }
    tanh_grad(&cache.h1, &mut dh1[..]);
    let (dw, db) = split2(grad, layout::W1, layout::B1);
    dense_backward(&cache.x, rows, view(p, layout::W1), dh1, dw, db, None);
}

/// Forward-mode: the tangent dmu (rows × 2) of the mean in parameter direction `v`, around the point whose
/// activations are in `cache`.
pub fn tangent(p: &[f32], pack: &Packed, cache: &Cache, v: &[f32]) -> Vec<f32> {
    let rows = cache.rows;
    // The backward pass's buffers have the shapes needed here, and the two never run at once on a cache.
    let mut guard = cache.scratch.lock().unwrap_or_else(|poisoned| poisoned.into_inner());
    let Scratch {
        dh1: d1,
        dh2: d2,
        dz,
        dh,
        carry: dc,
    } = &mut *guard;
    // Every element of these is written before it is read.
    d1.resize(rows * H1, 0.0);
    d2.resize(rows * H2, 0.0);
    dz.resize(rows * GATES, 0.0);
    dh.resize(rows * LSTM, 0.0);
    dc.resize(rows * LSTM, 0.0);
    dense_tangent(
        &cache.x,
        None,
        rows,
        view(p, layout::W1),
        view(v, layout::W1),
        view(v, layout::B1),
        &mut d1[..],
    );
    tanh_grad(&cache.h1, &mut d1[..]);
    dense_tangent(
        &cache.h1,
        Some(&d1[..]),
        rows,
        view(p, layout::W2),
        view(v, layout::W2),
        view(v, layout::B2),
        &mut d2[..],
    );
    tanh_grad(&cache.h2, &mut d2[..]);
    dense_tangent(
        &cache.h2,
        Some(&d2[..]),
        rows,
        lstm_x(p),
        lstm_x(v),
        view(v, layout::B_LSTM),
        &mut dz[..],
    );
    // The recurrent half: dz_t += h_{t-1} dWh (all rows at once) + dh_{t-1} Wh (step by step).
    gemm(
        1.0,
        Mat::new(&cache.h_prev, rows, LSTM),
        Mat::new(lstm_h(v), LSTM, GATES),
        1.0,
        &mut dz[..],
        GATES,
    );
    let wh = lstm_h(p);
    for t in 0..pack.steps() {
        let r = pack.step_rows(t);
        let b = r.len();
        if t > 0 {
            let prev = pack.offsets[t - 1];
            gemm(
                1.0,
                Mat::new(&dh[prev * LSTM..(prev + b) * LSTM], b, LSTM),
                Mat::new(wh, LSTM, GATES),
                1.0,
                &mut dz[r.start * GATES..r.end * GATES],
                GATES,
            );
        }
        let (dc_before, dc_rest) = dc.split_at_mut(r.start * LSTM);
        let prev_rows = if t > 0 {
            pack.offsets[t - 1]..pack.offsets[t - 1] + b
        } else {
            0..0
        };
        let dc_prev: &[f32] = &dc_before[prev_rows.start * LSTM..prev_rows.end * LSTM];
        let c_prev: &[f32] = &cache.c[prev_rows.start * LSTM..prev_rows.end * LSTM];
        dc_rest[..b * LSTM]
            .par_chunks_mut(LSTM)
            .zip(dh[r.start * LSTM..r.end * LSTM].par_chunks_mut(LSTM))
            .zip(cache.gates[r.start * GATES..r.end * GATES].par_chunks(GATES))
            .zip(dz[r.start * GATES..r.end * GATES].par_chunks(GATES))
            .zip(cache.tc[r.start * LSTM..r.end * LSTM].par_chunks(LSTM))
            .enumerate()
            .with_min_len(16)
            .for_each(|(j, ((((dcr, dhr), g), z), tc))| {
                let prev = (t > 0).then(|| {
                    let at = j * LSTM..(j + 1) * LSTM;
                    (&c_prev[at.clone()], &dc_prev[at])
                });
                simd::lstm_tangent(g, tc, prev, z, dcr, dhr);
            });
    }
    let mut dmu = vec![0.0f32; rows * ACT];
    dense_tangent(
        &cache.h,
        Some(dh),
        rows,
        view(p, layout::W_HEAD),
        view(v, layout::W_HEAD),
        view(v, layout::B_HEAD),
        &mut dmu,
    );
    dmu
}

fn split2(g: &mut [f32], w: Range<usize>, b: Range<usize>) -> (&mut [f32], &mut [f32]) {
    assert_eq!(w.end, b.start);
    let (left, right) = g[w.start..b.end].split_at_mut(w.len());
    (left, right)
}
