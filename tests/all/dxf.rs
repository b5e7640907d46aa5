//! CAD drawings in and out (issue 40). The drawings of tests/data/dxf/ are
//! written by ezdxf (tests/data/dxf/make_drawings.py), a DXF writer that
//! is neither this crate nor the `dxf` crate it reads with; beside each is
//! the obstacle geometry as ezdxf evaluates it (its own explosion of the
//! block references, its own curves).
//!
//! The hall's exact geometry is also built here, by hand, from the numbers
//! the script draws with (its own transformation of the block references):
//! the independent pose test judges the build against it, and the same
//! hall given as those polygons in a TOML scene is the volume to keep.
//! markers.dxf is read back with a group-code parser of this file (DXF
//! reference: a file is code / value line pairs; `$INSUNITS` is the
//! header's group 70 after `9 / $INSUNITS`; a CIRCLE's layer is group 8,
//! its centre groups 10 and 20).

use crate::common::{self, check_conservative};
use glam::DVec2;
use locspace::geometry::Workspace;
use locspace::map::dxf::{DxfOptions, DxfUnits};
use locspace::pose;
use locspace::{BackendChoice, Engine, Scene, SceneOverrides};
use std::path::{Path, PathBuf};

const DATA: &str = concat!(env!("CARGO_MANIFEST_DIR"), "/tests/data/dxf");

fn data(name: &str) -> PathBuf {
    Path::new(DATA).join(name)
}

/// The 14 markers (metres): 0.2 m off the walls, racks and the room.
const MARKERS: [(f64, f64); 14] = [
    (0.2, 5.0),
    (0.2, 18.0),
    (10.0, 0.2),
    (25.0, 0.2),
    (39.8, 5.0),
    (39.8, 12.0),
    (20.0, 24.8),
    (5.0, 24.8),
    (33.0, 22.8),
    (28.2, 19.0),
    (37.8, 16.0),
    (27.8, 19.0),
    (9.0, 4.8),
    (21.8, 7.0),
];

/// The scene's sections after `[workspace]`: sensor, grid, markers.
fn rest_of_scene() -> String {
    let mut s = String::from(
        "[sensor]\nrange = 20.0\nfov_deg = 270\nmin_landmarks = 2\n[grid]\ncell_size = 0.1\ntheta_step_deg = 10\n",
    );
    for (x, y) in MARKERS {
        s.push_str(&format!("[[landmarks]]\nx = {x:?}\ny = {y:?}\n"));
    }
    s
}

/// A scene file in a fresh folder; returns the folder (kept alive) and
/// the file.
fn scene_file(workspace: &str) -> (tempfile::TempDir, PathBuf) {
    let dir = tempfile::tempdir().unwrap();
    let path = dir.path().join("hall.toml");
    let text = format!(
        "name = \"hall\"\n[workspace]\n{workspace}\n{}",
        rest_of_scene()
    );
    std::fs::write(&path, text).unwrap();
    (dir, path)
}

fn hall_workspace(extra: &str) -> String {
    format!(
        "dxf = {:?}\ndxf_layers = [\"WALLS\", \"RACKS\", \"COLUMNS\"]\n{extra}",
        data("hall_mm.dxf").display().to_string()
    )
}

fn p(x: f64, y: f64) -> DVec2 {
    DVec2::new(x, y)
}

/// The hall as the script draws it, in metres, built here: the outer
/// walls; the room's four walls, 1 mm thick around their lines (a
/// slightly larger obstacle than the lines, so a stricter judge); each
/// RACK insert's outline and its two POST squares (insertion point +
/// Rz(rotation) diag(sx, sy) (p - base point)); the columns as 64-gons
/// around their circles (again a little larger).
fn exact_hall() -> Workspace {
    let outer = vec![p(0.0, 0.0), p(40.0, 0.0), p(40.0, 25.0), p(0.0, 25.0)];
    let t = 0.001;
    let room = vec![
        p(29.5, 15.0 - t),
        p(38.0 + t, 15.0 - t),
        p(38.0 + t, 23.0 + t),
        p(28.0 - t, 23.0 + t),
        p(28.0 - t, 15.0),
        p(28.0 + t, 15.0),
        p(28.0 + t, 23.0 - t),
        p(38.0 - t, 23.0 - t),
        p(38.0 - t, 15.0 + t),
        p(29.5, 15.0 + t),
    ];
    let mut holes = vec![room];
    // (insertion point mm, rotation deg, x scale, y scale).
    let inserts = [
        ((9000.0, 4000.0), 0.0, 1.0, 1.0),
        ((9000.0, 8000.0), 0.0, -1.25, 1.0),
        ((21000.0, 7000.0), 90.0, 1.0, 1.0),
        ((13000.0, 18000.0), 30.0, 0.75, 0.75),
    ];
    let base = p(4000.0, 600.0);
    for ((ix, iy), rot, sx, sy) in inserts {
        let (s, c) = f64::to_radians(rot).sin_cos();
        let place = |q: DVec2| {
            let d = (q - base) * p(sx, sy);
            (p(ix, iy) + p(c * d.x - s * d.y, s * d.x + c * d.y)) / 1000.0
        };
        let rect = |x0: f64, y0: f64, x1: f64, y1: f64| {
            vec![
                place(p(x0, y0)),
                place(p(x1, y0)),
                place(p(x1, y1)),
                place(p(x0, y1)),
            ]
        };
        holes.push(rect(0.0, 0.0, 8000.0, 1200.0));
        for px in [-300.0, 8300.0] {
            holes.push(rect(px - 100.0, 500.0, px + 100.0, 700.0));
        }
    }
    let columns = [
        (5.0, 12.5),
        (15.0, 12.5),
        (25.0, 12.5),
        (34.0, 9.0),
        (5.0, 20.0),
        (24.0, 20.0),
    ];
    let n = 64;
    let r = 0.25 / (std::f64::consts::PI / n as f64).cos();
    for (cx, cy) in columns {
        holes.push(
            (0..n)
                .map(|k| {
                    let a = k as f64 * std::f64::consts::TAU / n as f64;
                    p(cx + r * a.cos(), cy + r * a.sin())
                })
                .collect(),
        );
    }
    Workspace::new(outer, holes)
}

fn toml_ring(r: &[DVec2]) -> String {
    let v: Vec<String> = r
        .iter()
        .map(|q| format!("[{:?}, {:?}]", q.x, q.y))
        .collect();
    format!("[{}]", v.join(", "))
}

/// ezdxf's chords of the obstacles (`seg,x0,y0,x1,y1,clearance`), in
/// metres.
fn ezdxf_chords(name: &str, metres: f64) -> Vec<(DVec2, DVec2, f64)> {
    let text = std::fs::read_to_string(data(name)).unwrap();
    text.lines()
        .skip(1)
        .map(|l| {
            let f: Vec<f64> = l.split(',').skip(1).map(|v| v.parse().unwrap()).collect();
            (
                p(f[0], f[1]) * metres,
                p(f[2], f[3]) * metres,
                f[4] * metres,
            )
        })
        .collect()
}

fn segment_distance(a: DVec2, b: DVec2, c: DVec2, d: DVec2) -> f64 {
    let to = |q: DVec2, s: DVec2, e: DVec2| {
        let v = e - s;
        let t = if v.length_squared() > 0.0 {
            ((q - s).dot(v) / v.length_squared()).clamp(0.0, 1.0)
        } else {
            0.0
        };
        q.distance(s + v * t)
    };
    let cross = |o: DVec2, u: DVec2, w: DVec2| (u - o).perp_dot(w - o);
    let (d1, d2) = (cross(a, b, c), cross(a, b, d));
    let (d3, d4) = (cross(c, d, a), cross(c, d, b));
    if d1 * d2 < 0.0 && d3 * d4 < 0.0 {
        return 0.0;
    }
    to(a, c, d)
        .min(to(b, c, d))
        .min(to(c, a, b))
        .min(to(d, a, b))
}

/// The least of (distance from the chord to W minus its clearance) over
/// ezdxf's chords; positive when no drawn point is in W. A chord whose
/// midpoint is in W counts as minus infinity.
fn least_clearance(ws: &Workspace, chords: &[(DVec2, DVec2, f64)]) -> f64 {
    let edges = ws.edges();
    chords
        .iter()
        .map(|&(a, b, clear)| {
            if ws.contains((a + b) * 0.5) {
                return f64::NEG_INFINITY;
            }
            let d = edges
                .iter()
                .map(|e| segment_distance(a, b, e.a, e.b))
                .fold(f64::INFINITY, f64::min);
            d - clear
        })
        .fold(f64::INFINITY, f64::min)
}

#[test]
fn the_hall_is_conservative_against_its_exact_geometry_and_keeps_its_volume() {
    let (_dir, path) = scene_file(&hall_workspace(""));
    let scene = Scene::load(&path, &SceneOverrides::default()).unwrap();
    let info = scene.map.as_ref().unwrap().drawing.as_ref().unwrap();
    assert_eq!(info.units, DxfUnits::Millimetres);
    assert_eq!(info.units_from, "$INSUNITS");
    assert_eq!(info.layers, ["WALLS", "RACKS", "COLUMNS"]);
    // One outline, four room walls and 4 x (divider): LINE 8; outer, 4
    // rack and 8 post outlines: LWPOLYLINE 13; 4 RACK and 8 nested POST
    // inserts; 6 columns. The TEXT on RACKS is no obstacle; the door, the
    // grid line, the dimension are on other layers.
    let counts: Vec<(&str, usize)> = info.entities.iter().map(|(k, n)| (*k, *n)).collect();
    assert_eq!(
        counts,
        [
            ("CIRCLE", 6),
            ("INSERT", 12),
            ("LINE", 8),
            ("LWPOLYLINE", 13)
        ]
    );
    assert_eq!(info.ignored.get("TEXT"), Some(&1));
    assert_eq!(info.extent, [[0.0, 0.0], [40.0, 25.0]]);

    let exact = exact_hall();
    // W lies in the drawing's free space: every vertex and edge of W.
    for e in scene.workspace.edges() {
        assert!(
            pose::segment_in_w(&exact, e.a, e.b),
            "W's edge {:?} - {:?} leaves the hall's free space",
            e.a,
            e.b
        );
    }
    // ... and keeps clear of ezdxf's own geometry of the obstacles.
    let clear = least_clearance(&scene.workspace, &ezdxf_chords("hall_mm_curves.csv", 1e-3));
    assert!(clear > 0.0, "a drawn line within {clear} m of W");

    let engine = Engine::new(&scene, BackendChoice::Cpu, None).unwrap();
    let built = engine.build(&scene.landmark_positions(), None).unwrap();
    assert!(built.measures.volume > 0.0);
    // The independent pose test, against the exact hall.
    let judge = Scene {
        workspace: exact.clone(),
        ..scene.clone()
    };
    let (fails, checked) = check_conservative(&judge, &built.layers, 20_000, 40);
    assert_eq!(
        fails, 0,
        "{fails} of {checked} poses fail the pose test in the exact hall"
    );
    assert_eq!(checked, 20_000);

    // The same hall as exact polygons.
    let holes: Vec<String> = exact.holes.iter().map(|h| toml_ring(h)).collect();
    let rings = format!(
        "outer = {}\nholes = [{}]\n",
        toml_ring(&exact.outer),
        holes.join(", ")
    );
    let (_d2, poly_path) = scene_file(&rings);
    let poly = Scene::load(&poly_path, &SceneOverrides::default()).unwrap();
    let pe = Engine::new(&poly, BackendChoice::Cpu, None).unwrap();
    let pb = pe.build(&poly.landmark_positions(), None).unwrap();
    let ratio = built.measures.volume / pb.measures.volume;
    eprintln!(
        "volume {} of the drawing vs {} of the polygons: {ratio}",
        built.measures.volume, pb.measures.volume
    );
    assert!(
        ratio >= 0.9,
        "the drawing keeps {ratio} of the polygons' volume"
    );
    assert!(ratio <= 1.0 + 1e-9, "{ratio}");

    // The judges have teeth: the hall read without its columns sees
    // through them, and its W holds drawn lines.
    let (_d3, blind_path) = scene_file(&hall_workspace("").replace(", \"COLUMNS\"", ""));
    let blind = Scene::load(&blind_path, &SceneOverrides::default()).unwrap();
    assert!(least_clearance(&blind.workspace, &ezdxf_chords("hall_mm_curves.csv", 1e-3)) < 0.0);
    let be = Engine::new(&blind, BackendChoice::Cpu, None).unwrap();
    let bb = be.build(&blind.landmark_positions(), None).unwrap();
    let judge = Scene {
        workspace: exact,
        ..blind.clone()
    };
    let (fails, _) = check_conservative(&judge, &bb.layers, 20_000, 40);
    assert!(fails > 0, "the pose test missed the columns");
}

#[test]
fn the_binary_hall_reads_as_the_ascii_one() {
    let layers = Some(vec!["WALLS".into(), "RACKS".into(), "COLUMNS".into()]);
    let o = DxfOptions {
        layers,
        ..Default::default()
    };
    let ascii = locspace::map::dxf::load(&data("hall_mm.dxf"), &o).unwrap();
    let binary = locspace::map::dxf::load(&data("hall_mm_binary.dxf"), &o).unwrap();
    assert_eq!(binary.info.drawing.as_ref().unwrap().encoding, "binary");
    assert_eq!(ascii.raster, binary.raster);
    assert_eq!(ascii.workspace, binary.workspace);
}

/// Bulges, ellipses, splines (one rational), an old-style POLYLINE, a
/// wide LWPOLYLINE, blocks inserted mirrored, rotated, scaled and nested,
/// a circle and a polyline in a tilted plane (their OCS by the arbitrary
/// axis algorithm), in centimetres: W keeps clear of every curve as ezdxf
/// draws it.
#[test]
fn the_shapes_drawing_keeps_clear_of_every_curve_as_ezdxf_draws_it() {
    let o = DxfOptions {
        layers: Some(vec!["walls".into(), "Obstacles".into()]),
        ..Default::default()
    };
    let world = locspace::map::dxf::load(&data("shapes_cm.dxf"), &o).unwrap();
    let info = world.info.drawing.as_ref().unwrap();
    assert_eq!(info.units, DxfUnits::Centimetres);
    assert_eq!(info.layers, ["WALLS", "OBSTACLES"]);
    let n = |k: &str| info.entities.get(k).copied().unwrap_or(0);
    assert_eq!(
        (n("ELLIPSE"), n("SPLINE"), n("POLYLINE"), n("LWPOLYLINE")),
        (2, 2, 1, 3)
    );
    // BOLLARD twice directly, twice through PAIR: 4 circles, 4 arcs; and
    // the tilted circle.
    assert_eq!((n("CIRCLE"), n("ARC"), n("INSERT")), (5, 4, 5));
    let chords = ezdxf_chords("shapes_cm_curves.csv", 0.01);
    let clear = least_clearance(&world.workspace, &chords);
    assert!(clear > 0.0, "a drawn curve within {clear} m of W");
    // Without the obstacles' layer the curves are in W: the check can fail.
    let walls = DxfOptions {
        layers: Some(vec!["WALLS".into()]),
        ..Default::default()
    };
    let open = locspace::map::dxf::load(&data("shapes_cm.dxf"), &walls).unwrap();
    assert!(least_clearance(&open.workspace, &chords) < 0.0);
    // The largest free region is the room, inside its rounded walls.
    let a = world.workspace.area();
    assert!(a > 0.9 * 60.0 - 3.0 && a < 60.0, "area {a}");
}

/// A group-code parser: (code, value) pairs of an ASCII DXF.
fn pairs(text: &str) -> Vec<(i32, String)> {
    let lines: Vec<&str> = text.lines().collect();
    lines
        .chunks(2)
        .map(|c| {
            (
                c[0].trim().parse().unwrap(),
                c.get(1).unwrap_or(&"").trim().to_string(),
            )
        })
        .collect()
}

/// `$INSUNITS`, the CIRCLE centres on `layer` and the closed
/// LWPOLYLINEs of LOCSPACE_LOCALIZABLE: how many, and the sum of their
/// signed areas (outer rings counter-clockwise, holes clockwise).
fn read_markers(text: &str, layer: &str) -> (i32, Vec<DVec2>, usize, f64) {
    let pairs = pairs(text);
    let units = pairs
        .windows(2)
        .find(|w| w[0] == (9, "$INSUNITS".to_string()))
        .map(|w| {
            assert_eq!(w[1].0, 70);
            w[1].1.parse().unwrap()
        })
        .expect("$INSUNITS");
    let start = pairs
        .iter()
        .position(|p| *p == (2, "ENTITIES".to_string()))
        .unwrap();
    let mut circles = Vec::new();
    let mut closed_polylines = 0;
    let mut area = 0.0;
    let mut k = start + 1;
    while k < pairs.len() && pairs[k] != (0, "ENDSEC".to_string()) {
        let kind = pairs[k].1.clone();
        let mut end = k + 1;
        while pairs[end].0 != 0 {
            end += 1;
        }
        let body = &pairs[k + 1..end];
        let get = |code: i32| body.iter().find(|p| p.0 == code).map(|p| p.1.clone());
        if get(8).as_deref() == Some(layer) && kind == "CIRCLE" {
            let x: f64 = get(10).unwrap().parse().unwrap();
            let y: f64 = get(20).unwrap().parse().unwrap();
            circles.push(p(x, y));
        }
        if get(8).as_deref() == Some("LOCSPACE_LOCALIZABLE") && kind == "LWPOLYLINE" {
            let flags: i32 = get(70).unwrap().parse().unwrap();
            assert_eq!(flags & 1, 1, "closed");
            closed_polylines += 1;
            let xs = body
                .iter()
                .filter(|p| p.0 == 10)
                .map(|p| p.1.parse::<f64>().unwrap());
            let ys = body
                .iter()
                .filter(|p| p.0 == 20)
                .map(|p| p.1.parse::<f64>().unwrap());
            let ring: Vec<DVec2> = xs.zip(ys).map(|(x, y)| p(x, y)).collect();
            area += (0..ring.len())
                .map(|i| ring[i].perp_dot(ring[(i + 1) % ring.len()]))
                .sum::<f64>()
                / 2.0;
        }
        k = end;
    }
    (units, circles, closed_polylines, area)
}

#[test]
fn markers_dxf_reads_back_in_the_drawings_units() {
    let (dir, path) = scene_file(&hall_workspace(""));
    let out = dir.path().join("out");
    let o = common::bin()
        .args([
            "build",
            path.to_str().unwrap(),
            "--backend",
            "cpu",
            "--markers-format",
            "dxf",
            "--out",
        ])
        .arg(&out)
        .output()
        .unwrap();
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let summary = String::from_utf8_lossy(&o.stdout);
    assert!(
        summary.contains("drawing     ")
            && summary.contains("hall_mm.dxf")
            && summary.contains("in mm from $INSUNITS"),
        "{summary}"
    );
    let text = std::fs::read_to_string(out.join("markers.dxf")).unwrap();
    let (units, circles, rings, area) = read_markers(&text, "LOCSPACE_MARKERS");
    assert_eq!(units, 4, "millimetres");
    assert_eq!(circles.len(), 14);
    for (x, y) in MARKERS {
        let at = p(x, y) * 1000.0;
        let near = circles.iter().filter(|c| c.distance(at) <= 1.0).count();
        assert_eq!(near, 1, "one circle within 1 mm of marker {at}");
    }
    assert!(rings >= 1);
    let report: serde_json::Value =
        serde_json::from_slice(&std::fs::read(out.join("report.json")).unwrap()).unwrap();
    // The rings enclose the projected localizable cells (chamfers aside).
    let scene = Scene::load(&path, &SceneOverrides::default()).unwrap();
    let projected = report["measures"]["projected_area_fraction"]
        .as_f64()
        .unwrap()
        * scene.workspace.area();
    let drawn = area * 1e-6;
    assert!(
        (drawn - projected).abs() < 1e-6 * projected,
        "rings {drawn} m2, projected cells {projected} m2"
    );
    let d = &report["map"]["drawing"];
    assert_eq!(d["units"], "mm");
    assert_eq!(d["entities"]["CIRCLE"], 6);
    assert_eq!(d["layers"][1], "RACKS");

    // A scene without a drawing: metres.
    let out2 = dir.path().join("out2");
    let o = common::bin()
        .args([
            "build",
            "--backend",
            "cpu",
            "--resolution",
            "32",
            "--markers-format",
            "dxf",
            "--out",
        ])
        .arg(&out2)
        .output()
        .unwrap();
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let text = std::fs::read_to_string(out2.join("markers.dxf")).unwrap();
    let (units, circles, _, _) = read_markers(&text, "LOCSPACE_MARKERS");
    assert_eq!(units, 6, "metres");
    let scene = Scene::default_scene(&SceneOverrides::default()).unwrap();
    assert_eq!(circles.len(), scene.landmarks.len());
    for l in &scene.landmarks {
        assert!(
            circles.iter().any(|c| c.distance(l.pos) <= 1e-3),
            "{:?}",
            l.pos
        );
    }
    // Asked for no more, an earlier markers.dxf goes.
    let o = common::bin()
        .args(["build", "--backend", "cpu", "--resolution", "32", "--out"])
        .arg(&out2)
        .output()
        .unwrap();
    assert!(o.status.success());
    assert!(!out2.join("markers.dxf").exists());
}

#[test]
fn a_drawing_scene_writes_back_to_the_same_scene() {
    let (dir, path) = scene_file(&hall_workspace(
        "dxf_units = \"mm\"\nsimplify = 0.05\ndxf_resolution = 0.04\n",
    ));
    let scene = Scene::load(&path, &SceneOverrides::default()).unwrap();
    let text = scene.to_toml();
    assert!(
        text.contains("dxf_units = \"mm\"") && text.contains("dxf_resolution = 0.04"),
        "{text}"
    );
    let again = dir.path().join("again.toml");
    std::fs::write(&again, &text).unwrap();
    let back = Scene::load(&again, &SceneOverrides::default()).unwrap();
    assert_eq!(back.workspace, scene.workspace);
    assert_eq!(back.map, scene.map);
    assert_eq!(back.landmarks, scene.landmarks);
}

/// Runs `build` on a scene; returns its exit code and stderr.
fn build_fails(path: &Path) -> (Option<i32>, String) {
    let o = common::bin()
        .args(["build", path.to_str().unwrap(), "--backend", "cpu", "--out"])
        .arg(path.with_extension("out"))
        .output()
        .unwrap();
    (
        o.status.code(),
        String::from_utf8_lossy(&o.stderr).into_owned(),
    )
}

#[test]
fn bad_drawings_exit_2_naming_the_file_and_the_entity_or_layer() {
    let dir = tempfile::tempdir().unwrap();
    let hall = std::fs::read(data("hall_mm.dxf")).unwrap();
    let cut = dir.path().join("cut.dxf");
    std::fs::write(&cut, &hall[..hall.len() * 2 / 3]).unwrap();
    let scene = |name: &str, ws: &str| {
        let p = dir.path().join(name);
        std::fs::write(&p, format!("[workspace]\n{ws}\n{}", rest_of_scene())).unwrap();
        p
    };
    let layers = "dxf_layers = [\"WALLS\", \"RACKS\", \"COLUMNS\"]";
    let cases: Vec<(PathBuf, Vec<&str>)> = vec![
        (
            scene("cut.toml", &format!("dxf = \"cut.dxf\"\n{layers}")),
            vec!["cut.dxf", "truncated", "workspace.dxf"],
        ),
        (
            scene(
                "layer.toml",
                &format!(
                    "dxf = {:?}\ndxf_layers = [\"WALLS\", \"RACKZ\"]",
                    data("hall_mm.dxf")
                ),
            ),
            vec![
                "hall_mm.dxf",
                "\"RACKZ\" is not in the drawing",
                "\"RACKS\"",
                "\"COLUMNS\"",
                "\"DOORS\"",
                "workspace.dxf_layers",
            ],
        ),
        (
            scene(
                "units.toml",
                &format!(
                    "dxf = {:?}\n{layers}\ndxf_units = \"m\"",
                    data("hall_mm.dxf")
                ),
            ),
            vec![
                "hall_mm.dxf",
                "40000 x 25000 m",
                "\"mm\"",
                "workspace.dxf_units",
            ],
        ),
        (
            scene(
                "region.toml",
                &format!(
                    "dxf = {:?}\n{layers}\nregion = [0.0, 12.5]",
                    data("hall_mm.dxf")
                ),
            ),
            vec![
                "hall_mm.dxf",
                "no free region",
                "LWPOLYLINE",
                "on layer WALLS",
                "workspace.region",
            ],
        ),
        (
            scene(
                "png.toml",
                &format!(
                    "dxf = {:?}",
                    concat!(env!("CARGO_MANIFEST_DIR"), "/docs/projected.png")
                ),
            ),
            vec!["projected.png", "not a DXF file"],
        ),
        (
            scene("none.toml", "dxf = \"nowhere.dxf\""),
            vec!["nowhere.dxf", "cannot read the drawing"],
        ),
        (
            scene(
                "mixed.toml",
                &format!(
                    "dxf = {:?}\nouter = [[0, 0], [1, 0], [1, 1]]",
                    data("hall_mm.dxf")
                ),
            ),
            vec!["workspace.outer", "both dxf and outer"],
        ),
        (
            scene(
                "stray.toml",
                "outer = [[0, 0], [40, 0], [40, 25], [0, 25]]\ndxf_units = \"mm\"",
            ),
            vec!["workspace.dxf_units", "applies only to a drawing"],
        ),
        (
            scene(
                "badunit.toml",
                &format!("dxf = {:?}\ndxf_units = \"furlong\"", data("hall_mm.dxf")),
            ),
            vec!["workspace.dxf_units", "\"furlong\" is not a unit", "\"mm\""],
        ),
    ];
    for (path, needles) in cases {
        let (code, err) = build_fails(&path);
        assert_eq!(code, Some(2), "{}: {err}", path.display());
        for n in needles {
            assert!(err.contains(n), "{}: {n:?} not in {err}", path.display());
        }
        assert!(!err.contains("panicked"), "{err}");
    }
}

/// A drawing written here from the DXF reference's group codes, without
/// `$INSUNITS` units and with a fit-point SPLINE: refused naming each.
#[test]
fn hand_written_drawings_refuse_what_cannot_be_read() {
    let dxf = |insunits: i32, entities: &str| {
        format!(
            "  0\nSECTION\n  2\nHEADER\n  9\n$ACADVER\n  1\nAC1015\n  9\n$INSUNITS\n 70\n{insunits}\n  0\nENDSEC\n  0\nSECTION\n  2\nENTITIES\n{entities}  0\nENDSEC\n  0\nEOF\n"
        )
    };
    let square = "  0\nLWPOLYLINE\n  5\n2A\n  8\nWALLS\n 90\n4\n 70\n1\n 10\n0\n 20\n0\n 10\n10\n 20\n0\n 10\n10\n 20\n10\n 10\n0\n 20\n10\n";
    let fit = "  0\nSPLINE\n  5\n2B\n  8\nWALLS\n 70\n8\n 71\n3\n 72\n0\n 73\n0\n 74\n4\n 11\n2\n 21\n2\n 31\n0\n 11\n3\n 21\n5\n 31\n0\n 11\n5\n 21\n4\n 31\n0\n 11\n7\n 21\n7\n 31\n0\n";
    let dir = tempfile::tempdir().unwrap();
    let write = |name: &str, text: String| {
        let p = dir.path().join(name);
        std::fs::write(&p, text).unwrap();
        p
    };
    // Metres, a 10 m room: read, every layer by default.
    let ok = write("ok.dxf", dxf(6, square));
    let w = locspace::map::dxf::load(&ok, &DxfOptions::default()).unwrap();
    let a = w.workspace.area();
    assert!(a > 9.8 * 9.8 && a < 100.0, "{a}");
    let d = w.info.drawing.unwrap();
    assert_eq!(
        (d.units, d.layers.clone()),
        (DxfUnits::Metres, vec!["WALLS".to_string()])
    );
    // Unitless: refused unless dxf_units is given.
    let bare = write("bare.dxf", dxf(0, square));
    let e = locspace::map::dxf::load(&bare, &DxfOptions::default())
        .unwrap_err()
        .to_string();
    assert!(
        e.contains("bare.dxf") && e.contains("$INSUNITS") && e.contains("dxf_units"),
        "{e}"
    );
    let o = DxfOptions {
        units: Some(DxfUnits::Feet),
        ..Default::default()
    };
    let w = locspace::map::dxf::load(&bare, &o).unwrap();
    assert!(
        (w.workspace.area() - a * 0.3048 * 0.3048).abs() < 0.5,
        "{}",
        w.workspace.area()
    );
    // Inches ($INSUNITS 1): a 100 in square is 2.54 m on a side.
    let big = square.replace("\n10\n", "\n100\n");
    let inches = write("in.dxf", dxf(1, &big));
    let w = locspace::map::dxf::load(&inches, &DxfOptions::default()).unwrap();
    assert_eq!(w.info.drawing.as_ref().unwrap().units, DxfUnits::Inches);
    let a = w.workspace.area();
    assert!(a > 2.44 * 2.44 && a < 2.54 * 2.54, "{a}");
    // A spline of fit points only: named by type, handle and layer.
    let fitted = write("fit.dxf", dxf(6, &format!("{square}{fit}")));
    let e = locspace::map::dxf::load(&fitted, &DxfOptions::default())
        .unwrap_err()
        .to_string();
    assert!(
        e.contains("fit.dxf")
            && e.contains("SPLINE 2B on layer WALLS")
            && e.contains("fit points only"),
        "{e}"
    );
}

/// Damaged drawings (lines replaced by junk, dropped or repeated, the end
/// kept) are refused or read, never a panic: the reader's own failure
/// message (a caught panic) never appears.
#[test]
fn damaged_drawings_are_refused_without_a_panic() {
    let text = std::fs::read_to_string(data("hall_mm.dxf")).unwrap();
    let lines: Vec<&str> = text.lines().collect();
    let dir = tempfile::tempdir().unwrap();
    let path = dir.path().join("damaged.dxf");
    let junk = [
        "",
        "x",
        "-1",
        "1e400",
        "NaN",
        "99999999999",
        "SECTION",
        "0",
        "ENDSEC",
        "\u{fffd}",
    ];
    let (mut refused, mut read) = (0, 0);
    for seed in 0..60u64 {
        let mut r = common::Rng::new(seed);
        let mut out: Vec<String> = lines.iter().map(|l| l.to_string()).collect();
        for _ in 0..1 + r.below(4) {
            let k = r.below(out.len() - 4);
            match r.below(3) {
                0 => out[k] = junk[r.below(junk.len())].to_string(),
                1 => {
                    out.remove(k);
                }
                _ => {
                    let l = out[k].clone();
                    out.insert(k, l);
                }
            }
        }
        std::fs::write(&path, out.join("\n") + "\n").unwrap();
        match locspace::map::dxf::load(&path, &DxfOptions::default()) {
            Ok(_) => read += 1,
            Err(e) => {
                let m = e.to_string();
                assert!(!m.contains("the DXF reader failed"), "seed {seed}: {m}");
                assert!(m.contains("damaged.dxf"), "{m}");
                refused += 1;
            }
        }
    }
    assert!(
        refused > 0 && refused + read == 60,
        "{refused} refused, {read} read"
    );
}
