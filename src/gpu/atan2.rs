//! The CPU replica of `atan2p` in shaders/visibility.wgsl: the same f32
//! arithmetic with the same constants in the same order, so that the error
//! bound the GPU margins rely on is checked on every machine, adapter or
//! not. Owns that replica only; the device is probed by
//! [`super::GpuEngine::atan2_probe`].

use super::GpuEngine;
use super::context::{ErrorScopes, gpu_err, map_read};
use super::pipelines::VisBindings;
use super::uniforms::{STATUS_WORDS, Uniforms, VisParams};
use crate::error::Result;
use wgpu::util::DeviceExt;

/// Coefficients of the Cephes `atanf` polynomial (S. L. Moshier) on
/// |x| <= tan(pi / 8), highest degree first; keep in sync with ATAN_P3 ..
/// ATAN_P0 in shaders/visibility.wgsl.
#[allow(clippy::excessive_precision)]
pub(super) const ATAN_P: [f32; 4] = [
    8.05374449538e-2,
    -1.38776856032e-1,
    1.99777106478e-1,
    -3.33329491539e-1,
];

/// tan(pi / 8): above it the argument is reduced through pi / 4; keep in
/// sync with TAN_PI_8 in shaders/visibility.wgsl.
#[allow(clippy::excessive_precision)]
pub(super) const TAN_PI_8: f32 = 0.41421356237;

/// The f32 arithmetic of `atan2p` in `shaders/visibility.wgsl`, replicated
/// on the CPU (same constants, same order).
#[doc(hidden)]
pub fn atan2p_f32(y: f32, x: f32) -> f32 {
    fn atan_kernel(x: f32) -> f32 {
        let z = x * x;
        (((ATAN_P[0] * z + ATAN_P[1]) * z + ATAN_P[2]) * z + ATAN_P[3]) * z * x + x
    }
    let (ax, ay) = (x.abs(), y.abs());
    let mx = ax.max(ay);
    if mx == 0.0 {
        return 0.0;
    }
    let t = ax.min(ay) / mx;
    let mut a = if t > TAN_PI_8 {
        std::f32::consts::FRAC_PI_4 + atan_kernel((t - 1.0) / (t + 1.0))
    } else {
        atan_kernel(t)
    };
    if ay > ax {
        a = std::f32::consts::FRAC_PI_2 - a;
    }
    if x < 0.0 {
        a = std::f32::consts::PI - a;
    }
    if y < 0.0 {
        a = -a;
    }
    a
}

impl GpuEngine {
    /// `atan2p` of `shaders/visibility.wgsl` on the device, for the test of
    /// its error bound: `(y, x)` pairs in, angles out.
    #[doc(hidden)]
    pub fn atan2_probe(&self, points: &[(f32, f32)]) -> Result<Vec<f32>> {
        let n = points.len();
        if n == 0 {
            return Ok(Vec::new());
        }
        let ctx = &self.ctx;
        let scopes = ErrorScopes::push(&ctx.device);
        // The entry point reads (y, x) from `edges` and writes into `fp`.
        let ev: Vec<[f32; 4]> = points.iter().map(|&(y, x)| [y, x, 0.0, 0.0]).collect();
        let edges = ctx.storage_init("probe", bytemuck::cast_slice(&ev));
        let size = (n * 4) as u64;
        let out = ctx.storage_buffer("probe out", size, wgpu::BufferUsages::COPY_SRC);
        let status = ctx.storage_buffer("status", STATUS_WORDS * 4, wgpu::BufferUsages::empty());
        let scratch = ctx.storage_buffer("probe scratch", 256, wgpu::BufferUsages::empty());
        let read = ctx.readback_buffer("probe readback", size.next_multiple_of(8));
        let bindings = VisBindings {
            landmarks: &self.dummy,
            edges: &edges,
            free_bits: &self.dummy,
            diff: &scratch,
            fp: &out,
            status: &status,
        };
        let mut uniforms = Uniforms::new(ctx.uniform_align);
        uniforms.push(&VisParams {
            n_edges: n as u32,
            ..self.vis_base
        });
        let ubuf = ctx
            .device
            .create_buffer_init(&wgpu::util::BufferInitDescriptor {
                label: Some("probe"),
                contents: &uniforms.bytes,
                usage: wgpu::BufferUsages::UNIFORM,
            });
        let bind = bindings.bind_group(&ctx.device, &self.pipelines.vis, &ubuf);
        let mut enc =
            (ctx.device).create_command_encoder(&wgpu::CommandEncoderDescriptor { label: None });
        {
            let mut pass = enc.begin_compute_pass(&wgpu::ComputePassDescriptor {
                label: None,
                timestamp_writes: None,
            });
            pass.set_pipeline(&self.pipelines.vis.atan2_probe);
            pass.set_bind_group(0, &bind, &[0]);
            pass.dispatch_workgroups(ctx.workgroups(n as u64), 1, 1);
        }
        enc.copy_buffer_to_buffer(&out, 0, &read, 0, size);
        ctx.queue.submit([enc.finish()]);
        map_read(&ctx.device, &[&read])?;
        scopes.pop("atan2 probe")?;
        ctx.check_errors("atan2 probe")?;
        let view = read
            .slice(..)
            .get_mapped_range()
            .map_err(|e| gpu_err("reading back", e))?;
        Ok(bytemuck::cast_slice::<u8, f32>(&view)[..n].to_vec())
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::gpu::uniforms::VISIBILITY_WGSL;
    use crate::gpu::uniforms::tests::wgsl_f32;

    /// The polynomial atan2 is within 1e-6 rad of f64's everywhere (dense
    /// sweep of directions and magnitudes, f32 arithmetic as in the shader).
    #[test]
    fn polynomial_atan2_error_below_1e6() {
        let mut worst = 0.0f64;
        for k in 0..200_000 {
            let a = k as f64 / 200_000.0 * std::f64::consts::TAU - std::f64::consts::PI;
            for r in [1e-4, 0.37, 1.0, 513.0, 7.1e4] {
                let (y, x) = ((r * a.sin()) as f32, (r * a.cos()) as f32);
                let exact = (y as f64).atan2(x as f64);
                let got = atan2p_f32(y, x) as f64;
                let mut d = (got - exact).abs();
                if d > std::f64::consts::PI {
                    d = std::f64::consts::TAU - d;
                }
                worst = worst.max(d);
            }
        }
        assert!(worst < 1e-6, "worst error {worst:e} rad");
        assert!(
            worst > 0.0,
            "a sweep that finds no error at all checks nothing"
        );
    }

    /// The shader's constants, as naga parses them, are the replica's, bit
    /// for bit.
    #[test]
    fn shader_constants_match_the_replica() {
        let names = ["ATAN_P3", "ATAN_P2", "ATAN_P1", "ATAN_P0"];
        for (name, want) in names.into_iter().zip(ATAN_P) {
            let got = wgsl_f32(VISIBILITY_WGSL, name);
            assert_eq!(got.to_bits(), want.to_bits(), "{name}: {got:e} != {want:e}");
        }
        let got = wgsl_f32(VISIBILITY_WGSL, "TAN_PI_8");
        assert_eq!(got.to_bits(), TAN_PI_8.to_bits(), "TAN_PI_8");
    }
}
