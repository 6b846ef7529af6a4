//! A complete strength model: distribution, Weibull modulus, 37 % strength at a reference
//! size, size law and comminution limit (paper, "Particle strengths" and Table 1).

use super::distribution::Distribution;
use super::gamma::gamma;
use super::size_law::SizeLaw;
use rand::Rng;
use rand_distr::{Distribution as _, Uniform, Weibull};
use serde::{Deserialize, Serialize};

/// How strong each particle is, as a function of its diameter. Strengths are in units of
/// the breakage criterion (for the paper's criterion, the octahedral shear stress q).
///
/// ```
/// use rapier_crush::strength::StrengthModel;
/// let silica = StrengthModel::weibull(3.3, 37.5e6, 2e-3);
/// assert!((silica.mean_at(2e-3) / 1e6 - 33.6).abs() < 0.05); // eq. (7)
/// // Volume law, eq. (4): half the size is 2^(3/3.3) = 1.88 times stronger.
/// assert!((silica.q0_at(1e-3) / silica.q0_at(2e-3) - 2f64.powf(3.0 / 3.3)).abs() < 1e-12);
/// ```
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct StrengthModel {
    /// The distribution at each size (default Weibull).
    #[serde(default)]
    pub distribution: Distribution,
    /// Weibull modulus m: the spread of the Weibull distribution, and the exponent of the
    /// volume and surface size laws. Used by every distribution for the mean (eq. 8).
    pub modulus: f64,
    /// 37 % strength q0 at the reference diameter (Pa): 37 % of particles are stronger.
    pub q0: f64,
    /// The reference diameter d0 (m).
    pub reference_diameter: f64,
    /// The size law (default `volume`, eq. 4).
    #[serde(default)]
    pub size_law: SizeLaw,
    /// Particles with diameter ≤ this (m) never break; `null` for no limit.
    #[serde(default)]
    pub comminution_limit: Option<f64>,
    /// Full width (Pa) of `uniform_range` (the paper: 60 MPa, i.e. ±30 MPa).
    #[serde(default)]
    pub range: Option<f64>,
    /// Coefficient of variation of `uniform_cov` (default: the Weibull value for m).
    #[serde(default)]
    pub cov: Option<f64>,
}

impl StrengthModel {
    /// A Weibull model with the volume size law and no comminution limit.
    pub fn weibull(modulus: f64, q0: f64, reference_diameter: f64) -> Self {
        Self {
            distribution: Distribution::Weibull,
            modulus,
            q0,
            reference_diameter,
            size_law: SizeLaw::default(),
            comminution_limit: None,
            range: None,
            cov: None,
        }
    }

    /// Sets the distribution (builder).
    pub fn with_distribution(mut self, d: Distribution) -> Self {
        self.distribution = d;
        self
    }

    /// Sets the size law (builder).
    pub fn with_size_law(mut self, law: SizeLaw) -> Self {
        self.size_law = law;
        self
    }

    /// Sets the comminution limit (m) (builder).
    pub fn with_comminution_limit(mut self, d: f64) -> Self {
        self.comminution_limit = Some(d);
        self
    }

    /// Sets the `uniform_range` width (Pa) (builder).
    pub fn with_range(mut self, range: f64) -> Self {
        self.range = Some(range);
        self
    }

    /// Sets the `uniform_cov` coefficient of variation (builder).
    pub fn with_cov(mut self, cov: f64) -> Self {
        self.cov = Some(cov);
        self
    }

    /// Checks the parameters, naming the offending field.
    pub fn check(&self) -> Result<(), (&'static str, String)> {
        let positive = |name: &'static str, v: f64| {
            if v.is_finite() && v > 0.0 {
                Ok(())
            } else {
                Err((name, format!("must be a finite positive number, got {v}")))
            }
        };
        positive("modulus", self.modulus)?;
        positive("q0", self.q0)?;
        positive("reference_diameter", self.reference_diameter)?;
        if let Some(d) = self.comminution_limit {
            positive("comminution_limit", d)?;
        }
        if let SizeLaw::Exponent { exponent } = self.size_law {
            if !exponent.is_finite() || exponent < 0.0 {
                return Err((
                    "size_law",
                    format!("the exponent must be finite and ≥ 0, got {exponent}"),
                ));
            }
        }
        match self.distribution {
            Distribution::UniformRange => match self.range {
                Some(r) => positive("range", r)?,
                None => {
                    return Err((
                        "range",
                        "uniform_range needs \"range\", the full width in Pa".into(),
                    ))
                }
            },
            Distribution::UniformCov => {
                if let Some(c) = self.cov {
                    positive("cov", c)?;
                }
            }
            _ => {}
        }
        Ok(())
    }

    /// The 37 % strength q0(d) = q0 (d/d0)^−b at diameter `d` (m), in Pa.
    pub fn q0_at(&self, d: f64) -> f64 {
        self.q0
            * self
                .size_law
                .factor(self.modulus, d, self.reference_diameter)
    }

    /// The mean strength q_m(d) = q0(d) Γ(1 + 1/m) (eqs 7–8), the same for every
    /// distribution, in Pa.
    pub fn mean_at(&self, d: f64) -> f64 {
        self.q0_at(d) * gamma(1.0 + 1.0 / self.modulus)
    }

    /// The Weibull coefficient of variation √(Γ(1 + 2/m)/Γ(1 + 1/m)² − 1).
    pub fn weibull_cov(&self) -> f64 {
        let g1 = gamma(1.0 + 1.0 / self.modulus);
        (gamma(1.0 + 2.0 / self.modulus) / (g1 * g1) - 1.0).sqrt()
    }

    /// Whether a particle of diameter `d` (m) can break.
    pub fn can_break(&self, d: f64) -> bool {
        self.comminution_limit.is_none_or(|lim| d > lim)
    }

    /// Draws the strength of a particle of diameter `d` (m), in Pa; infinite at or below
    /// the comminution limit.
    pub fn sample<R: Rng + ?Sized>(&self, d: f64, rng: &mut R) -> f64 {
        if !self.can_break(d) {
            return f64::INFINITY;
        }
        let mean = self.mean_at(d);
        let uniform = |lo: f64, hi: f64, rng: &mut R| -> f64 {
            if hi > lo {
                Uniform::new(lo, hi)
                    .map_or(mean, |u| u.sample(rng))
                    .max(0.0)
            } else {
                mean
            }
        };
        match self.distribution {
            Distribution::Weibull => {
                Weibull::new(self.q0_at(d), self.modulus).map_or(mean, |w| w.sample(rng))
            }
            Distribution::UniformRange => {
                let half = 0.5 * self.range.unwrap_or(0.0);
                uniform(mean - half, mean + half, rng)
            }
            Distribution::UniformCov => {
                let half = 3f64.sqrt() * self.cov.unwrap_or_else(|| self.weibull_cov()) * mean;
                uniform(mean - half, mean + half, rng)
            }
            Distribution::Single => mean,
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::strength::NamedSizeLaw;
    use rand::SeedableRng;

    fn sample_mean(m: &StrengthModel, d: f64, n: usize) -> f64 {
        let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(42);
        (0..n).map(|_| m.sample(d, &mut rng)).sum::<f64>() / n as f64
    }

    #[test]
    fn sampled_means_follow_gamma_and_size_laws() {
        let n = 40_000;
        let base = StrengthModel::weibull(3.3, 37.5e6, 2e-3);
        for law in [
            NamedSizeLaw::Volume,
            NamedSizeLaw::Surface,
            NamedSizeLaw::Griffith,
        ] {
            let m = base.with_size_law(SizeLaw::Named(law));
            for d in [2e-3, 0.5e-3, 0.02e-3] {
                let expected = m.mean_at(d);
                // Standard error of the mean: cov/√n ≈ 0.33/200; allow 4 of them.
                let got = sample_mean(&m, d, n);
                assert!(
                    (got / expected - 1.0).abs() < 4.0 * m.weibull_cov() / (n as f64).sqrt(),
                    "{law:?} d = {d}: {got} vs {expected}"
                );
            }
        }
        assert!((base.mean_at(2e-3) / 1e6 - 33.6).abs() < 0.05);
    }

    #[test]
    fn alternative_distributions_share_the_mean() {
        let n = 40_000;
        let base = StrengthModel::weibull(3.3, 37.5e6, 2e-3);
        let models = [
            base.with_distribution(Distribution::UniformRange)
                .with_range(60e6),
            base.with_distribution(Distribution::UniformCov),
            base.with_distribution(Distribution::Single),
        ];
        for m in models {
            for d in [2e-3, 0.3e-3] {
                let got = sample_mean(&m, d, n);
                assert!(
                    (got / m.mean_at(d) - 1.0).abs() < 0.01,
                    "{:?} d = {d}: {got}",
                    m.distribution
                );
            }
        }
        let single = models[2];
        let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(1);
        assert_eq!(single.sample(1e-3, &mut rng), single.mean_at(1e-3));
    }

    #[test]
    fn comminution_limit_makes_small_particles_unbreakable() {
        let m = StrengthModel::weibull(3.3, 37.5e6, 2e-3).with_comminution_limit(0.5e-3);
        let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(1);
        assert_eq!(m.sample(0.5e-3, &mut rng), f64::INFINITY);
        assert!(m.sample(0.51e-3, &mut rng).is_finite());
    }

    #[test]
    fn missing_range_is_named() {
        let m =
            StrengthModel::weibull(3.3, 37.5e6, 2e-3).with_distribution(Distribution::UniformRange);
        assert_eq!(m.check().unwrap_err().0, "range");
    }
}
