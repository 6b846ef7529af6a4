//! Writing results: the run directory, JSON summaries, CSV tables, SVG plots and
//! pictures of the cell, and ParaView frames.

#[cfg(feature = "plot")]
mod cell_picture;
#[cfg(feature = "plot")]
mod plot;
mod table;
#[cfg(feature = "vtk")]
mod vtk;

#[cfg(feature = "plot")]
pub use cell_picture::CellPicture;
#[cfg(feature = "plot")]
pub use plot::{Plot, Series};
pub use table::Table;
#[cfg(feature = "vtk")]
pub use vtk::{frame_path, write_series, ContactNetwork, ParticleFrame, WallFrame};

use crate::scene::SceneError;
use serde::de::DeserializeOwned;
use serde::{Deserialize, Serialize};
use std::path::{Path, PathBuf};

/// How the numbers of a ParaView (legacy-VTK) frame are written (`output.vtk_encoding`
/// in a scenario file). Either is read by ParaView, VisIt and the `vtk` Python package.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum VtkEncoding {
    /// Big-endian binary (the default): every double kept exactly in 8 bytes, so files
    /// less than half the ASCII size, which VTK's reader parses without converting
    /// text.
    #[default]
    Binary,
    /// Decimal text, shortest round-trip form: every double kept exactly too, and
    /// readable by eye or by a line-oriented script.
    Ascii,
}

/// The file `<stem>_0012.00MPa.<extension>` in `dir` of a picture or frame of the level
/// `stress` (Pa): zero-padded, so that the names sort by stress.
pub fn level_path(dir: &Path, stem: &str, stress: f64, extension: &str) -> PathBuf {
    dir.join(format!("{stem}_{:07.2}MPa.{extension}", stress / 1e6))
}

/// Writes `value` as pretty JSON to `path`, atomically (write to a temporary file, then
/// rename), so an interrupted run never leaves a truncated file.
pub fn write_json<T: Serialize>(path: &Path, value: &T) -> Result<(), SceneError> {
    let io_err = |source| SceneError::Io {
        path: path.display().to_string(),
        source,
    };
    let text = serde_json::to_string_pretty(value).map_err(|e| io_err(std::io::Error::other(e)))?;
    let tmp = path.with_extension("json.tmp");
    std::fs::write(&tmp, text + "\n").map_err(io_err)?;
    std::fs::rename(&tmp, path).map_err(io_err)
}

/// Writes `value` as CBOR to `path`, atomically like [`write_json`]. CBOR is binary and
/// keeps every f64 exactly, infinities and NaN included, which JSON cannot.
pub fn write_cbor<T: Serialize>(path: &Path, value: &T) -> Result<(), SceneError> {
    let io_err = |source| SceneError::Io {
        path: path.display().to_string(),
        source,
    };
    let tmp = path.with_extension("cbor.tmp");
    let file = std::fs::File::create(&tmp).map_err(io_err)?;
    let mut out = std::io::BufWriter::new(file);
    ciborium::into_writer(value, &mut out).map_err(|e| io_err(std::io::Error::other(e)))?;
    std::io::Write::flush(&mut out).map_err(io_err)?;
    drop(out);
    std::fs::rename(&tmp, path).map_err(io_err)
}

/// Reads a value written by [`write_cbor`].
pub fn read_cbor<T: DeserializeOwned>(path: &Path) -> Result<T, SceneError> {
    let fail = |reason: String| SceneError::Checkpoint {
        path: path.display().to_string(),
        reason,
    };
    let file = std::fs::File::open(path).map_err(|e| fail(e.to_string()))?;
    ciborium::from_reader(std::io::BufReader::new(file)).map_err(|e| fail(e.to_string()))
}

/// Creates the run directory (and its parents).
pub fn create_run_dir(dir: &Path) -> Result<(), SceneError> {
    std::fs::create_dir_all(dir).map_err(|source| SceneError::Io {
        path: dir.display().to_string(),
        source,
    })
}
