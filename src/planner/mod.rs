//! Reliable paths (paper section 5, DESIGN.md section 5): a trajectory of
//! the robot (x, y, theta_robot, beta) along which every motion of an
//! extern parameter (x, y, theta_robot) happens with the sensor pose
//! (x, y, theta_robot + beta) inside L, while the pan beta (intern) may move
//! alone, even outside L.
//!
//! The search runs on the sensor-space voxels of L restricted to the cells
//! where the robot fits ([`RobotSpace::sensor_loc`]): 6-connected moves (4 in
//! the plane, theta +-1 with wrap; sound by DESIGN section 3), plus
//! intern-only pan moves at one cell between runs of L that are at most
//! 2 floor(beta_lim / step) layers apart (the robot turns to the middle
//! orientation while the pan keeps the sensor fixed, the pan sweeps, the
//! robot turns back). Cost: path length + w * rotation (robot and pan
//! angles, radians). A* with an admissible heuristic (Manhattan distance in
//! the plane, which 4-connected moves cannot beat, plus w times the angular
//! distance to the goal layers).
//!
//! The raster path is smoothed by straight shortcuts (linear in x, y,
//! theta) accepted only when every voxel the shortcut passes through is in
//! L (an exact 3D traversal, ties counted on both sides) and the independent
//! pose test passes along it. Every returned trajectory is then verified by
//! dense sampling with [`crate::pose`]; a failure is an error, never a
//! silently wrong answer.
//!
//! With `allow_blind`, when no reliable path exists, the search runs over
//! every voxel where the robot fits and minimises first the motion outside
//! L (length + w * rotation of the blind parts), then the cost.
//!
//! This file owns the public types (options, the plan written to plan.json,
//! the no-path answer), the poses the other rooms pass around, the
//! tolerances, and [`Planner::plan`], which runs the rooms in order:
//! `query.rs` (check the query, the ways into L at each end, why an end is
//! not localizable), `search.rs` (A* over the voxels), `trajectory.rs`
//! (raster path to poses and segments), `smooth.rs` (shortcuts that stay in
//! L) and `verify.rs` (dense sampling and the plan's figures). It never
//! draws: the render room draws plans (`render::plan`).

mod query;
mod search;
mod smooth;
mod trajectory;
mod verify;

use crate::error::Result;
use crate::geometry::angle_of;
use crate::grid::Grid;
use crate::robot::RobotSpace;
use crate::scene::{PlanQuery, Scene};
use glam::DVec2;
use serde::Serialize;
use std::f64::consts::{PI, TAU};
use std::time::Instant;

/// Slack for comparisons of values the planner computes exactly up to a few
/// roundings (angle differences, a pose against the one before it, a pan
/// against its limit): f64 rounding on scene-sized numbers stays near 1e-15,
/// while the smallest real motion (a fraction of a cell or of a layer) is
/// many orders above 1e-12.
const EXACT_EPS: f64 = 1e-12;

/// Slack of the verification's checks on interpolated poses (the pan limit,
/// the robot's clearance from the walls): sampled poses carry the rounding
/// of an interpolation and of a distance to a polygon, well under 1e-9,
/// while a real violation is a visible fraction of a cell.
const SAMPLE_EPS: f64 = 1e-9;

/// Crossings of voxel faces closer than this along a shortcut (parameter in
/// [0, 1]) count as one crossing of an edge or corner, so every voxel
/// around it is checked: a near-tie is judged on both sides, never on the
/// one that rounding happens to pick.
const CROSSING_TIE: f64 = 1e-9;

/// Planner settings.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct PlanOptions {
    /// w in cost = length + w * rotation (scene units per radian).
    pub rotation_weight: f64,
    /// Return the path that minimises the motion outside L when no reliable
    /// path exists.
    pub allow_blind: bool,
    /// Smooth the raster path by straight shortcuts.
    pub smooth: bool,
}

impl Default for PlanOptions {
    fn default() -> Self {
        PlanOptions {
            rotation_weight: 1.0,
            allow_blind: false,
            smooth: true,
        }
    }
}

impl PlanOptions {
    /// The largest rotation weight on `grid`: a path visits each voxel at
    /// most once and turns (robot and pan) at most 2 pi between two, so its
    /// w x rotation stays below a quarter of the largest f64 (room for the
    /// length and the sums of the search) for every w up to this.
    pub fn max_rotation_weight(grid: &Grid) -> f64 {
        f64::MAX / 4.0 / (grid.voxels().max(1) as f64 * TAU)
    }

    /// Refuses a rotation weight below 0, not finite, or above
    /// [`PlanOptions::max_rotation_weight`] (an [`crate::Error::Parameter`]
    /// named `"rotation_weight"`, with the range allowed).
    pub fn check(&self, grid: &Grid) -> Result<()> {
        let w = self.rotation_weight;
        let max = PlanOptions::max_rotation_weight(grid);
        if w.is_finite() && (0.0..=max).contains(&w) {
            return Ok(());
        }
        Err(crate::Error::parameter(
            "rotation_weight",
            crate::fmt::short(w),
            format!(
                "give a weight from 0 to {} (scene units per radian of rotation); above it the cost length + w x rotation of a path through the grid's {} voxels could overflow",
                crate::fmt::short(max),
                grid.voxels()
            ),
        ))
    }
}

/// A pose of the robot, as written to plan.json.
#[derive(Clone, Copy, Debug, PartialEq, Serialize)]
pub struct Waypoint {
    pub x: f64,
    pub y: f64,
    /// Robot orientation in degrees, [0, 360).
    pub theta_deg: f64,
    /// Pan angle in degrees (sensor = robot + pan).
    pub beta_deg: f64,
}

/// The motion between two consecutive waypoints.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct Segment {
    /// Only beta moves (x, y, theta stand still); may leave L.
    pub intern_only: bool,
    /// The segment may leave L (only with `allow_blind`).
    pub blind: bool,
    /// Landmarks seen at every sampled pose of the segment (the data
    /// association hint), by index and label.
    pub landmarks_in_view: Vec<usize>,
    pub landmarks_in_view_names: Vec<String>,
    /// Landmarks seen at some sampled pose.
    pub landmarks_seen: Vec<usize>,
    pub length: f64,
    pub rotation_deg: f64,
}

/// What the verification sampled.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct Verification {
    pub poses_checked: usize,
    /// Poses on extern segments that the pose test judged localizable.
    pub localizable_poses: usize,
}

/// A returned trajectory.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct Plan {
    /// No segment leaves L.
    pub reliable: bool,
    pub waypoints: Vec<Waypoint>,
    pub segments: Vec<Segment>,
    pub total_length: f64,
    /// Robot rotation plus pan rotation, degrees.
    pub total_rotation_deg: f64,
    /// length + w * rotation (radians).
    pub cost: f64,
    pub rotation_weight: f64,
    /// Length travelled outside L (blind segments).
    pub blind_length: f64,
    /// Robot rotation (theta, an extern parameter) on blind segments,
    /// degrees: the turning done outside L. The pan's own motion is free to
    /// leave L and is not counted.
    pub blind_rotation_deg: f64,
    /// Longest run of consecutive blind segments, in length.
    pub longest_blind_stretch: f64,
    pub intern_only_segments: usize,
    pub raster_steps: usize,
    pub verification: Verification,
    pub expanded_nodes: usize,
    pub seconds: f64,
}

/// Why no reliable path exists.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize)]
#[serde(rename_all = "snake_case")]
pub enum NoPathKind {
    StartNotLocalizable,
    GoalNotLocalizable,
    Disconnected,
}

/// No reliable path, with the reason in words.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct NoPath {
    pub kind: NoPathKind,
    pub reason: String,
}

/// The planner's answer to a valid query.
#[derive(Clone, Debug, PartialEq)]
pub enum Outcome {
    Found(Box<Plan>),
    NoPath(NoPath),
}

/// Angle a - b in (-pi, pi].
pub fn angdiff(a: f64, b: f64) -> f64 {
    let d = (a - b).rem_euclid(TAU);
    if d > PI { d - TAU } else { d }
}

/// Direction from a point to a landmark, for pictures.
pub fn bearing(from: DVec2, to: DVec2) -> f64 {
    angle_of(to - from)
}

/// A robot pose inside the planner.
#[derive(Clone, Copy, Debug, PartialEq)]
struct P {
    pos: DVec2,
    /// Robot orientation (radians, unwrapped along the path).
    theta: f64,
    beta: f64,
}

impl P {
    fn sensor(&self) -> f64 {
        self.theta + self.beta
    }
}

#[derive(Clone, Copy, Debug, PartialEq, Eq)]
enum Kind {
    /// x, y, theta move with beta fixed.
    Travel,
    /// theta and beta move oppositely: the sensor stays still.
    Turn,
    /// Only beta moves.
    Pan,
}

#[derive(Clone, Copy, Debug)]
struct Seg {
    kind: Kind,
    blind: bool,
}

/// Interpolates a segment: angles the short way (theta) and linearly (beta).
fn lerp(a: &P, b: &P, t: f64) -> P {
    P {
        pos: a.pos + (b.pos - a.pos) * t,
        theta: a.theta + angdiff(b.theta, a.theta) * t,
        beta: a.beta + (b.beta - a.beta) * t,
    }
}

/// How the trajectory enters L at the start (or leaves it at the goal).
#[derive(Clone, Copy, Debug)]
enum StartKind {
    Direct,
    /// Pan first to put the sensor on this layer.
    Pan(usize),
}

/// The planner for one scene and landmark set.
pub struct Planner<'a> {
    pub scene: &'a Scene,
    pub rs: &'a RobotSpace,
    /// The scene's landmarks, markers included (the pose test judges them).
    pub landmarks: Vec<crate::scene::Landmark>,
}

impl<'a> Planner<'a> {
    pub fn new(scene: &'a Scene, rs: &'a RobotSpace) -> Planner<'a> {
        Planner {
            scene,
            rs,
            landmarks: scene.landmarks.clone(),
        }
    }

    fn grid(&self) -> &Grid {
        &self.rs.grid
    }

    fn node(&self, k: usize, c: (usize, usize)) -> usize {
        let g = self.grid();
        (k * g.ny + c.0) * g.nx + c.1
    }

    fn node_pose(&self, x: usize) -> P {
        let g = self.grid();
        let (k, i, j) = (x / g.cells(), (x / g.nx) % g.ny, x % g.nx);
        P {
            pos: g.cell_center(i, j),
            theta: g.theta(k),
            beta: 0.0,
        }
    }

    /// Plans one query. Bad queries are errors ([`crate::Error::Query`]); a
    /// valid query with no reliable path is [`Outcome::NoPath`] (unless
    /// `allow_blind` finds one).
    /// Whether `q` can be asked (both poses in W, on the grid, where the
    /// robot fits, pans within the limit), without planning: a front end
    /// checks every query before it plans the first.
    pub fn check(&self, q: &PlanQuery) -> Result<()> {
        self.query(q).map(|_| ())
    }

    pub fn plan(&self, q: &PlanQuery, opts: &PlanOptions) -> Result<Outcome> {
        let t0 = Instant::now();
        opts.check(self.grid())?;
        let qy = self.query(q)?;
        let w = opts.rotation_weight;
        let ends = self.ends(&qy, w);
        let mut no_path = self.unreachable_end(&qy, &ends);
        let mut found = None;
        let mut expanded = 0;
        if no_path.is_none() {
            let (r, e) = self.search(&ends.starts, &ends.goals, qy.cg, false, w);
            expanded += e;
            match r {
                Some(p) => found = Some(p),
                None => no_path = Some(self.disconnected(&ends)),
            }
        }
        if found.is_none() && opts.allow_blind {
            // Blind search: every voxel where the robot fits is a node.
            let blind = ends.with_direct(w, &qy, &self.rs.sensor_loc);
            let (r, e) = self.search(&blind.starts, &blind.goals, qy.cg, true, w);
            expanded += e;
            found = r;
        }
        let Some(raster) = found else {
            return Ok(Outcome::NoPath(no_path.unwrap_or(NoPath {
                kind: NoPathKind::Disconnected,
                reason: "no path at all: start and goal lie in parts of the space where the robot fits that are not connected".into(),
            })));
        };
        let (mut poses, mut segs) = self.trajectory(&qy, &raster);
        if opts.smooth {
            (poses, segs) = self.smooth(poses, segs);
        }
        (poses, segs) = trajectory::merge_collinear(poses, segs);
        let mut plan = self.finish(&poses, &segs, w)?;
        plan.raster_steps = raster.nodes.len();
        plan.expanded_nodes = expanded;
        plan.seconds = t0.elapsed().as_secs_f64();
        Ok(Outcome::Found(Box::new(plan)))
    }
}
