//! The live editor's incremental evaluation (`locspace::live`, issue 39)
//! against the full one it replaces: after every edit of a random sequence
//! (a marker moved, added, removed, the placement reordered, an undo back
//! to an earlier placement) on random scenes, the counts equal the counts
//! summed from zero, and the measures equal `evaluate`'s (the evaluator's
//! `measures`, which builds the layers with their sets) field for field;
//! the markers a voxel counts are its set's, and the headings a cell
//! localizes in are counted from the fresh counts.

use crate::common::{Rng, random_scene};
use glam::DVec2;
use locspace::live::Live;
use locspace::measures::Measures;
use locspace::optimize::{Evaluator, Objective};
use locspace::{BackendChoice, Engine, Scene};

/// A random point of W: on a wall a third of the time.
fn point(scene: &Scene, r: &mut Rng) -> DVec2 {
    let ws = &scene.workspace;
    if r.chance(0.33) {
        return ws.point_at_arc_length(r.range(0.0, ws.perimeter()));
    }
    let (lo, hi) = ws.bbox();
    loop {
        let p = DVec2::new(r.range(lo.x, hi.x), r.range(lo.y, hi.y));
        if ws.contains(p) {
            return p;
        }
    }
}

fn fresh(ev: &mut Evaluator, pos: &[DVec2]) -> Measures {
    Measures {
        component_list: Vec::new(),
        ..ev.measures(pos).unwrap()
    }
}

/// Compares the live state with a fresh evaluation of its placement.
fn check(scene: &Scene, engine: &Engine, live: &Live, ev: &mut Evaluator, r: &mut Rng, what: &str) {
    let pos = live.positions().to_vec();
    assert_eq!(live.measures(), &fresh(ev, &pos), "{what}: measures");
    let g = *engine.grid();
    let lms = engine.landmarks(&pos);
    let fps = engine.footprints(&lms).unwrap();
    let refs: Vec<&[u32]> = fps.iter().map(|f| f.as_slice()).collect();
    let layers = engine.layers(&refs, true).unwrap();
    assert!(live.counts() == layers.counts.as_slice(), "{what}: counts");
    let l = scene.sensors.min_landmarks as u8;
    for c in 0..g.cells() {
        let n = (0..g.layers)
            .filter(|&k| layers.counts[k * g.cells() + c] >= l)
            .count();
        assert_eq!(live.any_layers()[c] as usize, n, "{what}: cell {c}");
    }
    let sets = layers.sets.as_ref().unwrap();
    for _ in 0..50 {
        let (k, i, j) = (r.below(g.layers), r.below(g.ny), r.below(g.nx));
        let want: Vec<usize> = sets.of_voxel(layers.index(k, i, j)).collect();
        assert_eq!(
            live.counted_at(k, i, j),
            want,
            "{what}: voxel {k}, {i}, {j}"
        );
    }
}

#[test]
fn every_edit_measures_what_a_fresh_evaluation_measures() {
    for seed in 0..6u64 {
        let base = random_scene(0x11fe + seed, 40);
        let engine = Engine::new(&base, BackendChoice::Cpu, None).unwrap();
        let mut ev = Evaluator::new(&engine, Objective::Cost, base.optimize.min_distance);
        let mut live = Live::new(&engine, base.optimize.min_distance).unwrap();
        let mut r = Rng::new(seed);
        let mut pos = base.landmark_positions();
        let mut history: Vec<Vec<DVec2>> = Vec::new();
        live.set(&pos).unwrap();
        check(
            &base,
            &engine,
            &live,
            &mut ev,
            &mut r,
            &format!("seed {seed}, start"),
        );
        for step in 0..14 {
            history.push(pos.clone());
            let what = match r.below(6) {
                0 | 1 if !pos.is_empty() => {
                    let m = r.below(pos.len());
                    pos[m] = point(&base, &mut r);
                    "moved"
                }
                2 => {
                    pos.push(point(&base, &mut r));
                    "added"
                }
                3 if !pos.is_empty() => {
                    pos.remove(r.below(pos.len()));
                    "removed"
                }
                4 if pos.len() > 1 => {
                    pos.rotate_left(1);
                    "reordered"
                }
                _ => {
                    pos = history[r.below(history.len())].clone();
                    "undone"
                }
            };
            let pos_placed = locspace::live::placed(&base, &pos).unwrap();
            pos = pos_placed;
            let edit = live.set(&pos).unwrap();
            if what == "moved" {
                assert!(edit.computed <= 1, "{what}: {edit:?}");
            }
            if what == "reordered" {
                assert_eq!((edit.computed, edit.added), (0, 0), "{what}: {edit:?}");
            }
            check(
                &base,
                &engine,
                &live,
                &mut ev,
                &mut r,
                &format!("seed {seed}, step {step}, {what}"),
            );
        }
    }
}

/// A placement refused by the scene names the landmark: the 4xx the
/// server answers with comes from here.
#[test]
fn a_landmark_outside_w_is_refused_by_index() {
    let scene = Scene::load_or_default(None, &Default::default()).unwrap();
    let e =
        locspace::live::placed(&scene, &[DVec2::new(1.0, 1.0), DVec2::new(5.0, 8.0)]).unwrap_err();
    match &e {
        locspace::Error::Invalid { field, .. } => assert_eq!(field, "landmarks[1]", "{e}"),
        e => panic!("{e}"),
    }
}
