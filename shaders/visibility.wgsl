// Per-landmark visibility on the GPU: the twin of src/visibility/mod.rs
// (`shadow_spans`, `shadow_polygon`, `clip_half_plane`, `footprint`,
// `cell_footprint_with`) and of src/grid/mod.rs (`convex_row_span`,
// `span_to_cells`, `rows_between`): same stages, same names, same loop
// shapes, so that the two read side by side. Keep them in sync.
//
// One dispatch chain per (row band, landmark group):
//   poison         every footprint word of the chunk := 0xffffffff
//   shadow_spans   one invocation per (landmark, edge): the clipped shadow
//                  polygon of the edge, rasterised row by row into an i32
//                  difference array with atomicAdd (stage A); for a finite
//                  range only shadows and cells within the landmark's reach
//                  (`reach_window`)
//   footprint      one invocation per (landmark, row): running sum along the
//                  row, then per free, unshadowed cell the range / field of
//                  view / free-cone test (`cell_footprint_with`, the corner
//                  directions shared along the row), writing the packed
//                  word (k_lo << 16) | n (`layer_range_new`, stage B)
//
// By default the shadows and the exact contacts come from the host instead
// of stage A (`sight_words` > 0, src/visibility/sight.rs): two bits per cell,
// shadowed and in the free cone, decided in f64 with exact predicates as the
// CPU path decides them, so that the line of sight is the CPU's. Stage A
// remains for `GpuEngine::with_device_shadows` (the f32 shadows, which lose
// the cells along walls).
//
// Everything is done in the landmark's frame, in cell units, in f32:
// a landmark's cell position is passed as an integer part plus a two-float
// fraction (hi + lo), so a cell corner relative to B is
// ((j - bi) - hi) - lo: an exact integer, then roundings relative to the
// result only. Edge endpoints come as (P - B) / h, computed in f64 on the CPU
// and rounded once. Every inequality is tightened by the margins of
// `Margins::gpu` (delta, angle, range), which exceed the f32 error by a wide
// factor (see src/gpu/mod.rs, Margins), so a voxel may be lost here, never
// gained.
//
// Not mirrored in f32: the CPU's exact contact tests
// (`Margins::exact_contact`, src/visibility/contact.rs), which need exact
// orientation predicates on f64 scene points; the host's sight bits carry
// their results. With stage A's shadows a cell that touches a wall stays
// inside that wall's inflated shadow and is lost (conservative).
// tests/all/gpu.rs brackets this path with the CPU runs.

// Keep in sync with `VisParams` in src/gpu/uniforms.rs.
struct VisParams {
    nx: u32,
    ny: u32,
    // First row of the band (absolute) and its number of rows.
    row0: u32,
    rows: u32,
    // Landmarks in this group and boundary edges of the scene.
    n_lms: u32,
    n_edges: u32,
    layers: u32,
    // u32 words per row of the free-cell bit mask, and the first row the
    // bound free page starts at.
    free_words: u32,
    free_row0: u32,
    // The farthest sensor's range (1 when finite; r^2 (1 - range_rel),
    // r + 3 delta): the stages use each landmark's own (`Landmark.has_range`,
    // `range2`, `reach`), which the marker may shorten.
    has_range: u32,
    // Sensors (src/visibility/sensors.rs): 1 is the one of `[sensor]`,
    // whose word is computed as it always was; more fill `heads` and each
    // footprint entry writes the plane `Landmark.plane` of their union.
    n_heads: u32,
    // Words per row of the host's sight bits (src/visibility/sight.rs),
    // bound in place of the difference arrays; 0: the shadows of stage A.
    sight_words: u32,
    // Margins::gpu: delta in cells, angle in radians.
    delta: f32,
    angle: f32,
    // r^2 (1 - range_rel) in cells^2, computed in f64.
    range2: f32,
    // Layer width in radians, and (alpha - step) / 2.
    step: f32,
    half_fov: f32,
    // r + 3 delta in cells (computed in f64), when the range is finite.
    reach: f32,
    // 1: some sensor is mounted off the robot's centre; each entry writes
    // its sensor's own words unmerged (the host's offset pass,
    // src/visibility/offset.rs, merges them after).
    unmerged: u32,
    _pad4: f32,
    // Per sensor: (yaw, (alpha - step) / 2, 1 for a full turn, _), radians.
    heads: array<vec4<f32>, 8>,
}

// Keep in sync with `GpuLandmark` in src/gpu/uniforms.rs.
struct Landmark {
    // floor of the cell position, and the fraction as hi + lo.
    cell_int: vec2<i32>,
    frac_hi: vec2<f32>,
    frac_lo: vec2<f32>,
    cone_start: f32,
    cone_width: f32,
    has_cone: u32,
    excluded0: u32,
    excluded1: u32,
    // The landmark's own range (the sensor's or its marker's, the smaller):
    // 1 when finite, r^2 (1 - range_rel), and r + 3 delta in cells (f64):
    // the half-width of the box around it beyond which no cell passes the
    // range test (`Reach` in src/visibility/mod.rs).
    has_range: u32,
    range2: f32,
    reach: f32,
    // Its marker (src/visibility/marker.rs): min_range^2 (1 + range_rel),
    // and the cone of directions from B, start .. start + width.
    min2: f32,
    has_marker_cone: u32,
    marker_start: f32,
    marker_width: f32,
    // The plane of the footprint this entry writes (one entry per landmark
    // and sensor when there are several), and bit h set when sensor h's
    // range (or the marker's, the smaller) is finite.
    plane: u32,
    head_has_range: u32,
    // Per sensor h: the nearer of its range and the marker's, squared,
    // r^2 (1 - range_rel); and the farther of their nearest distances,
    // squared, min^2 (1 + range_rel), cells^2, computed in f64.
    head_range2: array<f32, 8>,
    head_min2: array<f32, 8>,
}

// Status words (keep in sync with STATUS_* in src/gpu/uniforms.rs):
// [0] error bits, [1] footprint rows completed, [2] layer words completed.
const ST_POLY_OVERFLOW: u32 = 1u;
const ST_DIFF_OUT_OF_RANGE: u32 = 2u;
// What an output word holds before it is written (POISON in
// src/gpu/uniforms.rs).
const POISON: u32 = 0xffffffffu;

const PI: f32 = 3.14159265358979;
const TAU: f32 = 6.28318530717959;
const HALF_PI: f32 = 1.57079632679490;
const QUARTER_PI: f32 = 0.78539816339745;
const NO_EDGE: u32 = 0xffffffffu;
// Below this sine of (angle P B Q - pi), B counts as on the edge when
// orienting its shadow: f32 cross products of the (relatively exact) edge
// vectors carry ~1e-7 relative error (FLAT_SIN_CPU is the f64 twin).
const FLAT_SIN: f32 = 1e-5;
const BIG: f32 = 3.0e38;
// Vertices a clipped shadow can have: the box's 4 plus one per half-plane,
// with room to spare (more flags ST_POLY_OVERFLOW).
const MAX_POLY: u32 = 10u;
// Cephes `atanf` coefficients, highest degree first, and tan(pi / 8): the
// values of ATAN_P and TAN_PI_8 in src/gpu/atan2.rs (a test there compares
// them as naga parses them).
const ATAN_P3: f32 = 8.05374449538e-2;
const ATAN_P2: f32 = -1.38776856032e-1;
const ATAN_P1: f32 = 1.99777106478e-1;
const ATAN_P0: f32 = -3.33329491539e-1;
const TAN_PI_8: f32 = 0.41421356237;

// A convex polygon (the CPU's Vec<DVec2>): vertices v[0 .. n].
struct Polygon {
    v: array<vec2<f32>, MAX_POLY>,
    n: u32,
}

@group(0) @binding(0) var<uniform> params: VisParams;
@group(0) @binding(1) var<storage, read> landmarks: array<Landmark>;
// Per (landmark of the group, edge): (P - B) / h and (Q - B) / h.
@group(0) @binding(2) var<storage, read> edges: array<vec4<f32>>;
// Free-cell bits of the rows of this page: bit j % 32 of word
// (i - free_row0) * free_words + j / 32.
@group(0) @binding(3) var<storage, read> free_bits: array<u32>;
// (landmark of the group, row of the band, nx + 1).
@group(0) @binding(4) var<storage, read_write> diff: array<atomic<i32>>;
// (landmark of the group, row of the band, nx).
@group(0) @binding(5) var<storage, read_write> fp: array<u32>;
@group(0) @binding(6) var<storage, read_write> status: array<atomic<u32>>;

// atan(x) for |x| <= tan(pi / 8): the Cephes `atanf` polynomial
// (S. L. Moshier), relative error below 2e-7 on that interval.
fn atan_kernel(x: f32) -> f32 {
    let z = x * x;
    return (((ATAN_P3 * z + ATAN_P2) * z + ATAN_P1) * z + ATAN_P0) * z * x + x;
}

// atan2 without WGSL's built-in (whose specified accuracy is only 4096 ULP).
// Reduction: t = min / max in [0, 1]; above tan(pi / 8),
// atan t = pi / 4 + atan((t - 1) / (t + 1)); then octant symmetries.
// Error bound: kernel 2e-7 rad, the divisions and the constants add a few
// 1e-7; below 1e-6 rad overall (checked against f64 by tests/gpu.rs on the
// device, entry point `atan2_probe`, and by a Rust f32 replica,
// `atan2p_f32` in src/gpu/atan2.rs). Margins::gpu's angle margin is 1e-5 rad.
fn atan2p(y: f32, x: f32) -> f32 {
    let ax = abs(x);
    let ay = abs(y);
    let mx = max(ax, ay);
    if (mx == 0.0) {
        return 0.0;
    }
    let t = min(ax, ay) / mx;
    var a: f32;
    if (t > TAN_PI_8) {
        a = QUARTER_PI + atan_kernel((t - 1.0) / (t + 1.0));
    } else {
        a = atan_kernel(t);
    }
    if (ay > ax) {
        a = HALF_PI - a;
    }
    if (x < 0.0) {
        a = PI - a;
    }
    if (y < 0.0) {
        a = -a;
    }
    return a;
}

fn wrap_pi(a: f32) -> f32 {
    var r = a;
    if (r > PI) {
        r = r - TAU;
    }
    if (r <= -PI) {
        r = r + TAU;
    }
    return r;
}

fn rem_tau(a: f32) -> f32 {
    return a - TAU * floor(a / TAU);
}

fn normalize_or_zero(v: vec2<f32>) -> vec2<f32> {
    let l = length(v);
    if (l > 0.0) {
        return v / l;
    }
    return vec2<f32>(0.0, 0.0);
}

// Coordinate, relative to the landmark, of integer grid line `c` along one
// axis: ((c - bi) - hi) - lo.
fn rel_coord(c: i32, bi: i32, hi: f32, lo: f32) -> f32 {
    return (f32(c - bi) - hi) - lo;
}

// Column range [j0, j1] of closed cells meeting [lo - delta, hi + delta],
// given relative u and the landmark's column split (bi, frac); clamped.
fn span_to_cells(lo: f32, hi: f32, delta: f32, bi: i32, frac: f32, n: i32) -> vec2<i32> {
    let j0 = max(i32(ceil(lo + frac - delta)) - 1 + bi, 0);
    let j1 = min(i32(floor(hi + frac + delta)) + bi, n - 1);
    return vec2<i32>(j0, j1);
}

// Rows [i0, i1] whose closed strip [i, i + 1] meets [lo - delta, hi + delta],
// lo and hi relative to the landmark; empty when i0 > i1.
fn rows_between(lo: f32, hi: f32, delta: f32, lm: Landmark, ny: i32) -> vec2<i32> {
    return span_to_cells(lo, hi, delta, lm.cell_int.y, lm.frac_hi.y + lm.frac_lo.y, ny);
}

// The footprint word of layers k_lo .. k_lo + len (mod T): LayerRange::new
// in src/visibility/mod.rs.
fn layer_range_new(k_lo: u32, len: u32) -> u32 {
    return (k_lo << 16u) | len;
}

// Sutherland-Hodgman: the part of convex `poly` where n . X >= d. A result
// beyond MAX_POLY vertices flags ST_POLY_OVERFLOW and keeps the first ones.
fn clip_half_plane(poly_in: Polygon, n: vec2<f32>, d: f32) -> Polygon {
    var poly = poly_in;
    var out: Polygon;
    var no = 0u;
    for (var k = 0u; k < poly.n; k = k + 1u) {
        let a = poly.v[k];
        let b = poly.v[(k + 1u) % poly.n];
        let da = dot(n, a) - d;
        let db = dot(n, b) - d;
        if (da >= 0.0) {
            if (no < MAX_POLY) {
                out.v[no] = a;
            }
            no = no + 1u;
        }
        if ((da >= 0.0) != (db >= 0.0)) {
            let t = da / (da - db);
            if (no < MAX_POLY) {
                out.v[no] = a + (b - a) * t;
            }
            no = no + 1u;
        }
    }
    if (no > MAX_POLY) {
        atomicOr(&status[0], ST_POLY_OVERFLOW);
        no = MAX_POLY;
    }
    out.n = no;
    return out;
}

// The shadow of the edge pq = ((P - B) / h, (Q - B) / h) seen from the
// landmark, as a convex polygon in its frame (cell units), clipped to the
// grid's box plus one cell (and, for a finite range, to [-reach, reach]^2)
// and inflated by delta; n = 0 when the clip is empty.
fn shadow_polygon(lm: Landmark, pq: vec4<f32>, delta: f32) -> Polygon {
    var p = pq.xy;
    var q = pq.zw;
    // B within rounding of the edge keeps (a, b), since W is to the left of
    // a -> b.
    let cr = p.x * q.y - p.y * q.x;
    let flat = abs(cr) <= FLAT_SIN * length(p) * length(q) && dot(p, q) < 0.0;
    if (!flat && cr < 0.0) {
        let s = p;
        p = q;
        q = s;
    }
    let ph = normalize_or_zero(p);
    let qh = normalize_or_zero(q);
    // Constraints n . X >= d.
    var pn: array<vec2<f32>, 4>;
    var pd: array<f32, 4>;
    var np = 0u;
    pn[np] = vec2<f32>(-ph.y, ph.x);
    pd[np] = -delta;
    np = np + 1u;
    pn[np] = vec2<f32>(qh.y, -qh.x);
    pd[np] = -delta;
    np = np + 1u;
    let ev = q - p;
    if (length(ev) > 0.0) {
        let eh = ev / length(ev);
        let n3 = vec2<f32>(eh.y, -eh.x);
        pn[np] = n3;
        pd[np] = dot(n3, p) - delta;
        np = np + 1u;
    }
    let m = ph + qh;
    if (length(m) > 0.1) {
        let mh = m / length(m);
        pn[np] = mh;
        pd[np] = min(dot(mh, p), dot(mh, q)) - delta;
        np = np + 1u;
    }
    // The grid's box plus one cell, relative to B.
    let nx = i32(params.nx);
    var bx0 = rel_coord(-1, lm.cell_int.x, lm.frac_hi.x, lm.frac_lo.x);
    var bx1 = rel_coord(nx + 1, lm.cell_int.x, lm.frac_hi.x, lm.frac_lo.x);
    var by0 = rel_coord(-1, lm.cell_int.y, lm.frac_hi.y, lm.frac_lo.y);
    var by1 = rel_coord(i32(params.ny) + 1, lm.cell_int.y, lm.frac_hi.y, lm.frac_lo.y);
    if (lm.has_range != 0u) {
        let r = lm.reach;
        bx0 = max(bx0, -r);
        bx1 = min(bx1, r);
        by0 = max(by0, -r);
        by1 = min(by1, r);
    }
    var poly: Polygon;
    poly.n = 4u;
    poly.v[0] = vec2<f32>(bx0, by0);
    poly.v[1] = vec2<f32>(bx1, by0);
    poly.v[2] = vec2<f32>(bx1, by1);
    poly.v[3] = vec2<f32>(bx0, by1);
    for (var c = 0u; c < np; c = c + 1u) {
        poly = clip_half_plane(poly, pn[c], pd[c]);
        if (poly.n == 0u) {
            break;
        }
    }
    return poly;
}

// The cells that may count the landmark, (i0, i1, j0, j1) inclusive: those
// within delta of the box [-reach, reach]^2 around it (`Reach::new` in
// src/visibility/mod.rs, whose comment has the argument), or the whole grid
// for an infinite range.
fn reach_window(lm: Landmark) -> vec4<i32> {
    let nx = i32(params.nx);
    let ny = i32(params.ny);
    if (lm.has_range == 0u) {
        return vec4<i32>(0, ny - 1, 0, nx - 1);
    }
    let r = lm.reach;
    let rows = rows_between(-r, r, params.delta, lm, ny);
    let cols = span_to_cells(-r, r, params.delta, lm.cell_int.x, lm.frac_hi.x + lm.frac_lo.x, nx);
    return vec4<i32>(rows.x, rows.y, cols.x, cols.y);
}

// Distance from B (the origin of the landmark's frame) to the convex polygon
// `poly`; 0 when B lies in it.
fn distance_from_landmark(poly_in: Polygon) -> f32 {
    var poly = poly_in;
    var pos = true;
    var neg = true;
    for (var k = 0u; k < poly.n; k = k + 1u) {
        let a = poly.v[k];
        let b = poly.v[(k + 1u) % poly.n];
        let c = a.x * b.y - a.y * b.x;
        pos = pos && c >= 0.0;
        neg = neg && c <= 0.0;
    }
    if (pos || neg) {
        return 0.0;
    }
    var best = BIG;
    for (var k = 0u; k < poly.n; k = k + 1u) {
        let a = poly.v[k];
        let d = poly.v[(k + 1u) % poly.n] - a;
        let l2 = dot(d, d);
        var t = 0.0;
        if (l2 > 0.0) {
            t = clamp(-dot(a, d) / l2, 0.0, 1.0);
        }
        best = min(best, length(a + d * t));
    }
    return best;
}

// [lo, hi] of u over the part of convex `poly` in the strip v0 <= v <= v1;
// lo > hi when they do not meet.
fn convex_row_span(poly_in: Polygon, v0: f32, v1: f32) -> vec2<f32> {
    var poly = poly_in;
    var lo = BIG;
    var hi = -BIG;
    for (var k = 0u; k < poly.n; k = k + 1u) {
        let a = poly.v[k];
        let b = poly.v[(k + 1u) % poly.n];
        // Clip segment a-b to the strip.
        var t0 = 0.0;
        var t1 = 1.0;
        let dv = b.y - a.y;
        if (dv == 0.0) {
            if (a.y < v0 || a.y > v1) {
                continue;
            }
        } else {
            let ta = (v0 - a.y) / dv;
            let tb = (v1 - a.y) / dv;
            t0 = max(t0, min(ta, tb));
            t1 = min(t1, max(ta, tb));
            if (t0 > t1) {
                continue;
            }
        }
        let ua = a.x + (b.x - a.x) * t0;
        let ub = a.x + (b.x - a.x) * t1;
        lo = min(lo, min(ua, ub));
        hi = max(hi, max(ua, ub));
    }
    return vec2<f32>(lo, hi);
}

// Stage A: the shadow of one edge seen from one landmark, rasterised.
@compute @workgroup_size(64)
fn shadow_spans(@builtin(global_invocation_id) gid: vec3<u32>,
                @builtin(num_workgroups) nwg: vec3<u32>) {
    let total = params.n_lms * params.n_edges;
    let stride_inv = nwg.x * 64u;
    let nx = i32(params.nx);
    let delta = params.delta;
    let stride = params.nx + 1u;
    let diff_len = params.n_lms * params.rows * stride;
    for (var idx = gid.x; idx < total; idx = idx + stride_inv) {
        let l = idx / params.n_edges;
        let e = idx % params.n_edges;
        let lm = landmarks[l];
        if (e == lm.excluded0 || e == lm.excluded1) {
            continue;
        }
        var poly = shadow_polygon(lm, edges[idx], delta);
        if (poly.n == 0u) {
            continue;
        }
        // A shadow beyond reach marks no cell within range (`Reach`).
        if (lm.has_range != 0u && distance_from_landmark(poly) > lm.reach) {
            continue;
        }
        let win = reach_window(lm);
        var vmin = BIG;
        var vmax = -BIG;
        for (var k = 0u; k < poly.n; k = k + 1u) {
            vmin = min(vmin, poly.v[k].y);
            vmax = max(vmax, poly.v[k].y);
        }
        // rows_between, restricted to the band and the reach.
        let rspan = rows_between(vmin, vmax, delta, lm, i32(params.ny));
        let i0 = max(max(rspan.x, i32(params.row0)), win.x);
        let i1 = min(min(rspan.y, i32(params.row0 + params.rows) - 1), win.y);
        for (var i = i0; i <= i1; i = i + 1) {
            let v0 = rel_coord(i, lm.cell_int.y, lm.frac_hi.y, lm.frac_lo.y) - delta;
            let v1 = rel_coord(i + 1, lm.cell_int.y, lm.frac_hi.y, lm.frac_lo.y) + delta;
            let span = convex_row_span(poly, v0, v1);
            let lo = span.x;
            let hi = span.y;
            if (lo > hi) {
                continue;
            }
            var js = span_to_cells(lo, hi, delta, lm.cell_int.x, lm.frac_hi.x + lm.frac_lo.x, nx);
            js = vec2<i32>(max(js.x, win.z), min(js.y, win.w));
            if (js.x <= js.y) {
                let base = (l * params.rows + u32(i) - params.row0) * stride;
                let a0 = base + u32(js.x);
                let a1 = base + u32(js.y) + 1u;
                if (a1 < diff_len) {
                    atomicAdd(&diff[a0], 1);
                    atomicAdd(&diff[a1], -1);
                } else {
                    atomicOr(&status[0], ST_DIFF_OUT_OF_RANGE);
                }
            }
        }
    }
}

// Every point of the cell in the landmark's band (`marker::in_band`): the
// farthest corner within range, the nearest point of the cell inflated by
// delta at least min_range away.
fn in_band(lm: Landmark, rel: array<vec2<f32>, 4>) -> bool {
    return in_band_of(lm.has_range != 0u, lm.range2, lm.min2, rel);
}

// The same for sensor h's own band (`marker::in_head_band`).
fn in_head_band(lm: Landmark, h: u32, rel: array<vec2<f32>, 4>) -> bool {
    let finite = ((lm.head_has_range >> h) & 1u) != 0u;
    return in_band_of(finite, lm.head_range2[h], lm.head_min2[h], rel);
}

// `marker::in_band_of`: range2 and min2 squared, with the margins folded in.
fn in_band_of(finite: bool, range2: f32, min2: f32, rel_in: array<vec2<f32>, 4>) -> bool {
    var rel = rel_in;
    if (finite) {
        var far = 0.0;
        for (var c = 0u; c < 4u; c = c + 1u) {
            far = max(far, dot(rel[c], rel[c]));
        }
        if (far > range2) {
            return false;
        }
    }
    if (min2 > 0.0) {
        let delta = params.delta;
        let lo = min(rel[0], rel[2]);
        let hi = max(rel[0], rel[2]);
        let gx = max(max(lo.x - delta, -hi.x - delta), 0.0);
        let gy = max(max(lo.y - delta, -hi.y - delta), 0.0);
        if (gx * gx + gy * gy < min2) {
            return false;
        }
    }
    return true;
}

// Every direction from B to the cell in the marker's cone, tightened by the
// angle margin (`marker::in_cone`); phi are directions from the cell to B.
fn in_cone(lm: Landmark, phi_min: f32, phi_max: f32) -> bool {
    if (lm.has_marker_cone == 0u) {
        return true;
    }
    let am = params.angle;
    let t0 = rem_tau(phi_min + PI - lm.marker_start);
    return t0 >= am && t0 + (phi_max - phi_min) <= lm.marker_width - am;
}

// Range, marker, field of view and free cone of the cell [u0, u1] x [v0, v1]
// (relative to the landmark, cell units): the packed footprint word. `ang`
// holds the directions from the corners (u0, v0), (u1, v0), (u1, v1),
// (u0, v1) to B (`atan2p`), shared with the neighbouring cells of the row
// as the CPU's `cell_footprint_with` shares them.
fn cell_footprint_with(lm: Landmark, u0: f32, u1: f32, v0: f32, v1: f32, ang: vec4<f32>,
                       in_free_cone: bool) -> u32 {
    let delta = params.delta;
    let am = params.angle;
    if (u0 - delta <= 0.0 && u1 + delta >= 0.0 && v0 - delta <= 0.0 && v1 + delta >= 0.0) {
        return 0u;
    }
    var rel: array<vec2<f32>, 4>;
    rel[0] = vec2<f32>(u0, v0);
    rel[1] = vec2<f32>(u1, v0);
    rel[2] = vec2<f32>(u1, v1);
    rel[3] = vec2<f32>(u0, v1);
    if (!in_band(lm, rel)) {
        return 0u;
    }
    // Directions from the corners to B, unwrapped around corner 0's (B is
    // at least delta outside the cell, so they span less than pi by a
    // margin far above their error).
    let phi_0 = ang.x;
    let d1 = wrap_pi(ang.y - phi_0);
    let d2 = wrap_pi(ang.z - phi_0);
    let d3 = wrap_pi(ang.w - phi_0);
    let dlo = min(min(d1, d2), min(d3, 0.0));
    let dhi = max(max(d1, d2), max(d3, 0.0));
    let phi_min = phi_0 + dlo;
    let phi_max = phi_0 + dhi;
    if (!in_cone(lm, phi_min, phi_max)) {
        return 0u;
    }
    if (lm.has_cone != 0u && !in_free_cone) {
        let t0 = rem_tau(phi_min + PI - lm.cone_start);
        if (t0 < am || t0 + (phi_max - phi_min) > lm.cone_width - am) {
            return 0u;
        }
    }
    if (params.n_heads == 1u) {
        return head_range(0u, phi_min, phi_max);
    }
    // Several sensors: each one's range where its own band holds, merged
    // into disjoint ranges; this entry writes its plane of them.
    var words: array<u32, 8>;
    for (var h = 0u; h < params.n_heads; h = h + 1u) {
        words[h] = 0u;
        if (in_head_band(lm, h, rel)) {
            words[h] = head_range(h, phi_min, phi_max);
        }
    }
    if (params.unmerged != 0u) {
        return words[lm.plane];
    }
    return union_arcs(words, params.n_heads)[lm.plane];
}

// The layers sensor h counts a cell from whose corners the directions to B
// are phi_min ..= phi_max (`HeadGeom::layer_range`): its opening turned by
// its mounting angle (0 for `[sensor]`, an exact subtraction).
fn head_range(h: u32, phi_min: f32, phi_max: f32) -> u32 {
    let t = i32(params.layers);
    // A full turn sees every direction from every heading.
    if (params.heads[h].z != 0.0) {
        return layer_range_new(0u, u32(t));
    }
    let am = params.angle;
    let yaw = params.heads[h].x;
    let half = params.heads[h].y;
    let k_lo = i32(ceil((phi_max - yaw + am - half) / params.step));
    let k_hi = i32(floor((phi_min - yaw - am + half) / params.step));
    if (k_hi < k_lo) {
        return 0u;
    }
    let n = min(k_hi - k_lo + 1, t);
    // k_lo lies in [-3T, 3T]; take the remainder of a non-negative value
    // (GLSL leaves % of negative operands undefined, and the GL backend
    // translates WGSL to GLSL).
    let k0 = u32(k_lo + 4 * t) % u32(t);
    return layer_range_new(k0, u32(n));
}

// The union of the ranges words[0 .. n] as disjoint ranges, ascending by
// first layer, a full circle as 0 .. T, the other slots 0: `union_arcs` in
// src/visibility/sensors.rs, the same steps.
fn union_arcs(words: array<u32, 8>, n: u32) -> array<u32, 8> {
    var w = words;
    let t = params.layers;
    var s: array<u32, 8>;
    var e: array<u32, 8>;
    var out: array<u32, 8>;
    var m = 0u;
    for (var a = 0u; a < n; a = a + 1u) {
        out[a] = 0u;
        let len = w[a] & 0xffffu;
        if (len == 0u) {
            continue;
        }
        if (len >= t) {
            out[0] = layer_range_new(0u, t);
            return out;
        }
        s[m] = w[a] >> 16u;
        e[m] = s[m] + len;
        m = m + 1u;
    }
    for (var a = 1u; a < m; a = a + 1u) {
        var b = a;
        while (b > 0u && s[b - 1u] > s[b]) {
            let ts = s[b - 1u];
            s[b - 1u] = s[b];
            s[b] = ts;
            let te = e[b - 1u];
            e[b - 1u] = e[b];
            e[b] = te;
            b = b - 1u;
        }
    }
    var os: array<u32, 8>;
    var oe: array<u32, 8>;
    var o = 0u;
    for (var a = 0u; a < m; a = a + 1u) {
        if (o > 0u && s[a] <= oe[o - 1u]) {
            oe[o - 1u] = max(oe[o - 1u], e[a]);
        } else {
            os[o] = s[a];
            oe[o] = e[a];
            o = o + 1u;
        }
    }
    var first = 0u;
    while (o - first > 1u && oe[o - 1u] >= os[first] + t) {
        oe[o - 1u] = max(oe[o - 1u], oe[first] + t);
        first = first + 1u;
    }
    if (o > first && oe[o - 1u] - os[o - 1u] >= t) {
        out[0] = layer_range_new(0u, t);
        return out;
    }
    for (var a = first; a < o; a = a + 1u) {
        out[a - first] = layer_range_new(os[a], oe[a] - os[a]);
    }
    return out;
}

// Stage B: one row of one landmark's footprint.
@compute @workgroup_size(64)
fn footprint(@builtin(global_invocation_id) gid: vec3<u32>,
             @builtin(num_workgroups) nwg: vec3<u32>) {
    let total = params.n_lms * params.rows;
    let stride_inv = nwg.x * 64u;
    let nx = params.nx;
    let stride = nx + 1u;
    for (var idx = gid.x; idx < total; idx = idx + stride_inv) {
        let l = idx / params.rows;
        let il = idx % params.rows;
        let i = params.row0 + il;
        let lm = landmarks[l];
        let v0 = rel_coord(i32(i), lm.cell_int.y, lm.frac_hi.y, lm.frac_lo.y);
        let v1 = rel_coord(i32(i) + 1, lm.cell_int.y, lm.frac_hi.y, lm.frac_lo.y);
        let dbase = idx * stride;
        let obase = idx * nx;
        let fbase = (i - params.free_row0) * params.free_words;
        // Cells beyond reach are written 0 unvisited; the spans start
        // inside it, so the running sum starts there.
        let win = reach_window(lm);
        let in_rows = i32(i) >= win.x && i32(i) <= win.y;
        var run = 0;
        // Directions to B from the left corners of cell j: the right
        // corners of cell j - 1, computed once (the window's cells are
        // contiguous along the row), so that each grid point's atan2p is
        // computed once per row, as the CPU computes it once per band.
        var fresh = true;
        var a_bottom = 0.0;
        var a_top = 0.0;
        for (var j = 0u; j < nx; j = j + 1u) {
            var word = 0u;
            if (!in_rows || i32(j) < win.z || i32(j) > win.w) {
                fp[obase + j] = word;
                continue;
            }
            var shadowed: bool;
            var in_cone = false;
            if (params.sight_words != 0u) {
                let bits = sight_bit(idx, j);
                shadowed = (bits & 1u) != 0u;
                in_cone = (bits & 2u) != 0u;
            } else {
                run = run + atomicLoad(&diff[dbase + j]);
                shadowed = run > 0;
            }
            let free = (free_bits[fbase + j / 32u] >> (j % 32u)) & 1u;
            let u0 = rel_coord(i32(j), lm.cell_int.x, lm.frac_hi.x, lm.frac_lo.x);
            let u1 = rel_coord(i32(j) + 1, lm.cell_int.x, lm.frac_hi.x, lm.frac_lo.x);
            if (fresh) {
                a_bottom = atan2p(-v0, -u0);
                a_top = atan2p(-v1, -u0);
                fresh = false;
            }
            let b_right = atan2p(-v0, -u1);
            let t_right = atan2p(-v1, -u1);
            if (!shadowed && free != 0u) {
                let ang = vec4<f32>(a_bottom, b_right, t_right, a_top);
                word = cell_footprint_with(lm, u0, u1, v0, v1, ang, in_cone);
            }
            a_bottom = b_right;
            a_top = t_right;
            fp[obase + j] = word;
        }
        atomicAdd(&status[1], 1u);
    }
}

// The host's two sight bits of cell j in row `idx` (landmark of the group,
// row of the band): bit 0 shadowed, bit 1 in the free cone (SHADOWED,
// IN_FREE_CONE and `sight_bits` in src/visibility/sight.rs).
fn sight_bit(idx: u32, j: u32) -> u32 {
    let w = bitcast<u32>(atomicLoad(&diff[idx * params.sight_words + j / 16u]));
    return (w >> (2u * (j % 16u))) & 3u;
}

// Fills the footprint chunk with the poison value, so that a word nothing
// wrote cannot pass for a real one (checked after readback).
@compute @workgroup_size(64)
fn poison(@builtin(global_invocation_id) gid: vec3<u32>,
          @builtin(num_workgroups) nwg: vec3<u32>) {
    let total = params.n_lms * params.rows * params.nx;
    for (var idx = gid.x; idx < total; idx = idx + nwg.x * 64u) {
        fp[idx] = POISON;
    }
}

// Test probe of `atan2p`: edges[k] = (y, x, _, _) -> fp[k] = bits of atan2p.
@compute @workgroup_size(64)
fn atan2_probe(@builtin(global_invocation_id) gid: vec3<u32>,
               @builtin(num_workgroups) nwg: vec3<u32>) {
    let total = params.n_edges;
    for (var idx = gid.x; idx < total; idx = idx + nwg.x * 64u) {
        let v = edges[idx];
        fp[idx] = bitcast<u32>(atan2p(v.x, v.y));
    }
}
