//! The moves of a placement that the searches share beyond the space's
//! own draws and mutations ([`Space::sample_beside`],
//! [`Space::mutate_spaced`], [`Space::mend`]): Gaussian steps of one
//! landmark that keep the spacing, shifts along the boundary, relocations.
//! Every move hands out positions snapped as a scene's landmarks and keeps
//! d_lim whenever the draws allow.

use crate::error::Result;
use crate::optimize::rng::Rng;
use crate::optimize::space::{Gene, Space};
use crate::scene::Placement;
use glam::DVec2;

/// Draws before a spaced step gives up and relocates instead.
const STEP_TRIES: usize = 32;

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

/// `p` at least d_lim from every gene of `genes` but `skip`.
pub(super) fn clear(space: &Space, genes: &[Gene], skip: usize, p: DVec2) -> bool {
    space.min_distance().is_none_or(|d| {
        genes
            .iter()
            .enumerate()
            .all(|(j, g)| j == skip || g.pos().distance(p) >= d)
    })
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
            Placement::Border => DVec2::new(scale * rng.normal(), 0.0),
            Placement::Inside | Placement::Both => DVec2::new(rng.normal(), rng.normal()) * scale,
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
        Placement::Border => {
            let s = (g.s.unwrap_or(0.0) + d.x).rem_euclid(ws.perimeter());
            (ws.point_at_arc_length(s), Some(s))
        }
        Placement::Inside | Placement::Both => {
            let p = g.pos() + d;
            if !ws.contains(p) {
                return Ok(None);
            }
            (p, None)
        }
    };
    let q = space.snap(p)?;
    Ok(Some(Gene { x: q.x, y: q.y, s }))
}
