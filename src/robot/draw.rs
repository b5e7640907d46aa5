//! Pictures of the robot space for `build`: where the robot fits, how much
//! of the orientation circle is localizable there (with the pan), and the
//! robot-space components.

use super::RobotSpace;
use crate::error::Result;
use crate::measures::{NO_COMPONENT, label};
use crate::output::draw::{Canvas, DARK_GREY, GREY, WHITE, palette, ramp};
use crate::scene::Scene;
use glam::DVec2;
use std::path::{Path, PathBuf};

/// A canvas over the grid's extent.
pub fn grid_canvas(rs: &RobotSpace, pixels: u32) -> Canvas {
    let g = &rs.grid;
    let hi = g.to_scene(DVec2::new(g.nx as f64, g.ny as f64));
    Canvas::new(g.origin, hi, pixels, 40)
}

/// Fills cell (i, j).
pub fn fill_cell(c: &mut Canvas, rs: &RobotSpace, i: usize, j: usize, col: [u8; 3]) {
    let g = &rs.grid;
    let lo = g.to_scene(DVec2::new(j as f64, i as f64));
    let hi = g.to_scene(DVec2::new(j as f64 + 1.0, i as f64 + 1.0));
    c.fill_rect(lo, hi, col);
}

fn finish(c: &mut Canvas, scene: &Scene, title: &str, legend: &[(&str, [u8; 3])]) {
    c.workspace(&scene.workspace, 2.0);
    let labels: Vec<String> = (0..scene.landmarks.len())
        .map(|b| scene.landmark_label(b))
        .collect();
    c.landmarks(&scene.landmark_positions(), &labels);
    c.title(title);
    let y = c.img.height() as i64 - 14;
    let mut x = c.margin as i64;
    for (text, col) in legend {
        for dy in 0..8 {
            for dx in 0..8 {
                c.put(x + dx, y + dy, *col);
            }
        }
        c.text_px(x + 11, y, text, 1, DARK_GREY);
        x += 11 + 8 * text.len() as i64 + 16;
    }
}

/// Writes robot_projected.png and robot_components.png to `dir`.
pub fn write_pictures(dir: &Path, scene: &Scene, rs: &RobotSpace) -> Result<Vec<PathBuf>> {
    let g = &rs.grid;
    let cells = g.cells();
    let mut files = Vec::new();

    let mut c = grid_canvas(rs, 720);
    for i in 0..g.ny {
        for j in 0..g.nx {
            let x = i * g.nx + j;
            let col = if rs.allowed[x] == 0 {
                GREY
            } else {
                let n = (0..g.layers)
                    .filter(|&k| rs.robot_loc[k * cells + x] != 0)
                    .count();
                if n == 0 {
                    WHITE
                } else {
                    ramp(n as f64 / g.layers as f64)
                }
            };
            fill_cell(&mut c, rs, i, j, col);
        }
    }
    finish(
        &mut c,
        scene,
        &format!(
            "robot space: share of robot orientations localizable (r = {}, pan +-{} deg)",
            rs.radius,
            rs.pan_limit.to_degrees()
        ),
        &[
            ("robot does not fit", GREY),
            ("none", WHITE),
            ("few", ramp(0.05)),
            ("half", ramp(0.5)),
            ("all", ramp(1.0)),
        ],
    );
    let p = dir.join("robot_projected.png");
    c.save(&p)?;
    files.push(p);

    let comps = label(g, |x| rs.robot_loc[x] != 0);
    let labels = comps.labels(g);
    let mut rank = vec![usize::MAX; comps.count];
    for (r, id) in comps.by_size().into_iter().enumerate() {
        rank[id] = r;
    }
    let mut c = grid_canvas(rs, 720);
    for i in 0..g.ny {
        for j in 0..g.nx {
            let x = i * g.nx + j;
            let best = (0..g.layers)
                .map(|k| labels[k * cells + x])
                .filter(|&l| l != NO_COMPONENT)
                .map(|l| rank[l as usize])
                .min();
            let col = match best {
                _ if rs.allowed[x] == 0 => GREY,
                None => WHITE,
                Some(r) => palette(r),
            };
            fill_cell(&mut c, rs, i, j, col);
        }
    }
    finish(
        &mut c,
        scene,
        &format!(
            "robot-space components: {} (cell coloured by its largest one)",
            comps.count
        ),
        &[
            ("robot does not fit", GREY),
            ("not localizable", WHITE),
            ("largest", palette(0)),
            ("2nd", palette(1)),
            ("3rd", palette(2)),
        ],
    );
    let p = dir.join("robot_components.png");
    c.save(&p)?;
    files.push(p);
    Ok(files)
}
