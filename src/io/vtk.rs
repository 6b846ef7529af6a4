//! ParaView output: particles as a legacy-VTK polydata file (points with radius,
//! generation, q and strength), to be shown with ParaView's Glyph filter (sphere glyphs
//! scaled by `radius`).

use crate::math::Vector;
use crate::scene::SceneError;
use std::io::Write;
use std::path::Path;

/// The particles of one frame and the fields written with them.
pub struct ParticleFrame<'a> {
    /// Centres (m).
    pub position: &'a [Vector],
    /// Radii (m).
    pub radius: &'a [f64],
    /// Generation (0 for original particles).
    pub generation: Vec<f64>,
    /// Criterion value, q for the paper's criterion (Pa).
    pub q: Vec<f64>,
    /// Strength (Pa); unbreakable particles are written as −1.
    pub strength: Vec<f64>,
}

impl ParticleFrame<'_> {
    /// Writes the frame as an ASCII legacy-VTK file.
    pub fn write_vtk(&self, path: &Path) -> Result<(), SceneError> {
        let n = self.position.len();
        let mut s = String::with_capacity(100 * n + 500);
        s.push_str("# vtk DataFile Version 3.0\nrapier-crush particles\nASCII\nDATASET POLYDATA\n");
        s.push_str(&format!("POINTS {n} double\n"));
        for x in self.position {
            s.push_str(&format!("{:e} {:e} {:e}\n", x.x, x.y, x.z));
        }
        s.push_str(&format!("VERTICES {n} {}\n", 2 * n));
        for i in 0..n {
            s.push_str(&format!("1 {i}\n"));
        }
        s.push_str(&format!("POINT_DATA {n}\n"));
        let fields: [(&str, &[f64]); 4] = [
            ("radius", self.radius),
            ("generation", &self.generation),
            ("q", &self.q),
            ("strength", &self.strength),
        ];
        for (name, values) in fields {
            s.push_str(&format!("SCALARS {name} double 1\nLOOKUP_TABLE default\n"));
            for v in values {
                let v = if v.is_finite() { *v } else { -1.0 };
                s.push_str(&format!("{v:e}\n"));
            }
        }
        let err = |source| SceneError::Io {
            path: path.display().to_string(),
            source,
        };
        let mut f = std::fs::File::create(path).map_err(err)?;
        f.write_all(s.as_bytes()).map_err(err)
    }
}
