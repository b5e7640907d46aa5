//! What the evaluator ([`super::evaluator::Evaluator`]) hands out: the
//! objectives, the measures of a candidate ([`Fitness`]), a scored
//! candidate with its counts ([`Scored`]), a job to score ([`Job`]), and
//! how a candidate differs from its base (`moved`). Plain data and the
//! few functions on it; never scores anything itself.

use super::held::Held;
use crate::error::Result;
use crate::measures;
use crate::measures::accuracy::GoodLayers;
use glam::DVec2;
use rayon::prelude::*;
use serde::Serialize;
use std::collections::HashMap;
use std::sync::Arc;

crate::named_enum! {
    /// What the optimiser maximises; every objective is multiplied by the
    /// spacing factor K of the placement cost.
    pub enum Objective {
        /// C = K * volume / max(1, counted components) (paper section
        /// 4.3.1; components below `min_component` are not counted).
        Cost = "cost",
        /// K * volume.
        Volume = "volume",
        /// K * projected area fraction.
        Projected = "projected",
        /// K * secure area fraction.
        Secure = "secure",
        /// K * accurate volume: localizable voxels where two counted
        /// landmarks subtend [30, 150] degrees at the cell centre.
        Accuracy = "accuracy",
        /// K * the share of the regions of interest's voxels (cells whose
        /// centre lies in a `[[roi]]` polygon or on a white pixel of its mask, and
        /// in W) that is localizable.
        Roi = "roi",
        /// K * the share of a route's length (`--route`) whose samples lie
        /// in localizable voxels.
        Route = "route",
    }
}

/// What the search knows of one candidate: its objective's value and its
/// measures, made by [`measures::Measures::of`] from what was counted
/// (components only for the cost objective or with all measures; projected
/// and secure areas for those objectives; the accurate volume for that
/// one: a measure not counted is `None`).
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct Fitness {
    /// The objective's value (larger is better).
    pub value: f64,
    #[serde(flatten)]
    pub measures: measures::Measures,
    /// Share of the regions of interest localizable (with a region).
    pub roi_fraction: Option<f64>,
    /// Share of the route's weight on localizable voxels (with a route).
    pub route_fraction: Option<f64>,
}

/// A scored candidate, with its counts kept so that its children can be
/// derived from it (on the host, on the device, or both).
#[derive(Clone, Debug)]
pub struct Scored {
    pub positions: Vec<DVec2>,
    pub fitness: Fitness,
    pub(super) counts: Held,
    /// Good-pair and accurate layers per cell
    /// ([`measures::accuracy::accurate_cells`]), when the accurate volume
    /// was computed: what a child's are derived from.
    pub accurate: Option<Arc<GoodLayers>>,
}

impl Scored {
    /// The counts (layout (T, ny, nx)), copied back from the device the
    /// first time when they are only there.
    pub fn counts(&self) -> Result<&[u8]> {
        Ok(self.host_counts()?.as_slice())
    }

    /// [`Self::counts`], shared.
    pub(super) fn host_counts(&self) -> Result<&Arc<Vec<u8>>> {
        self.counts.host()
    }

    /// Voxels with counts >= k, for k at most the sensor's l: the
    /// localizable voxels when k = l (no pass over the counts), else
    /// counted on the host counts.
    pub fn voxels_at_least(&self, k: u8, l: u8) -> Result<u64> {
        if k == l {
            return Ok(self.fitness.measures.localizable_voxels);
        }
        if let Some(n) = self.counts.count_unmade(k) {
            return Ok(n);
        }
        Ok(count_at_least(self.counts()?, k))
    }
}

/// What was measured of a candidate, before `Evaluator::assemble` makes
/// its [`Fitness`]: the counts of its measures, and the shares of the
/// regions and the route when the evaluator has them.
#[derive(Default)]
pub(super) struct Parts {
    pub(super) tally: measures::Tally,
    pub(super) roi: Option<f64>,
    pub(super) route: Option<f64>,
}

/// One candidate to score, with an optional base to derive its counts from.
pub struct Job<'a> {
    pub positions: Vec<DVec2>,
    pub base: Option<&'a Scored>,
}

impl Job<'_> {
    /// A candidate scored from nothing (no base to derive its counts from).
    pub fn fresh(positions: Vec<DVec2>) -> Job<'static> {
        Job {
            positions,
            base: None,
        }
    }
}

/// A position's exact bits: the footprint cache's key.
pub(super) type PosKey = (u64, u64);

/// How a candidate differs from its base: the base's positions that left,
/// and the indices of the candidate's positions that came.
pub(super) struct Moved {
    pub(super) removed: Vec<DVec2>,
    pub(super) added: Vec<usize>,
}

pub(super) fn key(p: DVec2) -> PosKey {
    (p.x.to_bits(), p.y.to_bits())
}

/// How `positions` differ from `base`'s (a multiset difference), when
/// deriving from the base beats summing from zero: fewer landmarks left and
/// came than there are.
pub(super) fn moved(positions: &[DVec2], base: &Scored) -> Option<Moved> {
    let mut left: HashMap<PosKey, usize> = HashMap::new();
    for &p in &base.positions {
        *left.entry(key(p)).or_default() += 1;
    }
    let mut added = Vec::new();
    for (i, &p) in positions.iter().enumerate() {
        match left.get_mut(&key(p)) {
            Some(c) if *c > 0 => *c -= 1,
            _ => added.push(i),
        }
    }
    let removed: Vec<DVec2> = (base.positions.iter().copied())
        .filter(|&p| match left.get_mut(&key(p)) {
            Some(c) if *c > 0 => {
                *c -= 1;
                true
            }
            _ => false,
        })
        .collect();
    (added.len() + removed.len() < positions.len()).then_some(Moved { removed, added })
}

/// Voxels with counts >= l (the localizable voxels, without their
/// components).
pub(super) fn count_at_least(counts: &[u8], l: u8) -> u64 {
    counts
        .par_chunks(1 << 16)
        .map(|c| measures::count_at_least(c, l))
        .sum()
}
