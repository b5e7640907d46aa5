//! Pictures of a plan: the path over the workspace with the robot and its
//! beam at every waypoint, and the path in an oblique 3D view of
//! (x, y, theta_sensor) over the voxels of L.

use super::{Plan, angdiff};
use crate::error::Result;
use crate::measures::{NO_COMPONENT, label};
use crate::output::draw::{BLACK, BLUE, Canvas, Color, DARK_GREY, GREY, RED, WHITE, palette};
use crate::robot::RobotSpace;
use crate::scene::Scene;
use glam::DVec2;
use std::f64::consts::TAU;
use std::path::Path;

const ORANGE: Color = [235, 140, 20];
const BEAM: Color = [250, 190, 90];
const FITS_NOT: Color = [215, 215, 215];
const LOC_TINT: Color = [226, 244, 226];

fn lighten(c: Color, f: f64) -> Color {
    [0, 1, 2].map(|d| (c[d] as f64 + (255.0 - c[d] as f64) * f) as u8)
}

fn legend(c: &mut Canvas, y: i64, items: &[(&str, Color)]) {
    let mut x = c.margin as i64;
    for (text, col) in items {
        for dy in 0..8 {
            for dx in 0..12 {
                c.put(x + dx, y + dy, *col);
            }
        }
        c.text_px(x + 15, y, text, 1, DARK_GREY);
        x += 15 + 8 * text.len() as i64 + 14;
    }
}

/// plan.png: the path over the workspace.
pub fn plan_picture(path: &Path, scene: &Scene, rs: &RobotSpace, plan: &Plan) -> Result<()> {
    let g = &rs.grid;
    let hi = g.to_scene(DVec2::new(g.nx as f64, g.ny as f64));
    let mut c = Canvas::new(g.origin, hi, 800, 44);
    let cells = g.cells();
    for i in 0..g.ny {
        for j in 0..g.nx {
            let x = i * g.nx + j;
            let col = if rs.allowed[x] == 0 {
                FITS_NOT
            } else if (0..g.layers).any(|k| rs.sensor_loc[k * cells + x] != 0) {
                LOC_TINT
            } else {
                WHITE
            };
            if col != WHITE {
                let lo = g.to_scene(DVec2::new(j as f64, i as f64));
                let hi = g.to_scene(DVec2::new(j as f64 + 1.0, i as f64 + 1.0));
                c.fill_rect(lo, hi, col);
            }
        }
    }
    c.workspace(&scene.workspace, 2.0);
    let ext = (hi - g.origin).max_element();
    // A narrow beam is drawn long enough to reach across the room.
    let share = if scene.sensor.fov < 20f64.to_radians() {
        0.45
    } else {
        0.12
    };
    let beam_len = scene.sensor.range.unwrap_or(f64::INFINITY).min(share * ext);
    let half = scene.sensor.fov / 2.0;
    let wp: Vec<(DVec2, f64, f64)> = plan
        .waypoints
        .iter()
        .map(|w| {
            (
                DVec2::new(w.x, w.y),
                w.theta_deg.to_radians(),
                w.beta_deg.to_radians(),
            )
        })
        .collect();
    // Beams first, under everything else.
    let beam = |c: &mut Canvas, p: DVec2, dir: f64, col: Color| {
        for s in [-half, half] {
            let q = p + DVec2::new((dir + s).cos(), (dir + s).sin()) * beam_len;
            c.line(p, q, 1.0, col);
        }
        let n = 24;
        for s in 0..n {
            let (a0, a1) = (
                dir - half + 2.0 * half * s as f64 / n as f64,
                dir - half + 2.0 * half * (s + 1) as f64 / n as f64,
            );
            c.line(
                p + DVec2::new(a0.cos(), a0.sin()) * beam_len,
                p + DVec2::new(a1.cos(), a1.sin()) * beam_len,
                1.0,
                col,
            );
        }
    };
    for (n, seg) in plan.segments.iter().enumerate() {
        if seg.intern_only {
            // The pan sweep: the sensor direction at several stages.
            let (p, th, b0) = wp[n];
            let b1 = wp[n + 1].2;
            for s in 0..=6 {
                let b = b0 + (b1 - b0) * s as f64 / 6.0;
                let d = th + b;
                let q = p + DVec2::new(d.cos(), d.sin()) * beam_len;
                c.line(p, q, 1.5, ORANGE);
            }
        }
    }
    for &(p, th, b) in &wp {
        beam(&mut c, p, th + b, BEAM);
    }
    // Path.
    for (n, seg) in plan.segments.iter().enumerate() {
        let col = if seg.blind { RED } else { BLUE };
        c.line(wp[n].0, wp[n + 1].0, 2.5, col);
    }
    // Robot at each waypoint: its disk (radius r, at least 3 px) and heading.
    let r_px = (rs.radius * c.scale).max(3.0);
    for &(p, th, _) in &wp {
        let (x, y) = c.px(p);
        let ri = r_px.ceil() as i64;
        for dy in -ri..=ri {
            for dx in -ri..=ri {
                let d = ((dx * dx + dy * dy) as f64).sqrt();
                if (d - r_px).abs() <= 0.7 {
                    c.put(x.round() as i64 + dx, y.round() as i64 + dy, BLACK);
                }
            }
        }
        let q = p + DVec2::new(th.cos(), th.sin()) * (r_px / c.scale);
        c.line(p, q, 1.5, BLACK);
    }
    let labels: Vec<String> = (0..scene.landmarks.len())
        .map(|b| scene.landmark_label(b))
        .collect();
    c.landmarks(&scene.landmark_positions(), &labels);
    if let (Some(s), Some(e)) = (wp.first(), wp.last()) {
        c.disk(s.0, 4.0, [20, 160, 40]);
        c.label(s.0, "start", [20, 120, 30]);
        c.disk(e.0, 4.0, [150, 20, 150]);
        c.label(e.0, "goal", [150, 20, 150]);
    }
    c.text_px(c.margin as i64, 6, &scene.name, 1, BLACK);
    c.title(&format!(
        "{} path: length {:.2}, rotation {:.0} deg, {} waypoints, {} pan-only segment(s){}",
        if plan.reliable { "reliable" } else { "BLIND" },
        plan.total_length,
        plan.total_rotation_deg,
        plan.waypoints.len(),
        plan.intern_only_segments,
        if plan.reliable {
            String::new()
        } else {
            format!(", {:.2} blind", plan.blind_length)
        }
    ));
    let y = c.img.height() as i64 - 16;
    legend(
        &mut c,
        y,
        &[
            ("path", BLUE),
            ("blind (leaves L)", RED),
            ("sensor beam", BEAM),
            ("pan sweep", ORANGE),
            ("localizable somewhere", LOC_TINT),
            ("robot does not fit", FITS_NOT),
        ],
    );
    c.save(path)
}

/// Oblique projection of (x, y, theta) to pixels.
struct Oblique {
    lo: DVec2,
    s: f64,
    depth: f64,
    height: f64,
    ox: f64,
    oy: f64,
}

impl Oblique {
    fn px(&self, p: DVec2, theta: f64) -> (f64, f64) {
        let u = p - self.lo;
        let z = theta.rem_euclid(TAU) / TAU * self.height;
        (
            self.ox + u.x * self.s + u.y * self.s * self.depth,
            self.oy - u.y * self.s * self.depth * 0.8 - z,
        )
    }
}

/// plan_3d.png: the path in (x, y, theta_sensor) over L, theta vertical.
pub fn plan_3d_picture(path: &Path, scene: &Scene, rs: &RobotSpace, plan: &Plan) -> Result<()> {
    let g = &rs.grid;
    let ext = g.to_scene(DVec2::new(g.nx as f64, g.ny as f64)) - g.origin;
    let s = 560.0 / ext.x.max(ext.y);
    let depth = 0.5;
    let height = 420.0;
    let w = (ext.x * s + ext.y * s * depth + 140.0) as u32;
    let h = (height + ext.y * s * depth * 0.8 + 110.0) as u32;
    let mut c = Canvas::new(DVec2::ZERO, DVec2::new(w as f64, h as f64), w, 0);
    let o = Oblique {
        lo: g.origin,
        s,
        depth,
        height,
        ox: 70.0,
        oy: h as f64 - 40.0,
    };
    // L voxels, far (large y) first, coloured by component, subsampled.
    let cells = g.cells();
    let comps = label(g, |x| rs.sensor_loc[x] != 0);
    let labels = comps.labels(g);
    let mut rank = vec![0usize; comps.count];
    for (r, id) in comps.by_size().into_iter().enumerate() {
        rank[id] = r;
    }
    let stride = ((g.voxels() as f64 / 400_000.0).cbrt().ceil() as usize).max(1);
    for i in (0..g.ny).rev().step_by(stride) {
        for k in (0..g.layers).step_by(stride.min(g.layers.max(1))) {
            for j in (0..g.nx).step_by(stride) {
                let l = labels[k * cells + i * g.nx + j];
                if l == NO_COMPONENT {
                    continue;
                }
                let (x, y) = o.px(g.cell_center(i, j), g.theta(k));
                c.put(
                    x.round() as i64,
                    y.round() as i64,
                    lighten(palette(rank[l as usize]), 0.35),
                );
            }
        }
    }
    // Frame: the workspace at theta = 0 and at 360, and the theta axis.
    for ring in scene.workspace.rings() {
        for n in 0..ring.len() {
            let (a, b) = (ring[n], ring[(n + 1) % ring.len()]);
            c.line_px(o.px(a, 0.0), o.px(b, 0.0), 1.5, DARK_GREY);
            let top = TAU - 1e-9;
            c.line_px(o.px(a, top), o.px(b, top), 1.0, GREY);
        }
    }
    let corner = g.origin;
    c.line_px(o.px(corner, 0.0), o.px(corner, TAU - 1e-9), 1.0, BLACK);
    for deg in [0.0f64, 90.0, 180.0, 270.0, 360.0] {
        let (x, y) = o.px(corner, (deg.to_radians()).min(TAU - 1e-9));
        c.line_px((x - 4.0, y), (x, y), 1.0, BLACK);
        c.text_px(x as i64 - 36, y as i64 - 4, &format!("{deg:.0}"), 1, BLACK);
    }
    c.text_px(
        4,
        4,
        "theta_sensor (deg) up; x right, y into the page",
        1,
        BLACK,
    );
    // Path: sampled, broken where theta wraps; shadow on the floor.
    let wp = &plan.waypoints;
    for (n, seg) in plan.segments.iter().enumerate() {
        let (a, b) = (&wp[n], &wp[n + 1]);
        let pa = DVec2::new(a.x, a.y);
        let pb = DVec2::new(b.x, b.y);
        let (sa, sb) = (
            (a.theta_deg + a.beta_deg).to_radians(),
            (b.theta_deg + b.beta_deg).to_radians(),
        );
        let d = if seg.intern_only {
            sb - sa
        } else {
            angdiff(sb, sa)
        };
        let col = if seg.blind {
            RED
        } else if seg.intern_only {
            ORANGE
        } else {
            BLUE
        };
        let steps = 64;
        let mut prev: Option<(f64, f64, f64)> = None;
        for st in 0..=steps {
            let t = st as f64 / steps as f64;
            let p = pa + (pb - pa) * t;
            let th = (sa + d * t).rem_euclid(TAU);
            let q = o.px(p, th);
            c.line_px(o.px(p, 0.0), o.px(p, 0.0), 1.0, GREY);
            if let Some((px, py, pth)) = prev
                && (th - pth).abs() < std::f64::consts::PI
            {
                c.line_px((px, py), q, 3.0, col);
            }
            prev = Some((q.0, q.1, th));
        }
    }
    if let (Some(a), Some(b)) = (wp.first(), wp.last()) {
        let s0 = o.px(
            DVec2::new(a.x, a.y),
            (a.theta_deg + a.beta_deg).to_radians(),
        );
        let s1 = o.px(
            DVec2::new(b.x, b.y),
            (b.theta_deg + b.beta_deg).to_radians(),
        );
        c.disk_px(s0.0, s0.1, 5.0, [20, 160, 40]);
        c.text_px(s0.0 as i64 + 8, s0.1 as i64 - 4, "start", 1, [20, 120, 30]);
        c.disk_px(s1.0, s1.1, 5.0, [150, 20, 150]);
        c.text_px(s1.0 as i64 + 8, s1.1 as i64 - 4, "goal", 1, [150, 20, 150]);
    }
    c.text_px(
        4,
        h as i64 - 16,
        &format!(
            "dots: voxels of L (sensor space, robot fits), coloured by component ({}); blue: path; orange: pan only; red: blind",
            comps.count
        ),
        1,
        DARK_GREY,
    );
    c.save(path)
}
