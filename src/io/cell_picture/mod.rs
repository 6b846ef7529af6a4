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

    /// The generation the colour scale ends at, and whether deeper ones exist: the one
    /// that 99 % of the grains do not pass, so that a few deep fines do not crowd the
    /// rest into the first colours; deeper grains take its colour.
    fn colour_scale(&self) -> (u32, bool) {
        let Some(&deepest) = self.generation.iter().max() else {
            return (0, false);
        };
        let mut g = self.generation.to_vec();
        let rank = ((g.len() - 1) * 99).div_ceil(100);
        let scale = *g.select_nth_unstable(rank).1;
        (scale, deepest > scale)
    }
}

fn write(path: &Path, svg: &str) -> Result<(), SceneError> {
    std::fs::write(path, svg).map_err(|source| SceneError::Io {
        path: path.display().to_string(),
        source,
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    /// One deep fine among two hundred grains does not stretch the colour scale: it ends
    /// at the generation 99 % of the grains stay within, and says deeper ones exist.
    #[test]
    fn the_colour_scale_ends_where_99_percent_of_the_grains_do() {
        let mut generation = vec![0; 100];
        generation.extend([3; 99]);
        generation.push(18);
        let position = vec![Vector::zeros(); generation.len()];
        let radius = vec![1e-3; generation.len()];
        let picture = CellPicture {
            position: &position,
            radius: &radius,
            generation: &generation,
            cell_radius: 15e-3,
            height: 6e-3,
            title: String::new(),
        };
        assert_eq!(picture.colour_scale(), (3, true));
        assert!(picture.section_svg().contains(">≥ 3</text>"));
        let shallow = &generation[..199];
        let picture = CellPicture {
            generation: shallow,
            position: &position[..199],
            radius: &radius[..199],
            ..picture
        };
        assert_eq!(picture.colour_scale(), (3, false));
    }
}
