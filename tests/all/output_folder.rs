//! The output folder, further (issue 37 items 5, 6, 9, 17, 22; issue 41
//! item 6): SIGTERM is Ctrl-C for every command that runs long; a build
//! and a sweep never share a folder; the lock is taken before the work;
//! report.json lists every file of its generation; filters.yaml names the
//! masks where they are, and a name YAML cannot hold is refused; every
//! error names the file in the output folder, never the staging folder.

use crate::common::{bin, stderr};
use crate::generation::snapshot;
use std::io::BufRead;
use std::path::Path;
use std::process::Stdio;

const CPU: [&str; 4] = ["--backend", "cpu", "--resolution", "24"];

fn with_out<'a>(args: &[&'a str], out: &'a str) -> Vec<&'a str> {
    args.iter()
        .copied()
        .chain(CPU)
        .chain(["--out", out])
        .collect()
}

#[cfg(unix)]
fn signal(pid: u32, sig: &str) {
    let ok = std::process::Command::new("kill")
        .args([sig, &pid.to_string()])
        .status()
        .unwrap();
    assert!(ok.success());
}

/// The commands that write one generation, with arguments.
const GENERATIONS: [&[&str]; 5] = [
    &["build", "--nav2"],
    &["graph"],
    &[
        "plan",
        "scenes/corridor.toml",
        "--start",
        "3,6.5,340",
        "--goal",
        "3,5,340",
    ],
    &[
        "check-route",
        "scenes/u_shape.toml",
        "scenes/routes/u_shape.csv",
    ],
    &["evaluate", "--nav2"],
];

#[test]
#[cfg(unix)]
fn sigterm_and_sighup_give_every_generation_up_and_keep_the_previous_files() {
    // Seen failing before (by hand, main's binary): a build sent SIGTERM
    // during its work died at once, without a message, its staging folder
    // and lock left behind.
    let tmp = tempfile::tempdir().unwrap();
    for (n, args) in GENERATIONS.iter().enumerate() {
        let d = tmp.path().join(format!("d{n}"));
        let ds = d.display().to_string();
        let o = bin().args(with_out(args, &ds)).output().unwrap();
        assert!(matches!(o.status.code(), Some(0 | 3 | 4)), "{}", stderr(&o));
        let before = snapshot(&d);
        let sig = if n % 2 == 0 { "-TERM" } else { "-HUP" };
        // Interrupted once the folder is locked, before the work ends.
        let mut child = bin()
            .args(with_out(args, &ds))
            .env("LOCSPACE_TEST_SWAP_STEP", "pause:begun")
            .stdout(Stdio::null())
            .stderr(Stdio::piped())
            .spawn()
            .unwrap();
        let mut err = std::io::BufReader::new(child.stderr.take().unwrap());
        let mut line = String::new();
        while err.read_line(&mut line).unwrap() > 0 && !line.starts_with("begun:") {
            line.clear();
        }
        assert!(line.starts_with("begun:"), "{args:?}: never began");
        signal(child.id(), sig);
        let mut rest = String::new();
        std::io::Read::read_to_string(&mut err, &mut rest).unwrap();
        let status = child.wait().unwrap();
        assert_eq!(status.code(), Some(130), "{args:?} {sig}: {rest}");
        assert!(
            rest.contains("holds the previous run's files as they were"),
            "{rest}"
        );
        assert_eq!(snapshot(&d), before, "{args:?} {sig}: the folder changed");
        let left: Vec<_> = std::fs::read_dir(&d)
            .unwrap()
            .flatten()
            .map(|e| e.file_name().to_string_lossy().into_owned())
            .filter(|n| n == ".lock" || n.starts_with(".staging-"))
            .collect();
        assert!(left.is_empty(), "{args:?} {sig}: left {left:?}");
    }
}

#[test]
#[cfg(unix)]
fn sigterm_stops_a_sweep_as_ctrl_c_does() {
    // Seen failing before: the sweep died at once, `.lock` left, a best
    // placement's .toml without its picture, no state saved.
    let tmp = tempfile::tempdir().unwrap();
    let out = tmp.path().join("s");
    let mut args: Vec<String> = crate::common::SMALL_SWEEP
        .iter()
        .map(|s| s.to_string())
        .collect();
    let b = args.iter().position(|a| a == "--budget").unwrap();
    args[b + 1] = "1000000".into();
    let mut cmd = bin();
    cmd.args(&args)
        .args(["--placement", "inside", "--out"])
        .arg(&out);
    // Held once it runs, its state saved: then SIGTERM.
    let mut run = crate::common::paused::Paused::spawn(cmd, "started");
    run.wait_for("started");
    run.signal("-TERM");
    let (status, e) = run.finish();
    assert_eq!(status.code(), Some(130), "{e}");
    assert!(e.contains("--resume"), "{e}");
    assert!(!out.join(".lock").exists(), "the lock outlived the run");
    for e in std::fs::read_dir(&out).unwrap().flatten() {
        let name = e.file_name().to_string_lossy().into_owned();
        if let Some(stem) = name
            .strip_prefix("best_")
            .and_then(|n| n.strip_suffix(".toml"))
        {
            for ext in [".png", "_markers.csv"] {
                let f = out.join(format!("best_{stem}{ext}"));
                assert!(f.is_file(), "{} missing beside {name}", f.display());
            }
        }
    }
    let again = bin()
        .args(["optimize", "--quiet", "--stop-after", "1", "--resume"])
        .arg(&out)
        .output()
        .unwrap();
    assert_eq!(again.status.code(), Some(130), "{}", stderr(&again));
}

#[test]
fn a_build_and_a_sweep_never_share_a_folder() {
    // Seen failing before: both runs' files side by side, exit 0.
    let tmp = tempfile::tempdir().unwrap();
    let d = tmp.path().join("b");
    let ds = d.display().to_string();
    let o = bin().args(with_out(&["build"], &ds)).output().unwrap();
    assert_eq!(o.status.code(), Some(0), "{}", stderr(&o));
    let before = snapshot(&d);
    let sweep = |out: &str| {
        bin()
            .args(crate::common::SMALL_SWEEP)
            .args(["--placement", "inside", "--out", out])
            .output()
            .unwrap()
    };
    for force in [false, true] {
        let mut c = bin();
        c.args(crate::common::SMALL_SWEEP)
            .args(["--placement", "inside", "--out", &ds]);
        if force {
            c.arg("--force");
        }
        let o = c.output().unwrap();
        assert_eq!(o.status.code(), Some(2), "{}", stderr(&o));
        assert!(
            stderr(&o).contains(&ds) && stderr(&o).contains("`build` run"),
            "{}",
            stderr(&o)
        );
        assert_eq!(snapshot(&d), before);
    }
    let s = tmp.path().join("s");
    let ss = s.display().to_string();
    assert_eq!(sweep(&ss).status.code(), Some(0));
    let before = snapshot(&s);
    for args in GENERATIONS {
        let o = bin().args(with_out(args, &ss)).output().unwrap();
        assert_eq!(o.status.code(), Some(2), "{args:?}: {}", stderr(&o));
        assert!(stderr(&o).contains("state.json"), "{}", stderr(&o));
        assert_eq!(snapshot(&s), before, "{args:?} changed the sweep's folder");
    }
}

#[test]
fn the_folder_is_locked_before_the_work() {
    // Seen failing before: a locked folder was refused only once the work
    // was done (here: plan judged its query, which needs L, first).
    let tmp = tempfile::tempdir().unwrap();
    let d = tmp.path().join("p");
    std::fs::create_dir_all(&d).unwrap();
    std::fs::write(d.join(".lock"), format!("{}\n", std::process::id())).unwrap();
    let ds = d.display().to_string();
    let o = bin()
        .args(with_out(
            &[
                "plan",
                "scenes/u_shape.toml",
                "--start",
                "-5,1,0",
                "--goal",
                "2,2,0",
            ],
            &ds,
        ))
        .output()
        .unwrap();
    assert_eq!(o.status.code(), Some(2), "{}", stderr(&o));
    assert!(
        stderr(&o).contains("in use by another run"),
        "{}",
        stderr(&o)
    );
}

#[test]
fn report_json_lists_every_file_of_the_generation() {
    // Seen failing before: robot_space.json and the robot pictures were in
    // .generation but not in report.json's `files`.
    let tmp = tempfile::tempdir().unwrap();
    let d = tmp.path().join("r");
    let ds = d.display().to_string();
    let o = bin()
        .args(with_out(
            &["build", "scenes/corridor.toml", "--nav2", "--html"],
            &ds,
        ))
        .output()
        .unwrap();
    assert_eq!(o.status.code(), Some(0), "{}", stderr(&o));
    let read = |f: &str| -> serde_json::Value {
        serde_json::from_slice(&std::fs::read(d.join(f)).unwrap()).unwrap()
    };
    let mut listed: Vec<String> = read("report.json")["files"]
        .as_array()
        .unwrap()
        .iter()
        .map(|f| f.as_str().unwrap().to_string())
        .collect();
    let recorded: Vec<String> = read(".generation")["files"]
        .as_array()
        .unwrap()
        .iter()
        .map(|f| f["path"].as_str().unwrap().to_string())
        .collect();
    let present: Vec<String> = snapshot(&d)
        .into_keys()
        .filter(|k| k != ".generation")
        .collect();
    listed.sort();
    assert!(
        listed.contains(&"robot_space.json".to_string()),
        "{listed:?}"
    );
    assert_eq!(listed, recorded);
    assert_eq!(listed, present);
}

#[test]
fn filters_yaml_names_the_masks_where_they_are() {
    let tmp = tempfile::tempdir().unwrap();
    let d = tmp.path().join("q \"x\" #y: z, [ü]\\ 'w'");
    let ds = d.display().to_string();
    let o = bin()
        .args(with_out(&["evaluate", "--nav2"], &ds))
        .output()
        .unwrap();
    assert_eq!(o.status.code(), Some(0), "{}", stderr(&o));
    let text = std::fs::read_to_string(d.join("nav2/filters.yaml")).unwrap();
    let v: serde_json::Value = serde_saphyr::from_str(&text).unwrap();
    for (server, mask) in [
        ("keepout_filter_mask_server", "keepout.yaml"),
        ("speed_filter_mask_server", "speed.yaml"),
    ] {
        let named = v[server]["ros__parameters"]["yaml_filename"]
            .as_str()
            .unwrap();
        assert_eq!(
            Path::new(named),
            std::path::absolute(d.join("nav2").join(mask)).unwrap()
        );
        assert!(Path::new(named).is_file(), "{named}");
    }
}

#[test]
#[cfg(unix)]
fn an_output_folder_yaml_cannot_name_is_refused_before_the_work() {
    // Seen failing before: filters.yaml named a path with U+FFFD, which
    // map_server would fail to open at launch.
    use std::os::unix::ffi::OsStrExt;
    let tmp = tempfile::tempdir().unwrap();
    let d = tmp.path().join(std::ffi::OsStr::from_bytes(b"bad\xff"));
    for args in [&["build", "--nav2"][..], &["evaluate", "--nav2"]] {
        let o = bin()
            .args(args)
            .args(CPU)
            .arg("--out")
            .arg(&d)
            .output()
            .unwrap();
        assert_eq!(o.status.code(), Some(2), "{}", stderr(&o));
        assert!(
            stderr(&o).contains("--out") && stderr(&o).contains("UTF-8"),
            "{}",
            stderr(&o)
        );
        assert!(!d.exists(), "the refused run made its folder");
    }
    // Without nav2/ nothing names the folder in YAML: the build goes on.
    let o = bin()
        .args(["build"])
        .args(CPU)
        .arg("--out")
        .arg(&d)
        .output()
        .unwrap();
    assert_eq!(o.status.code(), Some(0), "{}", stderr(&o));
}

#[test]
#[cfg(unix)]
fn errors_name_the_file_in_the_output_folder_never_the_staging_folder() {
    // Seen failing before: graph, plan, check-route and evaluate named
    // `.staging-PID/...`, a folder gone once the run failed. A real
    // failure: the file-size limit (SIGXFSZ ignored, so the write fails).
    let tmp = tempfile::tempdir().unwrap();
    for (n, args) in GENERATIONS.iter().enumerate() {
        let d = tmp.path().join(format!("f{n}"));
        let line: Vec<String> = with_out(args, &d.display().to_string())
            .iter()
            .map(|a| format!("'{a}'"))
            .collect();
        let o = std::process::Command::new("bash")
            .current_dir(env!("CARGO_MANIFEST_DIR"))
            .arg("-c")
            .arg(format!(
                "trap '' XFSZ; ulimit -f 1; exec {} {}",
                env!("CARGO_BIN_EXE_locspace-gpu"),
                line.join(" ")
            ))
            .output()
            .unwrap();
        let e = stderr(&o);
        assert!(!matches!(o.status.code(), Some(0 | 3 | 4)), "{args:?}: {e}");
        assert!(e.contains(&format!("{}/", d.display())), "{args:?}: {e}");
        assert!(!e.contains(".staging-"), "{args:?}: {e}");
    }
}
