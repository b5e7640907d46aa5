//! "Optimise from here": the local search of `optimize` on the search grid
//! `optimize` uses, for the default objective (accuracy) and the scene's
//! placement mode, every pair kept at least d_lim apart, from the
//! placement being edited. Two ways ([`Settings::add`]): with none to add,
//! the current markers are a warm start (the search starts from them
//! rather than from a greedy construction, and every one may move); with
//! k to add, they stay where they are (`optimize --existing`'s semantics:
//! `Space::with_fixed`, `Evaluator::with_fixed`) and k markers are placed
//! around them, a greedy construction then the local search.
//!
//! Reports through [`Watch`] after each generation and asks it whether to
//! stop between the chunks of one; deterministic for a seed.

use crate::engine::{BackendChoice, Engine};
use crate::error::{Error, Result};
use crate::geometry::on_segment;
use crate::optimize::rng::Rng;
use crate::optimize::space::{Gene, Space, snap};
use crate::optimize::{Driver, DriverParams, Evaluator, Objective};
use crate::scene::{CellSpec, PlacementMode, Scene};
use glam::DVec2;

/// How the search runs.
#[derive(Clone, Debug, PartialEq)]
pub struct Settings {
    /// Evaluations in all (the first scores the start).
    pub budget: u64,
    /// Best distinct placements the local search keeps (`optimize
    /// --population`).
    pub population: usize,
    pub seed: u64,
    /// Cells along the longer side while searching (`None`: the scene's
    /// grid).
    pub search_resolution: Option<u32>,
    /// The spacing every pair keeps (the hard constraint of `optimize`).
    pub d_lim: Option<f64>,
    /// Where markers may go (`Both` searches as `Inside`, which holds the
    /// walls).
    pub placement: PlacementMode,
    /// Markers to add around the current ones, which then stay where they
    /// are; 0: none added, the current ones move (a warm start).
    pub add: usize,
}

/// Where a search stands after a generation.
#[derive(Clone, Debug, PartialEq)]
pub struct Step {
    pub evaluations: u64,
    pub budget: u64,
    /// The objective (accurate volume times K, on the search grid) of the
    /// start, and of the best placement so far.
    pub start_value: f64,
    pub best_value: f64,
    /// The best placement so far (with markers added: the current ones
    /// first, as they were, then those added).
    pub best: Vec<DVec2>,
}

/// The caller's side of a search: progress and stop requests.
pub trait Watch {
    fn step(&mut self, step: &Step);
    /// Asked between chunks of a generation; true stops the search.
    fn stop(&mut self) -> bool;
}

/// What a search returns: its last step, and whether it was stopped.
#[derive(Clone, Debug, PartialEq)]
pub struct Improved {
    pub last: Step,
    pub stopped: bool,
}

/// Searches from `start` (positions in W) on `scene`, on `backend`.
pub fn improve(
    scene: &Scene,
    start: &[DVec2],
    settings: &Settings,
    backend: BackendChoice,
    watch: &mut dyn Watch,
) -> Result<Improved> {
    if start.is_empty() && settings.add == 0 {
        return Err(Error::parameter(
            "landmarks",
            0,
            "place at least one marker to optimise from, or ask for markers to add",
        ));
    }
    let mut search_scene = scene.clone();
    if let Some(r) = settings.search_resolution {
        let g = crate::grid::Grid::new(scene)?;
        if g.nx.max(g.ny) > r as usize {
            search_scene.grid.cells = CellSpec::Resolution(r);
        }
    }
    let engine = Engine::new(&search_scene, backend, None)?;
    let mode = match settings.placement {
        PlacementMode::Both => PlacementMode::Inside,
        m => m,
    };
    let space = Space::new(scene, mode).with_min_distance(settings.d_lim);
    let rng = Rng::new(settings.seed);
    let (space, mut ev, fixed) = match settings.add {
        0 => (
            space,
            Evaluator::new(&engine, Objective::Accuracy, settings.d_lim),
            Vec::new(),
        ),
        _ => {
            let fixed = start
                .iter()
                .map(|&p| snap(scene, p))
                .collect::<Result<Vec<_>>>()?;
            let ev =
                Evaluator::new(&engine, Objective::Accuracy, settings.d_lim).with_fixed(&fixed);
            (space.with_fixed(&fixed), ev, fixed)
        }
    };
    let (mut ga, start_value) = match settings.add {
        0 => {
            let genes = start
                .iter()
                .map(|&p| gene(scene, mode, p))
                .collect::<Result<Vec<_>>>()?;
            let ga = Driver::from_placement(
                &space,
                genes,
                settings.population,
                settings.budget,
                rng,
                &mut ev,
            )?;
            let v = ga.best().map_or(0.0, |b| b.value);
            (ga, v)
        }
        k => {
            // The current markers alone (not counted in the budget).
            let v = ev.evaluate(&[])?.fitness.value;
            let ga = Driver::new(&space, k, settings.population, settings.budget, rng)?
                .with_params(DriverParams::for_objective(Objective::Accuracy));
            (ga, v)
        }
    };
    let step_of = |ga: &Driver, start_value: f64| {
        let (best_value, added) = ga
            .best()
            .map_or((start_value, Vec::new()), |b| (b.value, b.positions()));
        Step {
            evaluations: ga.state.evaluations,
            budget: ga.state.budget,
            start_value,
            best_value,
            best: fixed.iter().copied().chain(added).collect(),
        }
    };
    let mut last = step_of(&ga, start_value);
    if ga.best().is_some() {
        watch.step(&last);
    }
    while !ga.done() {
        if ga.step_until(&mut ev, &mut |_| !watch.stop())?.is_none() {
            return Ok(Improved {
                last,
                stopped: true,
            });
        }
        last = step_of(&ga, start_value);
        watch.step(&last);
        if !ga.done() && watch.stop() {
            return Ok(Improved {
                last,
                stopped: true,
            });
        }
    }
    Ok(Improved {
        last,
        stopped: false,
    })
}

/// The gene of a marker at `p` (snapped as a scene's landmark) in `mode`:
/// on a wall in border mode, with its arc length along the boundary.
fn gene(scene: &Scene, mode: PlacementMode, p: DVec2) -> Result<Gene> {
    let q = snap(scene, p)?;
    let s = match mode {
        PlacementMode::Border => Some(arc_length(scene, q).ok_or_else(|| {
            Error::parameter(
                "landmarks",
                format!("({}, {})", q.x, q.y),
                "a marker off the walls cannot start a search on the walls (border placement): put it on a wall",
            )
        })?),
        _ => None,
    };
    Ok(Gene { x: q.x, y: q.y, s })
}

/// The arc length of `p` along W's boundary (outer ring, then holes, as
/// [`crate::geometry::Workspace::point_at_arc_length`] walks it), when `p`
/// lies on it.
pub fn arc_length(scene: &Scene, p: DVec2) -> Option<f64> {
    let mut s = 0.0;
    for e in scene.workspace.edges() {
        if on_segment(e.a, e.b, p) {
            return Some(s + e.a.distance(p));
        }
        s += e.a.distance(e.b);
    }
    None
}
