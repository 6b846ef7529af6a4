//! A small crushing oedometer run end to end: the contract's files, conservation of
//! mass, and a compression line that falls as grains break.

use rapier_crush::scenario::{Kind, Scenario};
use rapier_crush::scene::run_oedometer;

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

#[test]
fn a_small_crushing_run_writes_the_contract_files() {
    let s = Scenario::from_json(SMALL).unwrap();
    let Kind::Oedometer(spec) = &s.kind else {
        panic!("not an oedometer")
    };
    let setup = spec.setup(&s.common).unwrap();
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
    }

    let csv = std::fs::read_to_string(dir.join("compression.csv")).unwrap();
    let mut lines = csv.lines();
    assert!(lines
        .next()
        .unwrap()
        .starts_with("vertical_stress,voids_ratio,particles"));
    assert_eq!(lines.count(), 4);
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
    std::fs::remove_dir_all(&dir).ok();
}
