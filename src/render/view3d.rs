//! The 3D view of the voxel space (like the paper's Fig. 4, right), in the
//! one [`Oblique`] projection: theta vertical, x to the right, y receding,
//! voxels coloured by component and shaded by face (top, front, right).
//! Hidden surfaces by a z-buffer over the visible faces of the surface
//! voxels. Returns a canvas; never writes files.
//!
//! Big grids are subsampled to at most [`MAX_CELLS`] blocks per side and
//! [`MAX_LAYERS`] layers: a block is drawn when at least half of its free
//! voxels are localizable, in the colour of the largest component among them.

use super::canvas::Canvas;
use super::colour::{BLACK, Color, DARK_GREY, RED, shade};
use super::layers::{Ctx, component_colour, component_legend};
use super::layout::{Legend, figure, plural};
use super::oblique::{Margins, Oblique, VERTICAL_SHARE};
use super::text::Style;
use crate::fmt::deg;
use crate::measures::NO_COMPONENT;
use glam::DVec2;
use rayon::prelude::*;

/// Most blocks along x or y.
pub const MAX_CELLS: usize = 96;
/// Most blocks along theta.
pub const MAX_LAYERS: usize = 72;

/// Pixels along the longer projected side of the box.
const VIEW_PIXELS: f64 = 860.0;
/// The map's occupied and unknown pixels on the floor.
const FLOOR_OCCUPIED: Color = [110, 110, 110];
const FLOOR_UNKNOWN: Color = [200, 200, 200];
/// Room for the theta axis (left), the y ticks (right), the landmark labels
/// (top) and the x ticks (bottom).
const MARGINS: Margins = Margins {
    left: 80.0,
    right: 90.0,
    top: 50.0,
    bottom: 64.0,
};
/// Face shading: front and side against top; the lowest layer's brightness.
const FRONT_SHADE: f64 = 0.84;
const SIDE_SHADE: f64 = 0.66;
const LOW_LAYER_LIGHT: f64 = 0.7;
/// Face outlines: drawn on faces at least this many pixels on a side, this
/// wide, this much darker.
const EDGE_MIN_PX: f64 = 5.0;
const EDGE_PX: f64 = 0.8;
const EDGE_SHADE: f64 = 0.82;
/// Pixel rows rasterised together (one task each).
const BAND_ROWS: usize = 32;
const BOX_GREY: Color = [150, 150, 150];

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
        // Free cells per block, once: the same in every layer.
        let col: Vec<usize> = (0..g.nx).map(|j| j / b).collect();
        let mut free_cells = vec![0u32; nx * ny];
        for i in 0..g.ny {
            let base = (i / b) * nx;
            for j in 0..g.nx {
                free_cells[base + col[j]] += ctx.free[i * g.nx + j] as u32;
            }
        }
        let rank: Vec<u32> = (0..nt)
            .into_par_iter()
            .flat_map_iter(|kc| {
                let mut loc = vec![0u32; nx * ny];
                let mut best = vec![NO_COMPONENT; nx * ny];
                let k_end = ((kc + 1) * bt).min(g.layers);
                let block_layers = (k_end - kc * bt) as u32;
                let free: Vec<u32> = free_cells.iter().map(|f| f * block_layers).collect();
                for k in kc * bt..k_end {
                    for i in 0..g.ny {
                        let base = (i / b) * nx;
                        for (s, e, r) in ctx.ranked_runs(k, i) {
                            for &c in &col[s..e] {
                                let x = base + c;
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

    /// Height of one block layer in world units.
    fn zs(&self) -> f64 {
        VERTICAL_SHARE * self.nx.max(self.ny) as f64 / self.nt as f64
    }

    /// The visible faces of the surface voxels (top, front, right).
    fn faces(&self) -> Vec<Face> {
        let (nx, ny, nt, zs) = (self.nx, self.ny, self.nt, self.zs());
        (0..nt)
            .into_par_iter()
            .flat_map_iter(|k| {
                let mut out = Vec::new();
                for i in 0..ny {
                    for j in 0..nx {
                        let r = self.rank[(k * ny + i) * nx + j];
                        if r == NO_COMPONENT {
                            continue;
                        }
                        // Lighter with theta, so that layers read apart.
                        let light = LOW_LAYER_LIGHT
                            + (1.0 - LOW_LAYER_LIGHT) * (k as f64 + 0.5) / nt as f64;
                        let col = shade(component_colour(r as usize), light);
                        let (x, y, z) = (j as f64, i as f64, k as f64 * zs);
                        let mut face = |p0, e1, e2, colour| out.push(Face { p0, e1, e2, colour });
                        if k + 1 == nt || !self.on(k + 1, i, j) {
                            face([x, y, z + zs], [1.0, 0.0, 0.0], [0.0, 1.0, 0.0], col);
                        }
                        if i == 0 || !self.on(k, i - 1, j) {
                            let c = shade(col, FRONT_SHADE);
                            face([x, y, z], [1.0, 0.0, 0.0], [0.0, 0.0, zs], c);
                        }
                        if j + 1 == nx || !self.on(k, i, j + 1) {
                            let c = shade(col, SIDE_SHADE);
                            face([x + 1.0, y, z], [0.0, 1.0, 0.0], [0.0, 0.0, zs], c);
                        }
                    }
                }
                out
            })
            .collect()
    }
}

/// A visible voxel face: corner, two edge vectors, colour.
struct Face {
    p0: [f64; 3],
    e1: [f64; 3],
    e2: [f64; 3],
    colour: Color,
}

impl Face {
    /// Pixel corner, edge vectors and the rows it covers.
    fn on_screen(&self, pr: &Oblique) -> ((f64, f64), (f64, f64), (f64, f64)) {
        (pr.px(self.p0), pr.vec(self.e1), pr.vec(self.e2))
    }

    fn rows(&self, pr: &Oblique) -> (f64, f64) {
        let (q0, a, b) = self.on_screen(pr);
        let ys = [q0.1, q0.1 + a.1, q0.1 + b.1, q0.1 + a.1 + b.1];
        (
            ys.iter().copied().fold(f64::INFINITY, f64::min),
            ys.iter().copied().fold(f64::NEG_INFINITY, f64::max),
        )
    }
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
    fn raster(&mut self, f: &Face, pr: &Oblique) {
        let (q0, a, b) = f.on_screen(pr);
        let det = a.0 * b.1 - a.1 * b.0;
        if det.abs() < 1e-12 {
            return;
        }
        let xs = [q0.0, q0.0 + a.0, q0.0 + b.0, q0.0 + a.0 + b.0];
        let fmin = |v: &[f64; 4]| v.iter().copied().fold(f64::INFINITY, f64::min);
        let fmax = |v: &[f64; 4]| v.iter().copied().fold(f64::NEG_INFINITY, f64::max);
        let (lo, hi) = f.rows(pr);
        let x0 = (fmin(&xs).floor() as i64).max(0);
        let x1 = (fmax(&xs).ceil() as i64).min(self.w as i64 - 1);
        let y0 = (lo.floor() as i64).max(self.y0 as i64);
        let y1 = (hi.ceil() as i64).min((self.y0 + self.rows) as i64 - 1);
        let d0 = pr.depth(f.p0);
        let (d1, d2) = (pr.depth(f.e1), pr.depth(f.e2));
        let (la, lb) = (a.0.hypot(a.1), b.0.hypot(b.1));
        let edge = la.min(lb) >= EDGE_MIN_PX;
        // Closes the hairline gaps between neighbouring faces.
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
                    let near = |t: f64, l: f64| t * l < EDGE_PX || (1.0 - t) * l < EDGE_PX;
                    let on_edge = edge && (near(u, la) || near(v, lb));
                    self.rgb[idx] = if on_edge {
                        shade(f.colour, EDGE_SHADE)
                    } else {
                        f.colour
                    };
                }
            }
        }
    }
}

/// The rendered voxels and their depth, for depth-tested lines on top.
struct Scene3d {
    cv: Canvas,
    depth: Vec<f64>,
    pr: Oblique,
    w: usize,
    h: usize,
}

impl Scene3d {
    /// Rasterises the faces in bands of rows, in parallel.
    fn new(faces: &[Face], pr: Oblique, w: usize, h: usize) -> Scene3d {
        let spans: Vec<(f64, f64)> = faces.iter().map(|f| f.rows(&pr)).collect();
        let bands: Vec<Band> = (0..h.div_ceil(BAND_ROWS))
            .into_par_iter()
            .map(|bi| {
                let y0 = bi * BAND_ROWS;
                let rows = BAND_ROWS.min(h - y0);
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
        Scene3d {
            cv,
            depth,
            pr,
            w,
            h,
        }
    }

    /// Whether world point `p` is in front of the voxels at its pixel.
    fn visible(&self, p: [f64; 3]) -> Option<(i64, i64)> {
        let (x, y) = self.pr.px(p);
        let (xi, yi) = (x.round() as i64, y.round() as i64);
        if xi < 0 || yi < 0 || xi as usize >= self.w || yi as usize >= self.h {
            return None;
        }
        let d = self.pr.depth(p) - 1e-3;
        (d <= self.depth[yi as usize * self.w + xi as usize]).then_some((xi, yi))
    }

    /// A depth-tested line, `width` pixels square.
    fn line3(&mut self, a: [f64; 3], b: [f64; 3], col: Color, width: i64) {
        let (pa, pb) = (self.pr.px(a), self.pr.px(b));
        let steps = ((pb.0 - pa.0).hypot(pb.1 - pa.1) * 2.0).ceil().max(1.0) as usize;
        for st in 0..=steps {
            let t = st as f64 / steps as f64;
            let p = [0, 1, 2].map(|d| a[d] + (b[d] - a[d]) * t);
            if let Some((x, y)) = self.visible(p) {
                self.cv.fill_px(x, y, x + width - 1, y + width - 1, col);
            }
        }
    }
}

/// Box, floor and ceiling outlines of W, landmark poles and labels.
fn draw_frame(s: &mut Scene3d, ctx: &Ctx, blocks: &Blocks) {
    let g = &ctx.grid;
    let block = g.h * blocks.b as f64;
    let to_world = |p: DVec2, z: f64| {
        let u = (p - g.origin) / block;
        [u.x, u.y, z]
    };
    let (bx, by, top) = (
        blocks.nx as f64,
        blocks.ny as f64,
        blocks.nt as f64 * blocks.zs(),
    );
    let floor = [[0.0, 0.0], [bx, 0.0], [bx, by], [0.0, by]];
    for n in 0..4 {
        let (a, b) = (floor[n], floor[(n + 1) % 4]);
        for z in [0.0, top] {
            s.line3([a[0], a[1], z], [b[0], b[1], z], BOX_GREY, 1);
        }
        s.line3([a[0], a[1], 0.0], [a[0], a[1], top], BOX_GREY, 1);
    }
    if let Some(b) = ctx.backdrop {
        floor_map(s, ctx, b, &to_world);
    }
    for ring in ctx.scene.workspace.rings() {
        for k in 0..ring.len() {
            let (a, b) = (ring[k], ring[(k + 1) % ring.len()]);
            s.line3(to_world(a, 0.0), to_world(b, 0.0), BLACK, 2);
            // W again on the ceiling, where the top layer hides the floor.
            s.line3(to_world(a, top), to_world(b, top), DARK_GREY, 1);
        }
    }
    for p in &ctx.points {
        s.line3(to_world(*p, 0.0), to_world(*p, top), RED, 1);
        if let Some((x, y)) = s.visible(to_world(*p, 0.0)) {
            s.cv.disk_px(x as f64, y as f64, 2.5, RED);
        }
    }
    for p in &ctx.points {
        let (x, y) = s.pr.px(to_world(*p, top));
        s.cv.disk_px(x, y, 4.0, BLACK);
        s.cv.disk_px(x, y, 2.5, RED);
    }
    let named = ctx.points.len() <= super::canvas::MAX_LABELLED;
    for (b, p) in ctx.points.iter().enumerate().filter(|_| named) {
        let at = s.pr.px(to_world(*p, top));
        s.cv.label_px(at, &ctx.labels[b], Style::BODY, BLACK);
    }
}

/// The map's occupied and unknown pixels on the floor, where no voxel
/// hides them: the building under the voxels.
fn floor_map(
    s: &mut Scene3d,
    ctx: &Ctx,
    b: &crate::map::backdrop::Backdrop,
    to_world: &dyn Fn(DVec2, f64) -> [f64; 3],
) {
    let g = &ctx.grid;
    let (lo, hi) = (g.origin, g.to_scene(DVec2::new(g.nx as f64, g.ny as f64)));
    for (k, &class) in b.classes.iter().enumerate() {
        let col = match class {
            0 => continue,
            1 => FLOOR_OCCUPIED,
            _ => FLOOR_UNKNOWN,
        };
        let (row, c) = (k / b.width, k % b.width);
        let p =
            b.origin + DVec2::new(c as f64 + 0.5, (b.height - 1 - row) as f64 + 0.5) * b.resolution;
        if p.x < lo.x || p.y < lo.y || p.x > hi.x || p.y > hi.y {
            continue;
        }
        if let Some((x, y)) = s.visible(to_world(p, 0.0)) {
            s.cv.put(x, y, col);
        }
    }
}

/// Axes: x along the front bottom edge, y along the right bottom edge,
/// theta up the front left edge.
fn draw_axes(s: &mut Scene3d, ctx: &Ctx, blocks: &Blocks) {
    let g = &ctx.grid;
    let (bx, by, zs) = (blocks.nx as f64, blocks.ny as f64, blocks.zs());
    let body = Style::BODY;
    let ext = DVec2::new(g.nx as f64, g.ny as f64) * g.h;
    for f in [0.0, 0.5, 1.0] {
        let (x, y) = s.pr.px([f * g.nx as f64 / blocks.b as f64, 0.0, 0.0]);
        s.cv.line_px((x, y), (x, y + 6.0), 1.0, BLACK);
        let t = format!("{:.1}", g.origin.x + f * ext.x);
        s.cv.text_px(x as i64 - body.width(&t) / 2, y as i64 + 9, &t, body, BLACK);
        if f == 0.0 {
            // The x axis already labels this corner.
            continue;
        }
        let (x, y) = s.pr.px([bx, f * g.ny as f64 / blocks.b as f64, 0.0]);
        s.cv.line_px((x, y), (x + 8.0, y + 4.0), 1.0, BLACK);
        let t = format!("{:.1}", g.origin.y + f * ext.y);
        s.cv.text_px(
            x as i64 + 11,
            y as i64 + 4 - body.height() / 2,
            &t,
            body,
            BLACK,
        );
    }
    let (x, y) = s.pr.px([bx / 2.0, 0.0, 0.0]);
    s.cv.text_px(x as i64 - 4, y as i64 + 28, "x", Style::AXIS, BLACK);
    let (x, y) = s.pr.px([bx, by * 0.5, 0.0]);
    s.cv.text_px(x as i64 + 56, y as i64 - 8, "y", Style::AXIS, BLACK);
    // Layer k spans theta_k +- step/2: theta at height z is (z/zs * bt - 0.5) * step.
    let z_of = |deg: f64| (deg / ctx.step_deg + 0.5) / blocks.bt as f64 * zs;
    for d in [0.0, 90.0, 180.0, 270.0] {
        let (x, y) = s.pr.px([0.0, 0.0, z_of(d)]);
        s.cv.line_px((x, y), (x - 7.0, y), 1.0, BLACK);
        let t = deg(d);
        s.cv.text_px(
            x as i64 - 10 - body.width(&t),
            y as i64 - body.height() / 2,
            &t,
            body,
            BLACK,
        );
    }
    let (x, y) = s.pr.px([0.0, 0.0, blocks.nt as f64 * zs]);
    s.cv.text_px(x as i64 - 70, y as i64 - 34, "theta", Style::AXIS, BLACK);
    s.cv.text_px(x as i64 - 62, y as i64 - 14, "(deg)", body, BLACK);
}

fn legend(ctx: &Ctx, blocks: &Blocks) -> Vec<Legend> {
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
    if ctx.backdrop.is_some() {
        legend.extend([
            Legend::Text("On the floor, the map: occupied".into()),
            Legend::Text("dark grey, unknown light grey.".into()),
        ]);
    }
    if blocks.b > 1 || blocks.bt > 1 {
        legend.extend([
            Legend::Gap,
            Legend::Text(format!(
                "Drawn in blocks of {} x {} cells",
                blocks.b, blocks.b
            )),
            Legend::Text(format!(
                "x {} layer{} (a block is shown when",
                blocks.bt,
                plural(blocks.bt)
            )),
            Legend::Text("half its free voxels are in L)".into()),
        ]);
    }
    legend
}

/// The 3D view as a figure with its colour key.
pub fn view3d(ctx: &Ctx) -> Canvas {
    let blocks = Blocks::new(ctx);
    let ext = [
        blocks.nx as f64,
        blocks.ny as f64,
        blocks.nt as f64 * blocks.zs(),
    ];
    let (pr, w, h) = Oblique::fit(ext, VIEW_PIXELS, MARGINS);
    let mut s = Scene3d::new(&blocks.faces(), pr, w, h);
    draw_frame(&mut s, ctx, &blocks);
    draw_axes(&mut s, ctx, &blocks);
    let n = ctx.build.measures.components;
    figure(
        &format!(
            "Localization space in (x, y, theta): {} component{}",
            crate::fmt::or_dash(n, |c| c.to_string()),
            plural(n.unwrap_or(0))
        ),
        &ctx.subtitle(
            "oblique view of the voxel space: theta vertical, voxels coloured by component".into(),
        ),
        &s.cv,
        &legend(ctx, &blocks),
    )
}
