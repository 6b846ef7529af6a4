//! Whether a change of protocol (density scaling, damping, tolerances) moves the
//! compression line: two ensembles of runs of one scenario, a strict reference and a
//! candidate, compared level by level through the difference of their mean voids
//! ratios, and through the difference of their mean compression indices (and log–log
//! slopes) fitted over one common stress range, each with a Welch 95 % interval.
//!
//! One run against one run cannot show this. Every breakage pass sends a sample down a
//! different path, and two seeds of one protocol already differ in e by more than a
//! tolerance of 0.01. A difference of ensemble means can: its interval narrows as 1/√n,
//! and [`Verdict`] says whether the whole interval lies inside the tolerance, wholly
//! outside it, or neither yet. Runs of the two protocols with the same seed draw the
//! same initial positions and the same strengths for the original grains (their
//! preparations then differ only by the protocol); where the ensembles share seeds,
//! the paired differences are used as well, and they decide the verdict (common random
//! numbers: their spread is smaller wherever the two paths stay alike, as before
//! yield).

use super::compression::{same_level, slopes_over, Curve};
use serde::Serialize;

/// Mean, sample standard deviation and size of a set of values.
#[derive(Clone, Copy, Debug, PartialEq, Serialize)]
pub struct Sample {
    /// Arithmetic mean.
    pub mean: f64,
    /// Sample standard deviation (divisor n − 1; 0 for one value).
    pub std_dev: f64,
    /// Number of values.
    pub count: usize,
}

impl Sample {
    /// The sample of `values`; `None` if there are none or one is not finite.
    pub fn of(values: &[f64]) -> Option<Sample> {
        if values.is_empty() || values.iter().any(|v| !v.is_finite()) {
            return None;
        }
        let n = values.len() as f64;
        let mean = values.iter().sum::<f64>() / n;
        let squares: f64 = values.iter().map(|v| (v - mean).powi(2)).sum();
        let std_dev = if values.len() > 1 {
            (squares / (n - 1.0)).sqrt()
        } else {
            0.0
        };
        Some(Sample {
            mean,
            std_dev,
            count: values.len(),
        })
    }

    /// s²/n, the variance of the mean.
    fn variance_of_mean(&self) -> f64 {
        self.std_dev.powi(2) / self.count as f64
    }

    /// Half-width of the 95 % interval of the mean, t₀.₉₇₅(n − 1) s / √n; `None` for
    /// one value.
    pub fn half_width_95(&self) -> Option<f64> {
        (self.count > 1).then(|| {
            t_quantile_975((self.count - 1) as f64) * self.std_dev / (self.count as f64).sqrt()
        })
    }
}

/// The difference of two means, candidate − reference, with its 95 % interval.
#[derive(Clone, Copy, Debug, PartialEq, Serialize)]
pub struct Difference {
    /// mean(candidate) − mean(reference).
    pub delta: f64,
    /// Half-width of the two-sided 95 % interval of `delta`: t₀.₉₇₅(ν) √(s_r²/n_r + s_c²/n_c).
    pub half_width: f64,
    /// Degrees of freedom ν of the interval: Welch–Satterthwaite's, or n − 1 for n
    /// pairs.
    pub degrees_of_freedom: f64,
    /// The standard error of `delta` with one run a side, √(s_r² + s_c²) for two
    /// independent ensembles and the standard deviation of the differences for pairs:
    /// with n runs a side the standard error is this / √n.
    pub unit_std_error: f64,
}

/// What an interval says about a tolerance.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize)]
pub enum Verdict {
    /// |Δ| + half-width ≤ tolerance: the protocols agree within it.
    Within,
    /// |Δ| − half-width > tolerance: the protocols differ by more.
    Outside,
    /// The interval straddles the tolerance: more runs are needed.
    Undecided,
}

/// Welch's difference of the means of two samples of at least two values each
/// (Welch 1947; Satterthwaite's degrees of freedom).
pub fn welch(reference: &Sample, candidate: &Sample) -> Option<Difference> {
    if reference.count < 2 || candidate.count < 2 {
        return None;
    }
    let (vr, vc) = (reference.variance_of_mean(), candidate.variance_of_mean());
    let pooled_dof = (reference.count + candidate.count - 2) as f64;
    let degrees_of_freedom = if vr + vc > 0.0 {
        (vr + vc).powi(2)
            / (vr * vr / (reference.count - 1) as f64 + vc * vc / (candidate.count - 1) as f64)
    } else {
        pooled_dof
    };
    Some(Difference {
        delta: candidate.mean - reference.mean,
        half_width: t_quantile_975(degrees_of_freedom) * (vr + vc).sqrt(),
        degrees_of_freedom,
        unit_std_error: (reference.std_dev.powi(2) + candidate.std_dev.powi(2)).sqrt(),
    })
}

/// The mean of the paired differences c − r over at least two (reference, candidate)
/// pairs, with the one-sample t interval of n − 1 degrees of freedom.
pub fn paired(pairs: &[(f64, f64)]) -> Option<Difference> {
    let differences: Vec<f64> = pairs.iter().map(|(r, c)| c - r).collect();
    let d = Sample::of(&differences)?;
    Some(Difference {
        delta: d.mean,
        half_width: d.half_width_95()?,
        degrees_of_freedom: (d.count - 1) as f64,
        unit_std_error: d.std_dev,
    })
}

/// The two-sided 95 % point t₀.₉₇₅(ν) of Student's t with ν ≥ 1 degrees of freedom.
///
/// ν is rounded down, which widens the interval (the usual conservative reading of a
/// Welch ν). Up to ν = 200 the quantile is the root of the closed-form two-sided
/// probability A(t | ν) = 0.95 for integer ν (Abramowitz & Stegun 26.7.3–4), found by
/// bisection; above, the Cornish–Fisher expansion about z = 1.959964 (A&S 26.7.5, three
/// terms) is within 1e-9 of it.
pub fn t_quantile_975(degrees_of_freedom: f64) -> f64 {
    let nu = degrees_of_freedom.max(1.0).floor();
    if nu > 200.0 {
        let z: f64 = 1.959_963_984_540_054;
        let g1 = (z.powi(3) + z) / 4.0;
        let g2 = (5.0 * z.powi(5) + 16.0 * z.powi(3) + 3.0 * z) / 96.0;
        let g3 = (3.0 * z.powi(7) + 19.0 * z.powi(5) + 17.0 * z.powi(3) - 15.0 * z) / 384.0;
        return z + g1 / nu + g2 / nu.powi(2) + g3 / nu.powi(3);
    }
    let nu = nu as u32;
    let mut hi = 2.0;
    while two_sided_probability(hi, nu) < 0.95 {
        hi *= 2.0;
    }
    let mut lo = 0.0;
    for _ in 0..100 {
        let mid = 0.5 * (lo + hi);
        if two_sided_probability(mid, nu) < 0.95 {
            lo = mid;
        } else {
            hi = mid;
        }
    }
    0.5 * (lo + hi)
}

/// A(t | ν) = P(|T| < t) for Student's t with integer ν ≥ 1 (A&S 26.7.3–4), with
/// θ = atan(t / √ν): (2/π)(θ + sin θ cos θ Σ) for odd ν, sin θ Σ for even ν, where Σ
/// is the finite series in cos² θ.
fn two_sided_probability(t: f64, nu: u32) -> f64 {
    let theta = (t / f64::from(nu).sqrt()).atan();
    let (sin, cos) = theta.sin_cos();
    let c2 = cos * cos;
    let (mut term, mut sum) = (1.0, 1.0);
    if nu % 2 == 1 {
        if nu == 1 {
            return theta * std::f64::consts::FRAC_2_PI;
        }
        for k in 1..=(nu - 3) / 2 {
            term *= c2 * f64::from(2 * k) / f64::from(2 * k + 1);
            sum += term;
        }
        std::f64::consts::FRAC_2_PI * (theta + sin * cos * sum)
    } else {
        for k in 1..=(nu - 2) / 2 {
            term *= c2 * f64::from(2 * k - 1) / f64::from(2 * k);
            sum += term;
        }
        sin * sum
    }
}

/// One quantity measured by both ensembles.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct Compared {
    /// The reference protocol's runs.
    pub reference: Sample,
    /// The candidate protocol's runs.
    pub candidate: Sample,
    /// candidate − reference of the two means, when both have at least two runs.
    pub difference: Option<Difference>,
    /// The mean of candidate − reference over runs with the same seed, when there are at
    /// least two such pairs; it decides the verdict when present.
    pub paired: Option<Difference>,
}

impl Compared {
    /// Compares two sets of values; `None` if either is empty or holds a non-finite value.
    pub fn new(reference: &[f64], candidate: &[f64]) -> Option<Compared> {
        let (reference, candidate) = (Sample::of(reference)?, Sample::of(candidate)?);
        Some(Compared {
            difference: welch(&reference, &candidate),
            paired: None,
            reference,
            candidate,
        })
    }

    /// Adds the paired differences of the (reference, candidate) values of runs that
    /// share a seed.
    pub fn with_pairs(mut self, pairs: &[(f64, f64)]) -> Compared {
        self.paired = paired(pairs);
        self
    }

    /// The difference the verdict rests on: the paired one if there is one.
    pub fn decisive(&self) -> Option<Difference> {
        self.paired.or(self.difference)
    }

    /// What the 95 % interval of the difference says about `tolerance`.
    pub fn verdict(&self, tolerance: f64) -> Verdict {
        match self.decisive() {
            Some(d) if d.delta.abs() + d.half_width <= tolerance => Verdict::Within,
            Some(d) if d.delta.abs() - d.half_width > tolerance => Verdict::Outside,
            _ => Verdict::Undecided,
        }
    }

    /// Runs per protocol (or pairs) that would decide the verdict if the decisive
    /// difference and its spread stayed as measured: the least n ≥ 2 with
    /// t₀.₉₇₅(n − 1) u / √n < |tol − |Δ||, u its `unit_std_error`, which puts the
    /// interval wholly inside the tolerance when |Δ| < tol and wholly outside it when
    /// |Δ| > tol (n − 1 is the least Welch ν of two samples of n, so this errs high).
    /// `None` without a difference, when |Δ| = tol, or when more than a million would
    /// be needed.
    pub fn runs_needed(&self, tolerance: f64) -> Option<usize> {
        let d = self.decisive()?;
        let margin = (tolerance - d.delta.abs()).abs();
        if margin == 0.0 {
            return None;
        }
        let enough = |n: usize| {
            t_quantile_975((n - 1) as f64) * d.unit_std_error / (n as f64).sqrt() <= margin
        };
        // The half-width falls monotonically with n: double, then bisect.
        let mut hi = 2;
        while !enough(hi) {
            hi *= 2;
            if hi > 1_000_000 {
                return None;
            }
        }
        let mut lo = hi / 2;
        while hi - lo > 1 {
            let mid = (lo + hi) / 2;
            if enough(mid) {
                hi = mid;
            } else {
                lo = mid;
            }
        }
        Some(hi.max(2))
    }
}

/// One loading level, compared.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct LevelComparison {
    /// Target vertical stress (Pa).
    pub stress: f64,
    /// Voids ratio at the end of the level.
    pub voids_ratio: Compared,
}

/// Two ensembles compared over their loading curves.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct EnsembleComparison {
    /// Every level that at least one run of each ensemble recorded, in order.
    pub levels: Vec<LevelComparison>,
    /// Stresses (Pa) bounding the common range of the compression-index fits.
    pub fit_range: [f64; 2],
    /// C_c = −de/dlog₁₀σ over `fit_range`, from the runs that cover all of it.
    pub compression_index: Option<Compared>,
    /// −dlog₁₀e/dlog₁₀σ over `fit_range` (paper eq. 22), from the same runs.
    pub log_log_slope: Option<Compared>,
}

/// Compares a reference and a candidate ensemble, each given as loading curves.
///
/// Levels are matched by target stress (relative 1e-9). The slopes of each run are
/// fitted over the levels inside `fit_range` (Pa), and only runs that reached its upper
/// end and have at least three levels in it take part, so every run is fitted over the
/// same levels. `pairs` lists (reference index, candidate index) of runs that share a
/// seed; where a level or fit has two or more of them, it also gets the paired
/// difference.
pub fn compare_ensembles(
    reference: &[&Curve],
    candidate: &[&Curve],
    fit_range: [f64; 2],
    pairs: &[(usize, usize)],
) -> EnsembleComparison {
    let value_at = |c: &Curve, stress: f64| c.iter().find(|p| same_level(p.0, stress)).map(|p| p.1);
    let levels = common_levels(reference, candidate)
        .into_iter()
        .filter_map(|stress| {
            let at = |runs: &[&Curve]| -> Vec<f64> {
                runs.iter().filter_map(|c| value_at(c, stress)).collect()
            };
            let matched = paired_values(
                pairs,
                |i| value_at(reference[i], stress),
                |j| value_at(candidate[j], stress),
            );
            Compared::new(&at(reference), &at(candidate)).map(|voids_ratio| LevelComparison {
                stress,
                voids_ratio: voids_ratio.with_pairs(&matched),
            })
        })
        .collect();
    let fits = |runs: &[&Curve]| -> Vec<Option<(f64, f64)>> {
        runs.iter()
            .map(|c| slopes_over(c, fit_range).map(|s| (s.compression_index, s.log_log_slope)))
            .collect()
    };
    let (ref_fits, cand_fits) = (fits(reference), fits(candidate));
    let compared = |pick: fn((f64, f64)) -> f64| {
        let values = |f: &[Option<(f64, f64)>]| -> Vec<f64> {
            f.iter().flatten().map(|&v| pick(v)).collect()
        };
        let matched = paired_values(pairs, |i| ref_fits[i].map(pick), |j| cand_fits[j].map(pick));
        Compared::new(&values(&ref_fits), &values(&cand_fits)).map(|c| c.with_pairs(&matched))
    };
    EnsembleComparison {
        levels,
        fit_range,
        compression_index: compared(|(cc, _)| cc),
        log_log_slope: compared(|(_, slope)| slope),
    }
}

/// The (reference, candidate) values of the pairs where both runs have one.
fn paired_values(
    pairs: &[(usize, usize)],
    reference: impl Fn(usize) -> Option<f64>,
    candidate: impl Fn(usize) -> Option<f64>,
) -> Vec<(f64, f64)> {
    pairs
        .iter()
        .filter_map(|&(i, j)| reference(i).zip(candidate(j)))
        .collect()
}

/// The target stresses, ascending, that some run of each ensemble recorded.
fn common_levels(reference: &[&Curve], candidate: &[&Curve]) -> Vec<f64> {
    let mut stresses: Vec<f64> = reference
        .iter()
        .flat_map(|c| c.iter().map(|p| p.0))
        .collect();
    stresses.sort_by(f64::total_cmp);
    stresses.dedup_by(|a, b| same_level(*a, *b));
    stresses.retain(|&s| {
        candidate
            .iter()
            .any(|c| c.iter().any(|p| same_level(p.0, s)))
    });
    stresses
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn t_quantiles_match_the_tables() {
        // Student's t, two-sided 95 % (e.g. Abramowitz & Stegun table 26.10).
        for (nu, table) in [
            (1.0, 12.706),
            (2.0, 4.303),
            (3.0, 3.182),
            (4.0, 2.776),
            (5.0, 2.571),
            (10.0, 2.228),
            (30.0, 2.042),
            (1e6, 1.960),
        ] {
            let t = t_quantile_975(nu);
            assert!(
                (t / table - 1.0).abs() < 1e-3,
                "ν = {nu}: {t} against {table}"
            );
        }
        // Rounded down: ν = 4.9 is read as 4.
        assert_eq!(t_quantile_975(4.9), t_quantile_975(4.0));
    }

    #[test]
    fn welch_interval_of_a_textbook_pair() {
        // Two samples with known means and variances: Δ = 1, s² = 1 and 4, n = 5 and 5:
        // var of Δ = 0.2 + 0.8 = 1, ν = 1 / (0.04/4 + 0.64/4) = 5.882 → t(5) = 2.571.
        let r = Sample {
            mean: 10.0,
            std_dev: 1.0,
            count: 5,
        };
        let c = Sample {
            mean: 11.0,
            std_dev: 2.0,
            count: 5,
        };
        let d = welch(&r, &c).unwrap();
        assert!((d.delta - 1.0).abs() < 1e-12);
        assert!((d.degrees_of_freedom - 1.0 / 0.17).abs() < 1e-9);
        assert!((d.half_width - 2.571).abs() < 3e-3);
        assert!(welch(&Sample { count: 1, ..r }, &c).is_none());
    }

    #[test]
    fn verdicts_follow_the_interval() {
        let tight =
            Compared::new(&[0.50, 0.51, 0.49, 0.50], &[0.503, 0.513, 0.493, 0.503]).unwrap();
        assert_eq!(tight.verdict(0.03), Verdict::Within);
        let shifted = Compared::new(&[0.50, 0.51, 0.49, 0.50], &[0.60, 0.61, 0.59, 0.60]).unwrap();
        assert_eq!(shifted.verdict(0.03), Verdict::Outside);
        // Outside with four; three would show it too: u = √2 · 0.00816, margin 0.07,
        // t(2) u / √3 = 0.0287 but t(1) u / √2 = 0.104.
        assert_eq!(shifted.runs_needed(0.03), Some(3));
        let noisy = Compared::new(&[0.45, 0.55, 0.50], &[0.46, 0.56, 0.51]).unwrap();
        assert_eq!(noisy.verdict(0.03), Verdict::Undecided);
        // s = 0.05 in both, margin 0.02: t(n − 1) · 0.0707 / √n ≤ 0.02 first at n = 51
        // (t(50) = 2.009: 0.01989; n = 50: t(49) = 2.010, 0.02010).
        assert_eq!(noisy.runs_needed(0.03), Some(51));
        // Already inside with these runs: two runs a side would not be (t(1) = 12.7).
        assert!(tight.runs_needed(0.03).unwrap() > 2);
    }

    #[test]
    fn pairs_decide_where_the_spread_between_seeds_hides_a_small_shift() {
        // Seeds spread the values by ±1, the protocol shifts each by 0.1 ± 0.01.
        let reference = [1.0, 2.0, 3.0, 4.0];
        let candidate = [1.11, 2.09, 3.10, 4.10];
        let pairs: Vec<(f64, f64)> = reference.iter().copied().zip(candidate).collect();
        let c = Compared::new(&reference, &candidate)
            .unwrap()
            .with_pairs(&pairs);
        let (w, p) = (c.difference.unwrap(), c.paired.unwrap());
        assert!((w.delta - 0.1).abs() < 1e-12 && (p.delta - 0.1).abs() < 1e-12);
        assert!(w.half_width > 1.0);
        // sd of the differences 0.00816, t(3) = 3.182: 0.0130.
        assert!((p.half_width - 3.1824 * 0.008165 / 2.0).abs() < 1e-4);
        assert_eq!(c.verdict(0.15), Verdict::Within);
        assert_eq!(c.verdict(0.05), Verdict::Outside);
        let unpaired = Compared::new(&reference, &candidate).unwrap();
        assert_eq!(unpaired.verdict(0.15), Verdict::Undecided);
        assert!(paired(&pairs[..1]).is_none());
    }

    #[test]
    fn ensembles_are_matched_by_level_and_fitted_over_one_range() {
        // e = e_k − C log10(σ / 10 MPa) past 10 MPa: C = 0.5 (reference) and 0.52
        // (candidate), offsets spread per run; one candidate run stops at 14 MPa.
        let curve = |c: f64, offset: f64, last: u32| -> Vec<(f64, f64)> {
            (8..=last)
                .map(|k| {
                    let s = k as f64 * 1e6;
                    (s, 0.7 + offset - c * (s / 10e6).log10().max(0.0))
                })
                .collect()
        };
        let refs = [
            curve(0.5, 0.0, 16),
            curve(0.5, 0.01, 16),
            curve(0.5, -0.01, 16),
        ];
        let cands = [
            curve(0.52, 0.005, 16),
            curve(0.52, -0.005, 16),
            curve(0.52, 0.0, 14),
        ];
        let r: Vec<&Curve> = refs.iter().map(|c| c.as_slice()).collect();
        let c: Vec<&Curve> = cands.iter().map(|c| c.as_slice()).collect();
        let out = compare_ensembles(&r, &c, [11e6, 16e6], &[]);
        assert_eq!(out.levels.len(), 9);
        assert_eq!(out.levels[0].stress, 8e6);
        assert_eq!(out.levels[8].voids_ratio.candidate.count, 2);
        assert_eq!(out.levels[6].voids_ratio.candidate.count, 3);
        let cc = out.compression_index.unwrap();
        // The short run takes no part; the others are exact lines.
        assert_eq!((cc.reference.count, cc.candidate.count), (3, 2));
        assert!((cc.reference.mean - 0.5).abs() < 1e-12);
        assert!((cc.difference.unwrap().delta - 0.02).abs() < 1e-12);
        assert_eq!(cc.verdict(0.03), Verdict::Within);
        assert_eq!(cc.verdict(0.01), Verdict::Outside);
        assert!(cc.paired.is_none());
        // Runs 0 and 1 of each side share seeds: offsets 0 / 0.01 against 0.005 / −0.005,
        // so at 8 MPa the paired differences are +0.005 and −0.015.
        let out = compare_ensembles(&r, &c, [11e6, 16e6], &[(0, 0), (1, 1)]);
        let p = out.levels[0].voids_ratio.paired.unwrap();
        assert!((p.delta + 0.005).abs() < 1e-12);
        assert_eq!(p.degrees_of_freedom, 1.0);
        let cc = out.compression_index.unwrap().paired.unwrap();
        assert!((cc.delta - 0.02).abs() < 1e-12);
    }
}
