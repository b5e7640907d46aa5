//! One generation per output folder: a run writes its files into a staging
//! folder beside the folder's current files (`DIR/.staging-PID`), and only
//! when all of them are written does [`Generation::commit`] remove the files
//! of the previous run (listed in `DIR/.generation`, or in report.json for a
//! folder written before there was such a list) and move the new ones in.
//! A run that fails part way (a full disk, an error, a kill) leaves the
//! previous run's files as they were, never a mix of two runs; its staging
//! folder is removed (or, after a kill, by the next run into the folder).
//! Files a run did not write (a user's own) are never touched.
//!
//! The optimiser's folder is the exception: a sweep's files are its one
//! generation, written as it goes so that an interrupt loses nothing
//! ([`super::sweep`]).

use super::lock::{FolderLock, process_is_gone};
use super::{atomic_write, create_dir};
use crate::error::{Error, Result};
use std::path::{Path, PathBuf};

/// The list of the files of a folder's current generation, one path
/// relative to the folder per line.
pub const MANIFEST: &str = ".generation";

/// Prefix of a staging folder's name; the writing process's id follows.
const STAGING: &str = ".staging-";

/// A run's files being written into a folder: locked while it lives.
pub struct Generation {
    dir: PathBuf,
    staging: PathBuf,
    committed: bool,
    _lock: FolderLock,
}

impl Generation {
    /// Locks `dir` (created if needed) and opens a fresh staging folder in
    /// it, after removing what dead runs left there.
    pub fn begin(dir: &Path) -> Result<Generation> {
        create_dir(dir)?;
        let lock = FolderLock::take(dir)?;
        super::remove_stale_temporaries(dir);
        remove_dead_stagings(dir);
        let staging = dir.join(format!("{STAGING}{}", std::process::id()));
        if staging.exists() {
            std::fs::remove_dir_all(&staging)
                .map_err(Error::io(&staging, "cannot clear the staging folder"))?;
        }
        create_dir(&staging)?;
        Ok(Generation {
            dir: dir.to_path_buf(),
            staging,
            committed: false,
            _lock: lock,
        })
    }

    /// Where this run writes its files.
    pub fn path(&self) -> &Path {
        &self.staging
    }

    /// The folder the files end up in.
    pub fn dir(&self) -> &Path {
        &self.dir
    }

    /// Where a file written at `staged` (under [`Generation::path`]) ends up.
    pub fn final_path(&self, staged: &Path) -> PathBuf {
        match staged.strip_prefix(&self.staging) {
            Ok(rel) => self.dir.join(rel),
            Err(_) => staged.to_path_buf(),
        }
    }

    /// `e` with a staged file's path told as the file the user will look
    /// for (the staging folder is gone once the run fails).
    pub fn in_user_terms(&self, e: Error) -> Error {
        match e {
            Error::Io {
                path,
                action,
                source,
            } => Error::Io {
                path: self.final_path(&path),
                action,
                source,
            },
            e => e,
        }
    }

    /// Replaces the previous generation's files by this run's: returns the
    /// paths of the files now in the folder.
    pub fn commit(mut self) -> Result<Vec<PathBuf>> {
        let mut names = Vec::new();
        staged_files(&self.staging, Path::new(""), &mut names)?;
        names.sort();
        for old in previous_generation(&self.dir) {
            if !names.contains(&old) {
                let _ = std::fs::remove_file(self.dir.join(&old));
                remove_empty_parents(&self.dir, &old);
            }
        }
        let mut moved = Vec::with_capacity(names.len());
        for rel in &names {
            let to = self.dir.join(rel);
            if let Some(parent) = to.parent() {
                create_dir(parent)?;
            }
            std::fs::rename(self.staging.join(rel), &to).map_err(Error::io(
                &to,
                "cannot move a written file into the output folder",
            ))?;
            moved.push(to);
        }
        let list: String = names
            .iter()
            .map(|n| format!("{}\n", n.to_string_lossy().replace('\\', "/")))
            .collect();
        atomic_write(&self.dir.join(MANIFEST), list.as_bytes())?;
        let _ = std::fs::remove_dir_all(&self.staging);
        self.committed = true;
        Ok(moved)
    }
}

impl Drop for Generation {
    fn drop(&mut self) {
        if !self.committed {
            let _ = std::fs::remove_dir_all(&self.staging);
        }
    }
}

/// The files under `root/rel`, relative to `root`.
fn staged_files(root: &Path, rel: &Path, into: &mut Vec<PathBuf>) -> Result<()> {
    let here = root.join(rel);
    let entries =
        std::fs::read_dir(&here).map_err(Error::io(&here, "cannot list the staging folder"))?;
    for e in entries {
        let e = e.map_err(Error::io(&here, "cannot list the staging folder"))?;
        let name = rel.join(e.file_name());
        if e.file_type().is_ok_and(|t| t.is_dir()) {
            staged_files(root, &name, into)?;
        } else {
            into.push(name);
        }
    }
    Ok(())
}

/// The files of the folder's current generation: its manifest, else the
/// file list of its report.json (folders written before manifests).
fn previous_generation(dir: &Path) -> Vec<PathBuf> {
    let safe = |s: &str| {
        let p = Path::new(s);
        (!s.is_empty()
            && p.components()
                .all(|c| matches!(c, std::path::Component::Normal(_))))
        .then(|| p.to_path_buf())
    };
    if let Ok(text) = std::fs::read_to_string(dir.join(MANIFEST)) {
        return text.lines().filter_map(safe).collect();
    }
    let Ok(text) = std::fs::read_to_string(dir.join("report.json")) else {
        return Vec::new();
    };
    let Ok(v) = serde_json::from_str::<serde_json::Value>(&text) else {
        return Vec::new();
    };
    v["files"]
        .as_array()
        .map(|a| a.iter().filter_map(|f| f.as_str().and_then(safe)).collect())
        .unwrap_or_default()
}

/// Removes the folders above `rel` (inside `dir`) that are left empty.
fn remove_empty_parents(dir: &Path, rel: &Path) {
    let mut p = rel.parent();
    while let Some(parent) = p.filter(|p| !p.as_os_str().is_empty()) {
        if std::fs::remove_dir(dir.join(parent)).is_err() {
            break;
        }
        p = parent.parent();
    }
}

/// Removes the staging folders of runs that died before committing.
fn remove_dead_stagings(dir: &Path) {
    let Ok(entries) = std::fs::read_dir(dir) else {
        return;
    };
    for e in entries.flatten() {
        let name = e.file_name().to_string_lossy().into_owned();
        let pid = name
            .strip_prefix(STAGING)
            .and_then(|p| p.parse::<u32>().ok());
        if pid.is_some_and(|p| p != std::process::id() && process_is_gone(p)) {
            let _ = std::fs::remove_dir_all(e.path());
        }
    }
}
