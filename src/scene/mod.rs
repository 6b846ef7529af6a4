//! Scenes: a solver plus what a scenario kind needs, run to produce results.

mod error;
#[cfg(any(feature = "vtk", feature = "plot"))]
mod frames;
mod impact;
#[cfg(feature = "rapier")]
mod impact_rapier;
mod level;
mod oedometer;
#[cfg(feature = "rapier")]
mod oedometer_rapier;
mod platen;
mod preparation;
mod programme;
mod single_particle;
#[cfg(feature = "rapier")]
mod single_particle_rapier;

pub use error::SceneError;
pub use impact::{run_impact, ContactEpisode, ImpactSummary, ParticleOutcome, WallOutcome};
#[cfg(feature = "rapier")]
pub use impact_rapier::run_impact_rapier;
pub use oedometer::{run_oedometer, OedometerRun, OedometerSummary, Stage, CHECKPOINT_FILE};
#[cfg(feature = "rapier")]
pub use oedometer_rapier::{run_oedometer_rapier, OedometerRapierRun, RAPIER_CHECKPOINT_FILE};
pub use platen::PlatenServo;
pub use preparation::{
    expand_radii, platen_height, prepare_oedometer, sample_diameters, PreparedSample,
};
pub use single_particle::{run_single_particle, CrushTest, SingleParticleSummary};
#[cfg(feature = "rapier")]
pub use single_particle_rapier::run_single_particle_rapier;
