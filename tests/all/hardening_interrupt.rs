//! Issue 30, rule 1: nothing lost, and every message true, when a sweep is
//! interrupted; an output folder holds one generation. Interrupts come from
//! the hidden `--stop-after` (the same stop as Ctrl-C, at a known point) and
//! from real SIGINTs sent to the running binary.

use std::path::Path;
use std::process::Output;

use crate::common::paused::Paused;
use crate::common::{bin, stderr};

/// The small sweep every test runs: two runs (n = 3, 4 inside) of 60
/// evaluations each.
fn sweep_args(out: &Path) -> Vec<String> {
    crate::common::SMALL_SWEEP
        .iter()
        .chain(&["--placement", "inside", "--out"])
        .map(|s| s.to_string())
        .chain([out.display().to_string()])
        .collect()
}

fn optimize(out: &Path, extra: &[&str]) -> Output {
    bin()
        .args(sweep_args(out))
        .args(extra)
        .output()
        .expect("the binary runs")
}

fn resume(out: &Path, extra: &[&str]) -> Output {
    bin()
        .args(["optimize", "--quiet", "--resume"])
        .arg(out)
        .args(extra)
        .output()
        .expect("the binary runs")
}

/// What a sweep found, timings aside: per run its n, placement, landmarks,
/// value and evaluations.
fn found(out: &Path) -> Vec<serde_json::Value> {
    let text = std::fs::read_to_string(out.join("results.json")).expect("results.json");
    let v: serde_json::Value = serde_json::from_str(&text).unwrap();
    v["results"]
        .as_array()
        .unwrap()
        .iter()
        .map(|r| {
            serde_json::json!([
                r["n"],
                r["placement"],
                r["landmarks"],
                r["value"],
                r["evaluations"],
                r["interrupted"]
            ])
        })
        .collect()
}

/// Every path under `dir` that `text` names exists.
fn named_paths_exist(text: &str, dir: &Path) {
    let d = dir.display().to_string();
    for word in text.split([' ', '\n', '(', ')', ',', ';', ':']) {
        if let Some(rest) = word.strip_prefix(&d)
            && !rest.is_empty()
        {
            assert!(
                Path::new(word).exists(),
                "the message names {word}, which does not exist:\n{text}"
            );
        }
    }
}

fn uninterrupted() -> (tempfile::TempDir, Vec<serde_json::Value>) {
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path().join("o");
    let o = optimize(&out, &[]);
    assert_eq!(o.status.code(), Some(0), "{}", stderr(&o));
    let f = found(&out);
    (dir, f)
}

#[test]
fn an_interrupt_in_the_first_runs_construction_leaves_a_folder_to_resume() {
    let (_keep, reference) = uninterrupted();
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path().join("o");
    // 3 evaluations: inside the greedy construction of the first run.
    let first = optimize(&out, &["--stop-after", "3"]);
    assert_eq!(first.status.code(), Some(130), "{}", stderr(&first));
    let e = stderr(&first);
    assert!(
        !e.contains("best placements so far written"),
        "promises placements that were never written:\n{e}"
    );
    assert!(e.contains("before any run finished"), "{e}");
    assert!(e.contains("had no placement yet"), "{e}");
    assert!(e.contains("its progress is in the saved state"), "{e}");
    assert!(e.contains("--resume"), "{e}");
    named_paths_exist(&e, &out);
    assert!(out.join("state.json").is_file(), "no state to resume from");
    let csv = std::fs::read_to_string(out.join("results.csv")).unwrap();
    assert_eq!(
        csv.lines().next(),
        Some(locspace::output::sweep::CSV_HEADER.join(",").as_str()),
        "results.csv does not say its columns: {csv:?}"
    );
    // A fresh run into the interrupted folder is refused, naming the ways on.
    let fresh = optimize(&out, &[]);
    assert_eq!(fresh.status.code(), Some(2), "{}", stderr(&fresh));
    assert!(
        stderr(&fresh).contains("--resume") && stderr(&fresh).contains("--force"),
        "{}",
        stderr(&fresh)
    );
    let resumed = resume(&out, &[]);
    assert_eq!(resumed.status.code(), Some(0), "{}", stderr(&resumed));
    assert_eq!(
        found(&out),
        reference,
        "the resumed sweep differs from an uninterrupted one"
    );
}

#[test]
fn an_interrupt_in_a_later_runs_construction_keeps_the_finished_run_and_says_so() {
    let (_keep, reference) = uninterrupted();
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path().join("o");
    // The first run spends its 60; 2 more fall inside the second's construction.
    let first = optimize(&out, &["--stop-after", "62"]);
    assert_eq!(first.status.code(), Some(130), "{}", stderr(&first));
    let e = stderr(&first);
    assert!(
        e.contains("n = 3 inside"),
        "the finished run is not named:\n{e}"
    );
    assert!(
        e.contains("(n = 4 inside)"),
        "the interrupted run is not named:\n{e}"
    );
    named_paths_exist(&e, &out);
    assert!(out.join("best_n03_inside.toml").is_file());
    let rows = found(&out);
    assert_eq!(rows.first(), reference.first(), "the finished run's row");
    // A second interrupt right away, then a resume to the end.
    let again = resume(&out, &["--stop-after", "1"]);
    assert_eq!(again.status.code(), Some(130), "{}", stderr(&again));
    let resumed = resume(&out, &[]);
    assert_eq!(resumed.status.code(), Some(0), "{}", stderr(&resumed));
    assert_eq!(found(&out), reference);
}

#[test]
fn a_folder_with_sweep_files_but_no_state_is_refused_to_a_fresh_run_without_force() {
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path().join("o");
    std::fs::create_dir_all(&out).unwrap();
    std::fs::write(out.join("results.csv"), "n,placement\n3,inside\n").unwrap();
    std::fs::write(out.join("best_n03_inside.toml"), "stale").unwrap();
    std::fs::write(out.join("notes.txt"), "mine").unwrap();
    let fresh = optimize(&out, &[]);
    assert_eq!(fresh.status.code(), Some(2), "{}", stderr(&fresh));
    let e = stderr(&fresh);
    assert!(e.contains("results.csv") && e.contains("--force"), "{e}");
    assert!(
        !e.contains("--resume"),
        "advises a resume with no state to resume:\n{e}"
    );
    let forced = optimize(&out, &["--force"]);
    assert_eq!(forced.status.code(), Some(0), "{}", stderr(&forced));
    assert_ne!(
        std::fs::read_to_string(out.join("best_n03_inside.toml")).unwrap(),
        "stale"
    );
    assert!(
        out.join("notes.txt").exists(),
        "--force removed a file no sweep wrote"
    );
}

#[test]
fn temporaries_of_a_killed_run_are_removed_by_the_next_one() {
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path().join("o");
    let first = optimize(&out, &["--stop-after", "3"]);
    assert_eq!(first.status.code(), Some(130), "{}", stderr(&first));
    // What a run killed while writing state.json leaves (pid 0 is no run's).
    let temp = out.join(format!(
        ".state.json{}999999999-0",
        locspace::output::TEMP_MARKER
    ));
    std::fs::write(&temp, "{").unwrap();
    let resumed = resume(&out, &[]);
    assert_eq!(resumed.status.code(), Some(0), "{}", stderr(&resumed));
    assert!(!temp.exists(), "a dead run's temporary file was left");
}

/// Starts the sweep with a budget that runs for minutes, paused (by the
/// testing aid) once it runs, its state saved: Ctrl-C is caught from then
/// on.
fn start_long(out: &Path, events: &str) -> Paused {
    let mut args = sweep_args(out);
    let b = args.iter().position(|a| a == "--budget").unwrap();
    args[b + 1] = "1000000".into();
    let mut cmd = bin();
    cmd.args(&args);
    let mut run = Paused::spawn(cmd, events);
    run.wait_for("started");
    run
}

#[test]
#[cfg(unix)]
fn a_real_ctrl_c_exits_130_with_a_true_message_and_the_sweep_resumes() {
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path().join("o");
    let mut run = start_long(&out, "started,stopping");
    run.signal("-INT");
    run.go_on();
    run.wait_for("stopping");
    let (status, e) = run.finish();
    assert_eq!(status.code(), Some(130), "{e}");
    assert!(
        e.contains("its state is saved in") && e.contains("continue with --resume"),
        "{e}"
    );
    assert!(!e.contains("second Ctrl-C"), "{e}");
    named_paths_exist(&e, &out);
    for f in ["state.json", "results.csv", "results.json"] {
        assert!(out.join(f).is_file(), "{f} missing after Ctrl-C");
    }
    assert!(!out.join(".lock").exists(), "the lock outlived the run");
    let again = resume(&out, &["--stop-after", "1"]);
    assert_eq!(again.status.code(), Some(130), "{}", stderr(&again));
}

#[test]
#[cfg(unix)]
fn a_second_ctrl_c_leaves_at_once_and_says_what_the_folder_holds() {
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path().join("o");
    let mut run = start_long(&out, "started,stopping");
    run.signal("-INT");
    run.go_on();
    // Held after the first Ctrl-C, before the save: the second leaves at once.
    run.wait_for("stopping");
    run.signal("-INT");
    let (status, e) = run.finish();
    assert_eq!(status.code(), Some(130), "{e}");
    assert!(e.contains("second Ctrl-C: left at once"), "{e}");
    assert!(!e.contains("its state is saved in"), "{e}");
    named_paths_exist(&e, &out);
    for f in ["state.json", "results.csv", "results.json"] {
        assert!(out.join(f).is_file(), "{f} missing after two Ctrl-Cs");
    }
    let again = resume(&out, &["--stop-after", "1"]);
    assert_eq!(again.status.code(), Some(130), "{}", stderr(&again));
}

/// The files of `dir` (recursively, relative names) with their bytes.
fn snapshot(dir: &Path) -> Vec<(String, Vec<u8>)> {
    fn walk(root: &Path, here: &Path, into: &mut Vec<(String, Vec<u8>)>) {
        for e in std::fs::read_dir(here).unwrap().flatten() {
            let p = e.path();
            let rel = p.strip_prefix(root).unwrap().display().to_string();
            if rel.starts_with(".lock") || rel.starts_with(".staging-") {
                continue;
            }
            if p.is_dir() {
                walk(root, &p, into);
            } else {
                into.push((rel, std::fs::read(&p).unwrap()));
            }
        }
    }
    let mut v = Vec::new();
    walk(dir, dir, &mut v);
    v.sort();
    v
}

fn build(out: &Path, extra: &[&str]) -> Output {
    bin()
        .args(["build", "--backend", "cpu", "--out"])
        .arg(out)
        .args(extra)
        .output()
        .expect("the binary runs")
}

#[test]
fn a_build_replaces_the_previous_builds_files_and_leaves_the_users() {
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path().join("b");
    let first = build(
        &out,
        &[
            "--resolution",
            "40",
            "--sets",
            "--html",
            "--nav2",
            "--layer-images",
        ],
    );
    assert_eq!(first.status.code(), Some(0), "{}", stderr(&first));
    assert!(out.join("sets.npy").is_file() && out.join("nav2/keepout.pgm").is_file());
    std::fs::write(out.join("notes.txt"), "mine").unwrap();
    let second = build(&out, &["--resolution", "40"]);
    assert_eq!(second.status.code(), Some(0), "{}", stderr(&second));
    for stale in ["sets.npy", "set_table.npy", "report.html", "nav2", "layers"] {
        assert!(
            !out.join(stale).exists(),
            "{stale} of the first build is still there"
        );
    }
    let report: serde_json::Value =
        serde_json::from_slice(&std::fs::read(out.join("report.json")).unwrap()).unwrap();
    let mut listed: Vec<String> = report["files"]
        .as_array()
        .unwrap()
        .iter()
        .map(|f| f.as_str().unwrap().to_string())
        .collect();
    listed.push("notes.txt".into());
    listed.push(".generation".into());
    listed.sort();
    let present: Vec<String> = snapshot(&out).into_iter().map(|(n, _)| n).collect();
    assert_eq!(
        present, listed,
        "the folder holds files of neither this build nor the user"
    );
}

#[test]
#[cfg(unix)]
fn a_build_killed_part_way_leaves_the_previous_build_whole() {
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path().join("b");
    let first = build(&out, &["--resolution", "40"]);
    assert_eq!(first.status.code(), Some(0), "{}", stderr(&first));
    let before = snapshot(&out);
    // The second build's counts.npy passes the file-size limit: the
    // kernel stops the run part way (SIGXFSZ), as a full disk would.
    let killed = std::process::Command::new("sh")
        .arg("-c")
        .arg(format!(
            "ulimit -f 150; exec {} build --backend cpu --resolution 160 --sets --out {}",
            env!("CARGO_BIN_EXE_locspace-gpu"),
            out.display()
        ))
        .output()
        .unwrap();
    assert!(
        !killed.status.success(),
        "the limited build succeeded: {}",
        stderr(&killed)
    );
    assert_eq!(
        snapshot(&out),
        before,
        "a failed build changed the previous build's files"
    );
    // The next run clears what the killed one left (its staging folder).
    let third = build(&out, &["--resolution", "40"]);
    assert_eq!(third.status.code(), Some(0), "{}", stderr(&third));
    let left: Vec<_> = std::fs::read_dir(&out)
        .unwrap()
        .flatten()
        .filter(|e| e.file_name().to_string_lossy().starts_with(".staging-"))
        .collect();
    assert!(left.is_empty(), "a dead run's staging folder was left");
}
