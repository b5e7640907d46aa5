//! check-route (issue 11, item 3): the route file's refusals, the weights
//! and lost stretches, the conservative property by construction (every
//! sample called localized passes the pose test, on random routes in random
//! scenes and through route.json), and the exit codes.

use crate::common;

use glam::DVec2;
use locspace::grid::Grid;
use locspace::pose;
use locspace::route::{Route, RouteCheck, check_route, parse_route};
use locspace::{Scene, SceneOverrides};
use std::path::{Path, PathBuf};
use std::process::{Command, Output};

fn root() -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR"))
}

fn scene(name: &str) -> Scene {
    Scene::load(
        &root().join("scenes").join(name),
        &SceneOverrides::default(),
    )
    .unwrap()
}

fn check(scene: &Scene, csv: &str) -> RouteCheck {
    let route = parse_route(csv.as_bytes(), "test.csv", &scene.workspace).unwrap();
    check_route(scene, &Grid::new(scene).unwrap(), &route).unwrap()
}

fn check_route_cli(scene: &Path, route: &Path, out: &Path) -> Output {
    Command::new(env!("CARGO_BIN_EXE_locspace-gpu"))
        .arg("check-route")
        .arg(scene)
        .arg(route)
        .args(["--backend", "cpu", "--out"])
        .arg(out)
        .output()
        .unwrap()
}

/// Every sample is judged exactly by the pose test at its reported values.
fn assert_pose_test(scene: &Scene, samples: &[(f64, f64, f64, bool)]) {
    let lms = scene.landmark_positions();
    for &(x, y, th, localized) in samples {
        let truth = pose::localizable(
            &scene.workspace,
            &scene.sensors,
            &lms,
            DVec2::new(x, y),
            th.to_radians(),
        );
        assert!(
            !localized || truth,
            "({x}, {y}, {th} deg) called localized, rejected by the pose test"
        );
        assert_eq!(localized, truth, "({x}, {y}, {th} deg)");
    }
}

#[test]
fn a_well_covered_route_is_localized_all_along_and_exits_0() {
    let dir = tempfile::tempdir().unwrap();
    let o = check_route_cli(
        &root().join("scenes/corridor.toml"),
        &root().join("scenes/routes/corridor.csv"),
        dir.path(),
    );
    let stdout = String::from_utf8_lossy(&o.stdout);
    assert_eq!(
        o.status.code(),
        Some(0),
        "{stdout}{}",
        String::from_utf8_lossy(&o.stderr)
    );
    assert!(stdout.contains("100.0%"), "{stdout}");
    assert!(dir.path().join("route.png").is_file());
    let v: serde_json::Value =
        serde_json::from_slice(&std::fs::read(dir.path().join("route.json")).unwrap()).unwrap();
    assert_eq!(v["localized_fraction"], 1.0);
    assert_eq!(v["fully_localized"], true);
    assert_eq!(v["lost"].as_array().unwrap().len(), 0);
}

#[test]
fn lost_stretch_is_where_the_heading_loses_the_landmarks() {
    // Corridor: from (6, 4) the mouth landmarks lie at +-7.13 deg, 4 away
    // (the east pair is beyond the range 9), so with a 90 deg opening the
    // pose is localized while the heading is within 45 - 7.13 deg of east.
    let s = scene("corridor.toml");
    let c = check(&s, "x,y,theta_deg\n2,4,0\n6,4,0\n6,4,180\n2,4,180\n");
    assert!(!c.fully_localized);
    assert_eq!(c.lost.len(), 1, "{:?}", c.lost);
    let l = &c.lost[0];
    let edge = 45.0 - (0.5f64 / 4.0).atan().to_degrees();
    // One sample of turning is 5 deg / 4.
    assert_eq!((l.from[0], l.from[1]), (6.0, 4.0));
    assert!(l.from[2] > edge && l.from[2] < edge + 1.26, "{l:?}");
    assert_eq!(l.to, [2.0, 4.0, 180.0]);
    assert!((l.length - 4.0).abs() < 1e-9);
    assert_eq!((l.from_line, l.to_line), (3, 4));
    // Weights: drives by length, the turn at h / step = 0.1 / 5 deg per deg.
    let turn = 180.0 / 5.0 * 0.1;
    let lost_turn = (180.0 - edge) / 5.0 * 0.1;
    let want = (4.0 + turn - lost_turn) / (8.0 + turn);
    assert!(
        (c.localized_fraction - want).abs() < 0.01,
        "{} vs {want}",
        c.localized_fraction
    );
    let total: f64 = c.samples.iter().map(|s| s.weight).sum();
    assert!((total - (8.0 + turn)).abs() < 1e-9);
    assert!(
        c.samples
            .iter()
            .filter(|s| s.theta_deg == 0.0)
            .all(|s| s.localized)
    );
}

#[test]
fn a_route_lost_all_along_is_localized_zero_not_minus_zero() {
    // Corridor, heading west: the landmarks are behind the sensor.
    let s = scene("corridor.toml");
    let c = check(&s, "x,y,theta_deg\n6,4,180\n2,4,180\n");
    assert!(c.samples.iter().all(|s| !s.localized), "{:?}", c.samples);
    // An empty float sum is -0.0; route.json and the summary would say
    // -0.0 (they did).
    assert_eq!(c.localized_fraction, 0.0);
    assert!(c.localized_fraction.is_sign_positive());
    let dir = tempfile::tempdir().unwrap();
    let route = dir.path().join("west.csv");
    std::fs::write(&route, "x,y,theta_deg\n6,4,180\n2,4,180\n").unwrap();
    let o = check_route_cli(&root().join("scenes/corridor.toml"), &route, dir.path());
    let stdout = String::from_utf8_lossy(&o.stdout);
    assert_eq!(o.status.code(), Some(4), "{stdout}");
    assert!(stdout.contains("localized   0.0% of the route"), "{stdout}");
    let json = std::fs::read_to_string(dir.path().join("route.json")).unwrap();
    assert!(!json.contains("-0.0"), "{json}");
}

#[test]
fn a_partly_lost_route_exits_4_and_route_json_agrees_with_the_pose_test() {
    let dir = tempfile::tempdir().unwrap();
    let o = check_route_cli(
        &root().join("scenes/u_shape.toml"),
        &root().join("scenes/routes/u_shape.csv"),
        dir.path(),
    );
    let stdout = String::from_utf8_lossy(&o.stdout);
    assert_eq!(
        o.status.code(),
        Some(4),
        "{stdout}{}",
        String::from_utf8_lossy(&o.stderr)
    );
    assert!(
        stdout.contains("lost ") && stdout.contains("route.json"),
        "{stdout}"
    );
    let v: serde_json::Value =
        serde_json::from_slice(&std::fs::read(dir.path().join("route.json")).unwrap()).unwrap();
    for key in [
        "scene",
        "scene_file",
        "route_file",
        "poses",
        "localized_fraction",
        "fully_localized",
        "length",
        "rotation_deg",
        "lost_length",
        "min_landmarks",
        "samples_per_unit",
        "lost",
        "samples",
    ] {
        assert!(v.get(key).is_some(), "route.json lacks {key}");
    }
    let f = v["localized_fraction"].as_f64().unwrap();
    assert!(f > 0.0 && f < 1.0);
    let lost = v["lost"].as_array().unwrap();
    assert!(!lost.is_empty());
    for l in lost {
        for key in [
            "from",
            "to",
            "length",
            "rotation_deg",
            "from_line",
            "to_line",
        ] {
            assert!(l.get(key).is_some(), "a lost stretch lacks {key}");
        }
        assert_eq!(l["from"].as_array().unwrap().len(), 3);
    }
    let samples: Vec<(f64, f64, f64, bool)> = v["samples"]
        .as_array()
        .unwrap()
        .iter()
        .map(|s| {
            for key in [
                "x",
                "y",
                "theta_deg",
                "localized",
                "landmarks_seen",
                "from_line",
                "weight",
            ] {
                assert!(s.get(key).is_some(), "a sample lacks {key}");
            }
            (
                s["x"].as_f64().unwrap(),
                s["y"].as_f64().unwrap(),
                s["theta_deg"].as_f64().unwrap(),
                s["localized"].as_bool().unwrap(),
            )
        })
        .collect();
    assert!(samples.len() > 1000);
    assert_pose_test(&scene("u_shape.toml"), &samples);
}

/// A random route of a few poses whose straight drives stay in W.
fn random_route(s: &Scene, r: &mut common::Rng) -> Option<String> {
    let (lo, hi) = s.workspace.bbox();
    let mut poses: Vec<DVec2> = Vec::new();
    let mut text = String::from("x,y,theta_deg\n");
    for _ in 0..200 {
        if poses.len() == 4 {
            break;
        }
        let p = DVec2::new(r.range(lo.x, hi.x), r.range(lo.y, hi.y));
        let ok = s.workspace.contains(p)
            && poses
                .last()
                .is_none_or(|&q| pose::segment_in_w(&s.workspace, q, p));
        if ok {
            text.push_str(&format!("{},{},{}\n", p.x, p.y, r.range(-720.0, 720.0)));
            poses.push(p);
        }
    }
    (poses.len() >= 2).then_some(text)
}

#[test]
fn every_sample_called_localized_passes_the_pose_test_on_random_routes() {
    let mut r = common::Rng::new(11);
    let (mut checked, mut localized) = (0, 0);
    for seed in 0..24 {
        let s = common::random_scene(seed, 40);
        let Some(csv) = random_route(&s, &mut r) else {
            continue;
        };
        let c = check(&s, &csv);
        let v: Vec<_> = c
            .samples
            .iter()
            .map(|p| (p.x, p.y, p.theta_deg, p.localized))
            .collect();
        assert_pose_test(&s, &v);
        checked += v.len();
        localized += v.iter().filter(|p| p.3).count();
        // Lost stretches are exactly the maximal runs of lost samples.
        let runs = c
            .samples
            .windows(2)
            .filter(|w| w[0].localized && !w[1].localized)
            .count()
            + usize::from(!c.samples[0].localized);
        assert_eq!(runs, c.lost.len());
        assert!((0.0..=1.0).contains(&c.localized_fraction));
        assert_eq!(c.fully_localized, c.lost.is_empty());
    }
    assert!(checked > 1000 && localized > 0, "{checked} {localized}");
}

/// check-route on `text` in corridor (or `scene`): exit 2, the message names
/// the file and the line.
fn refused(scene_file: &str, text: &[u8], line: usize, what: &str) {
    let dir = tempfile::tempdir().unwrap();
    let route = dir.path().join("bad.csv");
    std::fs::write(&route, text).unwrap();
    let o = check_route_cli(
        &root().join("scenes").join(scene_file),
        &route,
        &dir.path().join("out"),
    );
    let err = String::from_utf8_lossy(&o.stderr);
    assert_eq!(o.status.code(), Some(2), "{err}");
    let at = format!("bad.csv:{line}:");
    assert!(err.contains(&at), "{err} lacks {at}");
    assert!(err.contains(what), "{err} lacks {what}");
    assert!(
        !dir.path().join("out").exists(),
        "nothing is written for a bad route"
    );
}

#[test]
fn malformed_route_files_exit_2_naming_the_line() {
    let c = "corridor.toml";
    refused(c, b"x,y,theta\n2,4,0\n", 1, "`header`");
    refused(c, b"", 1, "`header`");
    refused(c, b"x,y,theta_deg\n", 2, "no pose");
    refused(c, b"x,y,theta_deg\n2,4,0\n3,4\n", 3, "give three numbers");
    refused(
        c,
        b"x,y,theta_deg\n2,4,0\n3,4,0,1\n",
        3,
        "give three numbers",
    );
    refused(
        c,
        b"x,y,theta_deg\n2,4,0\n3,abc,0\n",
        3,
        "`y`: `abc` is not a number",
    );
    refused(
        c,
        b"x,y,theta_deg\n2,4,0\n\n3,4,NaN\n",
        4,
        "`theta_deg`: `NaN` is not a finite",
    );
    refused(c, b"x,y,theta_deg\n2,4,0\ninf,4,0\n", 3, "`x`");
    refused(
        c,
        b"x,y,theta_deg\n2,4,0\n-1,4,0\n",
        3,
        "outside the workspace",
    );
    // Between the rooms, south of the corridor: outside the outer ring.
    refused(
        c,
        b"x,y,theta_deg\n2,4,0\n11,1,0\n",
        3,
        "outside the workspace",
    );
    refused(
        c,
        b"x,y,theta_deg\n5,1,0\n15,1,0\n",
        3,
        "leaves the workspace",
    );
    refused(c, b"x,y,theta_deg\n2,4,0\n\xff\xfe,1,0\n", 3, "UTF-8");
    refused(
        "fig4.toml",
        b"x,y,theta_deg\n1,1,0\n6,4,0\n",
        3,
        "inside obstacle 0",
    );
}

#[test]
fn byte_order_mark_crlf_spaces_and_comments_are_accepted() {
    let s = scene("corridor.toml");
    let text = "\u{feff}# a comment\r\nx, y ,theta_deg\r\n2,4,0\r\n\r\n 8.5 ,4,0\r\n";
    let route = parse_route(text.as_bytes(), "bom.csv", &s.workspace).unwrap();
    assert_eq!(route.poses.len(), 2);
    assert_eq!(route.poses[1].pos, DVec2::new(8.5, 4.0));
    assert_eq!(route.poses[1].line, 5);
    let dir = tempfile::tempdir().unwrap();
    let file = dir.path().join("bom.csv");
    std::fs::write(&file, text).unwrap();
    let o = check_route_cli(&root().join("scenes/corridor.toml"), &file, dir.path());
    assert_eq!(
        o.status.code(),
        Some(0),
        "{}",
        String::from_utf8_lossy(&o.stderr)
    );
    assert_eq!(
        Route::load(&file, &s).unwrap(),
        Route {
            origin: file.display().to_string(),
            ..route
        }
    );
}

#[test]
fn one_pose_and_turns_on_the_spot_are_weighed_by_their_samples() {
    let s = scene("corridor.toml");
    let one = check(&s, "x,y,theta_deg\n2,4,0\n");
    assert_eq!(one.samples.len(), 1);
    assert_eq!(one.localized_fraction, 1.0);
    let spin = check(&s, "x,y,theta_deg\n2,4,0\n2,4,180\n");
    assert_eq!(spin.length, 0.0);
    let n = spin.samples.len();
    let good = spin.samples.iter().filter(|p| p.localized).count();
    // Equal weights inside, half at the ends.
    let want = (good as f64 - 0.5) / (n as f64 - 1.0);
    assert!(
        (spin.localized_fraction - want).abs() < 1e-9,
        "{} {want}",
        spin.localized_fraction
    );
    assert!(!spin.lost.is_empty() && spin.lost[0].length == 0.0);
}

#[test]
fn the_route_room_imports_neither_render_nor_output() {
    for f in ["src/route/mod.rs", "src/route/parse.rs"] {
        let text = std::fs::read_to_string(root().join(f)).unwrap();
        assert!(
            !text.contains("crate::render") && !text.contains("crate::output"),
            "{f}"
        );
    }
}
