//! The fitness of a batch of children on the device (src/gpu/fitness.rs,
//! shaders/fitness.wgsl) against the CPU: each child's counts equal
//! `layers::derive_counts` of its base byte for byte (u8 wrapping included),
//! and its components, counted components and voxels equal
//! `measures::label_at_least`'s, along chains base -> child -> grandchild
//! whose counts never leave the device between generations. On random
//! footprints (many grid shapes, one layer to more than 128, ranges that
//! wrap past layer T - 1), on every shipped scene, and with bindings small
//! enough that a batch's footprints are cut into several buffers. Ignored
//! where the tests were built without a GPU driver, except under CI (as gpu.rs).

use crate::common;

use locspace::gpu::{ChildJob, ChunkLimits, ComponentCounts, DeviceCounts, GpuEngine, SharedGpu};
use locspace::grid::Grid;
use locspace::layers::{add_footprint, derive_counts};
use locspace::measures::{label_at_least, min_voxels};
use locspace::optimize::{PlacementMode, Rng, Space};
use locspace::visibility::{Env, LayerRange};
use locspace::{BackendChoice, Engine, Error, Scene, SceneOverrides};

/// An engine on the test's device (`common::gpu`).
fn gpu(dev: &SharedGpu, env: &Env, limits: Option<ChunkLimits>) -> GpuEngine {
    match limits {
        Some(l) => common::gpu::chunked(dev, env, l),
        None => common::gpu::engine(dev, env),
    }
}

fn small_env() -> Env {
    let s = Scene::default_scene(&SceneOverrides {
        resolution: Some(16),
        ..Default::default()
    })
    .unwrap();
    Env::new(&s).unwrap()
}

/// The CPU's answer, in the device's terms.
fn cpu_counts(grid: &Grid, counts: &[u8], l: u8, min: u64) -> ComponentCounts {
    let c = label_at_least(grid, counts, l);
    ComponentCounts {
        components: c.count,
        counted: c.voxels.iter().filter(|&&v| v >= min).count(),
        voxels: c.voxels.iter().sum(),
    }
}

/// A child on the CPU side: its base's index among the parents, and the
/// indices of the footprints that left and came.
struct Plan {
    base: usize,
    removed: Vec<usize>,
    added: Vec<usize>,
}

/// Scores `plans` on the device from `bases` and checks every child against
/// the CPU; returns the children (device handles and CPU counts).
fn check_generation(
    g: &GpuEngine,
    grid: &Grid,
    bases: &[(DeviceCounts, Vec<u8>)],
    fps: &[Vec<u32>],
    plans: &[Plan],
    (l, min): (u8, u64),
    what: &str,
) -> Vec<(DeviceCounts, Vec<u8>)> {
    let jobs: Vec<ChildJob> = plans
        .iter()
        .map(|p| ChildJob {
            base: &bases[p.base].0,
            removed: p.removed.iter().map(|&i| fps[i].as_slice()).collect(),
            added: p.added.iter().map(|&i| fps[i].as_slice()).collect(),
        })
        .collect();
    let got = g.score_children(grid, &jobs, l, min).unwrap();
    assert_eq!(got.len(), plans.len(), "{what}");
    let mut out = Vec::new();
    for (c, (p, (dev, tallies))) in plans.iter().zip(got).enumerate() {
        let changes: Vec<(&[u32], i8)> = (p.removed.iter().map(|&i| (fps[i].as_slice(), -1)))
            .chain(p.added.iter().map(|&i| (fps[i].as_slice(), 1)))
            .collect();
        let mut want = vec![0u8; grid.voxels()];
        derive_counts(grid, &bases[p.base].1, &mut want, &changes);
        let read = dev.read().unwrap();
        if let Some(v) = (0..want.len()).find(|&v| read[v] != want[v]) {
            panic!(
                "{what}, child {c}: voxel {v} (layer {}, cell {}): device {} cpu {}",
                v / grid.cells(),
                v % grid.cells(),
                read[v],
                want[v]
            );
        }
        assert_eq!(
            tallies,
            cpu_counts(grid, &want, l, min),
            "{what}, child {c}"
        );
        out.push((dev, want));
    }
    out
}

fn random_footprint(rng: &mut Rng, cells: usize, t: usize) -> Vec<u32> {
    (0..cells)
        .map(|_| {
            if rng.chance(0.3) {
                return LayerRange::EMPTY.word();
            }
            // Ranges of every length, many of them wrapping past T - 1.
            let len = 1 + rng.below(t);
            LayerRange::wrapping(rng.below(2 * t) as i64, len, t).word()
        })
        .collect()
}

fn random_plan(rng: &mut Rng, bases: usize, fps: usize) -> Plan {
    Plan {
        base: rng.below(bases),
        removed: (0..rng.below(4)).map(|_| rng.below(fps)).collect(),
        added: (0..rng.below(4)).map(|_| rng.below(fps)).collect(),
    }
}

/// Base -> children -> grandchildren on random footprints: `cases` grids
/// that `fits` takes.
fn random_chains(
    g: &GpuEngine,
    rng: &mut Rng,
    cases: usize,
    fits: impl Fn(&Grid) -> bool,
    what: &str,
) -> usize {
    let mut nonempty = 0;
    for case in 0..cases {
        let grid = loop {
            let layers = [1, 2, 3, 8, 36, 72, 130][rng.below(7)];
            let grid = Grid {
                origin: glam::DVec2::ZERO,
                h: 1.0,
                nx: 1 + rng.below(24),
                ny: 1 + rng.below(16),
                layers,
                step: std::f64::consts::TAU / layers as f64,
            };
            if fits(&grid) {
                break grid;
            }
        };
        let layers = grid.layers;
        let cells = grid.cells();
        let fps: Vec<Vec<u32>> = (0..8)
            .map(|_| random_footprint(rng, cells, layers))
            .collect();
        // Half the bases are sums of footprints (what the optimiser has),
        // half any bytes at all, so that removing and adding wrap.
        let base: Vec<u8> = if case % 2 == 0 {
            let mut c = vec![0u8; grid.voxels()];
            for f in &fps[..4] {
                add_footprint(&grid, &mut c, f, 1);
            }
            c
        } else {
            (0..grid.voxels()).map(|_| rng.below(256) as u8).collect()
        };
        let dev = g.upload_counts(&grid, &base).unwrap();
        assert_eq!(dev.read().unwrap(), base, "{what} case {case}: upload");
        let l = 1 + rng.below(3) as u8;
        let min = rng.below(12) as u64;
        let what = format!(
            "{what} case {case}: {} x {} x {layers}, l {l}, min {min}",
            grid.nx, grid.ny
        );
        let gen0 = vec![(dev, base)];
        let plans: Vec<Plan> = (0..5).map(|_| random_plan(rng, 1, fps.len())).collect();
        let gen1 = check_generation(g, &grid, &gen0, &fps, &plans, (l, min), &what);
        let plans: Vec<Plan> = (0..7).map(|_| random_plan(rng, gen1.len(), 8)).collect();
        let gen2 = check_generation(g, &grid, &gen1, &fps, &plans, (l, min), &what);
        nonempty += gen2
            .iter()
            .filter(|(_, c)| label_at_least(&grid, c, l).count > 1)
            .count();
        for (d, _) in gen1.into_iter().chain(gen2) {
            g.recycle_counts(d);
        }
    }
    nonempty
}

#[test]
#[cfg_attr(
    no_gpu_adapter,
    ignore = "no GPU adapter: no Vulkan driver was found when the tests were built (install mesa-vulkan-drivers for lavapipe, then touch build.rs; or set LOCSPACE_GPU_TESTS=1)"
)]
fn device_children_equal_the_cpus_on_random_footprints() {
    let shared = common::gpu::open();
    let env = small_env();
    let g = gpu(&shared, &env, None);
    let mut rng = Rng::new(12);
    let nonempty = random_chains(&g, &mut rng, 40, |_| true, "random");
    assert!(
        nonempty > 40,
        "only {nonempty} children with several components"
    );
}

/// Bindings of 4 KiB: a batch's footprints are cut into several buffers
/// (a few footprints of a few hundred cells fill one), and dispatches into
/// a few workgroups that loop.
#[test]
#[cfg_attr(
    no_gpu_adapter,
    ignore = "no GPU adapter: no Vulkan driver was found when the tests were built (install mesa-vulkan-drivers for lavapipe, then touch build.rs; or set LOCSPACE_GPU_TESTS=1)"
)]
fn device_children_equal_the_cpus_with_small_bindings() {
    let shared = common::gpu::open();
    let env = small_env();
    let limits = ChunkLimits {
        binding: 4096,
        max_workgroups: 3,
    };
    let g = gpu(&shared, &env, Some(limits));
    let mut rng = Rng::new(5);
    // Labels within one binding, the six footprints a child changes at most
    // within one buffer, and not many more (a batch changes up to eight).
    let fits = |g: &Grid| 4 * g.voxels() <= 4096 && 6 * 4 * g.cells() <= 4096 && g.cells() >= 100;
    random_chains(&g, &mut rng, 16, fits, "small bindings");
    // A grid whose labels exceed one binding is refused, not a panic.
    let big = Grid {
        origin: glam::DVec2::ZERO,
        h: 1.0,
        nx: 40,
        ny: 40,
        layers: 4,
        step: std::f64::consts::FRAC_PI_2,
    };
    match g.upload_counts(&big, &vec![0; big.voxels()]) {
        Err(Error::Gpu(m)) => assert!(m.contains("binding"), "{m}"),
        other => panic!("expected a GPU refusal, got {other:?}"),
    }
}

/// The evaluator keeps a child's counts in its `Scored` and scores batches
/// from rayon threads.
#[test]
#[cfg_attr(
    no_gpu_adapter,
    ignore = "no GPU adapter: no Vulkan driver was found when the tests were built (install mesa-vulkan-drivers for lavapipe, then touch build.rs; or set LOCSPACE_GPU_TESTS=1)"
)]
fn device_counts_cross_threads() {
    fn send_sync<T: Send + Sync>() {}
    send_sync::<DeviceCounts>();
    send_sync::<GpuEngine>();
}

#[test]
#[cfg_attr(
    no_gpu_adapter,
    ignore = "no GPU adapter: no Vulkan driver was found when the tests were built (install mesa-vulkan-drivers for lavapipe, then touch build.rs; or set LOCSPACE_GPU_TESTS=1)"
)]
fn bases_of_another_grid_and_short_footprints_are_refused() {
    let shared = common::gpu::open();
    let env = small_env();
    let g = gpu(&shared, &env, None);
    let grid = |nx| Grid {
        origin: glam::DVec2::ZERO,
        h: 1.0,
        nx,
        ny: 3,
        layers: 4,
        step: std::f64::consts::FRAC_PI_2,
    };
    let (a, b) = (grid(5), grid(6));
    let base = g.upload_counts(&a, &vec![1; a.voxels()]).unwrap();
    let job = |fp: &'static [u32]| ChildJob {
        base: &base,
        removed: vec![],
        added: vec![fp],
    };
    static SHORT: [u32; 3] = [0; 3];
    assert!(matches!(
        g.score_children(&b, &[job(&SHORT)], 1, 0),
        Err(Error::Parameter { .. })
    ));
    assert!(matches!(
        g.score_children(&a, &[job(&SHORT)], 1, 0),
        Err(Error::Parameter { .. })
    ));
    assert!(g.upload_counts(&a, &[0; 7]).is_err());
    assert!(g.score_children(&a, &[], 1, 0).unwrap().is_empty());
}

#[test]
#[cfg_attr(
    no_gpu_adapter,
    ignore = "no GPU adapter: no Vulkan driver was found when the tests were built (install mesa-vulkan-drivers for lavapipe, then touch build.rs; or set LOCSPACE_GPU_TESTS=1)"
)]
fn device_children_equal_the_cpus_on_the_shipped_scenes() {
    let shared = common::gpu::open();
    for (f, s) in common::shipped_scenes_at(40) {
        let engine = Engine::new(&s, BackendChoice::Cpu, None).unwrap();
        let g = gpu(&shared, &Env::new(&s).unwrap(), None);
        let grid = *engine.grid();
        let own = s.landmark_positions();
        let n = own.len();
        // The scene's landmarks, then positions they move to.
        let space = Space::new(&s, PlacementMode::Inside);
        let mut rng = Rng::new(3);
        let mut all = own.clone();
        for _ in 0..6 {
            all.push(space.sample(&mut rng).unwrap().pos());
        }
        let fps = engine.footprints(&engine.landmarks(&all)).unwrap();
        let mut base = vec![0u8; grid.voxels()];
        for fp in &fps[..n] {
            add_footprint(&grid, &mut base, fp, 1);
        }
        let b = engine.build(&own, None).unwrap();
        assert_eq!(base, b.layers.counts, "{}", f.display());
        let l = s.sensors.min_landmarks.min(255) as u8;
        let min = min_voxels(&grid, engine.min_component);
        let what = f.display().to_string();
        let gen0 = vec![(g.upload_counts(&grid, &base).unwrap(), base)];
        // Each child moves one landmark; each grandchild one more, or back.
        let moves = |base: usize, from: usize, to: usize| Plan {
            base,
            removed: vec![from],
            added: vec![to],
        };
        let plans: Vec<Plan> = (0..6).map(|k| moves(0, k % n, n + k)).collect();
        let gen1 = check_generation(&g, &grid, &gen0, &fps, &plans, (l, min), &what);
        let mut plans: Vec<Plan> = (0..6)
            .map(|k| moves(k, (k + 1) % n, n + (k + 3) % 6))
            .collect();
        plans.push(moves(2, n + 2, 2 % n));
        let gen2 = check_generation(&g, &grid, &gen1, &fps, &plans, (l, min), &what);
        // The grandchild that moved its landmark back is its grandparent.
        assert_eq!(gen2[6].1, gen0[0].1, "{what}");
        let ones: Vec<(DeviceCounts, Vec<u8>)> = gen2.into_iter().collect();
        let plans = vec![Plan {
            base: 0,
            removed: (0..n).collect(),
            added: vec![],
        }];
        // Removing landmarks that already left wraps below zero, alike.
        check_generation(&g, &grid, &ones, &fps, &plans, (l, min), &what);
    }
}

/// Counts read back from many threads at once (as the evaluator's rayon
/// loop reads a device base it needs on the host) all come back, each the
/// counts uploaded: a read's buffer may be mapped by another thread's poll
/// of the device, after this thread's poll returned (a readback that polled
/// once and then looked for its callback failed here, one read in a few
/// hundred, before every readback went through `map_read`).
#[test]
#[cfg_attr(
    no_gpu_adapter,
    ignore = "no GPU adapter: no Vulkan driver was found when the tests were built (install mesa-vulkan-drivers for lavapipe, then touch build.rs; or set LOCSPACE_GPU_TESTS=1)"
)]
fn concurrent_reads_of_device_counts_all_return_their_counts() {
    let shared = common::gpu::open();
    let env = small_env();
    let g = gpu(&shared, &env, None);
    let grid = env.grid;
    let hosts: Vec<Vec<u8>> = (0..8u8)
        .map(|k| {
            (0..grid.voxels())
                .map(|v| (v as u8).wrapping_mul(k + 1))
                .collect()
        })
        .collect();
    let devs: Vec<DeviceCounts> = (hosts.iter())
        .map(|h| g.upload_counts(&grid, h).unwrap())
        .collect();
    // More threads than cores, so that polls overlap.
    let reads = 40000usize;
    let failed: Vec<String> = std::thread::scope(|s| {
        let workers: Vec<_> = (0..16)
            .map(|t| {
                let (devs, hosts) = (&devs, &hosts);
                s.spawn(move || {
                    (t..reads)
                        .step_by(16)
                        .filter_map(|i| match devs[i % devs.len()].read() {
                            Ok(c) if c == hosts[i % hosts.len()] => None,
                            Ok(_) => Some(format!("read {i}: other counts")),
                            Err(e) => Some(format!("read {i}: {e}")),
                        })
                        .collect::<Vec<_>>()
                })
            })
            .collect();
        workers
            .into_iter()
            .flat_map(|w| w.join().unwrap())
            .collect()
    });
    assert!(
        failed.is_empty(),
        "{} of {reads} reads failed: {:?}",
        failed.len(),
        &failed[..failed.len().min(5)]
    );
}
