//! The scale bench of the map issue: a synthetic 30 x 50 m warehouse map at
//! 0.05 m per pixel (620 x 1020 pixels: racks in rows with 3 m aisles,
//! pillars, rough wall faces, speckle noise, so its exact outline has
//! thousands of edges) with 100 landmarks on rack faces and walls, built at
//! the cell sizes given, with the engine's stage times and the process's
//! peak memory.
//!
//! ```text
//! cargo run --release --example map_scale                 # 0.05 m cells, CPU
//! cargo run --release --example map_scale -- 0.1          # 0.1 m cells
//! cargo run --release --example map_scale -- 0.1 --simplify 0.05
//! cargo run --release --example map_scale -- 0.05 --gpu   # the GPU path
//! cargo run --release --example map_scale -- --write DIR  # only write the map and scene
//! ```
//!
//! One build per process, so that the peak memory (VmHWM) is the build's.
//! The map is tests/all/common/scale_warehouse.rs, shared with the tests.

use locspace::{BackendChoice, Engine, Scene, SceneOverrides};
use std::path::PathBuf;
use std::time::Instant;

#[path = "../tests/all/common/scale_warehouse.rs"]
mod scale_warehouse;
use scale_warehouse::{H, W};

/// The scene's name, and the cells it is written with (the bench builds at
/// the cell size it is given).
const NAME: &str = "30 x 50 m warehouse (scale bench)";
const CELL: f64 = 0.05;

/// Peak resident memory of this process, MiB (Linux).
fn peak_mib() -> Option<f64> {
    let s = std::fs::read_to_string("/proc/self/status").ok()?;
    let line = s.lines().find(|l| l.starts_with("VmHWM:"))?;
    let kb: f64 = line.split_whitespace().nth(1)?.parse().ok()?;
    Some(kb / 1024.0)
}

fn main() -> Result<(), Box<dyn std::error::Error>> {
    let args: Vec<String> = std::env::args().skip(1).collect();
    let flag = |name: &str| args.iter().position(|a| a == name).map(|i| args.get(i + 1));
    let simplify = flag("--simplify")
        .flatten()
        .map(|s| s.parse::<f64>())
        .transpose()?;
    if let Some(dir) = flag("--write") {
        let dir = PathBuf::from(dir.ok_or("--write DIR")?);
        println!(
            "wrote {}",
            scale_warehouse::write(&dir, NAME, CELL, simplify)?.display()
        );
        return Ok(());
    }
    let cell: f64 = args
        .first()
        .filter(|a| !a.starts_with("--"))
        .map_or(Ok(0.05), |a| a.parse())?;
    let backend = if args.iter().any(|a| a == "--gpu") {
        BackendChoice::Gpu
    } else {
        BackendChoice::Cpu
    };
    let dir = std::env::temp_dir().join(format!("locspace-map-scale-{}", std::process::id()));
    let path = scale_warehouse::write(&dir, NAME, CELL, simplify)?;
    let t0 = Instant::now();
    let ov = SceneOverrides {
        cell_size: Some(cell),
        ..Default::default()
    };
    let scene = Scene::load(&path, &ov)?;
    let load_s = t0.elapsed().as_secs_f64();
    let engine = Engine::new(&scene, backend, None)?;
    let build = engine.build(&scene.landmark_positions(), None)?;
    let g = *engine.grid();
    let t = &build.timings;
    let m = &build.measures;
    println!(
        "map {W} x {H} px, {} edges; grid {} x {} x {} = {} voxels (cell {cell} m); {} landmarks; backend {}",
        engine.edge_count(),
        g.nx,
        g.ny,
        g.layers,
        g.voxels(),
        scene.landmarks.len(),
        engine.backend_name()
    );
    println!(
        "map read + outline {load_s:.3}s; engine: setup {:.3}s, visibility {:.3}s, layers {:.3}s, measures {:.3}s, total {:.3}s",
        t.setup, t.visibility, t.layers, t.measures, t.total
    );
    println!(
        "volume {:.2}% of W x 2pi, projected {}%, components {}, triangulation {:?}; peak memory {:.0} MiB",
        100.0 * m.volume_fraction,
        locspace::fmt::percent(m.projected_area_fraction, 2),
        locspace::fmt::or_dash(m.components, |c| c.to_string()),
        m.triangulation_quality.map(|q| (q * 1000.0).round() / 10.0),
        peak_mib().unwrap_or(f64::NAN)
    );
    // The layer and measure stages split into their parts (CPU).
    let refs: Vec<&[u32]> = build.footprints.iter().map(|f| f.as_slice()).collect();
    let t0 = Instant::now();
    let counts = locspace::layers::accumulate(&g, &refs, false)?;
    let t1 = Instant::now();
    let sets = locspace::layers::LandmarkSets::from_footprints(&g, &refs)?;
    let t2 = Instant::now();
    let loc = counts.localizable(scene.sensors.min_landmarks)?;
    let comps = locspace::measures::label_at_least(&g, &loc, 1);
    let t3 = Instant::now();
    let with_sets = locspace::layers::Layers {
        sets: Some(sets),
        ..counts
    };
    let q =
        locspace::measures::triangulation_quality(&with_sets, &loc, &scene.landmark_positions());
    let t4 = Instant::now();
    println!(
        "parts: counts {:.3}s, sets {:.3}s ({} distinct), localizable + components {:.3}s ({}), triangulation {:.3}s ({:?})",
        (t1 - t0).as_secs_f64(),
        (t2 - t1).as_secs_f64(),
        with_sets
            .sets
            .as_ref()
            .map_or(0, |s| s.to_table().map_or(0, |t| t.len())),
        (t3 - t2).as_secs_f64(),
        comps.count,
        (t4 - t3).as_secs_f64(),
        q.is_some()
    );
    std::fs::remove_dir_all(&dir)?;
    Ok(())
}
