//! TOML -> validated [`Scene`]: every refusal names the origin (file), the
//! field and, where the TOML parser gives a span, the line, and says what
//! would be valid.
//!
//! Two passes: the text is first parsed as plain TOML (syntax errors), then
//! deserialised into `Raw*` structs with spans on every value a check can
//! point at (each polygon vertex, each landmark coordinate), then validated
//! value by value. Nothing here may panic on any input: the fuzz tests in
//! `tests/fuzz_scene.rs` hold it to that.

use super::{
    CellSpec, GridParams, Landmark, MAX_LANDMARKS, OptimizeParams, Placement, PlanQuery, Robot,
    Scene, Sensor, snap_tolerance,
};
use crate::error::{Error, Result};
use crate::geometry::{
    Workspace, closest_on_segment, inside_ring, orient, segments_intersect, signed_area2,
};
use glam::DVec2;
use serde::Deserialize;
use std::fmt::Write as _;
use toml::Spanned;

/// Command-line values that replace the scene file's.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct SceneOverrides {
    pub resolution: Option<u32>,
    pub cell_size: Option<f64>,
    pub theta_step_deg: Option<f64>,
    pub fov_deg: Option<f64>,
    /// `Some(None)` is an infinite range.
    pub range: Option<Option<f64>>,
    pub min_landmarks: Option<u32>,
    pub min_distance: Option<f64>,
}

/// Largest grid side accepted, in cells.
pub const MAX_RESOLUTION: u32 = 16384;
/// Largest coordinate magnitude accepted: far beyond any real building, and
/// small enough that squared lengths and areas never overflow an f64.
pub const MAX_COORDINATE: f64 = 1e12;

#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
struct RawScene {
    name: Option<String>,
    workspace: RawWorkspace,
    sensor: RawSensor,
    grid: RawGrid,
    robot: Option<RawRobot>,
    optimize: Option<RawOptimize>,
    #[serde(default)]
    landmarks: Vec<Spanned<RawLandmark>>,
    #[serde(default)]
    plan: Vec<Spanned<RawPlan>>,
}

/// A polygon: each vertex with its span. A vertex is read as a list (not a
/// `[f64; 2]`, which would silently drop a third number) and its length
/// checked.
type RawRing = Spanned<Vec<Spanned<Vec<f64>>>>;

#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
struct RawWorkspace {
    outer: RawRing,
    #[serde(default)]
    holes: Option<Spanned<Vec<RawRing>>>,
}

#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
struct RawSensor {
    /// A number or "inf"; read as any value so that a wrong type gets a
    /// message about the range, not about an untagged enum.
    range: Spanned<toml::Value>,
    fov_deg: Spanned<f64>,
    min_landmarks: Spanned<i64>,
}

#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
struct RawGrid {
    resolution: Option<Spanned<i64>>,
    cell_size: Option<Spanned<f64>>,
    theta_step_deg: Spanned<f64>,
}

#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
struct RawRobot {
    radius: Spanned<f64>,
    #[serde(default)]
    pan_limit_deg: Option<Spanned<f64>>,
}

#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
struct RawOptimize {
    placement: Option<Spanned<String>>,
    min_distance: Option<Spanned<f64>>,
}

#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
struct RawLandmark {
    x: Spanned<f64>,
    y: Spanned<f64>,
    name: Option<String>,
}

#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
struct RawPlan {
    start: Spanned<Vec<f64>>,
    goal: Spanned<Vec<f64>>,
    start_pan_deg: Option<Spanned<f64>>,
    goal_pan_deg: Option<Spanned<f64>>,
}

/// Resolves byte offsets to 1-based lines and columns. Works on bytes so
/// that an offset inside a multi-byte character cannot panic.
struct Lines<'a>(&'a str);

impl Lines<'_> {
    fn line(&self, offset: usize) -> usize {
        let b = self.0.as_bytes();
        b[..offset.min(b.len())]
            .iter()
            .filter(|&&c| c == b'\n')
            .count()
            + 1
    }
    fn column(&self, offset: usize) -> usize {
        let b = self.0.as_bytes();
        let head = &b[..offset.min(b.len())];
        let start = head.iter().rposition(|&c| c == b'\n').map_or(0, |p| p + 1);
        // Count characters, not bytes.
        head[start..]
            .iter()
            .filter(|&&c| (c & 0xC0) != 0x80)
            .count()
            + 1
    }
    fn of<T>(&self, s: &Spanned<T>) -> Option<usize> {
        Some(self.line(s.span().start))
    }
}

struct Ctx<'a> {
    origin: &'a str,
    lines: Lines<'a>,
}

impl Ctx<'_> {
    fn invalid(
        &self,
        field: impl Into<String>,
        line: Option<usize>,
        message: impl Into<String>,
    ) -> Error {
        Error::Invalid {
            origin: self.origin.to_string(),
            field: field.into(),
            line,
            message: message.into(),
        }
    }
}

/// Parses and validates a scene. `origin` names the file in messages.
pub fn parse_scene(text: &str, origin: &str, ov: &SceneOverrides) -> Result<Scene> {
    let lines = Lines(text);
    // Pass 1: plain TOML, so that a syntax error is reported as one.
    if let Err(e) = text.parse::<toml::Table>() {
        let (line, col) = match e.span() {
            Some(s) => (Some(lines.line(s.start)), Some(lines.column(s.start))),
            None => (None, None),
        };
        return Err(Error::Parse {
            origin: origin.to_string(),
            line,
            message: format!(
                "not valid TOML{}: {}",
                col.map(|c| format!(" (column {c})")).unwrap_or_default(),
                e.message().trim()
            ),
        });
    }
    // Pass 2: the schema (names and types of fields).
    let raw: RawScene = toml::from_str(text).map_err(|e| {
        let span = e.span().map(|s| s.start);
        let field = span.and_then(|s| field_at(text, s));
        let message = plain_serde_message(e.message().trim());
        Error::Parse {
            origin: origin.to_string(),
            line: span.map(|s| lines.line(s)),
            message: match field {
                Some(f) if !f.is_empty() => format!("`{f}`: {message}"),
                _ => message,
            },
        }
    })?;
    let cx = Ctx { origin, lines };

    // Workspace.
    let outer = ring(&cx, "workspace.outer", &raw.workspace.outer)?;
    let raw_holes: &[RawRing] = match &raw.workspace.holes {
        Some(h) => h.get_ref(),
        None => &[],
    };
    let mut holes = Vec::new();
    for (k, h) in raw_holes.iter().enumerate() {
        holes.push(ring(&cx, &format!("workspace.holes[{k}]"), h)?);
    }
    check_holes(&cx, &outer, &holes, raw_holes)?;
    let workspace = Workspace::new(outer, holes);

    // Sensor.
    let range_line = cx.lines.of(&raw.sensor.range);
    let range_valid = "give a number > 0, or \"inf\" for an unlimited range";
    let mut range = match raw.sensor.range.get_ref() {
        toml::Value::Float(r) if r.is_finite() && *r > 0.0 => Some(*r),
        toml::Value::Float(r) if r.is_infinite() && *r > 0.0 => None,
        toml::Value::Integer(r) if *r > 0 => Some(*r as f64),
        toml::Value::String(t) if t.trim().eq_ignore_ascii_case("inf") => None,
        toml::Value::Float(r) => {
            return Err(cx.invalid(
                "sensor.range",
                range_line,
                format!("{r} is not a valid range; {range_valid}"),
            ));
        }
        toml::Value::Integer(r) => {
            return Err(cx.invalid(
                "sensor.range",
                range_line,
                format!("{r} is not a valid range; {range_valid}"),
            ));
        }
        toml::Value::String(t) => {
            return Err(cx.invalid(
                "sensor.range",
                range_line,
                format!("\"{t}\" is not a valid range; {range_valid}"),
            ));
        }
        other => {
            return Err(cx.invalid(
                "sensor.range",
                range_line,
                format!("a {} is not a valid range; {range_valid}", other.type_str()),
            ));
        }
    };
    if let Some(r) = ov.range {
        if let Some(v) = r.filter(|v| !(v.is_finite() && *v > 0.0)) {
            return Err(cx.invalid(
                "sensor.range (from --range)",
                None,
                format!("{v} is not a valid range; give a number > 0 or inf"),
            ));
        }
        range = r;
    }

    let (mut fov_deg, mut fov_field, mut fov_line) = (
        *raw.sensor.fov_deg.get_ref(),
        "sensor.fov_deg".to_string(),
        cx.lines.of(&raw.sensor.fov_deg),
    );
    if let Some(f) = ov.fov_deg {
        (fov_deg, fov_field, fov_line) = (f, "sensor.fov_deg (from --fov)".into(), None);
    }
    if !(fov_deg.is_finite() && fov_deg > 0.0 && fov_deg <= 360.0) {
        return Err(cx.invalid(
            &fov_field,
            fov_line,
            format!("{fov_deg} is not a valid opening; give degrees in (0, 360]"),
        ));
    }

    let (mut min_l, mut l_field, mut l_line) = (
        *raw.sensor.min_landmarks.get_ref(),
        "sensor.min_landmarks".to_string(),
        cx.lines.of(&raw.sensor.min_landmarks),
    );
    if let Some(l) = ov.min_landmarks {
        (min_l, l_field, l_line) = (
            l as i64,
            "sensor.min_landmarks (from --min-landmarks)".into(),
            None,
        );
    }
    if !(1..=MAX_LANDMARKS as i64).contains(&min_l) {
        return Err(cx.invalid(
            &l_field,
            l_line,
            format!("{min_l} is not valid; give a whole number from 1 to {MAX_LANDMARKS}"),
        ));
    }

    // Grid.
    let (mut step, mut step_field, mut step_line) = (
        *raw.grid.theta_step_deg.get_ref(),
        "grid.theta_step_deg".to_string(),
        cx.lines.of(&raw.grid.theta_step_deg),
    );
    if let Some(s) = ov.theta_step_deg {
        (step, step_field, step_line) = (s, "grid.theta_step_deg (from --theta-step)".into(), None);
    }
    let layers = 360.0 / step;
    if !(step.is_finite() && step > 0.0 && step < 360.0)
        || (layers - layers.round()).abs() > 1e-9 * layers
        || layers.round() > 65535.0
    {
        return Err(cx.invalid(
            &step_field,
            step_line,
            format!(
                "{step} does not divide 360 into a whole number of layers (at most 65535); give a step in (0, 360) such as 1, 2, 2.5, 5 or 10"
            ),
        ));
    }
    // Exactly 360 / T, so that T * step is a full turn whatever the
    // rounding of the decimal in the file.
    step = 360.0 / layers.round();
    if step >= fov_deg {
        return Err(cx.invalid(
            &step_field,
            step_line,
            format!(
                "{step} is not smaller than the opening {fov_deg} (sensor.fov_deg); the effective opening fov - step must be positive: give a step below {fov_deg} that divides 360"
            ),
        ));
    }

    let cells = match (ov.resolution, ov.cell_size) {
        (Some(r), _) => {
            if r == 0 || r > MAX_RESOLUTION {
                return Err(cx.invalid(
                    "grid.resolution (from --resolution)",
                    None,
                    format!("{r} is not valid; give 1 to {MAX_RESOLUTION} cells"),
                ));
            }
            CellSpec::Resolution(r)
        }
        (None, Some(c)) => {
            if !(c.is_finite() && c > 0.0) {
                return Err(cx.invalid(
                    "grid.cell_size (from --cell-size)",
                    None,
                    format!("{c} is not valid; give a length > 0"),
                ));
            }
            CellSpec::CellSize(c)
        }
        (None, None) => match (&raw.grid.resolution, &raw.grid.cell_size) {
            (Some(_), Some(c)) => {
                return Err(cx.invalid(
                    "grid.cell_size",
                    cx.lines.of(c),
                    "both resolution and cell_size are given; give exactly one of them",
                ));
            }
            (Some(r), None) => {
                let v = *r.get_ref();
                if v < 1 || v > MAX_RESOLUTION as i64 {
                    return Err(cx.invalid(
                        "grid.resolution",
                        cx.lines.of(r),
                        format!(
                            "{v} is not valid; give 1 to {MAX_RESOLUTION} cells along the longer side"
                        ),
                    ));
                }
                CellSpec::Resolution(v as u32)
            }
            (None, Some(c)) => {
                let v = *c.get_ref();
                if !(v.is_finite() && v > 0.0) {
                    return Err(cx.invalid(
                        "grid.cell_size",
                        cx.lines.of(c),
                        format!("{v} is not valid; give a length > 0"),
                    ));
                }
                CellSpec::CellSize(v)
            }
            (None, None) => {
                return Err(cx.invalid(
                    "grid",
                    cx.lines.of(&raw.grid.theta_step_deg),
                    "neither resolution nor cell_size is given; give one of them: resolution = 256 (cells along the longer side) or cell_size = 0.05",
                ));
            }
        },
    };
    let grid = GridParams {
        cells,
        theta_step_deg: step,
    };

    // Robot.
    let robot = match &raw.robot {
        None => None,
        Some(r) => {
            let radius = *r.radius.get_ref();
            if !(radius.is_finite() && radius >= 0.0) {
                return Err(cx.invalid(
                    "robot.radius",
                    cx.lines.of(&r.radius),
                    format!("{radius} is not valid; give a length >= 0"),
                ));
            }
            let pan = match &r.pan_limit_deg {
                None => 0.0,
                Some(p) => {
                    let v = *p.get_ref();
                    if !(v.is_finite() && (0.0..=180.0).contains(&v)) {
                        return Err(cx.invalid(
                            "robot.pan_limit_deg",
                            cx.lines.of(p),
                            format!("{v} is not valid; give degrees in [0, 180]"),
                        ));
                    }
                    v
                }
            };
            Some(Robot {
                radius,
                pan_limit: pan.to_radians(),
            })
        }
    };

    // Optimiser defaults.
    let mut optimize = OptimizeParams {
        placement: Placement::Both,
        min_distance: None,
    };
    if let Some(o) = &raw.optimize {
        if let Some(p) = &o.placement {
            optimize.placement = match p.get_ref().as_str() {
                "inside" => Placement::Inside,
                "border" => Placement::Border,
                "both" => Placement::Both,
                other => {
                    return Err(cx.invalid(
                        "optimize.placement",
                        cx.lines.of(p),
                        format!(
                            "\"{other}\" is not valid; give \"inside\", \"border\" or \"both\""
                        ),
                    ));
                }
            }
        }
        if let Some(d) = &o.min_distance {
            let v = *d.get_ref();
            if !(v.is_finite() && v > 0.0) {
                return Err(cx.invalid(
                    "optimize.min_distance",
                    cx.lines.of(d),
                    format!("{v} is not valid; give a length > 0"),
                ));
            }
            optimize.min_distance = Some(v);
        }
    }
    if let Some(d) = ov.min_distance {
        if !(d.is_finite() && d > 0.0) {
            return Err(cx.invalid(
                "optimize.min_distance (from --min-distance)",
                None,
                format!("{d} is not valid; give a length > 0"),
            ));
        }
        optimize.min_distance = Some(d);
    }

    // Landmarks.
    if raw.landmarks.len() > MAX_LANDMARKS {
        return Err(cx.invalid(
            format!("landmarks[{MAX_LANDMARKS}]"),
            cx.lines.of(&raw.landmarks[MAX_LANDMARKS]),
            format!(
                "{} landmarks given; at most {MAX_LANDMARKS} are supported (counts are stored in a byte): remove {}",
                raw.landmarks.len(),
                raw.landmarks.len() - MAX_LANDMARKS
            ),
        ));
    }
    let mut landmarks = Vec::new();
    for (b, l) in raw.landmarks.iter().enumerate() {
        let r = l.get_ref();
        let line = cx.lines.of(&r.x);
        let field = format!("landmarks[{b}]");
        let p = DVec2::new(*r.x.get_ref(), *r.y.get_ref());
        let pos = place_landmark(&workspace, p).map_err(|m| cx.invalid(&field, line, m))?;
        landmarks.push(Landmark {
            pos,
            name: r.name.clone(),
        });
    }

    // Planning queries.
    let mut plans = Vec::new();
    for (q, p) in raw.plan.iter().enumerate() {
        let r = p.get_ref();
        let pose = |v: &Spanned<Vec<f64>>, what: &str| -> Result<[f64; 3]> {
            let c = v.get_ref();
            if c.len() != 3 || c.iter().any(|c| !c.is_finite()) {
                return Err(cx.invalid(
                    format!("plan[{q}].{what}"),
                    cx.lines.of(v),
                    format!(
                        "{} is not a pose ({} numbers{}); give [x, y, theta_deg] with 3 finite numbers",
                        list(c),
                        c.len(),
                        if c.iter().any(|c| !c.is_finite()) {
                            ", not all finite"
                        } else {
                            ""
                        }
                    ),
                ));
            }
            Ok([c[0], c[1], c[2].to_radians()])
        };
        let pan = |v: &Option<Spanned<f64>>, what: &str| -> Result<f64> {
            match v {
                None => Ok(0.0),
                Some(s) => {
                    let d = *s.get_ref();
                    if d.is_finite() && d.abs() <= 180.0 {
                        Ok(d.to_radians())
                    } else {
                        Err(cx.invalid(
                            format!("plan[{q}].{what}"),
                            cx.lines.of(s),
                            format!("{d} is not valid; give degrees in [-180, 180]"),
                        ))
                    }
                }
            }
        };
        plans.push(PlanQuery {
            start: pose(&r.start, "start")?,
            goal: pose(&r.goal, "goal")?,
            start_pan: pan(&r.start_pan_deg, "start_pan_deg")?,
            goal_pan: pan(&r.goal_pan_deg, "goal_pan_deg")?,
        });
    }

    let scene = Scene {
        name: raw.name.clone().unwrap_or_else(|| {
            std::path::Path::new(origin)
                .file_stem()
                .map(|s| s.to_string_lossy().trim_start_matches('<').to_string())
                .unwrap_or_else(|| "scene".into())
        }),
        origin: origin.to_string(),
        workspace,
        sensor: Sensor {
            range,
            fov: fov_deg.to_radians(),
            min_landmarks: min_l as u32,
        },
        grid,
        robot,
        optimize,
        landmarks,
        plans,
    };
    // Refuses a grid too large for memory before anything is allocated.
    crate::grid::Grid::new(&scene)?;
    Ok(scene)
}

/// The dotted field a byte offset of the text falls in, found from the
/// nearest `key =` at or above it and the table header above that (with the
/// index of an array of tables: `landmarks[2].x`). A best effort for
/// messages of the TOML deserialiser, which give a span but no path.
fn field_at(text: &str, offset: usize) -> Option<String> {
    let b = text.as_bytes();
    let offset = offset.min(b.len());
    let line_end = b[offset..]
        .iter()
        .position(|&c| c == b'\n')
        .map_or(b.len(), |p| offset + p);
    let head = String::from_utf8_lossy(&b[..line_end]);
    let all: Vec<&str> = head.split('\n').collect();
    let mut key: Option<String> = None;
    for (n, line) in all.iter().enumerate().rev() {
        let t = line.trim();
        if let Some((name, array)) = table_header(t) {
            let table = if array {
                let index = all[..n]
                    .iter()
                    .filter(|l| table_header(l.trim()) == Some((name.clone(), true)))
                    .count();
                format!("{name}[{index}]")
            } else {
                name
            };
            return Some(match key {
                Some(k) => format!("{table}.{k}"),
                None => table,
            });
        }
        if key.is_none() {
            key = leading_key(t);
        }
    }
    key
}

/// `[name]` -> (name, false), `[[name]]` -> (name, true), else None (a line
/// of a multi-line array, for instance, holds commas or numbers only).
fn table_header(t: &str) -> Option<(String, bool)> {
    let t = t.split('#').next().unwrap_or("").trim();
    let (inner, array) = if let Some(r) = t.strip_prefix("[[").and_then(|r| r.strip_suffix("]]")) {
        (r, true)
    } else if let Some(r) = t.strip_prefix('[').and_then(|r| r.strip_suffix(']')) {
        (r, false)
    } else {
        return None;
    };
    let inner = inner.trim();
    let ok = !inner.is_empty()
        && inner.chars().any(|c| c.is_ascii_alphabetic())
        && inner
            .chars()
            .all(|c| c.is_ascii_alphanumeric() || "_-. \"'".contains(c));
    ok.then(|| (inner.replace(' ', ""), array))
}

/// The bare key of a `key = value` line.
fn leading_key(t: &str) -> Option<String> {
    let end = t
        .find(|c: char| !(c.is_ascii_alphanumeric() || c == '_' || c == '-' || c == '.'))
        .unwrap_or(t.len());
    let (k, rest) = t.split_at(end);
    (!k.is_empty() && rest.trim_start().starts_with('=')).then(|| k.to_string())
}

/// The deserialiser's words, in the scene file's terms.
fn plain_serde_message(m: &str) -> String {
    let mut s = m
        .replace("expected f64", "expected a number")
        .replace("expected i64", "expected a whole number")
        .replace("expected a sequence", "expected an array");
    // "expected struct RawSensor" -> "expected a table".
    while let Some(i) = s.find("struct Raw") {
        let end = s[i + 10..]
            .find(|c: char| !c.is_ascii_alphanumeric())
            .map_or(s.len(), |p| i + 10 + p);
        s.replace_range(i..end, "a table");
    }
    if s.starts_with("missing field") {
        s.push_str(" (it is required)");
    }
    s
}

/// A vertex for messages.
fn pt(p: DVec2) -> String {
    format!("[{}, {}]", p.x, p.y)
}

fn list(v: &[f64]) -> String {
    format!(
        "[{}]",
        v.iter()
            .map(|c| c.to_string())
            .collect::<Vec<_>>()
            .join(", ")
    )
}

/// Validates one ring: >= 3 vertices of 2 finite numbers each, no repeated
/// vertex, non-zero area, no self-intersection. Each refusal points at the
/// line of the vertex concerned.
fn ring(cx: &Ctx, field: &str, raw: &RawRing) -> Result<Vec<DVec2>> {
    let pts = raw.get_ref();
    let ring_line = cx.lines.of(raw);
    if pts.len() < 3 {
        return Err(cx.invalid(
            field,
            ring_line,
            format!(
                "{} vertices given; a polygon needs at least 3 [x, y] pairs",
                pts.len()
            ),
        ));
    }
    let line_of = |i: usize| cx.lines.of(&pts[i]);
    for (i, p) in pts.iter().enumerate() {
        let c = p.get_ref();
        if c.len() != 2 {
            return Err(cx.invalid(
                field,
                line_of(i),
                format!(
                    "vertex {i} {} has {} numbers; give [x, y]",
                    list(c),
                    c.len()
                ),
            ));
        }
        if !c.iter().all(|v| v.is_finite() && v.abs() <= MAX_COORDINATE) {
            return Err(cx.invalid(
                field,
                line_of(i),
                format!(
                    "vertex {i} {} is not a finite coordinate pair; give numbers of magnitude at most {MAX_COORDINATE:e}",
                    list(c)
                ),
            ));
        }
    }
    let v: Vec<DVec2> = pts
        .iter()
        .map(|p| DVec2::new(p.get_ref()[0], p.get_ref()[1]))
        .collect();
    let n = v.len();
    // Any repeat, not only consecutive ones: a ring that visits a point
    // twice is not simple.
    let mut order: Vec<usize> = (0..n).collect();
    order.sort_by(|&a, &b| {
        v[a].x
            .total_cmp(&v[b].x)
            .then(v[a].y.total_cmp(&v[b].y))
            .then(a.cmp(&b))
    });
    for w in order.windows(2) {
        let (i, j) = (w[0].min(w[1]), w[0].max(w[1]));
        if v[i] == v[j] {
            return Err(cx.invalid(
                field,
                line_of(j),
                format!(
                    "vertex {j} {} repeats vertex {i}; a polygon visits each point once: remove the duplicate",
                    pt(v[j])
                ),
            ));
        }
    }
    // All on one line (exact): said plainly rather than as a fold-back.
    let far = (1..n)
        .max_by(|&a, &b| v[a].distance(v[0]).total_cmp(&v[b].distance(v[0])))
        .unwrap_or(1);
    if (1..n).all(|i| orient(v[0], v[far], v[i]) == 0.0) {
        return Err(cx.invalid(
            field,
            ring_line,
            "the polygon has zero area (all its vertices lie on one line); give a simple polygon that encloses a region",
        ));
    }
    for i in 0..n {
        for j in i + 1..n {
            // Adjacent edges share a vertex; they may only overlap there.
            let adjacent = j == i + 1 || (i == 0 && j == n - 1);
            let (a, b) = (v[i], v[(i + 1) % n]);
            let (c, d) = (v[j], v[(j + 1) % n]);
            let bad = if adjacent {
                let (shared, other_i, other_j) = if j == i + 1 { (b, a, d) } else { (a, b, c) };
                // Folding back on itself: the far ends lie on the other edge.
                orient(other_i, shared, other_j) == 0.0
                    && (other_i - shared).dot(other_j - shared) > 0.0
            } else {
                segments_intersect(a, b, c, d)
            };
            if bad {
                return Err(cx.invalid(
                    field,
                    line_of(j),
                    format!(
                        "edge {i} ({} to {}) and edge {j} ({} to {}) {}: the polygon is not simple; give the vertices in boundary order, without crossings",
                        pt(a),
                        pt(b),
                        pt(c),
                        pt(d),
                        if adjacent { "fold back on each other" } else { "cross or touch" }
                    ),
                ));
            }
        }
    }
    // Simple but so thin that its area is lost in rounding.
    let extent = bbox_extent(&v);
    if signed_area2(&v).abs() <= 1e-12 * extent * extent {
        return Err(cx.invalid(
            field,
            ring_line,
            format!(
                "the polygon's area {:e} is negligible against its extent {extent}; give a polygon that encloses a region",
                signed_area2(&v).abs() / 2.0
            ),
        ));
    }
    Ok(v)
}

fn bbox_extent(v: &[DVec2]) -> f64 {
    let lo = v.iter().fold(DVec2::splat(f64::INFINITY), |a, p| a.min(*p));
    let hi = v
        .iter()
        .fold(DVec2::splat(f64::NEG_INFINITY), |a, p| a.max(*p));
    (hi - lo).max_element()
}

/// Edges of a ring as (index, start, end).
fn edges_of(r: &[DVec2]) -> impl Iterator<Item = (usize, DVec2, DVec2)> + '_ {
    (0..r.len()).map(move |i| (i, r[i], r[(i + 1) % r.len()]))
}

/// Holes strictly inside the outer ring and pairwise disjoint (no touching,
/// no nesting). `raw` gives the lines of the holes' vertices.
fn check_holes(cx: &Ctx, outer: &[DVec2], holes: &[Vec<DVec2>], raw: &[RawRing]) -> Result<()> {
    let line = |k: usize, i: usize| {
        raw[k]
            .get_ref()
            .get(i)
            .and_then(|p| cx.lines.of(p))
            .or_else(|| cx.lines.of(&raw[k]))
    };
    for (k, h) in holes.iter().enumerate() {
        let field = format!("workspace.holes[{k}]");
        for (e, a, b) in edges_of(h) {
            if let Some((f, c, d)) =
                edges_of(outer).find(|&(_, c, d)| segments_intersect(a, b, c, d))
            {
                return Err(cx.invalid(
                    &field,
                    line(k, e),
                    format!(
                        "edge {e} ({} to {}) crosses or touches edge {f} ({} to {}) of workspace.outer; a hole must lie strictly inside workspace.outer",
                        pt(a),
                        pt(b),
                        pt(c),
                        pt(d)
                    ),
                ));
            }
        }
        // No edge meets the outer ring, so the hole is wholly inside or
        // wholly outside it: one vertex tells.
        if !inside_ring(outer, h[0]) {
            return Err(cx.invalid(
                &field,
                line(k, 0),
                format!(
                    "lies outside workspace.outer (vertex 0 {} is outside it); a hole must lie strictly inside workspace.outer",
                    pt(h[0])
                ),
            ));
        }
        for (m, g) in holes.iter().enumerate().take(k) {
            for (e, a, b) in edges_of(h) {
                if let Some((f, c, d)) =
                    edges_of(g).find(|&(_, c, d)| segments_intersect(a, b, c, d))
                {
                    return Err(cx.invalid(
                        &field,
                        line(k, e),
                        format!(
                            "edge {e} ({} to {}) crosses or touches edge {f} ({} to {}) of workspace.holes[{m}]; holes must be pairwise disjoint: merge overlapping obstacles into one polygon",
                            pt(a),
                            pt(b),
                            pt(c),
                            pt(d)
                        ),
                    ));
                }
            }
            let (inner, outer_hole) = if inside_ring(g, h[0]) {
                (k, m)
            } else if inside_ring(h, g[0]) {
                (m, k)
            } else {
                continue;
            };
            return Err(cx.invalid(
                &field,
                line(k, 0),
                format!(
                    "workspace.holes[{inner}] lies inside workspace.holes[{outer_hole}]; holes must be pairwise disjoint: an obstacle inside an obstacle is part of it, remove workspace.holes[{inner}]"
                ),
            ));
        }
    }
    Ok(())
}

/// Checks that `p` lies in W and returns the position to use.
///
/// A point of W (closed) stays where it is; the engine treats one within
/// the snap tolerance of a wall as sitting on it
/// (`visibility::prepare_landmark`). A point outside W but within the
/// tolerance of its boundary is moved onto it: onto the nearest vertex when
/// one is that close, else onto the nearest edge point, stepped inward by
/// ulps until W holds it. The result always lies in W, so placing a placed
/// point returns it unchanged (scenes written by `to_toml` read back the
/// same).
pub(crate) fn place_landmark(w: &Workspace, p: DVec2) -> std::result::Result<DVec2, String> {
    if !(p.x.is_finite() && p.y.is_finite()) {
        return Err(format!(
            "position ({}, {}) is not finite; give real numbers x and y",
            p.x, p.y
        ));
    }
    if w.contains(p) {
        return Ok(p);
    }
    let tol = snap_tolerance(w);
    let edges = w.edges();
    let (e, (d, q)) = edges
        .iter()
        .map(|e| closest_on_segment(e.a, e.b, p))
        .enumerate()
        .min_by(|a, b| a.1.0.total_cmp(&b.1.0))
        .expect("a validated workspace has edges");
    if d <= tol {
        let vertex = w
            .rings()
            .flat_map(|r| r.iter())
            .map(|v| (v.distance(p), *v))
            .filter(|(dv, _)| *dv <= tol)
            .min_by(|a, b| a.0.total_cmp(&b.0));
        if let Some((_, v)) = vertex {
            return Ok(v);
        }
        // The projection may sit a rounding error off the edge line, maybe
        // outside W; step it inward by ulps until W (closed) holds it.
        let edge = edges[e];
        let inward = (edge.b - edge.a).perp().normalize();
        let ulp = q.abs().max_element().max(f64::MIN_POSITIVE) * f64::EPSILON;
        for k in 0..64 {
            let c = q + inward * (ulp * k as f64);
            if w.contains(c) {
                return Ok(c);
            }
        }
        return Err(format!(
            "position ({}, {}) is {d:.3e} from a wall but cannot be placed on it exactly; move it onto the wall or clearly inside",
            p.x, p.y
        ));
    }
    let wall = wall_name(w, e);
    let hint = format!(
        "put it in the free space or on a wall (points within {tol:.1e} of a wall are moved onto it)"
    );
    Err(match w.holes.iter().position(|h| inside_ring(h, p)) {
        Some(k) => format!(
            "position ({}, {}) lies inside obstacle workspace.holes[{k}], {d:.4} from its nearest wall ({wall}); {hint}",
            p.x, p.y
        ),
        None => format!(
            "position ({}, {}) lies outside workspace.outer, {d:.4} from the nearest wall ({wall}); {hint}",
            p.x, p.y
        ),
    })
}

/// "edge 2 of workspace.outer, [10, 0] to [10, 10]" for edge `e` of
/// [`Workspace::edges`]. Edge numbers follow the normalised orientation.
fn wall_name(w: &Workspace, mut e: usize) -> String {
    for (r, ring) in w.rings().enumerate() {
        if e < ring.len() {
            let name = if r == 0 {
                "workspace.outer".to_string()
            } else {
                format!("workspace.holes[{}]", r - 1)
            };
            return format!(
                "edge {} to {} of {name}",
                pt(ring[e]),
                pt(ring[(e + 1) % ring.len()])
            );
        }
        e -= ring.len();
    }
    "a wall".into()
}

/// The shortest decimal `d` of at most 17 digits with `d.to_radians() == rad`,
/// so that a scene written in degrees reads back to the same radians.
fn degrees_literal(rad: f64) -> String {
    let x = rad.to_degrees();
    let mut best: Option<String> = None;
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
                let lit = format!("{v:?}");
                if best.as_ref().is_none_or(|b| lit.len() < b.len()) {
                    best = Some(lit);
                }
                break;
            }
        }
    }
    best.unwrap_or_else(|| format!("{x:?}"))
}

/// A TOML basic string (the Debug format of Rust strings is not TOML).
fn toml_string(s: &str) -> String {
    toml::Value::String(s.to_string()).to_string()
}

/// Writes a scene back as TOML (landmarks as they are now).
pub(crate) fn write_scene(s: &Scene) -> String {
    let mut o = String::new();
    let pt = |p: &DVec2| format!("[{:?}, {:?}]", p.x, p.y);
    let _ = writeln!(o, "name = {}", toml_string(&s.name));
    let _ = writeln!(o, "\n[workspace]");
    let _ = writeln!(
        o,
        "outer = [{}]",
        s.workspace
            .outer
            .iter()
            .map(pt)
            .collect::<Vec<_>>()
            .join(", ")
    );
    let holes: Vec<String> = s
        .workspace
        .holes
        .iter()
        .map(|h| format!("[{}]", h.iter().map(pt).collect::<Vec<_>>().join(", ")))
        .collect();
    let _ = writeln!(o, "holes = [{}]", holes.join(", "));
    let _ = writeln!(o, "\n[sensor]");
    match s.sensor.range {
        Some(r) => {
            let _ = writeln!(o, "range = {r:?}");
        }
        None => {
            let _ = writeln!(o, "range = \"inf\"");
        }
    }
    let _ = writeln!(o, "fov_deg = {}", degrees_literal(s.sensor.fov));
    let _ = writeln!(o, "min_landmarks = {}", s.sensor.min_landmarks);
    let _ = writeln!(o, "\n[grid]");
    match s.grid.cells {
        CellSpec::Resolution(r) => {
            let _ = writeln!(o, "resolution = {r}");
        }
        CellSpec::CellSize(c) => {
            let _ = writeln!(o, "cell_size = {c:?}");
        }
    }
    let _ = writeln!(o, "theta_step_deg = {:?}", s.grid.theta_step_deg);
    if let Some(r) = &s.robot {
        let _ = writeln!(
            o,
            "\n[robot]\nradius = {:?}\npan_limit_deg = {}",
            r.radius,
            degrees_literal(r.pan_limit)
        );
    }
    let _ = writeln!(o, "\n[optimize]");
    let _ = writeln!(
        o,
        "placement = \"{}\"",
        match s.optimize.placement {
            Placement::Inside => "inside",
            Placement::Border => "border",
            Placement::Both => "both",
        }
    );
    if let Some(d) = s.optimize.min_distance {
        let _ = writeln!(o, "min_distance = {d:?}");
    }
    for l in &s.landmarks {
        let _ = writeln!(o, "\n[[landmarks]]\nx = {:?}\ny = {:?}", l.pos.x, l.pos.y);
        if let Some(n) = &l.name {
            let _ = writeln!(o, "name = {}", toml_string(n));
        }
    }
    for p in &s.plans {
        let _ = writeln!(
            o,
            "\n[[plan]]\nstart = [{:?}, {:?}, {}]\ngoal = [{:?}, {:?}, {}]\nstart_pan_deg = {}\ngoal_pan_deg = {}",
            p.start[0],
            p.start[1],
            degrees_literal(p.start[2]),
            p.goal[0],
            p.goal[1],
            degrees_literal(p.goal[2]),
            degrees_literal(p.start_pan),
            degrees_literal(p.goal_pan)
        );
    }
    o
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn field_paths_from_offsets() {
        let t = "name = \"x\"\n[sensor]\nfov = 3\n[[landmarks]]\nx = 1\n[[landmarks]]\nz = 2\n";
        assert_eq!(field_at(t, 0).as_deref(), Some("name"));
        assert_eq!(
            field_at(t, t.find("fov").unwrap()).as_deref(),
            Some("sensor.fov")
        );
        assert_eq!(
            field_at(t, t.find("z =").unwrap()).as_deref(),
            Some("landmarks[1].z")
        );
        let m = "[workspace]\nouter = [\n [0, 0],\n [1, \"a\"]]\n";
        assert_eq!(
            field_at(m, m.find("\"a\"").unwrap()).as_deref(),
            Some("workspace.outer")
        );
    }

    #[test]
    fn degrees_read_back_exactly() {
        for d in [90.0, 60.0, 45.0, 0.1, 359.99, -170.0, 1.0 / 3.0, 0.0] {
            let r: f64 = f64::to_radians(d);
            let lit = degrees_literal(r);
            assert_eq!(lit.parse::<f64>().unwrap().to_radians(), r, "{d} -> {lit}");
        }
        assert_eq!(degrees_literal(90f64.to_radians()), "90.0");
    }
}
