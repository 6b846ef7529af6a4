//! # rapier-crush
//!
//! Crushable granular material for the discrete element method, after McDowell & de Bono
//! (2013), *On the micro mechanics of one-dimensional normal compression*.
//!
//! * [`contact_law`]: Hertz–Mindlin contacts with damping, shared by every solver;
//! * [`solver`]: the project's own explicit DEM solver ([`DemSolver`]);
//! * [`walls`]: planes, circular platens and cylinders with exact distances;
//! * [`neighbor`]: hierarchical-grid Verlet lists that stay fast at 1000:1 size ratios;
//! * [`stress`]: each particle's average stress tensor and octahedral shear stress;
//! * [`strength`], [`breakage`]: Weibull strengths with size effects, failure criteria,
//!   fragment mechanisms and the crushing layer that works on any solver;
//! * [`analysis`]: compression indices, grading curves, fractal dimensions, contact
//!   statistics;
//! * [`contacts`]: the narrow interface through which stress and breakage see contacts;
//! * [`equilibrium`]: the unbalanced-force ratio that says when a packing is static;
//! * `rapier` (feature `rapier`): crushable grains inside any rapier3d-f64 app, with the
//!   project's Hertz–Mindlin contacts (`rapier-hertz`) or rapier's solver
//!   (`rapier-native`);
//! * [`scenario`], [`scene`], [`io`]: scenario files, the scenes built from them, and
//!   their outputs.
//!
//! All quantities are SI (m, s, kg, N, Pa) in f64.

#![warn(missing_docs)]

pub mod analysis;
pub mod breakage;
pub mod contact_law;
pub mod contacts;
pub mod equilibrium;
pub mod io;
pub mod material;
pub mod math;
pub mod neighbor;
pub mod packing;
mod parallel;
pub mod particles;
#[cfg(feature = "rapier")]
pub mod rapier;
pub mod scenario;
pub mod scene;
pub mod solver;
pub mod strength;
pub mod stress;
pub mod walls;

pub use breakage::{BreakageConfig, Criterion, Crushable, CrushingLayer, Mechanism};
pub use contact_law::{ContactLaw, Damping};
pub use contacts::{ContactRecord, ContactSource, Partner};
pub use material::{Material, WallMaterial};
pub use math::{Matrix, Real, Vector};
pub use particles::{ParticleStore, Sphere};
pub use solver::{DemConfig, DemSolver, TimeStep};
pub use strength::StrengthModel;
pub use stress::{Lever, PrincipalStress};
pub use walls::{Wall, WallShape};
