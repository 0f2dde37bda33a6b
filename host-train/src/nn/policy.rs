//! The trainable policy: rpl-core's network (normalisation, MLP 21-256-64 tanh, LSTM 64, linear head), run
//! over a batch of whole trajectories at once, with backpropagation through time and a forward-mode pass
//! for the Fisher-vector product.
//!
//! Trajectories are packed time-major, longest first (like PyTorch's PackedSequence): the rows of step t
//! are those of every trajectory longer than t, so the trajectories alive at step t are a prefix of those
//! alive at t-1 and every recurrent product is one contiguous block. The passes go step by step, each step
//! one parallel pass over groups of its rows: the forward takes a group through the feed-forward layers, the
//! LSTM's input half, its recurrent half and its cells while the group's rows are in cache; the backward takes
//! a group back through its cells, the recurrent product and the input gradients of the two tanh layers. Only
//! the weight gradients, sums over every row, run after the steps. Every row's values depend on its own row
//! and its trajectory's earlier steps alone, so the grouping changes no bits, and a pass may also be taken in
//! pieces of time steps ([`forward_steps`], as the line search does) with the same bits.
//!
//! Parameters: the flat vector of [`rpl_core::policy::layout`]. The observation normalisation (shift and
//! scale, [`rpl_core::policy::normalise`]) is set at initialisation and never trained: its gradient is defined
//! as zero. The LSTM cell is rpl-core's ([`rpl_core::lstm`]: forward, backward and tangent side by side), so the
//! robot's step and the three passes here are one cell.
//!
//! Agreement with rpl-core's forward: not bit-exact, since the matrix kernels sum in blocks and with fused
//! multiply-adds where the CPU has them, while rpl-core sums each output bias-first in input order; the
//! tests bound the difference of the mean action at 1e-5 over 100 steps.

use super::gemm::{self, gemm, gemm_packed, Mat, PackedB};
use super::{dense_backward, dense_block, dense_forward, dense_tangent, fold_column_sums, simd, tanh_grad, SUM_ROWS};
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

    /// The rows at step t-1 of the trajectories alive at t (the first of those alive at t-1; none at t = 0).
    pub fn prev_rows(&self, t: usize) -> Range<usize> {
        match t {
            0 => 0..0,
            _ => self.offsets[t - 1]..self.offsets[t - 1] + self.step_rows(t).len(),
        }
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
    sums: RowSums,
}

/// Per block of rows, the chains of the weight gradients' sums: h2ᵀ dz, h_prevᵀ dz (W_lstm's two halves),
/// dh2ᵀ h1 (W2, transposed) and xᵀ dh1 (W1), each m × 256.
const CHAINS: usize = H2 * GATES + LSTM * GATES + H2 * H1 + OBS_DIM * H1;
/// Per block of rows, the f64 column sums of dz, dh2 and dh1 (the three biases).
const COLUMNS: usize = GATES + H2 + H1;

/// The weight and bias gradients, sums over every row, taken block of rows by block as the backward's steps
/// finish the block's rows (their dz, dh2 and dh1 still in cache), and added up in block order at the end: the
/// bits of one product over all rows ([`gemm::block_chains`], [`super::column_sums`]).
#[derive(Default)]
struct RowSums {
    chains: Vec<f32>,
    columns: Vec<f64>,
}

/// The backward's per-row gradients from row `base` on, read by [`RowSums`].
struct Grads<'a> {
    base: usize,
    dz: &'a [f32],
    dh2: &'a [f32],
    dh1: &'a [f32],
}

impl Grads<'_> {
    /// Rows `rs` (from `base` on) of the rows × `width` buffer `m`.
    fn rows<'m>(&self, m: &'m [f32], width: usize, rs: &Range<usize>) -> Mat<'m> {
        rows_of(m, width, &(rs.start - self.base..rs.end - self.base))
    }
}

/// Rows `rs` of the rows × `width` matrix `m`.
fn rows_of<'m>(m: &'m [f32], width: usize, rs: &Range<usize>) -> Mat<'m> {
    Mat::new(&m[rs.start * width..rs.end * width], rs.len(), width)
}

impl RowSums {
    fn start(&mut self, rows: usize) {
        self.chains.resize(gemm::reduction_blocks(rows).count() * CHAINS, 0.0);
        self.columns.resize(rows.div_ceil(SUM_ROWS) * COLUMNS, 0.0);
    }

    /// The sums of the blocks (of [`gemm::reduction_blocks`]: number, rows) and chunks (of [`SUM_ROWS`] rows)
    /// given, whose rows are finished.
    fn take(&mut self, blocks: &[(usize, Range<usize>)], chunks: &[usize], cache: &Cache, d: &Grads<'_>) {
        for (q, ks) in blocks {
            let part = &mut self.chains[q * CHAINS..(q + 1) * CHAINS];
            let (wx, rest) = part.split_at_mut(H2 * GATES);
            let (wh, rest) = rest.split_at_mut(LSTM * GATES);
            let (w2t, w1) = rest.split_at_mut(H2 * H1);
            gemm::block_chains(
                &[
                    // dz's panels packed once for both halves of W_lstm.
                    (
                        &[rows_of(&cache.h2, H2, ks).t(), rows_of(&cache.h_prev, LSTM, ks).t()],
                        d.rows(d.dz, GATES, ks),
                    ),
                    // W2's gradient h1ᵀ dh2 (256 × 64) as (dh2ᵀ h1)ᵀ: the same chains, a wide C.
                    (&[d.rows(d.dh2, H2, ks).t()], rows_of(&cache.h1, H1, ks)),
                    (&[rows_of(&cache.x, OBS_DIM, ks).t()], d.rows(d.dh1, H1, ks)),
                ],
                &mut [&mut [wx, wh], &mut [w2t], &mut [w1]],
            );
        }
        for &c in chunks {
            let rs = c * SUM_ROWS..cache.rows.min((c + 1) * SUM_ROWS);
            let part = &mut self.columns[c * COLUMNS..(c + 1) * COLUMNS];
            part.fill(0.0);
            let (sz, rest) = part.split_at_mut(GATES);
            let (s2, s1) = rest.split_at_mut(H2);
            simd::add_rows(d.rows(d.dz, GATES, &rs).data, sz);
            simd::add_rows(d.rows(d.dh2, H2, &rs).data, s2);
            simd::add_rows(d.rows(d.dh1, H1, &rs).data, s1);
        }
    }

    /// Every block's sums added up in block order, into the gradient.
    fn finish(&self, rows: usize, grad: &mut [f32]) {
        let blocks = gemm::reduction_blocks(rows).count();
        // Each element's blocks in order; the elements in parallel pieces. No rows: sums of nothing, zero.
        const PIECE: usize = 4096;
        let mut total = vec![0.0f32; CHAINS];
        if blocks > 0 {
            total.par_chunks_mut(PIECE).enumerate().for_each(|(i, out)| {
                let at = i * PIECE..i * PIECE + out.len();
                out.copy_from_slice(&self.chains[at.clone()]);
                for part in self.chains[..blocks * CHAINS].chunks_exact(CHAINS).skip(1) {
                    for (t, &x) in out.iter_mut().zip(&part[at.clone()]) {
                        *t += x;
                    }
                }
            });
        }
        let (wx_wh, rest) = total.split_at(H2 * GATES + LSTM * GATES);
        let (w2t, w1) = rest.split_at(H2 * H1);
        grad[layout::W_LSTM].copy_from_slice(wx_wh);
        for (i, row) in grad[layout::W2].chunks_exact_mut(H2).enumerate() {
            for (j, g) in row.iter_mut().enumerate() {
                *g = w2t[j * H1 + i];
            }
        }
        grad[layout::W1].copy_from_slice(w1);
        let chunks = self.columns[..rows.div_ceil(SUM_ROWS) * COLUMNS].chunks_exact(COLUMNS);
        let column = |r: Range<usize>| chunks.clone().map(move |c| &c[r.clone()]);
        fold_column_sums(column(0..GATES), &mut grad[layout::B_LSTM]);
        fold_column_sums(column(GATES..GATES + H2), &mut grad[layout::B2]);
        fold_column_sums(column(GATES + H2..COLUMNS), &mut grad[layout::B1]);
    }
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
    forward_begin(pack, obs, cache);
    forward_steps(p, pack, obs, cache, 0..pack.steps());
}

/// Sizes the cache for a forward pass over `obs` taken in pieces by [`forward_steps`].
pub fn forward_begin(pack: &Packed, obs: &[f32], cache: &mut Cache) {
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
}

/// The forward pass of time steps `steps` (their rows, `pack.offsets[steps.start]..pack.offsets[steps.end]`),
/// after [`forward_begin`] and the steps before them: every row's values depend on its own row and its
/// trajectory's earlier steps only, so a pass in pieces gives the bits of one pass (tested).
pub fn forward_steps(p: &[f32], pack: &Packed, obs: &[f32], cache: &mut Cache, steps: Range<usize>) {
    on_pool(|| forward_steps_here(p, pack, obs, cache, steps))
}

fn forward_steps_here(p: &[f32], pack: &Packed, obs: &[f32], cache: &mut Cache, steps: Range<usize>) {
    let rows = pack.offsets[steps.start]..pack.offsets[steps.end];
    let part = |width: usize| rows.start * width..rows.end * width;
    // Step by step, each step one parallel pass over groups of its rows; each group takes its rows through
    //   x = normalised obs, h1 = tanh(x W1 + b1), h2 = tanh(h1 W2 + b2), z = b + h2 Wx + h_{t-1} Wh
    //   [rows × 27, 256, 64, 256], then the LSTM cells,
    // so a group's z is still in cache when its recurrent product and its cells use it. Each row's bits are
    // its own: the same as layer after layer over the whole batch, then the steps.
    let (shift, scale) = (view(p, layout::OBS_SHIFT), view(p, layout::OBS_SCALE));
    let packed = |w: &[f32], n_in: usize, n_out: usize| PackedB::new(Mat::new(w, n_in, n_out));
    let (w1, w2, wx, wh) = (
        packed(view(p, layout::W1), OBS_DIM, H1),
        packed(view(p, layout::W2), H1, H2),
        packed(lstm_x(p), H2, GATES),
        packed(lstm_h(p), LSTM, GATES),
    );
    let (b1, b2, bz) = (view(p, layout::B1), view(p, layout::B2), view(p, layout::B_LSTM));
    for t in steps {
        let r = pack.step_rows(t);
        let b = r.len();
        let prev = pack.prev_rows(t);
        let span = prev.start * LSTM..prev.end * LSTM;
        let (c_before, c_rest) = cache.c.split_at_mut(r.start * LSTM);
        let c_prev: Option<&[f32]> = (t > 0).then(|| &c_before[span.clone()]);
        let (h_before, h_rest) = cache.h.split_at_mut(r.start * LSTM);
        let h_then: Option<&[f32]> = (t > 0).then(|| &h_before[span]);
        let g = step_group(b);
        let at = |width: usize| r.start * width..r.end * width;
        cache.gates[at(GATES)]
            .par_chunks_mut(g * GATES)
            .zip(c_rest[..b * LSTM].par_chunks_mut(g * LSTM))
            .zip(cache.tc[at(LSTM)].par_chunks_mut(g * LSTM))
            .zip(h_rest[..b * LSTM].par_chunks_mut(g * LSTM))
            .zip(cache.h_prev[at(LSTM)].par_chunks_mut(g * LSTM))
            .zip(cache.x[at(OBS_DIM)].par_chunks_mut(g * OBS_DIM))
            .zip(obs[at(OBS_DIM)].par_chunks(g * OBS_DIM))
            .zip(cache.h1[at(H1)].par_chunks_mut(g * H1))
            .zip(cache.h2[at(H2)].par_chunks_mut(g * H2))
            .enumerate()
            .for_each(|(gi, ((((((((z, c), tc), h), hp), x), o), h1), h2))| {
                for (x, o) in x.chunks_exact_mut(OBS_DIM).zip(o.chunks_exact(OBS_DIM)) {
                    normalise(shift, scale, o, x);
                }
                dense_block(x, &w1, b1, h1, true);
                dense_block(h1, &w2, b2, h2, true);
                dense_block(h2, &wx, bz, z, false);
                let rows = hp.len() / LSTM;
                // h_{t-1} of the group's rows (kept for the backward), and z += h_{t-1} Wh.
                match h_then {
                    Some(h) => {
                        hp.copy_from_slice(&h[gi * g * LSTM..][..rows * LSTM]);
                        gemm_packed(1.0, Mat::new(hp, rows, LSTM), &wh, 1.0, z);
                    }
                    None => hp.fill(0.0),
                }
                for j in 0..rows {
                    let c_prev = c_prev.map(|p| &p[(gi * g + j) * LSTM..(gi * g + j + 1) * LSTM]);
                    let at = j * LSTM..(j + 1) * LSTM;
                    simd::lstm_forward(
                        &mut z[j * GATES..(j + 1) * GATES],
                        c_prev,
                        &mut c[at.clone()],
                        &mut tc[at.clone()],
                        &mut h[at],
                    );
                }
            });
    }
    // mu = h W_head + b_head   [rows × 2]
    dense_forward(
        &cache.h[part(LSTM)],
        rows.len(),
        view(p, layout::W_HEAD),
        view(p, layout::B_HEAD),
        &mut cache.mu[part(ACT)],
    );
}

/// Backward: the gradient (written into `grad`, length N_PARAMS) of Σ_rows dmu · mu.
pub fn backward(p: &[f32], pack: &Packed, cache: &Cache, dmu: &[f32], grad: &mut [f32]) {
    on_pool(|| backward_here(p, pack, cache, dmu, grad))
}

fn backward_here(p: &[f32], pack: &Packed, cache: &Cache, dmu: &[f32], grad: &mut [f32]) {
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
        sums,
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
    // Through time: dz per row, the recurrent dh and dc carried from step t to t-1. The trajectories alive
    // at t are the first b of those alive at t-1, whose rows lie before step t's: each group of step t's rows
    // writes its own rows of dz and its own rows of step t-1's dc and dh.
    let wh_t = PackedB::new(Mat::new(lstm_h(p), LSTM, GATES).t());
    let wx_t = PackedB::new(Mat::new(lstm_x(p), H2, GATES).t());
    let w2_t = PackedB::new(Mat::new(view(p, layout::W2), H1, H2).t());
    let mut spare = Vec::new();
    // The weight gradients' blocks of rows, last first: each taken beside the step after the one that
    // finished its rows (on the rows after that step's, which it does not write).
    sums.start(rows);
    let mut blocks = gemm::reduction_blocks(rows).enumerate().rev().peekable();
    let mut chunks = (0..rows.div_ceil(SUM_ROWS)).rev().peekable();
    let mut finished_from = |row: usize| -> (Vec<(usize, Range<usize>)>, Vec<usize>) {
        (
            std::iter::from_fn(|| blocks.next_if(|(_, ks)| ks.start >= row)).collect(),
            std::iter::from_fn(|| chunks.next_if(|&c| c * SUM_ROWS >= row)).collect(),
        )
    };
    for t in (0..pack.steps()).rev() {
        let r = pack.step_rows(t);
        let b = r.len();
        let prev = pack.prev_rows(t);
        let g = step_group(b);
        let span = prev.start * LSTM..prev.end * LSTM;
        let (dh_before, dh_rest) = dh.split_at_mut(r.start * LSTM);
        let (carry_before, carry_rest) = dc_carry.split_at_mut(r.start * LSTM);
        let (dh_now, carry_now) = (&dh_rest[..b * LSTM], &carry_rest[..b * LSTM]);
        // At t = 0 nothing goes back: the groups write into spare rows.
        let (dh_prev, carry_prev) = if t > 0 {
            (&mut dh_before[span.clone()], &mut carry_before[span.clone()])
        } else {
            spare.resize(2 * b * LSTM, 0.0);
            spare.split_at_mut(b * LSTM)
        };
        let c_prev = &cache.c[span];
        let at = |width: usize| r.start * width..r.end * width;
        let (dz, dz_after) = dz.split_at_mut(r.end * GATES);
        let (dh2, dh2_after) = dh2.split_at_mut(r.end * H2);
        let (dh1, dh1_after) = dh1.split_at_mut(r.end * H1);
        let after = Grads {
            base: r.end,
            dz: dz_after,
            dh2: dh2_after,
            dh1: dh1_after,
        };
        let (ready_blocks, ready_chunks) = finished_from(r.end);
        let step = || {
            dz[at(GATES)]
                .par_chunks_mut(g * GATES)
                .zip(dh_prev.par_chunks_mut(g * LSTM))
                .zip(carry_prev.par_chunks_mut(g * LSTM))
                .zip(cache.gates[at(GATES)].par_chunks(g * GATES))
                .zip(cache.tc[at(LSTM)].par_chunks(g * LSTM))
                .zip(dh_now.par_chunks(g * LSTM))
                .zip(carry_now.par_chunks(g * LSTM))
                .zip(dh2[at(H2)].par_chunks_mut(g * H2))
                .zip(dh1[at(H1)].par_chunks_mut(g * H1))
                .zip(cache.h2[at(H2)].par_chunks(g * H2))
                .zip(cache.h1[at(H1)].par_chunks(g * H1))
                .enumerate()
                .for_each(
                    |(gi, ((((((((((z, dhp), out), gates), tc), dhr), carry), d2), d1), h2), h1))| {
                        let rows = dhr.len() / LSTM;
                        for j in 0..rows {
                            let at = j * LSTM..(j + 1) * LSTM;
                            let c_prev = (t > 0).then(|| &c_prev[(gi * g + j) * LSTM..(gi * g + j + 1) * LSTM]);
                            // dc·f goes to the same trajectory's row at t-1.
                            simd::lstm_backward(
                                &gates[j * GATES..(j + 1) * GATES],
                                &tc[at.clone()],
                                c_prev,
                                &dhr[at.clone()],
                                &carry[at.clone()],
                                &mut z[j * GATES..(j + 1) * GATES],
                                &mut out[at],
                            );
                        }
                        if t > 0 {
                            // dh_{t-1} += dz_t Whᵀ.
                            gemm_packed(1.0, Mat::new(z, rows, GATES), &wh_t, 1.0, dhp);
                        }
                        // While dz is in cache, the gradients at the two tanh layers' inputs:
                        // dh2 = (dz Wxᵀ) ⊙ (1 − h2²), dh1 = (dh2 W2ᵀ) ⊙ (1 − h1²).
                        gemm_packed(1.0, Mat::new(z, rows, GATES), &wx_t, 0.0, d2);
                        simd::tanh_grad(h2, d2);
                        gemm_packed(1.0, Mat::new(d2, rows, H2), &w2_t, 0.0, d1);
                        simd::tanh_grad(h1, d1);
                    },
                )
        };
        rayon::join(step, || sums.take(&ready_blocks, &ready_chunks, cache, &after));
    }
    let (ready_blocks, ready_chunks) = finished_from(0);
    let all = Grads { base: 0, dz, dh2, dh1 };
    sums.take(&ready_blocks, &ready_chunks, cache, &all);
    sums.finish(rows, grad);
}

/// Forward-mode: the tangent dmu (rows × 2) of the mean in parameter direction `v`, around the point whose
/// activations are in `cache`.
pub fn tangent(p: &[f32], pack: &Packed, cache: &Cache, v: &[f32]) -> Vec<f32> {
    on_pool(|| tangent_here(p, pack, cache, v))
}

fn tangent_here(p: &[f32], pack: &Packed, cache: &Cache, v: &[f32]) -> Vec<f32> {
    let rows = cache.rows;
    // The backward pass's buffers have the shapes needed here, and the two never run at once on a cache.
    let mut guard = cache.scratch.lock().unwrap_or_else(|poisoned| poisoned.into_inner());
    let Scratch {
        dh1: d1,
        dh2: d2,
        dz,
        dh,
        carry: dc,
        ..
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
    let wh = PackedB::new(Mat::new(lstm_h(p), LSTM, GATES));
    for t in 0..pack.steps() {
        let r = pack.step_rows(t);
        let b = r.len();
        // At t = 0 there is no previous step (r.start = 0, and nothing before it is read).
        let prev = pack.prev_rows(t);
        let span = prev.start * LSTM..prev.end * LSTM;
        let (dh_before, dh_rest) = dh.split_at_mut(r.start * LSTM);
        let (dc_before, dc_rest) = dc.split_at_mut(r.start * LSTM);
        let (dh_prev, dc_prev, c_prev) = (&dh_before[span.clone()], &dc_before[span.clone()], &cache.c[span]);
        let g = step_group(b);
        dz[r.start * GATES..r.end * GATES]
            .par_chunks_mut(g * GATES)
            .zip(dc_rest[..b * LSTM].par_chunks_mut(g * LSTM))
            .zip(dh_rest[..b * LSTM].par_chunks_mut(g * LSTM))
            .zip(cache.gates[r.start * GATES..r.end * GATES].par_chunks(g * GATES))
            .zip(cache.tc[r.start * LSTM..r.end * LSTM].par_chunks(g * LSTM))
            .enumerate()
            .for_each(|(gi, ((((z, dcr), dhr), gates), tc))| {
                let rows = dcr.len() / LSTM;
                let first = gi * g * LSTM;
                if t > 0 {
                    gemm_packed(1.0, Mat::new(&dh_prev[first..], rows, LSTM), &wh, 1.0, z);
                }
                for j in 0..rows {
                    let at = j * LSTM..(j + 1) * LSTM;
                    let prev = (t > 0).then(|| {
                        let p = first + j * LSTM..first + (j + 1) * LSTM;
                        (&c_prev[p.clone()], &dc_prev[p])
                    });
                    simd::lstm_tangent(
                        &gates[j * GATES..(j + 1) * GATES],
                        &tc[at.clone()],
                        prev,
                        &z[j * GATES..(j + 1) * GATES],
                        &mut dcr[at.clone()],
                        &mut dhr[at],
                    );
                }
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

/// Runs `f` on one of rayon's threads. A pass is hundreds of small parallel steps (one or two per time step);
/// from a thread outside the pool each would be handed to the pool and waited for, while from one of its
/// threads each splits in place and the other threads steal its halves. Forward + backward of `rpl-train
/// bench`'s (a), interleaved on the AMD EPYC of 2026-12-22 (a noisy host): median 0.177 s against 0.182 s over
/// 20 rounds, 0.163 s against 0.170 s over 12.
fn on_pool<R: Send>(f: impl FnOnce() -> R + Send) -> R {
    rayon::scope(|_| f())
}

/// Rows per parallel group of one time step (at least 16; about two groups per thread). The grouping does
/// not change the arithmetic of any row.
fn step_group(rows: usize) -> usize {
    rows.div_ceil(2 * rayon::current_num_threads()).max(16)
}

fn split2(g: &mut [f32], w: Range<usize>, b: Range<usize>) -> (&mut [f32], &mut [f32]) {
    assert_eq!(w.end, b.start);
    let (left, right) = g[w.start..b.end].split_at_mut(w.len());
    (left, right)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::nn::column_sums;

    /// Values in [-1, 1) spread by a multiplicative hash.
    fn spread(n: usize, seed: usize) -> Vec<f32> {
        (0..n)
            .map(|k| (((k + seed) * 2_654_435_761) % 1000) as f32 / 500.0 - 1.0)
            .collect()
    }

    /// A batch of no rows (a shard's Fisher share can be empty) passes through forward, backward and tangent:
    /// no mean actions, a zero gradient, an empty tangent.
    #[test]
    fn an_empty_batch_gives_a_zero_gradient() {
        let theta = rpl_core::PolicyWeights::pseudorandom(5, 1.0).flat.to_vec();
        let pack = Packed::new(&[]);
        let mut cache = Cache::default();
        forward(&theta, &pack, &[], &mut cache);
        assert!(cache.mu.is_empty());
        let mut grad = vec![1.0f32; N_PARAMS];
        backward(&theta, &pack, &cache, &[], &mut grad);
        assert!(grad.iter().all(|&g| g == 0.0));
        assert!(tangent(&theta, &pack, &cache, &theta).is_empty());
    }

    /// The backward's weight and bias gradients, taken block of rows by block beside the steps, are the bits of
    /// the whole products over the per-row gradients it leaves behind (xᵀ dh1, h1ᵀ dh2, h2ᵀ dz, h_prevᵀ dz and
    /// the column sums), on 1 and 3 threads: for batches of several reduction blocks whose edges fall inside
    /// steps, and for one under `REDUCE_K` rows (one block, two chunks of column sums).
    #[test]
    fn weight_gradients_taken_beside_the_steps_are_the_whole_products() {
        let mut theta = rpl_core::PolicyWeights::pseudorandom(5, 1.0).flat.to_vec();
        theta[layout::OBS_SCALE].fill(0.7);
        for lengths in [&[300usize, 290, 260, 250, 240, 200, 130, 77, 9, 1][..], &[400, 300, 3]] {
            let pack = Packed::new(lengths);
            let rows = pack.rows();
            let obs = spread(rows * OBS_DIM, 1);
            let dmu = spread(rows * ACT, 7);
            for threads in [1, 3] {
                let pool = rayon::ThreadPoolBuilder::new().num_threads(threads).build().unwrap();
                let mut cache = Cache::default();
                let mut grad = vec![0.0f32; N_PARAMS];
                pool.install(|| {
                    forward(&theta, &pack, &obs, &mut cache);
                    backward(&theta, &pack, &cache, &dmu, &mut grad);
                });
                let s = cache.scratch.lock().unwrap();
                let mut want = vec![0.0f32; N_PARAMS];
                let product = |a: Mat<'_>, b: Mat<'_>, c: &mut [f32]| gemm(1.0, a, b, 0.0, c, b.cols);
                let (dz, dh2, dh1) = (
                    Mat::new(&s.dz, rows, GATES),
                    Mat::new(&s.dh2, rows, H2),
                    Mat::new(&s.dh1, rows, H1),
                );
                let (wx, wh) = want[layout::W_LSTM].split_at_mut(H2 * GATES);
                product(Mat::new(&cache.h2, rows, H2).t(), dz, wx);
                product(Mat::new(&cache.h_prev, rows, LSTM).t(), dz, wh);
                product(Mat::new(&cache.h1, rows, H1).t(), dh2, &mut want[layout::W2]);
                product(Mat::new(&cache.x, rows, OBS_DIM).t(), dh1, &mut want[layout::W1]);
                column_sums(&s.dz, rows, GATES, &mut want[layout::B_LSTM]);
                column_sums(&s.dh2, rows, H2, &mut want[layout::B2]);
                column_sums(&s.dh1, rows, H1, &mut want[layout::B1]);
                for view in [
                    layout::W_LSTM,
                    layout::B_LSTM,
                    layout::W2,
                    layout::B2,
                    layout::W1,
                    layout::B1,
                ] {
                    let bits = |v: &[f32]| v[view.clone()].iter().map(|x| x.to_bits()).collect::<Vec<_>>();
                    assert_eq!(
                        bits(&grad),
                        bits(&want),
                        "rows {rows}, {threads} threads, view {view:?}"
                    );
                }
            }
        }
    }
}
