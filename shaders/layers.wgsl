// Footprints -> layers on the GPU: the twin of `layers::accumulate`
// (src/layers/mod.rs). One invocation per 4 voxels along j (one u32 word of
// four u8 counts) of one layer, looping over the landmarks of a group:
// count (saturating at 255) and, with at most 64 landmarks, the set as a
// vec2<u32> (lo, hi) = one little-endian u64 per voxel. Keep in sync.
//
// A chunk covers layers k0 .. k0 + kn of the rows of one band; landmarks come
// in groups (one dispatch per group), the first group writing, the later
// ones adding to what is there.

// Keep in sync with `LayerParams` in src/gpu/mod.rs.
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

// Status words (keep in sync with STATUS_* in src/gpu/mod.rs).
const ST_MASK_BIT_OUT_OF_RANGE: u32 = 4u;

@group(0) @binding(0) var<uniform> params: LayerParams;
// (landmark of the group, row of the band, nx): packed (k_lo << 16) | n.
@group(0) @binding(1) var<storage, read> fp: array<u32>;
// (layer of the chunk, row of the band, words).
@group(0) @binding(2) var<storage, read_write> counts: array<u32>;
// (layer of the chunk, row of the band, nx).
@group(0) @binding(3) var<storage, read_write> masks: array<vec2<u32>>;
@group(0) @binding(4) var<storage, read_write> status: array<atomic<u32>>;

@compute @workgroup_size(64)
fn accumulate(@builtin(global_invocation_id) gid: vec3<u32>,
              @builtin(num_workgroups) nwg: vec3<u32>) {
    let per_layer = params.rows * params.words;
    let total = params.kn * per_layer;
    let t = params.layers;
    let nx = params.nx;
    for (var idx = gid.x; idx < total; idx = idx + nwg.x * 64u) {
        let kl = idx / per_layer;
        let rest = idx % per_layer;
        let il = rest / params.words;
        let w = rest % params.words;
        let k = params.k0 + kl;
        var c: array<u32, 4>;
        var m: array<vec2<u32>, 4>;
        let mbase = (kl * params.rows + il) * nx + w * 4u;
        if (params.accumulate != 0u) {
            let word = counts[idx];
            for (var q = 0u; q < 4u; q = q + 1u) {
                c[q] = (word >> (8u * q)) & 0xffu;
                if (params.with_masks != 0u && w * 4u + q < nx) {
                    m[q] = masks[mbase + q];
                }
            }
        }
        for (var b = 0u; b < params.n_lms; b = b + 1u) {
            let fbase = (b * params.rows + il) * nx + w * 4u;
            let bit = params.lm_base + b;
            for (var q = 0u; q < 4u; q = q + 1u) {
                if (w * 4u + q >= nx) {
                    break;
                }
                let f = fp[fbase + q];
                let n = f & 0xffffu;
                let k_lo = f >> 16u;
                // Layer k is covered when (k - k_lo) mod T < n.
                if ((k + t - k_lo) % t < n) {
                    c[q] = min(c[q] + 1u, 255u);
                    if (params.with_masks != 0u) {
                        if (bit < 32u) {
                            m[q].x = m[q].x | (1u << bit);
                        } else if (bit < 64u) {
                            m[q].y = m[q].y | (1u << (bit - 32u));
                        } else {
                            atomicOr(&status[0], ST_MASK_BIT_OUT_OF_RANGE);
                        }
                    }
                }
            }
        }
        counts[idx] = c[0] | (c[1] << 8u) | (c[2] << 16u) | (c[3] << 24u);
        if (params.with_masks != 0u) {
            for (var q = 0u; q < 4u; q = q + 1u) {
                if (w * 4u + q < nx) {
                    masks[mbase + q] = m[q];
                }
            }
        }
        atomicAdd(&status[2], 1u);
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
            counts[idx] = 0xffffffffu;
        }
        if (params.with_masks != 0u && idx < vox) {
            masks[idx] = vec2<u32>(0xffffffffu, 0xffffffffu);
        }
    }
}
