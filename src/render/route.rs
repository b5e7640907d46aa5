//! route.png: a checked route over the workspace, its localized stretches
//! in blue and its lost ones in red, the heading at every pose of the route
//! file, the landmarks labelled, start and goal marked. Returns a canvas;
//! never writes files and never judges a pose (the check did).

use super::backdrop;
use super::canvas::Canvas;
use super::colour::{BLACK, BLUE, Color, GOAL, RED, START};
use super::layout::{Legend, figure, plural, scale_legend};
use crate::fmt::percent;
use crate::grid::Grid;
use crate::map::backdrop::Backdrop;
use crate::route::{Route, RouteCheck};
use crate::scene::Scene;
use glam::DVec2;

const LOC_TINT: Color = [226, 244, 226];
/// Pixels along the longer side of the map, and its margin.
const MAP_PIXELS: u32 = 800;
const MAP_MARGIN: u32 = 30;
/// Widths of the localized and the lost parts of the route, pixels.
const ROUTE_W: f64 = 2.5;
const LOST_W: f64 = 4.0;
/// Heading arrows at the route's poses, pixels.
const ARROW: f64 = 16.0;

/// The route as polylines, the localized ones first and the lost ones over
/// them (a route that retraces itself shows where it is lost): an interval
/// is lost when either of its samples is.
fn draw_route(c: &mut Canvas, check: &RouteCheck) {
    let s = &check.samples;
    for (want_lost, width, col) in [(false, ROUTE_W, BLUE), (true, LOST_W, RED)] {
        let mut run: Vec<(f64, f64)> = Vec::new();
        for w in s.windows(2) {
            let lost = !(w[0].localized && w[1].localized);
            if lost != want_lost {
                flush(c, &mut run, width, col);
                continue;
            }
            if run.is_empty() {
                run.push(c.px(DVec2::new(w[0].x, w[0].y)));
            }
            run.push(c.px(DVec2::new(w[1].x, w[1].y)));
        }
        flush(c, &mut run, width, col);
    }
    // A stretch lost while turning on the spot has no length to draw.
    for l in &check.lost {
        let a = c.px(DVec2::new(l.from[0], l.from[1]));
        let b = c.px(DVec2::new(l.to[0], l.to[1]));
        if (a.0 - b.0).hypot(a.1 - b.1) < LOST_W {
            c.circle_px(a.0, a.1, 7.0, 2.5, RED);
        }
    }
}

fn flush(c: &mut Canvas, run: &mut Vec<(f64, f64)>, width: f64, col: Color) {
    if run.len() >= 2 {
        c.polyline_px(run, width, col);
    }
    run.clear();
}

fn title(check: &RouteCheck) -> String {
    if check.fully_localized {
        format!(
            "Route localized all along: {} (by length)",
            percent(Some(1.0), 1) + "%"
        )
    } else {
        format!(
            "Route {} localized (by length); {} lost stretch{}",
            percent(Some(check.localized_fraction), 1) + "%",
            check.lost.len(),
            if check.lost.len() == 1 { "" } else { "es" }
        )
    }
}

/// route.png. `somewhere`: per grid cell (i * nx + j), whether it is
/// localizable in some orientation (a light tint under the route), if known;
/// `map`: the map of a map-based scene, drawn underneath.
pub fn route(
    scene: &Scene,
    grid: &Grid,
    somewhere: Option<&[bool]>,
    route: &Route,
    check: &RouteCheck,
    map: Option<&Backdrop>,
) -> Canvas {
    let pixels = backdrop::picture_pixels(MAP_PIXELS, grid, map.is_some());
    let mut c = Canvas::over_grid(grid, pixels, MAP_MARGIN);
    if let Some(b) = map {
        backdrop::draw(&mut c, b);
    }
    if let Some(m) = somewhere {
        c.raster_cells(grid, |x| m.get(x).is_some_and(|&b| b).then_some(LOC_TINT));
    }
    c.workspace(&scene.workspace, if map.is_some() { 1.0 } else { 2.0 });
    draw_route(&mut c, check);
    for p in &route.poses {
        let at = c.px(p.pos);
        c.disk_px(at.0, at.1, 2.5, BLACK);
        c.arrow_px(at, p.theta_deg.to_radians(), ARROW, 1.5, BLACK);
    }
    let labels: Vec<String> = (0..scene.landmarks.len())
        .map(|b| scene.landmark_label(b))
        .collect();
    c.landmarks(&scene.landmark_positions(), &labels);
    if let (Some(s), Some(e)) = (route.poses.first(), route.poses.last()) {
        c.disk(s.pos, 5.0, START);
        c.disk(e.pos, 5.0, GOAL);
        c.label(s.pos, "start", START);
        c.label(e.pos, "goal", GOAL);
    }
    let n = route.poses.len();
    let subtitle = vec![
        format!(
            "{}: {n} pose{}, length {:.2}, rotation {:.0} deg; lost {:.2} of the length",
            scene.name,
            plural(n),
            check.length,
            check.rotation_deg,
            check.lost_length
        ),
        format!(
            "{} samples judged by the pose test (l = {}, sensor along the heading, pan 0); north up",
            check.samples.len(),
            check.min_landmarks
        ),
    ];
    let mut legend = vec![
        Legend::Swatch(BLUE, "localized".into()),
        Legend::Swatch(
            RED,
            format!("lost (fewer than {} seen)", check.min_landmarks),
        ),
        Legend::Text("red ring: lost turning".into()),
        Legend::Text("on the spot".into()),
    ];
    if somewhere.is_some() {
        legend.push(Legend::Swatch(LOC_TINT, "localizable in some".into()));
        legend.push(Legend::Text("    orientation (L)".into()));
    }
    legend.extend([
        Legend::Gap,
        Legend::Text("arrows: heading at each".into()),
        Legend::Text("pose of the route file".into()),
        Legend::Text("red dots: the landmarks".into()),
    ]);
    if map.is_some() {
        legend.extend(backdrop::legend());
    }
    legend.extend(scale_legend(&c));
    figure(&title(check), &subtitle, &c, &legend)
}
