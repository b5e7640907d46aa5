//! The objectives a user accepts (issue 11): accuracy, regions of interest
//! and routes, each equal to a direct computation on small cases, and a
//! placement optimised for a route localizes more of it than one optimised
//! for volume.

use glam::DVec2;
use locspace::optimize::score::evaluator::{RouteSpec, roi_cells, route_voxels};
use locspace::optimize::{
    Driver, DriverParams, Evaluator, Job, Objective, PlacementMode, Rng, Scored, Space,
};
use locspace::route::{Route, check_route, parse_route, weighted_samples};
use locspace::scene::parse_scene;
use locspace::visibility::LayerRange;
use locspace::{BackendChoice, Engine, Scene, SceneOverrides};

const ROOM: &str = r#"
name = "room with a pillar"
[workspace]
outer = [[0, 0], [10, 0], [10, 8], [0, 8]]
holes = [[[4, 3], [6, 3], [6, 5], [4, 5]]]
[sensor]
range = RANGE
fov_deg = 120
min_landmarks = L
[grid]
resolution = 30
theta_step_deg = 10
[[roi]]
polygon = [[0, 0], [5, 0], [5, 3], [0, 3]]
name = "dock"
[[roi]]
polygon = [[8, 5], [10, 5], [10, 8], [8, 8]]
"#;

fn room(range: &str, l: u32) -> Scene {
    let text = ROOM.replace("RANGE", range).replace("L", &l.to_string());
    parse_scene(&text, "<room>", &SceneOverrides::default()).unwrap()
}

fn placements(s: &Scene, n: usize, count: usize, seed: u64) -> Vec<Vec<DVec2>> {
    let space = Space::new(s, PlacementMode::Inside);
    let mut rng = Rng::new(seed);
    (0..count)
        .map(|_| {
            let g = space.sample_placement(n, &mut rng).unwrap();
            g.iter().map(|g| g.pos()).collect()
        })
        .collect()
}

/// `p` scored as a child of `base` (its counts derived from the base's).
fn child_of(ev: &mut Evaluator, base: &Scored, p: &[DVec2]) -> Scored {
    let job = Job {
        positions: p.to_vec(),
        base: Some(base),
    };
    ev.evaluate_batch(&[job]).unwrap().remove(0)
}

/// Accurate voxels by brute force: every localizable voxel, its landmarks
/// read from the footprints, every pair's angle by acos.
fn brute_accurate(engine: &Engine, positions: &[DVec2]) -> u64 {
    let build = engine.build(positions, None).unwrap();
    let g = engine.grid();
    let mut n = 0;
    for k in 0..g.layers {
        for i in 0..g.ny {
            for j in 0..g.nx {
                let c = i * g.nx + j;
                if build.localizable[k * g.cells() + c] == 0 {
                    continue;
                }
                let centre = g.cell_center(i, j);
                let seen: Vec<DVec2> = (0..positions.len())
                    .filter(|&b| {
                        LayerRange::from_word(build.footprints[b][c]).contains(k, g.layers)
                    })
                    .map(|b| (positions[b] - centre).normalize())
                    .collect();
                let good = seen.iter().enumerate().any(|(a, da)| {
                    seen[a + 1..].iter().any(|db| {
                        let ang = da.dot(*db).clamp(-1.0, 1.0).acos().to_degrees();
                        (30.0..=150.0).contains(&ang)
                    })
                });
                n += good as u64;
            }
        }
    }
    n
}

#[test]
fn accurate_volume_equals_brute_force_and_the_measures() {
    for (range, l) in [("inf", 2), ("4.0", 2), ("inf", 3)] {
        let s = room(range, l);
        let engine = Engine::new(&s, BackendChoice::Cpu, None).unwrap();
        let g = *engine.grid();
        let mut ev = Evaluator::new(&engine, Objective::Accuracy, None);
        for (t, pos) in placements(&s, 5, 4, 7).into_iter().enumerate() {
            let brute = brute_accurate(&engine, &pos);
            let want = brute as f64 * g.cell_area() * g.step;
            let scored = ev.evaluate(&pos).unwrap();
            let got = scored.fitness.measures.accurate_volume.unwrap();
            assert!(
                (got - want).abs() <= 1e-9 * want.max(1.0),
                "{range} l={l} #{t}: {got} vs {want}"
            );
            assert!((scored.fitness.value - want).abs() <= 1e-9 * want.max(1.0));
            let m = ev.measures(&pos).unwrap();
            assert!((m.accurate_volume.unwrap() - want).abs() <= 1e-9 * want.max(1.0));
            // Components are not needed for this objective, so not made;
            // the localizable voxels are counted all the same.
            assert_eq!(scored.fitness.measures.components, None);
            assert_eq!(scored.fitness.measures.cost, None);
            assert_eq!(
                scored.fitness.measures.localizable_voxels,
                m.localizable_voxels
            );
            assert_eq!(scored.fitness.measures.volume, m.volume);
            let frac = want / (s.workspace.area() * std::f64::consts::TAU);
            assert!((m.accurate_fraction.unwrap() - frac).abs() < 1e-12);
            if brute > 0 {
                let q = m.triangulation_quality.unwrap();
                assert!((q - brute as f64 / m.localizable_voxels as f64).abs() < 1e-12);
            }
        }
    }
}

/// A child derived from a base (one to three landmarks moved, now and then
/// onto another landmark's position) scores the accurate volume and the
/// good-pair layers of every cell the same as from scratch, with a finite
/// and an infinite range and with l = 2 and 3.
#[test]
fn accurate_volume_of_children_equals_fresh() {
    for (range, l) in [("5.0", 2), ("inf", 2), ("inf", 3), ("4.0", 3)] {
        let s = room(range, l);
        let engine = Engine::new(&s, BackendChoice::Cpu, None).unwrap();
        let mut ev = Evaluator::new(&engine, Objective::Accuracy, None);
        let space = Space::new(&s, PlacementMode::Inside);
        let mut rng = Rng::new(3);
        let mut base = ev.evaluate(&placements(&s, 6, 1, 11)[0]).unwrap();
        for step in 0..30 {
            let mut p = base.positions.clone();
            for _ in 0..1 + rng.below(3) {
                let i = rng.below(p.len());
                p[i] = if rng.below(6) == 0 {
                    p[rng.below(p.len())]
                } else {
                    space.sample(&mut rng).unwrap().pos()
                };
            }
            let child = child_of(&mut ev, &base, &p);
            let fresh = ev.evaluate(&p).unwrap();
            assert_eq!(child.fitness, fresh.fitness, "{range} l={l} step {step}");
            assert_eq!(child.accurate, fresh.accurate, "{range} l={l} step {step}");
            // With l = 2 a child of one or two changes keeps its counts
            // unmade until asked: counted (k = 1) and made, they are the
            // fresh ones.
            assert_eq!(
                child.voxels_at_least(1, l as u8).unwrap(),
                fresh.voxels_at_least(1, l as u8).unwrap(),
                "{range} l={l} step {step}"
            );
            // Every other child becomes the next base unmade.
            if step % 2 == 0 {
                assert_eq!(
                    child.counts().unwrap(),
                    fresh.counts().unwrap(),
                    "{range} l={l} step {step}"
                );
            }
            assert!(
                (child.fitness.measures.accurate_volume.unwrap()
                    - brute_accurate(&engine, &p) as f64
                        * engine.grid().cell_area()
                        * engine.grid().step)
                    .abs()
                    < 1e-9 * child.fitness.measures.accurate_volume.unwrap().max(1.0),
                "{range} l={l} step {step}"
            );
            base = child;
        }
    }
}

/// The volume objective's children (counts left unmade until asked, for
/// one or two changes) score as from scratch, and made, their counts are
/// the fresh ones, also when an unmade child is the next base.
#[test]
fn volume_of_children_equals_fresh() {
    for (range, l) in [("5.0", 2), ("inf", 3)] {
        let s = room(range, l);
        let engine = Engine::new(&s, BackendChoice::Cpu, None).unwrap();
        let mut ev = Evaluator::new(&engine, Objective::Volume, None);
        let space = Space::new(&s, PlacementMode::Inside);
        let mut rng = Rng::new(5);
        let mut base = ev.evaluate(&placements(&s, 5, 1, 13)[0]).unwrap();
        for step in 0..20 {
            let mut p = base.positions.clone();
            for _ in 0..1 + rng.below(3) {
                let i = rng.below(p.len());
                p[i] = space.sample(&mut rng).unwrap().pos();
            }
            let child = child_of(&mut ev, &base, &p);
            let fresh = ev.evaluate(&p).unwrap();
            assert_eq!(child.fitness, fresh.fitness, "{range} l={l} step {step}");
            for k in 1..=l as u8 {
                assert_eq!(
                    child.voxels_at_least(k, l as u8).unwrap(),
                    fresh.voxels_at_least(k, l as u8).unwrap(),
                    "{range} l={l} step {step} k={k}"
                );
            }
            if step % 3 == 0 {
                assert_eq!(
                    child.counts().unwrap(),
                    fresh.counts().unwrap(),
                    "{range} l={l} step {step}"
                );
            }
            base = child;
        }
    }
}

#[test]
fn scene_regions_of_interest_read_and_round_trip() {
    let s = room("inf", 2);
    assert_eq!(s.roi.len(), 2);
    assert_eq!(s.roi[0].name.as_deref(), Some("dock"));
    let back = parse_scene(&s.to_toml(), "<written>", &SceneOverrides::default()).unwrap();
    assert_eq!(back.roi, s.roi);
    let bad = ROOM.replace("RANGE", "inf").replace("L", "2").replace(
        "[[8, 5], [10, 5], [10, 8], [8, 8]]",
        "[[8, 5], [10, 8], [10, 5], [8, 8]]",
    );
    let e = parse_scene(&bad, "<bad>", &SceneOverrides::default()).unwrap_err();
    let msg = e.to_string();
    assert!(
        msg.contains("roi[1].polygon") && msg.contains("not simple"),
        "{msg}"
    );
}

#[test]
fn roi_objective_equals_brute_force() {
    for (range, l) in [("inf", 2), ("3.5", 1)] {
        let s = room(range, l);
        let engine = Engine::new(&s, BackendChoice::Cpu, None).unwrap();
        let g = *engine.grid();
        let mut ev = Evaluator::new(&engine, Objective::Roi, Some(0.5))
            .with_roi(&s.roi)
            .unwrap();
        let cells = roi_cells(&g, &s.workspace, &s.roi);
        for pos in placements(&s, 4, 4, 5) {
            let build = engine.build(&pos, None).unwrap();
            let (mut inside, mut hit) = (0u64, 0u64);
            for i in 0..g.ny {
                for j in 0..g.nx {
                    let c = g.cell_center(i, j);
                    let in_roi = (c.x <= 5.0 && c.y <= 3.0) || (c.x >= 8.0 && c.y >= 5.0);
                    assert_eq!(in_roi, cells.contains(&(i * g.nx + j)), "cell {i} {j}");
                    if !in_roi {
                        continue;
                    }
                    for k in 0..g.layers {
                        inside += 1;
                        hit += build.localizable[k * g.cells() + i * g.nx + j] as u64;
                    }
                }
            }
            let k = build.measures.k_factor;
            let d_lim_k = locspace::measures::k_factor(build.measures.d_min, Some(0.5));
            assert_eq!(k, 1.0);
            let want = d_lim_k * hit as f64 / inside as f64;
            let f = ev.evaluate(&pos).unwrap().fitness;
            assert!((f.value - want).abs() < 1e-12, "{} vs {want}", f.value);
            assert!((f.roi_fraction.unwrap() - hit as f64 / inside as f64).abs() < 1e-12);
        }
    }
}

const ROUTE: &str = "x,y,theta_deg\n1,1,0\n9,1,0\n9,7,90\n9,7,180\n1,7,180\n";

fn route(s: &Scene) -> Route {
    parse_route(ROUTE.as_bytes(), "<route>", &s.workspace).unwrap()
}

#[test]
fn route_objective_equals_brute_force() {
    let s = room("inf", 2);
    let engine = Engine::new(&s, BackendChoice::Cpu, None).unwrap();
    let g = *engine.grid();
    let r = route(&s);
    let mut ev = Evaluator::new(&engine, Objective::Route, None)
        .with_route(&r)
        .unwrap();
    let samples = weighted_samples(&g, &r).unwrap();
    let voxels = route_voxels(&g, &r).unwrap();
    assert_eq!(samples.len(), voxels.len());
    for pos in placements(&s, 5, 4, 9) {
        let build = engine.build(&pos, None).unwrap();
        let (mut total, mut good) = (0.0, 0.0);
        for (&(p, theta_deg, w), &(v, _)) in samples.iter().zip(&voxels) {
            // The voxel found by brute force: a closed cell holding p and
            // the layer whose closed interval holds theta.
            let (k, rest) = (v / g.cells(), v % g.cells());
            let (i, j) = (rest / g.nx, rest % g.nx);
            let lo = g.origin + DVec2::new(j as f64, i as f64) * g.h;
            assert!(p.x >= lo.x - 1e-12 && p.x <= lo.x + g.h + 1e-12, "{p}");
            assert!(p.y >= lo.y - 1e-12 && p.y <= lo.y + g.h + 1e-12, "{p}");
            let theta = theta_deg.to_radians();
            let d = locspace::planner::angdiff(theta, k as f64 * g.step).abs();
            assert!(d <= g.step / 2.0 + 1e-12, "{theta_deg} in layer {k}");
            total += w;
            if build.localizable[v] == 1 {
                good += w;
            }
        }
        let f = ev.evaluate(&pos).unwrap().fitness;
        assert!(
            (f.value - good / total).abs() < 1e-12,
            "{} vs {}",
            f.value,
            good / total
        );
        assert_eq!(f.route_fraction, Some(good / total));
    }
    // The spec a sweep saves gives the same route back.
    assert_eq!(RouteSpec::of(&r).route().poses.len(), r.poses.len());
}

/// A route along the room's south side, eastwards: a placement searched for
/// the route localizes more of it (by check-route's pose test) than one
/// searched for volume.
#[test]
fn a_placement_for_the_route_localizes_more_of_it_than_one_for_volume() {
    let text = r#"
[workspace]
outer = [[0, 0], [12, 0], [12, 12], [0, 12]]
[sensor]
range = 3.0
fov_deg = 90
min_landmarks = 2
[grid]
resolution = 36
theta_step_deg = 10
"#;
    let s = parse_scene(text, "<hall>", &SceneOverrides::default()).unwrap();
    let r = parse_route(b"x,y,theta_deg\n1,1,0\n11,1,0\n", "<route>", &s.workspace).unwrap();
    let engine = Engine::new(&s, BackendChoice::Cpu, None).unwrap();
    let space = Space::new(&s, PlacementMode::Inside).with_min_distance(Some(0.5));
    let mut fractions = Vec::new();
    for objective in [Objective::Volume, Objective::Route] {
        let mut ev = Evaluator::new(&engine, objective, Some(0.5))
            .with_route(&r)
            .unwrap();
        // What optimize runs for the objective.
        let mut ga = Driver::new(&space, 4, 16, 800, Rng::new(2))
            .unwrap()
            .with_params(DriverParams::for_objective(objective));
        while !ga.done() {
            ga.step(&mut ev).unwrap();
        }
        let best = ga.best().unwrap().positions();
        let placed = s.with_landmarks(&best).unwrap();
        let check = check_route(&placed, engine.grid(), &r).unwrap();
        eprintln!(
            "{}: route fraction on voxels {:?}, by the pose test {:.3}",
            objective.name(),
            ev.evaluate(&best).unwrap().fitness.route_fraction,
            check.localized_fraction
        );
        fractions.push(check.localized_fraction);
    }
    assert!(
        fractions[1] > fractions[0] + 0.2,
        "route {:.3} vs volume {:.3}",
        fractions[1],
        fractions[0]
    );
}
