//! TOML -> validated [`Scene`]: every refusal names the origin (file), the
//! field and, where the TOML parser gives a span, the line, and says what
//! would be valid.

use super::{
    CellSpec, GridParams, Landmark, MAX_LANDMARKS, OptimizeParams, Placement, PlanQuery, Robot,
    Scene, Sensor, snap_tolerance,
};
use crate::error::{Error, Result};
use crate::geometry::{Workspace, closest_on_segment, segments_intersect, signed_area2};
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

#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
struct RawWorkspace {
    outer: Spanned<Vec<[f64; 2]>>,
    #[serde(default)]
    holes: Option<Spanned<Vec<Vec<[f64; 2]>>>>,
}

#[derive(Deserialize)]
#[serde(untagged)]
enum RawRange {
    Number(f64),
    Text(String),
}

#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
struct RawSensor {
    range: Spanned<RawRange>,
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
    x: f64,
    y: f64,
    name: Option<String>,
}

#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
struct RawPlan {
    start: Vec<f64>,
    goal: Vec<f64>,
    start_pan_deg: Option<f64>,
    goal_pan_deg: Option<f64>,
}

/// Resolves byte offsets to 1-based line numbers.
struct Lines<'a>(&'a str);

impl Lines<'_> {
    fn line(&self, offset: usize) -> usize {
        self.0[..offset.min(self.0.len())].matches('\n').count() + 1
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

/// Largest grid side accepted, in cells.
pub const MAX_RESOLUTION: u32 = 16384;

/// Parses and validates a scene. `origin` names the file in messages.
pub fn parse_scene(text: &str, origin: &str, ov: &SceneOverrides) -> Result<Scene> {
    let raw: RawScene = toml::from_str(text).map_err(|e| Error::Parse {
        origin: origin.to_string(),
        line: e.span().map(|s| Lines(text).line(s.start)),
        message: e.message().trim().to_string(),
    })?;
    let cx = Ctx {
        origin,
        lines: Lines(text),
    };

    // Workspace.
    let outer_line = cx.lines.of(&raw.workspace.outer);
    let outer = ring(
        &cx,
        "workspace.outer",
        outer_line,
        raw.workspace.outer.get_ref(),
    )?;
    let (holes_line, raw_holes) = match &raw.workspace.holes {
        Some(h) => (cx.lines.of(h), h.get_ref().clone()),
        None => (None, Vec::new()),
    };
    let mut holes = Vec::new();
    for (k, h) in raw_holes.iter().enumerate() {
        holes.push(ring(&cx, &format!("workspace.holes[{k}]"), holes_line, h)?);
    }
    check_holes(&cx, &outer, &holes, holes_line)?;
    let workspace = Workspace::new(outer, holes);

    // Sensor.
    let range_line = cx.lines.of(&raw.sensor.range);
    let mut range = match raw.sensor.range.get_ref() {
        RawRange::Number(r) if r.is_finite() && *r > 0.0 => Some(*r),
        RawRange::Number(f) if f.is_infinite() && *f > 0.0 => None,
        RawRange::Text(t) if t.trim().eq_ignore_ascii_case("inf") => None,
        RawRange::Number(r) => {
            return Err(cx.invalid(
                "sensor.range",
                range_line,
                format!("{r} is not a valid range; give a number > 0 or \"inf\""),
            ));
        }
        RawRange::Text(t) => {
            return Err(cx.invalid(
                "sensor.range",
                range_line,
                format!("\"{t}\" is not a valid range; give a number > 0 or \"inf\""),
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
            format!("{step} does not divide 360 into a whole number of layers; give e.g. 1, 2, 2.5, 5 or 10"),
        ));
    }
    if step >= fov_deg {
        return Err(cx.invalid(
            &step_field,
            step_line,
            format!("{step} is not smaller than the opening {fov_deg} (sensor.fov_deg); the effective opening fov - step must be positive"),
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
                    "give either resolution or cell_size, not both",
                ));
            }
            (Some(r), None) => {
                let v = *r.get_ref();
                if v < 1 || v > MAX_RESOLUTION as i64 {
                    return Err(cx.invalid("grid.resolution", cx.lines.of(r), format!("{v} is not valid; give 1 to {MAX_RESOLUTION} cells along the longer side")));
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
                    None,
                    "give resolution (cells along the longer side) or cell_size",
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
            "landmarks",
            cx.lines.of(&raw.landmarks[MAX_LANDMARKS]),
            format!(
                "{} landmarks given; at most {MAX_LANDMARKS} are supported",
                raw.landmarks.len()
            ),
        ));
    }
    let mut landmarks = Vec::new();
    for (b, l) in raw.landmarks.iter().enumerate() {
        let line = cx.lines.of(l);
        let field = format!("landmarks[{b}]");
        let p = DVec2::new(l.get_ref().x, l.get_ref().y);
        let pos = place_landmark(&workspace, p).map_err(|m| cx.invalid(&field, line, m))?;
        landmarks.push(Landmark {
            pos,
            name: l.get_ref().name.clone(),
        });
    }

    // Planning queries.
    let mut plans = Vec::new();
    for (q, p) in raw.plan.iter().enumerate() {
        let line = cx.lines.of(p);
        let r = p.get_ref();
        let pose = |v: &[f64], what: &str| -> Result<[f64; 3]> {
            if v.len() != 3 || v.iter().any(|c| !c.is_finite()) {
                return Err(cx.invalid(
                    format!("plan[{q}].{what}"),
                    line,
                    format!("{v:?} is not a pose; give [x, y, theta_deg] with finite numbers"),
                ));
            }
            Ok([v[0], v[1], v[2].to_radians()])
        };
        let pan = |v: Option<f64>, what: &str| -> Result<f64> {
            match v {
                None => Ok(0.0),
                Some(d) if d.is_finite() && d.abs() <= 180.0 => Ok(d.to_radians()),
                Some(d) => Err(cx.invalid(
                    format!("plan[{q}].{what}"),
                    line,
                    format!("{d} is not valid; give degrees in [-180, 180]"),
                )),
            }
        };
        plans.push(PlanQuery {
            start: pose(&r.start, "start")?,
            goal: pose(&r.goal, "goal")?,
            start_pan: pan(r.start_pan_deg, "start_pan_deg")?,
            goal_pan: pan(r.goal_pan_deg, "goal_pan_deg")?,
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
    crate::grid::Grid::new(&scene)?;
    Ok(scene)
}

/// Validates one ring: >= 3 finite vertices, no repeated vertex, non-zero
/// area, no self-intersection.
fn ring(cx: &Ctx, field: &str, line: Option<usize>, pts: &[[f64; 2]]) -> Result<Vec<DVec2>> {
    if pts.len() < 3 {
        return Err(cx.invalid(
            field,
            line,
            format!(
                "{} vertices given; a polygon needs at least 3 [x, y] pairs",
                pts.len()
            ),
        ));
    }
    if let Some((i, p)) = pts
        .iter()
        .enumerate()
        .find(|(_, p)| !(p[0].is_finite() && p[1].is_finite()))
    {
        return Err(cx.invalid(
            field,
            line,
            format!(
                "vertex {i} = [{}, {}] is not finite; give real numbers",
                p[0], p[1]
            ),
        ));
    }
    let v: Vec<DVec2> = pts.iter().map(|p| DVec2::new(p[0], p[1])).collect();
    let n = v.len();
    for i in 0..n {
        if v[i] == v[(i + 1) % n] {
            return Err(cx.invalid(
                field,
                line,
                format!(
                    "vertex {i} {:?} repeats the next one; remove the duplicate",
                    pts[i]
                ),
            ));
        }
    }
    if signed_area2(&v).abs() <= 1e-12 * bbox_extent(&v).powi(2) {
        return Err(cx.invalid(
            field,
            line,
            "the polygon has no area (all vertices on a line); give a simple polygon",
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
                crate::geometry::orient(other_i, shared, other_j) == 0.0
                    && (other_i - shared).dot(other_j - shared) > 0.0
            } else {
                segments_intersect(a, b, c, d)
            };
            if bad {
                return Err(cx.invalid(
                    field,
                    line,
                    format!("edges {i} and {j} intersect: the polygon is not simple; give the vertices in boundary order without crossings"),
                ));
            }
        }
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

fn edges_of(r: &[DVec2]) -> impl Iterator<Item = (DVec2, DVec2)> + '_ {
    (0..r.len()).map(move |i| (r[i], r[(i + 1) % r.len()]))
}

/// Holes strictly inside the outer ring and pairwise disjoint (no touching).
fn check_holes(cx: &Ctx, outer: &[DVec2], holes: &[Vec<DVec2>], line: Option<usize>) -> Result<()> {
    let inside = |ring: &[DVec2], p: DVec2| crate::geometry::inside_ring(ring, p);
    for (k, h) in holes.iter().enumerate() {
        let field = format!("workspace.holes[{k}]");
        for (a, b) in edges_of(h) {
            if edges_of(outer).any(|(c, d)| segments_intersect(a, b, c, d)) {
                return Err(cx.invalid(&field, line, "touches or crosses the outer boundary; a hole must lie strictly inside workspace.outer"));
            }
        }
        if !inside(outer, h[0]) {
            return Err(cx.invalid(&field, line, format!("vertex 0 [{}, {}] is outside workspace.outer; a hole must lie strictly inside it", h[0].x, h[0].y)));
        }
        for (m, g) in holes.iter().enumerate().take(k) {
            let touch =
                edges_of(h).any(|(a, b)| edges_of(g).any(|(c, d)| segments_intersect(a, b, c, d)));
            if touch || inside(g, h[0]) || inside(h, g[0]) {
                return Err(cx.invalid(&field, line, format!("overlaps or touches workspace.holes[{m}]; holes must be pairwise disjoint (merge them into one polygon)")));
            }
        }
    }
    Ok(())
}

/// Checks that `p` lies in W; a point within the snap tolerance of the
/// boundary is moved onto it. Returns the position to use.
pub(crate) fn place_landmark(w: &Workspace, p: DVec2) -> std::result::Result<DVec2, String> {
    if !(p.x.is_finite() && p.y.is_finite()) {
        return Err(format!(
            "position ({}, {}) is not finite; give real x and y",
            p.x, p.y
        ));
    }
    let tol = snap_tolerance(w);
    let (d, q) = w.boundary_distance(p);
    if d <= tol {
        // Snap onto a vertex when one is that close, else onto the edge.
        let vertex = w
            .rings()
            .flat_map(|r| r.iter())
            .find(|v| v.distance(p) <= tol);
        if let Some(v) = vertex {
            return Ok(*v);
        }
        // The projection may sit a rounding error off the edge line, maybe
        // outside W; step it inward by ulps until W (closed) holds it. The
        // engine still treats it as on the wall (visibility::prepare_landmark).
        let edge = w
            .edges()
            .into_iter()
            .min_by(|a, b| {
                closest_on_segment(a.a, a.b, p)
                    .0
                    .total_cmp(&closest_on_segment(b.a, b.b, p).0)
            })
            .expect("a workspace has edges");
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
    if w.contains(p) {
        return Ok(p);
    }
    let in_hole = w
        .holes
        .iter()
        .position(|h| crate::geometry::inside_ring(h, p));
    Err(match in_hole {
        Some(k) => format!(
            "position ({}, {}) lies inside obstacle workspace.holes[{k}] ({d:.4} from its wall); put it in the free space or on a wall",
            p.x, p.y
        ),
        None => format!(
            "position ({}, {}) lies outside workspace.outer ({d:.4} from the nearest wall); put it in the free space or on a wall",
            p.x, p.y
        ),
    })
}

/// Writes a scene back as TOML (landmarks as they are now).
pub(crate) fn write_scene(s: &Scene) -> String {
    let mut o = String::new();
    let pt = |p: &DVec2| format!("[{}, {}]", p.x, p.y);
    let _ = writeln!(o, "name = {:?}", s.name);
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
    let _ = writeln!(o, "fov_deg = {:?}", s.sensor.fov.to_degrees());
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
            "\n[robot]\nradius = {:?}\npan_limit_deg = {:?}",
            r.radius,
            r.pan_limit.to_degrees()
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
            let _ = writeln!(o, "name = {n:?}");
        }
    }
    for p in &s.plans {
        let _ = writeln!(
            o,
            "\n[[plan]]\nstart = [{:?}, {:?}, {:?}]\ngoal = [{:?}, {:?}, {:?}]\nstart_pan_deg = {:?}\ngoal_pan_deg = {:?}",
            p.start[0],
            p.start[1],
            p.start[2].to_degrees(),
            p.goal[0],
            p.goal[1],
            p.goal[2].to_degrees(),
            p.start_pan.to_degrees(),
            p.goal_pan.to_degrees()
        );
    }
    o
}
