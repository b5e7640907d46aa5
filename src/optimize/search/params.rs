//! The search driver's knobs ([`DriverParams`]: which search runs after the
//! first member, the GA's knobs and the local search's), what `optimize`
//! runs per objective ([`DriverParams::for_objective`]), and the settings a run
//! refuses ([`check_settings`]). Plain data; never searches.

use super::ils::IlsParams;
use crate::error::{Error, Result};
use crate::optimize::score::scored::Objective;
use serde::{Deserialize, Serialize};

/// The GA's knobs. [`DriverParams::default`] is what `optimize` runs; the
/// `ga_vs_climber` example varies them (BENCHMARKS.md has what was tried).
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub struct DriverParams {
    /// Tournament size.
    pub tournament: usize,
    /// Probability of crossover (else the child copies its first parent).
    pub crossover: f64,
    /// Generations without improvement after which the population restarts
    /// from random placements (the best so far is kept aside).
    pub stagnation: u64,
    /// Share of children that are one-landmark moves of the best member.
    pub local: f64,
    /// Probability of a second mutated landmark.
    pub second_mutation: f64,
    /// Share of the budget spent building the initial population's first
    /// member greedily ([`super::construct`], from the warm start
    /// when there is one); 0: every initial member is random.
    pub greedy: f64,
    /// Share of the other initial members that are one-landmark moves of
    /// the greedy first member (the rest are random).
    pub around: f64,
    /// What searches after the first member.
    pub method: DriverMethod,
    /// The knobs of [`DriverMethod::Ils`].
    pub ils: IlsParams,
}

/// What a [`super::driver::Driver`] runs after its first member ("ga" or
/// "ils"; not the sweep's choice of search, [`super::choice::Search`]).
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum DriverMethod {
    /// The genetic algorithm (a population; [`DriverParams`]' other knobs);
    /// "ga" in state.json.
    #[serde(rename = "ga")]
    Genetic,
    /// Iterated local search of the first member ([`super::ils`]).
    Ils,
}

impl Default for DriverParams {
    /// What `optimize` runs: [`DriverMethod::Ils`] from a greedy first member
    /// built with half the budget, each new landmark's candidates a quarter
    /// steps around the best and a quarter of the sampled ones the best
    /// that the landmark before left, the last 30% of the budget a pattern
    /// search, and 30% of the local search's relocations to a free vertex
    /// of W ([`IlsParams::default`]). The GA knobs (used by [`DriverMethod::Genetic`])
    /// are those tuned for it before. What was tried and measured, with
    /// the `ga_vs_climber` example: BENCHMARKS.md, "Search quality".
    fn default() -> DriverParams {
        DriverParams {
            tournament: 3,
            crossover: 0.9,
            stagnation: 1000,
            local: 0.5,
            second_mutation: 0.3,
            greedy: 0.5,
            around: 0.0,
            method: DriverMethod::Ils,
            ils: IlsParams::default(),
        }
    }
}

impl DriverParams {
    /// What `optimize` runs for `objective`: the search that measured better
    /// for it. [`DriverParams::default`] (the local search) for
    /// [`Objective::Accuracy`], optimize's default objective; for the
    /// others the GA with a quarter-budget greedy first member, the default
    /// before: with cost it stays ahead of the local search on the harness
    /// (at least the better of climber and greedy in 45% of runs and within
    /// 0.95 in 82.5%, against 39% and 78%), and on a route or region whose
    /// score is 0 for every placement near the start single moves never
    /// leave that plateau, where the GA's random members do. The other
    /// objectives were not measured and keep the GA they had.
    pub fn for_objective(objective: Objective) -> DriverParams {
        match objective {
            Objective::Accuracy => DriverParams::default(),
            _ => DriverParams {
                method: DriverMethod::Genetic,
                greedy: 0.25,
                ..DriverParams::default()
            },
        }
    }
}

/// Refuses settings the GA cannot run with.
pub fn check_settings(n: usize, population: usize, budget: u64) -> Result<()> {
    if n == 0 {
        return Err(Error::parameter("landmarks", n, "give at least 1 landmark"));
    }
    if population < 2 {
        return Err(Error::parameter(
            "population",
            population,
            "a population needs at least 2 members",
        ));
    }
    if budget == 0 {
        return Err(Error::parameter(
            "budget",
            budget,
            "give at least 1 evaluation per run",
        ));
    }
    Ok(())
}
