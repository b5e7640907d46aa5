//! The engine: one scene's shared state ([`Env`], private: callers read
//! the grid, the free cells, W and l through its methods) and a backend
//! (GPU or CPU), with the calls everything above it uses: footprints of
//! landmarks, layers from footprints, counts summed or derived on the host,
//! the measures of footprints, and a whole build ([`Build`]: plain data,
//! its grid and free cells with it, what output and render read).
//!
//! The backend policy lives here: the backend of a scene ([`Engine::new`];
//! DESIGN: `auto` takes a hardware GPU when there is one; on a software
//! adapter such as lavapipe the CPU path is faster, so `auto` takes the CPU
//! there; with no adapter at all it takes the CPU with a one-line notice),
//! and whether the optimiser scores its candidates on the device of an
//! engine on the GPU path ([`Engine::scores_on_device_by_default`]: on a
//! hardware GPU, not on lavapipe). Which adapter is `gpu/adapter.rs`'s
//! choice; what the device can score is `optimize/score/device.rs`'s.

use crate::error::{Error, Result};
use crate::geometry::Workspace;
use crate::gpu::{AdapterSummary, ChildJob, ComponentCounts, DeviceCounts, GpuEngine};
use crate::grid::Grid;
use crate::layers::{Layers, accumulate};
use crate::measures::{Components, Measures, measure};
use crate::scene::Scene;
use crate::visibility::{Env, LandmarkGeom, Margins, footprints};
use glam::DVec2;
use serde::Serialize;
use std::time::Instant;

crate::named_enum! {
    /// Which backend computes.
    pub enum BackendChoice {
        /// A hardware GPU if there is one, else the CPU.
        Auto = "auto",
        /// A GPU adapter (software adapters such as lavapipe included); an
        /// error when there is none.
        Gpu = "gpu",
        /// The rayon CPU path.
        Cpu = "cpu",
    }
}

enum Backend {
    Cpu,
    Gpu(Box<GpuEngine>),
}

/// A scene ready to evaluate landmark sets on one backend.
pub struct Engine {
    env: Env,
    backend: Backend,
    /// A line for the user about how the backend was chosen, if noteworthy.
    pub notice: Option<String>,
    pub adapter: Option<AdapterSummary>,
    /// Seconds spent preparing the scene (free cells, GPU pipelines).
    pub setup_seconds: f64,
    /// Smallest volume of a component the cost counts
    /// ([`crate::measures::min_component`] of the scene).
    pub min_component: f64,
}

/// Seconds spent per stage.
#[derive(Clone, Debug, Default, Serialize)]
pub struct Timings {
    pub setup: f64,
    /// The footprints; on the GPU path the footprints and the layers, which
    /// run in one submission there (`layers` is then 0).
    pub visibility: f64,
    pub layers: f64,
    pub measures: f64,
    pub total: f64,
}

/// The result of a build: plain data, all that output and render read of
/// it (the backend in words aside).
pub struct Build {
    /// The grid it was computed on (the engine's).
    pub grid: Grid,
    /// (ny, nx), 1 where the whole closed cell lies in W (the engine's).
    pub free: Vec<u8>,
    pub footprints: Vec<Vec<u32>>,
    pub layers: Layers,
    /// Voxels with at least l landmarks (0/1, layout (T, ny, nx)).
    pub localizable: Vec<u8>,
    pub measures: Measures,
    pub components: Components,
    pub timings: Timings,
}

impl Engine {
    /// Prepares a scene on the chosen backend.
    pub fn new(scene: &Scene, choice: BackendChoice, adapter: Option<&str>) -> Result<Engine> {
        let t0 = Instant::now();
        let env = Env::new(scene)?;
        let mut notice = None;
        let gpu = match choice {
            BackendChoice::Cpu => None,
            BackendChoice::Gpu => Some(GpuEngine::new(&env, adapter)?),
            BackendChoice::Auto => match crate::gpu::auto_adapter(adapter) {
                Ok(Some(_)) => match GpuEngine::new(&env, adapter) {
                    Ok(g) => Some(g),
                    Err(e) => {
                        notice = Some(format!("notice: GPU unusable ({e}); running on the CPU"));
                        None
                    }
                },
                Ok(None) => {
                    notice = Some(
                        "notice: only a software GPU adapter found; the CPU path is faster on it, running on the CPU (use --backend gpu to force it)".into(),
                    );
                    None
                }
                Err(e) => {
                    notice = Some(format!("notice: {e}; running on the CPU"));
                    None
                }
            },
        };
        Ok(Engine::of(scene, env, gpu, notice, t0))
    }

    /// The engine of `scene` on `gpu` (none: the CPU path), set up since
    /// `t0`.
    fn of(
        scene: &Scene,
        env: Env,
        gpu: Option<GpuEngine>,
        notice: Option<String>,
        t0: Instant,
    ) -> Engine {
        let adapter = gpu.as_ref().map(|g| g.adapter().clone());
        Engine {
            env,
            backend: match gpu {
                Some(g) => Backend::Gpu(Box::new(g)),
                None => Backend::Cpu,
            },
            notice,
            adapter,
            setup_seconds: t0.elapsed().as_secs_f64(),
            min_component: crate::measures::min_component(scene),
        }
    }

    /// An engine on the GPU path whose GPU engine the caller makes from the
    /// scene's environment (for tests and benches: e.g. with small chunk
    /// limits, `GpuEngine::with_chunk_limits`).
    pub fn with_gpu(scene: &Scene, make: impl FnOnce(&Env) -> Result<GpuEngine>) -> Result<Engine> {
        let t0 = Instant::now();
        let env = Env::new(scene)?;
        let gpu = make(&env)?;
        Ok(Engine::of(scene, env, Some(gpu), None, t0))
    }

    /// The GPU engine, on the GPU path.
    pub fn gpu(&self) -> Option<&GpuEngine> {
        match &self.backend {
            Backend::Cpu => None,
            Backend::Gpu(g) => Some(g),
        }
    }

    /// Whether the optimiser scores candidates on this engine's device
    /// unless told otherwise: on a hardware GPU, yes; on a software adapter
    /// (lavapipe), no: the CPU scores 650 evaluations/s there, the device 3
    /// (BENCHMARKS.md, GPU table); on the CPU path there is no device.
    pub fn scores_on_device_by_default(&self) -> bool {
        self.gpu().is_some_and(|g| g.adapter().is_hardware())
    }

    /// "cpu" or "gpu".
    pub fn backend_name(&self) -> &'static str {
        match self.backend {
            Backend::Cpu => "cpu",
            Backend::Gpu(_) => "gpu",
        }
    }

    /// Backend and adapter in words.
    pub fn backend_description(&self) -> String {
        match &self.adapter {
            Some(a) => format!("gpu ({}, {})", a.name, a.device_type),
            None => format!("cpu ({} threads)", rayon::current_num_threads()),
        }
    }

    /// The margins this backend computes with.
    pub fn margins(&self) -> Margins {
        match self.backend {
            Backend::Cpu => Margins::cpu(&self.env.grid),
            Backend::Gpu(_) => Margins::gpu(&self.env.grid),
        }
    }

    /// The grid the engine computes on.
    pub fn grid(&self) -> &Grid {
        &self.env.grid
    }

    /// (ny, nx), 1 where the whole closed cell lies in W.
    pub fn free(&self) -> &[u8] {
        &self.env.free
    }

    /// The workspace W.
    pub fn workspace(&self) -> &Workspace {
        &self.env.workspace
    }

    /// Area of W.
    pub fn area(&self) -> f64 {
        self.env.area()
    }

    /// Landmarks needed to localize (l).
    pub fn min_landmarks(&self) -> u32 {
        self.env.sensors.min_landmarks
    }

    /// Edges of W (outer ring and holes).
    pub fn edge_count(&self) -> usize {
        self.env.edges.len()
    }

    /// Prepares landmarks (positions must lie in W).
    pub fn landmarks(&self, positions: &[DVec2]) -> Vec<LandmarkGeom> {
        self.env.landmarks(positions)
    }

    /// Footprints of landmarks, in order.
    pub fn footprints(&self, lms: &[LandmarkGeom]) -> Result<Vec<Vec<u32>>> {
        match &self.backend {
            Backend::Cpu => Ok(footprints(&self.env, lms, &Margins::cpu(&self.env.grid))),
            Backend::Gpu(g) => g.footprints(&self.env, lms),
        }
    }

    /// Counts and (when `with_masks`) sets from footprints, for any number
    /// of them: the sets as a mask per voxel up to 64 footprints, beyond
    /// that as a set id per voxel into a table of the distinct sets.
    pub fn layers(&self, fps: &[&[u32]], with_masks: bool) -> Result<Layers> {
        match &self.backend {
            Backend::Cpu => accumulate(&self.env.grid, fps, with_masks),
            Backend::Gpu(g) => g.layers(&self.env, fps, with_masks),
        }
    }

    /// The counts of footprints (layout (T, ny, nx)) into `out`, on the
    /// host on either backend: one candidate's counts, made inside the
    /// optimiser's parallel loop, where a device call per candidate would
    /// queue the loop behind the device ([`crate::layers::sum_counts`]).
    pub fn sum_counts(&self, fps: &[&[u32]], out: &mut [u8]) {
        crate::layers::sum_counts(&self.env.grid, fps, out);
    }

    /// The counts of a child into `out`: its base's, with the footprints
    /// that left (-1) and came (+1) applied, on the host as
    /// [`Self::sum_counts`] ([`crate::layers::derive_counts`]).
    pub fn derive_counts(&self, base: &[u8], out: &mut [u8], changes: &[(&[u32], i8)]) {
        crate::layers::derive_counts(&self.env.grid, base, out, changes);
    }

    /// The localizable set (voxels with at least l landmarks), measures and
    /// components of `layers` (those of `positions`), with `d_lim`.
    pub fn measure(
        &self,
        layers: &Layers,
        positions: &[DVec2],
        d_lim: Option<f64>,
    ) -> Result<(Vec<u8>, Measures, Components)> {
        let localizable = layers.localizable(self.env.sensors.min_landmarks)?;
        let (measures, components) = measure(
            layers,
            &localizable,
            self.env.area(),
            positions,
            d_lim,
            self.min_component,
        );
        Ok((localizable, measures, components))
    }

    /// Footprints and layers (with sets) of landmarks at `positions`, and the seconds of
    /// each: on the GPU path in one submission (the footprints stay on the
    /// device between the two shaders, [`GpuEngine::footprints_and_layers`]),
    /// timed together as the footprints'.
    fn footprints_and_layers(
        &self,
        positions: &[DVec2],
    ) -> Result<(Vec<Vec<u32>>, Layers, [f64; 2])> {
        let t0 = Instant::now();
        let lms = &self.landmarks(positions)[..];
        match &self.backend {
            Backend::Cpu => {
                let fps = footprints(&self.env, lms, &Margins::cpu(&self.env.grid));
                let t1 = Instant::now();
                let refs: Vec<&[u32]> = fps.iter().map(|f| f.as_slice()).collect();
                let layers = accumulate(&self.env.grid, &refs, true)?;
                let seconds = [(t1 - t0).as_secs_f64(), t1.elapsed().as_secs_f64()];
                Ok((fps, layers, seconds))
            }
            Backend::Gpu(g) => {
                let (fps, layers) = g.footprints_and_layers(&self.env, lms, true)?;
                Ok((fps, layers, [t0.elapsed().as_secs_f64(), 0.0]))
            }
        }
    }

    /// Footprints, layers, localizable set, measures and components of a
    /// landmark set, timed per stage, with the grid and free cells.
    pub fn build(&self, positions: &[DVec2], d_lim: Option<f64>) -> Result<Build> {
        let t0 = Instant::now();
        let (fps, layers, [visibility, layers_s]) = self.footprints_and_layers(positions)?;
        let t2 = Instant::now();
        let (localizable, measures, components) = self.measure(&layers, positions, d_lim)?;
        let t3 = Instant::now();
        Ok(Build {
            grid: self.env.grid,
            free: self.env.free.clone(),
            footprints: fps,
            layers,
            localizable,
            measures,
            components,
            timings: Timings {
                setup: self.setup_seconds,
                visibility,
                layers: layers_s,
                measures: (t3 - t2).as_secs_f64(),
                total: (t3 - t0).as_secs_f64() + self.setup_seconds,
            },
        })
    }
}

/// The optimiser's device scoring, behind the engine: the optimiser never
/// reaches the GPU engine itself. Whether it scores there by default is
/// [`Engine::scores_on_device_by_default`]; what it scores there is
/// `optimize/score/device.rs`'s.
impl Engine {
    /// Whether this engine has a device to score candidates' counts on
    /// (the GPU path).
    pub fn has_device(&self) -> bool {
        self.gpu().is_some()
    }

    /// Copies a candidate's counts (layout (T, ny, nx)) to the device.
    pub fn upload_counts(&self, counts: &[u8]) -> Result<DeviceCounts> {
        self.device()?.upload_counts(&self.env.grid, counts)
    }

    /// Derives children's counts from their bases' on the device and counts
    /// their localizable voxels and components (those of at least
    /// `min_voxels` counted), in one submission
    /// ([`GpuEngine::score_children`]).
    pub fn score_children(
        &self,
        children: &[ChildJob],
        l: u8,
        min_voxels: u64,
    ) -> Result<Vec<(DeviceCounts, ComponentCounts)>> {
        self.device()?
            .score_children(&self.env.grid, children, l, min_voxels)
    }

    /// Hands a device counts buffer back for reuse (dropped on the CPU
    /// path).
    pub fn recycle_counts(&self, counts: DeviceCounts) {
        if let Some(g) = self.gpu() {
            g.recycle_counts(counts);
        }
    }

    fn device(&self) -> Result<&GpuEngine> {
        self.gpu().ok_or_else(|| {
            Error::Internal("device scoring asked of an engine on the CPU path".into())
        })
    }
}

/// Most landmarks the optimiser places: it derives a child's counts from
/// its base's by adding and removing footprints in bytes, exact only while
/// no voxel can count more than 255 (builds of more saturate instead).
pub const MAX_PLACED_LANDMARKS: usize = 255;

/// Refuses a number of landmarks to place that the optimiser cannot score.
pub fn check_landmark_count(n: usize) -> Result<()> {
    if n > MAX_PLACED_LANDMARKS {
        return Err(Error::parameter(
            "landmarks",
            n,
            format!(
                "the optimiser places at most {MAX_PLACED_LANDMARKS} landmarks (its incremental counts are bytes); to measure a layout of more, use build or evaluate"
            ),
        ));
    }
    Ok(())
}
