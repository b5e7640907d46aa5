//! A raster canvas over scene coordinates, north up (row 0 of a grid at the
//! bottom): the one place that maps the plane to pixels. Shapes are
//! anti-aliased by tiny-skia, text comes from [`super::text`], labels are
//! placed so that they overlap neither each other nor what was reserved
//! (titles, keys). Returns pixels; never writes files.

use super::colour::{BLACK, BLUE, Color, DARK_GREY, RED, WHITE};
use super::labels;
pub use super::labels::Rect;
use super::text::{self, PAD, Style};
use crate::geometry::Workspace;
use crate::grid::Grid;
use glam::DVec2;
use image::RgbImage;
use rayon::prelude::*;
use tiny_skia::{FillRule, LineCap, LineJoin, Paint, Path, PathBuilder, Pixmap, Stroke, Transform};

/// Most landmarks a picture names beside their dots: beyond it (real
/// warehouses have hundreds of reflectors) the names would cover the plan
/// and their placement cost seconds a picture; markers.csv and report.html
/// name every marker.
pub const MAX_LABELLED: usize = 60;

/// Landmark dots: outer (black) and inner (red) radius, full and small.
const LANDMARK_R: (f64, f64) = (4.5, 3.0);
const LANDMARK_SMALL_R: (f64, f64) = (2.5, 1.5);

/// One sensor's field of view in a picture: its mounting angle from the
/// robot's heading and its opening, radians, and where it is mounted
/// (robot frame, scene units).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Cone {
    pub yaw: f64,
    pub fov: f64,
    pub offset: DVec2,
}

impl Cone {
    /// The cones of a scene's sensors.
    pub fn of(sensor: &crate::scene::Sensors) -> Vec<Cone> {
        (sensor.list.iter())
            .map(|h| Cone {
                yaw: h.yaw,
                fov: h.fov,
                offset: h.offset,
            })
            .collect()
    }
}

/// A picture of a rectangle of the plane.
#[derive(Clone)]
pub struct Canvas {
    pix: Pixmap,
    /// Scene point at the bottom-left of the drawing area.
    pub origin: DVec2,
    /// Pixels per scene unit.
    pub scale: f64,
    /// Margin in pixels around the drawing area.
    pub margin: u32,
    /// Height of the drawing area in pixels.
    pub height: u32,
    /// Boxes labels keep clear of.
    taken: Vec<Rect>,
}

fn paint(c: Color, alpha: u8) -> Paint<'static> {
    let mut p = Paint::default();
    p.set_color_rgba8(c[0], c[1], c[2], alpha);
    p.anti_alias = true;
    p
}

fn stroke(width: f64) -> Stroke {
    Stroke {
        width: width.max(1.0) as f32,
        line_cap: LineCap::Round,
        line_join: LineJoin::Round,
        ..Stroke::default()
    }
}

fn polyline_path(pts: &[(f64, f64)], closed: bool) -> Option<Path> {
    let mut pb = PathBuilder::new();
    let (first, rest) = pts.split_first()?;
    pb.move_to(first.0 as f32, first.1 as f32);
    for p in rest {
        pb.line_to(p.0 as f32, p.1 as f32);
    }
    if closed {
        pb.close();
    }
    pb.finish()
}

impl Canvas {
    /// A canvas showing [lo, hi] with `pixels` across the longer side and a
    /// white margin.
    pub fn new(lo: DVec2, hi: DVec2, pixels: u32, margin: u32) -> Canvas {
        let ext = (hi - lo).max(DVec2::splat(1e-12));
        let scale = pixels as f64 / ext.max_element();
        let w = (ext.x * scale).ceil() as u32;
        let h = (ext.y * scale).ceil() as u32;
        let mut c = Canvas::blank(w + 2 * margin, h + 2 * margin);
        c.origin = lo;
        c.scale = scale;
        c.margin = margin;
        c.height = h;
        c
    }

    /// A canvas over a grid's extent.
    pub fn over_grid(g: &Grid, pixels: u32, margin: u32) -> Canvas {
        let hi = g.to_scene(DVec2::new(g.nx as f64, g.ny as f64));
        Canvas::new(g.origin, hi, pixels, margin)
    }

    /// A plain white board of `w` x `h` pixels whose "scene" is its own
    /// pixel grid (y up), for composing figures with [`Canvas::blit`].
    pub fn blank(w: u32, h: u32) -> Canvas {
        let mut pix = Pixmap::new(w.max(1), h.max(1)).expect("a non-empty picture");
        pix.fill(tiny_skia::Color::WHITE);
        Canvas {
            pix,
            origin: DVec2::ZERO,
            scale: 1.0,
            margin: 0,
            height: h,
            taken: Vec::new(),
        }
    }

    pub fn width(&self) -> u32 {
        self.pix.width()
    }

    pub fn img_height(&self) -> u32 {
        self.pix.height()
    }

    /// The pixels, without alpha (every canvas is opaque).
    pub fn into_image(self) -> RgbImage {
        let (w, h) = (self.pix.width(), self.pix.height());
        let rgb = self
            .pix
            .data()
            .chunks_exact(4)
            .flat_map(|p| [p[0], p[1], p[2]])
            .collect();
        RgbImage::from_raw(w, h, rgb).expect("w x h RGB pixels")
    }

    /// The colour of one pixel.
    pub fn get(&self, x: u32, y: u32) -> Color {
        let i = 4 * (y as usize * self.pix.width() as usize + x as usize);
        let d = self.pix.data();
        [d[i], d[i + 1], d[i + 2]]
    }

    /// Scene point -> pixel (x right, y down; north up).
    pub fn px(&self, p: DVec2) -> (f64, f64) {
        let x = (p.x - self.origin.x) * self.scale + self.margin as f64;
        let y = self.margin as f64 + self.height as f64 - (p.y - self.origin.y) * self.scale;
        (x, y)
    }

    /// Sets one pixel if it is on the image.
    pub fn put(&mut self, x: i64, y: i64, c: Color) {
        self.blend(x, y, c, 1.0);
    }

    /// Mixes `c` into one pixel with weight `a` in [0, 1].
    pub fn blend(&mut self, x: i64, y: i64, c: Color, a: f32) {
        let (w, h) = (self.pix.width() as i64, self.pix.height() as i64);
        if x < 0 || y < 0 || x >= w || y >= h || a <= 0.0 {
            return;
        }
        let i = 4 * (y * w + x) as usize;
        let d = &mut self.pix.data_mut()[i..i + 4];
        for k in 0..3 {
            d[k] = (d[k] as f32 * (1.0 - a) + c[k] as f32 * a).round() as u8;
        }
        d[3] = 255;
    }

    /// Fills the axis-aligned scene rectangle [lo, hi] on whole pixels.
    pub fn fill_rect(&mut self, lo: DVec2, hi: DVec2, c: Color) {
        let (x0, y1) = self.px(lo);
        let (x1, y0) = self.px(hi);
        self.fill_px(
            x0.round() as i64,
            y0.round() as i64,
            x1.round() as i64 - 1,
            y1.round() as i64 - 1,
            c,
        );
    }

    /// A filled rectangle between two pixel corners (inclusive).
    pub fn fill_px(&mut self, x0: i64, y0: i64, x1: i64, y1: i64, c: Color) {
        for y in y0..=y1 {
            for x in x0..=x1 {
                self.put(x, y, c);
            }
        }
    }

    /// An unfilled one-pixel rectangle between two pixel corners.
    pub fn rect_px(&mut self, x0: i64, y0: i64, x1: i64, y1: i64, c: Color) {
        self.fill_px(x0, y0, x1, y0, c);
        self.fill_px(x0, y1, x1, y1, c);
        self.fill_px(x0, y0, x0, y1, c);
        self.fill_px(x1, y0, x1, y1, c);
    }

    /// A line between two pixel positions, `width` pixels thick.
    pub fn line_px(&mut self, a: (f64, f64), b: (f64, f64), width: f64, c: Color) {
        self.polyline_px(&[a, b], width, c);
    }

    /// A line between two scene points.
    pub fn line(&mut self, a: DVec2, b: DVec2, width: f64, c: Color) {
        let (pa, pb) = (self.px(a), self.px(b));
        self.line_px(pa, pb, width, c);
    }

    /// An open polyline through pixel positions.
    pub fn polyline_px(&mut self, pts: &[(f64, f64)], width: f64, c: Color) {
        self.polyline_px_alpha(pts, width, c, 255);
    }

    /// An open polyline, `alpha` in [0, 255].
    pub fn polyline_px_alpha(&mut self, pts: &[(f64, f64)], width: f64, c: Color, alpha: u8) {
        if let [a, b] = pts
            && (a.0 - b.0).hypot(a.1 - b.1) < 1e-6
        {
            self.disk_px(a.0, a.1, width.max(1.0) / 2.0, c);
            return;
        }
        if let Some(path) = polyline_path(pts, false) {
            let (p, s) = (paint(c, alpha), stroke(width));
            self.pix
                .stroke_path(&path, &p, &s, Transform::identity(), None);
        }
    }

    /// A closed polygon outline through scene points.
    pub fn ring(&mut self, pts: &[DVec2], width: f64, c: Color) {
        let px: Vec<(f64, f64)> = pts.iter().map(|p| self.px(*p)).collect();
        if let Some(path) = polyline_path(&px, true) {
            self.pix.stroke_path(
                &path,
                &paint(c, 255),
                &stroke(width),
                Transform::identity(),
                None,
            );
        }
    }

    /// A filled polygon through pixel positions, `alpha` in [0, 255].
    pub fn fill_polygon_px(&mut self, pts: &[(f64, f64)], c: Color, alpha: u8) {
        if let Some(path) = polyline_path(pts, true) {
            self.pix.fill_path(
                &path,
                &paint(c, alpha),
                FillRule::Winding,
                Transform::identity(),
                None,
            );
        }
    }

    /// A filled disk of radius `r` pixels at a pixel position.
    pub fn disk_px(&mut self, x: f64, y: f64, r: f64, c: Color) {
        if let Some(path) = PathBuilder::from_circle(x as f32, y as f32, r.max(0.5) as f32) {
            self.pix.fill_path(
                &path,
                &paint(c, 255),
                FillRule::Winding,
                Transform::identity(),
                None,
            );
        }
    }

    /// A circle outline of radius `r` pixels.
    pub fn circle_px(&mut self, x: f64, y: f64, r: f64, width: f64, c: Color) {
        if let Some(path) = PathBuilder::from_circle(x as f32, y as f32, r.max(0.5) as f32) {
            self.pix.stroke_path(
                &path,
                &paint(c, 255),
                &stroke(width),
                Transform::identity(),
                None,
            );
        }
    }

    /// A filled disk at a scene point.
    pub fn disk(&mut self, p: DVec2, r_px: f64, c: Color) {
        let (x, y) = self.px(p);
        self.disk_px(x, y, r_px, c);
    }

    /// Text with its top-left corner at a pixel position; returns its box.
    pub fn text_px(&mut self, x: i64, y: i64, s: &str, style: Style, c: Color) -> Rect {
        let m = text::mask(s, style);
        self.draw_mask(&m, x - PAD, y - PAD, c);
        Rect::new(x, y, style.width(s), style.height())
    }

    /// Text with a white halo, readable over colour.
    pub fn text_halo(&mut self, x: i64, y: i64, s: &str, style: Style, c: Color) -> Rect {
        let m = text::mask(s, style);
        self.draw_mask(&m.dilated().dilated(), x - PAD, y - PAD, WHITE);
        self.draw_mask(&m, x - PAD, y - PAD, c);
        Rect::new(x, y, style.width(s), style.height())
    }

    fn draw_mask(&mut self, m: &text::Mask, x: i64, y: i64, c: Color) {
        for my in 0..m.h {
            for mx in 0..m.w {
                let a = m.alpha[my * m.w + mx];
                self.blend(x + mx as i64, y + my as i64, c, a);
            }
        }
    }

    /// The labels placed and boxes reserved so far.
    pub fn taken(&self) -> &[Rect] {
        &self.taken
    }

    /// Keeps later labels clear of `r` (a title, a key drawn over the map).
    pub fn reserve(&mut self, r: Rect) {
        self.taken.push(r);
    }

    /// Text next to a pixel position, inside the picture and clear of the
    /// labels and reserved boxes so far ([`labels::place_label`]): beside
    /// the point when there is room, else farther out with a leader line
    /// to the point; only on a picture with no free room left anywhere
    /// where it overlaps least.
    pub fn label_px(&mut self, at: (f64, f64), s: &str, style: Style, c: Color) -> Rect {
        let (w, h) = (style.width(s), style.height());
        let (iw, ih) = (self.width() as i64, self.img_height() as i64);
        let bounds = Rect::new(1, 1, iw - 2, ih - 2);
        let placed = labels::place_label(&self.taken, at, w, h, &bounds)
            .unwrap_or_else(|| self.least_overlap(at, w, h));
        if placed.moved {
            let end = labels::nearest_point(&placed.rect, at);
            self.line_px(at, end, 1.0, DARK_GREY);
        }
        let r = self.text_halo(placed.rect.x0, placed.rect.y0, s, style, c);
        self.taken.push(r);
        r
    }

    /// The adjacent place that overlaps the boxes taken least, kept on the
    /// picture.
    fn least_overlap(&self, (x, y): (f64, f64), w: i64, h: i64) -> labels::Placed {
        let (x, y, g) = (x.round() as i64, y.round() as i64, labels::LABEL_GAP);
        let (iw, ih) = (self.width() as i64, self.img_height() as i64);
        let best = [
            (x + g, y - h - 2),
            (x + g, y + 2),
            (x - g - w, y - h - 2),
            (x - g - w, y + 2),
        ]
        .iter()
        .map(|&(lx, ly)| {
            Rect::new(
                lx.clamp(1, (iw - w - 1).max(1)),
                ly.clamp(1, (ih - h - 1).max(1)),
                w,
                h,
            )
        })
        .min_by_key(|r| self.taken.iter().map(|t| t.overlap(r)).sum::<i64>())
        .expect("candidates");
        labels::Placed {
            rect: best,
            moved: false,
        }
    }

    /// [`Canvas::label_px`] at a scene point.
    pub fn label(&mut self, p: DVec2, s: &str, c: Color) -> Rect {
        let at = self.px(p);
        self.label_px(at, s, Style::BODY, c)
    }

    /// The workspace outline: outer boundary and obstacles.
    pub fn workspace(&mut self, w: &Workspace, width: f64) {
        for ring in w.rings() {
            self.ring(ring, width, BLACK);
        }
    }

    /// Landmarks as red dots (drawn first, so labels keep clear of every
    /// dot) with their labels; only the dots beyond [`MAX_LABELLED`].
    pub fn landmarks(&mut self, pts: &[DVec2], labels: &[String]) {
        self.landmarks_kept(pts, labels, 0);
    }

    /// [`Self::landmarks`], the first `kept` (markers already installed)
    /// drawn as white squares ringed in black, the others as red dots.
    pub fn landmarks_kept(&mut self, pts: &[DVec2], labels: &[String], kept: usize) {
        let kept = kept.min(pts.len());
        for p in &pts[..kept] {
            let (x, y) = self.px(*p);
            let (x, y, r) = (
                x.round() as i64,
                y.round() as i64,
                LANDMARK_R.0.ceil() as i64,
            );
            self.fill_px(x - r, y - r, x + r, y + r, BLACK);
            self.fill_px(x - r + 2, y - r + 2, x + r - 2, y + r - 2, WHITE);
            self.taken
                .push(Rect::new(x - r, y - r, 2 * r + 1, 2 * r + 1));
        }
        self.landmark_dots(&pts[kept..], LANDMARK_R);
        if pts.len() > MAX_LABELLED {
            return;
        }
        for (p, l) in pts.iter().zip(labels) {
            self.label(*p, l, BLACK);
        }
    }

    /// Landmarks as small dots with their indices (small tiles; a key says
    /// which is which).
    pub fn landmark_indices(&mut self, pts: &[DVec2]) {
        self.landmark_dots(pts, LANDMARK_SMALL_R);
        if pts.len() > MAX_LABELLED {
            return;
        }
        for (b, p) in pts.iter().enumerate() {
            let at = self.px(*p);
            self.label_px(at, &b.to_string(), Style::SMALL, BLACK);
        }
    }

    fn landmark_dots(&mut self, pts: &[DVec2], (outer, inner): (f64, f64)) {
        for p in pts {
            self.disk(*p, outer, BLACK);
            self.disk(*p, inner, RED);
            let (x, y) = self.px(*p);
            let r = outer.ceil() as i64;
            self.taken
                .push(Rect::new(x as i64 - r, y as i64 - r, 2 * r + 1, 2 * r + 1));
        }
    }

    /// Copies `src` with its top-left corner at pixel (x, y).
    pub fn blit(&mut self, src: &Canvas, x: i64, y: i64) {
        let (sw, sh) = (src.width() as i64, src.img_height() as i64);
        let (w, h) = (self.width() as i64, self.img_height() as i64);
        let (x0, x1) = (x.max(0), (x + sw).min(w));
        if x0 >= x1 {
            return;
        }
        for sy in 0..sh {
            let ty = y + sy;
            if ty < 0 || ty >= h {
                continue;
            }
            let s = 4 * (sy * sw + x0 - x) as usize;
            let t = 4 * (ty * w + x0) as usize;
            let n = 4 * (x1 - x0) as usize;
            self.pix.data_mut()[t..t + n].copy_from_slice(&src.pix.data()[s..s + n]);
        }
    }

    /// Paints every pixel of the drawing area whose centre lies in a grid
    /// cell with `colour(cell index i * nx + j)` (`None` leaves it as it
    /// is). Parallel over pixel rows.
    pub fn raster_cells<F>(&mut self, grid: &Grid, colour: F)
    where
        F: Fn(usize) -> Option<Color> + Sync,
    {
        let (w, m, hgt) = (self.width() as usize, self.margin as usize, self.height);
        let (origin, scale) = (self.origin, self.scale);
        self.pix
            .data_mut()
            .par_chunks_mut(w * 4)
            .enumerate()
            .skip(m)
            .take(hgt as usize)
            .for_each(|(py, row)| {
                let y = origin.y + (m as f64 + hgt as f64 - (py as f64 + 0.5)) / scale;
                let v = (y - grid.origin.y) / grid.h;
                if v < 0.0 || v >= grid.ny as f64 {
                    return;
                }
                let i = v as usize;
                for px in m..w.saturating_sub(m) {
                    let x = origin.x + (px as f64 + 0.5 - m as f64) / scale;
                    let u = (x - grid.origin.x) / grid.h;
                    if u < 0.0 || u >= grid.nx as f64 {
                        continue;
                    }
                    if let Some(c) = colour(i * grid.nx + u as usize) {
                        row[px * 4..px * 4 + 3].copy_from_slice(&c);
                    }
                }
            });
    }

    /// Calls `f(py, row)` for every pixel row `py` of the drawing area with
    /// that row's RGBA bytes, the margins left out. Parallel over rows.
    pub fn paint_area_rows<F>(&mut self, f: F)
    where
        F: Fn(usize, &mut [u8]) + Sync,
    {
        let (w, m, hgt) = (self.width() as usize, self.margin as usize, self.height);
        let inner = w.saturating_sub(m);
        self.pix
            .data_mut()
            .par_chunks_mut(w * 4)
            .enumerate()
            .skip(m)
            .take(hgt as usize)
            .for_each(|(py, row)| f(py, &mut row[m * 4..inner.max(m) * 4]));
    }

    /// The grid cell (index i * nx + j) under the centre of pixel (x, y).
    pub fn cell_at(&self, grid: &Grid, x: i64, y: i64) -> Option<usize> {
        let p = DVec2::new(
            self.origin.x + (x as f64 + 0.5 - self.margin as f64) / self.scale,
            self.origin.y
                + (self.margin as f64 + self.height as f64 - (y as f64 + 0.5)) / self.scale,
        );
        let u = (p - grid.origin) / grid.h;
        let inside = u.x >= 0.0 && u.y >= 0.0 && u.x < grid.nx as f64 && u.y < grid.ny as f64;
        inside.then(|| u.y as usize * grid.nx + u.x as usize)
    }

    /// A colour key entry: a swatch with a frame and text beside it.
    pub fn swatch(&mut self, x: i64, y: i64, c: Color, s: &str) {
        self.fill_px(x, y, x + 13, y + 11, c);
        self.rect_px(x, y, x + 13, y + 11, DARK_GREY);
        let ty = y + 6 - Style::BODY.height() / 2;
        self.text_px(x + 20, ty, s, Style::BODY, BLACK);
    }

    /// An arrow from pixel `from` in direction `angle` (scene convention:
    /// counter-clockwise from +x, north up), `len` pixels long.
    pub fn arrow_px(&mut self, from: (f64, f64), angle: f64, len: f64, width: f64, c: Color) {
        let (dx, dy) = (angle.cos(), -angle.sin());
        let tip = (from.0 + dx * len, from.1 + dy * len);
        self.line_px(from, tip, width, c);
        let head = (len * 0.3).max(5.0);
        let side = |s: f64| {
            let a = angle + std::f64::consts::PI + s * 0.45;
            (tip.0 + a.cos() * head, tip.1 - a.sin() * head)
        };
        self.polyline_px(&[side(-1.0), tip, side(1.0)], width, c);
    }

    /// A compass-like inset: a circle with the robot's heading as an
    /// arrow and the edges of each sensor's field of view, centred at a
    /// pixel. Sensors mounted off the robot's centre are drawn where they
    /// sit (the farthest at half the radius; a dot each, its cone's edges
    /// from there): the robot's sensor layout at this heading.
    pub fn sensor_inset(&mut self, centre: (f64, f64), radius: f64, theta: f64, cones: &[Cone]) {
        self.circle_px(centre.0, centre.1, radius, 1.0, DARK_GREY);
        let far = cones.iter().map(|c| c.offset.length()).fold(0.0, f64::max);
        let per_unit = if far > 0.0 { radius * 0.5 / far } else { 0.0 };
        for cone in cones {
            let o = DVec2::from_angle(theta).rotate(cone.offset) * per_unit;
            let at = (centre.0 + o.x, centre.1 - o.y);
            let reach = if far > 0.0 { radius * 0.5 } else { radius };
            if cone.fov < std::f64::consts::TAU - 1e-9 {
                for side in [-0.5, 0.5] {
                    let a = theta + cone.yaw + side * cone.fov;
                    let end = (at.0 + a.cos() * reach, at.1 - a.sin() * reach);
                    self.line_px(at, end, 1.0, DARK_GREY);
                }
            }
            if far > 0.0 {
                self.line_px(centre, at, 1.0, DARK_GREY);
            }
        }
        self.arrow_px(centre, theta, radius * 0.95, 2.0, BLUE);
        // The sensors' dots over the arrow: one mounted straight ahead
        // (a forklift's mast) stays visible.
        for cone in cones.iter().filter(|_| far > 0.0) {
            let o = DVec2::from_angle(theta).rotate(cone.offset) * per_unit;
            self.disk_px(centre.0 + o.x, centre.1 - o.y, 2.5, DARK_GREY);
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn north_up_and_labels_keep_apart() {
        let mut c = Canvas::new(DVec2::ZERO, DVec2::new(10.0, 5.0), 200, 10);
        assert_eq!((c.width(), c.img_height()), (220, 120));
        let (_, y_top) = c.px(DVec2::new(0.0, 5.0));
        let (_, y_bottom) = c.px(DVec2::new(0.0, 0.0));
        assert!(y_top < y_bottom);
        let a = c.label(DVec2::new(5.0, 2.5), "first label", BLACK);
        let b = c.label(DVec2::new(5.1, 2.5), "second label", BLACK);
        assert_eq!(a.overlap(&b), 0);
        c.fill_rect(DVec2::ZERO, DVec2::new(1.0, 1.0), RED);
        let (x, y) = c.px(DVec2::new(0.5, 0.5));
        assert_eq!(c.get(x as u32, y as u32), RED);
        assert_eq!(c.into_image().get_pixel(0, 0).0, WHITE);
    }
    /// The inset draws each sensor where it is mounted, turned by the
    /// heading, the farthest at half the radius; at the centre, no dot.
    #[test]
    fn sensor_inset_draws_the_layout_at_the_heading() {
        let cone = |x: f64, y: f64| Cone {
            yaw: 0.0,
            fov: std::f64::consts::TAU,
            offset: DVec2::new(x, y),
        };
        let (centre, r) = ((50.0, 50.0), 40.0);
        // 1.2 ahead, heading +y (a quarter turn): the dot is 20 px up.
        let mut c = Canvas::blank(100, 100);
        c.sensor_inset(centre, r, std::f64::consts::FRAC_PI_2, &[cone(1.2, 0.0)]);
        assert_eq!(c.get(50, 30), DARK_GREY);
        assert_ne!(c.get(70, 50), DARK_GREY);
        // Two corners: (0.5, 0.35) and (-0.5, -0.35) at heading 0, the
        // first right of and above the centre, the second opposite.
        let mut c = Canvas::blank(100, 100);
        c.sensor_inset(centre, r, 0.0, &[cone(0.5, 0.35), cone(-0.5, -0.35)]);
        let s = 20.0 / DVec2::new(0.5, 0.35).length();
        let (dx, dy) = ((0.5 * s).round() as u32, (0.35 * s).round() as u32);
        assert_eq!(c.get(50 + dx, 50 - dy), DARK_GREY);
        assert_eq!(c.get(50 - dx, 50 + dy), DARK_GREY);
        // At the centre nothing but the circle and the heading's arrow.
        let mut c = Canvas::blank(100, 100);
        c.sensor_inset(centre, r, std::f64::consts::FRAC_PI_2, &[cone(0.0, 0.0)]);
        assert_ne!(c.get(50, 70), DARK_GREY);
    }
}
