//! The robot (DESIGN.md section 5): a circular base of radius r carrying a
//! pan sensor, |beta| <= beta_lim, theta_sensor = theta_robot + beta.
//!
//! Owns the cells where the robot's centre may stand (whole square at
//! distance >= r from W's boundary), the sensor-space L restricted to those
//! cells, and the robot-space L (the theta dilation by
//! floor(beta_lim / step) layers). L itself is always built by the engine
//! against W, never against an eroded W: the robot's other positions are not
//! obstacles to sight. This module never recomputes visibility.

use crate::error::{Error, Result};
use crate::geometry::{Workspace, closest_on_segment, segments_intersect};
use crate::grid::Grid;
use crate::measures::{Basis, Measures, Tally, label, projected_secure};
use crate::scene::Scene;
use glam::DVec2;
use rayon::prelude::*;
use serde::Serialize;

/// The robot's space on the grid.
#[derive(Clone, Debug)]
pub struct RobotSpace {
    pub grid: Grid,
    /// Robot radius r (0 without a `[robot]` table).
    pub radius: f64,
    /// beta_lim in radians (0 without a `[robot]` table).
    pub pan_limit: f64,
    /// D = floor(beta_lim / step), capped so that 2 D < T (a pan never wraps
    /// all the way round).
    pub pan_layers: usize,
    /// (ny, nx): 1 where the robot's centre may stand.
    pub allowed: Vec<u8>,
    /// (T, ny, nx): sensor-space L restricted to allowed cells; the voxel
    /// (k, i, j) says "a sensor at orientation layer k over cell (i, j) is
    /// localizable, and the robot fits there".
    pub sensor_loc: Vec<u8>,
    /// (T, ny, nx): robot-space L: robot orientation layer k is localizable
    /// with some pan |m - k| <= D.
    pub robot_loc: Vec<u8>,
}

/// Robot-space measures, beside the sensor-space ones of `build`.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct RobotMeasures {
    pub radius: f64,
    pub pan_limit_deg: f64,
    /// floor(beta_lim / step): layers of theta dilation.
    pub pan_layers: usize,
    /// Cells where the robot fits, as a fraction of area(W).
    pub fits_area_fraction: f64,
    /// Volume of robot-space L / (area(W) * 2 pi).
    pub volume_fraction: f64,
    pub components: usize,
    pub projected_area_fraction: f64,
    pub secure_area_fraction: f64,
    /// The same measures of sensor-space L restricted to the cells where the
    /// robot fits (no pan).
    pub restricted_volume_fraction: f64,
    pub restricted_components: usize,
}

/// Radius and pan limit of a scene (0, 0 without a `[robot]` table).
pub fn robot_params(scene: &Scene) -> (f64, f64) {
    scene
        .robot
        .as_ref()
        .map_or((0.0, 0.0), |r| (r.radius, r.pan_limit))
}

impl RobotSpace {
    /// The robot space of a scene, from the engine's free cells and its
    /// sensor-space localizable set (layout (T, ny, nx)). Refuses a radius
    /// that leaves no cell where the robot fits.
    pub fn new(scene: &Scene, grid: &Grid, free: &[u8], localizable: &[u8]) -> Result<RobotSpace> {
        let (radius, pan_limit) = robot_params(scene);
        let allowed = robot_cells(grid, &scene.workspace, free, radius);
        if !allowed.iter().any(|&a| a != 0) {
            let best = max_clearance(grid, &scene.workspace, free);
            return Err(Error::Invalid {
                origin: scene.origin.clone(),
                field: "robot.radius".into(),
                line: None,
                message: format!(
                    "radius {radius} leaves no cell where the robot fits: the largest distance from a whole free cell to the walls is {best:.4} at this resolution; give a radius below that (or a finer grid)"
                ),
            });
        }
        let cells = grid.cells();
        let mut sensor_loc = localizable.to_vec();
        sensor_loc
            .par_chunks_mut(cells)
            .for_each(|layer| layer.iter_mut().zip(&allowed).for_each(|(v, &a)| *v &= a));
        let pan_layers = pan_layers(grid, pan_limit);
        let robot_loc = dilate_theta(grid, &sensor_loc, pan_layers);
        Ok(RobotSpace {
            grid: *grid,
            radius,
            pan_limit,
            pan_layers,
            allowed,
            sensor_loc,
            robot_loc,
        })
    }

    /// Cell (i, j) allowed for the robot's centre.
    pub fn fits(&self, i: usize, j: usize) -> bool {
        self.allowed[i * self.grid.nx + j] != 0
    }

    /// Robot-space measures, made by [`Measures::of`] as the build's are.
    pub fn measures(&self, area_w: f64) -> RobotMeasures {
        let g = &self.grid;
        let basis = Basis {
            grid: g,
            area_w,
            d_lim: None,
            min_component: 0.0,
        };
        let of = |loc: &[u8], cells: Option<(u64, u64)>| {
            let comps = label(g, |x| loc[x] != 0);
            let tally = Tally {
                voxels: comps.voxels.iter().sum(),
                components: Some((comps.count, comps.count)),
                cells,
                accurate_voxels: None,
            };
            Measures::of(&basis, &tally, &[])
        };
        let robot = of(&self.robot_loc, Some(projected_secure(g, &self.robot_loc)));
        let restricted = of(&self.sensor_loc, None);
        let fits = self.allowed.iter().filter(|&&a| a != 0).count() as u64;
        RobotMeasures {
            radius: self.radius,
            pan_limit_deg: self.pan_limit.to_degrees(),
            pan_layers: self.pan_layers,
            fits_area_fraction: basis.area_fraction(fits),
            volume_fraction: robot.volume_fraction,
            components: robot.components.unwrap_or(0),
            projected_area_fraction: robot.projected_area_fraction.unwrap_or(0.0),
            secure_area_fraction: robot.secure_area_fraction.unwrap_or(0.0),
            restricted_volume_fraction: restricted.volume_fraction,
            restricted_components: restricted.components.unwrap_or(0),
        }
    }
}

/// D = floor(beta_lim / step) layers, capped at (T - 1) / 2.
pub fn pan_layers(grid: &Grid, pan_limit: f64) -> usize {
    // A tiny tolerance so that 45 / 5 is 9, not 8.999...
    let d = (pan_limit / grid.step + 1e-9).floor().max(0.0) as usize;
    d.min((grid.layers.saturating_sub(1)) / 2)
}

/// Distance between the closed axis-aligned square [lo, hi] and the closed
/// segment [a, b] (0 when they meet; the meeting test is exact).
pub fn square_segment_distance(lo: DVec2, hi: DVec2, a: DVec2, b: DVec2) -> f64 {
    let inside = |p: DVec2| p.x >= lo.x && p.x <= hi.x && p.y >= lo.y && p.y <= hi.y;
    if inside(a) || inside(b) {
        return 0.0;
    }
    let c = [lo, DVec2::new(hi.x, lo.y), hi, DVec2::new(lo.x, hi.y)];
    for k in 0..4 {
        if segments_intersect(a, b, c[k], c[(k + 1) % 4]) {
            return 0.0;
        }
    }
    let mut d = f64::INFINITY;
    for p in [a, b] {
        let q = p.clamp(lo, hi);
        d = d.min(p.distance(q));
    }
    for &corner in &c {
        d = d.min(closest_on_segment(a, b, corner).0);
    }
    d
}

/// Cells (ny, nx) where a robot of radius r may stand: free cells whose
/// whole square is at distance >= r from every boundary edge. Conservative:
/// the comparison carries a relative margin far above f64 rounding.
pub fn robot_cells(grid: &Grid, ws: &Workspace, free: &[u8], r: f64) -> Vec<u8> {
    if r <= 0.0 {
        return free.to_vec();
    }
    let edges = ws.edges();
    let margin = 1e-9 * (grid.h * grid.nx.max(grid.ny) as f64);
    let need = r + margin;
    let nx = grid.nx;
    let mut out = vec![0u8; grid.cells()];
    out.par_chunks_mut(nx).enumerate().for_each(|(i, row)| {
        for (j, cell) in row.iter_mut().enumerate() {
            if free[i * nx + j] == 0 {
                continue;
            }
            let lo = grid.to_scene(DVec2::new(j as f64, i as f64));
            let hi = grid.to_scene(DVec2::new(j as f64 + 1.0, i as f64 + 1.0));
            let ok = edges.iter().all(|e| {
                // Bounding-box distance is a lower bound: far edges are skipped.
                let (elo, ehi) = (e.a.min(e.b), e.a.max(e.b));
                let gap = (elo - hi).max(lo - ehi).max(DVec2::ZERO);
                gap.length() >= need || square_segment_distance(lo, hi, e.a, e.b) >= need
            });
            *cell = ok as u8;
        }
    });
    out
}

/// The largest distance from a whole free cell to the walls (for messages).
pub fn max_clearance(grid: &Grid, ws: &Workspace, free: &[u8]) -> f64 {
    let edges = ws.edges();
    (0..grid.cells())
        .into_par_iter()
        .filter(|&c| free[c] != 0)
        .map(|c| {
            let (i, j) = (c / grid.nx, c % grid.nx);
            let lo = grid.to_scene(DVec2::new(j as f64, i as f64));
            let hi = grid.to_scene(DVec2::new(j as f64 + 1.0, i as f64 + 1.0));
            edges
                .iter()
                .map(|e| square_segment_distance(lo, hi, e.a, e.b))
                .fold(f64::INFINITY, f64::min)
        })
        .reduce(|| 0.0, f64::max)
}

/// Dilation along theta (with wrap) by `d` layers: `out[k]` = OR of
/// `loc[k - d ..= k + d]`. Layout (T, ny, nx).
pub fn dilate_theta(grid: &Grid, loc: &[u8], d: usize) -> Vec<u8> {
    let (cells, t) = (grid.cells(), grid.layers);
    if d == 0 {
        return loc.to_vec();
    }
    let mut out = vec![0u8; loc.len()];
    if 2 * d + 1 >= t {
        let mut any = vec![0u8; cells];
        for layer in loc.chunks(cells) {
            any.iter_mut().zip(layer).for_each(|(a, &v)| *a |= v);
        }
        out.par_chunks_mut(cells)
            .for_each(|layer| layer.copy_from_slice(&any));
        return out;
    }
    out.par_chunks_mut(cells)
        .enumerate()
        .for_each(|(k, layer)| {
            for s in 0..=2 * d {
                let m = (k + t + s - d) % t;
                let src = &loc[m * cells..(m + 1) * cells];
                layer.iter_mut().zip(src).for_each(|(a, &v)| *a |= v);
            }
        });
    out
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn square_segment_distances() {
        let (lo, hi) = (DVec2::ZERO, DVec2::ONE);
        // Crossing the square.
        assert_eq!(
            square_segment_distance(lo, hi, DVec2::new(-1.0, 0.5), DVec2::new(2.0, 0.5)),
            0.0
        );
        // A vertical wall at x = 3: distance 2 from the right side.
        let d = square_segment_distance(lo, hi, DVec2::new(3.0, -5.0), DVec2::new(3.0, 5.0));
        assert!((d - 2.0).abs() < 1e-12);
        // Diagonal: from corner (1, 1) to point (2, 2).
        let d = square_segment_distance(lo, hi, DVec2::new(2.0, 2.0), DVec2::new(4.0, 2.0));
        assert!((d - 2f64.sqrt()).abs() < 1e-12);
    }

    #[test]
    fn dilation_wraps() {
        let g = Grid {
            origin: DVec2::ZERO,
            h: 1.0,
            nx: 1,
            ny: 1,
            layers: 8,
            step: std::f64::consts::TAU / 8.0,
        };
        let mut loc = vec![0u8; 8];
        loc[0] = 1;
        assert_eq!(dilate_theta(&g, &loc, 1), vec![1, 1, 0, 0, 0, 0, 0, 1]);
        assert_eq!(dilate_theta(&g, &loc, 0), loc);
        assert_eq!(pan_layers(&g, 45f64.to_radians()), 1);
        assert_eq!(pan_layers(&g, 44f64.to_radians()), 0);
        assert_eq!(pan_layers(&g, 180f64.to_radians()), 3);
    }
}
