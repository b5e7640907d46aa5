//! A nav2-style occupancy-grid map of a 30 x 50 m warehouse (issue 29's
//! case), made in code rather than shipped: 500 x 300 pixels at 0.1 m,
//! outer walls, six rooms along the north wall with one door each, four
//! rows of racks, pillars. Deterministic. Used by tests/all/target.rs and by
//! `examples/make_big_warehouse.rs` (which writes it to a folder).

use std::path::{Path, PathBuf};

/// Metres per pixel, and the map's size in pixels (50 x 30 m).
pub const RES: f64 = 0.1;
pub const W: usize = 500;
pub const H: usize = 300;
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
}

/// The map's pixels, top row first (as a PGM holds them).
pub fn pixels() -> Vec<u8> {
    let mut m = Map(vec![FREE; W * H]);
    let (w, h) = (W as f64 * RES, H as f64 * RES);
    // Outer walls, 0.2 m thick.
    m.rect(0.0, 0.0, w, 0.2, OCCUPIED);
    m.rect(0.0, h - 0.2, w, h, OCCUPIED);
    m.rect(0.0, 0.0, 0.2, h, OCCUPIED);
    m.rect(w - 0.2, 0.0, w, h, OCCUPIED);
    // Six rooms along the north wall, 8 m wide and 7 m deep, a 1.2 m door
    // in each south wall.
    let y0 = h - 7.0;
    m.rect(0.0, y0, w, y0 + 0.2, OCCUPIED);
    for k in 1..6 {
        let x = k as f64 * w / 6.0;
        m.rect(x - 0.1, y0, x + 0.1, h, OCCUPIED);
    }
    for k in 0..6 {
        let x = k as f64 * w / 6.0 + 3.0 + (k % 3) as f64;
        m.rect(x, y0, x + 1.2, y0 + 0.2, FREE);
    }
    // Four rows of racks, 1 m deep, with cross aisles.
    for r in 0..4 {
        let y = 3.0 + r as f64 * 4.5;
        for b in 0..3 {
            let x = 4.0 + b as f64 * 15.0;
            m.rect(x, y, x + 12.0, y + 1.0, OCCUPIED);
        }
    }
    // Pillars every 10 m along the hall's middle.
    for k in 1..5 {
        let x = k as f64 * 10.0;
        m.rect(x - 0.2, 20.8, x + 0.2, 21.2, OCCUPIED);
    }
    let mut top_first = Vec::with_capacity(W * H);
    for row in (0..H).rev() {
        top_first.extend_from_slice(&m.0[row * W..(row + 1) * W]);
    }
    top_first
}

/// Writes `big_warehouse.yaml` and `.pgm` into `dir`; returns the YAML's
/// path.
pub fn write(dir: &Path) -> std::io::Result<PathBuf> {
    std::fs::create_dir_all(dir)?;
    let pgm = locspace::output::pgm(W, H, &pixels()).map_err(std::io::Error::other)?;
    std::fs::write(dir.join("big_warehouse.pgm"), pgm)?;
    let yaml = dir.join("big_warehouse.yaml");
    std::fs::write(
        &yaml,
        "image: big_warehouse.pgm\nresolution: 0.1\norigin: [0.0, 0.0, 0.0]\nnegate: 0\noccupied_thresh: 0.65\nfree_thresh: 0.196\nmode: trinary\n",
    )?;
    Ok(yaml)
}
