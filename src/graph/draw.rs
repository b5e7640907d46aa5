//! Picture of one layer's partition into regions, coloured by landmark set,
//! with region borders and a legend naming the sets.

use super::{NO_REGION, RegionGraph};
use crate::error::Result;
use crate::grid::Grid;
use crate::output::draw::{Canvas, DARK_GREY, GREY, WHITE, palette};
use crate::scene::Scene;
use glam::DVec2;
use std::collections::HashMap;
use std::path::Path;

/// Draws layer `k` of the region graph to `path`.
pub fn layer_picture(
    path: &Path,
    scene: &Scene,
    grid: &Grid,
    free: &[u8],
    rg: &RegionGraph,
    k: usize,
) -> Result<()> {
    let (nx, ny, cells) = (grid.nx, grid.ny, grid.cells());
    let lab = &rg.labels[k * cells..(k + 1) * cells];
    // Landmark sets of this layer, largest area first.
    let mut area: HashMap<u64, u64> = HashMap::new();
    let mut regions = 0usize;
    let mut seen_region = std::collections::HashSet::new();
    for &l in lab {
        if l != NO_REGION {
            *area
                .entry(rg.graph[petgraph::graph::NodeIndex::new(l as usize)].mask)
                .or_default() += 1;
            if seen_region.insert(l) {
                regions += 1;
            }
        }
    }
    let mut sets: Vec<(u64, u64)> = area.into_iter().collect();
    sets.sort_by(|a, b| b.1.cmp(&a.1).then(a.0.cmp(&b.0)));
    let colour: HashMap<u64, [u8; 3]> = sets
        .iter()
        .enumerate()
        .map(|(n, &(m, _))| (m, palette(n)))
        .collect();

    let hi = grid.to_scene(DVec2::new(nx as f64, ny as f64));
    let mut c = Canvas::new(grid.origin, hi, 760, 40);
    let legend_rows = sets.len().min(12);
    let extra = 14 * (legend_rows as u32 + 1) + 6;
    let (w, h) = (c.img.width(), c.img.height());
    let mut img = image::RgbImage::from_pixel(w, h + extra, image::Rgb(WHITE));
    std::mem::swap(&mut c.img, &mut img);
    for i in 0..ny {
        for j in 0..nx {
            let x = i * nx + j;
            let col = if lab[x] != NO_REGION {
                colour[&rg.graph[petgraph::graph::NodeIndex::new(lab[x] as usize)].mask]
            } else if free[x] != 0 {
                WHITE
            } else {
                GREY
            };
            let lo = grid.to_scene(DVec2::new(j as f64, i as f64));
            let hi = grid.to_scene(DVec2::new(j as f64 + 1.0, i as f64 + 1.0));
            c.fill_rect(lo, hi, col);
        }
    }
    // Borders between different regions.
    for i in 0..ny {
        for j in 0..nx {
            let a = lab[i * nx + j];
            if a == NO_REGION {
                continue;
            }
            if j + 1 < nx && lab[i * nx + j + 1] != NO_REGION && lab[i * nx + j + 1] != a {
                let p = grid.to_scene(DVec2::new(j as f64 + 1.0, i as f64));
                let q = grid.to_scene(DVec2::new(j as f64 + 1.0, i as f64 + 1.0));
                c.line(p, q, 1.0, DARK_GREY);
            }
            if i + 1 < ny && lab[(i + 1) * nx + j] != NO_REGION && lab[(i + 1) * nx + j] != a {
                let p = grid.to_scene(DVec2::new(j as f64, i as f64 + 1.0));
                let q = grid.to_scene(DVec2::new(j as f64 + 1.0, i as f64 + 1.0));
                c.line(p, q, 1.0, DARK_GREY);
            }
        }
    }
    c.workspace(&scene.workspace, 2.0);
    let labels: Vec<String> = (0..scene.landmarks.len())
        .map(|b| scene.landmark_label(b))
        .collect();
    c.landmarks(&scene.landmark_positions(), &labels);
    c.title(&format!(
        "regions of layer {k} (theta = {:.1} deg): {regions} regions, {} landmark sets",
        grid.theta(k).to_degrees(),
        sets.len()
    ));
    let mut y = h as i64 + 2;
    c.text_px(
        c.margin as i64,
        y,
        "colour = landmark set seen from the whole voxel; lines = region borders",
        1,
        DARK_GREY,
    );
    for &(m, n) in sets.iter().take(legend_rows) {
        y += 14;
        let col = colour[&m];
        for dy in 0..9 {
            for dx in 0..9 {
                c.put(c.margin as i64 + dx, y + dy, col);
            }
        }
        let names: Vec<String> = (0..64)
            .filter(|b| m >> b & 1 == 1)
            .map(|b| scene.landmark_label(b))
            .collect();
        c.text_px(
            c.margin as i64 + 14,
            y,
            &format!(
                "{{{}}}  {:.1}% of W",
                names.join(", "),
                100.0 * n as f64 * grid.cell_area() / scene.workspace.area()
            ),
            1,
            DARK_GREY,
        );
    }
    if sets.len() > legend_rows {
        c.text_px(
            c.margin as i64 + 300,
            y,
            &format!("... and {} more sets", sets.len() - legend_rows),
            1,
            DARK_GREY,
        );
    }
    c.save(path)
}
