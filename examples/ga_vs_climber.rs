//! The default optimiser (a greedy construction refined in place, then an
//! iterated local search: `DriverMethod::Ils`) against the random-restart hill
//! climber and the greedy baseline at equal evaluations, over many seeds
//! and cases: the quality figure of BENCHMARKS.md, and the harness the
//! default's knobs were tuned with (`--search ga --greedy 0.25` runs the GA
//! that was the default before).
//!
//! `cargo run --release --example ga_vs_climber -- --seeds 8 --n 3,4,8,12,16 --objective accuracy`
//!
//! Per case (scene, placement, n) it prints the mean of each method and of
//! the ratio default / best other, and the runs where that ratio is at least
//! 1 and at least 0.95; the totals close the table.

use clap::Parser;
use locspace::optimize::{
    Driver, DriverMethod, DriverParams, Evaluator, IlsParams, Objective, PlacementMode, Rng, Space,
    greedy, hill_climb,
};
use locspace::{BackendChoice, Engine, Scene, SceneOverrides};
use std::path::Path;

#[derive(Parser)]
struct Args {
    #[arg(long, default_value_t = 10)]
    seeds: u64,
    /// Seeds run are first_seed .. first_seed + seeds.
    #[arg(long, default_value_t = 1)]
    first_seed: u64,
    #[arg(long, default_value_t = 800)]
    budget: u64,
    #[arg(long, default_value_t = 16)]
    population: usize,
    /// Grid resolution (cells along the longer side) and theta step.
    #[arg(long, default_value_t = 40)]
    resolution: u32,
    #[arg(long, default_value_t = 10.0)]
    theta_step: f64,
    /// Landmark counts.
    #[arg(long, value_delimiter = ',', default_value = "3,4,8")]
    n: Vec<usize>,
    #[arg(long, value_delimiter = ',', default_value = "u_shape,hexagon")]
    scenes: Vec<String>,
    #[arg(long)]
    tournament: Option<usize>,
    #[arg(long)]
    crossover: Option<f64>,
    #[arg(long)]
    stagnation: Option<u64>,
    #[arg(long)]
    local: Option<f64>,
    #[arg(long)]
    second_mutation: Option<f64>,
    /// Share of the budget for the GA's greedy first member (0: none).
    #[arg(long)]
    greedy: Option<f64>,
    /// Share of the other initial members that are moves of the greedy one.
    #[arg(long)]
    around: Option<f64>,
    /// The search after the first member: ils or ga.
    #[arg(long)]
    search: Option<String>,
    /// Local search knobs (see `IlsParams`).
    #[arg(long)]
    batch: Option<usize>,
    #[arg(long)]
    jump: Option<f64>,
    #[arg(long)]
    sigma: Option<f64>,
    #[arg(long)]
    grow: Option<f64>,
    #[arg(long)]
    patience: Option<f64>,
    #[arg(long)]
    kick: Option<usize>,
    #[arg(long)]
    refine: Option<f64>,
    #[arg(long)]
    polish: Option<f64>,
    #[arg(long)]
    reuse: Option<f64>,
    #[arg(long)]
    corner_jump: Option<f64>,
    /// What the three maximise: cost (the paper's C, jumpy: it divides by
    /// the components) or accuracy (optimize's default), or another.
    #[arg(long, default_value = "cost")]
    objective: String,
}

/// Totals over all runs.
#[derive(Default)]
struct Tally {
    runs: u64,
    within_1: u64,
    within_095: u64,
    worst: f64,
    ratio_sum: f64,
}

fn main() {
    let a = Args::parse();
    let objective = Objective::ALL
        .iter()
        .copied()
        .find(|o| o.name() == a.objective)
        .unwrap_or_else(|| panic!("--objective {}: not an objective", a.objective));
    // The default is what optimize runs for the objective.
    let d = DriverParams::for_objective(objective);
    let params = DriverParams {
        tournament: a.tournament.unwrap_or(d.tournament),
        crossover: a.crossover.unwrap_or(d.crossover),
        stagnation: a.stagnation.unwrap_or(d.stagnation),
        local: a.local.unwrap_or(d.local),
        second_mutation: a.second_mutation.unwrap_or(d.second_mutation),
        greedy: a.greedy.unwrap_or(d.greedy),
        around: a.around.unwrap_or(d.around),
        method: match a.search.as_deref() {
            None => d.method,
            Some("ils") => DriverMethod::Ils,
            Some("ga") => DriverMethod::Genetic,
            Some(other) => panic!("--search {other}: ils or ga"),
        },
        ils: IlsParams {
            batch: a.batch.unwrap_or(d.ils.batch),
            jump: a.jump.unwrap_or(d.ils.jump),
            sigma: a.sigma.unwrap_or(d.ils.sigma),
            grow: a.grow.unwrap_or(d.ils.grow),
            patience: a.patience.unwrap_or(d.ils.patience),
            kick: a.kick.unwrap_or(d.ils.kick),
            refine: a.refine.unwrap_or(d.ils.refine),
            polish: a.polish.unwrap_or(d.ils.polish),
            reuse: a.reuse.unwrap_or(d.ils.reuse),
            corner_jump: a.corner_jump.unwrap_or(d.ils.corner_jump),
        },
    };
    println!(
        "{params:?}, objective {}, budget {}, population {}, grid {} cells, {} deg",
        objective.name(),
        a.budget,
        a.population,
        a.resolution,
        a.theta_step
    );
    println!(
        "| scene | mode | n | default | climber | greedy | default / best other (mean, min) | >= 1 | >= 0.95 |"
    );
    println!("|---|---|---|---|---|---|---|---|---|");
    let mut t = Tally {
        worst: f64::INFINITY,
        ..Default::default()
    };
    let verbose = std::env::var_os("VERBOSE").is_some();
    for name in &a.scenes {
        let path = Path::new(env!("CARGO_MANIFEST_DIR"))
            .join("scenes")
            .join(format!("{name}.toml"));
        let s = Scene::load(
            &path,
            &SceneOverrides {
                resolution: Some(a.resolution),
                theta_step_deg: Some(a.theta_step),
                ..Default::default()
            },
        )
        .expect("scene");
        let d_lim = s
            .optimize
            .min_distance
            .or(Some(locspace::optimize::default_min_distance(&s)));
        let engine = Engine::new(&s, BackendChoice::Cpu, None).expect("engine");
        let mut ev = Evaluator::new(&engine, objective, d_lim);
        for mode in [PlacementMode::Inside, PlacementMode::Border] {
            let space = Space::new(&s, mode).with_min_distance(d_lim);
            for &n in &a.n {
                let (mut sums, mut w1, mut w95) = ([0.0; 3], 0u64, 0u64);
                let (mut rsum, mut rmin) = (0.0, f64::INFINITY);
                for seed in a.first_seed..a.first_seed + a.seeds {
                    let mut ga = Driver::new(&space, n, a.population, a.budget, Rng::new(seed))
                        .expect("settings")
                        .with_params(params);
                    while !ga.done() {
                        ga.step(&mut ev).expect("step");
                    }
                    let g = ga.best().expect("best").value;
                    let h = hill_climb(&space, &mut ev, n, a.budget, seed)
                        .expect("climb")
                        .value;
                    let gr = greedy(&space, &mut ev, n, a.budget, seed)
                        .expect("greedy")
                        .value;
                    let other = h.max(gr);
                    let r = if other > 0.0 { g / other } else { 1.0 };
                    for (sum, v) in sums.iter_mut().zip([g, h, gr]) {
                        *sum += v;
                    }
                    w1 += (r >= 1.0) as u64;
                    w95 += (r >= 0.95) as u64;
                    rsum += r;
                    rmin = rmin.min(r);
                    if verbose {
                        eprintln!(
                            "{name} {} n={n} seed={seed}: default {g:.3} climber {h:.3} greedy {gr:.3} ratio {r:.3}",
                            mode.name()
                        );
                    }
                }
                let k = a.seeds as f64;
                println!(
                    "| {name} | {} | {n} | {:.2} | {:.2} | {:.2} | {:.3}, {:.3} | {w1}/{} | {w95}/{} |",
                    mode.name(),
                    sums[0] / k,
                    sums[1] / k,
                    sums[2] / k,
                    rsum / k,
                    rmin,
                    a.seeds,
                    a.seeds
                );
                t.runs += a.seeds;
                t.within_1 += w1;
                t.within_095 += w95;
                t.ratio_sum += rsum;
                t.worst = t.worst.min(rmin);
            }
        }
    }
    println!(
        "total: default >= best other in {}/{} runs ({:.1}%), >= 0.95 of it in {}/{} ({:.1}%); mean ratio {:.3}, worst {:.3}",
        t.within_1,
        t.runs,
        100.0 * t.within_1 as f64 / t.runs as f64,
        t.within_095,
        t.runs,
        100.0 * t.within_095 as f64 / t.runs as f64,
        t.ratio_sum / t.runs as f64,
        t.worst
    );
}
