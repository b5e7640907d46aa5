//! Where a fitness evaluation's time goes, per evaluation: the footprints of
//! the new positions (`Evaluator::prefetch`) and the scoring (counts derived
//! from the base, then the objective), for children made as the GA makes
//! them (one landmark of a base moved by `Space::mutate_spaced`), 12 to a
//! batch (the default sweep's offspring per generation). CPU path; wall
//! time with every thread of the pool.
//!
//! `cargo run --release --example fitness_parts -- [--scene FILE] [--resolution R] [--n N] [--batches B] [--objective O]`
//! (default: u_shape at 128 cells and 5 degrees, n = 11, volume and
//! accuracy, then cost; `--scene scenes/warehouse.toml --resolution 0 --n 20`
//! for the warehouse at its own 0.1 m grid).

use clap::Parser;
use glam::DVec2;
use locspace::optimize::{Evaluator, Job, Objective, PlacementMode, Rng, Space};
use locspace::{BackendChoice, Engine, Scene, SceneOverrides};
use std::time::Instant;

#[derive(Parser)]
struct Args {
    /// Scene file; the embedded u_shape when omitted.
    #[arg(long)]
    scene: Option<std::path::PathBuf>,
    /// Cells along the longer side (0: the scene's own grid).
    #[arg(long, default_value_t = 128)]
    resolution: u32,
    #[arg(long, default_value_t = 11)]
    n: usize,
    #[arg(long, default_value_t = 40)]
    batches: usize,
    /// One objective only (volume, accuracy, cost); all three when omitted.
    #[arg(long)]
    objective: Option<String>,
}

fn main() {
    let a = Args::parse();
    if let Some(o) = &a.objective {
        assert!(
            ["volume", "accuracy", "cost"].contains(&o.as_str()),
            "--objective {o}: give volume, accuracy or cost"
        );
    }
    let o = SceneOverrides {
        resolution: (a.resolution > 0).then_some(a.resolution),
        ..Default::default()
    };
    let s = match &a.scene {
        Some(p) => Scene::load(p, &o),
        None => Scene::default_scene(&o),
    }
    .expect("scene");
    let engine = Engine::new(&s, BackendChoice::Cpu, None).expect("engine");
    let g = engine.grid();
    let d_lim = Some(locspace::optimize::default_min_distance(&s));
    let d_lim = s.optimize.min_distance.or(d_lim);
    let space = Space::new(&s, PlacementMode::Inside).with_min_distance(d_lim);
    println!(
        "{} {}x{}x{}, n = {}, batches of 12, {} threads",
        s.name,
        g.nx,
        g.ny,
        g.layers,
        a.n,
        rayon::current_num_threads()
    );
    for objective in [Objective::Volume, Objective::Accuracy, Objective::Cost] {
        if a.objective.as_ref().is_some_and(|o| o != objective.name()) {
            continue;
        }
        let mut rng = Rng::new(1);
        let genes = space.sample_placement(a.n, &mut rng).expect("placement");
        let mut ev = Evaluator::new(&engine, objective, d_lim);
        let pos: Vec<DVec2> = genes.iter().map(|g| g.pos()).collect();
        let base = ev.evaluate(&pos).expect("base");
        let (mut fp, mut score, mut done) = (0.0, 0.0, 0usize);
        for _ in 0..a.batches {
            let kids: Vec<Vec<DVec2>> = (0..12)
                .map(|_| {
                    let mut k = genes.clone();
                    let i = rng.below(a.n);
                    k[i] = space.mutate_spaced(&k, i, &mut rng).expect("move");
                    k.iter().map(|x| x.pos()).collect()
                })
                .collect();
            let all: Vec<DVec2> = kids.iter().flatten().copied().collect();
            let t0 = Instant::now();
            ev.prefetch(&all).expect("footprints");
            fp += t0.elapsed().as_secs_f64();
            let jobs: Vec<Job> = kids
                .iter()
                .map(|k| Job {
                    positions: k.clone(),
                    base: Some(&base),
                })
                .collect();
            let t0 = Instant::now();
            drop(ev.evaluate_batch(&jobs).expect("batch"));
            score += t0.elapsed().as_secs_f64();
            done += jobs.len();
        }
        println!(
            "{:<9} footprints {:.3} ms/eval ({} computed), scoring {:.3} ms/eval, {:.0} evals/s",
            objective.name(),
            fp * 1e3 / done as f64,
            ev.footprints_computed,
            score * 1e3 / done as f64,
            done as f64 / (fp + score)
        );
    }
}
