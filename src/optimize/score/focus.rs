//! What the region and route objectives read, chosen once per evaluator
//! ([`crate::optimize::Evaluator::with_roi`], [`crate::optimize::Evaluator::with_route`]): the
//! cells of the regions of interest and the voxels of a route's samples
//! with their weights, and the shares of them that are localizable; and a
//! route as a sweep keeps it. Re-exported from [`super::evaluator`]. Owns
//! no search and no file.

use crate::error::Result;
use crate::route::{self, Route};
use crate::scene::Roi;
use glam::DVec2;
use serde::{Deserialize, Serialize};

/// Cells (index i * nx + j) whose centre lies in one of `rois` and in W.
pub fn roi_cells(
    grid: &crate::grid::Grid,
    ws: &crate::geometry::Workspace,
    rois: &[Roi],
) -> Vec<usize> {
    let mut out = Vec::new();
    for i in 0..grid.ny {
        for j in 0..grid.nx {
            let c = grid.cell_center(i, j);
            if ws.contains(c) && rois.iter().any(|r| r.contains(c)) {
                out.push(i * grid.nx + j);
            }
        }
    }
    out
}

/// Share of the voxels of `cells` (every layer) with counts >= l.
pub fn roi_fraction(grid: &crate::grid::Grid, counts: &[u8], l: u8, cells: &[usize]) -> f64 {
    let n = grid.cells();
    let hit: usize = (0..grid.layers)
        .map(|k| cells.iter().filter(|&&c| counts[k * n + c] >= l).count())
        .sum();
    hit as f64 / (cells.len() * grid.layers).max(1) as f64
}

/// The voxel (k * cells + i * nx + j) of every sample of `route` on
/// `grid`, with the sample's weight ([`route::weighted_samples`]): the
/// cell holding the position (on a shared side, the one with the smaller
/// index; each holds it, as cells are closed) and the layer whose interval
/// holds the heading (theta_k - step/2 .. theta_k + step/2). When every
/// weight is 0 (a route of one pose) each sample weighs 1.
pub fn route_voxels(grid: &crate::grid::Grid, route: &Route) -> Result<Vec<(usize, f64)>> {
    let samples = route::weighted_samples(grid, route)?;
    let all_zero = samples.iter().all(|s| s.2 <= 0.0);
    let (nx, ny, t) = (grid.nx, grid.ny, grid.layers);
    Ok(samples
        .into_iter()
        .map(|(p, theta_deg, w)| {
            let rel = (p - grid.origin) / grid.h;
            let j = (rel.x.floor().max(0.0) as usize).min(nx - 1);
            let i = (rel.y.floor().max(0.0) as usize).min(ny - 1);
            let k = ((theta_deg.to_radians() / grid.step).round() as usize) % t;
            (
                k * grid.cells() + i * nx + j,
                if all_zero { 1.0 } else { w },
            )
        })
        .collect())
}

/// Share of the route's weight on voxels with counts >= l.
pub fn route_fraction(counts: &[u8], l: u8, voxels: &[(usize, f64)]) -> f64 {
    // Folded from +0.0: an empty float sum is -0.0.
    let total = voxels.iter().fold(0.0, |t, v| t + v.1);
    let good = voxels
        .iter()
        .filter(|v| counts[v.0] >= l)
        .fold(0.0, |t, v| t + v.1);
    if total > 0.0 { good / total } else { 0.0 }
}

/// A route as a sweep keeps it (config.route of state.json): its file and
/// poses, so that a resumed sweep needs no file.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct RouteSpec {
    pub file: String,
    /// [x, y, theta_deg] per pose, in file order.
    pub poses: Vec<[f64; 3]>,
}

impl RouteSpec {
    pub fn of(route: &Route) -> RouteSpec {
        RouteSpec {
            file: route.origin.clone(),
            poses: route
                .poses
                .iter()
                .map(|p| [p.pos.x, p.pos.y, p.theta_deg])
                .collect(),
        }
    }

    /// The route (data lines numbered from 2, after the header).
    pub fn route(&self) -> Route {
        Route {
            origin: self.file.clone(),
            poses: self
                .poses
                .iter()
                .enumerate()
                .map(|(i, p)| route::RoutePose {
                    pos: DVec2::new(p[0], p[1]),
                    theta_deg: p[2],
                    line: i + 2,
                })
                .collect(),
        }
    }
}
