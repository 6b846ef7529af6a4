//! Crushable grains inside any rapier3d-f64 application.
//!
//! An app marks ball colliders as crushable grains ([`CrushableGrains::insert_grain`]),
//! each with a material; [`CrushableGrains::step`] then advances its
//! [`PhysicsWorld`](rapier3d_f64::pipeline::PhysicsWorld) by one step and, on the
//! breakage interval, replaces the grains that fail (paper §"Simple diametral splitting")
//! by fragment bodies and colliders. Two contact treatments are offered:
//!
//! * [`ContactMode::Hertz`] (the `rapier-hertz` variant): the project's Hertz–Mindlin law
//!   acts on every grain contact, as forces applied before each step; rapier's own
//!   response to grain contacts is switched off by a contact-pair filter hook, so the
//!   narrow phase only supplies candidate pairs and the geometry is recomputed from the
//!   current poses (manifolds after `step()` describe the start of that step).
//! * [`ContactMode::Native`] (the `rapier-native` variant): rapier's constraint solver
//!   resolves the contacts; the layer only reads the normal impulses it applied to build
//!   the grain stresses. Its accuracy limits are listed on [`ContactMode::Native`].
//!
//! The crushing layer itself ([`CrushingLayer`](crate::CrushingLayer)) is the one the
//! project's own solver uses: it sees the grains through [`Crushable`](crate::Crushable).

pub(crate) mod convert;
mod grains;
mod hooks;
mod index;

pub use grains::{
    ContactMode, CrushableGrains, GrainBreak, GrainHandles, GrainsConfig, StepReport,
};
pub use hooks::GrainContactFilter;
