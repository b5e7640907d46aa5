//! Occupancy-grid maps (issue 9): the YAML and image formats, every refusal
//! of a bad map, the exact outline (area, corner contacts accepted by the
//! scene validator), the conservative property on map-based scenes, and a
//! build of the shipped warehouse.

use crate::common;

use crate::common::maps::{p5_flat, pixel_centre, random_map, rings_toml};
use crate::common::{Rng, check_conservative};
use glam::DVec2;
use locspace::map::{self, CHAMFER, MapOptions, Pixel, UnknownAs};
use locspace::scene::parse_scene;
use locspace::{BackendChoice, Engine, Scene, SceneOverrides};
use std::path::{Path, PathBuf};

const WAREHOUSE: &str = concat!(env!("CARGO_MANIFEST_DIR"), "/scenes/warehouse.toml");

const YAML: &str = "image: m.pgm\nresolution: 0.5\norigin: [1.0, -2.0, 0.0]\nnegate: 0\noccupied_thresh: 0.65\nfree_thresh: 0.196\n";

/// A binary PGM (P5) of grey values, rows top first.
fn p5(rows: &[&[u8]]) -> Vec<u8> {
    p5_flat(rows[0].len(), rows.len(), &rows.concat())
}

/// Writes `files` into a fresh folder; returns it (kept alive) and the
/// path of `m.yaml` in it.
fn folder(files: &[(&str, &[u8])]) -> (tempfile::TempDir, PathBuf) {
    let dir = tempfile::tempdir().unwrap();
    for (name, bytes) in files {
        std::fs::write(dir.path().join(name), bytes).unwrap();
    }
    let yaml = dir.path().join("m.yaml");
    (dir, yaml)
}

fn classes(yaml: &str, image_name: &str, image: &[u8]) -> Vec<Pixel> {
    let (_d, y) = folder(&[("m.yaml", yaml.as_bytes()), (image_name, image)]);
    let meta = map::yaml::read(&y).unwrap();
    map::raster::read(&meta, &y).unwrap().pixels
}

use Pixel::{Free as F, Occupied as O, Unknown as U};

#[test]
fn trinary_scale_negate_and_raw() {
    // v: 254 -> p 0.004 free; 0 -> p 1 occupied; 205 -> p 0.196 unknown
    // (not below free_thresh); 100 -> p 0.61 unknown; 50 -> p 0.80 occupied.
    let img = p5(&[&[254, 0, 205, 100, 50]]);
    assert_eq!(classes(YAML, "m.pgm", &img), [F, O, U, U, O]);
    let scale = format!("{YAML}mode: scale\n");
    assert_eq!(classes(&scale, "m.pgm", &img), [F, O, U, U, O]);
    let trinary = format!("{YAML}mode: trinary\n");
    assert_eq!(classes(&trinary, "m.pgm", &img), [F, O, U, U, O]);
    // negate: p = v / 255.
    let neg = YAML.replace("negate: 0", "negate: 1");
    // 50 / 255 = 0.19608 is not below 0.196.
    assert_eq!(classes(&neg, "m.pgm", &img), [O, F, O, U, U]);
    // raw: the value is the occupancy in percent; above 100 unknown.
    let raw = format!("{YAML}mode: raw\n");
    let img = p5(&[&[0, 100, 50, 101, 255, 10]]);
    assert_eq!(classes(&raw, "m.pgm", &img), [F, O, U, U, U, F]);
    // Thresholds move the classes.
    let wide = YAML
        .replace("occupied_thresh: 0.65", "occupied_thresh: 0.9")
        .replace("free_thresh: 0.196", "free_thresh: 0.7");
    let img = p5(&[&[254, 0, 205, 100, 50]]);
    assert_eq!(classes(&wide, "m.pgm", &img), [F, O, F, F, U]);
}

#[test]
fn ascii_pgm_and_png_with_colour_and_alpha() {
    let p2 = b"P2\n# a comment\n3 2\n255\n254 0 205\n0 254 254\n";
    assert_eq!(classes(YAML, "m.pgm", p2), [F, O, U, O, F, F]);
    // PNG, RGBA: colours averaged; a pixel that is not opaque is unknown.
    let mut png = Vec::new();
    let img = image::RgbaImage::from_raw(
        4,
        1,
        vec![
            254, 254, 254, 255, // free
            254, 254, 254, 0, // transparent: unknown
            255, 0, 0, 255, // mean 85: p 0.67, occupied
            250, 255, 255, 255, // mean 253.3: free
        ],
    )
    .unwrap();
    img.write_to(&mut std::io::Cursor::new(&mut png), image::ImageFormat::Png)
        .unwrap();
    let yaml = YAML.replace("m.pgm", "m.png");
    assert_eq!(classes(&yaml, "m.png", &png), [F, U, O, F]);
    // A grey PNG reads like the PGM.
    let mut png = Vec::new();
    image::GrayImage::from_raw(3, 1, vec![254, 0, 205])
        .unwrap()
        .write_to(&mut std::io::Cursor::new(&mut png), image::ImageFormat::Png)
        .unwrap();
    assert_eq!(classes(&yaml, "m.png", &png), [F, O, U]);
}

/// The refusal of a map, as a message; it must name the YAML file.
fn refusal(yaml: &str, image: &[u8], options: &MapOptions) -> String {
    let (_d, y) = folder(&[("m.yaml", yaml.as_bytes()), ("m.pgm", image)]);
    match map::load(&y, options) {
        Ok(_) => panic!("accepted:\n{yaml}"),
        Err(e) => {
            let m = e.to_string();
            assert!(m.contains("m.yaml"), "does not name the file: {m}");
            m
        }
    }
}

#[test]
fn bad_maps_are_refused_with_the_field_named() {
    let img = p5(&[&[254, 254], &[0, 254]]);
    let ok = MapOptions::default();
    let cases: Vec<(String, &str, &str)> = vec![
        (
            YAML.replace("m.pgm", "missing.pgm"),
            "`image`",
            "cannot open",
        ),
        (YAML.replace("image: m.pgm\n", ""), "`image`", "missing"),
        (
            YAML.replace("origin: [1.0", "origin: [[1.0"),
            "",
            "not a valid ROS map YAML",
        ),
        (
            format!("{YAML}: : :\n  - ["),
            "",
            "not a valid ROS map YAML",
        ),
        (YAML.replace("0.65", "1.5"), "`occupied_thresh`", "[0, 1]"),
        (YAML.replace("0.196", "-0.1"), "`free_thresh`", "[0, 1]"),
        (
            YAML.replace("0.196", "0.7"),
            "`free_thresh`",
            "below occupied_thresh",
        ),
        (
            YAML.replace("0.196", "0.65"),
            "`free_thresh`",
            "below occupied_thresh",
        ),
        (
            YAML.replace("resolution: 0.5", "resolution: 0"),
            "`resolution`",
            "0.0001 to 1000",
        ),
        (
            YAML.replace("resolution: 0.5", "resolution: -1"),
            "`resolution`",
            "0.0001 to 1000",
        ),
        (YAML.replace("-2.0, 0.0]", "-2.0, 0.3]"), "`origin`", "yaw"),
        (
            YAML.replace("-2.0, 0.0]", "-2.0]"),
            "`origin`",
            "[x, y, yaw]",
        ),
        (YAML.replace("negate: 0", "negate: 2"), "`negate`", "0 or 1"),
        (format!("{YAML}mode: fancy\n"), "`mode`", "\"trinary\""),
    ];
    for (yaml, field, words) in &cases {
        let m = refusal(yaml, &img, &ok);
        assert!(m.contains(field) && m.contains(words), "{yaml}\n-> {m}");
    }
    // Line numbers from the YAML.
    let m = refusal(&YAML.replace("0.65", "1.5"), &img, &ok);
    assert!(m.contains("m.yaml:5:"), "{m}");
    // An image with no free pixel, and one that is not an image.
    let m = refusal(YAML, &p5(&[&[0, 205]]), &ok);
    assert!(m.contains("`image`") && m.contains("no free pixel"), "{m}");
    let m = refusal(YAML, b"P5\n2 2\n255\n", &ok);
    assert!(m.contains("`image`") && m.contains("cannot decode"), "{m}");
    // A region point that is not free, or off the map. Pixel (row 1,
    // column 0) is occupied: x in [1, 1.5], y in [-2, -1.5].
    for (p, words) in [
        (DVec2::new(1.2, -1.8), "occupied pixel"),
        (DVec2::new(0.0, 0.0), "outside the map"),
    ] {
        let opt = MapOptions {
            region: Some(p),
            ..MapOptions::default()
        };
        let m = refusal(YAML, &img, &opt);
        assert!(m.contains("`region`") && m.contains(words), "{m}");
    }
}

#[test]
fn outline_area_is_exact_and_rings_pass_the_validator() {
    let mut pinches = 0;
    for seed in 0..60 {
        let (w, h) = (6 + seed as usize % 13, 5 + seed as usize % 7);
        let px = random_map(seed, w, h, 0.3);
        let (_d, y) = folder(&[("m.yaml", YAML.as_bytes()), ("m.pgm", &p5_flat(w, h, &px))]);
        for unknown in [UnknownAs::Obstacle, UnknownAs::Free] {
            let opt = MapOptions {
                unknown,
                region: None,
            };
            let Ok(world) = map::load(&y, &opt) else {
                continue;
            };
            let i = &world.info;
            pinches += i.pinches;
            // Area: the region's pixels less CHAMFER^2 pixel per pinch (two
            // corner triangles of legs CHAMFER), up to rounding.
            let res2 = i.meta.resolution * i.meta.resolution;
            let exact = (i.region_pixels as f64 - i.pinches as f64 * CHAMFER * CHAMFER) * res2;
            let area = world.workspace.area();
            assert!(
                (area - exact).abs() <= 1e-9 * exact,
                "seed {seed}: area {area} against {exact}"
            );
            assert!(area <= i.region_pixels as f64 * res2);
            assert_eq!(i.edges, world.workspace.edges().len());
            // The full validator (simple rings, holes strictly inside and
            // pairwise disjoint) accepts the rings as a scene file.
            let text = format!(
                "{}[sensor]\nrange = 4\nfov_deg = 120\nmin_landmarks = 1\n[grid]\nresolution = 16\ntheta_step_deg = 10\n",
                rings_toml(&world.workspace)
            );
            let s = parse_scene(&text, "rings.toml", &SceneOverrides::default())
                .unwrap_or_else(|e| panic!("seed {seed}: the validator refuses: {e}"));
            assert_eq!(s.workspace, world.workspace);
        }
    }
    assert!(
        pinches > 50,
        "only {pinches} pinches: the test lost its point"
    );
}

#[test]
fn corner_contacts_are_closed() {
    // Obstacles touching only at corners, and the map's border: a segment
    // through the contact point must not be a line of sight.
    let px = [
        254, 254, 254, 254, //
        254, 0, 254, 254, //
        254, 254, 0, 254, //
        254, 254, 254, 254,
    ];
    let (_d, y) = folder(&[("m.yaml", YAML.as_bytes()), ("m.pgm", &p5_flat(4, 4, &px))]);
    let world = map::load(&y, &MapOptions::default()).unwrap();
    assert_eq!(world.info.pinches, 1);
    assert_eq!(world.workspace.holes.len(), 1);
    // Pixel corners in the map frame: origin (1, -2), 0.5 m pixels; the
    // contact is at lattice (2, 2) = (2, -1).
    let ws = &world.workspace;
    let (a, b) = (DVec2::new(1.75, -1.25), DVec2::new(2.25, -0.75));
    assert!(ws.contains(a) && ws.contains(b));
    assert!(!locspace::pose::segment_in_w(ws, a, b));
    assert!(!ws.contains(DVec2::new(2.0, -1.0)));
}

/// A scene on a random map with landmarks on free pixel centres and on
/// pixel edges.
fn random_map_scene(seed: u64) -> Option<(tempfile::TempDir, Scene)> {
    let mut r = Rng::new(seed ^ 0x9e37);
    let (w, h) = (10 + r.below(14), 8 + r.below(10));
    let px = random_map(seed, w, h, 0.12 + 0.1 * r.f64());
    let (dir, yaml) = folder(&[("m.yaml", YAML.as_bytes()), ("m.pgm", &p5_flat(w, h, &px))]);
    let world = map::load(&yaml, &MapOptions::default()).ok()?;
    let edges = world.workspace.edges();
    let mut text = format!(
        "[workspace]\nmap = \"m.yaml\"\n[sensor]\nrange = {}\nfov_deg = {}\nmin_landmarks = {}\n[grid]\ncell_size = {}\ntheta_step_deg = {}\n",
        r.range(2.0, 8.0),
        [60.0, 120.0, 180.0, 360.0][r.below(4)],
        1 + r.below(2),
        [0.2, 0.25, 0.5][r.below(3)],
        [5.0, 10.0][r.below(2)],
    );
    let (mut placed, mut chosen) = (0, Vec::new());
    for _ in 0..40 {
        if placed == 6 {
            break;
        }
        let p = if r.below(2) == 0 {
            let e = edges[r.below(edges.len())];
            e.a + (e.b - e.a) * r.range(0.1, 0.9)
        } else {
            let k = r.below(w * h);
            if !world.region[k] {
                continue;
            }
            pixel_centre(k, w, h)
        };
        // A pixel drawn twice would be one marker listed twice (refused).
        if chosen.contains(&p) {
            continue;
        }
        chosen.push(p);
        text.push_str(&format!("[[landmarks]]\nx = {:?}\ny = {:?}\n", p.x, p.y));
        placed += 1;
    }
    let origin = dir.path().join("s.toml").display().to_string();
    let s = parse_scene(&text, &origin, &SceneOverrides::default())
        .unwrap_or_else(|e| panic!("seed {seed}: {e}\n{text}"));
    Some((dir, s))
}

#[test]
fn map_scenes_are_conservative() {
    let (mut checked, mut with_l) = (0, 0);
    for seed in 0..30 {
        let Some((_d, scene)) = random_map_scene(seed) else {
            continue;
        };
        let e = Engine::new(&scene, BackendChoice::Cpu, None).unwrap();
        let b = e.build(&scene.landmark_positions(), None).unwrap();
        let (fails, c) = check_conservative(&scene, &b.layers, 2000, seed);
        assert_eq!(fails, 0, "seed {seed}: {fails} of {c} poses fail");
        checked += c;
        with_l += (c > 0) as usize;
    }
    assert!(
        with_l >= 12,
        "only {with_l} map scenes had localizable voxels"
    );
    assert!(checked > 20_000);
}

#[test]
fn warehouse_builds_and_is_conservative() {
    let scene = Scene::load(Path::new(WAREHOUSE), &SceneOverrides::default()).unwrap();
    let info = scene.map.as_ref().expect("a map scene");
    assert_eq!((info.width, info.height), (600, 300));
    assert!(info.edges > 500 && info.holes > 20, "{info:?}");
    assert_eq!(scene.landmarks.len(), 12);
    let e = Engine::new(&scene, BackendChoice::Cpu, None).unwrap();
    let b = e.build(&scene.landmark_positions(), None).unwrap();
    assert!(b.measures.volume > 0.0);
    let (fails, c) = check_conservative(&scene, &b.layers, 4000, 3);
    assert_eq!(fails, 0, "{fails} of {c} poses fail");
    assert!(c > 0);
    // Written back, it reads the same map.
    let back = parse_scene(&scene.to_toml(), &scene.origin, &SceneOverrides::default()).unwrap();
    assert_eq!(back, scene);
}

#[test]
fn scenes_refuse_bad_map_tables_and_landmarks_off_the_free_region() {
    let img = p5(&[&[254, 254, 254], &[254, 0, 254], &[254, 254, 254]]);
    let (dir, _) = folder(&[("m.yaml", YAML.as_bytes()), ("m.pgm", &img)]);
    let origin = dir.path().join("s.toml").display().to_string();
    let base = "[sensor]\nrange = 4\nfov_deg = 120\nmin_landmarks = 1\n[grid]\ncell_size = 0.25\ntheta_step_deg = 10\n";
    let parse = |ws: &str, extra: &str| {
        parse_scene(
            &format!("{ws}{base}{extra}"),
            &origin,
            &SceneOverrides::default(),
        )
    };
    let ok = parse("[workspace]\nmap = \"m.yaml\"\n", "").unwrap();
    let info = ok.map.as_ref().unwrap();
    assert_eq!((info.region_pixels, info.edges, info.holes), (8, 8, 1));
    assert_eq!(ok.workspace.area(), 8.0 * 0.25);
    let refused = |ws: &str, extra: &str, words: &[&str]| {
        let m = parse(ws, extra).unwrap_err().to_string();
        assert!(m.contains("s.toml"), "{m}");
        for w in words {
            assert!(m.contains(w), "{w:?} not in: {m}");
        }
    };
    // The centre pixel is occupied: x in [1.5, 2], y in [-1.5, -1].
    refused(
        "[workspace]\nmap = \"m.yaml\"\n",
        "[[landmarks]]\nx = 1.75\ny = -1.25\n",
        &["`landmarks[0]`", "occupied pixel", "0.25 m away"],
    );
    refused(
        "[workspace]\nmap = \"m.yaml\"\nregion = [1.75, -1.25]\n",
        "",
        &["`workspace.region`", "occupied pixel"],
    );
    refused(
        "[workspace]\nmap = \"nope.yaml\"\n",
        "",
        &["`workspace.map`", "nope.yaml", "cannot read map file"],
    );
    refused(
        "[workspace]\nmap = \"m.yaml\"\nunknown = \"maybe\"\n",
        "",
        &["`workspace.unknown`", "\"obstacle\" or \"free\""],
    );
    refused(
        "[workspace]\nmap = \"m.yaml\"\nouter = [[0, 0], [1, 0], [1, 1]]\n",
        "",
        &["`workspace.map`", "both outer and map"],
    );
    refused(
        "[workspace]\n",
        "",
        &["`workspace`", "neither outer nor map"],
    );
    refused(
        "[workspace]\nouter = [[0, 0], [1, 0], [1, 1]]\nregion = [0.5, 0.2]\n",
        "",
        &["`workspace.region`", "only to a map"],
    );
    // A landmark on a wall (a pixel edge) is accepted.
    assert!(
        parse(
            "[workspace]\nmap = \"m.yaml\"\n",
            "[[landmarks]]\nx = 1.5\ny = -1.25\n"
        )
        .is_ok()
    );
}

#[test]
fn a_bare_map_yaml_is_a_scene_with_the_default_sensor() {
    let img = p5(&[&[254, 254, 254, 254], &[254, 254, 205, 254]]);
    let (_d, y) = folder(&[("m.yaml", YAML.as_bytes()), ("m.pgm", &img)]);
    let s = Scene::from_map_yaml(&y, &SceneOverrides::default()).unwrap();
    let d = locspace::scene::MAP_DEFAULTS;
    assert_eq!(s.sensors.range(), Some(d.range));
    assert_eq!(s.sensors.min_landmarks, d.min_landmarks);
    assert_eq!(s.grid.theta_step_deg, d.theta_step_deg);
    // The map's 0.5 m pixels are coarser than the default cell size.
    assert_eq!(s.grid.cells, locspace::scene::CellSpec::CellSize(0.5));
    assert_eq!(s.name, "m");
    assert_eq!(s.map.as_ref().unwrap().region_pixels, 7);
    let ov = SceneOverrides {
        range: Some(Some(3.0)),
        cell_size: Some(0.1),
        ..Default::default()
    };
    let s = Scene::from_map_yaml(&y, &ov).unwrap();
    assert_eq!(s.sensors.range(), Some(3.0));
    let e = Engine::new(&s, BackendChoice::Cpu, None).unwrap();
    assert!(e.build(&[], None).is_ok());
    // A bad map is refused by its own file and field.
    let (_d2, bad) = folder(&[
        ("m.yaml", YAML.replace("0.5", "-0.5").as_bytes()),
        ("m.pgm", &img),
    ]);
    let m = Scene::from_map_yaml(&bad, &SceneOverrides::default())
        .unwrap_err()
        .to_string();
    assert!(m.contains("m.yaml") && m.contains("`resolution`"), "{m}");
}

/// The campaign of [`common::stress`] on random maps (`STRESS_SECS=600
/// cargo test --release -- --ignored stress`).
#[test]
#[ignore]
fn stress_map_scenes() {
    common::stress("map scenes", 10_000, |seed, _| {
        random_map_scene(seed).map(|(dir, s)| (s, dir))
    });
}
