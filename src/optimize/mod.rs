//! Landmark placement (paper section 4): where should n landmarks go so that
//! the robot can localize in as much of the space as possible, in as few
//! separate pieces as possible?
//!
//! Three layers, each importing only the ones below it (tests/all/layering.rs
//! checks that no sub-modules import each other in a cycle):
//!
//! 1. [`score`]: what a placement scores: the evaluator ([`score::evaluator`],
//!    its counts held on the host or the device), the exact gains over
//!    candidate markers ([`score::coverage`]), and the bound
//!    ([`score::bound`]).
//! 2. [`search`]: how a search moves: the moves ([`search::moves`]), the one
//!    construction ([`search::construct`]), the greedy baseline, the local
//!    search, the GA, the search driver ([`search::driver`]), the hill
//!    climber, and the search over candidates ([`search::lattice`],
//!    [`search::candidate_search`]); which search a sweep runs
//!    ([`search::choice`]).
//! 3. [`sweep`]: what a sweep runs and saves: its settings, saved state,
//!    runs, `--target`, the re-ranking on the reported grid and the records
//!    of each run.
//!
//! Beneath all three: [`space`] (where landmarks may go, a placement's
//! genes and spacing) and [`rng`] (the seeded portable RNG; same seed and
//! backend, same result).

pub mod rng;
pub mod score;
pub mod search;
pub mod space;
pub mod sweep;
pub mod zones;

pub use crate::scene::PlacementMode;
pub use rng::Rng;
pub use score::evaluator::Evaluator;
pub use score::scored::{Fitness, Job, Objective, Scored};
pub use search::choice::Search;
pub use search::climber::hill_climb;
pub use search::driver::{Driver, DriverMethod, DriverParams, DriverState};

pub use search::greedy::greedy;
pub use search::ils::IlsParams;
pub use space::{DEFAULT_MIN_DISTANCE_SHARE, Gene, Member, Space, default_min_distance};
pub use sweep::{SweepConfig, SweepState};
