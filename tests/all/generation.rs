//! An output folder holds one generation, whole (issue 37, items 1 to 4):
//! a run killed (SIGKILL) at any step of its swap, or one whose swap fails
//! at any step, leaves the previous run's files or its own, never a mix,
//! once the next run into the folder has recovered it; only files a run
//! wrote, and whose content is still what it wrote, are ever replaced or
//! removed. Steps are reached with the binary's testing aid
//! `LOCSPACE_TEST_SWAP_STEP` (src/cli/out.rs) and the library's swap hook.

use crate::common::{bin, stderr};
use locspace::output::generation::{Generation, Phase, Step};
use std::collections::BTreeMap;
use std::io::BufRead;
use std::path::{Path, PathBuf};
use std::process::{Output, Stdio};

const SWAP_STEP: &str = "LOCSPACE_TEST_SWAP_STEP";

/// Every file under `dir` (relative name, `/` joined) with its bytes, the
/// lock aside.
pub fn snapshot(dir: &Path) -> BTreeMap<String, Vec<u8>> {
    fn walk(root: &Path, here: &Path, into: &mut BTreeMap<String, Vec<u8>>) {
        for e in std::fs::read_dir(here).unwrap().flatten() {
            let p = e.path();
            let rel = p.strip_prefix(root).unwrap().to_string_lossy().into_owned();
            if rel == ".lock" {
                continue;
            }
            if p.is_dir() {
                walk(root, &p, into);
            } else {
                into.insert(rel, std::fs::read(&p).unwrap());
            }
        }
    }
    let mut m = BTreeMap::new();
    walk(dir, dir, &mut m);
    m
}

/// The names of a snapshot, for messages.
fn names(m: &BTreeMap<String, Vec<u8>>) -> Vec<&String> {
    m.keys().collect()
}

/// `now` is `was`, byte for byte.
fn assert_unchanged(now: &BTreeMap<String, Vec<u8>>, was: &BTreeMap<String, Vec<u8>>, what: &str) {
    let changed: Vec<&String> = now
        .keys()
        .chain(was.keys())
        .filter(|k| now.get(*k) != was.get(*k))
        .collect();
    assert!(changed.is_empty(), "{what}: changed {changed:?}");
}

/// A JSON file's content without what changes from run to run (timings).
fn steady(bytes: &[u8]) -> serde_json::Value {
    fn strip(v: &mut serde_json::Value) {
        match v {
            serde_json::Value::Object(o) => {
                o.retain(|k, _| {
                    k != "timings" && k != "seconds" && k != "id" && k != "sha256" && k != "bytes"
                });
                o.values_mut().for_each(strip);
            }
            serde_json::Value::Array(a) => a.iter_mut().for_each(strip),
            _ => {}
        }
    }
    let mut v: serde_json::Value = serde_json::from_slice(bytes).unwrap();
    strip(&mut v);
    v
}

/// Whether two folders hold the same generation, timings aside.
fn same_run(a: &BTreeMap<String, Vec<u8>>, b: &BTreeMap<String, Vec<u8>>) -> bool {
    a.keys().eq(b.keys())
        && a.iter().all(|(k, va)| {
            let vb = &b[k];
            if k.ends_with(".json") || k == ".generation" {
                steady(va) == steady(vb)
            } else {
                va == vb
            }
        })
}

/// Every file the folder's record lists holds what it records.
fn record_holds(dir: &Path) {
    let rec: serde_json::Value =
        serde_json::from_slice(&std::fs::read(dir.join(".generation")).unwrap()).unwrap();
    for e in rec["files"].as_array().unwrap() {
        let p = dir.join(e["path"].as_str().unwrap());
        let (_, d) = locspace::output::generation::record::digest(&p).unwrap();
        assert_eq!(d, e["sha256"].as_str().unwrap(), "{}", p.display());
    }
}

fn copy_dir(from: &Path, to: &Path) {
    std::fs::create_dir_all(to).unwrap();
    for e in std::fs::read_dir(from).unwrap().flatten() {
        let t = to.join(e.file_name());
        if e.path().is_dir() {
            copy_dir(&e.path(), &t);
        } else {
            std::fs::copy(e.path(), &t).unwrap();
        }
    }
}

/// The binary with `args`, into `out`.
fn cmd(args: &[&str], out: &Path) -> std::process::Command {
    let mut c = bin();
    c.args(args).arg("--out").arg(out);
    c
}

/// Runs `args` into `out` paused at swap step `k` and kills it there
/// (SIGKILL); `None` when it was killed, its output when it ended without
/// reaching step `k` (the swap has fewer steps).
fn killed_at(args: &[&str], out: &Path, k: usize) -> Option<Output> {
    let mut child = cmd(args, out)
        .env(SWAP_STEP, format!("pause:{k}"))
        .stdout(Stdio::null())
        .stderr(Stdio::piped())
        .spawn()
        .unwrap();
    let mut err = std::io::BufReader::new(child.stderr.take().unwrap());
    let mut seen = String::new();
    let mut line = String::new();
    while err.read_line(&mut line).unwrap() > 0 {
        if line.starts_with(&format!("swap step {k}:")) {
            child.kill().unwrap();
            child.wait().unwrap();
            return None;
        }
        seen.push_str(&line);
        line.clear();
    }
    let status = child.wait().unwrap();
    Some(Output {
        status,
        stdout: Vec::new(),
        stderr: seen.into_bytes(),
    })
}

/// What the next run into a folder does first: take the lock, finish or
/// undo a stopped swap, clear what dead runs left; here without writing.
fn recover(dir: &Path) {
    drop(Generation::begin(dir, "test").unwrap());
}

/// Whether a command did its work: 0, or 3 (`plan`: no reliable path) or
/// 4 (`check-route`: some of the route lost), which write their files too.
fn ran(o: &Output) -> bool {
    matches!(o.status.code(), Some(0 | 3 | 4))
}

/// A folder written by `old` (plus a file of the user's), and the folder
/// `new` makes of a copy of it when nothing stops it.
struct Case {
    _tmp: tempfile::TempDir,
    root: PathBuf,
    old: BTreeMap<String, Vec<u8>>,
    new: BTreeMap<String, Vec<u8>>,
}

fn case(old: &[&str], new: &[&str]) -> Case {
    let tmp = tempfile::tempdir().unwrap();
    let root = tmp.path().to_path_buf();
    let t = root.join("template");
    let o = cmd(old, &t).output().unwrap();
    assert!(ran(&o), "{}", stderr(&o));
    std::fs::write(t.join("notes.txt"), "the user's own").unwrap();
    let n = root.join("reference");
    copy_dir(&t, &n);
    let o = cmd(new, &n).output().unwrap();
    assert!(ran(&o), "{}", stderr(&o));
    record_holds(&n);
    Case {
        _tmp: tmp,
        old: snapshot(&t),
        new: snapshot(&n),
        root,
    }
}

impl Case {
    /// Kills `new` at swap step `k` in a copy of the old folder, recovers,
    /// and checks that the folder is one run's whole; false once the swap
    /// has no step `k`.
    fn kill_at(&self, new: &[&str], k: usize) -> bool {
        let d = self.root.join(format!("k{k}"));
        copy_dir(&self.root.join("template"), &d);
        if let Some(o) = killed_at(new, &d, k) {
            assert!(ran(&o), "{}", stderr(&o));
            return false;
        }
        recover(&d);
        let now = snapshot(&d);
        assert!(
            now == self.old || same_run(&now, &self.new),
            "killed at swap step {k}: the folder is neither run's whole: {:?}\nold {:?}\nnew {:?}",
            names(&now),
            names(&self.old),
            names(&self.new)
        );
        std::fs::remove_dir_all(&d).unwrap();
        true
    }

    /// [`Case::kill_at`] at every step (two runs at a time); the steps.
    fn kill_at_every_step(&self, new: &[&str]) -> usize {
        let mut k = 0;
        loop {
            let (a, b) = std::thread::scope(|s| {
                let a = s.spawn(|| self.kill_at(new, k));
                let b = s.spawn(|| self.kill_at(new, k + 1));
                (a.join().unwrap(), b.join().unwrap())
            });
            if !a {
                return k;
            }
            if !b {
                return k + 1;
            }
            k += 2;
        }
    }
}

const CPU: [&str; 2] = ["--backend", "cpu"];

fn args<'a>(head: &[&'a str], tail: &[&'a str]) -> Vec<&'a str> {
    head.iter().chain(&CPU).chain(tail).copied().collect()
}

#[test]
#[cfg(unix)]
fn a_build_killed_at_any_step_of_its_swap_leaves_one_whole_generation() {
    // Seen failing before the journal: killed at the 13th step, the folder
    // held the new counts.npy and meta.json beside the old pictures, the
    // old nav2/, report.html and markers.imk gone.
    let old = args(
        &["build"],
        &[
            "--resolution",
            "24",
            "--nav2",
            "--html",
            "--markers-format",
            "imk",
        ],
    );
    let new = args(&["build"], &["--resolution", "28"]);
    let c = case(&old, &new);
    let steps = c.kill_at_every_step(&new);
    // The journal, each previous file out, each new one in, the record.
    let files = |m: &BTreeMap<String, Vec<u8>>| {
        m.keys()
            .filter(|k| *k != "notes.txt" && *k != ".generation")
            .count()
    };
    assert_eq!(steps, 1 + files(&c.old) + files(&c.new) + 1);
}

#[test]
#[cfg(unix)]
fn graph_plan_check_route_and_evaluate_killed_in_their_swap_leave_one_generation() {
    let u = "scenes/u_shape.toml";
    let cases: [(Vec<&str>, Vec<&str>); 4] = [
        (
            args(&["graph", u], &["--resolution", "24"]),
            args(&["graph", u], &["--resolution", "24", "--layer-deg", "90"]),
        ),
        (
            args(&["plan", "scenes/corridor.toml"], &["--resolution", "32"]),
            args(
                &["plan", "scenes/corridor.toml"],
                &[
                    "--resolution",
                    "32",
                    "--start",
                    "3,6.5,340",
                    "--goal",
                    "3,5,340",
                ],
            ),
        ),
        (
            args(
                &["check-route", u, "scenes/routes/u_shape.csv"],
                &["--resolution", "24"],
            ),
            args(
                &["check-route", u, "scenes/routes/u_shape.csv"],
                &["--resolution", "28"],
            ),
        ),
        (
            args(&["evaluate", u], &["--resolution", "24", "--nav2"]),
            args(
                &["evaluate", u],
                &["--resolution", "24", "--nav2", "--nav2-speed-floor", "30"],
            ),
        ),
    ];
    for (old, new) in &cases {
        let c = case(old, new);
        // Mid-way through the moves, and at the record's write.
        let files = c.old.len() + c.new.len() - 4;
        for k in [1 + files / 2, files + 1] {
            assert!(c.kill_at(new, k), "{new:?}: no swap step {k}");
        }
    }
}

/// The library's swap, failing (`Err`) at step `at` of `phase`.
fn fail_at(phase: Phase, at: usize) -> locspace::output::generation::SwapHook {
    Box::new(move |s: &Step| {
        if s.phase == phase && s.index == at {
            Err(std::io::Error::other("injected"))
        } else {
            Ok(())
        }
    })
}

#[test]
#[cfg(unix)]
fn a_swap_failing_at_any_step_leaves_the_previous_generation() {
    let old = args(
        &["build"],
        &["--resolution", "24", "--nav2", "--markers-format", "imk"],
    );
    let new = args(&["build"], &["--resolution", "28"]);
    let c = case(&old, &new);
    // Through the binary, failing at every step: exit 2 (bad input: an
    // output folder that cannot be written), the previous files as they
    // were, at once.
    for k in 0.. {
        let d = c.root.join(format!("f{k}"));
        copy_dir(&c.root.join("template"), &d);
        let o = cmd(&new, &d)
            .env(SWAP_STEP, format!("fail:{k}"))
            .output()
            .unwrap();
        if o.status.success() {
            assert!(k > 20, "the swap has only {k} steps");
            assert!(same_run(&snapshot(&d), &c.new));
            break;
        }
        assert_eq!(o.status.code(), Some(2), "step {k}: {}", stderr(&o));
        assert!(
            stderr(&o).contains("injected by"),
            "step {k}: {}",
            stderr(&o)
        );
        assert!(
            !stderr(&o).contains(".staging-"),
            "step {k}: {}",
            stderr(&o)
        );
        assert_eq!(
            snapshot(&d),
            c.old,
            "failed at step {k}: the folder changed"
        );
        std::fs::remove_dir_all(&d).unwrap();
    }
}

#[test]
#[cfg(unix)]
fn a_swap_stopped_while_undone_or_finished_is_completed_by_the_next_run() {
    use locspace::output::{OutputOptions, write_build_into};
    let scene = locspace::Scene::default_scene(&locspace::SceneOverrides {
        resolution: Some(24),
        ..Default::default()
    })
    .unwrap();
    let engine = locspace::Engine::new(&scene, locspace::BackendChoice::Cpu, None).unwrap();
    let b = engine.build(&scene.landmark_positions(), None).unwrap();
    let tmp = tempfile::tempdir().unwrap();
    let t = tmp.path().join("t");
    let nav2 = OutputOptions {
        nav2: Some(Default::default()),
        ..Default::default()
    };
    locspace::output::write_build(&t, &scene, &engine, &b, &nav2).unwrap();
    let old = snapshot(&t);
    let write = |d: &Path, hook| {
        Generation::begin(d, "build")
            .unwrap()
            .with_hook(hook)
            .write(|s| write_build_into(s, &scene, &engine, &b, &OutputOptions::default()))
            .map(|_| ())
    };
    // A swap failing at its 20th step (the 4th file moved in, after the
    // 15 previous ones moved aside) is undone; the undo is stopped at each
    // of its steps in turn (as a kill there would), and the next run puts
    // the previous files back.
    for j in 0.. {
        let d = tmp.path().join(format!("u{j}"));
        copy_dir(&t, &d);
        let hook: locspace::output::generation::SwapHook = Box::new(move |s: &Step| {
            let stop = (s.phase == Phase::Swap && s.index == 20)
                || (s.phase == Phase::Recover && s.index == j);
            if stop {
                Err(std::io::Error::other("injected"))
            } else {
                Ok(())
            }
        });
        let e = write(&d, hook).unwrap_err();
        let undone = snapshot(&d) == old;
        recover(&d);
        assert_unchanged(
            &snapshot(&d),
            &old,
            &format!("undo stopped at its step {j}: {e}"),
        );
        if undone {
            break;
        }
        assert!(j < 100);
    }
    // A swap stopped after its record was written is finished by the next
    // run: the new generation, no backup or staging left.
    for j in 0..3 {
        let d = tmp.path().join(format!("f{j}"));
        copy_dir(&t, &d);
        write(&d, fail_at(Phase::Recover, j)).unwrap();
        assert!(d.join(".swap").exists(), "finish stopped at {j}");
        recover(&d);
        let now = snapshot(&d);
        assert!(
            !now.keys().any(|k| k.starts_with('.') && k != ".generation"),
            "{:?}",
            now.keys()
        );
        assert!(!now.contains_key("nav2/keepout.pgm"));
        record_holds(&d);
    }
}

#[test]
#[cfg(unix)]
fn a_rename_the_system_refuses_leaves_the_previous_generation() {
    // Seen failing before the journal: the previous nav2/ deleted, the
    // folder mixed. A real refusal: an immutable file (chattr +i, as root)
    // or, for another user, a folder without write permission.
    let old = args(&["build"], &["--resolution", "24", "--nav2"]);
    let new = args(&["build"], &["--resolution", "28"]);
    let c = case(&old, &new);
    let d = c.root.join("ro");
    copy_dir(&c.root.join("template"), &d);
    let pinned = d.join("nav2/speed.yaml");
    let chattr = |flag: &str| {
        std::process::Command::new("chattr")
            .arg(flag)
            .arg(&pinned)
            .status()
            .is_ok_and(|s| s.success())
    };
    let immutable = chattr("+i");
    let locked_dir = !immutable && {
        use std::os::unix::fs::PermissionsExt;
        std::fs::set_permissions(d.join("nav2"), std::fs::Permissions::from_mode(0o555)).unwrap();
        std::fs::File::create(d.join("nav2/probe")).is_err()
    };
    if !immutable && !locked_dir {
        eprintln!("skipped: neither chattr +i nor a read-only folder refuses a rename here");
        return;
    }
    let o = cmd(&new, &d).output().unwrap();
    if immutable {
        chattr("-i");
    } else {
        use std::os::unix::fs::PermissionsExt;
        std::fs::set_permissions(d.join("nav2"), std::fs::Permissions::from_mode(0o755)).unwrap();
    }
    assert_eq!(o.status.code(), Some(2), "{}", stderr(&o));
    assert!(stderr(&o).contains("nav2/"), "{}", stderr(&o));
    assert_unchanged(&snapshot(&d), &c.old, "a refused rename");
    // Once the file can be moved, the next build goes through.
    let o = cmd(&new, &d).output().unwrap();
    assert_eq!(o.status.code(), Some(0), "{}", stderr(&o));
    assert!(same_run(&snapshot(&d), &c.new));
}

fn build_into(d: &Path) -> Output {
    cmd(&args(&["build"], &["--resolution", "24"]), d)
        .output()
        .unwrap()
}

#[test]
fn a_foreign_report_json_or_record_vouches_for_no_file() {
    // Seen failing before: a report.json of another program listing the
    // user's files made the next build delete them.
    let tmp = tempfile::tempdir().unwrap();
    let d = tmp.path().join("d");
    std::fs::create_dir_all(d.join("sub")).unwrap();
    std::fs::write(d.join("mydata.csv"), "1,2\n").unwrap();
    std::fs::write(d.join("sub/notes.txt"), "mine").unwrap();
    std::fs::write(
        d.join("report.json"),
        r#"{"generator": "another program", "files": ["mydata.csv", "sub/notes.txt"]}"#,
    )
    .unwrap();
    let before = snapshot(&d);
    // build would replace that report.json: refused, naming it.
    let o = build_into(&d);
    assert_eq!(o.status.code(), Some(2), "{}", stderr(&o));
    assert!(stderr(&o).contains("report.json"), "{}", stderr(&o));
    assert_unchanged(&snapshot(&d), &before, "a refused build");
    // graph writes no report.json: it goes through and removes nothing.
    let graph = args(&["graph"], &["--resolution", "24"]);
    let o = cmd(&graph, &d).output().unwrap();
    assert_eq!(o.status.code(), Some(0), "{}", stderr(&o));
    // A record of an older version (a bare list) or one whose digests do
    // not match vouches for nothing either.
    std::fs::write(d.join(".generation"), "mydata.csv\nsub/notes.txt\n").unwrap();
    let o = cmd(&graph, &d).output().unwrap();
    assert_eq!(o.status.code(), Some(2), "{}", stderr(&o));
    assert!(stderr(&o).contains("graph.json"), "{}", stderr(&o));
    let now = snapshot(&d);
    for (k, v) in &before {
        assert_eq!(now.get(k), Some(v), "{k} was changed");
    }
}

#[test]
fn a_users_file_where_a_run_writes_is_refused_and_an_edited_one_kept() {
    // Seen failing before: a surveyed markers.csv that no run wrote was
    // replaced by the scene's landmarks, silently.
    let tmp = tempfile::tempdir().unwrap();
    let d = tmp.path().join("d");
    std::fs::create_dir_all(&d).unwrap();
    std::fs::write(d.join("markers.csv"), "x,y,name\n1,2,surveyed\n").unwrap();
    let o = build_into(&d);
    assert_eq!(o.status.code(), Some(2), "{}", stderr(&o));
    assert!(stderr(&o).contains("markers.csv"), "{}", stderr(&o));
    assert_eq!(
        std::fs::read_to_string(d.join("markers.csv")).unwrap(),
        "x,y,name\n1,2,surveyed\n"
    );
    assert!(
        !d.join("report.json").exists(),
        "the refused run wrote files"
    );
    // A build's own markers.csv, edited since: refused too.
    let e = tmp.path().join("e");
    let nav2 = args(&["build"], &["--resolution", "24", "--nav2"]);
    assert_eq!(cmd(&nav2, &e).output().unwrap().status.code(), Some(0));
    std::fs::write(e.join("markers.csv"), "x,y\n3,4\n").unwrap();
    let o = build_into(&e);
    assert_eq!(o.status.code(), Some(2), "{}", stderr(&o));
    assert!(stderr(&o).contains("markers.csv"), "{}", stderr(&o));
    // An edited file the next run does not write is kept, the user's now;
    // the rest of the previous run goes.
    std::fs::remove_file(e.join("markers.csv")).unwrap();
    let edited = e.join("nav2/keepout.yaml");
    std::fs::write(&edited, "mine now\n").unwrap();
    let o = build_into(&e);
    assert_eq!(o.status.code(), Some(0), "{}", stderr(&o));
    assert_eq!(std::fs::read_to_string(&edited).unwrap(), "mine now\n");
    assert!(!e.join("nav2/keepout.pgm").exists());
    record_holds(&e);
}
