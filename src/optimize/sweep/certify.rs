//! The candidates the rows' bounds cover, on the scene's grid: the grid
//! the target is judged on and `build`/`evaluate` report. The search over
//! candidates may run on a coarser search grid over sparser candidates;
//! here the candidates of the statement (along the walls every
//! `--candidate-spacing`, default the scene's cell size:
//! `super::settings::candidate_spacings`) get their footprints on the
//! scene's grid, once per mode, and each row's bound is the first-order LP
//! solve of the relaxation there ([`crate::optimize::score::bound`],
//! [`crate::optimize::score::lp`]); the runner moves the search's
//! placement among them on that grid, so that the returned placement lies
//! on them and "no n of these positions scores above BOUND on this grid"
//! holds of it too. When the search ran over those very candidates on the
//! scene's grid, its own candidates and bound are these. Markers already
//! installed (`--existing`) follow the candidates in `positions` and
//! `footprints` and are held at 1 in the bound, as in the search's.
//!
//! Owns which candidates and grid a row's bound covers; never searches.

use crate::engine::Engine;
use crate::error::Result;
use crate::optimize::score::bound::Bound;
use crate::optimize::score::candidates::{CandidateSet, Footprints};
use crate::optimize::score::evaluator::Objective;
use crate::optimize::score::lp::LpParams;
use crate::optimize::search::candidate_search::{CandidateSearch, footprints_with};
use crate::optimize::space::Space;
use crate::route::Route;
use crate::scene::{PlacementMode, Roi};
use glam::DVec2;

/// How far each row's LP is solved on the scene's grid: within 0.5% of
/// its optimum (the bound is valid at every step; this caps the time).
pub const ROW_LP: LpParams = LpParams {
    tol: 5e-3,
    max_steps: 20_000,
    stop_below: None,
    stop_above: None,
};

/// The candidates of one mode the rows' bounds cover, with their
/// footprints and relaxation on the scene's grid.
pub(super) struct Certified {
    pub set: CandidateSet,
    /// The candidates' positions and footprints, then the fixed markers'.
    pub positions: Vec<DVec2>,
    pub footprints: Footprints,
    pub bound: Bound,
}

/// What a search's statement covers, per mode, made on first use: `None`
/// where the search's own candidates on the scene's grid are it.
#[derive(Default)]
pub(super) struct Certificates {
    sets: Vec<(PlacementMode, Option<Certified>)>,
}

/// What [`Certificates::of`] needs to make a mode's candidates.
pub(super) struct Making<'a> {
    pub space: &'a Space<'a>,
    pub scene_engine: &'a Engine,
    /// The search ran on the scene's grid.
    pub on_scene_grid: bool,
    /// Along the walls, and of the inside lattice (the search's).
    pub spacings: (f64, f64),
    pub objective: Objective,
    pub focus: (&'a [Roi], Option<&'a Route>),
}

impl Certificates {
    /// The candidates of `cs`'s mode the rows' bounds cover (`None`: the
    /// search's own, `cs`), made on first use.
    pub(super) fn of(&mut self, cs: &CandidateSearch, m: &Making) -> Result<Option<&Certified>> {
        let i = match self.sets.iter().position(|s| s.0 == cs.mode) {
            Some(i) => i,
            None => {
                let (along, inside) = m.spacings;
                let own = m.on_scene_grid && along == cs.set.spacing;
                let made = if own {
                    None
                } else {
                    let set = CandidateSet::with_inside(m.space, along, inside)?;
                    let (e, fixed) = (m.scene_engine, m.space.fixed());
                    // The markers already installed held fixed, as there.
                    let footprints = footprints_with(&set, fixed, e)?;
                    let bound = Bound::with_fixed(
                        &footprints,
                        fixed.len(),
                        e.grid(),
                        m.objective,
                        e.min_landmarks(),
                        (e.workspace(), m.focus.0, m.focus.1),
                    )?;
                    let positions = set.positions().into_iter().chain(fixed.iter().copied());
                    Some(Certified {
                        positions: positions.collect(),
                        set,
                        footprints,
                        bound,
                    })
                };
                self.sets.push((cs.mode, made));
                self.sets.len() - 1
            }
        };
        Ok(self.sets[i].1.as_ref())
    }

    /// The bound on the scene's grid of any `n` of the candidates of `cs`'s
    /// mode (`search_bound`: the search's own, when it covers them).
    pub(super) fn row_bound(
        &mut self,
        cs: &CandidateSearch,
        m: &Making,
        n: usize,
        search_bound: f64,
    ) -> Result<f64> {
        Ok(match self.of(cs, m)? {
            Some(c) => c.bound.lp_bound(n, &ROW_LP),
            None => search_bound,
        })
    }

    /// A bound on the scene's grid of any `n` of those candidates, solved
    /// only until it is below `x` (ruling `x` out) or cannot be (a primal
    /// point of the relaxation reaches `x`), or within 0.5%.
    pub(super) fn check(
        &mut self,
        cs: &CandidateSearch,
        m: &Making,
        n: usize,
        x: f64,
    ) -> Result<f64> {
        let p = LpParams {
            stop_below: Some(x),
            stop_above: Some(x),
            ..ROW_LP
        };
        Ok(match self.of(cs, m)? {
            Some(c) => c.bound.lp_bound(n, &p),
            None => cs.bound.lp_bound(n, &p),
        })
    }
}
