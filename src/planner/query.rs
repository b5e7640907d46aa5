//! A query's poses: checking that they can be asked (in W, on the grid,
//! where the robot fits, the pan within its limit), the ways into L at each
//! end (the sensor voxel itself, or a pan at a standstill), and the words
//! for an answer of no path. Never searches: that is `search.rs`'s.

use super::{EXACT_EPS, NoPath, NoPathKind, P, Planner, StartKind, angdiff};
use crate::error::{Error, Result};
use crate::measures::label;
use crate::pose;
use crate::scene::PlanQuery;
use glam::DVec2;
use std::collections::HashMap;

/// A query checked against the scene, in grid terms.
pub(super) struct Query {
    pub start: P,
    pub goal: P,
    /// Grid cells (row, column) of the start and the goal.
    pub cs: (usize, usize),
    pub cg: (usize, usize),
}

/// Entry nodes of the search with the cost (w * rotation) of reaching them
/// from the start, and how.
pub(super) type Starts = Vec<(usize, f64, StartKind)>;
/// Exit nodes of the search with the cost of going on from them to the goal.
pub(super) type Goals = HashMap<usize, (f64, StartKind)>;

/// The ways into L at the start and out of it at the goal.
pub(super) struct Ends {
    pub starts: Starts,
    pub goals: Goals,
    /// The start's and the goal's own sensor voxels (at pan 0 after the
    /// turn that keeps the sensor still), in L or not.
    s_direct: usize,
    g_direct: usize,
}

impl Ends {
    /// The ends of the blind search: the sensor voxels themselves join,
    /// in L or not.
    pub fn with_direct(&self, w: f64, qy: &Query, loc: &[u8]) -> Ends {
        let mut starts = self.starts.clone();
        if loc[self.s_direct] == 0 {
            starts.push((self.s_direct, w * qy.start.beta.abs(), StartKind::Direct));
        }
        let mut goals = self.goals.clone();
        goals
            .entry(self.g_direct)
            .or_insert((w * qy.goal.beta.abs(), StartKind::Direct));
        Ends {
            starts,
            goals,
            s_direct: self.s_direct,
            g_direct: self.g_direct,
        }
    }
}

impl Planner<'_> {
    fn check_pose(&self, which: &str, x: f64, y: f64, beta: f64) -> Result<(usize, usize)> {
        let ws = &self.scene.workspace;
        let p = DVec2::new(x, y);
        let here = format!("{which} ({x}, {y})");
        if !ws.contains(p) {
            return Err(Error::Query(format!(
                "{here} is {}; give a point of the free space W",
                ws.blocked_name(p)
            )));
        }
        let lim = self.rs.pan_limit;
        if beta.abs() > lim + EXACT_EPS {
            return Err(Error::Query(format!(
                "{which} pan {:.3} deg is beyond the pan limit +-{:.3} deg ([robot] pan_limit_deg)",
                beta.to_degrees(),
                lim.to_degrees()
            )));
        }
        let Some((i, j)) = self.grid().cell_of(p) else {
            return Err(Error::Query(format!("{here} is off the grid")));
        };
        if !self.rs.fits(i, j) {
            let d = ws.boundary_distance(p).0;
            return Err(Error::Query(format!(
                "the robot (radius {}) cannot stand at {here}: its centre must lie in a grid cell whose whole square is at least the radius from every wall, and this cell is not (the point is {d:.4} from the nearest wall)",
                self.rs.radius
            )));
        }
        Ok((i, j))
    }

    pub(super) fn query(&self, q: &PlanQuery) -> Result<Query> {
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

    /// Sensor layers m at cell c that are in L and within the pan limit of
    /// robot orientation `theta` (exact angle), other than `except`.
    fn pan_layers_from(&self, c: (usize, usize), theta: f64, except: usize) -> Vec<usize> {
        let g = self.grid();
        (0..g.layers)
            .filter(|&m| {
                m != except
                    && self.rs.sensor_loc[self.node(m, c)] != 0
                    && angdiff(g.theta(m), theta).abs() <= self.rs.pan_limit + EXACT_EPS
            })
            .collect()
    }

    /// The ways into L at each end: the sensor voxel itself, or a pan to
    /// another layer of L at the same cell.
    pub(super) fn ends(&self, qy: &Query, w: f64) -> Ends {
        let g = *self.grid();
        let loc = &self.rs.sensor_loc;
        let ms = g.layer_of(qy.start.sensor());
        let mg = g.layer_of(qy.goal.sensor());
        let s_direct = self.node(ms, qy.cs);
        let g_direct = self.node(mg, qy.cg);
        let mut starts = Starts::new();
        if loc[s_direct] != 0 {
            starts.push((s_direct, w * qy.start.beta.abs(), StartKind::Direct));
        }
        for m in self.pan_layers_from(qy.cs, qy.start.theta, ms) {
            let b = angdiff(g.theta(m), qy.start.theta);
            let c = w * ((b - qy.start.beta).abs() + b.abs());
            starts.push((self.node(m, qy.cs), c, StartKind::Pan(m)));
        }
        let mut goals = Goals::new();
        if loc[g_direct] != 0 {
            goals.insert(g_direct, (w * qy.goal.beta.abs(), StartKind::Direct));
        }
        for m in self.pan_layers_from(qy.cg, qy.goal.theta, mg) {
            let b = angdiff(g.theta(m), qy.goal.theta);
            let c = w * (b.abs() + (qy.goal.beta - b).abs());
            goals.insert(self.node(m, qy.cg), (c, StartKind::Pan(m)));
        }
        Ends {
            starts,
            goals,
            s_direct,
            g_direct,
        }
    }

    /// No path because an end has no way into L, with the reason.
    pub(super) fn unreachable_end(&self, qy: &Query, ends: &Ends) -> Option<NoPath> {
        if ends.starts.is_empty() {
            Some(NoPath {
                kind: NoPathKind::StartNotLocalizable,
                reason: self.not_localizable("start", &qy.start),
            })
        } else if ends.goals.is_empty() {
            Some(NoPath {
                kind: NoPathKind::GoalNotLocalizable,
                reason: self.not_localizable("goal", &qy.goal),
            })
        } else {
            None
        }
    }

    fn not_localizable(&self, which: &str, p: &P) -> String {
        let seen = pose::seen(
            &self.scene.workspace,
            &self.scene.sensors,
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
            self.scene.sensors.min_landmarks,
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
    }

    /// No reliable path although both ends reach L: they lie in components
    /// of L that no move links.
    pub(super) fn disconnected(&self, ends: &Ends) -> NoPath {
        let g = *self.grid();
        let loc = &self.rs.sensor_loc;
        let comps = label(&g, |x| loc[x] != 0);
        let labels = comps.labels(&g);
        let sc = labels[ends.starts[0].0];
        let gc = labels[*ends.goals.keys().next().unwrap()];
        NoPath {
            kind: NoPathKind::Disconnected,
            reason: format!(
                "start and goal lie in different components of L (where the robot fits): component {sc} and component {gc} of {}, and no pan move links them (pan limit +-{:.1} deg lets the sensor jump at most {} layers of {:.1} deg at a standstill)",
                comps.count,
                self.rs.pan_limit.to_degrees(),
                2 * self.rs.pan_layers,
                g.step.to_degrees()
            ),
        }
    }
}
