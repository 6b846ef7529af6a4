//! Errors raised while a scene runs.

use thiserror::Error;

/// Why a running scene stopped.
#[derive(Debug, Error)]
pub enum SceneError {
    /// The state became non-finite or left its container: the time step is too large for
    /// the stiffness and speeds present, or the input was unphysical.
    #[error("numerical instability: {0}")]
    Unstable(String),
    /// A checkpoint could not be read back.
    #[error("cannot resume from {path}: {reason}")]
    Checkpoint {
        /// The checkpoint file.
        path: String,
        /// What is wrong with it.
        reason: String,
    },
    /// A finished run cannot be extended as asked.
    #[error("cannot extend the run to a max_stress of {max_stress_pa} Pa: {reason}")]
    Extend {
        /// The maximum stress asked for (Pa).
        max_stress_pa: f64,
        /// Why not.
        reason: String,
    },
    /// Writing results failed.
    #[error("cannot write {path}: {source}")]
    Io {
        /// The file.
        path: String,
        /// The underlying error.
        source: std::io::Error,
    },
}
