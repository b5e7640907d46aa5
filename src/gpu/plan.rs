//! How a call is cut to the adapter's limits (module docs of `gpu`,
//! Chunking): free-cell pages, row bands, landmark groups and layer groups.
//! Pure arithmetic on sizes, plus the free-cell pages (uploaded by the
//! caller's function); never records or submits work.

use crate::grid::Grid;
use crate::visibility::Env;

/// Sizes the work is cut to (see the module docs). Real ones come from the
/// adapter; tests pass tiny ones to exercise every chunking path.
#[doc(hidden)]
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct ChunkLimits {
    /// Largest buffer bound to one shader binding, in bytes.
    pub binding: u64,
    /// Most workgroups dispatched along x.
    pub max_workgroups: u32,
}

impl ChunkLimits {
    /// The adapter's: bindings below both the storage binding and buffer
    /// limits (and u32 offsets), in whole 256-byte blocks.
    pub(super) fn of(al: &wgpu::Limits) -> ChunkLimits {
        ChunkLimits {
            binding: al
                .max_storage_buffer_binding_size
                .min(al.max_buffer_size)
                .min(u32::MAX as u64)
                / 256
                * 256,
            max_workgroups: al.max_compute_workgroups_per_dimension.max(1),
        }
    }

    /// These limits, never above `real`'s.
    pub(super) fn clamped_to(self, real: ChunkLimits) -> ChunkLimits {
        ChunkLimits {
            binding: self.binding.min(real.binding) / 4 * 4,
            max_workgroups: self.max_workgroups.clamp(1, real.max_workgroups),
        }
    }
}

/// A run of rows whose free-cell bits live in one buffer.
pub(super) struct FreePage {
    pub(super) row0: usize,
    pub(super) rows: usize,
    pub(super) buffer: wgpu::Buffer,
}

/// The free cells as bits, rows padded to whole u32 words, in pages that
/// each fit one binding of `limits`, each made a buffer by `upload`.
/// Returns the pages and the words per row.
pub(super) fn free_pages(
    limits: ChunkLimits,
    env: &Env,
    mut upload: impl FnMut(&[u32]) -> wgpu::Buffer,
) -> (Vec<FreePage>, usize) {
    let g = env.grid;
    let free_words = g.nx.div_ceil(32);
    let row_bytes = free_words as u64 * 4;
    let page_rows = ((limits.binding / row_bytes) as usize).clamp(1, g.ny);
    let mut pages = Vec::new();
    let mut row0 = 0;
    while row0 < g.ny {
        let rows = page_rows.min(g.ny - row0);
        let mut bits = vec![0u32; rows * free_words];
        for i in 0..rows {
            for j in 0..g.nx {
                if env.free[(row0 + i) * g.nx + j] != 0 {
                    bits[i * free_words + j / 32] |= 1 << (j % 32);
                }
            }
        }
        let buffer = upload(&bits);
        pages.push(FreePage { row0, rows, buffer });
        row0 += rows;
    }
    (pages, free_words)
}

/// Rows [row0, row0 + rows) processed together; within one free page.
#[derive(Clone, Copy, Debug)]
pub(super) struct Band {
    pub(super) row0: usize,
    pub(super) rows: usize,
    pub(super) page: usize,
}

impl Band {
    /// The band's cells in a (ny, nx) array.
    pub(super) fn cells(&self, nx: usize) -> std::ops::Range<usize> {
        self.row0 * nx..(self.row0 + self.rows) * nx
    }
}

/// Consecutive items `start .. start + len` (landmarks or layers) handled
/// by one dispatch.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub(super) struct Group {
    pub(super) start: usize,
    pub(super) len: usize,
}

impl Group {
    pub(super) fn range(&self) -> std::ops::Range<usize> {
        self.start..self.start + self.len
    }
}

/// `n` items cut into groups of at most `size`.
pub(super) fn groups(n: usize, size: usize) -> Vec<Group> {
    (0..n.div_ceil(size))
        .map(|g| Group {
            start: g * size,
            len: size.min(n - g * size),
        })
        .collect()
}

/// How one call is cut.
#[derive(Debug)]
pub(super) struct Plan {
    pub(super) bands: Vec<Band>,
    /// Landmark groups (their difference arrays and footprints of one band
    /// fit one binding).
    pub(super) landmarks: Vec<Group>,
    /// Layer groups (their counts or sets of one band fit one binding).
    pub(super) layers: Vec<Group>,
    /// Rows of the tallest band (buffers reused across bands are this tall).
    pub(super) max_rows: usize,
}

impl Plan {
    /// How a call on `n_lms` landmarks is cut (module docs, Chunking).
    pub(super) fn new(
        g: &Grid,
        limits: ChunkLimits,
        pages: &[FreePage],
        n_lms: usize,
        with_masks: bool,
    ) -> Plan {
        let b = limits.binding;
        let (nx, ny) = (g.nx as u64, g.ny as u64);
        // One landmark's difference array and one layer of sets (rows
        // padded to whole count words) per binding; all footprints of a band
        // within four bindings.
        let sets_row = nx.div_ceil(4) * 32;
        let r = (b / ((nx + 1) * 8).max(sets_row))
            .min(4 * b / (n_lms.max(1) as u64 * nx * 4))
            .clamp(1, ny) as usize;
        let mut bands = Vec::new();
        for (p, page) in pages.iter().enumerate() {
            let mut row0 = page.row0;
            while row0 < page.row0 + page.rows {
                let rows = r.min(page.row0 + page.rows - row0);
                bands.push(Band {
                    row0,
                    rows,
                    page: p,
                });
                row0 += rows;
            }
        }
        let max_rows = bands.iter().map(|b| b.rows).max().unwrap_or(1);
        let r = r as u64;
        let lg = (b / (r * (nx + 1) * 4)).clamp(1, n_lms.max(1) as u64) as usize;
        let per_layer = if with_masks {
            r * sets_row
        } else {
            r * nx.div_ceil(4) * 4
        };
        let kg = (b / per_layer).clamp(1, g.layers as u64) as usize;
        Plan {
            bands,
            landmarks: groups(n_lms, lg),
            layers: groups(g.layers, kg),
            max_rows,
        }
    }

    /// Landmarks per group.
    pub(super) fn landmarks_per_group(&self) -> usize {
        self.landmarks.first().map_or(1, |g| g.len)
    }

    /// Layers per group.
    pub(super) fn layers_per_group(&self) -> usize {
        self.layers.first().map_or(1, |g| g.len)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn groups_cover_every_item_once() {
        for (n, size) in [(0, 3), (1, 1), (7, 3), (9, 3), (5, 10)] {
            let gs = groups(n, size);
            let covered: Vec<usize> = gs.iter().flat_map(|g| g.range()).collect();
            assert_eq!(covered, (0..n).collect::<Vec<_>>(), "{n} by {size}");
            assert!(gs.iter().all(|g| g.len >= 1 && g.len <= size));
        }
    }
}
