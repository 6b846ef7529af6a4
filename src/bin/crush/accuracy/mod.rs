//! `crush accuracy`: a work-precision report — error against wall time — for the
//! settings a user chooses, written as `accuracy.csv`, `accuracy.md` and
//! `accuracy.svg` (log–log, with the `plot` feature) in the output directory.
//!
//! * (a) `impact`: a glass sphere (r = 10 mm) on a rigid plane at 1 m/s, for each
//!   solver variant and time-step safety factor; the error is the largest relative
//!   error of the contact duration, peak overlap and peak force against Hertz theory.
//! * (b) `oedometer`: one prepared packing of 100 quartz grains loaded elastically to
//!   1 MPa in four levels by the platen servo, for each safety factor, with density
//!   scaling and with lighter damping; the error is the largest |e − e_ref| over the
//!   levels against the same packing loaded at 0.025 T_R.
//!
//! * (c) `crushing`: a crushing oedometer (150 grains to 5 MPa; `--short`: 100 to
//!   6 MPa) for each protocol on the same seeds, against a strict-protocol reference; see [`crushing`].

use anyhow::{Context, Result};
use clap::Args;
use rand::SeedableRng;
use rapier_crush::contact_law::hertz::HertzImpact;
use rapier_crush::material::EffectiveModuli;
use rapier_crush::rapier::ContactMode;
use rapier_crush::scenario::{ImpactSetup, Scenario};
use rapier_crush::scene::{
    platen_height, prepare_oedometer, run_impact, run_impact_rapier, PlatenServo,
};
use rapier_crush::{
    Damping, DemConfig, DemSolver, Material, Sphere, TimeStep, Vector, Wall, WallMaterial,
    WallShape,
};
use std::fmt::Write as _;
use std::path::PathBuf;
use std::time::Instant;

mod crushing;

/// Options of `crush accuracy`.
#[derive(Args)]
pub struct AccuracyArgs {
    /// Output directory.
    #[arg(long, default_value = "runs/accuracy")]
    pub out: PathBuf,
    /// A short version (fewer settings), as run by the test suite.
    #[arg(long)]
    pub short: bool,
    /// Seeds per protocol of the crushing case (c) (default 6, or 3 with `--short`).
    #[arg(long)]
    pub seeds: Option<u64>,
    /// Run nothing: rewrite `accuracy.md` and the plots from the `accuracy.csv` in the
    /// output directory.
    #[arg(long)]
    pub replot: bool,
    /// Worker threads (default: all cores). The wall times are those of runs stepped
    /// inside this pool, as `crush run` steps them.
    #[arg(long)]
    pub threads: Option<usize>,
    /// Step the crushing case's runs side by side, one per worker thread, instead of
    /// one after another. The results are the same; the wall time of the whole report
    /// falls by up to the number of threads, since this case's runs, of at most a few
    /// thousand grains, step mostly on one thread each; each run's own time then
    /// includes its share of the memory and caches it competes for.
    #[arg(long)]
    pub concurrent_runs: bool,
}

/// One measured setting.
struct Point {
    case: String,
    variant: String,
    setting: String,
    error: f64,
    /// Median wall time of one run (s).
    wall_s: f64,
    /// For stochastic cases: the reference's seed-to-seed standard deviation and the
    /// noise of the comparison (two standard errors of the difference of the means).
    spread: Option<(f64, f64)>,
}

impl Point {
    /// Whether the error can be told apart from the seeds' scatter.
    fn verdict(&self) -> &'static str {
        match self.spread {
            None => "",
            Some(_) if self.error.is_nan() => "not measured",
            Some((_, noise)) if self.error <= noise => "below scatter",
            Some(_) => "resolved",
        }
    }
}

/// Runs the report (or, with `--replot`, reads it back) and writes its files.
pub fn run(args: &AccuracyArgs) -> Result<()> {
    std::fs::create_dir_all(&args.out)
        .with_context(|| format!("creating {}", args.out.display()))?;
    let points = if args.replot {
        read_csv(&args.out.join("accuracy.csv"))?
    } else {
        let mut points = impacts(args.short)?;
        points.extend(oedometer(args.short)?);
        let seeds = args.seeds.unwrap_or(if args.short { 3 } else { 6 });
        points.extend(crushing::crushing(
            args.short,
            seeds,
            args.concurrent_runs,
            &args.out,
        )?);
        write_csv(&args.out, &points)?;
        points
    };
    write_markdown(&args.out, &points)?;
    #[cfg(feature = "plot")]
    write_plot(&args.out, &points)?;
    println!("accuracy report in {}", args.out.display());
    Ok(())
}

/// Median wall time (s) of `repeats` runs of `f`, and its last result.
fn timed<T>(repeats: usize, mut f: impl FnMut() -> Result<T>) -> Result<(T, f64)> {
    let mut times = Vec::with_capacity(repeats);
    let mut last = None;
    for _ in 0..repeats {
        let start = Instant::now();
        last = Some(f()?);
        times.push(start.elapsed().as_secs_f64());
    }
    let value = last.context("no repetition ran")?;
    Ok((value, median(times)))
}

/// The median of at least one value (the upper one of an even count).
fn median(mut values: Vec<f64>) -> f64 {
    values.sort_by(f64::total_cmp);
    values[values.len() / 2]
}

fn impacts(short: bool) -> Result<Vec<Point>> {
    let glass = Material::from_young(4.8e10, 0.2, 2800.0);
    let (r, v): (f64, f64) = (0.01, 1.0);
    let m = glass.sphere_mass(r);
    let theory = HertzImpact::new(
        m,
        r,
        EffectiveModuli::with_wall(&glass, &WallMaterial::Rigid).young,
        v,
    );
    let setup = ImpactSetup {
        materials: vec![glass],
        spheres: vec![Sphere {
            velocity: Vector::new(0.0, 0.0, -v),
            ..Sphere::at_rest(Vector::new(0.0, 0.0, r + 1e-7), r, 0)
        }],
        walls: vec![Wall::new(WallShape::Plane {
            point: Vector::zeros(),
            normal: Vector::z(),
        })],
        duration: 1.5 * theory.duration,
    };
    let safeties: &[f64] = if short {
        &[0.4, 0.1]
    } else {
        &[0.8, 0.4, 0.2, 0.1, 0.05, 0.025]
    };
    let mut out = Vec::new();
    for (variant, mode) in [
        ("dem", None),
        ("rapier-hertz", Some(ContactMode::Hertz)),
        ("rapier-native", Some(ContactMode::Native)),
    ] {
        for &s in safeties {
            let config = DemConfig::default().with_time_step(TimeStep::Safety(s));
            let (summary, wall_s) = timed(5, || {
                Ok(match mode {
                    None => run_impact(&setup, config)?,
                    Some(mode) => run_impact_rapier(&setup, config, mode)?,
                })
            })?;
            let error = summary.contacts.first().map_or(f64::INFINITY, |c| {
                [
                    c.duration / theory.duration,
                    c.max_overlap / theory.max_overlap,
                    c.max_normal_force / theory.max_force,
                ]
                .iter()
                .map(|x| (x - 1.0).abs())
                .fold(0.0, f64::max)
            });
            out.push(Point {
                case: "impact".into(),
                variant: variant.into(),
                setting: format!("safety {s}"),
                error,
                wall_s,
                spread: None,
            });
        }
    }
    Ok(out)
}

/// The elastic oedometer of case (b): 100 quartz grains in a 12 mm cell.
const ELASTIC_OEDOMETER: &str = r#"{
  "kind": "oedometer", "seed": 3,
  "materials": { "quartz": { "shear_modulus": 28.0e9, "poisson_ratio": 0.25, "density": 2650.0 } },
  "friction": { "particle": 0.5, "wall": 0.0 },
  "damping": { "model": "local", "alpha": 0.7 },
  "oedometer": { "diameter": 0.012, "height": 0.008 },
  "sample": { "count": 100, "diameter": 0.002, "initial_voids_ratio": 0.85 },
  "strength": { "distribution": "single", "modulus": 3.3, "q0": 1.0e12, "reference_diameter": 0.002, "size_law": "volume", "comminution_limit": null },
  "breakage": { "criterion": "octahedral_shear", "fragments": 2, "interval": 0.003 },
  "loading": { "increment": 0.25e6, "max_stress": 1.0e6, "max_platen_speed": 0.1, "unload": false }
}"#;

fn oedometer(short: bool) -> Result<Vec<Point>> {
    let s = Scenario::from_json(ELASTIC_OEDOMETER)?;
    let setup = s.oedometer_setup()?;
    let base = s.common.dem_config();
    let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(3);
    let prepared = prepare_oedometer(&setup, base, 0.0, 2.5e3, &mut rng)?;
    let (packing, area) = (prepared.dem, prepared.area);
    let targets = [0.25e6, 0.5e6, 0.75e6, 1.0e6];
    let reference = load(
        &packing,
        base.with_time_step(TimeStep::Safety(0.025)),
        area,
        &targets,
    )?;
    let safety = |s: f64| base.with_time_step(TimeStep::Safety(s));
    let mut settings: Vec<(&str, String, DemConfig)> = if short {
        vec![
            ("dem", "safety 0.4".into(), safety(0.4)),
            ("dem", "safety 0.1".into(), safety(0.1)),
        ]
    } else {
        [0.8, 0.4, 0.2, 0.1, 0.05]
            .iter()
            .map(|&s| ("dem", format!("safety {s}"), safety(s)))
            .collect()
    };
    if !short {
        for target in [4e-7, 8e-7] {
            settings.push((
                "dem",
                format!("density scaling to {target:e} s"),
                base.with_density_scaling(target),
            ));
        }
        settings.push((
            "dem",
            "local damping 0.3".into(),
            base.with_damping(Damping::Local { alpha: 0.3 }),
        ));
    }
    let mut out = Vec::new();
    for (variant, setting, config) in settings {
        let (levels, wall_s) = timed(1, || load(&packing, config, area, &targets))?;
        let error = levels
            .iter()
            .zip(&reference)
            .map(|(a, b)| (a - b).abs())
            .fold(0.0, f64::max);
        out.push(Point {
            case: "oedometer".into(),
            variant: variant.into(),
            setting,
            error,
            wall_s,
            spread: None,
        });
    }
    Ok(out)
}

/// Loads a copy of `packing` with `config` to each target stress (Pa) and returns the
/// voids ratio at each, once the stress holds within 0.5 % with the platen at rest.
fn load(packing: &DemSolver, config: DemConfig, area: f64, targets: &[f64]) -> Result<Vec<f64>> {
    let platen = 2;
    let mut dem = packing.clone();
    dem.set_config(config);
    let solid = dem.particles().solid_volume();
    let mut servo = PlatenServo::new(0.1, 0.05e6);
    let mut out = Vec::new();
    for &target in targets {
        let mut held = false;
        for k in 0..4_000_000u64 {
            let stress = dem.walls()[platen].force.z / area;
            servo.update(&mut dem, platen, stress, target);
            dem.step();
            dem.enforce_stability().map_err(anyhow::Error::msg)?;
            if k % 1000 == 999
                && (stress / target - 1.0).abs() < 0.005
                && servo.speed.abs() < 0.01 * servo.max_speed
            {
                held = true;
                break;
            }
        }
        anyhow::ensure!(held, "the elastic oedometer did not hold {target:e} Pa");
        dem.check_finite().map_err(anyhow::Error::msg)?;
        out.push(rapier_crush::analysis::voids_ratio(
            area,
            platen_height(&dem, platen),
            solid,
        ));
    }
    Ok(out)
}

fn write_csv(dir: &std::path::Path, points: &[Point]) -> Result<()> {
    let mut text = String::from("case,variant,setting,error,wall_s,scatter,noise,verdict\n");
    for p in points {
        for label in [&p.case, &p.variant, &p.setting] {
            anyhow::ensure!(
                !label.contains(','),
                "a report label has a comma: {label:?}"
            );
        }
        let (scatter, noise) = p.spread.map_or((String::new(), String::new()), |(s, n)| {
            (format!("{s:e}"), format!("{n:e}"))
        });
        writeln!(
            text,
            "{},{},{},{:e},{:e},{scatter},{noise},{}",
            p.case,
            p.variant,
            p.setting,
            p.error,
            p.wall_s,
            p.verdict()
        )?;
    }
    let path = dir.join("accuracy.csv");
    std::fs::write(&path, text).with_context(|| format!("writing {}", path.display()))
}

/// The points of an `accuracy.csv` written by [`write_csv`].
fn read_csv(path: &std::path::Path) -> Result<Vec<Point>> {
    let text =
        std::fs::read_to_string(path).with_context(|| format!("reading {}", path.display()))?;
    let number = |s: &str, line: usize| -> Result<f64> {
        s.parse()
            .with_context(|| format!("{}: line {line}: {s:?} is not a number", path.display()))
    };
    let mut points = Vec::new();
    for (k, line) in text.lines().enumerate().skip(1) {
        let f: Vec<&str> = line.split(',').collect();
        let [case, variant, setting, error, wall_s, scatter, noise, _verdict] = f[..] else {
            anyhow::bail!(
                "{}: line {} has {} fields, not 8",
                path.display(),
                k + 1,
                f.len()
            );
        };
        let spread = match (scatter, noise) {
            ("", "") => None,
            _ => Some((number(scatter, k + 1)?, number(noise, k + 1)?)),
        };
        points.push(Point {
            case: case.into(),
            variant: variant.into(),
            setting: setting.into(),
            error: number(error, k + 1)?,
            wall_s: number(wall_s, k + 1)?,
            spread,
        });
    }
    Ok(points)
}

fn write_markdown(dir: &std::path::Path, points: &[Point]) -> Result<()> {
    let mut text = String::from(
        "# Work-precision report\n\n(a) impact: largest relative error of duration, peak overlap and peak force against Hertz theory. (b) oedometer: largest |e − e_ref| over four levels to 1 MPa against 0.025 T_R. Wall time: median of 5 runs for (a), one run for (b).\n\n| case | variant | setting | error | wall time (s) |\n|---|---|---|---|---|\n",
    );
    for p in points.iter().filter(|p| p.spread.is_none()) {
        writeln!(
            text,
            "| {} | {} | {} | {:.2e} | {:.3e} |",
            p.case, p.variant, p.setting, p.error, p.wall_s
        )?;
    }
    text.push_str(
        "\n(c) crushing: |mean − mean of the strict reference| over the seeds, of the compression index, the yield stress (MPa) and the percent passing at the sieve where the final gradings differ most (percentage points); rows marked \"vs dem\" compare rapier-hertz with dem under the same protocol and seeds. Scatter: the reference's seed-to-seed standard deviation. Noise: two standard errors of the difference of the means; an error below it is reported as below scatter. Wall time: median of one run.\n\n| measure | variant | setting | error | scatter | noise | verdict | wall time (s) |\n|---|---|---|---|---|---|---|---|\n",
    );
    for p in points.iter().filter(|p| p.spread.is_some()) {
        let (scatter, noise) = p.spread.unwrap_or((f64::NAN, f64::NAN));
        writeln!(
            text,
            "| {} | {} | {} | {:.3} | {:.3} | {:.3} | {} | {:.1} |",
            p.case,
            p.variant,
            p.setting,
            p.error,
            scatter,
            noise,
            p.verdict(),
            p.wall_s
        )?;
    }
    let path = dir.join("accuracy.md");
    std::fs::write(&path, text).with_context(|| format!("writing {}", path.display()))
}

/// `accuracy.svg` (cases a and b): error against wall time, one line per case and
/// variant; `accuracy_crushing.svg` (case c): error over noise against wall time, one
/// line per measure through the protocols in order of cost — below 1 an error cannot be
/// told from the seeds' scatter.
#[cfg(feature = "plot")]
fn write_plot(dir: &std::path::Path, points: &[Point]) -> Result<()> {
    use rapier_crush::io::{Plot, Series};
    let (stochastic, exact): (Vec<&Point>, Vec<&Point>) =
        points.iter().partition(|p| p.spread.is_some());
    // Errors of exactly zero cannot sit on a log axis.
    let series = grouped(
        &exact,
        |p| Some((p.wall_s, p.error.max(1e-16))),
        |p| format!("{}: {}", p.case, p.variant),
    );
    Plot {
        title: "Error against wall time".into(),
        x_label: "wall time (s)".into(),
        y_label: "error".into(),
        x_log: true,
        y_log: true,
        series,
    }
    .write(&dir.join("accuracy.svg"))?;
    if stochastic.is_empty() {
        return Ok(());
    }
    let mut series = grouped(
        &stochastic,
        |p| {
            let (_, noise) = p.spread?;
            let ratio = p.error / noise;
            ratio.is_finite().then_some((p.wall_s, ratio))
        },
        |p| p.case.trim_start_matches("crushing ").to_string(),
    );
    let (lo, hi) = stochastic
        .iter()
        .map(|p| p.wall_s)
        .fold((f64::INFINITY, 0.0_f64), |(lo, hi), t| {
            (lo.min(t), hi.max(t))
        });
    series.push(Series {
        label: "noise (2 standard errors)".into(),
        points: vec![(lo, 1.0), (hi, 1.0)],
    });
    Plot {
        title: "Crushing oedometer: error of the seed means against the reference".into(),
        x_label: "median wall time of one run (s)".into(),
        y_label: "error / noise".into(),
        x_log: true,
        y_log: false,
        series,
    }
    .write(&dir.join("accuracy_crushing.svg"))?;
    Ok(())
}

/// One series per label, its points in order of x.
#[cfg(feature = "plot")]
fn grouped(
    points: &[&Point],
    xy: impl Fn(&Point) -> Option<(f64, f64)>,
    label: impl Fn(&Point) -> String,
) -> Vec<rapier_crush::io::Series> {
    let mut series: Vec<rapier_crush::io::Series> = Vec::new();
    for p in points {
        let Some(point) = xy(p) else { continue };
        let label = label(p);
        match series.iter_mut().find(|s| s.label == label) {
            Some(s) => s.points.push(point),
            None => series.push(rapier_crush::io::Series {
                label,
                points: vec![point],
            }),
        }
    }
    for s in &mut series {
        s.points.sort_by(|a, b| a.0.total_cmp(&b.0));
    }
    series
}
