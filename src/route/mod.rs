//! Checking a route the robot drives ("Is my route safe with the
//! markers I have?"): a route file ([`parse`]) is sampled densely and every
//! sample judged with the independent pose test [`crate::pose`], as the
//! planner verifies its own paths. Owns the sampling, the weights and the
//! lost stretches; never builds the voxel grid (it only reads the grid's
//! cell size and layer width to choose the sampling) and never draws or
//! writes.
//!
//! Motion between two consecutive poses: the robot drives straight from
//! one position to the next while its heading turns the short way (a turn
//! of exactly 180 degrees goes counter-clockwise), both at a uniform rate,
//! as between plan.json waypoints. The sensor looks along the robot's
//! heading: a scene's `[robot]` pan is taken as 0 (the route gives no pan).
//! The robot's disk is not checked against the walls; only its centre must
//! stay in W.
//!
//! A sample is localized exactly when [`crate::pose::localizable`] holds at
//! its reported `(x, y, theta_deg.to_radians())`: the same f64 values the
//! result carries, so a reader re-running the pose test on a sample gets
//! the same answer.
//!
//! Weights ([`RouteSample::weight`]): a stretch between consecutive poses
//! that moves weighs its length; one that only turns on the spot weighs its
//! rotation times `h / theta_step` (turning through one layer weighs as much
//! as driving across one cell), so that its samples count about as much as
//! the samples of a drive; a repeated pose weighs 0. A stretch's weight is
//! shared equally among its sampling intervals and each interval's weight
//! half to each end sample. `localized_fraction` is the weight of localized
//! samples over the total weight (the share of localized samples when the
//! total is 0: a route of one pose).

pub mod parse;

pub use parse::{COLUMNS, parse_route};

use crate::error::{Error, Result};
use crate::grid::Grid;
use crate::planner::angdiff;
use crate::pose;
use crate::scene::Scene;
use glam::DVec2;
use rayon::prelude::*;
use serde::Serialize;
use std::path::Path;

/// Samples per cell of travel and per layer of turning (the planner's
/// verification uses the same density).
pub const SAMPLES_PER_UNIT: f64 = 4.0;
/// Most samples a route may need; a longer route is refused before anything
/// is allocated.
pub const MAX_SAMPLES: usize = 4_000_000;

/// One pose of a route file.
#[derive(Clone, Debug, PartialEq)]
pub struct RoutePose {
    /// Position in scene units, in the closed W.
    pub pos: DVec2,
    /// Robot heading in degrees, in [0, 360): the file's, any finite value,
    /// reduced exactly ([`crate::geometry::heading_deg`]).
    pub theta_deg: f64,
    /// Line of the file (1 is the header).
    pub line: usize,
}

/// A validated route: at least one pose, every position and every straight
/// drive between consecutive positions in W.
#[derive(Clone, Debug, PartialEq)]
pub struct Route {
    /// The file, for messages.
    pub origin: String,
    pub poses: Vec<RoutePose>,
}

impl Route {
    /// Reads and validates a route file against `scene`'s workspace.
    pub fn load(path: &Path, scene: &Scene) -> Result<Route> {
        let bytes = std::fs::read(path).map_err(Error::io(path, "cannot read route file"))?;
        parse_route(&bytes, &path.display().to_string(), &scene.workspace)
    }
}

/// One sampled pose and its judgement.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct RouteSample {
    /// Position in scene units.
    pub x: f64,
    pub y: f64,
    /// Robot (and sensor) heading in degrees, in [0, 360).
    pub theta_deg: f64,
    /// The pose test holds: at least l landmarks seen.
    pub localized: bool,
    /// Indices of the landmarks seen (scene file order).
    pub landmarks_seen: Vec<usize>,
    /// File line of the pose whose stretch this sample lies on (the stretch
    /// from that pose to the next).
    pub from_line: usize,
    /// This sample's share of the route's weight (module doc).
    pub weight: f64,
}

/// A maximal run of consecutive samples that are not localized.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct LostStretch {
    /// The run's first and last samples, `[x, y, theta_deg]`.
    pub from: [f64; 3],
    pub to: [f64; 3],
    /// Distance driven from `from` to `to` (0 for a turn on the spot or a
    /// single sample).
    pub length: f64,
    /// Turning from `from` to `to`, degrees.
    pub rotation_deg: f64,
    /// File lines of the poses whose stretches hold `from` and `to`.
    pub from_line: usize,
    pub to_line: usize,
}

/// The result of checking a route.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct RouteCheck {
    /// Share of the route's weight that is localized, in [0, 1] (module doc).
    pub localized_fraction: f64,
    /// Every sample is localized.
    pub fully_localized: bool,
    /// Distance driven along the whole route.
    pub length: f64,
    /// Turning along the whole route, degrees.
    pub rotation_deg: f64,
    /// Total length of the lost stretches.
    pub lost_length: f64,
    /// l: landmarks needed per pose.
    pub min_landmarks: u32,
    pub lost: Vec<LostStretch>,
    pub samples: Vec<RouteSample>,
}

/// Intervals of the stretch a -> b: per cell of travel and per layer of
/// turning, at least 1.
fn intervals(g: &Grid, a: &RoutePose, b: &RoutePose) -> f64 {
    let cells = a.pos.distance(b.pos) / g.h;
    let layers = turn(a, b).abs() / g.step;
    (cells.max(layers) * SAMPLES_PER_UNIT).ceil().max(1.0)
}

/// The short-way turn from a to b, radians.
fn turn(a: &RoutePose, b: &RoutePose) -> f64 {
    angdiff(b.theta_deg.to_radians(), a.theta_deg.to_radians())
}

/// Sampled poses (position, heading in degrees, from_line) with weights.
fn sample_poses(g: &Grid, route: &Route) -> Result<Vec<(DVec2, f64, usize, f64)>> {
    let p = &route.poses;
    let total: f64 = p.windows(2).map(|w| intervals(g, &w[0], &w[1])).sum();
    if total + 1.0 > MAX_SAMPLES as f64 {
        return Err(Error::Invalid {
            origin: route.origin.clone(),
            field: "x,y,theta_deg".into(),
            line: None,
            message: format!(
                "the route needs about {} samples at the grid's cell size {} and layer width {} deg, more than the {MAX_SAMPLES} allowed; check a shorter route or give the scene a coarser [grid]",
                crate::fmt::short(total + 1.0),
                crate::fmt::short(g.h),
                crate::fmt::short(g.step.to_degrees())
            ),
        });
    }
    let mut out = vec![(
        p[0].pos,
        crate::geometry::heading_deg(p[0].theta_deg),
        p[0].line,
        0.0,
    )];
    for w in p.windows(2) {
        let (a, b) = (&w[0], &w[1]);
        let ns = intervals(g, a, b) as usize;
        let d = a.pos.distance(b.pos);
        let rot = turn(a, b);
        let weight = if d > 0.0 { d } else { rot.abs() * g.h / g.step };
        let half = 0.5 * weight / ns as f64;
        if let Some(last) = out.last_mut() {
            last.3 += half;
        }
        for s in 1..=ns {
            let t = s as f64 / ns as f64;
            // The last sample is the next pose itself, not a rounded lerp
            // that a wall could put just outside W.
            let pos = if s == ns {
                b.pos
            } else {
                a.pos + (b.pos - a.pos) * t
            };
            let th = crate::geometry::heading_deg(a.theta_deg + rot.to_degrees() * t);
            let wt = if s == ns { half } else { 2.0 * half };
            out.push((pos, th, a.line, wt));
        }
    }
    Ok(out)
}

/// The samples of `route` with their weights, before any judgement:
/// (position, heading in degrees in [0, 360), weight), the same samples
/// [`check_route`] judges. The optimiser's route objective judges them on
/// voxels instead of with the pose test.
pub fn weighted_samples(grid: &Grid, route: &Route) -> Result<Vec<(DVec2, f64, f64)>> {
    Ok(sample_poses(grid, route)?
        .into_iter()
        .map(|(p, th, _, w)| (p, th, w))
        .collect())
}

/// Samples `route` densely on `scene` and judges every sample with the pose
/// test. `grid` is the scene's grid ([`Grid::new`]): only its cell size and
/// layer width are used, to choose the sampling density.
pub fn check_route(scene: &Scene, grid: &Grid, route: &Route) -> Result<RouteCheck> {
    if route.poses.is_empty() {
        return Err(Error::Internal("a route with no pose was checked".into()));
    }
    let ws = &scene.workspace;
    let sensor = &scene.sensors;
    let landmarks = &scene.landmarks;
    let l = sensor.min_landmarks as usize;
    let samples: Vec<RouteSample> = sample_poses(grid, route)?
        .into_par_iter()
        .map(|(pos, theta_deg, from_line, weight)| {
            let seen = pose::seen(ws, sensor, landmarks, pos, theta_deg.to_radians());
            RouteSample {
                x: pos.x,
                y: pos.y,
                theta_deg,
                localized: seen.len() >= l,
                landmarks_seen: seen,
                from_line,
                weight,
            }
        })
        .collect();
    // Folded from +0.0: an empty float sum is -0.0, which a route with no
    // localized sample would print as "-0.0%".
    let total = samples.iter().fold(0.0, |t, s| t + s.weight);
    let good = (samples.iter())
        .filter(|s| s.localized)
        .fold(0.0, |t, s| t + s.weight);
    let localized_fraction = if total > 0.0 {
        (good / total).clamp(0.0, 1.0)
    } else {
        samples.iter().filter(|s| s.localized).count() as f64 / samples.len() as f64
    };
    let (length, rotation) = motion(&samples);
    let lost = lost_stretches(&samples);
    Ok(RouteCheck {
        localized_fraction,
        fully_localized: samples.iter().all(|s| s.localized),
        length,
        rotation_deg: rotation,
        lost_length: lost.iter().fold(0.0, |t, s| t + s.length),
        min_landmarks: sensor.min_landmarks,
        lost,
        samples,
    })
}

/// Distance driven and turning (degrees) along consecutive samples.
fn motion(samples: &[RouteSample]) -> (f64, f64) {
    samples.windows(2).fold((0.0, 0.0), |(d, r), w| {
        let (a, b) = (&w[0], &w[1]);
        let step = DVec2::new(a.x, a.y).distance(DVec2::new(b.x, b.y));
        let turn = angdiff(b.theta_deg.to_radians(), a.theta_deg.to_radians()).abs();
        (d + step, r + turn.to_degrees())
    })
}

/// Maximal runs of consecutive samples that are not localized.
fn lost_stretches(samples: &[RouteSample]) -> Vec<LostStretch> {
    let mut out = Vec::new();
    let mut k = 0;
    while k < samples.len() {
        if samples[k].localized {
            k += 1;
            continue;
        }
        let start = k;
        while k < samples.len() && !samples[k].localized {
            k += 1;
        }
        let run = &samples[start..k];
        let (length, rotation_deg) = motion(run);
        let (a, b) = (&run[0], &run[run.len() - 1]);
        out.push(LostStretch {
            from: [a.x, a.y, a.theta_deg],
            to: [b.x, b.y, b.theta_deg],
            length,
            rotation_deg,
            from_line: a.from_line,
            to_line: b.from_line,
        });
    }
    out
}
