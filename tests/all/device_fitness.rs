//! The optimiser's fitness on the device (src/optimize/score/device.rs) against
//! the same evaluator scoring on the CPU: on one GPU engine (so both read
//! the same footprints), a whole search with the device path on and off
//! spends the same evaluations and returns the same placement and value,
//! for the cost and volume objectives, on shipped scenes; each candidate's
//! fitness and counts are the same; the device path did score children
//! (a search it never touched would pass the first check too). Ignored
//! where the tests were built without a GPU driver, except under CI (as
//! gpu.rs).

use crate::common;

use glam::DVec2;
use locspace::gpu::{ChunkLimits, SharedGpu};
use locspace::optimize::{
    Driver, DriverParams, Evaluator, Job, Objective, PlacementMode, Rng, Space,
};
use locspace::{BackendChoice, Engine, Scene, SceneOverrides};

/// An engine on the GPU path, on the test's device (`common::gpu`).
fn gpu_engine(dev: &SharedGpu, s: &Scene) -> Engine {
    common::gpu::scene_engine(dev, s)
}

fn scene(name: &str, resolution: u32) -> Scene {
    let path = std::path::Path::new(env!("CARGO_MANIFEST_DIR"))
        .join("scenes")
        .join(format!("{name}.toml"));
    let o = SceneOverrides {
        resolution: Some(resolution),
        theta_step_deg: Some(10.0),
        ..Default::default()
    };
    Scene::load(&path, &o).unwrap_or_else(|e| panic!("{name}: {e}"))
}

/// Best genes' positions, best value, evaluations and device evaluations
/// of a GA run (the objective's default search).
fn run(
    engine: &Engine,
    s: &Scene,
    objective: Objective,
    device: bool,
    n: usize,
    seed: u64,
) -> (Vec<DVec2>, f64, u64, u64) {
    let d_lim = Some(locspace::optimize::default_min_distance(s));
    let space = Space::new(s, PlacementMode::Inside).with_min_distance(d_lim);
    let mut ev = Evaluator::new(engine, objective, d_lim);
    ev.use_device(device).unwrap();
    let mut ga = Driver::new(&space, n, 8, 120, Rng::new(seed))
        .unwrap()
        .with_params(DriverParams::for_objective(objective));
    while !ga.done() {
        ga.step(&mut ev).unwrap();
    }
    assert!(ev.device_notice.is_none(), "{:?}", ev.device_notice);
    let best = ga.best().unwrap();
    (
        best.genes.iter().map(|g| g.pos()).collect(),
        best.value,
        ev.evaluations,
        ev.device_evaluations,
    )
}

#[test]
#[cfg_attr(
    no_gpu_adapter,
    ignore = "no GPU adapter: no Vulkan driver was found when the tests were built (install mesa-vulkan-drivers for lavapipe, then touch build.rs; or set LOCSPACE_GPU_TESTS=1)"
)]
fn a_search_scored_on_the_device_ends_as_on_the_cpu() {
    let shared = common::gpu::open();
    for name in ["u_shape", "hexagon", "warehouse"] {
        let s = scene(name, 40);
        let engine = gpu_engine(&shared, &s);
        for objective in [Objective::Cost, Objective::Volume] {
            for (n, seed) in [(3, 1), (6, 2)] {
                let cpu = run(&engine, &s, objective, false, n, seed);
                let dev = run(&engine, &s, objective, true, n, seed);
                let what = format!("{name} {} n = {n} seed {seed}", objective.name());
                assert_eq!(cpu.3, 0, "{what}: the CPU run used the device");
                assert!(
                    dev.3 > dev.2 / 2,
                    "{what}: {} of {} on the device",
                    dev.3,
                    dev.2
                );
                assert_eq!((&dev.0, dev.1, dev.2), (&cpu.0, cpu.1, cpu.2), "{what}");
                assert!(cpu.1 > 0.0, "{what}: nothing localizable to compare");
            }
        }
    }
}

#[test]
#[cfg_attr(
    no_gpu_adapter,
    ignore = "no GPU adapter: no Vulkan driver was found when the tests were built (install mesa-vulkan-drivers for lavapipe, then touch build.rs; or set LOCSPACE_GPU_TESTS=1)"
)]
fn each_child_scored_on_the_device_has_the_cpus_fitness_and_counts() {
    let shared = common::gpu::open();
    let s = scene("u_shape", 48);
    let engine = gpu_engine(&shared, &s);
    let d_lim = Some(locspace::optimize::default_min_distance(&s));
    let space = Space::new(&s, PlacementMode::Inside).with_min_distance(d_lim);
    let mut rng = Rng::new(7);
    let genes = space.sample_placement(8, &mut rng).unwrap();
    let base_pos: Vec<DVec2> = genes.iter().map(|g| g.pos()).collect();
    // Children of a base (one, two or three moved), and grandchildren of
    // the first child, whose base's counts then live on the device only.
    let moves = |from: &[locspace::optimize::Gene], rng: &mut Rng, k: usize| {
        let mut g = from.to_vec();
        for _ in 0..k {
            let i = rng.below(g.len());
            g[i] = space.mutate_spaced(&g, i, rng).unwrap();
        }
        g
    };
    let kids: Vec<Vec<DVec2>> = (0..6)
        .map(|c| {
            moves(&genes, &mut rng, 1 + c % 3)
                .iter()
                .map(|g| g.pos())
                .collect()
        })
        .collect();
    let grand: Vec<Vec<DVec2>> = (0..4)
        .map(|_| {
            let k = moves(&genes, &mut rng, 0);
            let mut g: Vec<DVec2> = kids[0].clone();
            let i = rng.below(8);
            g[i] = space.mutate_spaced(&k, i, &mut rng).unwrap().pos();
            g
        })
        .collect();
    for objective in [Objective::Cost, Objective::Volume] {
        let mut scored = Vec::new();
        for device in [false, true] {
            let mut ev = Evaluator::new(&engine, objective, d_lim);
            ev.use_device(device).unwrap();
            let base = ev.evaluate(&base_pos).unwrap();
            let jobs: Vec<Job> = (kids.iter())
                .map(|k| Job {
                    positions: k.clone(),
                    base: Some(&base),
                })
                .collect();
            let children = ev.evaluate_batch(&jobs).unwrap();
            let gjobs: Vec<Job> = (grand.iter())
                .map(|k| Job {
                    positions: k.clone(),
                    base: Some(&children[0]),
                })
                .collect();
            let grandchildren = ev.evaluate_batch(&gjobs).unwrap();
            assert_eq!(ev.device_evaluations, if device { 10 } else { 0 });
            let all: Vec<_> = children.into_iter().chain(grandchildren).collect();
            let out: Vec<(locspace::optimize::Fitness, Vec<u8>)> = (all.iter())
                .map(|c| (c.fitness.clone(), c.counts().unwrap().to_vec()))
                .collect();
            scored.push(out);
        }
        assert_eq!(scored[0].len(), 10);
        for (i, (cpu, dev)) in scored[0].iter().zip(&scored[1]).enumerate() {
            assert_eq!(cpu.0, dev.0, "{} child {i}: fitness", objective.name());
            assert!(
                cpu.1 == dev.1,
                "{} child {i}: counts differ",
                objective.name()
            );
        }
        assert!(
            scored[0]
                .iter()
                .any(|c| c.0.measures.localizable_voxels > 0)
        );
    }
}

#[test]
#[cfg_attr(
    no_gpu_adapter,
    ignore = "no GPU adapter: no Vulkan driver was found when the tests were built (install mesa-vulkan-drivers for lavapipe, then touch build.rs; or set LOCSPACE_GPU_TESTS=1)"
)]
fn the_device_path_is_refused_where_it_cannot_score() {
    let shared = common::gpu::open();
    let s = scene("u_shape", 24);
    let cpu = Engine::new(&s, BackendChoice::Cpu, None).unwrap();
    let mut ev = Evaluator::new(&cpu, Objective::Cost, None);
    let e = ev.use_device(true).unwrap_err().to_string();
    assert!(
        e.contains("device fitness") && e.contains("--backend gpu"),
        "{e}"
    );
    ev.use_device(false).unwrap();
    let gpu = gpu_engine(&shared, &s);
    let mut ev = Evaluator::new(&gpu, Objective::Accuracy, None);
    let e = ev.use_device(true).unwrap_err().to_string();
    assert!(e.contains("cost or volume"), "{e}");
    // Software adapters score on the CPU unless told.
    let ev = Evaluator::new(&gpu, Objective::Cost, None);
    let software = gpu.gpu().is_some_and(|g| !g.adapter().is_hardware());
    assert_eq!(ev.device_fitness(), !software);
}

/// A device that cannot score (its bindings hold less than a child's
/// labels) gives the device path up on the first batch, with a notice, and
/// the search ends as on the CPU: footprints still come from the device,
/// in chunks.
#[test]
#[cfg_attr(
    no_gpu_adapter,
    ignore = "no GPU adapter: no Vulkan driver was found when the tests were built (install mesa-vulkan-drivers for lavapipe, then touch build.rs; or set LOCSPACE_GPU_TESTS=1)"
)]
fn a_device_that_cannot_score_hands_the_search_to_the_cpu() {
    let shared = common::gpu::open();
    let s = scene("u_shape", 40);
    let whole = gpu_engine(&shared, &s);
    let small = Engine::with_gpu(&s, |env| {
        shared.with_chunk_limits(
            env,
            ChunkLimits {
                binding: 4096,
                max_workgroups: 65535,
            },
        )
    })
    .unwrap();
    let d_lim = Some(locspace::optimize::default_min_distance(&s));
    let space = Space::new(&s, PlacementMode::Inside).with_min_distance(d_lim);
    let mut ends = Vec::new();
    for (engine, device) in [(&whole, false), (&small, true)] {
        let mut ev = Evaluator::new(engine, Objective::Cost, d_lim);
        ev.use_device(device).unwrap();
        let mut ga = Driver::new(&space, 4, 8, 80, Rng::new(3))
            .unwrap()
            .with_params(DriverParams::for_objective(Objective::Cost));
        while !ga.done() {
            ga.step(&mut ev).unwrap();
        }
        if device {
            let n = ev.device_notice.clone().expect("a notice");
            assert!(
                n.contains("scoring on the CPU") && n.contains("binding"),
                "{n}"
            );
            assert!(!ev.device_fitness());
            assert_eq!(ev.device_evaluations, 0);
        }
        let best = ga.best().unwrap();
        let pos: Vec<DVec2> = best.genes.iter().map(|g| g.pos()).collect();
        ends.push((pos, best.value, ev.evaluations));
    }
    assert_eq!(ends[0], ends[1]);
}

/// A device lost while children's bases are held on it only: their
/// children are scored on the CPU, summed from their footprints, with the
/// same fitness as on a device that never failed, and the evaluator's
/// notices say how many fell back (a readback that failed used to fall
/// back without a word).
#[test]
#[cfg_attr(
    no_gpu_adapter,
    ignore = "no GPU adapter: no Vulkan driver was found when the tests were built (install mesa-vulkan-drivers for lavapipe, then touch build.rs; or set LOCSPACE_GPU_TESTS=1)"
)]
fn children_of_bases_on_a_lost_device_are_summed_and_counted() {
    let shared = common::gpu::open();
    let s = scene("u_shape", 32);
    let engine = gpu_engine(&shared, &s);
    let d_lim = Some(locspace::optimize::default_min_distance(&s));
    let space = Space::new(&s, PlacementMode::Inside).with_min_distance(d_lim);
    let mut rng = Rng::new(11);
    let genes = space.sample_placement(6, &mut rng).unwrap();
    let pos = |g: &[locspace::optimize::Gene]| g.iter().map(|g| g.pos()).collect::<Vec<_>>();
    let mut moved = |from: &[locspace::optimize::Gene]| {
        let mut g = from.to_vec();
        let i = rng.below(g.len());
        g[i] = space.mutate_spaced(&g, i, &mut rng).unwrap();
        g
    };
    let kid = moved(&genes);
    let grand: Vec<Vec<DVec2>> = (0..5).map(|_| pos(&moved(&kid))).collect();
    let fitness = |ev: &mut Evaluator, lose: bool| {
        let base = ev.evaluate(&pos(&genes)).unwrap();
        let child = ev.evaluate_batch(&[Job {
            positions: pos(&kid),
            base: Some(&base),
        }]);
        let child = child.unwrap().remove(0);
        let all: Vec<DVec2> = grand.iter().flatten().copied().collect();
        ev.prefetch(&all).unwrap();
        if lose {
            // The device is lost after the child was scored there, and the
            // evaluator told to score on the CPU (a lost device's next
            // call is refused by wgpu with a panic).
            ev.use_device(false).unwrap();
            shared.destroy();
        }
        let jobs: Vec<Job> = (grand.iter())
            .map(|g| Job {
                positions: g.clone(),
                base: Some(&child),
            })
            .collect();
        let out = ev.evaluate_batch(&jobs).unwrap();
        out.into_iter().map(|c| c.fitness).collect::<Vec<_>>()
    };
    let mut cpu = Evaluator::new(&engine, Objective::Cost, d_lim);
    cpu.use_device(false).unwrap();
    let want = fitness(&mut cpu, false);
    assert!(cpu.notices().is_empty(), "{:?}", cpu.notices());
    let mut dev = Evaluator::new(&engine, Objective::Cost, d_lim);
    dev.use_device(true).unwrap();
    let got = fitness(&mut dev, true);
    assert_eq!(got, want);
    assert_eq!(
        dev.device_evaluations, 1,
        "the child was scored on the device"
    );
    assert_eq!(dev.readback_fallbacks(), 5);
    let notices = dev.notices().join("\n");
    assert!(
        notices.contains("the counts of 5 children's bases could not be read back"),
        "{notices}"
    );
}
