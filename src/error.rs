//! The library's error type: every failure a user can cause or meet, with
//! the values needed to act on it in the message.
//!
//! Messages speak of the library's inputs (a scene file and its field, a
//! parameter and its value), never of command-line flags: the binary maps
//! [`Error::Parameter`] names to its flags.

use std::path::{Path, PathBuf};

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
    /// A parameter of a library call (not of a scene file) is outside what
    /// is valid. `name` is the parameter's name in the library
    /// ([`crate::scene::SceneOverrides`], [`crate::optimize::SweepConfig`],
    /// [`crate::planner::PlanOptions`] fields); a front end may show its own
    /// name for it.
    #[error("{name} {value}: {message}")]
    Parameter {
        name: &'static str,
        value: String,
        message: String,
    },
    /// A planning query that cannot be asked (a pose outside W, in an
    /// obstacle, off the grid, or with a pan beyond the limit).
    #[error("{0}")]
    Query(String),
    /// An output folder cannot be used as asked: another run is using it,
    /// or it holds an earlier run that a fresh one would destroy.
    #[error("{}: {message}", dir.display())]
    Folder {
        dir: PathBuf,
        problem: FolderProblem,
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
    /// A large buffer could not be allocated (a process or cgroup limit
    /// below what the memory check foresaw); refused, not aborted.
    #[error(
        "cannot allocate {what} ({} MiB): out of memory; lower [grid] resolution, raise cell_size or theta_step_deg (or lower LOCSPACE_MAX_MEMORY_MIB so that the check refuses earlier)",
        bytes.div_ceil(1 << 20)
    )]
    OutOfMemory { what: String, bytes: u64 },
    /// No GPU adapter matched what was asked for.
    #[error("no GPU adapter: {0}")]
    NoAdapter(String),
    /// The GPU failed while computing (device lost, out of memory, validation).
    #[error("GPU error: {0}")]
    Gpu(String),
    /// A picture or plot could not be drawn or encoded.
    #[error("render: {0}")]
    Render(String),
    /// A result failed the library's own independent check (a bug, never a
    /// user error): e.g. a planned trajectory that leaves L.
    #[error("verification failed: {0}")]
    Verification(String),
    /// A contract between the library's own parts was broken (a bug, never a
    /// user error): e.g. arrays of mismatched sizes handed to a writer.
    #[error("internal error: {0}")]
    Internal(String),
}

impl Error {
    /// The `map_err` closure for an I/O failure on `path`:
    /// `std::fs::read(p).map_err(Error::io(p, "cannot read scene file"))`.
    pub fn io(
        path: impl AsRef<Path>,
        action: &'static str,
    ) -> impl FnOnce(std::io::Error) -> Error {
        let path = path.as_ref().to_path_buf();
        move |source| Error::Io {
            path,
            action,
            source,
        }
    }

    /// A [`Error::Parameter`] with the value shown as given.
    pub fn parameter(
        name: &'static str,
        value: impl std::fmt::Display,
        message: impl Into<String>,
    ) -> Error {
        Error::Parameter {
            name,
            value: value.to_string(),
            message: message.into(),
        }
    }

    /// Whether the user can fix this by changing an input (a file, a
    /// parameter, a query), as opposed to a failure while computing.
    pub fn is_bad_input(&self) -> bool {
        if let Error::Io { source, .. } = self {
            return !out_of_room(source);
        }
        matches!(
            self,
            Error::Parse { .. }
                | Error::Invalid { .. }
                | Error::Parameter { .. }
                | Error::Query(_)
                | Error::GridTooLarge { .. }
                | Error::Folder { .. }
                | Error::OutOfMemory { .. }
        )
    }
}

/// Why an output folder was refused ([`Error::Folder`]).
#[non_exhaustive]
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum FolderProblem {
    /// Another process holds the folder's lock.
    Busy,
    /// The folder holds the saved state of an earlier sweep.
    HoldsSweep,
    /// The folder holds files an earlier sweep wrote (results, best
    /// placements) but no state to continue it from.
    HoldsSweepFiles,
    /// The folder holds a file that a run would replace and that no run
    /// into the folder wrote (or that changed since): a user's own.
    Foreign,
    /// The folder holds another command's files (a `build`'s, where a
    /// sweep was to start).
    HoldsGeneration,
    /// A swap of the folder's files was stopped and can be neither
    /// finished nor undone as the folder stands.
    Unfinished,
}

/// Result with the library's [`Error`].
pub type Result<T, E = Error> = std::result::Result<T, E>;

/// Whether an I/O failure is the machine's, not the input's: a full disk or
/// quota, or a device error. Those are exit 1 ("any other failure"), not 2.
fn out_of_room(e: &std::io::Error) -> bool {
    use std::io::ErrorKind as K;
    // ENOSPC 28, EIO 5 and EDQUOT 122 on Linux, for kinds not yet named.
    matches!(e.kind(), K::StorageFull | K::WriteZero)
        || matches!(e.raw_os_error(), Some(5 | 28 | 122))
}
