//! Issue 37, third round of hardening: flags silently ignored, advice that
//! misleads, files named by what is wrong with them. Each test names its
//! item; a class of flags is listed from what the binary defines (its
//! `--help`); each failed on the code before its fix.

use crate::common::{bin, refused, stderr};
use locspace::SceneOverrides;
use locspace::grid::Grid;
use locspace::planner::PlanOptions;
use locspace::scene::parse_scene;
use std::path::{Path, PathBuf};

/// The subcommands that take arguments (`adapters` takes none).
const COMMANDS: [&str; 6] = [
    "build",
    "graph",
    "plan",
    "optimize",
    "evaluate",
    "check-route",
];

/// An argument of a command's `--help`: a long flag with its value name
/// (`--out <OUT>`: ("--out", Some("OUT"))), or a positional (`<SCENE>`,
/// `[SCENE]`: ("", Some("SCENE"))).
fn arguments(command: &str) -> Vec<(String, Option<String>)> {
    let o = bin().args([command, "--help"]).output().unwrap();
    assert_eq!(o.status.code(), Some(0));
    let mut out = Vec::new();
    for line in String::from_utf8(o.stdout).unwrap().lines() {
        let t = line.trim_start();
        if line.len() - t.len() > 6 {
            continue;
        }
        let first = t.split_whitespace().next().unwrap_or("");
        let value = |s: &str| {
            let s = s.trim_matches(|c| c == '<' || c == '>' || c == '[' || c == ']');
            (!s.is_empty()).then(|| s.to_string())
        };
        if first.starts_with('<') || first.starts_with('[') {
            out.push((String::new(), value(first)));
        } else if let Some(f) = t.split_whitespace().find(|w| w.starts_with("--")) {
            let f = f.trim_end_matches(',').to_string();
            let v = t
                .split_whitespace()
                .skip_while(|w| !w.starts_with("--"))
                .nth(1)
                .filter(|w| w.starts_with('<'))
                .and_then(value);
            out.push((f, v));
        }
    }
    assert!(out.len() > 5, "{command}: {out:?}");
    out
}

/// A valid value for a flag whose value is named `name` in `--help`.
fn sample_value(name: &str) -> &'static str {
    match name {
        "PERCENT" => "20",
        "M" => "0.1",
        "N" => "1",
        "MM" => "50",
        other => panic!("no sample value for <{other}>: add one"),
    }
}

/// Item 10: `--nav2-speed-floor 20` without `--nav2`, `--tag-size` or
/// `--imk-*` without `--markers-format` were exit 0, nothing said. Every
/// flag of every command named `--nav2-*`, `--tag-*` or `--imk-*` (listed
/// from `--help`) is refused without its parent, naming it, before any
/// work; with the parent of another format (`--markers-format imk` for a
/// tag flag), naming the format it applies to; with its own, accepted.
#[test]
fn a_child_flag_without_its_parent_is_refused_for_every_such_flag() {
    let dir = tempfile::tempdir().unwrap();
    let mut seen = 0;
    for command in COMMANDS {
        for (flag, value) in arguments(command) {
            let parent = if flag.starts_with("--nav2-") {
                "--nav2"
            } else if flag.starts_with("--tag-") || flag.starts_with("--imk-") {
                "--markers-format"
            } else {
                continue;
            };
            seen += 1;
            let v = sample_value(value.as_deref().expect("a child flag takes a value"));
            let out = dir.path().join(format!("{command}{flag}"));
            let run = |extra: &[&str]| {
                bin()
                    .args([
                        command,
                        &flag,
                        v,
                        "--backend",
                        "cpu",
                        "--resolution",
                        "16",
                        "--out",
                    ])
                    .arg(&out)
                    .args(extra)
                    .output()
                    .unwrap()
            };
            refused(&run(&[]), &["required", parent]);
            assert!(!out.exists(), "{command} {flag}: files written");
            if parent == "--markers-format" {
                let own_tag: &[&str] = if flag == "--tag-size" {
                    &["--markers-format", "apriltag"]
                } else {
                    &["--markers-format", "apriltag", "--tag-size", "0.2"]
                };
                let (own, other): (&[&str], &[&str]) = if flag.starts_with("--tag-") {
                    (own_tag, &["--markers-format", "imk"])
                } else {
                    (
                        &["--markers-format", "imk"],
                        &["--markers-format", "apriltag", "--tag-size", "0.2"],
                    )
                };
                let wanted = if flag.starts_with("--tag-") {
                    "apriltag"
                } else {
                    "imk"
                };
                refused(
                    &run(other),
                    &[
                        &flag,
                        &format!("applies to --markers-format {wanted}, which is not asked for"),
                    ],
                );
                if command == "build" {
                    let o = run(own);
                    assert_eq!(o.status.code(), Some(0), "{command} {flag}: {}", stderr(&o));
                }
            } else if command != "optimize" {
                let o = run(&["--nav2"]);
                assert_eq!(o.status.code(), Some(0), "{command} {flag}: {}", stderr(&o));
            }
        }
    }
    // build: the speed floor, two tag and four imk flags; evaluate: the
    // floor; optimize: the six marker flags.
    assert!(seen >= 14, "{seen} child flags found");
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

/// A file that cannot be read though it exists: mode 000, or, as root
/// (whom modes do not stop), a kernel file that refuses reads to everyone.
fn unreadable(dir: &Path) -> Option<PathBuf> {
    use std::os::unix::fs::PermissionsExt;
    let p = dir.join("unreadable");
    std::fs::write(&p, "x,y\n").unwrap();
    std::fs::set_permissions(&p, std::fs::Permissions::from_mode(0o000)).unwrap();
    if std::fs::read(&p).is_err() {
        return Some(p);
    }
    let k = PathBuf::from("/proc/sys/vm/drop_caches");
    (k.exists() && std::fs::read(&k).is_err()).then_some(k)
}

/// Item 20: `evaluate --placements DIR` was exit 1. Every argument of
/// every command that reads a file (listed from `--help`: the scene and
/// route positionals, and flags whose value is a FILE, a .csv or a DIR to
/// read, `--out` left out) given a directory, a missing path or an
/// unreadable file, is exit 2 naming the path.
#[test]
fn every_path_a_command_reads_refuses_a_directory_or_a_missing_or_unreadable_file() {
    let dir = tempfile::tempdir().unwrap();
    let folder = dir.path().join("a folder");
    std::fs::create_dir(&folder).unwrap();
    let plain = dir.path().join("plain.txt");
    std::fs::write(&plain, "x").unwrap();
    let missing = dir.path().join("missing.csv");
    let locked = unreadable(dir.path());
    let route = dir.path().join("route.csv");
    std::fs::write(&route, "x,y,theta_deg\n1,1,0\n").unwrap();
    let scene = PathBuf::from("scenes/u_shape.toml");
    let mut tried = 0;
    for command in COMMANDS {
        for (flag, value) in arguments(command) {
            let Some(value) = value else { continue };
            let reads_file = value.contains("FILE") || value.ends_with(".csv") || value == "SCENE";
            let reads_dir = value == "DIR" && flag != "--out";
            if !(reads_file || reads_dir) {
                continue;
            }
            let mut bad = vec![missing.clone()];
            bad.push(if reads_dir {
                plain.clone()
            } else {
                folder.clone()
            });
            bad.extend(locked.clone().filter(|_| reads_file));
            for path in bad {
                // The other arguments valid: check-route's two positionals.
                let mut args: Vec<std::ffi::OsString> = vec![command.into()];
                match (command, flag.as_str(), value.as_str()) {
                    ("check-route", "", "SCENE") => {
                        args.extend([path.clone().into(), route.clone().into()])
                    }
                    ("check-route", "", _) => {
                        args.extend([scene.clone().into(), path.clone().into()])
                    }
                    ("check-route", f, _) => args.extend([
                        scene.clone().into(),
                        route.clone().into(),
                        f.into(),
                        path.clone().into(),
                    ]),
                    (_, "", _) => args.push(path.clone().into()),
                    (_, f, _) => args.extend([f.into(), path.clone().into()]),
                }
                let mut run = bin();
                run.args(&args);
                // --resume takes its settings from the folder; evaluate's
                // --out is --nav2's.
                if flag != "--resume" {
                    run.args(["--backend", "cpu", "--resolution", "16"]);
                }
                if command != "evaluate" && flag != "--resume" {
                    run.arg("--out").arg(dir.path().join("out"));
                }
                let o = run.output().unwrap();
                let shown = path.display().to_string();
                let what = format!("{command} {flag} <{value}> = {shown}");
                assert_eq!(o.status.code(), Some(2), "{what}: {}", stderr(&o));
                assert!(stderr(&o).contains(&shown), "{what}: {}", stderr(&o));
                tried += 1;
            }
        }
    }
    // Six scenes, six landmarks files, placements, route, route.csv, resume.
    assert!(tried >= 16 * 2, "{tried} cases");
}

/// A PNG of `w` x `h` 8-bit grey pixels whose data is `rows` zlib-packed
/// rows (each a filter byte and `w` samples), with correct CRCs: what a
/// decoder reads up to the end of the data.
fn png(w: u32, h: u32, rows: u32) -> Vec<u8> {
    use std::io::Write;
    let chunk = |kind: &[u8], data: &[u8]| {
        let mut crc = flate2::Crc::new();
        crc.update(kind);
        crc.update(data);
        let mut c = (data.len() as u32).to_be_bytes().to_vec();
        c.extend(kind);
        c.extend(data);
        c.extend(crc.sum().to_be_bytes());
        c
    };
    let mut ihdr = w.to_be_bytes().to_vec();
    ihdr.extend(h.to_be_bytes());
    ihdr.extend([8, 0, 0, 0, 0]);
    let mut z = flate2::write::ZlibEncoder::new(Vec::new(), flate2::Compression::default());
    for r in 0..rows {
        let row: Vec<u8> = (0..=w)
            .map(|j| {
                if j == 0 {
                    0
                } else {
                    ((r * 7 + j * 13) % 251) as u8
                }
            })
            .collect();
        z.write_all(&row).unwrap();
    }
    let data = z.finish().unwrap();
    let mut f = b"\x89PNG\r\n\x1a\n".to_vec();
    f.extend(chunk(b"IHDR", &ihdr));
    f.extend(chunk(b"IDAT", &data));
    f.extend(chunk(b"IEND", b""));
    f
}

/// Item 23: a PNG whose header claims 30000 x 30000 pixels with little
/// data was told to "give a PNG". Every map image that is a PNG or a
/// netpbm file but lacks its data (a header claiming more pixels than the
/// file can hold, or a file cut short) is refused saying what is wrong
/// with that file, its size and the pixels claimed, never asking for the
/// format it already is.
#[test]
fn a_map_image_that_lacks_its_data_is_named_cut_short() {
    let dir = tempfile::tempdir().unwrap();
    let whole = png(200, 200, 200);
    let mut pgm5 = b"P5\n3000 3000\n255\n".to_vec();
    pgm5.extend([255u8; 100]);
    let cases: Vec<(&str, Vec<u8>, &str)> = vec![
        (
            "claims.png",
            png(30000, 30000, 1),
            "its header claims 30000 x 30000 pixels",
        ),
        (
            "small.png",
            png(3000, 3000, 1),
            "its header claims 3000 x 3000 pixels",
        ),
        (
            "cut.png",
            whole[..whole.len() / 2].to_vec(),
            "a PNG whose header claims 200 x 200 pixels",
        ),
        ("cut.pgm", pgm5, "its header claims 3000 x 3000 pixels"),
        (
            "cut2.pgm",
            b"P2\n300 300\n255\n1 2 3\n".to_vec(),
            "its header claims 300 x 300 pixels",
        ),
    ];
    for (name, bytes, words) in cases {
        std::fs::write(dir.path().join(name), &bytes).unwrap();
        let yaml = dir.path().join(format!("{name}.yaml"));
        std::fs::write(
            &yaml,
            format!("image: {name}\nresolution: 0.05\norigin: [0, 0, 0]\nnegate: 0\noccupied_thresh: 0.65\nfree_thresh: 0.196\n"),
        )
        .unwrap();
        let o = bin()
            .args(["build", "--backend", "cpu", "--out"])
            .arg(dir.path().join("out"))
            .arg(&yaml)
            .output()
            .unwrap();
        let held = format!("{} bytes", bytes.len());
        refused(
            &o,
            &[name, words, &held, "cut short", "export the map again"],
        );
        assert!(
            !stderr(&o).contains("give an 8-bit PGM"),
            "{name}: {}",
            stderr(&o)
        );
    }
}
