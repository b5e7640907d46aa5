//! The spacing d_lim is a hard constraint of the optimiser: no placement it
//! returns has two landmarks closer than d_lim, on the shipped scenes (with
//! the default d_lim when the scene sets none) and on random scenes, for the
//! GA, the hill climber and the sweep, inside and on the border.

use crate::common;

use glam::DVec2;
use locspace::measures;
use locspace::optimize::sweep::{self, Hooks, SweepConfig};
use locspace::optimize::{
    Driver, Evaluator, Objective, PlacementMode, Rng, Space, default_min_distance, hill_climb,
};
use locspace::output::sweep::SweepFolder;
use locspace::scene::{Scene, parse_scene};
use locspace::{BackendChoice, Engine, SceneOverrides};
use std::path::Path;
use std::process::Command;

fn shipped(name: &str) -> std::path::PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR"))
        .join("scenes")
        .join(name)
}

fn d_min(landmarks: &[[f64; 2]]) -> f64 {
    let p: Vec<DVec2> = landmarks.iter().map(|&[x, y]| DVec2::new(x, y)).collect();
    measures::d_min(&p).unwrap_or(f64::INFINITY)
}

/// The defect (issue 11): on an office-like scene with no `min_distance`,
/// inside placement of 10 landmarks, the best placement stacked landmarks in
/// pairs on one spot (d_min = 0). Now the command line fills d_lim with its
/// default, prints it, records it, and every best placement keeps it.
#[test]
fn optimizer_stacked_landmarks_on_one_spot() {
    let path = shipped("corridor.toml");
    let scene = Scene::load(&path, &SceneOverrides::default()).unwrap();
    assert_eq!(scene.optimize.min_distance, None, "a scene without d_lim");
    let d_lim = default_min_distance(&scene);
    // 2% of the 18 x 8 box's diagonal (19.70), to three digits.
    assert_eq!(d_lim, 0.394);
    let tmp = tempfile::tempdir().unwrap();
    let out = tmp.path().join("o");
    let o = Command::new(env!("CARGO_BIN_EXE_locspace-gpu"))
        .arg("optimize")
        .arg(&path)
        .args(["--placement", "inside", "--landmarks", "9..10"])
        .args(["--budget", "300", "--population", "12", "--seed", "1"])
        .args(["--resolution", "32", "--search-resolution", "32"])
        .args(["--theta-step", "15", "--backend", "cpu", "--out"])
        .arg(&out)
        .output()
        .unwrap();
    let stdout = String::from_utf8_lossy(&o.stdout);
    assert_eq!(
        o.status.code(),
        Some(0),
        "{stdout}{}",
        String::from_utf8_lossy(&o.stderr)
    );
    assert!(
        stdout.contains(
            "spacing     landmarks at least 0.394 apart (d_lim; default: 2% of the workspace diagonal)"
        ),
        "{stdout}"
    );
    let results: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(out.join("results.json")).unwrap()).unwrap();
    assert_eq!(results["config"]["d_lim"].as_f64(), Some(d_lim));
    let rows = results["results"].as_array().unwrap();
    assert_eq!(rows.len(), 2);
    for r in rows {
        let lm: Vec<[f64; 2]> = serde_json::from_value(r["landmarks"].clone()).unwrap();
        assert_eq!(lm.len() as u64, r["n"].as_u64().unwrap());
        let d = d_min(&lm);
        assert!(d >= d_lim, "n = {}: d_min {d} < d_lim {d_lim}", r["n"]);
        assert_eq!(r["measures"]["k_factor"].as_f64(), Some(1.0));
        // The scene file of the placement keeps the spacing it was placed
        // under, and reads back with the same landmarks.
        let best = Scene::load(
            &out.join(r["scene_file"].as_str().unwrap()),
            &SceneOverrides::default(),
        )
        .unwrap();
        assert_eq!(best.optimize.min_distance, Some(d_lim));
        let back: Vec<[f64; 2]> = best.landmarks.iter().map(|l| [l.pos.x, l.pos.y]).collect();
        assert_eq!(back, lm);
    }
    // --quiet prints nothing, the spacing line included.
    let o = Command::new(env!("CARGO_BIN_EXE_locspace-gpu"))
        .arg("optimize")
        .arg(&path)
        .args(["--placement", "inside", "--landmarks", "3", "--quiet"])
        .args(["--budget", "20", "--population", "4", "--resolution", "16"])
        .args(["--theta-step", "30", "--backend", "cpu", "--out"])
        .arg(tmp.path().join("q"))
        .output()
        .unwrap();
    assert_eq!(o.status.code(), Some(0));
    assert!(o.stdout.is_empty());
}

/// A random scene on a small grid (resolution 24 to 32, theta step 10 or
/// 15 degrees), without landmarks of its own.
fn small_random_scene(seed: u64) -> Scene {
    let mut r = Rng::new(seed ^ 0x5eed);
    let res = 24 + r.below(9) as u32;
    let step = [10.0, 15.0][r.below(2)];
    let s = common::random_scene(seed, res);
    let ov = SceneOverrides {
        theta_step_deg: Some(step),
        ..Default::default()
    };
    parse_scene(&s.to_toml(), "random", &ov).unwrap()
}

/// No placement the GA or the hill climber returns breaks the spacing, on
/// random scenes, inside and on the border, with d_lim from the default to
/// five times it, and n from 2 to 9.
#[test]
fn no_returned_placement_violates_the_spacing() {
    let mut checked = 0;
    for seed in 0..10u64 {
        let scene = small_random_scene(seed);
        let mut r = Rng::new(seed);
        let d_lim = default_min_distance(&scene) * r.range(1.0, 5.0);
        let engine = Engine::new(&scene, BackendChoice::Cpu, None).unwrap();
        let mut ev = Evaluator::new(&engine, Objective::Cost, Some(d_lim));
        for mode in [PlacementMode::Inside, PlacementMode::Border] {
            let space = Space::new(&scene, mode).with_min_distance(Some(d_lim));
            let n = 2 + r.below(8);
            let budget = 150 + r.below(150) as u64;
            let mut ga = Driver::new(&space, n, 8, budget, Rng::new(seed)).unwrap();
            while !ga.done() {
                ga.step(&mut ev).unwrap();
            }
            let ga_best = ga.best().unwrap().clone();
            let hc_best = hill_climb(&space, &mut ev, n, budget, seed).unwrap();
            for (who, m) in [("GA", &ga_best), ("climber", &hc_best)] {
                let d = measures::d_min(&m.positions()).unwrap();
                assert!(
                    d >= d_lim,
                    "seed {seed} {mode:?} n = {n} {who}: d_min {d} < d_lim {d_lim}"
                );
                assert!(space.keeps_spacing(&m.genes));
                assert!(m.value >= 0.0, "a spaced placement ranks by its objective");
                if mode == PlacementMode::Border {
                    for g in &m.genes {
                        let off = scene.workspace.boundary_distance(g.pos()).0;
                        assert!(off <= scene.snap_tolerance(), "seed {seed}: off the wall");
                    }
                }
                checked += 1;
            }
        }
    }
    assert_eq!(checked, 40);
}

struct Never;
impl Hooks for Never {}

/// The sweep keeps the spacing too (its runs are GA runs with the config's
/// d_lim as the space's constraint), on random scenes, both placements.
#[test]
fn sweep_placements_keep_the_spacing_on_random_scenes() {
    let tmp = tempfile::tempdir().unwrap();
    for seed in 20..24u64 {
        let scene = small_random_scene(seed);
        let d_lim = 3.0 * default_min_distance(&scene);
        let cfg = SweepConfig {
            landmarks: vec![4, 7],
            modes: vec![PlacementMode::Inside, PlacementMode::Border],
            objective: Objective::Cost,
            seed,
            budget: 120,
            population: 8,
            search_resolution: None,
            d_lim: Some(d_lim),
            target: None,
            route: None,
            search: locspace::optimize::Search::Sampled,
            candidate_spacing: None,
            existing: None,
        };
        let out = sweep::run(
            sweep::new_state(&scene, cfg),
            BackendChoice::Cpu,
            None,
            &mut Never,
            &mut SweepFolder::fresh(&tmp.path().join(format!("s{seed}")), false).unwrap(),
        )
        .unwrap();
        assert_eq!(out.results.len(), 4);
        for r in &out.results {
            let d = d_min(&r.landmarks);
            assert!(
                d >= d_lim,
                "seed {seed} n = {} {:?}: d_min {d} < {d_lim}",
                r.n,
                r.placement
            );
            assert_eq!(r.measures.measures.k_factor, 1.0);
        }
    }
}

/// Spaced moves: sampling, a mutation and a mended crossover child keep
/// every pair at least d_lim apart when they can, and a candidate that
/// breaks it ranks below any that keeps it.
#[test]
fn spaced_moves_and_ranking() {
    let scene = Scene::load(&shipped("u_shape.toml"), &SceneOverrides::default()).unwrap();
    let d = 1.5;
    let space = Space::new(&scene, PlacementMode::Inside).with_min_distance(Some(d));
    let mut rng = Rng::new(4);
    for _ in 0..50 {
        let mut a = space.sample_placement(12, &mut rng).unwrap();
        assert!(space.keeps_spacing(&a));
        for i in 0..a.len() {
            a[i] = space.mutate_spaced(&a, i, &mut rng).unwrap();
            assert!(space.keeps_spacing(&a));
        }
        let b = space.sample_placement(12, &mut rng).unwrap();
        // A child of alternating genes, mended.
        let mut c: Vec<_> = (0..12)
            .map(|i| if i % 2 == 0 { a[i] } else { b[i] })
            .collect();
        space.mend(&mut c, &a, &mut rng).unwrap();
        assert!(space.keeps_spacing(&c));
    }
    // Ranking: a stacked pair ranks below every spaced placement, however
    // good its objective; nearer to d_lim ranks higher.
    let mut stacked = space.sample_placement(4, &mut rng).unwrap();
    stacked[1] = stacked[0];
    let mut near = stacked.clone();
    near[1].x = stacked[0].x + 0.9 * d;
    near[1].y = stacked[0].y;
    let r0 = space.rank(&stacked, 1e9);
    assert!((-2.0..0.0).contains(&r0), "{r0}");
    assert!(space.rank(&near, 0.0) > r0 && space.rank(&near, 0.0) < 0.0);
    let spaced = space.sample_placement(4, &mut rng).unwrap();
    assert_eq!(space.rank(&spaced, 0.0), 0.0);
    // Without a spacing, ranking is the objective and anything goes.
    let free = Space::new(&scene, PlacementMode::Inside);
    assert_eq!(free.rank(&stacked, 3.0), 3.0);
    assert!(free.keeps_spacing(&stacked));
    // A search that cannot keep it is refused, never answered: 12 landmarks
    // 5 apart do not fit in the 10 x 10 hall.
    let engine = Engine::new(
        &Scene::load(
            &shipped("u_shape.toml"),
            &SceneOverrides {
                resolution: Some(16),
                theta_step_deg: Some(30.0),
                ..Default::default()
            },
        )
        .unwrap(),
        BackendChoice::Cpu,
        None,
    )
    .unwrap();
    let mut ev = Evaluator::new(&engine, Objective::Cost, Some(5.0));
    let tight = Space::new(&scene, PlacementMode::Inside).with_min_distance(Some(5.0));
    let e = hill_climb(&tight, &mut ev, 12, 30, 1).unwrap_err();
    assert!(
        e.to_string().contains("no placement of 12 landmarks"),
        "{e}"
    );
}

/// The default d_lim of the shipped scenes: 2% of the bounding box's
/// diagonal, to three significant digits.
#[test]
fn default_min_distance_of_shipped_scenes() {
    for (name, want) in [
        ("u_shape.toml", 0.283),
        ("hexagon.toml", 0.794),
        // The map's free region, not the 30 x 15 m image: 29 x 14 m.
        ("warehouse.toml", 0.644),
    ] {
        let s = Scene::load(&shipped(name), &SceneOverrides::default()).unwrap();
        let (lo, hi) = s.workspace.bbox();
        let d = default_min_distance(&s);
        let exact = 0.02 * lo.distance(hi);
        assert!((d - exact).abs() <= 5e-3 * exact, "{name}: {d} vs {exact}");
        assert_eq!(d, format!("{d:.2e}").parse::<f64>().unwrap(), "{name}");
        assert_eq!(d, want, "{name}: 2% of {}", lo.distance(hi));
    }
}
