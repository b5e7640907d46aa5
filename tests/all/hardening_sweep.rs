//! Issue 37, third round of hardening, the optimiser's surfaces: flags a
//! sweep ignored, a saved state refused with advice that destroys it or
//! resumed with results edited by hand, a resume that skipped the files
//! asked for, a marker format that cannot hold the scene. Each test names
//! its item and failed on the code before its fix.

use crate::common::{SMALL_SWEEP, bin, refused, stderr};
use locspace::optimize::sweep::{self, SweepConfig};
use locspace::optimize::{Objective, PlacementMode, Search};
use locspace::{Scene, SceneOverrides};
use std::path::Path;
use std::process::Output;

fn run(args: &[&str]) -> Output {
    bin().args(args).output().unwrap()
}

/// The small sweep of the CLI tests into `out`, with `extra` flags.
fn sweep_into(out: &Path, extra: &[&str]) -> Output {
    let o = out.display().to_string();
    let mut args = SMALL_SWEEP.to_vec();
    args.extend(["--out", &o]);
    args.extend_from_slice(extra);
    run(&args)
}

/// Item 11: `--candidate-spacing 0.5` with the sampled search was ignored
/// and recorded; 0 was refused as "candidate_spacing"; -1 got clap's tip
/// to write `-- -1`. Given to a search that has no candidates (sampled, or
/// auto choosing it) it is refused; 0 and -1 alike as not a positive
/// distance, by the flag's name; nothing is written.
#[test]
fn a_candidate_spacing_the_search_ignores_or_not_positive_is_refused() {
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path().join("o");
    let o = out.display().to_string();
    let flags: [&[&str]; 2] = [&["--search", "sampled"], &["--objective", "accuracy"]];
    for f in flags {
        let mut args = vec!["optimize", "--candidate-spacing", "0.5", "--out", &o];
        args.extend_from_slice(f);
        refused(
            &run(&args),
            &["--candidate-spacing 0.5:", "sampled", "leave it out"],
        );
    }
    for v in ["0", "-1", "-0.5"] {
        let args = [
            "optimize",
            "--objective",
            "projected",
            "--candidate-spacing",
            v,
            "--out",
            &o,
        ];
        refused(
            &run(&args),
            &[&format!(
                "--candidate-spacing {v}: give a positive distance"
            )],
        );
    }
    assert!(!out.exists(), "a refused sweep wrote its folder");
}

/// Item 11: `--candidate-spacing 1e-9` grew memory by 40 MB/s until killed.
/// A spacing whose candidates could not be held is refused at once, saying
/// how many there would be and the least spacing that fits; that spacing
/// passes the same check, and one well below it does not.
#[test]
fn a_tiny_candidate_spacing_is_refused_at_once_with_the_least_that_fits() {
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path().join("o");
    let o = out.display().to_string();
    let r = run(&[
        "optimize",
        "--objective",
        "projected",
        "--candidate-spacing",
        "1e-9",
        "--out",
        &o,
    ]);
    refused(
        &r,
        &[
            "--candidate-spacing 0.000000001:",
            "candidates",
            "would be up to",
            "MiB",
        ],
    );
    assert!(!out.exists());
    let e = stderr(&r);
    let least: f64 = e
        .split("give a spacing of at least ")
        .nth(1)
        .and_then(|t| t.split_whitespace().next())
        .and_then(|t| t.parse().ok())
        .unwrap_or_else(|| panic!("no least spacing in: {e}"));
    let scene = Scene::default_scene(&SceneOverrides::default()).unwrap();
    let config = |spacing: f64| SweepConfig {
        landmarks: (2..=20).collect(),
        modes: vec![PlacementMode::Inside, PlacementMode::Border],
        objective: Objective::Projected,
        seed: 1,
        budget: 1200,
        population: 24,
        search_resolution: Some(128),
        d_lim: Some(locspace::optimize::default_min_distance(&scene)),
        target: None,
        route: None,
        search: Search::Lattice,
        candidate_spacing: Some(spacing),
        existing: None,
    };
    sweep::validate(&scene, &config(least)).unwrap();
    let below = sweep::validate(&scene, &config(least / 2.0)).unwrap_err();
    assert!(below.to_string().contains("would be up to"), "{below}");
}

/// Item 11, the class: every flag of every command that takes a value,
/// listed from `--help`, takes "-1" as its value (no "unexpected argument
/// '-1'" and clap's tip to write `-- -1`, which led to another error); the
/// numbers the issue met are refused in words naming the flag and its
/// range.
#[test]
fn minus_one_is_a_value_for_every_flag_and_refused_in_words() {
    let mut checked = 0;
    for command in [
        "build",
        "graph",
        "plan",
        "optimize",
        "evaluate",
        "check-route",
    ] {
        let help = String::from_utf8(run(&[command, "--help"]).stdout).unwrap();
        for line in help.lines() {
            let t = line.trim_start();
            if line.len() - t.len() > 6 || !t.starts_with("--") {
                continue;
            }
            let mut words = t.split_whitespace();
            let flag = words.next().unwrap();
            if !words.next().is_some_and(|v| v.starts_with('<')) {
                continue;
            }
            // An unknown flag after it: the run stops at parsing, and what
            // it names says whether -1 was taken as the value.
            let o = run(&[command, flag, "-1", "--no-such-flag"]);
            let e = stderr(&o);
            assert_eq!(o.status.code(), Some(2), "{command} {flag}: {e}");
            let taken = e.contains("--no-such-flag") || e.contains(&format!("'-1' for '{flag}"));
            assert!(taken, "{command} {flag}: {e}");
            assert!(
                !e.contains("to pass '-1' as a value"),
                "{command} {flag}: {e}"
            );
            checked += 1;
        }
    }
    assert!(checked > 80, "{checked} flags");
    let cases = [
        ("--seed", "-1 is below 0: give a whole number >= 0"),
        ("--budget", "-1 is below 0: give a whole number >= 0"),
        ("--population", "-1 is below 0: give a whole number >= 0"),
        ("--imk-type", "-1 is not in 0..=255"),
    ];
    for (flag, words) in cases {
        let o = run(&["optimize", flag, "-1", "--markers-format", "imk"]);
        refused(&o, &[flag, words]);
    }
}

/// The state.json of a finished small sweep in `out`, as JSON.
fn finished(out: &Path) -> serde_json::Value {
    let o = sweep_into(out, &[]);
    assert_eq!(o.status.code(), Some(0), "{}", stderr(&o));
    serde_json::from_slice(&std::fs::read(out.join("state.json")).unwrap()).unwrap()
}

/// Item 12: a state of a newer version was refused with "start the sweep
/// again with --force", advice that deletes it. One of any newer version
/// is refused saying it was written by a newer locspace-gpu, to continue
/// with; one of an older version by an older one; neither touches the
/// folder.
#[test]
fn a_state_of_a_newer_version_says_so_and_does_not_advise_force() {
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path().join("o");
    let good = finished(&out);
    let now = good["version"].as_u64().unwrap();
    let o = out.display().to_string();
    let path = out.join("state.json");
    for (version, newer) in [
        (now + 1, true),
        (now + 100, true),
        (u32::MAX as u64, true),
        (now - 1, false),
        (1, false),
    ] {
        let mut v = good.clone();
        v["version"] = version.into();
        let bytes = serde_json::to_vec(&v).unwrap();
        std::fs::write(&path, &bytes).unwrap();
        let r = run(&["optimize", "--resume", &o]);
        let words = format!("state version {version} was written by a");
        if newer {
            refused(
                &r,
                &[
                    "state.json",
                    &words,
                    "newer locspace-gpu",
                    "continue the sweep with that newer version",
                ],
            );
            assert!(!stderr(&r).contains("--force"), "{}", stderr(&r));
        } else {
            refused(&r, &["state.json", &words, "older locspace-gpu", "--force"]);
        }
        assert_eq!(
            std::fs::read(&path).unwrap(),
            bytes,
            "the refusal touched state.json"
        );
    }
}

/// A change made by hand to a state's JSON.
type Edit = fn(&mut serde_json::Value);

/// Item 21: a state whose finished results were edited by hand (a value
/// of 1e9, a landmark moved, a warm start moved) was resumed and its values
/// reached results.json. The digest covers them: each edit is refused
/// naming state.json and its digest; the state as written resumes.
#[test]
fn hand_edited_results_in_a_state_are_refused() {
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path().join("o");
    let good = finished(&out);
    let o = out.display().to_string();
    let path = out.join("state.json");
    let edits: [(&str, Edit); 5] = [
        ("value", |v| v["completed"][0]["value"] = 1e9.into()),
        ("landmark", |v| {
            let x = v["completed"][0]["landmarks"][0][0].as_f64().unwrap();
            v["completed"][0]["landmarks"][0][0] = (x + 0.1).into();
        }),
        ("measure", |v| {
            v["completed"][1]["measures"]["cost"] = 1e9.into()
        }),
        ("warm start", |v| {
            let x = v["warm_starts"][0]["genes"][0]["x"].as_f64().unwrap();
            v["warm_starts"][0]["genes"][0]["x"] = (x + 0.1).into();
        }),
        ("input digest", |v| {
            v["inputs"] = serde_json::json!([{"path": "/nowhere.pgm", "digest": "0"}]);
        }),
    ];
    for (what, edit) in edits {
        let mut v = good.clone();
        edit(&mut v);
        std::fs::write(&path, serde_json::to_vec(&v).unwrap()).unwrap();
        let r = run(&["optimize", "--resume", &o]);
        refused(&r, &["state.json", "`digest`", "edited or damaged"]);
        assert!(!stderr(&r).contains("1000000000"), "{what}: {}", stderr(&r));
    }
    std::fs::write(&path, serde_json::to_vec(&good).unwrap()).unwrap();
    let r = run(&["optimize", "--resume", &o, "--quiet"]);
    assert_eq!(r.status.code(), Some(0), "{}", stderr(&r));
    let results = std::fs::read_to_string(out.join("results.json")).unwrap();
    assert!(
        !results.contains("1000000000"),
        "an edited value reached results.json"
    );
}

/// The best placements' scene files of a sweep folder, by stem.
fn stems(out: &Path) -> Vec<String> {
    let mut v: Vec<String> = std::fs::read_dir(out)
        .unwrap()
        .filter_map(|e| e.ok()?.file_name().into_string().ok())
        .filter(|n| n.starts_with("best_n") && n.ends_with(".toml"))
        .map(|n| n.trim_end_matches(".toml").to_string())
        .collect();
    v.sort();
    v
}

/// Item 13: `optimize --resume D --html --markers-format imk` on a finished
/// sweep said "wrote results" and wrote neither. Every best placement of
/// the runs finished before the resume gets the files asked for now, the
/// same bytes a sweep asked for them from the start writes, and the
/// summary says what was written; a second resume writes nothing more.
#[test]
fn a_resume_gives_the_earlier_runs_best_placements_the_files_asked_for() {
    let dir = tempfile::tempdir().unwrap();
    let (late, early) = (dir.path().join("late"), dir.path().join("early"));
    finished(&late);
    let o = sweep_into(&early, &["--html", "--markers-format", "imk"]);
    assert_eq!(o.status.code(), Some(0), "{}", stderr(&o));
    let l = late.display().to_string();
    let r = run(&[
        "optimize",
        "--resume",
        &l,
        "--html",
        "--markers-format",
        "imk",
    ]);
    assert_eq!(r.status.code(), Some(0), "{}", stderr(&r));
    let said = format!("{}{}", stderr(&r), String::from_utf8_lossy(&r.stdout));
    let bests = stems(&late);
    assert!(bests.len() >= 2, "{bests:?}");
    for stem in &bests {
        for file in [format!("{stem}.html"), format!("{stem}_markers.imk")] {
            let got = std::fs::read(late.join(&file)).unwrap_or_else(|_| panic!("{file} missing"));
            assert_eq!(got, std::fs::read(early.join(&file)).unwrap(), "{file}");
            assert!(said.contains(&file), "{file} not said: {said}");
        }
    }
    let again = run(&[
        "optimize",
        "--resume",
        &l,
        "--html",
        "--markers-format",
        "imk",
    ]);
    assert_eq!(again.status.code(), Some(0), "{}", stderr(&again));
    assert!(
        !stderr(&again).contains("asked for now"),
        "{}",
        stderr(&again)
    );
}

/// Item 15: a scene in UTM-like coordinates with `--markers-format imk` was
/// searched, then refused naming `landmarks[0]` of a scene with none. The
/// format is refused before any work, from the workspace's extent, naming
/// it and its fields, in optimize and build; a workspace just inside the
/// fields' reach is not.
#[test]
fn a_workspace_beyond_the_imk_millimetres_is_refused_before_any_search() {
    let dir = tempfile::tempdir().unwrap();
    let at = |x0: f64, y0: f64, name: &str| {
        let scene = dir.path().join(name);
        let ring = [(0.0, 0.0), (20.0, 0.0), (20.0, 10.0), (0.0, 10.0)]
            .map(|(x, y)| format!("[{:?}, {:?}]", x0 + x, y0 + y))
            .join(", ");
        std::fs::write(
            &scene,
            format!("[workspace]\nouter = [{ring}]\n[sensor]\nrange = 8.0\nfov_deg = 180\nmin_landmarks = 2\n[grid]\nresolution = 16\ntheta_step_deg = 10\n"),
        )
        .unwrap();
        scene
    };
    let utm = at(500_000.0, 5_000_000.0, "utm.toml");
    let out = dir.path().join("o");
    let o = out.display().to_string();
    let u = utm.display().to_string();
    let words = [
        "--markers-format imk:",
        "x_mm and y_mm",
        "32-bit millimetres",
        "y = 5000010 m",
        "utm.toml",
    ];
    let r = run(&[
        "optimize",
        &u,
        "--markers-format",
        "imk",
        "--landmarks",
        "2",
        "--out",
        &o,
    ]);
    refused(&r, &words);
    assert!(!out.exists(), "searched before the refusal");
    let r = run(&[
        "build",
        &u,
        "--markers-format",
        "imk",
        "--backend",
        "cpu",
        "--out",
        &o,
    ]);
    refused(&r, &words);
    assert!(!out.exists(), "built before the refusal");
    // The fields hold 2147483647 mm: a workspace up to 2147483 m fits,
    // one past 2147484 m does not.
    let inside = at(0.0, 2_147_473.0, "inside.toml").display().to_string();
    let r = run(&[
        "build",
        &inside,
        "--markers-format",
        "imk",
        "--backend",
        "cpu",
        "--out",
        &o,
    ]);
    assert_eq!(r.status.code(), Some(0), "{}", stderr(&r));
    let beyond = at(0.0, 2_147_475.0, "beyond.toml").display().to_string();
    let r = run(&[
        "build",
        &beyond,
        "--markers-format",
        "imk",
        "--backend",
        "cpu",
        "--out",
        &o,
    ]);
    refused(&r, &["y = 2147485 m"]);
}
