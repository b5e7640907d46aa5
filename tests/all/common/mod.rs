//! Shared test support: random scenes and the conservative-property check
//! against the independent pose test.

pub mod big_warehouse;
pub mod gpu;
pub mod maps;
pub mod paused;
pub mod scale_warehouse;

/// The binary under test, run from the package root (where the tests' paths
/// to scenes/ are relative to).
/// A command's standard error as text.
pub fn stderr(o: &std::process::Output) -> String {
    String::from_utf8_lossy(&o.stderr).into_owned()
}

/// Asserts that a command was refused as bad input (exit 2) with a message
/// holding every one of `words`, and no internal error.
pub fn refused(o: &std::process::Output, words: &[&str]) {
    let e = stderr(o);
    assert_eq!(o.status.code(), Some(2), "{e}");
    for w in words {
        assert!(e.contains(w), "{w:?} not in: {e}");
    }
    assert!(!e.contains("internal error"), "{e}");
}

pub fn bin() -> std::process::Command {
    let mut c = std::process::Command::new(env!("CARGO_BIN_EXE_locspace-gpu"));
    c.current_dir(env!("CARGO_MANIFEST_DIR"));
    c
}

use glam::DVec2;
use locspace::layers::Layers;
use locspace::scene::Scene;
use locspace::{SceneOverrides, pose};

/// The arguments of a small, quick sweep (n = 3 and 4, 60 evaluations
/// each, coarse grids, CPU, quiet) that the CLI tests of interrupts and
/// output folders run; `--out` and the rest follow.
pub const SMALL_SWEEP: &[&str] = &[
    "optimize",
    "--landmarks",
    "3..4",
    "--budget",
    "60",
    "--population",
    "6",
    "--resolution",
    "32",
    "--search-resolution",
    "24",
    "--backend",
    "cpu",
    "--quiet",
];

/// A GPU engine (or anything made on an adapter). The GPU tests run only
/// where the build found a GPU driver (`build.rs` sets `no_gpu_adapter`
/// otherwise, and the tests are then listed as ignored with that reason),
/// and always under CI; so a missing adapter here is a failure, never a
/// silent pass.
pub fn gpu_or_fail<T>(made: locspace::Result<T>) -> T {
    match made {
        Ok(g) => g,
        Err(locspace::Error::NoAdapter(m)) => panic!(
            "this GPU test needs an adapter, and none was found: {m} \
             (outside CI, LOCSPACE_GPU_TESTS=0 lists the GPU tests as ignored)"
        ),
        Err(e) => panic!("GPU engine: {e}"),
    }
}

/// The shipped scene files (scenes/*.toml), sorted; at least six.
pub fn shipped_scenes() -> Vec<std::path::PathBuf> {
    let dir = std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("scenes");
    let mut v: Vec<std::path::PathBuf> = std::fs::read_dir(&dir)
        .unwrap()
        .map(|e| e.unwrap().path())
        .filter(|p| p.extension().is_some_and(|e| e == "toml"))
        .collect();
    v.sort();
    assert!(v.len() >= 6, "{v:?}");
    v
}

/// Every shipped scene loaded at `resolution` cells, with its file.
pub fn shipped_scenes_at(resolution: u32) -> Vec<(std::path::PathBuf, Scene)> {
    shipped_scenes()
        .into_iter()
        .map(|f| {
            let o = SceneOverrides {
                resolution: Some(resolution),
                ..Default::default()
            };
            let s = Scene::load(&f, &o).unwrap_or_else(|e| panic!("{}: {e}", f.display()));
            (f, s)
        })
        .collect()
}

/// A sweep's sink that keeps every state handed over and writes nothing.
#[derive(Default)]
pub struct Keep {
    pub states: Vec<locspace::optimize::sweep::SweepState>,
}

impl locspace::optimize::sweep::SweepSink for Keep {
    fn checkpoint(
        &mut self,
        state: &locspace::optimize::sweep::SweepState,
    ) -> locspace::Result<()> {
        self.states.push(state.clone());
        Ok(())
    }
    fn best(
        &mut self,
        _: &locspace::optimize::sweep::RunResult,
        _: &Scene,
        _: &Scene,
        _: &locspace::Build,
    ) -> locspace::Result<()> {
        Ok(())
    }
    fn results(
        &mut self,
        _: &[locspace::optimize::sweep::RunResult],
        _: &[locspace::optimize::sweep::BoundCheck],
        _: &locspace::optimize::SweepConfig,
    ) -> locspace::Result<()> {
        Ok(())
    }
}

/// The library's seeded RNG (SplitMix64), so failures replay from the seed.
pub use locspace::optimize::Rng;

/// A random star-shaped outer polygon with random rectangular-ish holes,
/// landmarks inside and on walls, random sensor and step. Always valid.
pub fn random_scene(seed: u64, resolution: u32) -> Scene {
    let mut r = Rng::new(seed);
    loop {
        let n = 5 + r.below(8);
        let c = DVec2::new(10.0, 10.0);
        let mut outer = Vec::new();
        for k in 0..n {
            let a = (k as f64 + r.range(0.1, 0.9)) / n as f64 * std::f64::consts::TAU;
            let rad = r.range(5.0, 10.0);
            outer.push(c + DVec2::new(a.cos(), a.sin()) * rad);
        }
        let mut holes: Vec<Vec<DVec2>> = Vec::new();
        for _ in 0..r.below(4) {
            let p = c + DVec2::new(r.range(-4.0, 4.0), r.range(-4.0, 4.0));
            let m = 3 + r.below(3);
            let s = r.range(0.4, 1.5);
            let rot = r.range(0.0, 6.3);
            let hole: Vec<DVec2> = (0..m)
                .map(|k| {
                    let a = rot + k as f64 / m as f64 * std::f64::consts::TAU;
                    p + DVec2::new(a.cos(), a.sin()) * s
                })
                .collect();
            // Keep holes apart from each other and from the outer wall.
            let ok = holes.iter().all(|h| h[0].distance(hole[0]) > 4.0) && p.distance(c) < 4.5;
            if ok {
                holes.push(hole);
            }
        }
        let toml_pts = |v: &[DVec2]| {
            v.iter()
                .map(|p| format!("[{}, {}]", p.x, p.y))
                .collect::<Vec<_>>()
                .join(", ")
        };
        let step = [2.0, 3.0, 5.0, 10.0, 15.0][r.below(5)];
        let fov = [30.0, 60.0, 90.0, 135.0, 200.0, 360.0][r.below(6)];
        let range = if r.below(3) == 0 {
            "\"inf\"".to_string()
        } else {
            format!("{}", r.range(3.0, 15.0))
        };
        let l = 1 + r.below(3);
        let mut text = format!(
            "[workspace]\nouter = [{}]\nholes = [{}]\n[sensor]\nrange = {range}\nfov_deg = {fov}\nmin_landmarks = {l}\n[grid]\nresolution = {resolution}\ntheta_step_deg = {step}\n",
            toml_pts(&outer),
            holes
                .iter()
                .map(|h| format!("[{}]", toml_pts(h)))
                .collect::<Vec<_>>()
                .join(", ")
        );
        let Ok(base) = locspace::scene::parse_scene(&text, "random", &SceneOverrides::default())
        else {
            continue;
        };
        // Landmarks: some on walls (vertices and edge points), some inside.
        let edges = base.workspace.edges();
        let mut placed = 0;
        let want = 3 + r.below(6);
        let mut tries = 0;
        while placed < want && tries < 200 {
            tries += 1;
            let p = match r.below(3) {
                0 => {
                    let e = edges[r.below(edges.len())];
                    e.a + (e.b - e.a) * r.range(0.0, 1.0)
                }
                1 => edges[r.below(edges.len())].a,
                _ => c + DVec2::new(r.range(-9.0, 9.0), r.range(-9.0, 9.0)),
            };
            if base.workspace.contains(p) {
                text.push_str(&format!("[[landmarks]]\nx = {}\ny = {}\n", p.x, p.y));
                placed += 1;
            }
        }
        if let Ok(s) = locspace::scene::parse_scene(&text, "random", &SceneOverrides::default()) {
            return s;
        }
    }
}

/// [`random_scene`] with landmarks added at random inside W until there
/// are `n` (for tests with many landmarks: sets beyond 64, chunking).
pub fn crowded(seed: u64, resolution: u32, n: usize) -> Scene {
    let base = random_scene(seed, resolution);
    let (lo, hi) = base.workspace.bbox();
    let mut r = Rng::new(seed + 1000);
    let mut pts = base.landmark_positions();
    while pts.len() < n {
        let p = DVec2::new(r.range(lo.x, hi.x), r.range(lo.y, hi.y));
        if base.workspace.contains(p) {
            pts.push(p);
        }
    }
    base.with_landmarks(&pts).unwrap()
}

/// Samples poses in localizable voxels (random ones, and the extreme poses:
/// cell corners at the layer interval's ends) and checks that every landmark
/// of the voxel's set is seen by the independent pose test. Returns the
/// number of failures and of poses checked.
pub fn check_conservative(
    scene: &Scene,
    layers: &Layers,
    samples: usize,
    seed: u64,
) -> (usize, usize) {
    let g = &layers.grid;
    let sets = layers.sets.as_ref().expect("landmark sets");
    let lms = &scene.landmarks;
    let l = scene.sensors.min_landmarks;
    let vox = localizable_voxels(layers, l);
    if vox.is_empty() {
        return (0, 0);
    }
    let mut r = Rng::new(seed);
    let (mut fails, mut checked) = (0, 0);
    for s in 0..samples {
        let x = vox[r.below(vox.len())];
        let (k, i, j) = (x / g.cells(), (x / g.nx) % g.ny, x % g.nx);
        let (fu, fv, ft) = if s % 4 == 0 {
            // Extreme pose: a corner of the cell, an end of the interval.
            (
                r.below(2) as f64,
                r.below(2) as f64,
                r.below(2) as f64 - 0.5,
            )
        } else {
            (r.f64(), r.f64(), r.f64() - 0.5)
        };
        let p = g.to_scene(DVec2::new(j as f64 + fu, i as f64 + fv));
        let theta = g.theta(k) + ft * g.step;
        checked += 1;
        for b in sets.of_voxel(x) {
            let lm = &lms[b];
            if !pose::sees(&scene.workspace, &scene.sensors, p, theta, lm) {
                fails += 1;
                eprintln!(
                    "voxel (k {k}, i {i}, j {j}) counts landmark {b} at {:?} but pose ({}, {}, {:.4} rad) does not see it",
                    lm.pos, p.x, p.y, theta
                );
                break;
            }
        }
    }
    (fails, checked)
}

/// A longer randomized campaign of the conservative property than the
/// suite runs (the `#[ignore]`d `stress_*` tests): scenes made by
/// `make(seed, resolution)` for seeds from `STRESS_SEED` (default `first`),
/// each built on the backend `STRESS_BACKEND` names (`cpu`, the default, or
/// `gpu`: the GPU path on whatever adapter there is, lavapipe included)
/// and checked at 2000 poses ([`check_conservative`]), until `STRESS_SECS`
/// seconds (default 60) have passed. Every failing scene is printed whole
/// (its scene file) before the test fails. `make` may return `None` to skip
/// a seed, and a guard (a map's folder) that lives while its scene is
/// checked.
pub fn stress<G>(what: &str, first: u64, mut make: impl FnMut(u64, u32) -> Option<(Scene, G)>) {
    let var = |name: &str, default: u64| {
        std::env::var(name)
            .ok()
            .map(|v| v.parse().unwrap_or_else(|_| panic!("{name}={v}: a number")))
            .unwrap_or(default)
    };
    let (secs, first) = (var("STRESS_SECS", 60), var("STRESS_SEED", first));
    let backend = match std::env::var("STRESS_BACKEND").as_deref() {
        Err(_) | Ok("cpu") => locspace::BackendChoice::Cpu,
        Ok("gpu") => locspace::BackendChoice::Gpu,
        Ok(other) => panic!("STRESS_BACKEND={other}: cpu or gpu"),
    };
    let what = format!("{what} ({})", backend.name());
    let t0 = std::time::Instant::now();
    let (mut seed, mut scenes, mut checked, mut failed) = (first, 0u64, 0usize, Vec::new());
    while t0.elapsed().as_secs() < secs {
        let resolution = [16u32, 24, 33, 48, 64, 97, 128][Rng::new(seed * 7 + 3).below(7)];
        if let Some((scene, _guard)) = make(seed, resolution) {
            let engine = locspace::Engine::new(&scene, backend, None)
                .unwrap_or_else(|e| panic!("{what} seed {seed}: {e}"));
            let b = engine
                .build(&scene.landmark_positions(), None)
                .unwrap_or_else(|e| panic!("{what} seed {seed}: {e}"));
            let (fails, c) = check_conservative(&scene, &b.layers, 2000, seed);
            if fails > 0 {
                eprintln!(
                    "{what} seed {seed}, {resolution} cells: {fails} of {c} poses fail; the scene:\n{}",
                    scene.to_toml()
                );
                failed.push(seed);
            }
            checked += c;
            scenes += 1;
        }
        seed += 1;
    }
    eprintln!(
        "{what}: {scenes} scenes (seeds {first}..{seed}), {checked} poses checked, failing seeds {failed:?}"
    );
    assert!(failed.is_empty(), "{what}: seeds {failed:?} fail");
    assert!(scenes > 0, "{what}: no scene was checked");
}

/// `base` with its sensor replaced by 1 to 4 random `[[sensors]]` (random
/// names, yaws, openings from 20 to 360 degrees above the theta step,
/// ranges finite or not, some with a nearest distance), read back through
/// the scene file so that the fields round-trip.
pub fn with_random_sensors(base: Scene, r: &mut Rng) -> Scene {
    let step = base.grid.theta_step_deg;
    let n = 1 + r.below(4);
    let mut text = String::new();
    for s in 0..n {
        let fov = match r.below(4) {
            0 => 360.0,
            _ => r.range(20f64.max(step + 1.0), 360.0).round(),
        };
        let yaw = match r.below(3) {
            0 => [0.0, 90.0, 180.0, -90.0][r.below(4)],
            _ => r.range(-180.0, 360.0).round(),
        };
        let range = match r.below(3) {
            0 => "\"inf\"".to_string(),
            _ => format!("{}", r.range(3.0, 15.0)),
        };
        let min = if r.below(3) == 0 {
            format!("min_range = {}\n", r.range(0.1, 2.0))
        } else {
            String::new()
        };
        text.push_str(&format!(
            "[[sensors]]\nname = \"s{s}\"\nyaw_deg = {yaw}\nfov_deg = {fov}\nrange = {range}\n{min}"
        ));
    }
    let file = base.to_toml();
    // Only min_landmarks stays in [sensor].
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
    locspace::scene::parse_scene(&file, "random sensors", &SceneOverrides::default())
        .unwrap_or_else(|e| panic!("{e}\n{file}"))
}

/// A random scene ([`random_scene`]) with random sensors
/// ([`with_random_sensors`]).
pub fn random_sensors_scene(seed: u64, resolution: u32) -> Scene {
    let mut r = Rng::new(seed + 9000);
    with_random_sensors(random_scene(seed, resolution), &mut r)
}

/// The stronger form of [`check_conservative`] for several sensors: for
/// `samples` random localizable voxels, every counted landmark is seen by
/// ONE sensor from all of the voxel's extreme poses (its corners at both
/// ends of the layer interval) and from `inner` random poses inside it
/// (DESIGN.md 3). Returns failures and voxels checked.
pub fn check_one_sensor_sees(
    scene: &Scene,
    layers: &Layers,
    samples: usize,
    inner: usize,
    seed: u64,
) -> (usize, usize) {
    let g = &layers.grid;
    let sets = layers.sets.as_ref().expect("landmark sets");
    let l = scene.sensors.min_landmarks;
    let vox = localizable_voxels(layers, l);
    if vox.is_empty() {
        return (0, 0);
    }
    let mut r = Rng::new(seed);
    let (mut fails, mut checked) = (0, 0);
    for _ in 0..samples {
        let x = vox[r.below(vox.len())];
        let (k, i, j) = (x / g.cells(), (x / g.nx) % g.ny, x % g.nx);
        let mut poses: Vec<(f64, f64, f64)> = Vec::new();
        for c in 0..8 {
            poses.push(((c & 1) as f64, ((c >> 1) & 1) as f64, (c >> 2) as f64 - 0.5));
        }
        for _ in 0..inner {
            poses.push((r.f64(), r.f64(), r.f64() - 0.5));
        }
        let poses: Vec<(DVec2, f64)> = poses
            .iter()
            .map(|&(u, v, t)| {
                let p = g.to_scene(DVec2::new(j as f64 + u, i as f64 + v));
                (p, g.theta(k) + t * g.step)
            })
            .collect();
        checked += 1;
        for b in sets.of_voxel(x) {
            let lm = &scene.landmarks[b];
            let one = scene.sensors.list.iter().any(|h| {
                poses
                    .iter()
                    .all(|&(p, th)| pose::head_sees(&scene.workspace, h, p, th, lm))
            });
            if !one {
                fails += 1;
                eprintln!(
                    "voxel (k {k}, i {i}, j {j}) counts landmark {b} at {:?}, but no one sensor sees it from all its poses",
                    lm.pos
                );
                break;
            }
        }
    }
    (fails, checked)
}

/// The voxels of `layers` that count at least `l` landmarks: what the
/// conservative checks sample poses from.
fn localizable_voxels(layers: &Layers, l: u32) -> Vec<usize> {
    (0..layers.counts.len())
        .filter(|&x| layers.counts[x] as u32 >= l)
        .collect()
}
