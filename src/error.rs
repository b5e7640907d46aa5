//! The library's error type: every failure a user can cause or meet, with
//! the values needed to act on it in the message.

use std::path::PathBuf;

/// Everything the library can refuse or fail at.
#[non_exhaustive]
#[derive(Debug, thiserror::Error)]
pub enum Error {
    /// A file could not be read or written.
    // The cause is the error's source (shown by `{:#}` / error chains), not
    // repeated in this message.
    #[error("{}: {action}", path.display())]
    Io {
        path: PathBuf,
        action: &'static str,
        source: std::io::Error,
    },
    /// A scene file is not valid TOML, or a field has the wrong type or name.
    #[error("{origin}{}: {message}", line.map(|l| format!(":{l}")).unwrap_or_default())]
    Parse {
        origin: String,
        line: Option<usize>,
        message: String,
    },
    /// A scene value is outside what is valid; `message` says what would be.
    #[error("{origin}{}: `{field}`: {message}", line.map(|l| format!(":{l}")).unwrap_or_default())]
    Invalid {
        origin: String,
        field: String,
        line: Option<usize>,
        message: String,
    },
    /// The voxel grid would not fit in memory; refused before allocating.
    #[error(
        "{origin}: the grid {nx} x {ny} cells x {layers} layers = {voxels} voxels needs about {needed_mib} MiB, more than the {limit_mib} MiB allowed; lower [grid] resolution, raise cell_size or theta_step_deg (or set LOCSPACE_MAX_MEMORY_MIB)"
    )]
    GridTooLarge {
        origin: String,
        nx: usize,
        ny: usize,
        layers: usize,
        voxels: u64,
        needed_mib: u64,
        limit_mib: u64,
    },
    /// No GPU adapter matched what was asked for.
    #[error("no GPU adapter: {0}")]
    NoAdapter(String),
    /// The GPU failed while computing (device lost, out of memory, validation).
    #[error("GPU error: {0}")]
    Gpu(String),
    /// A command-line value or query is outside what is valid.
    #[error("{0}")]
    Usage(String),
    /// A plot could not be drawn.
    #[error("plot: {0}")]
    Plot(String),
    /// A result failed the library's own independent check (a bug, never a
    /// user error): e.g. a planned trajectory that leaves L.
    #[error("verification failed: {0}")]
    Verification(String),
}

/// Result with the library's [`Error`].
pub type Result<T, E = Error> = std::result::Result<T, E>;
