//! Pictures of map-based scenes: the map drawn under the results, the scale
//! bar, and label placement that never overlaps.

use glam::DVec2;
use locspace::engine::{BackendChoice, Engine};
use locspace::map::backdrop::{Backdrop, for_map};
use locspace::optimize::rng::Rng;
use locspace::render::canvas::{Canvas, Rect};
use locspace::render::labels::place_label;
use locspace::render::layers::Ctx;
use locspace::render::layout::{Legend, figure_top, scale_bar_metres, scale_legend};
use locspace::render::maps::{self, MAP_MARGIN, MAP_PIXELS};
use locspace::scene::{SceneOverrides, parse_scene};

const YAML: &str = "image: m.pgm\nresolution: 0.5\norigin: [0.0, 0.0, 0.0]\nnegate: 0\noccupied_thresh: 0.65\nfree_thresh: 0.196\n";

/// A 24 x 10 pixel map (12 x 5 m): an occupied border, an occupied pillar
/// of 2 x 2 pixels at x in [3, 4], y in [2, 3], free elsewhere.
fn map_pgm() -> Vec<u8> {
    let (w, h) = (24usize, 10usize);
    let mut v = Vec::with_capacity(w * h);
    for row in 0..h {
        let y = h - 1 - row;
        for x in 0..w {
            let border = x == 0 || y == 0 || x == w - 1 || y == h - 1;
            let pillar = (6..8).contains(&x) && (4..6).contains(&y);
            v.push(if border || pillar { 0 } else { 254 });
        }
    }
    crate::common::maps::p5_flat(w, h, &v)
}

#[test]
fn projected_picture_draws_the_map_under_the_results() {
    let dir = tempfile::tempdir().unwrap();
    std::fs::write(dir.path().join("m.yaml"), YAML).unwrap();
    std::fs::write(dir.path().join("m.pgm"), map_pgm()).unwrap();
    // Landmarks in the west, a short range: the east is free but not in L.
    let text = "[workspace]\nmap = \"m.yaml\"\n[sensor]\nrange = 3.0\nfov_deg = 360.0\nmin_landmarks = 2\n[grid]\ncell_size = 0.25\ntheta_step_deg = 10.0\n[[landmarks]]\nx = 1.5\ny = 1.5\n[[landmarks]]\nx = 1.5\ny = 3.5\n";
    let origin = dir.path().join("s.toml").display().to_string();
    let scene = parse_scene(text, &origin, &SceneOverrides::default()).unwrap();
    let backdrop = for_map(scene.map.as_ref())
        .unwrap()
        .expect("a map scene has a backdrop");
    let engine = Engine::new(&scene, BackendChoice::Cpu, None).unwrap();
    let build = engine.build(&scene.landmark_positions(), None).unwrap();
    let ctx = Ctx::new(&scene, &build).with_backdrop(Some(&backdrop));
    let fig = maps::projected(&ctx);
    let map = ctx.map(MAP_PIXELS, MAP_MARGIN);
    let top = figure_top(ctx.subtitle(String::new()).len());
    let at = |p: DVec2| {
        let (x, y) = map.px(p);
        fig.get(x as u32, (y as i64 + top) as u32)
    };
    // The middle of the pillar: occupied on the map, black in the picture.
    let pillar = at(DVec2::new(3.5, 2.5));
    assert!(pillar.iter().all(|&v| v < 40), "pillar pixel {pillar:?}");
    // A free pixel far east, outside L: white.
    let east = DVec2::new(10.0, 2.5);
    let g = &ctx.grid;
    let u = (east - g.origin) / g.h;
    let cell = u.y as usize * g.nx + u.x as usize;
    assert_eq!(ctx.loc_layers[cell], 0, "the east is not localizable");
    assert_eq!(at(east), [255, 255, 255]);
    // Somewhere is localizable, and coloured.
    assert!(ctx.loc_layers.iter().any(|&n| n > 0));
    // The same scene without its map keeps the grey of cells not in W.
    let plain = Ctx::new(&scene, &build);
    let fig = maps::projected(&plain);
    let map = plain.map(MAP_PIXELS, MAP_MARGIN);
    let (x, y) = map.px(DVec2::new(3.5, 2.5));
    assert_eq!(
        fig.get(x as u32, (y as i64 + top) as u32),
        locspace::render::colour::GREY
    );
}

#[test]
fn backdrop_is_box_filtered_when_map_pixels_are_small() {
    // A 100 x 100 checkerboard of 1-pixel squares at 1 cm, drawn 20 pixels
    // across: every picture pixel is the mean, mid-grey, not a pixel picked.
    let b = Backdrop {
        width: 100,
        height: 100,
        origin: DVec2::ZERO,
        resolution: 0.01,
        classes: (0..10_000)
            .map(|k| ((k / 100 + k % 100) % 2) as u8)
            .collect(),
    };
    let mut c = Canvas::new(DVec2::ZERO, DVec2::ONE, 20, 0);
    locspace::render::backdrop::draw(&mut c, &b);
    for (x, y) in [(3, 4), (10, 10), (19, 0)] {
        let p = c.get(x, y);
        assert!((110..=145).contains(&p[0]), "pixel ({x}, {y}) {p:?}");
    }
}

#[test]
fn scale_bar_is_a_round_length() {
    assert_eq!(scale_bar_metres(30.0, 24.0, 200.0), 5.0);
    assert_eq!(scale_bar_metres(50.0, 28.0, 200.0), 5.0);
    assert_eq!(scale_bar_metres(50.0, 10.0, 200.0), 10.0);
    assert_eq!(scale_bar_metres(10.0, 72.0, 200.0), 2.0);
    assert_eq!(scale_bar_metres(1.0, 500.0, 200.0), 0.2);
    assert_eq!(scale_bar_metres(300.0, 2.0, 200.0), 50.0);
    let c = Canvas::new(DVec2::ZERO, DVec2::new(30.0, 20.0), 720, 24);
    let entries = scale_legend(&c);
    let bar = entries.iter().find_map(|e| match e {
        Legend::Scale(px, label) => Some((*px, label.clone())),
        _ => None,
    });
    assert_eq!(bar, Some((120, "5 m".into())));
}

#[test]
fn labels_never_overlap_each_other_or_the_title() {
    for seed in 0..60u64 {
        let mut r = Rng::new(seed);
        let (w, h) = (300 + r.below(600) as i64, 200 + r.below(400) as i64);
        let bounds = Rect::new(1, 1, w - 2, h - 2);
        let title = Rect::new(0, 0, w, 30);
        let mut taken = vec![title];
        let n = 1 + r.below(30);
        let mut markers = Vec::new();
        // Clusters: markers stacked within a pixel or two (a few cm).
        let centre = (
            r.range(20.0, w as f64 - 20.0),
            r.range(40.0, h as f64 - 20.0),
        );
        for _ in 0..n {
            let p = if r.chance(0.5) {
                (centre.0 + r.range(-1.5, 1.5), centre.1 + r.range(-1.5, 1.5))
            } else {
                (r.range(2.0, w as f64 - 2.0), r.range(32.0, h as f64 - 2.0))
            };
            taken.push(Rect::new(p.0 as i64 - 5, p.1 as i64 - 5, 11, 11));
            markers.push(p);
        }
        let marks = taken.len();
        for p in &markers {
            let (lw, lh) = (20 + r.below(80) as i64, 15);
            let placed = place_label(&taken, *p, lw, lh, &bounds)
                .unwrap_or_else(|| panic!("seed {seed}: no room for a label"));
            taken.push(placed.rect);
        }
        let labels = &taken[marks..];
        for (a, la) in labels.iter().enumerate() {
            let r = la;
            assert!(
                r.x0 >= bounds.x0 && r.y0 >= bounds.y0 && r.x1 <= bounds.x1 && r.y1 <= bounds.y1
            );
            assert_eq!(r.overlap(&title), 0, "seed {seed}: label {a} on the title");
            for (b, o) in taken.iter().enumerate() {
                if b != marks + a {
                    assert_eq!(r.overlap(o), 0, "seed {seed}: label {a} overlaps box {b}");
                }
            }
        }
    }
}
