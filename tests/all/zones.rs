//! Mount zones (issue 38 item 2): `[[no_mount_zone]]` and `[[mount_zone]]`
//! restrict every position the optimiser considers, in both placement
//! modes and both searches; zones that leave no room for n markers at
//! d_lim are refused with the count they allow; `build` and `evaluate`
//! warn about the scene's own landmarks in a forbidden place. Positions
//! are judged here by plain coordinate tests of the zones drawn, not by
//! the library's zone test.

use crate::common::bin;
use locspace::scene::parse_scene;
use locspace::{Scene, SceneOverrides};
use std::path::Path;

/// A 12 x 8 hall with a rack block, a 270 degree sensor of range 6.
const HALL: &str = "name = \"zoned hall\"\n[workspace]\nouter = [[0, 0], [12, 0], [12, 8], [0, 8]]\nholes = [[[3.5, 3.2], [8.5, 3.2], [8.5, 4.8], [3.5, 4.8]]]\n[sensor]\nrange = 6.0\nfov_deg = 270\nmin_landmarks = 2\n[grid]\nresolution = 36\ntheta_step_deg = 10\n[optimize]\nmin_distance = 1.0\n";

/// The south wall's band (y <= 0.5) is forbidden.
const SOUTH: &str = "[[no_mount_zone]]\nname = \"dock doors\"\npolygon = [[-1, -1], [13, -1], [13, 0.5], [-1, 0.5]]\n";
/// Only the east wing (x >= 8) is allowed.
const WING: &str =
    "[[mount_zone]]\nname = \"east wing\"\npolygon = [[8, -1], [13, -1], [13, 9], [8, 9]]\n";

fn write(dir: &Path, name: &str, text: &str) -> std::path::PathBuf {
    let p = dir.join(name);
    std::fs::write(&p, text).unwrap();
    p
}

/// The markers of every best placement a sweep wrote, (x, y).
fn markers(out: &Path) -> Vec<(String, Vec<(f64, f64)>)> {
    let mut all = Vec::new();
    for e in std::fs::read_dir(out).unwrap() {
        let p = e.unwrap().path();
        let name = p.file_name().unwrap().to_string_lossy().to_string();
        if !name.ends_with("_markers.csv") {
            continue;
        }
        let text = std::fs::read_to_string(&p).unwrap();
        let pts = (text.lines().skip(1))
            .map(|l| {
                let f: Vec<&str> = l.split(',').collect();
                (f[1].parse().unwrap(), f[2].parse().unwrap())
            })
            .collect();
        all.push((name, pts));
    }
    assert!(!all.is_empty(), "no markers.csv in {}", out.display());
    all
}

fn optimize(scene: &Path, out: &Path, args: &[&str]) -> std::process::Output {
    bin()
        .args(["optimize", scene.to_str().unwrap(), "--backend", "cpu"])
        .args(["--objective", "projected", "--landmarks", "6", "--quiet"])
        .args(args)
        .args(["--out", out.to_str().unwrap()])
        .output()
        .unwrap()
}

/// The bar: `optimize --placement border --objective projected
/// --landmarks 6` with a forbidden wall, and with one allowed wing, puts
/// no marker outside what is allowed; so does inside placement, and the
/// sampled search.
#[test]
fn optimize_keeps_every_marker_where_the_zones_allow() {
    let dir = tempfile::tempdir().unwrap();
    type Allowed = fn(f64, f64) -> bool;
    let cases: [(&str, &str, Allowed); 2] = [
        ("south", SOUTH, |_, y| y > 0.5),
        ("wing", WING, |x, _| x >= 8.0),
    ];
    for (tag, zone, allowed) in cases {
        let scene = write(dir.path(), &format!("{tag}.toml"), &format!("{HALL}{zone}"));
        for (placement, search) in [("border", "auto"), ("inside", "auto"), ("both", "sampled")] {
            let out = dir.path().join(format!("out-{tag}-{placement}-{search}"));
            let run = optimize(
                &scene,
                &out,
                &[
                    "--placement",
                    placement,
                    "--search",
                    search,
                    "--budget",
                    "240",
                ],
            );
            let err = String::from_utf8_lossy(&run.stderr);
            assert!(run.status.success(), "{tag} {placement} {search}: {err}");
            for (file, pts) in markers(&out) {
                assert_eq!(pts.len(), 6, "{file}");
                for (x, y) in pts {
                    assert!(
                        allowed(x, y),
                        "{tag} {placement} {search}: {file} has a marker at ({x}, {y})"
                    );
                    if placement == "border" || file.contains("border") {
                        let on_wall = x == 0.0
                            || x == 12.0
                            || y == 0.0
                            || y == 8.0
                            || ((3.5..=8.5).contains(&x) && (y == 3.2 || y == 4.8))
                            || ((3.2..=4.8).contains(&y) && (x == 3.5 || x == 8.5));
                        assert!(on_wall, "{file}: ({x}, {y}) is not on a wall");
                    }
                }
            }
        }
    }
    // Not vacuous: without the zones the same runs use the forbidden places.
    let scene = write(dir.path(), "free.toml", HALL);
    let (mut south, mut west) = (0, 0);
    for placement in ["border", "inside"] {
        let out = dir.path().join(format!("out-free-{placement}"));
        let run = optimize(&scene, &out, &["--placement", placement, "--budget", "240"]);
        assert!(
            run.status.success(),
            "{}",
            String::from_utf8_lossy(&run.stderr)
        );
        for (_, pts) in markers(&out) {
            south += pts.iter().filter(|p| p.1 <= 0.5).count();
            west += pts.iter().filter(|p| p.0 < 8.0).count();
        }
    }
    assert!(
        south > 0 && west > 0,
        "{south} south, {west} west of the wing"
    );
}

/// Zones that leave room for fewer than n markers at d_lim are refused
/// with the count they allow: 2 m of wall at d_lim = 1 hold 3.
#[test]
fn zones_without_room_are_refused_with_the_count() {
    let dir = tempfile::tempdir().unwrap();
    let zone = "[[mount_zone]]\nname = \"pillar strip\"\npolygon = [[11.5, 3], [12.5, 3], [12.5, 5], [11.5, 5]]\n";
    let scene = write(dir.path(), "narrow.toml", &format!("{HALL}{zone}"));
    let out = dir.path().join("out");
    let run = optimize(&scene, &out, &["--placement", "border", "--budget", "60"]);
    let err = String::from_utf8_lossy(&run.stderr);
    assert_eq!(run.status.code(), Some(2), "{err}");
    assert!(
        err.contains("at most 3 markers") && err.contains("landmarks"),
        "{err}"
    );
    // Two fit (three only at exactly 3, 4 and 5), and are found there.
    let out3 = dir.path().join("out3");
    let run = bin()
        .args([
            "optimize",
            scene.to_str().unwrap(),
            "--backend",
            "cpu",
            "--quiet",
        ])
        .args([
            "--objective",
            "projected",
            "--landmarks",
            "2",
            "--placement",
            "border",
        ])
        .args(["--budget", "120", "--out", out3.to_str().unwrap()])
        .output()
        .unwrap();
    assert!(
        run.status.success(),
        "{}",
        String::from_utf8_lossy(&run.stderr)
    );
    for (file, pts) in markers(&out3) {
        for (x, y) in pts {
            assert!(x == 12.0 && (3.0..=5.0).contains(&y), "{file}: ({x}, {y})");
        }
    }
    // A forbidding zone over the whole hall leaves room for none.
    let all = "[[no_mount_zone]]\npolygon = [[-1, -1], [13, -1], [13, 9], [-1, 9]]\n";
    let scene = write(dir.path(), "none.toml", &format!("{HALL}{all}"));
    for placement in ["border", "inside"] {
        let run = optimize(
            &scene,
            &dir.path().join(format!("none-{placement}")),
            &["--placement", placement],
        );
        let err = String::from_utf8_lossy(&run.stderr);
        assert_eq!(run.status.code(), Some(2), "{placement}: {err}");
        assert!(err.contains("at most 0 markers"), "{placement}: {err}");
    }
}

/// `build` and `evaluate` name the landmark and the zone when the scene's
/// own landmarks stand where markers may not go; the zones read back.
#[test]
fn build_and_evaluate_warn_about_landmarks_in_forbidden_zones() {
    let dir = tempfile::tempdir().unwrap();
    let lms = "[[landmarks]]\nname = \"dock\"\nx = 6\ny = 0\n[[landmarks]]\nx = 12\ny = 6\n[[landmarks]]\nx = 0\ny = 6\n";
    let scene = write(
        dir.path(),
        "warn.toml",
        &format!("{HALL}{SOUTH}{WING}{lms}"),
    );
    for cmd in ["build", "evaluate"] {
        let mut c = bin();
        c.args([cmd, scene.to_str().unwrap(), "--backend", "cpu"]);
        if cmd == "build" {
            c.args(["--out", dir.path().join(cmd).to_str().unwrap()]);
        }
        let run = c.output().unwrap();
        let err = String::from_utf8_lossy(&run.stderr);
        assert!(run.status.success(), "{cmd}: {err}");
        assert!(
            err.contains("landmarks[0] dock") && err.contains("no_mount_zone[0] \"dock doors\""),
            "{cmd}: {err}"
        );
        assert!(
            err.contains("landmarks[2]") && err.contains("mount_zone[0] \"east wing\""),
            "{cmd}: {err}"
        );
        assert!(
            !err.contains("landmarks[1]"),
            "{cmd}: (12, 6) is allowed: {err}"
        );
    }
    let s = Scene::load(&scene, &SceneOverrides::default()).unwrap();
    let back = parse_scene(&s.to_toml(), "back", &SceneOverrides::default()).unwrap();
    assert_eq!(back.mount_zones, s.mount_zones);
    assert_eq!(
        (s.mount_zones.forbidden.len(), s.mount_zones.allowed.len()),
        (1, 1)
    );
    // A zone with neither polygon nor mask names its field.
    let e = parse_scene(
        &format!("{HALL}[[no_mount_zone]]\nname = \"x\"\n"),
        "bad",
        &SceneOverrides::default(),
    )
    .unwrap_err();
    assert!(e.to_string().contains("no_mount_zone[0]"), "{e}");
    let e = parse_scene(
        &format!("{HALL}[[mount_zone]]\nmask = \"doors.png\"\n"),
        "bad",
        &SceneOverrides::default(),
    )
    .unwrap_err();
    assert!(e.to_string().contains("mount_zone[0].mask"), "{e}");
}

/// Over a map, a zone given as a mask: a `[[no_mount_zone]]` mask over
/// the warehouse's west half (x < 14 m, on pixel columns) keeps every
/// marker of both modes east of it.
#[test]
fn a_mask_zone_over_a_map_keeps_markers_out() {
    const MAPS: &str = concat!(env!("CARGO_MANIFEST_DIR"), "/scenes/maps");
    let dir = tempfile::tempdir().unwrap();
    let yaml = std::fs::read_to_string(Path::new(MAPS).join("warehouse.yaml")).unwrap();
    let pgm = Path::new(MAPS).join("warehouse.pgm");
    let yaml = yaml.replace("image: warehouse.pgm", &format!("image: {}", pgm.display()));
    std::fs::write(dir.path().join("warehouse.yaml"), yaml).unwrap();
    // 600 x 300 pixels of 0.05 m from x = -1: column u covers
    // [-1 + 0.05 u, -1 + 0.05 (u + 1)); columns below 300 end at x = 14.
    let (w, h) = (600, 300);
    let px: Vec<u8> = (0..w * h)
        .map(|i| if i % w < 300 { 255 } else { 0 })
        .collect();
    std::fs::write(
        dir.path().join("west.pgm"),
        crate::common::maps::p5_flat(w, h, &px),
    )
    .unwrap();
    let text = "name = \"masked warehouse\"\n[workspace]\nmap = \"warehouse.yaml\"\n[sensor]\nrange = 8.0\nfov_deg = 180.0\nmin_landmarks = 2\n[grid]\ncell_size = 0.4\ntheta_step_deg = 15.0\n[optimize]\nmin_distance = 1.0\n[[no_mount_zone]]\nname = \"west half\"\nmask = \"west.pgm\"\n";
    let scene = write(dir.path(), "scene.toml", text);
    for placement in ["border", "inside"] {
        let out = dir.path().join(format!("out-{placement}"));
        let run = bin()
            .args([
                "optimize",
                scene.to_str().unwrap(),
                "--backend",
                "cpu",
                "--quiet",
            ])
            .args([
                "--objective",
                "projected",
                "--landmarks",
                "4",
                "--placement",
                placement,
            ])
            .args(["--budget", "120", "--search-resolution", "40"])
            .args(["--out", out.to_str().unwrap()])
            .output()
            .unwrap();
        let err = String::from_utf8_lossy(&run.stderr);
        assert!(run.status.success(), "{placement}: {err}");
        for (file, pts) in markers(&out) {
            for (x, y) in pts {
                assert!(x >= 14.0, "{placement}: {file} has a marker at ({x}, {y})");
            }
        }
    }
}
