//! A* over the voxels: 4 moves in the plane, theta +-1 layer (with wrap),
//! and intern-only pan jumps between runs of L at one cell. The reliable
//! search walks only the voxels of L; the blind search walks every voxel
//! where the robot fits and minimises the motion outside L first
//! ([`Cost`]). Owns the raster path; never builds poses (that is
//! `trajectory.rs`'s) and never judges a pose itself.

use super::query::{Goals, Starts};
use super::{Planner, StartKind};
use std::cmp::Ordering;
use std::collections::{BinaryHeap, HashMap};
use std::ops::Add;

/// A path cost, ordered lexicographically: the blind part (length + w *
/// rotation outside L) first, then the whole cost (length + w * rotation).
/// No exchange rate between the two: no blind motion is ever traded for a
/// shorter path. The reliable search keeps `blind` at 0.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub(super) struct Cost {
    pub blind: f64,
    pub cost: f64,
}

impl Cost {
    const INFINITY: Cost = Cost {
        blind: f64::INFINITY,
        cost: f64::INFINITY,
    };

    fn plain(cost: f64) -> Cost {
        Cost { blind: 0.0, cost }
    }
}

impl Add for Cost {
    type Output = Cost;
    fn add(self, o: Cost) -> Cost {
        Cost {
            blind: self.blind + o.blind,
            cost: self.cost + o.cost,
        }
    }
}

impl Eq for Cost {}
impl Ord for Cost {
    fn cmp(&self, o: &Self) -> Ordering {
        self.blind
            .total_cmp(&o.blind)
            .then(self.cost.total_cmp(&o.cost))
    }
}
impl PartialOrd for Cost {
    fn partial_cmp(&self, o: &Self) -> Option<Ordering> {
        Some(self.cmp(o))
    }
}

#[derive(Clone, Copy, PartialEq, Eq)]
struct Key {
    f: Cost,
    g: Cost,
    node: u32,
}
impl Ord for Key {
    fn cmp(&self, o: &Self) -> Ordering {
        // Min-heap on f, then larger g first (deeper nodes break ties).
        o.f.cmp(&self.f)
            .then(self.g.cmp(&o.g))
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

/// A node path with the chosen ways into and out of L.
pub(super) struct Raster {
    pub nodes: Vec<usize>,
    pub start: StartKind,
    pub goal: StartKind,
}

impl Planner<'_> {
    /// A* from `starts` to `goals`; returns the node path with the chosen
    /// start and goal kinds, and the number of expanded nodes.
    pub(super) fn search(
        &self,
        starts: &Starts,
        goals: &Goals,
        cg: (usize, usize),
        blind: bool,
        w: f64,
    ) -> (Option<Raster>, usize) {
        let g = self.grid();
        let loc = &self.rs.sensor_loc;
        let heur = self.heuristic(goals, cg, w);
        // An end outside L is reached by motion outside L (only in the
        // blind search: the reliable one has every end in L).
        let end_cost = |x: usize, c: f64| Cost {
            blind: if loc[x] == 0 { c } else { 0.0 },
            cost: c,
        };
        let mut dist = vec![Cost::INFINITY; g.voxels()];
        let mut parent = vec![NONE; g.voxels()];
        let mut start_kind: HashMap<usize, StartKind> = HashMap::new();
        let mut heap = BinaryHeap::new();
        for &(x, c, kind) in starts {
            let c = end_cost(x, c);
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
        let mut best: Option<(Cost, usize)> = None;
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
                let total = gx + end_cost(x, suffix);
                if best.is_none_or(|(b, _)| total < b) {
                    best = Some((total, x));
                }
            }
            self.moves(x, blind, w, |y, c| {
                let ny = gx + c;
                if ny < dist[y] {
                    dist[y] = ny;
                    parent[y] = x as u32;
                    heap.push(Key {
                        f: ny + heur(y),
                        g: ny,
                        node: y as u32,
                    });
                }
            });
        }
        let Some((_, end)) = best else {
            return (None, expanded);
        };
        let mut nodes = vec![end];
        let mut x = end;
        while parent[x] != START {
            x = parent[x] as usize;
            nodes.push(x);
        }
        nodes.reverse();
        let start = start_kind[&nodes[0]];
        let goal = goals[&end].1;
        (Some(Raster { nodes, start, goal }), expanded)
    }

    /// Admissible and consistent: Manhattan distance in the plane (which
    /// 4-connected moves cannot beat) plus w times the angular distance to
    /// the nearest goal layer; it bounds only the cost, never the blind
    /// part, so it stays admissible for the lexicographic order.
    fn heuristic(&self, goals: &Goals, cg: (usize, usize), w: f64) -> impl Fn(usize) -> Cost {
        let g = *self.grid();
        let (nx, ny, t, cells) = (g.nx, g.ny, g.layers, g.cells());
        let rot = w * g.step;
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
        move |x: usize| {
            let (k, i, j) = (x / cells, (x / nx) % ny, x % nx);
            Cost::plain((i.abs_diff(cg.0) + j.abs_diff(cg.1)) as f64 * g.h + theta_h[k])
        }
    }

    /// Calls `relax(y, cost)` for every move from node `x`.
    fn moves(&self, x: usize, blind: bool, w: f64, mut relax: impl FnMut(usize, Cost)) {
        let g = self.grid();
        let (nx, ny, t, cells) = (g.nx, g.ny, g.layers, g.cells());
        let loc = &self.rs.sensor_loc;
        let allowed = &self.rs.allowed;
        let node_ok = |y: usize| {
            if blind {
                allowed[y % cells] != 0
            } else {
                loc[y] != 0
            }
        };
        let rot = w * g.step;
        let (k, i, j) = (x / cells, (x / nx) % ny, x % nx);
        let in_l = loc[x] != 0;
        // Half the move is charged to each end that lies outside L.
        let step = |y: usize, len: f64| Cost {
            blind: if blind {
                0.5 * len * ((!in_l) as u8 + (loc[y] == 0) as u8) as f64
            } else {
                0.0
            },
            cost: len,
        };
        let mut nbs = [usize::MAX; 4];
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
        for y in nbs.into_iter().filter(|&y| y != usize::MAX) {
            if node_ok(y) {
                relax(y, step(y, g.h));
            }
        }
        if t > 1 {
            let up = ((k + 1) % t) * cells + (x % cells);
            let down = ((k + t - 1) % t) * cells + (x % cells);
            for y in [up, down] {
                if y != x && node_ok(y) {
                    relax(y, step(y, rot));
                }
            }
        }
        // Intern-only pan moves from the ends of a run of L to the nearest
        // layer of each other run within 2 D layers.
        let d2 = 2 * self.rs.pan_layers;
        if in_l && d2 >= 2 && t > 2 {
            let c = x % cells;
            let at = |m: usize| loc[(m % t) * cells + c] != 0;
            if !at(k + 1) {
                for s in 2..=d2.min(t - 1) {
                    let m = (k + s) % t;
                    if at(m) && !at(m + t - 1) {
                        relax(m * cells + c, Cost::plain(2.0 * s as f64 * rot));
                    }
                }
            }
            if !at(k + t - 1) {
                for s in 2..=d2.min(t - 1) {
                    let m = (k + t - s) % t;
                    if at(m) && !at(m + 1) {
                        relax(m * cells + c, Cost::plain(2.0 * s as f64 * rot));
                    }
                }
            }
        }
    }
}
