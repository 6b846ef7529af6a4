//! The narrow interface between a solver and everything that reads its contacts (the
//! stress computation, the crushing layer, contact statistics): a list of contact
//! records. Every solver variant implements [`ContactSource`].

use crate::math::Vector;

/// What a particle touches.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash, serde::Serialize, serde::Deserialize)]
pub enum Partner {
    /// Another particle, by index in the particle store.
    Particle(usize),
    /// A wall, by index in the scene's wall list.
    Wall(usize),
}

/// One active contact, seen from `particle`.
#[derive(Clone, Copy, Debug, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct ContactRecord {
    /// Index of the particle.
    pub particle: usize,
    /// What it touches. For a particle–particle contact the record is given once, with
    /// `particle` < partner; the partner feels the opposite force at the same point.
    pub partner: Partner,
    /// Contact point (m), at the middle of the overlap.
    pub point: Vector,
    /// Unit normal from `particle` towards the partner.
    pub normal: Vector,
    /// Overlap (m), > 0.
    pub overlap: f64,
    /// Force on `particle` at `point` (N).
    pub force: Vector,
}

/// Anything that can list its current contacts.
pub trait ContactSource {
    /// Calls `f` once for every active contact.
    fn for_each_contact(&self, f: &mut dyn FnMut(&ContactRecord));
}

/// A plain list of contact records is a contact source (for example the contacts a
/// rapier world's grains had in their last step).
impl ContactSource for Vec<ContactRecord> {
    fn for_each_contact(&self, f: &mut dyn FnMut(&ContactRecord)) {
        for c in self {
            f(c);
        }
    }
}
