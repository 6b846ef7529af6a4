//! The pictures of a recorded level, the same for every solver variant: the ParaView
//! frames (feature `vtk`: particles with radius, velocity, generation, q and strength,
//! their contact network and the walls, each with its file-series index, see
//! [`crate::io::write_series`]) and, feature `plot`, the cut through the cell's axis and
//! the side view of the paper's Fig. 7 (see [`crate::io::CellPicture`]).

use super::error::SceneError;
use super::oedometer::OedometerSummary;
use crate::breakage::CrushingLayer;
#[cfg(feature = "vtk")]
use crate::contacts::ContactSource;
use crate::particles::ParticleStore;
use crate::scenario::OutputSpec;
#[cfg(feature = "vtk")]
use crate::walls::Wall;
use std::path::Path;

/// What the pictures are drawn from: the scene's particles, contacts and walls, read
/// only.
pub(crate) struct FrameView<'a> {
    /// The particle store.
    pub particles: &'a ParticleStore,
    /// The contacts, indexing `particles`.
    #[cfg(feature = "vtk")]
    pub contacts: &'a dyn ContactSource,
    /// The walls, as the contacts index them.
    #[cfg(feature = "vtk")]
    pub walls: &'a [Wall],
    /// The crushing layer, for each grain's generation, q and strength.
    pub layer: &'a CrushingLayer,
    /// The cell's inner radius and the platen's height above the floor (m).
    #[cfg(feature = "plot")]
    pub cell: [f64; 2],
}

impl FrameView<'_> {
    /// Each particle's generation (0 for an original grain), read once for all the
    /// pictures of a level.
    fn generations(&self) -> Vec<u32> {
        let layer = self.layer;
        self.particles
            .id
            .iter()
            .map(|&id| layer.generation_of(id).unwrap_or(0))
            .collect()
    }
}

/// The target stress (Pa) of the last level recorded in `summary`, whose state a run
/// holds when no level is in progress (`passes_in_progress` is `None`): what
/// `write_frames` of either oedometer draws again. Refused inside a level
/// ([`SceneError::NotAtLevel`]) and before the first ([`SceneError::NoLevelRecorded`]).
pub(crate) fn last_recorded_target(
    summary: &OedometerSummary,
    passes_in_progress: Option<u32>,
) -> Result<f64, SceneError> {
    let levels = summary.stages.len();
    match (passes_in_progress, summary.stages.last()) {
        (None, Some(stage)) => Ok(stage.target_stress),
        (None, None) => Err(SceneError::NoLevelRecorded),
        (Some(passes), _) => Err(SceneError::NotAtLevel { levels, passes }),
    }
}

/// Writes the pictures of the level `stress` (Pa) into `dir`: the ParaView frames of
/// the particles and walls, and of the contact network if `output.vtk_contacts`, in
/// `output.vtk_encoding`, with their series indexes rewritten; and the section through
/// the axis and the side view.
#[cfg_attr(not(feature = "vtk"), allow(unused_variables))]
pub(crate) fn write_frames(
    view: &FrameView<'_>,
    dir: &Path,
    stress: f64,
    output: &OutputSpec,
) -> Result<(), SceneError> {
    #[cfg(any(feature = "vtk", feature = "plot"))]
    let generation = view.generations();
    #[cfg(feature = "vtk")]
    paraview::write(view, &generation, dir, stress, output)?;
    #[cfg(feature = "plot")]
    write_pictures(view, &generation, dir, stress)?;
    Ok(())
}

#[cfg(feature = "plot")]
fn write_pictures(
    view: &FrameView<'_>,
    generation: &[u32],
    dir: &Path,
    stress: f64,
) -> Result<(), SceneError> {
    use crate::io::level_path;
    let p = view.particles;
    let mpa = stress / 1e6;
    let mut picture = crate::io::CellPicture {
        position: &p.position,
        radius: &p.radius,
        generation,
        cell_radius: view.cell[0],
        height: view.cell[1],
        title: format!(
            "Section through the axis at {mpa:.2} MPa, {} particles",
            p.len()
        ),
    };
    picture.write_section(&level_path(dir, "section", stress, "svg"))?;
    picture.title = format!(
        "The sample at {mpa:.2} MPa, seen from the side, {} particles",
        p.len()
    );
    picture.write_side_view(&level_path(dir, "view", stress, "svg"))
}

#[cfg(feature = "vtk")]
mod paraview {
    use super::{FrameView, OutputSpec, SceneError};
    use crate::io::{frame_path, write_series, ContactNetwork, ParticleFrame, WallFrame};
    use crate::math::Vector;
    use crate::particles::ParticleStore;
    use std::path::Path;

    pub(super) fn write(
        view: &FrameView<'_>,
        generation: &[u32],
        dir: &Path,
        stress: f64,
        output: &OutputSpec,
    ) -> Result<(), SceneError> {
        let (p, layer, encoding) = (view.particles, view.layer, output.vtk_encoding);
        let frame = ParticleFrame {
            position: &p.position,
            radius: &p.radius,
            velocity: &p.velocity,
            generation: generation.iter().copied().map(f64::from).collect(),
            q: layer.criterion_values(p, view.contacts),
            strength: p
                .id
                .iter()
                .map(|&id| layer.strength_of(id).unwrap_or(f64::INFINITY))
                .collect(),
        };
        frame.write_vtk(&frame_path(dir, "particles", stress), encoding)?;
        let walls = WallFrame::of(view.walls, extent(p));
        walls.write_vtk(&frame_path(dir, "walls", stress), encoding)?;
        let mut stems = vec!["particles", "walls"];
        if output.vtk_contacts {
            let network = ContactNetwork::of(&p.position, view.contacts);
            network.write_vtk(&frame_path(dir, "contacts", stress), encoding)?;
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
}
