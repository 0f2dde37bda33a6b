//! The value network of GAE (Sec. V): an MLP 21 → 256 → 64 → 16 (tanh) → 1 on the true state, with the
//! policy's fixed input normalisation and a fixed output scale (returns are of the order of the ±10000
//! terminal rewards; the network predicts return / [`OUTPUT_SCALE`]).

use super::{dense_backward, dense_backward_tanh, dense_forward, dense_tangent, dense_tanh_forward, tanh_grad};
use rpl_core::observation::OBS_DIM;
use std::ops::Range;

pub const OUTPUT_SCALE: f32 = 1000.0;
const SIZES: [usize; 5] = [OBS_DIM, 256, 64, 16, 1];

/// Named views of the value network's flat parameters: (W, b) per layer, W input-major.
pub mod layout {
    use super::*;

    pub const fn weights(layer: usize) -> Range<usize> {
        let mut at = 0;
        let mut l = 0;
        while l < layer {
            at += SIZES[l] * SIZES[l + 1] + SIZES[l + 1];
            l += 1;
        }
        at..at + SIZES[layer] * SIZES[layer + 1]
    }

    pub const fn bias(layer: usize) -> Range<usize> {
        let w = weights(layer);
        w.end..w.end + SIZES[layer + 1]
    }

    pub const LAYERS: usize = 4;
    pub const N_PARAMS: usize = bias(LAYERS - 1).end;
}

/// Activations of a forward pass: the input and each layer's output.
#[derive(Default)]
pub struct Cache {
    pub rows: usize,
    acts: [Vec<f32>; 5],
}

impl Cache {
    /// The predicted values (in return units).
    pub fn values(&self) -> Vec<f32> {
        self.acts[4].iter().map(|v| v * OUTPUT_SCALE).collect()
    }
}

/// Forward over `x` (rows × 21), already normalised.
pub fn forward(p: &[f32], x: &[f32], rows: usize, cache: &mut Cache) {
    cache.rows = rows;
    cache.acts[0].clear();
    cache.acts[0].extend_from_slice(&x[..rows * OBS_DIM]);
    for l in 0..layout::LAYERS {
        let (done, rest) = cache.acts.split_at_mut(l + 1);
        rest[0].resize(rows * SIZES[l + 1], 0.0);
        let layer = if l + 1 < layout::LAYERS {
            dense_tanh_forward
        } else {
            dense_forward
        };
        layer(
            &done[l],
            rows,
            &p[layout::weights(l)],
            &p[layout::bias(l)],
            &mut rest[0],
        );
    }
}

/// The gradient (into `grad`) of Σ_rows dv · v, with dv per row in network-output units.
pub fn backward(p: &[f32], cache: &Cache, dv: &[f32], grad: &mut [f32]) {
    let rows = cache.rows;
    let mut d = dv.to_vec();
    for l in (0..layout::LAYERS).rev() {
        let (w, b) = (layout::weights(l), layout::bias(l));
        let (gw, gb) = grad[w.start..b.end].split_at_mut(w.len());
        if l == 0 {
            dense_backward(&cache.acts[0], rows, &p[w], &d, gw, gb, None);
            break;
        }
        // Every layer's input but the first is the tanh output of the layer before: dx goes through it.
        let mut dx = vec![0.0f32; rows * SIZES[l]];
        dense_backward_tanh(&cache.acts[l], rows, &p[w], &d, gw, gb, &mut dx);
        d = dx;
    }
}

/// Forward-mode: the tangent of the network output (rows) in parameter direction `v`.
pub fn tangent(p: &[f32], cache: &Cache, v: &[f32]) -> Vec<f32> {
    let rows = cache.rows;
    let mut d: Option<Vec<f32>> = None;
    for l in 0..layout::LAYERS {
        let mut out = vec![0.0f32; rows * SIZES[l + 1]];
        dense_tangent(
            &cache.acts[l],
            d.as_deref(),
            rows,
            &p[layout::weights(l)],
            &v[layout::weights(l)],
            &v[layout::bias(l)],
            &mut out,
        );
        if l + 1 < layout::LAYERS {
            tanh_grad(&cache.acts[l + 1], &mut out);
        }
        d = Some(out);
    }
    d.unwrap_or_default()
}
