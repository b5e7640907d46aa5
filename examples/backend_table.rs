//! CPU and GPU paths side by side, for a machine with a real GPU (issue
//! 12's prepared script; `scripts/device_bench.sh` builds and runs it):
//!
//! - the engine end to end (footprints, layers with sets, localizable set,
//!   measures with components) on benches/office.toml at 512 and 1024 cells
//!   a side x 72 layers, with its own 20 landmarks and with 64 (the 20 and
//!   44 more sampled inside W, seed 1);
//! - fitness evaluations per second of a population of 256 children (one
//!   landmark of a 20-landmark placement moved each to a new position, so
//!   that 256 footprints are computed per batch, in one call to the
//!   backend) at 128 cells, through `optimize::Evaluator` (cost objective):
//!   on the GPU engine twice, the device computing the footprints with the
//!   counts and components on the CPU, then everything on the device
//!   (`Evaluator::use_device`, what the evaluator does by default on a
//!   hardware GPU);
//! - the same population on the device (`GpuEngine::score_children`: each
//!   child's counts derived from its base's on the device, its components
//!   there too, one submission, three words a child read back), against
//!   the CPU `Evaluator`; and both without the footprints (the counts and
//!   components of 256 children alone: `layers::derive_counts` +
//!   `measures::label_at_least` in parallel against `score_children`).
//!
//! Each figure is the median of `--reps` runs after one warm-up run, both
//! paths in the same process. Prints a markdown table (and writes it to
//! `--out FILE` when given), with the adapter and the CPU threads; each
//! row goes to stderr as soon as it is measured. On lavapipe (2 cores)
//! `--quick` takes more than 10 minutes.
//!
//! `cargo run --release --example backend_table -- [--reps N] [--out FILE]
//! [--quick] [--fitness-only]` (`--quick`: 256 and 512 cells, for a
//! software adapter; `--fitness-only`: the fitness rows alone).

use glam::DVec2;
use locspace::gpu::ChildJob;
use locspace::optimize::{Evaluator, Job, Objective, PlacementMode, Rng, Space};
use locspace::{BackendChoice, Engine, Scene, SceneOverrides};
use rayon::prelude::*;
use std::time::Instant;

fn office(res: u32) -> Scene {
    let path = std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("benches/office.toml");
    Scene::load(
        &path,
        &SceneOverrides {
            resolution: Some(res),
            ..Default::default()
        },
    )
    .expect("benches/office.toml")
}

/// Adds a line of the table, and shows it on stderr as soon as it is
/// measured (a full run takes minutes, tens of them on lavapipe).
fn row(out: &mut Vec<String>, line: String) {
    eprintln!("{line}");
    out.push(line);
}

fn median(mut v: Vec<f64>) -> f64 {
    v.sort_by(f64::total_cmp);
    v[v.len() / 2]
}

/// Median seconds of one end-to-end build.
fn build_seconds(engine: &Engine, pos: &[DVec2], reps: usize) -> Result<f64, String> {
    engine.build(pos, None).map_err(|e| e.to_string())?;
    let mut t = Vec::new();
    for _ in 0..reps {
        let t0 = Instant::now();
        std::hint::black_box(engine.build(pos, None).map_err(|e| e.to_string())?);
        t.push(t0.elapsed().as_secs_f64());
    }
    Ok(median(t))
}

/// Evaluations per second of 256 children of one base, scored on the
/// device (`device`: `Evaluator::use_device`) or on the CPU.
fn fitness_rate(engine: &Engine, s: &Scene, reps: usize, device: bool) -> Result<f64, String> {
    let space = Space::new(s, PlacementMode::Inside);
    let mut rng = Rng::new(1);
    let genes = space
        .sample_placement(20, &mut rng)
        .map_err(|e| e.to_string())?;
    let pos: Vec<DVec2> = genes.iter().map(|g| g.pos()).collect();
    let mut ev = Evaluator::new(engine, Objective::Cost, s.optimize.min_distance);
    ev.use_device(device).map_err(|e| e.to_string())?;
    let base = ev.evaluate(&pos).map_err(|e| e.to_string())?;
    let mut rates = Vec::new();
    for rep in 0..=reps {
        let jobs: Vec<Job> = (0..256)
            .map(|_| {
                let mut p = pos.clone();
                if let Ok(g) = space.sample(&mut rng) {
                    p[rng.below(20)] = g.pos();
                }
                Job {
                    positions: p,
                    base: Some(&base),
                }
            })
            .collect();
        let t0 = Instant::now();
        let scored = ev.evaluate_batch(&jobs).map_err(|e| e.to_string())?;
        let dt = t0.elapsed().as_secs_f64();
        drop(scored);
        if rep > 0 {
            rates.push(256.0 / dt);
        }
    }
    if let Some(n) = ev.notices().first() {
        return Err(n.clone());
    }
    Ok(median(rates))
}

/// The 20-landmark base of the fitness rows and 256 moves of one landmark
/// per repetition (the same draws as [`fitness_rate`]).
struct Population {
    pos: Vec<DVec2>,
    /// Per repetition, (landmark moved, where to) of each child.
    moves: Vec<Vec<(usize, DVec2)>>,
}

fn population(s: &Scene, reps: usize) -> Result<Population, String> {
    let space = Space::new(s, PlacementMode::Inside);
    let mut rng = Rng::new(1);
    let genes = space
        .sample_placement(20, &mut rng)
        .map_err(|e| e.to_string())?;
    let pos: Vec<DVec2> = genes.iter().map(|g| g.pos()).collect();
    let moves = (0..=reps)
        .map(|_| {
            (0..256)
                .filter_map(|_| {
                    let g = space.sample(&mut rng).ok()?;
                    Some((rng.below(20), g.pos()))
                })
                .collect()
        })
        .collect();
    Ok(Population { pos, moves })
}

/// Evaluations per second of 256 children on the device
/// (`GpuEngine::score_children`), with the children's footprints computed
/// by the engine in the timed part (`with_footprints`) or before it.
fn device_fitness_rate(
    engine: &Engine,
    s: &Scene,
    reps: usize,
    with_footprints: bool,
) -> Result<f64, String> {
    let e = |e: locspace::Error| e.to_string();
    let dev = engine.gpu().ok_or("no device")?;
    let grid = *engine.grid();
    let p = population(s, reps)?;
    let fps0 = engine.footprints(&engine.landmarks(&p.pos)).map_err(e)?;
    let mut counts = vec![0u8; grid.voxels()];
    for f in &fps0 {
        locspace::layers::add_footprint(&grid, &mut counts, f, 1);
    }
    let base = dev.upload_counts(&grid, &counts).map_err(e)?;
    let l = s.sensors.min_landmarks.min(255) as u8;
    let min = locspace::measures::min_voxels(&grid, engine.min_component);
    let mut rates = Vec::new();
    for (rep, moves) in p.moves.iter().enumerate() {
        let to: Vec<DVec2> = moves.iter().map(|m| m.1).collect();
        let footprints = || engine.footprints(&engine.landmarks(&to)).map_err(e);
        let (fps, t0) = if with_footprints {
            let t0 = Instant::now();
            (footprints()?, t0)
        } else {
            let f = footprints()?;
            (f, Instant::now())
        };
        let jobs: Vec<ChildJob> = (moves.iter().zip(&fps))
            .map(|(&(i, _), f)| ChildJob {
                base: &base,
                removed: vec![fps0[i].as_slice()],
                added: vec![f.as_slice()],
            })
            .collect();
        let scored = dev.score_children(&grid, &jobs, l, min).map_err(e)?;
        let dt = t0.elapsed().as_secs_f64();
        for (d, _) in scored {
            dev.recycle_counts(d);
        }
        if rep > 0 {
            rates.push(moves.len() as f64 / dt);
        }
    }
    Ok(median(rates))
}

/// [`device_fitness_rate`] without footprints on the CPU: 256 children's
/// counts (`layers::derive_counts`) and components
/// (`measures::label_at_least`) in parallel, footprints computed before.
fn cpu_counts_rate(engine: &Engine, s: &Scene, reps: usize) -> Result<f64, String> {
    let e = |e: locspace::Error| e.to_string();
    let grid = *engine.grid();
    let p = population(s, reps)?;
    let fps0 = engine.footprints(&engine.landmarks(&p.pos)).map_err(e)?;
    let mut base = vec![0u8; grid.voxels()];
    for f in &fps0 {
        locspace::layers::add_footprint(&grid, &mut base, f, 1);
    }
    let l = s.sensors.min_landmarks.min(255) as u8;
    let mut rates = Vec::new();
    for (rep, moves) in p.moves.iter().enumerate() {
        let to: Vec<DVec2> = moves.iter().map(|m| m.1).collect();
        let fps = engine.footprints(&engine.landmarks(&to)).map_err(e)?;
        let t0 = Instant::now();
        let n: usize = (moves.par_iter().zip(&fps))
            .map(|(&(i, _), f)| {
                let mut c = vec![0u8; grid.voxels()];
                let changes = [(fps0[i].as_slice(), -1), (f.as_slice(), 1)];
                locspace::layers::derive_counts(&grid, &base, &mut c, &changes);
                locspace::measures::label_at_least(&grid, &c, l).count
            })
            .sum();
        std::hint::black_box(n);
        if rep > 0 {
            rates.push(moves.len() as f64 / t0.elapsed().as_secs_f64());
        }
    }
    Ok(median(rates))
}

fn cell(r: Result<f64, String>, fmt: impl Fn(f64) -> String) -> String {
    match r {
        Ok(x) => fmt(x),
        Err(e) => format!("failed: {e}"),
    }
}

fn main() {
    let args: Vec<String> = std::env::args().collect();
    let opt = |name: &str| {
        args.iter()
            .position(|a| a == name)
            .and_then(|i| args.get(i + 1).cloned())
    };
    let reps: usize = opt("--reps").and_then(|s| s.parse().ok()).unwrap_or(5);
    let quick = args.iter().any(|a| a == "--quick");
    let sizes: &[u32] = match (args.iter().any(|a| a == "--fitness-only"), quick) {
        (true, _) => &[],
        (false, true) => &[256, 512],
        (false, false) => &[512, 1024],
    };
    let mut out = Vec::new();
    let probe = office(128);
    let gpu_probe = Engine::new(&probe, BackendChoice::Gpu, None);
    row(
        &mut out,
        format!(
            "CPU: {} threads; GPU: {}\n",
            rayon::current_num_threads(),
            match &gpu_probe {
                Ok(e) => e.backend_description(),
                Err(e) => format!("none ({e})"),
            }
        ),
    );
    row(&mut out, "| case | CPU | GPU | GPU / CPU |".into());
    row(&mut out, "|---|---|---|---|".into());
    for &res in sizes {
        let s = office(res);
        let own = s.landmark_positions();
        let mut rng = Rng::new(1);
        let space = Space::new(&s, PlacementMode::Inside);
        let mut more = own.clone();
        while more.len() < 64 {
            match space.sample(&mut rng) {
                Ok(g) => more.push(g.pos()),
                Err(_) => break,
            }
        }
        let cpu = Engine::new(&s, BackendChoice::Cpu, None).expect("cpu engine");
        let gpu = Engine::new(&s, BackendChoice::Gpu, None);
        for pos in [&own, &more] {
            let c = build_seconds(&cpu, pos, reps);
            let g = match &gpu {
                Ok(e) => build_seconds(e, pos, reps),
                Err(e) => Err(e.to_string()),
            };
            let ratio = match (&c, &g) {
                (Ok(c), Ok(g)) => ratio_text(g / c),
                _ => "-".into(),
            };
            let (nx, ny, t) = (cpu.grid().nx, cpu.grid().ny, cpu.grid().layers);
            let ms = |x: f64| format!("{:.1} ms", x * 1e3);
            row(
                &mut out,
                format!(
                    "| engine {nx} x {ny} x {t}, {} landmarks | {} | {} | {ratio} |",
                    pos.len(),
                    cell(c, ms),
                    cell(g, ms)
                ),
            );
        }
        // Components alone, of the own landmarks' counts.
        let b = cpu.build(&own, None).expect("cpu build");
        let (grid, l) = (*cpu.grid(), s.sensors.min_landmarks.min(255) as u8);
        let timed = |f: &dyn Fn() -> Result<(), String>| -> Result<f64, String> {
            f()?;
            let mut t = Vec::new();
            for _ in 0..reps {
                let t0 = Instant::now();
                f()?;
                t.push(t0.elapsed().as_secs_f64());
            }
            Ok(median(t))
        };
        let c = timed(&|| {
            std::hint::black_box(locspace::measures::label_at_least(
                &grid,
                &b.layers.counts,
                l,
            ));
            Ok(())
        });
        let g = match &gpu {
            Ok(e) => match e.gpu() {
                Some(dev) => timed(&|| {
                    dev.component_counts(&grid, &b.layers.counts, l, 0)
                        .map(|_| ())
                        .map_err(|e| e.to_string())
                }),
                None => Err("no device".into()),
            },
            Err(e) => Err(e.to_string()),
        };
        let ratio = match (&c, &g) {
            (Ok(c), Ok(g)) => ratio_text(g / c),
            _ => "-".into(),
        };
        let ms = |x: f64| format!("{:.1} ms", x * 1e3);
        row(
            &mut out,
            format!(
                "| components alone, {} x {} x {} (counts uploaded) | {} | {} | {ratio} |",
                grid.nx,
                grid.ny,
                grid.layers,
                cell(c, ms),
                cell(g, ms)
            ),
        );
    }
    let c = fitness_rate(
        &Engine::new(&probe, BackendChoice::Cpu, None).expect("cpu engine"),
        &probe,
        reps,
        false,
    );
    // The optimiser's evaluator on the GPU engine: footprints on the
    // device, scored on the CPU; then scored on the device too (what it
    // does by default on a hardware GPU).
    for (name, device) in [
        (
            "fitness (Evaluator), 256 children at 128 x 128 x 72, 20 landmarks; GPU: footprints on the device, scoring on the CPU",
            false,
        ),
        (
            "fitness (Evaluator), 256 children at 128 x 128 x 72, 20 landmarks; GPU: footprints, counts and components on the device",
            true,
        ),
    ] {
        let g = match &gpu_probe {
            Ok(e) => fitness_rate(e, &probe, reps, device),
            Err(e) => Err(e.to_string()),
        };
        row(&mut out, rate_row(name, c.clone(), g));
    }
    // The device path's own calls, without the evaluator.
    let rows = [
        (
            "fitness on the device, 256 children at 128 x 128 x 72, 20 landmarks (CPU: Evaluator; GPU: footprints + score_children)",
            c,
            true,
        ),
        (
            "counts + components alone, 256 children at 128 x 128 x 72 (CPU: derive_counts + label_at_least)",
            Engine::new(&probe, BackendChoice::Cpu, None)
                .map_err(|e| e.to_string())
                .and_then(|cpu| cpu_counts_rate(&cpu, &probe, reps)),
            false,
        ),
    ];
    for (name, c, with_footprints) in rows {
        let g = match &gpu_probe {
            Ok(e) => device_fitness_rate(e, &probe, reps, with_footprints),
            Err(e) => Err(e.to_string()),
        };
        row(&mut out, rate_row(name, c, g));
    }
    let text = out.join("\n") + "\n";
    print!("{text}");
    if let Some(path) = opt("--out") {
        std::fs::write(&path, &text).unwrap_or_else(|e| panic!("{path}: {e}"));
    }
}

/// A table row of two rates (evaluations per second) and their ratio.
fn rate_row(name: &str, c: Result<f64, String>, g: Result<f64, String>) -> String {
    let ratio = match (&c, &g) {
        (Ok(c), Ok(g)) => ratio_text(g / c),
        _ => "-".into(),
    };
    let per_s = |x: f64| format!("{x:.0} evals/s");
    format!(
        "| {name} | {} | {} | {ratio} |",
        cell(c, per_s),
        cell(g, per_s)
    )
}

/// A ratio with two significant digits (0.0046, not 0.00).
fn ratio_text(r: f64) -> String {
    if r >= 0.1 || r == 0.0 || !r.is_finite() {
        format!("{r:.2}")
    } else {
        let digits = (1.0 - r.log10().floor()) as usize;
        format!("{r:.digits$}")
    }
}
