//! Issue 37, third round of hardening: answers that were silently wrong.
//! Each test names its item, is of the class of inputs the item names, and
//! failed on the code before its fix.

use crate::common::{Rng, bin, refused, stderr};
use glam::DVec2;
use locspace::error::Error;
use locspace::geometry::heading_deg;
use locspace::scene::{facing, parse_scene, same_marker_tolerance};
use locspace::{BackendChoice, Engine, Scene, SceneOverrides};
use std::path::Path;
use std::process::Output;

const U_SHAPE: &str = include_str!("../../scenes/u_shape.toml");

/// The line of `text` (1-based) that holds the `n`-th (0-based) match of
/// `needle`.
fn line_of(text: &str, needle: &str, n: usize) -> usize {
    let at = text.match_indices(needle).nth(n).expect("needle").0;
    1 + text[..at].matches('\n').count()
}

/// Every command that reads a scene, with what it needs besides the scene
/// (a route for check-route) and an output folder in `dir`.
fn every_command(scene: &Path, dir: &Path) -> Vec<Output> {
    let route = dir.join("route.csv");
    std::fs::write(&route, "x,y,theta_deg\n1,1,0\n2,1,0\n").unwrap();
    let out = dir.join("out");
    let runs: Vec<Vec<std::ffi::OsString>> = vec![
        vec!["build".into(), scene.into()],
        vec!["graph".into(), scene.into()],
        vec![
            "plan".into(),
            scene.into(),
            "--start".into(),
            "1,1,0".into(),
            "--goal".into(),
            "2,1,0".into(),
        ],
        vec![
            "optimize".into(),
            scene.into(),
            "--landmarks".into(),
            "2".into(),
        ],
        vec!["evaluate".into(), scene.into()],
        vec!["check-route".into(), scene.into(), route.into()],
    ];
    runs.into_iter()
        .map(|args| {
            let mut run = bin();
            run.args(&args)
                .args(["--backend", "cpu", "--resolution", "32"]);
            // evaluate's --out is --nav2's.
            if args[0] != "evaluate" {
                run.arg("--out").arg(&out);
            }
            run.output().unwrap()
        })
        .collect()
}

/// Item 7: `5,0,door` and `5,0,door copy` counted as two landmarks (l = 2
/// met by one physical marker). The scene file's copy is refused at its
/// line, naming the first one and its line, by every command alike.
#[test]
fn a_marker_listed_twice_in_a_scene_is_refused_by_every_command() {
    let dir = tempfile::tempdir().unwrap();
    let text = format!("{U_SHAPE}\n[[landmarks]]\nx = 5.0\ny = 0.0\nname = \"south again\"\n");
    let scene = dir.path().join("twice.toml");
    std::fs::write(&scene, &text).unwrap();
    let first = line_of(&text, "x = 5.0\ny = 0.0\nname = \"south\"", 0);
    let copy = line_of(&text, "x = 5.0\ny = 0.0\nname = \"south again\"", 0);
    for o in every_command(&scene, dir.path()) {
        refused(
            &o,
            &[
                &format!("twice.toml:{copy}: `landmarks[11]`"),
                &format!("landmarks[0] \"south\" (line {first})"),
                "count twice",
            ],
        );
    }
    assert!(
        !dir.path().join("out").exists(),
        "a refused run wrote files"
    );
}

/// Item 7, the other ways landmarks come in: `--landmarks-file` (named by
/// file and lines, in every command) and `evaluate --placements` (the line
/// of the placement, and both indices in it).
#[test]
fn a_marker_listed_twice_in_a_landmarks_file_or_a_placement_is_refused() {
    let dir = tempfile::tempdir().unwrap();
    let csv = dir.path().join("twice.csv");
    std::fs::write(&csv, "x,y,name\n5,0,door\n2,2,\n5,0,door copy\n").unwrap();
    let o = bin()
        .args(["build", "--backend", "cpu", "--resolution", "32", "--out"])
        .arg(dir.path().join("out"))
        .arg("--landmarks-file")
        .arg(&csv)
        .output()
        .unwrap();
    refused(
        &o,
        &[
            "twice.csv:4:",
            "landmark \"door copy\" is at the position (5, 0) of landmark \"door\" (line 2)",
        ],
    );
    let lines = dir.path().join("p.jsonl");
    std::fs::write(
        &lines,
        "{\"landmarks\": [[1, 0], [5, 0], [2, 2], [5, 0]]}\n{\"landmarks\": [[1, 0], [5, 0]]}\n",
    )
    .unwrap();
    let o = bin()
        .args(["evaluate", "--backend", "cpu", "--resolution", "32"])
        .arg("--placements")
        .arg(&lines)
        .output()
        .unwrap();
    assert_eq!(o.status.code(), Some(2), "{}", stderr(&o));
    let out = String::from_utf8(o.stdout).unwrap();
    let rows: Vec<serde_json::Value> = out
        .lines()
        .map(|l| serde_json::from_str(l).unwrap())
        .collect();
    let error = rows[0]["error"].as_str().expect("line 1 refused");
    assert!(
        error.contains("p.jsonl:1: landmarks[3] is at the position (5, 0) of landmarks[1]"),
        "{error}"
    );
    assert!(rows[1].get("error").is_none(), "{}", rows[1]);
}

/// Item 7, what "the same position" means: within 1e-6 of the workspace's
/// larger side (DESIGN.md 6). Pairs at 0.4 of it in every direction, on a
/// wall, at a corner and inside, are one marker; at 3 times it, two; in a
/// scene file and a landmarks file alike.
#[test]
fn landmarks_within_the_tolerance_are_one_marker_and_beyond_it_two() {
    let base = parse_scene(U_SHAPE, "u.toml", &SceneOverrides::default()).unwrap();
    let tol = same_marker_tolerance(&base.workspace);
    assert!(
        (tol - 1e-5).abs() < 1e-15,
        "{tol}: 1e-6 of the hall's 10 units"
    );
    let places = [
        DVec2::new(5.0, 0.0),
        DVec2::new(0.0, 0.0),
        DVec2::new(2.0, 2.0),
    ];
    let dirs = [(1.0, 0.0), (0.0, 1.0), (0.6, 0.8), (-0.8, 0.6)];
    for p in places {
        for (dx, dy) in dirs {
            for (k, one) in [(0.4, true), (3.0, false)] {
                let q = p + DVec2::new(dx, dy) * (k * tol);
                // Inside W: a point off a wall moves onto it or inward.
                let q = DVec2::new(q.x.max(0.0), q.y.max(0.0));
                let csv = format!("x,y\n{:?},{:?}\n{:?},{:?}\n", p.x, p.y, q.x, q.y);
                let from_file = base.with_landmarks_csv(&csv, "m.csv");
                let toml = format!(
                    "{}\n[[landmarks]]\nx = {:?}\ny = {:?}\n[[landmarks]]\nx = {:?}\ny = {:?}\n",
                    U_SHAPE.split("[[landmarks]]").next().unwrap(),
                    p.x,
                    p.y,
                    q.x,
                    q.y
                );
                let from_scene = parse_scene(&toml, "t.toml", &SceneOverrides::default());
                for (what, r) in [("csv", from_file), ("toml", from_scene)] {
                    match (one, r) {
                        (true, Err(Error::Invalid { message, .. })) => {
                            assert!(message.contains("count twice"), "{message}")
                        }
                        (false, Ok(s)) => {
                            assert_eq!(s.landmarks.len(), 2);
                            assert!(s.listed_twice().is_none());
                        }
                        (_, r) => panic!("{what} {p} {q} (one marker: {one}): {r:?}"),
                    }
                }
            }
        }
    }
}

/// A square room 10 x 10 with a square hole, whose walls give straight
/// walls (free cone pi), convex corners (pi/2) and the hole's corners,
/// reflex from the room (3 pi / 2).
const ROOM: &str = "[workspace]\nouter = [[0, 0], [10, 0], [10, 10], [0, 10]]\nholes = [[[4, 4], [6, 4], [6, 6], [4, 6]]]\n[sensor]\nrange = \"inf\"\nfov_deg = 360\nmin_landmarks = 1\n[grid]\nresolution = 20\ntheta_step_deg = 10\n";

/// `p` lies in W's interior: W holds it and points 1e-6 from it each way.
fn strictly_in(s: &Scene, p: DVec2) -> bool {
    let o = 1e-6;
    [(0.0, 0.0), (o, 0.0), (-o, 0.0), (0.0, o), (0.0, -o)]
        .iter()
        .all(|&(x, y)| s.workspace.contains(p + DVec2::new(x, y)))
}

/// Whether a step of 1e-3 along direction `a` from `b` enters W's interior.
fn leads_in(s: &Scene, b: DVec2, a: f64) -> bool {
    strictly_in(s, b + DVec2::new(a.cos(), a.sin()) * 1e-3)
}

/// Item 8: a marker whose cone holds no direction into the room (a
/// compass bearing or an outward normal) is refused naming the landmark,
/// the field and the wall's inward normal; one whose normal does not point
/// into the room, though part of its cone does, gets a warning (for the
/// binary to print); one facing the room gets neither. Judged by sampled
/// directions (every 1/3600 of the cone; normals and cones are whole
/// degrees and the walls axis-aligned, so a cone that meets the room meets
/// it over a degree at least), at random normals and cones on straight
/// walls, convex corners and the hole's reflex corners.
#[test]
fn a_marker_facing_into_its_wall_is_refused_and_one_facing_along_it_warned() {
    let spots = [
        DVec2::new(5.0, 0.0),
        DVec2::new(10.0, 3.0),
        DVec2::new(0.0, 0.0),
        DVec2::new(10.0, 10.0),
        DVec2::new(4.0, 4.0),
        DVec2::new(6.0, 5.0),
    ];
    let room = parse_scene(ROOM, "room", &SceneOverrides::default()).unwrap();
    let mut r = Rng::new(37);
    let (mut refusals, mut warnings, mut clean) = (0, 0, 0);
    for _ in 0..400 {
        let b = spots[r.below(spots.len())];
        let n_deg = r.range(-360.0, 360.0).round();
        let i_deg = r.range(5.0, 170.0).round();
        let text = format!(
            "{ROOM}[[landmarks]]\nx = {:?}\ny = {:?}\nname = \"m\"\nnormal_deg = {n_deg:?}\nmax_incidence_deg = {i_deg:?}\n",
            b.x, b.y
        );
        let (n, i) = (n_deg.to_radians(), i_deg.to_radians());
        let into = (0..=3600)
            .filter(|&k| leads_in(&room, b, n - i + 2.0 * i * k as f64 / 3600.0))
            .count();
        let case = format!("at {b} facing {n_deg} +-{i_deg}");
        match parse_scene(&text, "cone.toml", &SceneOverrides::default()) {
            Err(Error::Invalid { field, message, .. }) => {
                assert_eq!(field, "landmarks[0].normal_deg", "{message}");
                assert!(message.contains("can never be seen"), "{message}");
                assert!(message.contains("inward normal there is"), "{message}");
                assert_eq!(
                    into, 0,
                    "{case}: refused, yet {into} directions see the room"
                );
                refusals += 1;
            }
            Ok(s) => {
                assert!(into > 0, "{case}: accepted, but no direction sees the room");
                let f = facing(&s.workspace, b, n, i).expect("on a wall, with a cone");
                assert_eq!(f.into_room, leads_in(&room, b, n), "{case}");
                let warned = s.marker_warnings();
                if f.into_room {
                    assert!(warned.is_empty(), "{case}: {warned:?}");
                    clean += 1;
                } else {
                    assert_eq!(warned.len(), 1, "{case}: {warned:?}");
                    assert!(warned[0].contains("landmarks[0] \"m\""), "{}", warned[0]);
                    assert!(
                        warned[0].contains("along or into its wall"),
                        "{}",
                        warned[0]
                    );
                    warnings += 1;
                }
            }
            Err(e) => panic!("{case}: {e}"),
        }
    }
    assert!(
        refusals > 30 && warnings > 30 && clean > 30,
        "{refusals} {warnings} {clean}"
    );
}

/// Item 8: what the refusal says is so: such a marker, forced past the
/// check, counts in no voxel (with l = 1 and an opening of 360 degrees,
/// nothing is localizable from it alone).
#[test]
fn a_refused_marker_would_count_in_no_voxel() {
    let text = format!("{ROOM}[[landmarks]]\nx = 5.0\ny = 0.0\n");
    let mut s = parse_scene(&text, "room", &SceneOverrides::default()).unwrap();
    let engine = |s: &Scene| {
        let e = Engine::new(s, BackendChoice::Cpu, None).unwrap();
        e.build(&s.landmark_positions(), None)
            .unwrap()
            .measures
            .localizable_voxels
    };
    assert!(engine(&s) > 0, "facing the room, it counts");
    for n_deg in [-90.0f64, -60.0, -120.0, 270.0] {
        s.landmarks[0].marker.normal = Some(n_deg.to_radians());
        s.landmarks[0].marker.max_incidence = 29f64.to_radians();
        let f = facing(
            &s.workspace,
            s.landmarks[0].pos,
            n_deg.to_radians(),
            29f64.to_radians(),
        );
        assert!(f.unwrap().seen <= 1e-9, "{n_deg}");
        assert_eq!(engine(&s), 0, "normal {n_deg}");
    }
}

/// Item 8 from the command line: the refusal names the file's line and
/// the inward normal; the warning is printed and the build goes on.
#[test]
fn the_binary_refuses_a_blind_marker_and_warns_of_one_along_its_wall() {
    let dir = tempfile::tempdir().unwrap();
    let run = |normal: &str| {
        let csv = dir.path().join("cone.csv");
        std::fs::write(
            &csv,
            format!("x,y,normal_deg,max_incidence_deg\n2,2,,\n5,0,{normal},60\n"),
        )
        .unwrap();
        bin()
            .args(["build", "--backend", "cpu", "--resolution", "32", "--out"])
            .arg(dir.path().join("out"))
            .arg("--landmarks-file")
            .arg(&csv)
            .output()
            .unwrap()
    };
    refused(
        &run("-90"),
        &[
            "cone.csv:3: `normal_deg`",
            "can never be seen",
            "inward normal there is 90 degrees",
        ],
    );
    let o = run("0");
    assert_eq!(o.status.code(), Some(0), "{}", stderr(&o));
    let e = stderr(&o);
    assert!(e.contains("warning: "), "{e}");
    assert!(
        e.contains("cone.csv: landmarks[1] at (5, 0) faces 0 degrees"),
        "{e}"
    );
    assert!(e.contains("only 60 of its cone's 120 degrees"), "{e}");
    let o = run("90");
    assert_eq!(o.status.code(), Some(0), "{}", stderr(&o));
    assert!(!stderr(&o).contains("warning"), "{}", stderr(&o));
}

const SENSORS: &str = "[workspace]\nouter = [[0, 0], [10, 0], [10, 10], [0, 10]]\n[sensor]\nmin_landmarks = 2\n[grid]\nresolution = 32\ntheta_step_deg = 10\n";

/// Item 14: `[[sensors]]` #0 named "sensor 1" and #1 unnamed (whose
/// default name is "sensor 1"): every command refuses it alike, at the
/// `[[sensors]]` line of the unnamed one; a repeated explicit name at its
/// `name` line.
#[test]
fn two_sensors_of_one_name_are_refused_alike_by_every_command() {
    let dir = tempfile::tempdir().unwrap();
    let head = "[[sensors]]\nfov_deg = 180\nrange = 5\n";
    let cases = [
        (
            format!("{SENSORS}[[sensors]]\nname = \"sensor 1\"\nfov_deg = 180\nrange = 5\n{head}"),
            "[[sensors]]",
            1,
            "its default name \"sensor 1\" is already the name of sensors[0]",
        ),
        (
            format!("{SENSORS}{head}[[sensors]]\nname = \"sensor 0\"\nfov_deg = 180\nrange = 5\n"),
            "name = ",
            0,
            "\"sensor 0\" is already the name of sensors[0]",
        ),
    ];
    for (text, needle, nth, words) in cases {
        let scene = dir.path().join("sensors.toml");
        std::fs::write(&scene, &text).unwrap();
        let line = line_of(&text, needle, nth);
        let at = format!("sensors.toml:{line}: `sensors[1].name`");
        for o in every_command(&scene, dir.path()) {
            refused(&o, &[&at, words]);
        }
    }
}

/// Item 14, the class: any mix of named and unnamed sensors is read iff
/// the names it ends with are distinct, and an accepted scene reads back
/// from its own file with the same names.
#[test]
fn sensor_names_are_distinct_whether_given_or_defaulted() {
    let mut r = Rng::new(14);
    let (mut ok, mut bad) = (0, 0);
    for _ in 0..300 {
        let count = 1 + r.below(4);
        let mut text = SENSORS.to_string();
        let mut names = Vec::new();
        for s in 0..count {
            text.push_str("[[sensors]]\nfov_deg = 180\nrange = 5\n");
            let name = match r.below(3) {
                0 => format!("sensor {s}"),
                1 => {
                    let n = format!("sensor {}", r.below(4));
                    text.push_str(&format!("name = \"{n}\"\n"));
                    n
                }
                _ => {
                    let n = ["front", "rear"][r.below(2)].to_string();
                    text.push_str(&format!("name = \"{n}\"\n"));
                    n
                }
            };
            names.push(name);
        }
        let distinct = (0..names.len()).all(|a| !names[a + 1..].contains(&names[a]));
        match parse_scene(&text, "s.toml", &SceneOverrides::default()) {
            Ok(s) => {
                assert!(distinct, "{names:?} accepted:\n{text}");
                let got: Vec<&str> = s.sensors.list.iter().map(|h| h.name.as_str()).collect();
                assert_eq!(got, names);
                let back = parse_scene(&s.to_toml(), "back", &SceneOverrides::default()).unwrap();
                assert_eq!(back.sensors, s.sensors);
                ok += 1;
            }
            Err(e) => {
                assert!(!distinct, "{names:?} refused: {e}\n{text}");
                assert!(e.to_string().contains("is already the name of"), "{e}");
                bad += 1;
            }
        }
    }
    assert!(ok > 50 && bad > 50, "{ok} {bad}");
}

/// The exact remainder of `x` modulo 360, in [0, 360), as a correctly
/// rounded f64: from the integer and fraction parts of |x| (both exact in
/// f64), in integers for the integer part.
fn exact_heading(x: f64) -> f64 {
    let a = x.abs();
    let whole = a.trunc();
    let frac = a - whole;
    // whole = m 2^e with an integer m < 2^53.
    let bits = whole.to_bits();
    let exp = ((bits >> 52) & 0x7ff) as i64;
    let m_mod = if whole == 0.0 {
        0u128
    } else {
        let mant = ((bits & ((1u64 << 52) - 1)) | (1u64 << 52)) as u128;
        let e = exp - 1075;
        let (mant, e) = if e < 0 {
            (mant >> (-e) as u32, 0)
        } else {
            (mant, e)
        };
        let mut p = 1u128;
        for _ in 0..e {
            p = (p * 2) % 360;
        }
        (mant % 360) * p % 360
    };
    // |x| mod 360 exactly: m_mod + frac, an integer below 360 and a
    // fraction whose bits lie within f64's reach of it.
    let r = m_mod as f64 + frac;
    let v = if x < 0.0 && r != 0.0 { 360.0 - r } else { r };
    if v >= 360.0 { 0.0 } else { v }
}

/// Item 18: a heading is reduced modulo 360 in degrees, exactly, whatever
/// its size or sign (-1e20 is 80, not 280): against the exact remainder
/// on headings of every magnitude up to 1e300, both signs.
#[test]
fn huge_and_negative_headings_reduce_exactly() {
    assert_eq!(heading_deg(-1e20), 80.0);
    assert_eq!(heading_deg(1e20), 280.0);
    let mut r = Rng::new(18);
    for _ in 0..20_000 {
        let mag = 10f64.powf(r.range(-3.0, 300.0));
        let x = if r.chance(0.5) { -mag } else { mag };
        let x = if r.chance(0.3) { x.round() } else { x };
        let got = heading_deg(x);
        assert!((0.0..360.0).contains(&got), "{x}: {got}");
        assert_eq!(got, exact_heading(x), "{x:e}");
    }
}

/// Item 18 end to end: a route, a `plan --start` and a scene's `[[plan]]`
/// given -1e20 degrees are the ones given 80.
#[test]
fn a_heading_of_minus_1e20_is_80_degrees_in_routes_and_plans() {
    let dir = tempfile::tempdir().unwrap();
    let check = |theta: &str| {
        let route = dir.path().join(format!("r{theta}.csv"));
        std::fs::write(&route, format!("x,y,theta_deg\n1,1,0\n2,1,{theta}\n")).unwrap();
        let out = dir.path().join(format!("out{theta}"));
        let o = bin()
            .args(["check-route", "scenes/u_shape.toml"])
            .arg(&route)
            .args(["--backend", "cpu", "--resolution", "32", "--out"])
            .arg(&out)
            .output()
            .unwrap();
        assert!(matches!(o.status.code(), Some(0 | 4)), "{}", stderr(&o));
        let j: serde_json::Value =
            serde_json::from_str(&std::fs::read_to_string(out.join("route.json")).unwrap())
                .unwrap();
        j["samples"].clone()
    };
    // From 0 to -1e20 = 80 degrees: a turn of +80, as from 0 to 80.
    let samples = check("-1e20");
    assert_eq!(samples, check("80"));
    let last = &samples.as_array().unwrap().last().unwrap()["theta_deg"];
    assert_eq!(last, 80.0);
    // The planner's query, from the scene and from --start.
    let text = format!("{U_SHAPE}\n[[plan]]\nstart = [1.0, 1.0, -1e20]\ngoal = [2.0, 1.0, 80.0]\n");
    let s = parse_scene(&text, "p.toml", &SceneOverrides::default()).unwrap();
    assert_eq!(s.plans[0].start[2], 80f64.to_radians());
    assert_eq!(s.plans[0].start[2], s.plans[0].goal[2]);
    let plan = |start: &str| {
        let out = dir.path().join(format!("plan{start}"));
        let o = bin()
            .args([
                "plan",
                "scenes/corridor.toml",
                "--backend",
                "cpu",
                "--resolution",
                "48",
            ])
            .args(["--start", start, "--goal", "16,1.2,50", "--out"])
            .arg(&out)
            .output()
            .unwrap();
        let j: serde_json::Value = match std::fs::read_to_string(out.join("plan.json")) {
            Ok(t) => serde_json::from_str(&t).unwrap(),
            Err(_) => panic!("{}", stderr(&o)),
        };
        assert_eq!(j["found"], true, "{}", stderr(&o));
        j["waypoints"].clone()
    };
    // 340 + 360 x 2^40: an integer f64 holds exactly, 1.1e12 turns.
    let huge = 340.0 + 360.0 * 2f64.powi(40);
    assert_eq!(plan(&format!("3,6.5,{huge:?}")), plan("3,6.5,340"));
}
