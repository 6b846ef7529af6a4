//! Scenes: a solver plus what a scenario kind needs, run to produce results.

mod error;
mod impact;

pub use error::SceneError;
pub use impact::{run_impact, ContactEpisode, ImpactSummary, ParticleOutcome};
