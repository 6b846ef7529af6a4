//! The compression line: voids ratio, yield stress, the compression index on e–log₁₀σ and
//! the slope on log₁₀e–log₁₀σ over the post-yield linear range (paper eqs 22–25).

use serde::{Deserialize, Serialize};

/// Voids ratio e = V_total / V_solid − 1 = A H / V_s − 1 for a cell of cross-section
/// `area` (m²), sample height `height` (m) and solid volume `solid` (m³).
pub fn voids_ratio(area: f64, height: f64, solid: f64) -> f64 {
    area * height / solid - 1.0
}

/// A straight-line fit y = a + b x.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub struct LineFit {
    /// Intercept a.
    pub intercept: f64,
    /// Slope b.
    pub slope: f64,
    /// Coefficient of determination R².
    pub r_squared: f64,
    /// Points used.
    pub points: usize,
}

/// Least-squares line through (x, y); `None` with fewer than two distinct x.
pub fn fit_line(x: &[f64], y: &[f64]) -> Option<LineFit> {
    let n = x.len().min(y.len());
    if n < 2 {
        return None;
    }
    let (mx, my) = (
        x[..n].iter().sum::<f64>() / n as f64,
        y[..n].iter().sum::<f64>() / n as f64,
    );
    let sxx: f64 = x[..n].iter().map(|v| (v - mx).powi(2)).sum();
    if sxx <= 0.0 {
        return None;
    }
    let sxy: f64 = x[..n]
        .iter()
        .zip(&y[..n])
        .map(|(a, b)| (a - mx) * (b - my))
        .sum();
    let syy: f64 = y[..n].iter().map(|v| (v - my).powi(2)).sum();
    let slope = sxy / sxx;
    let r_squared = if syy > 0.0 {
        sxy * sxy / (sxx * syy)
    } else {
        1.0
    };
    Some(LineFit {
        intercept: my - slope * mx,
        slope,
        r_squared,
        points: n,
    })
}

/// What the compression line says, over the post-yield linear range.
/// The default is the analysis of a curve with no level yet: nothing known.
#[derive(Clone, Debug, Default, PartialEq, Serialize, Deserialize)]
pub struct CompressionAnalysis {
    /// Yield stress (Pa): where e leaves its elastic line by more than [`YIELD_DEPARTURE`].
    pub yield_stress: Option<f64>,
    /// Stresses (Pa) bounding the range used for the slopes.
    pub fit_range: Option<[f64; 2]>,
    /// Compression index C_c = −de/dlog₁₀σ over that range.
    pub compression_index: Option<f64>,
    /// R² of the e–log₁₀σ fit.
    pub compression_index_r2: Option<f64>,
    /// Slope C = −dlog₁₀e/dlog₁₀σ over that range (eq. 22).
    pub log_log_slope: Option<f64>,
    /// R² of the log e–log σ fit.
    pub log_log_slope_r2: Option<f64>,
}

/// How far (in e) the curve must fall below its extrapolated elastic line to have yielded.
pub const YIELD_DEPARTURE: f64 = 0.01;

/// How large a part of the initial grains may have broken by a level for it to count
/// as elastic in the fit of the elastic curve: 1 %. Silica sand (m = 3.3) breaks at most
/// a few grains of 620 over its first three levels; a Weibull modulus of 1 breaks 2–6 %
/// at the first level, and a fit through such levels follows the plastic compression
/// and never lets the curve fall below it.
pub const ELASTIC_BREAKAGE: f64 = 0.01;

/// Analyses a loading curve: the state before the first level, `initial` = [seating
/// stress (Pa), voids ratio there], then the recorded levels as increasing stresses
/// (Pa), voids ratios and the part of the initial grains broken by each (0–1; more
/// than 1 once fragments break again).
///
/// The elastic curve is the Hertzian e = a − c σ^{2/3} (the strain of a packing of
/// Hertzian spheres with a fixed fabric grows as σ^{2/3}), fitted over the first three
/// levels, or the first two when [`ELASTIC_BREAKAGE`] of the grains have broken by the
/// third. When that leaves fewer than two elastic levels (a Weibull modulus of 1), the
/// curve runs through the initial state and the first level instead. The yield stress
/// is the first later level that falls more than [`YIELD_DEPARTURE`] below it (robust
/// to the steps that bursts of breakage put in a small sample, where the point of
/// maximum curvature is not). A straight elastic line in e–log σ would bend away from
/// the data over a decade of stress and call a strong sample yielded long before it
/// breaks. The post-yield range runs from the level after yield to the last (at least
/// three levels; otherwise no slopes).
pub fn analyse_compression(
    initial: [f64; 2],
    stress: &[f64],
    e: &[f64],
    broken: &[f64],
) -> CompressionAnalysis {
    let n = stress.len().min(e.len()).min(broken.len());
    let hertz: Vec<f64> = stress[..n].iter().map(|s| s.powf(2.0 / 3.0)).collect();
    let yield_index =
        elastic_curve(initial, &hertz, &e[..n], &broken[..n]).and_then(|(f, first)| {
            (first..n).find(|&k| e[k] < f.intercept + f.slope * hertz[k] - YIELD_DEPARTURE)
        });
    let mut out = CompressionAnalysis {
        yield_stress: yield_index.map(|k| stress[k]),
        fit_range: None,
        compression_index: None,
        compression_index_r2: None,
        log_log_slope: None,
        log_log_slope_r2: None,
    };
    let Some(k0) = yield_index else { return out };
    if let Some((a, b)) = compression_slopes(&stress[k0 + 1..n], &e[k0 + 1..n]) {
        out.fit_range = Some([stress[k0 + 1], stress[n - 1]]);
        out.compression_index = Some(-a.slope);
        out.compression_index_r2 = Some(a.r_squared);
        out.log_log_slope = Some(-b.slope);
        out.log_log_slope_r2 = Some(b.r_squared);
    }
    out
}

/// The elastic curve of [`analyse_compression`] as a line in σ^{2/3} (`hertz`), and the
/// first level after the points it was fitted through; `None` without a level after
/// them.
fn elastic_curve(
    initial: [f64; 2],
    hertz: &[f64],
    e: &[f64],
    broken: &[f64],
) -> Option<(LineFit, usize)> {
    let n = hertz.len();
    let levels = (0..3)
        .find(|&k| broken.get(k).is_some_and(|&b| b >= ELASTIC_BREAKAGE))
        .unwrap_or(3);
    if levels >= 2 && n > levels {
        fit_line(&hertz[..levels], &e[..levels]).map(|f| (f, levels))
    } else if levels < 2 && n > 1 {
        let x = [initial[0].powf(2.0 / 3.0), hertz[0]];
        fit_line(&x, &[initial[1], e[0]]).map(|f| (f, 1))
    } else {
        None
    }
}

/// The fits of e and of log₁₀e on log₁₀σ through every given level (stresses in Pa):
/// C_c is minus the first slope, the log–log slope minus the second. `None` with fewer
/// than three levels or a voids ratio that is not positive.
pub fn compression_slopes(stress: &[f64], e: &[f64]) -> Option<(LineFit, LineFit)> {
    let n = stress.len().min(e.len());
    if n < 3 || e[..n].iter().any(|&v| v <= 0.0) {
        return None;
    }
    let x: Vec<f64> = stress[..n].iter().map(|s| s.log10()).collect();
    let log_e: Vec<f64> = e[..n].iter().map(|v| v.log10()).collect();
    fit_line(&x, &e[..n]).zip(fit_line(&x, &log_e))
}

/// A loading curve: (target stress in Pa, voids ratio) per recorded level, in order.
pub type Curve = [(f64, f64)];

/// The compression index and log–log slope of one curve over a given stress range.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub struct RangeSlopes {
    /// C_c = −de/dlog₁₀σ, least squares through the levels in the range.
    pub compression_index: f64,
    /// −dlog₁₀e/dlog₁₀σ through the same levels (eq. 22).
    pub log_log_slope: f64,
    /// Levels fitted.
    pub levels: usize,
}

/// C_c and the log–log slope of `curve` through its levels inside `range` (Pa, both
/// ends included to a relative 1e-9), the same least-squares lines as
/// [`analyse_compression`]'s over a range chosen by the caller, so that runs that
/// yielded at different stresses are compared over the same levels. `None` unless the
/// curve reaches the upper end and has at least three levels inside.
pub fn slopes_over(curve: &Curve, range: [f64; 2]) -> Option<RangeSlopes> {
    let reaches = curve
        .iter()
        .any(|p| same_level(p.0, range[1]) || p.0 > range[1]);
    if !reaches {
        return None;
    }
    let inside = |s: f64| {
        (s > range[0] || same_level(s, range[0])) && (s < range[1] || same_level(s, range[1]))
    };
    let (stress, e): (Vec<f64>, Vec<f64>) = curve.iter().filter(|p| inside(p.0)).copied().unzip();
    compression_slopes(&stress, &e).map(|(cc, slope)| RangeSlopes {
        compression_index: -cc.slope,
        log_log_slope: -slope.slope,
        levels: cc.points,
    })
}

/// Whether two target stresses are the same level (relative 1e-9): levels are sums of
/// increments, so equal levels of two runs may differ in the last bits.
pub(crate) fn same_level(a: f64, b: f64) -> bool {
    (a - b).abs() <= 1e-9 * a.abs().max(b.abs())
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The Hertzian elastic curve e = 0.84 − 0.006 (σ/MPa)^{2/3}.
    fn elastic(s: f64) -> f64 {
        0.84 - 0.006 * (s / 1e6).powf(2.0 / 3.0)
    }

    /// The state before the first level of the synthetic curves: 10 kPa on the curve.
    fn seated() -> [f64; 2] {
        [1e4, elastic(1e4)]
    }

    #[test]
    fn recovers_a_bilinear_compression_line() {
        // Elastic to 5 MPa, then e = e_y − 0.5 log10(σ/σ_y).
        let stress: Vec<f64> = (1..=40).map(|k| k as f64 * 1e6).collect();
        let e: Vec<f64> = stress
            .iter()
            .map(|&s| {
                if s <= 5e6 {
                    elastic(s)
                } else {
                    elastic(5e6) - 0.5 * (s / 5e6).log10()
                }
            })
            .collect();
        let a = analyse_compression(seated(), &stress, &e, &vec![0.0; stress.len()]);
        // 6 MPa is 0.5·log10(6/5) = 0.04 below the elastic line: the first level past yield.
        assert_eq!(a.yield_stress, Some(6e6));
        assert!((a.compression_index.unwrap() - 0.5).abs() < 1e-9);
        assert!(a.log_log_slope.unwrap() > 0.0);
        assert_eq!(a.fit_range.unwrap(), [7e6, 40e6]);
    }

    #[test]
    fn a_strong_sample_yields_where_it_breaks_not_where_hertz_bends() {
        // Elastic to 21 MPa (e falls by 0.035 over the decade), then a drop of 0.03 at
        // 22 MPa: a straight line through 1–3 MPa in e–log σ would pass 0.01 above the
        // curve near 12 MPa and call that yield.
        let stress: Vec<f64> = (1..=30).map(|k| k as f64 * 1e6).collect();
        let e: Vec<f64> = stress
            .iter()
            .map(|&s| {
                elastic(s)
                    - if s >= 22e6 {
                        0.03 + 0.3 * (s / 22e6).log10()
                    } else {
                        0.0
                    }
            })
            .collect();
        let unbroken = vec![0.0; stress.len()];
        assert_eq!(
            analyse_compression(seated(), &stress, &e, &unbroken).yield_stress,
            Some(22e6)
        );
    }

    #[test]
    fn a_sample_that_breaks_from_the_first_level_still_yields() {
        // The first twelve levels of `fig13_m1_scaled.json`, seed 2 (m = 1), seated at
        // e0 = 0.8467: 37 of its 620 grains broke at 1 MPa and 131 by 3 MPa. A fit
        // through the three levels follows their plastic compression and never lets
        // the curve leave it; the curve through the seated state and 1 MPa is left at
        // 2 MPa, where 0.0235 more voids than at 1 MPa have gone.
        let stress: Vec<f64> = (1..=12).map(|k| k as f64 * 1e6).collect();
        let e = [
            0.8396, 0.8235, 0.7987, 0.7865, 0.7742, 0.7715, 0.7514, 0.7494, 0.731, 0.7293, 0.7256,
            0.7242,
        ];
        let broken: Vec<f64> = [37, 63, 131, 155, 228, 230, 312, 313, 445, 445, 455, 455]
            .iter()
            .map(|&b| b as f64 / 620.0)
            .collect();
        let seated = [1e4, 0.8467];
        let a = analyse_compression(seated, &stress, &e, &broken);
        assert_eq!(a.yield_stress, Some(2e6));
        assert_eq!(a.fit_range, Some([3e6, 12e6]));
        let as_if_unbroken = analyse_compression(seated, &stress, &e, &[0.0; 12]);
        assert_eq!(as_if_unbroken.yield_stress, None);
    }

    #[test]
    fn slopes_over_a_range_fit_only_its_levels() {
        // C_c = 0.2 to 10 MPa, then 0.5: e = 0.8 − 0.2 log10 σ, continued at 0.5.
        let curve: Vec<(f64, f64)> = (1..=40)
            .map(|k| {
                let (s, x) = (k as f64 * 1e6, k as f64);
                let e = if x <= 10.0 {
                    0.8 - 0.2 * x.log10()
                } else {
                    0.6 - 0.5 * (x / 10.0).log10()
                };
                (s, e)
            })
            .collect();
        let steep = slopes_over(&curve, [10e6, 30e6]).expect("covered");
        assert_eq!(steep.levels, 21);
        assert!((steep.compression_index - 0.5).abs() < 1e-12);
        // A power law e ∝ σ^−0.3 is straight on log e: its slope is 0.3 over any range.
        let power: Vec<(f64, f64)> = curve
            .iter()
            .map(|&(s, _)| (s, 0.9 * (s / 1e6).powf(-0.3)))
            .collect();
        let fit = slopes_over(&power, [12e6, 30e6]).expect("covered");
        assert!((fit.log_log_slope - 0.3).abs() < 1e-12);
        let flat = slopes_over(&curve, [1e6, 10e6]).expect("covered");
        assert!((flat.compression_index - 0.2).abs() < 1e-12);
        // A range the curve does not reach, or holding two levels, has no fit.
        assert_eq!(slopes_over(&curve, [30e6, 50e6]), None);
        assert_eq!(slopes_over(&curve, [29.5e6, 30.5e6]), None);
        assert_eq!(slopes_over(&curve, [29e6, 30e6]).map(|s| s.levels), None);
        assert_eq!(slopes_over(&curve, [28e6, 30e6]).map(|s| s.levels), Some(3));
    }
}
