//! The independent check of every returned trajectory: dense sampling of
//! each segment with [`crate::pose`] (extern motion keeps l landmarks in
//! view, intern-only segments keep x, y, theta still, the robot's disk stays
//! in W, the pan within its limit), and the figures of the [`Plan`]
//! (lengths, rotations, the blind part, landmarks in view). A failure is
//! [`Error::Verification`], never a silently wrong plan. Never searches or
//! changes the trajectory.

use super::{
    EXACT_EPS, Kind, P, Plan, Planner, SAMPLE_EPS, Seg, Segment, Verification, Waypoint, angdiff,
    lerp,
};
use crate::error::{Error, Result};
use crate::grid::Grid;
use crate::pose;
use std::f64::consts::TAU;

/// Samples for a segment: `per_unit` per cell of travel and per layer of
/// any angle's motion, at least 2.
pub(super) fn samples(g: &Grid, a: &P, b: &P, per_unit: f64) -> usize {
    let cells = a.pos.distance(b.pos) / g.h;
    let th = angdiff(b.theta, a.theta).abs() / g.step;
    let be = (b.beta - a.beta).abs() / g.step;
    let se = angdiff(b.sensor(), a.sensor()).abs() / g.step;
    ((cells.max(th).max(be).max(se) * per_unit).ceil() as usize).max(2)
}

/// One segment after its check.
struct Checked {
    segment: Segment,
    /// Poses sampled, and of those on extern segments, the localizable ones.
    poses: usize,
    localizable: usize,
}

impl Planner<'_> {
    /// Verifies the trajectory with the pose test and computes its figures.
    pub(super) fn finish(&self, poses: &[P], segs: &[Seg], w: f64) -> Result<Plan> {
        let mut segments = Vec::new();
        let (mut checked, mut good) = (0usize, 0usize);
        let (mut length, mut rotation) = (0.0, 0.0);
        let (mut blind_len, mut blind_rot, mut stretch, mut longest) = (0.0, 0.0, 0.0, 0.0f64);
        for (n, (ab, sg)) in poses.windows(2).zip(segs).enumerate() {
            let (a, b) = (&ab[0], &ab[1]);
            let c = self.check_segment(n, a, b, sg)?;
            checked += c.poses;
            good += c.localizable;
            let len = c.segment.length;
            length += len;
            rotation += angdiff(b.theta, a.theta).abs() + (b.beta - a.beta).abs();
            if sg.blind {
                blind_len += len;
                blind_rot += angdiff(b.theta, a.theta).abs();
                stretch += len;
                longest = longest.max(stretch);
            } else {
                stretch = 0.0;
            }
            segments.push(c.segment);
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
            blind_rotation_deg: blind_rot.to_degrees(),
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

    /// Samples segment `n` (a -> b) densely and checks every sampled pose.
    fn check_segment(&self, n: usize, a: &P, b: &P, sg: &Seg) -> Result<Checked> {
        let ws = &self.scene.workspace;
        let sensor = &self.scene.sensors;
        let r = self.rs.radius;
        let lim = self.rs.pan_limit;
        let intern = sg.kind == Kind::Pan;
        if intern
            && (a.pos.distance(b.pos) > EXACT_EPS || angdiff(a.theta, b.theta).abs() > EXACT_EPS)
        {
            return Err(Error::Verification(format!(
                "segment {n} is marked intern-only but x, y or theta move"
            )));
        }
        let ns = samples(self.grid(), a, b, 4.0);
        let mut in_view: Option<Vec<usize>> = None;
        let mut any = vec![false; self.landmarks.len()];
        let (mut checked, mut good) = (0usize, 0usize);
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
            if p.beta.abs() > lim + SAMPLE_EPS {
                return Err(Error::Verification(format!(
                    "segment {n}: pan {:.4} deg beyond the limit {:.4} deg",
                    p.beta.to_degrees(),
                    lim.to_degrees()
                )));
            }
            let clearance = ws.boundary_distance(p.pos).0;
            if !ws.contains(p.pos) || clearance < r - SAMPLE_EPS {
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
        let in_view = in_view.unwrap_or_default();
        let rot = angdiff(b.theta, a.theta).abs() + (b.beta - a.beta).abs();
        Ok(Checked {
            segment: Segment {
                intern_only: intern,
                blind: sg.blind,
                landmarks_in_view_names: in_view
                    .iter()
                    .map(|&b| self.scene.landmark_label(b))
                    .collect(),
                landmarks_in_view: in_view,
                landmarks_seen: (0..any.len()).filter(|&b| any[b]).collect(),
                length: a.pos.distance(b.pos),
                rotation_deg: rot.to_degrees(),
            },
            poses: checked,
            localizable: good,
        })
    }
}
