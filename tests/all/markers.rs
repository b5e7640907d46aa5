//! Marker lists (issue 31): markers.csv round-trips through
//! `--landmarks-file` (the same landmarks, the same measures), and the
//! NAV350 .imk and the apriltag_ros tag map are read here by readers
//! written from their formats' own sources (sick_scan_xd's readNAVIMKfile;
//! apriltag_ros's tags.yaml and its tag frame), not from the writer.

use crate::common::bin;
use locspace::{Scene, SceneOverrides};
use serde_json::Value;
use std::path::{Path, PathBuf};

fn out_of(o: &std::process::Output) -> String {
    format!(
        "{}{}",
        String::from_utf8_lossy(&o.stdout),
        String::from_utf8_lossy(&o.stderr)
    )
}

fn run(args: &[&str], extra: &[&Path]) -> std::process::Output {
    let o = bin()
        .args(args)
        .args(extra)
        .args(["--backend", "cpu"])
        .output()
        .unwrap();
    assert_eq!(o.status.code(), Some(0), "{args:?}: {}", out_of(&o));
    o
}

/// Walls, a hole, cones, bands, a free-standing landmark, corners, a name
/// with a comma.
const SCENE: &str = r#"name = "markers round trip"
[workspace]
outer = [[0, 0], [10, 0], [10, 8], [0, 8]]
holes = [[[4, 3], [6, 3], [6, 5], [4, 5]]]
[sensor]
range = 9.0
fov_deg = 120
min_landmarks = 2
[grid]
resolution = 40
theta_step_deg = 10
[markers]
max_incidence_deg = 70
min_range = 0.3
[[landmarks]]
x = 5.0
y = 0.0
name = "south, door"
[[landmarks]]
x = 0.0
y = 4.0
normal_deg = 10
max_incidence_deg = 180
[[landmarks]]
x = 4.0
y = 3.0
range = 6.0
[[landmarks]]
x = 8.0
y = 6.5
[[landmarks]]
x = 10.0
y = 8.0
min_range = 0.5
[[landmarks]]
x = 6.0
y = 4.2
"#;

fn scene_file(dir: &Path) -> PathBuf {
    let p = dir.join("scene.toml");
    std::fs::write(&p, SCENE).unwrap();
    p
}

fn report(dir: &Path) -> Value {
    serde_json::from_str(&std::fs::read_to_string(dir.join("report.json")).unwrap()).unwrap()
}

/// Build `scene` into a, then the scene with a's markers.csv into b: the
/// same landmarks and measures.
fn round_trip(scene: &Path, tmp: &Path, grid: &[&str]) {
    let (a, b) = (tmp.join("a"), tmp.join("b"));
    let mut args = vec!["build"];
    args.extend(grid);
    run(&args, &[scene, Path::new("--out"), &a]);
    let csv = a.join("markers.csv");
    args.push("--landmarks-file");
    run(&args, &[&csv, scene, Path::new("--out"), &b]);
    let (ra, rb) = (report(&a), report(&b));
    assert_eq!(ra["landmarks"], rb["landmarks"]);
    let (mut ma, mut mb) = (ra["measures"].clone(), rb["measures"].clone());
    assert!(ma["localizable_voxels"].as_u64().unwrap() > 0);
    ma.as_object_mut().unwrap().remove("component_list");
    mb.as_object_mut().unwrap().remove("component_list");
    assert_eq!(ma, mb);
    assert_eq!(
        ra["measures"]["component_list"],
        rb["measures"]["component_list"]
    );
    // The library reads the same markers back, bit for bit.
    let o = SceneOverrides::default();
    let s = Scene::load(scene, &o).unwrap();
    let back = s.with_landmarks_file(&csv).unwrap();
    assert_eq!(s.landmarks.len(), back.landmarks.len());
    for (k, (x, y)) in s.landmarks.iter().zip(&back.landmarks).enumerate() {
        assert_eq!(x.pos, y.pos, "landmark {k}");
        assert_eq!(x.marker, y.marker, "landmark {k}");
        assert_eq!(s.landmark_label(k), back.landmark_label(k));
    }
}

#[test]
fn markers_csv_round_trips_through_landmarks_file() {
    let tmp = tempfile::tempdir().unwrap();
    let scene = scene_file(tmp.path());
    round_trip(&scene, tmp.path(), &[]);
    // The wall columns say which segment each wall marker is on.
    let mut r = csv::Reader::from_path(tmp.path().join("a/markers.csv")).unwrap();
    let head: Vec<String> = r.headers().unwrap().iter().map(String::from).collect();
    assert_eq!(&head[..3], ["name", "x", "y"]);
    let rows: Vec<csv::StringRecord> = r.records().map(|r| r.unwrap()).collect();
    let col = |name: &str| head.iter().position(|h| h == name).unwrap();
    assert_eq!(&rows[0][0], "south, door");
    assert_eq!(&rows[0][col("wall_y0")], "0.0");
    assert_eq!(&rows[0][col("wall_y1")], "0.0");
    assert_eq!(&rows[0][col("normal_deg")], "90.0");
    assert_eq!(&rows[0][col("max_incidence_deg")], "70.0");
    assert_eq!(&rows[1][col("normal_deg")], "10.0");
    assert_eq!(&rows[1][col("max_incidence_deg")], "180.0");
    // The free-standing one: no wall, no normal, no cone; its band.
    for c in ["normal_deg", "wall_x0", "max_incidence_deg", "range"] {
        assert_eq!(&rows[3][col(c)], "", "{c}");
    }
    assert_eq!(&rows[3][col("min_range")], "0.3");
    assert_eq!(&rows[2][col("range")], "6.0");
}

#[test]
fn markers_csv_of_a_map_scene_round_trips() {
    let tmp = tempfile::tempdir().unwrap();
    let scene = Path::new(env!("CARGO_MANIFEST_DIR")).join("scenes/warehouse.toml");
    round_trip(
        &scene,
        tmp.path(),
        &["--cell-size", "0.25", "--theta-step", "15"],
    );
}

/// A NAV350 landmark as sick_scan_xd's readNAVIMKfile reads one.
#[derive(Debug, PartialEq)]
struct ImkLandmark {
    glob_id: u16,
    x_mm: i32,
    y_mm: i32,
    kind: u8,
    sub_type: u16,
    size_mm: u16,
    layers: Vec<u16>,
}

/// `atoi`: leading white space, a sign, digits; 0 when none.
fn atoi(s: &str) -> i64 {
    let s = s.trim_start();
    let (neg, digits) = match s.as_bytes().first() {
        Some(b'-') => (true, &s[1..]),
        Some(b'+') => (false, &s[1..]),
        _ => (false, s),
    };
    let n: i64 = digits
        .bytes()
        .take_while(|b| b.is_ascii_digit())
        .fold(0, |a, b| a * 10 + (b - b'0') as i64);
    if neg { -n } else { n }
}

/// readNAVIMKfile (sick_nav_scandata_parser.cpp): white space to ' ', skip
/// empty lines, `#` comments and the `globID` header, split on spaces,
/// need at least 7 fields, each read with atoi and masked to its type.
fn read_imk(text: &str) -> Vec<ImkLandmark> {
    let mut v = Vec::new();
    for line in text.split('\n') {
        let line: String = line
            .chars()
            .map(|c| if c.is_ascii_whitespace() { ' ' } else { c })
            .collect();
        if line.is_empty() || line.starts_with('#') || line.starts_with("globID") {
            continue;
        }
        let args: Vec<&str> = line.split(' ').filter(|t| !t.is_empty()).collect();
        if args.is_empty() {
            continue;
        }
        assert!(args.len() >= 7, "readNAVIMKfile would ignore {line:?}");
        v.push(ImkLandmark {
            glob_id: (atoi(args[0]) & 0xFFFF) as u16,
            x_mm: (atoi(args[1]) & 0xFFFF_FFFF) as u32 as i32,
            y_mm: (atoi(args[2]) & 0xFFFF_FFFF) as u32 as i32,
            kind: (atoi(args[3]) & 0xFF) as u8,
            sub_type: (atoi(args[4]) & 0xFFFF) as u16,
            size_mm: (atoi(args[5]) & 0xFFFF) as u16,
            layers: args[6..]
                .iter()
                .map(|a| (atoi(a) & 0xFFFF) as u16)
                .collect(),
        });
    }
    v
}

/// apriltag_ros's tag frame in the bundle: the rotation of (qw, qx, qy, qz).
fn rotation(q: [f64; 4]) -> [[f64; 3]; 3] {
    let [w, x, y, z] = q;
    [
        [
            1.0 - 2.0 * (y * y + z * z),
            2.0 * (x * y - w * z),
            2.0 * (x * z + w * y),
        ],
        [
            2.0 * (x * y + w * z),
            1.0 - 2.0 * (x * x + z * z),
            2.0 * (y * z - w * x),
        ],
        [
            2.0 * (x * z - w * y),
            2.0 * (y * z + w * x),
            1.0 - 2.0 * (x * x + y * y),
        ],
    ]
}

#[test]
fn imk_and_apriltag_files_read_as_their_readers_read_them() {
    let tmp = tempfile::tempdir().unwrap();
    let scene = scene_file(tmp.path());
    let out = tmp.path().join("o");
    run(
        &[
            "build",
            "--markers-format",
            "imk,apriltag",
            "--tag-z",
            "1.25",
            "--tag-size",
            "0.162",
            "--imk-type",
            "2",
            "--imk-subtype",
            "3",
            "--imk-size",
            "90",
            "--imk-layer",
            "4",
        ],
        &[&scene, Path::new("--out"), &out],
    );
    let s = Scene::load(&scene, &SceneOverrides::default()).unwrap();
    let imk = read_imk(&std::fs::read_to_string(out.join("markers.imk")).unwrap());
    assert_eq!(imk.len(), s.landmarks.len());
    for (b, (r, l)) in imk.iter().zip(&s.landmarks).enumerate() {
        let want = ImkLandmark {
            glob_id: b as u16 + 1,
            x_mm: (l.pos.x * 1000.0).round() as i32,
            y_mm: (l.pos.y * 1000.0).round() as i32,
            kind: 2,
            sub_type: 3,
            size_mm: 90,
            layers: vec![4],
        };
        assert_eq!(*r, want, "landmark {b}");
    }
    let text = std::fs::read_to_string(out.join("markers_apriltag.yaml")).unwrap();
    let y: Value = serde_saphyr::from_str(&text).unwrap();
    assert_eq!(y["standalone_tags"], serde_json::json!([]));
    let bundles = y["tag_bundles"].as_array().unwrap();
    assert_eq!(bundles.len(), 1);
    assert!(bundles[0]["name"].is_string());
    let layout = bundles[0]["layout"].as_array().unwrap();
    assert_eq!(layout.len(), s.landmarks.len());
    for (b, (t, l)) in layout.iter().zip(&s.landmarks).enumerate() {
        let f = |k: &str| t[k].as_f64().unwrap_or_else(|| panic!("tag {b}: {k}"));
        assert_eq!(t["id"], b as u64, "ids in landmark order");
        assert_eq!(
            (f("size"), f("x"), f("y"), f("z")),
            (0.162, l.pos.x, l.pos.y, 1.25)
        );
        match l.marker.normal {
            Some(n) => {
                let r = rotation([f("qw"), f("qx"), f("qy"), f("qz")]);
                // z (out of the printed face) along the marker's normal, y up.
                let (zc, yc) = ([r[0][2], r[1][2], r[2][2]], [r[0][1], r[1][1], r[2][1]]);
                assert!(
                    (zc[0] - n.cos()).abs() < 1e-9 && (zc[1] - n.sin()).abs() < 1e-9,
                    "tag {b}"
                );
                assert!(zc[2].abs() < 1e-9 && (yc[2] - 1.0).abs() < 1e-9, "tag {b}");
            }
            // apriltag_ros's defaults (qw 1): no orientation written.
            None => assert!(t["qw"].is_null(), "tag {b}"),
        }
    }
}

#[test]
fn marker_flags_refuse_bad_values_naming_the_flag() {
    let tmp = tempfile::tempdir().unwrap();
    let cases: &[(&[&str], &str)] = &[
        (&["--markers-format", "apriltag"], "--tag-size"),
        (
            &[
                "--markers-format",
                "apriltag",
                "--tag-size",
                "0.1",
                "--tag-z",
                "nan",
            ],
            "--tag-z",
        ),
        (
            &[
                "--markers-format",
                "apriltag",
                "--tag-size",
                "0.1",
                "--tag-z",
                "inf",
            ],
            "--tag-z",
        ),
        (
            &["--markers-format", "apriltag", "--tag-size", "-1"],
            "--tag-size",
        ),
        (&["--markers-format", "png"], "--markers-format"),
        (
            &["--markers-format", "imk", "--imk-size", "0"],
            "--imk-size",
        ),
    ];
    for (args, flag) in cases {
        let o = bin()
            .args(["build", "--resolution", "16"])
            .args(*args)
            .arg("--out")
            .arg(tmp.path())
            .output()
            .unwrap();
        let text = out_of(&o);
        assert_eq!(o.status.code(), Some(2), "{args:?}: {text}");
        assert!(text.contains(flag), "{args:?}: {text}");
    }
}

#[test]
fn every_best_placement_gets_its_marker_lists_and_page() {
    let tmp = tempfile::tempdir().unwrap();
    let out = tmp.path().join("opt");
    run(
        &[
            "optimize",
            "--landmarks",
            "3",
            "--placement",
            "both",
            "--budget",
            "6",
            "--population",
            "2",
            "--resolution",
            "24",
            "--theta-step",
            "30",
            "--quiet",
            "--markers-format",
            "imk",
            "--markers-format",
            "apriltag",
            "--tag-size",
            "0.1",
            "--html",
        ],
        &[Path::new("--out"), &out],
    );
    for stem in ["best_n03_inside", "best_n03_border"] {
        for f in [
            format!("{stem}_markers.csv"),
            format!("{stem}_markers.imk"),
            format!("{stem}_markers_apriltag.yaml"),
            format!("{stem}.html"),
        ] {
            assert!(out.join(&f).is_file(), "{f}");
        }
        // The list is the placement's: it reads back to the scene file's landmarks.
        let best = Scene::load(
            &out.join(format!("{stem}.toml")),
            &SceneOverrides::default(),
        )
        .unwrap();
        let back = best
            .with_landmarks_file(&out.join(format!("{stem}_markers.csv")))
            .unwrap();
        let pos = |s: &Scene| {
            s.landmarks
                .iter()
                .map(|l| (l.pos, l.marker))
                .collect::<Vec<_>>()
        };
        assert_eq!(pos(&best), pos(&back), "{stem}");
        // Placed to a micrometre: no float fall in the installer's list.
        let mut r = csv::Reader::from_path(out.join(format!("{stem}_markers.csv"))).unwrap();
        let h = r.headers().unwrap().clone();
        let col = |name: &str| h.iter().position(|c| c == name).unwrap();
        let (x, y) = (col("x"), col("y"));
        for rec in r.records() {
            let rec = rec.unwrap();
            for v in [&rec[x], &rec[y]] {
                let decimals = v.split('.').nth(1).map_or(0, str::len);
                assert!(decimals <= 6, "{stem}: {v} in {rec:?}");
            }
        }
    }
    // --force removes them with the rest of the sweep.
    run(
        &[
            "optimize",
            "--landmarks",
            "2",
            "--placement",
            "inside",
            "--budget",
            "4",
        ],
        &[
            Path::new("--population"),
            Path::new("2"),
            Path::new("--resolution"),
            Path::new("24"),
            Path::new("--theta-step"),
            Path::new("30"),
            Path::new("--quiet"),
            Path::new("--force"),
            Path::new("--out"),
            &out,
        ],
    );
    assert!(!out.join("best_n03_inside_markers.csv").exists());
    assert!(!out.join("best_n03_inside.html").exists());
    assert!(out.join("best_n02_inside_markers.csv").is_file());
}

/// The numbers of every marker list in `scene` with `tags`, as text.
fn marker_texts(scene: &Scene, tags: &locspace::output::markers::TagOptions) -> [String; 2] {
    use locspace::output::markers::{apriltag_yaml, markers_csv};
    [
        String::from_utf8(markers_csv(scene).unwrap()).unwrap(),
        apriltag_yaml(scene, tags).unwrap(),
    ]
}

/// Decimal numbers of a text, as written.
fn numbers_in(text: &str) -> Vec<String> {
    text.split(|c: char| !(c.is_ascii_digit() || "+-.e".contains(c)))
        .filter(|w| w.contains('.') && w.parse::<f64>().is_ok())
        .map(str::to_string)
        .collect()
}

/// Issue 41 item 11: the tag bundle held float fall (3.9000000000000004
/// from a placement's arithmetic, quaternion entries of
/// 4.329780281177467e-17). Its numbers are written short, within 1e-12 of
/// the exact value; numbers given with up to 15 significant digits are
/// written back exactly as given; markers.csv, a landmarks file, reads
/// back to the very positions.
#[test]
fn marker_lists_write_derived_numbers_short_and_inputs_as_given() {
    use glam::DVec2;
    let base = Scene::load(Path::new("scenes/u_shape.toml"), &SceneOverrides::default()).unwrap();
    // 1.3 * 3.0 = 3.9000000000000004, 0.1 * 17.0 = 1.7000000000000002.
    let derived = base
        .with_landmarks(&[DVec2::new(1.3 * 3.0, 0.0), DVec2::new(0.0, 0.1 * 17.0)])
        .unwrap();
    let given = base
        .with_landmarks(&[DVec2::new(0.123456789012345, 0.0), DVec2::new(0.0, 2.5)])
        .unwrap();
    let tags = locspace::output::markers::TagOptions::new(1.2, 0.16).unwrap();
    let [csv, yaml] = marker_texts(&derived, &tags);
    for n in numbers_in(&yaml) {
        let digits = n.split('e').next().unwrap().replace(['-', '.'], "");
        let significant = digits.trim_start_matches('0').len();
        assert!(significant <= 15, "{n} in:\n{yaml}");
        assert!(!n.contains("e-1"), "{n} in:\n{yaml}");
    }
    assert!(
        yaml.contains("x: 3.9\n") && yaml.contains("\"y\": 1.7\n"),
        "{yaml}"
    );
    let back = derived.with_landmarks_csv(&csv, "markers.csv").unwrap();
    for (a, b) in back.landmarks.iter().zip(&derived.landmarks) {
        assert_eq!(a.pos, b.pos);
    }
    let [csv, yaml] = marker_texts(&given, &tags);
    assert!(csv.contains(",0.123456789012345,0.0,"), "{csv}");
    assert!(yaml.contains("0.123456789012345"), "{yaml}");
    let back = given.with_landmarks_csv(&csv, "markers.csv").unwrap();
    assert_eq!(back.landmarks[0].pos, given.landmarks[0].pos);
}
