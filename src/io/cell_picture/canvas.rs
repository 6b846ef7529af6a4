//! What the pictures of the cell share: the cell drawn at a fixed width, the colour of
//! each generation, the cell's outline and the legend.

use std::fmt::Write as _;

/// Width of the cell in a picture (px).
const CELL_WIDTH: f64 = 560.0;
/// Margins (px): left and right, top (title), bottom (legend and the counts' line).
const MARGIN: [f64; 3] = [40.0, 40.0, 68.0];
/// Colours from generation 0 to the largest, interpolated (viridis' ends and quartiles).
const RAMP: [[f64; 3]; 5] = [
    [68.0, 1.0, 84.0],
    [59.0, 82.0, 139.0],
    [33.0, 145.0, 140.0],
    [94.0, 201.0, 98.0],
    [253.0, 231.0, 37.0],
];

/// The colour of generation `g` on a scale that ends at `max` (deeper generations take
/// its colour), as RGB.
pub(super) fn colour(g: u32, max: u32) -> [u8; 3] {
    let t = if max == 0 {
        0.0
    } else {
        f64::from(g.min(max)) / f64::from(max)
    };
    let x = t * (RAMP.len() - 1) as f64;
    let k = (x.floor() as usize).min(RAMP.len() - 2);
    let f = x - k as f64;
    std::array::from_fn(|i| (RAMP[k][i] + f * (RAMP[k + 1][i] - RAMP[k][i])).round() as u8)
}

/// `#rrggbb` of an RGB colour.
pub(super) fn hex([r, g, b]: [u8; 3]) -> String {
    format!("#{r:02x}{g:02x}{b:02x}")
}

/// An SVG picture of the cell's vertical extent: x across from −R to R, z up from the
/// floor to the platen.
pub(super) struct Canvas {
    /// px per m.
    pub scale: f64,
    cell_radius: f64,
    cell_height: f64,
    /// The generation the colour scale ends at, and whether deeper ones are drawn in
    /// its colour.
    scale_end: (u32, bool),
    pub svg: String,
}

impl Canvas {
    /// Starts a picture with its title, its colour scale ending at `scale_end`.
    pub fn new(title: &str, cell_radius: f64, height: f64, scale_end: (u32, bool)) -> Self {
        let scale = CELL_WIDTH / (2.0 * cell_radius);
        let cell_height = height * scale;
        let width = CELL_WIDTH + 2.0 * MARGIN[0];
        let mut svg = String::new();
        let _ = writeln!(
            svg,
            r#"<svg xmlns="http://www.w3.org/2000/svg" width="{width:.0}" height="{:.0}" font-family="sans-serif" font-size="12">"#,
            cell_height + MARGIN[1] + MARGIN[2]
        );
        let _ = writeln!(svg, r#"<rect width="100%" height="100%" fill="white"/>"#);
        let _ = writeln!(
            svg,
            r#"<text x="{:.1}" y="24" text-anchor="middle" font-size="14">{title}</text>"#,
            width / 2.0
        );
        Self {
            scale,
            cell_radius,
            cell_height,
            scale_end,
            svg,
        }
    }

    /// The picture's x (px) of the cell's x (m).
    pub fn px(&self, x: f64) -> f64 {
        MARGIN[0] + (x + self.cell_radius) * self.scale
    }

    /// The picture's y (px) of the height z (m) above the floor.
    pub fn py(&self, z: f64) -> f64 {
        MARGIN[1] + self.cell_height - z * self.scale
    }

    /// A circle of radius `radius` (m) about (x, z) (m), filled with `fill`.
    pub fn circle(&mut self, x: f64, z: f64, radius: f64, fill: &str) {
        let _ = writeln!(
            self.svg,
            r##"<circle cx="{:.2}" cy="{:.2}" r="{:.3}" fill="{fill}" stroke="#222" stroke-width="0.25"/>"##,
            self.px(x),
            self.py(z),
            radius * self.scale,
        );
    }

    /// Closes the picture with the cell's outline, the legend of generations and the
    /// line `note` under it.
    pub fn finish(mut self, note: &str) -> String {
        let (left, top) = (MARGIN[0], MARGIN[1]);
        let _ = writeln!(
            self.svg,
            r#"<rect x="{left}" y="{top}" width="{CELL_WIDTH}" height="{:.2}" fill="none" stroke="black" stroke-width="2"/>"#,
            self.cell_height
        );
        let y = top + self.cell_height + 28.0;
        let _ = write!(self.svg, r#"<text x="{left}" y="{y:.1}">generation</text>"#);
        let (max, deeper) = self.scale_end;
        let steps = max.min(4);
        for k in 0..=steps {
            let g = (max * k).checked_div(steps).unwrap_or(0);
            let x = left + 90.0 + 70.0 * f64::from(k);
            let label = if deeper && k == steps {
                format!("≥ {g}")
            } else {
                g.to_string()
            };
            let _ = write!(
                self.svg,
                r##"<rect x="{x:.1}" y="{:.1}" width="14" height="14" fill="{}" stroke="#222" stroke-width="0.5"/><text x="{:.1}" y="{y:.1}">{label}</text>"##,
                y - 11.0,
                hex(colour(g, max)),
                x + 18.0
            );
        }
        let _ = writeln!(
            self.svg,
            r#"<text x="{left}" y="{:.1}">{note}</text>"#,
            y + 20.0
        );
        self.svg.push_str("</svg>\n");
        self.svg
    }
}
