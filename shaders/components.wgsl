// Connected components of the localizable voxels on the GPU: the twin of
// `measures::label_at_least` (src/measures/components.rs) for what the
// optimiser reads of it: the number of components, those of at least
// `min_voxels` voxels, and the voxels in all. 6-connectivity, theta wraps
// (layer 0 touches layer T - 1), layout (T, ny, nx), voxel v = k * cells +
// i * nx + j.
//
// Union-find on one label per voxel with atomics (Playne and Hawick, "A New
// Algorithm for Parallel Connected-Component Labelling on GPUs", IEEE TPDS
// 29(6), 2018): a label always points to a smaller or equal voxel index, a
// root points to itself; `unite` hooks the larger root under the smaller
// one with atomicMin and retries from what it finds when another
// invocation got there first, so no link is ever lost. Four passes, one
// dispatch each, in order: `init`, `merge`, `compress` (every label to its
// root, the root's size counted), `tally` (the three totals).

// Keep in sync with `ComponentParams` in src/gpu/components.rs.
struct ComponentParams {
    nx: u32,
    ny: u32,
    layers: u32,
    voxels: u32,
    l: u32,
    min_voxels: u32,
    _pad0: u32,
    _pad1: u32,
}

// Outside every component (NO_COMPONENT in src/measures/components.rs).
const NONE: u32 = 0xffffffffu;

@group(0) @binding(0) var<uniform> params: ComponentParams;
// Counts, four u8 a word (voxel v is byte v % 4 of word v / 4).
@group(0) @binding(1) var<storage, read> counts: array<u32>;
@group(0) @binding(2) var<storage, read_write> labels: array<atomic<u32>>;
// Voxels of each root (indexed by the root's voxel).
@group(0) @binding(3) var<storage, read_write> sizes: array<atomic<u32>>;
// Components, components of at least min_voxels, voxels in components.
@group(0) @binding(4) var<storage, read_write> totals: array<atomic<u32>>;

fn count_at(v: u32) -> u32 {
    return (counts[v / 4u] >> (8u * (v % 4u))) & 0xffu;
}

fn find(x0: u32) -> u32 {
    var x = x0;
    var p = atomicLoad(&labels[x]);
    while (p != x) {
        x = p;
        p = atomicLoad(&labels[x]);
    }
    return x;
}

fn unite(a0: u32, b0: u32) {
    var a = a0;
    var b = b0;
    loop {
        a = find(a);
        b = find(b);
        if (a == b) {
            return;
        }
        if (a < b) {
            let old = atomicMin(&labels[b], a);
            if (old == b) {
                return;
            }
            b = old;
        } else {
            let old = atomicMin(&labels[a], b);
            if (old == a) {
                return;
            }
            a = old;
        }
    }
}

@compute @workgroup_size(64)
fn init(@builtin(global_invocation_id) gid: vec3<u32>,
        @builtin(num_workgroups) nwg: vec3<u32>) {
    for (var v = gid.x; v < params.voxels; v = v + nwg.x * 64u) {
        // Labels, sizes and the counts agree: a voxel is localizable
        // exactly when its count reaches l, so the later passes read the
        // plain counts to skip the others (on lavapipe every atomic access
        // is a scalar operation) and only roots' sizes are ever read.
        let inside = count_at(v) >= params.l;
        atomicStore(&labels[v], select(NONE, v, inside));
        if (inside) {
            atomicStore(&sizes[v], 0u);
        }
    }
    if (gid.x < 3u) {
        atomicStore(&totals[gid.x], 0u);
    }
}

@compute @workgroup_size(64)
fn merge(@builtin(global_invocation_id) gid: vec3<u32>,
         @builtin(num_workgroups) nwg: vec3<u32>) {
    let nx = params.nx;
    let cells = params.nx * params.ny;
    let l = params.l;
    for (var v = gid.x; v < params.voxels; v = v + nwg.x * 64u) {
        if (count_at(v) < l) {
            continue;
        }
        let k = v / cells;
        let c = v - k * cells;
        let i = c / nx;
        let j = c - i * nx;
        if (j > 0u && count_at(v - 1u) >= l) {
            unite(v, v - 1u);
        }
        if (i > 0u && count_at(v - nx) >= l) {
            unite(v, v - nx);
        }
        if (params.layers > 1u) {
            var w = v - cells;
            if (k == 0u) {
                w = v + (params.layers - 1u) * cells;
            }
            if (count_at(w) >= l) {
                unite(v, w);
            }
        }
    }
}

@compute @workgroup_size(64)
fn compress(@builtin(global_invocation_id) gid: vec3<u32>,
            @builtin(num_workgroups) nwg: vec3<u32>) {
    for (var v = gid.x; v < params.voxels; v = v + nwg.x * 64u) {
        if (count_at(v) < params.l) {
            continue;
        }
        let r = find(v);
        atomicStore(&labels[v], r);
        atomicAdd(&sizes[r], 1u);
    }
}

@compute @workgroup_size(64)
fn tally(@builtin(global_invocation_id) gid: vec3<u32>,
         @builtin(num_workgroups) nwg: vec3<u32>) {
    for (var v = gid.x; v < params.voxels; v = v + nwg.x * 64u) {
        if (count_at(v) < params.l || atomicLoad(&labels[v]) != v) {
            continue;
        }
        let s = atomicLoad(&sizes[v]);
        atomicAdd(&totals[0], 1u);
        if (s >= params.min_voxels) {
            atomicAdd(&totals[1], 1u);
        }
        atomicAdd(&totals[2], s);
    }
}
