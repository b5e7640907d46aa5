//! Reliable paths (paper section 5): every returned trajectory is checked
//! here again, independently of the planner's own verification, by dense
//! sampling with the f64 pose test; plus the Fig. 8 pan case, the corridor,
//! blind mode and bad queries.

use crate::common::{Rng, random_scene};
use glam::DVec2;
use locspace::planner::{NoPathKind, Outcome, Plan, PlanOptions, Planner, angdiff};
use locspace::robot::RobotSpace;
use locspace::scene::{PlanQuery, Robot};
use locspace::{BackendChoice, Engine, Error, Scene, SceneOverrides, pose};
use std::path::Path;

fn scene(name: &str, res: Option<u32>) -> Scene {
    let p = format!("{}/scenes/{name}", env!("CARGO_MANIFEST_DIR"));
    Scene::load(
        Path::new(&p),
        &SceneOverrides {
            resolution: res,
            ..Default::default()
        },
    )
    .unwrap()
}

fn robot_space(s: &Scene) -> RobotSpace {
    let e = Engine::new(s, BackendChoice::Cpu, None).unwrap();
    let b = e.build(&s.landmark_positions(), None).unwrap();
    RobotSpace::new(s, e.grid(), e.free(), &b.localizable).unwrap()
}

/// The test's own check of a trajectory: motion is the linear interpolation
/// of x, y, theta (short way) and beta; extern motion keeps >= l landmarks
/// in view; intern-only segments keep x, y, theta still; the robot's disk
/// stays in W; the pan stays within its limit. Returns poses checked.
fn verify(s: &Scene, rs: &RobotSpace, q: &PlanQuery, p: &Plan) -> usize {
    let lms = s.landmark_positions();
    let ws = &s.workspace;
    let w = &p.waypoints;
    assert_eq!(p.segments.len() + 1, w.len());
    let first = &w[0];
    let last = w.last().unwrap();
    assert!((first.x - q.start[0]).abs() < 1e-9 && (first.y - q.start[1]).abs() < 1e-9);
    assert!(angdiff(first.theta_deg.to_radians(), q.start[2]).abs() < 1e-9);
    assert!((first.beta_deg.to_radians() - q.start_pan).abs() < 1e-9);
    assert!((last.x - q.goal[0]).abs() < 1e-9 && (last.y - q.goal[1]).abs() < 1e-9);
    assert!(angdiff(last.theta_deg.to_radians(), q.goal[2]).abs() < 1e-9);
    assert!((last.beta_deg.to_radians() - q.goal_pan).abs() < 1e-9);
    let mut checked = 0;
    let mut length = 0.0;
    for (n, seg) in p.segments.iter().enumerate() {
        let (a, b) = (&w[n], &w[n + 1]);
        let (pa, pb) = (DVec2::new(a.x, a.y), DVec2::new(b.x, b.y));
        let (ta, tb) = (a.theta_deg.to_radians(), b.theta_deg.to_radians());
        let (ba, bb) = (a.beta_deg.to_radians(), b.beta_deg.to_radians());
        let dth = angdiff(tb, ta);
        length += pa.distance(pb);
        if seg.intern_only {
            assert!(pa.distance(pb) < 1e-12 && dth.abs() < 1e-12, "segment {n}");
        }
        let steps = 400;
        for st in 0..=steps {
            let t = st as f64 / steps as f64;
            let x = pa + (pb - pa) * t;
            let th = ta + dth * t;
            let be = ba + (bb - ba) * t;
            checked += 1;
            assert!(be.abs() <= rs.pan_limit + 1e-9, "segment {n}: pan {be}");
            assert!(ws.contains(x));
            assert!(
                ws.boundary_distance(x).0 >= rs.radius - 1e-9,
                "segment {n}: robot hits a wall at {x:?}"
            );
            if !seg.intern_only && !seg.blind {
                assert!(
                    pose::localizable(ws, &s.sensors, &lms, x, th + be),
                    "{}: segment {n} leaves L at {x:?}, sensor {} deg",
                    s.origin,
                    (th + be).to_degrees()
                );
                for &l in &seg.landmarks_in_view {
                    assert!(pose::sees(ws, &s.sensors, x, th + be, lms[l]));
                }
            }
        }
    }
    assert!((length - p.total_length).abs() < 1e-6);
    assert_eq!(p.reliable, !p.segments.iter().any(|s| s.blind));
    checked
}

fn plan(s: &Scene, rs: &RobotSpace, q: &PlanQuery, opts: &PlanOptions) -> Outcome {
    Planner::new(s, rs).plan(q, opts).unwrap()
}

#[test]
fn every_shipped_plan_query_is_verified() {
    let mut queries = 0;
    for entry in std::fs::read_dir(concat!(env!("CARGO_MANIFEST_DIR"), "/scenes")).unwrap() {
        let path = entry.unwrap().path();
        if path.extension().is_none_or(|e| e != "toml") {
            continue;
        }
        let s = Scene::load(&path, &SceneOverrides::default()).unwrap();
        if s.plans.is_empty() {
            continue;
        }
        let rs = robot_space(&s);
        for q in &s.plans {
            match plan(&s, &rs, q, &PlanOptions::default()) {
                Outcome::Found(p) => {
                    assert!(p.reliable, "{}", path.display());
                    assert!(verify(&s, &rs, q, &p) > 1000);
                    assert!(p.verification.poses_checked > 0);
                    queries += 1;
                }
                Outcome::NoPath(n) => panic!("{}: {}", path.display(), n.reason),
            }
        }
    }
    assert!(queries >= 2);
}

#[test]
fn corridor_path_goes_through_the_neck_turning() {
    let s = scene("corridor.toml", None);
    let rs = robot_space(&s);
    let q = &s.plans[0];
    let Outcome::Found(p) = plan(&s, &rs, q, &PlanOptions::default()) else {
        panic!("no path");
    };
    verify(&s, &rs, q, &p);
    // From the west room (x < 8) to the east room (x > 12) through the neck.
    assert!(q.start[0] < 8.0 && q.goal[0] > 12.0);
    let w = &p.waypoints;
    let mut crossed = false;
    for (a, b) in w.iter().zip(w.iter().skip(1)) {
        if (a.x - 10.0) * (b.x - 10.0) <= 0.0 && a.x != b.x {
            let y = a.y + (b.y - a.y) * (10.0 - a.x) / (b.x - a.x);
            assert!((3.7..=4.3).contains(&y), "crosses x = 10 at y = {y}");
            crossed = true;
        }
    }
    assert!(crossed);
    // Turning: the robot's orientation changes by tens of degrees along the
    // way, and every extern segment keeps at least two landmarks in view.
    let (lo, hi) = w.iter().fold((f64::MAX, f64::MIN), |(lo, hi), x| {
        let t = angdiff(x.theta_deg.to_radians(), 0.0).to_degrees();
        (lo.min(t), hi.max(t))
    });
    assert!(hi - lo > 30.0, "orientation range {lo}..{hi}");
    for seg in &p.segments {
        assert!(seg.landmarks_in_view.len() >= 2, "{seg:?}");
    }
    assert_eq!(p.intern_only_segments, 0);
}

#[test]
fn pan_pointer_needs_exactly_one_pan_move() {
    let mut s = scene("pan_pointer.toml", None);
    let rs = robot_space(&s);
    let q = s.plans[0].clone();
    let Outcome::Found(p) = plan(&s, &rs, &q, &PlanOptions::default()) else {
        panic!("no path with a 45 degree pan");
    };
    verify(&s, &rs, &q, &p);
    assert_eq!(p.intern_only_segments, 1, "{:#?}", p.segments);
    assert!(p.reliable);
    // The robot never moves in the plane.
    assert!(p.total_length < 1e-9);
    // The pan sweep runs between the two landmarks: L1 seen before it, L2 after.
    let k = p.segments.iter().position(|x| x.intern_only).unwrap();
    assert!(
        p.segments[..k]
            .iter()
            .all(|x| x.landmarks_in_view == vec![0])
    );
    assert!(
        p.segments[k + 1..]
            .iter()
            .all(|x| x.landmarks_in_view == vec![1])
    );
    assert!(p.segments[k].landmarks_in_view.is_empty());

    // Pan limit 0: no reliable path, and the reason says why.
    s.robot = Some(Robot {
        radius: 0.3,
        pan_limit: 0.0,
    });
    let rs0 = robot_space(&s);
    match plan(&s, &rs0, &q, &PlanOptions::default()) {
        Outcome::NoPath(n) => {
            assert_eq!(n.kind, NoPathKind::Disconnected);
            assert!(n.reason.contains("different components"), "{}", n.reason);
            assert!(n.reason.contains("pan"), "{}", n.reason);
        }
        Outcome::Found(p) => panic!("found a path without pan: {p:?}"),
    }
    // With --allow-blind it turns in place outside L: blind, but no travel.
    let opts = PlanOptions {
        allow_blind: true,
        ..Default::default()
    };
    let Outcome::Found(b) = plan(&s, &rs0, &q, &opts) else {
        panic!("no blind path");
    };
    verify(&s, &rs0, &q, &b);
    assert!(!b.reliable);
    assert!(b.segments.iter().any(|x| x.blind));
    assert!(b.blind_length < 1e-9);
}

/// Issue 10 item 7, "Blind motion counts only distance": with pan limit 0
/// the pan pointer's blind path turned the base 13 degrees outside L and
/// reported nothing. The rotation is now reported, and it is what the pose
/// test finds on re-sampling; the search's blind part counts w * rotation.
#[test]
fn blind_rotation_is_reported_and_counted() {
    let mut s = scene("pan_pointer.toml", None);
    s.robot = Some(Robot {
        radius: 0.3,
        pan_limit: 0.0,
    });
    let rs = robot_space(&s);
    let q = s.plans[0].clone();
    let blind_plan = |w: f64| {
        let opts = PlanOptions {
            allow_blind: true,
            rotation_weight: w,
            ..Default::default()
        };
        match plan(&s, &rs, &q, &opts) {
            Outcome::Found(p) => {
                verify(&s, &rs, &q, &p);
                p
            }
            Outcome::NoPath(n) => panic!("no blind path: {}", n.reason),
        }
    };
    let p = blind_plan(1.0);
    assert!(!p.reliable);
    assert!(p.blind_length < 1e-9, "{}", p.blind_length);
    assert!(p.blind_rotation_deg > 0.0, "{}", p.blind_rotation_deg);

    // Re-sample every extern segment with the pose test: the robot's
    // rotation on the segments where the sensor pose leaves L is the
    // reported figure; the rotation between samples that are not
    // localizable is part of it.
    let lms = s.landmark_positions();
    let w = &p.waypoints;
    let (mut on_segments, mut between_samples) = (0.0, 0.0);
    for (n, seg) in p.segments.iter().enumerate() {
        if seg.intern_only {
            continue;
        }
        let (a, b) = (&w[n], &w[n + 1]);
        let (pa, pb) = (DVec2::new(a.x, a.y), DVec2::new(b.x, b.y));
        let ta = a.theta_deg.to_radians();
        let dth = angdiff(b.theta_deg.to_radians(), ta);
        let (ba, bb) = (a.beta_deg.to_radians(), b.beta_deg.to_radians());
        let steps = 400;
        let ok: Vec<bool> = (0..=steps)
            .map(|st| {
                let t = st as f64 / steps as f64;
                let sensor = ta + dth * t + ba + (bb - ba) * t;
                pose::localizable(&s.workspace, &s.sensors, &lms, pa + (pb - pa) * t, sensor)
            })
            .collect();
        if ok.contains(&false) {
            assert!(seg.blind, "segment {n} leaves L but is not marked blind");
            on_segments += dth.abs().to_degrees();
        }
        for st in 0..steps {
            if !ok[st] || !ok[st + 1] {
                between_samples += dth.abs().to_degrees() / steps as f64;
            }
        }
    }
    assert!(
        (on_segments - p.blind_rotation_deg).abs() < 1e-9,
        "re-sampled {on_segments} deg, reported {} deg",
        p.blind_rotation_deg
    );
    assert!(between_samples > 0.0 && between_samples <= p.blind_rotation_deg + 1e-9);

    // Counted: at w = 1 the search travels to where the two landmarks'
    // bearings are closest rather than turn blind on the spot; at w = 0
    // rotation is free, blind or not, and it turns on the spot.
    let free = blind_plan(0.0);
    assert!(free.total_length < 1e-9, "{}", free.total_length);
    assert!(p.total_length > 1.0, "{}", p.total_length);
    assert!(
        free.blind_rotation_deg > p.blind_rotation_deg + 10.0,
        "w = 0: {} deg blind, w = 1: {} deg",
        free.blind_rotation_deg,
        p.blind_rotation_deg
    );
}

#[test]
fn blind_mode_minimises_and_reports_the_blind_stretch() {
    let s = scene("corridor.toml", Some(96));
    let rs = robot_space(&s);
    // Deep in the west room, off the corridor's axis: nothing in view.
    let q = PlanQuery {
        start: [1.0, 1.0, 0.0],
        goal: s.plans[0].goal,
        start_pan: 0.0,
        goal_pan: 0.0,
    };
    match plan(&s, &rs, &q, &PlanOptions::default()) {
        Outcome::NoPath(n) => {
            assert_eq!(n.kind, NoPathKind::StartNotLocalizable, "{}", n.reason);
            assert!(n.reason.contains("not localizable"));
        }
        Outcome::Found(_) => panic!("start should not be localizable"),
    }
    let opts = PlanOptions {
        allow_blind: true,
        ..Default::default()
    };
    let Outcome::Found(p) = plan(&s, &rs, &q, &opts) else {
        panic!("no blind path");
    };
    verify(&s, &rs, &q, &p);
    assert!(!p.reliable);
    assert!(p.blind_length > 0.0);
    assert!(p.longest_blind_stretch > 0.0 && p.longest_blind_stretch <= p.blind_length + 1e-9);
    // It goes blind only until it reaches L, then stays in it: blind travel
    // is well below the whole length.
    assert!(
        p.blind_length < 0.8 * p.total_length,
        "{} of {}",
        p.blind_length,
        p.total_length
    );
    let sum: f64 = p
        .segments
        .iter()
        .filter(|x| x.blind)
        .map(|x| x.length)
        .sum();
    assert!((sum - p.blind_length).abs() < 1e-9);
}

#[test]
fn random_scenes_paths_are_verified() {
    let mut found = 0;
    let mut tried = 0;
    for seed in 0..30 {
        let mut s = random_scene(900 + seed, 40);
        let mut r = Rng::new(seed);
        let step = s.grid.theta_step();
        s.robot = Some(Robot {
            radius: [0.0, 0.1, 0.25][r.below(3)],
            pan_limit: [0.0, 2.0 * step, 45f64.to_radians()][r.below(3)],
        });
        let e = Engine::new(&s, BackendChoice::Cpu, None).unwrap();
        let b = e.build(&s.landmark_positions(), None).unwrap();
        let Ok(rs) = RobotSpace::new(&s, e.grid(), e.free(), &b.localizable) else {
            continue;
        };
        let g = *e.grid();
        let vox: Vec<usize> = (0..g.voxels()).filter(|&x| rs.sensor_loc[x] != 0).collect();
        if vox.is_empty() {
            continue;
        }
        for _ in 0..3 {
            let pick = |r: &mut Rng| {
                let x = vox[r.below(vox.len())];
                let (k, i, j) = (x / g.cells(), (x / g.nx) % g.ny, x % g.nx);
                let p = g.to_scene(DVec2::new(j as f64 + r.f64(), i as f64 + r.f64()));
                [p.x, p.y, g.theta(k) + (r.f64() - 0.5) * step]
            };
            let q = PlanQuery {
                start: pick(&mut r),
                goal: pick(&mut r),
                start_pan: 0.0,
                goal_pan: 0.0,
            };
            tried += 1;
            match Planner::new(&s, &rs).plan(&q, &PlanOptions::default()) {
                Ok(Outcome::Found(p)) => {
                    verify(&s, &rs, &q, &p);
                    found += 1;
                }
                Ok(Outcome::NoPath(n)) => assert_eq!(n.kind, NoPathKind::Disconnected),
                // The sampled point's cell holds the voxel, so it fits.
                Err(e) => panic!("seed {seed}: {e}"),
            }
        }
    }
    assert!(tried > 30);
    assert!(
        found >= 10,
        "only {found} of {tried} random queries found a path"
    );
}

#[test]
fn bad_queries_are_refused_clearly() {
    let text = r#"
[workspace]
outer = [[0, 0], [10, 0], [10, 10], [0, 10]]
holes = [[[4, 4], [6, 4], [6, 6], [4, 6]]]
[sensor]
range = "inf"
fov_deg = 90
min_landmarks = 1
[grid]
resolution = 40
theta_step_deg = 10
[robot]
radius = 0.5
pan_limit_deg = 20
[[landmarks]]
x = 0.0
y = 5.0
"#;
    let s = locspace::scene::parse_scene(text, "room.toml", &SceneOverrides::default()).unwrap();
    let rs = robot_space(&s);
    let pl = Planner::new(&s, &rs);
    let ok = [2.0, 2.0, 180.0f64.to_radians()];
    let q = |start: [f64; 3], start_pan: f64| PlanQuery {
        start,
        goal: ok,
        start_pan,
        goal_pan: 0.0,
    };
    let err = |qq: PlanQuery| match pl.plan(&qq, &PlanOptions::default()) {
        Err(Error::Query(m)) => m,
        other => panic!("expected a query error, got {other:?}"),
    };
    let m = err(q([12.0, 2.0, 0.0], 0.0));
    assert!(m.contains("start (12, 2) is outside the workspace"), "{m}");
    let m = err(q([5.0, 5.0, 0.0], 0.0));
    assert!(m.contains("inside obstacle 0 (workspace.holes[0])"), "{m}");
    let m = err(q([0.2, 2.0, 0.0], 0.0));
    assert!(
        m.contains("robot (radius 0.5) cannot stand at start"),
        "{m}"
    );
    let m = err(q([2.0, 2.0, 0.0], 30f64.to_radians()));
    assert!(m.contains("beyond the pan limit"), "{m}");
    let m = err(PlanQuery {
        start: ok,
        goal: [-1.0, 3.0, 0.0],
        start_pan: 0.0,
        goal_pan: 0.0,
    });
    assert!(m.contains("goal (-1, 3) is outside"), "{m}");
}

fn run(args: &[&str], out: &Path) -> (i32, String) {
    let o = std::process::Command::new(env!("CARGO_BIN_EXE_locspace-gpu"))
        .args(args)
        .arg("--out")
        .arg(out)
        .output()
        .unwrap();
    (
        o.status.code().unwrap_or(-1),
        format!(
            "{}{}",
            String::from_utf8_lossy(&o.stdout),
            String::from_utf8_lossy(&o.stderr)
        ),
    )
}

#[test]
fn plan_command_exit_codes_and_files() {
    let dir = tempfile::tempdir().unwrap();
    let pan = concat!(env!("CARGO_MANIFEST_DIR"), "/scenes/pan_pointer.toml");
    let (code, text) = run(&["plan", pan, "--backend", "cpu"], dir.path());
    assert_eq!(code, 0, "{text}");
    let v: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(dir.path().join("plan.json")).unwrap())
            .unwrap();
    assert_eq!(v["reliable"], true);
    assert_eq!(v["found"], true);
    assert_eq!(v["intern_only_segments"], 1);
    let wp = v["waypoints"].as_array().unwrap();
    for key in ["x", "y", "theta_deg", "beta_deg"] {
        assert!(wp[0][key].is_number(), "{key}");
    }
    let segs = v["segments"].as_array().unwrap();
    assert_eq!(segs.len(), wp.len() - 1);
    for key in ["intern_only", "blind"] {
        assert!(segs[0][key].is_boolean());
    }
    assert!(segs[0]["landmarks_in_view"].is_array());
    for key in [
        "total_length",
        "total_rotation_deg",
        "blind_length",
        "blind_rotation_deg",
        "longest_blind_stretch",
    ] {
        assert!(v[key].is_number(), "{key}");
    }
    assert!(dir.path().join("plan.png").is_file());
    assert!(dir.path().join("plan_3d.png").is_file());

    // No reliable path: exit 3 with the reason, plan.json says so.
    let (code, text) = run(
        &["plan", pan, "--backend", "cpu", "--pan-limit", "0"],
        dir.path(),
    );
    assert_eq!(code, 3, "{text}");
    assert!(text.contains("no reliable path"), "{text}");
    let v: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(dir.path().join("plan.json")).unwrap())
            .unwrap();
    assert_eq!(v["found"], false);
    assert_eq!(v["kind"], "disconnected");

    // A bad query: exit 2 with the message.
    let (code, text) = run(
        &[
            "plan",
            pan,
            "--backend",
            "cpu",
            "--resolution",
            "64",
            "--start",
            "11,5,0",
            "--goal",
            "5,5,0",
        ],
        dir.path(),
    );
    assert_eq!(code, 2, "{text}");
    assert!(text.contains("outside the workspace"), "{text}");

    // A radius that leaves no cell: exit 2, naming the field.
    let (code, text) = run(
        &[
            "plan",
            pan,
            "--backend",
            "cpu",
            "--resolution",
            "32",
            "--radius",
            "7",
        ],
        dir.path(),
    );
    assert_eq!(code, 2, "{text}");
    assert!(text.contains("robot.radius"), "{text}");
}
