//! Raw scene -> validated [`Scene`], one function per section of the file
//! (workspace, sensor, grid, robot, optimize, landmarks, plan). A value
//! given by an override is judged by the same check as the file's and
//! refused as an [`Error::Parameter`] naming the override.
//!
//! Never reads text (raw.rs does) and never builds the grid: it asks
//! [`Shape`] only whether a cell size gives a grid that can be counted.

use super::Shape;
use super::field::{Ctx, list};
use super::place::{
    MarkerFields, marker, marker_defaults, place_landmark, same_marker_tolerance, twin,
    twin_message,
};
use super::polygon;
use super::raw::{
    At, Given, Lines, RawGrid, RawLandmark, RawMarkers, RawOptimize, RawPlan, RawRobot, RawScene,
    RawWorkspace,
};
use super::{
    CellSpec, GridParams, Landmark, MAX_LANDMARKS, MAX_LAYERS, MAX_RESOLUTION, MarkerDefaults,
    OptimizeParams, PlacementMode, PlanQuery, Robot, Scene, Sensors,
};
use crate::error::{Error, Result};
use crate::fmt::short;
use crate::geometry::Workspace;
use crate::map::{MapOptions, MapWorld, UnknownAs};
use glam::DVec2;
use std::path::Path;

/// Validates every section; `text` is the file the spans point into.
/// `map` is a map already read, for a scene whose workspace table is empty
/// (a bare map YAML made into a scene).
pub(super) fn scene(
    raw: RawScene,
    origin: &str,
    text: &str,
    map: Option<MapWorld>,
) -> Result<Scene> {
    let cx = Ctx {
        origin,
        lines: Lines(text),
    };
    // The landmarks are kept in W by a map's simplification.
    let keep: Vec<DVec2> = raw
        .landmarks
        .iter()
        .map(|l| DVec2::new(l.value.x.value, l.value.y.value))
        .collect();
    let (workspace, map) = workspace(&cx, &raw.workspace, map, &keep)?;
    let checked = super::sensors::sensors(&cx, &raw.sensor, &raw.sensors)?;
    let narrowest = (&checked.narrowest, checked.narrowest_field.as_str());
    let grid = grid(&cx, &raw.grid, narrowest, &workspace)?;
    let sensors = checked.sensors;
    let robot = raw.robot.as_ref().map(|r| robot(&cx, r)).transpose()?;
    let pan = raw.robot.as_ref().and_then(|r| r.pan_limit_deg.as_ref());
    super::sensors::refuse_pan_with_offsets(&cx, pan, &sensors)?;
    let optimize = optimize(&cx, raw.optimize.as_ref())?;
    let markers = markers(&cx, raw.markers.as_ref(), sensors.range())?;
    let landmarks = landmarks(&cx, &raw.landmarks, &workspace, map.as_ref())?;
    distinct(
        &cx,
        &raw.landmarks,
        &landmarks,
        &workspace,
        sensors.min_landmarks,
    )?;
    let landmarks = landmark_markers(
        &cx,
        &raw.landmarks,
        landmarks,
        &workspace,
        &markers,
        &sensors,
    )?;
    let plans = raw
        .plan
        .iter()
        .enumerate()
        .map(|(q, p)| plan(&cx, q, &p.value))
        .collect::<Result<_>>()?;
    let roi = super::roi::rois(&cx, &raw.roi, map.as_ref(), &workspace)?;
    let name = raw.name.unwrap_or_else(|| {
        std::path::Path::new(origin)
            .file_stem()
            .map(|s| s.to_string_lossy().trim_start_matches('<').to_string())
            .unwrap_or_else(|| "scene".into())
    });
    Ok(Scene {
        name,
        origin: origin.to_string(),
        workspace,
        sensors,
        grid,
        robot,
        optimize,
        landmarks,
        markers,
        plans,
        roi,
        map: map.map(|m| m.info),
    })
}

/// The workspace from its rings, or from a map (returned too).
fn workspace(
    cx: &Ctx,
    raw: &RawWorkspace,
    preloaded: Option<MapWorld>,
    keep: &[DVec2],
) -> Result<(Workspace, Option<MapWorld>)> {
    let line = |at: &At| cx.lines.of(at);
    let tol = simplify(cx, raw)?;
    super::drawing::refuse_stray(cx, raw)?;
    if let (Some(d), None) = (&raw.dxf, &preloaded) {
        return super::drawing::workspace(cx, raw, d, tol, keep);
    }
    let holes = raw.holes.as_ref().map(|h| h.value.as_slice());
    match (&raw.outer, &raw.map) {
        (Some(outer), None) => {
            let map_only = [
                raw.unknown.as_ref().map(|g| ("unknown", &g.at)),
                raw.region.as_ref().map(|g| ("region", &g.at)),
            ];
            if let Some((name, at)) = map_only.into_iter().flatten().next() {
                return Err(cx.invalid(
                    format!("workspace.{name}"),
                    line(at),
                    "applies only to a map; give map = \"floor.yaml\" instead of outer and holes, or remove it",
                ));
            }
            if let (Some(g), true) = (&raw.simplify, tol > 0.0) {
                let m = "applies only to a map (its pixel outline); a polygon scene's rings are used as given: remove it or give 0".to_string();
                return Err(cx.refuse("workspace.simplify", g, short(tol), m));
            }
            Ok((polygon::workspace(cx, outer, holes)?, None))
        }
        (Some(_), Some(m)) => Err(cx.invalid(
            "workspace.map",
            line(&m.at),
            "both outer and map are given; give either the rings (outer and holes) or a map YAML file",
        )),
        (None, Some(m)) => {
            if let Some(h) = &raw.holes {
                return Err(cx.invalid(
                    "workspace.holes",
                    line(&h.at),
                    "holes apply only to outer; a map's obstacles are its occupied pixels: remove holes",
                ));
            }
            let mut world = match preloaded {
                Some(w) => w,
                None => map_world(cx, raw, m)?,
            };
            world.simplify(tol, keep);
            Ok((world.workspace.clone(), Some(world)))
        }
        (None, None) => match preloaded {
            Some(mut w) => {
                w.simplify(tol, keep);
                Ok((w.workspace.clone(), Some(w)))
            }
            None => Err(cx.invalid(
                "workspace",
                None,
                "neither outer nor map is given; give outer = [[x, y], ...] (with holes if any) or map = \"floor.yaml\" (a ROS map YAML file, relative to this file)",
            )),
        },
    }
}

/// `workspace.simplify`: metres >= 0, 0 when absent.
fn simplify(cx: &Ctx, raw: &RawWorkspace) -> Result<f64> {
    match &raw.simplify {
        None => Ok(0.0),
        Some(g) if g.value.is_finite() && g.value >= 0.0 => Ok(g.value),
        Some(g) => {
            let v = short(g.value);
            let m = format!(
                "{v} is not valid; give a distance in metres >= 0 (0 keeps the exact outline), such as 0.05"
            );
            Err(cx.refuse("workspace.simplify", g, v, m))
        }
    }
}

/// Reads the scene's map with its `unknown` and `region`; a refusal of the
/// map names the scene's field and, in its message, the map's file and
/// field.
fn map_world(cx: &Ctx, raw: &RawWorkspace, m: &Given<String>) -> Result<MapWorld> {
    let mut options = MapOptions::default();
    if let Some(u) = &raw.unknown {
        options.unknown = u.value.parse().map_err(|_| {
            let names: Vec<String> = UnknownAs::names()
                .iter()
                .map(|n| format!("\"{n}\""))
                .collect();
            cx.invalid(
                "workspace.unknown",
                cx.lines.of(&u.at),
                format!("\"{}\" is not valid; give {}", u.value, names.join(" or ")),
            )
        })?;
    }
    options.region = super::field::region(cx, raw, "the map frame")?;
    let folder = Path::new(cx.origin).parent().unwrap_or(Path::new(""));
    let path = folder.join(&m.value);
    crate::map::load(&path, &options).map_err(|e| {
        let (field, at) = match (&e, &raw.region) {
            (Error::Invalid { field, .. }, Some(r)) if field == "region" => {
                ("workspace.region", &r.at)
            }
            _ => ("workspace.map", &m.at),
        };
        let message = match &e {
            Error::Io { source, .. } => format!("{e}: {source}"),
            _ => e.to_string(),
        };
        cx.invalid(field, cx.lines.of(at), message)
    })
}

/// The layer width and the grid's size; `fov` is the narrowest validated
/// opening, given by the field `fov_field`.
fn grid(
    cx: &Ctx,
    raw: &RawGrid,
    (fov, fov_field): (&Given<f64>, &str),
    ws: &Workspace,
) -> Result<GridParams> {
    let fov_deg = fov.value;
    let g = &raw.theta_step_deg;
    let s = short(g.value);
    let layers = theta_layers(g.value).map_err(|m| cx.refuse("grid.theta_step_deg", g, s, m))?;
    // Exactly 360 / T, so that T * step is a full turn whatever the
    // rounding of the decimal in the file.
    let step = 360.0 / layers as f64;
    if step >= fov_deg {
        let (s, f) = (short(step), short(fov_deg));
        let m = format!(
            "{s} is not smaller than the opening {f} ({fov_field}); the effective opening fov - step must be positive: give a step below {f} that divides 360"
        );
        // The value that changed is the one to blame: an opening given by
        // an override against the file's step names the override.
        if let (At::Span(_), At::Override(_)) = (&g.at, &fov.at) {
            let line = cx
                .lines
                .of(&g.at)
                .map(|l| format!(":{l}"))
                .unwrap_or_default();
            let m = format!(
                "{f} is not larger than the layer width {s} (grid.theta_step_deg, {}{line}); the effective opening fov - step must be positive: give an opening above {s}, or a finer theta step",
                cx.origin
            );
            return Err(cx.refuse(fov_field, fov, f, m));
        }
        return Err(cx.refuse("grid.theta_step_deg", g, s, m));
    }
    let cells = cells(cx, raw)?;
    if let Some(c) = &raw.cell_size
        && let Some(m) = Shape::of(ws, cells).uncountable(layers)
    {
        return Err(cx.refuse("grid.cell_size", c, short(c.value), m));
    }
    Ok(GridParams {
        cells,
        theta_step_deg: step,
    })
}

/// The number of layers a step gives, or why it gives none.
fn theta_layers(step: f64) -> std::result::Result<usize, String> {
    let s = short(step);
    let examples = "such as 1, 2, 2.5, 5 or 10";
    if !(step.is_finite() && step > 0.0 && step < 360.0) {
        return Err(format!(
            "{s} is not a valid step: it must lie in (0, 360) and divide 360 into a whole number of layers; give one {examples}"
        ));
    }
    let layers = 360.0 / step;
    if layers.round() > MAX_LAYERS as f64 {
        return Err(format!(
            "{s} gives too many layers: 360 / {s} = {}, more than the cap of {MAX_LAYERS} (layer indices are stored in 16 bits); the smallest step allowed is 360 / {MAX_LAYERS} = {}: give a step at least that large which divides 360, such as 0.01, 0.1 or 1",
            short(layers.round()),
            short(360.0 / MAX_LAYERS as f64)
        ));
    }
    if (layers - layers.round()).abs() > 1e-9 * layers {
        return Err(format!(
            "{s} does not divide 360 into a whole number of layers (360 / {s} = {layers:.2}); give a step {examples}"
        ));
    }
    Ok(layers.round() as usize)
}

/// Exactly one of resolution and cell size, each in its range.
fn cells(cx: &Ctx, raw: &RawGrid) -> Result<CellSpec> {
    match (&raw.resolution, &raw.cell_size) {
        (Some(_), Some(c)) => Err(cx.invalid(
            "grid.cell_size",
            cx.lines.of(&c.at),
            "both resolution and cell_size are given; give exactly one of them",
        )),
        (Some(r), None) => {
            if !(1..=MAX_RESOLUTION as i64).contains(&r.value) {
                let v = r.value.to_string();
                let m = format!(
                    "{v} is not valid; give 1 to {MAX_RESOLUTION} cells along the longer side"
                );
                return Err(cx.refuse("grid.resolution", r, v, m));
            }
            Ok(CellSpec::Resolution(r.value as u32))
        }
        (None, Some(c)) => {
            if !(c.value.is_finite() && c.value > 0.0) {
                let v = short(c.value);
                let m = format!("{v} is not valid; give a length > 0");
                return Err(cx.refuse("grid.cell_size", c, v, m));
            }
            Ok(CellSpec::CellSize(c.value))
        }
        (None, None) => Err(cx.invalid(
            "grid",
            cx.lines.of(&raw.theta_step_deg.at),
            "neither resolution nor cell_size is given; give one of them: resolution = 256 (cells along the longer side) or cell_size = 0.05",
        )),
    }
}

/// Why a robot radius is not valid, or `None`.
pub(super) fn radius_problem(radius: f64) -> Option<String> {
    (!(radius.is_finite() && radius >= 0.0))
        .then(|| format!("{} is not valid; give a length >= 0", short(radius)))
}

/// Why a pan limit in degrees is not valid, or `None`.
pub(super) fn pan_limit_problem(deg: f64) -> Option<String> {
    (!(deg.is_finite() && (0.0..=180.0).contains(&deg)))
        .then(|| format!("{} is not valid; give degrees in [0, 180]", short(deg)))
}

fn robot(cx: &Ctx, raw: &RawRobot) -> Result<Robot> {
    let r = &raw.radius;
    if let Some(m) = radius_problem(r.value) {
        return Err(cx.refuse("robot.radius", r, short(r.value), m));
    }
    let pan = match &raw.pan_limit_deg {
        None => 0.0,
        Some(p) => {
            if let Some(m) = pan_limit_problem(p.value) {
                return Err(cx.refuse("robot.pan_limit_deg", p, short(p.value), m));
            }
            p.value
        }
    };
    Ok(Robot {
        radius: r.value,
        pan_limit: pan.to_radians(),
    })
}

fn optimize(cx: &Ctx, raw: Option<&RawOptimize>) -> Result<OptimizeParams> {
    let mut optimize = OptimizeParams {
        placement: PlacementMode::Both,
        min_distance: None,
        min_component: None,
    };
    let Some(raw) = raw else {
        return Ok(optimize);
    };
    if let Some(p) = &raw.placement {
        optimize.placement = p.value.parse().map_err(|_| {
            let v = format!("\"{}\"", p.value);
            let m = format!("{v} is not valid; give {}", one_of(&PlacementMode::names()));
            cx.refuse("optimize.placement", p, v, m)
        })?;
    }
    if let Some(d) = &raw.min_distance {
        if !(d.value.is_finite() && d.value > 0.0) {
            let v = short(d.value);
            let m = format!("{v} is not valid; give a length > 0");
            return Err(cx.refuse("optimize.min_distance", d, v, m));
        }
        optimize.min_distance = Some(d.value);
    }
    if let Some(c) = &raw.min_component {
        if !(c.value.is_finite() && c.value >= 0.0) {
            let v = short(c.value);
            let m = format!("{v} is not valid; give a volume >= 0 (units^2 rad)");
            return Err(cx.refuse("optimize.min_component", c, v, m));
        }
        optimize.min_component = Some(c.value);
    }
    Ok(optimize)
}

/// `"a", "b" or "c"`.
fn one_of(names: &[&str]) -> String {
    let quoted: Vec<String> = names.iter().map(|n| format!("\"{n}\"")).collect();
    match quoted.split_last() {
        Some((last, rest)) if !rest.is_empty() => format!("{} or {last}", rest.join(", ")),
        _ => quoted.concat(),
    }
}

fn landmarks(
    cx: &Ctx,
    raw: &[Given<RawLandmark>],
    ws: &Workspace,
    map: Option<&MapWorld>,
) -> Result<Vec<Landmark>> {
    if raw.len() > MAX_LANDMARKS {
        return Err(cx.invalid(
            format!("landmarks[{MAX_LANDMARKS}]"),
            cx.lines.of(&raw[MAX_LANDMARKS].at),
            format!(
                "{} landmarks given; at most {MAX_LANDMARKS} are supported: remove {}",
                raw.len(),
                raw.len() - MAX_LANDMARKS
            ),
        ));
    }
    raw.iter()
        .enumerate()
        .map(|(b, l)| {
            let l = &l.value;
            let p = DVec2::new(l.x.value, l.y.value);
            let pos = place_landmark(ws, p).map_err(|m| {
                // On a map, the pixel says more than the nearest wall.
                let m = match map {
                    Some(w) if p.is_finite() => w.landmark_problem(p),
                    _ => m,
                };
                cx.invalid(format!("landmarks[{b}]"), cx.lines.of(&l.x.at), m)
            })?;
            Ok(Landmark {
                pos,
                name: l.name.clone(),
                marker: crate::scene::Marker::ANY,
            })
        })
        .collect()
}

/// No two landmarks at one position (a marker listed twice): the later one
/// is refused, naming the earlier one and its line.
fn distinct(
    cx: &Ctx,
    raw: &[Given<RawLandmark>],
    landmarks: &[Landmark],
    ws: &Workspace,
    l: u32,
) -> Result<()> {
    let pos: Vec<DVec2> = landmarks.iter().map(|l| l.pos).collect();
    let tol = same_marker_tolerance(ws);
    let Some((a, b)) = twin(&pos, tol) else {
        return Ok(());
    };
    let line = |k: usize| cx.lines.of(&raw[k].value.x.at);
    let earlier = format!(
        "landmarks[{a}]{}{}",
        landmarks[a]
            .name
            .as_ref()
            .map(|n| format!(" \"{n}\""))
            .unwrap_or_default(),
        line(a).map(|n| format!(" (line {n})")).unwrap_or_default()
    );
    let later = match &landmarks[b].name {
        Some(n) => format!("landmark \"{n}\""),
        None => "this landmark".into(),
    };
    let m = twin_message(&later, &earlier, pos[a], tol, l);
    Err(cx.invalid(format!("landmarks[{b}]"), line(b), m))
}

/// The values of optional fields.
fn values<const N: usize>(g: [&Option<Given<f64>>; N]) -> [Option<f64>; N] {
    g.map(|g| g.as_ref().map(|g| g.value))
}

/// `[markers]`, every field checked as a landmark's is.
fn markers(cx: &Ctx, raw: Option<&RawMarkers>, sensor: Option<f64>) -> Result<MarkerDefaults> {
    let Some(raw) = raw else {
        return Ok(MarkerDefaults::default());
    };
    let [max_incidence_deg, min_range, range] =
        values([&raw.max_incidence_deg, &raw.min_range, &raw.range]);
    let f = MarkerFields {
        max_incidence_deg,
        min_range,
        range,
        ..Default::default()
    };
    marker_defaults(&f, sensor).map_err(|(field, m)| {
        let g = match field {
            "max_incidence_deg" => &raw.max_incidence_deg,
            "range" => &raw.range,
            _ => &raw.min_range,
        };
        let line = g.as_ref().and_then(|g| cx.lines.of(&g.at));
        cx.invalid(format!("markers.{field}"), line, m)
    })
}

/// Each landmark's marker: its own fields, the rest from `[markers]` and
/// its wall. A refusal names the landmark (index and name) and the field.
fn landmark_markers(
    cx: &Ctx,
    raw: &[Given<RawLandmark>],
    mut landmarks: Vec<Landmark>,
    ws: &Workspace,
    defaults: &MarkerDefaults,
    sensor: &Sensors,
) -> Result<Vec<Landmark>> {
    for (b, (l, lm)) in raw.iter().zip(landmarks.iter_mut()).enumerate() {
        let l = &l.value;
        let g = [&l.normal_deg, &l.max_incidence_deg, &l.min_range, &l.range];
        let [normal_deg, max_incidence_deg, min_range, range] = values(g);
        let f = MarkerFields {
            normal_deg,
            max_incidence_deg,
            min_range,
            range,
        };
        lm.marker = marker(ws, defaults, sensor.range(), lm.pos, &f).map_err(|(field, m)| {
            let at = match field {
                "normal_deg" => &l.normal_deg,
                "max_incidence_deg" => &l.max_incidence_deg,
                "range" => &l.range,
                _ => &l.min_range,
            };
            let line = at
                .as_ref()
                .map_or(cx.lines.of(&l.x.at), |g| cx.lines.of(&g.at));
            let who = l
                .name
                .as_ref()
                .map(|n| format!("landmark \"{n}\": "))
                .unwrap_or_default();
            cx.invalid(format!("landmarks[{b}].{field}"), line, format!("{who}{m}"))
        })?;
    }
    Ok(landmarks)
}

/// Query `q` of the file: poses of 3 finite numbers, pans in [-180, 180].
fn plan(cx: &Ctx, q: usize, raw: &RawPlan) -> Result<PlanQuery> {
    let pose = |v: &Given<Vec<f64>>, what: &str| -> Result<[f64; 3]> {
        let c = &v.value;
        let finite = c.iter().all(|c| c.is_finite());
        if c.len() != 3 || !finite {
            return Err(cx.invalid(
                format!("plan[{q}].{what}"),
                cx.lines.of(&v.at),
                format!(
                    "{} is not a pose ({} numbers{}); give [x, y, theta_deg] with 3 finite numbers",
                    list(c),
                    c.len(),
                    if finite { "" } else { ", not all finite" }
                ),
            ));
        }
        Ok([c[0], c[1], crate::geometry::heading_deg(c[2]).to_radians()])
    };
    let pan = |v: &Option<Given<f64>>, what: &str| -> Result<f64> {
        match v {
            None => Ok(0.0),
            Some(s) if s.value.is_finite() && s.value.abs() <= 180.0 => Ok(s.value.to_radians()),
            Some(s) => Err(cx.invalid(
                format!("plan[{q}].{what}"),
                cx.lines.of(&s.at),
                format!(
                    "{} is not valid; give degrees in [-180, 180]",
                    short(s.value)
                ),
            )),
        }
    };
    Ok(PlanQuery {
        start: pose(&raw.start, "start")?,
        goal: pose(&raw.goal, "goal")?,
        start_pan: pan(&raw.start_pan_deg, "start_pan_deg")?,
        goal_pan: pan(&raw.goal_pan_deg, "goal_pan_deg")?,
    })
}
