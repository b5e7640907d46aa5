//! Evaluations per second of each objective on u_shape, 128 x 128 x 72, 20
//! landmarks, one landmark moved per evaluation among cached positions (so
//! only the scoring is timed, not footprints), in batches of 32 children of
//! one base as the GA scores a generation. CPU path.
//!
//! `cargo run --release --example objective_speed [SECONDS_PER_OBJECTIVE]`

use glam::DVec2;
use locspace::optimize::{Evaluator, Job, Objective, PlacementMode, Rng, Space};
use locspace::{BackendChoice, Engine, Scene, SceneOverrides};
use std::time::Instant;

fn main() {
    let secs: f64 = std::env::args()
        .nth(1)
        .and_then(|s| s.parse().ok())
        .unwrap_or(3.0);
    let s = Scene::default_scene(&SceneOverrides {
        resolution: Some(128),
        theta_step_deg: Some(5.0),
        ..Default::default()
    })
    .expect("u_shape");
    let engine = Engine::new(&s, BackendChoice::Cpu, None).expect("cpu engine");
    let g = engine.grid();
    println!(
        "u_shape {}x{}x{}, 20 landmarks, batches of 32, {} threads",
        g.nx,
        g.ny,
        g.layers,
        rayon::current_num_threads()
    );
    let space = Space::new(&s, PlacementMode::Inside);
    for objective in [Objective::Cost, Objective::Accuracy] {
        let mut rng = Rng::new(1);
        let genes = space.sample_placement(20, &mut rng).expect("placement");
        let pos: Vec<DVec2> = genes.iter().map(|g| g.pos()).collect();
        let mut ev = Evaluator::new(&engine, objective, s.optimize.min_distance);
        let base = ev.evaluate(&pos).expect("base");
        let pool: Vec<DVec2> = (0..64)
            .map(|_| space.sample(&mut rng).expect("sample").pos())
            .collect();
        ev.prefetch(&pool).expect("prefetch");
        let (t0, mut done) = (Instant::now(), 0u64);
        while t0.elapsed().as_secs_f64() < secs {
            let jobs: Vec<Job> = (0..32)
                .map(|_| {
                    let mut p = pos.clone();
                    p[rng.below(20)] = pool[rng.below(pool.len())];
                    Job {
                        positions: p,
                        base: Some(&base),
                    }
                })
                .collect();
            drop(ev.evaluate_batch(&jobs).expect("batch"));
            done += 32;
        }
        let rate = done as f64 / t0.elapsed().as_secs_f64();
        println!(
            "{:<9} {:>8.0} evaluations/s (value of the base {:.4})",
            objective.name(),
            rate,
            base.fitness.value
        );
    }
}
