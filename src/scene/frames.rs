//! The ParaView frames of a recorded level, the same for every solver variant: the
//! particles (radius, velocity, generation, q, strength), their contact network and
//! the walls, each with its file-series index (see [`crate::io::write_series`]).

use super::error::SceneError;
use crate::breakage::CrushingLayer;
use crate::contacts::ContactSource;
use crate::io::{frame_path, write_series, ContactNetwork, ParticleFrame, WallFrame};
use crate::math::Vector;
use crate::particles::ParticleStore;
use crate::walls::Wall;
use std::path::Path;

/// What a frame is drawn from: the scene's particles, contacts and walls, read only.
pub(crate) struct FrameView<'a> {
    /// The particle store.
    pub particles: &'a ParticleStore,
    /// The contacts, indexing `particles`.
    pub contacts: &'a dyn ContactSource,
    /// The walls, as the contacts index them.
    pub walls: &'a [Wall],
    /// The crushing layer, for each grain's generation, q and strength.
    pub layer: &'a CrushingLayer,
}

/// Writes the frames of the level `stress` (Pa) into `dir`: particles and walls, and
/// the contact network if `with_contacts`, then rewrites their series indexes.
pub(crate) fn write_frames(
    view: &FrameView<'_>,
    dir: &Path,
    stress: f64,
    with_contacts: bool,
) -> Result<(), SceneError> {
    let (p, layer) = (view.particles, view.layer);
    let frame = ParticleFrame {
        position: &p.position,
        radius: &p.radius,
        velocity: &p.velocity,
        generation: p
            .id
            .iter()
            .map(|&id| layer.generation_of(id).unwrap_or(0) as f64)
            .collect(),
        q: layer.criterion_values(p, view.contacts),
        strength: p
            .id
            .iter()
            .map(|&id| layer.strength_of(id).unwrap_or(f64::INFINITY))
            .collect(),
    };
    frame.write_vtk(&frame_path(dir, "particles", stress))?;
    WallFrame::of(view.walls, extent(p)).write_vtk(&frame_path(dir, "walls", stress))?;
    let mut stems = vec!["particles", "walls"];
    if with_contacts {
        let network = ContactNetwork::of(&p.position, view.contacts);
        network.write_vtk(&frame_path(dir, "contacts", stress))?;
        stems.push("contacts");
    }
    stems
        .into_iter()
        .try_for_each(|stem| write_series(dir, stem))
}

/// The box the particles occupy (m, lower and upper corners).
fn extent(p: &ParticleStore) -> [Vector; 2] {
    let (mut lo, mut hi) = (
        Vector::repeat(f64::INFINITY),
        Vector::repeat(f64::NEG_INFINITY),
    );
    for (x, &r) in p.position.iter().zip(&p.radius) {
        lo = lo.inf(&x.add_scalar(-r));
        hi = hi.sup(&x.add_scalar(r));
    }
    [lo, hi]
}
