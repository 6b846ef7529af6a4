//! A small crushing oedometer run end to end: the contract's files, conservation of
//! mass, and a compression line that falls as grains break.

use rapier_crush::scenario::OedometerSetup;
use rapier_crush::scenario::Scenario;
use rapier_crush::scene::{run_oedometer, OedometerRun, SceneError};

const SMALL: &str = r#"{
  "kind": "oedometer",
  "seed": 4,
  "materials": { "quartz": { "shear_modulus": 28.0e9, "poisson_ratio": 0.25, "density": 2650.0 } },
  "friction": { "particle": 0.5, "wall": 0.0 },
  "damping": { "model": "local", "alpha": 0.7 },
  "time_step": { "safety": 0.2, "density_scaling": { "target_dt": 2.1e-7 } },
  "oedometer": { "diameter": 0.012, "height": 0.008 },
  "sample": { "count": 100, "diameter": 0.002, "initial_voids_ratio": 0.85 },
  "strength": { "distribution": "weibull", "modulus": 3.3, "q0": 6.0e6, "reference_diameter": 0.002, "size_law": "volume", "comminution_limit": null },
  "breakage": { "criterion": "octahedral_shear", "fragments": 2, "interval": 0.0005 },
  "loading": { "increment": 0.5e6, "max_stress": 2.0e6, "max_platen_speed": 0.1, "unload": false }
}"#;

/// The small scenario's run, prepared (radius expansion and seating) from `setup`.
fn prepare(s: &Scenario, setup: &OedometerSetup) -> OedometerRun {
    OedometerRun::prepare(
        setup,
        s.common.dem_config(),
        s.common.friction.wall,
        s.common.seed,
        false,
    )
    .unwrap()
}

/// `sample.seated_voids_ratio`: the frictionless compaction at the seating stress is
/// refused below the voids ratio where the packing jams and above the one where it first
/// carries the seating stress, each error naming the field and the voids ratio found.
/// Near the jamming point, where the paper's 0.82 lies in its cell, the seated sample
/// ends within 0.001 of the voids ratio asked for; further from it the frictional
/// seating that follows compacts it a little more, never past the jamming point.
#[test]
fn a_seated_voids_ratio_is_reached_inside_what_compaction_can_do() {
    // A cell tall enough that radius expansion leaves the packing loose: it is
    // compacted from first contact to where it jams.
    let (s, mut setup) = small_setup();
    setup.sample.initial_voids_ratio = Some(1.0);
    let mut refusal = |asked: f64, says: &str| -> f64 {
        setup.sample.seated_voids_ratio = Some(asked);
        let (field, reason, voids_ratio) = preparation_refusal(&s, &setup);
        assert_eq!(field, "sample.seated_voids_ratio");
        assert!(
            reason.contains(&format!("{says} at e = {voids_ratio:.4}")),
            "the reason should quote the voids ratio found, {voids_ratio:.4}: {reason}"
        );
        voids_ratio
    };
    let jammed = refusal(0.3, "jammed");
    let first = refusal(2.0, "Pa");
    assert!(
        jammed < first - 0.005,
        "frictionless creep should pack denser than {first:.4}: jammed at {jammed:.4}"
    );
    let mut seated_for = |fraction: f64| {
        let asked = jammed + fraction * (first - jammed);
        setup.sample.seated_voids_ratio = Some(asked);
        (asked, prepare(&s, &setup).summary().initial_voids_ratio)
    };
    let (near, seated) = seated_for(0.1);
    assert!(
        (seated - near).abs() < 1e-3,
        "asked for e0 = {near:.4} (first carried {first:.4}, jammed {jammed:.4}), seated at {seated:.4}"
    );
    let (far, seated) = seated_for(0.5);
    assert!(
        jammed <= seated && seated <= far,
        "asked for e0 = {far:.4} (jammed {jammed:.4}), seated at {seated:.4}"
    );
}

/// A cell too small for its grains: radius expansion into it presses them into each
/// other, and preparation refuses it, naming the field, instead of seating a sample
/// far looser than asked. The small scenario's own cell (e = 0.85) passes the same
/// check. The setup is changed after validation, which refuses equal spheres at this
/// voids ratio before any run (`scenario_validation`), so this is the check every
/// sample, graded ones too, meets at preparation.
#[test]
fn radius_expansion_into_too_small_a_cell_is_refused() {
    let (s, mut setup) = small_setup();
    setup.sample.initial_voids_ratio = Some(0.4);
    let (field, reason, voids_ratio) = preparation_refusal(&s, &setup);
    assert_eq!(field, "sample.initial_voids_ratio");
    assert!(
        reason.contains("e = 0.4") && reason.contains("%"),
        "{reason}"
    );
    assert!((voids_ratio - 0.4).abs() < 1e-6, "{voids_ratio}");
}

/// The preparation error `setup` must end in: its field, its reason and the voids
/// ratio the packing reached instead.
fn preparation_refusal(s: &Scenario, setup: &OedometerSetup) -> (&'static str, String, f64) {
    let run = OedometerRun::prepare(
        setup,
        s.common.dem_config(),
        s.common.friction.wall,
        s.common.seed,
        false,
    );
    match run.err().expect("preparation must refuse this setup") {
        SceneError::Preparation {
            field,
            reason,
            voids_ratio,
        } => (field, reason, voids_ratio),
        other => panic!("expected a preparation error, got: {other}"),
    }
}

/// Runs the `crush` binary.
fn run_crush(args: &[&std::ffi::OsStr]) -> std::process::Output {
    std::process::Command::new(env!("CARGO_BIN_EXE_crush"))
        .args(args)
        .output()
        .unwrap()
}

/// Runs the `crush` binary and asserts that it succeeded.
fn crush(args: &[&std::ffi::OsStr]) -> std::process::Output {
    let out = run_crush(args);
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    out
}

/// `crush run` of the small scenario, written to `dir/small.json`, to 1 MPa (two
/// levels) on one thread with the `extra` arguments; returns the run directory.
fn crush_run_small_to_1_mpa(dir: &std::path::Path, extra: &[&str]) -> std::path::PathBuf {
    std::fs::create_dir_all(dir).unwrap();
    let file = dir.join("small.json");
    std::fs::write(&file, SMALL).unwrap();
    let run_dir = dir.join("run");
    let mut args: Vec<&std::ffi::OsStr> = vec![
        "run".as_ref(),
        file.as_os_str(),
        "--out".as_ref(),
        run_dir.as_os_str(),
        "--max-stress-mpa".as_ref(),
        "1".as_ref(),
        "--threads".as_ref(),
        "1".as_ref(),
    ];
    args.extend(extra.iter().map(std::ffi::OsStr::new));
    crush(&args);
    run_dir
}

#[test]
fn a_small_crushing_run_writes_the_contract_files() {
    let s = Scenario::from_json(SMALL).unwrap();
    let setup = s.oedometer_setup().unwrap();
    let dir = std::env::temp_dir().join(format!("crush-oedometer-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let summary = run_oedometer(
        &setup,
        s.common.dem_config(),
        s.common.friction.wall,
        s.common.seed,
        &dir,
        false,
    )
    .unwrap();

    assert!(summary.complete);
    assert_eq!(summary.stages.len(), 4);
    assert!(
        summary.mass_error < 1e-12,
        "mass error {:e}",
        summary.mass_error
    );
    let last = summary.stages.last().unwrap();
    assert!(last.breakages > 0, "weak grains must break");
    assert!(last.particles > 100);
    for w in summary.stages.windows(2) {
        assert!(
            w[1].voids_ratio < w[0].voids_ratio,
            "e must fall under increasing load"
        );
    }
    for st in &summary.stages {
        assert!((st.vertical_stress / st.target_stress - 1.0).abs() < 0.05 || !st.converged);
        // Contacts between siblings are a part of the same-size contacts.
        let siblings = st.sibling_fraction.expect("recorded");
        assert!((0.0..=st.same_size_fraction).contains(&siblings));
    }
    // Confined, a broken grain's overlapping fragments are not all thrown apart.
    assert!(last.sibling_fraction.unwrap() > 0.0);

    let csv = std::fs::read_to_string(dir.join("compression.csv")).unwrap();
    let mut lines = csv.lines();
    let header: Vec<&str> = lines.next().unwrap().split(',').collect();
    assert_eq!(header[..3], ["vertical_stress", "voids_ratio", "particles"]);
    let rows: Vec<&str> = lines.collect();
    assert_eq!(rows.len(), 4);
    let siblings = csv_column(&csv, "sibling_fraction")[3]
        .parse::<f64>()
        .unwrap();
    assert_eq!(siblings, last.sibling_fraction.unwrap());
    let psd = std::fs::read_to_string(dir.join("psd.csv")).unwrap();
    assert!(psd.starts_with("vertical_stress,size,percent_passing"));
    let json: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(dir.join("summary.json")).unwrap()).unwrap();
    assert!(json["initial_voids_ratio"].as_f64().unwrap() > 0.5);
    assert!(std::fs::read_dir(&dir).unwrap().any(|e| e
        .unwrap()
        .file_name()
        .to_string_lossy()
        .ends_with(".vtk")));

    // `crush compare` reads the run back: one row per directory, with the summary's
    // numbers and yield / q0, and the slopes over the ranges asked for.
    let out = dir.join("compare");
    let mpa = |s: f64| format!("{}", s / 1e6);
    let (first, top) = (
        mpa(summary.stages[0].target_stress),
        mpa(last.target_stress),
    );
    let beyond = mpa(2.0 * last.target_stress);
    crush(&[
        "compare".as_ref(),
        dir.as_os_str(),
        dir.as_os_str(),
        "--range-mpa".as_ref(),
        first.as_ref(),
        top.as_ref(),
        "--range-mpa".as_ref(),
        first.as_ref(),
        beyond.as_ref(),
        "--out".as_ref(),
        out.as_os_str(),
    ]);
    let table = std::fs::read_to_string(out.join("compare.csv")).unwrap();
    assert_eq!(table.lines().count(), 3);
    let text = |name: &str| csv_column(&table, name)[0];
    let field = |name: &str| text(name).parse::<f64>().unwrap();
    assert_eq!(field("q0_mpa"), 6.0);
    // The settings that change the model are named, even when they are the defaults.
    assert_eq!(text("lever"), "surface");
    assert_eq!(text("comminution_limit_mm"), "");
    assert_eq!(field("particles"), last.particles as f64);
    assert_eq!(field("e_last"), last.voids_ratio);
    assert_eq!(field("sibling_fraction"), last.sibling_fraction.unwrap());
    // The paper's slope for the volume law at m = 3.3: 1/(2b) = m/6 (eq. 23).
    assert!((field("theory_slope") - 0.55).abs() < 1e-12);
    // Over all four levels: the least-squares slopes of e and of log10 e on log10 σ.
    let x: Vec<f64> = summary
        .stages
        .iter()
        .map(|s| s.target_stress.log10())
        .collect();
    let slope = |y: &[f64]| {
        let (mx, my) = (x.iter().sum::<f64>() / 4.0, y.iter().sum::<f64>() / 4.0);
        let sxy: f64 = x.iter().zip(y).map(|(a, b)| (a - mx) * (b - my)).sum();
        sxy / x.iter().map(|a| (a - mx).powi(2)).sum::<f64>()
    };
    let e: Vec<f64> = summary.stages.iter().map(|s| s.voids_ratio).collect();
    let log_e: Vec<f64> = e.iter().map(|v| v.log10()).collect();
    let all = format!("{first}_{top}_mpa");
    let cc = field(&format!("compression_index_{all}"));
    let ll = field(&format!("log_log_slope_{all}"));
    assert!((cc + slope(&e)).abs() < 1e-12, "C_c {cc}");
    assert!((ll + slope(&log_e)).abs() < 1e-12, "slope {ll}");
    // A range the run has not reached is left empty.
    assert_eq!(text(&format!("compression_index_{first}_{beyond}_mpa")), "");
    // The table names the command that made it, directories and ranges included.
    let md = std::fs::read_to_string(out.join("compare.md")).unwrap();
    let made_by = format!(
        "Made by `crush compare {0} {0} --range-mpa {first} {top} --range-mpa {first} {beyond} --out {1}`.",
        dir.display(),
        out.display()
    );
    assert!(md.contains(&made_by), "{md}");
    for plot in [
        "compare_e_sigma_over_q0.svg",
        "compare_number_at_least.svg",
        "compare_rank_contacts.svg",
    ] {
        assert!(out.join(plot).exists(), "{plot}");
    }
    std::fs::remove_dir_all(&dir).ok();
}

/// The cells of the column headed `name` in a CSV table, one per row below the header.
fn csv_column<'a>(table: &'a str, name: &str) -> Vec<&'a str> {
    let mut lines = table.lines();
    let k = lines
        .next()
        .unwrap()
        .split(',')
        .position(|c| c == name)
        .unwrap_or_else(|| panic!("no column {name}"));
    lines.map(|l| l.split(',').nth(k).unwrap()).collect()
}

/// Strips what legitimately differs between two runs of the same scenario: wall-clock
/// times.
fn physics_of(
    mut s: rapier_crush::scene::OedometerSummary,
) -> rapier_crush::scene::OedometerSummary {
    s.wall_time = [0.0; 2];
    for st in &mut s.stages {
        st.wall_time = 0.0;
    }
    s
}

/// The small scenario and its oedometer setup.
fn small_setup() -> (Scenario, OedometerSetup) {
    let s = Scenario::from_json(SMALL).unwrap();
    let setup = s.oedometer_setup().unwrap();
    (s, setup)
}

/// A fresh temporary directory for the test `tag`, holding the created `names`.
fn run_dirs<const N: usize>(
    tag: &str,
    names: [&str; N],
) -> (std::path::PathBuf, [std::path::PathBuf; N]) {
    let base = std::env::temp_dir().join(format!("crush-{tag}-{}", std::process::id()));
    let dirs = names.map(|n| base.join(n));
    for d in &dirs {
        std::fs::create_dir_all(d).unwrap();
    }
    (base, dirs)
}

/// The small scenario run to its end in `whole`, beside an empty `split` for a run of it
/// that is interrupted, both under `base`.
struct Uninterrupted {
    s: Scenario,
    setup: OedometerSetup,
    base: std::path::PathBuf,
    whole: std::path::PathBuf,
    split: std::path::PathBuf,
    run: OedometerRun,
    summary: rapier_crush::scene::OedometerSummary,
}

fn uninterrupted(tag: &str) -> Uninterrupted {
    let (s, setup) = small_setup();
    let (base, [whole, split]) = run_dirs(tag, ["whole", "split"]);
    let mut run = prepare(&s, &setup);
    let summary = run.run(&whole, None, false).unwrap().clone();
    assert!(summary.complete);
    Uninterrupted {
        s,
        setup,
        base,
        whole,
        split,
        run,
        summary,
    }
}

/// Asserts that `resumed`, continued in the split directory, ended as the uninterrupted
/// run did: every particle bit for bit and the same gradings.
fn assert_ends_as(reference: &Uninterrupted, resumed: &OedometerRun) {
    let (a, b) = (
        reference.run.solver().particles(),
        resumed.solver().particles(),
    );
    assert_eq!(a.position, b.position, "positions must agree bit for bit");
    assert_eq!(a.velocity, b.velocity);
    assert_eq!(a.id, b.id);
    let csv = |d: &std::path::Path| std::fs::read_to_string(d.join("psd.csv")).unwrap();
    assert_eq!(csv(&reference.whole), csv(&reference.split));
}

#[test]
fn a_resumed_or_extended_run_gives_the_results_of_an_uninterrupted_one() {
    let reference = uninterrupted("resume");

    // Stop after two levels, as if killed, and leave a stray row of a level that never
    // reached its checkpoint; then continue from the directory alone.
    let mut first = prepare(&reference.s, &reference.setup);
    first.run(&reference.split, Some(2), false).unwrap();
    assert!(!first.summary().complete);
    drop(first);
    std::fs::OpenOptions::new()
        .append(true)
        .open(reference.split.join("compression.csv"))
        .and_then(|mut f| std::io::Write::write_all(&mut f, b"9,9,9\n"))
        .unwrap();
    let mut resumed = OedometerRun::resume(&reference.split).unwrap();
    assert_eq!(resumed.summary().stages.len(), 2);
    let continued = resumed.run(&reference.split, None, false).unwrap().clone();

    assert!(reference.summary.stages.iter().any(|st| st.breakages > 0));
    assert_eq!(physics_of(continued), physics_of(reference.summary.clone()));
    assert_ends_as(&reference, &resumed);
    let rows = std::fs::read_to_string(reference.split.join("compression.csv")).unwrap();
    assert_eq!(rows.lines().count(), 1 + reference.summary.stages.len());

    // A run set up to stop at 1 MPa, finished, then extended to the reference's 2 MPa
    // (`crush resume --max-stress-mpa`), is the reference run too.
    let extended = reference.base.join("extended");
    std::fs::create_dir_all(&extended).unwrap();
    let mut short_setup = reference.setup.clone();
    short_setup.loading.max_stress = 1.0e6;
    let mut short = prepare(&reference.s, &short_setup);
    assert!(short.run(&extended, None, false).unwrap().complete);
    drop(short);
    let mut resumed = OedometerRun::resume(&extended).unwrap();
    assert!(
        resumed.extend_to(0.5e6).is_err(),
        "a lower maximum is refused"
    );
    resumed.extend_to(1.0e6).unwrap();
    assert!(
        resumed.summary().complete,
        "its own maximum changes nothing"
    );
    resumed
        .extend_to(reference.setup.loading.max_stress)
        .unwrap();
    assert!(!resumed.summary().complete);
    let continued = resumed.run(&extended, None, false).unwrap().clone();
    assert_eq!(physics_of(continued), physics_of(reference.summary.clone()));
    std::fs::remove_dir_all(&reference.base).ok();
}

/// A run stopped inside a level, between two of its breakage passes, keeps that level's
/// count in its checkpoint and resumes inside it: every level, the level it stopped in
/// too, is the uninterrupted run's. Its pictures can be drawn again from the checkpoint
/// of a recorded level, not from one inside a level nor from a prepared sample.
#[test]
fn a_run_interrupted_inside_a_level_resumes_inside_it() {
    use rapier_crush::scene::SceneError;
    let reference = uninterrupted("resume-mid-level");
    let passes = reference.summary.stages[1].passes;
    assert!(passes >= 3, "the second level must see passes ({passes})");

    // One level, then part of the second, stopped after its second pass and saved, as
    // the run's own checkpoint every ten passes is. A call of 500 steps is shorter than
    // the breakage interval, so it stops at each pass in turn.
    let mut first = prepare(&reference.s, &reference.setup);
    let err = first.write_frames(&reference.split).unwrap_err();
    assert!(matches!(err, SceneError::NoLevelRecorded), "{err}");
    first.run(&reference.split, Some(1), false).unwrap();
    while first.passes_in_progress().unwrap_or(0) < 2 {
        let (steps, _) = first.advance(500).unwrap();
        assert_eq!(steps, 500, "the level ended before its second pass");
    }
    first.save(&reference.split).unwrap();
    drop(first);

    let mut resumed = OedometerRun::resume(&reference.split).unwrap();
    assert_eq!(resumed.summary().stages.len(), 1);
    assert_eq!(resumed.passes_in_progress(), Some(2));
    // Inside a level there is no recorded level's state to draw.
    let err = resumed.write_frames(&reference.split).unwrap_err();
    assert!(
        matches!(
            err,
            SceneError::NotAtLevel {
                levels: 1,
                passes: 2
            }
        ),
        "{err}"
    );
    let continued = resumed.run(&reference.split, None, false).unwrap().clone();
    assert_eq!(resumed.passes_in_progress(), None);
    assert_eq!(continued.stages[1].passes, passes);
    assert_eq!(
        physics_of(continued.clone()),
        physics_of(reference.summary.clone())
    );
    assert_ends_as(&reference, &resumed);

    // Drawn again from the finished run's checkpoint, the last level's pictures are the
    // ones the run wrote, byte for byte.
    let last = continued.stages.last().unwrap().target_stress;
    let again = OedometerRun::resume(&reference.split).unwrap();
    for (stem, extension) in [("particles", "vtk"), ("contacts", "vtk"), ("view", "svg")] {
        let path = rapier_crush::io::level_path(&reference.split, stem, last, extension);
        let written = std::fs::read(&path).unwrap();
        std::fs::remove_file(&path).unwrap();
        assert_eq!(again.write_frames(&reference.split).unwrap(), last);
        assert_eq!(std::fs::read(&path).unwrap(), written, "{stem}");
    }
    std::fs::remove_dir_all(&reference.base).ok();
}

/// A run whose stop flag is set leaves the level it is loading at the end of the step,
/// writes its checkpoint with the level in progress and says so; resumed from that file
/// alone, it ends as the uninterrupted run did.
#[test]
fn a_run_stopped_on_its_flag_keeps_everything_and_resumes_bit_for_bit() {
    use rapier_crush::scene::SceneError;
    use std::sync::atomic::{AtomicBool, Ordering};
    let reference = uninterrupted("resume-on-flag");
    let stop = std::sync::Arc::new(AtomicBool::new(false));

    // Three levels, then 3,001 steps into the fourth (past its first pass, between two
    // of its 40-odd), then the flag as a signal handler would set it.
    let mut first = prepare(&reference.s, &reference.setup);
    first.stop_on(stop.clone());
    first.run(&reference.split, Some(3), false).unwrap();
    first.advance(3001).unwrap();
    let passes = first.passes_in_progress().unwrap();
    let steps = first.solver().steps();
    stop.store(true, Ordering::Relaxed);
    let err = first.run(&reference.split, None, false).unwrap_err();
    assert!(
        matches!(err, SceneError::Interrupted { levels: 3, passes: p, .. } if p == passes),
        "{err}"
    );
    assert_eq!(first.solver().steps(), steps + 1, "it stops after one step");
    drop(first);

    let mut resumed = OedometerRun::resume(&reference.split).unwrap();
    assert_eq!(resumed.summary().stages.len(), 3);
    assert_eq!(resumed.passes_in_progress(), Some(passes));
    assert_eq!(resumed.solver().steps(), steps + 1);
    let continued = resumed.run(&reference.split, None, false).unwrap().clone();
    assert_eq!(physics_of(continued), physics_of(reference.summary.clone()));
    assert_ends_as(&reference, &resumed);
    std::fs::remove_dir_all(&reference.base).ok();
}

/// `crush run` stopped by SIGINT inside a level exits with status 130 and the command
/// that continues it; `crush resume` then continues inside that level to the end.
#[cfg(unix)]
#[test]
fn crush_run_stopped_by_a_signal_says_how_to_resume_and_resumes() {
    let base = std::env::temp_dir().join(format!("crush-signal-{}", std::process::id()));
    std::fs::create_dir_all(&base).unwrap();
    let file = base.join("small.json");
    std::fs::write(&file, SMALL).unwrap();
    let run_dir = base.join("run");
    let mut child = std::process::Command::new(env!("CARGO_BIN_EXE_crush"))
        .args([
            "run".as_ref(),
            file.as_os_str(),
            "--out".as_ref(),
            run_dir.as_os_str(),
        ])
        .args(["--threads", "1"])
        .stderr(std::process::Stdio::piped())
        .spawn()
        .unwrap();
    // Three of the four levels recorded: the signal falls inside the 2 MPa level, whose
    // cascade of breakage is the longest part of the run.
    let recorded = || {
        std::fs::read_to_string(run_dir.join("compression.csv"))
            .map_or(0, |t| t.lines().count().saturating_sub(1))
    };
    while recorded() < 3 {
        assert!(child.try_wait().unwrap().is_none(), "the run ended early");
        std::thread::sleep(std::time::Duration::from_millis(10));
    }
    // The shell's built-in `kill`: a bare machine may have no kill program.
    let kill = std::process::Command::new("sh")
        .args(["-c", &format!("kill -INT {}", child.id())])
        .status()
        .unwrap();
    assert!(kill.success());
    let out = child.wait_with_output().unwrap();
    let stderr = String::from_utf8_lossy(&out.stderr);
    assert_eq!(out.status.code(), Some(130), "{stderr}");
    assert!(
        stderr.contains("interrupted after 3 recorded levels"),
        "{stderr}"
    );
    assert!(
        stderr.contains(&format!("crush resume {}", run_dir.display())),
        "{stderr}"
    );

    let resumed = crush(&["resume".as_ref(), run_dir.as_os_str()]);
    let said = String::from_utf8_lossy(&resumed.stderr);
    assert!(said.contains("after 3 recorded levels"), "{said}");
    let summary = std::fs::read_to_string(run_dir.join("summary.json")).unwrap();
    let summary: serde_json::Value = serde_json::from_str(&summary).unwrap();
    assert_eq!(summary["complete"], true);
    assert_eq!(summary["stages"].as_array().unwrap().len(), 4);
    std::fs::remove_dir_all(&base).ok();
}

#[test]
fn a_level_advanced_step_by_step_follows_the_uninterrupted_one() {
    // `OedometerRun::advance` (used by `crush bench --checkpoint`) in one-step calls,
    // so that a call ends on every step a breakage pass falls due.
    let s = Scenario::from_json(SMALL).unwrap();
    let setup = s.oedometer_setup().unwrap();
    let base = std::env::temp_dir().join(format!("crush-advance-{}", std::process::id()));
    let start = |name: &str| {
        let dir = base.join(name);
        std::fs::create_dir_all(&dir).unwrap();
        let mut run = prepare(&s, &setup);
        run.run(&dir, Some(1), false).unwrap();
        run
    };
    let (mut whole, mut split) = (start("whole"), start("split"));
    let (steps, passes) = whole.advance(20_000).unwrap();
    assert!(passes >= 3, "the level must see passes ({passes})");
    let mut taken = 0;
    while taken < steps {
        taken += split.advance(1).unwrap().0;
    }
    let (a, b) = (whole.solver().particles(), split.solver().particles());
    assert!(
        a.len() > 100,
        "grains must break on this level ({})",
        a.len()
    );
    assert_eq!(a.id, b.id);
    assert_eq!(a.position, b.position, "positions must agree bit for bit");
    std::fs::remove_dir_all(&base).ok();
}

#[test]
fn resuming_without_a_checkpoint_names_the_file() {
    let dir = std::env::temp_dir().join(format!("crush-no-checkpoint-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let err = match OedometerRun::resume(&dir) {
        Err(e) => e.to_string(),
        Ok(_) => panic!("resumed from nothing"),
    };
    assert!(err.contains("checkpoint.cbor"), "{err}");
    std::fs::remove_dir_all(&dir).ok();
}

/// `crush run` leaves the scenario as run (with the `--seed` and `--max-stress-mpa`
/// overrides) in the run directory, so `crush compare` still reads the directory once
/// its checkpoint is gone, and still does with a summary of the first builds; without
/// both files the error names them.
#[test]
fn a_run_directory_without_its_checkpoint_can_still_be_compared() {
    let dir = std::env::temp_dir().join(format!("crush-scenario-as-run-{}", std::process::id()));
    let run_dir = crush_run_small_to_1_mpa(&dir, &["--seed", "9"]);
    let as_run = Scenario::from_file(&run_dir.join("scenario.json")).unwrap();
    assert_eq!(as_run.common.seed, 9);
    assert_eq!(as_run.name(), "small");
    let to_1_mpa = SMALL.replace("2.0e6, \"max_platen", "1.0e6, \"max_platen");
    let original = Scenario::from_json(&to_1_mpa).unwrap();
    assert_eq!(as_run.kind, original.kind);

    std::fs::remove_file(run_dir.join("checkpoint.cbor")).unwrap();
    let out = dir.join("compare");
    crush(&[
        "compare".as_ref(),
        run_dir.as_os_str(),
        "--out".as_ref(),
        out.as_os_str(),
    ]);
    let summary: rapier_crush::scene::OedometerSummary =
        serde_json::from_str(&std::fs::read_to_string(run_dir.join("summary.json")).unwrap())
            .unwrap();
    assert_eq!(summary.stages.last().unwrap().target_stress, 1.0e6);
    let table = std::fs::read_to_string(out.join("compare.csv")).unwrap();
    let e_last = csv_column(&table, "e_last")[0];
    assert_eq!(
        e_last.parse::<f64>().unwrap(),
        summary.stages.last().unwrap().voids_ratio
    );

    // The first builds' summaries did not record passes or time-step reductions; such
    // a run still compares, with the same voids ratio.
    let mut old: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(run_dir.join("summary.json")).unwrap())
            .unwrap();
    for stage in old["stages"].as_array_mut().unwrap() {
        let stage = stage.as_object_mut().unwrap();
        assert!(stage.remove("passes").is_some() && stage.remove("time_step_reductions").is_some());
    }
    std::fs::write(run_dir.join("summary.json"), old.to_string()).unwrap();
    crush(&[
        "compare".as_ref(),
        run_dir.as_os_str(),
        "--out".as_ref(),
        out.as_os_str(),
    ]);
    assert_eq!(
        std::fs::read_to_string(out.join("compare.csv")).unwrap(),
        table
    );

    // Without the scenario as well, the directory's scenario is unknown: the error says
    // which two files are missing, not only that no checkpoint could be opened.
    std::fs::remove_file(run_dir.join("scenario.json")).unwrap();
    let refused = run_crush(&[
        "compare".as_ref(),
        run_dir.as_os_str(),
        "--out".as_ref(),
        out.as_os_str(),
    ]);
    let message = String::from_utf8_lossy(&refused.stderr);
    assert!(!refused.status.success());
    assert!(
        message.contains("neither scenario.json") && message.contains("nor checkpoint.cbor"),
        "{message}"
    );
    std::fs::remove_dir_all(&dir).ok();
}

/// `crush ensemble` on two runs compared with themselves: every level's means are the
/// runs' own means, every difference, of the means and of the runs paired by seed, is
/// exactly zero, and C_c is fitted over the range asked for. Fewer than two runs a side
/// is refused, and a run of another sample and friction is named in a warning.
#[test]
fn an_ensemble_compared_with_itself_differs_by_nothing() {
    let dir = std::env::temp_dir().join(format!("crush-ensemble-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let file = dir.join("small.json");
    // Three levels, 0.5–1.5 MPa, enough for a fit over a given range.
    std::fs::write(
        &file,
        SMALL.replace("2.0e6, \"max_platen", "1.5e6, \"max_platen"),
    )
    .unwrap();
    let runs: Vec<std::path::PathBuf> = ["9", "10"]
        .iter()
        .map(|seed| {
            let out = dir.join(format!("seed{seed}"));
            crush(&[
                "run".as_ref(),
                file.as_os_str(),
                "--out".as_ref(),
                out.as_os_str(),
                "--seed".as_ref(),
                seed.as_ref(),
                "--threads".as_ref(),
                "1".as_ref(),
            ]);
            out
        })
        .collect();
    let report = dir.join("ensemble");
    let mut args: Vec<&std::ffi::OsStr> = vec!["ensemble".as_ref(), "--reference".as_ref()];
    args.extend(runs.iter().map(|r| r.as_os_str()));
    args.push("--candidate".as_ref());
    args.extend(runs.iter().map(|r| r.as_os_str()));
    args.extend(["--fit-range-mpa", "0.5", "1.5", "--out"].map(std::ffi::OsStr::new));
    args.push(report.as_os_str());
    crush(&args);

    let summaries: Vec<rapier_crush::scene::OedometerSummary> = runs
        .iter()
        .map(|r| {
            serde_json::from_str(&std::fs::read_to_string(r.join("summary.json")).unwrap()).unwrap()
        })
        .collect();
    let json: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(report.join("ensemble.json")).unwrap())
            .unwrap();
    let levels = json["comparison"]["levels"].as_array().unwrap();
    assert_eq!(levels.len(), 3);
    for (k, level) in levels.iter().enumerate() {
        let mean = (summaries[0].stages[k].voids_ratio + summaries[1].stages[k].voids_ratio) / 2.0;
        let e = &level["voids_ratio"];
        assert_eq!(e["reference"]["mean"].as_f64().unwrap(), mean);
        assert_eq!(e["candidate"]["count"].as_u64().unwrap(), 2);
        assert_eq!(e["difference"]["delta"].as_f64().unwrap(), 0.0);
        // The same seeds on both sides pair up, and each pair differs by nothing.
        assert_eq!(e["paired"]["delta"].as_f64().unwrap(), 0.0);
        assert_eq!(e["paired"]["half_width"].as_f64().unwrap(), 0.0);
    }
    assert_eq!(json["voids_verdict"], "Within");
    let cc = &json["comparison"]["compression_index"];
    assert_eq!(cc["reference"]["count"].as_u64().unwrap(), 2);
    assert_eq!(cc["difference"]["delta"].as_f64().unwrap(), 0.0);
    assert_eq!(json["comparison"]["fit_range"][1].as_f64().unwrap(), 1.5e6);

    let one = run_crush(&[
        "ensemble".as_ref(),
        "--reference".as_ref(),
        runs[0].as_os_str(),
        "--candidate".as_ref(),
        runs[0].as_os_str(),
        runs[1].as_os_str(),
        "--out".as_ref(),
        report.as_os_str(),
    ]);
    assert!(!one.status.success());
    assert!(String::from_utf8_lossy(&one.stderr).contains("at least two runs"));

    // A run of another sample and friction in one ensemble is named in a warning.
    let other_file = dir.join("other.json");
    std::fs::write(
        &other_file,
        SMALL
            .replace("\"count\": 100", "\"count\": 90")
            .replace("\"particle\": 0.5", "\"particle\": 0.4"),
    )
    .unwrap();
    let other = dir.join("other");
    crush(&[
        "run".as_ref(),
        other_file.as_os_str(),
        "--out".as_ref(),
        other.as_os_str(),
        "--max-stress-mpa".as_ref(),
        "0.5".as_ref(),
        "--threads".as_ref(),
        "1".as_ref(),
    ]);
    let mixed = crush(&[
        "ensemble".as_ref(),
        "--reference".as_ref(),
        runs[0].as_os_str(),
        runs[1].as_os_str(),
        "--candidate".as_ref(),
        runs[0].as_os_str(),
        other.as_os_str(),
        "--fit-range-mpa".as_ref(),
        "0.5".as_ref(),
        "1.5".as_ref(),
        "--out".as_ref(),
        report.as_os_str(),
    ]);
    assert!(String::from_utf8_lossy(&mixed.stderr)
        .contains("not one scenario: they differ in friction.particle, sample"));
    std::fs::remove_dir_all(&dir).ok();
}

/// `crush resume --neighbor` gives the levels still to load new neighbour settings,
/// records the change beside the scenario, and refuses a bad block naming the field.
#[test]
fn a_resumed_run_takes_new_neighbour_settings_and_records_them() {
    let dir = std::env::temp_dir().join(format!("crush-neighbor-{}", std::process::id()));
    let run_dir = crush_run_small_to_1_mpa(&dir, &[]);
    let run_os = run_dir.as_os_str();
    let resume = |neighbor: &str| {
        run_crush(&[
            "resume".as_ref(),
            run_os,
            "--max-stress-mpa".as_ref(),
            "2".as_ref(),
            "--threads".as_ref(),
            "1".as_ref(),
            "--neighbor".as_ref(),
            neighbor.as_ref(),
        ])
    };
    for (bad, named) in [
        (r#"{"skin_cap": -1}"#, "neighbor.skin_cap"),
        (r#"{"skin_cap_crowd": 8}"#, "neighbor.skin_cap_crowd"),
        (r#"{"skin_ceiling": 1}"#, "skin_ceiling"),
    ] {
        let out = resume(bad);
        let err = String::from_utf8_lossy(&out.stderr);
        assert!(!out.status.success(), "{bad} must be refused");
        assert!(err.contains("--neighbor") && err.contains(named), "{err}");
    }
    let changes = run_dir.join("neighbor_changes.json");
    assert!(!changes.exists(), "a refused block must not be recorded");

    let block = r#"{"skin_floor": 0.25, "skin_cap": 1.0, "skin_cap_crowd": 32}"#;
    let out = resume(block);
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    let recorded: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(&changes).unwrap()).unwrap();
    let expected: serde_json::Value = serde_json::from_str(&format!(
        r#"[{{"levels_recorded_before": 2, "passes_into_next_level": 0, "neighbor": {block}}}]"#
    ))
    .unwrap();
    assert_eq!(recorded, expected);
    let resumed = OedometerRun::resume(&run_dir).unwrap();
    let config = resumed.solver().config();
    assert_eq!(
        (config.skin_floor, config.skin_cap, config.skin_cap_crowd),
        (0.25, 1.0, 32)
    );
    assert_eq!(resumed.summary().stages.len(), 4);
    std::fs::remove_dir_all(&dir).ok();
}

#[test]
fn a_run_halts_at_the_pass_whose_breakage_passes_its_size_ratio() {
    let (s, setup) = small_setup();
    let (base, [whole, halted_dir]) = run_dirs("halt", ["whole", "halted"]);
    let reference = prepare(&s, &setup)
        .run(&whole, None, false)
        .unwrap()
        .clone();
    assert!(reference.stages.iter().all(|st| st.size_ratio >= 1.0));
    let first_break = reference
        .stages
        .iter()
        .position(|st| st.breakages > 0)
        .expect("the small sample crushes");

    // Two equal fragments have 2^(-1/3) of their parent's diameter, so the first pass
    // that breaks a grain of the monodisperse sample carries d_max/d_min past 1.1.
    let mut halting = setup.clone();
    halting.loading.halt_size_ratio = Some(1.1);
    let mut run = prepare(&s, &halting);
    let halted = run.run(&halted_dir, None, false).unwrap().clone();
    assert!(halted.halted && !halted.complete);
    assert_eq!(halted.stages.len(), first_break + 1);
    let (before, last) = halted.stages.split_at(first_break);
    assert_eq!(
        physics_of(halted.clone()).stages[..first_break],
        physics_of(reference.clone()).stages[..first_break],
        "the levels before the halt are the unhalted run's"
    );
    assert!(before.iter().all(|st| st.size_ratio == 1.0));
    let last = &last[0];
    assert!(!last.converged && last.breakages > 0);
    assert!(last.breakages <= reference.stages[first_break].breakages);
    assert!(
        (last.size_ratio - 2f64.powf(1.0 / 3.0)).abs() < 1e-9,
        "{}",
        last.size_ratio
    );
    let csv = std::fs::read_to_string(halted_dir.join("compression.csv")).unwrap();
    let ratios = csv_column(&csv, "size_ratio");
    assert_eq!(
        ratios.last().unwrap().parse::<f64>().unwrap(),
        last.size_ratio
    );

    // A halted run is finished: resuming it loads nothing more.
    drop(run);
    let mut resumed = OedometerRun::resume(&halted_dir).unwrap();
    assert_eq!(
        resumed.run(&halted_dir, None, false).unwrap().stages.len(),
        first_break + 1
    );
    let out = crush(&["resume".as_ref(), halted_dir.as_os_str()]);
    assert!(String::from_utf8_lossy(&out.stderr).contains("halted on loading.halt_size_ratio"));
    let compared = base.join("compare");
    crush(&[
        "compare".as_ref(),
        halted_dir.as_os_str(),
        whole.as_os_str(),
        "--out".as_ref(),
        compared.as_os_str(),
    ]);
    let table = std::fs::read_to_string(compared.join("compare.csv")).unwrap();
    assert_eq!(csv_column(&table, "halted"), ["true", "false"]);
    let md = std::fs::read_to_string(compared.join("compare.md")).unwrap();
    assert_eq!(md.matches("(halted on its size ratio)").count(), 1, "{md}");
    std::fs::remove_dir_all(&base).ok();
}

#[test]
fn an_early_pass_run_resumes_bit_for_bit_and_passes_between_min_interval_and_interval() {
    // An interval of four times SMALL's, longer than the 0.6–2.2 ms this sample takes
    // to come to rest after a pass, so that a settling pass has room to come early: at
    // SMALL's own 0.5 ms the early pass showed only on some paths (seed 4 before the
    // tangential springs kept their sign across rebuilds, neither seed 5 nor 6, with or
    // without that fix), at 2 ms on each of seeds 4, 5 and 6.
    let (interval, min_interval) = (0.002, 1e-4);
    let early = SMALL.replacen(
        "\"interval\": 0.0005",
        &format!(
            "\"interval\": {interval}, \"early_pass\": {{ \"unbalanced_force_ratio\": 1e-3, \"min_interval\": {min_interval} }}"
        ),
        1,
    );
    assert_ne!(early, SMALL, "test setup: SMALL has the interval");
    let s = Scenario::from_json(&early).unwrap();
    let setup = s.oedometer_setup().unwrap();
    let (base, [whole, split]) = run_dirs("early", ["whole", "split"]);
    let mut uninterrupted = prepare(&s, &setup);
    let reference = uninterrupted.run(&whole, None, false).unwrap().clone();
    assert!(reference.complete);
    // Each level records how static it was when it was recorded.
    for st in &reference.stages {
        let r = st.unbalanced_force_ratio.expect("recorded");
        assert!(r.is_finite() && r >= 0.0, "{r}");
    }
    let mut first = prepare(&s, &setup);
    first.run(&split, Some(2), false).unwrap();
    drop(first);
    let mut resumed = OedometerRun::resume(&split).unwrap();
    let continued = resumed.run(&split, None, false).unwrap().clone();
    assert_eq!(physics_of(continued), physics_of(reference.clone()));
    assert_eq!(
        uninterrupted.solver().particles().position,
        resumed.solver().particles().position,
        "positions must agree bit for bit"
    );

    // Passes never come closer than min_interval, and a level's settling pass (the
    // one that found nothing to break, when the level is recorded) can come before the
    // interval is over: the packing was at rest sooner. With the paper's fixed
    // interval the settling pass is always a whole interval after the last breakage.
    let mut times: Vec<f64> = uninterrupted
        .layer()
        .events()
        .iter()
        .map(|e| e.time)
        .collect();
    times.dedup();
    let gaps: Vec<f64> = times.windows(2).map(|w| w[1] - w[0]).collect();
    assert!(
        gaps.len() >= 5,
        "the run must break grains at several passes"
    );
    let at_least_min = |g: f64| g >= min_interval * (1.0 - 1e-9);
    assert!(gaps.iter().all(|&g| at_least_min(g)), "{gaps:?}");
    let settling: Vec<f64> = reference
        .stages
        .iter()
        .filter_map(|st| {
            let last = times.iter().rev().find(|&&t| t <= st.time)?;
            Some(st.time - last)
        })
        .collect();
    assert!(settling.iter().all(|&g| at_least_min(g)), "{settling:?}");
    assert!(
        settling.iter().any(|&g| g < 0.9 * interval),
        "no early settling pass among {settling:?}"
    );
    std::fs::remove_dir_all(&base).ok();
}

#[test]
fn the_bench_refuses_a_case_it_cannot_time() {
    let missing = std::env::temp_dir().join(format!("no-packing-{}.txt", std::process::id()));
    let refusals: [(&[&std::ffi::OsStr], &str); 3] = [
        (
            &["bench".as_ref(), "--cases".as_ref(), "oedo62".as_ref()],
            "invalid value 'oedo62'",
        ),
        (
            &[
                "bench".as_ref(),
                "--cases".as_ref(),
                "peer20k".as_ref(),
                "--peer-packing".as_ref(),
                missing.as_os_str(),
            ],
            "does not exist",
        ),
        (
            &["bench".as_ref(), "--cases".as_ref(), "grid".as_ref()],
            "needs --checkpoint",
        ),
    ];
    for (args, reason) in refusals {
        let out = run_crush(args);
        let err = String::from_utf8_lossy(&out.stderr);
        assert!(!out.status.success(), "{args:?} succeeded: {err}");
        assert!(err.contains(reason), "{args:?}: {err}");
    }
}

#[test]
fn the_checkpoint_bench_times_the_level_after_a_finished_run() {
    let dir = std::env::temp_dir().join(format!("crush-bench-ckpt-{}", std::process::id()));
    let run_dir = crush_run_small_to_1_mpa(&dir, &[]);
    let json = dir.join("bench.json");
    let bench = |extra: &[&str]| {
        let mut args: Vec<&std::ffi::OsStr> = vec![
            "bench".as_ref(),
            "--cases".as_ref(),
            "checkpoint".as_ref(),
            "--checkpoint".as_ref(),
            run_dir.as_os_str(),
            "--threads".as_ref(),
            "1".as_ref(),
            "--steps".as_ref(),
            "300".as_ref(),
            "--json".as_ref(),
            json.as_os_str(),
        ];
        args.extend(extra.iter().map(std::ffi::OsStr::new));
        run_crush(&args)
    };
    let timed_steps = |out: std::process::Output| {
        let err = String::from_utf8_lossy(&out.stderr);
        assert!(out.status.success(), "{err}");
        let figures: serde_json::Value =
            serde_json::from_str(&std::fs::read_to_string(&json).unwrap()).unwrap();
        figures[0]["steps"].as_u64().unwrap()
    };
    assert_eq!(
        timed_steps(bench(&[])),
        0,
        "a finished run has no next level"
    );
    assert_eq!(timed_steps(bench(&["--max-stress-mpa", "2"])), 300);
    let out = bench(&["--max-stress-mpa", "0.5"]);
    let err = String::from_utf8_lossy(&out.stderr);
    assert!(
        !out.status.success() && err.contains("--max-stress-mpa"),
        "{err}"
    );
    // The grid case searches at the radii r + skin of the run's own list, or of the
    // list the neighbour settings given would build, and says which skins those are.
    let grid = |extra: &[&str]| {
        let mut args: Vec<&std::ffi::OsStr> = vec![
            "bench".as_ref(),
            "--cases".as_ref(),
            "grid".as_ref(),
            "--checkpoint".as_ref(),
            run_dir.as_os_str(),
            "--threads".as_ref(),
            "1".as_ref(),
        ];
        args.extend(extra.iter().map(std::ffi::OsStr::new));
        let out = run_crush(&args);
        let err = String::from_utf8_lossy(&out.stderr).into_owned();
        assert!(out.status.success(), "{err}");
        let skins = err
            .lines()
            .find(|l| l.contains("skin / r from"))
            .unwrap_or_else(|| panic!("no skin line: {err}"))
            .to_owned();
        assert!(err.contains("spheres,") && err.contains("median"), "{err}");
        skins
    };
    // With a floor the base skin is taken of radii clamped to the mean radius, so the
    // unbroken grains, above the mean once one grain has broken, get a thinner skin.
    let (own, floored) = (grid(&[]), grid(&["--neighbor", r#"{"skin_floor": 0.5}"#]));
    eprintln!("own: {own}\nfloor 0.5: {floored}");
    assert_ne!(own, floored, "the neighbour settings change the skins");
    // The bench times a copy in memory: the run directory is left as it was.
    let run = OedometerRun::resume(&run_dir).unwrap();
    assert_eq!(run.summary().stages.len(), 2);
    assert!(run.summary().complete);
    std::fs::remove_dir_all(&dir).ok();
}

/// A legacy-VTK polydata file as the frame writers write it: points, cells, and every
/// field by name (vectors flattened, three numbers a value).
struct Vtk {
    points: Vec<[f64; 3]>,
    cells: Vec<Vec<usize>>,
    fields: std::collections::HashMap<String, Vec<f64>>,
}

/// A reader of legacy-VTK polydata in either encoding: keyword lines of text, then a
/// block of numbers, as decimal words (`ASCII`) or big-endian 8-byte doubles and 4-byte
/// integers closed by a newline (`BINARY`).
struct VtkReader {
    bytes: Vec<u8>,
    at: usize,
    binary: bool,
}

impl VtkReader {
    fn line(&mut self) -> String {
        let rest = &self.bytes[self.at..];
        let end = rest.iter().position(|&b| b == b'\n').unwrap();
        self.at += end + 1;
        String::from_utf8(rest[..end].to_vec()).unwrap()
    }

    fn numbers(&mut self, count: usize, width: usize) -> Vec<f64> {
        if !self.binary {
            let mut words: Vec<f64> = Vec::with_capacity(count);
            while words.len() < count {
                words.extend(self.line().split(' ').map(|w| w.parse::<f64>().unwrap()));
            }
            assert_eq!(words.len(), count);
            return words;
        }
        let block = &self.bytes[self.at..self.at + width * count];
        assert_eq!(
            self.bytes[self.at + width * count],
            b'\n',
            "a block ends its line"
        );
        self.at += width * count + 1;
        block
            .chunks_exact(width)
            .map(|c| match width {
                8 => f64::from_be_bytes(c.try_into().unwrap()),
                _ => f64::from(i32::from_be_bytes(c.try_into().unwrap())),
            })
            .collect()
    }
}

fn read_vtk(path: &std::path::Path) -> Vtk {
    let mut r = VtkReader {
        bytes: std::fs::read(path).unwrap(),
        at: 0,
        binary: false,
    };
    r.line();
    r.line();
    r.binary = r.line() == "BINARY";
    assert_eq!(r.line(), "DATASET POLYDATA");
    let count_of = |line: &str, k: usize| line.split(' ').nth(k).unwrap().parse::<usize>().unwrap();
    let n = count_of(&r.line(), 1);
    let points = r
        .numbers(3 * n, 8)
        .chunks_exact(3)
        .map(|p| [p[0], p[1], p[2]])
        .collect();
    let header = r.line();
    let (m, size) = (count_of(&header, 1), count_of(&header, 2));
    let flat: Vec<usize> = r.numbers(size, 4).iter().map(|&k| k as usize).collect();
    let mut cells = Vec::with_capacity(m);
    let mut k = 0;
    while k < flat.len() {
        cells.push(flat[k + 1..=k + flat[k]].to_vec());
        k += flat[k] + 1;
    }
    assert_eq!(cells.len(), m);
    let mut fields = std::collections::HashMap::new();
    let mut count = 0;
    while r.at < r.bytes.len() {
        let header = r.line();
        let words: Vec<&str> = header.split(' ').collect();
        let width = match words[0] {
            "POINT_DATA" | "CELL_DATA" => {
                count = count_of(&header, 1);
                continue;
            }
            "SCALARS" => {
                assert_eq!(r.line(), "LOOKUP_TABLE default");
                1
            }
            "VECTORS" => 3,
            other => panic!("unexpected {other} in {}", path.display()),
        };
        fields.insert(words[1].to_string(), r.numbers(width * count, 8));
    }
    Vtk {
        points,
        cells,
        fields,
    }
}

/// The ParaView frames of a run, at its first and last levels: the particles' file
/// holds every grain of the level; the contact network's lines on the top platen sum to
/// the recorded vertical stress times the cell's area, and the floor's, in a settled
/// frictionless-walled cell without gravity, to the same load; every normal force
/// pushes; the walls' file draws the cell; each kind's series index lists both levels
/// in order, with the stress in MPa as its time. The frames are binary, the default.
#[test]
fn the_paraview_frames_carry_the_load_the_summary_records() {
    let dir = std::env::temp_dir().join(format!("crush-paraview-{}", std::process::id()));
    let run = crush_run_small_to_1_mpa(&dir, &[]);
    let csv = std::fs::read_to_string(run.join("compression.csv")).unwrap();
    let sigma: Vec<f64> = csv_column(&csv, "vertical_stress")
        .iter()
        .map(|s| s.parse().unwrap())
        .collect();
    let count: Vec<f64> = csv_column(&csv, "particles")
        .iter()
        .map(|s| s.parse().unwrap())
        .collect();
    for stem in ["particles", "contacts", "walls"] {
        let text = std::fs::read_to_string(run.join(format!("{stem}.vtk.series"))).unwrap();
        let series: serde_json::Value = serde_json::from_str(&text).unwrap();
        let times: Vec<f64> = series["files"]
            .as_array()
            .unwrap()
            .iter()
            .map(|f| f["time"].as_f64().unwrap())
            .collect();
        assert_eq!(times, [0.5, 1.0], "{stem}");
    }
    let area = std::f64::consts::PI * 0.006_f64.powi(2);
    let particles_path = run.join("particles_0001.00MPa.vtk");
    let head = b"# vtk DataFile Version 3.0\nrapier-crush particles\nBINARY\n";
    assert!(std::fs::read(&particles_path).unwrap().starts_with(head));
    let particles = read_vtk(&particles_path);
    assert_eq!(particles.points.len() as f64, count[1]);
    assert!(particles.fields["radius"].iter().all(|&r| r > 0.0));
    assert_eq!(
        particles.fields["velocity"].len(),
        3 * particles.points.len()
    );

    let walls = read_vtk(&run.join("walls_0001.00MPa.vtk"));
    let wall_of = &walls.fields["wall"];
    // Of the three walls the platen is drawn highest at its lowest point (the tube
    // reaches down to the floor), the floor lowest at its highest (the tube reaches up
    // to the platen).
    let heights = |k: f64| {
        let cells = walls.cells.iter().zip(wall_of).filter(|(_, &w)| w == k);
        let z: Vec<f64> = cells
            .flat_map(|(c, _)| c.iter().map(|&i| walls.points[i][2]))
            .collect();
        let lo = z.iter().copied().fold(f64::INFINITY, f64::min);
        (lo, z.iter().copied().fold(lo, f64::max))
    };
    let by = |pick: fn((f64, f64)) -> f64, top: bool| {
        let mut k: Vec<f64> = (0..3).map(f64::from).collect();
        k.sort_by(|&a, &b| pick(heights(a)).total_cmp(&pick(heights(b))));
        if top {
            k[2]
        } else {
            k[0]
        }
    };
    let (platen, floor) = (by(|h| h.0, true), by(|h| h.1, false));
    assert_ne!(platen, floor);

    let contacts = read_vtk(&run.join("contacts_0001.00MPa.vtk"));
    let (normal, wall) = (&contacts.fields["normal_force"], &contacts.fields["wall"]);
    assert!(normal.iter().all(|&f| f >= 0.0));
    assert!(wall.iter().any(|&w| w < 0.0), "pairs are in the network");
    let load = |k: f64| -> f64 {
        normal
            .iter()
            .zip(wall)
            .filter(|(_, &w)| w == k)
            .map(|(f, _)| f)
            .sum()
    };
    let on_platen = load(platen);
    assert!(
        (on_platen / area / sigma[1] - 1.0).abs() < 1e-9,
        "platen {on_platen} N for σ = {} Pa",
        sigma[1]
    );
    let floor = load(floor);
    assert!(
        (floor / on_platen - 1.0).abs() < 0.005,
        "floor {floor} N, platen {on_platen} N"
    );

    // The section through the axis cuts exactly the grains whose centre lies within a
    // radius of the plane y = 0, and is as high as the platen stands.
    let section = std::fs::read_to_string(run.join("section_0001.00MPa.svg")).unwrap();
    let cut = particles
        .points
        .iter()
        .zip(&particles.fields["radius"])
        .filter(|(x, &r)| x[1].abs() < r)
        .count();
    assert!(cut > 0);
    assert_eq!(section.matches("<circle").count(), cut);
    let platen_mm = 1e3 * heights(platen).0;
    assert!(
        section.contains(&format!("{platen_mm:.2} mm high")),
        "platen at {platen_mm} mm"
    );
    // The side view draws only spheres in sight, out of all of them.
    let view = std::fs::read_to_string(run.join("view_0001.00MPa.svg")).unwrap();
    let drawn = view.matches("<circle").count();
    assert!(drawn > 0 && drawn < particles.points.len());
    assert!(view.contains(&format!(
        "{drawn} of {} spheres in sight",
        particles.points.len()
    )));
    for plot in [
        "number_percent.svg",
        "number_absolute.svg",
        "contacts_by_size.svg",
    ] {
        assert!(run.join(plot).exists(), "{plot}");
    }
    std::fs::remove_dir_all(&dir).ok();
}
