//! The swap of a folder's generations, and what a later run does with a
//! swap that was stopped.
//!
//! A swap writes its journal (`.swap`: the previous files to move aside,
//! the new files to move in), moves the previous generation's files into a
//! backup folder (`.backup-PID`), moves the new ones in from the staging
//! folder, and writes the new `.generation`: that write is the swap's one
//! point of no return. Then the backup and staging folders and the journal
//! are removed. A swap that fails before that point is undone at once
//! (`undo`); one stopped by a kill is undone, or finished when the new
//! `.generation` was already written, by the next run that takes the
//! folder's lock ([`recover`]). Undoing and finishing are safe to stop and
//! start again at any step.

use super::record::{
    self, Entry, JOURNAL, Journal, MANIFEST, Manifest, Record, holds, relative, sync_dir,
};
use crate::error::{Error, FolderProblem, Result};
use std::path::{Path, PathBuf};

/// Which procedure a [`Step`] belongs to.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Phase {
    /// The swap itself (`swap`).
    Swap,
    /// Undoing or finishing a swap ([`recover`], `undo`).
    Recover,
}

/// One step of a swap, given to a [`SwapHook`] before it is taken.
#[derive(Debug)]
pub struct Step<'a> {
    pub phase: Phase,
    /// Counts from 0 within its phase.
    pub index: usize,
    /// The file or folder the step creates, moves or removes.
    pub path: &'a Path,
}

/// A hand in the steps of a swap, for tests: called before each step; an
/// error fails that step as a failed rename would.
pub type SwapHook = Box<dyn FnMut(&Step) -> std::io::Result<()> + Send>;

/// Counts the steps of one phase and hands each to the hook.
struct Steps<'h> {
    hook: &'h mut Option<SwapHook>,
    phase: Phase,
    index: usize,
}

impl Steps<'_> {
    fn new(hook: &mut Option<SwapHook>, phase: Phase) -> Steps<'_> {
        Steps {
            hook,
            phase,
            index: 0,
        }
    }

    /// The hook's word on the next step, which touches `path`.
    fn at(&mut self, path: &Path, action: &'static str) -> Result<()> {
        let step = Step {
            phase: self.phase,
            index: self.index,
            path,
        };
        self.index += 1;
        match self.hook.as_mut() {
            Some(h) => h(&step).map_err(Error::io(path, action)),
            None => Ok(()),
        }
    }
}

fn path_of(root: &Path, e: &Entry) -> PathBuf {
    root.join(relative(&e.path).unwrap_or_default())
}

const MOVE_IN: &str = "cannot move a written file into the output folder";
const MOVE_ASIDE: &str = "cannot move the previous run's file out of the way";
const PUT_BACK: &str = "cannot put the previous run's file back";

/// Creates the folders above `rel` in `root` (each a real folder: a file
/// or a link there is refused).
fn make_parents(root: &Path, rel: &Path, action: &'static str) -> Result<()> {
    let mut here = root.to_path_buf();
    let parts: Vec<_> = rel.components().collect();
    for c in &parts[..parts.len().saturating_sub(1)] {
        here.push(c);
        match std::fs::symlink_metadata(&here) {
            Ok(m) if m.is_dir() => {}
            Ok(_) => {
                return Err(Error::io(&here, action)(std::io::Error::other(
                    "a file or link stands where a folder is needed",
                )));
            }
            Err(_) => std::fs::create_dir(&here).map_err(Error::io(&here, action))?,
        }
    }
    Ok(())
}

/// Removes the folders above `rel` (inside `root`) that are left empty.
pub(super) fn remove_empty_parents(root: &Path, rel: &Path) {
    let mut p = rel.parent();
    while let Some(parent) = p.filter(|p| !p.as_os_str().is_empty()) {
        if std::fs::remove_dir(root.join(parent)).is_err() {
            break;
        }
        p = parent.parent();
    }
}

fn rename(from: &Path, to: &Path, named: &Path, action: &'static str) -> Result<()> {
    std::fs::rename(from, to).map_err(Error::io(named, action))
}

/// Moves the previous generation out (`j.aside`) and the new one in
/// (`j.new`), then writes `m`. A failure before `m` is written is undone;
/// the error names the file of the output folder that failed.
pub(super) fn swap(
    dir: &Path,
    j: &Journal,
    m: &Manifest,
    hook: &mut Option<SwapHook>,
) -> Result<()> {
    let moved = move_all(dir, j, m, &mut Steps::new(hook, Phase::Swap));
    match moved {
        Ok(()) => {
            finish(dir, j, &mut Steps::new(hook, Phase::Recover));
            Ok(())
        }
        Err(e) => match undo(dir, j, &mut Steps::new(hook, Phase::Recover)) {
            Ok(()) => Err(e),
            Err(u) => Err(Error::Folder {
                dir: dir.to_path_buf(),
                problem: FolderProblem::Unfinished,
                message: format!(
                    "{}; and the previous run's files could not all be put back: {}; the next run into the folder tries again (its journal is {})",
                    chain(&e),
                    chain(&u),
                    dir.join(JOURNAL).display()
                ),
            }),
        },
    }
}

/// An error with its causes, as one line.
fn chain(e: &Error) -> String {
    let mut s = e.to_string();
    let mut cause = std::error::Error::source(e);
    while let Some(c) = cause {
        s.push_str(&format!(": {c}"));
        cause = c.source();
    }
    s
}

/// The swap's moves, up to and including the write of `m`.
fn move_all(dir: &Path, j: &Journal, m: &Manifest, steps: &mut Steps) -> Result<()> {
    let journal = dir.join(JOURNAL);
    steps.at(&journal, "cannot write the swap's journal")?;
    crate::output::write_json(&journal, j)?;
    sync_dir(dir);
    let (staging, backup) = (dir.join(&j.staging), dir.join(&j.backup));
    if !j.aside.is_empty() {
        std::fs::create_dir_all(&backup).map_err(Error::io(&backup, MOVE_ASIDE))?;
    }
    for e in &j.aside {
        let (from, to) = (path_of(dir, e), path_of(&backup, e));
        steps.at(&from, MOVE_ASIDE)?;
        make_parents(&backup, &relative(&e.path).unwrap_or_default(), MOVE_ASIDE)?;
        rename(&from, &to, &from, MOVE_ASIDE)?;
    }
    for e in &j.new {
        let (from, to) = (path_of(&staging, e), path_of(dir, e));
        steps.at(&to, MOVE_IN)?;
        make_parents(dir, &relative(&e.path).unwrap_or_default(), MOVE_IN)?;
        if std::fs::symlink_metadata(&to).is_ok() {
            return Err(Error::io(&to, MOVE_IN)(std::io::Error::new(
                std::io::ErrorKind::AlreadyExists,
                "a file appeared there during the swap",
            )));
        }
        rename(&from, &to, &to, MOVE_IN)?;
    }
    let manifest = dir.join(MANIFEST);
    steps.at(&manifest, "cannot write the folder's record")?;
    crate::output::write_json(&manifest, m)?;
    sync_dir(dir);
    Ok(())
}

/// After the new `.generation` is written: removes the previous files (in
/// the backup folder), the staging folder, the folders the previous
/// generation leaves empty, and the journal. A step that fails is left to
/// the next run (the journal stays until the last step).
fn finish(dir: &Path, j: &Journal, steps: &mut Steps) {
    let (staging, backup) = (dir.join(&j.staging), dir.join(&j.backup));
    for p in [&backup, &staging] {
        if steps.at(p, "cannot remove").is_err() {
            return;
        }
        let _ = std::fs::remove_dir_all(p);
    }
    for e in &j.aside {
        remove_empty_parents(dir, &relative(&e.path).unwrap_or_default());
    }
    let journal = dir.join(JOURNAL);
    if steps.at(&journal, "cannot remove").is_ok() {
        let _ = std::fs::remove_file(&journal);
        sync_dir(dir);
    }
}

/// Puts the previous generation back as it was before the swap `j`: the
/// new files moved in are removed (only those still holding what the swap
/// wrote), the previous ones moved back from the backup folder, then the
/// journal, the staging and backup folders removed.
fn undo(dir: &Path, j: &Journal, steps: &mut Steps) -> Result<()> {
    let (staging, backup) = (dir.join(&j.staging), dir.join(&j.backup));
    let present = |p: &Path| std::fs::symlink_metadata(p).is_ok();
    for e in j.new.iter().rev() {
        let p = path_of(dir, e);
        // Moved in: gone from staging. A path the previous generation had
        // too holds the new file only while the previous one is still in
        // the backup folder (moved back, it holds the previous one, which
        // may have the same content).
        let moved_in = !present(&path_of(&staging, e));
        let aside_too = j.aside.iter().any(|a| a.path == e.path);
        if moved_in && (!aside_too || present(&path_of(&backup, e))) && holds(&p, e) {
            steps.at(&p, "cannot remove a file of the stopped run")?;
            std::fs::remove_file(&p)
                .map_err(Error::io(&p, "cannot remove a file of the stopped run"))?;
            remove_empty_parents(dir, &relative(&e.path).unwrap_or_default());
        }
    }
    let mut blocked = Vec::new();
    for e in &j.aside {
        let (b, p) = (path_of(&backup, e), path_of(dir, e));
        if !present(&b) {
            continue; // never moved aside, or already put back
        }
        if present(&p) {
            if holds(&p, e) {
                let _ = std::fs::remove_file(&b);
            } else {
                blocked.push(p.display().to_string());
            }
            continue;
        }
        steps.at(&p, PUT_BACK)?;
        make_parents(dir, &relative(&e.path).unwrap_or_default(), PUT_BACK)?;
        rename(&b, &p, &p, PUT_BACK)?;
    }
    if !blocked.is_empty() {
        return Err(Error::Folder {
            dir: dir.to_path_buf(),
            problem: FolderProblem::Unfinished,
            message: format!(
                "the previous run's files cannot be put back: {} stand in the way (they hold neither that run's content nor the stopped one's); move them out of the folder and run again (the previous files wait in {})",
                blocked.join(", "),
                backup.display()
            ),
        });
    }
    // The journal goes before the staging folder: while the journal is
    // there, staging tells which new files were moved in.
    let journal = dir.join(JOURNAL);
    steps.at(&journal, "cannot remove the swap's journal")?;
    std::fs::remove_file(&journal)
        .map_err(Error::io(&journal, "cannot remove the swap's journal"))?;
    sync_dir(dir);
    let _ = std::fs::remove_dir_all(&staging);
    let _ = std::fs::remove_dir_all(&backup);
    Ok(())
}

/// Finishes or undoes the swap that a stopped run left in `dir` (its
/// journal says which files): finished when its `.generation` was written,
/// else undone. Nothing to do without a journal. Called by a run holding
/// the folder's lock.
pub fn recover(dir: &Path, hook: &mut Option<SwapHook>) -> Result<()> {
    let Some(j) = record::read_journal(dir)? else {
        return Ok(());
    };
    let mut steps = Steps::new(hook, Phase::Recover);
    match record::read_manifest(dir)? {
        Record::Ours(m) if m.id == j.id => {
            finish(dir, &j, &mut steps);
            Ok(())
        }
        _ => undo(dir, &j, &mut steps).map_err(|e| match e {
            e @ Error::Folder { .. } => e,
            e => Error::Folder {
                dir: dir.to_path_buf(),
                problem: FolderProblem::Unfinished,
                message: format!(
                    "a run into this folder was stopped during its swap, and putting the previous run's files back failed: {}; the next run tries again",
                    chain(&e)
                ),
            },
        }),
    }
}
