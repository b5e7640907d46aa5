//! Engine benches, per stage and end to end, CPU and GPU side by side in one
//! run, on benches/office.toml (24 x 24 room, 16 pillars = 100 edges, 20
//! landmarks) at 256 x 256 and 512 x 512 cells x 72 layers. The brute-force
//! visibility (every cell-landmark hull against every edge) is timed for one
//! landmark; BENCHMARKS.md scales it to 20.
//!
//! `cargo bench --bench engine [-- NAME]`; set LOCSPACE_BENCH_QUICK=1 (or
//! pass `--quick`) for a short run. The cases of a grid run side by side,
//! rounds alternating; each prints its minimum and median (benches/harness).

mod harness;

use locspace::layers::accumulate;
use locspace::measures::{label, label_at_least, measure};
use locspace::visibility::brute::footprint_brute;
use locspace::visibility::{Env, Margins, footprint, footprints};
use locspace::{BackendChoice, Engine, Scene, SceneOverrides};
use std::hint::black_box;
use std::path::Path;

fn scene(res: u32) -> Scene {
    let ov = SceneOverrides {
        resolution: Some(res),
        ..Default::default()
    };
    Scene::load(
        Path::new(concat!(env!("CARGO_MANIFEST_DIR"), "/benches/office.toml")),
        &ov,
    )
    .unwrap()
}

fn main() {
    let c = harness::Bench::from_args();
    for res in [256u32, 512] {
        let s = scene(res);
        let pos = s.landmark_positions();
        let cpu = Engine::new(&s, BackendChoice::Cpu, None).unwrap();
        let gpu = match Engine::new(&s, BackendChoice::Gpu, None) {
            Ok(e) => Some(e),
            Err(e) => {
                eprintln!("GPU benches skipped: {e}");
                None
            }
        };
        let env = &Env::new(&s).unwrap();
        let m = Margins::cpu(&env.grid);
        let lms = cpu.landmarks(&pos);
        let fps = footprints(env, &lms, &m);
        let refs: Vec<&[u32]> = fps.iter().map(|f| f.as_slice()).collect();
        let layers = accumulate(&env.grid, &refs, true).unwrap();
        let loc = layers.localizable(s.sensors.min_landmarks).unwrap();

        let glms = gpu.as_ref().map(|gpu| gpu.landmarks(&pos));

        let mut g = c.group(format!("office_{res}"));
        g.bench("setup_free_cells_cpu", || {
            black_box(Env::new(&s).unwrap());
        });
        g.bench("visibility_cpu_20", || {
            black_box(footprints(env, &lms, &m));
        });
        g.bench("visibility_cpu_1", || {
            black_box(footprint(env, &lms[0], &m));
        });
        g.bench("visibility_brute_cpu_1", || {
            black_box(footprint_brute(env, &lms[0], &m));
        });
        g.bench("layers_cpu", || {
            black_box(accumulate(&env.grid, &refs, true).unwrap());
        });
        g.bench("components_cpu", || {
            black_box(label(&env.grid, |x| loc[x] != 0).count);
        });
        g.bench("components_bytes_cpu", || {
            black_box(label_at_least(&env.grid, &loc, 1).count);
        });
        g.bench("measures_cpu", || {
            black_box(measure(&layers, &loc, env.area(), &pos, None, 0.0).0.cost);
        });
        g.bench("end_to_end_cpu", || {
            black_box(cpu.build(&pos, None).unwrap().measures.cost);
        });
        if let (Some(gpu), Some(glms)) = (&gpu, &glms) {
            g.bench("visibility_gpu_20", || {
                black_box(gpu.footprints(glms).unwrap());
            });
            g.bench("layers_gpu", || {
                black_box(gpu.layers(&refs, true).unwrap());
            });
            g.bench("end_to_end_gpu", || {
                black_box(gpu.build(&pos, None).unwrap().measures.cost);
            });
        }
        g.finish();
    }
}
