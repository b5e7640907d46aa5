//! Connected components on the device (shaders/components.wgsl) against the
//! CPU's run-based union-find (`measures::label_at_least`): the same number
//! of components, of components of at least a size, and of voxels, on
//! random volumes of many shapes and densities (one layer, two layers, the
//! theta wrap, single rows and columns) and on every shipped scene. Ignored
//! where the tests were built without a GPU driver, except under CI (as gpu.rs).

use crate::common;

use locspace::gpu::{ComponentCounts, GpuEngine, SharedGpu};
use locspace::grid::Grid;
use locspace::measures::{counted_components, label_at_least, min_voxels};
use locspace::optimize::Rng;
use locspace::visibility::Env;
use locspace::{BackendChoice, Engine, Scene, SceneOverrides};

/// An engine on the test's device (`common::gpu`).
fn gpu(dev: &SharedGpu, env: &Env) -> GpuEngine {
    common::gpu::engine(dev, env)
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

#[test]
#[cfg_attr(
    no_gpu_adapter,
    ignore = "no GPU adapter: no Vulkan driver was found when the tests were built (install mesa-vulkan-drivers for lavapipe, then touch build.rs; or set LOCSPACE_GPU_TESTS=1)"
)]
fn device_components_equal_the_cpus_on_random_volumes() {
    let shared = common::gpu::open();
    let s = Scene::default_scene(&SceneOverrides {
        resolution: Some(16),
        ..Default::default()
    })
    .unwrap();
    let env = Env::new(&s).unwrap();
    let g = gpu(&shared, &env);
    let mut rng = Rng::new(7);
    let mut nonempty = 0;
    for case in 0..120 {
        let nx = 1 + rng.below(40);
        let ny = 1 + rng.below(30);
        let layers = [1, 2, 3, 8, 36][rng.below(5)];
        let grid = Grid {
            origin: glam::DVec2::ZERO,
            h: 1.0,
            nx,
            ny,
            layers,
            step: std::f64::consts::TAU / layers as f64,
        };
        // Densities around the percolation threshold make long, branching
        // components; the blocks make big ones with holes.
        let p = [0.1, 0.25, 0.3, 0.35, 0.5, 0.8][rng.below(6)];
        let counts: Vec<u8> = (0..grid.voxels())
            .map(|v| {
                let block = (v / nx / 4 + v % nx / 4).is_multiple_of(3);
                if rng.chance(p) || (block && rng.chance(0.9)) {
                    2 + rng.below(3) as u8
                } else {
                    rng.below(2) as u8
                }
            })
            .collect();
        let l = 1 + rng.below(3) as u8;
        let min = rng.below(20) as u64;
        let want = cpu_counts(&grid, &counts, l, min);
        let got = g.component_counts(&grid, &counts, l, min).unwrap();
        assert_eq!(
            got, want,
            "case {case}: {nx} x {ny} x {layers}, p {p}, l {l}, min {min}"
        );
        nonempty += (want.components > 1) as usize;
    }
    assert!(
        nonempty > 60,
        "only {nonempty} cases with several components"
    );
}

#[test]
#[cfg_attr(
    no_gpu_adapter,
    ignore = "no GPU adapter: no Vulkan driver was found when the tests were built (install mesa-vulkan-drivers for lavapipe, then touch build.rs; or set LOCSPACE_GPU_TESTS=1)"
)]
fn device_components_equal_the_cpus_on_the_shipped_scenes() {
    let shared = common::gpu::open();
    // warehouse.toml is the sample map (scenes/maps/) with its landmarks.
    for (f, s) in common::shipped_scenes_at(96) {
        let engine = Engine::new(&s, BackendChoice::Cpu, None).unwrap();
        let g = gpu(&shared, &Env::new(&s).unwrap());
        let b = engine.build(&s.landmark_positions(), None).unwrap();
        let grid = *engine.grid();
        let l = s.sensors.min_landmarks.min(255) as u8;
        let min = min_voxels(&grid, engine.min_component);
        let got = g.component_counts(&grid, &b.layers.counts, l, min).unwrap();
        assert_eq!(
            Some(got.components),
            b.measures.components,
            "{}",
            f.display()
        );
        assert_eq!(
            got.counted,
            counted_components(&grid, &b.components.voxels, engine.min_component),
            "{}",
            f.display()
        );
        assert_eq!(
            Some(got.counted),
            b.measures.components_counted,
            "{}",
            f.display()
        );
        assert_eq!(
            got.voxels,
            b.components.voxels.iter().sum::<u64>(),
            "{}",
            f.display()
        );
    }
}
