//! The default search's driver, [`Ga`]: a first member built greedily with
//! a share of the budget (from the warm start of `--target` when there is
//! one), then one of two searches ([`Search`]). Both spend a budget of
//! evaluations and are deterministic for a seed: every random draw is made
//! on one thread in a fixed order, and batches are scored in parallel but
//! returned in order. The state is saved after every step (a generation)
//! and a resumed run continues identically.
//!
//! What `optimize` runs depends on the objective
//! ([`GaParams::for_objective`]): the local search for accuracy, the GA for
//! the others ([`super::ils`] has the local search's moves). Why, with the
//! measurements: BENCHMARKS.md, "Search quality".
//!
//! [`Search::Ga`] (what states saved before the choice existed run): a
//! population of placements; tournament selection; crossover that swaps
//! landmarks between the two parents (after pairing each landmark of one
//! parent with the nearest of the other, so that a swap exchanges
//! landmarks that play the same role); mutation that moves one landmark a
//! little or jumps it (sometimes two); elitism by plus selection (each
//! generation, half a population of children compete with their parents).
//! Half of the children are one-landmark moves of the best member.
//! Children are scored from their first parent's counts (only the
//! landmarks that differ are updated). The initial population's first
//! member is built greedily ([`super::construct`]); the others are
//! random.

use super::construct::{self, Built, Construction, Knobs, Poll};
use super::fitness::{Evaluator, Job, Objective, Scored};
use super::ils::{IlsParams, IlsState};
use super::rng::Rng;
use super::space::{Gene, Space};
use crate::error::{Error, Result};
use glam::DVec2;
use serde::{Deserialize, Serialize};

/// The GA's knobs. [`GaParams::default`] is what `optimize` runs; the
/// `ga_vs_climber` example varies them (BENCHMARKS.md has what was tried).
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
#[serde(default)]
pub struct GaParams {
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
    /// What searches after the first member. A state saved before there
    /// was a choice ran the GA, and goes on with it.
    #[serde(default = "Search::saved")]
    pub search: Search,
    /// The knobs of [`Search::Ils`].
    pub ils: IlsParams,
}

/// The search a [`Ga`] runs after its first member.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum Search {
    /// The genetic algorithm (a population; [`GaParams`]' other knobs).
    Ga,
    /// Iterated local search of the first member ([`super::ils`]).
    Ils,
}

impl Search {
    fn saved() -> Search {
        Search::Ga
    }
}

impl Default for GaParams {
    /// What `optimize` runs: [`Search::Ils`] from a greedy first member
    /// built with half the budget, each new landmark's candidates a quarter
    /// steps around the best and a quarter of the sampled ones the best
    /// that the landmark before left, the last 30% of the budget a pattern
    /// search, and 30% of the local search's relocations to a free vertex
    /// of W ([`IlsParams::default`]). The GA knobs (used by [`Search::Ga`])
    /// are those tuned for it before. What was tried and measured, with
    /// the `ga_vs_climber` example: BENCHMARKS.md, "Search quality".
    fn default() -> GaParams {
        GaParams {
            tournament: 3,
            crossover: 0.9,
            stagnation: 1000,
            local: 0.5,
            second_mutation: 0.3,
            greedy: 0.5,
            around: 0.0,
            search: Search::Ils,
            ils: IlsParams::default(),
        }
    }
}

impl GaParams {
    /// What `optimize` runs for `objective`: the search that measured better
    /// for it. [`GaParams::default`] (the local search) for
    /// [`Objective::Accuracy`], optimize's default objective; for the
    /// others the GA with a quarter-budget greedy first member, the default
    /// before: with cost it stays ahead of the local search on the harness
    /// (at least the better of climber and greedy in 45% of runs and within
    /// 0.95 in 82.5%, against 39% and 78%), and on a route or region whose
    /// score is 0 for every placement near the start single moves never
    /// leave that plateau, where the GA's random members do. The other
    /// objectives were not measured and keep the GA they had.
    pub fn for_objective(objective: Objective) -> GaParams {
        match objective {
            Objective::Accuracy => GaParams::default(),
            _ => GaParams {
                search: Search::Ga,
                greedy: 0.25,
                ..GaParams::default()
            },
        }
    }
}

/// One member of a population.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct Member {
    pub genes: Vec<Gene>,
    pub value: f64,
}

impl Member {
    pub fn positions(&self) -> Vec<DVec2> {
        self.genes.iter().map(|g| g.pos()).collect()
    }
}

/// Everything a GA run needs to continue: saved after every generation.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct GaState {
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
    #[serde(default)]
    pub stale: u64,
    #[serde(default)]
    pub params: GaParams,
    /// A placement of n - 1 landmarks to start from (`--target`: the best
    /// of the run before): the initial population's first member is it
    /// plus one landmark drawn beside it.
    #[serde(default)]
    pub seed: Option<Vec<Gene>>,
    /// The local search's state ([`Search::Ils`], after its first member).
    #[serde(default)]
    pub ils: Option<IlsState>,
    /// The first member's construction while the first generation is not
    /// whole: its progress at the last chunk boundary, what a resumed run
    /// goes on from ([`Ga::step_polled`]).
    #[serde(default)]
    pub building: Option<Construction>,
}

/// Candidates scored between two questions whether to stop (at least; more
/// on many cores): a fraction of a second at the evaluator's speed.
const STOP_POLL_JOBS: usize = 64;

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

/// A GA run in progress: its state plus the scored population (counts kept
/// in memory for incremental children; not saved).
pub struct Ga<'s> {
    pub space: &'s Space<'s>,
    pub state: GaState,
    scored: Vec<Scored>,
    /// Children per generation.
    offspring: usize,
    /// Counts of the local search's current placement ([`Search::Ils`]).
    pub(super) current: Option<Scored>,
    /// Counts of the construction under way (`state.building`).
    building: construct::Kept,
}

/// What [`Ga::first_member`] made.
pub(super) enum First {
    Built(Box<Built>),
    None,
    Stopped,
}

fn sort_best_first(members: &mut [(Member, Scored)]) {
    // Stable: ties keep their order, so the result does not depend on anything
    // but the values.
    members.sort_by(|a, b| b.0.value.total_cmp(&a.0.value));
}

impl<'s> Ga<'s> {
    /// A fresh run, not yet initialised (the first [`Ga::step`] scores the
    /// initial population).
    pub fn new(
        space: &'s Space<'s>,
        n: usize,
        population: usize,
        budget: u64,
        rng: Rng,
    ) -> Result<Ga<'s>> {
        check_settings(n, population, budget)?;
        Ok(Ga {
            space,
            state: GaState {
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
                params: GaParams::default(),
                seed: None,
                ils: None,
                building: None,
            },
            scored: Vec::new(),
            offspring: (population / 2).max(1),
            current: None,
            building: construct::Kept::default(),
        })
    }

    /// A local search ([`Search::Ils`], [`GaParams::default`]) from the
    /// placement `genes` (the search over candidates' answer), its first
    /// generation the start scored (one evaluation).
    pub fn from_placement(
        space: &'s Space<'s>,
        genes: Vec<Gene>,
        population: usize,
        budget: u64,
        rng: Rng,
        ev: &mut Evaluator,
    ) -> Result<Ga<'s>> {
        let mut ga =
            Ga::new(space, genes.len(), population, budget, rng)?.with_params(GaParams::default());
        let s = ev.evaluate(&genes.iter().map(|g| g.pos()).collect::<Vec<_>>())?;
        let m = Member {
            value: space.rank(&genes, s.fitness.value),
            genes,
        };
        ga.state.ils = Some(IlsState::new(m.clone(), &ga.state.params.ils));
        ga.state.population = vec![m];
        ga.current = Some(s);
        ga.close_generation(1);
        Ok(ga)
    }

    /// The same run warm-started from a placement of n - 1 landmarks
    /// (before its first step; ignored unless it has n - 1).
    pub fn with_seed(mut self, seed: Vec<Gene>) -> Ga<'s> {
        if seed.len() + 1 == self.state.n {
            self.state.seed = Some(seed);
        }
        self
    }

    /// The same run with other knobs (before its first step).
    pub fn with_params(mut self, params: GaParams) -> Ga<'s> {
        self.state.params = params;
        self
    }

    /// Continues a saved run: the population is scored again (not counted in
    /// the budget; scores are a function of positions, so they are the same).
    pub fn resume(space: &'s Space<'s>, state: GaState, ev: &mut Evaluator) -> Result<Ga<'s>> {
        let mut ga = Ga::new(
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
        let jobs: Vec<Job> = rescored
            .iter()
            .map(|m| Job {
                positions: m.positions(),
                base: None,
            })
            .collect();
        let scored = ev.evaluate_batch(&jobs)?;
        ev.evaluations -= jobs.len() as u64;
        match state.ils {
            Some(_) => ga.current = scored.into_iter().next(),
            None => ga.scored = scored,
        }
        ga.state = state;
        Ok(ga)
    }

    pub fn done(&self) -> bool {
        self.state.evaluations >= self.state.budget
    }

    fn tournament(&mut self) -> usize {
        let p = self.state.population.len();
        let mut best = self.state.rng.below(p);
        for _ in 1..self.state.params.tournament {
            let c = self.state.rng.below(p);
            // Population is sorted best first: a smaller index is better.
            best = best.min(c);
        }
        best
    }

    fn crossover(&mut self, a: &[Gene], b: &[Gene]) -> Vec<Gene> {
        // Pair each landmark of `a` with the nearest unused one of `b`.
        let mut used = vec![false; b.len()];
        let mut partner = vec![0usize; a.len()];
        for (i, ga) in a.iter().enumerate() {
            let mut best = (f64::INFINITY, 0);
            for (j, gb) in b.iter().enumerate() {
                if !used[j] {
                    let d = ga.pos().distance_squared(gb.pos());
                    if d < best.0 {
                        best = (d, j);
                    }
                }
            }
            used[best.1] = true;
            partner[i] = best.1;
        }
        (0..a.len())
            .map(|i| {
                if self.state.rng.chance(0.5) {
                    a[i]
                } else {
                    b[partner[i]]
                }
            })
            .collect()
    }

    fn child(&mut self) -> Result<(Vec<Gene>, usize)> {
        let pr = self.state.params;
        if self.state.rng.chance(pr.local) {
            // A local move from the best: the climber's step inside the GA.
            let mut genes = self.state.population[0].genes.clone();
            let i = self.state.rng.below(genes.len());
            genes[i] = self.space.mutate_spaced(&genes, i, &mut self.state.rng)?;
            return Ok((genes, 0));
        }
        let pa = self.tournament();
        let pb = self.tournament();
        let a = self.state.population[pa].genes.clone();
        let mut genes = if self.state.rng.chance(self.state.params.crossover) && pa != pb {
            let b = self.state.population[pb].genes.clone();
            let mut c = self.crossover(&a, &b);
            self.space.mend(&mut c, &a, &mut self.state.rng)?;
            c
        } else {
            a
        };
        let moves = if self.state.rng.chance(self.state.params.second_mutation) {
            2
        } else {
            1
        };
        for _ in 0..moves {
            let i = self.state.rng.below(genes.len());
            genes[i] = self.space.mutate_spaced(&genes, i, &mut self.state.rng)?;
        }
        Ok((genes, pa))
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
            self.building.clear(ev);
        }
        Ok(done)
    }

    /// [`Ga::step_until`], asking `poll` between chunks, except that the
    /// first member's construction is not abandoned: stopped (or paused
    /// for a checkpoint, [`Poll::Save`]) between two of its chunks, it
    /// keeps its progress in `state.building`, and the next call (or a run
    /// resumed from the state) goes on from there with the same draws. The
    /// rest of a generation stopped within it is abandoned as by
    /// [`Ga::step_until`]; [`Poll::Save`] lets it go on.
    pub fn step_polled(
        &mut self,
        ev: &mut Evaluator,
        poll: &mut dyn FnMut(u64) -> Poll,
    ) -> Result<Option<u64>> {
        if self.done() {
            return Ok(Some(0));
        }
        let before = self.state.clone();
        let done = match self.state.params.search {
            Search::Ga => self.generation(ev, poll)?,
            Search::Ils => self.ils_generation(ev, poll)?,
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

    /// Scores jobs a chunk at a time (see [`Ga::step_until`]); `None` when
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
                for s in out {
                    ev.recycle(s);
                }
                return Ok(None);
            }
            out.extend(ev.evaluate_batch(part)?);
        }
        Ok(Some(out))
    }

    /// The initial population, or a fresh one after stagnation (the best so
    /// far is kept in `best`), scored; `None` when stopped.
    #[allow(clippy::type_complexity)]
    fn initial(
        &mut self,
        ev: &mut Evaluator,
        left: usize,
        restart: bool,
        poll: &mut dyn FnMut(u64) -> Poll,
    ) -> Result<Option<(Vec<(Member, Scored)>, u64)>> {
        let n = self.state.n;
        // Initial population, or a restart after stagnation: a fresh
        // random population (the best so far is kept in `best`).
        self.state.stale = 0;
        let size = self.state.population_size.min(left);
        let first = if restart {
            None
        } else {
            match self.first_member(ev, size, left, poll)? {
                First::Stopped => return Ok(None),
                First::Built(b) => Some(*b),
                First::None => None,
            }
        };
        let others = match &first {
            Some(b) => size.saturating_sub(1).min(left - b.spent as usize),
            None => size,
        };
        // Around a greedy first member, some members are moves of it:
        // the population starts in its basin as well as elsewhere.
        let around = match &first {
            Some(_) => (others as f64 * self.state.params.around).round() as usize,
            None => 0,
        };
        let mut placements = Vec::with_capacity(others);
        while placements.len() < others {
            let genes = match &first {
                Some(b) if placements.len() < around => {
                    let mut g = b.genes.clone();
                    let i = self.state.rng.below(n);
                    g[i] = self.space.mutate_spaced(&g, i, &mut self.state.rng)?;
                    g
                }
                _ => self.space.sample_placement(n, &mut self.state.rng)?,
            };
            placements.push(genes);
        }
        let jobs: Vec<Job> = placements
            .iter()
            .enumerate()
            .map(|(i, g)| Job {
                positions: g.iter().map(|x| x.pos()).collect(),
                base: first.as_ref().filter(|_| i < around).map(|b| &b.scored),
            })
            .collect();
        let Some(mut scored) = Self::score_chunked(ev, &jobs, poll)? else {
            if let Some(b) = first {
                ev.recycle(b.scored);
            }
            return Ok(None);
        };
        let spent = others as u64 + first.as_ref().map_or(0, |b| b.spent);
        if let Some(b) = first {
            placements.insert(0, b.genes);
            scored.insert(0, b.scored);
        }
        self.state.population.clear();
        for s in std::mem::take(&mut self.scored) {
            ev.recycle(s);
        }
        let next = placements
            .into_iter()
            .zip(scored)
            .map(|(genes, s)| {
                let value = self.space.rank(&genes, s.fitness.value);
                (Member { genes, value }, s)
            })
            .collect();
        Ok(Some((next, spent)))
    }

    /// The body of [`Ga::step_until`]; may leave `self.state` half changed
    /// when it returns `None` (the caller restores it).
    fn generation(
        &mut self,
        ev: &mut Evaluator,
        poll: &mut dyn FnMut(u64) -> Poll,
    ) -> Result<Option<u64>> {
        let left = (self.state.budget - self.state.evaluations) as usize;
        let mut next: Vec<(Member, Scored)>;
        let spent;
        let restart = self.state.stale >= self.state.params.stagnation;
        if self.state.population.is_empty() || restart {
            let Some((pop, used)) = self.initial(ev, left, restart, poll)? else {
                return Ok(None);
            };
            next = pop;
            spent = used;
        } else {
            let children = self.offspring.min(left);
            let mut kids = Vec::with_capacity(children);
            for _ in 0..children {
                kids.push(self.child()?);
            }
            let jobs: Vec<Job> = kids
                .iter()
                .map(|(g, base)| Job {
                    positions: g.iter().map(|x| x.pos()).collect(),
                    base: Some(&self.scored[*base]),
                })
                .collect();
            let Some(scored) = Self::score_chunked(ev, &jobs, poll)? else {
                return Ok(None);
            };
            spent = children as u64;
            let old_pop = std::mem::take(&mut self.state.population);
            let old_scored = std::mem::take(&mut self.scored);
            // Children first: on a tie a child displaces its parent, so the
            // search drifts across the plateaus of a voxel-counted objective.
            next = kids
                .into_iter()
                .zip(scored)
                .map(|((genes, _), s)| {
                    let value = self.space.rank(&genes, s.fitness.value);
                    (Member { genes, value }, s)
                })
                .collect();
            next.extend(old_pop.into_iter().zip(old_scored));
        }
        sort_best_first(&mut next);
        // Plus selection: parents and children compete, the best stay (elitism:
        // the best member is never lost); the population keeps its size.
        for (_, s) in next.drain(self.state.population_size.min(next.len())..) {
            ev.recycle(s);
        }
        let (members, scored): (Vec<Member>, Vec<Scored>) = next.into_iter().unzip();
        self.state.population = members;
        self.scored = scored;
        self.close_generation(spent);
        Ok(Some(spent))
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
            let start = match &self.state.seed {
                Some(seed) if self.state.generation == 0 => seed.clone(),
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
            let knobs = match self.state.params.search {
                Search::Ga => Knobs::BASELINE,
                Search::Ils => Knobs {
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
