//! Where a scored candidate's counts are: on the host, on the device, or
//! not made yet (a recipe), each made at most once. Owns the making;
//! never decides which (`fitness::Evaluator` does).

use crate::error::{Error, Result};
use crate::gpu::DeviceCounts;
use crate::grid::Grid;
use crate::layers;
use std::sync::{Arc, OnceLock};

/// Where a candidate's counts are. Scored on the CPU, on the host, or not
/// made yet: a child whose objective needs only its localizable voxels
/// keeps the recipe (its base's counts and the changes) and makes its
/// counts the first time they are asked for, when it becomes a base or a
/// result; most children are thrown away unmade. Scored on the device
/// (`optimize::device`), there, and copied back to the host only when a
/// CPU stage asks for them; a host base of a device child is copied to the
/// device once. Each is set at most once, and all hold the same counts.
#[derive(Clone, Debug, Default)]
pub(super) struct Held {
    pub(super) host: OnceLock<Arc<Vec<u8>>>,
    pub(super) device: OnceLock<Arc<DeviceCounts>>,
    pub(super) recipe: Option<Arc<Recipe>>,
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
    pub(super) fn lazy(recipe: Recipe) -> Held {
        Held {
            recipe: Some(Arc::new(recipe)),
            ..Held::default()
        }
    }

    pub(super) fn on_host(counts: Vec<u8>) -> Held {
        let h = Held::default();
        let _ = h.host.set(Arc::new(counts));
        h
    }

    pub(super) fn on_device(counts: DeviceCounts) -> Held {
        let h = Held::default();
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
