//! The optimiser's second layer: how a search moves. Imports the layer
//! below ([`super::score`]) and the placement ([`super::space`]), never
//! the sweep above it.
//!
//! - [`moves`]: every move of a placement (draws, mutations, Gaussian
//!   steps, relocations, repairs that keep the spacing).
//! - [`construct`]: the one greedy construction (the baseline's, the GA's
//!   first member and the local search's), resumable at chunk boundaries.
//! - [`mod@greedy`]: the greedy baseline (the construction, then
//!   improving single moves).
//! - [`ils`]: the iterated local search's knobs and state.
//! - [`genetic`]: the genetic algorithm's operators (tournament,
//!   crossover, children).
//! - [`driver`]: the search driver ([`driver::Driver`]): its first member
//!   built greedily, then a local search or a genetic algorithm, chosen per
//!   objective by [`driver::DriverParams::for_objective`]; its saved state.
//! - [`climber`]: the random-restart hill climber (a yardstick).
//! - [`lattice`]: the search over candidates with exact gains (greedy
//!   with groups of up to l, swaps, pair swaps) and the exhaustive search
//!   of tiny cases.
//! - [`candidate_search`]: one run's search over candidates as a sweep
//!   runs it ([`candidate_search::CandidateSearch`], its record, bound and
//!   proof).
//! - [`choice`]: which search a sweep runs ([`choice::Search`], `auto`
//!   resolved per objective).

pub mod candidate_search;
pub mod choice;
pub mod climber;
pub mod construct;
pub mod driver;
pub mod genetic;
pub mod greedy;
pub mod ils;
pub mod lattice;
pub mod local;
pub mod moves;
pub mod params;
