//! Iterated local search of one placement: the default search
//! ([`super::params::DriverMethod::Ils`]), run by the search driver
//! ([`super::driver::Driver`], its steps in [`super::local`]) so that stops
//! between chunks, checkpoints after every step, resumes and warm starts
//! work as for the GA. Its first member is the greedy baseline's
//! construction with each new landmark refined in place
//! ([`super::construct`]).
//! Each step then proposes one-landmark moves of the current placement (a
//! Gaussian step whose scale each landmark adapts to its own success, or
//! now and then a relocation: a drop-add, anywhere or, `corner_jump` of
//! the time, to a vertex of W no landmark is on, a corner a uniform draw
//! never hits); the best proposal is
//! taken when it is at least as good (ties too: the search drifts across
//! the plateaus of a voxel-counted objective). Optionally (`patience` > 0;
//! off by default, it lost runs) the best placement is kicked after too
//! many proposals without an improvement. The last `polish` share of the
//! budget is a pattern search (compass search) of the current placement:
//! each landmark in turn moved by its own step along each axis, both ways,
//! the best taken only when better, the step halved when none is (and
//! started again at one cell once it falls below a sixteenth).
//!
//! Owns the proposals and what a step does to the state; never decides a
//! budget, never writes.

use super::moves::{clear, relocate, shifted, step_spaced};
use crate::error::Result;
use crate::optimize::rng::Rng;
use crate::optimize::space::{Gene, Member, Space};
use crate::scene::PlacementMode;
use glam::DVec2;
use serde::{Deserialize, Serialize};

/// The knobs of the local search (in [`super::driver::DriverParams`]).
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub struct IlsParams {
    /// Proposals per step (scored in parallel).
    pub batch: usize,
    /// Probability that a proposal relocates its landmark anywhere.
    pub jump: f64,
    /// First step scale of every landmark, as a fraction of the workspace's
    /// larger side.
    pub sigma: f64,
    /// Factor on a landmark's scale after its move improved (and, to the
    /// power -1/4, after it did not).
    pub grow: f64,
    /// Proposals without improvement before a kick, per landmark (at least
    /// 24 in all); 0: never kicked.
    pub patience: f64,
    /// Landmarks relocated by a kick.
    pub kick: usize,
    /// Share of each new landmark's candidates in the greedy construction
    /// that are steps around the best so far ([`super::construct`]; 0: the
    /// baseline's construction).
    pub refine: f64,
    /// Share of the budget, at its end, spent on a pattern search of the
    /// current placement ([`IlsState::polish`]; 0: none).
    pub polish: f64,
    /// Share of each new landmark's sampled candidates in the construction
    /// that are the best unchosen candidates of the landmark before
    /// ([`super::construct`]; 0: all drawn afresh).
    pub reuse: f64,
    /// Probability that a relocation of the local search goes to a vertex
    /// of W no landmark is on ([`Space::free_vertex`]; 0: never).
    pub corner_jump: f64,
}

impl Default for IlsParams {
    fn default() -> IlsParams {
        IlsParams {
            batch: 4,
            jump: 0.15,
            sigma: 0.04,
            grow: 2.0,
            patience: 0.0,
            kick: 1,
            refine: 0.25,
            polish: 0.3,
            reuse: 0.25,
            corner_jump: 0.3,
        }
    }
}

/// Smallest and largest step scales (fractions of the extent).
const SIGMA_MIN: f64 = 0.004;
const SIGMA_MAX: f64 = 0.3;

/// What the local search keeps between steps (saved with the driver's
/// state).
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize, Default)]
pub struct IlsState {
    /// The placement the moves start from.
    pub current: Option<Member>,
    /// Step scale of each landmark.
    pub sigma: Vec<f64>,
    /// Landmarks still to move in this pass (each pass moves every landmark
    /// once, in a random order).
    pub order: Vec<usize>,
    /// Proposals since the current placement last improved.
    pub stale: u64,
    /// Kicks so far.
    pub kicks: u64,
    /// Pattern step of each landmark in metres while the placement is
    /// polished (empty before).
    pub h: Vec<f64>,
}

/// A proposal: the placement and the landmark that moved.
pub struct Proposal {
    pub genes: Vec<Gene>,
    pub moved: usize,
}

impl IlsState {
    /// A search starting from `start`.
    pub fn new(start: Member, p: &IlsParams) -> IlsState {
        let n = start.genes.len();
        IlsState {
            current: Some(start),
            sigma: vec![p.sigma; n],
            order: Vec::new(),
            stale: 0,
            kicks: 0,
            h: Vec::new(),
        }
    }

    /// The proposals of one polishing step: the next landmark moved by its
    /// pattern step `h` along each axis, both ways (along the boundary in
    /// border mode: one and two steps, both ways), those that keep the
    /// spacing; `h0` is the first step. None kept: the step halves, and
    /// the next landmark is tried (at most `n` of them).
    pub fn polish(
        &mut self,
        space: &Space,
        h0: f64,
        k: usize,
        rng: &mut Rng,
    ) -> Result<Vec<Proposal>> {
        let cur = self.current_genes();
        let n = cur.len();
        if self.h.len() != n {
            self.h = vec![h0; n];
            self.order.clear();
        }
        for _ in 0..n {
            let i = self.next_landmark(n, rng);
            if self.h[i] < h0 / 16.0 {
                self.h[i] = h0;
            }
            let h = self.h[i];
            let g = cur[i];
            let mut out = Vec::with_capacity(4);
            let moves: [DVec2; 4] = match space.mode {
                PlacementMode::Border => [
                    DVec2::new(h, 0.0),
                    DVec2::new(-h, 0.0),
                    DVec2::new(2.0 * h, 0.0),
                    DVec2::new(-2.0 * h, 0.0),
                ],
                PlacementMode::Inside | PlacementMode::Both => [
                    DVec2::new(h, 0.0),
                    DVec2::new(-h, 0.0),
                    DVec2::new(0.0, h),
                    DVec2::new(0.0, -h),
                ],
            };
            for &d in moves.iter().take(k.max(1)) {
                let Some(cand) = shifted(space, g, d)? else {
                    continue;
                };
                if cand != g && clear(space, &cur, i, cand.pos()) {
                    let mut genes = cur.clone();
                    genes[i] = cand;
                    out.push(Proposal { genes, moved: i });
                }
            }
            if !out.is_empty() {
                return Ok(out);
            }
            self.h[i] *= 0.5;
        }
        // Nothing to try at any step: one relocation keeps the search going.
        let i = self.next_landmark(n, rng);
        let mut genes = cur.clone();
        genes[i] = relocate(space, &genes, i, rng)?;
        Ok(vec![Proposal { genes, moved: i }])
    }

    /// Takes the outcome of a polishing step: the best proposal becomes
    /// current when it is better (its landmark keeps its step), else the
    /// landmark's step halves. Returns the index taken, if any.
    pub fn polished(&mut self, props: &[Proposal], values: &[f64]) -> Option<usize> {
        let cur = self.current.as_ref().expect("a current placement").value;
        let bi =
            (0..values.len()).max_by(|&a, &b| values[a].total_cmp(&values[b]).then(b.cmp(&a)))?;
        let i = props[bi].moved;
        if values[bi] > cur {
            self.current = Some(Member {
                genes: props[bi].genes.clone(),
                value: values[bi],
            });
            self.stale = 0;
            Some(bi)
        } else {
            if let Some(h) = self.h.get_mut(i) {
                *h *= 0.5;
            }
            self.stale += values.len() as u64;
            None
        }
    }

    fn next_landmark(&mut self, n: usize, rng: &mut Rng) -> usize {
        if self.order.is_empty() {
            self.order = (0..n).collect();
            for i in (1..n).rev() {
                let j = rng.below(i + 1);
                self.order.swap(i, j);
            }
        }
        self.order.pop().expect("a landmark")
    }

    fn current_genes(&self) -> Vec<Gene> {
        let cur = self.current.as_ref().expect("a current placement");
        cur.genes.clone()
    }

    /// The proposals of one step (`k` of them).
    pub fn propose(
        &mut self,
        space: &Space,
        p: &IlsParams,
        k: usize,
        rng: &mut Rng,
    ) -> Result<Vec<Proposal>> {
        let cur = self.current_genes();
        let n = cur.len();
        let mut out = Vec::with_capacity(k);
        for _ in 0..k {
            let i = self.next_landmark(n, rng);
            let mut genes = cur.clone();
            genes[i] = if rng.chance(p.jump) {
                match (p.corner_jump > 0.0 && rng.chance(p.corner_jump))
                    .then(|| space.free_vertex(&genes, i, rng))
                    .flatten()
                {
                    Some(v) => v,
                    None => relocate(space, &genes, i, rng)?,
                }
            } else {
                // A scale of the landmark's own, a quarter of it or four
                // times it: the plateaus of a voxel-counted objective come
                // in many sizes.
                let scale = self.sigma[i] * [0.25, 1.0, 4.0][rng.below(3)];
                step_spaced(space, &genes, i, scale, rng)?
            };
            out.push(Proposal { genes, moved: i });
        }
        Ok(out)
    }

    /// Takes the outcome of a step: `values[j]` is the ranked value of
    /// `props[j]`. Returns the index of the proposal that became current,
    /// if any.
    pub fn accept(&mut self, props: &[Proposal], values: &[f64], p: &IlsParams) -> Option<usize> {
        let cur = self.current.as_ref().expect("a current placement").value;
        let shrink = p.grow.powf(-0.25);
        for (q, &v) in props.iter().zip(values) {
            if v <= cur {
                let s = &mut self.sigma[q.moved];
                *s = (*s * shrink).max(SIGMA_MIN);
            }
        }
        let bi =
            (0..values.len()).max_by(|&a, &b| values[a].total_cmp(&values[b]).then(b.cmp(&a)))?;
        if values[bi] > cur {
            let s = &mut self.sigma[props[bi].moved];
            *s = (*s * p.grow).min(SIGMA_MAX);
            self.stale = 0;
        } else {
            self.stale += values.len() as u64;
        }
        if values[bi] >= cur {
            self.current = Some(Member {
                genes: props[bi].genes.clone(),
                value: values[bi],
            });
            Some(bi)
        } else {
            None
        }
    }

    /// Whether the current placement has gone stale and the next step is a
    /// kick.
    pub fn stuck(&self, p: &IlsParams) -> bool {
        let n = self.sigma.len() as f64;
        p.patience > 0.0 && self.stale as f64 >= (p.patience * n).max(24.0)
    }

    /// A kick of `best`: `p.kick` of its landmarks (distinct, at random)
    /// relocated anywhere; the scales start again.
    pub fn kick(
        &mut self,
        space: &Space,
        best: &[Gene],
        p: &IlsParams,
        rng: &mut Rng,
    ) -> Result<Vec<Gene>> {
        let n = best.len();
        let mut genes = best.to_vec();
        let mut left: Vec<usize> = (0..n).collect();
        for _ in 0..p.kick.clamp(1, n) {
            let i = left.swap_remove(rng.below(left.len()));
            genes[i] = relocate(space, &genes, i, rng)?;
        }
        self.sigma = vec![p.sigma; n];
        self.order.clear();
        self.stale = 0;
        self.kicks += 1;
        Ok(genes)
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::optimize::space::default_min_distance;
    use crate::scene::{Scene, SceneOverrides};

    #[test]
    fn a_polishing_step_moves_one_landmark_by_its_step_and_halves_it_when_nothing_is_better() {
        let s = Scene::default_scene(&SceneOverrides::default()).unwrap();
        let d = default_min_distance(&s);
        for mode in [PlacementMode::Inside, PlacementMode::Border] {
            let space = Space::new(&s, mode).with_min_distance(Some(d));
            let mut rng = Rng::new(3);
            let genes = space.sample_placement(6, &mut rng).unwrap();
            assert!(space.keeps_spacing(&genes));
            let start = Member {
                genes: genes.clone(),
                value: 1.0,
            };
            let mut st = IlsState::new(start, &IlsParams::default());
            let h0 = 0.4;
            let per = s.workspace.perimeter();
            let mut halved = 0;
            for _ in 0..30 {
                let props = st.polish(&space, h0, 4, &mut rng).unwrap();
                let i = props[0].moved;
                let h = st.h[i];
                assert!(h >= h0 / 16.0 && h <= h0, "{mode:?}: step {h}");
                for p in &props {
                    assert_eq!(p.moved, i, "{mode:?}: one landmark a step");
                    assert!(space.keeps_spacing(&p.genes), "{mode:?}: spacing");
                    for (j, (a, b)) in p.genes.iter().zip(&genes).enumerate() {
                        if j != i {
                            assert_eq!(a, b, "{mode:?}: landmark {j} moved too");
                        }
                    }
                    let (a, b) = (p.genes[i], genes[i]);
                    match mode {
                        PlacementMode::Border => {
                            let ds = (a.s.unwrap() - b.s.unwrap()).rem_euclid(per);
                            let ds = ds.min(per - ds);
                            assert!(
                                (ds - h).abs() < 1e-9 || (ds - 2.0 * h).abs() < 1e-9,
                                "{mode:?}: moved {ds} along the boundary, step {h}"
                            );
                        }
                        _ => {
                            // Snapping moves a point by 1e-7 at most.
                            let m = (a.pos() - b.pos()).abs();
                            assert!(
                                m.min_element() < 1e-6 && (m.max_element() - h).abs() < 1e-6,
                                "{mode:?}: moved {m:?}, step {h}"
                            );
                        }
                    }
                }
                // Nothing better: not taken, and the step halves.
                let same = vec![1.0; props.len()];
                assert_eq!(st.polished(&props, &same), None);
                assert_eq!(st.h[i], h / 2.0);
                halved += 1;
            }
            assert!(halved > 0);
            assert_eq!(st.current.as_ref().unwrap().genes, genes);
            // Something better: taken, and its landmark keeps its step.
            let props = st.polish(&space, h0, 4, &mut rng).unwrap();
            let i = props[0].moved;
            let h = st.h[i];
            let mut values = vec![1.0; props.len()];
            *values.last_mut().unwrap() = 2.0;
            let last = props.len() - 1;
            assert_eq!(st.polished(&props, &values), Some(last));
            assert_eq!(st.h[i], h);
            let cur = st.current.as_ref().unwrap();
            assert_eq!(
                (cur.genes.clone(), cur.value),
                (props[last].genes.clone(), 2.0)
            );
        }
    }
}
