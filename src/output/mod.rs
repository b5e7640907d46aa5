//! Everything written to disk: report.json, the exports of DESIGN.md
//! section 7 (.npy, meta.json) and the pictures.

pub mod draw;

use crate::engine::{Build, Engine};
use crate::error::Result;
use crate::scene::Scene;
use std::path::{Path, PathBuf};

/// What `build` writes beyond the defaults.
#[derive(Clone, Debug, Default)]
pub struct OutputOptions {
    /// One picture per layer.
    pub layer_images: bool,
}

/// Writes report.json, the exports and the pictures of a build to `dir`;
/// returns the files written.
pub fn write_build(
    dir: &Path,
    _scene: &Scene,
    _engine: &Engine,
    _build: &Build,
    _opts: &OutputOptions,
) -> Result<Vec<PathBuf>> {
    std::fs::create_dir_all(dir).map_err(|source| crate::Error::Io {
        path: dir.to_path_buf(),
        action: "cannot create output folder",
        source,
    })?;
    Ok(Vec::new())
}
