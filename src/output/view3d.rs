//! The 3D view of the voxel space (like the paper's Fig. 4, right): an
//! oblique parallel projection with theta vertical, x to the right and y
//! receding up and to the right, voxels coloured by component and shaded by
//! face (top, front, right). Hidden surfaces by a z-buffer over the visible
//! faces of the surface voxels.
//!
//! Big grids are subsampled to at most [`MAX_CELLS`] blocks per side and
//! [`MAX_LAYERS`] layers: a block is drawn when at least half of its free
//! voxels are localizable, in the colour of the largest component among them.

use super::draw::{BLACK, Canvas, Color, DARK_GREY, RED, shade, text_width};
use super::pictures::{Ctx, Legend, component_colour, component_legend, figure, fmt_deg};
use crate::measures::NO_COMPONENT;
use glam::DVec2;
use rayon::prelude::*;

/// Most blocks along x or y.
pub const MAX_CELLS: usize = 96;
/// Most blocks along theta.
pub const MAX_LAYERS: usize = 72;

/// The subsampled voxel space.
struct Blocks {
    nx: usize,
    ny: usize,
    nt: usize,
    /// Cells per block side, layers per block.
    b: usize,
    bt: usize,
    /// Rank of the drawn component, or NO_COMPONENT (layout (nt, ny, nx)).
    rank: Vec<u32>,
}

impl Blocks {
    fn new(ctx: &Ctx) -> Blocks {
        let g = &ctx.grid;
        let b = g.nx.max(g.ny).div_ceil(MAX_CELLS).max(1);
        let bt = g.layers.div_ceil(MAX_LAYERS).max(1);
        let (nx, ny, nt) = (g.nx.div_ceil(b), g.ny.div_ceil(b), g.layers.div_ceil(bt));
        let cells = g.cells();
        let rank: Vec<u32> = (0..nt)
            .into_par_iter()
            .flat_map_iter(|kc| {
                let mut loc = vec![0u32; nx * ny];
                let mut free = vec![0u32; nx * ny];
                let mut best = vec![NO_COMPONENT; nx * ny];
                for k in kc * bt..((kc + 1) * bt).min(g.layers) {
                    for i in 0..g.ny {
                        for j in 0..g.nx {
                            let c = i * g.nx + j;
                            let x = (i / b) * nx + j / b;
                            free[x] += ctx.free[c] as u32;
                            let r = ctx.ranks[k * cells + c];
                            if r != NO_COMPONENT {
                                loc[x] += 1;
                                best[x] = best[x].min(r);
                            }
                        }
                    }
                }
                (0..nx * ny).map(move |x| {
                    if loc[x] > 0 && 2 * loc[x] >= free[x] {
                        best[x]
                    } else {
                        NO_COMPONENT
                    }
                })
            })
            .collect();
        Blocks {
            nx,
            ny,
            nt,
            b,
            bt,
            rank,
        }
    }

    fn on(&self, k: usize, i: usize, j: usize) -> bool {
        self.rank[(k * self.ny + i) * self.nx + j] != NO_COMPONENT
    }
}

/// The oblique projection: world (X, Y, Z) in block units (Z already
/// scaled) -> pixel, and depth along the viewing direction.
#[derive(Clone, Copy)]
struct Proj {
    c: f64,
    s: f64,
    scale: f64,
    ox: f64,
    oy: f64,
}

impl Proj {
    fn px(&self, p: [f64; 3]) -> (f64, f64) {
        (
            self.ox + self.scale * (p[0] + self.c * p[1]),
            self.oy - self.scale * (p[2] + self.s * p[1]),
        )
    }
    fn vec(&self, e: [f64; 3]) -> (f64, f64) {
        (
            self.scale * (e[0] + self.c * e[1]),
            -self.scale * (e[2] + self.s * e[1]),
        )
    }
    /// Larger is farther: (-c, 1, -s) projects to a single pixel.
    fn depth(&self, p: [f64; 3]) -> f64 {
        -self.c * p[0] + p[1] - self.s * p[2]
    }
}

/// A visible voxel face: corner, two edge vectors, colour.
struct Face {
    p0: [f64; 3],
    e1: [f64; 3],
    e2: [f64; 3],
    colour: Color,
}

/// Colour and depth buffers of one band of pixel rows.
struct Band {
    y0: usize,
    rows: usize,
    w: usize,
    rgb: Vec<Color>,
    depth: Vec<f64>,
}

impl Band {
    fn raster(&mut self, f: &Face, pr: &Proj) {
        let q0 = pr.px(f.p0);
        let a = pr.vec(f.e1);
        let b = pr.vec(f.e2);
        let det = a.0 * b.1 - a.1 * b.0;
        if det.abs() < 1e-12 {
            return;
        }
        let xs = [q0.0, q0.0 + a.0, q0.0 + b.0, q0.0 + a.0 + b.0];
        let ys = [q0.1, q0.1 + a.1, q0.1 + b.1, q0.1 + a.1 + b.1];
        let fmin = |v: &[f64; 4]| v.iter().copied().fold(f64::INFINITY, f64::min);
        let fmax = |v: &[f64; 4]| v.iter().copied().fold(f64::NEG_INFINITY, f64::max);
        let x0 = (fmin(&xs).floor() as i64).max(0);
        let x1 = (fmax(&xs).ceil() as i64).min(self.w as i64 - 1);
        let y0 = (fmin(&ys).floor() as i64).max(self.y0 as i64);
        let y1 = (fmax(&ys).ceil() as i64).min((self.y0 + self.rows) as i64 - 1);
        let d0 = pr.depth(f.p0);
        let (d1, d2) = (pr.depth(f.e1), pr.depth(f.e2));
        // Edge darkening where a face is big enough to show its outline.
        let (la, lb) = (a.0.hypot(a.1), b.0.hypot(b.1));
        let edge = la.min(lb) >= 5.0;
        let eps = 0.02;
        for py in y0..=y1 {
            for px in x0..=x1 {
                let (dx, dy) = (px as f64 + 0.5 - q0.0, py as f64 + 0.5 - q0.1);
                let u = (dx * b.1 - dy * b.0) / det;
                let v = (a.0 * dy - a.1 * dx) / det;
                if u < -eps || u > 1.0 + eps || v < -eps || v > 1.0 + eps {
                    continue;
                }
                let d = d0 + u * d1 + v * d2;
                let idx = (py as usize - self.y0) * self.w + px as usize;
                if d < self.depth[idx] {
                    self.depth[idx] = d;
                    let on_edge = edge
                        && (u * la < 0.8
                            || (1.0 - u) * la < 0.8
                            || v * lb < 0.8
                            || (1.0 - v) * lb < 0.8);
                    self.rgb[idx] = if on_edge {
                        shade(f.colour, 0.82)
                    } else {
                        f.colour
                    };
                }
            }
        }
    }
}

/// The 3D view as a figure with its colour key.
pub fn view3d(ctx: &Ctx) -> Canvas {
    let blocks = Blocks::new(ctx);
    let (nx, ny, nt) = (blocks.nx, blocks.ny, blocks.nt);
    let longer = nx.max(ny) as f64;
    let zs = 0.8 * longer / nt as f64;
    let ang = 35f64.to_radians();
    let depth_k = 0.75;
    let (c, s) = (depth_k * ang.cos(), depth_k * ang.sin());
    let (ew, eh) = (nx as f64 + c * ny as f64, nt as f64 * zs + s * ny as f64);
    let target = 860.0;
    let scale = target / ew.max(eh);
    let (ml, mr, mt, mb) = (70.0, 80.0, 50.0, 60.0);
    let w = (ew * scale + ml + mr).ceil() as usize;
    let h = (eh * scale + mt + mb).ceil() as usize;
    let pr = Proj {
        c,
        s,
        scale,
        ox: ml,
        oy: mt + eh * scale,
    };

    // Visible faces of the surface voxels.
    let faces: Vec<Face> = (0..nt)
        .into_par_iter()
        .flat_map_iter(|k| {
            let mut out = Vec::new();
            for i in 0..ny {
                for j in 0..nx {
                    let r = blocks.rank[(k * ny + i) * nx + j];
                    if r == NO_COMPONENT {
                        continue;
                    }
                    // Lighter with theta, so that layers read apart.
                    let col = shade(
                        component_colour(r as usize),
                        0.7 + 0.3 * (k as f64 + 0.5) / nt as f64,
                    );
                    let (x, y, z) = (j as f64, i as f64, k as f64 * zs);
                    if k + 1 == nt || !blocks.on(k + 1, i, j) {
                        out.push(Face {
                            p0: [x, y, z + zs],
                            e1: [1.0, 0.0, 0.0],
                            e2: [0.0, 1.0, 0.0],
                            colour: col,
                        });
                    }
                    if i == 0 || !blocks.on(k, i - 1, j) {
                        out.push(Face {
                            p0: [x, y, z],
                            e1: [1.0, 0.0, 0.0],
                            e2: [0.0, 0.0, zs],
                            colour: shade(col, 0.84),
                        });
                    }
                    if j + 1 == nx || !blocks.on(k, i, j + 1) {
                        out.push(Face {
                            p0: [x + 1.0, y, z],
                            e1: [0.0, 1.0, 0.0],
                            e2: [0.0, 0.0, zs],
                            colour: shade(col, 0.66),
                        });
                    }
                }
            }
            out
        })
        .collect();

    // Face bounding boxes in pixel rows, for the bands.
    let spans: Vec<(f64, f64)> = faces
        .iter()
        .map(|f| {
            let q0 = pr.px(f.p0);
            let (a, b) = (pr.vec(f.e1), pr.vec(f.e2));
            let ys = [q0.1, q0.1 + a.1, q0.1 + b.1, q0.1 + a.1 + b.1];
            (
                ys.iter().copied().fold(f64::INFINITY, f64::min),
                ys.iter().copied().fold(f64::NEG_INFINITY, f64::max),
            )
        })
        .collect();
    let band_rows = 32;
    let bands: Vec<Band> = (0..h.div_ceil(band_rows))
        .into_par_iter()
        .map(|bi| {
            let y0 = bi * band_rows;
            let rows = band_rows.min(h - y0);
            let mut band = Band {
                y0,
                rows,
                w,
                rgb: vec![[255, 255, 255]; rows * w],
                depth: vec![f64::INFINITY; rows * w],
            };
            for (f, &(lo, hi)) in faces.iter().zip(&spans) {
                if hi >= y0 as f64 && lo <= (y0 + rows) as f64 {
                    band.raster(f, &pr);
                }
            }
            band
        })
        .collect();

    let mut cv = Canvas::blank(w as u32, h as u32);
    let mut depth = vec![f64::INFINITY; w * h];
    for band in &bands {
        for r in 0..band.rows {
            for x in 0..w {
                let idx = r * w + x;
                if band.depth[idx].is_finite() {
                    cv.put(x as i64, (band.y0 + r) as i64, band.rgb[idx]);
                    depth[(band.y0 + r) * w + x] = band.depth[idx];
                }
            }
        }
    }

    // Depth-tested 3D lines: box, floor outline, landmark poles.
    let g = &ctx.grid;
    let block = g.h * blocks.b as f64;
    let to_world = |p: DVec2, z: f64| {
        let u = (p - g.origin) / block;
        [u.x, u.y, z]
    };
    let top = nt as f64 * zs;
    let line3 = |cv: &mut Canvas, a: [f64; 3], b: [f64; 3], col: Color, width: i64| {
        let (pa, pb) = (pr.px(a), pr.px(b));
        let len = (pb.0 - pa.0).hypot(pb.1 - pa.1);
        let steps = (len * 2.0).ceil().max(1.0) as usize;
        for st in 0..=steps {
            let t = st as f64 / steps as f64;
            let p = [
                a[0] + (b[0] - a[0]) * t,
                a[1] + (b[1] - a[1]) * t,
                a[2] + (b[2] - a[2]) * t,
            ];
            let (x, y) = pr.px(p);
            let d = pr.depth(p) - 1e-3;
            for oy in 0..width {
                for ox in 0..width {
                    let (xi, yi) = (x.round() as i64 + ox, y.round() as i64 + oy);
                    if xi < 0 || yi < 0 || xi as usize >= w || yi as usize >= h {
                        continue;
                    }
                    let idx = yi as usize * w + xi as usize;
                    if d <= depth[idx] {
                        cv.put(xi, yi, col);
                    }
                }
            }
        }
    };
    let (bx, by) = (nx as f64, ny as f64);
    let corners = |x: f64, y: f64, z: f64| [x, y, z];
    for (a, b) in [
        // floor and ceiling rectangles, then the verticals
        ((0.0, 0.0, 0.0), (bx, 0.0, 0.0)),
        ((bx, 0.0, 0.0), (bx, by, 0.0)),
        ((bx, by, 0.0), (0.0, by, 0.0)),
        ((0.0, by, 0.0), (0.0, 0.0, 0.0)),
        ((0.0, 0.0, top), (bx, 0.0, top)),
        ((bx, 0.0, top), (bx, by, top)),
        ((bx, by, top), (0.0, by, top)),
        ((0.0, by, top), (0.0, 0.0, top)),
        ((0.0, 0.0, 0.0), (0.0, 0.0, top)),
        ((bx, 0.0, 0.0), (bx, 0.0, top)),
        ((bx, by, 0.0), (bx, by, top)),
        ((0.0, by, 0.0), (0.0, by, top)),
    ] {
        line3(
            &mut cv,
            corners(a.0, a.1, a.2),
            corners(b.0, b.1, b.2),
            [150, 150, 150],
            1,
        );
    }
    for ring in ctx.scene.workspace.rings() {
        for k in 0..ring.len() {
            let (a, b) = (ring[k], ring[(k + 1) % ring.len()]);
            line3(&mut cv, to_world(a, 0.0), to_world(b, 0.0), BLACK, 2);
        }
    }
    // W again on the ceiling, where the top layer hides the floor.
    for ring in ctx.scene.workspace.rings() {
        for k in 0..ring.len() {
            let (a, b) = (ring[k], ring[(k + 1) % ring.len()]);
            line3(&mut cv, to_world(a, top), to_world(b, top), DARK_GREY, 1);
        }
    }
    for p in &ctx.points {
        line3(&mut cv, to_world(*p, 0.0), to_world(*p, top), RED, 1);
    }
    for p in &ctx.points {
        let (x, y) = pr.px(to_world(*p, 0.0));
        let idx =
            (y.round().max(0.0) as usize).min(h - 1) * w + (x.round().max(0.0) as usize).min(w - 1);
        if depth[idx] > pr.depth(to_world(*p, 0.0)) - 1e-3 {
            cv.disk_px(x, y, 2.5, RED);
        }
    }
    for (b, p) in ctx.points.iter().enumerate() {
        let (x, y) = pr.px(to_world(*p, top));
        cv.disk_px(x, y, 4.0, BLACK);
        cv.disk_px(x, y, 2.5, RED);
        cv.text_px(x as i64 + 5, y as i64 - 12, &ctx.labels[b], 1, BLACK);
    }

    // Axes: x along the front bottom edge, y along the right bottom edge,
    // theta up the front left edge.
    let step = ctx.step_deg;
    let tick = |cv: &mut Canvas, p: [f64; 3], dx: f64, dy: f64, text: &str, right: bool| {
        let (x, y) = pr.px(p);
        cv.line_px((x, y), (x + dx, y + dy), 1.0, BLACK);
        let tw = text_width(text, 1) as f64;
        let tx = if right {
            x + dx + 3.0
        } else {
            x + dx - tw - 3.0
        };
        cv.text_px(tx as i64, (y + dy - 4.0) as i64, text, 1, BLACK);
    };
    let ext = DVec2::new(g.nx as f64, g.ny as f64) * g.h;
    for f in [0.0, 0.5, 1.0] {
        let xv = g.origin.x + f * ext.x;
        let (x, y) = pr.px([f * g.nx as f64 / blocks.b as f64, 0.0, 0.0]);
        cv.line_px((x, y), (x, y + 6.0), 1.0, BLACK);
        let t = format!("{xv:.1}");
        cv.text_px(
            (x - text_width(&t, 1) as f64 / 2.0) as i64,
            (y + 9.0) as i64,
            &t,
            1,
            BLACK,
        );
        let yv = g.origin.y + f * ext.y;
        if f == 0.0 {
            // The x axis already labels this corner.
            continue;
        }
        tick(
            &mut cv,
            [bx, f * g.ny as f64 / blocks.b as f64, 0.0],
            8.0,
            4.0,
            &format!("{yv:.1}"),
            true,
        );
    }
    let (x, y) = pr.px([bx / 2.0, 0.0, 0.0]);
    cv.text_px(x as i64 - 4, y as i64 + 24, "x", 2, BLACK);
    let (x, y) = pr.px([bx, by * 0.5, 0.0]);
    cv.text_px(x as i64 + 50, y as i64, "y", 2, BLACK);
    // Layer k spans theta_k +- step/2: theta at height z is (z/zs * bt - 0.5) * step.
    let z_of = |deg: f64| (deg / step + 0.5) / blocks.bt as f64 * zs;
    for deg in [0.0, 90.0, 180.0, 270.0] {
        tick(
            &mut cv,
            [0.0, 0.0, z_of(deg)],
            -7.0,
            0.0,
            &fmt_deg(deg),
            false,
        );
    }
    let (x, y) = pr.px([0.0, 0.0, top]);
    cv.text_px(x as i64 - 60, y as i64 - 30, "theta", 2, BLACK);
    cv.text_px(x as i64 - 52, y as i64 - 12, "(deg)", 1, BLACK);

    let mut legend = component_legend(ctx, 16);
    legend.extend([
        Legend::Gap,
        Legend::Heading("Reading it".into()),
        Legend::Text("theta up, x right, y into the".into()),
        Legend::Text("page; the floor shows W and".into()),
        Legend::Text("red poles the landmarks.".into()),
        Legend::Text("Faces shaded: top, front, side;".into()),
        Legend::Text("lighter = larger theta.".into()),
        Legend::Text("theta wraps: top meets bottom.".into()),
    ]);
    if blocks.b > 1 || blocks.bt > 1 {
        legend.push(Legend::Gap);
        legend.push(Legend::Text(format!(
            "Drawn in blocks of {} x {} cells",
            blocks.b, blocks.b
        )));
        legend.push(Legend::Text(format!(
            "x {} layer{} (a block is shown when",
            blocks.bt,
            if blocks.bt == 1 { "" } else { "s" }
        )));
        legend.push(Legend::Text("half its free voxels are in L)".into()));
    }
    figure(
        &format!(
            "Localization space in (x, y, theta): {} component{}",
            ctx.build.measures.components,
            if ctx.build.measures.components == 1 {
                ""
            } else {
                "s"
            }
        ),
        &ctx.subtitle(
            "oblique view of the voxel space: theta vertical, voxels coloured by component".into(),
        ),
        &cv.img,
        &legend,
    )
}
