//! The JSON API the page uses (README, "serve"): what each route reads and
//! answers. A placement is `{"landmarks": [[x, y], ...]}` in scene units;
//! each is placed as `evaluate --placements` places a line's (checked to
//! lie in W, snapped onto a wall), and a refusal is a 422 that names the
//! landmark (`"landmark": i`). Arrays of the grid travel as runs: LEB128
//! varint pairs (value, length), base64 ([`Runs`]).

use super::http::{Reply, common, error};
use super::state::App;
use glam::DVec2;
use hyper::StatusCode;
use hyper::body::Bytes;
use hyper::header::{self, HeaderValue};
use locspace::output::files::EvaluationLine;
use locspace::scene::exact_degrees;
use serde::{Deserialize, Serialize};
use serde_json::Value;
use std::sync::Arc;
use std::time::Instant;

/// The editor page, self-contained.
pub const PAGE: &str = include_str!("../../../assets/editor.html");

/// Most markers the editor takes in one placement (each is a footprint of
/// the scene's grid kept in memory).
pub const MAX_MARKERS: usize = 1024;

/// A JSON answer.
pub fn json<T: Serialize + ?Sized>(status: StatusCode, v: &T) -> Reply {
    let body = serde_json::to_vec(v).expect("plain data serialises");
    let mut r = hyper::Response::new(http_body_util::Full::new(Bytes::from(body)));
    *r.status_mut() = status;
    r.headers_mut().insert(
        header::CONTENT_TYPE,
        HeaderValue::from_static("application/json"),
    );
    common(r)
}

/// An array of the grid as runs of equal values: LEB128 varint pairs
/// (value, length), base64.
#[derive(Serialize)]
pub struct Runs {
    /// Values in all.
    pub length: usize,
    pub data: String,
}

impl Runs {
    pub fn of(values: impl IntoIterator<Item = u32>) -> Runs {
        let mut out = Vec::new();
        let mut length = 0;
        let mut run: Option<(u32, u64)> = None;
        for v in values {
            length += 1;
            run = match run {
                Some((x, n)) if x == v => Some((x, n + 1)),
                Some((x, n)) => {
                    varint(&mut out, x as u64);
                    varint(&mut out, n);
                    Some((v, 1))
                }
                None => Some((v, 1)),
            };
        }
        if let Some((x, n)) = run {
            varint(&mut out, x as u64);
            varint(&mut out, n);
        }
        Runs {
            length,
            data: locspace::output::html::base64(&out),
        }
    }
}

fn varint(out: &mut Vec<u8>, mut v: u64) {
    while v >= 0x80 {
        out.push((v as u8) | 0x80);
        v >>= 7;
    }
    out.push(v as u8);
}

/// `GET /api/scene`.
pub fn scene(app: &App) -> Reply {
    json(StatusCode::OK, &scene_json(app))
}

fn scene_json(app: &App) -> Value {
    let s = app.scene();
    let live = app.live();
    let engine = live.engine();
    let g = *engine.grid();
    let ring = |r: &[DVec2]| r.iter().map(|p| [p.x, p.y]).collect::<Vec<_>>();
    let map = locspace::map::backdrop::for_map(s.map.as_ref())
        .ok()
        .flatten()
        .map(|m| {
            serde_json::json!({
                "width": m.width, "height": m.height, "origin": [m.origin.x, m.origin.y],
                "resolution": m.resolution, "classes": Runs::of(m.classes.iter().map(|&c| c as u32)),
            })
        });
    let step = s.grid.theta_step_deg;
    serde_json::json!({
        "version": 1,
        "scene": s.name,
        "origin": s.origin,
        "grid": {
            "nx": g.nx, "ny": g.ny, "layers": g.layers, "origin": [g.origin.x, g.origin.y],
            "cell_size": g.h, "theta_step_deg": step,
        },
        "sensor": {
            "min_landmarks": s.sensors.min_landmarks,
            "effective_fov_deg": s.sensors.list[0].fov.to_degrees() - step,
            "heads": s.sensors.list.iter().map(|h| serde_json::json!({
                "name": h.name, "yaw_deg": h.yaw.to_degrees(), "fov_deg": h.fov.to_degrees(),
                "range": h.range, "min_range": h.min_range,
                "x": h.offset.x, "y": h.offset.y,
            })).collect::<Vec<_>>(),
        },
        "workspace": {
            "outer": ring(&s.workspace.outer),
            "holes": s.workspace.holes.iter().map(|h| ring(h)).collect::<Vec<_>>(),
        },
        "free": Runs::of(engine.free().iter().map(|&f| f as u32)),
        "map": map,
        "landmarks": s.landmarks.iter().enumerate().map(|(b, l)| serde_json::json!({
            "name": s.landmark_label(b), "x": l.pos.x, "y": l.pos.y,
            "normal_deg": l.marker.normal.map(exact_degrees),
            "max_incidence_deg": l.marker.cone().map(|(_, i)| exact_degrees(i)),
            "min_range": l.marker.min_range, "range": l.marker.range,
        })).collect::<Vec<_>>(),
        "placement": s.optimize.placement.name(),
        "spacing": app.spacing(),
        "d_lim": s.optimize.min_distance,
        "budget": app.budget(),
        "out": app.out().display().to_string(),
        "max_markers": MAX_MARKERS,
    })
}

#[derive(Deserialize)]
#[serde(untagged)]
enum LayerArg {
    One(usize),
    Named(String),
}

#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
struct Placement {
    landmarks: Vec<[f64; 2]>,
    /// `/api/evaluate`: the layer whose counts come back, or "all".
    #[serde(default)]
    layer: Option<LayerArg>,
    /// `/api/cell`: the point probed.
    #[serde(default)]
    x: Option<f64>,
    #[serde(default)]
    y: Option<f64>,
    /// `/api/optimize`: evaluations.
    #[serde(default)]
    budget: Option<u64>,
    /// `/api/optimize`: markers to add around the current ones, which then
    /// stay where they are (absent or 0: they move, a warm start).
    #[serde(default)]
    add: Option<usize>,
    /// `/api/save`: the markers' names (as many as landmarks).
    #[serde(default)]
    names: Option<Vec<String>>,
}

const EXPECTED: &str = "expected {\"landmarks\": [[x, y], ...]} (README, serve)";

/// A `POST` route, on a blocking thread.
pub fn post(app: &Arc<App>, path: &str, body: &[u8]) -> Reply {
    let p: Placement = match serde_json::from_slice(body) {
        Ok(p) => p,
        Err(e) => {
            return error(
                StatusCode::BAD_REQUEST,
                &format!("not a placement: {e}; {EXPECTED}"),
            );
        }
    };
    let pts: Vec<DVec2> = p.landmarks.iter().map(|q| DVec2::new(q[0], q[1])).collect();
    if pts.len() > MAX_MARKERS {
        return error(
            StatusCode::UNPROCESSABLE_ENTITY,
            &format!(
                "{} landmarks: the editor takes at most {MAX_MARKERS} (evaluate takes more)",
                pts.len()
            ),
        );
    }
    let pos = match locspace::live::placed(app.scene(), &pts) {
        Ok(pos) => pos,
        Err(e) => return refused(&e),
    };
    match path {
        "/api/evaluate" => evaluate(app, &pos, p.layer),
        "/api/cell" => cell(app, &pos, &p),
        "/api/optimize" if pos.len() + p.add.unwrap_or(0) > MAX_MARKERS => error(
            StatusCode::UNPROCESSABLE_ENTITY,
            &format!(
                "{} markers and {} to add: the editor takes at most {MAX_MARKERS}",
                pos.len(),
                p.add.unwrap_or(0)
            ),
        ),
        "/api/optimize" => {
            match app.start_search(pos, (p.budget.unwrap_or(app.budget()), p.add.unwrap_or(0))) {
                Ok(s) => json(StatusCode::ACCEPTED, &s),
                Err(s) => json(StatusCode::CONFLICT, &*s),
            }
        }
        _ => save(app, &pos, p.names),
    }
}

/// A placement refused: 422 naming the landmark.
fn refused(e: &locspace::Error) -> Reply {
    let index = match e {
        locspace::Error::Invalid { field, .. } => field
            .strip_prefix("landmarks[")
            .and_then(|f| f.strip_suffix(']'))
            .and_then(|i| i.parse::<usize>().ok()),
        _ => None,
    };
    let message = match (e, index) {
        (locspace::Error::Invalid { message, .. }, Some(i)) => format!("landmark {i}: {message}"),
        _ => e.to_string(),
    };
    json(
        StatusCode::UNPROCESSABLE_ENTITY,
        &serde_json::json!({ "error": message, "landmark": index }),
    )
}

fn evaluate(app: &App, pos: &[DVec2], layer: Option<LayerArg>) -> Reply {
    let t = Instant::now();
    let mut live = app.live();
    let g = *live.engine().grid();
    let layer = match layer {
        None => Some(0),
        Some(LayerArg::One(k)) if k < g.layers => Some(k),
        Some(LayerArg::Named(s)) if s == "all" => None,
        Some(LayerArg::One(k)) => {
            return error(
                StatusCode::BAD_REQUEST,
                &format!("layer {k}: give 0..{} or \"all\"", g.layers - 1),
            );
        }
        Some(LayerArg::Named(s)) => {
            return error(
                StatusCode::BAD_REQUEST,
                &format!("layer {s:?}: give 0..{} or \"all\"", g.layers - 1),
            );
        }
    };
    let edit = match live.set(pos) {
        Ok(e) => e,
        Err(e) => return error(StatusCode::INTERNAL_SERVER_ERROR, &e.to_string()),
    };
    let line = EvaluationLine::scored(None, None, live.positions(), live.measures());
    let mut v = serde_json::to_value(&line).expect("plain data serialises");
    let counts = match layer {
        Some(k) => Runs::of(live.layer(k).iter().map(|&c| c as u32)),
        None => Runs::of(live.counts().iter().map(|&c| c as u32)),
    };
    let view = serde_json::json!({
        "layer": layer.map_or(Value::from("all"), Value::from),
        "counts": counts,
        "any": Runs::of(live.any_layers().iter().map(|&n| n as u32)),
    });
    v["view"] = view;
    v["edit"] = serde_json::json!({
        "kept": edit.kept, "added": edit.added, "removed": edit.removed,
        "computed": edit.computed, "summed": edit.summed,
        "stages_ms": edit.seconds.map(|s| s * 1e3),
        "ms": t.elapsed().as_secs_f64() * 1e3,
    });
    json(StatusCode::OK, &v)
}

fn cell(app: &App, pos: &[DVec2], p: &Placement) -> Reply {
    let (Some(x), Some(y)) = (p.x, p.y) else {
        return error(
            StatusCode::BAD_REQUEST,
            "give the point probed: {\"landmarks\": [...], \"x\": X, \"y\": Y, \"layer\": K}",
        );
    };
    let mut live = app.live();
    let g = *live.engine().grid();
    let k = match p.layer {
        Some(LayerArg::One(k)) if k < g.layers => k,
        None => 0,
        _ => {
            return error(
                StatusCode::BAD_REQUEST,
                &format!("give a layer 0..{}", g.layers - 1),
            );
        }
    };
    if let Err(e) = live.set(pos) {
        return error(StatusCode::INTERNAL_SERVER_ERROR, &e.to_string());
    }
    let j = ((x - g.origin.x) / g.h).floor();
    let i = ((y - g.origin.y) / g.h).floor();
    if !(i >= 0.0 && j >= 0.0 && (i as usize) < g.ny && (j as usize) < g.nx) {
        return error(
            StatusCode::UNPROCESSABLE_ENTITY,
            &format!("({x}, {y}) lies outside the grid"),
        );
    }
    let (i, j) = (i as usize, j as usize);
    let markers = live.counted_at(k, i, j);
    json(
        StatusCode::OK,
        &serde_json::json!({
            "x": x, "y": y, "i": i, "j": j, "layer": k,
            "free": live.engine().free()[i * g.nx + j] == 1,
            "count": markers.len(), "markers": markers,
            "any_layers": live.any_layers()[i * g.nx + j],
        }),
    )
}

fn save(app: &App, pos: &[DVec2], names: Option<Vec<String>>) -> Reply {
    if let Some(n) = &names
        && n.len() != pos.len()
    {
        return error(
            StatusCode::BAD_REQUEST,
            &format!("{} names for {} landmarks", n.len(), pos.len()),
        );
    }
    match app.save(pos, names.as_deref()) {
        Ok(files) => json(
            StatusCode::OK,
            &serde_json::json!({
                "dir": app.out().display().to_string(),
                "files": files.iter().map(|f| f.display().to_string()).collect::<Vec<_>>(),
            }),
        ),
        Err(e) => {
            let status = match e.downcast_ref::<locspace::Error>() {
                Some(le) if le.is_bad_input() => StatusCode::CONFLICT,
                _ => StatusCode::INTERNAL_SERVER_ERROR,
            };
            error(status, &format!("not saved: {}", super::super::message(&e)))
        }
    }
}
