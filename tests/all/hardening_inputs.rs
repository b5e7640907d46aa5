//! Issue 30, second round of hardening, rule 3 (bad input is exit 2 with a
//! message that names the culprit in the user's terms) and the limits of
//! rule 4 that are checked before work: each test named after what a
//! hostile but ordinary user met, and each fails on the code before the fix.

use crate::common::{bin, stderr};
use glam::DVec2;
use locspace::{Scene, SceneOverrides};
use std::path::{Path, PathBuf};
use std::process::Output;

/// The shipped warehouse map (YAML and PGM) copied into `dir`, with the
/// YAML's lines `key: value` replaced by `edits`; the YAML's path.
fn map_copy(dir: &Path, edits: &[(&str, &str)]) -> PathBuf {
    let maps = Path::new(env!("CARGO_MANIFEST_DIR")).join("scenes/maps");
    std::fs::copy(maps.join("warehouse.pgm"), dir.join("warehouse.pgm")).unwrap();
    let mut yaml = std::fs::read_to_string(maps.join("warehouse.yaml")).unwrap();
    for (key, value) in edits {
        let line = yaml
            .lines()
            .find(|l| l.starts_with(&format!("{key}:")))
            .unwrap_or_else(|| panic!("no {key} in the map YAML"))
            .to_string();
        yaml = yaml.replace(&line, &format!("{key}: {value}"));
    }
    let path = dir.join("warehouse.yaml");
    std::fs::write(&path, yaml).unwrap();
    path
}

/// `build` of `scene` into a folder of `dir`, on the CPU.
fn build(scene: &Path, dir: &Path, extra: &[&str]) -> Output {
    bin()
        .arg("build")
        .arg(scene)
        .args(["--backend", "cpu", "--out"])
        .arg(dir.join("out"))
        .args(extra)
        .output()
        .unwrap()
}

fn refused(o: &Output, words: &[&str]) {
    let e = stderr(o);
    assert_eq!(o.status.code(), Some(2), "{e}");
    for w in words {
        assert!(e.contains(w), "{w:?} not in: {e}");
    }
    assert!(!e.contains("internal error") && !e.contains("NaN"), "{e}");
}

#[test]
fn map_resolution_of_1e_200_or_1e200_is_refused_naming_the_field() {
    for r in ["1e-200", "1e200", "0.00000001"] {
        let dir = tempfile::tempdir().unwrap();
        let yaml = map_copy(dir.path(), &[("resolution", r)]);
        let o = build(&yaml, dir.path(), &[]);
        refused(&o, &["`resolution`", "0.0001 to 1000"]);
        assert!(!dir.path().join("out/report.json").exists());
    }
}

#[test]
fn pgm_sample_above_its_maxval_is_refused_naming_the_pixel() {
    let dir = tempfile::tempdir().unwrap();
    let yaml = map_copy(dir.path(), &[("image", "bad.pgm")]);
    let mut data = vec![100u8; 40 * 30];
    data[2 * 40 + 7] = 201;
    let mut pgm = b"P5\n40 30\n200\n".to_vec();
    pgm.extend(data);
    std::fs::write(dir.path().join("bad.pgm"), pgm).unwrap();
    let o = build(&yaml, dir.path(), &[]);
    refused(
        &o,
        &["`image`", "row 2, column 7 is 201", "maxval 200", "netpbm"],
    );
}

#[test]
fn a_flag_that_breaks_a_rule_is_named_not_the_files_line() {
    let o = build(
        Path::new("scenes/u_shape.toml"),
        tempfile::tempdir().unwrap().path(),
        &["--fov", "4"],
    );
    let e = stderr(&o);
    assert_eq!(o.status.code(), Some(2), "{e}");
    assert!(e.starts_with("error: --fov 4:"), "{e}");
    assert!(e.contains("layer width 5"), "{e}");
}

#[test]
fn a_bad_plan_query_is_refused_before_any_query_is_planned() {
    let dir = tempfile::tempdir().unwrap();
    let scene = dir.path().join("two_plans.toml");
    let text = std::fs::read_to_string("scenes/corridor.toml").unwrap();
    // A second query whose start lies outside the workspace.
    std::fs::write(
        &scene,
        format!("{text}\n[[plan]]\nstart = [-50.0, -50.0, 0.0]\ngoal = [1.0, 1.0, 0.0]\n"),
    )
    .unwrap();
    let out = dir.path().join("plan");
    let o = bin()
        .args(["plan", "--backend", "cpu", "--out"])
        .arg(&out)
        .arg(&scene)
        .output()
        .unwrap();
    refused(&o, &["two_plans.toml", "`plan[1]`", "start (-50, -50)"]);
    assert!(
        !out.exists(),
        "work was done and written before the refusal"
    );
}

#[test]
fn a_scene_file_that_is_not_utf8_names_the_line_and_column() {
    let dir = tempfile::tempdir().unwrap();
    let scene = dir.path().join("latin1.toml");
    std::fs::write(&scene, b"# ok\nname = \"caf\xe9\"\n[workspace]\n").unwrap();
    let o = build(&scene, dir.path(), &[]);
    refused(&o, &["latin1.toml:2:", "0xE9 at column 12", "UTF-8"]);
}

#[test]
fn a_duplicate_yaml_key_is_named_in_the_users_terms() {
    let dir = tempfile::tempdir().unwrap();
    let yaml = map_copy(dir.path(), &[]);
    let text = std::fs::read_to_string(&yaml).unwrap();
    std::fs::write(&yaml, format!("{text}negate: 0\n")).unwrap();
    let o = build(&yaml, dir.path(), &[]);
    refused(&o, &["`negate` is given twice"]);
    assert!(!stderr(&o).contains("DuplicateKeyPolicy"), "{}", stderr(&o));
}

/// A PNG of `w` x `h` pixels of one RGBA colour, written by the image crate.
fn png(path: &Path, w: u32, h: u32, rgba: [u8; 4]) {
    image::RgbaImage::from_pixel(w, h, image::Rgba(rgba))
        .save(path)
        .unwrap();
}

#[test]
fn a_fully_transparent_png_is_said_to_be_transparent() {
    let dir = tempfile::tempdir().unwrap();
    let yaml = map_copy(dir.path(), &[("image", "clear.png")]);
    png(&dir.path().join("clear.png"), 40, 30, [255, 255, 255, 0]);
    let o = build(&yaml, dir.path(), &[]);
    refused(&o, &["transparent", "unknown"]);
    assert!(!stderr(&o).contains("thresholds"), "{}", stderr(&o));
}

#[test]
fn an_image_too_large_for_memory_is_refused_from_its_header() {
    let dir = tempfile::tempdir().unwrap();
    let yaml = map_copy(dir.path(), &[("image", "big.png")]);
    png(
        &dir.path().join("big.png"),
        4000,
        3000,
        [255, 255, 255, 255],
    );
    let o = bin()
        .arg("build")
        .arg(&yaml)
        .args(["--backend", "cpu", "--out"])
        .arg(dir.path().join("out"))
        .env("LOCSPACE_MAX_MEMORY_MIB", "64")
        .output()
        .unwrap();
    refused(&o, &["4000 x 3000 pixels", "more than the 64 MiB", "crop"]);
    assert!(!stderr(&o).contains("give an 8-bit PGM"), "{}", stderr(&o));
}

#[test]
fn a_pose_off_the_free_space_of_a_map_names_the_pixel_not_a_ring() {
    let scene = Scene::load(
        Path::new("scenes/warehouse.toml"),
        &SceneOverrides::default(),
    )
    .unwrap();
    let ws = &scene.workspace;
    let (lo, hi) = ws.bbox();
    // A point of the map's box that is not in W (inside a rack).
    let blocked = (1..200)
        .flat_map(|i| (1..100).map(move |j| (i, j)))
        .map(|(i, j)| lo + (hi - lo) * DVec2::new(i as f64 / 200.0, j as f64 / 100.0))
        .find(|&p| !ws.contains(p) && locspace::geometry::inside_ring(&ws.outer, p))
        .expect("the warehouse has obstacles");
    let dir = tempfile::tempdir().unwrap();
    let route = dir.path().join("route.csv");
    std::fs::write(
        &route,
        format!("x,y,theta_deg\n{},{},0\n", blocked.x, blocked.y),
    )
    .unwrap();
    let o = bin()
        .args(["check-route", "scenes/warehouse.toml"])
        .arg(&route)
        .args(["--backend", "cpu", "--out"])
        .arg(dir.path().join("out"))
        .output()
        .unwrap();
    refused(&o, &["route.csv:2", "pixel (row", "warehouse.pgm"]);
    assert!(!stderr(&o).contains("holes["), "{}", stderr(&o));
}

#[test]
fn an_optimisation_that_cannot_succeed_is_refused_at_once_with_a_reason() {
    let dir = tempfile::tempdir().unwrap();
    let run = |extra: &[&str]| {
        bin()
            .args(["optimize", "scenes/u_shape.toml", "--backend", "cpu"])
            .args(["--budget", "40000", "--out"])
            .arg(dir.path().join("o"))
            .args(extra)
            .output()
            .unwrap()
    };
    let o = run(&["--landmarks", "3", "--min-landmarks", "5"]);
    refused(&o, &["--landmarks 3", "l = 5", "at least 5"]);
    let o = run(&["--landmarks", "3", "--min-distance", "1000"]);
    refused(
        &o,
        &["no two landmarks fit 1000 apart", "min_distance below"],
    );
    assert!(!stderr(&o).contains("at most 0"), "{}", stderr(&o));
    assert!(!stderr(&o).contains("budget"), "{}", stderr(&o));
    // Refused before any search: nothing was written.
    assert!(!dir.path().join("o/results.csv").exists());
}

#[test]
fn a_full_disk_is_a_failure_not_bad_input() {
    let full = locspace::Error::Io {
        path: "out/counts.npy".into(),
        action: "cannot write file",
        source: std::io::Error::from_raw_os_error(28),
    };
    assert!(!full.is_bad_input(), "ENOSPC must be exit 1, not 2");
    let missing = locspace::Error::Io {
        path: "scene.toml".into(),
        action: "cannot read scene file",
        source: std::io::Error::from(std::io::ErrorKind::NotFound),
    };
    assert!(missing.is_bad_input());
}

/// Rule 2: a resume trusts nothing it did not check. The map image a
/// sweep's scene names changed after the sweep began: the resume is refused
/// naming the file (the digest covered the scene text only, and the
/// remaining runs went on with the new map). A lock refusal on --resume
/// gives advice that can be followed (not "choose another --out").
#[test]
fn a_resume_after_the_map_image_changed_is_refused_naming_the_file() {
    let dir = tempfile::tempdir().unwrap();
    map_copy(dir.path(), &[]);
    let scene = dir.path().join("w.toml");
    std::fs::write(
        &scene,
        "[workspace]\nmap = \"warehouse.yaml\"\n[sensor]\nrange = 10.0\nfov_deg = 180\nmin_landmarks = 2\n[grid]\nresolution = 40\ntheta_step_deg = 30\n",
    )
    .unwrap();
    let out = dir.path().join("sweep");
    let sweep = |extra: &[&str]| {
        bin()
            .arg("optimize")
            .args(extra)
            .args(["--backend", "cpu", "--quiet"])
            .output()
            .unwrap()
    };
    let o = sweep(&[
        scene.to_str().unwrap(),
        "--landmarks",
        "2..3",
        "--placement",
        "border",
        "--objective",
        "volume",
        "--budget",
        "12",
        "--population",
        "4",
        "--search-resolution",
        "40",
        "--out",
        out.to_str().unwrap(),
    ]);
    assert_eq!(o.status.code(), Some(0), "{}", stderr(&o));
    // The same map resumes (nothing left to do, or the rest of it).
    let o = sweep(&["--resume", out.to_str().unwrap()]);
    assert_eq!(o.status.code(), Some(0), "{}", stderr(&o));
    // One pixel of the image changed.
    let pgm = dir.path().join("warehouse.pgm");
    let mut bytes = std::fs::read(&pgm).unwrap();
    let last = bytes.len() - 1;
    bytes[last] = if bytes[last] == 0 { 254 } else { 0 };
    std::fs::write(&pgm, bytes).unwrap();
    let o = sweep(&["--resume", out.to_str().unwrap()]);
    refused(&o, &["warehouse.pgm changed", "--force"]);
    // A folder in use: the advice for --resume is to wait, not another --out.
    std::fs::write(out.join(".lock"), format!("{}\n", std::process::id())).unwrap();
    let o = sweep(&["--resume", out.to_str().unwrap()]);
    let e = stderr(&o);
    assert_ne!(o.status.code(), Some(0), "{e}");
    assert!(!e.contains("choose another --out"), "{e}");
    assert!(e.contains("wait for that run to end"), "{e}");
}
