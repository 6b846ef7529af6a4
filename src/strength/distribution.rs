//! Distributions of particle strength at a given size: Weibull, and the paper's three
//! alternatives with the same mean at every size ("Alternative strength distributions").

use serde::{Deserialize, Serialize};

/// The statistical distribution of strengths among particles of one size.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize, Default)]
#[serde(rename_all = "snake_case")]
pub enum Distribution {
    /// Weibull with modulus m and 37 % strength q0(d): P_s = exp(−(q/q0)^m).
    #[default]
    Weibull,
    /// Uniform over q_m(d) ± range/2, a fixed width at every size (paper: ±30 MPa),
    /// floored at 0.
    UniformRange,
    /// Uniform with a constant coefficient of variation: q_m(d) (1 ± √3 cov), floored
    /// at 0.
    UniformCov,
    /// Every particle of size d has strength q_m(d).
    Single,
}
