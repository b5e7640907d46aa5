//! The evaluator's device path: the children of a batch that are derived
//! from a base (one or a few landmarks moved) scored on the GPU in one
//! submission ([`Engine::score_children`]): their counts
//! derived from the base's on the device and left there, their components
//! counted there, three words each read back. It computes what the cost
//! and volume objectives need (localizable voxels, components, those
//! counted), so only those objectives use it, and only without regions,
//! routes or `all_measures` (those read counts on the host).
//!
//! Whether an evaluator scores here unless told is the engine's policy
//! ([`Engine::scores_on_device_by_default`]: on a hardware GPU, yes; on a
//! software adapter, no); `Evaluator::use_device` overrides it. A device
//! error gives the device path up for the evaluator's life, with a notice,
//! and the batch is scored on the CPU: the same scores, as the device twin
//! is tested equal to the CPU (tests/all/device_fitness.rs).
//!
//! Owns which jobs go to the device and the bases' uploads; never decides
//! what a child is, nor computes a measure itself, nor knows the
//! evaluator.

use super::scored::{Job, Moved, Objective, Parts, Scored, moved};
use crate::engine::Engine;
use crate::error::{Error, Result};
use crate::gpu::{ChildJob, DeviceCounts};
use crate::measures;
use glam::DVec2;
use std::sync::Arc;

/// The device computes what `objective` needs (cost, volume) and the
/// engine is on the GPU path: the evaluator may score there. Whether it
/// does by default is the engine's policy
/// ([`Engine::scores_on_device_by_default`]).
pub(super) fn supports(engine: &Engine, objective: Objective) -> bool {
    engine.has_device() && matches!(objective, Objective::Cost | Objective::Volume)
}

/// The device's share of a batch (the jobs derived from a base, with at
/// least l landmarks: a candidate with fewer has nothing localizable, and
/// the greedy construction reads its counts on the host): each one's
/// index, its counts on the device and what was measured of it.
/// `footprint` gives a position's (prefetched) footprint.
pub(super) fn score_on_device<'f>(
    engine: &Engine,
    objective: Objective,
    jobs: &[Job],
    footprint: &dyn Fn(DVec2) -> &'f [u32],
) -> Result<Vec<(usize, DeviceCounts, Parts)>> {
    if !engine.has_device() {
        return Ok(Vec::new());
    }
    let g = engine.grid();
    let l = engine.min_landmarks().min(255) as u8;
    let picked: Vec<(usize, &Scored, Moved)> = (jobs.iter().enumerate())
        .filter(|(_, j)| j.positions.len() >= l as usize)
        .filter_map(|(i, j)| {
            let b = j.base?;
            Some((i, b, moved(&j.positions, b)?))
        })
        .collect();
    if picked.is_empty() {
        return Ok(Vec::new());
    }
    for (_, b, _) in &picked {
        if b.counts.device.get().is_none() {
            let d = engine.upload_counts(b.counts()?)?;
            let _ = b.counts.device.set(Arc::new(d));
        }
    }
    let children = (picked.iter())
        .map(|(i, b, m)| {
            let base = b.counts.device.get().ok_or_else(|| {
                Error::Internal("a base's counts were not put on the device".into())
            })?;
            Ok(ChildJob {
                base,
                removed: m.removed.iter().map(|&p| footprint(p)).collect(),
                added: (m.added.iter())
                    .map(|&k| footprint(jobs[*i].positions[k]))
                    .collect(),
            })
        })
        .collect::<Result<Vec<_>>>()?;
    let min_voxels = measures::min_voxels(g, engine.min_component);
    let scored = engine.score_children(&children, l, min_voxels)?;
    let with_components = objective == Objective::Cost;
    Ok(picked
        .iter()
        .zip(scored)
        .map(|((i, _, _), (counts, totals))| {
            let parts = Parts {
                tally: measures::Tally {
                    voxels: totals.voxels,
                    components: with_components.then_some((totals.components, totals.counted)),
                    ..measures::Tally::default()
                },
                ..Parts::default()
            };
            (*i, counts, parts)
        })
        .collect())
}
