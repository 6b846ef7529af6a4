//! Bad scenario input is rejected with an error that names the field and the reason,
//! both through the library and through `crush validate` (non-zero exit, message on
//! stderr).

use rapier_crush::scenario::Scenario;
use std::process::Command;

const GOOD: &str = r#"{
  "kind": "impact",
  "materials": { "glass": { "shear_modulus": 2.0e10, "poisson_ratio": 0.2, "density": 2800.0 } },
  "damping": { "model": "none" },
  "duration": 1.0e-4,
  "particles": [
    { "material": "glass", "radius": 0.01, "position": [0.0, 0.0, 0.01001], "velocity": [0.0, 0.0, -1.0] },
    { "material": "glass", "radius": 0.01, "position": [0.0, 0.03, 0.02] }
  ],
  "walls": [ { "type": "plane", "point": [0, 0, 0], "normal": [0, 0, 1], "material": "rigid" } ]
}"#;

/// Replaces the first occurrence of `from` in the good scenario.
fn with(from: &str, to: &str) -> String {
    assert!(
        GOOD.contains(from),
        "test setup: {from} not in the scenario"
    );
    GOOD.replacen(from, to, 1)
}

fn error_of(text: &str) -> (String, String) {
    let e = Scenario::from_json(text).expect_err("the scenario must be rejected");
    (e.field().to_string(), e.to_string())
}

#[test]
fn the_good_scenario_is_accepted() {
    Scenario::from_json(GOOD).unwrap();
}

#[test]
fn asking_an_impact_for_its_oedometer_names_the_kind() {
    let s = Scenario::from_json(GOOD).unwrap();
    assert_eq!(s.kind.name(), "impact");
    let e = s.oedometer_setup().expect_err("an impact has no oedometer");
    assert_eq!(e.field(), "kind", "{e}");
    assert!(
        e.to_string().contains("\"impact\" is not an oedometer"),
        "{e}"
    );
}

#[test]
fn unknown_fields_are_named() {
    let (field, msg) = error_of(&with("\"duration\"", "\"durration\": 1, \"duration\""));
    assert_eq!(field, "durration", "{msg}");
    let (field, msg) = error_of(&with(
        "\"radius\": 0.01,",
        "\"radius\": 0.01, \"colour\": 3,",
    ));
    assert!(field.starts_with("particles[0]"), "{field}: {msg}");
    assert!(msg.contains("colour"), "{msg}");
}

#[test]
fn non_positive_radius_is_rejected() {
    for bad in ["0.0", "-0.01"] {
        let (field, msg) = error_of(&with("\"radius\": 0.01", &format!("\"radius\": {bad}")));
        assert_eq!(field, "particles[0].radius", "{msg}");
        assert!(msg.contains("positive"), "{msg}");
    }
}

#[test]
fn poisson_ratio_outside_its_range_is_rejected() {
    for bad in ["0.5", "0.7", "-1.0"] {
        let (field, msg) = error_of(&with(
            "\"poisson_ratio\": 0.2",
            &format!("\"poisson_ratio\": {bad}"),
        ));
        assert_eq!(field, "materials.glass.poisson_ratio", "{msg}");
    }
}

#[test]
fn non_positive_density_or_modulus_is_rejected() {
    let (field, _) = error_of(&with("\"density\": 2800.0", "\"density\": 0"));
    assert_eq!(field, "materials.glass.density");
    let (field, _) = error_of(&with("\"shear_modulus\": 2.0e10", "\"shear_modulus\": -3"));
    assert_eq!(field, "materials.glass.shear_modulus");
}

#[test]
fn overlapping_particles_are_rejected() {
    let (field, msg) = error_of(&with("[0.0, 0.03, 0.02]", "[0.0, 0.015, 0.02]"));
    assert_eq!(field, "particles[1].position", "{msg}");
    assert!(msg.contains("overlaps particles[0]"), "{msg}");
}

#[test]
fn particle_on_the_wrong_side_of_a_wall_is_rejected() {
    let (field, msg) = error_of(&with("[0.0, 0.03, 0.02]", "[0.0, 0.03, -0.02]"));
    assert_eq!(field, "particles[1].position", "{msg}");
    assert!(msg.contains("walls[0]"), "{msg}");
}

#[test]
fn nan_is_rejected_with_an_explanation() {
    let (_, msg) = error_of(&with("\"duration\": 1.0e-4", "\"duration\": NaN"));
    assert!(msg.contains("NaN"), "{msg}");
    let (field, _) = error_of(&with("\"duration\": 1.0e-4", "\"duration\": 1e999"));
    assert!(!field.is_empty());
}

#[test]
fn unknown_material_and_reserved_name_are_rejected() {
    let (field, msg) = error_of(&with("\"material\": \"glass\"", "\"material\": \"steel\""));
    assert_eq!(field, "particles[0].material", "{msg}");
    let (field, _) = error_of(&with("\"glass\": {", "\"rigid\": {"));
    assert_eq!(field, "materials.rigid");
}

#[test]
fn unavailable_solver_is_named() {
    let (field, _) = error_of(&with(
        "\"kind\": \"impact\",",
        "\"kind\": \"impact\", \"solver\": \"pfc\",",
    ));
    assert_eq!(field, "solver");
}

#[test]
fn rapier_solvers_run_impacts_with_plane_walls_only() {
    for solver in ["rapier-hertz", "rapier-native"] {
        let text = with(
            "\"kind\": \"impact\",",
            &format!("\"kind\": \"impact\", \"solver\": \"{solver}\","),
        );
        if cfg!(feature = "rapier") {
            Scenario::from_json(&text).unwrap();
            let cylinder = text.replacen(
                "{ \"type\": \"plane\", \"point\": [0, 0, 0], \"normal\": [0, 0, 1], \"material\": \"rigid\" }",
                "{ \"type\": \"plane\", \"point\": [0, 0, 0], \"normal\": [0, 0, 1], \"material\": \"rigid\" }, { \"type\": \"cylinder\", \"axis_point\": [0, 0, 0], \"axis\": [0, 0, 1], \"radius\": 0.1, \"material\": \"rigid\" }",
                1,
            );
            let (field, msg) = error_of(&cylinder);
            assert_eq!(field, "walls[1].type", "{msg}");
        } else {
            assert_eq!(error_of(&text).0, "solver");
        }
    }
}

#[test]
fn malformed_time_step_is_rejected() {
    let text = with(
        "\"duration\"",
        "\"time_step\": { \"safety\": 0.2, \"fixed\": 1e-7 }, \"duration\"",
    );
    assert_eq!(error_of(&text).0, "time_step");
    let text = with(
        "\"duration\"",
        "\"time_step\": { \"safety\": -1 }, \"duration\"",
    );
    assert_eq!(error_of(&text).0, "time_step.safety");
}

#[test]
fn cli_validate_exits_non_zero_and_names_the_field() {
    let dir = std::env::temp_dir().join(format!("crush-validate-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let bad = dir.join("bad.json");
    std::fs::write(&bad, with("\"radius\": 0.01", "\"radius\": -1")).unwrap();
    let out = Command::new(env!("CARGO_BIN_EXE_crush"))
        .arg("validate")
        .arg(&bad)
        .output()
        .unwrap();
    assert!(!out.status.success());
    let stderr = String::from_utf8_lossy(&out.stderr);
    assert!(stderr.contains("particles[0].radius"), "{stderr}");
    let good = dir.join("good.json");
    std::fs::write(&good, GOOD).unwrap();
    let out = Command::new(env!("CARGO_BIN_EXE_crush"))
        .arg("validate")
        .arg(&good)
        .output()
        .unwrap();
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    let out = Command::new(env!("CARGO_BIN_EXE_crush"))
        .args(["run", good.to_str().unwrap(), "--out"])
        .arg(dir.join("run"))
        .output()
        .unwrap();
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    let summary: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(dir.join("run/summary.json")).unwrap())
            .unwrap();
    assert_eq!(summary["contacts"][0]["wall"], 0);
    assert_eq!(summary["particles"].as_array().unwrap().len(), 2);
    std::fs::remove_dir_all(&dir).ok();
}

/// The base scenario with a `neighbor` block holding `fields`.
fn with_neighbor(fields: &str) -> String {
    with(
        "\"duration\"",
        &format!("\"neighbor\": {{ {fields} }}, \"duration\""),
    )
}

#[test]
fn a_skin_floor_outside_zero_to_one_is_rejected() {
    let floor = |f: &str| with_neighbor(&format!("\"skin_floor\": {f}"));
    let s = Scenario::from_json(&floor("0.25")).unwrap();
    assert_eq!(s.common.dem_config().skin_floor, 0.25);
    for (bad, why) in [("-0.1", "≥ 0"), ("1.5", "at most 1")] {
        let (field, msg) = error_of(&floor(bad));
        assert_eq!(field, "neighbor.skin_floor", "{msg}");
        assert!(msg.contains(why), "{msg}");
    }
}

#[test]
fn a_negative_skin_cap_is_rejected() {
    let cap = |c: &str| with_neighbor(&format!("\"skin_floor\": 0.25, \"skin_cap\": {c}"));
    let s = Scenario::from_json(&cap("1.0")).unwrap();
    assert_eq!(s.common.dem_config().skin_cap, 1.0);
    let (field, msg) = error_of(&cap("-1"));
    assert_eq!(field, "neighbor.skin_cap", "{msg}");
    assert!(msg.contains("≥ 0"), "{msg}");
}

#[test]
fn a_crowd_for_a_skin_cap_needs_the_cap_and_a_whole_number() {
    let s = Scenario::from_json(&with_neighbor("\"skin_cap\": 1, \"skin_cap_crowd\": 32")).unwrap();
    assert_eq!(s.common.dem_config().skin_cap_crowd, 32);
    let (field, msg) = error_of(&with_neighbor("\"skin_cap_crowd\": 32"));
    assert_eq!(field, "neighbor.skin_cap_crowd", "{msg}");
    assert!(msg.contains("skin_cap is 0"), "{msg}");
    let parse_error =
        Scenario::from_json(&with_neighbor("\"skin_cap\": 1, \"skin_cap_crowd\": -3"))
            .unwrap_err()
            .to_string();
    assert!(parse_error.contains("skin_cap_crowd"), "{parse_error}");
}

/// The project's `scenarios/` directory.
fn scenarios_dir() -> std::path::PathBuf {
    std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("scenarios")
}

/// The text of `file` in `scenarios/`.
fn scenario_text(file: &str) -> String {
    std::fs::read_to_string(scenarios_dir().join(file)).unwrap()
}

/// A silica file from `scenarios/` with `field` added to its `breakage`.
fn silica_with_breakage(file: &str, field: &str) -> String {
    let (text, interval) = (scenario_text(file), "\"interval\": 0.003");
    assert!(text.contains(interval), "test setup: {file} has {interval}");
    text.replacen(interval, &format!("{interval}, {field}"), 1)
}

#[test]
fn a_release_overlap_must_be_a_positive_fraction() {
    let with_release = |f: &str| {
        silica_with_breakage(
            "silica_sand_scaled.json",
            &format!("\"release_overlap\": {f}"),
        )
    };
    let setup = Scenario::from_json(&with_release("0.25"))
        .and_then(|s| s.oedometer_setup())
        .unwrap();
    assert_eq!(setup.breakage.release_overlap, Some(0.25));
    for (bad, why) in [("0", "positive"), ("-0.5", "positive")] {
        let (field, msg) = error_of(&with_release(bad));
        assert_eq!(field, "breakage.release_overlap", "{msg}");
        assert!(msg.contains(why), "{msg}");
    }
}

#[test]
fn an_early_pass_needs_a_positive_ratio_and_a_min_interval_inside_the_interval() {
    let with_early = |ratio: &str, min: &str| {
        silica_with_breakage(
            "silica_sand_scaled.json",
            &format!(
                "\"early_pass\": {{\"unbalanced_force_ratio\": {ratio}, \"min_interval\": {min}}}"
            ),
        )
    };
    let setup = Scenario::from_json(&with_early("1e-4", "3e-4"))
        .and_then(|s| s.oedometer_setup())
        .unwrap();
    let early = setup.breakage.early_pass.unwrap();
    assert_eq!(
        (early.unbalanced_force_ratio, early.min_interval),
        (1e-4, 3e-4)
    );
    for (ratio, min, bad_field, why) in [
        ("0", "3e-4", "unbalanced_force_ratio", "positive"),
        ("-1e-4", "3e-4", "unbalanced_force_ratio", "positive"),
        ("1e-4", "0", "min_interval", "positive"),
        (
            "1e-4",
            "0.003",
            "min_interval",
            "shorter than breakage.interval",
        ),
        (
            "1e-4",
            "0.01",
            "min_interval",
            "shorter than breakage.interval",
        ),
    ] {
        let (field, msg) = error_of(&with_early(ratio, min));
        assert_eq!(field, format!("breakage.early_pass.{bad_field}"), "{msg}");
        assert!(msg.contains(why), "{msg}");
    }
    let (field, msg) = error_of(&silica_with_breakage(
        "silica_sand_scaled.json",
        "\"early_pass\": {\"ratio\": 1e-4, \"min_interval\": 3e-4}",
    ));
    assert!(
        field.starts_with("breakage") && msg.contains("ratio"),
        "{field}: {msg}"
    );
}

#[test]
fn the_stress_lever_defaults_to_the_surface_and_names_its_field_when_unknown() {
    use rapier_crush::Lever;
    // The paper's protocol file leaves the lever to the default; the timed file sets it.
    let with_lever = |l: &str| silica_with_breakage("silica_sand.json", &format!("\"lever\": {l}"));
    let text = scenario_text("silica_sand.json");
    let scaled = scenario_text("silica_sand_scaled.json");
    let lever_of = |t: &str| {
        Scenario::from_json(t)
            .and_then(|s| s.oedometer_setup())
            .unwrap()
            .breakage
            .lever
    };
    assert_eq!(lever_of(&text), Lever::Surface);
    assert_eq!(lever_of(&scaled), Lever::MidOverlap);
    assert_eq!(lever_of(&with_lever("\"surface\"")), Lever::Surface);
    assert_eq!(lever_of(&with_lever("\"mid_overlap\"")), Lever::MidOverlap);
    let (field, msg) = error_of(&with_lever("\"centre\""));
    assert_eq!(field, "breakage.lever", "{msg}");
    assert!(msg.contains("mid_overlap"), "{msg}");
}

#[test]
fn a_halt_size_ratio_must_lie_above_the_samples_own() {
    let with_halt = |text: &str, from: &str, ratio: &str| {
        assert!(text.contains(from), "test setup: {from}");
        text.replacen(from, &format!("{from}, \"halt_size_ratio\": {ratio}"), 1)
    };
    let scaled = scenario_text("silica_sand_scaled.json");
    let halt_of = |t: &str| {
        Scenario::from_json(t)
            .and_then(|s| s.oedometer_setup())
            .map(|setup| setup.loading.halt_size_ratio)
    };
    assert_eq!(halt_of(&scaled).unwrap(), None);
    let monodisperse = |r: &str| with_halt(&scaled, "\"unload\": false", r);
    assert_eq!(halt_of(&monodisperse("1000")).unwrap(), Some(1000.0));
    for bad in ["1", "0.5", "-3"] {
        let (field, msg) = error_of(&monodisperse(bad));
        assert_eq!(field, "loading.halt_size_ratio", "{msg}");
        assert!(msg.contains("above the sample's d_max/d_min of 1"), "{msg}");
    }
    // Fig. 11's grading spans 1.3–3.0 mm: a limit of 2 would halt at its first breakage.
    let graded = scenario_text("fig11_graded.json");
    let graded_with = |r: &str| with_halt(&graded, "\"max_platen_speed\": 0.1", r);
    assert_eq!(halt_of(&graded_with("1000")).unwrap(), Some(1000.0));
    let (field, msg) = error_of(&graded_with("2"));
    assert_eq!(field, "loading.halt_size_ratio", "{msg}");
    assert!(msg.contains("2.307"), "{msg}");
}

/// The single-particle scene runs without gravity, so a scenario that asks for one is
/// refused rather than silently run without it.
#[test]
fn a_single_particle_test_refuses_gravity() {
    let text = scenario_text("single_particle_silica.json");
    Scenario::from_json(&text).unwrap().validate().unwrap();
    let with_gravity = |g: &str| {
        let t = text.replacen(
            "\"material\": \"quartz\",",
            &format!("\"material\": \"quartz\", \"gravity\": {g},"),
            1,
        );
        assert_ne!(t, text, "test setup: the field was not added");
        Scenario::from_json(&t).and_then(|s| s.validate())
    };
    let e = with_gravity("[0, 0, -9.81]").expect_err("gravity must be refused");
    assert_eq!(e.field(), "gravity");
    assert!(e.to_string().contains("without gravity"), "{e}");
    with_gravity("[0, 0, 0]").expect("zero gravity is what the scene runs");
}

/// Every file in `scenarios/` parses and validates, and `scenarios/README.md` names it:
/// the figure files are run only in long sessions, so a field renamed in the library
/// must fail here rather than at the start of an hour-long run.
#[test]
fn every_scenario_file_is_valid_and_named_in_the_readme() {
    let (dir, readme) = (scenarios_dir(), scenario_text("README.md"));
    let mut files = 0;
    for entry in std::fs::read_dir(&dir).unwrap() {
        let path = entry.unwrap().path();
        if path.extension().is_none_or(|e| e != "json") {
            continue;
        }
        let name = path.file_name().unwrap().to_string_lossy().into_owned();
        if let Err(e) = Scenario::from_file(&path) {
            panic!("scenarios/{name}: {e}");
        }
        assert!(
            readme.contains(&name),
            "scenarios/README.md does not name {name}"
        );
        files += 1;
    }
    assert!(files > 0, "no scenario files in {}", dir.display());
}

/// A seated voids ratio, the target of the frictionless compaction at the seating
/// stress, is a positive number, named when it is not.
#[test]
fn a_seated_voids_ratio_must_be_positive() {
    let seated = scenario_text("silica_sand_scaled_seated.json");
    let setup = Scenario::from_json(&seated)
        .and_then(|s| s.oedometer_setup())
        .unwrap();
    assert_eq!(setup.sample.seated_voids_ratio, Some(0.82));
    let from = "\"seated_voids_ratio\": 0.82";
    assert!(seated.contains(from), "test setup: {from}");
    for bad in ["0", "-0.1"] {
        let text = seated.replacen(from, &format!("\"seated_voids_ratio\": {bad}"), 1);
        let (field, msg) = error_of(&text);
        assert_eq!(field, "sample.seated_voids_ratio", "{msg}");
        assert!(msg.contains("positive"), "{msg}");
    }
}

/// An initial voids ratio that would pack equal spheres to more than 60 % of the cell
/// is refused before any run, naming the field; the paper's 0.82 and the boundary's
/// 2/3 pass, and a graded sample is left to the overlap check of its preparation.
#[test]
fn an_initial_voids_ratio_too_dense_for_equal_spheres_is_refused() {
    let text = scenario_text("silica_sand_scaled.json");
    let from = "\"initial_voids_ratio\": 0.82";
    assert!(text.contains(from), "test setup: {from}");
    let with = |e: &str| text.replacen(from, &format!("\"initial_voids_ratio\": {e}"), 1);
    for bad in ["0.1", "0.6", "0.66"] {
        let (field, msg) = error_of(&with(bad));
        assert_eq!(field, "sample.initial_voids_ratio", "{msg}");
        assert!(msg.contains("60 %") && msg.contains(bad), "{msg}");
    }
    for good in ["0.82", "0.6667"] {
        if let Err(e) = Scenario::from_json(&with(good)).and_then(|s| s.oedometer_setup()) {
            panic!("e = {good}: {e}");
        }
    }
    let graded = scenario_text("fig11_graded_scaled.json");
    let grading = "\"cu\": 1.5 }";
    assert!(graded.contains(grading), "test setup: {grading}");
    let dense = graded.replacen(
        grading,
        &format!("{grading}, \"initial_voids_ratio\": 0.5"),
        1,
    );
    if let Err(e) = Scenario::from_json(&dense).and_then(|s| s.oedometer_setup()) {
        panic!("graded, e = 0.5: {e}");
    }
}

/// An impact too fast for any contact law here, its closed-form overlap past the
/// sphere's radius, is refused before any run, naming the particle's velocity: the
/// shipped glass pair at 10 m/s each passes, at 3 km/s (one of them) it does not.
#[test]
fn an_impact_deeper_than_the_radius_is_refused() {
    let text = scenario_text("impact_two_spheres.json");
    let from = "\"velocity\": [10.0, 0.0, 0.0]";
    assert!(text.contains(from), "test setup: {from}");
    Scenario::from_json(&text).unwrap();
    let fast = text.replacen(from, "\"velocity\": [3.0e3, 0.0, 0.0]", 1);
    let (field, msg) = error_of(&fast);
    assert_eq!(field, "particles[0].velocity", "{msg}");
    assert!(msg.contains("press the sphere in by"), "{msg}");
}

/// `output.vtk_contacts`: the contact network is written with every ParaView frame
/// unless the file says `false`; anything but a boolean is named.
#[test]
fn the_contact_network_is_written_unless_output_leaves_it_out() {
    let text = scenario_text("silica_sand_scaled.json");
    let frames = "\"vtk_stresses\": [10.0e6, 20.0e6]";
    assert!(text.contains(frames), "test setup: {frames}");
    let output = |extra: &str| text.replacen(frames, &format!("{frames}, {extra}"), 1);
    let contacts = |t: &str| {
        Scenario::from_json(t)
            .and_then(|s| s.oedometer_setup())
            .unwrap()
            .output
            .vtk_contacts
    };
    assert!(contacts(&text));
    assert!(!contacts(&output("\"vtk_contacts\": false")));
    let (field, msg) = error_of(&output("\"vtk_contacts\": 1"));
    assert_eq!(field, "output.vtk_contacts", "{msg}");
    assert!(msg.contains("boolean"), "{msg}");
}

/// `output.vtk_encoding`: the frames are binary unless the file asks for `"ascii"`; a
/// misspelt encoding is named with the two it may be.
#[test]
fn the_frames_are_binary_unless_output_asks_for_ascii() {
    use rapier_crush::io::VtkEncoding;
    let text = scenario_text("silica_sand_scaled.json");
    let frames = "\"vtk_stresses\": [10.0e6, 20.0e6]";
    assert!(text.contains(frames), "test setup: {frames}");
    let output = |extra: &str| text.replacen(frames, &format!("{frames}, {extra}"), 1);
    let encoding = |t: &str| {
        Scenario::from_json(t)
            .and_then(|s| s.oedometer_setup())
            .unwrap()
            .output
            .vtk_encoding
    };
    assert_eq!(encoding(&text), VtkEncoding::Binary);
    let ascii = output("\"vtk_encoding\": \"ascii\"");
    assert_eq!(encoding(&ascii), VtkEncoding::Ascii);
    let binary = output("\"vtk_encoding\": \"binary\"");
    assert_eq!(encoding(&binary), VtkEncoding::Binary);
    let (field, msg) = error_of(&output("\"vtk_encoding\": \"base64\""));
    assert_eq!(field, "output.vtk_encoding", "{msg}");
    assert!(msg.contains("binary") && msg.contains("ascii"), "{msg}");
}
