//! The optimiser's placement picture: each cell coloured by the share of
//! orientations in which it is localizable (grey: none), the walls, the
//! landmarks, a title and a key. Returns a canvas; never writes files.

use super::canvas::Canvas;
use super::colour::{GREY, WHITE, ramp};
use super::layout::{Legend, figure};
use crate::engine::Build;
use crate::scene::Scene;

/// Pixels along the longer side of the map, and its margin.
const MAP_PIXELS: u32 = 560;
const MAP_MARGIN: u32 = 24;

/// A placement of `scene`'s landmarks with its build, under `title`.
pub fn placement(scene: &Scene, build: &Build, title: &str) -> Canvas {
    let g = &build.layers.grid;
    let (lo, hi) = scene.workspace.bbox();
    let mut c = Canvas::new(lo, hi, MAP_PIXELS, MAP_MARGIN);
    let cells = g.cells();
    c.raster_cells(g, |cidx| {
        let n = (0..g.layers)
            .filter(|&k| build.localizable[k * cells + cidx] != 0)
            .count();
        Some(if n > 0 {
            ramp(n as f64 / g.layers as f64)
        } else if scene
            .workspace
            .contains(g.cell_center(cidx / g.nx, cidx % g.nx))
        {
            GREY
        } else {
            WHITE
        })
    });
    c.workspace(&scene.workspace, 2.0);
    let pts = scene.landmark_positions();
    let labels: Vec<String> = (0..pts.len()).map(|b| scene.landmark_label(b)).collect();
    c.landmarks(&pts, &labels);
    let legend = [
        Legend::Heading("Orientations in which".into()),
        Legend::Heading("the cell is localizable".into()),
        Legend::Bar(ramp, vec![(0.0, "few".into()), (1.0, "all".into())]),
        Legend::Swatch(GREY, "none".into()),
        Legend::Gap,
        Legend::Text("red dots: the landmarks".into()),
    ];
    figure(title, &[], &c, &legend)
}
