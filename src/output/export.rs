//! The exports of DESIGN.md section 7 (counts.npy, masks.npy, free.npy,
//! meta.json) and report.json.
//!
//! The .npy writer is our own (format version 1.0, little-endian, C order):
//! the header is a dozen bytes of text and the data a straight copy of the
//! voxel arrays, which is much faster than serialising element by element.

use super::{OutputTimings, atomic_write, atomic_write_with};
use crate::engine::{Build, Engine};
use crate::error::{Error, Result};
use crate::gpu::AdapterSummary;
use crate::measures::Measures;
use crate::scene::Scene;
use serde::Serialize;
use std::io::Write;
use std::path::{Path, PathBuf};

/// Element types the .npy writer knows.
pub trait NpyElement: bytemuck::Pod {
    /// numpy `descr` string.
    const DESCR: &'static str;
    fn to_le(self) -> Self;
}

impl NpyElement for u8 {
    const DESCR: &'static str = "|u1";
    fn to_le(self) -> Self {
        self
    }
}

impl NpyElement for u64 {
    const DESCR: &'static str = "<u8";
    fn to_le(self) -> Self {
        self.to_le()
    }
}

/// The .npy header (magic, version 1.0, length, dict padded to 64 bytes).
pub fn npy_header(descr: &str, shape: &[usize]) -> Vec<u8> {
    let dims: Vec<String> = shape.iter().map(|d| d.to_string()).collect();
    let shape_txt = match dims.len() {
        1 => format!("({},)", dims[0]),
        _ => format!("({})", dims.join(", ")),
    };
    let mut dict =
        format!("{{'descr': '{descr}', 'fortran_order': False, 'shape': {shape_txt}, }}");
    let unpadded = 10 + dict.len() + 1;
    dict.push_str(&" ".repeat(unpadded.next_multiple_of(64) - unpadded));
    dict.push('\n');
    let mut out = Vec::with_capacity(10 + dict.len());
    out.extend_from_slice(b"\x93NUMPY\x01\x00");
    out.extend_from_slice(&(dict.len() as u16).to_le_bytes());
    out.extend_from_slice(dict.as_bytes());
    out
}

/// Writes `data` (C order, `shape`) as a .npy file, atomically.
pub fn write_npy<T: NpyElement>(path: &Path, shape: &[usize], data: &[T]) -> Result<()> {
    let n: usize = shape.iter().product();
    if n != data.len() {
        return Err(Error::Usage(format!(
            "{}: {} values do not fill the shape {shape:?}",
            path.display(),
            data.len()
        )));
    }
    let header = npy_header(T::DESCR, shape);
    atomic_write_with(path, |w| {
        w.write_all(&header)?;
        if cfg!(target_endian = "little") {
            w.write_all(bytemuck::cast_slice(data))
        } else {
            for chunk in data.chunks(1 << 16) {
                let le: Vec<T> = chunk.iter().map(|v| v.to_le()).collect();
                w.write_all(bytemuck::cast_slice(&le))?;
            }
            Ok(())
        }
    })
}

/// meta.json: what a reader of the .npy files needs (DESIGN.md section 7),
/// with the measures of section 4 at the top level.
#[derive(Serialize)]
pub struct Meta {
    /// How to index the arrays, in words.
    pub layout: &'static str,
    pub origin: [f64; 2],
    pub cell_size: f64,
    /// [T, ny, nx].
    pub shape: [usize; 3],
    pub theta_step_deg: f64,
    /// theta_k of every layer k, degrees.
    pub layer_theta_deg: Vec<f64>,
    pub fov_deg: f64,
    pub effective_fov_deg: f64,
    /// `null` when infinite.
    pub range: Option<f64>,
    pub min_landmarks: u32,
    /// [[x, y], ...] in file order (bit b of masks = landmark b).
    pub landmarks: Vec<[f64; 2]>,
    pub landmark_names: Vec<String>,
    /// "cpu" or "gpu".
    pub backend: String,
    /// The arrays written ("masks" is null with more than 64 landmarks).
    pub files: MetaFiles,
    #[serde(flatten)]
    pub measures: Measures,
}

#[derive(Serialize)]
pub struct MetaFiles {
    pub counts: &'static str,
    pub masks: Option<&'static str>,
    pub free: &'static str,
}

impl Meta {
    pub fn new(scene: &Scene, engine: &Engine, build: &Build) -> Meta {
        let g = &engine.env.grid;
        let step = scene.grid.theta_step_deg;
        Meta {
            layout: "counts[k, i, j] and masks[k, i, j]: layer k (orientation theta_k = k * theta_step_deg, covering theta_k +- step/2), row i (y = origin[1] + (i + 0.5) * cell_size, row 0 at the bottom), column j (x = origin[0] + (j + 0.5) * cell_size); free[i, j]; C order",
            origin: [g.origin.x, g.origin.y],
            cell_size: g.h,
            shape: [g.layers, g.ny, g.nx],
            theta_step_deg: step,
            layer_theta_deg: (0..g.layers).map(|k| k as f64 * step).collect(),
            fov_deg: scene.sensor.fov.to_degrees(),
            effective_fov_deg: scene.sensor.fov.to_degrees() - step,
            range: scene.sensor.range,
            min_landmarks: scene.sensor.min_landmarks,
            landmarks: scene.landmarks.iter().map(|l| [l.pos.x, l.pos.y]).collect(),
            landmark_names: (0..scene.landmarks.len())
                .map(|b| scene.landmark_label(b))
                .collect(),
            backend: engine.backend_name().to_string(),
            files: MetaFiles {
                counts: "counts.npy",
                masks: build.layers.masks.as_ref().map(|_| "masks.npy"),
                free: "free.npy",
            },
            measures: build.measures.clone(),
        }
    }
}

/// Writes counts.npy, masks.npy (when there are sets), free.npy and
/// meta.json; returns their paths.
pub fn write_exports(
    dir: &Path,
    scene: &Scene,
    engine: &Engine,
    build: &Build,
) -> Result<Vec<PathBuf>> {
    let g = &engine.env.grid;
    let shape = [g.layers, g.ny, g.nx];
    let counts = dir.join("counts.npy");
    let masks = dir.join("masks.npy");
    let free = dir.join("free.npy");
    let (a, (b, c)) = rayon::join(
        || write_npy(&counts, &shape, &build.layers.counts),
        || {
            rayon::join(
                || match &build.layers.masks {
                    Some(m) => write_npy(&masks, &shape, m).map(|_| true),
                    None => {
                        // A stale masks.npy from an earlier run would be read
                        // as this run's.
                        let _ = std::fs::remove_file(&masks);
                        Ok(false)
                    }
                },
                || write_npy(&free, &[g.ny, g.nx], &engine.env.free),
            )
        },
    );
    a?;
    let wrote_masks = b?;
    c?;
    let meta = dir.join("meta.json");
    write_json(&meta, &Meta::new(scene, engine, build))?;
    let mut files = vec![counts];
    if wrote_masks {
        files.push(masks);
    }
    files.extend([free, meta]);
    Ok(files)
}

/// Pretty JSON, atomically.
pub fn write_json<T: Serialize>(path: &Path, value: &T) -> Result<()> {
    let mut bytes = serde_json::to_vec_pretty(value).map_err(|e| Error::Io {
        path: path.to_path_buf(),
        action: "cannot serialise",
        source: std::io::Error::other(e.to_string()),
    })?;
    bytes.push(b'\n');
    atomic_write(path, &bytes)
}

#[derive(Serialize)]
struct ReportScene<'a> {
    name: &'a str,
    origin: &'a str,
}

#[derive(Serialize)]
struct ReportGrid {
    origin: [f64; 2],
    cell_size: f64,
    nx: usize,
    ny: usize,
    layers: usize,
    theta_step_deg: f64,
    voxels: usize,
    free_cells: usize,
}

#[derive(Serialize)]
struct ReportSensor {
    range: Option<f64>,
    fov_deg: f64,
    effective_fov_deg: f64,
    min_landmarks: u32,
}

#[derive(Serialize)]
struct ReportLandmark {
    index: usize,
    label: String,
    x: f64,
    y: f64,
}

#[derive(Serialize)]
struct ReportBackend<'a> {
    name: &'a str,
    description: String,
    adapter: Option<&'a AdapterSummary>,
    notice: Option<&'a str>,
}

#[derive(Serialize)]
struct ReportTimings<'a> {
    #[serde(flatten)]
    build: &'a crate::engine::Timings,
    output: &'a OutputTimings,
}

#[derive(Serialize)]
struct Report<'a> {
    scene: ReportScene<'a>,
    grid: ReportGrid,
    sensor: ReportSensor,
    landmarks: Vec<ReportLandmark>,
    backend: ReportBackend<'a>,
    measures: &'a Measures,
    timings: ReportTimings<'a>,
    files: &'a [String],
}

/// Writes report.json: scene, grid, sensor, backend and adapter, measures,
/// timings and the files written (names relative to the output folder).
pub fn write_report(
    path: &Path,
    scene: &Scene,
    engine: &Engine,
    build: &Build,
    output: &OutputTimings,
    files: &[String],
) -> Result<()> {
    let g = &engine.env.grid;
    let step = scene.grid.theta_step_deg;
    let report = Report {
        scene: ReportScene {
            name: &scene.name,
            origin: &scene.origin,
        },
        grid: ReportGrid {
            origin: [g.origin.x, g.origin.y],
            cell_size: g.h,
            nx: g.nx,
            ny: g.ny,
            layers: g.layers,
            theta_step_deg: step,
            voxels: g.voxels(),
            free_cells: engine.env.free.iter().filter(|&&f| f != 0).count(),
        },
        sensor: ReportSensor {
            range: scene.sensor.range,
            fov_deg: scene.sensor.fov.to_degrees(),
            effective_fov_deg: scene.sensor.fov.to_degrees() - step,
            min_landmarks: scene.sensor.min_landmarks,
        },
        landmarks: scene
            .landmarks
            .iter()
            .enumerate()
            .map(|(b, l)| ReportLandmark {
                index: b,
                label: scene.landmark_label(b),
                x: l.pos.x,
                y: l.pos.y,
            })
            .collect(),
        backend: ReportBackend {
            name: engine.backend_name(),
            description: engine.backend_description(),
            adapter: engine.adapter.as_ref(),
            notice: engine.notice.as_deref(),
        },
        measures: &build.measures,
        timings: ReportTimings {
            build: &build.timings,
            output,
        },
        files,
    };
    write_json(path, &report)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn header_is_padded_to_64_and_ends_with_newline() {
        for shape in [vec![3usize], vec![72, 256, 256], vec![1, 1]] {
            let h = npy_header("|u1", &shape);
            assert_eq!(h.len() % 64, 0);
            assert_eq!(*h.last().unwrap(), b'\n');
            let len = u16::from_le_bytes([h[8], h[9]]) as usize;
            assert_eq!(len + 10, h.len());
        }
        let h = npy_header("<u8", &[5]);
        assert!(String::from_utf8_lossy(&h).contains("'shape': (5,)"));
    }
}
