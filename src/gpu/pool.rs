//! Buffers kept on the device across calls: the big per-call buffers
//! (footprint chunks, difference arrays, counts and sets, poison sources,
//! status words, staging) are leased for one call and handed back when it
//! has completed, so that a repeated call touches memory the device already
//! has (on CPU adapters a fresh buffer costs a page fault per page). Owns
//! which buffer a call gets and how much stays pooled; never decides what a
//! buffer holds: every output is still filled with poison by each call.

use super::context::GpuContext;
use std::sync::Mutex;

/// One free buffer, with what it was made for and the lease that last
/// handed it back.
struct Entry {
    label: &'static str,
    buffer: wgpu::Buffer,
    stamp: u64,
}

#[derive(Default)]
struct Free {
    entries: Vec<Entry>,
    /// Counts handed-back leases, for least-recently-used eviction.
    clock: u64,
    /// Bytes of the last [`RECENT_LEASES`] leases handed back.
    recent: std::collections::VecDeque<u64>,
}

/// The free buffers of one engine, shared by the threads calling it.
#[derive(Default)]
pub(super) struct BufferPool {
    free: Mutex<Free>,
}

/// Pooled bytes are kept within this many times the largest of the last
/// [`RECENT_LEASES`] leases: calls of different shapes that alternate (a
/// build's footprints call, then its layers call) each find their buffers,
/// as do two calls of one shape in flight at once, while the buffers of a
/// shape no longer called go.
const KEPT_LEASES: u64 = 2;
const RECENT_LEASES: usize = 8;

impl BufferPool {
    /// A lease for one call's buffers.
    pub(super) fn lease<'p>(&'p self, ctx: &'p GpuContext) -> Lease<'p> {
        Lease {
            pool: self,
            ctx,
            taken: Vec::new(),
        }
    }

    /// Takes the smallest free buffer made for `label` with `usage` of at
    /// least `size` bytes and at most `max` (a binding's limit), if any.
    fn take(
        &self,
        label: &'static str,
        usage: wgpu::BufferUsages,
        size: u64,
        max: u64,
    ) -> Option<wgpu::Buffer> {
        // A poisoned lock only means another thread panicked mid-lease:
        // making a fresh buffer is always correct.
        let mut free = self.free.lock().ok()?;
        let fits = |e: &Entry| {
            let s = e.buffer.size();
            e.label == label && e.buffer.usage() == usage && s >= size && s <= max.max(size)
        };
        let best = (free.entries.iter().enumerate())
            .filter(|(_, e)| fits(e))
            .min_by_key(|(_, e)| e.buffer.size())
            .map(|(i, _)| i)?;
        Some(free.entries.swap_remove(best).buffer)
    }

    fn give_back(&self, taken: Vec<(&'static str, wgpu::Buffer)>) {
        let Ok(mut free) = self.free.lock() else {
            return;
        };
        free.clock += 1;
        let stamp = free.clock;
        let leased: u64 = taken.iter().map(|(_, b)| b.size()).sum();
        (free.entries).extend(taken.into_iter().map(|(label, buffer)| Entry {
            label,
            buffer,
            stamp,
        }));
        let mut pooled: u64 = free.entries.iter().map(|e| e.buffer.size()).sum();
        if free.recent.len() == RECENT_LEASES {
            free.recent.pop_front();
        }
        free.recent.push_back(leased);
        let budget = KEPT_LEASES * free.recent.iter().max().copied().unwrap_or(0);
        while pooled > budget {
            let Some((oldest, _)) = (free.entries.iter().enumerate())
                .min_by_key(|(_, e)| (e.stamp, std::cmp::Reverse(e.buffer.size())))
            else {
                break;
            };
            pooled -= free.entries.swap_remove(oldest).buffer.size();
        }
    }
}

/// The buffers one call took; handed back by [`Lease::complete`] once the
/// device is done with them and every staging buffer is unmapped. A lease
/// dropped without it (a failed call) drops its buffers with it, so that
/// nothing in an unknown state is reused.
pub(super) struct Lease<'p> {
    pool: &'p BufferPool,
    ctx: &'p GpuContext,
    taken: Vec<(&'static str, wgpu::Buffer)>,
}

impl Lease<'_> {
    fn get(&mut self, label: &'static str, usage: wgpu::BufferUsages, size: u64) -> wgpu::Buffer {
        let size = size.max(16).next_multiple_of(8);
        let max = if usage.contains(wgpu::BufferUsages::STORAGE) {
            self.ctx.limits.binding
        } else {
            self.ctx.max_buffer
        };
        let buffer = (self.pool.take(label, usage, size, max)).unwrap_or_else(|| {
            self.ctx.device.create_buffer(&wgpu::BufferDescriptor {
                label: Some(label),
                size,
                usage,
                mapped_at_creation: false,
            })
        });
        self.taken.push((label, buffer.clone()));
        buffer
    }

    /// A storage buffer of at least `size` bytes, with `extra` usages; its
    /// contents are whatever the last call left.
    pub(super) fn storage(
        &mut self,
        label: &'static str,
        size: u64,
        extra: wgpu::BufferUsages,
    ) -> wgpu::Buffer {
        self.get(label, wgpu::BufferUsages::STORAGE | extra, size)
    }

    /// A buffer of at least `size` bytes the CPU maps to read what was
    /// copied into it.
    pub(super) fn readback(&mut self, label: &'static str, size: u64) -> wgpu::Buffer {
        let usage = wgpu::BufferUsages::MAP_READ | wgpu::BufferUsages::COPY_DST;
        self.get(label, usage, size)
    }

    /// Hands every buffer back; the caller has waited for the device and
    /// dropped every mapped view.
    pub(super) fn complete(self) {
        for (_, b) in &self.taken {
            if b.usage().contains(wgpu::BufferUsages::MAP_READ) {
                b.unmap();
            }
        }
        self.pool.give_back(self.taken);
    }
}
