//! The short `crush accuracy` report, as CI runs it: the files are written, the impact
//! error falls as the step shrinks and meets Hertz theory, the elastic oedometer's
//! voids ratios stay close to the fine reference, and the crushing case sets each error
//! beside the seeds' scatter with a verdict that follows from its numbers.
#![cfg(all(feature = "cli", feature = "rapier"))]

use std::collections::HashMap;
use std::process::Command;

#[test]
fn the_short_accuracy_report_is_written_and_converges() {
    let dir = std::env::temp_dir().join(format!("crush-accuracy-{}", std::process::id()));
    let status = Command::new(env!("CARGO_BIN_EXE_crush"))
        .args(["accuracy", "--short", "--concurrent-runs", "--out"])
        .arg(&dir)
        .status()
        .unwrap();
    assert!(status.success());
    let csv = std::fs::read_to_string(dir.join("accuracy.csv")).unwrap();
    let mut error: HashMap<(String, String, String), f64> = HashMap::new();
    let mut crushing = 0;
    for line in csv.lines().skip(1) {
        let f: Vec<&str> = line.split(',').collect();
        assert_eq!(f.len(), 8, "{line}");
        let wall: f64 = f[4].parse().unwrap();
        assert!(wall > 0.0, "{line}");
        let err: f64 = f[3].parse().unwrap();
        if f[0].starts_with("crushing") {
            crushing += 1;
            check_crushing_row(&f, err);
        }
        error.insert((f[0].into(), f[1].into(), f[2].into()), err);
    }
    // Cc, yield and grading of dem and rapier-hertz against the reference, and of
    // rapier-hertz against dem.
    assert_eq!(crushing, 9);
    // rapier-hertz crushes like dem: every measure within the seeds' scatter.
    for measure in ["Cc", "yield MPa", "grading %"] {
        let row = csv
            .lines()
            .find(|l| l.starts_with(&format!("crushing {measure} vs dem,rapier-hertz,default,")))
            .unwrap_or_else(|| panic!("no rapier-hertz vs dem row for {measure}"));
        let verdict = row.rsplit(',').next().unwrap();
        assert_eq!(verdict, "below scatter", "{row}");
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
    let md = std::fs::read_to_string(dir.join("accuracy.md")).unwrap();
    assert!(md.contains("| impact | dem |"));
    assert!(md.contains("| crushing grading % | dem | default |"));
    for seed in 1..=2 {
        let run = dir.join(format!("crushing/dem_reference/seed{seed}"));
        assert!(run.join("summary.json").exists(), "{}", run.display());
    }
    if cfg!(feature = "plot") {
        assert!(dir.join("accuracy.svg").exists());
    }
    std::fs::remove_dir_all(&dir).ok();
}

/// A crushing row's verdict follows from its error and noise, and the default protocol
/// stays near the strict reference: within two load increments (1 MPa) of yield and 20
/// percentage points of grading, unless the two seeds' scatter is wider still.
fn check_crushing_row(f: &[&str], err: f64) {
    let verdict = f[7];
    if err.is_nan() {
        assert_eq!(verdict, "not measured", "{f:?}");
        return;
    }
    let (scatter, noise): (f64, f64) = (f[5].parse().unwrap(), f[6].parse().unwrap());
    assert!(scatter >= 0.0 && noise >= 0.0, "{f:?}");
    let expected = if err <= noise {
        "below scatter"
    } else {
        "resolved"
    };
    assert_eq!(verdict, expected, "{f:?}");
    let bound: f64 = match f[0] {
        "crushing yield MPa" => 1.0,
        "crushing grading %" => 20.0,
        _ => return,
    };
    assert!(
        err <= bound.max(noise),
        "{f:?}: error {err} above {bound} and the noise {noise}"
    );
}

/// `--threads 0` is refused with a message that names the option, before anything runs.
#[test]
fn the_accuracy_report_refuses_zero_threads() {
    let dir = std::env::temp_dir().join(format!("crush-accuracy-zero-{}", std::process::id()));
    let out = Command::new(env!("CARGO_BIN_EXE_crush"))
        .args(["accuracy", "--threads", "0", "--out"])
        .arg(&dir)
        .output()
        .unwrap();
    assert!(!out.status.success());
    let stderr = String::from_utf8_lossy(&out.stderr);
    assert!(stderr.contains("--threads must be at least 1"), "{stderr}");
    assert!(!dir.join("accuracy.csv").exists());
    std::fs::remove_dir_all(&dir).ok();
}
