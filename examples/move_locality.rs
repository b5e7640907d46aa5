//! How local one optimiser step is: for children made as the GA makes them
//! (one landmark of a base moved by `Space::mutate_spaced`), the voxels
//! whose side of l changes (counts >= l in one and not the other), the
//! rows (k, i) holding one, and the tiles of `--tile-layers` x
//! `--tile-rows` rows holding one: what an incremental labelling (one that
//! labels again only what a move touched) could skip; and the time of one
//! whole labelling of a child's counts (`measures::label_at_least`, one
//! thread: what an evaluation with components pays today). CPU path.
//!
//! `cargo run --release --example move_locality -- [--scene FILE] [--n N] [--children C]`
//! (default: scenes/warehouse.toml at its own grid, n = 20, 200 children).

use clap::Parser;
use glam::DVec2;
use locspace::optimize::{Evaluator, Job, Objective, PlacementMode, Rng, Space};
use locspace::{BackendChoice, Engine, Scene, SceneOverrides};
use std::collections::BTreeSet;

#[derive(Parser)]
struct Args {
    #[arg(long, default_value = "scenes/warehouse.toml")]
    scene: std::path::PathBuf,
    /// Cells along the longer side (0: the scene's own grid).
    #[arg(long, default_value_t = 0)]
    resolution: u32,
    #[arg(long, default_value_t = 20)]
    n: usize,
    #[arg(long, default_value_t = 200)]
    children: usize,
    #[arg(long, default_value_t = 8)]
    tile_layers: usize,
    #[arg(long, default_value_t = 20)]
    tile_rows: usize,
}

/// Minimum, quartiles and maximum, with `d` decimals.
fn spread(mut v: Vec<f64>, d: usize) -> String {
    v.sort_by(f64::total_cmp);
    let n = v.len();
    let q = |i: usize| format!("{:.d$}", v[i]);
    format!(
        "min {}, q1 {}, median {}, q3 {}, max {}",
        q(0),
        q(n / 4),
        q(n / 2),
        q(3 * n / 4),
        q(n - 1)
    )
}

fn main() {
    let a = Args::parse();
    assert!(a.n > 0 && a.children > 0 && a.tile_layers > 0 && a.tile_rows > 0);
    let o = SceneOverrides {
        resolution: (a.resolution > 0).then_some(a.resolution),
        ..Default::default()
    };
    let s = Scene::load(&a.scene, &o).expect("scene");
    let engine = Engine::new(&s, BackendChoice::Cpu, None).expect("engine");
    let g = *engine.grid();
    let l = engine.min_landmarks().min(255) as u8;
    let d_lim = s
        .optimize
        .min_distance
        .or(Some(locspace::optimize::default_min_distance(&s)));
    let space = Space::new(&s, PlacementMode::Inside).with_min_distance(d_lim);
    let mut rng = Rng::new(1);
    let genes = space.sample_placement(a.n, &mut rng).expect("placement");
    let mut ev = Evaluator::new(&engine, Objective::Cost, d_lim);
    let pos: Vec<DVec2> = genes.iter().map(|g| g.pos()).collect();
    let base = ev.evaluate(&pos).expect("base");
    let before = base.counts().expect("counts").to_vec();
    let (nx, ny, t) = (g.nx, g.ny, g.layers);
    let tiles = ny.div_ceil(a.tile_rows) * t.div_ceil(a.tile_layers);
    let (mut voxels, mut rows, mut touched, mut label_ms) = (vec![], vec![], vec![], vec![]);
    let pool = (rayon::ThreadPoolBuilder::new().num_threads(1).build()).expect("one thread");
    for _ in 0..a.children {
        let mut k = genes.clone();
        let i = rng.below(a.n);
        k[i] = space.mutate_spaced(&k, i, &mut rng).expect("move");
        let job = Job {
            positions: k.iter().map(|x| x.pos()).collect(),
            base: Some(&base),
        };
        let child = ev.evaluate_batch(&[job]).expect("child").remove(0);
        let after = child.counts().expect("counts");
        let t0 = std::time::Instant::now();
        let comps = pool.install(|| locspace::measures::label_at_least(&g, after, l));
        label_ms.push(t0.elapsed().as_secs_f64() * 1e3);
        assert_eq!(Some(comps.count), child.fitness.measures.components);
        let (mut v, mut r_n) = (0usize, 0usize);
        let mut tiles_hit = BTreeSet::new();
        for r in 0..ny * t {
            let (b, c) = (&before[r * nx..(r + 1) * nx], &after[r * nx..(r + 1) * nx]);
            let d = (b.iter().zip(c))
                .filter(|&(&x, &y)| (x >= l) != (y >= l))
                .count();
            if d > 0 {
                v += d;
                r_n += 1;
                tiles_hit.insert(((r / ny) / a.tile_layers, (r % ny) / a.tile_rows));
            }
        }
        voxels.push(100.0 * v as f64 / before.len() as f64);
        rows.push(100.0 * r_n as f64 / (ny * t) as f64);
        touched.push(100.0 * tiles_hit.len() as f64 / tiles as f64);
    }
    println!(
        "{} {nx}x{ny}x{t}, l = {l}, n = {}, {} children (one landmark moved)",
        s.name, a.n, a.children
    );
    println!(
        "voxels changing side of l, % of the grid: {}",
        spread(voxels, 1)
    );
    println!("rows (k, i) holding one, % of rows: {}", spread(rows, 1));
    println!(
        "tiles of {} layers x {} rows holding one, % of {tiles}: {}",
        a.tile_layers,
        a.tile_rows,
        spread(touched, 1)
    );
    println!("one labelling on one thread, ms: {}", spread(label_ms, 3));
}
