//! Frames named by their vertical stress, and the ParaView file-series index
//! (`<stem>.vtk.series`, JSON) that opens all frames of one kind as one data set whose
//! time is the stress in MPa, so ParaView's time slider steps through the loading.

use crate::scene::SceneError;
use serde::Serialize;
use std::path::{Path, PathBuf};

/// The file of the frame `stem` (`particles`, `contacts`, `walls`) at the level
/// `stress` (Pa): `<stem>_0012.00MPa.vtk` (see [`crate::io::level_path`]).
pub fn frame_path(dir: &Path, stem: &str, stress: f64) -> PathBuf {
    crate::io::level_path(dir, stem, stress, "vtk")
}

/// The stress (MPa) in a frame file's name, if it is a frame of `stem`.
fn stress_of(name: &str, stem: &str) -> Option<f64> {
    let digits = name.strip_prefix(stem)?.strip_prefix('_')?;
    digits.strip_suffix("MPa.vtk")?.parse().ok()
}

#[derive(Serialize)]
struct Series {
    #[serde(rename = "file-series-version")]
    version: &'static str,
    files: Vec<SeriesFile>,
}

#[derive(Serialize)]
struct SeriesFile {
    name: String,
    /// The frame's vertical stress (MPa).
    time: f64,
}

/// Writes `dir/<stem>.vtk.series`, listing every frame of `stem` in `dir` in order of
/// stress. It is made from the files present, so a resumed run's index holds the
/// frames of every sitting.
pub fn write_series(dir: &Path, stem: &str) -> Result<(), SceneError> {
    let io_err = |source| SceneError::Io {
        path: dir.display().to_string(),
        source,
    };
    let mut files = Vec::new();
    for entry in std::fs::read_dir(dir).map_err(io_err)? {
        let name = entry.map_err(io_err)?.file_name();
        let name = name.to_string_lossy();
        if let Some(time) = stress_of(&name, stem) {
            files.push(SeriesFile {
                name: name.into_owned(),
                time,
            });
        }
    }
    files.sort_by(|a, b| a.time.total_cmp(&b.time));
    let series = Series {
        version: "1.0",
        files,
    };
    crate::io::write_json(&dir.join(format!("{stem}.vtk.series")), &series)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_index_lists_one_stems_frames_in_order_of_stress() {
        let dir = std::env::temp_dir().join(format!("crush-series-{}", std::process::id()));
        std::fs::create_dir_all(&dir).unwrap();
        for (stem, mpa) in [("particles", 12.0), ("particles", 1.0), ("contacts", 3.0)] {
            std::fs::write(frame_path(&dir, stem, mpa * 1e6), "").unwrap();
        }
        std::fs::write(dir.join("particles_notes.vtk"), "").unwrap();
        write_series(&dir, "particles").unwrap();
        let text = std::fs::read_to_string(dir.join("particles.vtk.series")).unwrap();
        let v: serde_json::Value = serde_json::from_str(&text).unwrap();
        assert_eq!(v["file-series-version"], "1.0");
        assert_eq!(
            v["files"],
            serde_json::json!([
                { "name": "particles_0001.00MPa.vtk", "time": 1.0 },
                { "name": "particles_0012.00MPa.vtk", "time": 12.0 }
            ])
        );
        std::fs::remove_dir_all(&dir).ok();
    }
}
