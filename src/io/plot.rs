//! Minimal SVG line plots (no dependencies): compression lines, grading curves and
//! fractal plots that a person can open in any browser.

use crate::scene::SceneError;
use std::fmt::Write as _;
use std::path::Path;

const WIDTH: f64 = 640.0;
const HEIGHT: f64 = 440.0;
const MARGIN: [f64; 4] = [70.0, 30.0, 40.0, 60.0]; // left, right, top, bottom
const COLOURS: [&str; 8] = [
    "#1f77b4", "#d62728", "#2ca02c", "#ff7f0e", "#9467bd", "#8c564b", "#e377c2", "#17becf",
];
/// Dash patterns of the successive rounds of [`COLOURS`], so that a ninth series is not
/// drawn like the first.
const DASHES: [&str; 3] = ["none", "7 3", "2 2"];
/// A generous width of one character of the 12 px sans-serif legend (px): the SVG is
/// widened by the longest label, so that no label runs off the picture.
const CHAR_WIDTH: f64 = 7.0;
/// Legend geometry right of the axes (px): gap, line length, gap to the text.
const LEGEND: [f64; 3] = [12.0, 20.0, 6.0];

/// One line of points.
#[derive(Clone, Debug, PartialEq)]
pub struct Series {
    /// Legend text.
    pub label: String,
    /// (x, y) points.
    pub points: Vec<(f64, f64)>,
}

/// A plot with one or more series.
#[derive(Clone, Debug, PartialEq)]
pub struct Plot {
    /// Title above the axes.
    pub title: String,
    /// x-axis label.
    pub x_label: String,
    /// y-axis label.
    pub y_label: String,
    /// Logarithmic x axis.
    pub x_log: bool,
    /// Logarithmic y axis.
    pub y_log: bool,
    /// The lines.
    pub series: Vec<Series>,
}

struct Axis {
    lo: f64,
    hi: f64,
    log: bool,
}

impl Axis {
    fn new(values: impl Iterator<Item = f64>, log: bool) -> Option<Self> {
        let (mut lo, mut hi) = (f64::INFINITY, f64::NEG_INFINITY);
        for v in values.filter(|v| v.is_finite() && (!log || *v > 0.0)) {
            lo = lo.min(v);
            hi = hi.max(v);
        }
        if !lo.is_finite() {
            return None;
        }
        if log {
            lo = 10f64.powf(lo.log10().floor());
            hi = 10f64.powf(hi.log10().ceil().max(lo.log10() + 1.0));
        } else {
            let pad = if hi > lo {
                0.05 * (hi - lo)
            } else {
                0.5 * lo.abs().max(1.0)
            };
            lo -= pad;
            hi += pad;
        }
        Some(Self { lo, hi, log })
    }

    fn frac(&self, v: f64) -> f64 {
        if self.log {
            (v.log10() - self.lo.log10()) / (self.hi.log10() - self.lo.log10())
        } else {
            (v - self.lo) / (self.hi - self.lo)
        }
    }

    fn ticks(&self) -> Vec<f64> {
        if self.log {
            let (a, b) = (
                self.lo.log10().round() as i32,
                self.hi.log10().round() as i32,
            );
            let mut t: Vec<f64> = Vec::new();
            for k in a..=b {
                for m in [1.0, 2.0, 5.0] {
                    let v = m * 10f64.powi(k);
                    if v >= self.lo * 0.999 && v <= self.hi * 1.001 && (b - a <= 3 || m == 1.0) {
                        t.push(v);
                    }
                }
            }
            t
        } else {
            let raw = (self.hi - self.lo) / 6.0;
            let mag = 10f64.powf(raw.log10().floor());
            let step = [1.0, 2.0, 5.0, 10.0]
                .iter()
                .map(|m| m * mag)
                .find(|s| *s >= raw)
                .unwrap_or(mag * 10.0);
            let mut v = (self.lo / step).ceil() * step;
            let mut t = Vec::new();
            while v <= self.hi + 1e-9 * step {
                t.push(v);
                v += step;
            }
            t
        }
    }
}

fn label(v: f64) -> String {
    let v = if v.abs() < 1e-12 { 0.0 } else { v };
    let a = v.abs();
    if a != 0.0 && !(1e-3..1e4).contains(&a) {
        format!("{v:.0e}")
    } else {
        let s = format!("{v:.4}");
        s.trim_end_matches('0').trim_end_matches('.').to_string()
    }
}

impl Plot {
    /// Renders the plot as SVG text; `None` if no series has a plottable point.
    pub fn to_svg(&self) -> Option<String> {
        let xs = self
            .series
            .iter()
            .flat_map(|s| s.points.iter().map(|p| p.0));
        let ys = self
            .series
            .iter()
            .flat_map(|s| s.points.iter().map(|p| p.1));
        let (xa, ya) = (Axis::new(xs, self.x_log)?, Axis::new(ys, self.y_log)?);
        let (l, r, t, b) = (MARGIN[0], MARGIN[1], MARGIN[2], MARGIN[3]);
        let (w, h) = (WIDTH - l - r, HEIGHT - t - b);
        // The legend sits right of the axes, where it hides no data.
        let longest = self
            .series
            .iter()
            .map(|s| s.label.chars().count())
            .max()
            .unwrap_or(0);
        let legend_width = LEGEND.iter().sum::<f64>() + CHAR_WIDTH * longest as f64;
        let width = WIDTH + legend_width;
        let px = |v: f64| l + xa.frac(v) * w;
        let py = |v: f64| t + (1.0 - ya.frac(v)) * h;
        let mut s = String::new();
        let _ = writeln!(
            s,
            r#"<svg xmlns="http://www.w3.org/2000/svg" width="{width:.0}" height="{HEIGHT}" font-family="sans-serif" font-size="12">"#
        );
        let _ = writeln!(s, r#"<rect width="100%" height="100%" fill="white"/>"#);
        let _ = writeln!(
            s,
            r#"<text x="{}" y="22" text-anchor="middle" font-size="14">{}</text>"#,
            l + w / 2.0,
            self.title
        );
        for v in xa.ticks() {
            let x = px(v);
            let _ = writeln!(
                s,
                r##"<line x1="{x:.1}" y1="{t}" x2="{x:.1}" y2="{:.1}" stroke="#ddd"/><text x="{x:.1}" y="{:.1}" text-anchor="middle">{}</text>"##,
                t + h,
                t + h + 16.0,
                label(v)
            );
        }
        for v in ya.ticks() {
            let y = py(v);
            let _ = writeln!(
                s,
                r##"<line x1="{l}" y1="{y:.1}" x2="{:.1}" y2="{y:.1}" stroke="#ddd"/><text x="{:.1}" y="{:.1}" text-anchor="end">{}</text>"##,
                l + w,
                l - 6.0,
                y + 4.0,
                label(v)
            );
        }
        let _ = writeln!(
            s,
            r#"<rect x="{l}" y="{t}" width="{w}" height="{h}" fill="none" stroke="black"/>"#
        );
        let _ = writeln!(
            s,
            r#"<text x="{}" y="{}" text-anchor="middle">{}</text>"#,
            l + w / 2.0,
            HEIGHT - 14.0,
            self.x_label
        );
        let _ = writeln!(
            s,
            r#"<text transform="translate(18,{}) rotate(-90)" text-anchor="middle">{}</text>"#,
            t + h / 2.0,
            self.y_label
        );
        for (k, series) in self.series.iter().enumerate() {
            let c = COLOURS[k % COLOURS.len()];
            let dash = DASHES[(k / COLOURS.len()) % DASHES.len()];
            let pts: Vec<(f64, f64)> = series
                .points
                .iter()
                .filter(|(x, y)| {
                    x.is_finite()
                        && y.is_finite()
                        && (!self.x_log || *x > 0.0)
                        && (!self.y_log || *y > 0.0)
                })
                .map(|&(x, y)| (px(x), py(y)))
                .collect();
            let path: Vec<String> = pts.iter().map(|(x, y)| format!("{x:.1},{y:.1}")).collect();
            let _ = writeln!(
                s,
                r#"<polyline points="{}" fill="none" stroke="{c}" stroke-width="1.5" stroke-dasharray="{dash}"/>"#,
                path.join(" ")
            );
            for (x, y) in &pts {
                let _ = writeln!(s, r#"<circle cx="{x:.1}" cy="{y:.1}" r="2.5" fill="{c}"/>"#);
            }
            let ly = t + 8.0 + 16.0 * k as f64;
            let x0 = l + w + LEGEND[0];
            let _ = writeln!(
                s,
                r#"<line x1="{x0:.1}" y1="{ly:.1}" x2="{:.1}" y2="{ly:.1}" stroke="{c}" stroke-width="2" stroke-dasharray="{dash}"/><text x="{:.1}" y="{:.1}">{}</text>"#,
                x0 + LEGEND[1],
                x0 + LEGEND[1] + LEGEND[2],
                ly + 4.0,
                series.label
            );
        }
        s.push_str("</svg>\n");
        Some(s)
    }

    /// Writes the SVG to `path` (nothing if there is nothing to plot).
    pub fn write(&self, path: &Path) -> Result<(), SceneError> {
        match self.to_svg() {
            Some(svg) => std::fs::write(path, svg).map_err(|source| SceneError::Io {
                path: path.display().to_string(),
                source,
            }),
            None => Ok(()),
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn renders_log_axes_and_series() {
        let p = Plot {
            title: "e–log σ".into(),
            x_label: "σ (MPa)".into(),
            y_label: "e".into(),
            x_log: true,
            y_log: false,
            series: vec![Series {
                label: "run".into(),
                points: vec![(1.0, 0.8), (10.0, 0.7), (30.0, 0.5)],
            }],
        };
        let svg = p.to_svg().unwrap();
        assert!(svg.contains("<polyline"));
        assert!(svg.contains(">10<"));
        assert_eq!(svg.matches("<circle").count(), 3);
    }

    /// The x at which the legend text `label` starts, and the SVG's width.
    fn legend_text_x_and_width(svg: &str, label: &str) -> (f64, f64) {
        let number = |s: &str, key: &str| -> f64 {
            let rest = &s[s.find(key).unwrap() + key.len()..];
            rest[..rest.find('"').unwrap()].parse().unwrap()
        };
        let entry = svg.find(&format!(">{label}</text>")).unwrap();
        let text = &svg[svg[..entry].rfind("<text").unwrap()..entry];
        (number(text, "x=\""), number(svg, "width=\""))
    }

    #[test]
    fn long_labels_stay_in_the_picture_and_a_ninth_series_is_dashed() {
        let long = "fig11_graded_scaled_fixed_seed2_session50".to_string();
        let series = (0..9)
            .map(|k| Series {
                label: if k == 0 {
                    long.clone()
                } else {
                    format!("run {k}")
                },
                points: vec![(1.0, 0.8 - 0.01 * k as f64), (10.0, 0.7)],
            })
            .collect();
        let p = Plot {
            title: "lines".into(),
            x_label: "σ".into(),
            y_label: "e".into(),
            x_log: true,
            y_log: false,
            series,
        };
        let svg = p.to_svg().unwrap();
        let (x, width) = legend_text_x_and_width(&svg, &long);
        // Right of the axes, and wide enough for the label at a generous 7 px a character.
        assert!(x > WIDTH - MARGIN[1], "legend at x = {x}");
        assert!(
            x + CHAR_WIDTH * long.len() as f64 <= width,
            "{x} + label > {width}"
        );
        // Series 1–8 solid, the ninth, whose colour is the first's again, dashed.
        assert_eq!(svg.matches(r#"stroke-dasharray="none""#).count(), 2 * 8);
        assert_eq!(svg.matches(r#"stroke-dasharray="7 3""#).count(), 2);
    }
}
