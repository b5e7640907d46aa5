//! report.html (DESIGN.md section 8, "report.html"): one self-contained page
//! to explore a build in a browser, the page template
//! (`assets/report.html`, HTML, CSS and script) with the build's data
//! inlined as one JSON object. Nothing is fetched: no network, no CDN.
//!
//! The data are packed so that a real map stays small (the 30 x 50 m
//! warehouse at 0.1 m, 300 x 500 x 72 voxels and 100 landmarks, in 3.1 MB):
//! the voxels as the canonical set id of each (the exports' set table,
//! DESIGN section 3), run-length encoded along each row of each
//! layer as LEB128 varint pairs (id, length); the set table as each set's
//! member count then its members as ascending deltas; the free cells and
//! the map's pixel classes as one byte each. Each stream is zlib-compressed
//! (flate2) and base64-encoded; the page inflates them with its own
//! inflate (RFC 1950/1951, synchronous, a few dozen lines) so it needs no
//! browser API beyond ECMAScript and canvas.
//!
//! Owns the payload's fields and their encoding; reads finished results.

use super::atomic_write;
use crate::engine::Build;
use crate::error::{Error, Result};
use crate::grid::Grid;
use crate::map::backdrop::Backdrop;
use crate::measures::Measures;
use crate::scene::{Scene, exact_degrees};
use serde::Serialize;
use std::io::Write;
use std::path::Path;

/// The page template; `__LOCSPACE_DATA__` is replaced by the payload.
const TEMPLATE: &str = include_str!("../../assets/report.html");
const SLOT: &str = "__LOCSPACE_DATA__";

/// Version of the payload's layout (the template reads this one).
pub const PAYLOAD_VERSION: u32 = 1;

/// What a page shows.
pub struct HtmlInput<'a> {
    pub title: String,
    pub scene: &'a Scene,
    /// Its layers must hold the landmark sets (its grid and free cells are
    /// the page's).
    pub build: &'a Build,
    pub map: Option<&'a Backdrop>,
    /// How many of the scene's landmarks (the first) were already
    /// installed (`optimize --existing`): the page draws them apart from
    /// the new ones. `None`: not such a placement.
    pub existing: Option<usize>,
}

/// A byte stream, zlib-compressed and base64-encoded, with its raw length.
#[derive(Serialize)]
struct Packed {
    bytes: usize,
    data: String,
}

#[derive(Serialize)]
struct GridPart {
    nx: usize,
    ny: usize,
    layers: usize,
    origin: [f64; 2],
    cell_size: f64,
    theta_step_deg: f64,
}

#[derive(Serialize)]
struct SensorsPart {
    /// The first sensor's range and opening (the only one of `[sensor]`).
    range: Option<f64>,
    fov_deg: f64,
    effective_fov_deg: f64,
    min_landmarks: u32,
    /// Every sensor: the page draws each one's cone at the pointer.
    heads: Vec<SensorPart>,
}

#[derive(Serialize)]
struct SensorPart {
    name: String,
    yaw_deg: f64,
    fov_deg: f64,
    range: Option<f64>,
    /// Mounting position in the robot's frame: the cone is drawn from it.
    x: f64,
    y: f64,
}

/// A mount zone (`kind` "mount": markers only in such zones) or a
/// no-mount zone (`kind` "no_mount"): its polygon, or for a mask the
/// cells whose centre is in it (row-major indices, row 0 at the bottom).
#[derive(Serialize)]
struct ZonePart {
    kind: &'static str,
    name: Option<String>,
    polygon: Option<Vec<[f64; 2]>>,
    cells: Option<Vec<usize>>,
}

#[derive(Serialize)]
struct LandmarkPart {
    name: String,
    x: f64,
    y: f64,
    normal_deg: Option<f64>,
    /// Only with a cone.
    max_incidence_deg: Option<f64>,
    min_range: f64,
    range: Option<f64>,
    /// `existing` or `new` in a placement around markers already
    /// installed; null otherwise.
    status: Option<&'static str>,
}

#[derive(Serialize)]
struct MapPart {
    width: usize,
    height: usize,
    origin: [f64; 2],
    resolution: f64,
    /// One class a pixel (0 free, 1 occupied, 2 unknown), rows top first.
    classes: Packed,
}

#[derive(Serialize)]
struct Payload<'a> {
    version: u32,
    title: &'a str,
    scene: &'a str,
    origin: &'a str,
    grid: GridPart,
    sensor: SensorsPart,
    landmarks: Vec<LandmarkPart>,
    /// Where markers may be mounted, the page outlines them.
    zones: Vec<ZonePart>,
    /// report.json's measures (without the component list).
    measures: Measures,
    /// Runs of (set id, length) per row i of each layer k, k major.
    voxels: Packed,
    runs: usize,
    /// Per set: member count, then the members as ascending deltas.
    sets: Packed,
    set_count: usize,
    /// Largest set (the most landmarks any voxel counts).
    max_count: usize,
    free: Packed,
    map: Option<MapPart>,
}

/// The payload's zones: no-mount zones, then mount zones.
fn zone_parts(scene: &Scene, g: &Grid) -> Vec<ZonePart> {
    let z = &scene.mount_zones;
    let kinds =
        (z.forbidden.iter().map(|r| ("no_mount", r))).chain(z.allowed.iter().map(|r| ("mount", r)));
    kinds
        .map(|(kind, r)| ZonePart {
            kind,
            name: r.name.clone(),
            polygon: r
                .polygon()
                .map(|ring| ring.iter().map(|p| [p.x, p.y]).collect()),
            cells: r.mask().map(|m| {
                (0..g.cells())
                    .filter(|&c| m.contains(g.cell_center(c / g.nx, c % g.nx)))
                    .collect()
            }),
        })
        .collect()
}

/// LEB128 unsigned varint.
fn varint(out: &mut Vec<u8>, mut v: u64) {
    while v >= 0x80 {
        out.push((v as u8) | 0x80);
        v >>= 7;
    }
    out.push(v as u8);
}

/// Standard base64 with padding.
pub fn base64(bytes: &[u8]) -> String {
    const A: &[u8; 64] = b"ABCDEFGHIJKLMNOPQRSTUVWXYZabcdefghijklmnopqrstuvwxyz0123456789+/";
    let mut s = String::with_capacity(bytes.len().div_ceil(3) * 4);
    for c in bytes.chunks(3) {
        let n = ((c[0] as u32) << 16)
            | ((*c.get(1).unwrap_or(&0) as u32) << 8)
            | (*c.get(2).unwrap_or(&0) as u32);
        for (k, shift) in [18, 12, 6, 0].into_iter().enumerate() {
            if k <= c.len() {
                s.push(A[((n >> shift) & 63) as usize] as char);
            } else {
                s.push('=');
            }
        }
    }
    s
}

fn pack(raw: &[u8]) -> Result<Packed> {
    let mut z = flate2::write::ZlibEncoder::new(Vec::new(), flate2::Compression::default());
    z.write_all(raw)
        .and_then(|_| z.finish())
        .map(|data| Packed {
            bytes: raw.len(),
            data: base64(&data),
        })
        .map_err(|e| Error::Internal(format!("report.html: cannot compress: {e}")))
}

/// The voxels' runs and their number.
fn voxel_runs(grid: &Grid, ids: &[u32]) -> (Vec<u8>, usize) {
    let mut out = Vec::new();
    let mut runs = 0;
    for row in ids.chunks_exact(grid.nx) {
        let mut j = 0;
        while j < row.len() {
            let id = row[j];
            let start = j;
            while j < row.len() && row[j] == id {
                j += 1;
            }
            varint(&mut out, id as u64);
            varint(&mut out, (j - start) as u64);
            runs += 1;
        }
    }
    (out, runs)
}

/// The set table's members, and the largest set's size.
fn set_members(table: &crate::layers::SetTable) -> (Vec<u8>, usize) {
    let mut out = Vec::new();
    let mut largest = 0;
    for s in 0..table.len() {
        let words = table.set(s as u32);
        let members: Vec<usize> = (0..words.len() * 64)
            .filter(|&b| (words[b / 64] >> (b % 64)) & 1 == 1)
            .collect();
        largest = largest.max(members.len());
        varint(&mut out, members.len() as u64);
        let mut last = 0;
        for (k, &b) in members.iter().enumerate() {
            varint(&mut out, (if k == 0 { b } else { b - last }) as u64);
            last = b;
        }
    }
    (out, largest)
}

fn landmarks(scene: &Scene, existing: Option<usize>) -> Vec<LandmarkPart> {
    scene
        .landmarks
        .iter()
        .enumerate()
        .map(|(b, l)| LandmarkPart {
            name: scene.landmark_label(b),
            x: l.pos.x,
            y: l.pos.y,
            normal_deg: l.marker.normal.map(exact_degrees),
            max_incidence_deg: l.marker.cone().map(|(_, i)| exact_degrees(i)),
            min_range: l.marker.min_range,
            range: l.marker.range,
            status: existing.map(|e| if b < e { "existing" } else { "new" }),
        })
        .collect()
}

/// The page's text.
pub fn report_html(input: &HtmlInput) -> Result<String> {
    let (scene, build) = (input.scene, input.build);
    let (g, free) = (&build.grid, &build.free[..]);
    let sets = build.layers.sets.as_ref().ok_or_else(|| {
        Error::Internal("report.html needs the landmark sets of the build".into())
    })?;
    let table = sets.to_table()?;
    if table.ids.len() != g.voxels() || free.len() != g.cells() {
        return Err(Error::Internal(format!(
            "report.html: {} voxels and {} free cells do not fit the grid {} x {} x {}",
            table.ids.len(),
            free.len(),
            g.nx,
            g.ny,
            g.layers
        )));
    }
    let (runs_bytes, runs) = voxel_runs(g, &table.ids);
    let (set_bytes, max_count) = set_members(&table);
    let mut measures = build.measures.clone();
    measures.component_list.clear();
    let map = match input.map {
        Some(m) => Some(MapPart {
            width: m.width,
            height: m.height,
            origin: [m.origin.x, m.origin.y],
            resolution: m.resolution,
            classes: pack(&m.classes)?,
        }),
        None => None,
    };
    let step = scene.grid.theta_step_deg;
    let zones = zone_parts(scene, g);
    let payload = Payload {
        zones,
        version: PAYLOAD_VERSION,
        title: &input.title,
        scene: &scene.name,
        origin: &scene.origin,
        grid: GridPart {
            nx: g.nx,
            ny: g.ny,
            layers: g.layers,
            origin: [g.origin.x, g.origin.y],
            cell_size: g.h,
            theta_step_deg: step,
        },
        sensor: SensorsPart {
            range: scene.sensors.list[0].range,
            fov_deg: scene.sensors.list[0].fov.to_degrees(),
            effective_fov_deg: scene.sensors.list[0].fov.to_degrees() - step,
            min_landmarks: scene.sensors.min_landmarks,
            heads: scene
                .sensors
                .list
                .iter()
                .map(|h| SensorPart {
                    name: h.name.clone(),
                    yaw_deg: h.yaw.to_degrees(),
                    fov_deg: h.fov.to_degrees(),
                    range: h.range,
                    x: h.offset.x,
                    y: h.offset.y,
                })
                .collect(),
        },
        landmarks: landmarks(scene, input.existing),
        measures,
        voxels: pack(&runs_bytes)?,
        runs,
        sets: pack(&set_bytes)?,
        set_count: table.len(),
        max_count,
        free: pack(free)?,
        map,
    };
    let json = serde_json::to_string(&payload)
        .map_err(|e| Error::Internal(format!("report.html: cannot serialise: {e}")))?
        // Inside <script>: no "</script>" may appear, and '<' is only ever
        // in strings, where \u003c means the same.
        .replace('<', "\\u003c");
    Ok(TEMPLATE.replacen(SLOT, &json, 1))
}

/// Writes the page to `path`.
pub fn write_html(path: &Path, input: &HtmlInput) -> Result<()> {
    atomic_write(path, report_html(input)?.as_bytes())
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn base64_matches_rfc4648_vectors() {
        let cases = [
            ("", ""),
            ("f", "Zg=="),
            ("fo", "Zm8="),
            ("foo", "Zm9v"),
            ("foob", "Zm9vYg=="),
            ("fooba", "Zm9vYmE="),
            ("foobar", "Zm9vYmFy"),
        ];
        for (raw, enc) in cases {
            assert_eq!(base64(raw.as_bytes()), enc);
        }
    }

    #[test]
    fn varints_are_leb128() {
        let mut v = Vec::new();
        for x in [0u64, 127, 128, 300, 1 << 21] {
            varint(&mut v, x);
        }
        assert_eq!(v, [0, 127, 0x80, 1, 0xac, 2, 0x80, 0x80, 0x80, 1]);
    }

    #[test]
    fn template_has_one_slot() {
        assert_eq!(TEMPLATE.matches(SLOT).count(), 1);
        for forbidden in ["http://", "https://", "src=\"//"] {
            assert!(!TEMPLATE.contains(forbidden), "{forbidden}");
        }
    }
}
