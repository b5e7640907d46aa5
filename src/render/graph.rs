//! Picture of one layer's partition into regions of the region graph
//! (paper section 4.1), coloured by landmark set, with region borders and a
//! key naming the sets. Returns a canvas; never writes files.

use super::backdrop;
use super::canvas::Canvas;
use super::colour::{Color, DARK_GREY, GREY, WHITE, palette};
use super::layout::{Legend, figure, scale_legend};
use crate::fmt::deg;
use crate::graph::{NO_REGION, RegionGraph};
use crate::grid::Grid;
use crate::map::backdrop::Backdrop;
use crate::scene::Scene;
use std::collections::{HashMap, HashSet};

/// Pixels along the longer side of the map, and its margin.
const MAP_PIXELS: u32 = 760;
const MAP_MARGIN: u32 = 24;
/// Landmark sets named in the key; the rest are counted.
const NAMED_SETS: usize = 12;

/// Layer `k` of the region graph, over the map of a map-based scene.
pub fn layer(
    scene: &Scene,
    grid: &Grid,
    free: &[u8],
    rg: &RegionGraph,
    k: usize,
    map: Option<&Backdrop>,
) -> Canvas {
    let cells = grid.cells();
    let lab = &rg.labels[k * cells..(k + 1) * cells];
    let set_of = |l: u32| rg.graph[petgraph::graph::NodeIndex::new(l as usize)].set;
    // Landmark sets of this layer, largest area first.
    let mut area: HashMap<u64, u64> = HashMap::new();
    let mut regions = HashSet::new();
    for &l in lab.iter().filter(|&&l| l != NO_REGION) {
        *area.entry(set_of(l)).or_default() += 1;
        regions.insert(l);
    }
    let mut sets: Vec<(u64, u64)> = area.into_iter().collect();
    sets.sort_by(|a, b| b.1.cmp(&a.1).then(a.0.cmp(&b.0)));
    let colour: HashMap<u64, Color> = sets
        .iter()
        .enumerate()
        .map(|(n, &(m, _))| (m, palette(n)))
        .collect();

    let pixels = backdrop::picture_pixels(MAP_PIXELS, grid, map.is_some());
    let mut c = Canvas::over_grid(grid, pixels, MAP_MARGIN);
    if let Some(b) = map {
        backdrop::draw(&mut c, b);
    }
    c.raster_cells(grid, |x| {
        if lab[x] != NO_REGION {
            Some(colour[&set_of(lab[x])])
        } else if map.is_some() {
            None
        } else if free[x] != 0 {
            Some(WHITE)
        } else {
            Some(GREY)
        }
    });
    borders(&mut c, grid, lab);
    c.workspace(&scene.workspace, if map.is_some() { 1.0 } else { 2.0 });
    let labels: Vec<String> = (0..scene.landmarks.len())
        .map(|b| scene.landmark_label(b))
        .collect();
    c.landmarks(&scene.landmark_positions(), &labels);

    let mut legend = vec![
        Legend::Heading("Landmark set seen from".into()),
        Legend::Heading("the whole voxel".into()),
    ];
    for &(m, n) in sets.iter().take(NAMED_SETS) {
        let names: Vec<String> = rg.set_members(m).map(|b| scene.landmark_label(b)).collect();
        let share = 100.0 * n as f64 * grid.cell_area() / scene.workspace.area();
        legend.push(Legend::Swatch(
            colour[&m],
            format!("{{{}}}  {share:.1}% of W", names.join(", ")),
        ));
    }
    if sets.len() > NAMED_SETS {
        legend.push(Legend::Text(format!(
            "... and {} more sets",
            sets.len() - NAMED_SETS
        )));
    }
    if map.is_some() {
        let mut m = backdrop::legend();
        m[2] = Legend::Swatch(backdrop::MAP_FREE, "free, no region".into());
        legend.extend(m);
    } else {
        legend.extend([
            Legend::Swatch(WHITE, "free, no region".into()),
            Legend::Swatch(GREY, "cell not wholly in W".into()),
        ]);
    }
    legend.extend([
        Legend::Gap,
        Legend::Text("dark lines: region borders".into()),
    ]);
    legend.extend(scale_legend(&c));
    figure(
        &format!(
            "Regions of layer {k} (theta = {} deg)",
            deg(grid.theta(k).to_degrees())
        ),
        &[format!(
            "{}: {} regions, {} landmark sets; north up",
            scene.name,
            regions.len(),
            sets.len()
        )],
        &c,
        &legend,
    )
}

/// One-pixel borders where neighbouring pixels show different regions.
fn borders(c: &mut Canvas, grid: &Grid, lab: &[u32]) {
    let (w, h) = (c.width() as i64, c.img_height() as i64);
    let region = |c: &Canvas, x, y| c.cell_at(grid, x, y).map(|cell| lab[cell]);
    let mut line: Vec<Option<u32>> = (0..w).map(|x| region(c, x, 0)).collect();
    for y in 0..h {
        let next: Vec<Option<u32>> = (0..w).map(|x| region(c, x, y + 1)).collect();
        for x in 0..w as usize {
            let Some(a) = line[x].filter(|&a| a != NO_REGION) else {
                continue;
            };
            let differs = |b: Option<u32>| b.is_some_and(|b| b != NO_REGION && b != a);
            if differs(line.get(x + 1).copied().flatten()) || differs(next[x]) {
                c.put(x as i64, y, DARK_GREY);
            }
        }
        line = next;
    }
}
