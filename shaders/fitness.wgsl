// A child's counts from its base's on the GPU: the twin of
// `layers::derive_counts` (src/layers/mod.rs). child = base with each
// footprint that left removed and each that came added, u8 counts wrapping
// as the CPU's `wrapping_add` does. One invocation per count word (four
// voxels, voxel v is byte v % 4 of word v / 4), layout (T, ny, nx), voxel
// v = k * cells + c. The child's components are then counted by the passes
// of components.wgsl on the buffer written here, in the same submission
// (src/gpu/fitness.rs).

// Keep in sync with `DeriveParams` in src/gpu/fitness.rs.
struct DeriveParams {
    cells: u32,
    layers: u32,
    voxels: u32,
    words: u32,
    // This child's changes: changes[first .. first + count].
    first: u32,
    count: u32,
    _pad0: u32,
    _pad1: u32,
}

@group(0) @binding(0) var<uniform> params: DeriveParams;
@group(0) @binding(1) var<storage, read> base: array<u32>;
@group(0) @binding(2) var<storage, read_write> child: array<u32>;
// The batch's distinct footprints, `cells` LayerRange words each.
@group(0) @binding(3) var<storage, read> footprints: array<u32>;
// One word per change: footprint index << 1, | 1 when it left.
@group(0) @binding(4) var<storage, read> changes: array<u32>;

fn layer_range_k_lo(w: vec4<u32>) -> vec4<u32> {
    return w >> vec4<u32>(16u);
}

fn layer_range_len(w: vec4<u32>) -> vec4<u32> {
    return w & vec4<u32>(0xffffu);
}

// LayerRange::contains for four words at four layers k (each < t):
// (k - k_lo) mod t < len, the modulo as one conditional subtraction (k_lo < t).
fn layer_range_contains(w: vec4<u32>, k: vec4<u32>, t: u32) -> vec4<bool> {
    let tv = vec4<u32>(t);
    var d = k + tv - layer_range_k_lo(w);
    d = select(d, d - tv, d >= tv);
    return d < layer_range_len(w);
}

@compute @workgroup_size(64)
fn derive(@builtin(global_invocation_id) gid: vec3<u32>,
          @builtin(num_workgroups) nwg: vec3<u32>) {
    let cells = params.cells;
    let t = params.layers;
    let last = params.voxels - 1u;
    for (var w = gid.x; w < params.words; w = w + nwg.x * 64u) {
        // Layer and cell of the four bytes: one division, then a carry
        // (a word may straddle two layers). Bytes past the last voxel are
        // padding: they read the last voxel's cell and are written 0.
        let v0 = 4u * w;
        var k = vec4<u32>(v0 / cells);
        var c = vec4<u32>(v0 - k.x * cells);
        for (var b = 1u; b < 4u; b = b + 1u) {
            c[b] = c[b - 1u] + 1u;
            k[b] = k[b - 1u];
            if (c[b] == cells) {
                c[b] = 0u;
                k[b] = k[b] + 1u;
            }
        }
        let live = vec4<u32>(v0, v0 + 1u, v0 + 2u, v0 + 3u) <= vec4<u32>(last);
        let cell = select(vec4<u32>(last % cells), c, live);
        let layer = select(vec4<u32>(last / cells), k, live);
        var delta = vec4<u32>(0u);
        for (var i = 0u; i < params.count; i = i + 1u) {
            let ch = changes[params.first + i];
            let off = (ch >> 1u) * cells;
            let f = vec4<u32>(
                footprints[off + cell.x],
                footprints[off + cell.y],
                footprints[off + cell.z],
                footprints[off + cell.w],
            );
            // -1 mod 256 for a footprint that left.
            let step = select(1u, 0xffu, (ch & 1u) == 1u);
            delta = delta + select(vec4<u32>(0u), vec4<u32>(step), layer_range_contains(f, layer, t));
        }
        let bytes = (vec4<u32>(base[w]) >> vec4<u32>(0u, 8u, 16u, 24u)) & vec4<u32>(0xffu);
        let s = select(vec4<u32>(0u), (bytes + delta) & vec4<u32>(0xffu), live);
        child[w] = s.x | (s.y << 8u) | (s.z << 16u) | (s.w << 24u);
    }
}
