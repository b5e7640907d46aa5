//! How tight the GPU path is (issue 32): for every shipped scene at the
//! resolutions given (default 256 and 37 cells), the CPU's localizable
//! voxels, the GPU's with the host's sight bits (the default,
//! `visibility::sight`) and with the device's f32 shadows of before
//! (`GpuEngine::with_device_shadows`), each as a share of the CPU's, and
//! the voxels the GPU counts that the CPU does not (must be 0). Needs a GPU
//! adapter (lavapipe does).
//!
//! ```text
//! cargo run --release --example gpu_tightness            # 256 and 37 cells
//! cargo run --release --example gpu_tightness -- 96      # 96 cells
//! ```

use locspace::gpu::GpuEngine;
use locspace::layers::accumulate;
use locspace::visibility::{Env, Margins, footprints};
use locspace::{Scene, SceneOverrides};

fn main() -> Result<(), Box<dyn std::error::Error>> {
    let mut res: Vec<u32> = std::env::args()
        .skip(1)
        .map(|a| a.parse())
        .collect::<Result<_, _>>()?;
    if res.is_empty() {
        res = vec![256, 37];
    }
    let dir = concat!(env!("CARGO_MANIFEST_DIR"), "/scenes");
    let mut files: Vec<_> = std::fs::read_dir(dir)?
        .map(|e| e.map(|e| e.path()))
        .collect::<Result<_, _>>()?;
    files.retain(|p| p.extension().is_some_and(|e| e == "toml"));
    files.sort();
    println!(
        "| scene | cells | CPU localizable voxels | GPU (host sight) | GPU (device shadows, before) | GPU-only voxels |"
    );
    println!("|---|---|---|---|---|---|");
    for &r in &res {
        for f in &files {
            let ov = SceneOverrides {
                resolution: Some(r),
                ..Default::default()
            };
            let scene = Scene::load(f, &ov)?;
            let env = Env::new(&scene)?;
            let lms = env.landmarks(&scene.landmark_positions());
            let l = scene.sensors.min_landmarks;
            let loc = |fps: &[Vec<u32>]| -> Result<Vec<u8>, locspace::Error> {
                let refs: Vec<&[u32]> = fps.iter().map(|f| f.as_slice()).collect();
                accumulate(&env.grid, &refs, false)?.localizable(l)
            };
            let cpu = loc(&footprints(&env, &lms, &Margins::cpu(&env.grid)))?;
            let now = loc(&GpuEngine::new(&env, None)?.footprints(&env, &lms)?)?;
            let old = loc(&GpuEngine::with_device_shadows(&env, None)?.footprints(&env, &lms)?)?;
            let n = |v: &[u8]| v.iter().filter(|&&x| x != 0).count();
            let extra = now.iter().zip(&cpu).filter(|(g, c)| **g > **c).count()
                + old.iter().zip(&cpu).filter(|(g, c)| **g > **c).count();
            let c = n(&cpu).max(1) as f64;
            let name = f
                .file_stem()
                .map(|s| s.to_string_lossy())
                .unwrap_or_default();
            println!(
                "| {name} | {r} | {} | {:.4} | {:.4} | {extra} |",
                n(&cpu),
                n(&now) as f64 / c,
                n(&old) as f64 / c
            );
        }
    }
    Ok(())
}
