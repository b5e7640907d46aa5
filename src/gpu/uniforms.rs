//! The `#[repr(C)]` structs and constants shared with the WGSL of
//! `shaders/`, byte for byte, and the slots that hold one uniform block per
//! dispatch. Owns the layouts only: never decides what a dispatch computes.

use crate::scene::MAX_SENSORS;
use crate::visibility::{Env, LandmarkGeom, Margins};
use bytemuck::{Pod, Zeroable};

/// WGSL of the visibility stages (twin of `src/visibility/mod.rs`).
pub const VISIBILITY_WGSL: &str = include_str!("../../shaders/visibility.wgsl");
/// WGSL of the layer accumulation (twin of `layers::accumulate`).
pub const LAYERS_WGSL: &str = include_str!("../../shaders/layers.wgsl");

/// Workgroup size of every entry point (`@workgroup_size(64)`).
pub(super) const WG: u32 = 64;

// Status words, keep in sync with shaders/visibility.wgsl and
// shaders/layers.wgsl (ST_*): [0] error bits, [1] footprint rows completed,
// [2] layer invocations completed (slice, row, count word).
pub(super) const STATUS_POLY_OVERFLOW: u32 = 1;
pub(super) const STATUS_DIFF_OUT_OF_RANGE: u32 = 2;
pub(super) const STATUS_MASK_BIT_OUT_OF_RANGE: u32 = 4;
pub(super) const STATUS_WORDS: u64 = 4;

/// Layers one invocation of `accumulate` sums in one pass (the length of
/// its private difference arrays); keep in sync with shaders/layers.wgsl.
pub(super) const LAYER_SLICE: usize = 128;

/// What every output word holds before a shader writes it; keep in sync with
/// the `poison` entry points of shaders/visibility.wgsl and
/// shaders/layers.wgsl.
pub(super) const POISON: u32 = u32::MAX;

/// Uniforms of the visibility stages; keep in sync with `VisParams` in
/// shaders/visibility.wgsl.
#[repr(C)]
#[derive(Clone, Copy, Debug, Default, Pod, Zeroable)]
pub struct VisParams {
    pub nx: u32,
    pub ny: u32,
    pub row0: u32,
    pub rows: u32,
    pub n_lms: u32,
    pub n_edges: u32,
    pub layers: u32,
    pub free_words: u32,
    pub free_row0: u32,
    pub has_range: u32,
    /// Sensors: 1 for `[sensor]` alone, else each footprint entry is one
    /// (landmark, plane).
    pub n_heads: u32,
    /// Words per row of the host's sight bits bound in place of the
    /// difference arrays (`visibility::sight`); 0: the device's shadows.
    pub sight_words: u32,
    pub delta: f32,
    pub angle: f32,
    pub range2: f32,
    pub step: f32,
    pub half_fov: f32,
    pub reach: f32,
    /// 1: some sensor is mounted off the robot's centre, and each entry
    /// writes its own sensor's centred words, unmerged (the host's
    /// `visibility::offset` pass merges them).
    pub unmerged: u32,
    pub _pad4: f32,
    /// Per sensor: (yaw, (alpha - step) / 2, 1 for a full turn, 0), radians.
    pub heads: [[f32; 4]; MAX_SENSORS],
}

/// One landmark as the visibility stages see it; keep in sync with
/// `Landmark` in shaders/visibility.wgsl.
#[repr(C)]
#[derive(Clone, Copy, Debug, Default, Pod, Zeroable)]
pub struct GpuLandmark {
    pub cell_int: [i32; 2],
    pub frac_hi: [f32; 2],
    pub frac_lo: [f32; 2],
    pub cone_start: f32,
    pub cone_width: f32,
    pub has_cone: u32,
    pub excluded0: u32,
    pub excluded1: u32,
    /// 1 when the landmark's range (the sensor's or its marker's, the
    /// smaller) is finite.
    pub has_range: u32,
    /// r^2 (1 - range_rel) in cells^2, computed in f64.
    pub range2: f32,
    /// r + 3 delta in cells (f64): the half-width of its `Reach` box.
    pub reach: f32,
    /// The marker's min_range^2 (1 + range_rel) in cells^2 (0: none).
    pub min2: f32,
    /// 1 when the marker has a cone: directions from B start .. start +
    /// width (normal -+ max incidence).
    pub has_marker_cone: u32,
    pub marker_start: f32,
    pub marker_width: f32,
    /// The footprint plane this entry writes (one entry per landmark and
    /// sensor when there are several).
    pub plane: u32,
    /// Bit h: sensor h's range (or the marker's, the smaller) is finite.
    pub head_has_range: u32,
    /// Per sensor: the nearer of its range and the marker's, r^2 (1 -
    /// range_rel), cells^2 (f64).
    pub head_range2: [f32; MAX_SENSORS],
    /// Per sensor: the farther of its nearest distance and the marker's,
    /// min^2 (1 + range_rel), cells^2 (f64).
    pub head_min2: [f32; MAX_SENSORS],
}

/// Uniforms of the layer accumulation; keep in sync with `LayerParams` in
/// shaders/layers.wgsl.
#[repr(C)]
#[derive(Clone, Copy, Debug, Default, Pod, Zeroable)]
pub struct LayerParams {
    pub nx: u32,
    pub words: u32,
    pub rows: u32,
    pub n_lms: u32,
    pub lm_base: u32,
    pub k0: u32,
    pub kn: u32,
    pub layers: u32,
    pub accumulate: u32,
    pub with_masks: u32,
    /// 1: the shader writes the counts; 0 (with sets only): the host takes
    /// them as the sets' popcounts.
    pub with_counts: u32,
    /// 1: nx is a multiple of 4 (the four footprint words of an invocation
    /// are one aligned vec4).
    pub fp_vec4: u32,
    /// Footprint entries per landmark (one plane per sensor): entry e sets
    /// the bit of landmark e / planes.
    pub planes: u32,
    pub _pad0: u32,
    pub _pad1: u32,
    pub _pad2: u32,
}

impl GpuLandmark {
    /// The landmark's cell position split as integer + (hi + lo) so that
    /// corner coordinates relative to it round only once, relative to
    /// their size; its range (`marker::range_cells` on `env`) and marker
    /// with [`Margins::gpu`] folded in, in f64.
    pub fn new(env: &Env, lm: &LandmarkGeom) -> GpuLandmark {
        Self::entry(env, lm, 0)
    }

    /// [`GpuLandmark::new`] as the entry that writes footprint plane
    /// `plane` (several sensors).
    pub fn entry(env: &Env, lm: &LandmarkGeom, plane: usize) -> GpuLandmark {
        let split = |c: f64| {
            let i = c.floor();
            let frac = c - i; // exact in f64
            let hi = frac as f32;
            let lo = (frac - hi as f64) as f32;
            (i as i32, hi, lo)
        };
        let (ix, hx, lx) = split(lm.cell.x);
        let (iy, hy, ly) = split(lm.cell.y);
        let (has_cone, start, width) = match lm.cone {
            Some(c) => (1, c.start as f32, c.width as f32),
            None => (0, 0.0, 0.0),
        };
        let m = Margins::gpu(&env.grid);
        let range = crate::visibility::marker::range_cells(env, lm);
        let min = lm.marker.min_cells.max(env.min_cells);
        let (mut head_range2, mut head_min2) = ([0.0f32; MAX_SENSORS], [0.0f32; MAX_SENSORS]);
        let mut head_has_range = 0;
        for (h, head) in env.sensor_geoms.iter().enumerate() {
            let r = match (head.range_cells, lm.marker.range_cells) {
                (Some(p), Some(q)) => Some(p.min(q)),
                (p, q) => p.or(q),
            };
            if let Some(r) = r {
                head_has_range |= 1 << h;
                head_range2[h] = (r * r * (1.0 - m.range_rel)) as f32;
            }
            let near = lm.marker.min_cells.max(head.min_cells);
            head_min2[h] = (near * near * (1.0 + m.range_rel)) as f32;
        }
        let (has_marker_cone, marker_start, marker_width) = match lm.marker.cone {
            Some(c) => {
                let start = (c.normal - c.max_incidence).rem_euclid(std::f64::consts::TAU);
                (1, start as f32, (2.0 * c.max_incidence) as f32)
            }
            None => (0, 0.0, 0.0),
        };
        GpuLandmark {
            cell_int: [ix, iy],
            frac_hi: [hx, hy],
            frac_lo: [lx, ly],
            cone_start: start,
            cone_width: width,
            has_cone,
            excluded0: lm.excluded[0],
            excluded1: lm.excluded[1],
            has_range: range.is_some() as u32,
            range2: range.map_or(0.0, |r| (r * r * (1.0 - m.range_rel)) as f32),
            reach: range.map_or(0.0, |r| (r + 3.0 * m.delta) as f32),
            min2: (min * min * (1.0 + m.range_rel)) as f32,
            has_marker_cone,
            marker_start,
            marker_width,
            plane: plane as u32,
            head_has_range,
            head_range2,
            head_min2,
        }
    }
}

/// Uniform slots, one per dispatch, at the adapter's dynamic-offset
/// alignment: all of a call's blocks go into one buffer written once.
pub(super) struct Uniforms {
    align: u64,
    pub(super) bytes: Vec<u8>,
}

impl Uniforms {
    pub(super) fn new(align: u64) -> Uniforms {
        Uniforms {
            align,
            bytes: Vec::new(),
        }
    }

    /// Appends one block; returns its dynamic offset.
    pub(super) fn push<T: Pod>(&mut self, v: &T) -> u32 {
        let off = self.bytes.len() as u64;
        self.bytes.extend_from_slice(bytemuck::bytes_of(v));
        self.bytes.resize((off + self.align) as usize, 0);
        off as u32
    }
}

#[cfg(test)]
pub(super) mod tests {
    use super::*;
    use std::mem::offset_of;

    /// The value of module-scope `const name` in `src`, as naga evaluates it
    /// (comments and formatting play no part).
    fn wgsl_const(src: &str, name: &str) -> naga::Literal {
        let module = naga::front::wgsl::parse_str(src).unwrap();
        let (_, c) = module
            .constants
            .iter()
            .find(|(_, c)| c.name.as_deref() == Some(name))
            .unwrap_or_else(|| panic!("no const {name}"));
        match module.global_expressions[c.init] {
            naga::Expression::Literal(l) => l,
            ref e => panic!("const {name} is not a literal: {e:?}"),
        }
    }

    pub(in crate::gpu) fn wgsl_f32(src: &str, name: &str) -> f32 {
        match wgsl_const(src, name) {
            naga::Literal::F32(v) => v,
            l => panic!("const {name} is not an f32: {l:?}"),
        }
    }

    fn wgsl_u32(src: &str, name: &str) -> u32 {
        match wgsl_const(src, name) {
            naga::Literal::U32(v) => v,
            l => panic!("const {name} is not a u32: {l:?}"),
        }
    }

    /// The status bits the shaders set, the poison they write and the set
    /// width they stop at are the ones the Rust side checks.
    #[test]
    fn shader_constants_match_the_rust_ones() {
        let mask_width = crate::gpu::MAX_MASK_LANDMARKS as u32;
        for (src, name, want) in [
            (VISIBILITY_WGSL, "ST_POLY_OVERFLOW", STATUS_POLY_OVERFLOW),
            (
                VISIBILITY_WGSL,
                "ST_DIFF_OUT_OF_RANGE",
                STATUS_DIFF_OUT_OF_RANGE,
            ),
            (
                LAYERS_WGSL,
                "ST_MASK_BIT_OUT_OF_RANGE",
                STATUS_MASK_BIT_OUT_OF_RANGE,
            ),
            (VISIBILITY_WGSL, "POISON", POISON),
            (LAYERS_WGSL, "POISON", POISON),
            (LAYERS_WGSL, "MAX_MASK_LANDMARKS", mask_width),
            (LAYERS_WGSL, "LAYER_SLICE", LAYER_SLICE as u32),
        ] {
            assert_eq!(wgsl_u32(src, name), want, "{name}");
        }
    }

    /// The Rust structs match the WGSL layouts (uniform and storage rules:
    /// 4-byte scalars, vec2 aligned to 8, sizes rounded to 16 for uniforms).
    #[test]
    fn shared_struct_layouts_match_the_shaders() {
        assert_eq!(size_of::<VisParams>(), 208);
        assert_eq!(offset_of!(VisParams, heads), 80);
        assert_eq!(offset_of!(VisParams, free_row0), 32);
        assert_eq!(offset_of!(VisParams, has_range), 36);
        assert_eq!(offset_of!(VisParams, delta), 48);
        assert_eq!(offset_of!(VisParams, half_fov), 64);
        assert_eq!(offset_of!(VisParams, unmerged), 72);
        assert_eq!(size_of::<GpuLandmark>(), 144);
        assert_eq!(offset_of!(GpuLandmark, head_range2), 80);
        assert_eq!(offset_of!(GpuLandmark, has_range), 44);
        assert_eq!(offset_of!(GpuLandmark, marker_width), 68);
        assert_eq!(offset_of!(GpuLandmark, frac_hi), 8);
        assert_eq!(offset_of!(GpuLandmark, frac_lo), 16);
        assert_eq!(offset_of!(GpuLandmark, cone_start), 24);
        assert_eq!(offset_of!(GpuLandmark, has_cone), 32);
        assert_eq!(offset_of!(GpuLandmark, excluded1), 40);
        assert_eq!(size_of::<LayerParams>(), 64);
        assert_eq!(offset_of!(LayerParams, planes), 48);
        assert_eq!(offset_of!(LayerParams, k0), 20);
        assert_eq!(offset_of!(LayerParams, with_masks), 36);
    }

    /// The same layouts as naga computes them from the WGSL source.
    #[test]
    fn naga_agrees_on_the_layouts() {
        fn layout_of(src: &str, name: &str) -> (u32, Vec<(String, u32)>) {
            let module = naga::front::wgsl::parse_str(src).unwrap();
            let mut layouter = naga::proc::Layouter::default();
            layouter.update(module.to_ctx()).unwrap();
            for (h, ty) in module.types.iter() {
                if ty.name.as_deref() == Some(name)
                    && let naga::TypeInner::Struct { members, span } = &ty.inner
                {
                    let m = members
                        .iter()
                        .map(|m| (m.name.clone().unwrap(), m.offset))
                        .collect();
                    assert_eq!(layouter[h].size, *span);
                    return (*span, m);
                }
            }
            panic!("no struct {name}");
        }
        let (size, members) = layout_of(VISIBILITY_WGSL, "VisParams");
        assert_eq!(size as usize, size_of::<VisParams>());
        let rust = [
            ("nx", offset_of!(VisParams, nx)),
            ("row0", offset_of!(VisParams, row0)),
            ("free_row0", offset_of!(VisParams, free_row0)),
            ("has_range", offset_of!(VisParams, has_range)),
            ("delta", offset_of!(VisParams, delta)),
            ("angle", offset_of!(VisParams, angle)),
            ("range2", offset_of!(VisParams, range2)),
            ("step", offset_of!(VisParams, step)),
            ("half_fov", offset_of!(VisParams, half_fov)),
            ("reach", offset_of!(VisParams, reach)),
            ("unmerged", offset_of!(VisParams, unmerged)),
            ("n_heads", offset_of!(VisParams, n_heads)),
            ("heads", offset_of!(VisParams, heads)),
        ];
        for (name, off) in rust {
            let m = members.iter().find(|m| m.0 == name).unwrap();
            assert_eq!(m.1 as usize, off, "VisParams.{name}");
        }
        let (size, members) = layout_of(VISIBILITY_WGSL, "Landmark");
        assert_eq!(size as usize, size_of::<GpuLandmark>());
        let rust = [
            ("cell_int", offset_of!(GpuLandmark, cell_int)),
            ("frac_hi", offset_of!(GpuLandmark, frac_hi)),
            ("frac_lo", offset_of!(GpuLandmark, frac_lo)),
            ("cone_start", offset_of!(GpuLandmark, cone_start)),
            ("cone_width", offset_of!(GpuLandmark, cone_width)),
            ("has_cone", offset_of!(GpuLandmark, has_cone)),
            ("excluded0", offset_of!(GpuLandmark, excluded0)),
            ("excluded1", offset_of!(GpuLandmark, excluded1)),
            ("has_range", offset_of!(GpuLandmark, has_range)),
            ("range2", offset_of!(GpuLandmark, range2)),
            ("reach", offset_of!(GpuLandmark, reach)),
            ("min2", offset_of!(GpuLandmark, min2)),
            ("has_marker_cone", offset_of!(GpuLandmark, has_marker_cone)),
            ("marker_start", offset_of!(GpuLandmark, marker_start)),
            ("marker_width", offset_of!(GpuLandmark, marker_width)),
            ("plane", offset_of!(GpuLandmark, plane)),
            ("head_has_range", offset_of!(GpuLandmark, head_has_range)),
            ("head_range2", offset_of!(GpuLandmark, head_range2)),
            ("head_min2", offset_of!(GpuLandmark, head_min2)),
        ];
        for (name, off) in rust {
            let m = members.iter().find(|m| m.0 == name).unwrap();
            assert_eq!(m.1 as usize, off, "Landmark.{name}");
        }
        let (size, members) = layout_of(LAYERS_WGSL, "LayerParams");
        assert_eq!(size as usize, size_of::<LayerParams>());
        let rust = [
            ("nx", offset_of!(LayerParams, nx)),
            ("words", offset_of!(LayerParams, words)),
            ("lm_base", offset_of!(LayerParams, lm_base)),
            ("k0", offset_of!(LayerParams, k0)),
            ("kn", offset_of!(LayerParams, kn)),
            ("accumulate", offset_of!(LayerParams, accumulate)),
            ("with_masks", offset_of!(LayerParams, with_masks)),
            ("planes", offset_of!(LayerParams, planes)),
        ];
        for (name, off) in rust {
            let m = members.iter().find(|m| m.0 == name).unwrap();
            assert_eq!(m.1 as usize, off, "LayerParams.{name}");
        }
    }
}
