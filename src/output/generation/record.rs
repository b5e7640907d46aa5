//! What an output folder records of its generation: `.generation`, the
//! files of the current one with their sizes and SHA-256 digests, and,
//! while a swap is under way, `.swap`, the journal from which a later run
//! finishes or undoes it ([`super::swap`]). Both are JSON written whole
//! ([`crate::output::write_json`]) and are believed only when their
//! `generator` and `format` are this program's: anything else vouches for
//! no file.

use crate::error::{Error, FolderProblem, Result};
use serde::{Deserialize, Serialize};
use std::io::Read;
use std::path::{Path, PathBuf};

/// The record of a folder's current generation.
pub const MANIFEST: &str = ".generation";

/// The journal of a swap under way.
pub const JOURNAL: &str = ".swap";

/// The `generator` of every record this program writes.
pub const GENERATOR: &str = "locspace-gpu";

/// The records' format; a record of another format vouches for no file.
pub const FORMAT: u32 = 2;

/// One file of a generation.
#[derive(Clone, Debug, PartialEq, Eq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Entry {
    /// Relative to the folder, names joined by `/`.
    pub path: String,
    /// Its length.
    pub bytes: u64,
    /// SHA-256 of its content, lower-case hex (as `sha256sum` prints it).
    pub sha256: String,
}

/// `.generation`: the files a run wrote into the folder, as it wrote them.
#[derive(Clone, Debug, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Manifest {
    /// [`GENERATOR`].
    pub generator: String,
    /// [`FORMAT`].
    pub format: u32,
    /// The command that wrote them (`build`, `graph`, `plan`, ...).
    pub command: String,
    /// Names the generation; the journal of the swap that brought it in
    /// has the same.
    pub id: String,
    /// Sorted by path.
    pub files: Vec<Entry>,
}

/// `.swap`: a swap under way, written before its first move.
#[derive(Clone, Debug, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Journal {
    /// [`GENERATOR`].
    pub generator: String,
    /// [`FORMAT`].
    pub format: u32,
    /// The id of the generation moved in (its manifest's).
    pub id: String,
    /// The staging folder (a name in the folder) of the files moved in.
    pub staging: String,
    /// The folder (a name in the folder) the previous files are moved to.
    pub backup: String,
    /// The previous generation's files, moved aside in this order.
    pub aside: Vec<Entry>,
    /// The new generation's files, moved in in this order.
    pub new: Vec<Entry>,
}

/// What a folder's `.generation` says.
#[derive(Clone, Debug)]
pub enum Record {
    /// There is none.
    None,
    /// This program's record.
    Ours(Manifest),
    /// One this version cannot believe (why, in words): an older
    /// locspace-gpu's list without digests, a newer format, or not this
    /// program's. It vouches for no file.
    Unknown(String),
}

/// `rel` (an entry's path) as a path under a folder, when it is one: plain
/// names only, no `..`, no root.
pub fn relative(rel: &str) -> Option<PathBuf> {
    let parts: Vec<&str> = rel.split('/').collect();
    let plain = |p: &&str| !p.is_empty() && *p != "." && *p != "..";
    (!rel.is_empty() && parts.iter().all(plain)).then(|| parts.iter().collect())
}

/// The size and SHA-256 digest of the file at `path`.
pub fn digest(path: &Path) -> std::io::Result<(u64, String)> {
    use sha2::Digest;
    let mut f = std::fs::File::open(path)?;
    let mut h = sha2::Sha256::new();
    let mut buf = vec![0u8; 1 << 20];
    let mut bytes = 0u64;
    loop {
        let n = f.read(&mut buf)?;
        if n == 0 {
            break;
        }
        h.update(&buf[..n]);
        bytes += n as u64;
    }
    let hex = h.finalize().iter().map(|b| format!("{b:02x}")).collect();
    Ok((bytes, hex))
}

/// The entry of the file `rel` under `root`.
pub fn entry_of(root: &Path, rel: &str) -> std::io::Result<Entry> {
    let (bytes, sha256) = digest(&root.join(relative(rel).unwrap_or_default()))?;
    Ok(Entry {
        path: rel.to_string(),
        bytes,
        sha256,
    })
}

/// Whether `path` is a plain file (not a link) holding what `e` records.
pub fn holds(path: &Path, e: &Entry) -> bool {
    let plain = std::fs::symlink_metadata(path).is_ok_and(|m| m.is_file() && m.len() == e.bytes);
    plain && digest(path).is_ok_and(|(n, d)| n == e.bytes && d == e.sha256)
}

/// Reads `dir`'s `.generation`.
pub fn read_manifest(dir: &Path) -> Result<Record> {
    let path = dir.join(MANIFEST);
    let text = match std::fs::read_to_string(&path) {
        Ok(t) => t,
        Err(e) if e.kind() == std::io::ErrorKind::NotFound => return Ok(Record::None),
        Err(e) => return Err(Error::io(&path, "cannot read the folder's record")(e)),
    };
    let Ok(v) = serde_json::from_str::<serde_json::Value>(&text) else {
        return Ok(Record::Unknown(
            "a list without digests, of an older locspace-gpu".into(),
        ));
    };
    if let Some(why) = foreign(&v) {
        return Ok(Record::Unknown(why));
    }
    match serde_json::from_value::<Manifest>(v) {
        Ok(m) if m.files.iter().all(|e| relative(&e.path).is_some()) => Ok(Record::Ours(m)),
        _ => Ok(Record::Unknown("not a record this version can read".into())),
    }
}

/// Why a record is not one of this version's, if it is not.
fn foreign(v: &serde_json::Value) -> Option<String> {
    if v["generator"].as_str() != Some(GENERATOR) {
        return Some("not written by locspace-gpu".into());
    }
    match v["format"].as_u64() {
        Some(f) if f == FORMAT as u64 => None,
        Some(f) if f > FORMAT as u64 => {
            Some(format!("of format {f}, written by a newer locspace-gpu"))
        }
        _ => Some("of an older locspace-gpu".into()),
    }
}

/// Reads `dir`'s `.swap`, if there is one.
pub fn read_journal(dir: &Path) -> Result<Option<Journal>> {
    let path = dir.join(JOURNAL);
    let text = match std::fs::read_to_string(&path) {
        Ok(t) => t,
        Err(e) if e.kind() == std::io::ErrorKind::NotFound => return Ok(None),
        Err(e) => return Err(Error::io(&path, "cannot read the journal of a swap")(e)),
    };
    let unreadable = |why: String| Error::Folder {
        dir: dir.to_path_buf(),
        problem: FolderProblem::Unfinished,
        message: format!(
            "a run's swap of its files was stopped, and its journal {} cannot be used ({why}); leave the folder as it is for the locspace-gpu that wrote it, or move your own files out and remove the folder",
            path.display()
        ),
    };
    let v: serde_json::Value =
        serde_json::from_str(&text).map_err(|e| unreadable(format!("not JSON: {e}")))?;
    if let Some(why) = foreign(&v) {
        return Err(unreadable(why));
    }
    let j: Journal = serde_json::from_value(v).map_err(|e| unreadable(e.to_string()))?;
    let simple = |n: &str, prefix: &str| {
        n.starts_with(prefix) && relative(n).is_some_and(|p| p.components().count() == 1)
    };
    let paths_ok = j
        .aside
        .iter()
        .chain(&j.new)
        .all(|e| relative(&e.path).is_some());
    if !(simple(&j.staging, super::STAGING) && simple(&j.backup, super::BACKUP) && paths_ok) {
        return Err(unreadable("it names paths outside the folder".into()));
    }
    Ok(Some(j))
}

/// Flushes the folder's entries to disk (the names a rename changed), where
/// the system allows it.
pub fn sync_dir(dir: &Path) {
    if let Ok(d) = std::fs::File::open(dir) {
        let _ = d.sync_all();
    }
}
