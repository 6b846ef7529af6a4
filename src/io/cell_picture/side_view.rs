//! The side view (the paper's Fig. 7(a, b)): the sample seen from outside along +y,
//! its cylinder taken away, each sphere shaded as lit from the upper left.
//!
//! Only the spheres that show are written: a depth buffer at the picture's pixels keeps,
//! at each pixel, the sphere whose surface is nearest the viewer there, and the spheres
//! that own a pixel are drawn from the farthest to the nearest, so that each hides what
//! lies behind it. At 30 MPa that is a few thousand of some twenty thousand.

use super::canvas::{colour, Canvas};
use super::CellPicture;
use std::fmt::Write as _;

impl CellPicture<'_> {
    /// The indices of the spheres that show in the side view, farthest first (largest
    /// y first), at a resolution of `scale` px per m.
    fn visible(&self, scale: f64) -> Vec<usize> {
        let columns = (2.0 * self.cell_radius * scale).ceil().max(1.0) as usize;
        let rows = (self.height * scale).ceil().max(1.0) as usize;
        let mut depth = vec![f64::INFINITY; columns * rows];
        let mut owner = vec![usize::MAX; columns * rows];
        let cell = |u: f64, n: usize| ((u * scale).floor().max(0.0) as usize).min(n - 1);
        for (k, (c, &r)) in self.position.iter().zip(self.radius).enumerate() {
            let u = c.x + self.cell_radius;
            let mut seen = false;
            let (i0, i1) = (cell(u - r, columns), cell(u + r, columns));
            let (j0, j1) = (cell(c.z - r, rows), cell(c.z + r, rows));
            for j in j0..=j1 {
                let dz = (j as f64 + 0.5) / scale - c.z;
                for i in i0..=i1 {
                    let du = (i as f64 + 0.5) / scale - u;
                    let inside = r * r - du * du - dz * dz;
                    if inside >= 0.0 {
                        seen = true;
                        let d = c.y - inside.sqrt();
                        let p = j * columns + i;
                        if d < depth[p] {
                            (depth[p], owner[p]) = (d, k);
                        }
                    }
                }
            }
            // A sphere smaller than a pixel covers no pixel's centre: it stands for the
            // pixel it is in, at its nearest point.
            if !seen {
                let p = cell(c.z, rows) * columns + cell(u, columns);
                if c.y - r < depth[p] {
                    (depth[p], owner[p]) = (c.y - r, k);
                }
            }
        }
        let mut shown: Vec<usize> = owner.into_iter().filter(|&k| k != usize::MAX).collect();
        shown.sort_unstable();
        shown.dedup();
        shown.sort_by(|&a, &b| self.position[b].y.total_cmp(&self.position[a].y));
        shown
    }

    /// The side view as SVG text, 560 px across the cell.
    pub fn side_view_svg(&self) -> String {
        let scale = self.colour_scale();
        let max = scale.0;
        let mut canvas = Canvas::new(&self.title, self.cell_radius, self.height, scale);
        canvas.svg.push_str("<defs>");
        for g in 0..=max {
            let [r, gr, b] = colour(g, max);
            let lit = |c: u8| c + ((255 - c) as f64 * 0.55) as u8;
            let shade = |c: u8| (c as f64 * 0.45) as u8;
            let _ = write!(
                canvas.svg,
                r##"<radialGradient id="g{g}" cx="0.35" cy="0.35" r="0.7"><stop offset="0" stop-color="#{:02x}{:02x}{:02x}"/><stop offset="0.55" stop-color="#{r:02x}{gr:02x}{b:02x}"/><stop offset="1" stop-color="#{:02x}{:02x}{:02x}"/></radialGradient>"##,
                lit(r),
                lit(gr),
                lit(b),
                shade(r),
                shade(gr),
                shade(b)
            );
        }
        canvas.svg.push_str("</defs>\n");
        let shown = self.visible(canvas.scale);
        for &k in &shown {
            let c = self.position[k];
            let fill = format!("url(#g{})", self.generation[k].min(max));
            canvas.circle(c.x, c.z, self.radius[k], &fill);
        }
        canvas.finish(&format!(
            "{} of {} spheres in sight; cell {:.1} mm wide, {:.2} mm high",
            shown.len(),
            self.position.len(),
            2e3 * self.cell_radius,
            1e3 * self.height
        ))
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::math::Vector;

    /// A sphere behind a larger one is hidden and left out; one beside it shows, and so
    /// does a fine smaller than a pixel in front of everything; the far ones are drawn
    /// first.
    #[test]
    fn only_the_spheres_in_sight_are_drawn_far_to_near() {
        let position = [
            Vector::new(0.0, 5e-3, 3e-3),   // hidden behind the next
            Vector::new(0.0, 0.0, 3e-3),    // in front, larger
            Vector::new(8e-3, 2e-3, 3e-3),  // beside them
            Vector::new(1e-4, -3e-3, 3e-3), // a fine in front of the large one
        ];
        let picture = CellPicture {
            position: &position,
            radius: &[1e-3, 2e-3, 1e-3, 1e-5],
            generation: &[0, 0, 1, 4],
            cell_radius: 15e-3,
            height: 6e-3,
            title: "t".into(),
        };
        let scale = 560.0 / 30e-3;
        assert_eq!(picture.visible(scale), [2, 1, 3]);
        let svg = picture.side_view_svg();
        assert_eq!(svg.matches("<circle").count(), 3);
        assert!(svg.contains("3 of 4 spheres in sight"));
        assert!(svg.contains(r#"fill="url(#g4)""#));
    }
}
