//! The drawn geometry as an occupancy raster: a pixel is occupied when its
//! closed square comes within a stroke's widening (its flattening error,
//! half its drawn width and [`super::EPS_PIXELS`]) of one of the stroke's
//! chords, decided per pixel by the exact distance between the square and
//! the chord; every other pixel is free. Rows are visited only where the
//! chord's widened band passes, so the cost is the pixels along the
//! strokes, not the raster's.
//!
//! Owns the raster's frame (an origin on the resolution's lattice, row 0
//! at the top as in a map image) and the region point's check.

use super::entities::{Geometry, Stroke};
use crate::error::{Error, Result};
use crate::fmt::short;
use crate::map::{Pixel, Raster};
use glam::DVec2;

/// Bytes per pixel that reading a drawing needs at most (the raster, the
/// occupancy, and the map path's labels, region and outline flags).
const BYTES_PER_PIXEL: u64 = 12;

/// The raster's frame.
pub(super) struct Grid {
    /// The lower-left corner of the lower-left pixel, metres.
    pub origin: DVec2,
    pub res: f64,
    pub width: usize,
    pub height: usize,
}

impl Grid {
    /// The frame that holds every stroke with its widening, on the
    /// lattice of `res`; refused when it would not fit in memory.
    pub fn covering(
        strokes: &[Stroke],
        res: f64,
        eps: f64,
        invalid: &dyn Fn(&str, String) -> Error,
    ) -> Result<Grid> {
        let mut lo = DVec2::splat(f64::INFINITY);
        let mut hi = DVec2::splat(f64::NEG_INFINITY);
        for s in strokes {
            let w = DVec2::splat(s.widen + eps);
            for &p in &s.points {
                lo = lo.min(p - w);
                hi = hi.max(p + w);
            }
        }
        let origin = (lo / res).floor() * res;
        let cells = ((hi - origin) / res).ceil().max(DVec2::ONE);
        let limit = crate::memory::memory_limit_mib() << 20;
        let need = cells.x * cells.y * BYTES_PER_PIXEL as f64;
        if need.is_nan() || need > limit as f64 {
            return Err(invalid(
                "dxf_resolution",
                format!(
                    "the drawing's obstacles span {} x {} m: at {} m per pixel that is {} x {} pixels, about {} MiB to read, more than the {} MiB this process may use (75% of the memory available, or LOCSPACE_MAX_MEMORY_MIB); give a coarser dxf_resolution, or fewer layers",
                    short(hi.x - lo.x),
                    short(hi.y - lo.y),
                    short(res),
                    cells.x,
                    cells.y,
                    (need / (1u64 << 20) as f64).ceil(),
                    limit >> 20
                ),
            ));
        }
        Ok(Grid {
            origin,
            res,
            width: cells.x as usize,
            height: cells.y as usize,
        })
    }

    /// The occupancy raster of the strokes.
    pub fn rasterize(&self, strokes: &[Stroke], eps: f64) -> Raster {
        let mut occupied = vec![false; self.width * self.height];
        for s in strokes {
            let w = (s.widen + eps) / self.res;
            let px: Vec<DVec2> = s
                .points
                .iter()
                .map(|&p| (p - self.origin) / self.res)
                .collect();
            if px.len() == 1 {
                self.mark(px[0], px[0], w, &mut occupied);
            }
            for seg in px.windows(2) {
                self.mark(seg[0], seg[1], w, &mut occupied);
            }
        }
        Raster {
            width: self.width,
            height: self.height,
            pixels: occupied
                .into_iter()
                .map(|o| if o { Pixel::Occupied } else { Pixel::Free })
                .collect(),
            transparent: 0,
        }
    }

    /// Marks every pixel whose square is within `w` (pixel units) of the
    /// segment [a, b] (pixel units, from the origin).
    fn mark(&self, a: DVec2, b: DVec2, w: f64, occupied: &mut [bool]) {
        let last_row = self.height as f64 - 1.0;
        let last_col = self.width as f64 - 1.0;
        // One pixel of slack around every range: the exact test decides.
        let y0 = (a.y.min(b.y) - w - 1.0).floor().clamp(0.0, last_row) as usize;
        let y1 = (a.y.max(b.y) + w + 1.0).floor().clamp(0.0, last_row) as usize;
        for y in y0..=y1 {
            let Some((x_lo, x_hi)) = x_range(a, b, y as f64 - w, y as f64 + 1.0 + w) else {
                continue;
            };
            let c0 = (x_lo - w - 1.0).floor().clamp(0.0, last_col) as usize;
            let c1 = (x_hi + w + 1.0).floor().clamp(0.0, last_col) as usize;
            let row = self.height - 1 - y;
            for c in c0..=c1 {
                if !occupied[row * self.width + c] && square_distance(c as f64, y as f64, a, b) <= w
                {
                    occupied[row * self.width + c] = true;
                }
            }
        }
    }

    /// Refuses a region point that is off the raster or on an occupied
    /// pixel, naming the drawn entity nearest to it.
    pub fn check_region(
        &self,
        p: DVec2,
        raster: &Raster,
        geometry: &Geometry,
        invalid: &dyn Fn(&str, String) -> Error,
    ) -> Result<()> {
        let u = (p - self.origin) / self.res;
        let (w, h) = (self.width as f64, self.height as f64);
        let at = format!("[{}, {}]", short(p.x), short(p.y));
        if !(u.x >= 0.0 && u.y >= 0.0 && u.x < w && u.y < h) {
            let hi = self.origin + DVec2::new(w, h) * self.res;
            return Err(invalid(
                "region",
                format!(
                    "the region point {at} is outside the drawing's obstacles, which span x in [{}, {}] and y in [{}, {}] m; give a point of the floor inside them",
                    short(self.origin.x),
                    short(hi.x),
                    short(self.origin.y),
                    short(hi.y)
                ),
            ));
        }
        let (c, y) = (u.x.floor() as usize, u.y.floor() as usize);
        if raster.at(self.height - 1 - y, c) == Pixel::Free {
            return Ok(());
        }
        let nearest = geometry
            .strokes
            .iter()
            .map(|s| {
                let d = match s.points.as_slice() {
                    [q] => q.distance(p),
                    pts => pts
                        .windows(2)
                        .map(|s| super::curves::distance_to_segment(p, s[0], s[1]))
                        .fold(f64::INFINITY, f64::min),
                };
                (d - s.widen, s.source)
            })
            .min_by(|x, y| x.0.total_cmp(&y.0));
        let by = nearest.map_or(String::new(), |(d, k)| {
            format!(
                " (the nearest: {}, {} m away)",
                geometry.sources[k],
                short(d.max(0.0))
            )
        });
        Err(invalid(
            "region",
            format!(
                "the region point {at} lies on a drawn obstacle or within a pixel ({} m) of one{by}, where there is no free region; give a point of the floor, away from the drawn lines",
                short(self.res)
            ),
        ))
    }
}

/// The x extent of the part of segment [a, b] with y in [lo, hi], if any.
fn x_range(a: DVec2, b: DVec2, lo: f64, hi: f64) -> Option<(f64, f64)> {
    let d = b - a;
    let (t0, t1) = if d.y == 0.0 {
        if a.y < lo || a.y > hi {
            return None;
        }
        (0.0, 1.0)
    } else {
        let (s0, s1) = ((lo - a.y) / d.y, (hi - a.y) / d.y);
        let (s0, s1) = (s0.min(s1).max(0.0), s0.max(s1).min(1.0));
        if s0 > s1 {
            return None;
        }
        (s0, s1)
    };
    let (x0, x1) = (a.x + d.x * t0, a.x + d.x * t1);
    Some((x0.min(x1), x0.max(x1)))
}

/// The distance between the unit square [c, c + 1] x [y, y + 1] and the
/// segment [a, b]: 0 when they meet, else the least of the endpoints'
/// distances to the square and the corners' distances to the segment
/// (two disjoint convex polygons are closest at a vertex of one).
fn square_distance(c: f64, y: f64, a: DVec2, b: DVec2) -> f64 {
    let (lo, hi) = (DVec2::new(c, y), DVec2::new(c + 1.0, y + 1.0));
    if clips(a, b, lo, hi) {
        return 0.0;
    }
    let to_box = |p: DVec2| (p.clamp(lo, hi) - p).length();
    let corners = [lo, DVec2::new(hi.x, lo.y), hi, DVec2::new(lo.x, hi.y)];
    corners
        .iter()
        .map(|&q| super::curves::distance_to_segment(q, a, b))
        .fold(to_box(a).min(to_box(b)), f64::min)
}

/// Whether segment [a, b] meets the closed box [lo, hi] (Liang-Barsky).
fn clips(a: DVec2, b: DVec2, lo: DVec2, hi: DVec2) -> bool {
    let d = b - a;
    let (mut t0, mut t1) = (0.0f64, 1.0f64);
    for (p, q) in [
        (-d.x, a.x - lo.x),
        (d.x, hi.x - a.x),
        (-d.y, a.y - lo.y),
        (d.y, hi.y - a.y),
    ] {
        if p == 0.0 {
            if q < 0.0 {
                return false;
            }
        } else {
            let r = q / p;
            if p < 0.0 {
                t0 = t0.max(r);
            } else {
                t1 = t1.min(r);
            }
            if t0 > t1 {
                return false;
            }
        }
    }
    true
}

#[cfg(test)]
mod tests {
    use super::*;

    fn stroke(points: &[(f64, f64)], widen: f64) -> Stroke {
        Stroke {
            points: points.iter().map(|&(x, y)| DVec2::new(x, y)).collect(),
            widen,
            source: 0,
        }
    }

    /// Every pixel the segment passes within w of is occupied, and no
    /// other: checked against the distance of a fine sampling of each
    /// square (which can only overstate it).
    #[test]
    fn pixels_within_the_widening_are_occupied_and_no_others() {
        let s = [stroke(&[(0.13, 0.41), (1.77, 1.05), (1.2, 0.2)], 0.03)];
        let eps = 1e-4;
        let g = Grid::covering(&s, 0.1, eps, &|_, m| Error::Internal(m)).unwrap();
        let r = g.rasterize(&s, eps);
        let w = (0.03 + eps) / 0.1;
        let pts: Vec<DVec2> = s[0].points.iter().map(|&p| (p - g.origin) / 0.1).collect();
        for row in 0..g.height {
            for c in 0..g.width {
                let y = (g.height - 1 - row) as f64;
                let d = pts
                    .windows(2)
                    .map(|p| square_distance(c as f64, y, p[0], p[1]))
                    .fold(f64::INFINITY, f64::min);
                let occupied = r.at(row, c) == Pixel::Occupied;
                assert_eq!(occupied, d <= w, "pixel ({row}, {c}) at distance {d}");
                // The sampled distance never falls below the exact one.
                let sampled = (0..=20)
                    .flat_map(|i| {
                        (0..=20).map(move |j| {
                            DVec2::new(c as f64 + i as f64 / 20.0, y + j as f64 / 20.0)
                        })
                    })
                    .map(|q| {
                        pts.windows(2)
                            .map(|p| super::super::curves::distance_to_segment(q, p[0], p[1]))
                            .fold(f64::INFINITY, f64::min)
                    })
                    .fold(f64::INFINITY, f64::min);
                assert!(
                    sampled >= d - 1e-12 && sampled <= d + 0.08,
                    "{sampled} vs {d}"
                );
            }
        }
    }

    #[test]
    fn a_line_on_a_pixel_edge_occupies_both_sides() {
        let s = [stroke(&[(0.0, -1.0), (0.0, 1.0)], 0.0)];
        let g = Grid::covering(&s, 0.05, 1e-6, &|_, m| Error::Internal(m)).unwrap();
        let r = g.rasterize(&s, 1e-6);
        assert_eq!(g.origin.x, -0.05);
        let row = g.height / 2;
        assert_eq!(r.at(row, 0), Pixel::Occupied);
        assert_eq!(r.at(row, 1), Pixel::Occupied);
        assert_eq!(g.width, 2);
    }
}
