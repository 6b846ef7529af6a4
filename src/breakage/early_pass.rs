//! When a breakage pass may run before its interval is over: once the packing is static.
//!
//! The paper updates breakage "after a number of computational cycles equivalent to
//! 0.003 s", a period "deemed sufficient to allow the artificially induced energy to
//! dissipate; increasing it has no effect on overall breakage" (its section on the
//! breakage mechanism). The period stands for relaxation. Measured at the paper's step
//! (`silica_sand.json` at the mid-overlap lever, seed 11, 11 MPa; `docs/results.md`,
//! session 30), the unbalanced-force ratio after each of the 22 passes that broke
//! grains rose to 0.008–2.4 and was back at or below 1e-5 after 0.0004–0.0020 s
//! (median 0.0010 s), so most of each 0.003 s is spent cycling a static packing. An
//! early pass runs as soon as the packing is static again, and the fixed interval stays
//! the latest a pass can wait.

use serde::{Deserialize, Serialize};

/// Probes of the unbalanced-force ratio per `min_interval`, once that has passed: often
/// enough that a pass runs within a tenth of `min_interval` of the packing becoming
/// static, seldom enough that the probes (one sweep over the contacts each) cost
/// little next to the steps between them.
const PROBES_PER_MIN_INTERVAL: f64 = 10.0;

/// Run a breakage pass early, once the packing is static.
///
/// After `min_interval` (s) of simulated time since the last pass, the layer measures
/// the unbalanced-force ratio ([`crate::equilibrium::unbalanced_force_ratio`]) every
/// `min_interval / 10` and runs the pass at the first probe that finds it at or below
/// `unbalanced_force_ratio`; [`super::BreakageConfig::interval`] after the last pass,
/// the pass runs whatever the ratio.
///
/// ```
/// use rapier_crush::breakage::{BreakageConfig, EarlyPass};
/// let config = BreakageConfig {
///     early_pass: Some(EarlyPass { unbalanced_force_ratio: 1e-4, min_interval: 3e-4 }),
///     ..BreakageConfig::default()
/// };
/// assert!(config.early_pass.unwrap().min_interval < config.interval);
/// ```
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct EarlyPass {
    /// Unbalanced-force ratio (dimensionless) at or below which the packing counts as
    /// static.
    pub unbalanced_force_ratio: f64,
    /// Shortest simulated time between passes (s), so that a pass never looks at the
    /// packing its last one left before the fragments have started to move.
    pub min_interval: f64,
}

impl EarlyPass {
    /// Simulated time between probes of the ratio (s).
    pub fn probe_interval(&self) -> f64 {
        self.min_interval / PROBES_PER_MIN_INTERVAL
    }
}
