//! Marker lists (DESIGN.md section 8, "Marker lists"): `markers.csv`, what
//! an installer needs and what `--landmarks-file` reads back, and on request
//! two formats that localization systems read:
//!
//! - the SICK NAV350 landmark layout (`.imk`), field by field as sick_scan_xd
//!   reads it (driver/src/sick_nav_scandata_parser.cpp, `readNAVIMKfile`:
//!   lines that are empty, start with `#` or with `globID` are skipped; the
//!   others split on white space into at least 7 integers `globID x_mm y_mm
//!   type subtype size_mm layerID...`, read with `atoi`);
//! - an AprilTag map for apriltag_ros (AprilRobotics/apriltag_ros, ROS 1,
//!   `config/tags.yaml`): one tag bundle whose frame is the map, each tag's
//!   `id, size, x, y, z, qw, qx, qy, qz` in it, the tag frame as
//!   `TagDetector::addObjectPoints` (common_functions.cpp) has it: x right,
//!   y up, z out of the printed face;
//! - markers.dxf, the markers back into the CAD drawing ([`super::dxf`]).
//!
//! Owns the files' fields and names; reads the scene's landmarks, computes
//! nothing of the localization space.

use super::atomic_write;
use crate::error::{Error, Result};
use crate::fmt::short;
use crate::geometry::closest_on_segment;
use crate::scene::{Scene, exact_degrees, snap_tolerance};
use serde::Serialize;
use serde_saphyr::Commented;
use std::path::{Path, PathBuf};

crate::named_enum! {
    /// A marker list format written on request (`--markers-format`).
    pub enum MarkerFormat {
        /// SICK NAV350 landmark layout, as sick_scan_xd reads it.
        Imk = "imk",
        /// apriltag_ros tag bundle (the map as one bundle).
        Apriltag = "apriltag",
        /// markers.dxf: the markers and the localizable area back into the
        /// CAD drawing ([`super::dxf`]).
        Dxf = "dxf",
    }
}

/// The NAV350 fields that the scene does not hold. Defaults: type and
/// subtype 0 (the defaults of sick_scan_xd's `NAV350ImkLandmark`,
/// sick_nav_scandata.h; give the codes SOPAS ET shows for your reflectors),
/// size 80 mm and layer 0 (sick_nav_350.launch: `nav_map_cfg_reflector_size`
/// 80, 1..150 mm; `nav_curr_layer` 0).
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct ImkOptions {
    pub reflector_type: u8,
    pub subtype: u16,
    pub size_mm: u16,
    pub layer: u16,
}

impl Default for ImkOptions {
    fn default() -> ImkOptions {
        ImkOptions {
            reflector_type: 0,
            subtype: 0,
            size_mm: 80,
            layer: 0,
        }
    }
}

/// The AprilTag fields that the scene does not hold, metres.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct TagOptions {
    /// Height of the tags' centres above the map plane.
    pub z: f64,
    /// The tag's edge (apriltag_ros `size`).
    pub size: f64,
}

impl TagOptions {
    /// Checked options: `z` finite, `size` finite and > 0; a refusal is an
    /// [`Error::Parameter`] named `"tag_z"` or `"tag_size"`.
    pub fn new(z: f64, size: f64) -> Result<TagOptions> {
        if !z.is_finite() {
            return Err(Error::parameter(
                "tag_z",
                short(z),
                "give the tags' mounting height in metres, a finite number",
            ));
        }
        if !(size.is_finite() && size > 0.0) {
            return Err(Error::parameter(
                "tag_size",
                short(size),
                "give the tag's edge in metres, a number > 0 (apriltag_ros `size`)",
            ));
        }
        Ok(TagOptions { z, size })
    }
}

/// Which marker lists beyond markers.csv a command writes.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct MarkerFormats {
    pub imk: Option<ImkOptions>,
    pub apriltag: Option<TagOptions>,
    /// markers.dxf.
    pub dxf: bool,
}

/// One row of markers.csv; the marker columns are those `--landmarks-file`
/// reads (`scene::landmarks_csv`), the wall's for the installer only.
#[derive(Serialize)]
struct MarkerRow {
    name: String,
    x: f64,
    y: f64,
    /// The direction the marker faces (its wall's inward normal unless the
    /// scene gives another), degrees exactly as read back.
    normal_deg: Option<f64>,
    wall_x0: Option<f64>,
    wall_y0: Option<f64>,
    wall_x1: Option<f64>,
    wall_y1: Option<f64>,
    /// Only for a marker with a normal (180: no cone).
    max_incidence_deg: Option<f64>,
    min_range: f64,
    range: Option<f64>,
    /// With markers already installed (`optimize --existing`): `existing`
    /// or `new`; the column is left out otherwise.
    #[serde(skip_serializing_if = "Option::is_none")]
    status: Option<&'static str>,
}

/// A number a person reads in a marker list, rounded where arithmetic
/// left float fall (3.9000000000000004, 4.329780281177467e-17): to 15
/// significant digits, and to 0 below 1e-12 in magnitude (a picometre, or
/// a quaternion entry of no angle a detector can tell). Every number given
/// with at most 15 significant digits reads back to the same f64 after
/// this (what an f64 holds exactly in decimal), so an input is written back
/// as it was given, and a derived number as the short decimal it stands
/// for. The one rounding of the marker lists: markers.csv's wall columns
/// (its marker columns are a landmarks file, which reads back to the very
/// placement: written exactly, degrees by `exact_degrees`), the AprilTag
/// bundle's numbers and the .imk's millimetres.
pub fn round_derived(v: f64) -> f64 {
    if !v.is_finite() {
        return v;
    }
    if v.abs() < 1e-12 {
        return 0.0;
    }
    format!("{v:.14e}").parse().unwrap_or(v)
}

/// The wall segment landmark `b` is on (within the snap tolerance); at a
/// corner the first of its walls in the outline's order.
pub fn wall_of(scene: &Scene, b: usize) -> Option<[f64; 4]> {
    let p = scene.landmarks.get(b)?.pos;
    let tol = snap_tolerance(&scene.workspace);
    scene
        .workspace
        .edges()
        .into_iter()
        .find(|e| closest_on_segment(e.a, e.b, p).0 <= tol)
        .map(|e| [e.a.x, e.a.y, e.b.x, e.b.y])
}

/// markers.csv's columns, in order (the header is written even with no
/// landmark, so that the file reads back as a landmarks file).
pub const MARKER_COLUMNS: [&str; 11] = [
    "name",
    "x",
    "y",
    "normal_deg",
    "wall_x0",
    "wall_y0",
    "wall_x1",
    "wall_y1",
    "max_incidence_deg",
    "min_range",
    "range",
];

/// markers.csv text of a scene's landmarks, in order.
pub fn markers_csv(scene: &Scene) -> Result<Vec<u8>> {
    markers_csv_of(scene, None)
}

/// [`markers_csv`] of a placement whose first `existing` landmarks were
/// already installed (`optimize --existing`; `None`: not such a
/// placement): a last column `status`, `existing` for those, `new` for the
/// others.
pub fn markers_csv_of(scene: &Scene, existing: Option<usize>) -> Result<Vec<u8>> {
    let mut w = csv::WriterBuilder::new()
        .has_headers(false)
        .from_writer(Vec::new());
    let mut header = MARKER_COLUMNS.to_vec();
    if existing.is_some() {
        header.push("status");
    }
    w.write_record(header)
        .map_err(|e| Error::Internal(format!("markers.csv: {e}")))?;
    for (b, l) in scene.landmarks.iter().enumerate() {
        let m = &l.marker;
        let wall = wall_of(scene, b);
        let row = MarkerRow {
            name: scene.landmark_label(b),
            x: l.pos.x,
            y: l.pos.y,
            normal_deg: m.normal.map(exact_degrees),
            wall_x0: wall.map(|w| round_derived(w[0])),
            wall_y0: wall.map(|w| round_derived(w[1])),
            wall_x1: wall.map(|w| round_derived(w[2])),
            wall_y1: wall.map(|w| round_derived(w[3])),
            max_incidence_deg: m.normal.map(|_| exact_degrees(m.max_incidence)),
            min_range: m.min_range,
            range: m.range,
            status: existing.map(|e| if b < e { "existing" } else { "new" }),
        };
        w.serialize(row)
            .map_err(|e| Error::Internal(format!("markers.csv: {e}")))?;
    }
    w.into_inner()
        .map_err(|e| Error::Internal(format!("markers.csv: {e}")))
}

/// One line of text safe in a comment: control characters as spaces.
fn one_line(s: &str) -> String {
    s.chars()
        .map(|c| if c.is_control() { ' ' } else { c })
        .collect()
}

/// A coordinate in whole millimetres as an i32 (`atoi` into `int32_t`).
fn millimetres(scene: &Scene, b: usize, v: f64) -> Result<i32> {
    let mm = (round_derived(v) * 1000.0).round();
    if !mm.is_finite() || mm.abs() > i32::MAX as f64 {
        return Err(Error::Invalid {
            origin: scene.origin.clone(),
            field: format!("landmarks[{b}]"),
            line: None,
            message: format!(
                "{} m does not fit the NAV350 layout's 32-bit millimetres (at most {} m from the origin)",
                short(v),
                i32::MAX / 1000
            ),
        });
    }
    Ok(mm as i32)
}

/// Refuses a marker format that cannot hold every position of the scene's
/// workspace, before any work: the NAV350 layout's x_mm and y_mm are
/// 32-bit millimetres, so a workspace reaching farther than i32::MAX mm
/// (2147 km) from its origin on either axis (a map in UTM-like
/// coordinates) is refused for `imk`, as an [`Error::Parameter`] named
/// `"markers_format"`.
pub fn check_formats(scene: &Scene, formats: &MarkerFormats) -> Result<()> {
    if formats.imk.is_none() {
        return Ok(());
    }
    let (lo, hi) = scene.workspace.bbox();
    let far = [("x", lo.x), ("x", hi.x), ("y", lo.y), ("y", hi.y)]
        .into_iter()
        .max_by(|a, b| a.1.abs().total_cmp(&b.1.abs()))
        .filter(|(_, v)| {
            let mm = (v * 1000.0).round();
            !mm.is_finite() || mm.abs() > i32::MAX as f64
        });
    let Some((axis, v)) = far else {
        return Ok(());
    };
    Err(Error::parameter(
        "markers_format",
        "imk",
        format!(
            "the NAV350 layout's x_mm and y_mm fields are 32-bit millimetres, at most {} m from the origin, and the workspace of {} reaches {axis} = {} m ({} mm): move the scene to a local origin (the map YAML's origin, or the rings' coordinates), or leave imk out",
            i32::MAX / 1000,
            scene.origin,
            short(v),
            short((v * 1000.0).round())
        ),
    ))
}

/// The .imk layout: a header comment, the `globID` header line, one
/// reflector per line; landmark b gets globID b + 1.
pub fn imk(scene: &Scene, o: &ImkOptions) -> Result<String> {
    let mut s = format!(
        "# SICK NAV350 landmark layout written by locspace-gpu from {}.\n\
         # Read by sick_scan_xd (nav_set_landmark_layout_by_imk_file; readNAVIMKfile in\n\
         # driver/src/sick_nav_scandata_parser.cpp): globID x_mm y_mm type subtype size_mm layerID.\n\
         # globID b + 1 is landmark b; x, y in millimetres in the scene's frame.\n\
         globID x_mm y_mm type subtype size_mm layerID\n",
        one_line(&scene.origin)
    );
    for (b, l) in scene.landmarks.iter().enumerate() {
        let (x, y) = (
            millimetres(scene, b, l.pos.x)?,
            millimetres(scene, b, l.pos.y)?,
        );
        s.push_str(&format!(
            "{} {x} {y} {} {} {} {}\n",
            b + 1,
            o.reflector_type,
            o.subtype,
            o.size_mm,
            o.layer
        ));
    }
    Ok(s)
}

/// The quaternion (w, x, y, z) of apriltag_ros's tag frame for a tag on a
/// vertical wall facing `yaw` (radians): z (out of the face) along the yaw,
/// y up, x = y cross z. That is Rz(yaw + 90 deg) Rx(90 deg).
pub fn tag_quaternion(yaw: f64) -> [f64; 4] {
    let half = (yaw + std::f64::consts::FRAC_PI_2) / 2.0;
    let r = std::f64::consts::FRAC_1_SQRT_2;
    [
        r * half.cos(),
        r * half.cos(),
        r * half.sin(),
        r * half.sin(),
    ]
}

/// One tag of the bundle's layout; `id` carries the landmark's label (and
/// its facing) as a comment. Without a facing direction the orientation is
/// left out (the bundle's default, face up).
#[derive(Serialize)]
struct TagEntry {
    id: Commented<usize>,
    size: f64,
    x: f64,
    y: f64,
    z: f64,
    #[serde(flatten, skip_serializing_if = "Option::is_none")]
    orientation: Option<TagOrientation>,
}

#[derive(Serialize)]
struct TagOrientation {
    qw: f64,
    qx: f64,
    qy: f64,
    qz: f64,
}

#[derive(Serialize)]
struct TagBundle {
    name: &'static str,
    layout: Vec<TagEntry>,
}

/// apriltag_ros's tags.yaml.
#[derive(Serialize)]
struct TagsYaml {
    standalone_tags: [TagEntry; 0],
    tag_bundles: [TagBundle; 1],
}

/// The AprilTag map: apriltag_ros's `tags.yaml` with one bundle, the map,
/// in which tag b (id b) sits at the landmark's x, y and `--tag-z`, facing
/// its normal. A landmark without a normal gets no orientation (the
/// bundle's default, face up) and a comment saying so.
pub fn apriltag_yaml(scene: &Scene, o: &TagOptions) -> Result<String> {
    let header = format!(
        "# AprilTag map written by locspace-gpu from {}, for apriltag_ros\n\
         # (AprilRobotics/apriltag_ros, config/tags.yaml): one tag bundle whose frame is the map\n\
         # frame; the bundle's detected pose locates the camera in the map. Each tag: id (landmark\n\
         # order), size (edge, m), x, y (the marker), z (mounting height), and the orientation\n\
         # of apriltag_ros's tag frame (x right, y up, z out of the printed face) for a tag on a\n\
         # vertical wall facing yaw degrees. Set tag_family in your detector settings.\n",
        one_line(&scene.origin)
    );
    let layout = (scene.landmarks.iter().enumerate())
        .map(|(b, l)| {
            let label = one_line(&scene.landmark_label(b));
            let (note, orientation) = match l.marker.normal {
                Some(yaw) => {
                    let [qw, qx, qy, qz] = tag_quaternion(yaw);
                    (
                        format!("{label}: yaw {} deg", short(exact_degrees(yaw))),
                        Some(TagOrientation {
                            qw: round_derived(qw),
                            qx: round_derived(qx),
                            qy: round_derived(qy),
                            qz: round_derived(qz),
                        }),
                    )
                }
                None => (
                    format!(
                        "{label}: no facing direction in the scene (free-standing); give its orientation"
                    ),
                    None,
                ),
            };
            TagEntry {
                id: Commented(b, note),
                size: round_derived(o.size),
                x: round_derived(l.pos.x),
                y: round_derived(l.pos.y),
                z: round_derived(o.z),
                orientation,
            }
        })
        .collect();
    let tags = TagsYaml {
        standalone_tags: [],
        tag_bundles: [TagBundle {
            name: "locspace_map",
            layout,
        }],
    };
    super::yaml_text(&header, &tags)
}

/// The file names of a command's marker lists: `markers.csv`,
/// `markers.imk`, `markers_apriltag.yaml`, `markers.dxf`, or each after
/// `stem_` (the optimiser's `best_nNN_PLACEMENT_markers.csv`, ...).
pub fn marker_file_names(stem: Option<&str>) -> [String; 4] {
    let base = match stem {
        Some(s) => format!("{s}_markers"),
        None => "markers".to_string(),
    };
    [
        format!("{base}.csv"),
        format!("{base}.imk"),
        format!("{base}_apriltag.yaml"),
        format!("{base}.dxf"),
    ]
}

/// Writes markers.csv (with `status` when `existing` says how many of the
/// scene's landmarks were installed, [`markers_csv_of`]) and the formats
/// asked for into `dir` (names from [`marker_file_names`]); a format not
/// asked for that an earlier run left there is removed. Returns the files
/// written.
pub fn write_marker_files(
    dir: &Path,
    stem: Option<&str>,
    (scene, existing): (&Scene, Option<usize>),
    build: &crate::engine::Build,
    formats: &MarkerFormats,
) -> Result<Vec<PathBuf>> {
    let [csv, imk_name, tags_name, dxf_name] = marker_file_names(stem);
    let p = dir.join(csv);
    atomic_write(&p, &markers_csv_of(scene, existing)?)?;
    let mut files = vec![p];
    let p = dir.join(imk_name);
    match &formats.imk {
        Some(o) => {
            atomic_write(&p, imk(scene, o)?.as_bytes())?;
            files.push(p);
        }
        None => {
            let _ = std::fs::remove_file(&p);
        }
    }
    let p = dir.join(tags_name);
    match &formats.apriltag {
        Some(o) => {
            atomic_write(&p, apriltag_yaml(scene, o)?.as_bytes())?;
            files.push(p);
        }
        None => {
            let _ = std::fs::remove_file(&p);
        }
    }
    let p = dir.join(dxf_name);
    if formats.dxf {
        atomic_write(&p, &super::dxf::markers_dxf(scene, build)?)?;
        files.push(p);
    } else {
        let _ = std::fs::remove_file(&p);
    }
    Ok(files)
}

/// The marker lists of `formats` (beyond markers.csv) whose files under
/// `stem` are missing from `dir`, written; the files of other formats are
/// left as they are. What a resumed sweep gives the best placements of its
/// earlier runs; returns the files written.
pub fn write_missing_formats(
    dir: &Path,
    stem: Option<&str>,
    scene: &Scene,
    build: &crate::engine::Build,
    formats: &MarkerFormats,
) -> Result<Vec<PathBuf>> {
    let [_, imk_name, tags_name, dxf_name] = marker_file_names(stem);
    let mut files = Vec::new();
    let mut put = |name: &str, bytes: &dyn Fn() -> Result<Vec<u8>>| -> Result<()> {
        let p = dir.join(name);
        if !p.exists() {
            atomic_write(&p, &bytes()?)?;
            files.push(p);
        }
        Ok(())
    };
    if let Some(o) = &formats.imk {
        put(&imk_name, &|| Ok(imk(scene, o)?.into_bytes()))?;
    }
    if let Some(o) = &formats.apriltag {
        put(&tags_name, &|| Ok(apriltag_yaml(scene, o)?.into_bytes()))?;
    }
    if formats.dxf {
        put(&dxf_name, &|| super::dxf::markers_dxf(scene, build))?;
    }
    Ok(files)
}

/// The files of `formats` (beyond markers.csv) under `stem`, by name.
pub fn format_file_names(stem: Option<&str>, formats: &MarkerFormats) -> Vec<String> {
    let [_, imk_name, tags_name, dxf_name] = marker_file_names(stem);
    [
        (formats.imk.is_some(), imk_name),
        (formats.apriltag.is_some(), tags_name),
        (formats.dxf, dxf_name),
    ]
    .into_iter()
    .filter_map(|(asked, name)| asked.then_some(name))
    .collect()
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn tag_frame_faces_the_yaw() {
        for yaw in [0.0, 0.7, std::f64::consts::PI, -2.0] {
            let [w, x, y, z] = tag_quaternion(yaw);
            // Third column of the rotation matrix: the tag's z axis.
            let zx = 2.0 * (x * z + w * y);
            let zy = 2.0 * (y * z - w * x);
            let zz = 1.0 - 2.0 * (x * x + y * y);
            assert!((zx - yaw.cos()).abs() < 1e-12 && (zy - yaw.sin()).abs() < 1e-12);
            assert!(zz.abs() < 1e-12);
            // Second column: y up.
            let yz = 2.0 * (y * z + w * x);
            assert!((yz - 1.0).abs() < 1e-12, "{yaw}");
        }
    }

    #[test]
    fn tag_options_refuse_non_finite() {
        assert!(TagOptions::new(f64::NAN, 0.1).is_err());
        assert!(TagOptions::new(0.0, 0.0).is_err());
        assert!(TagOptions::new(1.2, 0.16).is_ok());
    }
}
