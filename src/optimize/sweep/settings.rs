//! A sweep's settings: what one runs unless told otherwise
//! ([`SweepConfig::default`], [`SweepConfig::for_scene`]: the defaults and
//! where d_lim and the search grid come from), checked before any work
//! ([`validate`]), the memory a population and the candidates need, and
//! the spacings of the candidates (`candidate_spacings`). Never runs a
//! search.

use super::saved::SweepConfig;
use crate::engine::Engine;
use crate::error::{Error, Result};
use crate::optimize::score::evaluator::Objective;
use crate::optimize::search::choice::Search;
use crate::optimize::search::driver::check_settings;
use crate::scene::{PlacementMode, Scene};

/// Evaluations per run unless told otherwise.
pub const DEFAULT_BUDGET: u64 = 1200;
/// Population size unless told otherwise.
pub const DEFAULT_POPULATION: usize = 24;
/// The search grid's cell unless told otherwise, in scene units (metres on
/// a map): at most this, so that the grid follows the site (a 3 m aisle
/// is 7.5 cells across on any map; the search's placement is then moved
/// among the bound's candidates on the scene's grid) ...
pub const DEFAULT_SEARCH_CELL: f64 = 0.4;
/// ... and at least this many cells along the site's longer side, so that
/// a small site is searched as finely as before (the default u_shape hall,
/// 10 x 10: 128 cells of 0.078).
pub const SEARCH_CELLS_AT_LEAST: u32 = 128;
/// Numbers of landmarks a sweep tries unless told otherwise (one run each).
pub const DEFAULT_LANDMARKS: std::ops::RangeInclusive<usize> = 2..=20;

impl Default for SweepConfig {
    /// What a sweep runs unless told otherwise, whatever the scene: 2 to 20
    /// landmarks inside W, the accuracy objective, seed 1, the default
    /// budget and population, a search grid of [`SEARCH_CELLS_AT_LEAST`]
    /// cells, the search chosen per objective ([`Search::Auto`]); no
    /// spacing, target or route. A sweep of a scene takes the scene's
    /// placement mode and spacing and a search grid that follows the site:
    /// [`SweepConfig::for_scene`].
    fn default() -> SweepConfig {
        SweepConfig {
            landmarks: DEFAULT_LANDMARKS.collect(),
            modes: vec![PlacementMode::Inside],
            objective: Objective::Accuracy,
            seed: 1,
            budget: DEFAULT_BUDGET,
            population: DEFAULT_POPULATION,
            search_resolution: Some(SEARCH_CELLS_AT_LEAST),
            d_lim: None,
            target: None,
            route: None,
            search: Search::Auto,
            candidate_spacing: None,
            existing: None,
        }
    }
}

impl SweepConfig {
    /// What `optimize` runs on `scene` unless told otherwise: the defaults,
    /// the scene's placement mode (`[optimize] placement`) and d_lim, the
    /// scene's `[optimize] min_distance` (overrides included), else
    /// [`default_min_distance`](crate::optimize::default_min_distance), and
    /// the search grid of [`default_search_resolution`].
    pub fn for_scene(scene: &Scene) -> SweepConfig {
        SweepConfig {
            modes: scene.optimize.placement.modes().to_vec(),
            d_lim: Some(d_lim_of(scene)),
            search_resolution: default_search_resolution(scene),
            ..SweepConfig::default()
        }
    }

    /// The search each run makes, `auto` resolved for the objective
    /// ([`Search::resolve`]).
    pub fn resolved_search(&self) -> Search {
        self.search.resolve(self.objective)
    }
}

/// The search grid of a sweep of `scene` unless told otherwise, as cells
/// along the longer side of W's bounding box (`None`: the scene's own
/// grid, when that is no finer): cells of [`DEFAULT_SEARCH_CELL`], or of a
/// [`SEARCH_CELLS_AT_LEAST`]th of the longer side where that is finer.
/// The cell follows the site, so a larger site is searched on more cells,
/// not on coarser ones.
pub fn default_search_resolution(scene: &Scene) -> Option<u32> {
    let (lo, hi) = scene.workspace.bbox();
    let side = (hi - lo).max_element();
    let cell = DEFAULT_SEARCH_CELL.min(side / SEARCH_CELLS_AT_LEAST as f64);
    let cells = (side / cell).ceil().clamp(1.0, u32::MAX as f64) as u32;
    let scene_cells = crate::scene::Shape::of(&scene.workspace, scene.grid.cells);
    (scene_cells.nx.max(scene_cells.ny) > cells as f64).then_some(cells)
}

/// A sweep's d_lim on `scene` unless told otherwise: the scene's
/// `[optimize] min_distance`, else 2% of the workspace's diagonal.
pub fn d_lim_of(scene: &Scene) -> f64 {
    (scene.optimize.min_distance).unwrap_or_else(|| crate::optimize::default_min_distance(scene))
}

/// Refuses a configuration that cannot run, before any work.
pub fn validate(scene: &Scene, c: &SweepConfig) -> Result<()> {
    if c.landmarks.is_empty() {
        return Err(Error::parameter("landmarks", "[]", "the range is empty"));
    }
    if c.modes.is_empty() || c.modes.contains(&PlacementMode::Both) {
        return Err(Error::parameter(
            "placement",
            format!("{:?}", c.modes),
            "give one run per single placement: inside, border or both of them",
        ));
    }
    // With markers already installed, n counts those added (0: the
    // installed ones alone).
    let existing = super::existing::existing_count(scene, c);
    for &n in &c.landmarks {
        let placed = if c.existing.is_some() { n.max(1) } else { n };
        check_settings(placed, c.population, c.budget)?;
        crate::engine::check_landmark_count(n + existing)?;
    }
    let l = scene.sensors.min_landmarks as usize;
    let largest = *c.landmarks.iter().max().expect("non-empty");
    if c.existing.is_some() && largest + existing < l {
        return Err(Error::parameter(
            "landmarks",
            largest,
            format!(
                "the robot needs l = {l} landmarks in view to localize (min_landmarks), so with {existing} installed and at most {largest} added no pose is localizable and every placement scores 0; add at least {}, or lower min_landmarks",
                l - existing
            ),
        ));
    }
    if c.existing.is_none() && largest < l {
        return Err(Error::parameter(
            "landmarks",
            largest,
            format!(
                "the robot needs l = {l} landmarks in view to localize (min_landmarks), so with {largest} no pose is localizable and every placement scores 0; ask for at least {l} landmarks, or lower min_landmarks"
            ),
        ));
    }
    if let Some(d) = c.d_lim {
        spacing_fits(scene, c, d)?;
    }
    if let Some(t) = c.target {
        let fraction = matches!(
            c.objective,
            Objective::Projected | Objective::Secure | Objective::Roi | Objective::Route
        );
        let problem = if !t.is_finite() {
            Some("give a finite value of the objective".to_string())
        } else if t <= 0.0 {
            Some(format!(
                "every placement reaches a target at or below 0 (the {} objective is never negative); give a positive value",
                c.objective.name()
            ))
        } else if fraction && t > 1.0 {
            Some(format!(
                "the {} objective is a share of W, from 0 to 1 (0.9 is 90%); no placement reaches more than 1",
                c.objective.name()
            ))
        } else {
            None
        };
        if let Some(message) = problem {
            return Err(Error::parameter("target", crate::fmt::short(t), message));
        }
    }
    let needs = match c.objective {
        Objective::Roi if scene.roi.is_empty() => Some(
            "needs a region of interest: give [[roi]] polygon = [[x, y], ...] (or mask = \"FILE.png\" on a map) in the scene",
        ),
        Objective::Route if c.route.is_none() => Some("needs a route: give --route ROUTE.csv"),
        _ => None,
    };
    if let Some(m) = needs {
        return Err(Error::parameter("objective", c.objective.name(), m));
    }
    if c.resolved_search() == Search::Lattice
        && !crate::optimize::score::coverage::Coverage::supports(c.objective)
    {
        return Err(Error::parameter(
            "search",
            "lattice",
            format!(
                "the {} objective is not additive (its components change everywhere a marker moves); use --search sampled or an additive objective",
                c.objective.name()
            ),
        ));
    }
    if let Some(d) = c.candidate_spacing {
        if !(d.is_finite() && d > 0.0) {
            return Err(Error::parameter(
                "candidate_spacing",
                crate::fmt::short(d),
                "give a positive distance in scene units",
            ));
        }
        if c.resolved_search() != Search::Lattice {
            return Err(Error::parameter(
                "candidate_spacing",
                crate::fmt::short(d),
                format!(
                    "spaces the candidate markers of the search over candidates, and this sweep's search is the sampled one (--search sampled, or auto with the {} objective), which has none: leave it out, or give --search lattice",
                    c.objective.name()
                ),
            ));
        }
    }
    if c.resolved_search() == Search::Lattice {
        check_candidates(scene, c)?;
    }
    if c.search_resolution == Some(0) {
        return Err(Error::parameter(
            "search_resolution",
            0,
            "give at least 1 cell",
        ));
    }
    Ok(())
}

/// Refuses landmark counts that cannot be `d` apart in every mode asked
/// for: on the border at most perimeter / d of them; inside W at most as
/// many as disjoint discs of radius d / 2 fit in W grown by d / 2, whose
/// area is at most area + perimeter d / 2 + pi d^2 / 4 (Steiner's formula,
/// an upper bound for any polygon), and only one when d exceeds the
/// diagonal of W's bounding box.
fn spacing_fits(scene: &Scene, c: &SweepConfig, d: f64) -> Result<()> {
    let n = *c.landmarks.iter().max().expect("non-empty");
    let (area, per) = (scene.workspace.area(), scene.workspace.perimeter());
    let disc = std::f64::consts::PI * d * d / 4.0;
    let (lo, hi) = scene.workspace.bbox();
    let diag = (hi - lo).length();
    for &mode in &c.modes {
        let cap = match mode {
            PlacementMode::Border => (per / d).floor(),
            // No two points of W are farther apart than its box's diagonal.
            _ if d > diag => 1.0,
            _ => ((area + per * d / 2.0 + disc) / disc).floor(),
        };
        let cap = cap.min(usize::MAX as f64) as usize;
        if n <= cap {
            continue;
        }
        let room = match mode {
            PlacementMode::Border => format!("the border of {} is {per:.3} long", scene.origin),
            _ => format!("{} has an area of {area:.3}", scene.origin),
        };
        let advice = if cap < 2 {
            format!(
                "no two landmarks fit {d} apart there: give a min_distance below {} (--min-distance, or [optimize] min_distance)",
                crate::fmt::short(if mode == PlacementMode::Border {
                    per / 2.0
                } else {
                    diag
                })
            )
        } else {
            format!("ask for at most {cap}, or lower min_distance")
        };
        return Err(Error::parameter(
            "landmarks",
            n,
            format!(
                "{room} and holds at most {cap} landmarks {d} apart {} (d_lim: the min_distance of [optimize], or its default of 2% of the workspace diagonal); {advice}",
                if mode == PlacementMode::Border {
                    "along it"
                } else {
                    "inside it"
                }
            ),
        ));
    }
    Ok(())
}

/// The spacings of a sweep's two sets of candidates, from the scene's
/// cell and the search grid's: the candidates the rows' bounds cover and
/// the returned placements lie on, along the walls every
/// `--candidate-spacing` (default: the scene's cell size), and those the
/// search over candidates runs over on the search grid, no closer than its
/// cell (it could not tell closer ones apart; its placement is then moved
/// among the first set on the scene's grid). The inside lattice of both
/// sets has the second spacing.
pub(crate) fn candidate_spacings(c: &SweepConfig, scene_cell: f64, search_cell: f64) -> (f64, f64) {
    let along = c.candidate_spacing.unwrap_or(scene_cell);
    (along, along.max(search_cell))
}

/// The bytes the candidates of `mode` could need at most, and how many
/// there could be: along the walls every `along` and inside every
/// `inside`, per candidate its footprint (8 bytes a cell, at most
/// `footprint_cells`), its neighbours closer than d_lim (4 bytes each) and
/// 64 bytes of its own.
fn candidate_bytes(
    scene: &Scene,
    c: &SweepConfig,
    mode: PlacementMode,
    (along, inside): (f64, f64),
    footprint_cells: f64,
) -> (f64, f64) {
    use crate::optimize::score::candidates::most_candidates;
    let ws = &scene.workspace;
    let mut count = most_candidates(ws, PlacementMode::Border, along);
    if mode != PlacementMode::Border {
        count += most_candidates(ws, mode, inside);
    }
    let near = c
        .d_lim
        .map_or(0.0, |d| std::f64::consts::PI * (d / along + 1.0).powi(2));
    (
        count * (8.0 * footprint_cells + 4.0 * near.min(count) + 64.0),
        count,
    )
}

/// At most how many cells of `g` a footprint of `scene` holds: the cells
/// of W, and no more than the sensors' reach covers.
fn footprint_cells(scene: &Scene, g: &crate::grid::Grid) -> f64 {
    let in_w = scene.workspace.area() / (g.h * g.h) + scene.workspace.perimeter() / g.h;
    let reach = scene.sensors.range().map_or(f64::INFINITY, |r| {
        std::f64::consts::PI * (r / g.h + 2.0).powi(2)
    });
    in_w.min(reach).min(g.cells() as f64)
}

/// Refuses a spacing of candidate markers (`--candidate-spacing`, default
/// the scene's cell size) whose candidates could not be held in memory
/// ([`candidate_bytes`], an upper bound), before any is made: the
/// candidates of the bound with their footprints on the scene's grid, and
/// where they differ, those of the search with theirs on the search grid
/// ([`candidate_spacings`]); saying how many there would be and the least
/// spacing that fits.
fn check_candidates(scene: &Scene, c: &SweepConfig) -> Result<()> {
    let scene_grid = crate::grid::Grid::new(scene)?;
    let mut search = scene.clone();
    if let Some(r) = c.search_resolution
        && scene_grid.nx.max(scene_grid.ny) > r as usize
    {
        search.grid.cells = crate::scene::CellSpec::Resolution(r);
    }
    let search_grid = crate::grid::Grid::new(&search)?;
    let (h0, h1) = (scene_grid.h, search_grid.h);
    let spacing = c.candidate_spacing.unwrap_or(h0);
    let (cells0, cells1) = (
        footprint_cells(scene, &scene_grid),
        footprint_cells(scene, &search_grid),
    );
    let limit = (crate::memory::memory_limit_mib() << 20) as f64;
    for &mode in &c.modes {
        let bytes = |along: f64| {
            let coarse = along.max(h1);
            let (fine, count) = candidate_bytes(scene, c, mode, (along, coarse), cells0);
            let distinct = coarse != along || h1 != h0;
            let searched = if distinct {
                candidate_bytes(scene, c, mode, (coarse, coarse), cells1).0
            } else {
                0.0
            };
            (fine + searched, count)
        };
        let (need, count) = bytes(spacing);
        if need <= limit {
            continue;
        }
        // The least spacing that fits, by bisection (fewer candidates the
        // wider they are spaced); up to the box's diagonal, one candidate.
        let (lo, hi) = scene.workspace.bbox();
        let (mut a, mut b) = (spacing, (hi - lo).length().max(spacing));
        for _ in 0..100 {
            let m = (a * b).sqrt();
            if bytes(m).0 <= limit { b = m } else { a = m }
        }
        let short = crate::fmt::short;
        return Err(Error::parameter(
            "candidate_spacing",
            short(spacing),
            format!(
                "{}the {} candidates of {} would be up to {}, whose footprints on the scene's grid ({} cells of W each at most) and on the search grid could need up to {} MiB, more than the {} MiB this process may use; give a spacing of at least {}",
                if c.candidate_spacing.is_none() {
                    "(the default: the scene's cell size) "
                } else {
                    ""
                },
                mode.name(),
                scene.origin,
                short(count.ceil()),
                short(cells0.ceil()),
                short((need / (1u64 << 20) as f64).ceil()),
                short(limit / (1u64 << 20) as f64),
                short(up_to_3_digits(b)),
            ),
        ));
    }
    Ok(())
}

/// `x` > 0 rounded up to three significant digits.
fn up_to_3_digits(x: f64) -> f64 {
    let p = 10f64.powf(x.log10().floor() - 2.0);
    (x / p).ceil() * p
}

/// Refuses a population whose members' counts cannot be held: every member
/// and child keeps one byte per voxel of the search grid (the scene's grid
/// bounds it from above).
pub(super) fn check_population_memory(c: &SweepConfig, engine: &Engine) -> Result<()> {
    let g = engine.grid();
    let voxels = match c.search_resolution {
        Some(r) => {
            let (nx, ny) = (g.nx as f64, g.ny as f64);
            let s = (r as f64 / nx.max(ny)).min(1.0);
            (nx * s).ceil() * (ny * s).ceil() * g.layers as f64
        }
        None => g.voxels() as f64,
    };
    let members = c.population as f64 * 1.5 + 64.0;
    let need_mib = members * voxels / (1u64 << 20) as f64;
    let limit = crate::memory::memory_limit_mib();
    if need_mib > limit as f64 {
        return Err(Error::parameter(
            "population",
            c.population,
            format!(
                "its members' counts need about {} MiB ({} voxels each), more than the {limit} MiB allowed; lower the population or search on a coarser grid",
                crate::fmt::short(need_mib.ceil()),
                crate::fmt::short(voxels)
            ),
        ));
    }
    Ok(())
}
