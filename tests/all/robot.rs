//! DESIGN.md section 5: the robot's cells, the restriction of L to them, and
//! the pan dilation; checked against independent f64 computations.

use crate::common::{Rng, random_scene};
use glam::DVec2;
use locspace::robot::{RobotSpace, dilate_theta};
use locspace::scene::Robot;
use locspace::{BackendChoice, Engine, Error, Scene, SceneOverrides, pose};

fn space(scene: &Scene) -> (Engine, locspace::Build, RobotSpace) {
    let e = Engine::new(scene, BackendChoice::Cpu, None).unwrap();
    let b = e.build(&scene.landmark_positions(), None).unwrap();
    let rs = RobotSpace::new(scene, e.grid(), e.free(), &b.localizable).unwrap();
    (e, b, rs)
}

#[test]
fn robot_cells_keep_the_whole_disk_in_w() {
    for seed in 0..12 {
        let mut scene = random_scene(seed, 48);
        let r = [0.15, 0.4, 0.9][seed as usize % 3];
        scene.robot = Some(Robot {
            radius: r,
            pan_limit: 0.0,
        });
        let e = Engine::new(&scene, BackendChoice::Cpu, None).unwrap();
        let b = e.build(&scene.landmark_positions(), None).unwrap();
        let Ok(rs) = RobotSpace::new(&scene, e.grid(), e.free(), &b.localizable) else {
            continue;
        };
        let g = *e.grid();
        let ws = &scene.workspace;
        let mut rng = Rng::new(seed);
        let mut allowed = 0;
        for i in 0..g.ny {
            for j in 0..g.nx {
                let centre = g.cell_center(i, j);
                if rs.fits(i, j) {
                    allowed += 1;
                    // Corners, centre and random points of the square: all in W
                    // and at least r from every wall.
                    let mut pts = vec![centre];
                    for (a, b) in [(0.0, 0.0), (1.0, 0.0), (0.0, 1.0), (1.0, 1.0)] {
                        pts.push(g.to_scene(DVec2::new(j as f64 + a, i as f64 + b)));
                    }
                    for _ in 0..4 {
                        pts.push(
                            g.to_scene(DVec2::new(j as f64 + rng.f64(), i as f64 + rng.f64())),
                        );
                    }
                    for p in pts {
                        assert!(
                            ws.contains(p),
                            "seed {seed}: allowed cell ({i}, {j}) leaves W"
                        );
                        let d = ws.boundary_distance(p).0;
                        assert!(
                            d >= r - 1e-9,
                            "seed {seed}: cell ({i}, {j}) point {p:?} is {d} < r = {r} from a wall"
                        );
                    }
                } else if e.free()[i * g.nx + j] != 0 {
                    // Tightness: a cell whose centre clears r + half a diagonal
                    // (plus the free-cell margin) must be allowed.
                    let d = ws.boundary_distance(centre).0;
                    if d > r + g.h * 0.7072 + 1e-6 {
                        panic!(
                            "seed {seed}: cell ({i}, {j}) clears {d} but is not allowed (r = {r})"
                        );
                    }
                }
            }
        }
        assert!(
            allowed > 0,
            "seed {seed}: RobotSpace::new accepted a radius with no cell"
        );
    }
}

#[test]
fn l_is_built_against_w_then_restricted() {
    let mut scene = Scene::load(
        std::path::Path::new(concat!(env!("CARGO_MANIFEST_DIR"), "/scenes/corridor.toml")),
        &SceneOverrides {
            resolution: Some(80),
            ..Default::default()
        },
    )
    .unwrap();
    scene.robot = Some(Robot {
        radius: 0.6,
        pan_limit: 0.0,
    });
    let (e, b, rs) = space(&scene);
    let cells = e.grid().cells();
    let mut dropped = 0;
    for x in 0..b.localizable.len() {
        let c = x % cells;
        assert_eq!(rs.sensor_loc[x], b.localizable[x] & rs.allowed[c]);
        dropped += (b.localizable[x] != 0 && rs.allowed[c] == 0) as usize;
    }
    // The radius removed voxels near the walls, but L itself was built
    // against W: the engine's L is the same with or without the robot.
    assert!(dropped > 0);
    let mut no_robot = scene.clone();
    no_robot.robot = None;
    let e2 = Engine::new(&no_robot, BackendChoice::Cpu, None).unwrap();
    let b2 = e2.build(&no_robot.landmark_positions(), None).unwrap();
    assert_eq!(b2.localizable, b.localizable);
    // The corridor is 1 wide: a robot of radius 0.6 cannot enter it.
    let g = *e.grid();
    let (i, j) = g.cell_of(DVec2::new(10.0, 4.0)).unwrap();
    assert!(!rs.fits(i, j));
}

#[test]
fn pan_dilation_matches_brute_force_and_is_conservative() {
    for seed in 0..10 {
        let mut scene = random_scene(100 + seed, 40);
        let step = scene.grid.theta_step();
        let pan = [0.0, step, 2.5 * step, 40f64.to_radians()][seed as usize % 4];
        scene.robot = Some(Robot {
            radius: 0.0,
            pan_limit: pan,
        });
        let (e, _, rs) = space(&scene);
        let g = *e.grid();
        let (t, cells) = (g.layers, g.cells());
        let d = rs.pan_layers;
        assert_eq!(d, ((pan / step) + 1e-9).floor() as usize);
        for x in 0..g.voxels() {
            let (k, c) = (x / cells, x % cells);
            let brute = (0..t).any(|m| {
                let dd = (m + t - k) % t;
                dd.min(t - dd) <= d && rs.sensor_loc[m * cells + c] != 0
            });
            assert_eq!(rs.robot_loc[x] != 0, brute, "seed {seed} voxel {x}");
        }
        if d == 0 {
            assert_eq!(rs.robot_loc, rs.sensor_loc);
        }
        // A robot pose in a robot-space voxel is localizable with some pan
        // within the limit: the witness layer's offset.
        let lms = scene.landmark_positions();
        let mut rng = Rng::new(seed);
        let vox: Vec<usize> = (0..g.voxels()).filter(|&x| rs.robot_loc[x] != 0).collect();
        for _ in 0..(vox.len().min(400)) {
            let x = vox[rng.below(vox.len())];
            let (k, i, j) = (x / cells, (x / g.nx) % g.ny, x % g.nx);
            let p = g.to_scene(DVec2::new(j as f64 + rng.f64(), i as f64 + rng.f64()));
            let theta = g.theta(k) + (rng.f64() - 0.5) * step;
            let ok = (0..=2 * d).any(|s| {
                let off = s as i64 - d as i64;
                let m = (k as i64 + off).rem_euclid(t as i64) as usize;
                rs.sensor_loc[m * cells + i * g.nx + j] != 0
                    && (off.unsigned_abs() as f64 * step) <= pan + 1e-12
                    && pose::localizable(
                        &scene.workspace,
                        &scene.sensors,
                        &lms,
                        p,
                        theta + off as f64 * step,
                    )
            });
            assert!(
                ok,
                "seed {seed}: robot pose {p:?} {theta} not localizable with any pan"
            );
        }
    }
}

#[test]
fn dilation_of_a_full_circle() {
    let scene = random_scene(3, 24);
    let e = Engine::new(&scene, BackendChoice::Cpu, None).unwrap();
    let g = *e.grid();
    let mut loc = vec![0u8; g.voxels()];
    loc[5] = 1;
    let out = dilate_theta(&g, &loc, g.layers);
    for k in 0..g.layers {
        assert_eq!(out[k * g.cells() + 5], 1);
    }
}

#[test]
fn a_radius_that_leaves_no_cell_is_refused() {
    let mut scene = Scene::load(
        std::path::Path::new(concat!(
            env!("CARGO_MANIFEST_DIR"),
            "/scenes/pan_pointer.toml"
        )),
        &SceneOverrides {
            resolution: Some(32),
            ..Default::default()
        },
    )
    .unwrap();
    scene.robot = Some(Robot {
        radius: 6.0,
        pan_limit: 0.0,
    });
    let e = Engine::new(&scene, BackendChoice::Cpu, None).unwrap();
    let b = e.build(&scene.landmark_positions(), None).unwrap();
    let err = RobotSpace::new(&scene, e.grid(), e.free(), &b.localizable).unwrap_err();
    assert!(matches!(err, Error::Invalid { .. }));
    let msg = err.to_string();
    assert!(msg.contains("robot.radius"), "{msg}");
    assert!(msg.contains("pan_pointer.toml"), "{msg}");
    assert!(msg.contains("no cell where the robot fits"), "{msg}");
    // The best cell of the 10 x 10 room at 32 cells, [4.6875, 5]^2, is
    // 4.6875 from the walls.
    assert!(msg.contains("is 4.6875 at this resolution"), "{msg}");
}

#[test]
fn build_reports_and_draws_the_robot_space() {
    let dir = tempfile::tempdir().unwrap();
    let scene = concat!(env!("CARGO_MANIFEST_DIR"), "/scenes/corridor.toml");
    let out = std::process::Command::new(env!("CARGO_BIN_EXE_locspace-gpu"))
        .args([
            "build",
            scene,
            "--backend",
            "cpu",
            "--resolution",
            "80",
            "--out",
        ])
        .arg(dir.path())
        .output()
        .unwrap();
    let text = String::from_utf8_lossy(&out.stdout);
    assert!(
        out.status.success(),
        "{text}\n{}",
        String::from_utf8_lossy(&out.stderr)
    );
    assert!(text.contains("robot       radius 0.2"), "{text}");
    assert!(text.contains("robot space"), "{text}");
    for f in [
        "robot_projected.png",
        "robot_components.png",
        "robot_space.json",
    ] {
        assert!(dir.path().join(f).is_file(), "{f} missing");
    }
    let v: serde_json::Value = serde_json::from_str(
        &std::fs::read_to_string(dir.path().join("robot_space.json")).unwrap(),
    )
    .unwrap();
    assert_eq!(v["radius"], 0.2);
    assert!(v["volume_fraction"].as_f64().unwrap() > 0.0);
    assert!(v["fits_area_fraction"].as_f64().unwrap() < 1.0);
}
