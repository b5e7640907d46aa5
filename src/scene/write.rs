//! [`Scene`] -> TOML that reads back to the same scene: a `Serialize`
//! mirror of the file's schema (raw.rs), written by `toml::to_string`.
//!
//! Owns the exactness of the round trip: angles are stored in radians and
//! written in degrees, as the decimal that converts back to the same
//! radians. Never validates (a written scene is read like any other).

use super::{CellSpec, Landmark, MarkerDefaults, PlacementMode, Scene, wall_normal};
use serde::Serialize;

#[derive(Serialize)]
struct SceneFile<'a> {
    name: &'a str,
    workspace: WorkspaceFile,
    sensor: SensorFile,
    #[serde(skip_serializing_if = "Vec::is_empty")]
    sensors: Vec<HeadFile<'a>>,
    grid: GridFile,
    #[serde(skip_serializing_if = "Option::is_none")]
    robot: Option<RobotFile>,
    optimize: OptimizeFile,
    #[serde(skip_serializing_if = "Option::is_none")]
    markers: Option<MarkerFieldsFile>,
    #[serde(skip_serializing_if = "Vec::is_empty")]
    landmarks: Vec<LandmarkFile<'a>>,
    #[serde(skip_serializing_if = "Vec::is_empty")]
    plan: Vec<PlanFile>,
    #[serde(skip_serializing_if = "Vec::is_empty")]
    roi: Vec<RoiFile<'a>>,
}

#[derive(Serialize)]
struct RoiFile<'a> {
    #[serde(skip_serializing_if = "Option::is_none")]
    polygon: Option<RingFile>,
    /// A mask's image file as found, so that it loads from anywhere.
    #[serde(skip_serializing_if = "Option::is_none")]
    mask: Option<String>,
    #[serde(skip_serializing_if = "Option::is_none")]
    name: Option<&'a str>,
}

type RingFile = Vec<[f64; 2]>;

/// The rings, or the map they were outlined from (its YAML file's path as
/// found, so that the written scene reads the same map from anywhere).
#[derive(Serialize)]
struct WorkspaceFile {
    #[serde(skip_serializing_if = "Option::is_none")]
    outer: Option<RingFile>,
    #[serde(skip_serializing_if = "Option::is_none")]
    holes: Option<Vec<RingFile>>,
    #[serde(skip_serializing_if = "Option::is_none")]
    map: Option<String>,
    #[serde(skip_serializing_if = "Option::is_none")]
    unknown: Option<crate::map::UnknownAs>,
    #[serde(skip_serializing_if = "Option::is_none")]
    region: Option<[f64; 2]>,
    #[serde(skip_serializing_if = "Option::is_none")]
    simplify: Option<f64>,
    #[serde(skip_serializing_if = "Option::is_none")]
    dxf: Option<String>,
    #[serde(skip_serializing_if = "Option::is_none")]
    dxf_layers: Option<Vec<String>>,
    #[serde(skip_serializing_if = "Option::is_none")]
    dxf_units: Option<crate::map::dxf::DxfUnits>,
    #[serde(skip_serializing_if = "Option::is_none")]
    dxf_resolution: Option<f64>,
}

impl WorkspaceFile {
    /// Every field absent.
    const NONE: WorkspaceFile = WorkspaceFile {
        outer: None,
        holes: None,
        map: None,
        unknown: None,
        region: None,
        simplify: None,
        dxf: None,
        dxf_layers: None,
        dxf_units: None,
        dxf_resolution: None,
    };
}

/// `[sensor]`: range and opening only for a scene without `[[sensors]]`.
#[derive(Serialize)]
struct SensorFile {
    /// A number, or the string "inf".
    #[serde(skip_serializing_if = "Option::is_none")]
    range: Option<toml::Value>,
    #[serde(skip_serializing_if = "Option::is_none")]
    fov_deg: Option<f64>,
    min_landmarks: u32,
}

/// One of `[[sensors]]`.
#[derive(Serialize)]
struct HeadFile<'a> {
    name: &'a str,
    yaw_deg: f64,
    fov_deg: f64,
    range: toml::Value,
    #[serde(skip_serializing_if = "Option::is_none")]
    min_range: Option<f64>,
    #[serde(skip_serializing_if = "Option::is_none")]
    x: Option<f64>,
    #[serde(skip_serializing_if = "Option::is_none")]
    y: Option<f64>,
}

/// A range as the file spells it: a number, or "inf".
fn range_value(r: Option<f64>) -> toml::Value {
    match r {
        Some(r) => toml::Value::Float(r),
        None => toml::Value::String("inf".into()),
    }
}

#[derive(Serialize)]
struct GridFile {
    #[serde(skip_serializing_if = "Option::is_none")]
    resolution: Option<u32>,
    #[serde(skip_serializing_if = "Option::is_none")]
    cell_size: Option<f64>,
    theta_step_deg: f64,
}

#[derive(Serialize)]
struct RobotFile {
    radius: f64,
    pan_limit_deg: f64,
}

#[derive(Serialize)]
struct OptimizeFile {
    placement: PlacementMode,
    #[serde(skip_serializing_if = "Option::is_none")]
    min_distance: Option<f64>,
    #[serde(skip_serializing_if = "Option::is_none")]
    min_component: Option<f64>,
}

/// A marker's fields; each written only where it differs from what
/// reading would fill in (the `[markers]` default, the wall's normal).
#[derive(Default, Serialize)]
struct MarkerFieldsFile {
    #[serde(skip_serializing_if = "Option::is_none")]
    normal_deg: Option<f64>,
    #[serde(skip_serializing_if = "Option::is_none")]
    max_incidence_deg: Option<f64>,
    #[serde(skip_serializing_if = "Option::is_none")]
    min_range: Option<f64>,
    #[serde(skip_serializing_if = "Option::is_none")]
    range: Option<f64>,
}

#[derive(Serialize)]
struct LandmarkFile<'a> {
    x: f64,
    y: f64,
    #[serde(skip_serializing_if = "Option::is_none")]
    name: Option<&'a str>,
    #[serde(flatten)]
    marker: MarkerFieldsFile,
}

/// `[markers]`, or `None` when every default is the built-in one.
fn markers_file(d: &MarkerDefaults) -> Option<MarkerFieldsFile> {
    let f = marker_fields(d, &MarkerDefaults::default());
    let none = f.max_incidence_deg.is_none() && f.min_range.is_none() && f.range.is_none();
    (!none).then_some(f)
}

/// The fields of `d` that differ from `base` (what reading fills in).
fn marker_fields(d: &MarkerDefaults, base: &MarkerDefaults) -> MarkerFieldsFile {
    MarkerFieldsFile {
        normal_deg: None,
        max_incidence_deg: (d.max_incidence != base.max_incidence)
            .then(|| exact_degrees(d.max_incidence)),
        min_range: (d.min_range != base.min_range).then_some(d.min_range),
        range: if d.range != base.range { d.range } else { None },
    }
}

/// A landmark's fields that differ from the scene's defaults, and its
/// normal where it differs from its wall's.
fn landmark_marker(s: &Scene, l: &Landmark) -> MarkerFieldsFile {
    let m = &l.marker;
    let own = MarkerDefaults {
        max_incidence: m.max_incidence,
        min_range: m.min_range,
        range: m.range,
    };
    let mut f = marker_fields(&own, &s.markers);
    if m.normal != wall_normal(&s.workspace, l.pos) {
        f.normal_deg = m.normal.map(exact_degrees);
    }
    f
}

#[derive(Serialize)]
struct PlanFile {
    start: [f64; 3],
    goal: [f64; 3],
    start_pan_deg: f64,
    goal_pan_deg: f64,
}

/// The shortest decimal `d` of at most 17 digits with `d.to_radians() == rad`,
/// so that a scene written in degrees reads back to the same radians. (TOML
/// writes a float in its shortest round-trip form, so `d` is what appears.)
pub fn exact_degrees(rad: f64) -> f64 {
    let x = rad.to_degrees();
    let mut best: Option<(usize, f64)> = None;
    // The degrees the file held lie within a few ulps of `x`.
    for k in -4i64..=4 {
        let c = f64::from_bits((x.to_bits() as i64 + k) as u64);
        if !c.is_finite() {
            continue;
        }
        for digits in 1..=17 {
            let s = format!("{:.*e}", digits - 1, c);
            let Ok(v) = s.parse::<f64>() else { continue };
            if v.to_radians() == rad {
                let len = format!("{v:?}").len();
                if best.is_none_or(|(b, _)| len < b) {
                    best = Some((len, v));
                }
                break;
            }
        }
    }
    best.map_or(x, |(_, v)| v)
}

fn pose(p: &[f64; 3]) -> [f64; 3] {
    [p[0], p[1], exact_degrees(p[2])]
}

/// Writes a scene back as TOML (landmarks as they are now).
pub(super) fn write_scene(s: &Scene) -> String {
    let ring = |r: &[glam::DVec2]| r.iter().map(|p| [p.x, p.y]).collect::<RingFile>();
    let (resolution, cell_size) = match s.grid.cells {
        CellSpec::Resolution(r) => (Some(r), None),
        CellSpec::CellSize(c) => (None, Some(c)),
    };
    let file = SceneFile {
        name: &s.name,
        workspace: match &s.map {
            None => WorkspaceFile {
                outer: Some(ring(&s.workspace.outer)),
                holes: Some(s.workspace.holes.iter().map(|h| ring(h)).collect()),
                map: None,
                unknown: None,
                region: None,
                simplify: None,
                ..WorkspaceFile::NONE
            },
            Some(m) => match &m.drawing {
                None => WorkspaceFile {
                    map: Some(m.yaml.display().to_string()),
                    unknown: Some(m.unknown),
                    region: m.region,
                    simplify: (m.simplify > 0.0).then_some(m.simplify),
                    ..WorkspaceFile::NONE
                },
                Some(d) => WorkspaceFile {
                    region: m.region,
                    simplify: (m.simplify > 0.0).then_some(m.simplify),
                    dxf: Some(d.file.display().to_string()),
                    dxf_layers: d.layers_given.then(|| d.layers.clone()),
                    dxf_units: (d.units_from == "dxf_units").then_some(d.units),
                    dxf_resolution: Some(d.resolution),
                    ..WorkspaceFile::NONE
                },
            },
        },
        sensor: SensorFile {
            range: s.sensors.only().map(|h| range_value(h.range)),
            fov_deg: s.sensors.only().map(|h| exact_degrees(h.fov)),
            min_landmarks: s.sensors.min_landmarks,
        },
        sensors: match s.sensors.only() {
            Some(_) => Vec::new(),
            None => (s.sensors.list.iter())
                .map(|h| HeadFile {
                    name: &h.name,
                    yaw_deg: exact_degrees(h.yaw),
                    fov_deg: exact_degrees(h.fov),
                    range: range_value(h.range),
                    min_range: (h.min_range > 0.0).then_some(h.min_range),
                    x: (h.offset.x != 0.0).then_some(h.offset.x),
                    y: (h.offset.y != 0.0).then_some(h.offset.y),
                })
                .collect(),
        },
        grid: GridFile {
            resolution,
            cell_size,
            theta_step_deg: s.grid.theta_step_deg,
        },
        robot: s.robot.as_ref().map(|r| RobotFile {
            radius: r.radius,
            pan_limit_deg: exact_degrees(r.pan_limit),
        }),
        optimize: OptimizeFile {
            placement: s.optimize.placement,
            min_distance: s.optimize.min_distance,
            min_component: s.optimize.min_component,
        },
        markers: markers_file(&s.markers),
        landmarks: s
            .landmarks
            .iter()
            .map(|l| LandmarkFile {
                x: l.pos.x,
                y: l.pos.y,
                name: l.name.as_deref(),
                marker: landmark_marker(s, l),
            })
            .collect(),
        plan: s
            .plans
            .iter()
            .map(|p| PlanFile {
                start: pose(&p.start),
                goal: pose(&p.goal),
                start_pan_deg: exact_degrees(p.start_pan),
                goal_pan_deg: exact_degrees(p.goal_pan),
            })
            .collect(),
        roi: s
            .roi
            .iter()
            .map(|r| RoiFile {
                polygon: r.polygon().map(ring),
                mask: r.mask().map(|m| m.file.display().to_string()),
                name: r.name.as_deref(),
            })
            .collect(),
    };
    // Every field is a string, a number, an array or a table of those:
    // nothing the serialiser refuses.
    toml::to_string(&file).expect("a scene's fields are all TOML values")
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn degrees_read_back_exactly() {
        for d in [90.0, 60.0, 45.0, 0.1, 359.99, -170.0, 1.0 / 3.0, 0.0] {
            let r: f64 = f64::to_radians(d);
            let v = exact_degrees(r);
            let written = toml::Value::Float(v).to_string();
            let back: f64 = written.parse().unwrap();
            assert_eq!(back.to_radians(), r, "{d} -> {written}");
        }
        assert_eq!(
            toml::Value::Float(exact_degrees(90f64.to_radians())).to_string(),
            "90.0"
        );
    }
}
