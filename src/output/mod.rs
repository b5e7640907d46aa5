//! Everything written to disk: report.json, the exports of docs/DESIGN.md
//! section 7 (.npy, meta.json), the other JSON files ([`files`]), the
//! optimiser's folder ([`sweep`]), the pictures, and what goes back into a
//! user's stack: nav2 costmap-filter masks ([`nav2`]), marker lists
//! ([`markers`]) and the browser report ([`html`]).
//!
//! Every file goes through [`atomic_write`] (or [`atomic_write_with`], or
//! [`write_json`] on top of it): it is written under a temporary name in the
//! same folder, flushed to disk and renamed into place, so an interrupted
//! run leaves either the old file or the new one, never half of one. This
//! module reads finished results; it never computes the localization space
//! itself.

pub mod dxf;
pub mod export;
pub mod files;
pub mod generation;
pub mod html;
pub mod lock;
pub mod markers;
pub mod nav2;
pub mod pictures;
pub mod route;
pub mod sweep;

use crate::engine::{Build, Engine};
use crate::error::{Error, Result};
use crate::scene::Scene;
use std::io::Write;
use std::path::{Path, PathBuf};
use std::sync::atomic::{AtomicU64, Ordering};
use std::time::Instant;

/// What `build` writes beyond the defaults.
#[derive(Clone, Debug, Default)]
pub struct OutputOptions {
    /// One picture per layer.
    pub layer_images: bool,
    /// The landmark set of every voxel (sets.npy, set_table.npy).
    pub sets: bool,
    /// nav2/: the costmap-filter masks and their parameters.
    pub nav2: Option<nav2::Nav2Options>,
    /// The marker lists beyond markers.csv (always written).
    pub markers: markers::MarkerFormats,
    /// report.html, the page to explore the build in a browser.
    pub html: bool,
}

/// nav2/ when asked for, markers.csv and the marker formats asked for.
fn write_stack_files(
    dir: &Path,
    read_from: &Path,
    scene: &Scene,
    build: &Build,
    opts: &OutputOptions,
) -> Result<Vec<PathBuf>> {
    let mut files = markers::write_marker_files(dir, None, (scene, None), build, &opts.markers)?;
    let nav2_dir = dir.join("nav2");
    if let Some(o) = &opts.nav2 {
        files.extend(nav2::write_nav2(
            &nav2_dir,
            &read_from.join("nav2"),
            &build.grid,
            &build.free,
            &build.localizable,
            o,
        )?);
    }
    Ok(files)
}

/// report.html when asked for.
fn write_report_page(
    dir: &Path,
    scene: &Scene,
    build: &Build,
    opts: &OutputOptions,
    map: Option<&crate::map::backdrop::Backdrop>,
) -> Result<Vec<PathBuf>> {
    let path = dir.join("report.html");
    if !opts.html {
        return Ok(Vec::new());
    }
    let input = html::HtmlInput {
        title: format!("{}: localization space", scene.name),
        scene,
        build,
        map,
        existing: None,
    };
    html::write_html(&path, &input)?;
    Ok(vec![path])
}

/// Marker in the names of temporary files; nothing else written contains it.
pub const TEMP_MARKER: &str = ".tmp-";

/// Writes `bytes` to `path` atomically: a temporary file in the same folder,
/// flushed to disk, then renamed over `path`.
pub fn atomic_write(path: &Path, bytes: &[u8]) -> Result<()> {
    atomic_write_with(path, |w| w.write_all(bytes))
}

/// Like [`atomic_write`], with the content streamed by `fill`. When `fill`
/// fails the temporary file is removed and `path` is left as it was.
pub fn atomic_write_with<F>(path: &Path, fill: F) -> Result<()>
where
    F: FnOnce(&mut std::io::BufWriter<std::fs::File>) -> std::io::Result<()>,
{
    static COUNTER: AtomicU64 = AtomicU64::new(0);
    let io_err = |action: &'static str| Error::io(path, action);
    let name = path
        .file_name()
        .ok_or_else(|| {
            io_err("cannot write file")(std::io::Error::other("the path has no file name"))
        })?
        .to_string_lossy()
        .into_owned();
    let dir = match path.parent() {
        Some(p) if !p.as_os_str().is_empty() => p.to_path_buf(),
        _ => PathBuf::from("."),
    };
    let tmp = dir.join(format!(
        ".{name}{TEMP_MARKER}{}-{}",
        std::process::id(),
        COUNTER.fetch_add(1, Ordering::Relaxed)
    ));
    let result = (|| -> std::io::Result<()> {
        let file = std::fs::File::create(&tmp)?;
        let mut w = std::io::BufWriter::with_capacity(1 << 20, file);
        fill(&mut w)?;
        let file = w.into_inner().map_err(|e| e.into_error())?;
        file.sync_data()?;
        drop(file);
        std::fs::rename(&tmp, path)
    })();
    if let Err(source) = result {
        let _ = std::fs::remove_file(&tmp);
        return Err(io_err("cannot write file")(source));
    }
    Ok(())
}

/// Removes from `dir` the temporary files of [`atomic_write`] left by runs
/// that were killed while writing (their process is gone). Called by a run
/// holding the folder's lock.
pub fn remove_stale_temporaries(dir: &Path) {
    let Ok(entries) = std::fs::read_dir(dir) else {
        return;
    };
    for e in entries.flatten() {
        let name = e.file_name().to_string_lossy().into_owned();
        let Some((_, rest)) = name.split_once(TEMP_MARKER) else {
            continue;
        };
        let pid = rest.split('-').next().and_then(|p| p.parse::<u32>().ok());
        if pid.is_some_and(|p| p != std::process::id() && lock::process_is_gone(p)) {
            let _ = std::fs::remove_file(e.path());
        }
    }
}

/// A binary PGM (P5, maxval 255) of `width` x `height` grey values, rows
/// top first, through `image`'s PNM encoder: the header is "P5", the width,
/// height and maxval separated by white space (netpbm's format; map_server
/// reads it through GraphicsMagick), then the bytes.
pub fn pgm(width: usize, height: usize, pixels: &[u8]) -> Result<Vec<u8>> {
    use image::ImageEncoder;
    use image::codecs::pnm::{PnmEncoder, PnmSubtype, SampleEncoding};
    let too_big = || Error::Internal(format!("PGM of {width} x {height} pixels: too large"));
    let (w, h) = (
        u32::try_from(width).map_err(|_| too_big())?,
        u32::try_from(height).map_err(|_| too_big())?,
    );
    let mut bytes = Vec::with_capacity(pixels.len() + 32);
    PnmEncoder::new(&mut bytes)
        .with_subtype(PnmSubtype::Graymap(SampleEncoding::Binary))
        .write_image(pixels, w, h, image::ExtendedColorType::L8)
        .map_err(|e| Error::Internal(format!("PGM of {width} x {height} pixels: {e}")))?;
    Ok(bytes)
}

/// YAML text of `value` through serde-saphyr, after `header` (comment
/// lines, each starting with "# "): the one way a YAML file is written.
/// Block lists are indented under their key (`  - name: ...`), as ROS
/// parameter files write them.
pub fn yaml_text<T: serde::Serialize>(header: &str, value: &T) -> Result<String> {
    let options = serde_saphyr::ser_options! { compact_list_indent: false };
    let body = serde_saphyr::to_string_with_options(value, options)
        .map_err(|e| Error::Internal(format!("cannot write YAML: {e}")))?;
    Ok(format!("{header}{body}"))
}

/// Pretty JSON with a final newline, atomically.
pub fn write_json<T: serde::Serialize + ?Sized>(path: &Path, value: &T) -> Result<()> {
    let mut bytes = serde_json::to_vec_pretty(value)
        .map_err(|e| Error::Internal(format!("{}: cannot serialise: {e}", path.display())))?;
    bytes.push(b'\n');
    atomic_write(path, &bytes)
}

/// Creates a folder (and its parents), with the path in the error.
pub fn create_dir(dir: &Path) -> Result<()> {
    std::fs::create_dir_all(dir).map_err(Error::io(dir, "cannot create output folder"))
}

/// Seconds spent writing, per part (the two parts run side by side).
#[derive(Clone, Debug, Default, serde::Serialize)]
pub struct OutputTimings {
    pub exports: f64,
    pub pictures: f64,
}

/// Writes the exports, the pictures and report.json of a build to `dir`
/// (created if needed) as one generation ([`generation`]): the files of the
/// folder's previous run are replaced only once all are written. Returns
/// the files now in the folder, sorted.
pub fn write_build(
    dir: &Path,
    scene: &Scene,
    engine: &Engine,
    build: &Build,
    opts: &OutputOptions,
) -> Result<Vec<PathBuf>> {
    let g = generation::Generation::begin(dir, "build")?;
    let (_, files) = g.write(|s| {
        let timings = write_build_into(s, scene, engine, build, opts)?;
        write_report_into(s, scene, engine, build, &timings)
    })?;
    Ok(files)
}

/// [`write_build`]'s files but report.json, written into the staging folder
/// `g` (the caller adds files of its own, then report.json last with
/// [`write_report_into`], and commits). Returns the time each part took.
pub fn write_build_into(
    g: &generation::Staging,
    scene: &Scene,
    engine: &Engine,
    build: &Build,
    opts: &OutputOptions,
) -> Result<OutputTimings> {
    let (dir, read_from) = (g.path(), g.dir());
    // The exports (mostly file writing) and the pictures (mostly drawing)
    // run side by side; each part's time is its own.
    let timed = |f: &dyn Fn() -> Result<()>| {
        let t = Instant::now();
        f().map(|()| t.elapsed().as_secs_f64())
    };
    let (exports, pictures) = rayon::join(
        || {
            timed(&|| {
                export::write_exports(dir, scene, engine, build, opts.sets)?;
                write_stack_files(dir, read_from, scene, build, opts)?;
                Ok(())
            })
        },
        || {
            timed(&|| {
                let map = crate::map::backdrop::for_map(scene.map.as_ref())?;
                pictures::write_pictures(dir, scene, build, opts, map.as_ref())?;
                write_report_page(dir, scene, build, opts, map.as_ref())?;
                Ok(())
            })
        },
    );
    Ok(OutputTimings {
        exports: exports?,
        pictures: pictures?,
    })
}

/// report.json, the last file of a build's generation: its `files` are the
/// generation's, every file staged in `g` and report.json itself (the list
/// the folder's record holds).
pub fn write_report_into(
    g: &generation::Staging,
    scene: &Scene,
    engine: &Engine,
    build: &Build,
    timings: &OutputTimings,
) -> Result<()> {
    let mut names = g.files()?;
    names.push("report.json".into());
    names.sort();
    names.dedup();
    export::write_report(
        &g.path().join("report.json"),
        scene,
        engine,
        build,
        timings,
        &names,
    )
}
