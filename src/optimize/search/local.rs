//! The local search's generation ([`super::params::DriverMethod::Ils`], what
//! `optimize` runs by default), added to the search driver ([`Driver`]): the
//! first step builds the start greedily ([`super::construct`]), each later
//! one proposes one-landmark moves of the current placement
//! ([`super::ils::IlsState`]) and takes the best, or polishes it.
//!
//! Owns what a step does to the driver's state; never decides a budget,
//! never writes.

use super::construct::{Built, Poll};
use super::driver::{Driver, First};
use super::ils::IlsState;
use crate::error::Result;
use crate::optimize::score::evaluator::Evaluator;
use crate::optimize::score::scored::Job;
use crate::optimize::space::Member;

impl<'s> Driver<'s> {
    /// One step of [`super::driver::DriverMethod::Ils`] (the first builds the start
    /// greedily); like [`Driver::step_until`]'s body it may leave `self.state`
    /// half changed when it returns `None` (the caller restores it), never
    /// `self.current`.
    pub(super) fn ils_generation(
        &mut self,
        ev: &mut Evaluator,
        poll: &mut dyn FnMut(u64) -> Poll,
    ) -> Result<Option<u64>> {
        let left = self.state.budget - self.state.evaluations;
        let p = self.state.params.ils;
        let space = self.space;
        let (member, scored, spent) = match self.state.ils.take() {
            None => {
                let Some(b) = self.start(ev, left, poll)? else {
                    return Ok(None);
                };
                let m = Member {
                    value: space.rank(&b.genes, b.scored.fitness.value),
                    genes: b.genes,
                };
                self.state.ils = Some(IlsState::new(m.clone(), &p));
                (Some(m), Some(b.scored), b.spent)
            }
            Some(mut ils) if ils.stuck(&p) => {
                let best = self.state.best.as_ref().expect("a best").genes.clone();
                let genes = ils.kick(space, &best, &p, &mut self.state.rng)?;
                let job = [Job {
                    positions: genes.iter().map(|g| g.pos()).collect(),
                    base: self.current.as_ref(),
                }];
                let Some(mut s) = Driver::score_chunked(ev, &job, poll)? else {
                    return Ok(None);
                };
                let s = s.remove(0);
                let m = Member {
                    value: space.rank(&genes, s.fitness.value),
                    genes,
                };
                ils.current = Some(m.clone());
                self.state.ils = Some(ils);
                (Some(m), Some(s), 1)
            }
            Some(mut ils) => {
                let k = (p.batch.max(1) as u64).min(left) as usize;
                let polishing =
                    p.polish > 0.0 && (left as f64) <= p.polish * self.state.budget as f64;
                let props = if polishing {
                    let h0 = ev.engine.grid().h;
                    ils.polish(space, h0, k, &mut self.state.rng)?
                } else {
                    ils.propose(space, &p, k, &mut self.state.rng)?
                };
                let jobs: Vec<Job> = props
                    .iter()
                    .map(|q| Job {
                        positions: q.genes.iter().map(|g| g.pos()).collect(),
                        base: self.current.as_ref(),
                    })
                    .collect();
                let Some(mut scored) = Driver::score_chunked(ev, &jobs, poll)? else {
                    return Ok(None);
                };
                let values: Vec<f64> = props
                    .iter()
                    .zip(&scored)
                    .map(|(q, s)| space.rank(&q.genes, s.fitness.value))
                    .collect();
                let taken = if polishing {
                    ils.polished(&props, &values)
                } else {
                    ils.accept(&props, &values, &p)
                };
                let kept = taken.map(|bi| scored.swap_remove(bi));
                let m = ils.current.clone().filter(|_| taken.is_some());
                self.state.ils = Some(ils);
                (m, kept, props.len() as u64)
            }
        };
        if let Some(s) = scored {
            self.current = Some(s);
        }
        if let Some(m) = member {
            self.archive(m);
        }
        self.close_generation(spent);
        Ok(Some(spent))
    }

    /// The first member: built greedily ([`Driver::first_member`]), or, when
    /// the budget leaves no room for that, a random placement.
    fn start(
        &mut self,
        ev: &mut Evaluator,
        left: u64,
        poll: &mut dyn FnMut(u64) -> Poll,
    ) -> Result<Option<Built>> {
        match self.first_member(ev, 1, left as usize, poll)? {
            First::Built(b) => Ok(Some(*b)),
            First::Stopped => Ok(None),
            First::None => {
                let genes = self
                    .space
                    .sample_placement(self.state.n, &mut self.state.rng)?;
                let s = ev.evaluate(&genes.iter().map(|g| g.pos()).collect::<Vec<_>>())?;
                Ok(Some(Built {
                    value: self.space.rank(&genes, s.fitness.value),
                    genes,
                    scored: s,
                    spent: 1,
                }))
            }
        }
    }

    /// Keeps a placement the local search reached among the population
    /// (the best distinct ones, best first: what the re-ranking on the
    /// reported grid chooses from).
    fn archive(&mut self, m: Member) {
        let pop = &mut self.state.population;
        if pop.iter().any(|o| o.genes == m.genes) {
            return;
        }
        let at = pop.partition_point(|o| o.value >= m.value);
        pop.insert(at, m);
        pop.truncate(self.state.population_size);
    }
}
