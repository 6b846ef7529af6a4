//! Particle breakage (McDowell & de Bono 2013): the failure criterion, the fragment
//! mechanisms, and the crushing layer that applies them to any solver.

mod criterion;
mod early_pass;
mod layer;
mod mechanism;

pub use criterion::Criterion;
pub use early_pass::EarlyPass;
pub use layer::{Breakage, BreakageConfig, BreakageEvent, Crushable, CrushingLayer, Fragment};
pub use mechanism::Mechanism;
