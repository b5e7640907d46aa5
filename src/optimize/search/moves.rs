//! Every move of a placement, in one place: the space's draws
//! ([`Space::sample`], [`Space::sample_placement`],
//! [`Space::sample_beside`], [`Space::free_vertex`]) and mutations
//! ([`Space::mutate`], [`Space::mutate_spaced`], [`Space::mend`]), methods
//! of [`Space`] defined here; and the local search's Gaussian steps of one
//! landmark that keep the spacing, shifts along the boundary, relocations.
//! Every move hands out positions snapped as a scene's landmarks and keeps
//! d_lim whenever the draws allow.

use crate::error::{Error, Result};
use crate::optimize::rng::Rng;
use crate::optimize::space::{Gene, Space};
use crate::scene::PlacementMode;
use glam::DVec2;

/// Draws of a position before a draw that the mount zones keep refusing
/// gives up (an error naming the zones).
const ZONE_TRIES: usize = 256;

/// Draws before a spaced step gives up and relocates instead.
const STEP_TRIES: usize = 32;

/// Draws per landmark before a spaced draw gives up (then the farthest
/// draw, or the parent's gene, is kept).
const SPACING_TRIES: usize = 32;

/// Probability that an inside mutation jumps onto a wall.
const WALL_JUMP: f64 = 0.15;
/// Probability that a mutation jumps anywhere rather than stepping.
const JUMP: f64 = 0.25;
/// Step sizes, as fractions of the extent; one is drawn per move.
const STEPS: [f64; 3] = [0.01, 0.04, 0.15];

impl Space<'_> {
    /// A vertex of W ([`Space::vertices`]) for landmark `i` of `genes`,
    /// at random among those no landmark is on (`i` itself included: a
    /// move) and at least d_lim from the others; `None` when there is none.
    pub fn free_vertex(&self, genes: &[Gene], i: usize, rng: &mut Rng) -> Option<Gene> {
        let free: Vec<&Gene> = (self.vertices().iter())
            .filter(|v| {
                genes.iter().all(|g| g.pos() != v.pos()) && self.clear_of(genes, i, v.pos())
            })
            .collect();
        (!free.is_empty()).then(|| *free[rng.below(free.len())])
    }

    fn border_gene(&self, s: f64) -> Result<Gene> {
        let s = s.rem_euclid(self.perimeter);
        let p = self.snap(self.scene.workspace.point_at_arc_length(s))?;
        Ok(Gene {
            x: p.x,
            y: p.y,
            s: Some(s),
        })
    }

    fn inside_gene(&self, p: DVec2) -> Result<Gene> {
        let p = self.snap(p)?;
        Ok(Gene {
            x: p.x,
            y: p.y,
            s: None,
        })
    }

    /// A uniform point of W (rejection in the bounding box).
    fn uniform_in_w(&self, rng: &mut Rng) -> Result<DVec2> {
        for _ in 0..10_000 {
            let p = DVec2::new(
                rng.range(self.lo.x, self.hi.x),
                rng.range(self.lo.y, self.hi.y),
            );
            if self.scene.workspace.contains(p) {
                return Ok(p);
            }
        }
        Err(Error::Internal(format!(
            "{}: no point of the workspace found in 10000 draws in its bounding box (a validated workspace has a positive area)",
            self.scene.origin
        )))
    }

    /// A random landmark of this mode, where the mount zones allow one
    /// (drawn again a bounded number of times while its snapped position
    /// is not allowed).
    pub fn sample(&self, rng: &mut Rng) -> Result<Gene> {
        for _ in 0..ZONE_TRIES {
            let g = self.sample_once(rng)?;
            if self.allows(g.pos()) {
                return Ok(g);
            }
        }
        Err(Error::parameter(
            "mount_zone",
            self.scene.origin.clone(),
            format!(
                "no position the mount zones allow was drawn in {ZONE_TRIES} tries ({} placement); widen the [[mount_zone]]s or narrow the [[no_mount_zone]]s",
                self.mode.name()
            ),
        ))
    }

    fn sample_once(&self, rng: &mut Rng) -> Result<Gene> {
        let wall = |rng: &mut Rng| self.draw_arc_length(rng);
        match self.mode {
            PlacementMode::Border => match wall(rng) {
                Some(s) => self.border_gene(s),
                None => self.border_gene(rng.range(0.0, self.perimeter)),
            },
            PlacementMode::Inside | PlacementMode::Both => {
                if rng.chance(WALL_JUMP)
                    && let Some(s) = wall(rng)
                {
                    self.inside_gene(self.scene.workspace.point_at_arc_length(s))
                } else if !self.zoned() {
                    let p = self.uniform_in_w(rng)?;
                    self.inside_gene(p)
                } else if let Some(p) = self.draw_allowed_in_w(rng) {
                    self.inside_gene(p)
                } else {
                    let s = wall(rng).unwrap_or(0.0);
                    self.inside_gene(self.scene.workspace.point_at_arc_length(s))
                }
            }
        }
    }

    /// A random placement of n landmarks, each drawn again (a bounded
    /// number of times) while it lies within d_lim of an earlier one; when
    /// every draw does, the draw farthest from the others is kept and the
    /// placement breaks the spacing ([`Space::rank`] ranks it last).
    pub fn sample_placement(&self, n: usize, rng: &mut Rng) -> Result<Vec<Gene>> {
        let mut genes: Vec<Gene> = Vec::with_capacity(n);
        for _ in 0..n {
            let keep = self.sample_beside(&genes, rng)?;
            genes.push(keep);
        }
        Ok(genes)
    }

    /// A random landmark to add to `genes`, drawn again (a bounded number
    /// of times) while it lies within d_lim of one of them; when every
    /// draw does, the draw farthest from them.
    pub fn sample_beside(&self, genes: &[Gene], rng: &mut Rng) -> Result<Gene> {
        let mut keep = self.sample(rng)?;
        if self.min_distance.is_some() && !self.clear_of(genes, usize::MAX, keep.pos()) {
            let mut far = self.clearance(genes, usize::MAX, keep.pos());
            for _ in 1..SPACING_TRIES {
                let g = self.sample(rng)?;
                if self.clear_of(genes, usize::MAX, g.pos()) {
                    return Ok(g);
                }
                let c = self.clearance(genes, usize::MAX, g.pos());
                if c > far {
                    (keep, far) = (g, c);
                }
            }
        }
        Ok(keep)
    }

    /// A move of landmark `i` of `genes` ([`Space::mutate`]) that keeps it at
    /// least d_lim from the others: drawn again a bounded number of times,
    /// then the parent's gene `genes[i]` is kept.
    pub fn mutate_spaced(&self, genes: &[Gene], i: usize, rng: &mut Rng) -> Result<Gene> {
        for _ in 0..SPACING_TRIES {
            let g = self.mutate(&genes[i], rng)?;
            if self.clear_of(genes, i, g.pos()) {
                return Ok(g);
            }
        }
        Ok(genes[i])
    }

    /// Mends a crossover child in place: each landmark within d_lim of an
    /// earlier one is replaced by `fallback[i]` (its first parent's gene)
    /// when that is clear of the earlier ones, else by a move of it that is
    /// (a bounded number of draws); failing that it stays, and the child
    /// breaks the spacing ([`Space::rank`] ranks it last).
    pub fn mend(&self, genes: &mut [Gene], fallback: &[Gene], rng: &mut Rng) -> Result<()> {
        if self.min_distance.is_none() {
            return Ok(());
        }
        for i in 1..genes.len() {
            if self.clear_of(&genes[..i], usize::MAX, genes[i].pos()) {
                continue;
            }
            if self.clear_of(&genes[..i], usize::MAX, fallback[i].pos()) {
                genes[i] = fallback[i];
                continue;
            }
            for _ in 0..SPACING_TRIES {
                let g = self.mutate(&genes[i], rng)?;
                if self.clear_of(&genes[..i], usize::MAX, g.pos()) {
                    genes[i] = g;
                    break;
                }
            }
        }
        Ok(())
    }

    /// Moves one landmark a little (a step of a random scale) or jumps it.
    pub fn mutate(&self, g: &Gene, rng: &mut Rng) -> Result<Gene> {
        if rng.chance(JUMP) {
            return self.sample(rng);
        }
        let sigma = STEPS[rng.below(STEPS.len())] * self.extent;
        self.step(g, sigma, rng)
    }

    fn step(&self, g: &Gene, sigma: f64, rng: &mut Rng) -> Result<Gene> {
        match self.mode {
            PlacementMode::Border => {
                for _ in 0..16 {
                    let s = g.s.unwrap_or(0.0);
                    let moved = self.border_gene(s + sigma * rng.normal())?;
                    if self.allows(moved.pos()) {
                        return Ok(moved);
                    }
                }
                self.sample(rng)
            }
            PlacementMode::Inside | PlacementMode::Both => {
                for _ in 0..16 {
                    let p = g.pos() + DVec2::new(rng.normal(), rng.normal()) * sigma;
                    if self.scene.workspace.contains(p) {
                        let moved = self.inside_gene(p)?;
                        if self.allows(moved.pos()) {
                            return Ok(moved);
                        }
                    }
                }
                self.sample(rng)
            }
        }
    }
}

/// Landmark `i` of `genes` relocated anywhere, at least d_lim from the
/// others when the draws allow ([`Space::sample_beside`]).
pub(super) fn relocate(space: &Space, genes: &[Gene], i: usize, rng: &mut Rng) -> Result<Gene> {
    let others: Vec<Gene> = genes
        .iter()
        .enumerate()
        .filter(|(j, _)| *j != i)
        .map(|(_, g)| *g)
        .collect();
    space.sample_beside(&others, rng)
}

/// Larger side of the workspace's bounding box: the scale of steps.
fn extent(space: &Space) -> f64 {
    let (lo, hi) = space.scene.workspace.bbox();
    (hi - lo).max_element()
}

/// `p` at least d_lim from every gene of `genes` but `skip`, and from
/// the fixed markers.
pub(super) fn clear(space: &Space, genes: &[Gene], skip: usize, p: DVec2) -> bool {
    space.clear_of(genes, skip, p)
}

/// A Gaussian step of landmark `i` of scale `sigma` (a fraction of the
/// extent; along the boundary in border mode), snapped as a scene's
/// landmark and at least d_lim from the others; drawn again a bounded
/// number of times, then a relocation.
pub(super) fn step_spaced(
    space: &Space,
    genes: &[Gene],
    i: usize,
    sigma: f64,
    rng: &mut Rng,
) -> Result<Gene> {
    let scale = sigma * extent(space);
    for _ in 0..STEP_TRIES {
        let d = match space.mode {
            PlacementMode::Border => DVec2::new(scale * rng.normal(), 0.0),
            PlacementMode::Inside | PlacementMode::Both => {
                DVec2::new(rng.normal(), rng.normal()) * scale
            }
        };
        if let Some(cand) = shifted(space, genes[i], d)?
            && clear(space, genes, i, cand.pos())
        {
            return Ok(cand);
        }
    }
    relocate(space, genes, i, rng)
}

/// `g` moved by `d` (in border mode by `d.x` along the boundary), snapped
/// as a scene's landmark; `None` when an inside move leaves W.
pub(super) fn shifted(space: &Space, g: Gene, d: DVec2) -> Result<Option<Gene>> {
    let ws = &space.scene.workspace;
    let (p, s) = match space.mode {
        PlacementMode::Border => {
            let s = (g.s.unwrap_or(0.0) + d.x).rem_euclid(ws.perimeter());
            (ws.point_at_arc_length(s), Some(s))
        }
        PlacementMode::Inside | PlacementMode::Both => {
            let p = g.pos() + d;
            if !ws.contains(p) {
                return Ok(None);
            }
            (p, None)
        }
    };
    let q = space.snap(p)?;
    if !space.allows(q) {
        return Ok(None);
    }
    Ok(Some(Gene { x: q.x, y: q.y, s }))
}
