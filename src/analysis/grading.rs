//! Particle size distributions: percent passing by mass (grading curves), and the
//! fractal dimension D of N(L > d) ∝ d^−D (paper eq. 9, Figs 18–22).

use super::compression::fit_line;
use serde::{Deserialize, Serialize};

/// Percent passing by mass at each sieve size (m): 100 × mass of particles with
/// d ≤ size / total mass.
pub fn percent_passing(diameters: &[f64], masses: &[f64], sieves: &[f64]) -> Vec<f64> {
    let total: f64 = masses.iter().sum();
    let mut order: Vec<usize> = (0..diameters.len()).collect();
    order.sort_by(|&a, &b| diameters[a].total_cmp(&diameters[b]));
    sieves
        .iter()
        .map(|&s| {
            let m: f64 = order
                .iter()
                .take_while(|&&i| diameters[i] <= s)
                .map(|&i| masses[i])
                .sum();
            100.0 * m / total
        })
        .collect()
}

/// Sieve sizes from `d_max` down by factors of 2^{1/4} to `d_max`/2¹² (m).
pub fn standard_sieves(d_max: f64) -> Vec<f64> {
    (0..=48)
        .map(|k| d_max * 2f64.powf(-k as f64 / 4.0))
        .collect()
}

/// Particles grouped into size ranks: sizes within 1 % of each other form one rank.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct SizeRank {
    /// The rank's diameter (m).
    pub diameter: f64,
    /// Particles in the rank.
    pub count: usize,
}

/// Groups diameters into ranks, largest first.
pub fn size_ranks(diameters: &[f64]) -> Vec<SizeRank> {
    ranks_of(diameters).0
}

/// The 1 % ranks, largest first, and the rank of each diameter in input order.
fn ranks_of(diameters: &[f64]) -> (Vec<SizeRank>, Vec<usize>) {
    let mut order: Vec<usize> = (0..diameters.len()).collect();
    order.sort_by(|&a, &b| diameters[b].total_cmp(&diameters[a]));
    let mut ranks: Vec<SizeRank> = Vec::new();
    let mut rank_of = vec![0; diameters.len()];
    for i in order {
        let x = diameters[i];
        match ranks.last_mut() {
            Some(r) if x >= r.diameter * 0.99 => r.count += 1,
            _ => ranks.push(SizeRank {
                diameter: x,
                count: 1,
            }),
        }
        rank_of[i] = ranks.len() - 1;
    }
    (ranks, rank_of)
}

/// The size classes of a packing: those of the fractal fit and of the contact
/// statistics by size ([`crate::analysis::contact_statistics`]), so that "same size"
/// means one thing in both.
#[derive(Clone, Debug, PartialEq)]
pub struct SizeClasses {
    /// The classes, largest first.
    pub classes: Vec<SizeRank>,
    /// The class (an index into `classes`) of each diameter, in input order.
    pub class_of: Vec<usize>,
}

/// Sorts diameters (m) into size classes. A monodisperse sample and its fragments lie
/// on a ladder of sizes no finer than 2^{−1/3} (one halving of volume), and its
/// [`size_ranks`] are the classes. A graded sample's sizes are continuous, its 1 % ranks
/// hold one or two particles each and their counts do not grow with falling size, so
/// the particles are pooled instead into geometric classes of ratio 2^{1/3} centred on
/// d_max 2^{−k/3}, empty classes left out.
pub fn size_classes(diameters: &[f64]) -> SizeClasses {
    let (ranks, rank_of) = ranks_of(diameters);
    let top = ranks.first().map_or(0.0, |r| r.diameter);
    let step = 2f64.ln() / 3.0;
    let class_number = |d: f64| ((top / d).ln() / step + 0.5).floor();
    let is_ladder = ranks
        .last()
        .is_none_or(|last| ranks.len() as f64 <= class_number(last.diameter) + 1.0);
    if is_ladder {
        return SizeClasses {
            classes: ranks,
            class_of: rank_of,
        };
    }
    let mut classes: Vec<(f64, SizeRank)> = Vec::new();
    let mut class_of_rank = Vec::with_capacity(ranks.len());
    for r in &ranks {
        let k = class_number(r.diameter);
        match classes.last_mut() {
            Some((kc, c)) if *kc == k => c.count += r.count,
            _ => classes.push((
                k,
                SizeRank {
                    diameter: top * (-k * step).exp(),
                    count: r.count,
                },
            )),
        }
        class_of_rank.push(classes.len() - 1);
    }
    SizeClasses {
        classes: classes.into_iter().map(|(_, c)| c).collect(),
        class_of: rank_of.into_iter().map(|r| class_of_rank[r]).collect(),
    }
}

/// A fractal-dimension fit.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct FractalFit {
    /// D in N(L > d) ∝ d^−D.
    pub dimension: f64,
    /// R² of the log–log fit.
    pub r_squared: f64,
    /// Diameters (m) bounding the fitted range.
    pub range: [f64; 2],
    /// Points used.
    pub points: usize,
}

/// Fits log N(L ≥ d) against log d over the evolved ranks: from the second-largest rank
/// down to the last rank whose count still grows as size falls (the finer ranks have
/// not evolved yet; the paper's Fig. 19 fits the same linear portion). The ranks are
/// those of [`size_classes`]. `None` with fewer than three points.
pub fn fractal_dimension(diameters: &[f64]) -> Option<FractalFit> {
    let ranks = size_classes(diameters).classes;
    if ranks.len() < 4 {
        return None;
    }
    let mut end = 1;
    while end + 1 < ranks.len() && ranks[end + 1].count >= ranks[end].count {
        end += 1;
    }
    let mut cumulative = 0usize;
    let mut x = Vec::new();
    let mut y = Vec::new();
    for (k, r) in ranks.iter().enumerate() {
        cumulative += r.count;
        if (1..=end).contains(&k) {
            x.push(r.diameter.log10());
            y.push((cumulative as f64).log10());
        }
    }
    let fit = fit_line(&x, &y).filter(|f| f.points >= 3)?;
    Some(FractalFit {
        dimension: -fit.slope,
        r_squared: fit.r_squared,
        range: [ranks[end].diameter, ranks[1].diameter],
        points: fit.points,
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn an_exact_fractal_gives_its_dimension() {
        // Hierarchical splitting into 2: sizes d_k = d0 2^{-k/3}, with N(L ≥ d_k) ∝ d_k^{-2.5}.
        let mut d = Vec::new();
        let mut previous = 0.0;
        for k in 0..10 {
            let dk = 2e-3 * 2f64.powf(-k as f64 / 3.0);
            let n_cum = 10.0 * (dk / 2e-3).powf(-2.5);
            let count = (n_cum - previous).round();
            previous += count;
            d.extend(std::iter::repeat_n(dk, count as usize));
        }
        let fit = fractal_dimension(&d).unwrap();
        assert!((fit.dimension - 2.5).abs() < 0.05, "{fit:?}");
    }

    #[test]
    fn a_continuous_fractal_grading_gives_its_dimension() {
        // A graded sample with N(L ≥ d) = (d / d_max)^{-2.5} exactly: the i-th largest of
        // 20,000 particles has d_i = d_max i^{-1/2.5}, every size different, 1.6 decades.
        let d: Vec<f64> = (1..=20_000).map(|i| 3e-3 * (i as f64).powf(-0.4)).collect();
        // Its 1 % ranks hold one particle each at the top, so they cannot be fitted.
        assert!(size_ranks(&d)[..5].iter().all(|r| r.count == 1));
        let fit = fractal_dimension(&d).unwrap();
        assert!((fit.dimension - 2.5).abs() < 0.05, "{fit:?}");
        assert!(fit.points >= 10 && fit.r_squared > 0.99, "{fit:?}");
    }

    #[test]
    fn a_ladder_of_fragment_sizes_keeps_its_ranks() {
        // Sizes d0 2^{-k/3}: the classes are the ranks themselves, one per generation.
        let d: Vec<f64> = (0..6)
            .flat_map(|k| std::iter::repeat_n(2e-3 * 2f64.powf(-(k as f64) / 3.0), 10 + k))
            .collect();
        let classes = size_classes(&d);
        assert_eq!(classes.classes, size_ranks(&d));
        assert!(d
            .iter()
            .zip(&classes.class_of)
            .all(|(&x, &k)| x == classes.classes[k].diameter));
    }

    #[test]
    fn passing_is_monotonic_and_complete() {
        let d = [1e-3, 2e-3, 0.5e-3];
        let m = [1.0, 8.0, 0.125];
        let p = percent_passing(&d, &m, &[0.4e-3, 0.5e-3, 1e-3, 2e-3]);
        assert_eq!(p[0], 0.0);
        assert!((p[3] - 100.0).abs() < 1e-12);
        assert!(p.windows(2).all(|w| w[0] <= w[1]));
    }
}
