//! The LSTM cell of one row, written once: its forward pass (the robot's inference and the trainer's), and
//! beside it the backward pass and the tangent (forward-mode, Jacobian-vector) pass the trainer needs, in the
//! llm.c habit of keeping a layer's passes side by side with the same names.
//!
//! With the pre-activations z = [z_i, z_f, z_g, z_o] (each as wide as the cell, `c.len()`; the policy's is
//! [`crate::policy::LSTM`]):
//! i = σ(z_i), f = σ(z_f), g = tanh(z_g), o = σ(z_o), c = f·c_prev + i·g, h = o·tanh(c).
//! A trajectory's first step has no c_prev (`None`): it is 0. The arithmetic of each value is fixed (the same
//! expression in the same order on every target), so the trainer's forward pass and rpl-core's step agree to
//! the bit. The fixed-point policy ([`crate::q15`]) has its own cell in Q15 arithmetic, checked against this
//! one by its tests.

use crate::math::{sigmoid_in_place, tanh_in_place};

/// Forward. `a` comes in holding z and leaves holding the activations [i, f, g, o] (what backward and tangent
/// read); writes the cell c, tc = tanh(c) and h = o·tc.
#[inline(always)]
pub fn forward(a: &mut [f32], c_prev: Option<&[f32]>, c: &mut [f32], tc: &mut [f32], h: &mut [f32]) {
    check_width(a, c);
    let n = c.len();
    sigmoid_in_place(&mut a[..2 * n]);
    tanh_in_place(&mut a[2 * n..3 * n]);
    sigmoid_in_place(&mut a[3 * n..]);
    let [i, f, g, o] = gates(a, n);
    match c_prev {
        Some(p) => cell(i, f, g, &p[..n], c),
        None => cell(i, f, g, Zeros, c),
    }
    tc.copy_from_slice(c);
    tanh_in_place(tc);
    for (h, (&o, &tc)) in h.iter_mut().zip(o.iter().zip(tc.iter())) {
        *h = o * tc;
    }
}

/// c = f·c_prev + i·g.
#[inline(always)]
fn cell(i: &[f32], f: &[f32], g: &[f32], c_prev: impl Values, c: &mut [f32]) {
    let n = c.len();
    let (i, f, g) = (&i[..n], &f[..n], &g[..n]);
    for u in 0..n {
        c[u] = f[u] * c_prev.at(u) + i[u] * g[u];
    }
}

/// The previous step's values, or zeros at a trajectory's first step: the loops below are written once and
/// compiled for each, so neither reads an `Option` per unit (which would keep them out of vector lanes).
trait Values: Copy {
    fn at(self, u: usize) -> f32;
}
impl Values for &[f32] {
    #[inline(always)]
    fn at(self, u: usize) -> f32 {
        self[u]
    }
}
#[derive(Clone, Copy)]
struct Zeros;
impl Values for Zeros {
    #[inline(always)]
    fn at(self, _: usize) -> f32 {
        0.0
    }
}

/// The four gates' slices [i, f, g, o] of `a`, each `n` long.
#[inline(always)]
fn gates(a: &[f32], n: usize) -> [&[f32]; 4] {
    [&a[..n], &a[n..2 * n], &a[2 * n..3 * n], &a[3 * n..4 * n]]
}

/// The gates are four times the cell's width (a mismatch is a bug of the caller, not of its input).
fn check_width(a: &[f32], c: &[f32]) {
    debug_assert_eq!(a.len(), 4 * c.len(), "LSTM gates must be 4 × the cell width");
}

/// Backward. From the activations `a`, `tc` and `c_prev` of the forward pass, the gradient `dh` reaching h and
/// `dc_next` reaching c from the next step (the next step's dc·f), writes the gradient `dz` of the
/// pre-activations and `dc_to_prev` = dc·f, the part that reaches c_prev.
#[inline(always)]
pub fn backward(
    a: &[f32],
    tc: &[f32],
    c_prev: Option<&[f32]>,
    dh: &[f32],
    dc_next: &[f32],
    dz: &mut [f32],
    dc_to_prev: &mut [f32],
) {
    check_width(a, tc);
    let n = tc.len();
    match c_prev {
        Some(p) => backward_units(a, tc, &p[..n], dh, dc_next, dz, dc_to_prev),
        None => backward_units(a, tc, Zeros, dh, dc_next, dz, dc_to_prev),
    }
}

#[inline(always)]
fn backward_units(
    a: &[f32],
    tc: &[f32],
    c_prev: impl Values,
    dh: &[f32],
    dc_next: &[f32],
    dz: &mut [f32],
    dc_to_prev: &mut [f32],
) {
    let n = tc.len();
    let [i, f, g, o] = gates(a, n);
    let (dh, dc_next, dc_to_prev) = (&dh[..n], &dc_next[..n], &mut dc_to_prev[..n]);
    let (dz_i, rest) = dz[..4 * n].split_at_mut(n);
    let (dz_f, rest) = rest.split_at_mut(n);
    let (dz_g, dz_o) = rest.split_at_mut(n);
    for u in 0..n {
        let (i, f, g, o) = (i[u], f[u], g[u], o[u]);
        let dc = dh[u] * o * (1.0 - tc[u] * tc[u]) + dc_next[u];
        let cp = c_prev.at(u);
        dz_i[u] = dc * g * i * (1.0 - i);
        dz_f[u] = dc * cp * f * (1.0 - f);
        dz_g[u] = dc * i * (1.0 - g * g);
        dz_o[u] = dh[u] * tc[u] * o * (1.0 - o);
        dc_to_prev[u] = dc * f;
    }
}

/// Tangent. From the activations `a`, `tc` and the forward pass's c_prev with its tangent (`prev`: (c_prev,
/// dc_prev), None at a first step), and the tangent `dz` of the pre-activations, writes the tangents of c and h.
#[inline(always)]
pub fn tangent(a: &[f32], tc: &[f32], prev: Option<(&[f32], &[f32])>, dz: &[f32], dc: &mut [f32], dh: &mut [f32]) {
    check_width(a, tc);
    let n = tc.len();
    match prev {
        Some((c, d)) => tangent_units(a, tc, &c[..n], &d[..n], dz, dc, dh),
        None => tangent_units(a, tc, Zeros, Zeros, dz, dc, dh),
    }
}

#[inline(always)]
fn tangent_units(
    a: &[f32],
    tc: &[f32],
    c_prev: impl Values,
    dc_prev: impl Values,
    dz: &[f32],
    dc: &mut [f32],
    dh: &mut [f32],
) {
    let n = tc.len();
    let [i, f, g, o] = gates(a, n);
    let [dz_i, dz_f, dz_g, dz_o] = gates(dz, n);
    let (dc, dh) = (&mut dc[..n], &mut dh[..n]);
    for u in 0..n {
        let (i, f, g, o) = (i[u], f[u], g[u], o[u]);
        let (di, df, dg, d_o) = (
            dz_i[u] * i * (1.0 - i),
            dz_f[u] * f * (1.0 - f),
            dz_g[u] * (1.0 - g * g),
            dz_o[u] * o * (1.0 - o),
        );
        let (cp, dcp) = (c_prev.at(u), dc_prev.at(u));
        let dck = df * cp + f * dcp + di * g + i * dg;
        dc[u] = dck;
        dh[u] = d_o * tc[u] + o * (1.0 - tc[u] * tc[u]) * dck;
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::policy::{GATES, LSTM};

    fn pre_activations(k: u32) -> [f32; GATES] {
        core::array::from_fn(|j| libm::sinf(0.37 * (j as f32 + 1.0) * (k as f32 + 1.0)) * 2.0)
    }

    /// h and c after one step from z and c_prev.
    fn run(z: &[f32; GATES], c_prev: &[f32; LSTM]) -> ([f32; LSTM], [f32; LSTM]) {
        let (mut a, mut c, mut tc, mut h) = (*z, [0.0; LSTM], [0.0; LSTM], [0.0; LSTM]);
        forward(&mut a, Some(c_prev), &mut c, &mut tc, &mut h);
        (c, h)
    }

    #[test]
    fn a_first_step_is_a_step_from_zero() {
        let z = pre_activations(1);
        let (mut a, mut c, mut tc, mut h) = (z, [0.0; LSTM], [0.0; LSTM], [0.0; LSTM]);
        forward(&mut a, None, &mut c, &mut tc, &mut h);
        assert_eq!((c, h), run(&z, &[0.0; LSTM]));
    }

    /// Backward and tangent against central differences of the forward pass, in f64 of the f32 results.
    #[test]
    fn backward_and_tangent_match_finite_differences() {
        let z = pre_activations(2);
        let c_prev: [f32; LSTM] = core::array::from_fn(|u| libm::cosf(u as f32) * 0.8);
        let (dz_dir, dc_dir): ([f32; GATES], [f32; LSTM]) = (
            core::array::from_fn(|j| libm::sinf(j as f32 * 1.3)),
            core::array::from_fn(|u| libm::cosf(u as f32 * 0.7)),
        );
        // Tangent along (dz_dir, dc_dir).
        let (mut a, mut c, mut tc, mut h) = (z, [0.0; LSTM], [0.0; LSTM], [0.0; LSTM]);
        forward(&mut a, Some(&c_prev), &mut c, &mut tc, &mut h);
        let (mut dc, mut dh) = ([0.0; LSTM], [0.0; LSTM]);
        tangent(&a, &tc, Some((&c_prev, &dc_dir)), &dz_dir, &mut dc, &mut dh);
        let eps = 1e-3f32;
        let shifted = |s: f32| {
            let z: [f32; GATES] = core::array::from_fn(|j| z[j] + s * dz_dir[j]);
            let cp: [f32; LSTM] = core::array::from_fn(|u| c_prev[u] + s * dc_dir[u]);
            run(&z, &cp)
        };
        let ((c_hi, h_hi), (c_lo, h_lo)) = (shifted(eps), shifted(-eps));
        for u in 0..LSTM {
            let fd_c = (c_hi[u] - c_lo[u]) / (2.0 * eps);
            let fd_h = (h_hi[u] - h_lo[u]) / (2.0 * eps);
            assert!((fd_c - dc[u]).abs() < 2e-3, "dc[{u}]: {} vs {fd_c}", dc[u]);
            assert!((fd_h - dh[u]).abs() < 2e-3, "dh[{u}]: {} vs {fd_h}", dh[u]);
        }
        // Backward: the loss L = Σ wh·h + wc·c (wc plays the next step's dc·f); ∂L/∂z · dz_dir + ∂L/∂c_prev ·
        // dc_dir must equal the tangent of L.
        let wh: [f32; LSTM] = core::array::from_fn(|u| libm::sinf(u as f32 + 0.5));
        let wc: [f32; LSTM] = core::array::from_fn(|u| libm::cosf(u as f32 + 0.2) * 0.5);
        let (mut dz, mut to_prev) = ([0.0; GATES], [0.0; LSTM]);
        backward(&a, &tc, Some(&c_prev), &wh, &wc, &mut dz, &mut to_prev);
        let by_backward: f64 = (0..GATES).map(|j| dz[j] as f64 * dz_dir[j] as f64).sum::<f64>()
            + (0..LSTM).map(|u| to_prev[u] as f64 * dc_dir[u] as f64).sum::<f64>();
        let by_tangent: f64 = (0..LSTM)
            .map(|u| wh[u] as f64 * dh[u] as f64 + wc[u] as f64 * dc[u] as f64)
            .sum();
        assert!(
            (by_backward - by_tangent).abs() < 1e-4 * by_tangent.abs().max(1.0),
            "{by_backward} vs {by_tangent}"
        );
    }
}
