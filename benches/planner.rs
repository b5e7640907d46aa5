//! Region graph construction and a cross-map reliable query on a
//! 512 x 512 x 72 space (the U-shaped hall, 11 landmarks), without and with
//! a 45 degree pan. L is built once outside the timed part.

use criterion::{Criterion, criterion_group, criterion_main};
use locspace::graph::RegionGraph;
use locspace::planner::{Outcome, PlanOptions, Planner};
use locspace::robot::RobotSpace;
use locspace::scene::{PlanQuery, Robot};
use locspace::{BackendChoice, Engine, Scene, SceneOverrides};

fn bench(c: &mut Criterion) {
    let ov = SceneOverrides {
        resolution: Some(512),
        ..Default::default()
    };
    let base = Scene::default_scene(&ov).unwrap();
    let engine = Engine::new(&base, BackendChoice::Cpu, None).unwrap();
    let build = engine.build(&base.landmark_positions(), None).unwrap();
    let g = engine.env.grid;
    eprintln!("grid {} x {} x {}", g.nx, g.ny, g.layers);
    // West arm top to east arm top: across the whole U.
    let q = PlanQuery {
        start: [1.5, 9.0, 270f64.to_radians()],
        goal: [8.5, 9.0, 270f64.to_radians()],
        start_pan: 0.0,
        goal_pan: 0.0,
    };
    let mut group = c.benchmark_group("planner_512x512x72");
    group.sample_size(10);
    for pan_deg in [0.0f64, 45.0] {
        let mut scene = base.clone();
        scene.robot = Some(Robot {
            radius: 0.1,
            pan_limit: pan_deg.to_radians(),
        });
        let rs = RobotSpace::new(&scene, &g, &engine.env.free, &build.localizable).unwrap();
        let planner = Planner::new(&scene, &rs);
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
        group.bench_function(format!("robot_space_pan{pan_deg}"), |b| {
            b.iter(|| RobotSpace::new(&scene, &g, &engine.env.free, &build.localizable).unwrap())
        });
        group.bench_function(format!("graph_plus_query_pan{pan_deg}"), |b| {
            b.iter(|| {
                let rg = RegionGraph::build(&build.layers, &rs.sensor_loc).unwrap();
                let o = planner.plan(&q, &PlanOptions::default()).unwrap();
                (rg.graph.node_count(), matches!(o, Outcome::Found(_)))
            })
        });
    }
    group.bench_function("graph_only", |b| {
        b.iter(|| RegionGraph::build(&build.layers, &build.localizable).unwrap())
    });
    group.finish();
}

criterion_group!(benches, bench);
criterion_main!(benches);
