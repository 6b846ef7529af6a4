//! A cut through the sample, as the paper's Fig. 7(c) shows it: the circles in which
//! the spheres meet the vertical plane through the cell's axis, coloured by
//! generation, inside the outline of the cell, as an SVG picture a browser opens. It
//! shows where the fines sit (in the voids between survivors, the self-similar
//! packing of the paper's Section 4) without a 3-D viewer.

use crate::math::Vector;
use crate::scene::SceneError;
use std::fmt::Write as _;
use std::path::Path;

/// Width of the cell in the picture (px).
const CELL_WIDTH: f64 = 560.0;
/// Margins (px): left and right, top (title), bottom (legend and the counts' line).
const MARGIN: [f64; 3] = [40.0, 40.0, 68.0];
/// Colours from generation 0 to the largest, interpolated (viridis' end and quartiles).
const RAMP: [[f64; 3]; 5] = [
    [68.0, 1.0, 84.0],
    [59.0, 82.0, 139.0],
    [33.0, 145.0, 140.0],
    [94.0, 201.0, 98.0],
    [253.0, 231.0, 37.0],
];

/// The spheres of one instant and the cell they are in.
pub struct Section<'a> {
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

/// The colour of generation `g` of at most `max`, as `#rrggbb`.
fn colour(g: u32, max: u32) -> String {
    let t = if max == 0 {
        0.0
    } else {
        f64::from(g) / f64::from(max)
    };
    let x = t * (RAMP.len() - 1) as f64;
    let k = (x.floor() as usize).min(RAMP.len() - 2);
    let f = x - k as f64;
    let c: Vec<u8> = (0..3)
        .map(|i| (RAMP[k][i] + f * (RAMP[k + 1][i] - RAMP[k][i])).round() as u8)
        .collect();
    format!("#{:02x}{:02x}{:02x}", c[0], c[1], c[2])
}

impl Section<'_> {
    /// The circles cut by the plane y = 0: centre (x, z) and radius √(r² − y²), in m,
    /// with the generation.
    pub fn circles(&self) -> Vec<(f64, f64, f64, u32)> {
        self.position
            .iter()
            .zip(self.radius)
            .zip(self.generation)
            .filter(|((x, r), _)| x.y.abs() < **r)
            .map(|((x, r), &g)| (x.x, x.z, (r * r - x.y * x.y).sqrt(), g))
            .collect()
    }

    /// Renders the picture as SVG text.
    pub fn to_svg(&self) -> String {
        let scale = CELL_WIDTH / (2.0 * self.cell_radius); // px per m
        let (left, top, bottom) = (MARGIN[0], MARGIN[1], MARGIN[2]);
        let cell_height = self.height * scale;
        let (width, height) = (CELL_WIDTH + 2.0 * left, cell_height + top + bottom);
        let px = |x: f64| left + (x + self.cell_radius) * scale;
        let py = |z: f64| top + cell_height - z * scale;
        let max = self.generation.iter().copied().max().unwrap_or(0);
        let mut s = String::new();
        let _ = writeln!(
            s,
            r#"<svg xmlns="http://www.w3.org/2000/svg" width="{width:.0}" height="{height:.0}" font-family="sans-serif" font-size="12">"#
        );
        let _ = writeln!(s, r#"<rect width="100%" height="100%" fill="white"/>"#);
        let _ = writeln!(
            s,
            r#"<text x="{:.1}" y="24" text-anchor="middle" font-size="14">{}</text>"#,
            width / 2.0,
            self.title
        );
        let circles = self.circles();
        for &(x, z, rho, g) in &circles {
            let _ = writeln!(
                s,
                r##"<circle cx="{:.2}" cy="{:.2}" r="{:.3}" fill="{}" stroke="#222" stroke-width="0.25"/>"##,
                px(x),
                py(z),
                rho * scale,
                colour(g, max)
            );
        }
        let _ = writeln!(
            s,
            r#"<rect x="{left}" y="{top}" width="{CELL_WIDTH}" height="{cell_height:.2}" fill="none" stroke="black" stroke-width="2"/>"#
        );
        let y = top + cell_height + 28.0;
        let _ = write!(s, r#"<text x="{left}" y="{y:.1}">generation</text>"#);
        let steps = max.min(4);
        for k in 0..=steps {
            let g = (max * k).checked_div(steps).unwrap_or(0);
            let x = left + 90.0 + 70.0 * f64::from(k);
            let _ = write!(
                s,
                r##"<rect x="{x:.1}" y="{:.1}" width="14" height="14" fill="{}" stroke="#222" stroke-width="0.5"/><text x="{:.1}" y="{y:.1}">{g}</text>"##,
                y - 11.0,
                colour(g, max),
                x + 18.0
            );
        }
        let _ = writeln!(
            s,
            r#"<text x="{left}" y="{:.1}">{} circles; cell {:.1} mm wide, {:.2} mm high</text>"#,
            y + 20.0,
            circles.len(),
            2e3 * self.cell_radius,
            1e3 * self.height
        );
        s.push_str("</svg>\n");
        s
    }

    /// Writes the SVG to `path`.
    pub fn write(&self, path: &Path) -> Result<(), SceneError> {
        std::fs::write(path, self.to_svg()).map_err(|source| SceneError::Io {
            path: path.display().to_string(),
            source,
        })
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// A sphere centred on the plane is cut through its equator, one off it in a
    /// smaller circle, one beyond its radius not at all; the cut is drawn at the
    /// picture's scale inside the cell's outline.
    #[test]
    fn the_plane_cuts_each_sphere_in_its_circle() {
        let position = [
            Vector::new(0.0, 0.0, 5e-3),
            Vector::new(5e-3, 6e-4, 2e-3),
            Vector::new(-5e-3, 2e-3, 2e-3),
        ];
        let section = Section {
            position: &position,
            radius: &[1e-3, 1e-3, 1e-3],
            generation: &[0, 3, 0],
            cell_radius: 15e-3,
            height: 10e-3,
            title: "t".into(),
        };
        let circles = section.circles();
        assert_eq!(circles.len(), 2);
        assert_eq!(circles[0], (0.0, 5e-3, 1e-3, 0));
        assert!((circles[1].2 - 8e-4).abs() < 1e-15);
        let svg = section.to_svg();
        // 560 px for 30 mm: the equator's circle has a radius of 18.667 px, centred
        // 280 px from the left wall and 5 mm (93.3 px) above the floor.
        assert!(
            svg.contains(r#"cx="320.00" cy="133.33" r="18.667""#),
            "{svg}"
        );
        assert!(svg.contains(&format!(r#"fill="{}""#, colour(3, 3))));
        assert_eq!(colour(0, 3), "#440154");
        assert_eq!(colour(3, 3), "#fde725");
    }
}
