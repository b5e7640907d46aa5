//! The search over candidate markers (issue 29): every exact incremental
//! change equals a full evaluation of the changed placement, the bound is
//! never below a placement found, and on tiny cases exhaustive search
//! confirms the bound and finds what the search finds.

use crate::common;
use glam::DVec2;
use locspace::optimize::score::bound::Bound;
use locspace::optimize::score::candidates::{CandidateSet, Footprints};
use locspace::optimize::score::coverage::Coverage;
use locspace::optimize::search::lattice::{Lattice, exhaustive};
use locspace::optimize::{Evaluator, Objective, PlacementMode, Rng, Space};
use locspace::route::{Route, parse_route};
use locspace::{BackendChoice, Engine, Scene, SceneOverrides};
use std::path::PathBuf;

/// The additive objectives (all but cost).
const ADDITIVE: [Objective; 6] = [
    Objective::Volume,
    Objective::Projected,
    Objective::Secure,
    Objective::Accuracy,
    Objective::Roi,
    Objective::Route,
];

/// A region of interest and a route for a scene: the middle third of its
/// bounding box, and a route through free cell centres.
fn with_focus(s: &Scene) -> (Scene, Route) {
    let (lo, hi) = s.workspace.bbox();
    let (a, b) = (lo + (hi - lo) / 3.0, lo + (hi - lo) * 2.0 / 3.0);
    let mut text = s.to_toml();
    text.push_str(&format!(
        "\n[[roi]]\npolygon = [[{}, {}], [{}, {}], [{}, {}], [{}, {}]]\n",
        a.x, a.y, b.x, a.y, b.x, b.y, a.x, b.y
    ));
    let scene = locspace::scene::parse_scene(&text, "focus", &SceneOverrides::default()).unwrap();
    let mut rng = Rng::new(9);
    let mut csv = String::from("x,y,theta_deg\n");
    let mut k = 0;
    while k < 6 {
        let p = DVec2::new(rng.range(lo.x, hi.x), rng.range(lo.y, hi.y));
        if s.workspace.contains(p) {
            csv.push_str(&format!("{},{},{}\n", p.x, p.y, rng.range(0.0, 360.0)));
            k += 1;
        }
    }
    let route = parse_route(csv.as_bytes(), "route.csv", &scene.workspace).unwrap_or(Route {
        origin: "route.csv".into(),
        poses: Vec::new(),
    });
    (scene, route)
}

/// The candidates of `mode` every `spacing`, with their footprints.
fn candidates(
    engine: &Engine,
    s: &Scene,
    mode: PlacementMode,
    spacing: f64,
) -> (CandidateSet, Footprints) {
    let space = Space::new(s, mode);
    let set = CandidateSet::new(&space, spacing).unwrap();
    let fp = set.footprints(engine).unwrap();
    (set, fp)
}

fn evaluator<'e>(engine: &'e Engine, s: &Scene, o: Objective, route: &Route) -> Evaluator<'e> {
    let ev = Evaluator::new(engine, o, None).with_roi(&s.roi).unwrap();
    if route.poses.len() >= 2 {
        ev.with_route(route).unwrap()
    } else {
        ev
    }
}

fn close(a: f64, b: f64) -> bool {
    (a - b).abs() <= 1e-9 * a.abs().max(b.abs()).max(1e-300)
}

/// Random adds and removes on `s`: each change's exact gain, applied,
/// equals the full evaluation of the changed placement.
fn check_gains(s: &Scene, seed: u64, steps: usize) {
    let (s, route) = with_focus(s);
    let engine = Engine::new(&s, BackendChoice::Cpu, None).unwrap();
    let spacing = 2.0 * engine.grid().h;
    for mode in [PlacementMode::Border, PlacementMode::Inside] {
        let (set, fp) = candidates(&engine, &s, mode, spacing);
        let pos = set.positions();
        for o in ADDITIVE {
            if o == Objective::Route && route.poses.len() < 2 {
                continue;
            }
            let mut ev = evaluator(&engine, &s, o, &route);
            let l = engine.min_landmarks();
            let focus = (engine.workspace(), &s.roi[..], Some(&route));
            let mut cov = Coverage::new(&fp, &pos, engine.grid(), o, l, None, 8, focus).unwrap();
            let mut rng = Rng::new(seed * 31 + o as u64);
            for step in 0..steps {
                let placed = cov.placed();
                let before = cov.raw();
                let remove = !placed.is_empty() && (placed.len() >= 8 || rng.chance(0.35));
                let gain = if remove {
                    let c = placed[rng.below(placed.len())];
                    let slot = cov.slot_of(c).unwrap();
                    let g = cov.remove_gain(slot);
                    cov.remove(slot);
                    g
                } else {
                    let free: Vec<usize> = (0..set.len())
                        .filter(|c| cov.slot_of(*c).is_none())
                        .collect();
                    let c = free[rng.below(free.len())];
                    let g = cov.add_gain(c);
                    cov.add(c).unwrap();
                    g
                };
                let now: Vec<DVec2> = cov.placed().iter().map(|&c| pos[c]).collect();
                let full = ev.evaluate(&now).unwrap().fitness.value;
                let predicted = cov.unscaled_value(before + gain);
                assert!(
                    close(predicted, full) && close(cov.value(), full),
                    "seed {seed} {mode:?} {o:?} step {step} (remove {remove}): gain {gain} predicts {predicted}, coverage says {}, full evaluation {full}",
                    cov.value()
                );
            }
        }
    }
}

#[test]
fn every_exact_gain_equals_a_full_evaluation_on_random_scenes() {
    for seed in 0..5 {
        check_gains(&common::random_scene(seed, 20), seed, 14);
    }
}

/// Issue 37 item 0: with several sensors a footprint holds a plane of
/// words per sensor (its cells' disjoint layer ranges), which the search
/// over candidates read as cells past the grid's end (a panic). Every
/// exact change equals a full evaluation on scenes with 2 to 4 sensors,
/// for every additive objective, border and inside.
#[test]
fn every_exact_gain_equals_a_full_evaluation_with_several_sensors() {
    let mut multi = 0;
    for seed in 0..10 {
        let s = common::random_sensors_scene(300 + seed, 20);
        if s.sensors.list.len() < 2 {
            continue;
        }
        multi += 1;
        check_gains(&s, seed, 10);
    }
    assert!(multi >= 4, "only {multi} scenes with several sensors");
}

/// With several sensors the bound is never below the exhaustive optimum
/// of a handful of candidates, for every additive objective.
#[test]
fn with_several_sensors_the_bound_is_never_below_the_exhaustive_optimum() {
    let mut cases = 0;
    for seed in 0..10 {
        let base = common::random_sensors_scene(300 + seed, 16);
        if base.sensors.list.len() < 2 {
            continue;
        }
        let (s, route) = with_focus(&base);
        let engine = Engine::new(&s, BackendChoice::Cpu, None).unwrap();
        let (set, fp) = candidates(&engine, &s, PlacementMode::Border, 4.0 * engine.grid().h);
        let pos = set.positions();
        let l = engine.min_landmarks();
        let focus = (engine.workspace(), &s.roi[..], Some(&route));
        for o in ADDITIVE {
            if o == Objective::Route && route.poses.len() < 2 {
                continue;
            }
            let b = Bound::new(&fp, engine.grid(), o, l, focus).unwrap();
            for n in 1..=3usize {
                if locspace::optimize::search::lattice::binomial(pos.len() as u64, n as u64)
                    > 50_000
                {
                    continue;
                }
                let cov = Coverage::new(&fp, &pos, engine.grid(), o, l, None, n, focus).unwrap();
                let mut all = Lattice::new(cov, &pos, None);
                let (best, _) = exhaustive(&mut all, n, u64::MAX).unwrap();
                let opt = all.cov.unscaled_value(best);
                let bound = b.bound(n, opt);
                assert!(
                    bound >= opt,
                    "seed {seed} {o:?} n {n}: bound {bound} below the optimum {opt}"
                );
                cases += 1;
            }
        }
    }
    assert!(cases >= 20, "only {cases} cases");
}

fn root() -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR"))
}

#[test]
fn every_exact_gain_equals_a_full_evaluation_on_the_warehouse_map() {
    let o = SceneOverrides {
        resolution: Some(40),
        ..Default::default()
    };
    let s = Scene::load(&root().join("scenes/warehouse.toml"), &o).unwrap();
    check_gains(&s, 1, 10);
}

/// The search's value on `s` for n markers, and its bound.
fn search_and_bound(
    s: &Scene,
    o: Objective,
    route: &Route,
    n: usize,
    spacing_cells: f64,
) -> Option<(f64, f64)> {
    let engine = Engine::new(s, BackendChoice::Cpu, None).unwrap();
    let (set, fp) = candidates(
        &engine,
        s,
        PlacementMode::Border,
        spacing_cells * engine.grid().h,
    );
    let pos = set.positions();
    let l = engine.min_landmarks();
    let focus = (engine.workspace(), &s.roi[..], Some(route));
    let cov = Coverage::new(&fp, &pos, engine.grid(), o, l, None, n, focus).ok()?;
    let mut lat = Lattice::new(cov, &pos, None);
    lat.search(n);
    let found = lat.cov.unscaled_value(lat.cov.raw());
    let b = Bound::new(&fp, engine.grid(), o, l, focus).unwrap();
    Some((found, b.bound(n, found)))
}

#[test]
fn the_bound_is_never_below_a_placement_found() {
    for seed in 0..6 {
        let (s, route) = with_focus(&common::random_scene(100 + seed, 18));
        for o in ADDITIVE {
            if o == Objective::Route && route.poses.len() < 2 {
                continue;
            }
            for n in [1, 3, 5] {
                let Some((found, bound)) = search_and_bound(&s, o, &route, n, 2.0) else {
                    continue;
                };
                assert!(
                    bound >= found,
                    "seed {seed} {o:?} n {n}: bound {bound} below the placement found {found}"
                );
            }
        }
    }
}

/// Tiny cases: at most 12 candidates (drawn in W), n at most 4. The
/// exhaustive optimum is at most the bound; the search finds it in at
/// least 95% of cases.
#[test]
fn on_tiny_cases_exhaustive_search_confirms_the_bound_and_the_search() {
    let (mut cases, mut found_opt) = (0, 0);
    let mut misses = Vec::new();
    for seed in 0..12 {
        let (s, route) = with_focus(&common::random_scene(200 + seed, 16));
        let engine = Engine::new(&s, BackendChoice::Cpu, None).unwrap();
        let space = Space::new(&s, PlacementMode::Inside);
        let mut rng = Rng::new(seed);
        let genes: Vec<_> = (0..12).map(|_| space.sample(&mut rng).unwrap()).collect();
        let set = CandidateSet {
            genes,
            spacing: 1.0,
            corners: 0,
            inside: 12,
            inside_spacing: None,
        };
        let fp = set.footprints(&engine).unwrap();
        let pos = set.positions();
        let l = engine.min_landmarks();
        let focus = (engine.workspace(), &s.roi[..], Some(&route));
        for o in ADDITIVE {
            if o == Objective::Route && route.poses.len() < 2 {
                continue;
            }
            let b = Bound::new(&fp, engine.grid(), o, l, focus).unwrap();
            for n in 1..=4 {
                let cov =
                    |n| Coverage::new(&fp, &pos, engine.grid(), o, l, None, n, focus).unwrap();
                let mut lat = Lattice::new(cov(n), &pos, None);
                lat.search(n);
                let got = lat.cov.raw();
                let mut all = Lattice::new(cov(n), &pos, None);
                let (best, _) = exhaustive(&mut all, n, u64::MAX).unwrap();
                assert!(got <= best + 1e-9, "the search beat exhaustive search");
                let opt = all.cov.unscaled_value(best);
                let bound = b.bound(n, opt);
                assert!(
                    bound >= opt,
                    "seed {seed} {o:?} n {n}: bound {bound} below the optimum {opt}"
                );
                cases += 1;
                if got >= best - 1e-9 {
                    found_opt += 1;
                } else {
                    misses.push((seed, o, n, got, best));
                }
            }
        }
    }
    assert!(
        found_opt as f64 >= 0.95 * cases as f64,
        "the search found the optimum in {found_opt} of {cases} cases; missed {misses:?}"
    );
}

/// Border candidates lie on W's boundary every spacing, every corner
/// among them; inside, a lattice in W as well.
#[test]
fn candidates_are_every_corner_and_a_point_every_spacing_along_the_walls() {
    let s = Scene::load(
        &root().join("scenes/u_shape.toml"),
        &SceneOverrides::default(),
    )
    .unwrap();
    let space = Space::new(&s, PlacementMode::Border);
    let set = CandidateSet::new(&space, 0.5).unwrap();
    let per = s.workspace.perimeter();
    let corners = s.workspace.edges().len();
    assert_eq!(set.corners, corners);
    // Every edge gets ceil(len / spacing) - 1 points beside its corner.
    let want: usize = s
        .workspace
        .edges()
        .iter()
        .map(|e| (e.a.distance(e.b) / 0.5).ceil() as usize)
        .sum();
    assert_eq!(set.len(), want, "perimeter {per}");
    for g in &set.genes {
        let d = s.workspace.boundary_distance(g.pos()).0;
        assert!(d < 1e-6, "{g:?} is {d} from the walls");
    }
    let inside = CandidateSet::new(&Space::new(&s, PlacementMode::Inside), 0.5).unwrap();
    assert!(inside.len() > set.len());
    assert!(inside.genes.iter().all(|g| s.workspace.contains(g.pos())));
}

/// Issue 42 item 4: on a map, candidates lie on the fitted walls, each
/// facing its wall's real normal, and corners only where the walls turn.
/// A 10 x 10 m map at 0.05 m whose south wall runs at 30 degrees (a pixel
/// staircase): the candidates along it face within 5 degrees of its
/// normal (120 degrees), lie on W's boundary, and the corners are the
/// outline's few real ones, not the staircase's hundreds.
#[test]
fn candidates_on_a_30_degree_wall_face_its_normal() {
    const RES: f64 = 0.05;
    const N: usize = 200;
    let tan = 30f64.to_radians().tan();
    let free = |x: f64, y: f64| (1.0..=9.0).contains(&x) && y <= 9.0 && y >= 1.0 + (x - 1.0) * tan;
    let mut pgm = format!("P5\n{N} {N}\n255\n").into_bytes();
    for row in (0..N).rev() {
        for col in 0..N {
            let (x, y) = ((col as f64 + 0.5) * RES, (row as f64 + 0.5) * RES);
            pgm.push(if free(x, y) { 254 } else { 0 });
        }
    }
    let tmp = tempfile::tempdir().unwrap();
    std::fs::write(tmp.path().join("slant.pgm"), pgm).unwrap();
    let yaml = tmp.path().join("slant.yaml");
    std::fs::write(
        &yaml,
        "image: slant.pgm\nresolution: 0.05\norigin: [0.0, 0.0, 0.0]\nnegate: 0\noccupied_thresh: 0.65\nfree_thresh: 0.196\nmode: trinary\n",
    )
    .unwrap();
    let s = Scene::from_map_yaml(&yaml, &SceneOverrides::default()).unwrap();
    let space = Space::new(&s, PlacementMode::Border);
    let set = CandidateSet::new(&space, 0.25).unwrap();
    assert!(
        set.corners <= 8,
        "{} corners: the staircase's steps taken for corners",
        set.corners
    );
    let dir = DVec2::new(1.0, tan).normalize();
    let mut on_slant = 0;
    for g in &set.genes {
        let p = g.pos();
        assert!(s.workspace.on_boundary(p), "{p:?} is not on a wall");
        let off = p - DVec2::new(1.0, 1.0);
        let (along, across) = (off.dot(dir), off.perp_dot(dir).abs());
        if across > 0.1 || !(1.5..=7.5).contains(&along) {
            continue;
        }
        on_slant += 1;
        let normal = locspace::scene::wall_normal(&s.workspace, p).expect("a wall's normal");
        let diff = (normal.to_degrees() - 120.0).rem_euclid(360.0);
        let diff = diff.min(360.0 - diff);
        assert!(
            diff <= 5.0,
            "the marker at {p:?} faces {} deg, its wall's normal 120",
            normal.to_degrees()
        );
    }
    assert!(
        on_slant >= 20,
        "only {on_slant} candidates on the slanted wall"
    );
}
