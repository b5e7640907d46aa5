//! How fast the live editor (`serve`, issue 39) answers one marker moved:
//! the 30 x 50 m warehouse map (tests/all/common/big_warehouse.rs) at
//! 0.1 m, 27 markers on rack faces and walls, the CPU path; each edit
//! moves one marker along its wall and is measured as `evaluate --json`
//! measures it ([`locspace::live::Live::set`]). Prints the percentiles of
//! the edits' times, and the time of a fresh evaluation for comparison.
//! For BENCHMARKS.md:
//!
//! ```text
//! cargo run --release --example live_edit -- [EDITS]
//! ```

#[path = "../tests/all/common/big_warehouse.rs"]
mod big_warehouse;

use glam::DVec2;
use locspace::live::Live;
use locspace::optimize::{Evaluator, Objective};
use locspace::{BackendChoice, Engine, Scene, SceneOverrides};
use std::time::Instant;

/// The 27 markers: the middle of both long faces of the 12 racks, and
/// three on the outer walls.
pub fn markers() -> Vec<DVec2> {
    let mut v = Vec::new();
    for r in 0..4 {
        let y = 3.0 + r as f64 * 4.5;
        for b in 0..3 {
            let x = 4.0 + b as f64 * 15.0 + 6.0;
            v.push(DVec2::new(x, y));
            v.push(DVec2::new(x, y + 1.0));
        }
    }
    v.extend([
        DVec2::new(0.2, 10.0),
        DVec2::new(49.8, 10.0),
        DVec2::new(25.0, 0.2),
    ]);
    v
}

fn main() -> Result<(), Box<dyn std::error::Error>> {
    let edits: usize = std::env::args().nth(1).map_or(Ok(200), |s| s.parse())?;
    let dir = tempfile_dir();
    let yaml = big_warehouse::write(&dir)?;
    let scene = Scene::from_map_yaml(&yaml, &SceneOverrides::default())?;
    let scene = scene.with_landmarks(&markers())?;
    let engine = Engine::new(&scene, BackendChoice::Cpu, None)?;
    let g = *engine.grid();
    println!(
        "grid {} x {} x {} ({} voxels), {} markers, {} rayon threads",
        g.nx,
        g.ny,
        g.layers,
        g.voxels(),
        scene.landmarks.len(),
        rayon::current_num_threads()
    );
    let d_lim = scene.optimize.min_distance;
    let mut pos = scene.landmark_positions();
    let t = Instant::now();
    let mut live = Live::new(&engine, d_lim)?;
    live.set(&pos)?;
    println!("first placement {:.1} ms", ms(t));
    let t = Instant::now();
    let mut ev = Evaluator::new(&engine, Objective::Cost, d_lim);
    let fresh = without_list(ev.measures(&pos)?);
    println!("a fresh evaluation (evaluate's) {:.1} ms", ms(t));
    assert_eq!(&fresh, live.measures(), "the live measures are evaluate's");
    let mut times = Vec::with_capacity(edits);
    let mut parts = [Vec::new(), Vec::new(), Vec::new()];
    let mut seed = 0x9e3779b97f4a7c15u64;
    for _ in 0..edits {
        seed = seed
            .wrapping_mul(6364136223846793005)
            .wrapping_add(1442695040888963407);
        // A rack marker (the first 24) slides up to 3 m along its face.
        let m = (seed >> 33) as usize % 24;
        let base = markers()[m];
        let dx = ((seed >> 11) % 6000) as f64 / 1000.0 - 3.0;
        pos[m] = scene
            .with_landmarks(&[base + DVec2::new(dx, 0.0)])?
            .landmarks[0]
            .pos;
        let t = Instant::now();
        let edit = live.set(&pos)?;
        times.push(ms(t));
        for (p, s) in parts.iter_mut().zip(edit.seconds) {
            p.push(s * 1e3);
        }
        assert!(edit.computed <= 1, "{edit:?}");
    }
    let fresh = without_list(ev.measures(&pos)?);
    assert_eq!(&fresh, live.measures(), "still evaluate's after the edits");
    times.sort_by(f64::total_cmp);
    let at = |q: f64| times[((times.len() - 1) as f64 * q).round() as usize];
    println!(
        "one marker moved, {edits} edits: median {:.1} ms, p95 {:.1} ms, max {:.1} ms",
        at(0.5),
        at(0.95),
        at(1.0)
    );
    for (p, what) in parts.iter_mut().zip(["footprint", "counts", "measures"]) {
        p.sort_by(f64::total_cmp);
        println!("  {what}: median {:.1} ms", p[p.len() / 2]);
    }
    let _ = std::fs::remove_dir_all(&dir);
    Ok(())
}

/// Measures as `evaluate --json` prints them: without the component list.
fn without_list(m: locspace::measures::Measures) -> locspace::measures::Measures {
    locspace::measures::Measures {
        component_list: Vec::new(),
        ..m
    }
}

fn ms(t: Instant) -> f64 {
    t.elapsed().as_secs_f64() * 1e3
}

fn tempfile_dir() -> std::path::PathBuf {
    std::env::temp_dir().join(format!("locspace-live-edit-{}", std::process::id()))
}
