//! Size effects on strength, q0 ∝ d^−b: the paper's hardening laws, eqs (4)–(6) and (21).

use serde::{Deserialize, Serialize};

/// A named size law.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum NamedSizeLaw {
    /// Bulk flaws, Weibull volume effect: b = 3/m (eq. 4).
    Volume,
    /// Surface flaws: b = 2/m (eq. 5).
    Surface,
    /// Griffith with flaw size ∝ d: b = 1/2 (eq. 6).
    Griffith,
}

/// How the characteristic strength scales with diameter: `"volume"`, `"surface"`,
/// `"griffith"`, or `{ "exponent": b }` for q0 ∝ d^−b.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
#[serde(untagged)]
pub enum SizeLaw {
    /// One of the paper's three laws.
    Named(NamedSizeLaw),
    /// Any exponent b ≥ 0 (eq. 21).
    Exponent {
        /// b in q0 ∝ d^−b.
        exponent: f64,
    },
}

impl Default for SizeLaw {
    fn default() -> Self {
        SizeLaw::Named(NamedSizeLaw::Volume)
    }
}

impl SizeLaw {
    /// The exponent b for Weibull modulus `m`.
    pub fn exponent(&self, m: f64) -> f64 {
        match *self {
            SizeLaw::Named(NamedSizeLaw::Volume) => 3.0 / m,
            SizeLaw::Named(NamedSizeLaw::Surface) => 2.0 / m,
            SizeLaw::Named(NamedSizeLaw::Griffith) => 0.5,
            SizeLaw::Exponent { exponent } => exponent,
        }
    }

    /// The factor (d/d0)^−b by which strength changes from `d0` to `d`.
    pub fn factor(&self, m: f64, d: f64, d0: f64) -> f64 {
        (d / d0).powf(-self.exponent(m))
    }

    /// The slope C = 1/(2b) that the paper infers for the normal compression line
    /// log e = log e0 − C log σ (eqs 22–23, after McDowell 2005), for Weibull modulus
    /// `m`: m/6 under the volume law, m/4 under the surface law, 1 under Griffith's.
    /// Infinite for b = 0, strength without a size effect.
    pub fn compression_slope(&self, m: f64) -> f64 {
        1.0 / (2.0 * self.exponent(m))
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The slopes the paper quotes for its three laws at m = 3.3 (Fig. 25: ≈ 0.55, 0.8
    /// and 1.0) and for the moduli of Fig. 24 (m/6).
    #[test]
    fn compression_slope_is_one_over_twice_the_size_exponent() {
        let slope = |law: NamedSizeLaw, m: f64| SizeLaw::Named(law).compression_slope(m);
        assert!((slope(NamedSizeLaw::Volume, 3.3) - 0.55).abs() < 1e-12);
        assert!((slope(NamedSizeLaw::Surface, 3.3) - 0.825).abs() < 1e-12);
        assert_eq!(slope(NamedSizeLaw::Griffith, 3.3), 1.0);
        for m in [1.0, 2.0, 4.0] {
            assert!((slope(NamedSizeLaw::Volume, m) - m / 6.0).abs() < 1e-12);
        }
        assert_eq!(
            SizeLaw::Exponent { exponent: 0.25 }.compression_slope(1.0),
            2.0
        );
    }
}
