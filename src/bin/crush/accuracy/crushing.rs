//! Case (c) of `crush accuracy`: a crushing oedometer against a strict-protocol
//! reference. Crushing is stochastic, so every protocol runs on the same seeds and each
//! error — of the compression index, the yield stress and the final grading — is set
//! beside the seed-to-seed scatter of the reference and the noise of comparing two
//! ensemble means. The run directories are kept under `OUT/crushing/`.

use super::Point;
use anyhow::{Context, Result};
use rapier_crush::scenario::{OedometerSetup, Scenario};
use rapier_crush::scene::{run_oedometer_rapier, OedometerRun};
use rapier_crush::{Damping, DemConfig};
use std::path::Path;
use std::sync::atomic::{AtomicUsize, Ordering};
use std::sync::Mutex;
use std::time::Instant;

/// The crushing oedometer: 150 quartz grains of 2 mm in a 15 mm cell, weaker than
/// silica sand (q0 = 14 MPa, m = 3.3) so that they yield near 3 MPa, loaded in
/// 0.5 MPa steps to 5 MPa with the paper's protocol scaled to the small cell (breakage
/// every 1 ms instead of 3 ms) and density scaling to 2.1e-7 s. The short report loads
/// 100 grains to 6 MPa.
const CRUSHING_OEDOMETER: &str = r#"{
  "kind": "oedometer", "seed": 1,
  "materials": { "quartz": { "shear_modulus": 28.0e9, "poisson_ratio": 0.25, "density": 2650.0 } },
  "friction": { "particle": 0.5, "wall": 0.0 },
  "damping": { "model": "local", "alpha": 0.7 },
  "time_step": { "safety": 0.2, "density_scaling": { "target_dt": 2.1e-7 } },
  "oedometer": { "diameter": 0.015, "height": 0.010 },
  "sample": { "count": 150, "diameter": 0.002, "initial_voids_ratio": 0.85 },
  "strength": { "distribution": "weibull", "modulus": 3.3, "q0": 14.0e6, "reference_diameter": 0.002, "size_law": "volume", "comminution_limit": null },
  "breakage": { "criterion": "octahedral_shear", "fragments": 2, "interval": 0.001 },
  "loading": { "increment": 0.5e6, "max_stress": 5.0e6, "max_platen_speed": 0.1, "unload": false }
}"#;

/// Which pipeline loads the sample.
#[derive(Clone, Copy, PartialEq)]
enum Variant {
    Dem,
    RapierHertz,
}

impl Variant {
    fn name(self) -> &'static str {
        match self {
            Variant::Dem => "dem",
            Variant::RapierHertz => "rapier-hertz",
        }
    }
}

/// One protocol: a solver and the settings it loads the sample with. Every protocol
/// loads, for a given seed, the same packing, prepared with the scenario's settings.
struct Protocol {
    variant: Variant,
    setting: String,
    /// Settings of the preparation (the scenario's).
    prepare: DemConfig,
    /// Settings of the loading.
    config: DemConfig,
    setup: OedometerSetup,
    wall_friction: f64,
}

/// What one seed's run measured.
struct Outcome {
    /// Compression index over the post-yield range, if there were three such levels.
    compression_index: Option<f64>,
    /// Yield stress (Pa), if the sample yielded.
    yield_stress: Option<f64>,
    /// Percent passing (by mass) at the last level, on the scenario's sieves.
    grading: Vec<f64>,
    /// Wall time of the run, preparation included (s).
    wall_s: f64,
}

/// The protocols of the report: the strict reference first, then the default
/// protocol with each solver, then one setting changed at a time (the full report
/// only).
fn protocols(short: bool) -> Result<Vec<Protocol>> {
    let s = Scenario::from_json(CRUSHING_OEDOMETER)?;
    let mut setup = s.oedometer_setup()?;
    if short {
        // Two thirds of the grains: about a quarter of the fragments, for CI. They
        // yield at 3.0–4.5 MPa (session 43, nine runs), and C_c needs three levels past
        // yield, so they are loaded two levels further than the full case.
        setup.sample.count = 100;
        setup.loading.max_stress += 2.0 * setup.loading.increment;
    }
    let config = s.common.dem_config();
    let wall_friction = s.common.friction.wall;
    let protocol = |variant, setting: &str, config: DemConfig, setup: OedometerSetup| Protocol {
        variant,
        setting: setting.into(),
        prepare: s.common.dem_config(),
        config,
        setup,
        wall_friction,
    };
    let with = |f: &dyn Fn(&mut OedometerSetup)| {
        let mut changed = setup.clone();
        f(&mut changed);
        changed
    };
    let interval = setup.breakage.interval;
    // Half the step, twice the interval, a tighter stress tolerance: each is a
    // setting the user can pay for, and together they bound what the defaults miss.
    let strict = protocol(
        Variant::Dem,
        "reference",
        config.with_density_scaling(1.05e-7),
        with(&|s| {
            s.breakage.interval = 2.0 * interval;
            s.loading.stress_tolerance = 0.002;
        }),
    );
    let mut out = vec![
        strict,
        protocol(Variant::Dem, "default", config, setup.clone()),
        protocol(Variant::RapierHertz, "default", config, setup.clone()),
    ];
    if short {
        return Ok(out);
    }
    out.extend([
        protocol(
            Variant::Dem,
            "density scaling to 4.2e-7 s",
            config.with_density_scaling(4.2e-7),
            setup.clone(),
        ),
        protocol(
            Variant::Dem,
            "breakage interval 0.5 ms",
            config,
            with(&|s| s.breakage.interval = 0.5 * interval),
        ),
        protocol(
            Variant::Dem,
            "breakage interval 0.25 ms",
            config,
            with(&|s| s.breakage.interval = 0.25 * interval),
        ),
        protocol(
            Variant::Dem,
            "stress tolerance 0.02",
            config,
            with(&|s| s.loading.stress_tolerance = 0.02),
        ),
        protocol(
            Variant::Dem,
            "stress tolerance 0.05",
            config,
            with(&|s| s.loading.stress_tolerance = 0.05),
        ),
        protocol(
            Variant::Dem,
            "local damping 0.3",
            config.with_damping(Damping::Local { alpha: 0.3 }),
            setup.clone(),
        ),
    ]);
    Ok(out)
}

/// Runs one protocol on one seed, keeping its run directory.
fn run_seed(p: &Protocol, seed: u64, dir: &Path) -> Result<Outcome> {
    std::fs::create_dir_all(dir).with_context(|| format!("creating {}", dir.display()))?;
    let start = Instant::now();
    let summary = match p.variant {
        Variant::Dem => {
            let mut run = OedometerRun::prepare(&p.setup, p.prepare, p.wall_friction, seed, false)?;
            run.set_config(p.config);
            run.run(dir, None, false)?.clone()
        }
        Variant::RapierHertz => {
            // The rapier scene prepares with its loading settings: only the scenario's.
            anyhow::ensure!(
                p.config == p.prepare,
                "rapier-hertz protocols keep the scenario's settings"
            );
            run_oedometer_rapier(&p.setup, p.config, p.wall_friction, seed, dir, false)?
        }
    };
    let wall_s = start.elapsed().as_secs_f64();
    Ok(Outcome {
        compression_index: summary.compression.compression_index,
        yield_stress: summary.compression.yield_stress,
        grading: last_grading(&dir.join("psd.csv"))?,
        wall_s,
    })
}

/// The percent passing of the last level in a run's `psd.csv` (rows of one level are
/// consecutive and share their vertical stress).
fn last_grading(path: &Path) -> Result<Vec<f64>> {
    let text =
        std::fs::read_to_string(path).with_context(|| format!("reading {}", path.display()))?;
    let mut level = f64::NAN;
    let mut passing = Vec::new();
    for (k, line) in text.lines().enumerate().skip(1) {
        let fields: Vec<f64> = line
            .split(',')
            .map(str::parse)
            .collect::<Result<_, _>>()
            .with_context(|| format!("{}: line {}", path.display(), k + 1))?;
        let [stress, _size, percent] = fields[..] else {
            anyhow::bail!("{}: line {} has not three fields", path.display(), k + 1);
        };
        if stress != level {
            level = stress;
            passing.clear();
        }
        passing.push(percent);
    }
    anyhow::ensure!(!passing.is_empty(), "{} has no levels", path.display());
    Ok(passing)
}

/// Mean and sample standard deviation of at least two values.
fn mean_sd(x: &[f64]) -> (f64, f64) {
    let n = x.len() as f64;
    let mean = x.iter().sum::<f64>() / n;
    let var = x.iter().map(|v| (v - mean).powi(2)).sum::<f64>() / (n - 1.0);
    (mean, var.sqrt())
}

/// How far an ensemble's mean of one measure lies from the reference's mean.
struct Comparison {
    error: f64,
    /// Seed-to-seed standard deviation of the reference.
    scatter: f64,
    /// Two standard errors of the difference of the two means: an error below this
    /// cannot be told apart from the seeds' scatter.
    noise: f64,
}

/// `None` unless both ensembles have at least two values: one seed has no scatter.
fn compare(values: &[f64], reference: &[f64]) -> Option<Comparison> {
    if values.len() < 2 || reference.len() < 2 {
        return None;
    }
    let ((m, s), (m_ref, s_ref)) = (mean_sd(values), mean_sd(reference));
    let se = (s * s / values.len() as f64 + s_ref * s_ref / reference.len() as f64).sqrt();
    Some(Comparison {
        error: (m - m_ref).abs(),
        scatter: s_ref,
        noise: 2.0 * se,
    })
}

/// The grading comparison at the sieve where the mean curves differ most
/// (percentage points).
fn compare_gradings(runs: &[Outcome], reference: &[Outcome]) -> Option<Comparison> {
    let sieves = reference.first()?.grading.len();
    (0..sieves)
        .filter_map(|k| {
            let at = |o: &[Outcome]| -> Vec<f64> { o.iter().map(|r| r.grading[k]).collect() };
            compare(&at(runs), &at(reference))
        })
        .max_by(|a, b| a.error.total_cmp(&b.error))
}

/// Median wall time (s) of an ensemble's runs.
fn median_wall(runs: &[Outcome]) -> f64 {
    super::median(runs.iter().map(|r| r.wall_s).collect())
}

/// The points of one ensemble against another: one per measure.
fn points(case_suffix: &str, p: &Protocol, runs: &[Outcome], reference: &[Outcome]) -> Vec<Point> {
    let cc = |o: &[Outcome]| -> Vec<f64> { o.iter().filter_map(|r| r.compression_index).collect() };
    // MPa, as the paper quotes stresses.
    let yield_mpa = |o: &[Outcome]| -> Vec<f64> {
        o.iter()
            .filter_map(|r| r.yield_stress)
            .map(|s| s / 1e6)
            .collect()
    };
    let wall_s = median_wall(runs);
    [
        ("Cc", compare(&cc(runs), &cc(reference))),
        (
            "yield MPa",
            compare(&yield_mpa(runs), &yield_mpa(reference)),
        ),
        ("grading %", compare_gradings(runs, reference)),
    ]
    .into_iter()
    .map(|(measure, c)| {
        let c = c.unwrap_or(Comparison {
            error: f64::NAN,
            scatter: f64::NAN,
            noise: f64::NAN,
        });
        Point {
            case: format!("crushing {measure}{case_suffix}"),
            variant: p.variant.name().into(),
            setting: p.setting.clone(),
            error: c.error,
            wall_s,
            spread: Some((c.scatter, c.noise)),
        }
    })
    .collect()
}

/// A protocol's directory name: its variant and setting, with every character other
/// than an ASCII letter, digit or '.' made '_'.
fn slug(p: &Protocol) -> String {
    format!("{} {}", p.variant.name(), p.setting)
        .chars()
        .map(|c| {
            if c.is_ascii_alphanumeric() || c == '.' {
                c
            } else {
                '_'
            }
        })
        .collect()
}

/// Runs `f` on every job, on all workers of the current rayon pool at once: each worker
/// takes the next job of `order` as soon as it has finished its last, and none is
/// started once one has failed. The results come back in job order; the error is the
/// first failure in job order.
fn side_by_side<J: Sync, T: Send>(
    jobs: &[J],
    order: &[usize],
    f: impl Fn(&J) -> Result<T> + Sync,
) -> Result<Vec<T>> {
    let next = AtomicUsize::new(0);
    let slots: Vec<Mutex<Option<Result<T>>>> = jobs.iter().map(|_| Mutex::new(None)).collect();
    rayon::scope(|s| {
        for _ in 0..rayon::current_num_threads() {
            s.spawn(|_| {
                while let Some(&k) = order.get(next.fetch_add(1, Ordering::Relaxed)) {
                    let result = f(&jobs[k]);
                    if result.is_err() {
                        next.store(order.len(), Ordering::Relaxed);
                    }
                    *slots[k].lock().unwrap_or_else(|e| e.into_inner()) = Some(result);
                }
            });
        }
    });
    let mut results = Vec::with_capacity(jobs.len());
    let mut skipped = None;
    for (k, slot) in slots.into_iter().enumerate() {
        match slot.into_inner().unwrap_or_else(|e| e.into_inner()) {
            Some(result) => results.push(result?),
            None => skipped = skipped.or(Some(k)),
        }
    }
    match skipped {
        Some(k) => anyhow::bail!("job {k} of the crushing case never ran"),
        None => Ok(results),
    }
}

/// Runs case (c) — every protocol on seeds 1..=`seeds` — and returns its points: each
/// protocol against the strict reference, and `rapier-hertz` against `dem` with the
/// same protocol and seeds. With `concurrent`, the runs step side by side, one per
/// worker thread of the pool this is called in, instead of one after another; each run
/// gives the same results either way.
pub(super) fn crushing(
    short: bool,
    seeds: u64,
    concurrent: bool,
    out: &Path,
) -> Result<Vec<Point>> {
    anyhow::ensure!(
        seeds >= 2,
        "--seeds must be at least 2 to measure a scatter, not {seeds}"
    );
    let protocols = protocols(short)?;
    let jobs: Vec<(&Protocol, u64)> = protocols
        .iter()
        .flat_map(|p| (1..=seeds).map(move |seed| (p, seed)))
        .collect();
    let run = |&(p, seed): &(&Protocol, u64)| {
        let dir = out
            .join("crushing")
            .join(slug(p))
            .join(format!("seed{seed}"));
        let outcome = run_seed(p, seed, &dir)?;
        eprintln!(
            "crushing: {} {}, seed {seed}: {:.1} s",
            p.variant.name(),
            p.setting,
            outcome.wall_s
        );
        Ok(outcome)
    };
    let outcomes: Vec<Outcome> = if concurrent {
        // rapier-hertz's runs cost several of dem's: started first, they do not leave
        // one worker finishing the longest run alone at the end.
        let mut order: Vec<usize> = (0..jobs.len()).collect();
        order.sort_by_key(|&k| jobs[k].0.variant != Variant::RapierHertz);
        side_by_side(&jobs, &order, run)?
    } else {
        jobs.iter().map(run).collect::<Result<_>>()?
    };
    let ensembles: Vec<&[Outcome]> = outcomes.chunks(seeds as usize).collect();
    for (p, runs) in protocols.iter().zip(&ensembles) {
        eprintln!(
            "crushing: {} {}: {} seeds, median {:.1} s",
            p.variant.name(),
            p.setting,
            seeds,
            median_wall(runs)
        );
    }
    let reference = ensembles[0];
    let mut out: Vec<Point> = protocols
        .iter()
        .zip(&ensembles)
        .skip(1)
        .flat_map(|(p, runs)| points("", p, runs, reference))
        .collect();
    let default_dem = protocols
        .iter()
        .position(|p| p.variant == Variant::Dem && p.setting == "default");
    let hertz = protocols
        .iter()
        .position(|p| p.variant == Variant::RapierHertz);
    if let (Some(d), Some(h)) = (default_dem, hertz) {
        out.extend(points(" vs dem", &protocols[h], ensembles[h], ensembles[d]));
    }
    Ok(out)
}

#[cfg(test)]
mod tests {
    use super::side_by_side;

    fn pool() -> rayon::ThreadPool {
        rayon::ThreadPoolBuilder::new()
            .num_threads(2)
            .build()
            .expect("a two-thread pool")
    }

    #[test]
    fn side_by_side_returns_every_result_in_job_order_whatever_the_order_run() {
        let jobs: Vec<u64> = (0..9).collect();
        let order: Vec<usize> = (0..9).rev().collect();
        let out = pool().install(|| side_by_side(&jobs, &order, |&j| Ok(j * j)));
        assert_eq!(
            out.expect("no job fails"),
            jobs.iter().map(|j| j * j).collect::<Vec<_>>()
        );
    }

    #[test]
    fn side_by_side_reports_the_failure_not_the_jobs_it_kept_from_running() {
        let jobs: Vec<u64> = (0..9).collect();
        let order: Vec<usize> = (0..9).collect();
        let out = pool().install(|| {
            side_by_side(&jobs, &order, |&j| {
                anyhow::ensure!(j != 3, "job 3 fails");
                Ok(j)
            })
        });
        let err = out.expect_err("job 3 fails").to_string();
        assert_eq!(err, "job 3 fails");
    }

    #[test]
    fn side_by_side_says_which_job_no_order_named() {
        let jobs: Vec<u64> = (0..3).collect();
        let out = pool().install(|| side_by_side(&jobs, &[0, 2], |&j| Ok(j)));
        let err = out.expect_err("job 1 is not in the order").to_string();
        assert!(err.contains("job 1"), "{err}");
    }
}
