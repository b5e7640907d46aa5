//! Regions of interest as mask images (issue 11): a mask in the map's frame
//! selects the same cells and gives the same `roi` objective as the
//! polygon it was painted from, equals a direct count, every bad mask is
//! refused with its field named, a scene with one round-trips, and the
//! placement picture draws a region only where it is.

use crate::common::maps::p5_flat;
use glam::DVec2;
use locspace::optimize::score::evaluator::roi_cells;
use locspace::optimize::{Evaluator, Objective};
use locspace::render::canvas::Canvas;
use locspace::scene::{RoiShape, parse_scene};
use locspace::{BackendChoice, Engine, Scene, SceneOverrides};
use std::path::{Path, PathBuf};

const MAPS: &str = concat!(env!("CARGO_MANIFEST_DIR"), "/scenes/maps");
/// The shipped warehouse map: 600 x 300 pixels of 0.05 m, origin [-1, -0.5].
const W: usize = 600;
const H: usize = 300;
const RES: f64 = 0.05;
const ORIGIN: DVec2 = DVec2::new(-1.0, -0.5);

/// An L-shaped region on pixel edges, over racks and aisles of the
/// warehouse (some of it outside W).
const L_SHAPE: [[f64; 2]; 6] = [
    [2.05, 1.05],
    [8.05, 1.05],
    [8.05, 4.05],
    [5.05, 4.05],
    [5.05, 6.05],
    [2.05, 6.05],
];

/// A temporary folder with a copy of the warehouse YAML that names the
/// shipped image by its absolute path.
fn folder() -> tempfile::TempDir {
    let dir = tempfile::tempdir().unwrap();
    let yaml = std::fs::read_to_string(Path::new(MAPS).join("warehouse.yaml")).unwrap();
    let pgm = Path::new(MAPS).join("warehouse.pgm");
    let yaml = yaml.replace("image: warehouse.pgm", &format!("image: {}", pgm.display()));
    std::fs::write(dir.path().join("warehouse.yaml"), yaml).unwrap();
    dir
}

/// A warehouse scene in `dir` (a coarse grid, a few landmarks) with the
/// `[[roi]]` entries `roi`; written as scene.toml and loaded.
fn scene_text(roi: &str) -> String {
    format!(
        r#"name = "warehouse with a region"
[workspace]
map = "warehouse.yaml"
[sensor]
range = 8.0
fov_deg = 180.0
min_landmarks = 2
[grid]
cell_size = 0.2
theta_step_deg = 15.0
[[landmarks]]
x = 3.0
y = 3.45
[[landmarks]]
x = 1.7
y = 7.0
[[landmarks]]
x = 15.0
y = 6.05
{roi}"#
    )
}

fn write_scene(dir: &Path, roi: &str) -> PathBuf {
    let path = dir.join("scene.toml");
    std::fs::write(&path, scene_text(roi)).unwrap();
    path
}

fn load(dir: &Path, roi: &str) -> locspace::Result<Scene> {
    Scene::load(&write_scene(dir, roi), &SceneOverrides::default())
}

fn polygon_toml(p: &[[f64; 2]]) -> String {
    let v: Vec<String> = p
        .iter()
        .map(|q| format!("[{:?}, {:?}]", q[0], q[1]))
        .collect();
    format!("[{}]", v.join(", "))
}

/// The centre of map pixel (row, column), row 0 at the top.
fn centre(r: usize, c: usize) -> DVec2 {
    ORIGIN + RES * DVec2::new(c as f64 + 0.5, (H - 1 - r) as f64 + 0.5)
}

/// A grey PGM of the map's size: 255 where `keep(pixel centre)`, else 0.
fn write_mask(path: &Path, w: usize, h: usize, keep: impl Fn(DVec2) -> bool) {
    let px: Vec<u8> = (0..w * h)
        .map(|k| if keep(centre(k / w, k % w)) { 255 } else { 0 })
        .collect();
    std::fs::write(path, p5_flat(w, h, &px)).unwrap();
}

fn ring() -> Vec<DVec2> {
    L_SHAPE.iter().map(|p| DVec2::new(p[0], p[1])).collect()
}

#[test]
fn a_mask_painted_from_a_polygon_selects_the_same_cells_and_objective() {
    let dir = folder();
    let ring = ring();
    write_mask(&dir.path().join("dock.pgm"), W, H, |p| {
        locspace::geometry::inside_ring(&ring, p)
    });
    let poly = load(
        dir.path(),
        &format!("[[roi]]\npolygon = {}\n", polygon_toml(&L_SHAPE)),
    )
    .unwrap();
    let mask = load(
        dir.path(),
        "[[roi]]\nmask = \"dock.pgm\"\nname = \"dock\"\n",
    )
    .unwrap();
    assert!(matches!(mask.roi[0].shape, RoiShape::Mask(_)));
    let engine = Engine::new(&poly, BackendChoice::Cpu, None).unwrap();
    let g = *engine.grid();
    // No cell centre on the polygon's boundary, where the polygon (closed)
    // and the mask (a point on a pixel edge belongs to the pixel above and
    // right of it) may differ.
    for i in 0..g.ny {
        for j in 0..g.nx {
            let c = g.cell_center(i, j);
            for k in 0..ring.len() {
                let (a, b) = (ring[k], ring[(k + 1) % ring.len()]);
                let t = ((c - a).dot(b - a) / (b - a).length_squared()).clamp(0.0, 1.0);
                let on = (a + t * (b - a) - c).length() < 1e-9;
                assert!(!on, "cell centre {c} on the polygon: move it");
            }
        }
    }
    let cp = roi_cells(&g, &poly.workspace, &poly.roi);
    let cm = roi_cells(&g, &mask.workspace, &mask.roi);
    assert!(cp.len() > 100, "{} cells", cp.len());
    assert_eq!(cp, cm);
    let engine_m = Engine::new(&mask, BackendChoice::Cpu, None).unwrap();
    let mut ev_p = Evaluator::new(&engine, Objective::Roi, None)
        .with_roi(&poly.roi)
        .unwrap();
    let mut ev_m = Evaluator::new(&engine_m, Objective::Roi, None)
        .with_roi(&mask.roi)
        .unwrap();
    for pos in [
        poly.landmark_positions(),
        vec![DVec2::new(3.0, 3.45), DVec2::new(6.0, 2.0)],
    ] {
        let fp = ev_p.evaluate(&pos).unwrap().fitness;
        let fm = ev_m.evaluate(&pos).unwrap().fitness;
        assert!(fp.roi_fraction.unwrap() > 0.0);
        assert_eq!(fp.value, fm.value);
        assert_eq!(fp.roi_fraction, fm.roi_fraction);
    }
}

#[test]
fn the_roi_objective_on_a_mask_equals_a_direct_count() {
    let dir = folder();
    // A ragged mask: a disc and a checkerboard strip, drawn as a PNG with
    // colour and transparency (grey >= 128 and opaque matters).
    let disc = |p: DVec2| (p - DVec2::new(4.0, 5.0)).length() < 2.3;
    let strip = |p: DVec2, r: usize, c: usize| {
        p.x > 10.0 && p.x < 14.0 && (r / 6 + c / 6).is_multiple_of(2)
    };
    let mut img = image::RgbaImage::new(W as u32, H as u32);
    for (c, r, px) in img.enumerate_pixels_mut() {
        let (r, c) = (r as usize, c as usize);
        let p = centre(r, c);
        *px = if disc(p) {
            image::Rgba([255, 200, 100, 255]) // grey 185: matters
        } else if strip(p, r, c) {
            image::Rgba([255, 255, 255, 255])
        } else if p.x > 14.0 && p.x < 16.0 {
            image::Rgba([255, 255, 255, 0]) // white but transparent
        } else {
            image::Rgba([100, 100, 150, 255]) // grey 117: does not
        };
    }
    img.save(dir.path().join("ragged.png")).unwrap();
    let s = load(dir.path(), "[[roi]]\nmask = \"ragged.png\"\n").unwrap();
    let engine = Engine::new(&s, BackendChoice::Cpu, None).unwrap();
    let g = *engine.grid();
    let mut ev = Evaluator::new(&engine, Objective::Roi, None)
        .with_roi(&s.roi)
        .unwrap();
    let pos = s.landmark_positions();
    let build = engine.build(&pos, None).unwrap();
    let (mut inside, mut hit) = (0u64, 0u64);
    for i in 0..g.ny {
        for j in 0..g.nx {
            let c = g.cell_center(i, j);
            let u = (c - ORIGIN) / RES;
            let (col, row) = (u.x.floor() as usize, H - 1 - u.y.floor() as usize);
            if !(s.workspace.contains(c) && (disc(centre(row, col)) || strip(c, row, col))) {
                continue;
            }
            for k in 0..g.layers {
                inside += 1;
                hit += build.localizable[k * g.cells() + i * g.nx + j] as u64;
            }
        }
    }
    assert!(inside > 0 && hit > 0, "{hit} of {inside}");
    let f = ev.evaluate(&pos).unwrap().fitness;
    let want = hit as f64 / inside as f64;
    assert!(
        (f.roi_fraction.unwrap() - want).abs() < 1e-12,
        "{:?} vs {want}",
        f.roi_fraction
    );
    assert!((f.value - build.measures.k_factor * want).abs() < 1e-12);
}

/// The refusal of `roi` in the warehouse scene, with its field checked.
fn refused(dir: &Path, roi: &str, field: &str) -> String {
    let e = load(dir, roi).expect_err("a bad mask was accepted");
    let msg = e.to_string();
    assert!(e.is_bad_input(), "{msg}");
    assert!(msg.contains(field), "no {field} in: {msg}");
    assert!(msg.contains("scene.toml"), "no file in: {msg}");
    msg
}

#[test]
fn bad_masks_are_refused_with_their_field() {
    let dir = folder();
    let d = dir.path();
    let m = refused(d, "[[roi]]\nmask = \"nowhere.png\"\n", "roi[0].mask");
    assert!(m.contains("nowhere.png") && m.contains("600 x 300"), "{m}");
    std::fs::write(d.join("junk.png"), b"not an image").unwrap();
    let m = refused(d, "[[roi]]\nmask = \"junk.png\"\n", "roi[0].mask");
    assert!(m.contains("junk.png") && m.contains("PNG or PGM"), "{m}");
    write_mask(&d.join("small.pgm"), 300, 150, |_| true);
    let m = refused(
        d,
        "[[roi]]\npolygon = [[0, 0], [1, 0], [1, 1]]\n[[roi]]\nmask = \"small.pgm\"\n",
        "roi[1].mask",
    );
    assert!(m.contains("300 x 150") && m.contains("600 x 300"), "{m}");
    write_mask(&d.join("black.pgm"), W, H, |_| false);
    let m = refused(d, "[[roi]]\nmask = \"black.pgm\"\n", "roi[0].mask");
    assert!(
        m.contains("no pixel that matters inside the workspace"),
        "{m}"
    );
    // White only outside the map's free region taken (the unknown border
    // and beyond the outer walls).
    write_mask(&d.join("outside.pgm"), W, H, |p| p.x < -0.8);
    let m = refused(d, "[[roi]]\nmask = \"outside.pgm\"\n", "roi[0].mask");
    assert!(m.contains("no pixel that matters"), "{m}");
    write_mask(&d.join("ok.pgm"), W, H, |_| true);
    let m = refused(
        d,
        "[[roi]]\npolygon = [[0, 0], [1, 0], [1, 1]]\nmask = \"ok.pgm\"\n",
        "roi[0].mask",
    );
    assert!(m.contains("both polygon and mask"), "{m}");
    let m = refused(d, "[[roi]]\nname = \"dock\"\n", "roi[0]");
    assert!(m.contains("neither polygon nor mask"), "{m}");
    load(d, "[[roi]]\nmask = \"ok.pgm\"\n").unwrap();
}

#[test]
fn a_scene_with_a_mask_round_trips() {
    let dir = folder();
    write_mask(&dir.path().join("dock.pgm"), W, H, |p| p.x < 6.0);
    let s = load(
        dir.path(),
        "[[roi]]\nmask = \"dock.pgm\"\nname = \"dock\"\n[[roi]]\npolygon = [[10, 2], [12, 2], [12, 4]]\n",
    )
    .unwrap();
    let text = s.to_toml();
    assert!(text.contains("dock.pgm"), "{text}");
    // Read from elsewhere: the mask is named by the path it was found at.
    let other = tempfile::tempdir().unwrap();
    let path = other.path().join("copy.toml");
    std::fs::write(&path, &text).unwrap();
    let back = Scene::load(&path, &SceneOverrides::default()).unwrap();
    assert_eq!(back.roi, s.roi);
    assert_eq!(back.to_toml(), s.to_toml());
}

/// Pixels of the picture that differ between `a` and `b` within the first
/// `w` columns (the map; the key beside it lists the regions).
fn differing(a: &Canvas, b: &Canvas, w: u32) -> Vec<(u32, u32)> {
    let h = a.img_height().min(b.img_height());
    let mut v = Vec::new();
    for y in 0..h {
        for x in 0..w {
            if a.get(x, y) != b.get(x, y) {
                v.push((x, y));
            }
        }
    }
    v
}

#[test]
fn the_placement_picture_draws_a_region_only_where_it_is() {
    let text = r#"name = "room"
[workspace]
outer = [[0, 0], [10, 0], [10, 8], [0, 8]]
[sensor]
range = "inf"
fov_deg = 120
min_landmarks = 2
[grid]
resolution = 40
theta_step_deg = 30
[[landmarks]]
x = 0.0
y = 4.0
[[landmarks]]
x = 10.0
y = 4.0
[[roi]]
polygon = [[2, 1], [5, 1], [5, 3], [2, 3]]
"#;
    let with = parse_scene(text, "<room>", &SceneOverrides::default()).unwrap();
    let mut without = with.clone();
    without.roi.clear();
    let engine = Engine::new(&with, BackendChoice::Cpu, None).unwrap();
    let build = engine.build(&with.landmark_positions(), None).unwrap();
    let a = locspace::render::placement::placement(&with, &build, "t", None, None);
    let b = locspace::render::placement::placement(&without, &build, "t", None, None);
    // The map canvas as placement() lays it out: 560 pixels across, a
    // 24-pixel margin, under a title with no subtitle.
    let (lo, hi) = with.workspace.bbox();
    let map = Canvas::new(lo, hi, 560, 24);
    let top = locspace::render::layout::figure_top(0) as f64;
    let (x0, y1) = map.px(DVec2::new(2.0, 1.0));
    let (x1, y0) = map.px(DVec2::new(5.0, 3.0));
    let diff = differing(&a, &b, map.width());
    assert!(diff.len() > 500, "{} pixels drawn", diff.len());
    let slack = 4.0;
    for &(x, y) in &diff {
        let (x, y) = (x as f64 + 0.5, y as f64 + 0.5 - top);
        assert!(
            x > x0 - slack && x < x1 + slack && y > y0 - slack && y < y1 + slack,
            "pixel ({x}, {y}) drawn outside the region [{x0}, {x1}] x [{y0}, {y1}]"
        );
    }
    // The outline's colour is there, and the key says what it is.
    let magenta = diff
        .iter()
        .filter(|&&(x, y)| a.get(x, y) == [225, 0, 140])
        .count();
    assert!(magenta > 100, "{magenta} outline pixels");
    // With a route, the route is drawn between its poses.
    let route = [[1.0, 1.0, 0.0], [9.0, 1.0, 90.0], [9.0, 7.0, 180.0]];
    let c = locspace::render::placement::placement(&without, &build, "t", None, Some(&route));
    let drawn = differing(&c, &b, map.width());
    assert!(drawn.len() > 500, "{} route pixels", drawn.len());
}
