//! Markers as they are (DESIGN.md 1 and 3): a landmark detected only within
//! its max incidence of the direction it faces and within its distance band.
//! The voxels are conservative against the independent pose test (which has
//! the cone and band of its own) on random scenes with random markers and on
//! the warehouse map; the counted cells of one marker lie in its sector and
//! fill it as the cells shrink; the scene file's fields, defaults, refusals
//! and round trip; the GPU refuses what it does not compute.

use crate::common;

use crate::common::{Rng, check_conservative, random_scene};
use glam::DVec2;
use locspace::error::Error;
use locspace::gpu::GpuEngine;
use locspace::grid::cell_box;
use locspace::scene::{Marker, facing, parse_scene, wall_normal};
use locspace::visibility::{Env, LayerRange, Margins, footprint, footprints};
use locspace::{BackendChoice, Engine, Scene, SceneOverrides, pose};
use std::f64::consts::{FRAC_PI_2, FRAC_PI_4, PI};

const ROOM: &str = "[workspace]\nouter = [[0, 0], [10, 0], [10, 10], [0, 10]]\nholes = [[[4, 4], [6, 4], [6, 6], [4, 6]]]\n[sensor]\nrange = \"inf\"\nfov_deg = 360\nmin_landmarks = 1\n[grid]\nresolution = 20\ntheta_step_deg = 10\n";

fn parse(extra: &str) -> Result<Scene, Error> {
    parse_scene(
        &format!("{ROOM}{extra}"),
        "cones.toml",
        &SceneOverrides::default(),
    )
}

/// Random markers on a random scene's landmarks: wall landmarks facing the
/// room or an explicit direction, free-standing ones with an explicit
/// normal or none; random incidence and band; then through the file.
pub(crate) fn with_random_markers(base: Scene, r: &mut Rng) -> Scene {
    let mut s = base;
    let p = s.sensors.range();
    for l in &mut s.landmarks {
        let normal = match (l.marker.normal, r.below(3)) {
            (Some(n), 0 | 1) => Some(n),
            (None, 0) => None,
            // Degrees, as a file holds them (not every radian has a decimal).
            _ => Some(r.range(-180.0, 180.0).to_radians()),
        };
        // Without a normal a cone means nothing (and the file refuses it).
        let max_incidence = if r.below(4) == 0 || normal.is_none() {
            PI
        } else {
            r.range(10.0, 179.0).to_radians()
        };
        let min_range = if r.below(2) == 0 {
            0.0
        } else {
            r.range(0.0, 3.0)
        };
        let range = match r.below(3) {
            0 => None,
            _ => Some(min_range + r.range(0.5, 10.0)),
        };
        // A cone that holds no direction into the room is refused (the
        // marker could never be seen): such a wall marker faces the room.
        let blind = normal.is_some_and(|n| {
            facing(&s.workspace, l.pos, n, max_incidence).is_some_and(|f| f.seen <= 1e-9)
        });
        let normal = if blind { l.marker.normal } else { normal };
        l.marker = Marker {
            normal,
            max_incidence,
            min_range,
            range: range.or_else(|| p.map(|p| p.max(min_range + 0.5))),
        };
    }
    // Through the file: the fields must read back to the same markers.
    let text = s.to_toml();
    let back = parse_scene(&text, "random cones", &SceneOverrides::default()).unwrap();
    assert_eq!(back.landmarks, s.landmarks, "{text}");
    back
}

fn check(scene: &Scene, samples: usize, seed: u64) -> usize {
    let engine = Engine::new(scene, BackendChoice::Cpu, None).unwrap();
    let b = engine.build(&scene.landmark_positions(), None).unwrap();
    let (fails, checked) = check_conservative(scene, &b.layers, samples, seed);
    assert_eq!(
        fails, 0,
        "{}: {fails} of {checked} poses fail",
        scene.origin
    );
    checked
}

#[test]
fn random_scenes_with_cones_and_bands_are_conservative() {
    let (mut checked, mut with_l) = (0, 0);
    for seed in 0..40 {
        let mut r = Rng::new(seed + 500);
        let scene = with_random_markers(random_scene(seed, 64), &mut r);
        let c = check(&scene, 3000, seed);
        checked += c;
        with_l += (c > 0) as usize;
    }
    assert!(
        with_l >= 15,
        "only {with_l} of 40 scenes had localizable voxels"
    );
    assert!(checked > 30_000, "{checked} poses checked");
}

/// The warehouse map with every marker facing the room within 60 degrees,
/// seen from 0.5 to 6 m (`[markers]` in the file).
#[test]
fn warehouse_with_cones_is_conservative() {
    let path = concat!(env!("CARGO_MANIFEST_DIR"), "/scenes/warehouse.toml");
    let text = std::fs::read_to_string(path).unwrap()
        + "\n[markers]\nmax_incidence_deg = 60\nmin_range = 0.5\nrange = 6\n";
    let ov = SceneOverrides {
        cell_size: Some(0.2),
        ..Default::default()
    };
    let scene = parse_scene(&text, path, &ov).unwrap();
    let faced = scene
        .landmarks
        .iter()
        .filter(|l| l.marker.cone().is_some())
        .count();
    assert!(faced >= 4, "{faced} landmarks on walls");
    let checked = check(&scene, 20000, 3);
    assert!(checked > 0, "nothing localizable to check");
    // The cones take something away.
    let plain = parse_scene(&std::fs::read_to_string(path).unwrap(), path, &ov).unwrap();
    let e = Engine::new(&plain, BackendChoice::Cpu, None).unwrap();
    let v0 = e
        .build(&plain.landmark_positions(), None)
        .unwrap()
        .measures
        .volume;
    let e = Engine::new(&scene, BackendChoice::Cpu, None).unwrap();
    let v1 = e
        .build(&scene.landmark_positions(), None)
        .unwrap()
        .measures
        .volume;
    assert!(v1 < v0, "volume with cones {v1}, without {v0}");
}

/// One marker on the bottom wall at (5, 0), facing +y within 60 degrees,
/// band [1, 4]: the counted cells (in some layer, opening 360) and the area
/// they cover.
fn sector_cells(resolution: u32) -> (Scene, Env, Vec<(usize, usize)>) {
    let text = format!(
        "[workspace]\nouter = [[0, 0], [10, 0], [10, 10], [0, 10]]\n[sensor]\nrange = \"inf\"\nfov_deg = 360\nmin_landmarks = 1\n[grid]\nresolution = {resolution}\ntheta_step_deg = 10\n[[landmarks]]\nx = 5\ny = 0\nmax_incidence_deg = 60\nmin_range = 1\nrange = 4\n"
    );
    let scene = parse_scene(&text, "sector", &SceneOverrides::default()).unwrap();
    let env = Env::new(&scene).unwrap();
    let lm = env.landmark(scene.landmarks[0].pos);
    let fp = footprint(&env, &lm, &Margins::cpu(&env.grid));
    let g = env.grid;
    let cells = (0..g.ny)
        .flat_map(|i| (0..g.nx).map(move |j| (i, j)))
        .filter(|&(i, j)| !LayerRange::from_word(fp[i * g.nx + j]).is_empty())
        .collect();
    (scene, env, cells)
}

#[test]
fn a_marker_counts_cells_inside_its_sector_and_fills_it() {
    let b = DVec2::new(5.0, 0.0);
    let sector = PI / 3.0 * (16.0 - 1.0);
    let mut gaps = Vec::new();
    for res in [40, 80, 160] {
        let (scene, env, cells) = sector_cells(res);
        let m = &scene.landmarks[0].marker;
        assert_eq!(m.cone(), Some((FRAC_PI_2, PI / 3.0)));
        let h = env.grid.h;
        for &(i, j) in &cells {
            let (lo, hi) = cell_box(&env.grid, i, j);
            // Corners within the cone and range (both convex), the nearest
            // point of the box beyond min_range.
            for c in [lo, DVec2::new(hi.x, lo.y), hi, DVec2::new(lo.x, hi.y)] {
                let d = c - b;
                assert!(d.length() <= 4.0, "cell ({i}, {j}) reaches {c:?}");
                assert!(d.y >= 0.0 && d.x.abs() <= d.y * 3f64.sqrt() + 1e-12);
            }
            let near = b.clamp(lo, hi);
            assert!(near.distance(b) >= 1.0, "cell ({i}, {j}) comes within 1");
            // And the pose test agrees on a lattice of the cell.
            for (u, v) in [(0.0, 0.0), (0.5, 0.5), (1.0, 0.3), (0.2, 1.0)] {
                let x = lo + (hi - lo) * DVec2::new(u, v);
                let th = (b - x).to_angle();
                assert!(pose::sees(
                    &scene.workspace,
                    &scene.sensors,
                    x,
                    th,
                    &scene.landmarks[0]
                ));
            }
        }
        let area = cells.len() as f64 * h * h;
        assert!(area <= sector + 1e-9, "{area} > {sector}");
        gaps.push(sector - area);
    }
    eprintln!("sector {sector:.4}, uncounted at 40, 80, 160 cells: {gaps:?}");
    // The gap is the border of the sector: it shrinks with the cell.
    assert!(gaps[2] < 0.15 * sector, "gaps {gaps:?} of {sector}");
    assert!(
        gaps[1] < 0.7 * gaps[0] && gaps[2] < 0.7 * gaps[1],
        "{gaps:?}"
    );
}

#[test]
fn the_normal_defaults_to_the_wall_facing_the_room() {
    let s = parse(
        "[markers]\nmax_incidence_deg = 45\n[[landmarks]]\nx = 0\ny = 5\n[[landmarks]]\nx = 5\ny = 10\n[[landmarks]]\nx = 5\ny = 4\n[[landmarks]]\nx = 0\ny = 0\n[[landmarks]]\nx = 6\ny = 6\n[[landmarks]]\nx = 2\ny = 2\n[[landmarks]]\nx = 2\ny = 8\nnormal_deg = 30\n",
    )
    .unwrap();
    let normals: Vec<Option<f64>> = s.landmarks.iter().map(|l| l.marker.normal).collect();
    let want = [
        Some(0.0),
        Some(-FRAC_PI_2),
        Some(-FRAC_PI_2),
        Some(FRAC_PI_4),
        Some(FRAC_PI_4),
        None,
        Some(30f64.to_radians()),
    ];
    for (b, (n, w)) in normals.iter().zip(want).enumerate() {
        match (n, w) {
            (Some(n), Some(w)) => assert!((n - w).abs() < 1e-12, "landmark {b}: {n} vs {w}"),
            _ => assert_eq!(*n, w, "landmark {b}"),
        }
    }
    // The default cone applies where there is a normal; free-standing
    // landmarks are seen from all sides.
    assert!(s.landmarks[0].marker.cone().is_some());
    assert!(s.landmarks[5].marker.cone().is_none());
    // Placed landmarks get the defaults and their wall's normal.
    let moved = s.with_landmarks(&[DVec2::new(10.0, 3.0)]).unwrap();
    let m = moved.landmarks[0].marker;
    assert!((m.normal.unwrap() - PI).abs() < 1e-12 && m.max_incidence == 45f64.to_radians());
    assert_eq!(wall_normal(&s.workspace, DVec2::new(3.0, 3.0)), None);
    // At a position of the scene's own, its own marker stays.
    let kept = s.with_landmarks(&[DVec2::new(2.0, 8.0)]).unwrap();
    assert_eq!(kept.landmarks[0].marker, s.landmarks[6].marker);
    // A point put on a slanted wall as the optimiser's border placement
    // does (a rounded point of the edge, snapped) faces the room too.
    let tri = parse_scene(
        &ROOM
            .replace(
                "[[0, 0], [10, 0], [10, 10], [0, 10]]",
                "[[0, 0], [10, 0], [3, 7]]",
            )
            .replace("holes = [[[4, 4], [6, 4], [6, 6], [4, 6]]]", "holes = []")
            .replace("[sensor]", "[markers]\nmax_incidence_deg = 50\n[sensor]"),
        "tri",
        &SceneOverrides::default(),
    )
    .unwrap();
    let env = Env::new(&tri).unwrap();
    let (a, b) = (DVec2::new(10.0, 0.0), DVec2::new(3.0, 7.0));
    for k in 1..50 {
        let p = a + (b - a) * (k as f64 / 50.0 + 1e-9 * k as f64);
        let placed = tri.with_landmarks(&[p]).unwrap().landmarks[0].clone();
        let n = placed.marker.normal.expect("a wall normal");
        assert!((n + 0.75 * PI).abs() < 1e-12, "{p:?}: {n}");
        let cone = env.landmarks(&[placed.pos])[0].marker.cone.unwrap();
        assert!((cone.normal - n).abs() < 1e-15);
    }
    // The engine uses the same markers: a moved landmark's geometry has
    // the defaults, the scene's own has its own.
    let env = Env::new(&s).unwrap();
    let own = env.landmark(DVec2::new(2.0, 8.0)).marker.cone.unwrap();
    assert!((own.normal - 30f64.to_radians()).abs() < 1e-15);
    let placed = env.landmark(DVec2::new(10.0, 3.0)).marker.cone.unwrap();
    assert!((placed.normal - PI).abs() < 1e-12);
    assert!(env.landmark(DVec2::new(3.0, 3.0)).marker.cone.is_none());
}

#[test]
fn bad_marker_fields_are_refused_naming_landmark_and_field() {
    let cases = [
        (
            "[[landmarks]]\nx = 0\ny = 5\nmax_incidence_deg = 0\n",
            "landmarks[0].max_incidence_deg",
            "(0, 180]",
        ),
        (
            "[[landmarks]]\nx = 0\ny = 5\nmax_incidence_deg = 181\n",
            "landmarks[0].max_incidence_deg",
            "(0, 180]",
        ),
        (
            "[[landmarks]]\nx = 0\ny = 5\nmax_incidence_deg = nan\n",
            "landmarks[0].max_incidence_deg",
            "(0, 180]",
        ),
        (
            "[[landmarks]]\nx = 0\ny = 5\n[[landmarks]]\nx = 0\ny = 6\nname = \"door\"\nmin_range = -1\n",
            "landmarks[1].min_range",
            "door",
        ),
        (
            "[[landmarks]]\nx = 0\ny = 5\nmin_range = 2\nrange = 2\n",
            "landmarks[0].range",
            "> min_range",
        ),
        (
            "[[landmarks]]\nx = 0\ny = 5\nnormal_deg = inf\n",
            "landmarks[0].normal_deg",
            "[-360, 360]",
        ),
        (
            "[[landmarks]]\nx = 2\ny = 2\nmax_incidence_deg = 60\n",
            "landmarks[0].max_incidence_deg",
            "normal_deg",
        ),
        (
            "[markers]\nmax_incidence_deg = 200\n",
            "markers.max_incidence_deg",
            "(0, 180]",
        ),
        (
            "[markers]\nmin_range = 3\nrange = 1\n",
            "markers.range",
            "> min_range",
        ),
        ("[markers]\nnormal_deg = 3\n", "", "unknown field"),
    ];
    for (extra, field, says) in cases {
        let e = parse(extra).expect_err(extra);
        let text = e.to_string();
        match &e {
            Error::Invalid { field: f, line, .. } => {
                assert_eq!(f, field, "{extra}: {text}");
                assert!(line.is_some(), "{extra}: {text}");
            }
            Error::Parse { .. } => assert!(field.is_empty(), "{extra}: {text}"),
            other => panic!("{extra}: {other:?}"),
        }
        assert!(text.contains(says), "{extra}: {text}");
    }
    // A free-standing landmark may face a way, and may be seen all around.
    assert!(
        parse("[[landmarks]]\nx = 2\ny = 2\nmax_incidence_deg = 60\nnormal_deg = 90\n").is_ok()
    );
    assert!(parse("[[landmarks]]\nx = 2\ny = 2\nmax_incidence_deg = 180\n").is_ok());
}

#[test]
fn landmarks_files_carry_the_marker_columns() {
    let s = parse("[markers]\nmax_incidence_deg = 70\nrange = 5\n").unwrap();
    let csv = "x,y,name,max_incidence_deg,min_range\n0,5,west,,\n5,0,south,30,0.5\n";
    let t = s.with_landmarks_csv(csv, "m.csv").unwrap();
    let (w, so) = (t.landmarks[0].marker, t.landmarks[1].marker);
    assert_eq!(
        (w.max_incidence, w.min_range, w.range),
        (70f64.to_radians(), 0.0, Some(5.0))
    );
    assert_eq!((so.max_incidence, so.min_range), (30f64.to_radians(), 0.5));
    assert!((so.normal.unwrap() - FRAC_PI_2).abs() < 1e-12);
    for (csv, field, line) in [
        ("x,y,max_incidence_deg\n0,5,0\n", "max_incidence_deg", 2),
        ("x,y,min_range\n0,5,1\n0,6,9\n", "min_range", 3),
        ("x,y,max_incidence_deg\n2,2,40\n", "max_incidence_deg", 2),
        ("x,y,range,range\n0,5,1,1\n", "header", 1),
        ("x,y,colour\n0,5,red\n", "header", 1),
    ] {
        match s.with_landmarks_csv(csv, "m.csv") {
            Err(Error::Invalid {
                field: f,
                line: l,
                message,
                ..
            }) => {
                assert_eq!((f.as_str(), l), (field, Some(line)), "{csv:?}: {message}");
            }
            other => panic!("{csv:?}: {other:?}"),
        }
    }
}

#[test]
fn markers_round_trip_through_the_scene_file() {
    let s = parse(
        "[markers]\nmax_incidence_deg = 75\nmin_range = 0.25\nrange = 7.5\n[[landmarks]]\nx = 0\ny = 5\n[[landmarks]]\nx = 6\ny = 6\nname = \"pillar\"\nmax_incidence_deg = 180\n[[landmarks]]\nx = 2\ny = 3\nnormal_deg = -120.5\nmin_range = 1\nrange = 3\n[[landmarks]]\nx = 5\ny = 0\nnormal_deg = 100\n",
    )
    .unwrap();
    let text = s.to_toml();
    let back = parse_scene(&text, "cones.toml", &SceneOverrides::default()).unwrap();
    assert_eq!(back.markers, s.markers, "{text}");
    assert_eq!(back.landmarks, s.landmarks, "{text}");
    // A default is not written per landmark; a wall's normal is not written.
    assert!(!text.contains("max_incidence_deg = 75.0\nmin_range = 0.25\nrange = 7.5\n\n[[landmarks]]\nx = 0.0\ny = 5.0\nmax"), "{text}");
    assert_eq!(text.matches("normal_deg").count(), 2, "{text}");
    // A scene without markers writes none.
    let plain = parse("[[landmarks]]\nx = 0\ny = 5\n").unwrap().to_toml();
    assert!(
        !plain.contains("markers") && !plain.contains("incidence"),
        "{plain}"
    );
}

/// A GPU engine; no adapter is a failure (the test is ignored where none was found).
fn gpu(env: &Env) -> GpuEngine {
    common::gpu_or_fail(GpuEngine::new(env, None))
}

/// Every layer of `inner` is in `outer`.
fn within(inner: u32, outer: u32, t: usize) -> bool {
    let (inner, outer) = (LayerRange::from_word(inner), LayerRange::from_word(outer));
    (0..inner.len()).all(|m| outer.contains((inner.k_lo() + m) % t, t))
}

/// The shader's cone and band bracketed cell by cell as tests/gpu.rs does
/// the rest: CPU (2 x GPU margins, no exact contact) <= GPU <= CPU (CPU
/// margins); returns the layers the GPU counts.
fn gpu_bracket(scene: &Scene) -> u64 {
    let env = Env::new(scene).unwrap();
    let g = gpu(&env);
    let lms = env.landmarks(&scene.landmark_positions());
    let t = env.grid.layers;
    let lower = footprints(&env, &lms, &Margins::gpu(&env.grid).scaled(2.0));
    let upper = footprints(&env, &lms, &Margins::cpu(&env.grid));
    let got = g.footprints(&env, &lms).unwrap();
    let mut counted = 0;
    for b in 0..lms.len() {
        for c in 0..env.grid.cells() {
            let (lo, gw, up) = (lower[b][c], got[b][c], upper[b][c]);
            assert!(
                within(lo, gw, t) && within(gw, up, t),
                "{}: landmark {b} ({:?}), cell {c}: {lo:#x} <= {gw:#x} <= {up:#x} fails",
                scene.origin,
                lms[b].marker
            );
            counted += LayerRange::from_word(gw).len() as u64;
        }
    }
    counted
}

#[test]
#[cfg_attr(
    no_gpu_adapter,
    ignore = "no GPU adapter: no Vulkan driver was found when the tests were built (install mesa-vulkan-drivers for lavapipe, then touch build.rs; or set LOCSPACE_GPU_TESTS=1)"
)]
fn the_gpu_twin_brackets_cones_and_bands() {
    let mut scenes: Vec<Scene> = (0..12)
        .map(|seed| with_random_markers(random_scene(seed, 48), &mut Rng::new(seed + 900)))
        .collect();
    let (scene, _, _) = sector_cells(40);
    scenes.push(scene);
    let mut counted = 0;
    for s in &scenes {
        counted += gpu_bracket(s);
    }
    assert!(counted > 0);
    // And the GPU's voxels pass the pose test with the markers.
    let s = &scenes[scenes.len() - 1];
    let e = Engine::new(s, BackendChoice::Gpu, None).unwrap();
    let b = e.build(&s.landmark_positions(), None).unwrap();
    let (fails, checked) = check_conservative(s, &b.layers, 5000, 1);
    assert_eq!(fails, 0, "{fails} of {checked}");
    assert!(checked > 0);
}

/// The optimiser's border placements face the room within the scene's
/// default cone, and what it scored is conservative against the pose test
/// on the scene it would write.
#[test]
fn border_placements_get_the_default_cone() {
    use locspace::optimize::{Driver, Evaluator, Objective, PlacementMode, Space};
    let path = concat!(env!("CARGO_MANIFEST_DIR"), "/scenes/u_shape.toml");
    let text = std::fs::read_to_string(path).unwrap()
        + "\n[markers]\nmax_incidence_deg = 70\nmin_range = 0.3\n";
    let ov = SceneOverrides {
        resolution: Some(48),
        theta_step_deg: Some(10.0),
        ..Default::default()
    };
    let s = parse_scene(&text, path, &ov).unwrap();
    let engine = Engine::new(&s, BackendChoice::Cpu, None).unwrap();
    let mut ev = Evaluator::new(&engine, Objective::Cost, None);
    let space = Space::new(&s, PlacementMode::Border);
    let mut ga = Driver::new(&space, 5, 12, 200, Rng::new(4)).unwrap();
    while !ga.done() {
        ga.step(&mut ev).unwrap();
    }
    let best = ga.best().unwrap().clone();
    let pos: Vec<DVec2> = best.genes.iter().map(|g| g.pos()).collect();
    let placed = s.with_landmarks(&pos).unwrap();
    for l in &placed.landmarks {
        assert!(l.marker.cone().is_some(), "{:?} has no cone", l.pos);
    }
    let written = parse_scene(&placed.to_toml(), "best", &SceneOverrides::default()).unwrap();
    assert_eq!(written.landmarks, placed.landmarks);
    let b = engine.build(&pos, None).unwrap();
    assert!((b.measures.cost.unwrap() - best.value).abs() <= 1e-9 * best.value.max(1.0));
    let (fails, checked) = check_conservative(&written, &b.layers, 5000, 2);
    assert_eq!(fails, 0, "{fails} of {checked}");
    assert!(checked > 0);
}

/// The campaign of [`common::stress`] on random scenes, every other one
/// with random markers (`STRESS_SECS=600 cargo test --release -- --ignored
/// stress`).
#[test]
#[ignore]
fn stress_random_scenes_with_and_without_markers() {
    common::stress("random scenes", 10_000, |seed, resolution| {
        let s = random_scene(seed, resolution);
        Some(match seed % 2 {
            0 => (s, ()),
            _ => (with_random_markers(s, &mut Rng::new(seed + 500)), ()),
        })
    });
}
