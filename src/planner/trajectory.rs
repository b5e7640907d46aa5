//! The raster path as a trajectory: poses and the kind of each motion
//! between them (travel, a turn that keeps the sensor still, a pan), with
//! the moves from the start pose into the first voxel and from the last
//! voxel to the goal pose; and the merging of collinear travel. Never
//! checks a pose: `verify.rs` does, after `smooth.rs`.

use super::query::Query;
use super::search::Raster;
use super::{EXACT_EPS, Kind, P, Planner, Seg, StartKind, angdiff};

/// Poses and the segments between them, built one motion at a time.
struct Track {
    poses: Vec<P>,
    segs: Vec<Seg>,
}

impl Track {
    /// Appends a motion to `p`; a motion that goes nowhere is dropped.
    fn push(&mut self, p: P, kind: Kind, blind: bool) {
        let last = self.poses.last().unwrap();
        if last.pos.distance(p.pos) < EXACT_EPS
            && angdiff(p.theta, last.theta).abs() < EXACT_EPS
            && (p.beta - last.beta).abs() < EXACT_EPS
        {
            return;
        }
        self.poses.push(p);
        self.segs.push(Seg { kind, blind });
    }

    fn here(&self) -> P {
        *self.poses.last().unwrap()
    }
}

impl Planner<'_> {
    /// Poses and segments of a node path, with the start and goal moves.
    pub(super) fn trajectory(&self, qy: &Query, raster: &Raster) -> (Vec<P>, Vec<Seg>) {
        let nodes = &raster.nodes;
        let loc = &self.rs.sensor_loc;
        let mut track = Track {
            poses: vec![qy.start],
            segs: Vec::new(),
        };
        self.leave_start(&mut track, qy.start, raster.start, loc[nodes[0]] == 0);
        // The start pose already lies in the first node's voxel. Later, a
        // move in the plane goes to the centre of the next cell; a theta
        // move or a pan keeps the position: every travel segment then lies
        // in the convex union of two face-adjacent voxels.
        for w in nodes.windows(2) {
            self.raster_move(&mut track, w[0], w[1]);
        }
        let last_blind = loc[*nodes.last().unwrap()] == 0;
        self.reach_goal(&mut track, qy.goal, raster.goal, last_blind);
        (track.poses, track.segs)
    }

    /// From the start pose to pan 0 on the first node's layer.
    fn leave_start(&self, track: &mut Track, s: P, kind: StartKind, blind: bool) {
        match kind {
            StartKind::Direct => {
                let p = P {
                    pos: s.pos,
                    theta: s.sensor(),
                    beta: 0.0,
                };
                track.push(p, Kind::Turn, blind);
            }
            StartKind::Pan(m) => {
                let b = angdiff(self.grid().theta(m), s.theta);
                track.push(P { beta: b, ..s }, Kind::Pan, false);
                let p = P {
                    pos: s.pos,
                    theta: s.theta + b,
                    beta: 0.0,
                };
                track.push(p, Kind::Turn, false);
            }
        }
    }

    /// The motion from node x to node y: a step of travel, or at one cell
    /// a pan jump between runs of L (turn to the middle orientation with
    /// the sensor still, pan, turn back).
    fn raster_move(&self, track: &mut Track, x: usize, y: usize) {
        let g = *self.grid();
        let (cells, t) = (g.cells(), g.layers);
        let loc = &self.rs.sensor_loc;
        let (kx, ky) = (x / cells, y / cells);
        let same_cell = x % cells == y % cells;
        let up = (ky + t - kx) % t;
        let down = (kx + t - ky) % t;
        if same_cell && up != 1 && down != 1 {
            let d2 = 2 * self.rs.pan_layers;
            let delta = if up <= d2 { up as f64 } else { -(down as f64) } * g.step;
            let here = track.here().pos;
            let th = g.theta(kx);
            let mid = th + delta / 2.0;
            let at = |theta: f64, beta: f64| P {
                pos: here,
                theta,
                beta,
            };
            track.push(at(mid, th - mid), Kind::Turn, false);
            track.push(at(mid, delta / 2.0), Kind::Pan, false);
            track.push(at(th + delta, 0.0), Kind::Turn, false);
        } else {
            let blind = loc[x] == 0 || loc[y] == 0;
            let mut p = self.node_pose(y);
            if same_cell {
                p.pos = track.here().pos;
            }
            track.push(p, Kind::Travel, blind);
        }
    }

    /// From the last node's voxel to the goal pose.
    fn reach_goal(&self, track: &mut Track, gq: P, kind: StartKind, blind: bool) {
        match kind {
            StartKind::Direct => {
                let p = P {
                    pos: gq.pos,
                    theta: gq.sensor(),
                    beta: 0.0,
                };
                track.push(p, Kind::Travel, blind);
                track.push(gq, Kind::Turn, blind);
            }
            StartKind::Pan(m) => {
                let tm = self.grid().theta(m);
                let p = P {
                    pos: gq.pos,
                    theta: tm,
                    beta: 0.0,
                };
                track.push(p, Kind::Travel, false);
                let b = angdiff(tm, gq.theta);
                let turned = P {
                    pos: gq.pos,
                    theta: gq.theta,
                    beta: b,
                };
                track.push(turned, Kind::Turn, false);
                track.push(gq, Kind::Pan, false);
            }
        }
    }
}

/// Merges consecutive travel segments of the same kind that continue in the
/// same direction (x, y, theta).
pub(super) fn merge_collinear(poses: Vec<P>, segs: Vec<Seg>) -> (Vec<P>, Vec<Seg>) {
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
                if cross < EXACT_EPS && same_way {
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
