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

use crate::error::{Error, Result};
use crate::geometry::angle_of;
use crate::grid::Grid;
use crate::measures::label;
use crate::pose;
use crate::robot::RobotSpace;
use crate::scene::{PlanQuery, Scene};
use glam::DVec2;
use serde::Serialize;
use std::cmp::Ordering;
use std::collections::{BinaryHeap, HashMap};
use std::f64::consts::{PI, TAU};
use std::time::Instant;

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

#[derive(Clone, Copy, Debug)]
enum StartKind {
    Direct,
    /// Pan first to put the sensor on this layer.
    Pan(usize),
}

#[derive(Clone, Copy, PartialEq)]
struct Key {
    f: f64,
    g: f64,
    node: u32,
}
impl Eq for Key {}
impl Ord for Key {
    fn cmp(&self, o: &Self) -> Ordering {
        // Min-heap on f, then larger g first (deeper nodes break ties).
        o.f.total_cmp(&self.f)
            .then(self.g.total_cmp(&o.g))
            .then(o.node.cmp(&self.node))
    }
}
impl PartialOrd for Key {
    fn partial_cmp(&self, o: &Self) -> Option<Ordering> {
        Some(self.cmp(o))
    }
}

const NONE: u32 = u32::MAX;
const START: u32 = u32::MAX - 1;

/// The planner for one scene and landmark set.
pub struct Planner<'a> {
    pub scene: &'a Scene,
    pub rs: &'a RobotSpace,
    pub landmarks: Vec<DVec2>,
}

/// A query checked against the scene, in grid terms.
struct Query {
    start: P,
    goal: P,
    cs: (usize, usize),
    cg: (usize, usize),
}

impl<'a> Planner<'a> {
    pub fn new(scene: &'a Scene, rs: &'a RobotSpace) -> Planner<'a> {
        Planner {
            scene,
            rs,
            landmarks: scene.landmark_positions(),
        }
    }

    fn grid(&self) -> &Grid {
        &self.rs.grid
    }

    fn check_pose(&self, which: &str, x: f64, y: f64, beta: f64) -> Result<(usize, usize)> {
        let ws = &self.scene.workspace;
        let p = DVec2::new(x, y);
        let here = format!("{which} ({x}, {y})");
        if !ws.contains(p) {
            let in_outer = crate::geometry::inside_ring(&ws.outer, p);
            let hole = ws
                .holes
                .iter()
                .position(|h| crate::geometry::inside_ring(h, p));
            return Err(Error::Usage(match (in_outer, hole) {
                (true, Some(h)) => format!(
                    "{here} is inside an obstacle (workspace.holes[{h}]); give a point of the free space W"
                ),
                _ => format!(
                    "{here} is outside the workspace W; give a point inside workspace.outer"
                ),
            }));
        }
        let lim = self.rs.pan_limit;
        if beta.abs() > lim + 1e-12 {
            return Err(Error::Usage(format!(
                "{which} pan {:.3} deg is beyond the pan limit +-{:.3} deg ([robot] pan_limit_deg)",
                beta.to_degrees(),
                lim.to_degrees()
            )));
        }
        let Some((i, j)) = self.grid().cell_of(p) else {
            return Err(Error::Usage(format!("{here} is off the grid")));
        };
        if !self.rs.fits(i, j) {
            let d = ws.boundary_distance(p).0;
            return Err(Error::Usage(format!(
                "the robot (radius {}) cannot stand at {here}: its centre must lie in a grid cell whose whole square is at least the radius from every wall, and this cell is not (the point is {d:.4} from the nearest wall)",
                self.rs.radius
            )));
        }
        Ok((i, j))
    }

    fn query(&self, q: &PlanQuery) -> Result<Query> {
        let cs = self.check_pose("start", q.start[0], q.start[1], q.start_pan)?;
        let cg = self.check_pose("goal", q.goal[0], q.goal[1], q.goal_pan)?;
        let mk = |v: [f64; 3], beta: f64| P {
            pos: DVec2::new(v[0], v[1]),
            theta: v[2],
            beta,
        };
        Ok(Query {
            start: mk(q.start, q.start_pan),
            goal: mk(q.goal, q.goal_pan),
            cs,
            cg,
        })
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

    /// Sensor layers m at cell c that are in L and within the pan limit of
    /// robot orientation `theta` (exact angle), other than `except`.
    fn pan_layers_from(&self, c: (usize, usize), theta: f64, except: usize) -> Vec<usize> {
        let g = self.grid();
        (0..g.layers)
            .filter(|&m| {
                m != except
                    && self.rs.sensor_loc[self.node(m, c)] != 0
                    && angdiff(g.theta(m), theta).abs() <= self.rs.pan_limit + 1e-12
            })
            .collect()
    }

    /// Plans one query. Bad queries are errors; a valid query with no
    /// reliable path is [`Outcome::NoPath`] (unless `allow_blind` finds one).
    pub fn plan(&self, q: &PlanQuery, opts: &PlanOptions) -> Result<Outcome> {
        let t0 = Instant::now();
        let qy = self.query(q)?;
        let g = *self.grid();
        let w = opts.rotation_weight.max(0.0);
        let loc = &self.rs.sensor_loc;
        let ms = g.layer_of(qy.start.sensor());
        let mg = g.layer_of(qy.goal.sensor());
        let s_direct = self.node(ms, qy.cs);
        let g_direct = self.node(mg, qy.cg);

        // Start options: the sensor voxel itself, or a pan into L.
        let mut starts: Vec<(usize, f64, StartKind)> = Vec::new();
        if loc[s_direct] != 0 {
            starts.push((s_direct, w * qy.start.beta.abs(), StartKind::Direct));
        }
        for m in self.pan_layers_from(qy.cs, qy.start.theta, ms) {
            let b = angdiff(g.theta(m), qy.start.theta);
            let c = w * ((b - qy.start.beta).abs() + b.abs());
            starts.push((self.node(m, qy.cs), c, StartKind::Pan(m)));
        }
        let mut goals: HashMap<usize, (f64, StartKind)> = HashMap::new();
        if loc[g_direct] != 0 {
            goals.insert(g_direct, (w * qy.goal.beta.abs(), StartKind::Direct));
        }
        for m in self.pan_layers_from(qy.cg, qy.goal.theta, mg) {
            let b = angdiff(g.theta(m), qy.goal.theta);
            let c = w * (b.abs() + (qy.goal.beta - b).abs());
            goals.insert(self.node(m, qy.cg), (c, StartKind::Pan(m)));
        }

        let fail_reason = |which: &str, p: &P| {
            let seen = pose::seen(
                &self.scene.workspace,
                &self.scene.sensor,
                &self.landmarks,
                p.pos,
                p.sensor(),
            );
            format!(
                "{which} ({}, {}, robot {:.2} deg, pan {:.2} deg) is not localizable: its sensor voxel is not in L (the exact pose sees {} of the l = {} landmarks needed{}), and no pan within +-{:.1} deg puts the sensor in L there",
                p.pos.x,
                p.pos.y,
                p.theta.to_degrees(),
                p.beta.to_degrees(),
                seen.len(),
                self.scene.sensor.min_landmarks,
                if seen.is_empty() {
                    String::new()
                } else {
                    format!(
                        ": {}",
                        seen.iter()
                            .map(|&b| self.scene.landmark_label(b))
                            .collect::<Vec<_>>()
                            .join(", ")
                    )
                },
                self.rs.pan_limit.to_degrees()
            )
        };

        let mut no_path = if starts.is_empty() {
            Some(NoPath {
                kind: NoPathKind::StartNotLocalizable,
                reason: fail_reason("start", &qy.start),
            })
        } else if goals.is_empty() {
            Some(NoPath {
                kind: NoPathKind::GoalNotLocalizable,
                reason: fail_reason("goal", &qy.goal),
            })
        } else {
            None
        };
        let mut found = None;
        let mut expanded = 0;
        if no_path.is_none() {
            let (r, e) = self.search(&starts, &goals, qy.cg, false, w);
            expanded += e;
            match r {
                Some(p) => found = Some(p),
                None => {
                    let comps = label(&g, |x| loc[x] != 0);
                    let labels = comps.labels(&g);
                    let sc = labels[starts[0].0];
                    let gc = labels[*goals.keys().next().unwrap()];
                    no_path = Some(NoPath {
                        kind: NoPathKind::Disconnected,
                        reason: format!(
                            "start and goal lie in different components of L (where the robot fits): component {sc} and component {gc} of {}, and no pan move links them (pan limit +-{:.1} deg lets the sensor jump at most {} layers of {:.1} deg at a standstill)",
                            comps.count,
                            self.rs.pan_limit.to_degrees(),
                            2 * self.rs.pan_layers,
                            g.step.to_degrees()
                        ),
                    });
                }
            }
        }
        if found.is_none() && opts.allow_blind {
            // Blind search: every voxel where the robot fits is a node.
            let mut bstarts = starts.clone();
            if loc[s_direct] == 0 {
                bstarts.push((s_direct, w * qy.start.beta.abs(), StartKind::Direct));
            }
            let mut bgoals = goals.clone();
            bgoals
                .entry(g_direct)
                .or_insert((w * qy.goal.beta.abs(), StartKind::Direct));
            let (r, e) = self.search(&bstarts, &bgoals, qy.cg, true, w);
            expanded += e;
            found = r;
        }
        let Some((nodes, sk, gk)) = found else {
            return Ok(Outcome::NoPath(no_path.unwrap_or(NoPath {
                kind: NoPathKind::Disconnected,
                reason: "no path at all: start and goal lie in parts of the space where the robot fits that are not connected".into(),
            })));
        };
        let raster_steps = nodes.len();
        let (mut poses, mut segs) = self.trajectory(&qy, &nodes, sk, gk);
        if opts.smooth {
            (poses, segs) = self.smooth(poses, segs);
        }
        (poses, segs) = merge_collinear(poses, segs);
        let mut plan = self.finish(&poses, &segs, w)?;
        plan.raster_steps = raster_steps;
        plan.expanded_nodes = expanded;
        plan.seconds = t0.elapsed().as_secs_f64();
        Ok(Outcome::Found(Box::new(plan)))
    }

    /// A* from `starts` to `goals`; returns the node path with the chosen
    /// start and goal kinds, and the number of expanded nodes.
    #[allow(clippy::type_complexity)]
    fn search(
        &self,
        starts: &[(usize, f64, StartKind)],
        goals: &HashMap<usize, (f64, StartKind)>,
        cg: (usize, usize),
        blind: bool,
        w: f64,
    ) -> (Option<(Vec<usize>, StartKind, StartKind)>, usize) {
        let g = self.grid();
        let (nx, ny, t, cells) = (g.nx, g.ny, g.layers, g.cells());
        let loc = &self.rs.sensor_loc;
        let allowed = &self.rs.allowed;
        let node_ok = |x: usize| {
            if blind {
                allowed[x % cells] != 0
            } else {
                loc[x] != 0
            }
        };
        // Blind motion dominates the key: lexicographic in effect.
        let big = 1e6 * (1.0 + (nx + ny) as f64 * g.h + w * TAU);
        let rot = w * g.step;
        let d2 = 2 * self.rs.pan_layers;
        // Angular part of the heuristic per layer.
        let goal_layers: Vec<usize> = goals.keys().map(|&x| x / cells).collect();
        let theta_h: Vec<f64> = (0..t)
            .map(|k| {
                goal_layers
                    .iter()
                    .map(|&m| {
                        let d = (k + t - m) % t;
                        d.min(t - d)
                    })
                    .min()
                    .unwrap_or(0) as f64
                    * rot
            })
            .collect();
        let heur = |x: usize| {
            let (k, i, j) = (x / cells, (x / nx) % ny, x % nx);
            (i.abs_diff(cg.0) + j.abs_diff(cg.1)) as f64 * g.h + theta_h[k]
        };
        let mut dist = vec![f64::INFINITY; g.voxels()];
        let mut parent = vec![NONE; g.voxels()];
        let mut start_kind: HashMap<usize, StartKind> = HashMap::new();
        let mut heap = BinaryHeap::new();
        for &(x, c, kind) in starts {
            let c = if loc[x] == 0 { c + big * c } else { c };
            if c < dist[x] {
                dist[x] = c;
                parent[x] = START;
                start_kind.insert(x, kind);
                heap.push(Key {
                    f: c + heur(x),
                    g: c,
                    node: x as u32,
                });
            }
        }
        let mut best: Option<(f64, usize)> = None;
        let mut expanded = 0usize;
        while let Some(Key { f, g: gx, node }) = heap.pop() {
            let x = node as usize;
            if gx > dist[x] {
                continue;
            }
            if let Some((b, _)) = best
                && f >= b
            {
                break;
            }
            expanded += 1;
            if let Some(&(suffix, _)) = goals.get(&x) {
                let s = if loc[x] == 0 {
                    suffix + big * suffix
                } else {
                    suffix
                };
                let total = gx + s;
                if best.is_none_or(|(b, _)| total < b) {
                    best = Some((total, x));
                }
            }
            let (k, i, j) = (x / cells, (x / nx) % ny, x % nx);
            let in_l = loc[x] != 0;
            let mut relax = |y: usize, c: f64| {
                let ny_ = gx + c;
                if ny_ < dist[y] {
                    dist[y] = ny_;
                    parent[y] = x as u32;
                    heap.push(Key {
                        f: ny_ + heur(y),
                        g: ny_,
                        node: y as u32,
                    });
                }
            };
            let blind_part = |y: usize, len: f64| {
                if !blind {
                    0.0
                } else {
                    big * 0.5 * len * ((!in_l) as u8 + (loc[y] == 0) as u8) as f64
                }
            };
            let mut nbs = [usize::MAX; 6];
            if j > 0 {
                nbs[0] = x - 1;
            }
            if j + 1 < nx {
                nbs[1] = x + 1;
            }
            if i > 0 {
                nbs[2] = x - nx;
            }
            if i + 1 < ny {
                nbs[3] = x + nx;
            }
            for y in nbs.into_iter().take(4).filter(|&y| y != usize::MAX) {
                if node_ok(y) {
                    relax(y, g.h + blind_part(y, g.h));
                }
            }
            if t > 1 {
                let up = ((k + 1) % t) * cells + (x % cells);
                let down = ((k + t - 1) % t) * cells + (x % cells);
                for y in [up, down] {
                    if y != x && node_ok(y) {
                        relax(y, rot + blind_part(y, rot));
                    }
                }
            }
            // Intern-only pan moves from the ends of a run of L to the
            // nearest layer of each other run within 2 D layers.
            if in_l && d2 >= 2 && t > 2 {
                let c = x % cells;
                let at = |m: usize| loc[(m % t) * cells + c] != 0;
                if !at(k + 1) {
                    for s in 2..=d2.min(t - 1) {
                        let m = (k + s) % t;
                        if at(m) && !at(m + t - 1) {
                            relax(m * cells + c, 2.0 * s as f64 * rot);
                        }
                    }
                }
                if !at(k + t - 1) {
                    for s in 2..=d2.min(t - 1) {
                        let m = (k + t - s) % t;
                        if at(m) && !at(m + 1) {
                            relax(m * cells + c, 2.0 * s as f64 * rot);
                        }
                    }
                }
            }
        }
        let Some((_, end)) = best else {
            return (None, expanded);
        };
        let mut path = vec![end];
        let mut x = end;
        while parent[x] != START {
            x = parent[x] as usize;
            path.push(x);
        }
        path.reverse();
        let sk = start_kind[&path[0]];
        let gk = goals[&end].1;
        (Some((path, sk, gk)), expanded)
    }

    /// Poses and segments of a node path, with the start and goal moves.
    fn trajectory(
        &self,
        qy: &Query,
        nodes: &[usize],
        sk: StartKind,
        gk: StartKind,
    ) -> (Vec<P>, Vec<Seg>) {
        let g = *self.grid();
        let (cells, t) = (g.cells(), g.layers);
        let loc = &self.rs.sensor_loc;
        let mut poses = vec![qy.start];
        let mut segs: Vec<Seg> = Vec::new();
        let mut push = |poses: &mut Vec<P>, p: P, kind: Kind, blind: bool| {
            let last = poses.last().unwrap();
            if last.pos.distance(p.pos) < 1e-12
                && angdiff(p.theta, last.theta).abs() < 1e-12
                && (p.beta - last.beta).abs() < 1e-12
            {
                return;
            }
            poses.push(p);
            segs.push(Seg { kind, blind });
        };
        let s = qy.start;
        let first_blind = loc[nodes[0]] == 0;
        match sk {
            StartKind::Direct => {
                let p = P {
                    pos: s.pos,
                    theta: s.sensor(),
                    beta: 0.0,
                };
                push(&mut poses, p, Kind::Turn, first_blind);
            }
            StartKind::Pan(m) => {
                let b = angdiff(g.theta(m), s.theta);
                push(&mut poses, P { beta: b, ..s }, Kind::Pan, false);
                let p = P {
                    pos: s.pos,
                    theta: s.theta + b,
                    beta: 0.0,
                };
                push(&mut poses, p, Kind::Turn, false);
            }
        }
        // The start pose already lies in the first node's voxel. Later, a
        // move in the plane goes to the centre of the next cell; a theta
        // move or a pan keeps the position: every travel segment then lies
        // in the convex union of two face-adjacent voxels.
        for w in nodes.windows(2) {
            let (x, y) = (w[0], w[1]);
            let (kx, ky) = (x / cells, y / cells);
            let same_cell = x % cells == y % cells;
            let up = (ky + t - kx) % t;
            let down = (kx + t - ky) % t;
            if same_cell && up != 1 && down != 1 {
                // Intern-only pan jump at this cell.
                let d2 = 2 * self.rs.pan_layers;
                let delta = if up <= d2 { up as f64 } else { -(down as f64) } * g.step;
                let here = poses.last().unwrap().pos;
                let th = g.theta(kx);
                let mid = th + delta / 2.0;
                push(
                    &mut poses,
                    P {
                        pos: here,
                        theta: mid,
                        beta: th - mid,
                    },
                    Kind::Turn,
                    false,
                );
                push(
                    &mut poses,
                    P {
                        pos: here,
                        theta: mid,
                        beta: delta / 2.0,
                    },
                    Kind::Pan,
                    false,
                );
                push(
                    &mut poses,
                    P {
                        pos: here,
                        theta: th + delta,
                        beta: 0.0,
                    },
                    Kind::Turn,
                    false,
                );
            } else {
                let blind = loc[x] == 0 || loc[y] == 0;
                let mut p = self.node_pose(y);
                if same_cell {
                    p.pos = poses.last().unwrap().pos;
                }
                push(&mut poses, p, Kind::Travel, blind);
            }
        }
        let last = *nodes.last().unwrap();
        let last_blind = loc[last] == 0;
        let gq = qy.goal;
        match gk {
            StartKind::Direct => {
                let p = P {
                    pos: gq.pos,
                    theta: gq.sensor(),
                    beta: 0.0,
                };
                push(&mut poses, p, Kind::Travel, last_blind);
                push(&mut poses, gq, Kind::Turn, last_blind);
            }
            StartKind::Pan(m) => {
                let tm = g.theta(m);
                let p = P {
                    pos: gq.pos,
                    theta: tm,
                    beta: 0.0,
                };
                push(&mut poses, p, Kind::Travel, false);
                let b = angdiff(tm, gq.theta);
                push(
                    &mut poses,
                    P {
                        pos: gq.pos,
                        theta: gq.theta,
                        beta: b,
                    },
                    Kind::Turn,
                    false,
                );
                push(&mut poses, gq, Kind::Pan, false);
            }
        }
        (poses, segs)
    }

    /// Every voxel that the straight sensor motion a -> b (x, y, theta
    /// linear, theta the short way) passes through lies in L. Exact cell
    /// traversal; where the motion crosses several voxel faces at once every
    /// voxel around the crossing must be in L.
    pub fn voxels_in_l(&self, a: (DVec2, f64), b: (DVec2, f64)) -> bool {
        let g = self.grid();
        let (nx, ny, t) = (g.nx as i64, g.ny as i64, g.layers as i64);
        let loc = &self.rs.sensor_loc;
        let ua = g.to_cell(a.0);
        let ub = g.to_cell(b.0);
        let wa = a.1 / g.step + 0.5;
        let wb = wa + angdiff(b.1, a.1) / g.step;
        let p0 = [ua.x, ua.y, wa];
        let p1 = [ub.x, ub.y, wb];
        let clampc = |v: f64, n: i64| (v.floor() as i64).clamp(0, n - 1);
        let mut cur = [clampc(p0[0], nx), clampc(p0[1], ny), p0[2].floor() as i64];
        let ok = |c: [i64; 3]| {
            if c[0] < 0 || c[1] < 0 || c[0] >= nx || c[1] >= ny {
                return false;
            }
            let k = c[2].rem_euclid(t);
            loc[((k * ny + c[1]) * nx + c[0]) as usize] != 0
        };
        if !ok(cur) {
            return false;
        }
        let d = [p1[0] - p0[0], p1[1] - p0[1], p1[2] - p0[2]];
        let mut step = [0i64; 3];
        let mut next_t = [f64::INFINITY; 3];
        let mut dt = [f64::INFINITY; 3];
        for a in 0..3 {
            if d[a] > 0.0 {
                step[a] = 1;
                next_t[a] = ((cur[a] + 1) as f64 - p0[a]) / d[a];
                dt[a] = 1.0 / d[a];
            } else if d[a] < 0.0 {
                step[a] = -1;
                next_t[a] = (cur[a] as f64 - p0[a]) / d[a];
                dt[a] = -1.0 / d[a];
            }
        }
        let eps = 1e-9;
        let mut guard = 0usize;
        loop {
            let tmin = next_t[0].min(next_t[1]).min(next_t[2]);
            if tmin > 1.0 {
                return true;
            }
            guard += 1;
            if guard > 10_000_000 {
                return false;
            }
            let axes: Vec<usize> = (0..3).filter(|&a| next_t[a] <= tmin + eps).collect();
            // Every voxel reached by stepping a non-empty subset of the axes.
            let n = axes.len();
            for sub in 1..(1u32 << n) {
                let mut c = cur;
                for (bit, &a) in axes.iter().enumerate() {
                    if sub >> bit & 1 == 1 {
                        c[a] += step[a];
                    }
                }
                if !ok(c) {
                    return false;
                }
            }
            for &a in &axes {
                cur[a] += step[a];
                next_t[a] += dt[a];
            }
        }
    }

    /// Samples a sensor motion with the pose test; true when every sampled
    /// pose is localizable. `per_unit` samples per cell and per layer.
    fn poses_ok(&self, a: &P, b: &P, per_unit: f64) -> bool {
        let n = samples(self.grid(), a, b, per_unit);
        (0..=n).all(|s| {
            let p = lerp(a, b, s as f64 / n as f64);
            pose::localizable(
                &self.scene.workspace,
                &self.scene.sensor,
                &self.landmarks,
                p.pos,
                p.sensor(),
            )
        })
    }

    fn shortcut_ok(&self, a: &P, b: &P) -> bool {
        self.voxels_in_l((a.pos, a.sensor()), (b.pos, b.sensor())) && self.poses_ok(a, b, 2.0)
    }

    /// Replaces runs of reliable travel by straight shortcuts.
    fn smooth(&self, poses: Vec<P>, segs: Vec<Seg>) -> (Vec<P>, Vec<Seg>) {
        let mut out_p = vec![poses[0]];
        let mut out_s = Vec::new();
        let mut s = 0;
        while s < segs.len() {
            let smoothable = |x: &Seg| x.kind == Kind::Travel && !x.blind;
            if !smoothable(&segs[s]) {
                out_p.push(poses[s + 1]);
                out_s.push(segs[s]);
                s += 1;
                continue;
            }
            let mut e = s;
            while e < segs.len() && smoothable(&segs[e]) {
                e += 1;
            }
            // Run of travel: poses[s..=e].
            let run = &poses[s..=e];
            let n = run.len() - 1;
            let mut i = 0;
            while i < n {
                let mut lo = i + 1;
                let mut probe = i + 2;
                while probe <= n && self.shortcut_ok(&run[i], &run[probe]) {
                    lo = probe;
                    probe = i + 2 * (probe - i);
                }
                let mut hi = probe.min(n + 1);
                while hi - lo > 1 {
                    let mid = (lo + hi) / 2;
                    if self.shortcut_ok(&run[i], &run[mid]) {
                        lo = mid;
                    } else {
                        hi = mid;
                    }
                }
                out_p.push(run[lo]);
                out_s.push(Seg {
                    kind: Kind::Travel,
                    blind: false,
                });
                i = lo;
            }
            s = e;
        }
        (out_p, out_s)
    }

    /// Verifies the trajectory with the pose test and computes its figures.
    fn finish(&self, poses: &[P], segs: &[Seg], w: f64) -> Result<Plan> {
        let ws = &self.scene.workspace;
        let sensor = &self.scene.sensor;
        let r = self.rs.radius;
        let lim = self.rs.pan_limit;
        let mut segments = Vec::new();
        let (mut checked, mut good) = (0usize, 0usize);
        let (mut length, mut rotation, mut blind_len, mut stretch, mut longest) =
            (0.0, 0.0, 0.0, 0.0f64, 0.0f64);
        for (n, (ab, sg)) in poses.windows(2).zip(segs).enumerate() {
            let (a, b) = (&ab[0], &ab[1]);
            let intern = sg.kind == Kind::Pan;
            if intern && (a.pos.distance(b.pos) > 1e-12 || angdiff(a.theta, b.theta).abs() > 1e-12)
            {
                return Err(Error::Verification(format!(
                    "segment {n} is marked intern-only but x, y or theta move"
                )));
            }
            let ns = samples(self.grid(), a, b, 4.0);
            let mut in_view: Option<Vec<usize>> = None;
            let mut any = vec![false; self.landmarks.len()];
            for s in 0..=ns {
                let p = lerp(a, b, s as f64 / ns as f64);
                checked += 1;
                let seen = pose::seen(ws, sensor, &self.landmarks, p.pos, p.sensor());
                for &l in &seen {
                    any[l] = true;
                }
                in_view = Some(match in_view {
                    None => seen.clone(),
                    Some(v) => v.into_iter().filter(|l| seen.contains(l)).collect(),
                });
                if p.beta.abs() > lim + 1e-9 {
                    return Err(Error::Verification(format!(
                        "segment {n}: pan {:.4} deg beyond the limit {:.4} deg",
                        p.beta.to_degrees(),
                        lim.to_degrees()
                    )));
                }
                let clearance = ws.boundary_distance(p.pos).0;
                if !ws.contains(p.pos) || clearance < r - 1e-9 {
                    return Err(Error::Verification(format!(
                        "segment {n}: the robot (radius {r}) at ({}, {}) is {clearance:.5} from a wall",
                        p.pos.x, p.pos.y
                    )));
                }
                if !intern && !sg.blind {
                    if seen.len() < sensor.min_landmarks as usize {
                        return Err(Error::Verification(format!(
                            "segment {n} ({:?}): the pose ({}, {}, sensor {:.4} deg) sees {} landmarks, fewer than l = {}; the planner returned a trajectory that leaves L",
                            sg.kind,
                            p.pos.x,
                            p.pos.y,
                            p.sensor().to_degrees(),
                            seen.len(),
                            sensor.min_landmarks
                        )));
                    }
                    good += 1;
                }
            }
            let len = a.pos.distance(b.pos);
            let rot = angdiff(b.theta, a.theta).abs() + (b.beta - a.beta).abs();
            length += len;
            rotation += rot;
            if sg.blind {
                blind_len += len;
                stretch += len;
                longest = longest.max(stretch);
            } else {
                stretch = 0.0;
            }
            let in_view = in_view.unwrap_or_default();
            segments.push(Segment {
                intern_only: intern,
                blind: sg.blind,
                landmarks_in_view_names: in_view
                    .iter()
                    .map(|&b| self.scene.landmark_label(b))
                    .collect(),
                landmarks_in_view: in_view,
                landmarks_seen: (0..any.len()).filter(|&b| any[b]).collect(),
                length: len,
                rotation_deg: rot.to_degrees(),
            });
        }
        let waypoints = poses
            .iter()
            .map(|p| Waypoint {
                x: p.pos.x,
                y: p.pos.y,
                theta_deg: p.theta.rem_euclid(TAU).to_degrees(),
                beta_deg: p.beta.to_degrees(),
            })
            .collect();
        Ok(Plan {
            reliable: !segs.iter().any(|s| s.blind),
            waypoints,
            intern_only_segments: segments.iter().filter(|s| s.intern_only).count(),
            segments,
            total_length: length,
            total_rotation_deg: rotation.to_degrees(),
            cost: length + w * rotation,
            rotation_weight: w,
            blind_length: blind_len,
            longest_blind_stretch: longest,
            raster_steps: 0,
            verification: Verification {
                poses_checked: checked,
                localizable_poses: good,
            },
            expanded_nodes: 0,
            seconds: 0.0,
        })
    }
}

/// Samples for a segment: `per_unit` per cell of travel and per layer of
/// any angle's motion, at least 2.
fn samples(g: &Grid, a: &P, b: &P, per_unit: f64) -> usize {
    let cells = a.pos.distance(b.pos) / g.h;
    let th = angdiff(b.theta, a.theta).abs() / g.step;
    let be = (b.beta - a.beta).abs() / g.step;
    let se = angdiff(b.sensor(), a.sensor()).abs() / g.step;
    ((cells.max(th).max(be).max(se) * per_unit).ceil() as usize).max(2)
}

/// Merges consecutive travel segments of the same kind that continue in the
/// same direction (x, y, theta).
fn merge_collinear(poses: Vec<P>, segs: Vec<Seg>) -> (Vec<P>, Vec<Seg>) {
    let mut op = vec![poses[0]];
    let mut os: Vec<Seg> = Vec::new();
    for (n, s) in segs.iter().enumerate() {
        let b = poses[n + 1];
        if let (Some(last), true) = (os.last(), op.len() >= 2) {
            let (p0, p1) = (op[op.len() - 2], op[op.len() - 1]);
            if last.kind == Kind::Travel
                && s.kind == Kind::Travel
                && last.blind == s.blind
                && p1.beta == b.beta
                && p0.beta == p1.beta
            {
                let d1 = (p1.pos - p0.pos, angdiff(p1.theta, p0.theta));
                let d2 = (b.pos - p1.pos, angdiff(b.theta, p1.theta));
                let cross = d1.0.perp_dot(d2.0).abs()
                    + (d1.0.x * d2.1 - d1.1 * d2.0.x).abs()
                    + (d1.0.y * d2.1 - d1.1 * d2.0.y).abs();
                let same_way = d1.0.dot(d2.0) + d1.1 * d2.1 > 0.0;
                if cross < 1e-12 && same_way {
                    *op.last_mut().unwrap() = b;
                    continue;
                }
            }
        }
        op.push(b);
        os.push(*s);
    }
    (op, os)
}

/// Direction from a point to a landmark, for pictures.
pub fn bearing(from: DVec2, to: DVec2) -> f64 {
    angle_of(to - from)
}
