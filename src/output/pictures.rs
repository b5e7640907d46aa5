//! Writes the pictures: asks [`crate::render`] for pixels (or SVG text) and
//! writes each file through the one atomic writer, [`super::atomic_write`].
//! Owns the file names and which files a command writes; never draws.

use super::{OutputOptions, atomic_write, create_dir};
use crate::engine::Build;
use crate::error::{Error, Result};
use crate::graph::RegionGraph;
use crate::grid::Grid;
use crate::map::backdrop::Backdrop;
use crate::planner::Plan;
use crate::render::{self, Canvas, layers::Ctx, maps};
use crate::robot::RobotSpace;
use crate::scene::Scene;
use rayon::prelude::*;
use std::path::{Path, PathBuf};

pub use crate::render::plot::{LinePlot, Series};

/// Writes a canvas as PNG, atomically, with the path in the error.
pub fn write_png(path: &Path, c: Canvas) -> Result<()> {
    let bytes = render::encode_png(&c.into_image()).map_err(|e| match e {
        Error::Render(m) => Error::Render(format!("{}: {m}", path.display())),
        e => e,
    })?;
    atomic_write(path, &bytes)
}

/// Writes every picture of a build (contact_sheet, projected, secure,
/// components, view3d and, on request, layers/layer_KKK), over `map` (the
/// map of a map-based scene, [`crate::map::backdrop::for_map`]); returns
/// their paths.
pub fn write_pictures(
    dir: &Path,
    scene: &Scene,
    build: &Build,
    opts: &OutputOptions,
    map: Option<&Backdrop>,
) -> Result<Vec<PathBuf>> {
    let ctx = Ctx::new(scene, build).with_backdrop(map);
    type Drawing<'b> = (String, Box<dyn Fn() -> Canvas + Send + Sync + 'b>);
    let mut jobs: Vec<Drawing> = vec![
        (
            "contact_sheet.png".into(),
            Box::new(|| maps::contact_sheet(&ctx)),
        ),
        ("projected.png".into(), Box::new(|| maps::projected(&ctx))),
        ("secure.png".into(), Box::new(|| maps::secure(&ctx))),
        ("components.png".into(), Box::new(|| maps::components(&ctx))),
        (
            "view3d.png".into(),
            Box::new(|| render::view3d::view3d(&ctx)),
        ),
    ];
    if opts.layer_images {
        let layers_dir = dir.join("layers");
        create_dir(&layers_dir)?;
        for k in 0..ctx.grid.layers {
            let ctx = &ctx;
            jobs.push((
                format!("layers/layer_{k:03}.png"),
                Box::new(move || maps::layer(ctx, k)),
            ));
        }
    }
    jobs.par_iter()
        .map(|(name, draw)| {
            let path = dir.join(name);
            write_png(&path, draw())?;
            Ok(path)
        })
        .collect()
}

/// Writes robot_projected.png and robot_components.png to `dir`, over
/// `map` if given.
pub fn write_robot_pictures(
    dir: &Path,
    scene: &Scene,
    rs: &RobotSpace,
    map: Option<&Backdrop>,
) -> Result<Vec<PathBuf>> {
    let projected = dir.join("robot_projected.png");
    write_png(&projected, render::robot::projected(scene, rs, map))?;
    let components = dir.join("robot_components.png");
    write_png(&components, render::robot::components(scene, rs, map))?;
    Ok(vec![projected, components])
}

/// Writes the picture of layer `k` of the region graph to `path`, over
/// `map` if given.
pub fn write_graph_layer(
    path: &Path,
    scene: &Scene,
    grid: &Grid,
    free: &[u8],
    rg: &RegionGraph,
    k: usize,
    map: Option<&Backdrop>,
) -> Result<()> {
    write_png(path, render::graph::layer(scene, grid, free, rg, k, map))
}

/// Writes plan.png (the path over the workspace, over `map` if given) to
/// `path`.
pub fn write_plan_picture(
    path: &Path,
    scene: &Scene,
    rs: &RobotSpace,
    plan: &Plan,
    map: Option<&Backdrop>,
) -> Result<()> {
    write_png(path, render::plan::plan_2d(scene, rs, plan, map))
}

/// Writes plan_3d.png (the path in x, y, theta over L) to `path`.
pub fn write_plan_3d_picture(
    path: &Path,
    scene: &Scene,
    rs: &RobotSpace,
    plan: &Plan,
) -> Result<()> {
    write_png(path, render::plan::plan_3d(scene, rs, plan))
}

/// Writes the optimiser's placement picture (best_nNN_MODE.png) to
/// `path`, over `map` if given, with the poses `[x, y, theta_deg]` of
/// the optimiser's `--route` if given; the first `existing` markers were
/// already installed (drawn apart).
pub fn write_placement_picture(
    path: &Path,
    (scene, existing): (&Scene, usize),
    build: &Build,
    title: &str,
    map: Option<&Backdrop>,
    route: Option<&[[f64; 3]]>,
) -> Result<()> {
    let c = render::placement::placement_kept(scene, build, title, (map, route), existing);
    write_png(path, c)
}

/// Writes `stem`.png and `stem`.svg of one line plot to `dir`.
pub fn write_line_plots(dir: &Path, stem: &str, plot: &LinePlot) -> Result<Vec<PathBuf>> {
    let png = dir.join(format!("{stem}.png"));
    let bytes = render::encode_png(&render::plot::line_plot_png(plot)?)?;
    atomic_write(&png, &bytes)?;
    let svg = dir.join(format!("{stem}.svg"));
    atomic_write(&svg, render::plot::line_plot_svg(plot)?.as_bytes())?;
    Ok(vec![png, svg])
}
