//! Several sensors on one robot (DESIGN.md 3): a voxel counts a landmark
//! when one of the sensors sees it from every pose of the voxel. Checked
//! against the independent pose test on random scenes with 1 to 4 random
//! sensors (with and without marker cones, and on a map), CPU and GPU; two
//! identical sensors count what one does; a 360 degree sensor counts at
//! least what two back-to-back 180 degree ones do; one listed sensor along
//! the heading is `[sensor]`; the file's refusals; the build's report.

use crate::common;

use crate::common::{
    Rng, check_conservative, check_one_sensor_sees, random_scene, random_sensors_scene,
    with_random_sensors,
};
use locspace::scene::parse_scene;
use locspace::visibility::sensors::covers;
use locspace::visibility::{Env, Margins, footprints};
use locspace::{BackendChoice, Engine, Scene, SceneOverrides};

const ROOM: &str = "[workspace]\nouter = [[0, 0], [10, 0], [10, 10], [0, 10]]\nholes = [[[4, 4], [6, 4], [6, 6], [4, 6]]]\n";
const LANDMARKS: &str = "[[landmarks]]\nx = 0\ny = 5\n[[landmarks]]\nx = 10\ny = 2\n[[landmarks]]\nx = 5\ny = 10\n[[landmarks]]\nx = 2\ny = 0.5\n[[landmarks]]\nx = 6\ny = 6\n";

fn scene(sensors: &str) -> Scene {
    let text = format!("{ROOM}{sensors}[grid]\nresolution = 40\ntheta_step_deg = 10\n{LANDMARKS}");
    parse_scene(&text, "sensors.toml", &SceneOverrides::default())
        .unwrap_or_else(|e| panic!("{e}\n{text}"))
}

fn build(scene: &Scene, backend: BackendChoice) -> locspace::Build {
    let engine = Engine::new(scene, backend, None).unwrap();
    engine.build(&scene.landmark_positions(), None).unwrap()
}

/// CPU builds of random multi-sensor scenes: no pose of a localizable
/// voxel fails the pose test, and each counted landmark is seen by one
/// sensor from all the voxel's extreme poses.
#[test]
fn random_multi_sensor_scenes_are_conservative() {
    let (mut checked, mut voxels, mut with_l, mut multi) = (0, 0, 0, 0);
    for seed in 0..30 {
        let mut scene = random_sensors_scene(seed, 40);
        if seed % 2 == 1 {
            // Marker cones and bands on half of them.
            let mut r = Rng::new(seed + 77);
            scene = crate::cones::with_random_markers(scene, &mut r);
        }
        multi += (scene.sensors.list.len() > 1) as usize;
        let b = build(&scene, BackendChoice::Cpu);
        let (fails, c) = check_conservative(&scene, &b.layers, 1500, seed);
        assert_eq!(
            fails,
            0,
            "seed {seed}: {fails} of {c} poses fail\n{}",
            scene.to_toml()
        );
        let (fails, v) = check_one_sensor_sees(&scene, &b.layers, 150, 4, seed);
        assert_eq!(
            fails,
            0,
            "seed {seed}: {fails} of {v} voxels fail\n{}",
            scene.to_toml()
        );
        checked += c;
        voxels += v;
        with_l += (c > 0) as usize;
    }
    assert!(multi >= 15, "only {multi} scenes with several sensors");
    assert!(
        with_l >= 12,
        "only {with_l} of 30 scenes had localizable voxels"
    );
    assert!(
        checked > 15_000 && voxels > 1500,
        "{checked} poses, {voxels} voxels"
    );
}

/// The warehouse map with a front and a rear scanner.
#[test]
fn warehouse_with_two_scanners_is_conservative() {
    let path = concat!(env!("CARGO_MANIFEST_DIR"), "/scenes/warehouse.toml");
    let mut r = Rng::new(5);
    let ov = SceneOverrides {
        cell_size: Some(0.25),
        ..Default::default()
    };
    let base = Scene::load(std::path::Path::new(path), &ov).unwrap();
    let scene = with_random_sensors(base, &mut r);
    let b = build(&scene, BackendChoice::Cpu);
    let (fails, c) = check_conservative(&scene, &b.layers, 6000, 2);
    assert_eq!(fails, 0, "{fails} of {c} poses fail");
    let (fails, v) = check_one_sensor_sees(&scene, &b.layers, 400, 4, 3);
    assert_eq!(fails, 0, "{fails} of {v} voxels fail");
    assert!(c > 0 && v > 0, "no localizable voxel");
}

/// Two identical sensors count what one does, voxel for voxel, with the
/// same sets; so does the same sensor listed once, yaw 0, as `[sensor]`.
#[test]
fn identical_sensors_count_as_one() {
    let one = scene("[sensor]\nrange = 7\nfov_deg = 120\nmin_landmarks = 2\n");
    let head = "[[sensors]]\nname = \"NAME\"\nyaw_deg = 0\nfov_deg = 120\nrange = 7\n";
    let listed = scene(&format!(
        "[sensor]\nmin_landmarks = 2\n{}",
        head.replace("NAME", "a")
    ));
    let twice = scene(&format!(
        "[sensor]\nmin_landmarks = 2\n{}{}",
        head.replace("NAME", "a"),
        head.replace("NAME", "b")
    ));
    let base = build(&one, BackendChoice::Cpu);
    assert!(base.measures.localizable_voxels > 1000, "not vacuous");
    for other in [&listed, &twice] {
        let b = build(other, BackendChoice::Cpu);
        assert_eq!(b.layers.counts, base.layers.counts);
        assert_eq!(b.layers.sets, base.layers.sets);
        assert_eq!(b.measures.volume, base.measures.volume);
    }
    // The same, turned: two identical sensors at 90 degrees count what one
    // at 90 degrees does.
    let turned = |n: usize| {
        let h = "[[sensors]]\nname = \"NAME\"\nyaw_deg = 90\nfov_deg = 120\nrange = 7\n";
        let hs: String = (0..n)
            .map(|i| h.replace("NAME", &format!("s{i}")))
            .collect();
        build(
            &scene(&format!("[sensor]\nmin_landmarks = 2\n{hs}")),
            BackendChoice::Cpu,
        )
    };
    assert_eq!(turned(1).layers.counts, turned(2).layers.counts);
}

/// Two back-to-back 180 degree sensors never count more than one 360
/// degree sensor (each keeps alpha - step of its half; the whole turn
/// keeps more), and they count something.
#[test]
fn back_to_back_halves_never_count_more_than_a_full_turn() {
    for range in ["\"inf\"", "6"] {
        let full = scene(&format!(
            "[sensor]\nrange = {range}\nfov_deg = 360\nmin_landmarks = 1\n"
        ));
        let halves = scene(&format!(
            "[sensor]\nmin_landmarks = 1\n[[sensors]]\nname = \"front\"\nyaw_deg = 0\nfov_deg = 180\nrange = {range}\n[[sensors]]\nname = \"rear\"\nyaw_deg = 180\nfov_deg = 180\nrange = {range}\n"
        ));
        let (f, h) = (
            build(&full, BackendChoice::Cpu),
            build(&halves, BackendChoice::Cpu),
        );
        let more = (f.layers.counts.iter().zip(&h.layers.counts))
            .filter(|(a, b)| b > a)
            .count();
        assert_eq!(
            more, 0,
            "range {range}: the pair counts more in {more} voxels"
        );
        let seen: u64 = h.layers.counts.iter().map(|&c| c as u64).sum();
        assert!(seen > 10_000, "range {range}: the pair counts {seen}");
        // Every set of the pair is within the full turn's.
        let (fs, hs) = (f.layers.sets.unwrap(), h.layers.sets.unwrap());
        for x in 0..h.layers.counts.len() {
            let full_set: Vec<usize> = fs.of_voxel(x).collect();
            assert!(hs.of_voxel(x).all(|b| full_set.contains(&b)), "voxel {x}");
        }
    }
}

/// A sensor listed with a yaw counts what `[sensor]` counts with the
/// layers turned by that yaw (a multiple of the step).
#[test]
fn a_turned_sensor_turns_the_layers() {
    let ahead = build(
        &scene("[sensor]\nrange = 8\nfov_deg = 90\nmin_landmarks = 1\n"),
        BackendChoice::Cpu,
    );
    let side = build(
        &scene(
            "[sensor]\nmin_landmarks = 1\n[[sensors]]\nname = \"left\"\nyaw_deg = 90\nfov_deg = 90\nrange = 8\n",
        ),
        BackendChoice::Cpu,
    );
    let g = ahead.layers.grid;
    let (t, cells) = (g.layers, g.cells());
    // Heading theta with the sensor at +90 looks where theta + 90 looks.
    let shift = 9;
    let mut same = 0;
    for k in 0..t {
        for c in 0..cells {
            let a = ahead.layers.counts[((k + shift) % t) * cells + c];
            let b = side.layers.counts[k * cells + c];
            same += (a == b) as usize;
        }
    }
    // The same up to layer-edge rounding of the shifted angles.
    assert!(same * 1000 >= 999 * t * cells, "{same} of {}", t * cells);
    assert!(ahead.measures.localizable_voxels > 1000);
}

/// Footprints have one plane per sensor, disjoint in every cell; the
/// layers a plane covers are those the sensors' own ranges cover.
#[test]
fn footprint_planes_are_disjoint_unions_of_the_sensors() {
    for seed in 0..12 {
        let scene = random_sensors_scene(seed, 32);
        let env = Env::new(&scene).unwrap();
        let lms = env.landmarks(&scene.landmark_positions());
        let m = Margins::cpu(&env.grid);
        let fps = footprints(&env, &lms, &m);
        let (cells, t, planes) = (env.grid.cells(), env.grid.layers, env.planes());
        assert_eq!(planes, scene.sensors.list.len());
        // Each sensor alone, as a scene of its own.
        let alone: Vec<Vec<Vec<u32>>> = (scene.sensors.list.iter())
            .map(|h| {
                let mut s = scene.clone();
                s.sensors.list = vec![h.clone()];
                let e = Env::new(&s).unwrap();
                footprints(&e, &e.landmarks(&s.landmark_positions()), &m)
            })
            .collect();
        for (b, fp) in fps.iter().enumerate() {
            assert_eq!(fp.len(), cells * planes);
            for c in 0..cells {
                for k in 0..t {
                    let hits = (0..planes)
                        .filter(|&p| covers(&fp[p * cells..(p + 1) * cells], cells, c, k, t))
                        .count();
                    assert!(hits <= 1, "seed {seed}: landmark {b}, cell {c}, layer {k}");
                    let any = alone.iter().any(|a| covers(&a[b], cells, c, k, t));
                    assert_eq!(
                        hits == 1,
                        any,
                        "seed {seed}: landmark {b}, cell {c}, layer {k}"
                    );
                }
            }
        }
    }
}

/// The scene file: `[[sensors]]` round-trips; both forms at once, bad
/// values and overrides of a listed sensor are refused naming the field and
/// the line (exit 2 from the command line).
#[test]
fn the_file_refuses_what_is_not_a_sensor() {
    let good = "[sensor]\nmin_landmarks = 2\n[[sensors]]\nname = \"front\"\nyaw_deg = 0\nfov_deg = 275\nrange = 30\nmin_range = 0.5\n[[sensors]]\nname = \"rear\"\nyaw_deg = 180\nfov_deg = 275\nrange = \"inf\"\n";
    let s = scene(good);
    assert!(s.sensors.listed);
    assert_eq!(s.sensors.list.len(), 2);
    assert_eq!(s.sensors.range(), None);
    assert_eq!(s.sensors.list[0].min_range, 0.5);
    let back = parse_scene(&s.to_toml(), "back", &SceneOverrides::default()).unwrap();
    assert_eq!(back.sensors, s.sensors);
    let refused = |sensors: &str, says: &[&str]| {
        let text = format!("{ROOM}{sensors}[grid]\nresolution = 40\ntheta_step_deg = 10\n");
        let m = match parse_scene(&text, "bad.toml", &SceneOverrides::default()) {
            Ok(_) => panic!("accepted:\n{sensors}"),
            Err(e) => e.to_string(),
        };
        for w in says {
            assert!(m.contains(w), "{m:?} does not say {w:?}");
        }
    };
    refused(
        &format!("[sensor]\nmin_landmarks = 2\nfov_deg = 90\n{}", &good[27..]),
        &["bad.toml:6:", "`sensor.fov_deg`", "[[sensors]]", "remove"],
    );
    refused(
        &format!("[sensor]\nmin_landmarks = 2\nrange = 9\n{}", &good[27..]),
        &["bad.toml:6:", "`sensor.range`", "remove"],
    );
    refused(
        "[sensor]\nmin_landmarks = 2\nrange = 9\n",
        &["bad.toml:", "`sensor.fov_deg`", "missing", "[[sensors]]"],
    );
    let one = |field: &str| {
        format!(
            "[sensor]\nmin_landmarks = 1\n[[sensors]]\nname = \"a\"\nfov_deg = 90\nrange = 5\n{field}\n"
        )
    };
    refused(
        &one("yaw_deg = 400"),
        &["bad.toml:10:", "`sensors[0].yaw_deg`", "[-360, 360]"],
    );
    refused(
        &one("min_range = 5"),
        &["`sensors[0].min_range`", "below the sensor's range 5"],
    );
    refused(&one("min_range = -1"), &["`sensors[0].min_range`", ">= 0"]);
    refused(
        &one("colour = 1"),
        &["`sensors[0].colour`", "unknown field"],
    );
    refused(
        &one("").replace("fov_deg = 90", "fov_deg = 0"),
        &["bad.toml:8:", "`sensors[0].fov_deg`", "(0, 360]"],
    );
    refused(
        &one("").replace("fov_deg = 90", "fov_deg = 5"),
        &["`grid.theta_step_deg`", "sensors[0].fov_deg"],
    );
    refused(
        &one("").replace("range = 5", "range = -2"),
        &["`sensors[0].range`", "> 0"],
    );
    refused(
        &(one("") + "[[sensors]]\nname = \"a\"\nfov_deg = 90\nrange = 5\n"),
        &["`sensors[1].name`", "already the name of sensors[0]"],
    );
    let nine: String = (0..9)
        .map(|i| format!("[[sensors]]\nname = \"s{i}\"\nfov_deg = 90\nrange = 5\n"))
        .collect();
    refused(
        &format!("[sensor]\nmin_landmarks = 1\n{nine}"),
        &["`sensors[8]`", "at most 8"],
    );
    // An override of a listed sensor's opening is refused by its name.
    let text = format!("{ROOM}{good}[grid]\nresolution = 40\ntheta_step_deg = 10\n");
    let ov = SceneOverrides {
        fov_deg: Some(90.0),
        ..Default::default()
    };
    let m = parse_scene(&text, "s.toml", &ov).unwrap_err();
    assert!(m.is_bad_input(), "{m}");
    let m = m.to_string();
    assert!(m.contains("fov_deg") && m.contains("[[sensors]]"), "{m}");
}

/// `build` of a scene with two sensors: exit 0, the summary lists them,
/// report.json and meta.json have the list; a scene with `[sensor]` has no
/// list; a refused scene exits 2 naming the field.
#[test]
fn build_lists_the_sensors() {
    let dir = tempfile::tempdir().unwrap();
    let text = format!(
        "{ROOM}[sensor]\nmin_landmarks = 2\n[[sensors]]\nname = \"front\"\nyaw_deg = 0\nfov_deg = 275\nrange = 30\n[[sensors]]\nname = \"rear\"\nyaw_deg = 180\nfov_deg = 275\nrange = 30\n[grid]\nresolution = 24\ntheta_step_deg = 10\n{LANDMARKS}"
    );
    let f = dir.path().join("two.toml");
    std::fs::write(&f, &text).unwrap();
    let out = dir.path().join("out");
    let o = common::bin()
        .args(["build", "--backend", "cpu", "--out"])
        .arg(&out)
        .arg(&f)
        .output()
        .unwrap();
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let said = String::from_utf8_lossy(&o.stdout);
    assert!(
        said.contains("sensors     2 at the robot's centre"),
        "{said}"
    );
    assert!(
        said.contains("front") && said.contains("rear") && said.contains("yaw 180 deg"),
        "{said}"
    );
    for file in ["report.json", "meta.json"] {
        let j: serde_json::Value =
            serde_json::from_str(&std::fs::read_to_string(out.join(file)).unwrap()).unwrap();
        let list = if file == "report.json" {
            &j["sensor"]["sensors"]
        } else {
            &j["sensors"]
        };
        assert_eq!(list.as_array().map(|a| a.len()), Some(2), "{file}: {j}");
        assert_eq!(list[1]["name"], "rear");
        assert_eq!(list[1]["yaw_deg"], 180.0);
        assert_eq!(list[1]["effective_fov_deg"], 265.0);
    }
    // `[sensor]` alone: no list, the opening as before.
    let single = text
        .replace("min_landmarks = 2\n[[sensors]]\nname = \"front\"\nyaw_deg = 0\nfov_deg = 275\nrange = 30\n", "min_landmarks = 2\nrange = 30\nfov_deg = 275\n")
        .replace("[[sensors]]\nname = \"rear\"\nyaw_deg = 180\nfov_deg = 275\nrange = 30\n", "");
    std::fs::write(&f, &single).unwrap();
    let o = common::bin()
        .args(["build", "--backend", "cpu", "--out"])
        .arg(&out)
        .arg(&f)
        .output()
        .unwrap();
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let j: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(out.join("report.json")).unwrap()).unwrap();
    assert!(j["sensor"].get("sensors").is_none(), "{}", j["sensor"]);
    assert_eq!(j["sensor"]["fov_deg"], 275.0);
    // Both forms at once: exit 2, the field and the line.
    std::fs::write(
        &f,
        text.replace("min_landmarks = 2\n", "min_landmarks = 2\nfov_deg = 90\n"),
    )
    .unwrap();
    let o = common::bin()
        .args(["build", "--backend", "cpu"])
        .arg(&f)
        .output()
        .unwrap();
    assert_eq!(o.status.code(), Some(2));
    let err = String::from_utf8_lossy(&o.stderr);
    assert!(
        err.contains("two.toml:6") && err.contains("sensor.fov_deg"),
        "{err}"
    );
}

/// The GPU path on random multi-sensor scenes: each landmark's layers per
/// cell lie between the CPU's with twice the GPU margins (and no exact
/// contact) and the CPU's own, and every counted voxel passes the pose
/// test.
#[test]
#[cfg_attr(
    no_gpu_adapter,
    ignore = "no GPU adapter: no Vulkan driver was found when the tests were built (install mesa-vulkan-drivers for lavapipe, then touch build.rs; or set LOCSPACE_GPU_TESTS=1)"
)]
fn gpu_multi_sensor_footprints_are_bracketed_and_conservative() {
    let (mut lower_total, mut checked) = (0u64, 0);
    for seed in 0..10 {
        let mut scene = random_sensors_scene(seed, 32);
        if seed % 2 == 1 {
            let mut r = Rng::new(seed + 77);
            scene = crate::cones::with_random_markers(scene, &mut r);
        }
        let env = Env::new(&scene).unwrap();
        let g = common::gpu_or_fail(locspace::gpu::GpuEngine::new(&env, None));
        let lms = env.landmarks(&scene.landmark_positions());
        let lower = footprints(&env, &lms, &Margins::gpu(&env.grid).scaled(2.0));
        let upper = footprints(&env, &lms, &Margins::cpu(&env.grid));
        let got = g.footprints(&env, &lms).unwrap();
        let (cells, t) = (env.grid.cells(), env.grid.layers);
        for b in 0..lms.len() {
            assert_eq!(got[b].len(), cells * env.planes());
            for c in 0..cells {
                for k in 0..t {
                    let (lo, gw, up) = (
                        covers(&lower[b], cells, c, k, t),
                        covers(&got[b], cells, c, k, t),
                        covers(&upper[b], cells, c, k, t),
                    );
                    assert!(
                        (!lo || gw) && (!gw || up),
                        "seed {seed}: landmark {b}, cell {c}, layer {k}: {lo} <= {gw} <= {up} fails"
                    );
                    lower_total += lo as u64;
                }
            }
        }
        let b = build(&scene, BackendChoice::Gpu);
        let (fails, c) = check_conservative(&scene, &b.layers, 1000, seed);
        assert_eq!(fails, 0, "seed {seed}: {fails} of {c} poses fail");
        let (fails, _) = check_one_sensor_sees(&scene, &b.layers, 100, 2, seed);
        assert_eq!(fails, 0, "seed {seed}");
        // The GPU's layers equal the CPU's accumulation of its footprints.
        let refs: Vec<&[u32]> = got.iter().map(|f| f.as_slice()).collect();
        let cpu = locspace::layers::accumulate(&env.grid, &refs, true).unwrap();
        let gl = g.layers(&env, &refs, true).unwrap();
        assert_eq!(gl.counts, cpu.counts, "seed {seed}");
        assert_eq!(gl.sets, cpu.sets, "seed {seed}");
        checked += c;
    }
    assert!(
        lower_total > 10_000 && checked > 1000,
        "{lower_total} {checked}"
    );
}

/// A longer campaign than the suite runs, on random multi-sensor scenes
/// with random markers (`STRESS_SECS`, `STRESS_BACKEND`: see
/// `common::stress`).
#[test]
#[ignore = "long: STRESS_SECS=600 cargo test --release -- --ignored stress"]
fn stress_multi_sensor_scenes() {
    common::stress("multi-sensor scenes", 0, |seed, resolution| {
        let mut r = Rng::new(seed + 31);
        let mut scene = with_random_sensors(random_scene(seed, resolution), &mut r);
        if seed % 2 == 1 {
            scene = crate::cones::with_random_markers(scene, &mut r);
        }
        Some((scene, ()))
    });
}

/// Issue 37 item 0: `optimize --placement border` on a robot with two
/// `[[sensors]]` (front and rear scanners, l = 3: their arcs disjoint in a cell, a
/// footprint of two planes) panicked in
/// the search over candidates (a footprint's second plane read as cells
/// past the grid). Every objective with every search answers, and each
/// run's value is a number.
#[test]
fn optimize_with_two_scanners_answers_every_objective_and_search() {
    let tmp = tempfile::tempdir().unwrap();
    let text = format!(
        "{ROOM}[sensor]\nmin_landmarks = 3\n[[sensors]]\nname = \"front\"\nyaw_deg = 0\nfov_deg = 200\nrange = 12\n[[sensors]]\nname = \"rear\"\nyaw_deg = 180\nfov_deg = 100\nrange = 12\n[grid]\nresolution = 24\ntheta_step_deg = 15\n[[roi]]\npolygon = [[1, 1], [4, 1], [4, 4], [1, 4]]\n"
    );
    let scene = tmp.path().join("two.toml");
    std::fs::write(&scene, text).unwrap();
    let route = tmp.path().join("route.csv");
    std::fs::write(&route, "x,y,theta_deg\n1,1,0\n3,1,0\n8,2,90\n8,8,180\n").unwrap();
    let objectives = [
        "cost",
        "volume",
        "projected",
        "secure",
        "accuracy",
        "roi",
        "route",
    ];
    for objective in objectives {
        for search in ["auto", "lattice", "sampled"] {
            let out = tmp.path().join(format!("{objective}-{search}"));
            let o = common::bin()
                .arg("optimize")
                .arg(&scene)
                .args(["--placement", "border", "--objective", objective])
                .args(["--search", search, "--landmarks", "4", "--budget", "40"])
                .args(["--population", "4", "--backend", "cpu", "--quiet"])
                .args(["--route"])
                .arg(&route)
                .arg("--out")
                .arg(&out)
                .output()
                .unwrap();
            let err = String::from_utf8_lossy(&o.stderr);
            if objective == "cost" && search == "lattice" {
                // Not additive: refused as bad input, never a panic.
                assert_eq!(o.status.code(), Some(2), "{objective} {search}: {err}");
                continue;
            }
            assert_eq!(o.status.code(), Some(0), "{objective} {search}: {err}");
            let v: serde_json::Value =
                serde_json::from_str(&std::fs::read_to_string(out.join("results.json")).unwrap())
                    .unwrap();
            let value = &v["results"][0]["value"];
            assert!(
                value.as_f64().is_some_and(|x| x.is_finite() && x >= 0.0),
                "{objective} {search}: value {value}"
            );
        }
    }
}
