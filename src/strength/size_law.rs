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
}
