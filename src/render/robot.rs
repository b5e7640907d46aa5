//! Pictures of the robot space (DESIGN.md section 5): where the robot fits
//! and how much of the orientation circle is localizable there (with the
//! pan), and the robot-space components. Returns canvases; never writes
//! files.

use super::backdrop::{self, NO_FIT_ON_MAP};
use super::canvas::Canvas;
use super::colour::{Color, GREY, WHITE, palette, ramp};
use super::layout::{Legend, figure, scale_legend};
use crate::fmt::deg;
use crate::map::backdrop::Backdrop;
use crate::measures::{NO_COMPONENT, label};
use crate::robot::RobotSpace;
use crate::scene::Scene;

/// Pixels along the longer side of the map, and its margin.
const MAP_PIXELS: u32 = 720;
const MAP_MARGIN: u32 = 24;
const NO_FIT: Color = GREY;

/// The map with cells coloured by `colour`, the walls and the landmarks.
/// Over a map, the cells where the robot does not fit are tinted where
/// the map is free and show the map elsewhere, and cells that are not
/// localizable show the map.
fn map<F>(scene: &Scene, rs: &RobotSpace, backdrop: Option<&Backdrop>, colour: F) -> Canvas
where
    F: Fn(usize) -> Color + Sync,
{
    let g = &rs.grid;
    let pixels = backdrop::picture_pixels(MAP_PIXELS, g, backdrop.is_some());
    let mut c = Canvas::over_grid(g, pixels, MAP_MARGIN);
    match backdrop {
        None => c.raster_cells(g, |x| Some(colour(x))),
        Some(b) => {
            backdrop::draw(&mut c, b);
            c.raster_cells(g, |x| match colour(x) {
                NO_FIT => {
                    let centre = g.cell_center(x / g.nx, x % g.nx);
                    (b.class_at(centre) == Some(crate::map::Pixel::Free)).then_some(NO_FIT_ON_MAP)
                }
                WHITE => None,
                col => Some(col),
            });
        }
    }
    c.workspace(&scene.workspace, if backdrop.is_some() { 1.0 } else { 2.0 });
    let labels: Vec<String> = (0..scene.landmarks.len())
        .map(|b| scene.landmark_label(b))
        .collect();
    c.landmarks(&scene.landmark_positions(), &labels);
    c
}

/// Key of what is neither localizable nor drawn in colour: white and grey,
/// or over a map the tint and the map's colours.
fn ground_legend(backdrop: Option<&Backdrop>, none: &str) -> Vec<Legend> {
    if backdrop.is_none() {
        return vec![
            Legend::Swatch(WHITE, none.into()),
            Legend::Swatch(NO_FIT, "robot does not fit".into()),
        ];
    }
    let mut v = vec![Legend::Swatch(NO_FIT_ON_MAP, "robot does not fit".into())];
    v.extend(backdrop::legend());
    v
}

fn subtitle(scene: &Scene, rs: &RobotSpace) -> Vec<String> {
    vec![format!(
        "{}: robot radius {}, pan +-{} deg; north up",
        scene.name,
        rs.radius,
        deg(rs.pan_limit.to_degrees())
    )]
}

/// robot_projected: per cell where the robot fits, the share of robot
/// orientations in which it is localizable.
pub fn projected(scene: &Scene, rs: &RobotSpace, backdrop: Option<&Backdrop>) -> Canvas {
    let g = &rs.grid;
    let cells = g.cells();
    let c = map(scene, rs, backdrop, |x| {
        if rs.allowed[x] == 0 {
            return NO_FIT;
        }
        let n = (0..g.layers)
            .filter(|&k| rs.robot_loc[k * cells + x] != 0)
            .count();
        if n == 0 {
            WHITE
        } else {
            ramp(n as f64 / g.layers as f64)
        }
    });
    let mut legend = vec![
        Legend::Heading("Robot orientations in which".into()),
        Legend::Heading("the robot is localizable".into()),
        Legend::Bar(ramp, vec![(0.0, "few".into()), (1.0, "all".into())]),
    ];
    legend.extend(ground_legend(backdrop, "none"));
    legend.extend(scale_legend(&c));
    figure(
        "Robot space: share of robot orientations localizable",
        &subtitle(scene, rs),
        &c,
        &legend,
    )
}

/// robot_components: each cell in the colour of the largest robot-space
/// component it is part of in some orientation.
pub fn components(scene: &Scene, rs: &RobotSpace, backdrop: Option<&Backdrop>) -> Canvas {
    let g = &rs.grid;
    let cells = g.cells();
    let comps = label(g, |x| rs.robot_loc[x] != 0);
    let labels = comps.labels(g);
    let mut rank = vec![usize::MAX; comps.count];
    for (r, id) in comps.by_size().into_iter().enumerate() {
        rank[id] = r;
    }
    let c = map(scene, rs, backdrop, |x| {
        let best = (0..g.layers)
            .map(|k| labels[k * cells + x])
            .filter(|&l| l != NO_COMPONENT)
            .map(|l| rank[l as usize])
            .min();
        match best {
            _ if rs.allowed[x] == 0 => NO_FIT,
            None => WHITE,
            Some(r) => palette(r),
        }
    });
    let mut legend = vec![Legend::Heading("Components, largest first".into())];
    for (r, name) in ["largest", "2nd", "3rd"]
        .iter()
        .enumerate()
        .take(comps.count)
    {
        legend.push(Legend::Swatch(palette(r), (*name).into()));
    }
    legend.extend(ground_legend(backdrop, "not localizable"));
    legend.extend([
        Legend::Gap,
        Legend::Text("A cell shows the largest".into()),
        Legend::Text("component it is part of".into()),
        Legend::Text("in some orientation.".into()),
    ]);
    legend.extend(scale_legend(&c));
    figure(
        &format!("Robot-space components: {}", comps.count),
        &subtitle(scene, rs),
        &c,
        &legend,
    )
}
