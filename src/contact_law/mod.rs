//! The contact law: Hertz normal force, Mindlin tangential stiffness with a Coulomb cap,
//! and damping. Pure code, reused unchanged by the `dem` solver and by the rapier
//! contact-force hook.

mod damping;
pub mod hertz;
mod law;
pub mod mindlin;

pub(crate) use damping::local_damping;
pub use damping::{calibrated_beta, tsuji_beta, Damping};
pub use law::{ContactForce, ContactLaw, ContactPair};
