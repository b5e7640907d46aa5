//! The fast fitness evaluator: many landmark sets of one scene, scored by
//! the engine's own stages, never a second visibility implementation.
//!
//! - Footprints (per-landmark packed layer ranges, `visibility`) depend on
//!   the landmark's position only, so they are cached by position. All the
//!   positions a batch needs that are not cached are computed in ONE
//!   [`Engine::footprints`] call (one GPU dispatch sequence on the GPU path,
//!   a rayon loop over landmarks on the CPU).
//! - Counts of a candidate are derived from those of a base candidate (its
//!   parent) by removing the footprints of the landmarks that left and
//!   adding those that came, in one pass ([`Engine::derive_counts`]); counts are exact
//!   integers, so the result is the same as summing from zero.
//! - Components ([`measures::sizes_at_least`]) of all the candidates of a batch are
//!   computed in parallel with rayon; results come back in input order, so
//!   a batch's scores do not depend on scheduling. A derived child of the
//!   cost objective is labelled from its base's counts row by row
//!   ([`measures::sizes_derived`]), its own counts left unmade.
//! - The accurate volume ([`Objective::Accuracy`]) is counted from the
//!   cached footprints and the counts ([`measures::accuracy::accurate_cells`]),
//!   without building landmark sets; the region and route objectives read
//!   the counts at cells ([`roi_cells`]) or voxels ([`route_voxels`])
//!   chosen once per evaluator ([`Evaluator::with_roi`],
//!   [`Evaluator::with_route`]).

use crate::engine::Engine;
use crate::error::{Error, Result};
use crate::layers;
use crate::measures;
use crate::measures::accuracy::{GoodLayers, Reuse};
use crate::route::Route;
use crate::scene::Roi;
use glam::DVec2;
use rayon::prelude::*;

use super::device;
pub use super::focus::{RouteSpec, roi_cells, roi_fraction, route_fraction, route_voxels};
use super::held::{Held, Recipe, Spare};
pub use super::scored::{Fitness, Job, Objective, Scored};
use super::scored::{Moved, Parts, PosKey, count_at_least, key, moved};
use std::collections::HashMap;
use std::sync::{Arc, Mutex};

/// A candidate's counts, made, or left to a recipe with what its objective
/// reads of them measured ([`Evaluator::lazy_counts`]).
enum Made {
    Full(Vec<u8>),
    Lazy(Recipe, Unmade),
}

/// What was measured of a child whose counts were not made: its
/// localizable voxels, and for the cost objective its components' voxels
/// (by component id, as [`measures::Components::voxels`]).
struct Unmade {
    voxels: u64,
    sizes: Option<Vec<u64>>,
}

/// Scores landmark sets of one scene on one engine.
pub struct Evaluator<'e> {
    pub engine: &'e Engine,
    pub objective: Objective,
    pub d_lim: Option<f64>,
    /// Compute projected and secure areas and the accurate volume for every
    /// candidate.
    pub all_measures: bool,
    /// Cells of the regions of interest ([`roi_cells`]), when given.
    roi: Option<Vec<usize>>,
    /// Voxels of the route's samples and their weights ([`route_voxels`]).
    route: Option<Vec<(usize, f64)>>,
    cache: HashMap<PosKey, (Arc<Vec<u32>>, u64)>,
    clock: u64,
    capacity: usize,
    /// Footprints computed so far (cache misses).
    pub footprints_computed: u64,
    /// Candidates scored so far.
    pub evaluations: u64,
    /// Counts buffers of discarded candidates, reused (each candidate's
    /// counts go back here when it is dropped).
    spare: Arc<Spare>,
    /// Buffers of the components' labelling, one per labelling at once.
    scratch: Mutex<Vec<measures::Scratch>>,
    /// Children scored on the device (`optimize::device`): decided by
    /// [`Evaluator::new`], changed by [`Evaluator::use_device`].
    device: bool,
    /// Why the device path was given up, once it was.
    pub device_notice: Option<String>,
    /// Children whose base's counts could not be read back from the
    /// device, and why the first could not: each was summed from its
    /// footprints instead (the same counts), and [`Self::notices`] says so.
    readback_fallbacks: Mutex<(u64, Option<String>)>,
    /// Candidates scored on the device so far.
    pub device_evaluations: u64,
    /// Markers already installed, before every placement scored
    /// ([`Evaluator::with_fixed`]).
    fixed: Vec<DVec2>,
}

/// Memory the footprint cache may hold, in bytes.
const CACHE_BYTES: usize = 256 << 20;

impl<'e> Evaluator<'e> {
    pub fn new(engine: &'e Engine, objective: Objective, d_lim: Option<f64>) -> Evaluator<'e> {
        let fp_bytes = engine.grid().cells() * 4;
        Evaluator {
            engine,
            objective,
            d_lim,
            all_measures: false,
            roi: None,
            route: None,
            cache: HashMap::new(),
            clock: 0,
            capacity: (CACHE_BYTES / fp_bytes.max(1)).max(256),
            footprints_computed: 0,
            evaluations: 0,
            spare: Arc::new(Spare::new(engine.grid().voxels())),
            scratch: Mutex::new(Vec::new()),
            device: device::supports(engine, objective) && engine.scores_on_device_by_default(),
            device_notice: None,
            readback_fallbacks: Mutex::new((0, None)),
            device_evaluations: 0,
            fixed: Vec::new(),
        }
    }

    /// The same evaluator with markers already installed at `fixed`
    /// (`optimize --existing`): every placement scored is those markers
    /// then the job's, so they count in its measures and value; the
    /// spacing factor K of the value is taken over the pairs with a marker
    /// added (the installed ones are as they are).
    pub fn with_fixed(mut self, fixed: &[DVec2]) -> Self {
        self.fixed = fixed.to_vec();
        self
    }

    /// The markers before every placement ([`Self::with_fixed`]).
    pub fn fixed(&self) -> &[DVec2] {
        &self.fixed
    }

    /// `positions` after the fixed markers.
    fn whole(&self, positions: &[DVec2]) -> Vec<DVec2> {
        self.fixed.iter().chain(positions).copied().collect()
    }

    /// Scores children on the device or not (`optimize::device`): asking
    /// for it is refused when the engine has no GPU or the objective is not
    /// one the device computes (cost, volume); the default is the device
    /// on a hardware GPU, the CPU otherwise.
    pub fn use_device(&mut self, on: bool) -> Result<()> {
        if on && !device::supports(self.engine, self.objective) {
            return Err(Error::parameter(
                "device fitness",
                format!(
                    "{} on {}",
                    self.objective.name(),
                    self.engine.backend_name()
                ),
                "the GPU path (--backend gpu) and the cost or volume objective",
            ));
        }
        self.device = on;
        Ok(())
    }

    /// Whether children are scored on the device now (after
    /// [`Self::with_roi`] or [`Self::with_route`], never: those read counts
    /// on the host).
    pub fn device_fitness(&self) -> bool {
        self.device && !self.all_measures && self.roi.is_none() && self.route.is_none()
    }

    /// Scores the jobs of a batch that the device takes (`device`);
    /// `None` for the others, and for every job when the device failed
    /// (the evaluator then scores on the CPU from now on). Footprints must
    /// be prefetched.
    fn device_batch(&mut self, jobs: &[Job]) -> Result<Vec<Option<Scored>>> {
        let mut out: Vec<Option<Scored>> = jobs.iter().map(|_| None).collect();
        let done =
            device::score_on_device(self.engine, self.objective, jobs, &|p| self.footprint(p));
        match done {
            Ok(done) => {
                self.device_evaluations += done.len() as u64;
                for (i, counts, parts) in done {
                    let positions = &jobs[i].positions;
                    out[i] = Some(Scored {
                        positions: positions.clone(),
                        fitness: self.assemble(positions, parts),
                        counts: Held::on_device(counts, &self.spare),
                        accurate: None,
                    });
                }
            }
            Err(Error::Gpu(why)) => self.device_failed(why),
            Err(e) => return Err(e),
        }
        Ok(out)
    }

    /// Gives the device path up after it failed (`why`), for the rest of
    /// this evaluator's life.
    fn device_failed(&mut self, why: String) {
        self.device = false;
        self.device_notice = Some(format!(
            "notice: scoring on the GPU failed ({why}); scoring on the CPU from now on"
        ));
    }

    /// Notes a child whose base's counts could not be read back from the
    /// device (`why`): its counts are summed from its footprints.
    fn readback_failed(&self, why: String) {
        let mut f = (self.readback_fallbacks.lock()).unwrap_or_else(|e| e.into_inner());
        f.0 += 1;
        f.1.get_or_insert(why);
    }

    /// Children scored from their footprints because their base's counts
    /// could not be read back from the device.
    pub fn readback_fallbacks(&self) -> u64 {
        (self.readback_fallbacks.lock())
            .unwrap_or_else(|e| e.into_inner())
            .0
    }

    /// What a user is told of this evaluator's use of the device: why its
    /// device path was given up, and how many children fell back to the
    /// CPU because a readback failed.
    pub fn notices(&self) -> Vec<String> {
        let f = (self.readback_fallbacks.lock()).unwrap_or_else(|e| e.into_inner());
        let fallback = (f.0 > 0).then(|| {
            format!(
                "notice: the counts of {} children's bases could not be read back from the GPU ({}); those children were summed from their footprints on the CPU (the same counts)",
                f.0,
                f.1.as_deref().unwrap_or("no reason given")
            )
        });
        self.device_notice.iter().cloned().chain(fallback).collect()
    }

    /// Scores the regions of interest `rois` on this evaluator's grid
    /// (none: no region; the `roi` objective is then 0). Refused for the
    /// `roi` objective when the regions hold no cell centre of W.
    pub fn with_roi(mut self, rois: &[Roi]) -> Result<Self> {
        if rois.is_empty() {
            self.roi = None;
            return Ok(self);
        }
        let e = self.engine;
        let cells = roi_cells(e.grid(), e.workspace(), rois);
        if cells.is_empty() && self.objective == Objective::Roi {
            return Err(Error::parameter(
                "objective",
                "roi",
                format!(
                    "no cell centre of the {} cell grid lies in both a [[roi]] region and the workspace; give a region that covers part of W",
                    crate::fmt::short(e.grid().h)
                ),
            ));
        }
        self.roi = (!cells.is_empty()).then_some(cells);
        Ok(self)
    }

    /// Scores `route` on this evaluator's grid (its samples as
    /// [`crate::route::weighted_samples`] draws them there).
    pub fn with_route(mut self, route: &Route) -> Result<Self> {
        self.route = Some(route_voxels(self.engine.grid(), route)?);
        Ok(self)
    }

    /// Makes sure every position has a cached footprint: the missing ones are
    /// computed in a single [`Engine::footprints`] call.
    pub fn prefetch(&mut self, positions: &[DVec2]) -> Result<()> {
        self.clock += 1;
        let mut missing: Vec<DVec2> = Vec::new();
        let mut seen = std::collections::HashSet::new();
        for &p in positions {
            let k = key(p);
            if let Some(e) = self.cache.get_mut(&k) {
                e.1 = self.clock;
            } else if seen.insert(k) {
                missing.push(p);
            }
        }
        if missing.is_empty() {
            return Ok(());
        }
        let lms = self.engine.landmarks(&missing);
        let fps = self.engine.footprints(&lms)?;
        self.footprints_computed += missing.len() as u64;
        for (p, fp) in missing.into_iter().zip(fps) {
            self.cache.insert(key(p), (Arc::new(fp), self.clock));
        }
        if self.cache.len() > self.capacity {
            // Drop the least recently used half, never what this batch needs.
            let mut stamps: Vec<u64> = self.cache.values().map(|v| v.1).collect();
            stamps.sort_unstable();
            let cut = stamps[stamps.len() / 2].min(self.clock - 1);
            self.cache.retain(|_, v| v.1 > cut);
        }
        Ok(())
    }

    /// The voxels of each component of `label` (a labelling run in one of
    /// the evaluator's scratch buffers, handed back after).
    fn sizes(&self, label: impl FnOnce(&mut measures::Scratch) -> Vec<u64>) -> Vec<u64> {
        let lock = || self.scratch.lock().unwrap_or_else(|e| e.into_inner());
        let mut s = lock().pop().unwrap_or_default();
        let sizes = label(&mut s);
        lock().push(s);
        sizes
    }

    /// A counts buffer of the grid's size with unspecified contents.
    fn buffer(&self) -> Vec<u8> {
        self.spare.host_buffer()
    }

    fn footprint(&self, p: DVec2) -> &[u32] {
        &self.cache[&key(p)].0
    }

    /// Whether a derived child's counts are left unmade ([`Recipe`]): when
    /// what is measured of it needs its localizable voxels alone (volume;
    /// accuracy with l <= 2, where a good pair is enough), or those and
    /// their components (cost), each read in one pass over its base's.
    fn lazy_counts(&self) -> bool {
        let l = self.engine.min_landmarks();
        !self.all_measures
            && self.roi.is_none()
            && self.route.is_none()
            && match self.objective {
                Objective::Volume | Objective::Cost => true,
                Objective::Accuracy => l <= 2,
                _ => false,
            }
    }

    /// Scores a batch in parallel; results in input order. Each job's
    /// positions are the markers added to the fixed ones
    /// ([`Self::with_fixed`]; a base is one this evaluator scored).
    pub fn evaluate_batch(&mut self, jobs: &[Job]) -> Result<Vec<Scored>> {
        if self.fixed.is_empty() {
            return self.evaluate_whole(jobs);
        }
        let whole: Vec<Job> = (jobs.iter())
            .map(|j| Job {
                positions: self.whole(&j.positions),
                base: j.base,
            })
            .collect();
        self.evaluate_whole(&whole)
    }

    /// [`Self::evaluate_batch`] of whole placements (the fixed markers
    /// included).
    fn evaluate_whole(&mut self, jobs: &[Job]) -> Result<Vec<Scored>> {
        let all: Vec<DVec2> = jobs
            .iter()
            .flat_map(|j| j.positions.iter().copied())
            .collect();
        self.prefetch(&all)?;
        // Device buffers of candidates dropped since: back to the GPU
        // engine's pool, for this batch's children.
        for d in self.spare.device_buffers() {
            self.engine.recycle_counts(d);
        }
        self.evaluations += jobs.len() as u64;
        let mut out: Vec<Option<Scored>> = if self.device_fitness() {
            self.device_batch(jobs)?
        } else {
            jobs.iter().map(|_| None).collect()
        };
        let this = &*self;
        let cpu: Vec<Scored> = (jobs.par_iter().zip(&out))
            .filter(|(_, done)| done.is_none())
            .map(|(j, _)| this.score(&j.positions, j.base))
            .collect::<Result<_>>()?;
        let mut cpu = cpu.into_iter();
        Ok(out
            .iter_mut()
            .map(|o| o.take().or_else(|| cpu.next()).expect("one score a job"))
            .collect())
    }

    /// Scores one candidate.
    pub fn evaluate(&mut self, positions: &[DVec2]) -> Result<Scored> {
        let mut v = self.evaluate_batch(&[Job::fresh(positions.to_vec())])?;
        Ok(v.remove(0))
    }

    /// Counts of a candidate (footprints must be cached), made or left to a
    /// recipe ([`Self::lazy_counts`]), and, when derived from the base, how
    /// it differs: the base's positions that left and the indices of ours
    /// that came.
    fn counts(&self, positions: &[DVec2], base: Option<&Scored>) -> Result<(Made, Option<Moved>)> {
        let g = self.engine.grid();
        if let Some((b, m)) = base.and_then(|b| Some((b, moved(positions, b)?))) {
            // A base held on a device that has failed cannot be read back:
            // the counts are then summed from the footprints (exact
            // integers, so the same counts), and the fallback counted.
            match b.host_counts() {
                Ok(base_counts) => {
                    let arc = |p: DVec2| self.cache[&key(p)].0.clone();
                    let held: Vec<(Arc<Vec<u32>>, i8)> = (m.removed.iter().map(|&p| (arc(p), -1)))
                        .chain(m.added.iter().map(|&i| (arc(positions[i]), 1)))
                        .collect();
                    let changes: Vec<(&[u32], i8)> =
                        held.iter().map(|(fp, s)| (fp.as_slice(), *s)).collect();
                    let l = self.engine.min_landmarks().min(255) as u8;
                    let unmade = if !self.lazy_counts() {
                        None
                    } else if self.objective == Objective::Cost {
                        layers::DerivedRows::new(g, base_counts, &changes).map(|rows| {
                            let sizes = self.sizes(|s| measures::sizes_derived(g, &rows, l, s));
                            Unmade {
                                voxels: sizes.iter().sum(),
                                sizes: Some(sizes),
                            }
                        })
                    } else {
                        layers::count_derived(g, base_counts, &changes, l).map(|voxels| Unmade {
                            voxels,
                            sizes: None,
                        })
                    };
                    if let Some(unmade) = unmade {
                        drop(changes);
                        let recipe = Recipe::new(*g, base_counts.clone(), held);
                        return Ok((Made::Lazy(recipe, unmade), Some(m)));
                    }
                    let mut counts = self.buffer();
                    self.engine
                        .derive_counts(base_counts, &mut counts, &changes);
                    return Ok((Made::Full(counts), Some(m)));
                }
                Err(Error::Gpu(why)) => self.readback_failed(why),
                Err(e) => return Err(e),
            }
        }
        let mut counts = self.buffer();
        let fps: Vec<&[u32]> = positions.iter().map(|&p| self.footprint(p)).collect();
        self.engine.sum_counts(&fps, &mut counts);
        Ok((Made::Full(counts), None))
    }

    fn score(&self, positions: &[DVec2], base: Option<&Scored>) -> Result<Scored> {
        let (made, moved) = self.counts(positions, base)?;
        let reuse = match (base.and_then(|b| b.accurate.as_deref()), &moved) {
            (Some(a), Some(m)) => Some((a, m)),
            _ => None,
        };
        let ((fitness, accurate), counts) = match made {
            Made::Full(counts) => (
                self.fitness_with(positions, &counts, None, reuse),
                Held::on_host(counts, &self.spare),
            ),
            Made::Lazy(recipe, unmade) => (
                self.fitness_with(positions, &[], Some(unmade), reuse),
                Held::lazy(recipe, &self.spare),
            ),
        };
        Ok(Scored {
            positions: positions.to_vec(),
            fitness,
            counts,
            accurate: accurate.map(Arc::new),
        })
    }

    /// The measures of a candidate from its counts (`positions`: the whole
    /// placement, the fixed markers first).
    pub fn fitness_of(&self, positions: &[DVec2], counts: &[u8]) -> Fitness {
        self.fitness_with(positions, counts, None, None).0
    }

    /// [`Self::fitness_of`], deriving the accurate layers from a base's
    /// (`reuse`: the base's and how this candidate differs from it), and
    /// returning this candidate's when computed. `unmade`: what was measured
    /// of a candidate whose counts were not made ([`Self::lazy_counts`]);
    /// `counts` is then empty (nothing measured reads them).
    fn fitness_with(
        &self,
        positions: &[DVec2],
        counts: &[u8],
        unmade: Option<Unmade>,
        reuse: Option<(&GoodLayers, &Moved)>,
    ) -> (Fitness, Option<GoodLayers>) {
        let g = self.engine.grid();
        let l = self.engine.min_landmarks().min(255) as u8;
        debug_assert!(counts.len() == g.voxels() || (unmade.is_some() && self.lazy_counts()));
        let (voxels, sizes) = match unmade {
            Some(u) => (Some(u.voxels), u.sizes),
            None => (None, None),
        };
        let comps = (self.all_measures || self.objective == Objective::Cost).then(|| {
            sizes.unwrap_or_else(|| self.sizes(|s| measures::sizes_at_least(g, counts, l, s)))
        });
        let voxels: u64 = match (&comps, voxels) {
            (Some(c), _) => c.iter().sum(),
            (None, Some(v)) => v,
            (None, None) => count_at_least(counts, l),
        };
        let cells = (self.all_measures
            || matches!(self.objective, Objective::Projected | Objective::Secure))
        .then(|| {
            let loc: Vec<u8> = counts.par_iter().map(|&c| (c >= l) as u8).collect();
            measures::projected_secure(g, &loc)
        });
        let good = (self.all_measures || self.objective == Objective::Accuracy).then(|| {
            let fps: Vec<&[u32]> = positions.iter().map(|&p| self.footprint(p)).collect();
            let removed: Vec<&[u32]> = reuse.map_or(Vec::new(), |(_, m)| {
                m.removed.iter().map(|&p| self.footprint(p)).collect()
            });
            let reuse = reuse.map(|(base, m)| Reuse {
                base,
                removed: &removed,
                added: &m.added,
            });
            measures::accuracy::accurate_cells(g, counts, l, &fps, positions, reuse.as_ref())
        });
        let parts = Parts {
            tally: measures::Tally {
                voxels,
                components: comps.as_ref().map(|c| {
                    let counted = measures::counted_components(g, c, self.engine.min_component);
                    (c.len(), counted)
                }),
                cells,
                accurate_voxels: good.as_ref().map(|c| c.voxels()),
            },
            roi: (self.roi.as_ref()).map(|cells| roi_fraction(g, counts, l, cells)),
            route: self.route.as_ref().map(|v| route_fraction(counts, l, v)),
        };
        (self.assemble(positions, parts), good)
    }

    /// A candidate's [`Fitness`] from what was measured of it (on the CPU,
    /// or its totals on the device): its measures, and the objective's
    /// value from them.
    fn assemble(&self, positions: &[DVec2], p: Parts) -> Fitness {
        let basis = measures::Basis {
            grid: self.engine.grid(),
            area_w: self.engine.area(),
            d_lim: self.d_lim,
            min_component: self.engine.min_component,
        };
        let m = measures::Measures::of(&basis, &p.tally, positions);
        let k = match self.fixed.len() {
            0 => m.k_factor,
            f => measures::k_factor(measures::d_min_added(positions, f), self.d_lim),
        };
        let value = match self.objective {
            Objective::Cost => {
                (m.components_counted).map_or(0.0, |c| measures::cost(m.volume, c, k))
            }
            Objective::Volume => k * m.volume,
            Objective::Projected => k * m.projected_area_fraction.unwrap_or(0.0),
            Objective::Secure => k * m.secure_area_fraction.unwrap_or(0.0),
            Objective::Accuracy => k * m.accurate_volume.unwrap_or(0.0),
            Objective::Roi => k * p.roi.unwrap_or(0.0),
            Objective::Route => k * p.route.unwrap_or(0.0),
        };
        Fitness {
            value,
            measures: m,
            roi_fraction: p.roi,
            route_fraction: p.route,
        }
    }

    /// Every measure of DESIGN section 4 (triangulation included) of one
    /// placement (after the fixed markers), from cached footprints and the
    /// engine's layers.
    pub fn measures(&mut self, positions: &[DVec2]) -> Result<measures::Measures> {
        let whole = self.whole(positions);
        let positions = &whole[..];
        self.prefetch(positions)?;
        let fps: Vec<Arc<Vec<u32>>> = positions
            .iter()
            .map(|&p| self.cache[&key(p)].0.clone())
            .collect();
        let refs: Vec<&[u32]> = fps.iter().map(|f| f.as_slice()).collect();
        let layers = self.engine.layers(&refs, true)?;
        let (_, m, _) = self.engine.measure(&layers, positions, self.d_lim)?;
        self.evaluations += 1;
        Ok(m)
    }
}
