//! One call on the device, start to end: the buffers it needs, the stages
//! recorded band by band and group by group, one submission, the status
//! check and the unpacking. Owns the sequence; the pieces live in `plan`,
//! `dispatch` and `readback`.

use super::GpuEngine;
use super::MAX_MASK_LANDMARKS;
use super::context::{ErrorScopes, GpuContext, map_read};
use super::dispatch::Recording;
use super::pipelines::{LayerBindings, VisBindings};
use super::plan::{Band, Group, Plan};
use super::pool::Lease;
use super::readback::{self, Outputs, Target};
use super::uniforms::{GpuLandmark, LAYER_SLICE, LayerParams, STATUS_WORDS, VisParams};
use crate::error::{Error, Result};
use crate::layers::Layers;
use crate::visibility::{Env, LandmarkGeom};

/// What a call computes.
#[derive(Clone, Copy)]
pub(super) enum Work<'a> {
    /// Footprints of landmarks.
    Footprints(&'a [LandmarkGeom]),
    /// Footprints of landmarks and the layers they make, in one submission.
    FootprintsAndLayers {
        landmarks: &'a [LandmarkGeom],
        with_masks: bool,
    },
    /// Layers from the caller's footprints.
    Layers {
        footprints: &'a [&'a [u32]],
        with_masks: bool,
    },
}

impl<'a> Work<'a> {
    /// The landmarks whose footprints are computed, if any.
    fn landmarks(&self) -> Option<&'a [LandmarkGeom]> {
        match *self {
            Work::Footprints(l) | Work::FootprintsAndLayers { landmarks: l, .. } => Some(l),
            Work::Layers { .. } => None,
        }
    }

    /// Footprint entries on the device: one per landmark and plane (a
    /// plane per sensor, [`crate::visibility::sensors`]).
    fn entries(&self, planes: usize) -> usize {
        self.n_lms() * planes
    }

    fn n_lms(&self) -> usize {
        match *self {
            Work::Footprints(l) | Work::FootprintsAndLayers { landmarks: l, .. } => l.len(),
            Work::Layers { footprints, .. } => footprints.len(),
        }
    }

    fn wants_layers(&self) -> bool {
        !matches!(self, Work::Footprints(_))
    }

    /// The device computes sets when asked for and there are few enough
    /// landmarks for one 64-bit mask per voxel (beyond, the host does).
    fn with_masks(&self) -> bool {
        let asked = match *self {
            Work::Footprints(_) => false,
            Work::FootprintsAndLayers { with_masks, .. } | Work::Layers { with_masks, .. } => {
                with_masks
            }
        };
        asked && self.n_lms() <= MAX_MASK_LANDMARKS
    }

    /// The u32 words of a voxel's set the device writes: none, the low
    /// word alone when fewer than 32 landmarks can set a bit (half the
    /// stores and bytes; the high word is zero), else (lo, hi). Below 32
    /// (or 64) landmarks no set is all ones, the poison value.
    fn set_words(&self) -> u32 {
        match self.with_masks() {
            false => 0,
            true if self.n_lms() < 32 => 1,
            true => 2,
        }
    }

    /// Whether the device writes the counts: not when it writes sets that
    /// cannot be all ones (the poison check covers every voxel through
    /// them), whose popcounts the host takes as the counts. A count store
    /// is a loop over the lanes on CPU adapters.
    fn counts_on_device(&self) -> bool {
        !self.with_masks() || self.n_lms() >= 32 * self.set_words() as usize
    }
}

/// What a call returns.
pub(super) struct Output {
    /// Empty when the footprints came from the caller.
    pub(super) footprints: Vec<Vec<u32>>,
    /// `None` for [`Work::Footprints`].
    pub(super) layers: Option<Layers>,
    /// The device's 64-bit landmark sets, when asked for and at most
    /// [`MAX_MASK_LANDMARKS`] landmarks.
    pub(super) masks: Option<Vec<u64>>,
}

/// Footprints (empty when the caller gave them), layers, device masks.
pub(super) type LayerOutput = (Vec<Vec<u32>>, Layers, Option<Vec<u64>>);

impl Output {
    /// The footprints and layers of a job that asked for layers, with the
    /// device's masks.
    pub(super) fn layers(self) -> Result<LayerOutput> {
        match self.layers {
            Some(l) => Ok((self.footprints, l, self.masks)),
            None => Err(Error::Internal("a layer job returned no layers".into())),
        }
    }
}

/// The buffers of one landmark group's visibility stages.
struct LandmarkGroupBuffers {
    landmarks: wgpu::Buffer,
    /// Per (landmark, edge): the edge's endpoints in the landmark's frame.
    edges: wgpu::Buffer,
    /// Its footprints over one band (reused by every band; mappable where
    /// outputs are mapped directly and there is one band).
    fp: wgpu::Buffer,
}

/// Where the layer stage reads footprints from.
enum FootprintSource {
    /// Computed on the device: one buffer per landmark group.
    Device {
        groups: Vec<LandmarkGroupBuffers>,
        /// Difference arrays of one landmark group over one band.
        diff: wgpu::Buffer,
        /// The host's sight bits (`visibility::sight`), one buffer per
        /// (band, landmark group), bound in place of `diff`; `None` with
        /// the device's shadows.
        sight: Option<Vec<wgpu::Buffer>>,
    },
    /// Uploaded from the caller: one buffer per (band, landmark group).
    Uploaded(Vec<wgpu::Buffer>),
}

/// Counts and sets of one layer group over one band: one pair reused by
/// every (band, layer group) and copied to staging after each, or, where
/// outputs are mapped directly, one mappable pair per (band, layer group).
struct LayerBuffers {
    /// `None` when the host derives the counts from the sets.
    counts: Option<Vec<wgpu::Buffer>>,
    masks: Option<Vec<wgpu::Buffer>>,
    /// Output pairs: 1, or one per (band, layer group).
    chunks: usize,
    /// Poison, copied over each chunk's counts and sets before the shader
    /// writes them.
    poison: wgpu::Buffer,
    poison_size: u64,
}

/// Most bytes of the poison source: each chunk's outputs are filled by
/// copies of it.
const POISON_PIECE: u64 = 1 << 20;

/// Every buffer of one call.
struct CallBuffers {
    status: wgpu::Buffer,
    footprints: FootprintSource,
    layers: Option<LayerBuffers>,
}

const COPY: wgpu::BufferUsages = wgpu::BufferUsages::COPY_SRC.union(wgpu::BufferUsages::COPY_DST);

impl CallBuffers {
    fn new(
        ctx: &GpuContext,
        lease: &mut Lease,
        env: &Env,
        job: &Work,
        plan: &Plan,
        host_sight: bool,
    ) -> CallBuffers {
        let nx = env.grid.nx as u64;
        let max_rows = plan.max_rows as u64;
        let footprints = match *job {
            Work::Layers { footprints, .. } => {
                FootprintSource::Uploaded(upload_footprints(ctx, lease, env, footprints, plan))
            }
            Work::Footprints(lms) | Work::FootprintsAndLayers { landmarks: lms, .. } => {
                // Mapped where they are written when no later band reuses
                // the buffers.
                let usage = if ctx.direct_readback && plan.bands.len() == 1 {
                    COPY | wgpu::BufferUsages::MAP_READ
                } else {
                    COPY
                };
                let groups = (plan.landmarks.iter())
                    .map(|g| landmark_group(ctx, lease, env, lms, g.range(), max_rows, usage))
                    .collect();
                let lg = plan.landmarks_per_group() as u64;
                let sight = host_sight.then(|| upload_sight(ctx, lease, env, lms, plan));
                // With the host's sight bits the difference arrays are not
                // used: a token buffer is bound where none is read.
                let size = if host_sight {
                    16
                } else {
                    lg * max_rows * (nx + 1) * 4
                };
                let diff = lease.storage("difference arrays", size, COPY);
                FootprintSource::Device {
                    groups,
                    diff,
                    sight,
                }
            }
        };
        let layers = job.wants_layers().then(|| {
            let kg = plan.layers_per_group() as u64;
            let words = nx.div_ceil(4);
            // Counts (when the device writes them) and sets: rows padded to
            // whole count words (4 voxels; 4 bytes of counts, 16 or 32 of
            // sets).
            let counts_size = job.counts_on_device().then_some(kg * max_rows * words * 4);
            let set_bytes = 16 * job.set_words() as u64;
            let masks_size = job
                .with_masks()
                .then_some(kg * max_rows * words * set_bytes);
            let poison_size = (counts_size.unwrap_or(0))
                .max(masks_size.unwrap_or(0))
                .min(POISON_PIECE);
            let (chunks, usage) = if ctx.direct_readback {
                let n = plan.bands.len() * plan.layers.len();
                (n, COPY | wgpu::BufferUsages::MAP_READ)
            } else {
                (1, COPY)
            };
            let mut outputs = |label, size| {
                (0..chunks)
                    .map(|_| lease.storage(label, size, usage))
                    .collect::<Vec<_>>()
            };
            LayerBuffers {
                counts: counts_size.map(|size| outputs("counts", size)),
                masks: masks_size.map(|size| outputs("sets", size)),
                chunks,
                poison: lease.storage("poison", poison_size, COPY),
                poison_size,
            }
        });
        CallBuffers {
            status: lease.storage("status", STATUS_WORDS * 4, COPY),
            footprints,
            layers,
        }
    }
}

/// Landmarks and edges of one group of footprint entries (entry e: plane
/// e % planes of landmark e / planes) in each landmark's frame.
fn landmark_group(
    ctx: &GpuContext,
    lease: &mut Lease,
    env: &Env,
    all: &[LandmarkGeom],
    entries: std::ops::Range<usize>,
    max_rows: u64,
    fp_usage: wgpu::BufferUsages,
) -> LandmarkGroupBuffers {
    let g = &env.grid;
    let planes = env.head_planes();
    let lms: Vec<&LandmarkGeom> = entries.clone().map(|e| &all[e / planes]).collect();
    let gl: Vec<GpuLandmark> = (entries.zip(&lms))
        .map(|(e, lm)| GpuLandmark::entry(env, lm, e % planes))
        .collect();
    let mut ev: Vec<[f32; 4]> = Vec::with_capacity(lms.len() * env.edges.len());
    for lm in &lms {
        for e in &env.edges {
            let p = (e.a - lm.pos) / g.h;
            let q = (e.b - lm.pos) / g.h;
            ev.push([p.x as f32, p.y as f32, q.x as f32, q.y as f32]);
        }
    }
    // Whole vec4s: the layer shader reads four cells at a time.
    let fp_size = (lms.len() as u64 * max_rows * g.nx as u64 * 4).next_multiple_of(16);
    LandmarkGroupBuffers {
        landmarks: ctx.storage_init("landmarks", bytemuck::cast_slice(&gl)),
        edges: ctx.storage_init("edges", bytemuck::cast_slice(&ev)),
        fp: lease.storage("footprints", fp_size, fp_usage),
    }
}

/// The host's sight bits of every landmark (`visibility::sight`, in f64,
/// in parallel), cut by band and group of footprint entries (entry e: the
/// landmark e / planes), written into pooled buffers.
fn upload_sight(
    ctx: &GpuContext,
    lease: &mut Lease,
    env: &Env,
    lms: &[LandmarkGeom],
    plan: &Plan,
) -> Vec<wgpu::Buffer> {
    use rayon::prelude::*;
    let words = crate::visibility::sight::sight_words_per_row(env.grid.nx);
    let bits: Vec<Vec<u32>> = lms
        .par_iter()
        .map(|lm| crate::visibility::sight::sight_bits(env, lm))
        .collect();
    let planes = env.head_planes();
    let mut bufs = Vec::new();
    for band in &plan.bands {
        for g in &plan.landmarks {
            let mut data = Vec::with_capacity(g.len * band.rows * words);
            for e in g.range() {
                let rows = band.row0 * words..(band.row0 + band.rows) * words;
                data.extend_from_slice(&bits[e / planes][rows]);
            }
            let size = (data.len() as u64 * 4).next_multiple_of(16);
            let buf = lease.storage("sight bits", size, COPY);
            ctx.queue.write_buffer(&buf, 0, bytemuck::cast_slice(&data));
            bufs.push(buf);
        }
    }
    bufs
}

/// The caller's footprints, cut by band and landmark group, written into
/// pooled buffers.
fn upload_footprints(
    ctx: &GpuContext,
    lease: &mut Lease,
    env: &Env,
    fps: &[&[u32]],
    plan: &Plan,
) -> Vec<wgpu::Buffer> {
    let (nx, cells, planes) = (env.grid.nx, env.grid.cells(), env.planes());
    let mut bufs = Vec::new();
    for band in &plan.bands {
        for g in &plan.landmarks {
            let mut data = Vec::with_capacity(g.len * band.rows * nx);
            for e in g.range() {
                let plane = &fps[e / planes][(e % planes) * cells..][..cells];
                data.extend_from_slice(&plane[band.cells(nx)]);
            }
            // Whole vec4s: the layer shader reads four cells at a time.
            let size = (data.len() as u64 * 4).next_multiple_of(16);
            let buf = lease.storage("uploaded footprints", size, COPY);
            ctx.queue.write_buffer(&buf, 0, bytemuck::cast_slice(&data));
            bufs.push(buf);
        }
    }
    bufs
}

impl GpuEngine {
    /// Records the whole call in one command buffer, submits it once, maps
    /// the outputs, checks them and unpacks them.
    pub(super) fn run(&self, env: &Env, job: Work) -> Result<Output> {
        let (n_lms, with_masks, set_words) = (job.n_lms(), job.with_masks(), job.set_words());
        // The visibility stage writes one entry per landmark and sensor
        // (merged when every sensor sits at the centre: the footprint's
        // planes); the layer stage reads the footprint's planes.
        let planes = match job {
            Work::Footprints(_) => env.head_planes(),
            Work::FootprintsAndLayers { .. } => {
                debug_assert!(env.offsets.is_none(), "offset pass between the stages");
                env.planes()
            }
            Work::Layers { .. } => env.planes(),
        };
        let plan = Plan::new(
            &self.grid,
            self.ctx.limits,
            &self.free_pages,
            job.entries(planes),
            with_masks,
        );
        let scopes = ErrorScopes::push(&self.ctx.device);
        let mut lease = self.pool.lease(&self.ctx);
        let host_sight = !self.device_shadows;
        let bufs = CallBuffers::new(&self.ctx, &mut lease, env, &job, &plan, host_sight);
        let call = Call {
            engine: self,
            env,
            plan: &plan,
            bufs: &bufs,
            set_words,
        };
        let mut rec = Recording::new(&self.ctx, &self.pipelines);
        call.record(&mut rec);
        let status_read = lease.readback("status readback", STATUS_WORDS * 4);
        let staging = rec.readback.buffers(&mut lease);
        rec.submit(&bufs.status, &status_read, &staging);
        let mut mapped: Vec<&wgpu::Buffer> = staging.iter().collect();
        mapped.extend(rec.readback.direct());
        mapped.push(&status_read);
        map_read(&self.ctx.device, &mapped)?;
        scopes.pop("computing on the GPU")?;
        self.ctx.check_errors("computing on the GPU")?;

        readback::check_status(&readback::status_words(&status_read)?, rec.expected)?;
        let n_fps = job.landmarks().map_or(0, |l| l.len() * planes);
        let mut out = Outputs::new(
            self.grid,
            n_fps,
            job.wants_layers(),
            set_words,
            n_lms,
            !job.counts_on_device(),
        );
        readback::unpack(&staging, &rec.readback.regions, &mut out)?;
        lease.complete();
        Ok(Output {
            footprints: readback::join_planes(out.footprints, planes),
            layers: out.layers,
            masks: out.masks,
        })
    }
}

/// What recording one call needs to see.
struct Call<'a> {
    engine: &'a GpuEngine,
    env: &'a Env,
    plan: &'a Plan,
    bufs: &'a CallBuffers,
    /// u32 words per voxel of the sets the device writes (0: none).
    set_words: u32,
}

impl<'a> Call<'a> {
    /// Band by band: the visibility stages of every landmark group, then
    /// the layers of the band.
    fn record(&self, rec: &mut Recording<'a>) {
        let bufs = self.bufs;
        rec.clear(&bufs.status, STATUS_WORDS * 4);
        if let Some(lb) = &bufs.layers {
            self.poison_source(rec, lb);
        }
        for (bi, band) in self.plan.bands.iter().enumerate() {
            if let FootprintSource::Device {
                groups,
                diff,
                sight,
            } = &bufs.footprints
            {
                let n = self.plan.landmarks.len();
                for (gi, (lg, gb)) in self.plan.landmarks.iter().zip(groups).enumerate() {
                    let sight = sight.as_ref().map(|s| &s[bi * n + gi]);
                    self.visibility(rec, *band, *lg, gb, sight.unwrap_or(diff), sight.is_some());
                }
            }
            if let Some(lb) = &bufs.layers {
                let fps: Vec<&wgpu::Buffer> = match &bufs.footprints {
                    FootprintSource::Device { groups, .. } => {
                        groups.iter().map(|b| &b.fp).collect()
                    }
                    FootprintSource::Uploaded(all) => {
                        let n = self.plan.landmarks.len();
                        all[bi * n..(bi + 1) * n].iter().collect()
                    }
                };
                self.layers(rec, bi, *band, &fps, lb);
            }
        }
    }

    /// `poison`, `shadow_spans` (unless the host's sight bits are bound as
    /// `diff`) and `footprint` of one landmark group over one band, then
    /// the copy of its footprints out.
    fn visibility(
        &self,
        rec: &mut Recording<'a>,
        band: Band,
        lg: Group,
        gb: &'a LandmarkGroupBuffers,
        diff: &'a wgpu::Buffer,
        host_sight: bool,
    ) {
        let e = self.engine;
        let (nx, n_edges) = (e.grid.nx, self.env.edges.len());
        let page = &e.free_pages[band.page];
        let sight_words = match host_sight {
            true => crate::visibility::sight::sight_words_per_row(nx) as u32,
            false => 0,
        };
        let slot = rec.vis_params(&VisParams {
            row0: band.row0 as u32,
            rows: band.rows as u32,
            n_lms: lg.len as u32,
            n_edges: n_edges as u32,
            free_row0: page.row0 as u32,
            sight_words,
            ..e.vis_base
        });
        let bind = rec.bind_vis(VisBindings {
            landmarks: &gb.landmarks,
            edges: &gb.edges,
            free_bits: &page.buffer,
            diff,
            fp: &gb.fp,
            status: &self.bufs.status,
        });
        let (n, rows) = (lg.len, band.rows);
        rec.poison_footprints(bind, slot, (n * rows * nx) as u64);
        if !host_sight {
            rec.clear(diff, (n * rows * (nx + 1) * 4) as u64);
            rec.shadow_spans(bind, slot, (n * n_edges) as u64);
        }
        rec.footprint(bind, slot, (n * rows) as u64);
        let target = Target::Footprints {
            band,
            landmarks: lg,
        };
        rec.read_back(&gb.fp, (n * rows * nx * 4) as u64, target);
    }

    /// `poison` over the poison source (bound as the counts; the first
    /// output bound as the unused footprints).
    fn poison_source(&self, rec: &mut Recording<'a>, lb: &'a LayerBuffers) {
        let words = lb.poison_size / 4;
        let slot = rec.layer_params(&LayerParams {
            nx: 1,
            words: words as u32,
            rows: 1,
            kn: 1,
            ..Default::default()
        });
        let first = lb.counts.as_ref().or(lb.masks.as_ref());
        let bind = rec.bind_layers(LayerBindings {
            fp: first.map_or(&self.engine.dummy, |b| &b[0]),
            counts: &lb.poison,
            masks: &self.engine.dummy,
            status: &self.bufs.status,
        });
        rec.poison_layers(bind, slot, words, 0);
    }

    /// Per layer group of band `bi`: poison, then `accumulate` once per
    /// landmark group, reading its footprints from `fps` (the first group
    /// writing, the others adding), then the counts and sets read back.
    fn layers(
        &self,
        rec: &mut Recording<'a>,
        bi: usize,
        band: Band,
        fps: &[&'a wgpu::Buffer],
        lb: &'a LayerBuffers,
    ) {
        let e = self.engine;
        let (nx, t) = (e.grid.nx, e.grid.layers);
        let words = nx.div_ceil(4);
        // Bytes of the sets of one count word's four voxels.
        let set_bytes = 16 * self.set_words as u64;
        let mut binds = Vec::new();
        for (ki, &kg) in self.plan.layers.iter().enumerate() {
            // The chunk's own outputs where each has its own (mapped
            // directly), else the one pair every chunk reuses.
            let chunk = (bi * self.plan.layers.len() + ki) % lb.chunks;
            let counts = lb.counts.as_ref().map(|c| &c[chunk]);
            let masks = lb.masks.as_ref().map(|m| &m[chunk]);
            // One bind group per landmark group and output pair: made once
            // per band when every chunk reuses the pair.
            if ki == 0 || lb.chunks > 1 {
                binds = (fps.iter())
                    .map(|fp| {
                        rec.bind_layers(LayerBindings {
                            fp,
                            counts: counts.unwrap_or(&e.dummy),
                            masks: masks.unwrap_or(&e.dummy),
                            status: &self.bufs.status,
                        })
                    })
                    .collect();
            }
            let vox_words = (kg.len * band.rows * words) as u64;
            let slice_words = (kg.len.div_ceil(LAYER_SLICE) * band.rows * words) as u64;
            for (gi, (lg, &bind)) in self.plan.landmarks.iter().zip(&binds).enumerate() {
                let slot = rec.layer_params(&LayerParams {
                    nx: nx as u32,
                    words: words as u32,
                    rows: band.rows as u32,
                    n_lms: lg.len as u32,
                    lm_base: lg.start as u32,
                    k0: kg.start as u32,
                    kn: kg.len as u32,
                    layers: t as u32,
                    accumulate: (gi > 0) as u32,
                    with_masks: self.set_words,
                    with_counts: counts.is_some() as u32,
                    fp_vec4: nx.is_multiple_of(4) as u32,
                    planes: self.env.planes() as u32,
                    ..Default::default()
                });
                if gi == 0 {
                    let piece = lb.poison_size;
                    if let Some(cb) = counts {
                        rec.fill(&lb.poison, piece, cb, vox_words * 4);
                    }
                    if let Some(mb) = masks {
                        rec.fill(&lb.poison, piece, mb, vox_words * set_bytes);
                    }
                }
                // Sets of one word (fewer than 32 landmarks, no counts):
                // `accumulate_narrow`, the only entry point that writes them.
                let narrow = self.set_words == 1;
                rec.accumulate(bind, slot, slice_words, narrow);
            }
            if let Some(cb) = counts {
                rec.read_back(cb, vox_words * 4, Target::Counts { band, layers: kg });
            }
            if let Some(mb) = masks {
                rec.read_back(
                    mb,
                    vox_words * set_bytes,
                    Target::Masks { band, layers: kg },
                );
            }
        }
    }
}
