//! How tight the construction for sensors mounted off the robot's centre
//! is (issue 38, item 1): for each scene given (default the two shipped
//! ones with offsets), the CPU's localizable volume against a Monte-Carlo
//! estimate of the continuous set (the independent pose test at random
//! poses, every opening alpha - theta_step as DESIGN.md 3's tightness
//! clause has it), and the same scene with its sensors moved to the
//! robot's centre, to show what the offsets change. With `--gpu`, the
//! GPU path's share of the CPU's localizable voxels and the voxels it
//! counts that the CPU does not (must be 0); needs an adapter (lavapipe
//! does).
//!
//! ```text
//! cargo run --release --example offset_tightness
//! cargo run --release --example offset_tightness -- --gpu scenes/agv_corner_scanners.toml
//! ```

use glam::DVec2;
use locspace::optimize::Rng;
use locspace::pose;
use locspace::{BackendChoice, Engine, Scene, SceneOverrides};

/// The continuous set's volume (units^2 rad) by `n` random poses.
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
        if !ws.contains(x) {
            continue;
        }
        inside += 1;
        let theta = r.range(0.0, std::f64::consts::TAU);
        hits += pose::localizable(ws, &narrow, &scene.landmarks, x, theta) as usize;
    }
    let p = hits as f64 / n as f64;
    let full = ws.area() * std::f64::consts::TAU;
    (p * full, (p * (1.0 - p) / n as f64).sqrt() * full)
}

fn main() -> Result<(), Box<dyn std::error::Error>> {
    let mut args: Vec<String> = std::env::args().skip(1).collect();
    let gpu = args.iter().any(|a| a == "--gpu");
    args.retain(|a| a != "--gpu");
    if args.is_empty() {
        args = vec![
            "scenes/agv_corner_scanners.toml".into(),
            "scenes/forklift_mast.toml".into(),
        ];
    }
    println!(
        "| scene | CPU volume | Monte-Carlo (alpha - step) | CPU / MC | at the centre: CPU volume | GPU / CPU voxels | GPU-only voxels |"
    );
    println!("|---|---|---|---|---|---|---|");
    for f in &args {
        let scene = Scene::load(std::path::Path::new(f), &SceneOverrides::default())?;
        let build = |s: &Scene, b: BackendChoice| -> Result<locspace::Build, locspace::Error> {
            Engine::new(s, b, None)?.build(&s.landmark_positions(), None)
        };
        let cpu = build(&scene, BackendChoice::Cpu)?;
        let (mc, sd) = monte_carlo(&scene, 40_000, 1);
        let mut centred = scene.clone();
        for h in &mut centred.sensors.list {
            h.offset = DVec2::ZERO;
        }
        let at_centre = build(&centred, BackendChoice::Cpu)?;
        let (mc_centre, _) = monte_carlo(&centred, 40_000, 2);
        let (share, extra) = if gpu {
            let g = build(&scene, BackendChoice::Gpu)?;
            let n = |v: &[u8]| v.iter().filter(|&&x| x != 0).count();
            let extra = (g.localizable.iter().zip(&cpu.localizable))
                .filter(|(g, c)| **g > **c)
                .count();
            (
                format!(
                    "{:.4}",
                    n(&g.localizable) as f64 / n(&cpu.localizable).max(1) as f64
                ),
                extra.to_string(),
            )
        } else {
            ("-".into(), "-".into())
        };
        println!(
            "| {} | {:.2} | {:.2} +- {:.2} | {:.3} | {:.2} ({:.3} of its MC) | {share} | {extra} |",
            scene.name,
            cpu.measures.volume,
            mc,
            sd,
            cpu.measures.volume / mc,
            at_centre.measures.volume,
            at_centre.measures.volume / mc_centre,
        );
    }
    Ok(())
}
