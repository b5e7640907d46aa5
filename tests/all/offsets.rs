//! Sensors mounted off the robot's centre (DESIGN.md 3, "Mounting
//! offsets"; issue 38 item 1): checked against the independent pose test,
//! which places each sensor at its offset, on random scenes with one
//! sensor and with several, offsets up to 2 m, CPU and GPU; the two
//! shipped scenes with offsets (an AGV with corner scanners, a forklift
//! with a mast scanner) conservative, at least 0.85 of a Monte-Carlo
//! estimate of the continuous set, the GPU within the CPU and keeping at
//! least 0.995 of its voxels; the file's refusals (a pan with an offset,
//! a mounting position out of range) and the reports.

use crate::common;

use crate::common::{Rng, bin, check_conservative, check_one_sensor_sees, random_scene};
use glam::DVec2;
use locspace::scene::parse_scene;
use locspace::{BackendChoice, Engine, Scene, SceneOverrides, pose};

/// `base` with its sensor replaced by `n` random `[[sensors]]`, each
/// mounted at a random offset of length up to `max` (some at the centre
/// when `n` > 1), read back through the scene file.
fn with_mounted_sensors(base: Scene, r: &mut Rng, n: usize, max: f64) -> Scene {
    let step = base.grid.theta_step_deg;
    let mut text = String::new();
    for s in 0..n {
        let fov = match r.below(4) {
            0 => 360.0,
            _ => r.range(60f64.max(step + 1.0), 360.0).round(),
        };
        let yaw = r.range(-180.0, 180.0).round();
        let range = match r.below(3) {
            0 => "\"inf\"".to_string(),
            _ => format!("{}", r.range(4.0, 15.0)),
        };
        let (len, dir) = (r.range(0.0, max), r.range(0.0, std::f64::consts::TAU));
        let at = if n > 1 && r.below(4) == 0 {
            String::new()
        } else {
            format!("x = {}\ny = {}\n", len * dir.cos(), len * dir.sin())
        };
        text.push_str(&format!(
            "[[sensors]]\nname = \"s{s}\"\nyaw_deg = {yaw}\nfov_deg = {fov}\nrange = {range}\n{at}"
        ));
    }
    let file = base.to_toml();
    let mut table = "";
    let kept: Vec<&str> = file
        .lines()
        .filter(|l| {
            if l.starts_with('[') {
                table = l;
            }
            table != "[sensor]" || !(l.starts_with("range =") || l.starts_with("fov_deg ="))
        })
        .collect();
    let file = kept.join("\n") + "\n" + &text;
    parse_scene(&file, "mounted sensors", &SceneOverrides::default())
        .unwrap_or_else(|e| panic!("{e}\n{file}"))
}

fn build(scene: &Scene, backend: BackendChoice) -> locspace::Build {
    let engine = Engine::new(scene, backend, None).unwrap();
    engine.build(&scene.landmark_positions(), None).unwrap()
}

/// The random scenes of the randomized checks: seeds, one sensor on even
/// seeds, two to four on odd ones, offsets up to 2 m, marker cones on a
/// third of them.
fn random_mounted(seed: u64) -> Scene {
    let mut r = Rng::new(seed + 4242);
    let n = if seed.is_multiple_of(2) {
        1
    } else {
        2 + r.below(3)
    };
    let mut scene = with_mounted_sensors(random_scene(seed, 40), &mut r, n, 2.0);
    if seed % 3 == 1 {
        scene = crate::cones::with_random_markers(scene, &mut r);
    }
    scene
}

/// CPU builds of random scenes with mounted sensors: no pose of a
/// localizable voxel fails the pose test, and each counted landmark is
/// seen by one sensor, from its offset, from all the voxel's extreme poses.
#[test]
fn random_offset_scenes_are_conservative_on_the_cpu() {
    let (mut checked, mut voxels, mut single, mut several) = (0, 0, 0, 0);
    for seed in 0..36 {
        let scene = random_mounted(seed);
        assert!(scene.sensors.has_offsets(), "seed {seed}: no offset");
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
        if c > 0 {
            match scene.sensors.list.len() {
                1 => single += 1,
                _ => several += 1,
            }
        }
    }
    assert!(
        single >= 6 && several >= 6,
        "scenes with localizable voxels: {single} with one sensor, {several} with several"
    );
    assert!(
        checked > 15_000 && voxels > 1500,
        "{checked} poses, {voxels} voxels"
    );
}

/// The same scenes on the GPU path: conservative by the pose test, no
/// voxel the CPU does not count, at least 0.995 of the CPU's.
#[test]
#[cfg_attr(
    no_gpu_adapter,
    ignore = "no GPU adapter: no Vulkan driver was found when the tests were built (install mesa-vulkan-drivers for lavapipe, then touch build.rs; or set LOCSPACE_GPU_TESTS=1)"
)]
fn random_offset_scenes_on_the_gpu_stay_within_the_cpu() {
    let dev = common::gpu::open();
    let (mut cpu_total, mut gpu_total, mut checked) = (0usize, 0usize, 0);
    for seed in 0..16 {
        let scene = random_mounted(seed);
        let cpu = build(&scene, BackendChoice::Cpu);
        let engine = common::gpu::scene_engine(&dev, &scene);
        let gpu = engine.build(&scene.landmark_positions(), None).unwrap();
        let (fails, c) = check_conservative(&scene, &gpu.layers, 800, seed);
        assert_eq!(
            fails,
            0,
            "seed {seed}: {fails} of {c} poses fail\n{}",
            scene.to_toml()
        );
        let more = (gpu.localizable.iter().zip(&cpu.localizable))
            .filter(|(g, c)| **g > **c)
            .count();
        assert_eq!(
            more, 0,
            "seed {seed}: the GPU counts {more} voxels the CPU does not"
        );
        cpu_total += cpu.localizable.iter().filter(|&&x| x != 0).count();
        gpu_total += gpu.localizable.iter().filter(|&&x| x != 0).count();
        checked += c;
    }
    assert!(
        cpu_total > 10_000 && checked > 2000,
        "{cpu_total} voxels, {checked} poses"
    );
    let share = gpu_total as f64 / cpu_total as f64;
    assert!(
        share >= 0.995,
        "the GPU keeps {share:.4} of the CPU's voxels"
    );
}

/// The continuous set's volume (units^2 rad) by `n` random poses of the
/// independent pose test, every opening alpha - theta_step (DESIGN.md 3,
/// tightness), with its standard error.
fn monte_carlo(scene: &Scene, n: usize, seed: u64) -> (f64, f64) {
    let step = scene.grid.theta_step_deg.to_radians();
    let mut narrow = scene.sensors.clone();
    for h in &mut narrow.list {
        if h.fov < std::f64::consts::TAU {
            h.fov -= step;
        }
    }
    let ws = &scene.workspace;
    let (lo, hi) = ws.bbox();
    let mut r = Rng::new(seed);
    let (mut inside, mut hits) = (0usize, 0usize);
    while inside < n {
        let x = DVec2::new(r.range(lo.x, hi.x), r.range(lo.y, hi.y));
        if ws.contains(x) {
            inside += 1;
            let theta = r.range(0.0, std::f64::consts::TAU);
            hits += pose::localizable(ws, &narrow, &scene.landmarks, x, theta) as usize;
        }
    }
    let (p, full) = (hits as f64 / n as f64, ws.area() * std::f64::consts::TAU);
    (p * full, (p * (1.0 - p) / n as f64).sqrt() * full)
}

fn shipped(name: &str) -> Scene {
    let path = format!("{}/scenes/{name}", env!("CARGO_MANIFEST_DIR"));
    Scene::load(std::path::Path::new(&path), &SceneOverrides::default()).unwrap()
}

const SHIPPED: [&str; 2] = ["agv_corner_scanners.toml", "forklift_mast.toml"];

/// The shipped scenes with offsets at their own grids: 0 poses of a
/// localizable voxel fail the pose test, and the CPU's volume is at least
/// 0.85 of the Monte-Carlo estimate of the continuous set (40,000 poses;
/// the estimate's standard error is below 1% of it).
#[test]
fn shipped_offset_scenes_are_conservative_and_tight_on_the_cpu() {
    for name in SHIPPED {
        let scene = shipped(name);
        assert!(scene.sensors.has_offsets(), "{name}");
        let b = build(&scene, BackendChoice::Cpu);
        let (fails, c) = check_conservative(&scene, &b.layers, 4000, 7);
        assert_eq!(fails, 0, "{name}: {fails} of {c} poses fail");
        let (fails, v) = check_one_sensor_sees(&scene, &b.layers, 300, 4, 8);
        assert_eq!(fails, 0, "{name}: {fails} of {v} voxels fail");
        let (mc, sd) = monte_carlo(&scene, 40_000, 1);
        assert!(sd < 0.01 * mc, "{name}: estimate {mc} +- {sd}");
        let share = b.measures.volume / mc;
        assert!(
            share >= 0.85,
            "{name}: CPU volume {} is {share:.3} of the continuous set's {mc:.2} +- {sd:.2}",
            b.measures.volume
        );
        // Modelled at the centre the forklift's mast scanner would count
        // other voxels: the offsets change L (not vacuous).
        let mut centred = scene.clone();
        centred
            .sensors
            .list
            .iter_mut()
            .for_each(|h| h.offset = DVec2::ZERO);
        let at_centre = build(&centred, BackendChoice::Cpu);
        assert_ne!(at_centre.layers.counts, b.layers.counts, "{name}");
        // And the check is not vacuous: the voxels of the centred model
        // fail the pose test that places the sensors where they are.
        let (fails, c) = check_conservative(&scene, &at_centre.layers, 2000, 7);
        assert!(
            fails > 20,
            "{name}: only {fails} of {c} poses of the centred model fail"
        );
    }
}

/// The shipped scenes with offsets on the GPU: 0 poses fail, no voxel the
/// CPU does not count, at least 0.995 of the CPU's localizable voxels.
#[test]
#[cfg_attr(
    no_gpu_adapter,
    ignore = "no GPU adapter: no Vulkan driver was found when the tests were built (install mesa-vulkan-drivers for lavapipe, then touch build.rs; or set LOCSPACE_GPU_TESTS=1)"
)]
fn shipped_offset_scenes_on_the_gpu_stay_within_the_cpu() {
    let dev = common::gpu::open();
    for name in SHIPPED {
        let scene = shipped(name);
        let cpu = build(&scene, BackendChoice::Cpu);
        let engine = common::gpu::scene_engine(&dev, &scene);
        let gpu = engine.build(&scene.landmark_positions(), None).unwrap();
        let (fails, c) = check_conservative(&scene, &gpu.layers, 3000, 9);
        assert_eq!(fails, 0, "{name}: {fails} of {c} poses fail (GPU)");
        let more = (gpu.localizable.iter().zip(&cpu.localizable))
            .filter(|(g, c)| **g > **c)
            .count();
        assert_eq!(
            more, 0,
            "{name}: the GPU counts {more} voxels the CPU does not"
        );
        let n = |v: &[u8]| v.iter().filter(|&&x| x != 0).count();
        let share = n(&gpu.localizable) as f64 / n(&cpu.localizable) as f64;
        assert!(
            share >= 0.995,
            "{name}: the GPU keeps {share:.4} of the CPU's voxels"
        );
    }
}

/// A sensor of zero offset, beside a mounted one, keeps its own words: the
/// scene counts at least what the centred sensor alone counts, voxel by
/// voxel (its ranges join the mounted one's anchored runs unchanged).
#[test]
fn a_centred_sensor_beside_a_mounted_one_keeps_its_voxels() {
    let room = "[workspace]\nouter = [[0, 0], [10, 0], [10, 8], [0, 8]]\nholes = [[[4, 3], [6, 3], [6, 5], [4, 5]]]\n[sensor]\nmin_landmarks = 1\n";
    let lms = "[grid]\nresolution = 50\ntheta_step_deg = 10\n[[landmarks]]\nx = 0\ny = 4\n[[landmarks]]\nx = 10\ny = 2\n[[landmarks]]\nx = 5\ny = 8\n";
    let centre = "[[sensors]]\nname = \"c\"\nyaw_deg = 0\nfov_deg = 120\nrange = 6\n";
    let mounted =
        "[[sensors]]\nname = \"m\"\nx = 0.8\ny = -0.4\nyaw_deg = 180\nfov_deg = 200\nrange = 5\n";
    let parse = |t: String| parse_scene(&t, "two", &SceneOverrides::default()).unwrap();
    let alone = build(&parse(format!("{room}{centre}{lms}")), BackendChoice::Cpu);
    let both_scene = parse(format!("{room}{centre}{mounted}{lms}"));
    let both = build(&both_scene, BackendChoice::Cpu);
    let lost = (alone.layers.counts.iter().zip(&both.layers.counts))
        .filter(|(a, b)| b < a)
        .count();
    assert_eq!(
        lost, 0,
        "{lost} voxels count less with the mounted sensor added"
    );
    let gained = (alone.layers.counts.iter().zip(&both.layers.counts))
        .filter(|(a, b)| b > a)
        .count();
    assert!(gained > 1000, "the mounted sensor adds {gained} voxels");
    let (fails, c) = check_conservative(&both_scene, &both.layers, 3000, 4);
    assert!(fails == 0 && c > 0, "{fails} of {c}");
}

/// `[robot] pan_limit_deg` > 0 with a sensor off the centre is refused,
/// exit 2, naming the field and the sensor; a mounting position out of
/// range names its field; a written scene keeps x and y.
#[test]
fn the_file_refuses_a_pan_with_offsets_and_keeps_the_positions() {
    let dir = tempfile::tempdir().unwrap();
    let mut text = std::fs::read_to_string(format!(
        "{}/scenes/forklift_mast.toml",
        env!("CARGO_MANIFEST_DIR")
    ))
    .unwrap();
    text = text.replace("pan_limit_deg = 0", "pan_limit_deg = 30");
    let path = dir.path().join("pan.toml");
    std::fs::write(&path, &text).unwrap();
    let out = bin()
        .args([
            "build",
            path.to_str().unwrap(),
            "--backend",
            "cpu",
            "--resolution",
            "20",
        ])
        .args(["--out", dir.path().join("out").to_str().unwrap()])
        .output()
        .unwrap();
    let err = String::from_utf8_lossy(&out.stderr);
    assert_eq!(out.status.code(), Some(2), "{err}");
    assert!(
        err.contains("robot.pan_limit_deg") && err.contains("mast"),
        "{err}"
    );
    for (bad, field) in [("x = 1.2", "x = 1e9"), ("y = 0.0", "y = nan")] {
        let t = text
            .replace("pan_limit_deg = 30", "pan_limit_deg = 0")
            .replacen(bad, field, 1);
        let e = parse_scene(&t, "bad.toml", &SceneOverrides::default()).unwrap_err();
        let axis = &bad[..1];
        assert!(e.to_string().contains(&format!("sensors[0].{axis}")), "{e}");
    }
    let scene = shipped("agv_corner_scanners.toml");
    let back = parse_scene(&scene.to_toml(), "back", &SceneOverrides::default()).unwrap();
    assert_eq!(back.sensors, scene.sensors);
    assert_eq!(scene.sensors.list[1].offset, DVec2::new(-0.5, -0.35));
}

/// The summary, report.json, meta.json, the layer pictures' key and
/// report.html show where each sensor is mounted.
#[test]
fn the_reports_show_the_mounting_positions() {
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path().join("out");
    let scene = format!(
        "{}/scenes/agv_corner_scanners.toml",
        env!("CARGO_MANIFEST_DIR")
    );
    let run = bin()
        .args(["build", &scene, "--backend", "cpu", "--resolution", "48"])
        .args(["--html", "--out", out.to_str().unwrap()])
        .output()
        .unwrap();
    let text = String::from_utf8_lossy(&run.stdout);
    assert!(
        run.status.success(),
        "{text}{}",
        String::from_utf8_lossy(&run.stderr)
    );
    assert!(
        text.contains("2 mounted off the robot's centre")
            && text.contains("at x 0.5 y 0.35 (robot frame)")
            && text.contains("at x -0.5 y -0.35 (robot frame)"),
        "{text}"
    );
    let json = |name: &str| -> serde_json::Value {
        serde_json::from_str(&std::fs::read_to_string(out.join(name)).unwrap()).unwrap()
    };
    let (report, meta) = (json("report.json"), json("meta.json"));
    for (file, heads) in [
        ("report.json", &report["sensor"]["sensors"]),
        ("meta.json", &meta["sensors"]),
    ] {
        let at: Vec<(f64, f64)> = (heads.as_array().unwrap().iter())
            .map(|h| (h["x"].as_f64().unwrap(), h["y"].as_f64().unwrap()))
            .collect();
        assert_eq!(at, [(0.5, 0.35), (-0.5, -0.35)], "{file}");
    }
    let html = std::fs::read_to_string(out.join("report.html")).unwrap();
    assert!(
        html.contains(
            r#""name":"front-left","yaw_deg":45.0,"fov_deg":275.0,"range":3.0,"x":0.5,"y":0.35"#
        ),
        "report.html's payload lacks the mounting position"
    );
    // The cone is drawn from the sensor's position, turned by the heading.
    assert!(html.contains("hd.x") && html.contains("hd.y"));
}
