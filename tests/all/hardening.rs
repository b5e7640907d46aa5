//! Regression tests for what a hostile but ordinary user broke (issue 10),
//! each named after the defect. They run the release-like test binary as a
//! user would.

use crate::common::paused::Paused;
use locspace::optimize::sweep::{self, Hooks, SweepConfig};
use locspace::optimize::{Objective, PlacementMode};
use locspace::output::sweep::SweepFolder;
use locspace::{BackendChoice, Scene, SceneOverrides};
use std::path::Path;
use std::process::{Command, Output, Stdio};

use crate::common::{bin, stderr};

fn run(args: &[&str]) -> Output {
    bin().args(args).output().expect("the binary runs")
}

/// Runs with stdout (or stderr) a pipe whose reader has gone away.
fn with_closed(args: &[&str], close_stderr: bool) -> std::process::ExitStatus {
    let mut c = bin();
    c.args(args).stdin(Stdio::null());
    if close_stderr {
        c.stdout(Stdio::null()).stderr(Stdio::piped());
    } else {
        c.stdout(Stdio::piped()).stderr(Stdio::null());
    }
    let mut child = c.spawn().expect("the binary starts");
    drop(child.stdout.take());
    drop(child.stderr.take());
    child.wait().expect("the binary ends")
}

#[test]
fn closed_stdout_does_not_panic_and_files_are_still_written() {
    let dir = tempfile::tempdir().unwrap();
    let d = |s: &str| dir.path().join(s).display().to_string();
    let cases: Vec<(Vec<String>, Option<&str>)> = vec![
        (vec!["adapters".into()], None),
        (
            vec![
                "plan".into(),
                "scenes/corridor.toml".into(),
                "--backend".into(),
                "cpu".into(),
                "--out".into(),
                d("plan"),
            ],
            Some("plan/plan.json"),
        ),
        (
            vec![
                "build".into(),
                "--resolution".into(),
                "48".into(),
                "--backend".into(),
                "cpu".into(),
                "--out".into(),
                d("build"),
            ],
            Some("build/report.json"),
        ),
        (
            vec![
                "graph".into(),
                "--resolution".into(),
                "48".into(),
                "--backend".into(),
                "cpu".into(),
                "--out".into(),
                d("graph"),
            ],
            Some("graph/graph.json"),
        ),
        (
            vec![
                "evaluate".into(),
                "--resolution".into(),
                "48".into(),
                "--backend".into(),
                "cpu".into(),
            ],
            None,
        ),
    ];
    for (args, file) in cases {
        let a: Vec<&str> = args.iter().map(|s| s.as_str()).collect();
        let status = with_closed(&a, false);
        assert_eq!(
            status.code(),
            Some(0),
            "{args:?} with stdout closed: {status}"
        );
        if let Some(f) = file {
            assert!(dir.path().join(f).exists(), "{args:?} did not write {f}");
        }
    }
}

#[test]
fn closed_stderr_does_not_kill_optimize_progress() {
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path().join("o").display().to_string();
    let status = with_closed(
        &[
            "optimize",
            "--landmarks",
            "3",
            "--budget",
            "40",
            "--population",
            "6",
            "--resolution",
            "32",
            "--backend",
            "cpu",
            "--out",
            &out,
        ],
        true,
    );
    assert_eq!(status.code(), Some(0), "{status}");
    assert!(dir.path().join("o/results.json").exists());
}

#[test]
fn non_finite_flags_are_refused_not_ignored() {
    for args in [
        &["graph", "--layer-deg=nan"][..],
        &["graph", "--layer-deg=inf"],
        &["plan", "scenes/pan_pointer.toml", "--start-pan=nan"],
        &["build", "--fov", "nan"],
        &["plan", "scenes/corridor.toml", "--rotation-weight", "inf"],
    ] {
        let o = run(args);
        assert_eq!(o.status.code(), Some(2), "{args:?}: {}", stderr(&o));
        assert!(stderr(&o).contains("finite"), "{args:?}: {}", stderr(&o));
    }
}

#[test]
fn start_pan_flag_applies_to_the_scenes_own_queries() {
    // pan_pointer's pan limit is 45 degrees: a start pan of 90 must be seen
    // (and refused as beyond the limit), not silently replaced by 0.
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path().display().to_string();
    let o = run(&[
        "plan",
        "scenes/pan_pointer.toml",
        "--backend",
        "cpu",
        "--start-pan",
        "90",
        "--out",
        &out,
    ]);
    assert_eq!(o.status.code(), Some(2), "{}", stderr(&o));
    assert!(stderr(&o).contains("start pan 90"), "{}", stderr(&o));
    let o = run(&[
        "plan",
        "scenes/pan_pointer.toml",
        "--backend",
        "cpu",
        "--start-pan",
        "10",
        "--out",
        &out,
    ]);
    assert_eq!(o.status.code(), Some(0), "{}", stderr(&o));
    assert!(String::from_utf8_lossy(&o.stdout).contains("pan 10.0"));
}

#[test]
fn landmark_count_message_names_the_flag() {
    let o = run(&["optimize", "--landmarks", "1..300", "--backend", "cpu"]);
    assert_eq!(o.status.code(), Some(2));
    let e = stderr(&o);
    assert!(e.contains("--landmarks"), "{e}");
    assert!(e.contains("255"), "{e}");
}

#[test]
fn population_that_cannot_fit_is_refused_not_aborted() {
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path().join("o").display().to_string();
    let o = run(&[
        "optimize",
        "--out",
        &out,
        "--budget",
        "100000000",
        "--population",
        "100000000",
        "--backend",
        "cpu",
    ]);
    assert_eq!(o.status.code(), Some(2), "{}", stderr(&o));
    assert!(stderr(&o).contains("--population"), "{}", stderr(&o));
}

fn optimize_into(out: &Path, extra: &[&str]) -> Output {
    let o = out.display().to_string();
    let mut args = crate::common::SMALL_SWEEP.to_vec();
    args.extend(["--out", &o]);
    args.extend_from_slice(extra);
    run(&args)
}

#[test]
fn fresh_optimize_refuses_to_destroy_an_interrupted_run() {
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path().join("o");
    let first = optimize_into(&out, &["--stop-after", "70"]);
    assert_eq!(first.status.code(), Some(130), "{}", stderr(&first));
    let state = std::fs::read(out.join("state.json")).unwrap();
    let again = optimize_into(&out, &[]);
    assert_eq!(again.status.code(), Some(2), "{}", stderr(&again));
    let e = stderr(&again);
    assert!(e.contains("--resume") && e.contains("--force"), "{e}");
    assert_eq!(
        std::fs::read(out.join("state.json")).unwrap(),
        state,
        "the refused run touched state.json"
    );
    // A stale best file of neither run must not survive a forced restart.
    std::fs::write(out.join("best_n09_inside.toml"), "stale").unwrap();
    std::fs::write(out.join("notes.txt"), "mine").unwrap();
    let forced = optimize_into(&out, &["--force"]);
    assert_eq!(forced.status.code(), Some(0), "{}", stderr(&forced));
    assert!(!out.join("best_n09_inside.toml").exists());
    assert!(
        out.join("notes.txt").exists(),
        "--force removed a file the sweep did not write"
    );
    assert!(!out.join(".lock").exists(), "the lock outlived the run");
}

#[test]
fn two_optimize_runs_into_one_folder_are_refused() {
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path().join("o");
    let o = out.display().to_string();
    let mut cmd = bin();
    cmd.args([
        "optimize",
        "--landmarks",
        "3..8",
        "--budget",
        "100000",
        "--population",
        "8",
        "--resolution",
        "32",
        "--backend",
        "cpu",
        "--quiet",
        "--out",
        &o,
    ]);
    // Held once it took the lock and saved its state.
    let mut first = Paused::spawn(cmd, "started");
    first.wait_for("started");
    assert!(out.join(".lock").exists() && out.join("state.json").exists());
    let second = optimize_into(&out, &["--force"]);
    let resumed = run(&["optimize", "--resume", &o]);
    first.child.kill().unwrap();
    first.child.wait().unwrap();
    for (what, r) in [("a fresh --force run", &second), ("a --resume", &resumed)] {
        assert_eq!(r.status.code(), Some(2), "{what}: {}", stderr(r));
        assert!(
            stderr(r).contains("in use by another run"),
            "{what}: {}",
            stderr(r)
        );
    }
    // The first run was killed: its lock is stale and a resume takes over.
    let after = run(&["optimize", "--resume", &o, "--quiet", "--stop-after", "1"]);
    assert!(
        matches!(after.status.code(), Some(0 | 130)),
        "{}",
        stderr(&after)
    );
}

#[test]
fn hand_edited_state_is_refused_naming_state_json() {
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path().join("o");
    let first = optimize_into(&out, &[]);
    assert_eq!(first.status.code(), Some(0), "{}", stderr(&first));
    let path = out.join("state.json");
    let good: serde_json::Value = serde_json::from_slice(&std::fs::read(&path).unwrap()).unwrap();
    let o = out.display().to_string();
    let mut edits: Vec<(&str, serde_json::Value)> = Vec::new();
    let mut v = good.clone();
    v["scene_toml"] =
        serde_json::Value::String(std::fs::read_to_string("scenes/hexagon.toml").unwrap());
    edits.push(("digest", v));
    let mut v = good.clone();
    v["completed"][0]["evaluations"] = 999999.into();
    edits.push(("completed[0]", v));
    // A larger budget still fits the finished runs: the digest refuses it.
    let mut v = good.clone();
    let budget = v["config"]["budget"].as_u64().unwrap();
    v["config"]["budget"] = (budget + 1000).into();
    edits.push(("digest", v));
    // A budget below the finished runs' evaluations: the run is named.
    let mut v = good.clone();
    v["config"]["budget"] = 0.into();
    edits.push(("completed[0]", v));
    // An older version's state, whose rows lack a field of this one's: the
    // version is what is refused, not the field.
    let mut v = good.clone();
    v["version"] = 6.into();
    let row = v["completed"][0]["measures"].as_object_mut().unwrap();
    assert!(row.remove("volume").is_some(), "the rows hold the volume");
    edits.push(("version", v));
    for (field, v) in edits {
        std::fs::write(&path, serde_json::to_vec(&v).unwrap()).unwrap();
        let r = run(&["optimize", "--resume", &o]);
        assert_eq!(r.status.code(), Some(2), "{field}: {}", stderr(&r));
        let e = stderr(&r);
        assert!(
            e.contains("state.json") && e.contains(field),
            "{field}: {e}"
        );
        assert!(!e.contains("--budget") && !e.contains("<embedded"), "{e}");
    }
}

struct StopAfter {
    evaluations: u64,
    asked: u64,
}

impl Hooks for StopAfter {
    fn stop(&mut self, evaluations: u64) -> bool {
        self.asked += 1;
        evaluations >= self.evaluations
    }
}

#[test]
fn ctrl_c_stops_within_a_generation_and_resume_repeats_it() {
    let s = Scene::default_scene(&SceneOverrides {
        resolution: Some(24),
        theta_step_deg: Some(10.0),
        ..Default::default()
    })
    .unwrap();
    let cfg = SweepConfig {
        landmarks: vec![3],
        modes: vec![PlacementMode::Inside],
        objective: Objective::Cost,
        seed: 5,
        // One generation of children is 200 candidates: a stop asked after
        // 70 must come long before the generation ends.
        budget: 800,
        population: 400,
        search_resolution: None,
        d_lim: None,
        target: None,
        route: None,
        search: locspace::optimize::Search::Sampled,
        candidate_spacing: None,
        existing: None,
    };
    let tmp = tempfile::tempdir().unwrap();
    let (a, b) = (tmp.path().join("a"), tmp.path().join("b"));
    let full = sweep::run(
        sweep::new_state(&s, cfg.clone()),
        BackendChoice::Cpu,
        None,
        &mut StopAfter {
            evaluations: u64::MAX,
            asked: 0,
        },
        &mut SweepFolder::fresh(&a, false).unwrap(),
    )
    .unwrap();
    // The first generation whole (400 members, one of them built greedily
    // with a quarter of the budget: 597 evaluations), then stop 73 into the
    // second (200 children).
    let stop_at = 670;
    let mut hooks = StopAfter {
        evaluations: stop_at,
        asked: 0,
    };
    let cut = sweep::run(
        sweep::new_state(&s, cfg.clone()),
        BackendChoice::Cpu,
        None,
        &mut hooks,
        &mut SweepFolder::fresh(&b, false).unwrap(),
    )
    .unwrap();
    assert!(cut.interrupted);
    let saved = locspace::output::sweep::load_state(&b).unwrap();
    let ga = &saved.current.as_ref().expect("a run in progress").driver;
    // The state holds whole steps only (a step of the default local search
    // is a few evaluations, a GA generation 200 here): a boundary near the
    // stop, never the evaluations of a step abandoned.
    assert!(
        ga.history.last().map(|h| h.0) == Some(ga.evaluations)
            && ga.evaluations.abs_diff(stop_at) < 200,
        "the abandoned step left a trace in the state: {} evaluations",
        ga.evaluations
    );
    assert!(
        hooks.asked >= 3,
        "stop was asked only {} times",
        hooks.asked
    );
    let (mut folder, st) = SweepFolder::resume(&b).unwrap();
    let resumed = sweep::run(
        st,
        BackendChoice::Cpu,
        None,
        &mut StopAfter {
            evaluations: u64::MAX,
            asked: 0,
        },
        &mut folder,
    )
    .unwrap();
    assert!(!resumed.interrupted);
    assert_eq!(resumed.results[0].landmarks, full.results[0].landmarks);
    assert_eq!(resumed.results[0].measures, full.results[0].measures);
}

#[test]
fn placements_with_byte_order_mark_and_crlf_are_accepted() {
    let dir = tempfile::tempdir().unwrap();
    let p = dir.path().join("p.jsonl");
    std::fs::write(
        &p,
        "\u{feff}{\"landmarks\": [[5, 0], [0, 2]]}\r\n{\"landmarks\": [[5, 0], [10, 2]]}\r\n",
    )
    .unwrap();
    let o = run(&[
        "evaluate",
        "--resolution",
        "32",
        "--backend",
        "cpu",
        "--placements",
        &p.display().to_string(),
    ]);
    assert_eq!(o.status.code(), Some(0), "{}", stderr(&o));
    let lines: Vec<serde_json::Value> = String::from_utf8_lossy(&o.stdout)
        .lines()
        .map(|l| serde_json::from_str(l).unwrap())
        .collect();
    assert_eq!(lines.len(), 2);
    assert!(lines.iter().all(|l| l.get("error").is_none()), "{lines:?}");
}

/// A 10 x 10 square with three landmarks, its lower-left corner at `at`.
fn square_at(at: f64) -> Scene {
    let c = |v: f64| format!("{:?}", at + v);
    let text = format!(
        "[workspace]\nouter = [[{a}, {a}], [{b}, {a}], [{b}, {b}], [{a}, {b}]]\n\
         [sensor]\nrange = 8.0\nfov_deg = 120\nmin_landmarks = 2\n\
         [grid]\nresolution = 64\ntheta_step_deg = 10\n\
         [[landmarks]]\nx = {l1}\ny = {a}\n[[landmarks]]\nx = {a}\ny = {l2}\n[[landmarks]]\nx = {l3}\ny = {l3}\n",
        a = c(0.0),
        b = c(10.0),
        l1 = c(5.0),
        l2 = c(5.0),
        l3 = c(6.5),
    );
    locspace::scene::parse_scene(&text, "square.toml", &SceneOverrides::default()).unwrap()
}

#[test]
fn fractions_far_from_the_origin_equal_those_at_the_origin() {
    let measure = |s: &Scene| {
        let e = locspace::Engine::new(s, BackendChoice::Cpu, None).unwrap();
        let b = e.build(&s.landmark_positions(), None).unwrap();
        (e.area(), b.measures)
    };
    let (area0, m0) = measure(&square_at(0.0));
    assert!((area0 - 100.0).abs() < 1e-12, "{area0}");
    assert!(m0.volume_fraction > 0.01, "the reference sees too little");
    // Up to the largest coordinate the validator accepts.
    for at in [1e3, 1e6, 1e9, locspace::scene::MAX_COORDINATE - 10.0] {
        let (area, m) = measure(&square_at(at));
        assert!((area - 100.0).abs() < 1e-9, "at {at}: area of W {area}");
        for (what, a, b) in [
            ("volume fraction", m.volume_fraction, m0.volume_fraction),
            (
                "projected",
                m.projected_area_fraction.unwrap(),
                m0.projected_area_fraction.unwrap(),
            ),
            (
                "secure",
                m.secure_area_fraction.unwrap(),
                m0.secure_area_fraction.unwrap(),
            ),
        ] {
            assert!(
                (a - b).abs() <= 1e-9 * b.max(1e-3),
                "at {at}: {what} {a} vs {b} at the origin"
            );
        }
        assert_eq!(m.components, m0.components, "at {at}");
    }
}

/// Width and height of a PNG file.
fn png_size(path: &Path) -> (u32, u32) {
    let b = std::fs::read(path).unwrap();
    let be = |o: usize| u32::from_be_bytes([b[o], b[o + 1], b[o + 2], b[o + 3]]);
    (be(16), be(20))
}

#[test]
fn contact_sheet_of_a_fine_theta_step_stays_a_picture() {
    // 7200 layers once made a contact sheet of some 10^4 x 10^4 pixels.
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path().display().to_string();
    let o = run(&[
        "build",
        "--resolution",
        "16",
        "--theta-step",
        "0.05",
        "--backend",
        "cpu",
        "--out",
        &out,
    ]);
    assert_eq!(o.status.code(), Some(0), "{}", stderr(&o));
    let (w, h) = png_size(&dir.path().join("contact_sheet.png"));
    assert!(w <= 4000 && h <= 4000, "contact sheet {w} x {h}");
}

#[test]
fn memory_check_reads_the_process_limit_not_only_mem_available() {
    // Under an address-space limit of 1.5 GB a 1400-cell grid (141 M voxels,
    // about 1.8 GB) must be refused with the estimate, not abort.
    let exe = env!("CARGO_BIN_EXE_locspace-gpu");
    let dir = tempfile::tempdir().unwrap();
    let o = Command::new("sh")
        .arg("-c")
        .arg(format!(
            "ulimit -v 1500000 && exec '{exe}' build --resolution 1400 --backend cpu --out '{}'",
            dir.path().display()
        ))
        .env_remove("LOCSPACE_MAX_MEMORY_MIB")
        .output()
        .unwrap();
    assert_eq!(o.status.code(), Some(2), "{}", stderr(&o));
    assert!(stderr(&o).contains("MiB allowed"), "{}", stderr(&o));
}

#[test]
fn two_builds_into_one_folder_are_refused_not_mixed() {
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path().join("b");
    let o = out.display().to_string();
    let small = [
        "build",
        "--resolution",
        "32",
        "--backend",
        "cpu",
        "--out",
        &o,
    ];
    // The first held by the swap's testing aid once it locked the folder,
    // before its work.
    let mut first = bin()
        .args(small)
        .env("LOCSPACE_TEST_SWAP_STEP", "pause:begun")
        .stdout(Stdio::null())
        .stderr(Stdio::piped())
        .spawn()
        .unwrap();
    let mut err = std::io::BufReader::new(first.stderr.take().unwrap());
    let mut line = String::new();
    while std::io::BufRead::read_line(&mut err, &mut line).unwrap() > 0
        && !line.starts_with("begun:")
    {
        line.clear();
    }
    assert!(line.starts_with("begun:"), "the first build never locked");
    let second = run(&small);
    assert_eq!(second.status.code(), Some(2), "{}", stderr(&second));
    assert!(
        stderr(&second).contains("in use by another run"),
        "{}",
        stderr(&second)
    );
    assert!(
        !out.join("report.json").exists(),
        "the refused build wrote into the folder"
    );
    // Killed while it held the lock: the lock is stale and the next build
    // takes over and writes the folder whole.
    first.kill().unwrap();
    first.wait().unwrap();
    let third = run(&small);
    assert_eq!(third.status.code(), Some(0), "{}", stderr(&third));
    assert!(out.join("report.json").is_file());
    assert!(!out.join(".lock").exists(), "the lock outlived the build");
}

#[test]
fn target_no_placement_can_reach_or_every_placement_reaches_is_refused() {
    // A share of W above 1 can never be reached: the sweep used to run every
    // n and report "NOT REACHED"; at or below 0 every placement reaches it.
    for (target, objective, why) in [
        ("1.5", "projected", "share of W"),
        ("-1", "cost", "positive"),
        ("0", "volume", "positive"),
    ] {
        let dir = tempfile::tempdir().unwrap();
        let out = dir.path().join("o");
        let o = run(&[
            "optimize",
            "--landmarks",
            "2..3",
            "--objective",
            objective,
            "--target",
            target,
            "--budget",
            "40",
            "--quiet",
            "--out",
            out.to_str().unwrap(),
        ]);
        let e = stderr(&o);
        assert_eq!(o.status.code(), Some(2), "--target {target}: {e}");
        assert!(
            e.contains("--target") && e.contains(why),
            "--target {target}: {e}"
        );
        assert!(!out.join("results.json").exists(), "--target {target} ran");
    }
}

/// On a machine without a Wayland session, Mesa's Vulkan device-select
/// layer made libwayland print `error: XDG_RUNTIME_DIR is invalid or not
/// set in the environment.` on every adapter listing (with lavapipe
/// installed, as in CI): an error line that was not the tool's. The binary
/// turns the layer off there, and the adapters are still listed.
#[test]
fn no_foreign_error_line_about_xdg_runtime_dir_without_a_wayland_session() {
    let mut c = bin();
    for v in [
        "XDG_RUNTIME_DIR",
        "WAYLAND_DISPLAY",
        "NODEVICE_SELECT",
        "MESA_VK_DEVICE_SELECT",
        "DRI_PRIME",
    ] {
        c.env_remove(v);
    }
    let o = c.arg("adapters").output().expect("the binary runs");
    assert!(o.status.success(), "{}", stderr(&o));
    let err = stderr(&o);
    assert!(!err.contains("XDG_RUNTIME_DIR"), "stderr: {err}");
    assert!(
        String::from_utf8_lossy(&o.stdout).contains("auto picks:"),
        "the adapters are still listed"
    );
}
