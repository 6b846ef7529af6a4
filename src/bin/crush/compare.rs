//! `crush compare`: several oedometer runs side by side — one table of what each
//! measured (yield, yield/q0, C_c, the log–log slope beside the paper's 1/(2b), D,
//! same-size contacts and the part of them between siblings) with the settings that
//! tell them apart, and overlaid plots, among them e against σ/q0, on which the
//! paper's Fig. 9 says the curves of different q0 coincide, and at the highest level
//! all runs recorded their gradings on Fig. 19's axes and the contacts per particle with
//! equal or larger particles of each size rank. Each run's compression
//! line is analysed again from its recorded levels, so that a run of an older build
//! is read by this build's rules; `--range-mpa` adds C_c and the log–log slope of every
//! run over the same levels, which runs that yielded at different stresses need.

use anyhow::{bail, ensure, Context, Result};
use clap::Args;
use rapier_crush::analysis::{slopes_over, RangeSlopes};
use rapier_crush::scenario::{Kind, OedometerSetup, Scenario};
use rapier_crush::scene::{OedometerRun, OedometerSummary, Stage, CHECKPOINT_FILE};
use rapier_crush::strength::{Distribution, NamedSizeLaw, SizeLaw};
use rapier_crush::Lever;
use std::fmt::Write as _;
use std::path::{Path, PathBuf};

/// Options of `crush compare`.
#[derive(Args)]
pub struct CompareArgs {
    /// Run directories (each holding scenario.json and summary.json, or a checkpoint).
    #[arg(required = true)]
    pub dirs: Vec<PathBuf>,
    /// A stress range (MPa) over which every run's C_c and log–log slope are fitted
    /// again, beside each run's own post-yield range, so that runs that yielded at
    /// different stresses are compared over the same levels; repeat for more ranges.
    /// A run that has not reached HI, or has fewer than three levels in the range,
    /// shows "–".
    #[arg(long = "range-mpa", num_args = 2, value_names = ["LO", "HI"], action = clap::ArgAction::Append)]
    pub ranges_mpa: Vec<f64>,
    /// Where to write compare.md, compare.csv and the plots.
    #[arg(long)]
    pub out: PathBuf,
}

/// A point of a plotted line from a run and one of its stages.
#[cfg(feature = "plot")]
type PointOf<'a> = &'a dyn Fn(&Row, &Stage) -> Option<(f64, f64)>;

/// What one run measured, with the settings that distinguish it.
struct Row {
    label: String,
    q0_mpa: f64,
    modulus: f64,
    size_law: String,
    /// The paper's log–log slope for the run's size law, 1/(2b) (eq. 23).
    theory_slope: f64,
    distribution: &'static str,
    fragments: usize,
    /// Where each contact force acts in the particle stress (`breakage.lever`).
    lever: &'static str,
    comminution_limit_mm: Option<f64>,
    stages: Vec<Stage>,
    e0: f64,
    yield_mpa: Option<f64>,
    fit: Option<([f64; 2], f64, f64)>,
    /// C_c and the log–log slope over each of `--range-mpa`, in order.
    range_slopes: Vec<Option<RangeSlopes>>,
    wall_s: f64,
    complete: bool,
    /// Stopped on `loading.halt_size_ratio` before its last level.
    halted: bool,
}

/// Compares the runs and writes the table and plots.
pub fn run(args: &CompareArgs) -> Result<()> {
    let ranges = args
        .ranges_mpa
        .chunks(2)
        .map(|r| stress_range("--range-mpa", r))
        .collect::<Result<Vec<_>>>()?;
    let rows = args
        .dirs
        .iter()
        .map(|d| read_row(d, &ranges))
        .collect::<Result<Vec<_>>>()?;
    std::fs::create_dir_all(&args.out)
        .with_context(|| format!("creating {}", args.out.display()))?;
    let table = markdown(&rows, &ranges) + &provenance(args);
    print!("{table}");
    write(&args.out.join("compare.md"), &table)?;
    write(&args.out.join("compare.csv"), &csv(&rows, &ranges))?;
    #[cfg(feature = "plot")]
    plots(&rows, &args.out)?;
    Ok(())
}

/// The command that wrote the table, so that it and its plots can be made again from
/// the run directories it names (as given, relative to where it ran).
fn provenance(args: &CompareArgs) -> String {
    let mut s = String::from("\nMade by `crush compare");
    for d in &args.dirs {
        let _ = write!(s, " {}", d.display());
    }
    for r in args.ranges_mpa.chunks(2) {
        let _ = write!(s, " --range-mpa {} {}", r[0], r[1]);
    }
    let _ = writeln!(s, " --out {}`.", args.out.display());
    s
}

/// A stress range given on the command line as `LO HI` in MPa, in Pa; `option` names
/// the flag in the error.
pub(crate) fn stress_range(option: &str, mpa: &[f64]) -> Result<[f64; 2]> {
    match *mpa {
        [lo, hi] if lo.is_finite() && hi.is_finite() && 0.0 < lo && lo < hi => {
            Ok([lo * 1e6, hi * 1e6])
        }
        _ => bail!("{option}: need two values 0 < LO < HI (MPa), got {mpa:?}"),
    }
}

/// A stress in Pa as MPa, without decimals when it is a whole number of MPa.
pub(crate) fn mpa(pa: f64) -> String {
    let v = pa / 1e6;
    if (v - v.round()).abs() < 1e-9 {
        format!("{v:.0}")
    } else {
        format!("{v}")
    }
}

fn write(path: &Path, text: &str) -> Result<()> {
    std::fs::write(path, text).with_context(|| format!("writing {}", path.display()))
}

/// What a run directory recorded, as the comparisons need it.
pub(crate) struct RecordedRun {
    /// The oedometer as run.
    pub(crate) setup: OedometerSetup,
    /// Its levels so far.
    pub(crate) summary: OedometerSummary,
    /// The seed of its positions and strengths.
    pub(crate) seed: u64,
    /// Particle–particle friction coefficient μ.
    pub(crate) particle_friction: f64,
}

/// The scenario, the summary and the seed of a run directory that has recorded at least
/// one level: from `scenario.json` (written by `crush run`) and `summary.json` if the
/// directory has them, else from its checkpoint.
pub(crate) fn read_run(dir: &Path) -> Result<RecordedRun> {
    let run = read_run_files(dir).with_context(|| format!("reading {}", dir.display()))?;
    ensure!(
        !run.summary.stages.is_empty(),
        "{}: no level recorded yet",
        dir.display()
    );
    Ok(run)
}

fn read_run_files(dir: &Path) -> Result<RecordedRun> {
    let scenario = dir.join(crate::SCENARIO_AS_RUN);
    if !scenario.exists() {
        // Early builds wrote neither file; say what is missing rather than only that the
        // checkpoint could not be opened.
        ensure!(
            dir.join(CHECKPOINT_FILE).exists(),
            "has neither {} (written by `crush run`) nor {}, so its scenario is unknown",
            crate::SCENARIO_AS_RUN,
            CHECKPOINT_FILE
        );
        let run = OedometerRun::resume(dir)?;
        return Ok(RecordedRun {
            setup: run.setup().clone(),
            summary: run.summary().clone(),
            seed: run.seed(),
            particle_friction: run.solver().config().particle_friction,
        });
    }
    let s = Scenario::from_file(&scenario)?;
    let Kind::Oedometer(spec) = &s.kind else {
        bail!(
            "{} is a {} scenario, not an oedometer",
            scenario.display(),
            s.kind.name()
        );
    };
    let setup = spec.setup(&s.common)?;
    let path = dir.join("summary.json");
    let text =
        std::fs::read_to_string(&path).with_context(|| format!("reading {}", path.display()))?;
    let summary =
        serde_json::from_str(&text).with_context(|| format!("parsing {}", path.display()))?;
    Ok(RecordedRun {
        setup,
        summary,
        seed: s.common.seed,
        particle_friction: s.common.friction.particle,
    })
}

fn read_row(dir: &Path, ranges: &[[f64; 2]]) -> Result<Row> {
    let RecordedRun { setup, summary, .. } = read_run(dir)?;
    // Analysed again, so that runs recorded by older builds are read by today's rules.
    let c = summary.loading_analysis();
    let curve = summary.loading_curve();
    let strength = &setup.strength;
    Ok(Row {
        label: dir
            .file_name()
            .map_or_else(|| dir.display().to_string(), |n| n.to_string_lossy().into()),
        q0_mpa: strength.q0 / 1e6,
        modulus: strength.modulus,
        size_law: size_law_name(&strength.size_law, strength.modulus),
        theory_slope: strength.size_law.compression_slope(strength.modulus),
        distribution: distribution_name(strength.distribution),
        fragments: setup.breakage.mechanism.count(),
        lever: lever_name(setup.breakage.lever),
        comminution_limit_mm: strength.comminution_limit.map(|d| d * 1e3),
        stages: summary.stages.clone(),
        e0: summary.initial_voids_ratio,
        yield_mpa: c.yield_stress.map(|s| s / 1e6),
        fit: c
            .fit_range
            .zip(c.compression_index.zip(c.log_log_slope))
            .map(|(r, (cc, slope))| ([r[0] / 1e6, r[1] / 1e6], cc, slope)),
        range_slopes: ranges.iter().map(|&r| slopes_over(&curve, r)).collect(),
        wall_s: summary.wall_time[0] + summary.wall_time[1],
        complete: summary.complete,
        halted: summary.halted,
    })
}

fn size_law_name(law: &SizeLaw, m: f64) -> String {
    let name = match law {
        SizeLaw::Named(NamedSizeLaw::Volume) => "volume",
        SizeLaw::Named(NamedSizeLaw::Surface) => "surface",
        SizeLaw::Named(NamedSizeLaw::Griffith) => "Griffith",
        SizeLaw::Exponent { .. } => "exponent",
    };
    format!("{name} (b = {:.3})", law.exponent(m))
}

fn lever_name(lever: Lever) -> &'static str {
    match lever {
        Lever::Surface => "surface",
        Lever::MidOverlap => "mid-overlap",
    }
}

fn distribution_name(d: Distribution) -> &'static str {
    match d {
        Distribution::Weibull => "Weibull",
        Distribution::UniformRange => "uniform, fixed range",
        Distribution::UniformCov => "uniform, constant CoV",
        Distribution::Single => "single value",
    }
}

fn opt(v: Option<f64>, digits: usize) -> String {
    v.map_or_else(|| "–".into(), |v| format!("{v:.digits$}"))
}

/// The table, with a C_c and a slope column for each range after the run's own fit.
fn markdown(rows: &[Row], ranges: &[[f64; 2]]) -> String {
    let mut head = String::from(
        "| run | q0 (MPa) | m | size law | distribution | fragments | lever | limit (mm) | last σ (MPa) | e0 | e at last σ | yield (MPa) | yield / q0 | C_c | log–log slope | 1/(2b) | fit range (MPa) |",
    );
    for &[lo, hi] in ranges {
        let _ = write!(
            head,
            " C_c {0}–{1} MPa | slope {0}–{1} MPa |",
            mpa(lo),
            mpa(hi)
        );
    }
    head.push_str(" D at last σ | same-size at last σ | siblings at last σ | N | wall (s) |");
    let columns = head.matches(" |").count();
    let mut s = format!("{head}\n|{}\n", "---|".repeat(columns));
    for r in rows {
        let last = r.stages.last().expect("rows have a stage");
        let _ = writeln!(
            s,
            "| {}{} | {:.1} | {} | {} | {} | {} | {} | {} | {:.0} | {:.3} | {:.3} | {} | {} | {} | {} | {:.3} | {} |{} {} | {:.1} % | {} | {} | {:.0} |",
            r.label,
            match (r.complete, r.halted) {
                (true, _) => "",
                (false, true) => " (halted on its size ratio)",
                (false, false) => " (incomplete)",
            },
            r.q0_mpa,
            r.modulus,
            r.size_law,
            r.distribution,
            r.fragments,
            r.lever,
            opt(r.comminution_limit_mm, 2),
            last.target_stress / 1e6,
            r.e0,
            last.voids_ratio,
            opt(r.yield_mpa, 0),
            opt(r.yield_mpa.map(|y| y / r.q0_mpa), 3),
            opt(r.fit.map(|f| f.1), 3),
            opt(r.fit.map(|f| f.2), 3),
            r.theory_slope,
            r.fit.map_or_else(|| "–".into(), |f| format!("{:.0}–{:.0}", f.0[0], f.0[1])),
            r.range_slopes.iter().fold(String::new(), |mut cells, f| {
                let _ = write!(
                    cells,
                    " {} | {} |",
                    opt(f.map(|f| f.compression_index), 3),
                    opt(f.map(|f| f.log_log_slope), 3)
                );
                cells
            }),
            opt(last.fractal.as_ref().map(|f| f.dimension), 2),
            100.0 * last.same_size_fraction,
            last.sibling_fraction
                .map_or_else(|| "–".into(), |f| format!("{:.1} %", 100.0 * f)),
            last.particles,
            r.wall_s
        );
    }
    s
}

/// The table as CSV; each range adds `compression_index_LO_HI_mpa` and
/// `log_log_slope_LO_HI_mpa` at the end, empty where a run does not cover it.
fn csv(rows: &[Row], ranges: &[[f64; 2]]) -> String {
    let mut s = String::from(
        "run,q0_mpa,modulus,fragments,lever,comminution_limit_mm,last_stress_mpa,e0,e_last,yield_mpa,compression_index,log_log_slope,fractal_dimension,same_size_fraction,particles,wall_s,complete,halted,sibling_fraction,theory_slope",
    );
    for &[lo, hi] in ranges {
        let _ = write!(
            s,
            ",compression_index_{0}_{1}_mpa,log_log_slope_{0}_{1}_mpa",
            mpa(lo),
            mpa(hi)
        );
    }
    s.push('\n');
    let num = |v: Option<f64>| v.map_or_else(String::new, |v| format!("{v}"));
    for r in rows {
        let last = r.stages.last().expect("rows have a stage");
        let _ = write!(
            s,
            "{},{},{},{},{},{},{},{},{},{},{},{},{},{},{},{},{},{},{},{}",
            r.label.replace(',', ";"),
            r.q0_mpa,
            r.modulus,
            r.fragments,
            r.lever,
            num(r.comminution_limit_mm),
            last.target_stress / 1e6,
            r.e0,
            last.voids_ratio,
            num(r.yield_mpa),
            num(r.fit.map(|f| f.1)),
            num(r.fit.map(|f| f.2)),
            num(last.fractal.as_ref().map(|f| f.dimension)),
            last.same_size_fraction,
            last.particles,
            r.wall_s,
            r.complete,
            r.halted,
            num(last.sibling_fraction),
            r.theory_slope
        );
        for f in &r.range_slopes {
            let _ = write!(
                s,
                ",{},{}",
                num(f.map(|f| f.compression_index)),
                num(f.map(|f| f.log_log_slope))
            );
        }
        s.push('\n');
    }
    s
}

#[cfg(feature = "plot")]
fn plots(rows: &[Row], out: &Path) -> Result<()> {
    use rapier_crush::io::{Plot, Series};
    let series = |f: PointOf| -> Vec<Series> {
        rows.iter()
            .map(|r| Series {
                label: r.label.clone(),
                points: r.stages.iter().filter_map(|st| f(r, st)).collect(),
            })
            .collect()
    };
    let figures = [
        (
            "compare_e_log_sigma.svg",
            "Compression lines",
            "vertical stress σ (MPa)",
            "voids ratio e",
            (true, false),
            series(&|_, st| Some((st.vertical_stress / 1e6, st.voids_ratio))),
        ),
        (
            "compare_log_e_log_sigma.svg",
            "Compression lines, double logarithmic",
            "vertical stress σ (MPa)",
            "voids ratio e",
            (true, true),
            series(&|_, st| Some((st.vertical_stress / 1e6, st.voids_ratio))),
        ),
        (
            "compare_e_sigma_over_q0.svg",
            "Compression lines against σ / q0 (Fig. 9)",
            "σ / q0",
            "voids ratio e",
            (true, false),
            series(&|r, st| Some((st.vertical_stress / 1e6 / r.q0_mpa, st.voids_ratio))),
        ),
        (
            "compare_fractal_dimension.svg",
            "Fractal dimension",
            "vertical stress σ (MPa)",
            "D",
            (false, false),
            series(&|_, st| {
                st.fractal
                    .as_ref()
                    .map(|f| (st.vertical_stress / 1e6, f.dimension))
            }),
        ),
        (
            "compare_same_size.svg",
            "Contacts between same-sized particles",
            "vertical stress σ (MPa)",
            "fraction of contacts",
            (false, false),
            series(&|_, st| Some((st.vertical_stress / 1e6, st.same_size_fraction))),
        ),
        (
            "compare_siblings.svg",
            "Contacts between fragments of one parent",
            "vertical stress σ (MPa)",
            "fraction of contacts",
            (false, false),
            series(&|_, st| st.sibling_fraction.map(|f| (st.vertical_stress / 1e6, f))),
        ),
    ];
    for (file, title, x, y, (x_log, y_log), series) in figures {
        Plot {
            title: title.into(),
            x_label: x.into(),
            y_label: y.into(),
            x_log,
            y_log,
            series,
        }
        .write(&out.join(file))?;
    }
    level_plots(rows, out)
}

/// The gradings and contacts of every run at the highest level all of them recorded:
/// N(L ≥ d) on the paper's Fig. 19 axes, and the contacts per particle with equal or
/// larger particles of each size rank beside the paper's ≈ 2 (Section 4).
#[cfg(feature = "plot")]
fn level_plots(rows: &[Row], out: &Path) -> Result<()> {
    use rapier_crush::io::{Plot, Series};
    let common = rows
        .iter()
        .filter_map(|r| r.stages.last())
        .map(|st| st.target_stress)
        .fold(f64::INFINITY, f64::min);
    // A run recorded at other levels than the rest shows its last one below `common`.
    let stages: Vec<(&Row, &Stage)> = rows
        .iter()
        .filter_map(|r| {
            let st = r
                .stages
                .iter()
                .rev()
                .find(|st| st.target_stress <= common * (1.0 + 1e-9))?;
            Some((r, st))
        })
        .collect();
    let label = |r: &Row, st: &Stage| {
        if (st.target_stress / common - 1.0).abs() < 1e-9 {
            r.label.clone()
        } else {
            format!("{} ({} MPa)", r.label, mpa(st.target_stress))
        }
    };
    let at_least = stages
        .iter()
        .map(|&(r, st)| Series {
            label: label(r, st),
            points: st
                .percent_at_least()
                .into_iter()
                .map(|(d, p)| (d * 1e3, p))
                .collect(),
        })
        .collect();
    let mut contacts: Vec<Series> = stages
        .iter()
        .map(|&(r, st)| Series {
            label: label(r, st),
            points: st
                .ranks
                .iter()
                .map(|k| (k.diameter * 1e3, k.mean_equal_or_larger))
                .collect(),
        })
        .collect();
    let sizes = || {
        stages
            .iter()
            .flat_map(|(_, st)| &st.ranks)
            .map(|k| k.diameter * 1e3)
    };
    let (lo, hi) = (
        sizes().fold(f64::INFINITY, f64::min),
        sizes().fold(0.0, f64::max),
    );
    if lo < hi {
        contacts.push(Series {
            label: "paper: ≈ 2".into(),
            points: vec![(lo, 2.0), (hi, 2.0)],
        });
    }
    let at = mpa(common);
    let figures = [
        (
            "compare_number_at_least.svg",
            format!("N(L ≥ d) at {at} MPa (Fig. 19)"),
            "percent by number ≥ d",
            (true, true),
            at_least,
        ),
        (
            "compare_rank_contacts.svg",
            format!("Contacts with equal or larger particles at {at} MPa"),
            "contacts per particle",
            (true, false),
            contacts,
        ),
    ];
    for (file, title, y, (x_log, y_log), series) in figures {
        Plot {
            title,
            x_label: "particle size d (mm)".into(),
            y_label: y.into(),
            x_log,
            y_log,
            series,
        }
        .write(&out.join(file))?;
    }
    Ok(())
}
