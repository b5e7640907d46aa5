//! A nav2-style occupancy-grid map of a 40 x 24 m depot (issue 42's
//! second real map), made in code rather than shipped: 400 x 240 pixels
//! at 0.1 m. Six dock doors recessed into the south wall, staging lanes of
//! pallet rows in front of them, an office block of two rooms and a
//! workshop along the north wall, pillars, and the south-west corner cut
//! by a wall at 30 degrees. The walls are not clean: every outer and room
//! wall pixel row has a one-pixel jag here and there, as a SLAM map's
//! walls do (a fixed pseudo-random pattern, so the map is deterministic).
//! Used by tests/all/target.rs and `examples/make_depot.rs` (which writes
//! it to a folder).

use std::path::{Path, PathBuf};

/// Metres per pixel, and the map's size in pixels (40 x 24 m).
pub const RES: f64 = 0.1;
pub const W: usize = 400;
pub const H: usize = 240;
const FREE: u8 = 254;
const OCCUPIED: u8 = 0;

/// The map, row 0 at the bottom while drawing (flipped when written).
struct Map(Vec<u8>);

impl Map {
    /// Fills the rectangle [x0, x1) x [y0, y1) in metres.
    fn rect(&mut self, x0: f64, y0: f64, x1: f64, y1: f64, v: u8) {
        let px = |m: f64, n: usize| ((m / RES).round().max(0.0) as usize).min(n);
        for y in px(y0, H)..px(y1, H) {
            for x in px(x0, W)..px(x1, W) {
                self.0[y * W + x] = v;
            }
        }
    }

    /// Everything on the left of the line from a to b (outside the depot).
    fn cut(&mut self, (ax, ay): (f64, f64), (bx, by): (f64, f64)) {
        let (dx, dy) = (bx - ax, by - ay);
        for y in 0..H {
            for x in 0..W {
                let (cx, cy) = ((x as f64 + 0.5) * RES, (y as f64 + 0.5) * RES);
                if dx * (cy - ay) - dy * (cx - ax) > 0.0 {
                    self.0[y * W + x] = OCCUPIED;
                }
            }
        }
    }

    /// One-pixel jags along the free side of walls: a free pixel with an
    /// occupied 4-neighbour turns occupied where a fixed hash says so.
    fn jag(&mut self) {
        let before = self.0.clone();
        for y in 1..H - 1 {
            for x in 1..W - 1 {
                let k = y * W + x;
                let touches = [k - 1, k + 1, k - W, k + W]
                    .iter()
                    .any(|&q| before[q] == OCCUPIED);
                let h = (x as u64 * 73_856_093) ^ (y as u64 * 19_349_663);
                if before[k] == FREE && touches && h % 97 < 4 {
                    self.0[k] = OCCUPIED;
                }
            }
        }
    }
}

/// The map's pixels, top row first (as a PGM holds them).
pub fn pixels() -> Vec<u8> {
    let mut m = Map(vec![FREE; W * H]);
    let (w, h) = (W as f64 * RES, H as f64 * RES);
    // Outer walls, 0.3 m thick; the south wall sits 1.5 m up, behind the
    // dock recesses.
    m.rect(0.0, h - 0.3, w, h, OCCUPIED);
    m.rect(0.0, 0.0, 0.3, h, OCCUPIED);
    m.rect(w - 0.3, 0.0, w, h, OCCUPIED);
    m.rect(0.0, 0.0, w, 1.5, OCCUPIED);
    // Six dock doors: 3 m wide recesses, 1.2 m deep, every 4.8 m.
    for k in 0..6 {
        let x = 11.0 + k as f64 * 4.8;
        m.rect(x, 0.3, x + 3.0, 1.5, FREE);
    }
    // The south-west corner cut by a wall at 30 degrees (from the west
    // wall at y = 7 down to the south wall).
    let a = (0.0, 1.5 + 5.5);
    let b = (5.5 / (30f64).to_radians().tan(), 1.5);
    m.cut(b, a);
    // Staging lanes: three rows of pallets (1.2 x 1.0 m, 0.4 m apart)
    // in front of the docks, 3 m lanes between the rows.
    for r in 0..3 {
        let y = 4.0 + r as f64 * 3.0;
        for k in 0..14 {
            let x = 10.0 + k as f64 * 1.6;
            if k % 5 != 4 {
                m.rect(x, y, x + 1.2, y + 1.0, OCCUPIED);
            }
        }
    }
    // Along the north wall: an office block of two rooms (7 x 6 m each,
    // 0.15 m walls, a 1 m door each) in the north-east corner, a workshop
    // (9 x 7 m, a 3 m roller door) in the north-west.
    let y0 = h - 6.0;
    m.rect(w - 14.0, y0, w, y0 + 0.15, OCCUPIED);
    m.rect(w - 14.0, y0, w - 13.85, h, OCCUPIED);
    m.rect(w - 7.075, y0, w - 6.925, h, OCCUPIED);
    m.rect(w - 12.0, y0, w - 11.0, y0 + 0.15, FREE);
    m.rect(w - 5.0, y0, w - 4.0, y0 + 0.15, FREE);
    let y1 = h - 7.0;
    m.rect(0.0, y1, 9.0, y1 + 0.15, OCCUPIED);
    m.rect(9.0, y1, 9.15, h, OCCUPIED);
    m.rect(3.0, y1, 6.0, y1 + 0.15, FREE);
    // Pillars, 0.4 m square, every 8 m across the open hall.
    for i in 1..5 {
        let (x, y) = (8.0 * i as f64, 13.5);
        m.rect(x - 0.2, y - 0.2, x + 0.2, y + 0.2, OCCUPIED);
    }
    m.jag();
    let mut top_first = Vec::with_capacity(W * H);
    for row in (0..H).rev() {
        top_first.extend_from_slice(&m.0[row * W..(row + 1) * W]);
    }
    top_first
}

/// Writes `depot.yaml` and `.pgm` into `dir`; returns the YAML's path.
pub fn write(dir: &Path) -> std::io::Result<PathBuf> {
    std::fs::create_dir_all(dir)?;
    let mut pgm = format!("P5\n{W} {H}\n255\n").into_bytes();
    pgm.extend(pixels());
    std::fs::write(dir.join("depot.pgm"), pgm)?;
    let yaml = dir.join("depot.yaml");
    std::fs::write(
        &yaml,
        "image: depot.pgm\nresolution: 0.1\norigin: [0.0, 0.0, 0.0]\nnegate: 0\noccupied_thresh: 0.65\nfree_thresh: 0.196\nmode: trinary\n",
    )?;
    Ok(yaml)
}
