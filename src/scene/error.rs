//! Errors raised while a scene runs.

use thiserror::Error;

/// Why a running scene stopped.
#[derive(Debug, Error)]
pub enum SceneError {
    /// The state became non-finite or left its container: the time step is too large for
    /// the stiffness and speeds present, or the input was unphysical.
    #[error("numerical instability: {0}")]
    Unstable(String),
    /// The sample could not be prepared as its scenario asks.
    #[error("sample preparation cannot meet {field}: {reason}")]
    Preparation {
        /// The scenario field that asked for it.
        field: &'static str,
        /// What the packing did instead.
        reason: String,
        /// The voids ratio the packing reached instead, the one `reason` quotes.
        voids_ratio: f64,
    },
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
    /// The run was asked to stop (see
    /// [`OedometerRun::stop_on`](super::OedometerRun::stop_on)) and has written its
    /// checkpoint, with the level it was loading in progress.
    #[error(
        "interrupted after {levels} recorded levels and {passes} breakage passes of the next; its checkpoint {checkpoint} holds everything computed, and resuming from it continues bit for bit"
    )]
    Interrupted {
        /// The checkpoint written.
        checkpoint: String,
        /// Levels recorded before the stop.
        levels: usize,
        /// Breakage passes of the level in progress before the stop.
        passes: u32,
    },
    /// The run holds the state of a level in progress, not of a recorded one, so it
    /// has no level to draw ([`OedometerRun::write_frames`](super::OedometerRun::write_frames)).
    #[error(
        "the checkpoint holds a level in progress ({passes} breakage passes into the level after the {levels} recorded), not a recorded level; resume the run first"
    )]
    NotAtLevel {
        /// Levels recorded.
        levels: usize,
        /// Breakage passes of the level in progress (0 if none has been recorded yet).
        passes: u32,
    },
    /// The checkpoint holds a prepared sample that no level has loaded yet, so there is
    /// no recorded level to draw.
    #[error("the checkpoint holds the prepared sample and no recorded level yet; run it first")]
    NoLevelRecorded,
    /// Writing results failed.
    #[error("cannot write {path}: {source}")]
    Io {
        /// The file.
        path: String,
        /// The underlying error.
        source: std::io::Error,
    },
}
