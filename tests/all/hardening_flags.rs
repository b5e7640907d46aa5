//! Issue 37, third round of hardening: flags silently ignored, advice that
//! misleads, files named by what is wrong with them. Each test names its
//! item; a class of flags is listed from what the binary defines (its
//! `--help`); each failed on the code before its fix.

use crate::common::bin;
use locspace::SceneOverrides;
use locspace::grid::Grid;
use locspace::planner::PlanOptions;
use locspace::scene::parse_scene;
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

/// Item 19: `plan --rotation-weight 1e308` answered "cost inf". A weight
/// below 0 or above the largest whose cost cannot overflow on the grid is
/// refused with the range, before L is built; the largest itself plans a
/// path of finite cost.
#[test]
fn a_rotation_weight_that_overflows_the_cost_is_refused_with_the_range() {
    let dir = tempfile::tempdir().unwrap();
    let text = std::fs::read_to_string("scenes/corridor.toml").unwrap();
    let ov = SceneOverrides {
        resolution: Some(64),
        ..Default::default()
    };
    let scene = parse_scene(&text, "corridor", &ov).unwrap();
    let max = PlanOptions::max_rotation_weight(&Grid::new(&scene).unwrap());
    let plan = |w: String| {
        let out = dir.path().join(format!("plan{w}"));
        let o = bin()
            .args([
                "plan",
                "scenes/corridor.toml",
                "--backend",
                "cpu",
                "--resolution",
                "64",
            ])
            .args(["--rotation-weight", &w, "--out"])
            .arg(&out)
            .output()
            .unwrap();
        (o, out)
    };
    let range = format!("give a weight from 0 to {}", locspace::fmt::short(max));
    for w in [
        "1e308".to_string(),
        "-1".into(),
        format!("{:?}", max * 1.000001),
    ] {
        let (o, out) = plan(w.clone());
        refused(&o, &["error: --rotation-weight ", &range]);
        assert!(!out.exists(), "{w}: files written");
    }
    let (o, out) = plan(format!("{max:?}"));
    assert_eq!(o.status.code(), Some(0), "{}", stderr(&o));
    let j: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(out.join("plan.json")).unwrap()).unwrap();
    assert_eq!(j["found"], true);
    let cost = j["cost"].as_f64().expect("a finite cost (JSON has no inf)");
    assert!(cost.is_finite() && cost > 0.0, "{cost}");
}
