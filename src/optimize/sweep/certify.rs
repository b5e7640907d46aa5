//! The rows' bound on the scene's grid: the grid the
//! target is judged on and `build`/`evaluate` report. The search over
//! candidates runs on the search grid; here the same candidates'
//! footprints are made once per mode on the scene's grid, and each row's
//! bound is the first-order LP solve of the relaxation there
//! ([`crate::optimize::score::bound`], [`crate::optimize::score::lp`]). So
//! "no n of these positions scores above BOUND on this grid" is a
//! statement about the grid the user is given. When the search grid is the
//! scene's, the search's own bound is that bound.
//!
//! Owns which grid a row's bound covers; never searches.

use crate::engine::Engine;
use crate::error::Result;
use crate::optimize::score::bound::Bound;
use crate::optimize::score::evaluator::Objective;
use crate::optimize::score::lp::LpParams;
use crate::optimize::search::candidate_search::CandidateSearch;
use crate::route::Route;
use crate::scene::{PlacementMode, Roi};

/// How far each row's LP is solved on the scene's grid: within 0.5% of
/// its optimum (the bound is valid at every step; this caps the time).
pub const ROW_LP: LpParams = LpParams {
    tol: 5e-3,
    max_steps: 20_000,
    stop_below: None,
    stop_above: None,
};

/// The candidates' relaxations on the scene's grid, one per mode, made on
/// first use.
#[derive(Default)]
pub(super) struct Certificates {
    bounds: Vec<(PlacementMode, Bound)>,
}

impl Certificates {
    /// The bound on `scene_engine`'s grid of any `n` of `cs`'s candidates
    /// for `objective` (`search_engine`: `None` when the search ran on
    /// the scene's grid, whose bound is `search_bound`).
    #[allow(clippy::too_many_arguments)]
    pub(super) fn row_bound(
        &mut self,
        cs: &CandidateSearch,
        scene_engine: &Engine,
        searched_on_scene_grid: bool,
        objective: Objective,
        (roi, route): (&[Roi], Option<&Route>),
        n: usize,
        search_bound: f64,
    ) -> Result<f64> {
        if searched_on_scene_grid {
            return Ok(search_bound);
        }
        let i = match self.bounds.iter().position(|b| b.0 == cs.mode) {
            Some(i) => i,
            None => {
                // The markers already installed held fixed, as there.
                let (fp, fixed) = cs.footprints_on(scene_engine)?;
                let e = scene_engine;
                let b = Bound::with_fixed(
                    &fp,
                    fixed,
                    e.grid(),
                    objective,
                    e.min_landmarks(),
                    (e.workspace(), roi, route),
                )?;
                self.bounds.push((cs.mode, b));
                self.bounds.len() - 1
            }
        };
        Ok(self.bounds[i].1.lp_bound(n, &ROW_LP))
    }
}
