//! A small raster canvas over scene coordinates, north up: the one place
//! that maps the plane to pixels, draws the workspace, landmarks, labels,
//! lines and disks, and saves PNGs. Every picture of the tool uses it.

use crate::error::{Error, Result};
use crate::geometry::Workspace;
use crate::grid::Grid;
use font8x8::UnicodeFonts;
use glam::DVec2;
use image::{Rgb, RgbImage};
use rayon::prelude::*;
use std::path::Path;

pub type Color = [u8; 3];

pub const WHITE: Color = [255, 255, 255];
pub const BLACK: Color = [0, 0, 0];
pub const GREY: Color = [200, 200, 200];
pub const DARK_GREY: Color = [90, 90, 90];
pub const RED: Color = [220, 30, 30];
pub const BLUE: Color = [30, 80, 220];

/// A picture of a rectangle of the plane.
pub struct Canvas {
    pub img: RgbImage,
    /// Scene point at the bottom-left of the drawing area.
    pub origin: DVec2,
    /// Pixels per scene unit.
    pub scale: f64,
    /// Margin in pixels around the drawing area.
    pub margin: u32,
    /// Height of the drawing area in pixels.
    pub height: u32,
}

impl Canvas {
    /// A canvas showing [lo, hi] with `pixels` across the longer side and a
    /// white margin.
    pub fn new(lo: DVec2, hi: DVec2, pixels: u32, margin: u32) -> Canvas {
        let ext = (hi - lo).max(DVec2::splat(1e-12));
        let scale = pixels as f64 / ext.max_element();
        let w = (ext.x * scale).ceil() as u32;
        let h = (ext.y * scale).ceil() as u32;
        Canvas {
            img: RgbImage::from_pixel(w + 2 * margin, h + 2 * margin, Rgb(WHITE)),
            origin: lo,
            scale,
            margin,
            height: h,
        }
    }

    /// Scene point -> pixel (x right, y down; north up).
    pub fn px(&self, p: DVec2) -> (f64, f64) {
        let x = (p.x - self.origin.x) * self.scale + self.margin as f64;
        let y = self.margin as f64 + self.height as f64 - (p.y - self.origin.y) * self.scale;
        (x, y)
    }

    /// Sets one pixel if it is on the image.
    pub fn put(&mut self, x: i64, y: i64, c: Color) {
        if x >= 0 && y >= 0 && (x as u32) < self.img.width() && (y as u32) < self.img.height() {
            self.img.put_pixel(x as u32, y as u32, Rgb(c));
        }
    }

    /// Fills the axis-aligned scene rectangle [lo, hi].
    pub fn fill_rect(&mut self, lo: DVec2, hi: DVec2, c: Color) {
        let (x0, y1) = self.px(lo);
        let (x1, y0) = self.px(hi);
        for y in y0.round() as i64..y1.round() as i64 {
            for x in x0.round() as i64..x1.round() as i64 {
                self.put(x, y, c);
            }
        }
    }

    /// A line between two pixel positions, `width` pixels thick.
    pub fn line_px(&mut self, a: (f64, f64), b: (f64, f64), width: f64, c: Color) {
        let len = ((b.0 - a.0).powi(2) + (b.1 - a.1).powi(2)).sqrt();
        let steps = (len * 2.0).ceil().max(1.0) as usize;
        let r = (width / 2.0).max(0.5);
        for s in 0..=steps {
            let t = s as f64 / steps as f64;
            let (x, y) = (a.0 + (b.0 - a.0) * t, a.1 + (b.1 - a.1) * t);
            self.disk_px(x, y, r, c);
        }
    }

    /// A line between two scene points.
    pub fn line(&mut self, a: DVec2, b: DVec2, width: f64, c: Color) {
        let (pa, pb) = (self.px(a), self.px(b));
        self.line_px(pa, pb, width, c);
    }

    /// A filled disk of radius `r` pixels at a pixel position.
    pub fn disk_px(&mut self, x: f64, y: f64, r: f64, c: Color) {
        let ri = r.ceil() as i64;
        for dy in -ri..=ri {
            for dx in -ri..=ri {
                if (dx * dx + dy * dy) as f64 <= r * r + 0.25 {
                    self.put(x.round() as i64 + dx, y.round() as i64 + dy, c);
                }
            }
        }
    }

    /// A filled disk at a scene point.
    pub fn disk(&mut self, p: DVec2, r_px: f64, c: Color) {
        let (x, y) = self.px(p);
        self.disk_px(x, y, r_px, c);
    }

    /// Text with the 8x8 bitmap font, `size` pixels per font pixel, top-left
    /// at a pixel position; a white halo keeps it readable over colour.
    pub fn text_px(&mut self, x: i64, y: i64, text: &str, size: i64, c: Color) {
        for halo in [true, false] {
            let mut cx = x;
            for ch in text.chars() {
                let glyph = font8x8::BASIC_FONTS
                    .get(ch)
                    .or_else(|| font8x8::BASIC_FONTS.get('?'));
                if let Some(g) = glyph {
                    for (row, bits) in g.iter().enumerate() {
                        for col in 0..8 {
                            if bits >> col & 1 == 1 {
                                for sy in 0..size {
                                    for sx in 0..size {
                                        let (px, py) =
                                            (cx + col * size + sx, y + row as i64 * size + sy);
                                        if halo {
                                            for (hx, hy) in [(-1, 0), (1, 0), (0, -1), (0, 1)] {
                                                self.put(px + hx, py + hy, WHITE);
                                            }
                                        } else {
                                            self.put(px, py, c);
                                        }
                                    }
                                }
                            }
                        }
                    }
                }
                cx += 8 * size;
            }
        }
    }

    /// Text next to a scene point, kept inside the picture: to the right
    /// and above the point, or to the left / below where it would not fit.
    pub fn label(&mut self, p: DVec2, text: &str, c: Color) {
        let (x, y) = self.px(p);
        let w = text_width(text, 1);
        let mut lx = x as i64 + 6;
        if lx + w > self.img.width() as i64 - 2 {
            lx = x as i64 - 6 - w;
        }
        let mut ly = y as i64 - 14;
        if ly < 2 {
            ly = y as i64 + 6;
        }
        self.text_px(lx.max(2), ly, text, 1, c);
    }

    /// The workspace outline: outer boundary and obstacles, obstacles filled.
    pub fn workspace(&mut self, w: &Workspace, width: f64) {
        for ring in w.rings() {
            for k in 0..ring.len() {
                self.line(ring[k], ring[(k + 1) % ring.len()], width, BLACK);
            }
        }
    }

    /// Landmarks as red dots with their labels.
    pub fn landmarks(&mut self, pts: &[DVec2], labels: &[String]) {
        for (b, p) in pts.iter().enumerate() {
            self.disk(*p, 4.5, BLACK);
            self.disk(*p, 3.0, RED);
            if let Some(l) = labels.get(b) {
                self.label(*p, l, BLACK);
            }
        }
    }

    /// A title line above the drawing area.
    pub fn title(&mut self, text: &str) {
        let y = (self.margin as i64 - 12).max(1);
        self.text_px(self.margin as i64, y, text, 1, BLACK);
    }

    /// Saves as PNG (atomically: an interrupted run never leaves half a file).
    pub fn save(&self, path: &Path) -> Result<()> {
        save_png(&self.img, path)
    }

    /// A plain white board of `w` x `h` pixels whose "scene" is its own
    /// pixel grid (y up), for composing figures from parts with [`Canvas::blit`].
    pub fn blank(w: u32, h: u32) -> Canvas {
        Canvas {
            img: RgbImage::from_pixel(w.max(1), h.max(1), Rgb(WHITE)),
            origin: DVec2::ZERO,
            scale: 1.0,
            margin: 0,
            height: h,
        }
    }

    pub fn width(&self) -> u32 {
        self.img.width()
    }

    /// Copies `src` with its top-left corner at pixel (x, y).
    pub fn blit(&mut self, src: &RgbImage, x: i64, y: i64) {
        for (sx, sy, p) in src.enumerate_pixels() {
            self.put(x + sx as i64, y + sy as i64, p.0);
        }
    }

    /// Paints every pixel of the drawing area whose centre lies in a grid
    /// cell with `colour(cell index i * nx + j)` (`None` leaves it white).
    /// Parallel over pixel rows.
    pub fn raster_cells<F>(&mut self, grid: &Grid, colour: F)
    where
        F: Fn(usize) -> Option<Color> + Sync,
    {
        let (w, m, hgt) = (self.img.width() as usize, self.margin as usize, self.height);
        let (origin, scale) = (self.origin, self.scale);
        let buf: &mut [u8] = &mut self.img;
        buf.par_chunks_mut(w * 3)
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
                        row[px * 3..px * 3 + 3].copy_from_slice(&c);
                    }
                }
            });
    }

    /// An unfilled rectangle between two pixel corners.
    pub fn rect_px(&mut self, x0: i64, y0: i64, x1: i64, y1: i64, c: Color) {
        for x in x0..=x1 {
            self.put(x, y0, c);
            self.put(x, y1, c);
        }
        for y in y0..=y1 {
            self.put(x0, y, c);
            self.put(x1, y, c);
        }
    }

    /// A filled rectangle between two pixel corners (inclusive).
    pub fn fill_px(&mut self, x0: i64, y0: i64, x1: i64, y1: i64, c: Color) {
        for y in y0..=y1 {
            for x in x0..=x1 {
                self.put(x, y, c);
            }
        }
    }

    /// A colour key entry: a swatch with a black frame and text beside it.
    /// Returns the height used.
    pub fn swatch(&mut self, x: i64, y: i64, c: Color, text: &str) -> i64 {
        self.fill_px(x, y, x + 13, y + 11, c);
        self.rect_px(x, y, x + 13, y + 11, DARK_GREY);
        self.text_px(x + 20, y + 2, text, 1, BLACK);
        16
    }

    /// An arrow from pixel `from` in direction `angle` (scene convention:
    /// counter-clockwise from +x, north up), `len` pixels long.
    pub fn arrow_px(&mut self, from: (f64, f64), angle: f64, len: f64, width: f64, c: Color) {
        let (dx, dy) = (angle.cos(), -angle.sin());
        let tip = (from.0 + dx * len, from.1 + dy * len);
        self.line_px(from, tip, width, c);
        let head = (len * 0.3).max(5.0);
        for side in [-1.0, 1.0] {
            let a = angle + std::f64::consts::PI + side * 0.45;
            let end = (tip.0 + a.cos() * head, tip.1 - a.sin() * head);
            self.line_px(tip, end, width, c);
        }
    }

    /// A small compass-like inset: a circle with the sensor direction as an
    /// arrow and the edges of the field of view, centred at a pixel.
    pub fn sensor_inset(&mut self, centre: (f64, f64), radius: f64, theta: f64, fov: f64) {
        let steps = (radius * 8.0) as usize;
        for s in 0..steps {
            let a = s as f64 / steps as f64 * std::f64::consts::TAU;
            let p = (centre.0 + a.cos() * radius, centre.1 - a.sin() * radius);
            self.put(p.0.round() as i64, p.1.round() as i64, DARK_GREY);
        }
        if fov < std::f64::consts::TAU - 1e-9 {
            for side in [-0.5, 0.5] {
                let a = theta + side * fov;
                let end = (centre.0 + a.cos() * radius, centre.1 - a.sin() * radius);
                self.line_px(centre, end, 1.0, DARK_GREY);
            }
        }
        self.arrow_px(centre, theta, radius * 0.95, 2.0, BLUE);
    }
}

/// Width in pixels of `text` in the 8x8 font at `size`.
pub fn text_width(text: &str, size: i64) -> i64 {
    text.chars().count() as i64 * 8 * size
}

/// PNG bytes of an image (fast compression: pictures are large and flat).
pub fn encode_png(img: &RgbImage) -> Result<Vec<u8>> {
    use image::ImageEncoder;
    use image::codecs::png::{CompressionType, FilterType, PngEncoder};
    let mut out = Vec::new();
    PngEncoder::new_with_quality(&mut out, CompressionType::Fast, FilterType::Adaptive)
        .write_image(
            img.as_raw(),
            img.width(),
            img.height(),
            image::ExtendedColorType::Rgb8,
        )
        .map_err(|e| Error::Io {
            path: std::path::PathBuf::from("<png>"),
            action: "cannot encode picture",
            source: std::io::Error::other(e.to_string()),
        })?;
    Ok(out)
}

/// Saves an image as PNG, atomically, with the path in the error.
pub fn save_png(img: &RgbImage, path: &Path) -> Result<()> {
    let bytes = encode_png(img).map_err(|e| match e {
        Error::Io { action, source, .. } => Error::Io {
            path: path.to_path_buf(),
            action,
            source,
        },
        e => e,
    })?;
    super::atomic_write(path, &bytes)
}

/// A colour darkened (f < 1) or kept (f = 1).
pub fn shade(c: Color, f: f64) -> Color {
    [
        (c[0] as f64 * f).round().clamp(0.0, 255.0) as u8,
        (c[1] as f64 * f).round().clamp(0.0, 255.0) as u8,
        (c[2] as f64 * f).round().clamp(0.0, 255.0) as u8,
    ]
}

/// A distinct colour for index `n` (golden-angle hues, bright).
pub fn palette(n: usize) -> Color {
    let h = (n as f64 * 137.507_764) % 360.0;
    hsv(h, 0.65, 0.92)
}

/// HSV (h in degrees) to RGB.
pub fn hsv(h: f64, s: f64, v: f64) -> Color {
    let c = v * s;
    let x = c * (1.0 - ((h / 60.0) % 2.0 - 1.0).abs());
    let m = v - c;
    let (r, g, b) = match (h / 60.0) as u32 {
        0 => (c, x, 0.0),
        1 => (x, c, 0.0),
        2 => (0.0, c, x),
        3 => (0.0, x, c),
        4 => (x, 0.0, c),
        _ => (c, 0.0, x),
    };
    [
        ((r + m) * 255.0) as u8,
        ((g + m) * 255.0) as u8,
        ((b + m) * 255.0) as u8,
    ]
}

/// A white-to-colour ramp for t in [0, 1] (viridis-like, readable in grey).
pub fn ramp(t: f64) -> Color {
    let t = t.clamp(0.0, 1.0);
    let stops: [[f64; 3]; 5] = [
        [68.0, 1.0, 84.0],
        [59.0, 82.0, 139.0],
        [33.0, 145.0, 140.0],
        [94.0, 201.0, 98.0],
        [253.0, 231.0, 37.0],
    ];
    let x = t * 4.0;
    let k = (x.floor() as usize).min(3);
    let f = x - k as f64;
    let mut c = [0u8; 3];
    for d in 0..3 {
        c[d] = (stops[k][d] + (stops[k + 1][d] - stops[k][d]) * f) as u8;
    }
    c
}
