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
//! scale) is set at initialisation and never trained: its gradient is defined as zero.
//!
//! Agreement with rpl-core's forward: not bit-exact, since the matrix kernels sum in blocks and with fused
//! multiply-adds where the CPU has them, while rpl-core sums each output bias-first in input order; the
//! tests bound the difference of the mean action at 1e-5 over 100 steps.

use super::gemm::{gemm, Mat};
use super::{column_sums, dense_backward, dense_forward, dense_tangent, tanh_grad, tanh_rows};
use rpl_core::math::{sigmoid, tanh};
use rpl_core::observation::OBS_DIM;
use rpl_core::policy::{layout, ACT, GATES, H1, H2, LSTM, N_PARAMS};
use std::ops::Range;

/// Time-major packing of trajectories of given lengths.
#[derive(Clone, Debug)]
pub struct Packed {
    /// Packed position j -> index of the trajectory in the caller's order (longest first, ties by index).
    pub order: Vec<usize>,
    /// offsets[t]..offsets[t+1] are the rows of step t.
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
        for k in 0..OBS_DIM {
            x[k] = (o[k] - shift[k]) * scale[k];
        }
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
        for row in r {
            let g = &mut cache.gates[row * GATES..(row + 1) * GATES];
            for u in 0..LSTM {
                g[u] = sigmoid(g[u]);
                g[LSTM + u] = sigmoid(g[LSTM + u]);
                g[2 * LSTM + u] = tanh(g[2 * LSTM + u]);
                g[3 * LSTM + u] = sigmoid(g[3 * LSTM + u]);
            }
            let c_prev = if t > 0 { Some(row_c_prev(pack, t, row)) } else { None };
            for u in 0..LSTM {
                let cp = c_prev.map_or(0.0, |pr| cache.c[pr * LSTM + u]);
                let c = g[LSTM + u] * cp + g[u] * g[2 * LSTM + u];
                cache.c[row * LSTM + u] = c;
                let tc = tanh(c);
                cache.tc[row * LSTM + u] = tc;
                cache.h[row * LSTM + u] = g[3 * LSTM + u] * tc;
            }
        }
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

/// The row at step t-1 of the trajectory that is at `row` at step t.
fn row_c_prev(pack: &Packed, t: usize, row: usize) -> usize {
    pack.offsets[t - 1] + (row - pack.offsets[t])
}

/// Backward: the gradient (written into `grad`, length N_PARAMS) of Σ_rows dmu · mu.
pub fn backward(p: &[f32], pack: &Packed, cache: &Cache, dmu: &[f32], grad: &mut [f32]) {
    let rows = cache.rows;
    assert!(grad.len() == N_PARAMS && dmu.len() == rows * ACT);
    grad.fill(0.0);
    let mut dh = vec![0.0f32; rows * LSTM];
    {
        let (dw, db) = split2(grad, layout::W_HEAD, layout::B_HEAD);
        dense_backward(&cache.h, rows, view(p, layout::W_HEAD), dmu, dw, db, Some(&mut dh));
    }
    // Through time: dz per row, the recurrent dh and dc carried from step t to t-1.
    let mut dz = vec![0.0f32; rows * GATES];
    let mut dc_carry = vec![0.0f32; rows * LSTM];
    let wh = lstm_h(p);
    for t in (0..pack.steps()).rev() {
        let r = pack.step_rows(t);
        for row in r.clone() {
            let g = &cache.gates[row * GATES..(row + 1) * GATES];
            for u in 0..LSTM {
                let (i, f, gg, o) = (g[u], g[LSTM + u], g[2 * LSTM + u], g[3 * LSTM + u]);
                let k = row * LSTM + u;
                let tc = cache.tc[k];
                let dhv = dh[k];
                let dc = dhv * o * (1.0 - tc * tc) + dc_carry[k];
                let cp = if t > 0 {
                    cache.c[row_c_prev(pack, t, row) * LSTM + u]
                } else {
                    0.0
                };
                let z = &mut dz[row * GATES..(row + 1) * GATES];
                z[u] = dc * gg * i * (1.0 - i);
                z[LSTM + u] = dc * cp * f * (1.0 - f);
                z[2 * LSTM + u] = dc * i * (1.0 - gg * gg);
                z[3 * LSTM + u] = dhv * tc * o * (1.0 - o);
                if t > 0 {
                    dc_carry[row_c_prev(pack, t, row) * LSTM + u] = dc * f;
                }
            }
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
    let mut dh2 = vec![0.0f32; rows * H2];
    {
        let w = &mut grad[layout::W_LSTM];
        let (wx, whg) = w.split_at_mut(H2 * GATES);
        gemm(
            1.0,
            Mat::new(&cache.h2, rows, H2).t(),
            Mat::new(&dz, rows, GATES),
            0.0,
            wx,
            GATES,
        );
        gemm(
            1.0,
            Mat::new(&cache.h_prev, rows, LSTM).t(),
            Mat::new(&dz, rows, GATES),
            0.0,
            whg,
            GATES,
        );
        column_sums(&dz, rows, GATES, &mut grad[layout::B_LSTM]);
        gemm(
            1.0,
            Mat::new(&dz, rows, GATES),
            Mat::new(lstm_x(p), H2, GATES).t(),
            0.0,
            &mut dh2,
            H2,
        );
    }
    tanh_grad(&cache.h2, &mut dh2);
    let mut dh1 = vec![0.0f32; rows * H1];
    {
        let (dw, db) = split2(grad, layout::W2, layout::B2);
        dense_backward(&cache.h1, rows, view(p, layout::W2), &dh2, dw, db, Some(&mut dh1));
    }
    tanh_grad(&cache.h1, &mut dh1);
    let (dw, db) = split2(grad, layout::W1, layout::B1);
    dense_backward(&cache.x, rows, view(p, layout::W1), &dh1, dw, db, None);
}

/// Forward-mode: the tangent dmu (rows × 2) of the mean in parameter direction `v`, around the point whose
/// activations are in `cache`.
pub fn tangent(p: &[f32], pack: &Packed, cache: &Cache, v: &[f32]) -> Vec<f32> {
    let rows = cache.rows;
    let mut d1 = vec![0.0f32; rows * H1];
    dense_tangent(
        &cache.x,
        None,
        rows,
        view(p, layout::W1),
        view(v, layout::W1),
        view(v, layout::B1),
        &mut d1,
    );
    tanh_grad(&cache.h1, &mut d1);
    let mut d2 = vec![0.0f32; rows * H2];
    dense_tangent(
        &cache.h1,
        Some(&d1),
        rows,
        view(p, layout::W2),
        view(v, layout::W2),
        view(v, layout::B2),
        &mut d2,
    );
    tanh_grad(&cache.h2, &mut d2);
    let mut dz = vec![0.0f32; rows * GATES];
    dense_tangent(
        &cache.h2,
        Some(&d2),
        rows,
        lstm_x(p),
        lstm_x(v),
        view(v, layout::B_LSTM),
        &mut dz,
    );
    // The recurrent half: dz_t += h_{t-1} dWh (all rows at once) + dh_{t-1} Wh (step by step).
    gemm(
        1.0,
        Mat::new(&cache.h_prev, rows, LSTM),
        Mat::new(lstm_h(v), LSTM, GATES),
        1.0,
        &mut dz,
        GATES,
    );
    let wh = lstm_h(p);
    let mut dh = vec![0.0f32; rows * LSTM];
    let mut dc = vec![0.0f32; rows * LSTM];
    for t in 0..pack.steps() {
        let r = pack.step_rows(t);
        let b = r.len();
        if t > 0 {
            let prev = pack.offsets[t - 1];
            let dhp = dh[prev * LSTM..(prev + b) * LSTM].to_vec();
            gemm(
                1.0,
                Mat::new(&dhp, b, LSTM),
                Mat::new(wh, LSTM, GATES),
                1.0,
                &mut dz[r.start * GATES..r.end * GATES],
                GATES,
            );
        }
        for row in r {
            let g = &cache.gates[row * GATES..(row + 1) * GATES];
            let z = &dz[row * GATES..(row + 1) * GATES];
            for u in 0..LSTM {
                let (i, f, gg, o) = (g[u], g[LSTM + u], g[2 * LSTM + u], g[3 * LSTM + u]);
                let (di, df, dg, d_o) = (
                    z[u] * i * (1.0 - i),
                    z[LSTM + u] * f * (1.0 - f),
                    z[2 * LSTM + u] * (1.0 - gg * gg),
                    z[3 * LSTM + u] * o * (1.0 - o),
                );
                let (cp, dcp) = if t > 0 {
                    let pr = row_c_prev(pack, t, row) * LSTM + u;
                    (cache.c[pr], dc[pr])
                } else {
                    (0.0, 0.0)
                };
                let k = row * LSTM + u;
                let dck = df * cp + f * dcp + di * gg + i * dg;
                dc[k] = dck;
                let tc = cache.tc[k];
                dh[k] = d_o * tc + o * (1.0 - tc * tc) * dck;
            }
        }
    }
    let mut dmu = vec![0.0f32; rows * ACT];
    dense_tangent(
        &cache.h,
        Some(&dh),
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
