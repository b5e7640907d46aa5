//! `locspace-gpu check-route`: is a route safe with the markers the scene
//! has? Samples the route with the pose test, prints a summary, writes
//! route.json and route.png.

use anyhow::Result;
use clap::Args;
use locspace::grid::Grid;
use locspace::output::route::write_route;
use locspace::route::{Route, check_route};
use std::path::PathBuf;

/// Exit code when the route is valid but some of it is not localized.
pub const LOST_EXIT: i32 = 4;
/// Lost stretches listed in the summary.
const SHOWN: usize = 8;

#[derive(Args)]
#[command(
    mut_arg("scene", |a| a.required(true).index(1).help("Scene file (TOML)")),
    after_help = "\
The route file is CSV: a header x,y,theta_deg, then one pose per line (scene units, \
degrees; a UTF-8 byte-order mark, CRLF, empty lines and # comments are accepted). The \
robot drives straight from one pose to the next while its heading turns the short way; \
every densely sampled pose is judged with the pose test (the sensor along the heading: \
a [robot] pan is taken as 0).

Exit codes: 0 the whole route is localized; 4 some of it is not (route.json lists the lost \
stretches); 2 bad input: scene file, flags, or a route file with a malformed line, a pose \
outside the workspace or in an obstacle, or a straight drive through a wall (the message \
names the line); 1 any other failure.

Writes route.json (localized_fraction, lost stretches, every sample) and route.png."
)]
pub struct CheckRouteArgs {
    #[command(flatten)]
    pub scene: super::SceneArgs,
    /// Route file (CSV with the header x,y,theta_deg).
    #[arg(value_name = "ROUTE.csv", index = 2)]
    pub route: PathBuf,
    #[command(flatten)]
    pub backend: super::BackendArgs,
    #[command(flatten)]
    pub out: super::OutArgs,
}

pub fn run(a: CheckRouteArgs) -> Result<i32> {
    let scene = a.scene.load()?;
    let route = Route::load(&a.route, &scene)?;
    let grid = Grid::new(&scene)?;
    let generation = a.out.begin("check-route", "route", &a.scene, false)?;
    let check = check_route(&scene, &grid, &route)?;
    // The tint of route.png: cells of L in some orientation, for context.
    let engine = a.backend.engine(&scene)?;
    let build = engine.build(&scene.landmark_positions(), None)?;
    let g = &build.grid;
    let cells = g.cells();
    let somewhere: Vec<bool> = (0..cells)
        .map(|x| (0..g.layers).any(|k| build.localizable[k * cells + x] != 0))
        .collect();
    let map = locspace::map::backdrop::for_map(scene.map.as_ref())?;
    let (_, files) = generation.write(|s| {
        write_route(
            s.path(),
            &scene,
            g,
            Some(&somewhere),
            &route,
            &check,
            map.as_ref(),
        )
    })?;
    outln!("scene       {} ({})", scene.name, scene.origin);
    outln!(
        "route       {}: {} poses, length {:.3}, rotation {:.1} deg; {} samples judged by the pose test (l = {}, sensor along the heading, pan 0)",
        route.origin,
        route.poses.len(),
        check.length,
        check.rotation_deg,
        check.samples.len(),
        check.min_landmarks
    );
    outln!(
        "localized   {}% of the route (by length; turns on the spot by their samples)",
        locspace::fmt::percent(Some(check.localized_fraction), 1)
    );
    if check.lost.is_empty() {
        outln!("lost        none");
    } else {
        outln!(
            "lost        {} stretch{}, {:.3} long in all",
            check.lost.len(),
            if check.lost.len() == 1 { "" } else { "es" },
            check.lost_length
        );
        for l in check.lost.iter().take(SHOWN) {
            outln!(
                "            ({:.3}, {:.3}, {:.1} deg) -> ({:.3}, {:.3}, {:.1} deg): length {:.3}, turn {:.1} deg (lines {}-{})",
                l.from[0],
                l.from[1],
                l.from[2],
                l.to[0],
                l.to[1],
                l.to[2],
                l.length,
                l.rotation_deg,
                l.from_line,
                l.to_line
            );
        }
        if check.lost.len() > SHOWN {
            outln!(
                "            ... and {} more (route.json lists them all)",
                check.lost.len() - SHOWN
            );
        }
    }
    let names: Vec<String> = files.iter().map(|f| f.display().to_string()).collect();
    outln!("wrote       {}", names.join(", "));
    Ok(if check.fully_localized { 0 } else { LOST_EXIT })
}
