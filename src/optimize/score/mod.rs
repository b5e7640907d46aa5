//! The optimiser's first layer: what a placement scores. Imports nothing
//! of the layers above it (`search`, `sweep`); below it only the
//! placement itself ([`super::space`]) and the engine's stages.
//!
//! - [`evaluator`]: the fast evaluator (cached per-landmark footprints,
//!   incremental counts, components of many candidates in parallel); it
//!   only calls the engine's stages and never computes visibility itself.
//! - [`scored`]: what the evaluator hands out: the objectives, a
//!   candidate's measures ([`scored::Fitness`]) and its counts
//!   ([`scored::Scored`]), a job to score.
//! - `held`: where a candidate's counts are (host, device, or not made
//!   yet: a recipe made on first use).
//! - `device`: the evaluator's device path (children derived from a base
//!   scored on the GPU in one submission, for cost and volume); whether
//!   an engine scores there by default is the engine's to say
//!   ([`crate::engine::Engine::scores_on_device_by_default`]).
//! - [`focus`]: the cells of regions of interest and the voxels of a
//!   route that the roi and route objectives read.
//! - [`candidates`]: candidate markers on a lattice (along the walls
//!   every spacing plus every corner; inside, a lattice) and their sparse
//!   footprints on the search grid.
//! - [`coverage`]: exact incremental evaluation over candidates: counts
//!   changed one footprint at a time, the exact gain of adding or removing
//!   one candidate for the additive objectives.
//! - [`bound`]: an upper bound on the objective of n candidates (the
//!   Lagrangian dual of the linear relaxation).

pub mod bound;
pub mod candidates;
pub mod coverage;
mod device;
pub mod evaluator;
pub mod focus;
mod held;
pub mod lp;
pub mod scored;
