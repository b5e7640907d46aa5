// Footprints -> layers on the GPU: the twin of `layers::accumulate`
// (src/layers/mod.rs). One invocation per 4 voxels along j (one u32 word of
// four u8 counts) of one layer, looping over the landmarks of a group:
// count (saturating at 255) and, with at most 64 landmarks
// (MAX_MASK_LANDMARKS), the set as a vec2<u32> (lo, hi) = one little-endian
// u64 per voxel. Keep in sync; the footprint words are decoded as
// `LayerRange` (src/visibility/mod.rs) does, by the helpers of the same
// names.
//
// A chunk covers layers k0 .. k0 + kn of the rows of one band; landmarks come
// in groups (one dispatch per group), the first group writing, the later
// ones adding to what is there.

// Keep in sync with `LayerParams` in src/gpu/uniforms.rs.
struct LayerParams {
    nx: u32,
    // Count words per row: ceil(nx / 4).
    words: u32,
    rows: u32,
    n_lms: u32,
    // Bit of the group's first landmark in the sets.
    lm_base: u32,
    k0: u32,
    kn: u32,
    layers: u32,
    accumulate: u32,
    with_masks: u32,
    _pad0: u32,
    _pad1: u32,
}

// Status words (keep in sync with STATUS_* in src/gpu/uniforms.rs).
const ST_MASK_BIT_OUT_OF_RANGE: u32 = 4u;
// What an output word holds before it is written (POISON in
// src/gpu/uniforms.rs).
const POISON: u32 = 0xffffffffu;
// Bits of a landmark set: scene::MAX_MASK_LANDMARKS.
const MAX_MASK_LANDMARKS: u32 = 64u;

@group(0) @binding(0) var<uniform> params: LayerParams;
// (landmark of the group, row of the band, nx): packed (k_lo << 16) | n.
@group(0) @binding(1) var<storage, read> fp: array<u32>;
// (layer of the chunk, row of the band, words).
@group(0) @binding(2) var<storage, read_write> counts: array<u32>;
// (layer of the chunk, row of the band, nx).
@group(0) @binding(3) var<storage, read_write> masks: array<vec2<u32>>;
@group(0) @binding(4) var<storage, read_write> status: array<atomic<u32>>;

// LayerRange::k_lo and LayerRange::len of four footprint words.
fn layer_range_k_lo(w: vec4<u32>) -> vec4<u32> {
    return w >> vec4<u32>(16u);
}

fn layer_range_len(w: vec4<u32>) -> vec4<u32> {
    return w & vec4<u32>(0xffffu);
}

// LayerRange::contains: layer k (< t) is in each word's range, i.e.
// (k - k_lo) mod t < len. k, k_lo < t, so one conditional subtraction is the
// modulo (an integer division per test would dominate on CPU adapters).
fn layer_range_contains(w: vec4<u32>, k: u32, t: u32) -> vec4<bool> {
    let tv = vec4<u32>(t);
    var d = vec4<u32>(k + t) - layer_range_k_lo(w);
    d = select(d, d - tv, d >= tv);
    return d < layer_range_len(w);
}

// Layer words this workgroup completed: summed here, added to status[2]
// once per workgroup (one global atomic per invocation would serialise
// on CPU adapters).
var<workgroup> wg_done: atomic<u32>;

@compute @workgroup_size(64)
fn accumulate(@builtin(global_invocation_id) gid: vec3<u32>,
              @builtin(local_invocation_index) lid: u32,
              @builtin(num_workgroups) nwg: vec3<u32>) {
    var done = 0u;
    let per_layer = params.rows * params.words;
    let total = params.kn * per_layer;
    let t = params.layers;
    let nx = params.nx;
    let masks_on = params.with_masks != 0u;
    for (var idx = gid.x; idx < total; idx = idx + nwg.x * 64u) {
        let kl = idx / per_layer;
        let rest = idx - kl * per_layer;
        let il = rest / params.words;
        let w = rest - il * params.words;
        let k = params.k0 + kl;
        // The four voxels j = 4w .. 4w + 3 as vector lanes (no private
        // arrays: dynamic indexing into them is slow on CPU adapters).
        let j = vec4<u32>(w * 4u) + vec4<u32>(0u, 1u, 2u, 3u);
        let valid = j < vec4<u32>(nx);
        let jc = min(j, vec4<u32>(nx - 1u));
        var c = vec4<u32>(0u);
        var mlo = vec4<u32>(0u);
        var mhi = vec4<u32>(0u);
        let mbase = (kl * params.rows + il) * nx;
        if (params.accumulate != 0u) {
            let word = counts[idx];
            c = (vec4<u32>(word) >> vec4<u32>(0u, 8u, 16u, 24u)) & vec4<u32>(0xffu);
            if (masks_on) {
                let m0 = masks[mbase + jc.x];
                let m1 = masks[mbase + jc.y];
                let m2 = masks[mbase + jc.z];
                let m3 = masks[mbase + jc.w];
                mlo = vec4<u32>(m0.x, m1.x, m2.x, m3.x);
                mhi = vec4<u32>(m0.y, m1.y, m2.y, m3.y);
            }
        }
        for (var b = 0u; b < params.n_lms; b = b + 1u) {
            let fbase = (b * params.rows + il) * nx;
            let f = vec4<u32>(fp[fbase + jc.x], fp[fbase + jc.y], fp[fbase + jc.z],
                fp[fbase + jc.w]);
            let hit = layer_range_contains(f, k, t) & valid;
            c = select(c, min(c + vec4<u32>(1u), vec4<u32>(255u)), hit);
            if (masks_on) {
                let bit = params.lm_base + b;
                if (bit < 32u) {
                    mlo = select(mlo, mlo | vec4<u32>(1u << bit), hit);
                } else if (bit < MAX_MASK_LANDMARKS) {
                    mhi = select(mhi, mhi | vec4<u32>(1u << (bit - 32u)), hit);
                } else if (any(hit)) {
                    atomicOr(&status[0], ST_MASK_BIT_OUT_OF_RANGE);
                }
            }
        }
        counts[idx] = c.x | (c.y << 8u) | (c.z << 16u) | (c.w << 24u);
        if (masks_on) {
            masks[mbase + j.x] = vec2<u32>(mlo.x, mhi.x);
            if (valid.y) {
                masks[mbase + j.y] = vec2<u32>(mlo.y, mhi.y);
            }
            if (valid.z) {
                masks[mbase + j.z] = vec2<u32>(mlo.z, mhi.z);
            }
            if (valid.w) {
                masks[mbase + j.w] = vec2<u32>(mlo.w, mhi.w);
            }
        }
        done = done + 1u;
    }
    atomicAdd(&wg_done, done);
    workgroupBarrier();
    if (lid == 0u) {
        atomicAdd(&status[2], atomicLoad(&wg_done));
    }
}

// Fills the chunk's counts (and sets) with the poison value.
@compute @workgroup_size(64)
fn poison(@builtin(global_invocation_id) gid: vec3<u32>,
          @builtin(num_workgroups) nwg: vec3<u32>) {
    let words = params.kn * params.rows * params.words;
    let vox = params.kn * params.rows * params.nx;
    let total = max(words, select(0u, vox, params.with_masks != 0u));
    for (var idx = gid.x; idx < total; idx = idx + nwg.x * 64u) {
        if (idx < words) {
            counts[idx] = POISON;
        }
        if (params.with_masks != 0u && idx < vox) {
            masks[idx] = vec2<u32>(POISON, POISON);
        }
    }
}
