//! Pictures of the sample in its cell, as SVG a browser opens, for a look without a
//! 3-D viewer: the cut through the cell's axis of the paper's Fig. 7(c), which shows
//! where the fines sit (in the voids between survivors, the self-similar packing of the
//! paper's Section 4), and the side view of Fig. 7(a, b), the sample seen from outside
//! with its cylinder taken away. Both colour the grains by generation.

mod canvas;
mod section;
mod side_view;

use crate::math::Vector;
use crate::scene::SceneError;
use std::path::Path;

/// The spheres of one instant and the cell they are in.
pub struct CellPicture<'a> {
    /// Centres (m); the cell's axis is the z axis.
    pub position: &'a [Vector],
    /// Radii (m).
    pub radius: &'a [f64],
    /// Generations (0 for an original grain).
    pub generation: &'a [u32],
    /// The cell's inner radius (m).
    pub cell_radius: f64,
    /// The platen's height above the floor (m); the floor is at z = 0.
    pub height: f64,
    /// The picture's title.
    pub title: String,
}

impl CellPicture<'_> {
    /// Writes the cut through the axis ([`CellPicture::section_svg`]) to `path`.
    pub fn write_section(&self, path: &Path) -> Result<(), SceneError> {
        write(path, &self.section_svg())
    }

    /// Writes the side view ([`CellPicture::side_view_svg`]) to `path`.
    pub fn write_side_view(&self, path: &Path) -> Result<(), SceneError> {
        write(path, &self.side_view_svg())
    }

    /// The largest generation in the picture.
    fn max_generation(&self) -> u32 {
        self.generation.iter().copied().max().unwrap_or(0)
    }
}

fn write(path: &Path, svg: &str) -> Result<(), SceneError> {
    std::fs::write(path, svg).map_err(|source| SceneError::Io {
        path: path.display().to_string(),
        source,
    })
}
