//! The particles of one instant as points with radius, velocity, generation, q and
//! strength, to be shown with ParaView's Glyph filter (sphere glyphs scaled by
//! `radius`, colour by `q / strength` for how near each grain is to breaking).

use super::polydata::{CellKind, Field, Polydata};
use crate::io::VtkEncoding;
use crate::math::Vector;
use crate::scene::SceneError;
use std::path::Path;

/// The particles of one frame and the fields written with them.
pub struct ParticleFrame<'a> {
    /// Centres (m).
    pub position: &'a [Vector],
    /// Radii (m).
    pub radius: &'a [f64],
    /// Translational velocities (m/s).
    pub velocity: &'a [Vector],
    /// Generation (0 for original particles).
    pub generation: Vec<f64>,
    /// Criterion value, q for the paper's criterion (Pa).
    pub q: Vec<f64>,
    /// Strength (Pa); unbreakable particles are written as −1.
    pub strength: Vec<f64>,
}

impl ParticleFrame<'_> {
    /// The frame as polydata: one vertex cell per particle, every field per point.
    fn polydata(&self) -> Polydata {
        let n = self.position.len();
        let mut d = Polydata::new(CellKind::Vertices);
        d.points = self.position.to_vec();
        d.cells = (0..n).map(|i| vec![i]).collect();
        d.point_data = vec![
            Field::Scalars("radius", self.radius.to_vec()),
            Field::Vectors("velocity", self.velocity.to_vec()),
            Field::Scalars("generation", self.generation.clone()),
            Field::Scalars("q", self.q.clone()),
            Field::Scalars("strength", self.strength.clone()),
        ];
        d
    }

    /// Writes the frame as a legacy-VTK file in `encoding`.
    pub fn write_vtk(&self, path: &Path, encoding: VtkEncoding) -> Result<(), SceneError> {
        self.polydata()
            .write(path, "rapier-crush particles", encoding)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn every_particle_is_a_vertex_and_an_unbreakable_strength_is_minus_one() {
        let position = [Vector::zeros(), Vector::new(0.0, 0.0, 2e-3)];
        let frame = ParticleFrame {
            position: &position,
            radius: &[1e-3, 5e-4],
            velocity: &[Vector::zeros(), Vector::new(0.0, 0.0, -0.1)],
            generation: vec![0.0, 1.0],
            q: vec![1e6, 2e6],
            strength: vec![f64::INFINITY, 3e7],
        };
        let bytes = frame.polydata().encode("t", VtkEncoding::Ascii).unwrap();
        let text = String::from_utf8(bytes).unwrap();
        assert!(text.contains("VERTICES 2 4\n1 0\n1 1\n"), "{text}");
        assert!(text.contains("SCALARS strength double 1\nLOOKUP_TABLE default\n-1e0\n3e7\n"));
        assert!(text.contains("VECTORS velocity double\n0e0 0e0 0e0\n0e0 0e0 -1e-1\n"));
    }
}
