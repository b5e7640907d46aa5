//! The exports of docs/DESIGN.md section 7 (counts.npy, free.npy,
//! meta.json, and when asked sets.npy with set_table.npy) and report.json.
//!
//! .npy headers come from npyz; the data is a straight copy of the voxel
//! arrays (npyz writes element by element, about ten times slower on the
//! 50 MB of set ids of a large grid).

use super::{OutputTimings, atomic_write_with, write_json};
use crate::engine::{Build, Engine};
use crate::error::{Error, Result};
use crate::gpu::AdapterSummary;
use crate::measures::Measures;
use crate::scene::Scene;
use npyz::WriterBuilder;
use rayon::prelude::*;
use serde::Serialize;
use std::io::Write;
use std::path::{Path, PathBuf};

/// Element types written to .npy files.
pub trait NpyElement: bytemuck::Pod + npyz::AutoSerialize {
    fn to_le(self) -> Self;
}

impl NpyElement for u8 {
    fn to_le(self) -> Self {
        self
    }
}

impl NpyElement for u16 {
    fn to_le(self) -> Self {
        self.to_le()
    }
}

impl NpyElement for u32 {
    fn to_le(self) -> Self {
        self.to_le()
    }
}

impl NpyElement for u64 {
    fn to_le(self) -> Self {
        self.to_le()
    }
}

/// Writes `data` (C order, `shape`) as a .npy file, atomically.
pub fn write_npy<T: NpyElement>(path: &Path, shape: &[usize], data: &[T]) -> Result<()> {
    let n: usize = shape.iter().product();
    if n != data.len() {
        return Err(Error::Internal(format!(
            "{}: {} values do not fill the shape {shape:?}",
            path.display(),
            data.len()
        )));
    }
    let shape: Vec<u64> = shape.iter().map(|&d| d as u64).collect();
    atomic_write_with(path, |w| {
        npyz::WriteOptions::<T>::new()
            .default_dtype()
            .shape(&shape)
            .writer(&mut *w)
            .write_header_only()?;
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
pub struct Meta<'a> {
    /// How to index the arrays, in words.
    pub layout: &'static str,
    /// "uint8", or "uint16" when the scene has more than 255 landmarks.
    pub counts_dtype: &'static str,
    pub origin: [f64; 2],
    pub cell_size: f64,
    /// [T, ny, nx].
    pub shape: [usize; 3],
    pub theta_step_deg: f64,
    /// theta_k of every layer k, degrees.
    pub layer_theta_deg: Vec<f64>,
    /// The one sensor's opening (`null` for a scene with `[[sensors]]`).
    pub fov_deg: Option<f64>,
    pub effective_fov_deg: Option<f64>,
    /// `null` when infinite; with `[[sensors]]` the farthest range.
    pub range: Option<f64>,
    pub min_landmarks: u32,
    /// The `[[sensors]]` of the scene (absent for `[sensor]` alone).
    #[serde(skip_serializing_if = "Option::is_none")]
    pub sensors: Option<Vec<HeadReport>>,
    /// [[x, y], ...] in file order (landmark b is bit b of a set).
    pub landmarks: Vec<[f64; 2]>,
    pub landmark_names: Vec<String>,
    /// "cpu" or "gpu".
    pub backend: String,
    /// The arrays written (`sets` and `set_table` null unless asked for).
    pub files: MetaFiles,
    /// The occupancy map the workspace came from (null for a drawn one).
    pub map: Option<&'a crate::map::MapInfo>,
    #[serde(flatten)]
    pub measures: Measures,
}

#[derive(Serialize)]
pub struct MetaFiles {
    pub counts: &'static str,
    pub sets: Option<&'static str>,
    pub set_table: Option<&'static str>,
    pub free: &'static str,
}

impl<'a> Meta<'a> {
    pub fn new(scene: &'a Scene, engine: &Engine, build: &Build, sets: bool) -> Meta<'a> {
        let g = &build.grid;
        let step = scene.grid.theta_step_deg;
        Meta {
            layout: "counts[k, i, j] and sets[k, i, j]: layer k (orientation theta_k = k * theta_step_deg, covering theta_k +- step/2), row i (y = origin[1] + (i + 0.5) * cell_size, row 0 at the bottom), column j (x = origin[0] + (j + 0.5) * cell_size); free[i, j]; set_table[s, w]: bits 64 w .. 64 w + 63 of landmark set s (bit b = landmark b; set 0 is empty); C order",
            counts_dtype: if wide_counts(scene) {
                "uint16"
            } else {
                "uint8"
            },
            origin: [g.origin.x, g.origin.y],
            cell_size: g.h,
            shape: [g.layers, g.ny, g.nx],
            theta_step_deg: step,
            layer_theta_deg: (0..g.layers).map(|k| k as f64 * step).collect(),
            fov_deg: scene.sensors.only().map(|h| h.fov.to_degrees()),
            effective_fov_deg: scene.sensors.only().map(|h| h.fov.to_degrees() - step),
            range: scene.sensors.range(),
            min_landmarks: scene.sensors.min_landmarks,
            sensors: HeadReport::listed(scene),
            landmarks: scene.landmarks.iter().map(|l| [l.pos.x, l.pos.y]).collect(),
            landmark_names: (0..scene.landmarks.len())
                .map(|b| scene.landmark_label(b))
                .collect(),
            backend: engine.backend_name().to_string(),
            files: MetaFiles {
                counts: "counts.npy",
                sets: sets.then_some("sets.npy"),
                set_table: sets.then_some("set_table.npy"),
                free: "free.npy",
            },
            measures: build.measures.clone(),
            map: scene.map.as_ref(),
        }
    }
}

/// Writes counts.npy, free.npy, meta.json and, when `sets`, sets.npy and
/// set_table.npy; returns their paths.
pub fn write_exports(
    dir: &Path,
    scene: &Scene,
    engine: &Engine,
    build: &Build,
    sets: bool,
) -> Result<Vec<PathBuf>> {
    let g = &build.grid;
    let shape = [g.layers, g.ny, g.nx];
    let counts = dir.join("counts.npy");
    let free = dir.join("free.npy");
    let set_files = [dir.join("sets.npy"), dir.join("set_table.npy")];
    // Beyond 255 landmarks a voxel may count more than a byte holds: the
    // layers' counts saturate at 255 (which decides counts >= l exactly,
    // as l <= 255), and counts.npy is then written as uint16 from the
    // sets' sizes, exact.
    let wide = wide_counts(scene);
    let table = match (&build.layers.sets, sets || wide) {
        (_, false) => None,
        (Some(s), true) => Some(s.to_table()?),
        (None, true) => {
            return Err(Error::Internal(
                "landmark sets were asked to be written of layers without them".into(),
            ));
        }
    };
    let (a, (b, c)) = rayon::join(
        || match (&table, wide) {
            (Some(t), true) => write_npy(&counts, &shape, &exact_counts(t)),
            _ => write_npy(&counts, &shape, &build.layers.counts),
        },
        || {
            rayon::join(
                || match (&table, sets) {
                    (Some(s), true) => {
                        write_npy(&set_files[0], &shape, &s.ids)?;
                        write_npy(&set_files[1], &[s.len(), s.words], &s.table)
                    }
                    _ => Ok(()),
                },
                || write_npy(&free, &[g.ny, g.nx], &build.free),
            )
        },
    );
    a?;
    b?;
    c?;
    let meta = dir.join("meta.json");
    write_json(&meta, &Meta::new(scene, engine, build, sets))?;
    let mut files = vec![counts];
    if sets {
        files.extend(set_files);
    }
    files.extend([free, meta]);
    Ok(files)
}

/// Whether counts.npy is uint16: more landmarks than a byte counts.
pub fn wide_counts(scene: &Scene) -> bool {
    scene.landmarks.len() > u8::MAX as usize
}

/// Every voxel's count as its set's size (u16: at most 65,535 landmarks,
/// [`crate::scene::MAX_LANDMARKS`]).
fn exact_counts(t: &crate::layers::SetTable) -> Vec<u16> {
    let size: Vec<u16> = t
        .table
        .chunks(t.words)
        .map(|w| w.iter().map(|x| x.count_ones()).sum::<u32>() as u16)
        .collect();
    t.ids.par_iter().map(|&id| size[id as usize]).collect()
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

/// report.json's `sensor`: for `[sensor]` alone its range and opening; with
/// `[[sensors]]` the farthest range, no opening, and the list.
#[derive(Serialize)]
struct ReportSensor {
    range: Option<f64>,
    fov_deg: Option<f64>,
    effective_fov_deg: Option<f64>,
    min_landmarks: u32,
    #[serde(skip_serializing_if = "Option::is_none")]
    sensors: Option<Vec<HeadReport>>,
}

/// One of `[[sensors]]` in report.json and meta.json.
#[derive(Serialize)]
pub struct HeadReport {
    pub name: String,
    pub yaw_deg: f64,
    pub fov_deg: f64,
    /// fov_deg - theta_step_deg: the opening a whole layer keeps.
    pub effective_fov_deg: f64,
    /// `null` when infinite.
    pub range: Option<f64>,
    pub min_range: f64,
    /// Mounting position in the robot's frame (x along the heading, y to
    /// its left); 0, 0 at the robot's centre.
    pub x: f64,
    pub y: f64,
}

impl HeadReport {
    /// The scene's `[[sensors]]`, or `None` for `[sensor]` alone.
    pub fn listed(scene: &Scene) -> Option<Vec<HeadReport>> {
        let step = scene.grid.theta_step_deg;
        scene.sensors.listed.then(|| {
            (scene.sensors.list.iter())
                .map(|h| HeadReport {
                    name: h.name.clone(),
                    yaw_deg: h.yaw.to_degrees(),
                    fov_deg: h.fov.to_degrees(),
                    effective_fov_deg: h.fov.to_degrees() - step,
                    range: h.range,
                    min_range: h.min_range,
                    x: h.offset.x,
                    y: h.offset.y,
                })
                .collect()
        })
    }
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
    /// The occupancy map the workspace came from (null for a drawn one).
    map: Option<&'a crate::map::MapInfo>,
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
    let g = &build.grid;
    let step = scene.grid.theta_step_deg;
    let report = Report {
        scene: ReportScene {
            name: &scene.name,
            origin: &scene.origin,
        },
        map: scene.map.as_ref(),
        grid: ReportGrid {
            origin: [g.origin.x, g.origin.y],
            cell_size: g.h,
            nx: g.nx,
            ny: g.ny,
            layers: g.layers,
            theta_step_deg: step,
            voxels: g.voxels(),
            free_cells: build.free.iter().filter(|&&f| f != 0).count(),
        },
        sensor: ReportSensor {
            range: scene.sensors.range(),
            fov_deg: scene.sensors.only().map(|h| h.fov.to_degrees()),
            effective_fov_deg: scene.sensors.only().map(|h| h.fov.to_degrees() - step),
            min_landmarks: scene.sensors.min_landmarks,
            sensors: HeadReport::listed(scene),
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
    fn npy_round_trips_through_npyz() {
        let dir = tempfile::tempdir().unwrap();
        let p = dir.path().join("a.npy");
        let data: Vec<u64> = (0..24).map(|v| v * 0x0101_0101_0101).collect();
        write_npy(&p, &[2, 3, 4], &data).unwrap();
        let bytes = std::fs::read(&p).unwrap();
        let npy = npyz::NpyFile::new(&bytes[..]).unwrap();
        assert_eq!(npy.shape(), &[2, 3, 4]);
        assert_eq!(npy.into_vec::<u64>().unwrap(), data);
        assert!(matches!(
            write_npy(&p, &[5], &data),
            Err(Error::Internal(_))
        ));
    }
}
