//! Pictures of a plan: the path over the workspace with the robot and its
//! beam at every waypoint (plan.png), and the path in the one oblique 3D
//! projection of (x, y, theta_sensor) over the voxels of L (plan_3d.png).
//! Returns canvases; never writes files.

use super::backdrop::{self, NO_FIT_ON_MAP};
use super::canvas::Canvas;
use super::colour::{
    BLACK, BLUE, Color, DARK_GREY, GOAL, GREY, ORANGE, RED, START, component, lighten,
};
use super::layout::{Legend, figure, plural, scale_legend};
use super::oblique::{Margins, Oblique, VERTICAL_SHARE};
use super::text::Style;
use crate::map::backdrop::Backdrop;
use crate::measures::{NO_COMPONENT, label};
use crate::planner::{Plan, angdiff};
use crate::robot::RobotSpace;
use crate::scene::Scene;
use glam::DVec2;
use std::f64::consts::{PI, TAU};

const BEAM: Color = [250, 190, 90];
/// Opacity of a beam's fill (0-255): overlapping beams stay readable.
const BEAM_FILL: u8 = 60;
const FITS_NOT: Color = [215, 215, 215];
const LOC_TINT: Color = [226, 244, 226];
/// Pixels along the longer side of the 2D map, and its margin.
const MAP_PIXELS: u32 = 800;
const MAP_MARGIN: u32 = 30;
/// Share of the map's longer side a beam reaches: a narrow beam longer, so
/// that it reaches across the room.
const BEAM_SHARE: f64 = 0.12;
const NARROW_BEAM_SHARE: f64 = 0.45;
const NARROW_FOV_DEG: f64 = 20.0;
/// Arc steps of a beam, stages of a pan sweep, samples of a 3D segment.
const BEAM_STEPS: usize = 24;
const PAN_STAGES: usize = 6;
const SEGMENT_SAMPLES: usize = 64;
/// The 3D picture: pixels along the longer projected side, margins.
const VIEW_PIXELS: f64 = 640.0;
const MARGINS: Margins = Margins {
    left: 70.0,
    right: 30.0,
    top: 30.0,
    bottom: 30.0,
};
/// Most L voxels drawn as dots in 3D (subsampled beyond).
const MAX_DOTS: f64 = 400_000.0;

/// (position, robot theta, pan beta) of every waypoint, radians.
fn waypoints(plan: &Plan) -> Vec<(DVec2, f64, f64)> {
    plan.waypoints
        .iter()
        .map(|w| {
            (
                DVec2::new(w.x, w.y),
                w.theta_deg.to_radians(),
                w.beta_deg.to_radians(),
            )
        })
        .collect()
}

fn segment_colour(seg: &crate::planner::Segment) -> Color {
    if seg.blind {
        RED
    } else if seg.intern_only {
        ORANGE
    } else {
        BLUE
    }
}

/// The plan's title line.
fn title(plan: &Plan) -> String {
    format!(
        "{} path: length {:.2}, rotation {:.0} deg{}",
        if plan.reliable { "Reliable" } else { "BLIND" },
        plan.total_length,
        plan.total_rotation_deg,
        if plan.reliable {
            String::new()
        } else {
            format!(", {:.2} blind", plan.blind_length)
        }
    )
}

fn subtitle(scene: &Scene, plan: &Plan) -> Vec<String> {
    vec![format!(
        "{}: {} waypoints, {} pan-only segment{}; north up",
        scene.name,
        plan.waypoints.len(),
        plan.intern_only_segments,
        plural(plan.intern_only_segments)
    )]
}

/// Sensor beams (under everything else) and the pan sweeps.
fn draw_beams(c: &mut Canvas, scene: &Scene, plan: &Plan, wp: &[(DVec2, f64, f64)], len: f64) {
    // Every sensor's beam, turned with the pan; each as long as its range
    // allows within `len`.
    for &(p, th, b) in wp {
        for h in &scene.sensors.list {
            let half = h.fov / 2.0;
            let dir = th + b + h.yaw;
            let len = h.range.map_or(len, |r| r.min(len));
            let mut pts = vec![c.px(p)];
            for s in 0..=BEAM_STEPS {
                let a = dir - half + 2.0 * half * s as f64 / BEAM_STEPS as f64;
                pts.push(c.px(p + DVec2::new(a.cos(), a.sin()) * len));
            }
            c.fill_polygon_px(&pts, BEAM, BEAM_FILL);
            pts.push(pts[0]);
            c.polyline_px(&pts, 1.0, BEAM);
        }
    }
    for (n, seg) in plan.segments.iter().enumerate() {
        if seg.intern_only {
            let (p, th, b0) = wp[n];
            let b1 = wp[n + 1].2;
            for s in 0..=PAN_STAGES {
                let d = th + b0 + (b1 - b0) * s as f64 / PAN_STAGES as f64;
                c.line(p, p + DVec2::new(d.cos(), d.sin()) * len, 1.5, ORANGE);
            }
        }
    }
}

/// The path, the robot (its disk of radius r, at least 3 px, and heading)
/// at every waypoint, the landmarks, start and goal.
fn draw_path(
    c: &mut Canvas,
    scene: &Scene,
    rs: &RobotSpace,
    plan: &Plan,
    wp: &[(DVec2, f64, f64)],
) {
    for (n, seg) in plan.segments.iter().enumerate() {
        let col = if seg.blind { RED } else { BLUE };
        c.line(wp[n].0, wp[n + 1].0, 2.5, col);
    }
    let r_px = (rs.radius * c.scale).max(3.0);
    for &(p, th, _) in wp {
        let (x, y) = c.px(p);
        c.circle_px(x, y, r_px, 1.3, BLACK);
        c.line(
            p,
            p + DVec2::new(th.cos(), th.sin()) * (r_px / c.scale),
            1.5,
            BLACK,
        );
    }
    let labels: Vec<String> = (0..scene.landmarks.len())
        .map(|b| scene.landmark_label(b))
        .collect();
    c.landmarks(&scene.landmark_positions(), &labels);
    if let (Some(s), Some(e)) = (wp.first(), wp.last()) {
        c.disk(s.0, 4.0, START);
        c.disk(e.0, 4.0, GOAL);
        c.label(s.0, "start", START);
        c.label(e.0, "goal", GOAL);
    }
}

/// plan.png: the path over the workspace, over the map of a map-based
/// scene (where the robot does not fit is tinted only where the map is
/// free).
pub fn plan_2d(scene: &Scene, rs: &RobotSpace, plan: &Plan, map: Option<&Backdrop>) -> Canvas {
    let g = &rs.grid;
    let pixels = backdrop::picture_pixels(MAP_PIXELS, g, map.is_some());
    let mut c = Canvas::over_grid(g, pixels, MAP_MARGIN);
    if let Some(b) = map {
        backdrop::draw(&mut c, b);
    }
    let cells = g.cells();
    let no_fit = |x: usize| match map {
        None => Some(FITS_NOT),
        Some(b) => {
            let centre = g.cell_center(x / g.nx, x % g.nx);
            (b.class_at(centre) == Some(crate::map::Pixel::Free)).then_some(NO_FIT_ON_MAP)
        }
    };
    c.raster_cells(g, |x| {
        if rs.allowed[x] == 0 {
            no_fit(x)
        } else if (0..g.layers).any(|k| rs.sensor_loc[k * cells + x] != 0) {
            Some(LOC_TINT)
        } else {
            None
        }
    });
    c.workspace(&scene.workspace, if map.is_some() { 1.0 } else { 2.0 });
    let ext = (g.to_scene(DVec2::new(g.nx as f64, g.ny as f64)) - g.origin).max_element();
    let widest = (scene.sensors.list.iter()).fold(0.0f64, |w, h| w.max(h.fov));
    let share = if widest < NARROW_FOV_DEG.to_radians() {
        NARROW_BEAM_SHARE
    } else {
        BEAM_SHARE
    };
    let beam_len = scene
        .sensors
        .range()
        .unwrap_or(f64::INFINITY)
        .min(share * ext);
    let wp = waypoints(plan);
    draw_beams(&mut c, scene, plan, &wp, beam_len);
    draw_path(&mut c, scene, rs, plan, &wp);
    let mut legend = vec![
        Legend::Swatch(BLUE, "path".into()),
        Legend::Swatch(RED, "blind (leaves L)".into()),
        Legend::Swatch(BEAM, "sensor beam".into()),
        Legend::Swatch(ORANGE, "pan sweep".into()),
        Legend::Swatch(LOC_TINT, "localizable somewhere".into()),
        Legend::Swatch(
            if map.is_some() {
                NO_FIT_ON_MAP
            } else {
                FITS_NOT
            },
            "robot does not fit".into(),
        ),
        Legend::Gap,
        Legend::Text("circles: the robot at each".into()),
        Legend::Text("waypoint, with its heading".into()),
    ];
    if map.is_some() {
        legend.extend(backdrop::legend());
    }
    legend.extend(scale_legend(&c));
    figure(&title(plan), &subtitle(scene, plan), &c, &legend)
}

/// (x, y, theta) -> world point of the 3D picture.
struct World {
    lo: DVec2,
    height: f64,
}

impl World {
    fn at(&self, p: DVec2, theta: f64) -> [f64; 3] {
        let u = p - self.lo;
        [u.x, u.y, theta.rem_euclid(TAU) / TAU * self.height]
    }
}

/// The voxels of L as dots, coloured by component; returns the count of
/// components.
fn draw_voxels(c: &mut Canvas, o: &Oblique, w: &World, rs: &RobotSpace) -> usize {
    let g = &rs.grid;
    let cells = g.cells();
    let comps = label(g, |x| rs.sensor_loc[x] != 0);
    let labels = comps.labels(g);
    let mut rank = vec![0usize; comps.count];
    for (r, id) in comps.by_size().into_iter().enumerate() {
        rank[id] = r;
    }
    let stride = ((g.voxels() as f64 / MAX_DOTS).cbrt().ceil() as usize).max(1);
    for i in (0..g.ny).rev().step_by(stride) {
        for k in (0..g.layers).step_by(stride.min(g.layers.max(1))) {
            for j in (0..g.nx).step_by(stride) {
                let l = labels[k * cells + i * g.nx + j];
                if l == NO_COMPONENT {
                    continue;
                }
                let (x, y) = o.px(w.at(g.cell_center(i, j), g.theta(k)));
                let col = lighten(component(rank[l as usize]), 0.35);
                c.put(x.round() as i64, y.round() as i64, col);
            }
        }
    }
    comps.count
}

/// The workspace at theta = 0 and 360, and the theta axis.
fn draw_frame(c: &mut Canvas, o: &Oblique, w: &World, scene: &Scene) {
    let top = TAU - 1e-9;
    for ring in scene.workspace.rings() {
        for n in 0..ring.len() {
            let (a, b) = (ring[n], ring[(n + 1) % ring.len()]);
            c.line_px(o.px(w.at(a, 0.0)), o.px(w.at(b, 0.0)), 1.5, DARK_GREY);
            c.line_px(o.px(w.at(a, top)), o.px(w.at(b, top)), 1.0, GREY);
        }
    }
    let corner = w.lo;
    c.line_px(o.px(w.at(corner, 0.0)), o.px(w.at(corner, top)), 1.0, BLACK);
    for deg in [0.0f64, 90.0, 180.0, 270.0, 360.0] {
        let (x, y) = o.px(w.at(corner, deg.to_radians().min(top)));
        c.line_px((x - 5.0, y), (x, y), 1.0, BLACK);
        let t = format!("{deg:.0}");
        let body = Style::BODY;
        c.text_px(
            x as i64 - 9 - body.width(&t),
            y as i64 - body.height() / 2,
            &t,
            body,
            BLACK,
        );
    }
}

/// The path, sampled and broken where theta wraps, with its floor shadow.
fn draw_path_3d(c: &mut Canvas, o: &Oblique, w: &World, plan: &Plan) {
    let wp = &plan.waypoints;
    let sensor = |i: usize| {
        let a = &wp[i];
        (
            DVec2::new(a.x, a.y),
            (a.theta_deg + a.beta_deg).to_radians(),
        )
    };
    for (n, seg) in plan.segments.iter().enumerate() {
        let ((pa, sa), (pb, sb)) = (sensor(n), sensor(n + 1));
        let d = if seg.intern_only {
            sb - sa
        } else {
            angdiff(sb, sa)
        };
        let mut prev: Option<((f64, f64), f64)> = None;
        for st in 0..=SEGMENT_SAMPLES {
            let t = st as f64 / SEGMENT_SAMPLES as f64;
            let p = pa + (pb - pa) * t;
            let th = (sa + d * t).rem_euclid(TAU);
            let q = o.px(w.at(p, th));
            let f = o.px(w.at(p, 0.0));
            c.disk_px(f.0, f.1, 0.7, GREY);
            if let Some((pq, pth)) = prev
                && (th - pth).abs() < PI
            {
                c.line_px(pq, q, 3.0, segment_colour(seg));
            }
            prev = Some((q, th));
        }
    }
    if !wp.is_empty() {
        for (i, text, col) in [(0, "start", START), (wp.len() - 1, "goal", GOAL)] {
            let (p, s) = sensor(i);
            let q = o.px(w.at(p, s));
            c.disk_px(q.0, q.1, 5.0, col);
            c.label_px(q, text, Style::BODY, col);
        }
    }
}

/// plan_3d.png: the path in (x, y, theta_sensor) over L, theta vertical.
pub fn plan_3d(scene: &Scene, rs: &RobotSpace, plan: &Plan) -> Canvas {
    let g = &rs.grid;
    let ext = g.to_scene(DVec2::new(g.nx as f64, g.ny as f64)) - g.origin;
    let height = VERTICAL_SHARE * ext.max_element();
    let (o, w, h) = Oblique::fit([ext.x, ext.y, height], VIEW_PIXELS, MARGINS);
    let world = World {
        lo: g.origin,
        height,
    };
    let mut c = Canvas::blank(w as u32, h as u32);
    let count = draw_voxels(&mut c, &o, &world, rs);
    draw_frame(&mut c, &o, &world, scene);
    draw_path_3d(&mut c, &o, &world, plan);
    let legend = [
        Legend::Heading("Axes".into()),
        Legend::Text("theta_sensor (deg) up,".into()),
        Legend::Text("x right, y into the page".into()),
        Legend::Gap,
        Legend::Heading("Dots: voxels of L".into()),
        Legend::Text("(sensor space, robot fits),".into()),
        Legend::Text(format!("by component ({count})")),
        Legend::Gap,
        Legend::Swatch(BLUE, "path".into()),
        Legend::Swatch(ORANGE, "pan only".into()),
        Legend::Swatch(RED, "blind (leaves L)".into()),
        Legend::Swatch(GREY, "path's floor shadow".into()),
    ];
    figure(&title(plan), &subtitle(scene, plan), &c, &legend)
}
