//! The cut through the cell's axis (the paper's Fig. 7(c)): the circles in which the
//! spheres meet the vertical plane y = 0.

use super::canvas::{colour, hex, Canvas};
use super::CellPicture;

impl CellPicture<'_> {
    /// The circles cut by the plane y = 0: centre (x, z) and radius √(r² − y²), in m,
    /// with the generation.
    pub fn section(&self) -> Vec<(f64, f64, f64, u32)> {
        self.position
            .iter()
            .zip(self.radius)
            .zip(self.generation)
            .filter(|((x, r), _)| x.y.abs() < **r)
            .map(|((x, r), &g)| (x.x, x.z, (r * r - x.y * x.y).sqrt(), g))
            .collect()
    }

    /// The cut as SVG text, 560 px across the cell.
    pub fn section_svg(&self) -> String {
        let scale = self.colour_scale();
        let mut canvas = Canvas::new(&self.title, self.cell_radius, self.height, scale);
        let circles = self.section();
        for &(x, z, rho, g) in &circles {
            canvas.circle(x, z, rho, &hex(colour(g, scale.0)));
        }
        canvas.finish(&format!(
            "{} circles; cell {:.1} mm wide, {:.2} mm high",
            circles.len(),
            2e3 * self.cell_radius,
            1e3 * self.height
        ))
    }
}

#[cfg(test)]
mod tests {
    use super::super::canvas::{colour, hex};
    use super::*;
    use crate::math::Vector;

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
        let picture = CellPicture {
            position: &position,
            radius: &[1e-3, 1e-3, 1e-3],
            generation: &[0, 3, 0],
            cell_radius: 15e-3,
            height: 10e-3,
            title: "t".into(),
        };
        let circles = picture.section();
        assert_eq!(circles.len(), 2);
        assert_eq!(circles[0], (0.0, 5e-3, 1e-3, 0));
        assert!((circles[1].2 - 8e-4).abs() < 1e-15);
        let svg = picture.section_svg();
        // 560 px for 30 mm: the equator's circle has a radius of 18.667 px, centred
        // 280 px from the left wall and 5 mm (93.3 px) above the floor.
        assert!(
            svg.contains(r#"cx="320.00" cy="133.33" r="18.667""#),
            "{svg}"
        );
        assert!(svg.contains(&format!(r#"fill="{}""#, hex(colour(3, 3)))));
        assert_eq!(hex(colour(0, 3)), "#440154");
        assert_eq!(hex(colour(3, 3)), "#fde725");
    }
}
