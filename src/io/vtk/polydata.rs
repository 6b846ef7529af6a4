//! The one file format every frame is written in: ASCII legacy-VTK polydata (points,
//! cells of one kind, and named point or cell fields), which ParaView, VisIt and the
//! `vtk` Python package all read.

use crate::math::Vector;
use crate::scene::SceneError;
use std::fmt::Write as _;
use std::path::Path;

/// What the cells of a polydata file are.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub(crate) enum CellKind {
    /// One point each (`VERTICES`).
    Vertices,
    /// Polylines (`LINES`).
    Lines,
    /// Flat polygons (`POLYGONS`).
    Polygons,
}

impl CellKind {
    fn keyword(self) -> &'static str {
        match self {
            Self::Vertices => "VERTICES",
            Self::Lines => "LINES",
            Self::Polygons => "POLYGONS",
        }
    }
}

/// A named field with one value per point or per cell.
#[derive(Clone, Debug, PartialEq)]
pub(crate) enum Field {
    /// A scalar field; non-finite values are written as −1, which legacy VTK cannot
    /// otherwise hold portably.
    Scalars(&'static str, Vec<f64>),
    /// A 3-vector field.
    Vectors(&'static str, Vec<Vector>),
}

impl Field {
    fn len(&self) -> usize {
        match self {
            Self::Scalars(_, v) => v.len(),
            Self::Vectors(_, v) => v.len(),
        }
    }

    fn write(&self, s: &mut String) {
        match self {
            Self::Scalars(name, values) => {
                let _ = writeln!(s, "SCALARS {name} double 1\nLOOKUP_TABLE default");
                for v in values {
                    let v = if v.is_finite() { *v } else { -1.0 };
                    let _ = writeln!(s, "{v:e}");
                }
            }
            Self::Vectors(name, values) => {
                let _ = writeln!(s, "VECTORS {name} double");
                for v in values {
                    let _ = writeln!(s, "{:e} {:e} {:e}", v.x, v.y, v.z);
                }
            }
        }
    }
}

/// A polydata data set: points, cells that index them, and fields.
#[derive(Clone, Debug, PartialEq)]
pub(crate) struct Polydata {
    /// The points (m).
    pub points: Vec<Vector>,
    /// What the cells are.
    pub kind: CellKind,
    /// Each cell's point indices.
    pub cells: Vec<Vec<usize>>,
    /// Fields with one value per point.
    pub point_data: Vec<Field>,
    /// Fields with one value per cell.
    pub cell_data: Vec<Field>,
}

impl Polydata {
    /// An empty data set whose cells are of `kind`.
    pub fn new(kind: CellKind) -> Self {
        Self {
            points: Vec::new(),
            kind,
            cells: Vec::new(),
            point_data: Vec::new(),
            cell_data: Vec::new(),
        }
    }

    /// The file's text, titled `title` (one line).
    pub fn to_vtk(&self, title: &str) -> String {
        let (n, m) = (self.points.len(), self.cells.len());
        debug_assert!(self.point_data.iter().all(|f| f.len() == n));
        debug_assert!(self.cell_data.iter().all(|f| f.len() == m));
        let mut s = String::with_capacity(60 * (n + m) * (1 + self.point_data.len()) + 200);
        let _ = writeln!(
            s,
            "# vtk DataFile Version 3.0\n{title}\nASCII\nDATASET POLYDATA"
        );
        let _ = writeln!(s, "POINTS {n} double");
        for x in &self.points {
            let _ = writeln!(s, "{:e} {:e} {:e}", x.x, x.y, x.z);
        }
        let size: usize = self.cells.iter().map(|c| c.len() + 1).sum();
        let _ = writeln!(s, "{} {m} {size}", self.kind.keyword());
        for cell in &self.cells {
            let _ = write!(s, "{}", cell.len());
            for i in cell {
                let _ = write!(s, " {i}");
            }
            s.push('\n');
        }
        write_fields(&mut s, "POINT_DATA", n, &self.point_data);
        write_fields(&mut s, "CELL_DATA", m, &self.cell_data);
        s
    }

    /// Writes the file to `path`.
    pub fn write(&self, path: &Path, title: &str) -> Result<(), SceneError> {
        std::fs::write(path, self.to_vtk(title)).map_err(|source| SceneError::Io {
            path: path.display().to_string(),
            source,
        })
    }
}

fn write_fields(s: &mut String, keyword: &str, count: usize, fields: &[Field]) {
    if fields.is_empty() {
        return;
    }
    let _ = writeln!(s, "{keyword} {count}");
    for field in fields {
        field.write(s);
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_line_with_point_and_cell_fields_is_written_in_legacy_order() {
        let mut d = Polydata::new(CellKind::Lines);
        d.points = vec![Vector::zeros(), Vector::new(1.0, 0.0, 0.0)];
        d.cells = vec![vec![0, 1]];
        d.point_data = vec![Field::Scalars("radius", vec![0.5, f64::INFINITY])];
        d.cell_data = vec![Field::Vectors("force", vec![Vector::new(0.0, 0.0, -2.0)])];
        let text = d.to_vtk("t");
        let expected = "# vtk DataFile Version 3.0\nt\nASCII\nDATASET POLYDATA\n\
            POINTS 2 double\n0e0 0e0 0e0\n1e0 0e0 0e0\nLINES 1 3\n2 0 1\n\
            POINT_DATA 2\nSCALARS radius double 1\nLOOKUP_TABLE default\n5e-1\n-1e0\n\
            CELL_DATA 1\nVECTORS force double\n0e0 0e0 -2e0\n";
        assert_eq!(text, expected);
    }
}
