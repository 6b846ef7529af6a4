//! Writing results: the run directory, JSON summaries, CSV tables and ParaView frames.

#[cfg(feature = "plot")]
mod plot;
mod table;
#[cfg(feature = "vtk")]
mod vtk;

#[cfg(feature = "plot")]
pub use plot::{Plot, Series};
pub use table::Table;
#[cfg(feature = "vtk")]
pub use vtk::ParticleFrame;

use crate::scene::SceneError;
use serde::Serialize;
use std::path::Path;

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

/// Creates the run directory (and its parents).
pub fn create_run_dir(dir: &Path) -> Result<(), SceneError> {
    std::fs::create_dir_all(dir).map_err(|source| SceneError::Io {
        path: dir.display().to_string(),
        source,
    })
}
