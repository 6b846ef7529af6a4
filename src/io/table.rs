//! CSV tables written row by row, flushed at every row so that an interrupted run keeps
//! everything already computed.

use crate::scene::SceneError;
use std::fs::File;
use std::io::{BufWriter, Write};
use std::path::{Path, PathBuf};

/// A CSV file with a header row.
pub struct Table {
    path: PathBuf,
    out: BufWriter<File>,
    columns: usize,
}

impl Table {
    /// Creates (truncates) the file and writes the header.
    pub fn create(path: &Path, header: &[&str]) -> Result<Self, SceneError> {
        let file = File::create(path).map_err(|source| io_error(path, source))?;
        let mut t = Self {
            path: path.to_path_buf(),
            out: BufWriter::new(file),
            columns: header.len(),
        };
        writeln!(t.out, "{}", header.join(",")).map_err(|e| io_error(path, e))?;
        t.out.flush().map_err(|e| io_error(path, e))?;
        Ok(t)
    }

    /// Appends a row; numbers are written with full precision (`{:e}` round-trips).
    pub fn row(&mut self, values: &[f64]) -> Result<(), SceneError> {
        debug_assert_eq!(values.len(), self.columns);
        let line: Vec<String> = values.iter().map(|v| format!("{v:e}")).collect();
        writeln!(self.out, "{}", line.join(",")).map_err(|e| io_error(&self.path, e))?;
        self.out.flush().map_err(|e| io_error(&self.path, e))
    }
}

fn io_error(path: &Path, source: std::io::Error) -> SceneError {
    SceneError::Io {
        path: path.display().to_string(),
        source,
    }
}
