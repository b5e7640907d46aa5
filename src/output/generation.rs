//! One generation per output folder: the files of one run, written into a
//! staging folder inside the output folder (`DIR/.staging-PID`) and, once
//! all are written, swapped in for the previous run's ([`swap`]): the folder
//! holds the previous generation whole or the new one whole, and a swap
//! stopped part way (a kill, a failed rename) is undone at once or by the
//! next run into the folder, which finishes it instead when the new record
//! was already written.
//!
//! The folder's record, `.generation` ([`record`]), lists the generation's
//! files with their SHA-256 digests. Only a file the record lists, and
//! whose content is still what the run wrote, is ever replaced or removed:
//! a file the next run would write over that is not (a user's own
//! markers.csv, a file edited since) refuses the run, naming the file
//! ([`FolderProblem::Foreign`]); one it would remove stays, the user's now.
//! Files no run wrote are never touched.
//!
//! The optimiser's folder is the exception: a sweep's files are its one
//! generation, written as it goes so that an interrupt loses nothing
//! ([`super::sweep`]); a generation is refused in a folder that holds a
//! sweep, and a sweep in one that holds a generation.

pub mod record;
pub mod swap;

use super::create_dir;
use super::lock::{FolderLock, process_is_gone};
use crate::error::{Error, FolderProblem, Result};
use record::{Entry, Journal, Manifest, Record};
use std::path::{Path, PathBuf};
use std::sync::{Arc, Mutex, MutexGuard};
pub use swap::{Phase, Step, SwapHook};

pub use record::{JOURNAL, MANIFEST};

/// Prefix of a staging folder's name; the writing process's id follows.
const STAGING: &str = ".staging-";

/// Prefix of the folder a swap moves the previous files into.
const BACKUP: &str = ".backup-";

/// Where a run's files are written before they are swapped in.
pub struct Staging {
    dir: PathBuf,
    staging: PathBuf,
}

impl Staging {
    /// Where this run writes its files.
    pub fn path(&self) -> &Path {
        &self.staging
    }

    /// The folder the files end up in.
    pub fn dir(&self) -> &Path {
        &self.dir
    }

    /// Where a file written at `staged` (under [`Staging::path`]) ends up.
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

    /// The files written so far, relative to the folder (names joined by
    /// `/`), sorted: the list the folder's record will hold.
    pub fn files(&self) -> Result<Vec<String>> {
        let mut names = Vec::new();
        staged_files(&self.staging, Path::new(""), &mut names)
            .map_err(|e| self.in_user_terms(e))?;
        let mut names: Vec<String> = names
            .iter()
            .map(|n| n.to_string_lossy().replace('\\', "/"))
            .collect();
        names.sort();
        Ok(names)
    }
}

/// Where a run stands, for [`Interrupt`].
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
enum State {
    Writing,
    Committed,
    Failed,
    GivenUp,
}

struct Shared {
    state: State,
    lock: Option<FolderLock>,
    /// The output folder, when this run created it: removed again (when
    /// empty) by a run that ends without its files.
    created: Option<PathBuf>,
}

impl Shared {
    /// Releases the lock; a folder this run created and leaves empty goes.
    fn release(&mut self) {
        self.lock = None;
        if self.state != State::Committed
            && let Some(d) = self.created.take()
        {
            let _ = std::fs::remove_dir(d);
        }
    }
}

fn hold(m: &Mutex<Shared>) -> MutexGuard<'_, Shared> {
    m.lock().unwrap_or_else(|e| e.into_inner())
}

/// A run's files being written into a folder: locked while it lives.
pub struct Generation {
    staging: Staging,
    command: &'static str,
    hook: Option<SwapHook>,
    shared: Arc<Mutex<Shared>>,
}

impl Generation {
    /// Locks `dir` (created if needed) for a run of `command` (`build`,
    /// `graph`, ...), finishes or undoes a swap a stopped run left there,
    /// removes what dead runs left, and opens a fresh staging folder. A
    /// folder that holds a sweep is refused.
    pub fn begin(dir: &Path, command: &'static str) -> Result<Generation> {
        let created = (!dir.exists()).then(|| dir.to_path_buf());
        create_dir(dir)?;
        let lock = FolderLock::take(dir)?;
        let mut shared = Shared {
            state: State::Writing,
            lock: Some(lock),
            created,
        };
        if let Err(e) = Self::prepare(dir, command) {
            shared.release();
            return Err(e);
        }
        let staging = dir.join(format!("{STAGING}{}", std::process::id()));
        Ok(Generation {
            staging: Staging {
                dir: dir.to_path_buf(),
                staging,
            },
            command,
            hook: None,
            shared: Arc::new(Mutex::new(shared)),
        })
    }

    /// What [`Generation::begin`] does under the lock: recovery, the
    /// refusal of a sweep's folder, the clean-up, a fresh staging folder.
    fn prepare(dir: &Path, command: &str) -> Result<()> {
        swap::recover(dir, &mut None)?;
        let marks = super::lock::sweep_marks(dir);
        if !marks.is_empty() {
            return Err(Error::Folder {
                dir: dir.to_path_buf(),
                problem: FolderProblem::HoldsSweep,
                message: format!(
                    "holds an `optimize` sweep ({}): a `{command}` run's files would be mixed with the sweep's; choose another output folder",
                    marks.join(", ")
                ),
            });
        }
        super::remove_stale_temporaries(dir);
        remove_dead_runs(dir);
        let staging = dir.join(format!("{STAGING}{}", std::process::id()));
        if staging.exists() {
            std::fs::remove_dir_all(&staging)
                .map_err(Error::io(&staging, "cannot clear the staging folder"))?;
        }
        create_dir(&staging)
    }

    /// The same run, with `hook` called before each step of its swap (a
    /// testing aid: a failure injected at a step, a pause to kill the run
    /// there).
    pub fn with_hook(mut self, hook: SwapHook) -> Generation {
        self.hook = Some(hook);
        self
    }

    /// Where the files are written, and where they end up.
    pub fn staging(&self) -> &Staging {
        &self.staging
    }

    /// Where this run writes its files.
    pub fn path(&self) -> &Path {
        self.staging.path()
    }

    /// The folder the files end up in.
    pub fn dir(&self) -> &Path {
        self.staging.dir()
    }

    /// A handle that gives the run up from another thread ([`Interrupt`]).
    pub fn interrupt(&self) -> Interrupt {
        Interrupt {
            shared: self.shared.clone(),
            staging: self.staging.staging.clone(),
        }
    }

    /// Runs `fill` on the staging folder, then swaps its files in
    /// ([`Generation::commit`]); an error of either names the file in the
    /// output folder, never the staging folder. Returns `fill`'s value and
    /// the files now in the folder.
    pub fn write<T>(self, fill: impl FnOnce(&Staging) -> Result<T>) -> Result<(T, Vec<PathBuf>)> {
        let value = fill(&self.staging).map_err(|e| self.staging.in_user_terms(e))?;
        let files = self.commit()?;
        Ok((value, files))
    }

    /// Replaces the previous generation's files by this run's, as one swap:
    /// returns the paths of the files now in the folder, sorted.
    pub fn commit(mut self) -> Result<Vec<PathBuf>> {
        let shared = self.shared.clone();
        let mut held = hold(&shared);
        if held.state != State::Writing {
            return Err(Error::Internal(
                "the run was given up before its files were moved in".into(),
            ));
        }
        let swapped = self.swap_in();
        held.state = if swapped.is_ok() {
            State::Committed
        } else {
            State::Failed
        };
        swapped
    }

    fn swap_in(&mut self) -> Result<Vec<PathBuf>> {
        let s = &self.staging;
        let names = s.files()?;
        let new = names
            .iter()
            .map(|n| {
                record::entry_of(&s.staging, n)
                    .map_err(Error::io(s.dir.join(n), "cannot read a written file back"))
            })
            .collect::<Result<Vec<Entry>>>()?;
        let aside = previous_files(&s.dir, &new)?;
        let id = format!(
            "{}-{}",
            std::process::id(),
            std::time::SystemTime::now()
                .duration_since(std::time::UNIX_EPOCH)
                .map_or(0, |d| d.as_nanos())
        );
        let journal = Journal {
            generator: record::GENERATOR.into(),
            format: record::FORMAT,
            id: id.clone(),
            staging: file_name(&s.staging),
            backup: format!("{BACKUP}{}", std::process::id()),
            aside,
            new: new.clone(),
        };
        let manifest = Manifest {
            generator: record::GENERATOR.into(),
            format: record::FORMAT,
            command: self.command.into(),
            id,
            files: new,
        };
        swap::swap(&s.dir, &journal, &manifest, &mut self.hook)?;
        Ok(names.iter().map(|n| s.dir.join(n)).collect())
    }
}

fn file_name(p: &Path) -> String {
    p.file_name()
        .map(|n| n.to_string_lossy().into_owned())
        .unwrap_or_default()
}

impl Drop for Generation {
    fn drop(&mut self) {
        let mut held = hold(&self.shared);
        if held.state != State::Committed {
            let _ = std::fs::remove_dir_all(&self.staging.staging);
        }
        held.release();
    }
}

/// The previous generation's files that this run's swap moves aside: those
/// the folder's record lists and that still hold what was written. Refused
/// ([`FolderProblem::Foreign`]) when a file of the new generation would
/// replace one that is not such a file.
fn previous_files(dir: &Path, new: &[Entry]) -> Result<Vec<Entry>> {
    let (listed, why) = match record::read_manifest(dir)? {
        Record::Ours(m) => (m.files, None),
        Record::None => (Vec::new(), None),
        Record::Unknown(why) => (Vec::new(), Some(why)),
    };
    let ours: Vec<Entry> = listed
        .into_iter()
        .filter(|e| record::holds(&dir.join(record::relative(&e.path).unwrap_or_default()), e))
        .collect();
    let mut foreign = Vec::new();
    for e in new {
        let rel = record::relative(&e.path).unwrap_or_default();
        if let Some(block) = in_the_way(dir, &rel, ours.iter().any(|o| o.path == e.path)) {
            foreign.push(block);
        }
    }
    foreign.dedup();
    if foreign.is_empty() {
        return Ok(ours);
    }
    let record_note = match why {
        Some(w) => format!(" (its {MANIFEST} is {w}, so it vouches for no file)"),
        None => String::new(),
    };
    Err(Error::Folder {
        dir: dir.to_path_buf(),
        problem: FolderProblem::Foreign,
        message: format!(
            "holds {}, which no run into this folder wrote, or which changed since{record_note}: this run would replace {}; move {} out of the folder, or choose another output folder",
            foreign.join(", "),
            if foreign.len() == 1 { "it" } else { "them" },
            if foreign.len() == 1 { "it" } else { "them" },
        ),
    })
}

/// What stands in the way of a new file at `rel` in `dir`: an existing
/// file the previous generation did not write (`ours` false), or a file or
/// link where one of its folders goes. Named relative to `dir`.
fn in_the_way(dir: &Path, rel: &Path, ours: bool) -> Option<String> {
    let mut here = PathBuf::new();
    let parts: Vec<_> = rel.components().collect();
    for (k, c) in parts.iter().enumerate() {
        here.push(c);
        let Ok(m) = std::fs::symlink_metadata(dir.join(&here)) else {
            return None;
        };
        let last = k + 1 == parts.len();
        if (!last && !m.is_dir()) || (last && !ours) {
            return Some(here.to_string_lossy().into_owned());
        }
    }
    None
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

/// Removes the staging and backup folders of runs that died (no journal
/// names them any more: [`swap::recover`] ran first).
fn remove_dead_runs(dir: &Path) {
    let Ok(entries) = std::fs::read_dir(dir) else {
        return;
    };
    for e in entries.flatten() {
        let name = e.file_name().to_string_lossy().into_owned();
        let pid = [STAGING, BACKUP]
            .iter()
            .find_map(|p| name.strip_prefix(p))
            .and_then(|p| p.parse::<u32>().ok());
        if pid.is_some_and(|p| p != std::process::id() && process_is_gone(p)) {
            let _ = std::fs::remove_dir_all(e.path());
        }
    }
}

/// Gives a run up from another thread (a signal handler), for a caller that
/// then ends the process: see [`Interrupt::give_up`].
#[derive(Clone)]
pub struct Interrupt {
    shared: Arc<Mutex<Shared>>,
    staging: PathBuf,
}

/// What the output folder holds once a run is given up.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum FolderHolds {
    /// The previous generation, as it was (this run's files removed).
    Previous,
    /// This run's generation, whole (its swap had ended).
    ThisRun,
}

/// A run given up: while this lives, the run can neither start nor end a
/// swap (the caller ends the process holding it).
pub struct GivenUp<'a> {
    _held: MutexGuard<'a, Shared>,
    /// What the folder holds.
    pub holds: FolderHolds,
}

impl Interrupt {
    /// Waits for a swap under way to end (a swap is never cut short: it
    /// takes milliseconds), then gives the run up: its staging folder is
    /// removed and the folder's lock released, and it swaps nothing in from
    /// then on.
    pub fn give_up(&self) -> GivenUp<'_> {
        let mut held = hold(&self.shared);
        let holds = match held.state {
            State::Committed => FolderHolds::ThisRun,
            State::Failed => FolderHolds::Previous,
            State::Writing | State::GivenUp => {
                held.state = State::GivenUp;
                let _ = std::fs::remove_dir_all(&self.staging);
                FolderHolds::Previous
            }
        };
        held.release();
        GivenUp { _held: held, holds }
    }
}

/// The command and the files of the generation `dir` holds, when it holds
/// one (its record lists files that are there), or a record this version
/// cannot read; `None` otherwise. For a sweep refused in such a folder.
pub fn holds_generation(dir: &Path) -> Result<Option<(String, Vec<String>)>> {
    swap::recover(dir, &mut None)?;
    Ok(match record::read_manifest(dir)? {
        Record::None => None,
        Record::Unknown(why) => Some((format!("a run ({MANIFEST} {why})"), Vec::new())),
        Record::Ours(m) => {
            let there: Vec<String> = m
                .files
                .into_iter()
                .map(|e| e.path)
                .filter(|p| dir.join(p).exists())
                .collect();
            (!there.is_empty()).then(|| (format!("a `{}` run", m.command), there))
        }
    })
}
