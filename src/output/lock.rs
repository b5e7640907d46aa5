//! One run per output folder: a lock file (`.lock`, naming the process)
//! created exclusively when a command starts writing into a folder and
//! removed when it is done, so that two runs into one folder cannot mix
//! their files. A lock whose process is gone is taken over. And one kind of
//! run per folder: `sweep_marks` tells a sweep's folder, which a
//! generation's run refuses (the generation's record tells the other way
//! round, `super::generation::holds_generation`).

use crate::error::{Error, FolderProblem, Result};
use std::path::{Path, PathBuf};

/// A lock on an output folder: the file `.lock` in it, created exclusively
/// and naming the process, removed when dropped. A lock whose process is
/// gone (a run killed with SIGKILL) is taken over where that can be told
/// (Linux: /proc).
pub struct FolderLock {
    path: PathBuf,
}

impl FolderLock {
    pub fn take(dir: &Path) -> Result<FolderLock> {
        let path = dir.join(".lock");
        let me = format!("{}\n", std::process::id());
        for _ in 0..2 {
            match std::fs::OpenOptions::new()
                .write(true)
                .create_new(true)
                .open(&path)
            {
                Ok(mut f) => {
                    use std::io::Write;
                    f.write_all(me.as_bytes())
                        .map_err(Error::io(&path, "cannot write lock file"))?;
                    return Ok(FolderLock { path });
                }
                Err(e) if e.kind() == std::io::ErrorKind::AlreadyExists => {
                    let holder = std::fs::read_to_string(&path).unwrap_or_default();
                    let pid = holder.trim().parse::<u32>().ok();
                    if pid.is_some_and(process_is_gone) {
                        // Stale: its process died without cleaning up.
                        let _ = std::fs::remove_file(&path);
                        continue;
                    }
                    return Err(Error::Folder {
                        dir: dir.to_path_buf(),
                        problem: FolderProblem::Busy,
                        message: format!(
                            "in use by another run (process {}, lock file {}); wait for it, or use another folder (remove the lock file only if no run uses the folder)",
                            pid.map_or("unknown".into(), |p| p.to_string()),
                            path.display()
                        ),
                    });
                }
                Err(e) => return Err(Error::io(&path, "cannot create lock file")(e)),
            }
        }
        Err(Error::Folder {
            dir: dir.to_path_buf(),
            problem: FolderProblem::Busy,
            message: "another run took the folder while a stale lock was removed".into(),
        })
    }
}

impl Drop for FolderLock {
    fn drop(&mut self) {
        let _ = std::fs::remove_file(&self.path);
    }
}

/// The files that mark a sweep's folder (written from a sweep's start: its
/// state and results.json) that `dir` holds.
pub(super) fn sweep_marks(dir: &Path) -> Vec<&'static str> {
    ["state.json", "results.json"]
        .into_iter()
        .filter(|n| dir.join(n).is_file())
        .collect()
}

/// True when no live process `pid` exists, as far as this system can tell
/// (false where it cannot). A zombie (killed, not yet reaped) is gone.
pub(super) fn process_is_gone(pid: u32) -> bool {
    let proc = Path::new("/proc");
    if !proc.join("self").exists() {
        return false;
    }
    match std::fs::read_to_string(proc.join(pid.to_string()).join("stat")) {
        Err(_) => true,
        // "pid (name) S ...": the state follows the last ')'.
        Ok(stat) => stat
            .rsplit_once(')')
            .is_some_and(|(_, rest)| rest.trim_start().starts_with(['Z', 'X'])),
    }
}
