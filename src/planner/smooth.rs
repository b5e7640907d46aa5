//! Straight shortcuts over runs of reliable travel: a shortcut (x, y, theta
//! linear, theta the short way) is taken only when every voxel it passes
//! through is in L (an exact 3D traversal, [`Planner::voxels_in_l`]) and
//! the pose test passes along it. Never shortcuts blind travel, turns or
//! pans: those keep their raster shape.

use super::verify::samples;
use super::{CROSSING_TIE, Kind, P, Planner, Seg, angdiff, lerp};
use crate::pose;
use glam::DVec2;

impl Planner<'_> {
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
            let axes: Vec<usize> = (0..3)
                .filter(|&a| next_t[a] <= tmin + CROSSING_TIE)
                .collect();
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
                &self.scene.sensors,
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
    pub(super) fn smooth(&self, poses: Vec<P>, segs: Vec<Seg>) -> (Vec<P>, Vec<Seg>) {
        let mut out_p = vec![poses[0]];
        let mut out_s = Vec::new();
        let smoothable = |x: &Seg| x.kind == Kind::Travel && !x.blind;
        let mut s = 0;
        while s < segs.len() {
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
            for p in self.shortcuts(&poses[s..=e]) {
                out_p.push(p);
                out_s.push(Seg {
                    kind: Kind::Travel,
                    blind: false,
                });
            }
            s = e;
        }
        (out_p, out_s)
    }

    /// The poses after the first that a run of travel keeps: from each kept
    /// pose, a far later one that a shortcut reaches (galloping while the
    /// shortcuts hold, then bisection between the last that held and the
    /// first that failed).
    fn shortcuts(&self, run: &[P]) -> Vec<P> {
        let n = run.len() - 1;
        let mut kept = Vec::new();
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
            kept.push(run[lo]);
            i = lo;
        }
        kept
    }
}
