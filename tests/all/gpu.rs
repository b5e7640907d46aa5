//! The GPU path against the CPU reference (DESIGN.md 3): footprints bracketed
//! cell by cell between the f64 path with twice the GPU margins (and, like
//! the GPU, without the exact contact tests that count cells along walls)
//! and the f64 path with its own tiny margins (both cut to the landmarks'
//! reach, like the GPU; a map with a short range among them), layers identical to `layers::accumulate`,
//! every counted voxel confirmed by the independent pose test, chunked runs
//! equal to unchunked ones, and clear errors for a missing adapter.
//!
//! Where the tests were built without any Vulkan driver these tests are
//! ignored, with that reason (build.rs, `no_gpu_adapter`); otherwise, and
//! always under CI (env CI set: CI installs lavapipe), a missing adapter is
//! a failure. A test's engines share one device (`common::gpu`), but for
//! the tests of the constructors themselves (adapter choice, direct and
//! staged readback). Lavapipe runs at its default thread count here (the library
//! never sets LP_NUM_THREADS, and the test harness gives no single-threaded
//! place to set it): these tests check correctness, not speed.

use crate::common;

use crate::common::{check_conservative, crowded, random_scene};
use locspace::gpu::MAX_MASK_LANDMARKS;
use locspace::gpu::{ChunkLimits, GpuEngine, SharedGpu};
use locspace::layers::accumulate;
use locspace::visibility::{Env, LandmarkGeom, LayerRange, Margins, footprints};
use locspace::{BackendChoice, Engine, Error, Scene, SceneOverrides};

/// A GPU engine for the scene, on the test's device; no adapter is
/// a failure (the test is ignored where the build found none:
/// `common::gpu_or_fail`).
fn gpu(dev: &SharedGpu, env: &Env) -> GpuEngine {
    common::gpu::engine(dev, env)
}

fn shipped_scenes() -> Vec<Scene> {
    let mut out = Vec::new();
    for entry in std::fs::read_dir(concat!(env!("CARGO_MANIFEST_DIR"), "/scenes")).unwrap() {
        let path = entry.unwrap().path();
        if path.extension().is_some_and(|e| e == "toml") {
            let ov = SceneOverrides {
                resolution: Some(96),
                ..Default::default()
            };
            out.push(Scene::load(&path, &ov).unwrap());
        }
    }
    assert!(!out.is_empty(), "no scene in scenes/");
    out
}

fn scenes() -> Vec<Scene> {
    let mut s: Vec<Scene> = (0..20).map(|seed| random_scene(seed, 64)).collect();
    s.extend(shipped_scenes());
    s
}

fn landmarks(env: &Env, scene: &Scene) -> Vec<LandmarkGeom> {
    scene
        .landmark_positions()
        .iter()
        .map(|&p| env.landmark(p))
        .collect()
}

/// Every layer of `inner` is in `outer`.
fn within(inner: u32, outer: u32, t: usize) -> bool {
    let (inner, outer) = (LayerRange::from_word(inner), LayerRange::from_word(outer));
    (0..inner.len()).all(|m| outer.contains((inner.k_lo() + m) % t, t))
}

/// (k_lo, len) of a footprint word, for messages.
fn unpacked(word: u32) -> (usize, usize) {
    let r = LayerRange::from_word(word);
    (r.k_lo(), r.len())
}

/// Checks the bracket on one scene; returns the voxels the lower bound and
/// the GPU count.
fn bracket(dev: &SharedGpu, scene: &Scene) -> (u64, u64) {
    let env = Env::new(scene).unwrap();
    let g = gpu(dev, &env);
    let lms = landmarks(&env, scene);
    let t = env.grid.layers;
    let lower = footprints(&env, &lms, &Margins::gpu(&env.grid).scaled(2.0));
    let upper = footprints(&env, &lms, &Margins::cpu(&env.grid));
    let got = g.footprints(&env, &lms).unwrap();
    assert_eq!(got.len(), lms.len());
    let (mut cells_lower, mut cells_gpu) = (0u64, 0u64);
    let cells = env.grid.cells();
    // The layers of a cell over every plane (several sensors, or sensors
    // mounted off the centre: disjoint ranges whose split into planes may
    // differ between paths that count different sets).
    let layers_of = |fp: &[u32], c: usize| -> Vec<usize> {
        (0..t)
            .filter(|&k| locspace::visibility::sensors::covers(fp, cells, c, k, t))
            .collect()
    };
    for b in 0..lms.len() {
        for c in 0..cells {
            if env.planes() == 1 {
                let (lo, gw, up) = (lower[b][c], got[b][c], upper[b][c]);
                assert!(
                    within(lo, gw, t) && within(gw, up, t),
                    "{}: landmark {b} at {:?}, cell (i {}, j {}): layers {:?} (CPU, 2x GPU margins) <= {:?} (GPU) <= {:?} (CPU) fails",
                    scene.origin,
                    lms[b].pos,
                    c / env.grid.nx,
                    c % env.grid.nx,
                    unpacked(lo),
                    unpacked(gw),
                    unpacked(up)
                );
                cells_lower += LayerRange::from_word(lo).len() as u64;
                cells_gpu += LayerRange::from_word(gw).len() as u64;
                continue;
            }
            let (lo, gw, up) = (
                layers_of(&lower[b], c),
                layers_of(&got[b], c),
                layers_of(&upper[b], c),
            );
            assert!(
                lo.iter().all(|k| gw.contains(k)) && gw.iter().all(|k| up.contains(k)),
                "{}: landmark {b} at {:?}, cell (i {}, j {}): layers {lo:?} (CPU, 2x GPU margins) <= {gw:?} (GPU) <= {up:?} (CPU) fails",
                scene.origin,
                lms[b].pos,
                c / env.grid.nx,
                c % env.grid.nx,
            );
            cells_lower += lo.len() as u64;
            cells_gpu += gw.len() as u64;
        }
    }
    (cells_lower, cells_gpu)
}

#[test]
#[cfg_attr(
    no_gpu_adapter,
    ignore = "no GPU adapter: no Vulkan driver was found when the tests were built (install mesa-vulkan-drivers for lavapipe, then touch build.rs; or set LOCSPACE_GPU_TESTS=1)"
)]
fn footprints_are_bracketed_by_the_cpu_ones() {
    let shared = common::gpu::open();
    let (mut cells_lower, mut cells_gpu, mut scenes_seen) = (0u64, 0u64, 0);
    for scene in scenes() {
        let (lo, g) = bracket(&shared, &scene);
        cells_lower += lo;
        cells_gpu += g;
        scenes_seen += 1;
    }
    // Not vacuous: the bracket had visible voxels to hold.
    assert!(scenes_seen >= 20);
    assert!(
        cells_lower > 100_000,
        "only {cells_lower} voxels seen by the lower bound"
    );
    assert!(cells_gpu >= cells_lower);
}

/// The range cut (`reach_window`, shadows beyond reach skipped) on a map
/// with a short range, where most shadows and cells are cut: the GPU stays
/// within the CPU bracket.
#[test]
#[cfg_attr(
    no_gpu_adapter,
    ignore = "no GPU adapter: no Vulkan driver was found when the tests were built (install mesa-vulkan-drivers for lavapipe, then touch build.rs; or set LOCSPACE_GPU_TESTS=1)"
)]
fn range_cut_footprints_are_bracketed_on_a_map() {
    let shared = common::gpu::open();
    let ov = SceneOverrides {
        cell_size: Some(0.1),
        range: Some(Some(2.5)),
        ..Default::default()
    };
    let path = concat!(env!("CARGO_MANIFEST_DIR"), "/scenes/warehouse.toml");
    let scene = Scene::load(std::path::Path::new(path), &ov).unwrap();
    let (lo, g) = bracket(&shared, &scene);
    assert!(
        lo > 10_000 && g >= lo,
        "{lo} voxels (lower bound), {g} (GPU)"
    );
}

#[test]
#[cfg_attr(
    no_gpu_adapter,
    ignore = "no GPU adapter: no Vulkan driver was found when the tests were built (install mesa-vulkan-drivers for lavapipe, then touch build.rs; or set LOCSPACE_GPU_TESTS=1)"
)]
fn gpu_layers_equal_cpu_accumulate_of_the_same_footprints() {
    let shared = common::gpu::open();
    for scene in scenes() {
        let env = Env::new(&scene).unwrap();
        let g = gpu(&shared, &env);
        let lms = landmarks(&env, &scene);
        let (fps, fused) = g.footprints_and_layers(&env, &lms, true).unwrap();
        let refs: Vec<&[u32]> = fps.iter().map(|f| f.as_slice()).collect();
        let cpu = accumulate(&env.grid, &refs, true).unwrap();
        assert_eq!(fused.counts, cpu.counts, "{}: counts (fused)", scene.origin);
        assert_eq!(fused.sets, cpu.sets, "{}: sets (fused)", scene.origin);
        let separate = g.layers(&env, &refs, true).unwrap();
        assert_eq!(separate, cpu, "{}: layers from footprints", scene.origin);
        let counts_only = g.layers(&env, &refs, false).unwrap();
        assert_eq!(
            counts_only.counts, cpu.counts,
            "{}: counts only",
            scene.origin
        );
        assert!(counts_only.sets.is_none());
        // The fused call's footprints are the separate call's.
        assert_eq!(fps, g.footprints(&env, &lms).unwrap(), "{}", scene.origin);
    }
}

/// The engine keeps its big buffers between calls (gpu::pool): calls of
/// growing and shrinking size on one engine, each reusing buffers a larger
/// or smaller call left with other contents, give what the CPU gives.
#[test]
#[cfg_attr(
    no_gpu_adapter,
    ignore = "no GPU adapter: no Vulkan driver was found when the tests were built (install mesa-vulkan-drivers for lavapipe, then touch build.rs; or set LOCSPACE_GPU_TESTS=1)"
)]
fn calls_of_other_sizes_on_one_engine_reuse_nothing_stale() {
    let shared = common::gpu::open();
    let scene = crowded(21, 48, 40);
    let env = Env::new(&scene).unwrap();
    let g = gpu(&shared, &env);
    let lms = landmarks(&env, &scene);
    for (round, n) in [40usize, 1, 25, 3, 40, 2].into_iter().enumerate() {
        let some = &lms[..n];
        let (fps, fused) = g.footprints_and_layers(&env, some, round % 2 == 0).unwrap();
        let refs: Vec<&[u32]> = fps.iter().map(|f| f.as_slice()).collect();
        let cpu = accumulate(&env.grid, &refs, round % 2 == 0).unwrap();
        assert_eq!(fused, cpu, "round {round}: {n} landmarks");
        assert_eq!(fps, g.footprints(&env, some).unwrap(), "round {round}");
    }
}

/// Calls on one engine from many threads at once (as the evaluator scores
/// from rayon's threads) all return, and each gives the one-thread answer:
/// a call's readbacks may be mapped by another thread's poll of the device
/// (this failed once in about 300 calls before every readback went through `map_read`, which waits for them).
#[test]
#[cfg_attr(
    no_gpu_adapter,
    ignore = "no GPU adapter: no Vulkan driver was found when the tests were built (install mesa-vulkan-drivers for lavapipe, then touch build.rs; or set LOCSPACE_GPU_TESTS=1)"
)]
fn concurrent_calls_on_one_engine_all_return_the_same_layers() {
    use rayon::prelude::*;
    let shared = common::gpu::open();
    let scene = crowded(23, 24, 6);
    let env = Env::new(&scene).unwrap();
    let g = gpu(&shared, &env);
    let lms = landmarks(&env, &scene);
    let (_, one) = g.footprints_and_layers(&env, &lms, false).unwrap();
    let answers: Vec<_> = (0..400)
        .into_par_iter()
        .map(|_| g.footprints_and_layers(&env, &lms, false).map(|(_, l)| l))
        .collect();
    for (i, a) in answers.into_iter().enumerate() {
        assert_eq!(
            a.unwrap_or_else(|e| panic!("call {i}: {e}")),
            one,
            "call {i}"
        );
    }
}

/// On a CPU adapter with Vulkan the outputs are mapped where the shaders
/// wrote them, one buffer per chunk; an engine told to stage copies them
/// out as on a real GPU. Both give the CPU's layers, whole and chunked, for
/// sets of one word (up to 32 landmarks), two words (33 to 64) and none
/// (beyond 64 the host makes them).
#[test]
#[cfg_attr(
    no_gpu_adapter,
    ignore = "no GPU adapter: no Vulkan driver was found when the tests were built (install mesa-vulkan-drivers for lavapipe, then touch build.rs; or set LOCSPACE_GPU_TESTS=1)"
)]
fn direct_and_staged_readbacks_give_the_cpu_layers() {
    // Rows of a multiple of 4 cells (the layer shader reads four footprint
    // words as one vec4) and not.
    let mut row_kinds = Vec::new();
    for resolution in [32, 34] {
        let scene = crowded(13, resolution, 70);
        let env = Env::new(&scene).unwrap();
        // Each on a device of its own (GpuEngine's constructors, not
        // common::gpu): the staged engine's device is opened without direct
        // mapping.
        let direct = common::gpu_or_fail(GpuEngine::new(&env, None));
        row_kinds.push(env.grid.nx.is_multiple_of(4));
        readbacks_give_the_cpu_layers(&scene, &env, &direct);
    }
    assert!(
        row_kinds.contains(&true) && row_kinds.contains(&false),
        "rows of both kinds: {row_kinds:?}"
    );
}

/// Direct and staged engines, whole and chunked, equal to the CPU for
/// landmark counts on each side of the set words' bounds (31/32: one word
/// or two; 63/64: counts from the sets' popcounts or from the device; 70:
/// sets on the host).
fn readbacks_give_the_cpu_layers(scene: &Scene, env: &Env, direct: &GpuEngine) {
    let staged = GpuEngine::with_staged_readback(env, None).unwrap();
    assert!(!staged.maps_outputs_directly());
    let a = direct.adapter();
    if a.device_type == "cpu" && a.backend.eq_ignore_ascii_case("vulkan") {
        assert!(
            direct.maps_outputs_directly(),
            "{a:?} offers direct mapping"
        );
    }
    let nx = env.grid.nx as u64;
    let tiny = ChunkLimits {
        binding: (nx + 1) * 8 * 3,
        max_workgroups: 3,
    };
    let chunked = GpuEngine::with_chunk_limits(env, None, tiny).unwrap();
    let lms = landmarks(env, scene);
    for n in [1, 20, 31, 32, 33, 63, 64, 70] {
        let some = &lms[..n];
        let (fps, fused) = direct.footprints_and_layers(env, some, true).unwrap();
        let refs: Vec<&[u32]> = fps.iter().map(|f| f.as_slice()).collect();
        let cpu = accumulate(&env.grid, &refs, true).unwrap();
        let deep = n.min(2) as u8;
        assert!(cpu.counts.contains(&deep), "{n}: nothing to compare");
        assert_eq!(fused, cpu, "{n} landmarks, direct, fused");
        for (name, g) in [("staged", &staged), ("chunked", &chunked)] {
            let (f, l) = g.footprints_and_layers(env, some, true).unwrap();
            assert_eq!(f, fps, "{n} landmarks, {name}: footprints");
            assert_eq!(l, cpu, "{n} landmarks, {name}, fused");
        }
        for g in [direct, &staged, &chunked] {
            assert_eq!(g.layers(env, &refs, true).unwrap(), cpu, "{n}");
            let counts = g.layers(env, &refs, false).unwrap();
            assert_eq!(counts.counts, cpu.counts, "{n} landmarks, counts only");
        }
    }
}

#[test]
#[cfg_attr(
    no_gpu_adapter,
    ignore = "no GPU adapter: no Vulkan driver was found when the tests were built (install mesa-vulkan-drivers for lavapipe, then touch build.rs; or set LOCSPACE_GPU_TESTS=1)"
)]
fn counts_saturate_at_255_like_the_cpu() {
    let shared = common::gpu::open();
    let scene = random_scene(3, 32);
    let env = Env::new(&scene).unwrap();
    let g = gpu(&shared, &env);
    let lms = landmarks(&env, &scene);
    let fps = g.footprints(&env, &lms).unwrap();
    // 300 copies of the widest footprint and one of each other: counts pass
    // 255; sets are kept (by the host beyond 64 landmarks).
    let widest = (0..fps.len())
        .max_by_key(|&b| {
            fps[b]
                .iter()
                .map(|&w| LayerRange::from_word(w).len())
                .sum::<usize>()
        })
        .unwrap();
    let mut refs: Vec<&[u32]> = vec![fps[widest].as_slice(); 300];
    refs.extend(fps.iter().map(|f| f.as_slice()));
    let cpu = accumulate(&env.grid, &refs, true).unwrap();
    assert_eq!(cpu.sets.as_ref().unwrap().words(), 5);
    assert!(
        cpu.counts.contains(&255),
        "the scene must saturate somewhere"
    );
    assert_eq!(g.layers(&env, &refs, true).unwrap(), cpu);
}

/// Random footprint words of every kind (empty, empty with a k_lo, whole
/// circle, wrapping and not) on a grid of 288 layers: the layer kernel's
/// slices of layers (more than one, the last one short), its batches of
/// landmarks (beyond 255), set bits in both halves of the 64-bit mask and
/// in the low word alone (`narrow_sets`, fewer than 32 landmarks, blocks of
/// 32 layers, the last one short), whole and cut into layer and landmark
/// groups, against the CPU.
#[test]
#[cfg_attr(
    no_gpu_adapter,
    ignore = "no GPU adapter: no Vulkan driver was found when the tests were built (install mesa-vulkan-drivers for lavapipe, then touch build.rs; or set LOCSPACE_GPU_TESTS=1)"
)]
fn synthetic_footprints_over_many_layers_equal_the_cpu() {
    let shared = common::gpu::open();
    let ov = SceneOverrides {
        resolution: Some(20),
        theta_step_deg: Some(1.25),
        ..Default::default()
    };
    let path = concat!(env!("CARGO_MANIFEST_DIR"), "/scenes/hexagon.toml");
    let scene = Scene::load(std::path::Path::new(path), &ov).unwrap();
    let env = Env::new(&scene).unwrap();
    let t = env.grid.layers;
    assert_eq!(t, 288);
    let whole = gpu(&shared, &env);
    let nx = env.grid.nx as u64;
    let tiny = ChunkLimits {
        binding: (nx + 1) * 8 * 3,
        max_workgroups: 3,
    };
    let chunked = common::gpu::chunked(&shared, &env, tiny);
    let mut s = 7u64;
    let mut rnd = |n: usize| {
        s = s
            .wrapping_mul(6364136223846793005)
            .wrapping_add(1442695040888963407);
        ((s >> 33) % n as u64) as usize
    };
    // Beyond the first 40 landmarks, every other cell is covered whole: its
    // voxels count past 255.
    let fps: Vec<Vec<u32>> = (0..300)
        .map(|b| {
            (0..env.grid.cells())
                .map(|c| match rnd(6) {
                    _ if b >= 40 && c % 2 == 0 => LayerRange::new(rnd(t), t).word(),
                    0 => 0,
                    1 => LayerRange::new(rnd(t), 0).word(),
                    2 => LayerRange::new(rnd(t), t).word(),
                    3 => LayerRange::new(rnd(t), 1 + rnd(3)).word(),
                    _ => LayerRange::new(rnd(t), 1 + rnd(t - 1)).word(),
                })
                .collect()
        })
        .collect();
    for n in [1, 20, 31, 40, 63, 300] {
        let refs: Vec<&[u32]> = fps[..n].iter().map(|f| f.as_slice()).collect();
        let cpu = accumulate(&env.grid, &refs, true).unwrap();
        if n > 255 {
            assert!(cpu.counts.contains(&255), "nothing saturates");
        }
        assert_eq!(
            whole.layers(&env, &refs, true).unwrap(),
            cpu,
            "{n} landmarks"
        );
        assert_eq!(
            chunked.layers(&env, &refs, true).unwrap(),
            cpu,
            "{n} landmarks, chunked"
        );
        let counts = whole.layers(&env, &refs, false).unwrap().counts;
        assert_eq!(counts, cpu.counts, "{n} landmarks, counts only");
    }
}

#[test]
#[cfg_attr(
    no_gpu_adapter,
    ignore = "no GPU adapter: no Vulkan driver was found when the tests were built (install mesa-vulkan-drivers for lavapipe, then touch build.rs; or set LOCSPACE_GPU_TESTS=1)"
)]
fn gpu_builds_are_conservative() {
    let shared = common::gpu::open();
    let mut checked = 0;
    for scene in scenes() {
        let engine = common::gpu::scene_engine(&shared, &scene);
        assert_eq!(engine.backend_name(), "gpu");
        let b = engine.build(&scene.landmark_positions(), None).unwrap();
        let (fails, c) = check_conservative(&scene, &b.layers, 3000, 11);
        assert_eq!(
            fails, 0,
            "{}: {fails} of {c} sampled poses fail",
            scene.origin
        );
        checked += c;
    }
    assert!(checked > 30_000, "only {checked} poses checked");
}

/// `Engine::build` on the GPU path makes the footprints and the layers in
/// one submission (`GpuEngine::footprints_and_layers`): they are what the
/// engine's separate calls give (footprints, then the layers of those),
/// sets beyond 64 landmarks included, timed as one stage; and the build
/// carries the engine's grid and free cells.
#[test]
#[cfg_attr(
    no_gpu_adapter,
    ignore = "no GPU adapter: no Vulkan driver was found when the tests were built (install mesa-vulkan-drivers for lavapipe, then touch build.rs; or set LOCSPACE_GPU_TESTS=1)"
)]
fn gpu_builds_in_one_submission_equal_the_separate_calls() {
    let shared = common::gpu::open();
    let mut all = shipped_scenes();
    all.push(crowded(21, 48, 70));
    for scene in all {
        let engine = common::gpu::scene_engine(&shared, &scene);
        let pos = scene.landmark_positions();
        let b = engine.build(&pos, None).unwrap();
        let fps = engine.footprints(&engine.landmarks(&pos)).unwrap();
        assert_eq!(b.footprints, fps, "{}: footprints", scene.origin);
        let refs: Vec<&[u32]> = fps.iter().map(|f| f.as_slice()).collect();
        let separate = engine.layers(&refs, true).unwrap();
        assert_eq!(b.layers, separate, "{}: layers", scene.origin);
        assert_eq!(b.timings.layers, 0.0, "{}", scene.origin);
        assert_eq!(b.grid, *engine.grid(), "{}", scene.origin);
        assert_eq!(b.free, engine.free(), "{}", scene.origin);
    }
}

#[test]
#[cfg_attr(
    no_gpu_adapter,
    ignore = "no GPU adapter: no Vulkan driver was found when the tests were built (install mesa-vulkan-drivers for lavapipe, then touch build.rs; or set LOCSPACE_GPU_TESTS=1)"
)]
fn chunked_runs_equal_unchunked_ones() {
    let shared = common::gpu::open();
    for (seed, n) in [(5, 12), (8, 70)] {
        let scene = crowded(seed, 40, n);
        let env = Env::new(&scene).unwrap();
        let whole = gpu(&shared, &env);
        let nx = env.grid.nx as u64;
        // Bands of 3 rows, landmark groups of 2, one layer per group, and 3
        // workgroups per dispatch: every loop of the plan runs many times.
        let tiny = ChunkLimits {
            binding: (nx + 1) * 8 * 3,
            max_workgroups: 3,
        };
        // Below one row of sets: free-cell pages of a few rows, single-row
        // bands, one landmark per group.
        let tinier = ChunkLimits {
            binding: 200,
            max_workgroups: 1,
        };
        let chunked = common::gpu::chunked(&shared, &env, tiny);
        let paged = common::gpu::chunked(&shared, &env, tinier);
        let lms = landmarks(&env, &scene);
        let (fa, la) = whole.footprints_and_layers(&env, &lms, true).unwrap();
        let (fb, lb) = chunked.footprints_and_layers(&env, &lms, true).unwrap();
        assert_eq!(fa, fb, "footprints, {n} landmarks");
        assert_eq!(la, lb, "layers, {n} landmarks");
        let (fc, lc) = paged.footprints_and_layers(&env, &lms, true).unwrap();
        assert_eq!(fa, fc, "footprints, {n} landmarks, paged");
        assert_eq!(la, lc, "layers, {n} landmarks, paged");
        let refs: Vec<&[u32]> = fa.iter().map(|f| f.as_slice()).collect();
        // Sets beyond 64 landmarks too, equal to the CPU path's for the same
        // footprints (the device computes them up to MAX_MASK_LANDMARKS).
        let cpu = accumulate(&env.grid, &refs, true).unwrap();
        assert_eq!(la.sets, cpu.sets, "sets, {n} landmarks");
        assert_eq!(
            la.sets.as_ref().unwrap().words(),
            n.div_ceil(MAX_MASK_LANDMARKS)
        );
        assert_eq!(chunked.layers(&env, &refs, true).unwrap(), la);
        assert_eq!(
            chunked.layers(&env, &refs, false).unwrap().counts,
            la.counts
        );
        assert!(la.counts.iter().any(|&c| c > 1), "nothing to compare");
    }
}

#[test]
#[cfg_attr(
    no_gpu_adapter,
    ignore = "no GPU adapter: no Vulkan driver was found when the tests were built (install mesa-vulkan-drivers for lavapipe, then touch build.rs; or set LOCSPACE_GPU_TESTS=1)"
)]
fn unknown_adapter_name_is_a_clear_error() {
    let list = locspace::gpu::list_adapters();
    assert!(!list.is_empty(), "no adapter at all");
    let scene = random_scene(1, 16);
    let env = Env::new(&scene).unwrap();
    match GpuEngine::new(&env, Some("no-such-adapter")) {
        Err(Error::NoAdapter(m)) => {
            assert!(m.contains("no-such-adapter"), "{m}");
            for a in &list {
                assert!(m.contains(&a.name), "{m} does not list {}", a.name);
            }
        }
        Err(e) => panic!("wrong error: {e}"),
        Ok(_) => panic!("an adapter named no-such-adapter was found"),
    }
    match Engine::new(&scene, BackendChoice::Gpu, Some("no-such-adapter")) {
        Err(Error::NoAdapter(_)) => {}
        Err(e) => panic!("wrong error: {e}"),
        Ok(_) => panic!("--backend gpu --adapter no-such-adapter succeeded"),
    }
    assert!(matches!(
        locspace::gpu::auto_adapter(Some("no-such-adapter")),
        Err(Error::NoAdapter(_))
    ));
    // A substring of a real name, in another case, finds it.
    let name = list[0].name.to_uppercase();
    let part = &name[..name.len().min(4)];
    let g = GpuEngine::new(&env, Some(part)).unwrap();
    assert!(g.adapter().name.to_uppercase().contains(part));
}

#[test]
#[cfg_attr(
    no_gpu_adapter,
    ignore = "no GPU adapter: no Vulkan driver was found when the tests were built (install mesa-vulkan-drivers for lavapipe, then touch build.rs; or set LOCSPACE_GPU_TESTS=1)"
)]
fn device_atan2_is_within_1e6_rad() {
    let shared = common::gpu::open();
    let scene = random_scene(1, 16);
    let env = Env::new(&scene).unwrap();
    let g = gpu(&shared, &env);
    let mut pts = Vec::new();
    for k in 0..50_000 {
        let a = k as f64 / 50_000.0 * std::f64::consts::TAU - std::f64::consts::PI;
        for r in [3e-4, 1.0, 700.0] {
            pts.push(((r * a.sin()) as f32, (r * a.cos()) as f32));
        }
    }
    let got = g.atan2_probe(&pts).unwrap();
    let mut worst = 0.0f64;
    for (&(y, x), &a) in pts.iter().zip(&got) {
        let mut d = (a as f64 - (y as f64).atan2(x as f64)).abs();
        if d > std::f64::consts::PI {
            d = std::f64::consts::TAU - d;
        }
        worst = worst.max(d);
    }
    assert!(worst < 1e-6, "device atan2 error {worst:e} rad");
    // The device computes what the CPU replica computes, give or take
    // contraction into fma.
    let close = pts
        .iter()
        .zip(&got)
        .filter(|(p, a)| (locspace::gpu::atan2p_f32(p.0, p.1) - **a).abs() <= 4e-7)
        .count();
    assert_eq!(close, pts.len());
}

/// The GPU path is as tight as the CPU's (issue 32): with the host's sight
/// bits (`visibility::sight`: the CPU's shadows and exact contacts) it
/// never counts a voxel localizable that the CPU does not, and keeps at
/// least 99.5% of the CPU's localizable voxels on every shipped scene at
/// 37 cells and on random scenes (with and without sensors of their own).
/// The f32 shadows of before (`with_device_shadows`) kept less: printed.
#[test]
#[cfg_attr(
    no_gpu_adapter,
    ignore = "no GPU adapter: no Vulkan driver was found when the tests were built (install mesa-vulkan-drivers for lavapipe, then touch build.rs; or set LOCSPACE_GPU_TESTS=1)"
)]
fn gpu_keeps_the_cpus_localizable_voxels() {
    let shared = common::gpu::open();
    let mut scenes: Vec<Scene> = common::shipped_scenes_at(37)
        .into_iter()
        .map(|(_, s)| s)
        .collect();
    scenes.extend((0..12).map(|seed| random_scene(seed, 48)));
    scenes.extend((0..6).map(|seed| common::random_sensors_scene(seed, 48)));
    let mut compared = 0;
    for scene in &scenes {
        let env = Env::new(scene).unwrap();
        let lms = landmarks(&env, scene);
        let l = scene.sensors.min_landmarks;
        let localizable = |fps: &[Vec<u32>]| {
            let refs: Vec<&[u32]> = fps.iter().map(|f| f.as_slice()).collect();
            let layers = accumulate(&env.grid, &refs, false).unwrap();
            layers.localizable(l).unwrap()
        };
        let cpu = localizable(&footprints(&env, &lms, &Margins::cpu(&env.grid)));
        let gpu_fps = gpu(&shared, &env).footprints(&env, &lms).unwrap();
        let got = localizable(&gpu_fps);
        let before = common::gpu_or_fail(shared.with_device_shadows(&env));
        let old = localizable(&before.footprints(&env, &lms).unwrap());
        let gained = (got.iter().zip(&cpu)).filter(|(g, c)| **g > **c).count();
        assert_eq!(
            gained, 0,
            "{}: {gained} voxels the CPU does not count",
            scene.origin
        );
        let n = |v: &[u8]| v.iter().filter(|&&x| x != 0).count();
        let (c, g, o) = (n(&cpu), n(&got), n(&old));
        eprintln!(
            "{}: CPU {c} localizable voxels, GPU {g} ({:.4}), GPU with device shadows {o} ({:.4})",
            scene.origin,
            g as f64 / c.max(1) as f64,
            o as f64 / c.max(1) as f64
        );
        if c > 0 {
            assert!(
                g as f64 >= 0.995 * c as f64,
                "{}: the GPU keeps {g} of the CPU's {c} localizable voxels",
                scene.origin
            );
            compared += 1;
        }
    }
    assert!(
        compared >= 15,
        "only {compared} scenes with localizable voxels"
    );
}
