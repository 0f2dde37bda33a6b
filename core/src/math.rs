//! The transcendental functions of the policy, the same bits on every target.
//!
//! libm's `expf`/`tanhf` are exact to about an ulp but branchy and slow (measured at two thirds of a naive
//! host policy step). These are built from `+ - * /` and bit assembly, which IEEE
//! 754 defines to the bit, so x86_64 (SSE) and the Cortex-M3 (soft-float) agree exactly; rustc never fuses a
//! multiply and an add on its own. They also vectorise. The trainer (host-train) uses the same functions so
//! the trained network is the network the robot runs.
//!
//! Accuracy, checked in the tests against libm over a dense sweep: `exp` within 2 ulp relative, `tanh` and
//! `sigmoid` within 3e-7 absolute.

/// 1.5 · 2^23: adding and subtracting it rounds an f32 of magnitude below 2^22 to the nearest integer.
const ROUND_MAGIC: f32 = 12_582_912.0;
const LOG2_E: f32 = core::f32::consts::LOG2_E;
/// ln 2 split in a high part with trailing zero bits (so k·LN2_HI is exact for |k| < 256) and the rest
/// (Cody-Waite range reduction).
const LN2_HI: f32 = 0.693_145_75;
const LN2_LO: f32 = 1.428_606_8e-6;

/// e^x for x in [-87.3, 88]; clamped outside (so never inf, never a denormal).
#[inline(always)]
pub fn exp(x: f32) -> f32 {
    let x = x.clamp(-87.3, 88.0);
    // x = k ln2 + r with |r| <= ln2/2, then e^x = 2^k e^r.
    let shifted = x * LOG2_E + ROUND_MAGIC;
    let k = shifted - ROUND_MAGIC;
    let r = (x - k * LN2_HI) - k * LN2_LO;
    // Taylor series of e^r to degree 7 (truncation error below 1e-8 on |r| <= 0.347), Horner form.
    let p = 1.0
        + r * (1.0
            + r * (0.5
                + r * (1.0 / 6.0 + r * (1.0 / 24.0 + r * (1.0 / 120.0 + r * (1.0 / 720.0 + r * (1.0 / 5040.0)))))));
    // 2^k assembled from its exponent bits; k is in [-126, 127] after the clamp.
    // The low mantissa bits of `shifted` hold k itself: no float-to-int conversion needed.
    let k_int = (shifted.to_bits() as i32).wrapping_sub(ROUND_MAGIC.to_bits() as i32);
    let two_k = f32::from_bits((k_int.wrapping_add(127) as u32) << 23);
    p * two_k
}

/// The logistic function 1 / (1 + e^-x).
#[inline(always)]
pub fn sigmoid(x: f32) -> f32 {
    1.0 / (1.0 + exp(-x))
}

/// tanh x = 1 - 2 / (e^{2x} + 1), odd by construction. Exactly ±1 for |x| ≥ 10 (f32 tanh rounds to ±1 from 9.01 on).
#[inline(always)]
pub fn tanh(x: f32) -> f32 {
    let a = x.abs().min(10.0);
    let t = 1.0 - 2.0 / (exp(2.0 * a) + 1.0);
    t.copysign(x)
}

/// [`tanh`] over a slice, written as a plain loop so it vectorises.
#[inline]
pub fn tanh_in_place(v: &mut [f32]) {
    for x in v.iter_mut() {
        *x = tanh(*x);
    }
}

/// [`sigmoid`] over a slice.
#[inline]
pub fn sigmoid_in_place(v: &mut [f32]) {
    for x in v.iter_mut() {
        *x = sigmoid(*x);
    }
}

/// sqrt through libm: correctly rounded (IEEE 754 requires it), so identical on every target.
#[inline(always)]
pub fn sqrt(x: f32) -> f32 {
    libm::sqrtf(x)
}

#[cfg(test)]
mod tests {
    use super::*;

    fn sweep(lo: f32, hi: f32, n: usize) -> impl Iterator<Item = f32> {
        (0..=n).map(move |i| lo + (hi - lo) * (i as f32) / (n as f32))
    }

    #[test]
    fn exp_matches_libm_within_two_ulp() {
        for x in sweep(-87.0, 88.0, 200_000) {
            let ours = exp(x);
            let reference = libm::exp(x as f64);
            let rel = ((ours as f64 - reference) / reference).abs();
            assert!(rel < 2.5e-7, "exp({x}) = {ours}, libm {reference}, rel {rel}");
        }
        assert_eq!(exp(0.0), 1.0);
    }

    #[test]
    fn tanh_and_sigmoid_match_libm() {
        for x in sweep(-20.0, 20.0, 400_001) {
            let t = tanh(x) as f64;
            assert!((t - libm::tanh(x as f64)).abs() < 3e-7, "tanh({x}) = {t}");
            let s = sigmoid(x) as f64;
            let s_ref = 1.0 / (1.0 + libm::exp(-(x as f64)));
            assert!((s - s_ref).abs() < 3e-7, "sigmoid({x}) = {s}");
        }
        assert_eq!(tanh(0.0), 0.0);
        assert_eq!(tanh(30.0), 1.0);
        assert_eq!(tanh(-30.0), -1.0);
        assert_eq!(sigmoid(-200.0).clamp(0.0, 1e-30), sigmoid(-200.0));
    }

    #[test]
    fn tanh_is_odd_and_monotone() {
        let mut last = -1.0f32;
        for x in sweep(-10.0, 10.0, 100_000) {
            assert_eq!(tanh(-x), -tanh(x));
            let t = tanh(x);
            assert!(t >= last, "tanh not monotone at {x}");
            last = t;
        }
    }

    #[test]
    fn extreme_and_nan_inputs_stay_finite_or_nan() {
        assert!(exp(1e30).is_finite());
        assert!(exp(-1e30) > 0.0);
        assert!(tanh(f32::INFINITY) == 1.0 && tanh(f32::NEG_INFINITY) == -1.0);
        assert!(sigmoid(f32::INFINITY) == 1.0 && sigmoid(f32::NEG_INFINITY) >= 0.0);
    }
}
