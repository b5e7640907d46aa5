//! The optimiser's third layer: what a sweep runs and saves. One run per
//! (n, placement), with the search on a grid that may be coarser than the
//! scene's; the sampled search's best distinct placements are scored again
//! on the scene's grid ([`rerank`]), the search over candidates' placement
//! is moved among the bound's candidates there (`certify`), and the
//! placement returned is built with [`crate::engine::Engine::build`]. Imports the layers below it
//! ([`super::search`], [`super::score`]); nothing imports it but the
//! command line and the output layer.
//!
//! - [`saved`]: what state.json holds (the settings, the runs finished and
//!   the run in progress, warm starts, input digests).
//! - [`settings`]: the settings checked before any work, and each run's
//!   budget.
//! - [`state`]: a fresh state, its digest, and the checks of a state read
//!   back.
//! - [`target`]: which n a sweep runs next (with `--target`, a bracketing
//!   with bound checks) and what a `--target` sweep found.
//! - `certify`: the candidates the rows' bounds cover, on the scene's grid.
//! - [`existing`]: the markers already installed (`--existing`): how many,
//!   and what a user is told of them before the work.
//! - [`rerank`]: the best candidates scored again on the reported grid.
//! - [`record`]: what a sweep records of each run (results.json's rows).
//! - [`sink`]: what a sweep hands its caller (the hooks and the sink), the
//!   best placement as a scene, and a resumed sweep's catch-up of the
//!   files its earlier runs lack.
//! - `runner`: the runs themselves ([`run`]); its `over_candidates`, the
//!   runs over candidates and the bound checks.

mod certify;
pub mod existing;
pub mod record;
pub mod rerank;
mod runner;
pub mod saved;
pub mod settings;
pub mod sink;
pub mod state;
pub mod target;

pub use existing::{existing_count, existing_notes};
pub use record::{MeasureRow, RunResult};
pub use runner::{Outcome, file_stem, run};
pub use saved::{BoundCheck, CurrentRun, SweepConfig, SweepState, WarmStart};
pub use settings::{
    DEFAULT_BUDGET, DEFAULT_LANDMARKS, DEFAULT_POPULATION, DEFAULT_SEARCH_CELL,
    SEARCH_CELLS_AT_LEAST, d_lim_of, default_search_resolution, validate,
};
pub use sink::{CHECKPOINT_INTERVAL, Hooks, Progress, SweepSink, monotonic};
pub use state::{new_state, parse_state, state_digest};
pub use target::{TargetOutcome, fewest_by_bound, fewest_by_bounds, target_outcome};
