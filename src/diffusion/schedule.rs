//! The cosine noise schedule of Nichol & Dhariwal (2021), which the source paper uses, and the DDPM quantities
//! derived from it.
//!
//! `ᾱ(t) = f(t) / f(0)`, `f(t) = cos²(((t/T) + s) / (1 + s) · π/2)`, `s = 0.008`; `β_t = 1 − ᾱ_t / ᾱ_{t−1}`,
//! clipped to 0.999. Steps are numbered 1..=T as in the paper; arrays are indexed by `t − 1`.

/// DDPM coefficients for T steps.
#[derive(Clone, Debug, PartialEq)]
pub struct NoiseSchedule {
    pub betas: Vec<f64>,
    /// α_t = 1 − β_t.
    pub alphas: Vec<f64>,
    /// ᾱ_t = Π α_s for s ≤ t.
    pub alpha_bars: Vec<f64>,
    /// σ_t² of the reverse step: the posterior variance β̃_t = β_t (1 − ᾱ_{t−1}) / (1 − ᾱ_t) (0 at t = 1).
    pub posterior_variances: Vec<f64>,
}

impl NoiseSchedule {
    pub const OFFSET: f64 = 0.008;
    pub const MAX_BETA: f64 = 0.999;

    pub fn cosine(steps: usize) -> NoiseSchedule {
        assert!(steps >= 1, "a schedule needs at least one step");
        let f = |t: f64| {
            let x = (t / steps as f64 + Self::OFFSET) / (1.0 + Self::OFFSET) * std::f64::consts::FRAC_PI_2;
            x.cos().powi(2)
        };
        let bar = |t: usize| f(t as f64) / f(0.0);
        let betas: Vec<f64> = (1..=steps).map(|t| (1.0 - bar(t) / bar(t - 1)).min(Self::MAX_BETA)).collect();
        let alphas: Vec<f64> = betas.iter().map(|b| 1.0 - b).collect();
        let mut alpha_bars = Vec::with_capacity(steps);
        let mut product = 1.0;
        for a in &alphas {
            product *= a;
            alpha_bars.push(product);
        }
        let posterior_variances = (0..steps)
            .map(|i| if i == 0 { 0.0 } else { betas[i] * (1.0 - alpha_bars[i - 1]) / (1.0 - alpha_bars[i]) })
            .collect();
        NoiseSchedule { betas, alphas, alpha_bars, posterior_variances }
    }

    pub fn steps(&self) -> usize {
        self.betas.len()
    }

    /// Coefficients of the forward process at step t (1..=T): `x_t = √ᾱ_t x_0 + √(1 − ᾱ_t) ε`.
    pub fn forward_coefficients(&self, t: usize) -> (f64, f64) {
        let bar = self.alpha_bars[t - 1];
        (bar.sqrt(), (1.0 - bar).sqrt())
    }

    /// Coefficients of the reverse mean at step t: `μ = a (x_t − b ε̂)`, `a = 1/√α_t`, `b = β_t / √(1 − ᾱ_t)`.
    pub fn mean_coefficients(&self, t: usize) -> (f64, f64) {
        let i = t - 1;
        (1.0 / self.alphas[i].sqrt(), self.betas[i] / (1.0 - self.alpha_bars[i]).sqrt())
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn cosine_schedule_matches_closed_form() {
        let s = NoiseSchedule::cosine(25);
        assert_eq!(s.steps(), 25);
        // ᾱ_t in closed form, independently of the β recursion.
        let f = |t: f64| ((t / 25.0 + 0.008) / 1.008 * std::f64::consts::FRAC_PI_2).cos().powi(2);
        for t in 1..=24 {
            assert!((s.alpha_bars[t - 1] - f(t as f64) / f(0.0)).abs() < 1e-12, "t = {t}");
        }
        // The last step is clipped (f(T) = cos²(π/2) = 0): β_T = 0.999.
        assert!((s.betas[24] - 0.999).abs() < 1e-12);
        // β grows monotonically from ~0.4% at t = 1.
        assert!((s.betas[0] - (1.0 - f(1.0) / f(0.0))).abs() < 1e-12 && s.betas[0] < 0.01);
        assert!(s.betas.windows(2).all(|w| w[1] > w[0]));
        assert_eq!(s.posterior_variances[0], 0.0);
        let i = 10;
        let expected = s.betas[i] * (1.0 - s.alpha_bars[i - 1]) / (1.0 - s.alpha_bars[i]);
        assert!((s.posterior_variances[i] - expected).abs() < 1e-15);
        let (a, b) = s.forward_coefficients(25);
        assert!(a < 0.03 && (a * a + b * b - 1.0).abs() < 1e-12);
    }
}
