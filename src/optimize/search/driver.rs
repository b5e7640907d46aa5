//! The search driver, [`Driver`] (it runs the local search by default, the
//! GA for some objectives): a first member built greedily with
//! a share of the budget (from the warm start of `--target` when there is
//! one), then one of two searches ([`super::choice::Search`]). Both spend a budget of
//! evaluations and are deterministic for a seed: every random draw is made
//! on one thread in a fixed order, and batches are scored in parallel but
//! returned in order. The state is saved after every step (a generation)
//! and a resumed run continues identically.
//!
//! What `optimize` runs depends on the objective
//! ([`DriverParams::for_objective`]): the local search for accuracy, the GA for
//! the others ([`super::ils`] has the local search's moves). Why, with the
//! measurements: BENCHMARKS.md, "Search quality".
//!
//! The two searches add their generations to the driver in files of
//! their own: [`super::genetic`] (the GA) and [`super::local`] (the local
//! search); the driver owns the run's state, its first member, the chunks
//! a generation is scored in and what a stop keeps.

use super::construct::{self, Built, Construction, Knobs, Poll};
use super::ils::IlsState;
pub use super::params::{DriverMethod, DriverParams, check_settings};
use crate::error::Result;
use crate::optimize::rng::Rng;
use crate::optimize::score::evaluator::Evaluator;
use crate::optimize::score::scored::{Job, Scored};
use crate::optimize::space::{Gene, Member, Space};
use serde::{Deserialize, Serialize};

/// Everything a run of the search driver needs to continue: saved after
/// every generation (state.json's `current.driver`).
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct DriverState {
    pub n: usize,
    pub population_size: usize,
    pub budget: u64,
    pub generation: u64,
    pub evaluations: u64,
    pub rng: Rng,
    /// Current population, best first.
    pub population: Vec<Member>,
    pub best: Option<Member>,
    /// (evaluations, best value) after each generation.
    pub history: Vec<(u64, f64)>,
    /// Generations since the best last improved.
    pub stale: u64,
    pub params: DriverParams,
    /// A placement of n - 1 landmarks to start from (`--target`: the best
    /// of the run before): the initial population's first member is it
    /// plus one landmark drawn beside it.
    pub warm_start: Option<Vec<Gene>>,
    /// The local search's state ([`DriverMethod::Ils`], after its first member).
    pub ils: Option<IlsState>,
    /// The first member's construction while the first generation is not
    /// whole: its progress at the last chunk boundary, what a resumed run
    /// goes on from ([`Driver::step_polled`]).
    pub building: Option<Construction>,
}

/// Candidates scored between two questions whether to stop (at least; more
/// on many cores): a fraction of a second at the evaluator's speed.
const STOP_POLL_JOBS: usize = 64;

/// A run of the search driver in progress: its state plus the scored population (counts kept
/// in memory for incremental children; not saved).
pub struct Driver<'s> {
    pub space: &'s Space<'s>,
    pub state: DriverState,
    pub(super) scored: Vec<Scored>,
    /// Children per generation.
    pub(super) offspring: usize,
    /// Counts of the local search's current placement ([`DriverMethod::Ils`]).
    pub(super) current: Option<Scored>,
    /// Counts of the construction under way (`state.building`).
    building: construct::Kept,
}

/// What [`Driver::first_member`] made.
pub(super) enum First {
    Built(Box<Built>),
    None,
    Stopped,
}

impl<'s> Driver<'s> {
    /// A fresh run, not yet initialised (the first [`Driver::step`] scores the
    /// initial population).
    pub fn new(
        space: &'s Space<'s>,
        n: usize,
        population: usize,
        budget: u64,
        rng: Rng,
    ) -> Result<Driver<'s>> {
        check_settings(n, population, budget)?;
        Ok(Driver {
            space,
            state: DriverState {
                n,
                population_size: population,
                budget,
                generation: 0,
                evaluations: 0,
                rng,
                population: Vec::new(),
                best: None,
                history: Vec::new(),
                stale: 0,
                params: DriverParams::default(),
                warm_start: None,
                ils: None,
                building: None,
            },
            scored: Vec::new(),
            offspring: (population / 2).max(1),
            current: None,
            building: construct::Kept::default(),
        })
    }

    /// A local search ([`DriverMethod::Ils`], [`DriverParams::default`]) from the
    /// placement `genes` (the search over candidates' answer), its first
    /// generation the start scored (one evaluation).
    pub fn from_placement(
        space: &'s Space<'s>,
        genes: Vec<Gene>,
        population: usize,
        budget: u64,
        rng: Rng,
        ev: &mut Evaluator,
    ) -> Result<Driver<'s>> {
        let mut driver = Driver::new(space, genes.len(), population, budget, rng)?
            .with_params(DriverParams::default());
        let s = ev.evaluate(&genes.iter().map(|g| g.pos()).collect::<Vec<_>>())?;
        let m = Member {
            value: space.rank(&genes, s.fitness.value),
            genes,
        };
        driver.state.ils = Some(IlsState::new(m.clone(), &driver.state.params.ils));
        driver.state.population = vec![m];
        driver.current = Some(s);
        driver.close_generation(1);
        Ok(driver)
    }

    /// The same run warm-started from a placement of fewer landmarks
    /// (before its first step; ignored unless it has fewer than n).
    pub fn with_warm_start(mut self, start: Vec<Gene>) -> Driver<'s> {
        if start.len() < self.state.n {
            self.state.warm_start = Some(start);
        }
        self
    }

    /// The same run with other knobs (before its first step).
    pub fn with_params(mut self, params: DriverParams) -> Driver<'s> {
        self.state.params = params;
        self
    }

    /// Continues a saved run: the population is scored again (not counted in
    /// the budget; scores are a function of positions, so they are the same).
    pub fn resume(
        space: &'s Space<'s>,
        state: DriverState,
        ev: &mut Evaluator,
    ) -> Result<Driver<'s>> {
        let mut driver = Driver::new(
            space,
            state.n,
            state.population_size,
            state.budget,
            state.rng.clone(),
        )?;
        // The local search needs only its current placement's counts.
        let rescored: Vec<&Member> = match &state.ils {
            Some(ils) => ils.current.iter().collect(),
            None => state.population.iter().collect(),
        };
        let jobs: Vec<Job> = rescored.iter().map(|m| Job::fresh(m.positions())).collect();
        let scored = ev.evaluate_batch(&jobs)?;
        ev.evaluations -= jobs.len() as u64;
        match state.ils {
            Some(_) => driver.current = scored.into_iter().next(),
            None => driver.scored = scored,
        }
        driver.state = state;
        Ok(driver)
    }

    pub fn done(&self) -> bool {
        self.state.evaluations >= self.state.budget
    }

    /// One generation (the first call scores the initial population).
    /// Returns the number of evaluations it spent.
    pub fn step(&mut self, ev: &mut Evaluator) -> Result<u64> {
        let spent = self.step_until(ev, &mut |_| true)?;
        Ok(spent.expect("a generation that is never asked to stop completes"))
    }

    /// One generation, scored a chunk at a time: between chunks
    /// `keep_going(evaluations so far in this generation)` is asked, and
    /// when it says no the generation is abandoned and the run is left as it
    /// was before it (`Ok(None)`), so that a stop comes within a chunk's
    /// time, not a generation's, and a resumed run repeats the generation
    /// with the same draws.
    pub fn step_until(
        &mut self,
        ev: &mut Evaluator,
        keep_going: &mut dyn FnMut(u64) -> bool,
    ) -> Result<Option<u64>> {
        let before = self.state.clone();
        let mut poll = |spent| match keep_going(spent) {
            true => Poll::Go,
            false => Poll::Stop,
        };
        let done = self.step_polled(ev, &mut poll)?;
        if done.is_none() {
            self.state = before;
            self.building.clear();
        }
        Ok(done)
    }

    /// [`Driver::step_until`], asking `poll` between chunks, except that the
    /// first member's construction is not abandoned: stopped (or paused
    /// for a checkpoint, [`Poll::Save`]) between two of its chunks, it
    /// keeps its progress in `state.building`, and the next call (or a run
    /// resumed from the state) goes on from there with the same draws. The
    /// rest of a generation stopped within it is abandoned as by
    /// [`Driver::step_until`]; [`Poll::Save`] lets it go on.
    pub fn step_polled(
        &mut self,
        ev: &mut Evaluator,
        poll: &mut dyn FnMut(u64) -> Poll,
    ) -> Result<Option<u64>> {
        if self.done() {
            return Ok(Some(0));
        }
        let before = self.state.clone();
        let done = match self.state.params.method {
            DriverMethod::Genetic => self.generation(ev, poll)?,
            DriverMethod::Ils => self.ils_generation(ev, poll)?,
        };
        match done {
            Some(spent) => {
                self.state.building = None;
                Ok(Some(spent))
            }
            None => {
                let progress = self.state.building.take();
                self.state = before;
                self.state.building = progress;
                Ok(None)
            }
        }
    }

    /// Evaluations this run has spent: its whole generations', and a
    /// construction's under way.
    pub fn spent(&self) -> u64 {
        let building = self.state.building.as_ref();
        self.state.evaluations + building.map_or(0, |b| b.spent)
    }

    /// Scores jobs a chunk at a time (see [`Driver::step_until`]); `None` when
    /// stopped, the chunks scored so far recycled.
    pub(super) fn score_chunked(
        ev: &mut Evaluator,
        jobs: &[Job],
        poll: &mut dyn FnMut(u64) -> Poll,
    ) -> Result<Option<Vec<Scored>>> {
        let chunk = (8 * rayon::current_num_threads()).max(STOP_POLL_JOBS);
        let mut out = Vec::with_capacity(jobs.len());
        for part in jobs.chunks(chunk) {
            if !out.is_empty() && poll(out.len() as u64) == Poll::Stop {
                return Ok(None);
            }
            out.extend(ev.evaluate_batch(part)?);
        }
        Ok(Some(out))
    }

    /// Counts a whole generation: its evaluations, the best so far (the
    /// population's first member, when better) and the history.
    pub(super) fn close_generation(&mut self, spent: u64) {
        self.state.evaluations += spent;
        self.state.generation += 1;
        let top = &self.state.population[0];
        if self.state.best.as_ref().is_none_or(|b| top.value > b.value) {
            self.state.best = Some(top.clone());
            self.state.stale = 0;
        } else {
            self.state.stale += 1;
        }
        let best = self.state.best.as_ref().map_or(0.0, |b| b.value);
        self.state.history.push((self.state.evaluations, best));
    }

    /// The initial population's first member: built greedily (from the
    /// warm start when there is one) with the `greedy` share of the budget
    /// when that leaves room for the rest of the population; else, with a
    /// warm start, the start plus one landmark drawn beside it; else none.
    /// A construction under way (`state.building`) goes on.
    pub(super) fn first_member(
        &mut self,
        ev: &mut Evaluator,
        size: usize,
        left: usize,
        poll: &mut dyn FnMut(u64) -> Poll,
    ) -> Result<First> {
        if self.state.building.is_none() {
            let n = self.state.n;
            let start = match &self.state.warm_start {
                Some(warm) if self.state.generation == 0 => warm.clone(),
                _ => Vec::new(),
            };
            if size == 0 || self.state.generation != 0 {
                return Ok(First::None);
            }
            let adding = n - start.len();
            let per = construct::per_step(self.state.budget, self.state.params.greedy, adding);
            let greedy_on = self.state.params.greedy > 0.0 && per * adding < left;
            let per = if greedy_on {
                per
            } else if start.is_empty() {
                return Ok(First::None);
            } else {
                1
            };
            let knobs = match self.state.params.method {
                DriverMethod::Genetic => Knobs::BASELINE,
                DriverMethod::Ils => Knobs {
                    refine: self.state.params.ils.refine,
                    reuse: self.state.params.ils.reuse,
                },
            };
            let rng = self.state.rng.clone();
            self.state.building = Some(Construction::new(&start, n, per, knobs, rng));
        }
        let c = self.state.building.as_mut().expect("a construction");
        Ok(
            match construct::construct(self.space, ev, c, &mut self.building, poll)? {
                Some(b) => {
                    // The run's stream goes on after the construction's.
                    self.state.rng = c.rng.clone();
                    First::Built(Box::new(b))
                }
                None => First::Stopped,
            },
        )
    }

    /// The best member so far.
    pub fn best(&self) -> Option<&Member> {
        self.state.best.as_ref()
    }
}
