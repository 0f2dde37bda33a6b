//! The probability of a sampled action in the policy-gradient surrogate: the paper's Gaussian, or the censored
//! Gaussian of what the robot executes (a departure).

#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, clap::ValueEnum, serde::Serialize, serde::Deserialize)]
pub enum Likelihood {
    /// The Gaussian density of the unclamped sample (the paper's, rllab's).
    #[default]
    Gaussian,
    /// The density of what the robot executes: a sample beyond a velocity limit is driven at the limit, so
    /// its probability is the Gaussian's mass beyond that limit (a censored Gaussian). Without this, the
    /// 72% of SCN steps whose mean speed lies above 0.7 m/s (issue 13) say nothing about slowing down: every
    /// sample is clamped to the same action, yet its Gaussian density rewards moving the mean toward it.
    /// The trust region keeps the Gaussian's KL and Fisher, which bound the censored one's from above
    /// (clamping is a function of the sample, and a function cannot increase a KL). A departure from the paper.
    Censored,
}

/// The velocity limits a sample is clamped to (Sec. III): v_T in [0, v̄_T], v_R in [−v̄_R, v̄_R].
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct ActionBounds {
    pub lo: [f32; 2],
    pub hi: [f32; 2],
}

impl ActionBounds {
    pub fn of(params: &rpl_core::Params) -> Self {
        ActionBounds {
            lo: [0.0, -params.v_r_max],
            hi: [params.v_t_max, params.v_r_max],
        }
    }
}

/// ln Q(z) = ln P(X > z) for a standard normal X, accurate in both tails.
fn ln_upper_tail(z: f64) -> f64 {
    if z < 30.0 {
        (0.5 * libm::erfc(z / core::f64::consts::SQRT_2)).ln()
    } else {
        // Asymptotic series (erfc underflows past z ≈ 37; the series' next term is below 2e-8 here): Q(z) ≈ φ(z)/z · (1 − 1/z² + 3/z⁴).
        let z2 = z * z;
        -0.5 * z2 - z.ln() - 0.5 * (2.0 * core::f64::consts::PI).ln() + (1.0 - 1.0 / z2 + 3.0 / (z2 * z2)).ln()
    }
}

/// φ(z)/Q(z), the standard normal's inverse Mills ratio.
fn inverse_mills(z: f64) -> f64 {
    (-0.5 * z * z - 0.5 * (2.0 * core::f64::consts::PI).ln() - ln_upper_tail(z)).exp()
}

impl Likelihood {
    /// ln p(a | μ, σ) of one action component, up to a constant that cancels in probability ratios.
    pub(super) fn ln_p(self, a: f64, mu: f64, sigma: f64, lo: f64, hi: f64) -> f64 {
        match self {
            Likelihood::Censored if a >= hi => ln_upper_tail((hi - mu) / sigma),
            Likelihood::Censored if a <= lo => ln_upper_tail((mu - lo) / sigma),
            _ => -(a - mu).powi(2) / (2.0 * sigma * sigma),
        }
    }

    /// ln p(a | μ, σ) of one action component with σ's normalisation (−ln σ for a density; a censored mass
    /// has none), for ratios between different σ.
    pub(super) fn ln_p_with_sigma(self, a: f64, mu: f64, sigma: f64, lo: f64, hi: f64) -> f64 {
        match self {
            Likelihood::Censored if a >= hi || a <= lo => self.ln_p(a, mu, sigma, lo, hi),
            _ => -(a - mu).powi(2) / (2.0 * sigma * sigma) - sigma.ln(),
        }
    }

    /// ∂ ln p(a | μ, σ) / ∂ln σ of one action component.
    pub(super) fn d_ln_p_d_ln_sigma(self, a: f64, mu: f64, sigma: f64, lo: f64, hi: f64) -> f64 {
        match self {
            Likelihood::Censored if a >= hi => {
                let z = (hi - mu) / sigma;
                z * inverse_mills(z)
            }
            Likelihood::Censored if a <= lo => {
                let z = (mu - lo) / sigma;
                z * inverse_mills(z)
            }
            _ => (a - mu).powi(2) / (sigma * sigma) - 1.0,
        }
    }

    /// ∂ ln p(a | μ, σ) / ∂μ of one action component.
    pub(super) fn d_ln_p(self, a: f64, mu: f64, sigma: f64, lo: f64, hi: f64) -> f64 {
        match self {
            Likelihood::Censored if a >= hi => inverse_mills((hi - mu) / sigma) / sigma,
            Likelihood::Censored if a <= lo => -inverse_mills((mu - lo) / sigma) / sigma,
            _ => (a - mu) / (sigma * sigma),
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_censored_likelihood_and_its_gradient() {
        let (lo, hi, sigma) = (0.0, 0.7, 0.05);
        // The tail is continuous where its formula changes, and Q(0) = 1/2.
        assert!((ln_upper_tail(30.0 - 1e-9) - ln_upper_tail(30.0)).abs() < 1e-6);
        assert!((ln_upper_tail(0.0) - 0.5f64.ln()).abs() < 1e-12);
        assert!(ln_upper_tail(200.0).is_finite());
        let c = Likelihood::Censored;
        for (a, mu) in [
            (0.8, 0.75),
            (0.8, 0.6),
            (0.8, -3.0),
            (-0.1, 0.02),
            (-0.1, 0.9),
            (0.3, 0.31),
        ] {
            let h = 1e-6;
            let numeric = (c.ln_p(a, mu + h, sigma, lo, hi) - c.ln_p(a, mu - h, sigma, lo, hi)) / (2.0 * h);
            let exact = c.d_ln_p(a, mu, sigma, lo, hi);
            assert!(
                (numeric - exact).abs() < 1e-4 * exact.abs().max(1.0),
                "{a} {mu}: {numeric} vs {exact}"
            );
        }
        // A sample clamped at the top pulls the mean up, one at the bottom down, however far the mean is;
        // inside the limits it is the Gaussian's.
        assert!(c.d_ln_p(0.8, 0.2, sigma, lo, hi) > 0.0 && c.d_ln_p(-0.1, 0.5, sigma, lo, hi) < 0.0);
        // Far inside, the mass beyond the bound barely changes: a mean already above the limit has almost
        // nothing to gain from a clamped sample, unlike the Gaussian density's (a - μ)/σ² = 8.
        assert!(c.d_ln_p(0.8, 1.0, sigma, lo, hi) < 1e-3);
        assert_eq!(
            c.ln_p(0.3, 0.31, sigma, lo, hi),
            Likelihood::Gaussian.ln_p(0.3, 0.31, sigma, lo, hi)
        );
    }
}
