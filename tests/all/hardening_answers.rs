//! Issue 37, third round of hardening: answers that were silently wrong.
//! Each test names its item, is of the class of inputs the item names, and
//! failed on the code before its fix.

use crate::common::bin;
use glam::DVec2;
use locspace::SceneOverrides;
use locspace::error::Error;
use locspace::scene::{parse_scene, same_marker_tolerance};
use std::path::Path;
use std::process::Output;

fn stderr(o: &Output) -> String {
    String::from_utf8_lossy(&o.stderr).into_owned()
}

fn refused(o: &Output, words: &[&str]) {
    let e = stderr(o);
    assert_eq!(o.status.code(), Some(2), "{e}");
    for w in words {
        assert!(e.contains(w), "{w:?} not in: {e}");
    }
    assert!(!e.contains("internal error"), "{e}");
}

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
