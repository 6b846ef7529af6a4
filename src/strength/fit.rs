//! Maximum-likelihood Weibull fit of measured strengths, as used to calibrate a strength
//! model from single-particle crushing tests (paper Fig. 1).

use serde::{Deserialize, Serialize};

/// Fitted two-parameter Weibull distribution.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub struct WeibullFit {
    /// Weibull modulus m.
    pub modulus: f64,
    /// 37 % strength q0 (same units as the data).
    pub q0: f64,
    /// Asymptotic standard error of m, ≈ 0.78 m / √n (Thoman et al. 1969).
    pub modulus_std_error: f64,
    /// Number of values fitted.
    pub count: usize,
}

/// Fits P_s = exp(−(q/q0)^m) to positive, finite values by maximum likelihood; `None`
/// with fewer than two distinct values.
///
/// m solves Σ qᵢ^m ln qᵢ / Σ qᵢ^m − 1/m − mean(ln qᵢ) = 0 (monotonic in m, solved by
/// bisection on a log scale), then q0 = (Σ qᵢ^m / n)^{1/m}. Values are scaled by their
/// maximum first so that qᵢ^m cannot overflow.
pub fn fit_weibull(values: &[f64]) -> Option<WeibullFit> {
    let vmax = values.iter().copied().fold(0.0_f64, f64::max);
    if values.len() < 2 || values.iter().any(|v| !v.is_finite() || *v <= 0.0) {
        return None;
    }
    let x: Vec<f64> = values.iter().map(|v| v / vmax).collect();
    let ln: Vec<f64> = x.iter().map(|v| v.ln()).collect();
    let mean_ln = ln.iter().sum::<f64>() / x.len() as f64;
    if ln.iter().all(|l| (l - mean_ln).abs() < 1e-15) {
        return None;
    }
    let g = |m: f64| {
        let (mut s, mut sl) = (0.0, 0.0);
        for (&xi, &li) in x.iter().zip(&ln) {
            let p = xi.powf(m);
            s += p;
            sl += p * li;
        }
        sl / s - 1.0 / m - mean_ln
    };
    let (mut lo, mut hi) = (1e-3_f64, 1e3_f64);
    for _ in 0..200 {
        let mid = (lo * hi).sqrt();
        if g(mid) < 0.0 {
            lo = mid;
        } else {
            hi = mid;
        }
    }
    let m = (lo * hi).sqrt();
    let q0 = (x.iter().map(|v| v.powf(m)).sum::<f64>() / x.len() as f64).powf(1.0 / m) * vmax;
    Some(WeibullFit {
        modulus: m,
        q0,
        modulus_std_error: 0.78 * m / (x.len() as f64).sqrt(),
        count: x.len(),
    })
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::strength::StrengthModel;
    use rand::SeedableRng;

    #[test]
    fn recovers_parameters_within_statistical_error() {
        let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(9);
        for (m, n) in [(3.3, 100), (1.0, 200), (6.0, 1000)] {
            let model = StrengthModel::weibull(m, 37.5e6, 2e-3);
            let q: Vec<f64> = (0..n).map(|_| model.sample(2e-3, &mut rng)).collect();
            let fit = fit_weibull(&q).unwrap();
            assert!(
                (fit.modulus - m).abs() < 3.0 * fit.modulus_std_error,
                "m = {m}: fitted {fit:?}"
            );
            assert!(
                (fit.q0 / 37.5e6 - 1.0).abs() < 3.0 * 1.05 / m / (n as f64).sqrt(),
                "{fit:?}"
            );
        }
    }

    #[test]
    fn degenerate_input_gives_none() {
        assert!(fit_weibull(&[1.0]).is_none());
        assert!(fit_weibull(&[2.0, 2.0, 2.0]).is_none());
        assert!(fit_weibull(&[1.0, -1.0]).is_none());
    }
}
