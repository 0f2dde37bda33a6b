//! The trainable networks: forward, backward (through time) and forward-mode (Jacobian-vector) passes
//! over whole batches, with every parameter in one flat vector.
//!
//! Layers are written llm.c-style: each has its forward, backward and tangent (JVP) pass side by side with
//! the same shape comments, activations kept for the backward pass live in explicit buffers, and the
//! parameters are named views ([`rpl_core::policy::layout`] for the policy, [`value::layout`] for the value
//! network). tanh and sigmoid are rpl-core's own ([`rpl_core::math`]), so the trained network is the one the
//! robot runs.

pub mod adam;
pub mod gemm;
pub mod init;
pub mod policy;
pub mod simd;
pub mod value;

pub use adam::Adam;

use gemm::{gemm, gemm_packed, Mat, PackedB};
use rayon::prelude::*;

/// Rows per parallel chunk of element-wise work.
const ROWS: usize = 512;
/// Rows per parallel block of a layer: a multiple of every tile's height (12, 6, 4), and few enough that a
/// block of 256 outputs (120 KB) stays in a core's L2 between its product and its tanh. (512 rows, as
/// `ROWS`, ran the 27 → 256 layer at 50 GFLOP/s against 69, `cargo bench -p rpl-train --bench gemm_shapes`, AMD
/// EPYC, AVX2, 2026-12-17; 60 and 240 rows were within the noise of 120.)
const LAYER_ROWS: usize = 120;

/// y (rows × out) = x (rows × in) · W (in × out, input-major as in rpl-core) + b.
pub fn dense_forward(x: &[f32], rows: usize, w: &[f32], b: &[f32], y: &mut [f32]) {
    dense(x, rows, w, b, y, false);
}

/// y = tanh(x W + b): [`dense_forward`] and [`simd::tanh`] in one pass over each block of rows (while it is in
/// cache), the same bits.
pub fn dense_tanh_forward(x: &[f32], rows: usize, w: &[f32], b: &[f32], y: &mut [f32]) {
    dense(x, rows, w, b, y, true);
}

fn dense(x: &[f32], rows: usize, w: &[f32], b: &[f32], y: &mut [f32], tanh: bool) {
    let (n_in, n_out) = (w.len() / b.len(), b.len());
    assert!(x.len() >= rows * n_in && y.len() >= rows * n_out, "dense layer shapes");
    let packed = PackedB::new(Mat::new(w, n_in, n_out));
    y[..rows * n_out]
        .par_chunks_mut(LAYER_ROWS * n_out)
        .enumerate()
        .for_each(|(i, blk)| dense_block(&x[i * LAYER_ROWS * n_in..], &packed, b, blk, tanh));
}

/// One block of rows through a layer on the calling thread: y = x W + b (then tanh), as many rows as `y`
/// holds. Each row's bits depend on that row alone, so a layer gives the same bits in any blocks.
pub(crate) fn dense_block(x: &[f32], w: &PackedB, b: &[f32], y: &mut [f32], tanh: bool) {
    let n_out = b.len();
    for r in y.chunks_exact_mut(n_out) {
        r.copy_from_slice(b);
    }
    let rows = y.len() / n_out;
    gemm_packed(1.0, Mat::new(x, rows, w.k()), w, 1.0, y);
    if tanh {
        simd::tanh(y);
    }
}

/// Backward of [`dense_forward`]: dW = xᵀ dy and db = Σ dy are written (not accumulated); dx = dy Wᵀ when
/// asked for.
pub fn dense_backward(
    x: &[f32],
    rows: usize,
    w: &[f32],
    dy: &[f32],
    dw: &mut [f32],
    db: &mut [f32],
    dx: Option<&mut [f32]>,
) {
    let (n_in, n_out) = (w.len() / db.len(), db.len());
    gemm(
        1.0,
        Mat::new(x, rows, n_in).t(),
        Mat::new(dy, rows, n_out),
        0.0,
        dw,
        n_out,
    );
    column_sums(dy, rows, n_out, db);
    if let Some(dx) = dx {
        gemm(
            1.0,
            Mat::new(dy, rows, n_out),
            Mat::new(w, n_in, n_out).t(),
            0.0,
            dx,
            n_in,
        );
    }
}

/// [`dense_backward`] of a layer whose input x = tanh(·) came from the layer before: dW = xᵀ dy and db = Σ dy,
/// and the gradient at that tanh's input, dx = (dy Wᵀ) ⊙ (1 − x²) ([`input_grad_tanh`]).
pub fn dense_backward_tanh(
    x: &[f32],
    rows: usize,
    w: &[f32],
    dy: &[f32],
    dw: &mut [f32],
    db: &mut [f32],
    dx: &mut [f32],
) {
    dense_backward(x, rows, w, dy, dw, db, None);
    input_grad_tanh(dy, rows, w, db.len(), x, dx);
}

/// dx (rows × n_in) = (dy Wᵀ) ⊙ (1 − y²) for W (n_in × n_out) and the tanh outputs y (rows × n_in): the
/// product and [`tanh_grad`] in one parallel pass over blocks of rows, each block's product used while it is
/// in cache (every row's bits its own: the same as the whole product, then the whole tanh_grad).
pub fn input_grad_tanh(dy: &[f32], rows: usize, w: &[f32], n_out: usize, y: &[f32], dx: &mut [f32]) {
    let n_in = w.len() / n_out;
    let wt = PackedB::new(Mat::new(w, n_in, n_out).t());
    dx[..rows * n_in]
        .par_chunks_mut(LAYER_ROWS * n_in)
        .zip(dy[..rows * n_out].par_chunks(LAYER_ROWS * n_out))
        .zip(y[..rows * n_in].par_chunks(LAYER_ROWS * n_in))
        .for_each(|((dx, dy), y)| {
            gemm_packed(1.0, Mat::new(dy, dx.len() / n_in, n_out), &wt, 0.0, dx);
            simd::tanh_grad(y, dx);
        });
}

/// Tangent of [`dense_forward`]: dy = x dW + dx W + db (dx = None: the input does not vary).
pub fn dense_tangent(x: &[f32], dx: Option<&[f32]>, rows: usize, w: &[f32], dw: &[f32], db: &[f32], dy: &mut [f32]) {
    let (n_in, n_out) = (w.len() / db.len(), db.len());
    dense_forward(x, rows, dw, db, dy);
    if let Some(dx) = dx {
        gemm(1.0, Mat::new(dx, rows, n_in), Mat::new(w, n_in, n_out), 1.0, dy, n_out);
    }
}

/// Σ over rows, in row order (a fixed order: the same bits on any thread count).
pub fn column_sums(m: &[f32], rows: usize, cols: usize, out: &mut [f32]) {
    // Fixed blocks of rows summed in parallel, then the block sums in block order.
    let partial: Vec<Vec<f64>> = m[..rows * cols]
        .par_chunks(SUM_ROWS * cols)
        .map(|blk| {
            let mut s = vec![0.0f64; cols];
            simd::add_rows(blk, &mut s);
            s
        })
        .collect();
    fold_column_sums(partial.iter().map(|p| &p[..]), out);
}

/// Rows per block of [`column_sums`]' partial sums (each block's rows summed in f64, in row order).
pub(crate) const SUM_ROWS: usize = ROWS;

/// [`column_sums`]' last step: out = the blocks' partial sums added in block order.
pub(crate) fn fold_column_sums<'a>(partials: impl Iterator<Item = &'a [f64]> + Clone, out: &mut [f32]) {
    for (j, o) in out.iter_mut().enumerate() {
        *o = partials.clone().map(|p| p[j]).sum::<f64>() as f32;
    }
}

/// In place: d = d ⊙ (1 - y²), the backward (and tangent) of y = tanh(z).
pub fn tanh_grad(y: &[f32], d: &mut [f32]) {
    d.par_chunks_mut(ROWS * 64)
        .zip(y.par_chunks(ROWS * 64))
        .for_each(|(d, y)| simd::tanh_grad(y, d));
}

/// Σ a_i b_i in f64, in a fixed order.
pub fn dot(a: &[f32], b: &[f32]) -> f64 {
    a.par_chunks(4096)
        .zip(b.par_chunks(4096))
        .map(|(x, y)| x.iter().zip(y).map(|(&p, &q)| p as f64 * q as f64).sum::<f64>())
        .collect::<Vec<f64>>()
        .iter()
        .sum()
}
