//! Particle strengths: Weibull and alternative distributions, size laws q0 ∝ d^−b, the
//! comminution limit, and the Weibull fit used for calibration.

mod distribution;
mod fit;
mod gamma;
mod model;
mod size_law;

pub use distribution::Distribution;
pub use fit::{fit_weibull, WeibullFit};
pub use gamma::gamma;
pub use model::StrengthModel;
pub use size_law::{NamedSizeLaw, SizeLaw};
