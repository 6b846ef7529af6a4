//! The one file format every frame is written in: legacy-VTK polydata (points, cells of
//! one kind, and named point or cell fields), which ParaView, VisIt and the `vtk`
//! Python package all read, in either of the format's two encodings
//! ([`VtkEncoding`]).

use crate::io::VtkEncoding;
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

    fn write(&self, out: &mut Encoder) {
        match self {
            Self::Scalars(name, values) => {
                out.line(format_args!(
                    "SCALARS {name} double 1\nLOOKUP_TABLE default"
                ));
                let finite = values.iter().map(|&v| if v.is_finite() { v } else { -1.0 });
                out.doubles(finite, 1);
            }
            Self::Vectors(name, values) => {
                out.line(format_args!("VECTORS {name} double"));
                out.vectors(values);
            }
        }
    }
}

/// The body of a file being written: keyword lines are text in both encodings; the
/// numbers are decimal text (`Ascii`) or big-endian binary (`Binary`: 8-byte doubles,
/// 4-byte integers, each block closed by a newline), as the legacy format prescribes.
struct Encoder {
    bytes: Vec<u8>,
    encoding: VtkEncoding,
}

impl Encoder {
    fn line(&mut self, text: std::fmt::Arguments<'_>) {
        let mut s = String::new();
        let _ = writeln!(s, "{text}");
        self.bytes.extend_from_slice(s.as_bytes());
    }

    /// Doubles, `per_line` to a line in ASCII.
    fn doubles(&mut self, values: impl Iterator<Item = f64>, per_line: usize) {
        match self.encoding {
            VtkEncoding::Binary => {
                for v in values {
                    self.bytes.extend_from_slice(&v.to_be_bytes());
                }
                self.bytes.push(b'\n');
            }
            VtkEncoding::Ascii => {
                let mut s = String::new();
                for (k, v) in values.enumerate() {
                    let sep = if (k + 1) % per_line == 0 { '\n' } else { ' ' };
                    let _ = write!(s, "{v:e}{sep}");
                }
                self.bytes.extend_from_slice(s.as_bytes());
            }
        }
    }

    fn vectors(&mut self, values: &[Vector]) {
        self.doubles(values.iter().flat_map(|v| [v.x, v.y, v.z]), 3);
    }

    /// Cells as the format's connectivity list: each cell's size, then its indices,
    /// all of which the format reads as 32-bit integers.
    fn cells(&mut self, cells: &[Vec<usize>]) -> std::io::Result<()> {
        let flat = || {
            cells
                .iter()
                .flat_map(|c| std::iter::once(c.len()).chain(c.iter().copied()))
        };
        if let Some(k) = flat().find(|&k| i32::try_from(k).is_err()) {
            return Err(std::io::Error::new(
                std::io::ErrorKind::InvalidInput,
                format!("index {k} does not fit legacy VTK's 32-bit integers"),
            ));
        }
        match self.encoding {
            VtkEncoding::Binary => {
                // Every value fits, checked above.
                flat().for_each(|k| self.bytes.extend((k as i32).to_be_bytes()));
                self.bytes.push(b'\n');
            }
            VtkEncoding::Ascii => {
                let mut s = String::new();
                for cell in cells {
                    let _ = write!(s, "{}", cell.len());
                    for i in cell {
                        let _ = write!(s, " {i}");
                    }
                    s.push('\n');
                }
                self.bytes.extend_from_slice(s.as_bytes());
            }
        }
        Ok(())
    }

    fn fields(&mut self, keyword: &str, count: usize, fields: &[Field]) {
        if fields.is_empty() {
            return;
        }
        self.line(format_args!("{keyword} {count}"));
        for field in fields {
            field.write(self);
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

    /// The file's bytes in `encoding`, titled `title` (one line). Fails only if an
    /// index does not fit the format's 32-bit integers.
    pub fn encode(&self, title: &str, encoding: VtkEncoding) -> std::io::Result<Vec<u8>> {
        let (n, m) = (self.points.len(), self.cells.len());
        debug_assert!(self.point_data.iter().all(|f| f.len() == n));
        debug_assert!(self.cell_data.iter().all(|f| f.len() == m));
        let per_value = match encoding {
            VtkEncoding::Binary => 24,
            VtkEncoding::Ascii => 60,
        };
        let fields = 1 + self.point_data.len() + self.cell_data.len();
        let mut out = Encoder {
            bytes: Vec::with_capacity(per_value * (n + m) * fields + 200),
            encoding,
        };
        let keyword = match encoding {
            VtkEncoding::Binary => "BINARY",
            VtkEncoding::Ascii => "ASCII",
        };
        out.line(format_args!(
            "# vtk DataFile Version 3.0\n{title}\n{keyword}\nDATASET POLYDATA"
        ));
        out.line(format_args!("POINTS {n} double"));
        out.vectors(&self.points);
        let size: usize = self.cells.iter().map(|c| c.len() + 1).sum();
        out.line(format_args!("{} {m} {size}", self.kind.keyword()));
        out.cells(&self.cells)?;
        out.fields("POINT_DATA", n, &self.point_data);
        out.fields("CELL_DATA", m, &self.cell_data);
        Ok(out.bytes)
    }

    /// Writes the file to `path` in `encoding`.
    pub fn write(&self, path: &Path, title: &str, encoding: VtkEncoding) -> Result<(), SceneError> {
        self.encode(title, encoding)
            .and_then(|bytes| std::fs::write(path, bytes))
            .map_err(|source| SceneError::Io {
                path: path.display().to_string(),
                source,
            })
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn line_with_fields() -> Polydata {
        let mut d = Polydata::new(CellKind::Lines);
        d.points = vec![Vector::zeros(), Vector::new(1.0, 0.0, 0.0)];
        d.cells = vec![vec![0, 1]];
        d.point_data = vec![Field::Scalars("radius", vec![0.5, f64::INFINITY])];
        d.cell_data = vec![Field::Vectors("force", vec![Vector::new(0.0, 0.0, -2.0)])];
        d
    }

    #[test]
    fn a_line_with_point_and_cell_fields_is_written_in_legacy_order() {
        let text = line_with_fields().encode("t", VtkEncoding::Ascii).unwrap();
        let expected = "# vtk DataFile Version 3.0\nt\nASCII\nDATASET POLYDATA\n\
            POINTS 2 double\n0e0 0e0 0e0\n1e0 0e0 0e0\nLINES 1 3\n2 0 1\n\
            POINT_DATA 2\nSCALARS radius double 1\nLOOKUP_TABLE default\n5e-1\n-1e0\n\
            CELL_DATA 1\nVECTORS force double\n0e0 0e0 -2e0\n";
        assert_eq!(String::from_utf8(text).unwrap(), expected);
    }

    #[test]
    fn binary_numbers_are_big_endian_and_each_block_ends_its_line() {
        let bytes = line_with_fields().encode("t", VtkEncoding::Binary).unwrap();
        let mut expected = b"# vtk DataFile Version 3.0\nt\nBINARY\nDATASET POLYDATA\n\
            POINTS 2 double\n"
            .to_vec();
        let doubles = |e: &mut Vec<u8>, v: &[f64]| {
            v.iter().for_each(|x| e.extend(x.to_be_bytes()));
            e.push(b'\n');
        };
        doubles(&mut expected, &[0.0, 0.0, 0.0, 1.0, 0.0, 0.0]);
        expected.extend(b"LINES 1 3\n");
        [2_i32, 0, 1]
            .iter()
            .for_each(|k| expected.extend(k.to_be_bytes()));
        expected.extend(b"\nPOINT_DATA 2\nSCALARS radius double 1\nLOOKUP_TABLE default\n");
        doubles(&mut expected, &[0.5, -1.0]);
        expected.extend(b"CELL_DATA 1\nVECTORS force double\n");
        doubles(&mut expected, &[0.0, 0.0, -2.0]);
        assert_eq!(bytes, expected);
    }

    #[test]
    fn an_index_past_32_bits_is_an_error_not_a_wrapped_number() {
        let mut d = Polydata::new(CellKind::Vertices);
        d.points = vec![Vector::zeros()];
        d.cells = vec![vec![1 << 31]];
        for encoding in [VtkEncoding::Binary, VtkEncoding::Ascii] {
            let err = d.encode("t", encoding).unwrap_err();
            assert_eq!(err.kind(), std::io::ErrorKind::InvalidInput);
            assert!(err.to_string().contains("2147483648"), "{err}");
        }
    }
}
