//! Exact marginal gains per second over wall candidates (issue 29's speed
//! bar: 50,000 a second at the warehouse's size on 2 cores), beside full
//! evaluations per second of the same placements (the evaluator), in one
//! run. The scene is searched as `optimize` does: its grid at 128 cells
//! along the longer side, candidates along the walls every cell.
//!
//! ```text
//! cargo run --release --example lattice_gains -- [SCENE] [OBJECTIVE] [MARKERS]
//! ```
//! (defaults: scenes/warehouse.toml, projected, 20).

use locspace::optimize::score::candidates::CandidateSet;
use locspace::optimize::score::coverage::Coverage;
use locspace::optimize::{Evaluator, Objective, PlacementMode, Rng, Space};
use locspace::scene::CellSpec;
use locspace::{BackendChoice, Engine, Scene, SceneOverrides};
use rayon::prelude::*;
use std::time::Instant;

fn main() -> anyhow::Result<()> {
    let args: Vec<String> = std::env::args().skip(1).collect();
    let path = args.first().map_or("scenes/warehouse.toml", |s| s.as_str());
    let objective: Objective = match args.get(1) {
        Some(s) => s.parse().map_err(anyhow::Error::msg)?,
        None => Objective::Projected,
    };
    let markers: usize = args.get(2).map_or(Ok(20), |s| s.parse())?;
    let mut scene = Scene::load(std::path::Path::new(path), &SceneOverrides::default())?;
    scene.grid.cells = CellSpec::Resolution(128);
    let engine = Engine::new(&scene, BackendChoice::Cpu, None)?;
    let g = engine.grid();
    let space = Space::new(&scene, PlacementMode::Border);
    let t0 = Instant::now();
    let set = CandidateSet::new(&space, g.h)?;
    let fp = set.footprints(&engine)?;
    let made = t0.elapsed().as_secs_f64();
    let pos = set.positions();
    let l = engine.min_landmarks();
    let focus = (engine.workspace(), &scene.roi[..], None);
    let mut cov = Coverage::new(&fp, &pos, g, objective, l, None, markers, focus)?;
    let mut rng = Rng::new(1);
    while cov.placed().len() < markers {
        let c = rng.below(set.len());
        if cov.slot_of(c).is_none() {
            cov.add(c)?;
        }
    }
    println!(
        "{path}: grid {} x {} x {} ({} cells), {} wall candidates ({} corners) every {:.3} m, footprints {:.1} MiB sparse ({} cells) made in {made:.2} s, counts and state {:.1} MiB; {} threads",
        g.nx,
        g.ny,
        g.layers,
        g.cells(),
        set.len(),
        set.corners,
        g.h,
        fp.bytes() as f64 / 1048576.0,
        fp.entries(),
        cov.bytes() as f64 / 1048576.0,
        rayon::current_num_threads()
    );
    // Exact gains: every candidate's, scanned in parallel as the search does.
    let (t, cpu0) = (Instant::now(), cpu_seconds());
    let mut gains = 0u64;
    let mut sink = 0.0;
    while t.elapsed().as_secs_f64() < 3.0 {
        sink += (0..set.len())
            .into_par_iter()
            .map(|c| cov.add_gain(c))
            .sum::<f64>();
        gains += set.len() as u64;
    }
    let gain_rate = gains as f64 / t.elapsed().as_secs_f64();
    let gain_cpu = gains as f64 / (cpu_seconds() - cpu0).max(1e-9);
    let t = Instant::now();
    let mut removals = 0u64;
    while t.elapsed().as_secs_f64() < 1.0 {
        for s in 0..markers {
            sink += cov.remove_gain(s);
        }
        removals += markers as u64;
    }
    let removal_rate = removals as f64 / t.elapsed().as_secs_f64();
    // Full evaluations of the placement with one marker changed.
    let mut ev = Evaluator::new(&engine, objective, None);
    let placed: Vec<_> = cov.placed().iter().map(|&c| pos[c]).collect();
    let t = Instant::now();
    let mut evals = 0u64;
    while t.elapsed().as_secs_f64() < 3.0 {
        let mut p = placed.clone();
        p[0] = pos[rng.below(set.len())];
        sink += ev.evaluate(&p)?.fitness.value;
        evals += 1;
    }
    let eval_rate = evals as f64 / t.elapsed().as_secs_f64();
    println!(
        "{} objective, {markers} markers placed: {gain_rate:.0} exact add gains/s ({gain_cpu:.0} per CPU second: the machine is shared), {removal_rate:.0} exact removal gains/s (one thread), {eval_rate:.1} full evaluations/s (checksum {sink:.3})",
        objective.name()
    );
    Ok(())
}

/// CPU seconds of this process so far (user + system, /proc/self/stat;
/// 0 where there is none).
fn cpu_seconds() -> f64 {
    let Ok(stat) = std::fs::read_to_string("/proc/self/stat") else {
        return 0.0;
    };
    // Fields after the command name (which ends with ')'): utime is the
    // 12th, stime the 13th, in clock ticks (100 a second on Linux).
    let rest = stat.rsplit(')').next().unwrap_or("");
    let f: Vec<&str> = rest.split_whitespace().collect();
    let ticks = |i: usize| f.get(i).and_then(|x| x.parse::<f64>().ok()).unwrap_or(0.0);
    (ticks(11) + ticks(12)) / 100.0
}
