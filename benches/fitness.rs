//! Fitness evaluations per second: u_shape, 20 landmarks, 128 x 128 x 72,
//! one landmark moved per evaluation (to a new position, so its footprint is
//! computed), components included. Batches of 32 children of one base, as
//! the GA scores a generation; also single evaluations, and moves among
//! cached positions (what crossover mostly produces). Scored candidates are
//! handed back to the evaluator (`recycle`), as the GA does with those it
//! drops. CPU path and, when an adapter is usable, the GPU path side by side
//! (rounds alternating; each case prints its minimum and median, and
//! evaluations per second at the minimum: benches/harness).
//!
//! `warehouse`: the same measure where users are, the 30 x 15 m warehouse
//! map at 10 cm (290 x 140 x 72), 20 landmarks, on the CPU path
//! (`cargo bench --bench fitness -- warehouse`).

mod harness;

use glam::DVec2;
use locspace::optimize::{Evaluator, Job, Objective, PlacementMode, Rng, Scored, Space};
use locspace::{BackendChoice, Engine, Scene, SceneOverrides};
use std::cell::RefCell;

const BATCH: usize = 32;

fn scene() -> Scene {
    Scene::default_scene(&SceneOverrides {
        resolution: Some(128),
        theta_step_deg: Some(5.0),
        ..Default::default()
    })
    .unwrap()
}

/// One backend's evaluator, with a base placement of 20 landmarks scored,
/// and (`pool`) 64 more positions whose footprints it holds.
struct Setup<'a> {
    name: &'static str,
    space: Space<'a>,
    pos: Vec<DVec2>,
    ev: RefCell<Evaluator<'a>>,
    rng: RefCell<Rng>,
    base: Scored,
    pool: Vec<DVec2>,
}

impl<'a> Setup<'a> {
    fn new(s: &'a Scene, engine: &'a Engine, pool: bool) -> Setup<'a> {
        let space = Space::new(s, PlacementMode::Inside);
        let mut rng = Rng::new(1);
        let genes = space.sample_placement(20, &mut rng).unwrap();
        let pos: Vec<DVec2> = genes.iter().map(|g| g.pos()).collect();
        let mut ev = Evaluator::new(engine, Objective::Cost, s.optimize.min_distance);
        let base = ev.evaluate(&pos).unwrap();
        let pool: Vec<DVec2> = (0..if pool { 64 } else { 0 })
            .map(|_| space.sample(&mut rng).unwrap().pos())
            .collect();
        if !pool.is_empty() {
            ev.prefetch(&pool).unwrap();
        }
        Setup {
            name: engine.backend_name(),
            space,
            pos,
            ev: RefCell::new(ev),
            rng: RefCell::new(rng),
            base,
            pool,
        }
    }

    /// Scores `n` children of the base, each with one landmark moved to a
    /// new position (`cached`: to one of the pool's), and hands them back.
    fn children(&self, n: usize, cached: bool) {
        let mut rng = self.rng.borrow_mut();
        let jobs: Vec<Job> = (0..n)
            .map(|_| {
                let mut p = self.pos.clone();
                let i = rng.below(p.len());
                p[i] = if cached {
                    self.pool[rng.below(self.pool.len())]
                } else {
                    self.space.sample(&mut rng).unwrap().pos()
                };
                Job {
                    positions: p,
                    base: Some(&self.base),
                }
            })
            .collect();
        let mut ev = self.ev.borrow_mut();
        drop(ev.evaluate_batch(&jobs).unwrap());
    }
}

fn warehouse(b: &harness::Bench) {
    let path = std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("scenes/warehouse.toml");
    let s = Scene::load(&path, &SceneOverrides::default()).unwrap();
    let engine = Engine::new(&s, BackendChoice::Cpu, None).unwrap();
    let g = *engine.grid();
    let setup = Setup::new(&s, &engine, false);
    let mut group = b.group(format!(
        "fitness_warehouse_{}x{}x{}_n20",
        g.nx, g.ny, g.layers
    ));
    group.bench_elements("cpu/batch32_new_positions", BATCH as u64, || {
        setup.children(BATCH, false)
    });
    group.finish();
}

fn u_shape(b: &harness::Bench) {
    let s = scene();
    let mut engines = Vec::new();
    for choice in [BackendChoice::Cpu, BackendChoice::Gpu] {
        match Engine::new(&s, choice, None) {
            Ok(e) => engines.push(e),
            Err(e) => eprintln!("skipping backend {choice:?}: {e}"),
        }
    }
    let setups: Vec<Setup> = engines.iter().map(|e| Setup::new(&s, e, true)).collect();
    let mut group = b.group("fitness_u_shape_128x128x72_n20");
    for st in &setups {
        let name = st.name;
        group.bench_elements(
            format!("{name}/batch32_new_positions"),
            BATCH as u64,
            || st.children(BATCH, false),
        );
        group.bench_elements(
            format!("{name}/batch32_cached_positions"),
            BATCH as u64,
            || st.children(BATCH, true),
        );
        group.bench_elements(format!("{name}/single_new_position"), 1, || {
            st.children(1, false)
        });
    }
    group.finish();
}

fn main() {
    let b = harness::Bench::from_args();
    u_shape(&b);
    warehouse(&b);
}
