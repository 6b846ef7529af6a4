//! The short `crush accuracy` report, as CI runs it: the files are written, the impact
//! error falls as the step shrinks and meets Hertz theory, and the elastic oedometer's
//! voids ratios stay close to the fine reference.
#![cfg(all(feature = "cli", feature = "rapier"))]

use std::collections::HashMap;
use std::process::Command;

#[test]
fn the_short_accuracy_report_is_written_and_converges() {
    let dir = std::env::temp_dir().join(format!("crush-accuracy-{}", std::process::id()));
    let status = Command::new(env!("CARGO_BIN_EXE_crush"))
        .args(["accuracy", "--short", "--out"])
        .arg(&dir)
        .status()
        .unwrap();
    assert!(status.success());
    let csv = std::fs::read_to_string(dir.join("accuracy.csv")).unwrap();
    let mut error: HashMap<(String, String, String), f64> = HashMap::new();
    for line in csv.lines().skip(1) {
        let f: Vec<&str> = line.split(',').collect();
        assert_eq!(f.len(), 5, "{line}");
        let wall: f64 = f[4].parse().unwrap();
        assert!(wall > 0.0, "{line}");
        error.insert(
            (f[0].into(), f[1].into(), f[2].into()),
            f[3].parse().unwrap(),
        );
    }
    let e = |case: &str, variant: &str, setting: &str| {
        error[&(case.to_string(), variant.to_string(), setting.to_string())]
    };
    for variant in ["dem", "rapier-hertz"] {
        let (coarse, fine) = (
            e("impact", variant, "safety 0.4"),
            e("impact", variant, "safety 0.1"),
        );
        assert!(
            fine < coarse,
            "{variant}: {fine} at 0.1 T_R vs {coarse} at 0.4 T_R"
        );
        assert!(fine < 1e-3, "{variant}: {fine}");
    }
    // rapier-native is not Hertzian: the report must show it far off, not hide it.
    assert!(e("impact", "rapier-native", "safety 0.1") > 0.1);
    for setting in ["safety 0.4", "safety 0.1"] {
        let err = e("oedometer", "dem", setting);
        assert!(err < 1e-3, "oedometer at {setting}: |Δe| = {err}");
    }
    assert!(std::fs::read_to_string(dir.join("accuracy.md"))
        .unwrap()
        .contains("| impact | dem |"));
    if cfg!(feature = "plot") {
        assert!(dir.join("accuracy.svg").exists());
    }
    std::fs::remove_dir_all(&dir).ok();
}
