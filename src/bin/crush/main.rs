//! `crush`: run, validate and benchmark rapier-crush scenarios (`contract.md`).

mod accuracy;
mod bench;
mod compare;
mod ensemble;

use anyhow::{Context, Result};
use clap::{Parser, Subcommand};
use rapier_crush::io::{create_run_dir, write_json};
use rapier_crush::rapier::ContactMode;
use rapier_crush::scenario::{Kind, NeighborSpec, Scenario, SolverKind};
use rapier_crush::scene::{
    run_impact, run_impact_rapier, run_single_particle, run_single_particle_rapier,
    OedometerRapierRun, OedometerRun, OedometerSummary, SceneError, RAPIER_CHECKPOINT_FILE,
};
use std::path::{Path, PathBuf};
use std::process::ExitCode;
use std::sync::atomic::AtomicBool;
use std::sync::Arc;

/// The exit status of a run stopped by a signal after writing its checkpoint (128 +
/// SIGINT, as a shell reports a Ctrl-C).
const INTERRUPTED_STATUS: u8 = 130;

#[derive(Parser)]
#[command(
    name = "crush",
    version,
    about = "Crushable granular DEM (McDowell & de Bono 2013)"
)]
struct Cli {
    #[command(subcommand)]
    command: Command,
}

#[derive(Subcommand)]
enum Command {
    /// Run a scenario file; results go to DIR (default `runs/<scenario name>`).
    Run {
        /// The scenario (JSON).
        file: PathBuf,
        /// Output directory.
        #[arg(long)]
        out: Option<PathBuf>,
        /// Worker threads (default: all cores).
        #[arg(long)]
        threads: Option<usize>,
        /// Override the scenario's seed.
        #[arg(long)]
        seed: Option<u64>,
        /// Override an oedometer scenario's `loading.max_stress` (MPa), e.g. to run an
        /// ensemble of one scenario file to a lower stress.
        #[arg(long)]
        max_stress_mpa: Option<f64>,
    },
    /// Continue an interrupted oedometer run from the checkpoint in its directory; the
    /// results are the same as those of a run that was never interrupted.
    Resume {
        /// The run directory (holding checkpoint.cbor).
        dir: PathBuf,
        /// Worker threads (default: all cores).
        #[arg(long)]
        threads: Option<usize>,
        /// Load on past the scenario's `loading.max_stress`, up to this stress (MPa):
        /// continues a finished run.
        #[arg(long)]
        max_stress_mpa: Option<f64>,
        /// New neighbour settings for the levels still to load, as a scenario's
        /// `neighbor` block, e.g. '{"skin_floor": 0.25, "skin_cap": 1}'. They change
        /// only when the lists are rebuilt, never a contact, but a rebuild also re-sorts
        /// the particles, so from there the run parts from the old settings' by
        /// round-off; the change and the level it took effect at are appended to
        /// NEIGHBOR_CHANGES_FILE in the run directory.
        #[arg(long)]
        neighbor: Option<String>,
    },
    /// Draw the pictures of an oedometer run's last recorded level again from its
    /// checkpoint, with this build: the ParaView frames, the section through the axis
    /// and the side view, as the run's `output` asks.
    #[cfg(any(feature = "vtk", feature = "plot"))]
    Frames {
        /// The run directory (holding checkpoint.cbor).
        dir: PathBuf,
    },
    /// Check a scenario without running it.
    Validate {
        /// The scenario (JSON).
        file: PathBuf,
    },
    /// Throughput benchmarks (particle-steps per second).
    Bench(bench::BenchArgs),
    /// Work-precision report: error against wall time for the solver variants and
    /// settings (CSV, markdown and a log–log plot).
    Accuracy(accuracy::AccuracyArgs),
    /// Oedometer runs side by side: a table of what each measured and overlaid plots
    /// (e–log σ, log e–log σ, e against σ/q0, D and same-size contacts against σ).
    Compare(compare::CompareArgs),
    /// Does a protocol move the compression line? Two ensembles of runs of one scenario
    /// (a strict reference and a candidate) compared level by level on e and on C_c over
    /// one range, each with a Welch 95 % interval and a verdict against the tolerances.
    Ensemble(ensemble::EnsembleArgs),
}

fn main() -> ExitCode {
    match run(Cli::parse()) {
        Ok(()) => ExitCode::SUCCESS,
        Err(e) if interrupted(&e) => {
            eprintln!("stopped: {e:#}");
            ExitCode::from(INTERRUPTED_STATUS)
        }
        Err(e) => {
            eprintln!("error: {e:#}");
            ExitCode::FAILURE
        }
    }
}

/// Whether `e` is a run that stopped on a signal with its checkpoint written.
fn interrupted(e: &anyhow::Error) -> bool {
    matches!(e.downcast_ref(), Some(SceneError::Interrupted { .. }))
}

/// Makes `run` stop cleanly on SIGINT, SIGTERM or SIGQUIT (a Ctrl-C, `kill`, a batch
/// scheduler's time limit): it finishes the step it is in, writes its checkpoint and
/// returns [`SceneError::Interrupted`]. A second such signal ends the process at once,
/// for a run stuck in writing; the checkpoint of the last level or pause is then what
/// remains.
fn stop_on_signals() -> Result<Arc<AtomicBool>> {
    use signal_hook::{consts::TERM_SIGNALS, flag};
    let stop = Arc::new(AtomicBool::new(false));
    for &signal in TERM_SIGNALS {
        // Registered first, so that it sees the flag as the previous signal left it:
        // the first signal only sets the flag, the second exits.
        flag::register_conditional_shutdown(signal, INTERRUPTED_STATUS.into(), Arc::clone(&stop))
            .context("installing the signal handlers")?;
        flag::register(signal, Arc::clone(&stop)).context("installing the signal handlers")?;
    }
    Ok(stop)
}

/// Adds to an interrupted run's error the command that continues it from `dir`.
fn with_resume_hint<T>(result: Result<T>, dir: &Path) -> Result<T> {
    result.map_err(|e| {
        if interrupted(&e) {
            e.context(format!(
                "`crush resume {}` continues the run",
                dir.display()
            ))
        } else {
            e
        }
    })
}

fn run(cli: Cli) -> Result<()> {
    match cli.command {
        Command::Validate { file } => {
            let s = Scenario::from_file(&file)?;
            println!("{}: valid {} scenario", file.display(), s.kind.name());
            Ok(())
        }
        Command::Run {
            file,
            out,
            threads,
            seed,
            max_stress_mpa,
        } => {
            let mut s = Scenario::from_file(&file)?;
            if let Some(seed) = seed {
                s.common.seed = seed;
            }
            if let Some(mpa) = max_stress_mpa {
                override_max_stress(&mut s, mpa)?;
            }
            let dir = out.unwrap_or_else(|| PathBuf::from("runs").join(s.name()));
            create_run_dir(&dir)?;
            write_scenario_as_run(&file, &s, &dir)?;
            with_resume_hint(in_threads(threads, || run_scenario(&s, &dir)), &dir)
                .with_context(|| format!("running {}", file.display()))?;
            println!("results in {}", dir.display());
            Ok(())
        }
        Command::Resume {
            dir,
            threads,
            max_stress_mpa,
            neighbor,
        } => {
            if dir.join(RAPIER_CHECKPOINT_FILE).exists() {
                if neighbor.is_some() {
                    anyhow::bail!(
                        "--neighbor: {} is a rapier-hertz run, whose candidates rapier's broad phase finds; the neighbour settings are `dem`'s",
                        dir.display()
                    );
                }
                return in_threads(threads, || resume_rapier(&dir, max_stress_mpa));
            }
            let mut run = OedometerRun::resume(&dir)?;
            if let Some(mpa) = max_stress_mpa {
                run.extend_to(mpa * 1e6).context("--max-stress-mpa")?;
            }
            if let Some(json) = neighbor {
                change_neighbor(&mut run, &json, &dir).context("--neighbor")?;
            }
            if run.summary().complete {
                eprintln!("{} is already complete; nothing to resume", dir.display());
                return Ok(());
            }
            if run.summary().halted {
                eprintln!(
                    "{} halted on loading.halt_size_ratio after {} levels; nothing to resume",
                    dir.display(),
                    run.summary().stages.len()
                );
                return Ok(());
            }
            let inside = match run.passes_in_progress() {
                Some(passes) => format!(", inside the next after {passes} of its breakage passes"),
                None => String::new(),
            };
            eprintln!(
                "resuming {} after {} recorded levels{inside}",
                dir.display(),
                run.summary().stages.len()
            );
            run.stop_on(stop_on_signals()?);
            let summary = in_threads(threads, || Ok(run.run(&dir, None, true)?));
            let summary = with_resume_hint(summary, &dir)
                .with_context(|| format!("resuming {}", dir.display()))?;
            report_oedometer(summary);
            println!("results in {}", dir.display());
            Ok(())
        }
        #[cfg(any(feature = "vtk", feature = "plot"))]
        Command::Frames { dir } => {
            let target = if dir.join(RAPIER_CHECKPOINT_FILE).exists() {
                OedometerRapierRun::resume(&dir)?.write_frames(&dir)
            } else {
                OedometerRun::resume(&dir)?.write_frames(&dir)
            }
            .with_context(|| format!("drawing {}", dir.display()))?;
            println!(
                "pictures of the {} MPa level in {}",
                compare::mpa(target),
                dir.display()
            );
            Ok(())
        }
        Command::Accuracy(args) => in_threads(args.threads, || accuracy::run(&args)),
        Command::Compare(args) => compare::run(&args),
        Command::Ensemble(args) => ensemble::run(&args),
        Command::Bench(args) => in_threads(args.threads, || bench::run(&args)),
    }
}

/// `crush resume DIR` for a `rapier-hertz` oedometer ([`RAPIER_CHECKPOINT_FILE`]),
/// extended to `max_stress_mpa` if given.
fn resume_rapier(dir: &Path, max_stress_mpa: Option<f64>) -> Result<()> {
    let mut run = OedometerRapierRun::resume(dir)?;
    if let Some(mpa) = max_stress_mpa {
        run.extend_to(mpa * 1e6).context("--max-stress-mpa")?;
    }
    let summary = run.summary();
    if summary.complete || summary.halted {
        eprintln!("{} is already at its end; nothing to resume", dir.display());
        return Ok(());
    }
    let inside = match run.passes_in_progress() {
        Some(passes) => format!(", inside the next after {passes} of its breakage passes"),
        None => String::new(),
    };
    eprintln!(
        "resuming the rapier-hertz run {} after {} recorded levels{inside}",
        dir.display(),
        summary.stages.len()
    );
    run.stop_on(stop_on_signals()?);
    let summary = with_resume_hint(run.run(dir, None, true).map_err(Into::into), dir)
        .with_context(|| format!("resuming {}", dir.display()))?;
    report_oedometer(summary);
    println!("results in {}", dir.display());
    Ok(())
}

/// Name of the copy of the scenario, as run, in a run directory.
pub const SCENARIO_AS_RUN: &str = "scenario.json";

/// Writes the scenario file into the run directory with the name and seed it ran with,
/// so that the directory alone says what was run (`crush compare` reads it) even after
/// its checkpoint has been deleted.
fn write_scenario_as_run(
    file: &std::path::Path,
    s: &Scenario,
    dir: &std::path::Path,
) -> Result<()> {
    let text =
        std::fs::read_to_string(file).with_context(|| format!("reading {}", file.display()))?;
    // `Scenario::from_file` has parsed this text already, so it is a JSON object.
    let mut value: serde_json::Value = serde_json::from_str(&text)?;
    if let Some(object) = value.as_object_mut() {
        object.insert("name".into(), s.name().into());
        object.insert("seed".into(), s.common.seed.into());
        if let (Kind::Oedometer(spec), Some(loading)) = (
            &s.kind,
            object.get_mut("loading").and_then(|l| l.as_object_mut()),
        ) {
            loading.insert("max_stress".into(), spec.loading.max_stress.into());
        }
    }
    write_json(&dir.join(SCENARIO_AS_RUN), &value)?;
    Ok(())
}

/// Sets an oedometer scenario's `loading.max_stress` to `mpa` MPa and checks the result
/// as a scenario file would be checked.
fn override_max_stress(s: &mut Scenario, mpa: f64) -> Result<()> {
    let Kind::Oedometer(spec) = &mut s.kind else {
        anyhow::bail!(
            "--max-stress-mpa: only oedometer scenarios are loaded; this one is `{}`",
            s.kind.name()
        );
    };
    spec.loading.max_stress = mpa * 1e6;
    s.validate().context("--max-stress-mpa")?;
    Ok(())
}

/// Name of the record, in a run directory, of the neighbour settings changed on resuming.
pub const NEIGHBOR_CHANGES_FILE: &str = "neighbor_changes.json";

/// A scenario's `neighbor` block given on the command line, checked.
pub fn parse_neighbor(json: &str) -> Result<NeighborSpec> {
    let spec: NeighborSpec =
        serde_json::from_str(json).context("not a scenario's `neighbor` block")?;
    spec.validate()?;
    Ok(spec)
}

/// Gives a resumed run the neighbour settings of the `neighbor` block `json` for the
/// levels still to load, and appends them, with the number of levels already recorded,
/// to the run directory's record, since its `scenario.json` still holds the old ones.
fn change_neighbor(run: &mut OedometerRun, json: &str, dir: &std::path::Path) -> Result<()> {
    let spec = parse_neighbor(json)?;
    run.set_config(spec.apply(*run.solver().config()));
    let path = dir.join(NEIGHBOR_CHANGES_FILE);
    let mut changes: Vec<serde_json::Value> = match std::fs::read_to_string(&path) {
        Ok(text) => {
            serde_json::from_str(&text).with_context(|| format!("reading {}", path.display()))?
        }
        Err(e) if e.kind() == std::io::ErrorKind::NotFound => Vec::new(),
        Err(e) => return Err(e).with_context(|| format!("reading {}", path.display())),
    };
    changes.push(serde_json::json!({
        "levels_recorded_before": run.summary().stages.len(),
        "passes_into_next_level": run.passes_in_progress().unwrap_or(0),
        "neighbor": spec,
    }));
    write_json(&path, &changes)?;
    Ok(())
}

fn run_scenario(s: &Scenario, dir: &std::path::Path) -> Result<()> {
    match &s.kind {
        Kind::Impact(spec) => {
            let setup = spec.setup(&s.common)?;
            let started = std::time::Instant::now();
            let config = s.common.dem_config();
            let summary = match s.common.solver {
                SolverKind::Dem => run_impact(&setup, config)?,
                SolverKind::RapierHertz => run_impact_rapier(&setup, config, ContactMode::Hertz)?,
                SolverKind::RapierNative => run_impact_rapier(&setup, config, ContactMode::Native)?,
            };
            write_json(&dir.join("summary.json"), &summary)?;
            eprintln!(
                "impact: {} steps of {:.3e} s, {} contact episodes, {:.2} s wall",
                summary.steps,
                summary.time_step,
                summary.contacts.len(),
                started.elapsed().as_secs_f64()
            );
        }
        Kind::SingleParticle(spec) => {
            let setup = spec.setup(&s.common)?;
            let started = std::time::Instant::now();
            let (config, seed) = (s.common.dem_config(), s.common.seed);
            let summary = match s.common.solver {
                SolverKind::Dem => run_single_particle(&setup, config, seed)?,
                SolverKind::RapierHertz => {
                    run_single_particle_rapier(&setup, config, seed, ContactMode::Hertz)?
                }
                SolverKind::RapierNative => {
                    run_single_particle_rapier(&setup, config, seed, ContactMode::Native)?
                }
            };
            write_json(&dir.join("summary.json"), &summary)?;
            match &summary.weibull_fit {
                Some(fit) => eprintln!(
                    "single_particle: {} tests, Weibull fit m = {:.2} ± {:.2}, q0 = {:.2} MPa, mean q/(F/d²) = {:.4}, {:.2} s wall",
                    summary.tests.len(),
                    fit.modulus,
                    fit.modulus_std_error,
                    fit.q0 / 1e6,
                    summary.mean_q_over_characteristic,
                    started.elapsed().as_secs_f64()
                ),
                None => eprintln!("single_particle: {} tests (too few for a Weibull fit)", summary.tests.len()),
            }
        }
        Kind::Oedometer(spec) => {
            let setup = spec.setup(&s.common)?;
            let (config, wall, seed) =
                (s.common.dem_config(), s.common.friction.wall, s.common.seed);
            if s.common.solver == SolverKind::RapierHertz {
                let mut run = OedometerRapierRun::prepare(&setup, config, wall, seed, true)?;
                run.stop_on(stop_on_signals()?);
                report_oedometer(run.run(dir, None, true)?);
            } else {
                let mut run = OedometerRun::prepare(&setup, config, wall, seed, true)?;
                run.stop_on(stop_on_signals()?);
                report_oedometer(run.run(dir, None, true)?);
            }
        }
    }
    Ok(())
}

fn report_oedometer(summary: &OedometerSummary) {
    let c = &summary.compression;
    eprintln!(
        "oedometer: e0 = {:.4}, yield {} MPa, Cc = {}, log–log slope = {}, mass error {:.1e}, {:.0} s wall",
        summary.initial_voids_ratio,
        c.yield_stress.map_or("-".into(), |y| format!("{:.1}", y / 1e6)),
        c.compression_index.map_or("-".into(), |v| format!("{v:.3}")),
        c.log_log_slope.map_or("-".into(), |v| format!("{v:.3}")),
        summary.mass_error,
        summary.wall_time[0] + summary.wall_time[1]
    );
}

/// Runs `f` on a pool of `threads` workers (default: one per core), `f` itself on one
/// of them. A loop that calls into rayon from outside its pool hands every parallel
/// section to the workers and sleeps until they are done: two thread wake-ups per
/// section, several sections per time step.
pub(crate) fn in_threads<T: Send>(
    threads: Option<usize>,
    f: impl FnOnce() -> Result<T> + Send,
) -> Result<T> {
    anyhow::ensure!(threads != Some(0), "--threads must be at least 1");
    rayon::ThreadPoolBuilder::new()
        .num_threads(threads.unwrap_or(0))
        .build()
        .context("configuring the thread pool")?
        .install(f)
}
