//! The genetic algorithm's generation ([`super::params::DriverMethod::Genetic`]),
//! added to the search driver ([`Driver`]): a population of placements;
//! tournament selection; crossover that swaps landmarks between the two
//! parents (after pairing each landmark of one parent with the nearest of
//! the other, so that a swap exchanges landmarks that play the same role);
//! mutation that moves one landmark a little or jumps it (sometimes two);
//! elitism by plus selection (each generation, half a population of
//! children compete with their parents). Half of the children are
//! one-landmark moves of the best member. Children are scored from their
//! first parent's counts (only the landmarks that differ are updated). The
//! initial population's first member is built greedily
//! ([`super::construct`]); the others are random.
//!
//! Owns the GA's operators and what a generation does to the driver's
//! state; never decides a budget, never writes.

use super::construct::Poll;
use super::driver::{Driver, First};
use crate::error::Result;
use crate::optimize::score::evaluator::Evaluator;
use crate::optimize::score::scored::{Job, Scored};
use crate::optimize::space::{Gene, Member};

fn sort_best_first(members: &mut [(Member, Scored)]) {
    // Stable: ties keep their order, so the result does not depend on anything
    // but the values.
    members.sort_by(|a, b| b.0.value.total_cmp(&a.0.value));
}

impl Driver<'_> {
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
            return Ok(None);
        };
        let spent = others as u64 + first.as_ref().map_or(0, |b| b.spent);
        if let Some(b) = first {
            placements.insert(0, b.genes);
            scored.insert(0, b.scored);
        }
        self.state.population.clear();
        self.scored.clear();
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

    /// The body of [`Driver::step_until`]; may leave `self.state` half changed
    /// when it returns `None` (the caller restores it).
    pub(super) fn generation(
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
        next.truncate(self.state.population_size.min(next.len()));
        let (members, scored): (Vec<Member>, Vec<Scored>) = next.into_iter().unzip();
        self.state.population = members;
        self.scored = scored;
        self.close_generation(spent);
        Ok(Some(spent))
    }
}
