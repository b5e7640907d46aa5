//! Where a scored candidate's counts are: on the host, on the device, or
//! not made yet (a recipe), each made at most once, and where their
//! buffers go when the candidate is dropped ([`Spare`]). Owns the making;
//! never decides which (`evaluator::Evaluator` does).

use crate::error::{Error, Result};
use crate::gpu::DeviceCounts;
use crate::grid::Grid;
use crate::layers;
use std::sync::{Arc, Mutex, OnceLock};

/// Where a candidate's counts are. Scored on the CPU, on the host, or not
/// made yet: a child whose objective needs only its localizable voxels
/// keeps the recipe (its base's counts and the changes) and makes its
/// counts the first time they are asked for, when it becomes a base or a
/// result; most children are thrown away unmade. Scored on the device
/// (`optimize::device`), there, and copied back to the host only when a
/// CPU stage asks for them; a host base of a device child is copied to the
/// device once. Each is set at most once, and all hold the same counts.
///
/// Dropped, it hands the buffers only it holds back to the evaluator's
/// [`Spare`] pool, so that they serve a later candidate: the guard that
/// returns a buffer when its candidate is no longer needed.
#[derive(Clone, Debug, Default)]
pub(super) struct Held {
    pub(super) host: OnceLock<Arc<Vec<u8>>>,
    pub(super) device: OnceLock<Arc<DeviceCounts>>,
    pub(super) recipe: Option<Arc<Recipe>>,
    /// Where its buffers go when it is dropped (none: freed).
    spare: Option<Arc<Spare>>,
}

/// Counts buffers of discarded candidates, kept for later ones: a fresh
/// buffer of a megabyte per evaluation cost more in page faults than its
/// copy. Host buffers are taken again by the evaluator; device buffers are
/// handed back to the GPU engine's own pool by the evaluator at its next
/// batch ([`Spare::device_buffers`]).
#[derive(Debug)]
pub(super) struct Spare {
    /// Bytes of a counts buffer (the grid's voxels).
    voxels: usize,
    host: Mutex<Vec<Vec<u8>>>,
    device: Mutex<Vec<DeviceCounts>>,
}

/// Most spare counts buffers kept (each kind).
const SPARE_BUFFERS: usize = 64;

impl Spare {
    pub(super) fn new(voxels: usize) -> Spare {
        Spare {
            voxels,
            host: Mutex::new(Vec::new()),
            device: Mutex::new(Vec::new()),
        }
    }

    /// A host counts buffer of the grid's size, with unspecified contents.
    pub(super) fn host_buffer(&self) -> Vec<u8> {
        let v = self.host.lock().unwrap_or_else(|e| e.into_inner()).pop();
        v.unwrap_or_else(|| vec![0u8; self.voxels])
    }

    /// The device buffers handed back since the last call.
    pub(super) fn device_buffers(&self) -> Vec<DeviceCounts> {
        std::mem::take(&mut *self.device.lock().unwrap_or_else(|e| e.into_inner()))
    }

    fn give_host(&self, v: Vec<u8>) {
        let mut spare = self.host.lock().unwrap_or_else(|e| e.into_inner());
        if spare.len() < SPARE_BUFFERS && v.len() == self.voxels {
            spare.push(v);
        }
    }

    fn give_device(&self, d: DeviceCounts) {
        let mut spare = self.device.lock().unwrap_or_else(|e| e.into_inner());
        if spare.len() < SPARE_BUFFERS {
            spare.push(d);
        }
    }
}

impl Drop for Held {
    fn drop(&mut self) {
        let Some(spare) = &self.spare else { return };
        if let Some(Ok(v)) = self.host.take().map(Arc::try_unwrap) {
            spare.give_host(v);
        }
        if let Some(Ok(d)) = self.device.take().map(Arc::try_unwrap) {
            spare.give_device(d);
        }
    }
}

/// A child's counts not made yet: its base's counts and the footprints
/// that left (-1) and came (+1), as [`layers::derive_counts`] takes them.
/// It shares the base's counts, so a candidate keeps at most one counts
/// buffer alive besides its own (its base's, made or not), for as long as
/// it lives.
pub(super) struct Recipe {
    grid: Grid,
    base: Arc<Vec<u8>>,
    changes: Vec<(Arc<Vec<u32>>, i8)>,
}

impl std::fmt::Debug for Recipe {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("Recipe")
            .field("changes", &self.changes.len())
            .finish_non_exhaustive()
    }
}

impl Recipe {
    pub(super) fn new(grid: Grid, base: Arc<Vec<u8>>, changes: Vec<(Arc<Vec<u32>>, i8)>) -> Recipe {
        Recipe {
            grid,
            base,
            changes,
        }
    }

    fn changes(&self) -> Vec<(&[u32], i8)> {
        (self.changes.iter())
            .map(|(fp, sign)| (fp.as_slice(), *sign))
            .collect()
    }

    fn make(&self) -> Vec<u8> {
        let mut out = vec![0u8; self.base.len()];
        layers::derive_counts(&self.grid, &self.base, &mut out, &self.changes());
        out
    }
}

impl Held {
    /// Counts not made yet; their buffers go to `spare` when dropped.
    pub(super) fn lazy(recipe: Recipe, spare: &Arc<Spare>) -> Held {
        Held {
            host: OnceLock::new(),
            device: OnceLock::new(),
            recipe: Some(Arc::new(recipe)),
            spare: Some(spare.clone()),
        }
    }

    pub(super) fn on_host(counts: Vec<u8>, spare: &Arc<Spare>) -> Held {
        let h = Held {
            host: OnceLock::new(),
            device: OnceLock::new(),
            recipe: None,
            spare: Some(spare.clone()),
        };
        let _ = h.host.set(Arc::new(counts));
        h
    }

    pub(super) fn on_device(counts: DeviceCounts, spare: &Arc<Spare>) -> Held {
        let h = Held {
            host: OnceLock::new(),
            device: OnceLock::new(),
            recipe: None,
            spare: Some(spare.clone()),
        };
        let _ = h.device.set(Arc::new(counts));
        h
    }

    /// The counts on the host: made from the recipe, or copied back from
    /// the device, the first time.
    pub(super) fn host(&self) -> Result<&Arc<Vec<u8>>> {
        if let Some(h) = self.host.get() {
            return Ok(h);
        }
        if let Some(r) = &self.recipe {
            return Ok(self.host.get_or_init(|| Arc::new(r.make())));
        }
        let d = self.device.get().ok_or_else(|| {
            Error::Internal("a scored candidate without counts on the host or the device".into())
        })?;
        let host = d.read()?;
        Ok(self.host.get_or_init(|| Arc::new(host)))
    }

    /// Voxels with counts >= `k` of counts not made yet, counted without
    /// making them ([`layers::count_derived`]); `None` when they are made
    /// or cannot be counted so.
    pub(super) fn count_unmade(&self, k: u8) -> Option<u64> {
        let r = self.recipe.as_ref().filter(|_| self.host.get().is_none())?;
        layers::count_derived(&r.grid, &r.base, &r.changes(), k)
    }
}
