//! Shared support of the map tests: random occupancy maps, binary PGM
//! images, and a workspace written back as scene rings.

use super::Rng;
use glam::DVec2;
use locspace::geometry::Workspace;

/// A binary PGM (P5) of `w` x `h` grey values, rows top first (the
/// library's writer, `image`'s PNM encoder).
pub fn p5_flat(w: usize, h: usize, px: &[u8]) -> Vec<u8> {
    assert_eq!(px.len(), w * h, "{w} x {h} pixels");
    locspace::output::pgm(w, h, px).unwrap()
}

/// A random map of `w` x `h` pixels: obstacles of density `density`, with
/// diagonal pairs added so that pinches are common.
pub fn random_map(seed: u64, w: usize, h: usize, density: f64) -> Vec<u8> {
    let mut r = Rng::new(seed);
    let mut v = vec![254u8; w * h];
    for p in v.iter_mut() {
        if r.f64() < density {
            *p = if r.below(5) == 0 { 205 } else { 0 };
        }
    }
    for _ in 0..(w * h / 12) {
        let (x, y) = (r.below(w - 1), r.below(h - 1));
        v[y * w + x] = 0;
        v[(y + 1) * w + x + 1] = 0;
        v[y * w + x + 1] = 254;
        v[(y + 1) * w + x] = 254;
    }
    v
}

/// The rings of a workspace as a scene file's `[workspace]`.
pub fn rings_toml(ws: &Workspace) -> String {
    let ring = |r: &[DVec2]| {
        let v: Vec<String> = r
            .iter()
            .map(|p| format!("[{:?}, {:?}]", p.x, p.y))
            .collect();
        format!("[{}]", v.join(", "))
    };
    let holes: Vec<String> = ws.holes.iter().map(|h| ring(h)).collect();
    format!(
        "[workspace]\nouter = {}\nholes = [{}]\n",
        ring(&ws.outer),
        holes.join(", ")
    )
}

/// The centre, in the map frame of the tests' YAML (resolution 0.5, origin
/// [1, -2]), of pixel `k` (row-major, row 0 at the top) of a `w` x `h` map.
pub fn pixel_centre(k: usize, w: usize, h: usize) -> DVec2 {
    let (row, c) = (k / w, k % w);
    DVec2::new(
        1.0 + (c as f64 + 0.5) * 0.5,
        -2.0 + ((h - 1 - row) as f64 + 0.5) * 0.5,
    )
}
