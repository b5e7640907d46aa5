//! The 30 x 50 m warehouse of the map scale bench, made in code: 620 x
//! 1020 pixels at 0.05 m (racks in rows with 3 m aisles, pillars, rough
//! wall faces, speckle noise, so its exact outline has thousands of edges)
//! with 100 landmarks on rack faces and walls. Deterministic. Used by
//! `examples/map_scale.rs` (through `#[path]`) and tests/all/html_report.rs.

use locspace::optimize::Rng;
use std::path::{Path, PathBuf};

/// Metres per pixel, the map's size in pixels, and its origin.
pub const RES: f64 = 0.05;
pub const W: usize = 620;
pub const H: usize = 1020;
pub const ORIGIN: [f64; 2] = [-0.5, -0.5];
const FREE: u8 = 254;
const OCCUPIED: u8 = 0;
const UNKNOWN: u8 = 205;

struct Map(Vec<u8>);

impl Map {
    fn px(v: f64, o: f64) -> usize {
        (((v - o) / RES).round().max(0.0) as usize).min(W.max(H))
    }

    fn rect(&mut self, x0: f64, y0: f64, x1: f64, y1: f64, v: u8) {
        let (c0, c1) = (Self::px(x0, ORIGIN[0]), Self::px(x1, ORIGIN[0]).min(W));
        let (r0, r1) = (Self::px(y0, ORIGIN[1]), Self::px(y1, ORIGIN[1]).min(H));
        for y in r0..r1 {
            for x in c0..c1 {
                self.0[y * W + x] = v;
            }
        }
    }
}

/// Racks 1 m deep in two columns, a row every 4 m: (x0, y0, x1, y1).
fn racks() -> Vec<[f64; 4]> {
    let mut v = Vec::new();
    for r in 0..11 {
        let y = 3.0 + 4.0 * r as f64;
        v.push([2.0, y, 13.0, y + 1.0]);
        v.push([16.5, y, 28.0, y + 1.0]);
    }
    v
}

/// 100 landmarks: two on each long face of every rack (88), twelve on the
/// hall's walls.
pub fn landmarks() -> Vec<[f64; 2]> {
    let mut v = Vec::new();
    for [x0, y0, x1, y1] in racks() {
        for f in [0.25, 0.75] {
            let x = ((x0 + (x1 - x0) * f) / RES).round() * RES;
            v.push([x, y0]);
            v.push([x, y1]);
        }
    }
    for k in 0..6 {
        let y = 4.0 + 8.0 * k as f64 + 1.5;
        v.push([0.0, y]);
        v.push([30.0, y]);
    }
    v
}

fn near(lms: &[[f64; 2]], x: usize, y: usize) -> bool {
    let p = [
        ORIGIN[0] + (x as f64 + 0.5) * RES,
        ORIGIN[1] + (y as f64 + 0.5) * RES,
    ];
    lms.iter().any(|l| (p[0] - l[0]).hypot(p[1] - l[1]) < 0.25)
}

fn draw() -> Map {
    let mut m = Map(vec![UNKNOWN; W * H]);
    m.rect(-0.2, -0.2, 30.2, 50.2, OCCUPIED);
    m.rect(0.0, 0.0, 30.0, 50.0, FREE);
    for [x0, y0, x1, y1] in racks() {
        m.rect(x0, y0, x1, y1, OCCUPIED);
        m.rect(x0 + 0.1, y0 + 0.1, x1 - 0.1, y1 - 0.1, UNKNOWN);
    }
    for k in 0..6 {
        let y = 1.0 + 8.0 * k as f64;
        for x in [14.75, 29.0] {
            m.rect(x - 0.2, y - 0.2, x + 0.2, y + 0.2, OCCUPIED);
        }
    }
    let lms = landmarks();
    let mut rng = Rng::new(7);
    let snapshot = m.0.clone();
    let at = |x: usize, y: usize| snapshot[y * W + x];
    for y in 1..H - 1 {
        for x in 1..W - 1 {
            if at(x, y) != FREE || near(&lms, x, y) {
                continue;
            }
            let by_wall = [(1i64, 0i64), (0, 1), (-1, 0), (0, -1), (1, 1), (-1, -1)]
                .iter()
                .any(|&(dx, dy)| {
                    at((x as i64 + dx) as usize, (y as i64 + dy) as usize) == OCCUPIED
                });
            if by_wall && rng.below(40) == 0 {
                m.0[y * W + x] = OCCUPIED;
            }
        }
    }
    for k in 0..600 {
        let (x, y) = (1 + rng.below(W - 2), 1 + rng.below(H - 2));
        if m.0[y * W + x] == FREE && !near(&lms, x, y) {
            m.0[y * W + x] = if k % 4 == 0 { UNKNOWN } else { OCCUPIED };
        }
    }
    m
}

/// Writes big.pgm, big.yaml and big.toml (named `name`, the grid's cells
/// `cell_size`, the outline simplified within `simplify` when given, the
/// landmarks of [`landmarks`]) into `dir`; returns the scene's path.
pub fn write(
    dir: &Path,
    name: &str,
    cell_size: f64,
    simplify: Option<f64>,
) -> std::io::Result<PathBuf> {
    std::fs::create_dir_all(dir)?;
    let m = draw();
    let mut top_first = Vec::with_capacity(W * H);
    for y in (0..H).rev() {
        top_first.extend_from_slice(&m.0[y * W..(y + 1) * W]);
    }
    let pgm = locspace::output::pgm(W, H, &top_first).map_err(std::io::Error::other)?;
    std::fs::write(dir.join("big.pgm"), pgm)?;
    std::fs::write(
        dir.join("big.yaml"),
        format!(
            "image: big.pgm\nresolution: {RES}\norigin: [{:?}, {:?}, 0.0]\nnegate: 0\noccupied_thresh: 0.65\nfree_thresh: 0.196\n",
            ORIGIN[0], ORIGIN[1]
        ),
    )?;
    let mut toml = format!("name = \"{name}\"\n[workspace]\nmap = \"big.yaml\"\n");
    if let Some(s) = simplify {
        toml.push_str(&format!("simplify = {s:?}\n"));
    }
    toml.push_str(&format!("[sensor]\nrange = 10.0\nfov_deg = 180.0\nmin_landmarks = 2\n[grid]\ncell_size = {cell_size:?}\ntheta_step_deg = 5.0\n"));
    for [x, y] in landmarks() {
        toml.push_str(&format!("[[landmarks]]\nx = {x:?}\ny = {y:?}\n"));
    }
    let path = dir.join("big.toml");
    std::fs::write(&path, toml)?;
    Ok(path)
}
