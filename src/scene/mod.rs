//! Scenes: a solver plus what a scenario kind needs, run to produce results.

mod error;
mod impact;
mod single_particle;

pub use error::SceneError;
pub use impact::{run_impact, ContactEpisode, ImpactSummary, ParticleOutcome, WallOutcome};
pub use single_particle::{run_single_particle, CrushTest, SingleParticleSummary};
