//! Region graph construction and a cross-map reliable query on a
//! 512 x 512 x 72 space (the U-shaped hall, 11 landmarks), without and with
//! a 45 degree pan. L is built once outside the timed part.
//!
//! `cargo bench --bench planner [-- NAME] [-- --quick]`: the cases run side
//! by side, rounds alternating; each prints its minimum and median
//! (benches/harness).

mod harness;

use locspace::graph::RegionGraph;
use locspace::planner::{Outcome, PlanOptions, Planner};
use locspace::robot::RobotSpace;
use locspace::scene::{PlanQuery, Robot};
use locspace::{BackendChoice, Engine, Scene, SceneOverrides};
use std::hint::black_box;

fn main() {
    let c = harness::Bench::from_args();
    let ov = SceneOverrides {
        resolution: Some(512),
        ..Default::default()
    };
    let base = Scene::default_scene(&ov).unwrap();
    let engine = Engine::new(&base, BackendChoice::Cpu, None).unwrap();
    let build = engine.build(&base.landmark_positions(), None).unwrap();
    let g = *engine.grid();
    eprintln!("grid {} x {} x {}", g.nx, g.ny, g.layers);
    // West arm top to east arm top: across the whole U.
    let q = PlanQuery {
        start: [1.5, 9.0, 270f64.to_radians()],
        goal: [8.5, 9.0, 270f64.to_radians()],
        start_pan: 0.0,
        goal_pan: 0.0,
    };
    // Each pan's robot space and planner, made before the cases that use them.
    let mut made = Vec::new();
    for pan_deg in [0.0f64, 45.0] {
        let mut scene = base.clone();
        scene.robot = Some(Robot {
            radius: 0.1,
            pan_limit: pan_deg.to_radians(),
        });
        let rs = RobotSpace::new(&scene, &g, engine.free(), &build.localizable).unwrap();
        made.push((pan_deg, scene, rs));
    }
    let planners: Vec<Planner> = made
        .iter()
        .map(|(_, scene, rs)| Planner::new(scene, rs))
        .collect();
    let mut group = c.group("planner_512x512x72");
    for ((pan_deg, scene, rs), planner) in made.iter().zip(&planners) {
        match planner.plan(&q, &PlanOptions::default()).unwrap() {
            Outcome::Found(p) => eprintln!(
                "pan {pan_deg}: length {:.2}, {} waypoints, {} raster steps, {} expanded, {:.3}s",
                p.total_length,
                p.waypoints.len(),
                p.raster_steps,
                p.expanded_nodes,
                p.seconds
            ),
            Outcome::NoPath(n) => eprintln!("pan {pan_deg}: no path: {}", n.reason),
        }
        group.bench(format!("robot_space_pan{pan_deg}"), || {
            black_box(RobotSpace::new(scene, &g, engine.free(), &build.localizable).unwrap());
        });
        group.bench(format!("graph_plus_query_pan{pan_deg}"), || {
            let rg = RegionGraph::build(&build.layers, &rs.sensor_loc).unwrap();
            let o = planner.plan(&q, &PlanOptions::default()).unwrap();
            black_box((rg.graph.node_count(), matches!(o, Outcome::Found(_))));
        });
    }
    group.bench("graph_only", || {
        black_box(RegionGraph::build(&build.layers, &build.localizable).unwrap());
    });
    group.finish();
}
