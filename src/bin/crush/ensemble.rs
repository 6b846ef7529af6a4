//! `crush ensemble`: does a faster protocol move the compression line? Two ensembles of
//! oedometer runs of one scenario, a strict reference and a candidate (e.g. density
//! scaling), compared level by level and on C_c over one common range, each difference
//! with its 95 % interval (Welch's, and paired over runs with the same seed) and a
//! verdict against issue 4's tolerances (Δe ≤ 0.01 at any level, ΔC_c ≤ 0.03); see
//! `rapier_crush::analysis::ensemble`.

use crate::compare::{mpa, read_run, stress_range, RecordedRun};
use anyhow::{ensure, Context, Result};
use clap::Args;
use rapier_crush::analysis::{compare_ensembles, Compared, EnsembleComparison, Verdict};
use rapier_crush::io::write_json;
use rapier_crush::scene::OedometerSummary;
use serde::Serialize;
use std::fmt::Write as _;
use std::path::{Path, PathBuf};

/// Options of `crush ensemble`.
#[derive(Args)]
pub struct EnsembleArgs {
    /// Run directories of the strict reference protocol (at least two).
    #[arg(long, required = true, num_args = 1..)]
    pub reference: Vec<PathBuf>,
    /// Run directories of the candidate protocol (at least two).
    #[arg(long, required = true, num_args = 1..)]
    pub candidate: Vec<PathBuf>,
    /// Stress range of the C_c fits (MPa, two values). Default: from the latest first
    /// post-yield level of any run to the lowest last level of any run.
    #[arg(long, num_args = 2, value_names = ["LO", "HI"])]
    pub fit_range_mpa: Option<Vec<f64>>,
    /// Largest allowed difference of mean voids ratios at any level.
    #[arg(long, default_value_t = 0.01)]
    pub voids_tolerance: f64,
    /// Largest allowed difference of mean compression indices.
    #[arg(long, default_value_t = 0.03)]
    pub index_tolerance: f64,
    /// Where to write ensemble.md and ensemble.json.
    #[arg(long)]
    pub out: PathBuf,
}

/// Compares the two ensembles and writes the report.
pub fn run(args: &EnsembleArgs) -> Result<()> {
    ensure!(
        args.reference.len() >= 2 && args.candidate.len() >= 2,
        "--reference and --candidate need at least two runs each (a difference of means needs a spread)"
    );
    ensure!(
        args.voids_tolerance > 0.0 && args.index_tolerance > 0.0,
        "--voids-tolerance and --index-tolerance must be positive"
    );
    let reference = read_all(&args.reference)?;
    let candidate = read_all(&args.candidate)?;
    let differences = scenario_differences(&reference.iter().chain(&candidate).collect::<Vec<_>>());
    if !differences.is_empty() {
        eprintln!(
            "warning: the runs are not one scenario: they differ in {}",
            differences.join(", ")
        );
    }
    let seeds = |runs: &[RecordedRun]| -> Vec<u64> { runs.iter().map(|r| r.seed).collect() };
    let pairs = seed_pairs(&seeds(&reference), &seeds(&candidate));
    let fit_range = match &args.fit_range_mpa {
        Some(r) => stress_range("--fit-range-mpa", r)?,
        None => default_fit_range(reference.iter().chain(&candidate).map(|r| &r.summary))?,
    };
    let curves = |runs: &[RecordedRun]| -> Vec<Vec<(f64, f64)>> {
        runs.iter().map(|r| r.summary.loading_curve()).collect()
    };
    let (ref_curves, cand_curves) = (curves(&reference), curves(&candidate));
    let comparison = compare_ensembles(
        &slices(&ref_curves),
        &slices(&cand_curves),
        fit_range,
        &pairs,
    );
    let mut report = markdown(&comparison, args, pairs.len());
    if !differences.is_empty() {
        report.insert_str(
            0,
            &format!(
                "**Warning: the runs are not one scenario; they differ in {}.**\n\n",
                differences.join(", ")
            ),
        );
    }
    print!("{report}");
    std::fs::create_dir_all(&args.out)
        .with_context(|| format!("creating {}", args.out.display()))?;
    let path = args.out.join("ensemble.md");
    std::fs::write(&path, &report).with_context(|| format!("writing {}", path.display()))?;
    #[cfg(feature = "plot")]
    plots(&comparison, args)?;
    write_json(
        &args.out.join("ensemble.json"),
        &Report {
            voids_tolerance: args.voids_tolerance,
            index_tolerance: args.index_tolerance,
            voids_verdict: voids_verdict(&comparison, args.voids_tolerance),
            index_verdict: index_verdict(&comparison, args.index_tolerance),
            comparison: &comparison,
        },
    )?;
    Ok(())
}

/// `ensemble.json`: the comparison with the tolerances and the overall verdicts.
#[derive(Serialize)]
struct Report<'a> {
    voids_tolerance: f64,
    index_tolerance: f64,
    /// The worst verdict on e over all levels.
    voids_verdict: Verdict,
    index_verdict: Verdict,
    comparison: &'a EnsembleComparison,
}

fn voids_verdict(c: &EnsembleComparison, tolerance: f64) -> Verdict {
    worst(c.levels.iter().map(|l| l.voids_ratio.verdict(tolerance)))
}

fn index_verdict(c: &EnsembleComparison, tolerance: f64) -> Verdict {
    c.compression_index
        .as_ref()
        .map_or(Verdict::Undecided, |q| q.verdict(tolerance))
}

fn slices(curves: &[Vec<(f64, f64)>]) -> Vec<&[(f64, f64)]> {
    curves.iter().map(Vec::as_slice).collect()
}

fn read_all(dirs: &[PathBuf]) -> Result<Vec<RecordedRun>> {
    dirs.iter().map(|d| read_run(d)).collect()
}

/// Whether two runs agree in one setting.
type SameSetting = fn(&RecordedRun, &RecordedRun) -> bool;

/// The settings that must agree for the two ensembles to be one scenario under two
/// protocols and in which some run differs from the first reference run: the
/// material, the particle friction, the cell, the sample, the strengths, how a grain is judged and how it
/// breaks, and the load increment. A protocol may change the time step, the damping,
/// the neighbour skins and the breakage interval, so those are not checked.
fn scenario_differences(runs: &[&RecordedRun]) -> Vec<&'static str> {
    let Some(first) = runs.first() else {
        return Vec::new();
    };
    let checks: [(&'static str, SameSetting); 8] = [
        ("materials", |a, b| {
            let (a, b) = (&a.setup, &b.setup);
            a.materials.get(a.material) == b.materials.get(b.material)
        }),
        ("friction.particle", |a, b| {
            a.particle_friction == b.particle_friction
        }),
        ("oedometer", |a, b| a.setup.geometry == b.setup.geometry),
        ("sample", |a, b| a.setup.sample == b.setup.sample),
        ("strength", |a, b| a.setup.strength == b.setup.strength),
        ("breakage.criterion", |a, b| {
            a.setup.breakage.criterion == b.setup.breakage.criterion
        }),
        ("breakage.fragments", |a, b| {
            a.setup.breakage.mechanism == b.setup.breakage.mechanism
        }),
        ("loading.increment", |a, b| {
            a.setup.loading.increment == b.setup.loading.increment
        }),
    ];
    checks
        .iter()
        .filter(|(_, same)| runs.iter().any(|r| !same(first, r)))
        .map(|(name, _)| *name)
        .collect()
}

/// (reference index, candidate index) of runs with the same seed, each run in at most
/// one pair.
fn seed_pairs(reference: &[u64], candidate: &[u64]) -> Vec<(usize, usize)> {
    let mut used = vec![false; candidate.len()];
    reference
        .iter()
        .enumerate()
        .filter_map(|(i, seed)| {
            let j = (0..candidate.len()).find(|&j| !used[j] && candidate[j] == *seed)?;
            used[j] = true;
            Some((i, j))
        })
        .collect()
}

fn default_fit_range<'a>(runs: impl Iterator<Item = &'a OedometerSummary>) -> Result<[f64; 2]> {
    let (mut lo, mut hi) = (f64::NEG_INFINITY, f64::INFINITY);
    for s in runs {
        let start = s
            .loading_analysis()
            .fit_range
            .map(|r| r[0])
            .with_context(|| {
                "a run has no post-yield range yet; give --fit-range-mpa".to_string()
            })?;
        let end = s
            .loading_stages()
            .last()
            .map_or(f64::NEG_INFINITY, |st| st.target_stress);
        lo = lo.max(start);
        hi = hi.min(end);
    }
    ensure!(
        lo < hi,
        "the runs share no post-yield range ({:.1}–{:.1} MPa); give --fit-range-mpa",
        lo / 1e6,
        hi / 1e6
    );
    Ok([lo, hi])
}

fn verdict_text(v: Verdict) -> &'static str {
    match v {
        Verdict::Within => "within",
        Verdict::Outside => "outside",
        Verdict::Undecided => "undecided",
    }
}

/// `mean ± sd (n)` of each side, `Δ ± half-width`, and the verdict and runs needed
/// against `tolerance` when the quantity has one.
fn cells(c: &Compared, tolerance: Option<f64>, digits: usize) -> String {
    let side = |s: &rapier_crush::analysis::ensemble::Sample| {
        format!("{:.digits$} ± {:.digits$} ({})", s.mean, s.std_dev, s.count)
    };
    let interval = |d: Option<rapier_crush::analysis::ensemble::Difference>| {
        d.map_or_else(
            || "–".into(),
            |d| format!("{:+.digits$} ± {:.digits$}", d.delta, d.half_width),
        )
    };
    let (diff, paired) = (interval(c.difference), interval(c.paired));
    let (verdict, needed) = match tolerance {
        Some(t) => {
            let verdict = c.verdict(t);
            let needed = match (verdict, c.runs_needed(t)) {
                (Verdict::Undecided, Some(n)) => n.to_string(),
                _ => "–".into(),
            };
            (verdict_text(verdict), needed)
        }
        None => ("(no tolerance)", "–".into()),
    };
    format!(
        "{} | {} | {diff} | {paired} | {verdict} | {needed}",
        side(&c.reference),
        side(&c.candidate)
    )
}

fn markdown(c: &EnsembleComparison, args: &EnsembleArgs, pairs: usize) -> String {
    let mut s = format!(
        "Reference: {}\n\nCandidate: {}\n\nRuns with the same seed in both: {pairs} pairs.\n\nEach cell: mean ± standard deviation (runs). Δ = candidate − reference ± the half-width of its 95 % interval: of the two means (Welch), and of the differences between runs with the same seed (paired: the same random draws of positions and strengths; it decides the verdict where there are two pairs or more). \"within\": the whole interval lies inside the tolerance; \"outside\": wholly beyond it; \"undecided\": it straddles it. \"runs needed\" (undecided rows): runs per protocol (pairs, if paired) that would decide if Δ and its spread stayed as measured: within when |Δ| < tolerance, outside when |Δ| > tolerance.\n\n",
        names(&args.reference),
        names(&args.candidate)
    );
    let _ = writeln!(
        s,
        "| quantity | reference | candidate | Δ of means (95 %) | Δ paired (95 %) | verdict (tolerance) | runs needed |\n|---|---|---|---|---|---|---|"
    );
    let [lo, hi] = c.fit_range;
    for (name, q, tolerance) in [
        ("C_c", &c.compression_index, Some(args.index_tolerance)),
        ("log–log slope", &c.log_log_slope, None),
    ] {
        match q {
            Some(q) => {
                let _ = writeln!(
                    s,
                    "| {name}, {}–{} MPa | {} |",
                    mpa(lo),
                    mpa(hi),
                    cells(q, tolerance, 3)
                );
            }
            None => {
                let _ = writeln!(
                    s,
                    "| {name}, {}–{} MPa | no run reaches {} MPa with three levels in the range | | | | | |",
                    mpa(lo),
                    mpa(hi),
                    mpa(hi)
                );
            }
        }
    }
    for level in &c.levels {
        let _ = writeln!(
            s,
            "| e at {} MPa | {} |",
            mpa(level.stress),
            cells(&level.voids_ratio, Some(args.voids_tolerance), 4)
        );
    }
    let _ = writeln!(
        s,
        "\nTolerances: Δe ≤ {} at every level, ΔC_c ≤ {}.\n\nOverall, e: {}; C_c: {}.",
        args.voids_tolerance,
        args.index_tolerance,
        verdict_text(worst(
            c.levels
                .iter()
                .map(|l| l.voids_ratio.verdict(args.voids_tolerance))
        )),
        c.compression_index
            .as_ref()
            .map_or("undecided", |q| verdict_text(
                q.verdict(args.index_tolerance)
            ))
    );
    s
}

/// Outside if any is, else undecided if any is or there are none, else within.
fn worst(mut verdicts: impl Iterator<Item = Verdict>) -> Verdict {
    let Some(first) = verdicts.next() else {
        return Verdict::Undecided;
    };
    verdicts.fold(first, |acc, v| match (acc, v) {
        (Verdict::Outside, _) | (_, Verdict::Outside) => Verdict::Outside,
        (Verdict::Undecided, _) | (_, Verdict::Undecided) => Verdict::Undecided,
        _ => Verdict::Within,
    })
}

fn names(dirs: &[PathBuf]) -> String {
    dirs.iter()
        .map(|d: &PathBuf| {
            Path::new(d)
                .file_name()
                .map_or_else(|| d.display().to_string(), |n| n.to_string_lossy().into())
        })
        .collect::<Vec<_>>()
        .join(", ")
}

/// `ensemble_e_log_sigma.svg`: each ensemble's mean e with its 95 % interval of the
/// mean; `ensemble_difference.svg`: the decisive Δe (paired where runs share seeds)
/// with its interval between the tolerance lines, the picture of "at any level within
/// 0.01".
#[cfg(feature = "plot")]
fn plots(c: &EnsembleComparison, args: &EnsembleArgs) -> Result<()> {
    use rapier_crush::analysis::ensemble::Sample;
    use rapier_crush::io::{Plot, Series};
    let line =
        |label: &str,
         f: &dyn Fn(&rapier_crush::analysis::ensemble::LevelComparison) -> Option<f64>| {
            Series {
                label: label.into(),
                points: c
                    .levels
                    .iter()
                    .filter_map(|l| f(l).map(|y| (l.stress / 1e6, y)))
                    .collect(),
            }
        };
    let half = |s: &Sample| s.half_width_95();
    let means = Plot {
        title: "Mean compression lines of the two ensembles (95 % intervals of the means)".into(),
        x_label: "vertical stress σ (MPa)".into(),
        y_label: "voids ratio e".into(),
        x_log: true,
        y_log: false,
        series: vec![
            line("reference", &|l| Some(l.voids_ratio.reference.mean)),
            line("reference + 95 %", &|l| {
                half(&l.voids_ratio.reference).map(|h| l.voids_ratio.reference.mean + h)
            }),
            line("reference − 95 %", &|l| {
                half(&l.voids_ratio.reference).map(|h| l.voids_ratio.reference.mean - h)
            }),
            line("candidate", &|l| Some(l.voids_ratio.candidate.mean)),
            line("candidate + 95 %", &|l| {
                half(&l.voids_ratio.candidate).map(|h| l.voids_ratio.candidate.mean + h)
            }),
            line("candidate − 95 %", &|l| {
                half(&l.voids_ratio.candidate).map(|h| l.voids_ratio.candidate.mean - h)
            }),
        ],
    };
    means.write(&args.out.join("ensemble_e_log_sigma.svg"))?;
    let tol = args.voids_tolerance;
    let difference = Plot {
        title: "Candidate − reference voids ratio, 95 % interval (paired by seed where possible)"
            .into(),
        x_label: "vertical stress σ (MPa)".into(),
        y_label: "Δe".into(),
        x_log: false,
        y_log: false,
        series: vec![
            line("Δe", &|l| l.voids_ratio.decisive().map(|d| d.delta)),
            line("Δe + 95 %", &|l| {
                l.voids_ratio.decisive().map(|d| d.delta + d.half_width)
            }),
            line("Δe − 95 %", &|l| {
                l.voids_ratio.decisive().map(|d| d.delta - d.half_width)
            }),
            line("+ tolerance", &|_| Some(tol)),
            line("− tolerance", &|_| Some(-tol)),
        ],
    };
    difference.write(&args.out.join("ensemble_difference.svg"))?;
    Ok(())
}
