//! The sampled search against the search over candidates, side by side in
//! one run: the same sweep (scene, objective, n range, modes, budget, seed)
//! run once with each, per n the reported value and the seconds.
//!
//! ```text
//! cargo run --release --example search_compare -- [SCENE] [OBJECTIVE] [LO..HI] [TARGET]
//! ```
//! (defaults: scenes/u_shape.toml, accuracy, 2..20, no target; both
//! placements; optimize's defaults otherwise).

use locspace::optimize::Search;
use locspace::optimize::sweep::{self, Hooks, RunResult, SweepConfig, SweepSink, SweepState};
use locspace::optimize::{Objective, default_min_distance};
use locspace::scene::PlacementMode;
use locspace::{BackendChoice, Build, Scene, SceneOverrides};
use std::time::Instant;

struct Quiet;
impl Hooks for Quiet {}

struct Drop;
impl SweepSink for Drop {
    fn checkpoint(&mut self, _: &SweepState) -> locspace::Result<()> {
        Ok(())
    }
    fn best(&mut self, _: &RunResult, _: &Scene, _: &Scene, _: &Build) -> locspace::Result<()> {
        Ok(())
    }
    fn results(
        &mut self,
        _: &[RunResult],
        _: &[locspace::optimize::sweep::BoundCheck],
        _: &SweepConfig,
    ) -> locspace::Result<()> {
        Ok(())
    }
}

fn main() -> anyhow::Result<()> {
    let args: Vec<String> = std::env::args().skip(1).collect();
    let path = args.first().map_or("scenes/u_shape.toml", |s| s.as_str());
    let objective: Objective = match args.get(1) {
        Some(s) => s.parse().map_err(anyhow::Error::msg)?,
        None => Objective::Accuracy,
    };
    let (lo, hi) = match args.get(2).and_then(|r| r.split_once("..")) {
        Some((a, b)) => (a.parse()?, b.parse()?),
        None => (2usize, 20usize),
    };
    let target: Option<f64> = args.get(3).map(|t| t.parse()).transpose()?;
    let scene = Scene::load(std::path::Path::new(path), &SceneOverrides::default())?;
    let mut rows = Vec::new();
    for search in [Search::Sampled, Search::Lattice] {
        let config = SweepConfig {
            landmarks: (lo..=hi).collect(),
            modes: match target {
                Some(_) => vec![PlacementMode::Border],
                None => PlacementMode::Both.modes().to_vec(),
            },
            objective,
            seed: 1,
            budget: 1200,
            population: 24,
            search_resolution: Some(128),
            d_lim: Some(
                scene
                    .optimize
                    .min_distance
                    .unwrap_or_else(|| default_min_distance(&scene)),
            ),
            target,
            route: None,
            search,
            candidate_spacing: None,
            existing: None,
        };
        let t = Instant::now();
        let o = sweep::run(
            sweep::new_state(&scene, config),
            BackendChoice::Cpu,
            None,
            &mut Quiet,
            &mut Drop,
        )?;
        println!(
            "{}: {:.1} s in all; target {:?}",
            search.name(),
            t.elapsed().as_secs_f64(),
            o.target.as_ref().map(|t| (t.fewest, t.lower_bound_n))
        );
        rows.push(o.results);
    }
    println!("  n placing  sampled (s)        lattice (s)        bound  lattice/sampled");
    for r in &rows[1] {
        let old = rows[0]
            .iter()
            .find(|o| o.n == r.n && o.placement == r.placement);
        let (ov, os) = old.map_or((f64::NAN, f64::NAN), |o| (o.value, o.seconds));
        println!(
            "{:>3} {:<7} {:>9.4} ({:>5.1}) {:>9.4} ({:>5.1}) {:>9.4} {:>7.3}",
            r.n,
            r.placement.name(),
            ov,
            os,
            r.value,
            r.seconds,
            r.bound.unwrap_or(f64::NAN),
            r.value / ov
        );
    }
    Ok(())
}
