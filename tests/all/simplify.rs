//! Map outline simplification (issue 9): the simplified free region lies
//! inside the exact one (vertices, edges, random points, area), every exact
//! vertex is within the distance of the simplified outline, the scene
//! validator accepts it, the warehouse loses edges; end to end, poses
//! sampled in localizable voxels of a simplified scene are judged against
//! the EXACT workspace; the flag and the field.

use crate::common::maps::{p5_flat, pixel_centre, random_map, rings_toml};
use crate::common::{Rng, check_conservative};
use glam::DVec2;
use locspace::geometry::{Workspace, closest_on_segment, orient};
use locspace::map::{self, MapOptions, UnknownAs, simplify::simplify};
use locspace::scene::parse_scene;
use locspace::{BackendChoice, Engine, Scene, SceneOverrides};
use std::path::{Path, PathBuf};

const WAREHOUSE: &str = concat!(env!("CARGO_MANIFEST_DIR"), "/scenes/warehouse.toml");
const WAREHOUSE_YAML: &str = concat!(env!("CARGO_MANIFEST_DIR"), "/scenes/maps/warehouse.yaml");

const YAML: &str = "image: m.pgm\nresolution: 0.5\norigin: [1.0, -2.0, 0.0]\nnegate: 0\noccupied_thresh: 0.65\nfree_thresh: 0.196\n";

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

/// Everything that makes `s` a shrunk, close copy of `exact`; `tol` in
/// scene units. Panics with `what` on the first failure.
fn check_inside(exact: &Workspace, s: &Workspace, tol: f64, what: &str, seed: u64) {
    assert_eq!(
        s.holes.len(),
        exact.holes.len(),
        "{what}: a hole was dropped"
    );
    for r in s.rings() {
        assert!(r.len() >= 3, "{what}: a ring of {} vertices", r.len());
        for &p in r {
            assert!(exact.contains(p), "{what}: vertex {p} outside exact W");
        }
    }
    // No simplified edge properly crosses an exact edge.
    let (se, ee) = (s.edges(), exact.edges());
    for a in &se {
        for b in &ee {
            let (o1, o2) = (orient(a.a, a.b, b.a), orient(a.a, a.b, b.b));
            let (o3, o4) = (orient(b.a, b.b, a.a), orient(b.a, b.b, a.b));
            assert!(
                !(o1 * o2 < 0.0 && o3 * o4 < 0.0),
                "{what}: edge {a:?} crosses exact edge {b:?}"
            );
        }
    }
    assert!(s.area() <= exact.area(), "{what}: area grew");
    // Hausdorff bound: every exact vertex near the simplified outline.
    for r in exact.rings() {
        for &p in r {
            let d = se
                .iter()
                .map(|e| closest_on_segment(e.a, e.b, p).0)
                .fold(f64::INFINITY, f64::min);
            assert!(d <= tol * (1.0 + 1e-9), "{what}: vertex {p} is {d} away");
        }
    }
    // Random points of the simplified W are in the exact W.
    let (lo, hi) = s.bbox();
    let mut r = Rng::new(seed ^ 0x51);
    let mut inside = 0;
    for _ in 0..4000 {
        let p = DVec2::new(r.range(lo.x, hi.x), r.range(lo.y, hi.y));
        if s.contains(p) {
            inside += 1;
            assert!(exact.contains(p), "{what}: point {p} of simplified W");
        }
    }
    assert!(inside > 0, "{what}: no point drawn in W");
}

/// The validator (simple rings, holes strictly inside and disjoint)
/// accepts the rings as a scene file.
fn validator_accepts(ws: &Workspace, what: &str) {
    let text = format!(
        "{}[sensor]\nrange = 4\nfov_deg = 120\nmin_landmarks = 1\n[grid]\nresolution = 16\ntheta_step_deg = 10\n",
        rings_toml(ws)
    );
    parse_scene(&text, "rings.toml", &SceneOverrides::default())
        .unwrap_or_else(|e| panic!("{what}: the validator refuses: {e}"));
}

#[test]
fn random_maps_simplified_lie_inside_the_exact_region() {
    let (mut maps, mut dropped) = (0, 0);
    for seed in 0..48 {
        let (w, h) = (8 + seed as usize % 17, 6 + seed as usize % 11);
        let px = random_map(seed, w, h, [0.1, 0.2, 0.3][seed as usize % 3]);
        let (_d, y) = folder(&[("m.yaml", YAML.as_bytes()), ("m.pgm", &p5_flat(w, h, &px))]);
        let unknown = [UnknownAs::Obstacle, UnknownAs::Free][seed as usize % 2];
        let opt = MapOptions {
            unknown,
            region: None,
        };
        let Ok(world) = map::load(&y, &opt) else {
            continue;
        };
        let exact = world.workspace.clone();
        // Tolerances below, at and above the pixel (0.5 m).
        for tol in [0.2, 0.5, 1.2] {
            let what = format!("seed {seed}, tol {tol}");
            let mut sw = world.clone();
            sw.simplify(tol, &[]);
            let s = &sw.workspace;
            assert_eq!(sw.info.edges, s.edges().len());
            assert_eq!(sw.info.edges_exact, exact.edges().len());
            dropped += sw.info.edges_exact - sw.info.edges;
            check_inside(&exact, s, tol, &what, seed);
            validator_accepts(s, &what);
        }
        maps += 1;
    }
    assert!(maps >= 40, "only {maps} maps");
    assert!(dropped > 1000, "only {dropped} edges removed");
}

#[test]
fn the_warehouse_loses_edges_and_stays_inside() {
    let world = map::load(Path::new(WAREHOUSE_YAML), &MapOptions::default()).unwrap();
    let exact = world.workspace.clone();
    for tol in [0.05, 0.1] {
        let s = simplify(&exact, tol, &[]);
        let what = format!("warehouse, tol {tol}");
        assert!(
            s.edges().len() * 10 < exact.edges().len() * 9,
            "{what}: {} of {} edges",
            s.edges().len(),
            exact.edges().len()
        );
        check_inside(&exact, &s, tol, &what, 7);
        validator_accepts(&s, &what);
    }
    // The scene's landmarks stay in W, and it reads back the same.
    let ov = SceneOverrides {
        simplify: Some(0.1),
        ..Default::default()
    };
    let scene = Scene::load(Path::new(WAREHOUSE), &ov).unwrap();
    let info = scene.map.as_ref().unwrap();
    assert_eq!(info.simplify, 0.1);
    assert!(info.edges < info.edges_exact);
    for l in &scene.landmarks {
        assert!(scene.workspace.contains(l.pos) && exact.contains(l.pos));
    }
    let back = parse_scene(&scene.to_toml(), &scene.origin, &SceneOverrides::default()).unwrap();
    assert_eq!(back, scene);
}

/// A scene with `simplify` on a random map, landmarks on exact walls and
/// pixel centres; returns it with the exact workspace.
fn simplified_map_scene(seed: u64) -> Option<(tempfile::TempDir, Scene, Workspace)> {
    let mut r = Rng::new(seed ^ 0x5a17);
    let (w, h) = (10 + r.below(14), 8 + r.below(10));
    let px = random_map(seed, w, h, 0.12 + 0.1 * r.f64());
    let (dir, yaml) = folder(&[("m.yaml", YAML.as_bytes()), ("m.pgm", &p5_flat(w, h, &px))]);
    let world = map::load(&yaml, &MapOptions::default()).ok()?;
    let edges = world.workspace.edges();
    let mut text = format!(
        "[workspace]\nmap = \"m.yaml\"\nsimplify = {:?}\n[sensor]\nrange = {}\nfov_deg = {}\nmin_landmarks = {}\n[grid]\ncell_size = {}\ntheta_step_deg = {}\n",
        [0.25, 0.5, 1.0][r.below(3)],
        r.range(2.0, 8.0),
        [60.0, 120.0, 180.0, 360.0][r.below(4)],
        1 + r.below(2),
        [0.2, 0.25, 0.5][r.below(3)],
        [5.0, 10.0][r.below(2)],
    );
    // A scene lists each marker once (a second at the same place is refused).
    let mut placed: Vec<DVec2> = Vec::new();
    for _ in 0..6 {
        let p = if r.below(2) == 0 {
            let e = edges[r.below(edges.len())];
            e.a + (e.b - e.a) * r.range(0.1, 0.9)
        } else {
            let Some(k) = (0..40).map(|_| r.below(w * h)).find(|&k| world.region[k]) else {
                continue;
            };
            pixel_centre(k, w, h)
        };
        if placed.iter().any(|q| q.distance(p) < 1e-3) {
            continue;
        }
        placed.push(p);
        text.push_str(&format!("[[landmarks]]\nx = {:?}\ny = {:?}\n", p.x, p.y));
    }
    let origin = dir.path().join("s.toml").display().to_string();
    let s = parse_scene(&text, &origin, &SceneOverrides::default())
        .unwrap_or_else(|e| panic!("seed {seed}: {e}\n{text}"));
    Some((dir, s, world.workspace))
}

#[test]
fn simplified_map_scenes_are_conservative_against_the_exact_workspace() {
    let (mut checked, mut with_l, mut fewer) = (0, 0, 0);
    for seed in 0..30 {
        let Some((_d, scene, exact)) = simplified_map_scene(seed) else {
            continue;
        };
        let info = scene.map.as_ref().unwrap();
        fewer += (info.edges < info.edges_exact) as usize;
        let e = Engine::new(&scene, BackendChoice::Cpu, None).unwrap();
        let b = e.build(&scene.landmark_positions(), None).unwrap();
        // The judge sees the real world, not the simplified one.
        let mut judged = scene.clone();
        judged.workspace = exact;
        let (fails, c) = check_conservative(&judged, &b.layers, 2000, seed);
        assert_eq!(fails, 0, "seed {seed}: {fails} of {c} poses fail");
        checked += c;
        with_l += (c > 0) as usize;
    }
    assert!(fewer >= 20, "only {fewer} scenes were simplified");
    assert!(with_l >= 12, "only {with_l} scenes had localizable voxels");
    assert!(checked > 20_000);
}

#[test]
fn bad_values_are_refused_and_polygon_scenes_refuse_simplify() {
    let poly = "[workspace]\nouter = [[0, 0], [4, 0], [4, 4], [0, 4]]\n[sensor]\nrange = 4\nfov_deg = 120\nmin_landmarks = 1\n[grid]\nresolution = 8\ntheta_step_deg = 10\n";
    let ok = |ov: SceneOverrides| parse_scene(poly, "p.toml", &ov);
    assert!(ok(SceneOverrides::default()).is_ok());
    // 0 is the exact outline: harmless anywhere.
    assert!(
        ok(SceneOverrides {
            simplify: Some(0.0),
            ..Default::default()
        })
        .is_ok()
    );
    let e = ok(SceneOverrides {
        simplify: Some(0.05),
        ..Default::default()
    })
    .unwrap_err();
    assert!(
        matches!(
            &e,
            locspace::Error::Parameter {
                name: "simplify",
                ..
            }
        ),
        "{e}"
    );
    assert!(e.to_string().contains("only to a map"), "{e}");
    let text = poly.replace("[0, 4]]\n", "[0, 4]]\nsimplify = 0.1\n");
    let e = parse_scene(&text, "p.toml", &SceneOverrides::default()).unwrap_err();
    assert!(
        e.to_string().contains("workspace.simplify") && e.to_string().contains("p.toml:3"),
        "{e}"
    );
    for bad in [-0.1, f64::NAN, f64::INFINITY] {
        let ov = SceneOverrides {
            simplify: Some(bad),
            ..Default::default()
        };
        let e = Scene::load(Path::new(WAREHOUSE), &ov).unwrap_err();
        assert!(
            matches!(
                &e,
                locspace::Error::Parameter {
                    name: "simplify",
                    ..
                }
            ),
            "{bad}: {e}"
        );
    }
    let text = std::fs::read_to_string(WAREHOUSE).unwrap().replace(
        "unknown = \"obstacle\"",
        "unknown = \"obstacle\"\nsimplify = -1",
    );
    let e = parse_scene(&text, WAREHOUSE, &SceneOverrides::default()).unwrap_err();
    assert!(e.to_string().contains("workspace.simplify"), "{e}");
}

use crate::common::bin;

/// The `map` line of `evaluate`'s or `build`'s summary for these
/// arguments, and the exit code.
fn map_line(args: &[&str]) -> (Option<i32>, String, String) {
    let o = bin().args(args).output().unwrap();
    let out = String::from_utf8_lossy(&o.stdout);
    let line = out
        .lines()
        .find(|l| l.starts_with("map "))
        .unwrap_or("")
        .to_string();
    (
        o.status.code(),
        line,
        String::from_utf8_lossy(&o.stderr).into(),
    )
}

#[test]
fn the_flag_changes_the_summary_and_bad_values_exit_2() {
    let dir = tempfile::tempdir().unwrap();
    let out = |n: &str| dir.path().join(n).display().to_string();
    let run = |extra: &[&str], o: &str| {
        let mut a = vec![
            "build",
            "scenes/maps/warehouse.yaml",
            "--backend",
            "cpu",
            "--cell-size",
            "0.5",
            "--out",
            o,
        ];
        a.extend_from_slice(extra);
        map_line(&a)
    };
    let (code, exact, e) = run(&[], &out("a"));
    assert_eq!(code, Some(0), "{e}");
    assert!(exact.contains("outline of 982 edges ("), "{exact}");
    let (code, simple, e) = run(&["--simplify", "0.1"], &out("b"));
    assert_eq!(code, Some(0), "{e}");
    assert!(
        simple.contains("outline of 982 edges, ") && simple.contains("simplified within 0.1 m"),
        "{simple}"
    );
    let report: serde_json::Value =
        serde_json::from_slice(&std::fs::read(dir.path().join("b/report.json")).unwrap()).unwrap();
    assert_eq!(report["map"]["edges_exact"], 982);
    assert_eq!(report["map"]["simplify"], 0.1);
    assert!(report["map"]["edges"].as_u64().unwrap() < 982);
    for bad in ["-0.1", "nan"] {
        let (code, _, e) = run(&["--simplify", bad], &out("c"));
        assert_eq!(code, Some(2), "{bad}: {e}");
        assert!(e.contains("--simplify"), "{bad}: {e}");
    }
    // A polygon scene refuses it rather than ignoring it.
    let (code, _, e) = map_line(&[
        "build",
        "scenes/u_shape.toml",
        "--backend",
        "cpu",
        "--simplify",
        "0.1",
        "--out",
        &out("d"),
    ]);
    assert_eq!(code, Some(2), "{e}");
    assert!(
        e.contains("--simplify") && e.contains("only to a map"),
        "{e}"
    );
}
