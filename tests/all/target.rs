//! `optimize --target`: the fewest landmarks in the range whose best
//! placement reaches a value of the objective, n - 1 checked by exhaustive
//! search over a coarse candidate set; the n bracketed (fewer tried than
//! walking them, the same answer where the walk's is known); every n tried
//! listed; the answer over candidates lies on them, at or below its row's
//! bound; exit codes; resume after a stop.

use glam::DVec2;
use locspace::optimize::sweep::{self, Hooks, SweepConfig};
use locspace::optimize::{Evaluator, Objective, PlacementMode};
use locspace::output::sweep::SweepFolder;
use locspace::{BackendChoice, Engine, Scene, SceneOverrides};
use std::path::Path;

/// A 4 x 4 room, sensor range 1.6, two landmarks needed: one landmark
/// localizes nothing, and covering most of the floor takes several.
const ROOM: &str = r#"
name = "target room"
[workspace]
outer = [[0, 0], [4, 0], [4, 4], [0, 4]]
[sensor]
range = 1.6
fov_deg = 360
min_landmarks = 2
[grid]
resolution = 24
theta_step_deg = 30
[optimize]
placement = "inside"
"#;

fn room() -> Scene {
    locspace::scene::parse_scene(ROOM, "room", &SceneOverrides::default()).unwrap()
}

struct Never;
impl Hooks for Never {}

/// The best objective over every placement of `n` landmarks chosen among
/// `cands` (distinct points, so the spacing holds when they are far enough
/// apart, as the 0.8 spacing of the candidate set is).
fn exhaustive_best(ev: &mut Evaluator, cands: &[DVec2], n: usize) -> f64 {
    fn rec(
        ev: &mut Evaluator,
        cands: &[DVec2],
        n: usize,
        from: usize,
        chosen: &mut Vec<DVec2>,
        best: &mut f64,
    ) {
        if chosen.len() == n {
            let v = ev.evaluate(chosen).unwrap().fitness.value;
            *best = best.max(v);
            return;
        }
        for i in from..cands.len() {
            chosen.push(cands[i]);
            rec(ev, cands, n, i + 1, chosen, best);
            chosen.pop();
        }
    }
    let mut best = 0.0;
    rec(ev, cands, n, 0, &mut Vec::new(), &mut best);
    best
}

#[test]
fn target_returns_the_fewest_n_and_n_minus_one_cannot_reach_it() {
    let s = room();
    let target = 0.7;
    let cfg = SweepConfig {
        landmarks: (1..=7).collect(),
        modes: vec![PlacementMode::Inside],
        objective: Objective::Projected,
        seed: 2,
        budget: 240,
        population: 12,
        search_resolution: None,
        d_lim: Some(locspace::optimize::default_min_distance(&s)),
        target: Some(target),
        route: None,
        search: locspace::optimize::Search::Sampled,
        candidate_spacing: None,
        existing: None,
    };
    let tmp = tempfile::tempdir().unwrap();
    let dir = tmp.path().join("t");
    let o = sweep::run(
        sweep::new_state(&s, cfg.clone()),
        BackendChoice::Cpu,
        None,
        &mut Never,
        &mut SweepFolder::fresh(&dir, false).unwrap(),
    )
    .unwrap();
    let t = o.target.clone().expect("a target outcome");
    let f = t.fewest.expect("the target is reachable in the range");
    assert!(f >= 2, "one landmark localizes nothing with l = 2");
    // Every n tried is listed once; n - 1 was tried and missed, and so did
    // every n tried below the fewest (the bracket of n, issue 42 item 5).
    let mut ns: Vec<usize> = o.results.iter().map(|r| r.n).collect();
    ns.sort_unstable();
    ns.dedup();
    assert_eq!(ns.len(), o.results.len());
    assert!(ns.contains(&(f - 1)), "n = {} was not tried: {ns:?}", f - 1);
    let last = o.results.iter().find(|r| r.n == f).unwrap();
    assert!(last.value >= target, "{last:?}");
    assert_eq!(t.best_value, last.value);
    assert!(
        o.results
            .iter()
            .filter(|r| r.n < f)
            .all(|r| r.value < target)
    );
    // The returned placement reaches it when its scene file is built.
    let best = Scene::load(&dir.join(&t.scene_file), &SceneOverrides::default()).unwrap();
    let engine = Engine::new(&s, BackendChoice::Cpu, None).unwrap();
    let m = engine
        .build(&best.landmark_positions(), None)
        .unwrap()
        .measures;
    let projected = m.projected_area_fraction.unwrap();
    assert!((projected - last.value).abs() < 1e-12);
    assert!(projected >= target);
    // n - 1 cannot reach it: exhaustive over a 5 x 5 candidate set.
    let cands: Vec<DVec2> = (0..5)
        .flat_map(|i| (0..5).map(move |j| DVec2::new(0.4 + 0.8 * i as f64, 0.4 + 0.8 * j as f64)))
        .collect();
    let mut ev = Evaluator::new(&engine, Objective::Projected, cfg.d_lim);
    let e = exhaustive_best(&mut ev, &cands, f - 1);
    assert!(
        e < target,
        "{} landmarks reach {e} on the candidate set",
        f - 1
    );
    // results.json says it.
    let v: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(dir.join("results.json")).unwrap()).unwrap();
    assert_eq!(v["target"]["objective"], "projected");
    assert_eq!(v["target"]["value"], target);
    assert_eq!(v["target"]["fewest"], f);
    assert_eq!(v["results"].as_array().unwrap().len(), o.results.len());
}

use crate::common::bin;

fn optimize(scene: &Path, out: &Path, extra: &[&str]) -> std::process::Output {
    bin()
        .arg("optimize")
        .arg(scene)
        .args([
            "--objective",
            "projected",
            "--budget",
            "60",
            "--population",
            "8",
        ])
        .args(["--backend", "cpu", "--quiet", "--out"])
        .arg(out)
        .args(extra)
        .output()
        .unwrap()
}

fn json(p: &Path) -> serde_json::Value {
    serde_json::from_str(&std::fs::read_to_string(p).unwrap()).unwrap()
}

#[test]
fn cli_target_exit_codes_and_resume() {
    let tmp = tempfile::tempdir().unwrap();
    let scene = tmp.path().join("room.toml");
    std::fs::write(&scene, ROOM).unwrap();
    // Unreachable: exit 4, said plainly, fewest null with the best reached.
    let out = tmp.path().join("no");
    // (1.5 would be refused outright: a share of W never passes 1.)
    let o = optimize(&scene, &out, &["--landmarks", "1..3", "--target", "0.99"]);
    let text = String::from_utf8_lossy(&o.stderr);
    assert_eq!(o.status.code(), Some(4), "{text}");
    assert!(text.contains("NOT REACHED"), "{text}");
    let v = json(&out.join("results.json"));
    assert!(v["target"]["fewest"].is_null());
    assert!(v["target"]["best_value"].as_f64().unwrap() > 0.0);
    // The search over candidates (the default for projected): its bound
    // checks show that no n of the range reaches 0.99 on the scene's grid,
    // so none is searched but the range's last, whose placement is given.
    assert!(v["target"]["lower_bound_n"].is_null());
    assert_eq!(v["target"]["bounded"], true);
    assert!(
        text.contains("no placement of at most 3 markers on these "),
        "{text}"
    );
    let rows = v["results"].as_array().unwrap();
    assert_eq!(rows.len(), 1, "{rows:?}");
    assert_eq!(rows[0]["n"], 3);
    let checks = v["target"]["bound_checks"].as_array().unwrap();
    assert_eq!(checks.len(), 3, "{checks:?}");
    assert!(checks.iter().all(|c| c["bound"].as_f64().unwrap() < 0.99));
    // Reachable: exit 0, the scene file of that placement written.
    let full = tmp.path().join("yes");
    let args = ["--landmarks", "1..6", "--target", "0.5"];
    let o = optimize(&scene, &full, &args);
    assert_eq!(
        o.status.code(),
        Some(0),
        "{}",
        String::from_utf8_lossy(&o.stderr)
    );
    let v = json(&full.join("results.json"));
    let f = v["target"]["fewest"].as_u64().unwrap() as usize;
    // Not quiet: one table of the bounds, its scope said once beneath it,
    // and the lower bound in the user's words.
    let o = bin()
        .arg("optimize")
        .arg(&scene)
        .args([
            "--objective",
            "projected",
            "--budget",
            "60",
            "--population",
            "8",
        ])
        .args(["--backend", "cpu", "--out"])
        .arg(tmp.path().join("loud"))
        .args(args)
        .output()
        .unwrap();
    let said = String::from_utf8_lossy(&o.stdout);
    assert_eq!(said.matches("gap%").count(), 1, "{said}");
    assert_eq!(
        said.matches("bound: an upper bound on what any n of the")
            .count(),
        1,
        "{said}"
    );
    // Issue 42 item 1: the statement names the candidates (count and
    // spacing) and the grid.
    let lb = v["target"]["lower_bound_n"].as_u64().unwrap();
    let row = &v["results"].as_array().unwrap()[0]["lattice"];
    let (count, spacing) = (
        row["candidates"].as_u64().unwrap(),
        row["spacing"].as_f64().unwrap(),
    );
    assert!(
        said.contains(&format!(
            "no placement of fewer than {lb} markers on these {count} positions (every {} along the walls) reaches 0.5 on this grid; {f} found",
            locspace::fmt::short(spacing)
        )),
        "{said}"
    );
    assert!(full.join(format!("best_n{f:02}_inside.toml")).is_file());
    assert!(v["results"].as_array().unwrap().len() <= f);
    // Stopped part way (as Ctrl-C would) and resumed: the same answer.
    let part = tmp.path().join("part");
    let mut extra = args.to_vec();
    // (A run over candidates scores its placement once: one evaluation a
    // run here, so this stops at the first step after the first run.)
    assert!(v["results"].as_array().unwrap().len() >= 2, "{v}");
    extra.extend(["--stop-after", "1"]);
    let o = optimize(&scene, &part, &extra);
    assert_eq!(
        o.status.code(),
        Some(130),
        "{}",
        String::from_utf8_lossy(&o.stderr)
    );
    let o = bin()
        .args(["optimize", "--quiet", "--backend", "cpu", "--resume"])
        .arg(&part)
        .output()
        .unwrap();
    assert_eq!(
        o.status.code(),
        Some(0),
        "{}",
        String::from_utf8_lossy(&o.stderr)
    );
    let w = json(&part.join("results.json"));
    assert_eq!(w["target"], v["target"]);
    assert_eq!(
        w["results"].as_array().unwrap().len(),
        v["results"].as_array().unwrap().len()
    );
    for (a, b) in w["results"]
        .as_array()
        .unwrap()
        .iter()
        .zip(v["results"].as_array().unwrap())
    {
        assert_eq!(a["landmarks"], b["landmarks"]);
    }
}

/// Over candidates (`Search::Lattice`) on the scene's own grid (no
/// coarser search grid): the lower bound is at most the n found, every
/// row's bound is at or above its placement's value, and the lower bound
/// agrees with the rows and the checks: every n whose bound is below the
/// target lies below it, and the n just below it has such a bound.
#[test]
fn a_target_sweep_over_candidates_agrees_with_its_rows_and_checks() {
    use locspace::optimize::Search;
    let s = room();
    let cfg = SweepConfig {
        landmarks: (1..=9).collect(),
        modes: vec![PlacementMode::Border],
        objective: Objective::Projected,
        seed: 2,
        budget: 120,
        population: 12,
        search_resolution: None,
        d_lim: Some(locspace::optimize::default_min_distance(&s)),
        target: Some(0.6),
        route: None,
        search: Search::Lattice,
        candidate_spacing: Some(0.25),
        existing: None,
    };
    let tmp = tempfile::tempdir().unwrap();
    let o = sweep::run(
        sweep::new_state(&s, cfg),
        BackendChoice::Cpu,
        None,
        &mut Never,
        &mut SweepFolder::fresh(&tmp.path().join("t"), false).unwrap(),
    )
    .unwrap();
    let t = o.target.expect("a target outcome");
    assert!(t.bounded);
    let lb = t
        .lower_bound_n
        .expect("some n of 1..9 can reach 0.6 by the bound");
    assert!(lb >= 2, "one landmark localizes nothing with l = 2");
    if let Some(f) = t.fewest {
        assert!(lb <= f, "the bound's {lb} above the fewest found, {f}");
    }
    let mut bounds: Vec<(usize, f64)> = Vec::new();
    for r in &o.results {
        let l = r.lattice.as_ref().expect("a record over candidates");
        assert!(l.candidates > 0 && l.placed.len() == r.n);
        assert!(l.bound >= l.value, "{l:?}");
        assert_eq!(r.bound, Some(l.bound));
        assert!(r.value <= l.bound, "{r:?}");
        bounds.push((r.n, l.bound));
    }
    bounds.extend(t.bound_checks.iter().map(|c| (c.n, c.bound)));
    // Issue 42 item 3: one lower bound, from the rows' and the checks'
    // bounds.
    for &(n, b) in &bounds {
        if b < 0.6 {
            assert!(
                n < lb,
                "n = {n} has bound {b} < 0.6 yet lower_bound_n is {lb}"
            );
        }
    }
    if lb > 1 {
        assert!(
            bounds.iter().any(|&(n, b)| n == lb - 1 && b < 0.6),
            "lower_bound_n {lb} not proven at n = {}: {bounds:?}",
            lb - 1
        );
    }
}

/// `fewest_by_bound` per mode: above every row whose bound is below the
/// target, the least over the modes; none when the range's last n is
/// ruled out in every mode.
#[test]
fn the_lower_bound_is_the_first_n_above_every_row_ruled_out() {
    use locspace::optimize::sweep::{RunResult, fewest_by_bound};
    let tmp = tempfile::tempdir().unwrap();
    let s = room();
    let cfg = SweepConfig {
        landmarks: vec![2],
        modes: vec![PlacementMode::Border],
        objective: Objective::Projected,
        seed: 1,
        budget: 20,
        population: 4,
        search_resolution: None,
        d_lim: None,
        target: None,
        route: None,
        search: locspace::optimize::Search::Lattice,
        candidate_spacing: Some(1.0),
        existing: None,
    };
    let o = sweep::run(
        sweep::new_state(&s, cfg),
        BackendChoice::Cpu,
        None,
        &mut Never,
        &mut SweepFolder::fresh(&tmp.path().join("t"), false).unwrap(),
    )
    .unwrap();
    let base = o.results[0].clone();
    let row = |n: usize, m: PlacementMode, b: f64| RunResult {
        n,
        placement: m,
        bound: Some(b),
        ..base.clone()
    };
    let (bo, ins) = (PlacementMode::Border, PlacementMode::Inside);
    let range: Vec<usize> = (4..=10).collect();
    // A bound above the target at 5, below it at 6: 6 rules out 5 too.
    let rows = [
        row(4, bo, 0.5),
        row(5, bo, 0.95),
        row(6, bo, 0.8),
        row(7, bo, 0.92),
    ];
    assert_eq!(fewest_by_bound(&rows, &range, &[bo], 0.9), Some(7));
    assert_eq!(fewest_by_bound(&rows[..1], &range, &[bo], 0.9), Some(5));
    assert_eq!(fewest_by_bound(&rows[1..2], &range, &[bo], 0.9), Some(4));
    assert_eq!(
        fewest_by_bound(&[row(10, bo, 0.8)], &range, &[bo], 0.9),
        None
    );
    // Both modes: the least of the two.
    let both = [
        row(4, bo, 0.5),
        row(4, ins, 0.5),
        row(5, ins, 0.5),
        row(6, bo, 0.5),
    ];
    assert_eq!(fewest_by_bound(&both, &range, &[bo, ins], 0.9), Some(6));
}

/// The fewest n `optimize --target` returns on `map` (border, projected,
/// 0.9, 4..40) with `extra` flags, from results.json.
fn fewest_on(map: &Path, out: &Path, extra: &[&str]) -> Option<u64> {
    let o = bin()
        .arg("optimize")
        .arg(map)
        .args([
            "--placement",
            "border",
            "--objective",
            "projected",
            "--target",
            "0.9",
            "--landmarks",
            "4..40",
            "--quiet",
            "--out",
        ])
        .arg(out)
        .args(extra)
        .output()
        .unwrap();
    assert!(
        matches!(o.status.code(), Some(0 | 4)),
        "{}",
        String::from_utf8_lossy(&o.stderr)
    );
    let v: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(out.join("results.json")).unwrap()).unwrap();
    v["target"]["fewest"].as_u64()
}

/// Issue 29: on the shipped warehouse map and on the 30 x 50 m map made by
/// `common::big_warehouse`, the default search's `--target` answer is no
/// larger than the best n that the sampled search finds with 10x the old
/// budget (12,000 evaluations per n). Long (the reference runs for tens of
/// minutes on 2 cores): `cargo test --release --test all -- --ignored
/// target::target_is_no_worse_than_ten_times_the_old_budget`.
#[test]
#[ignore = "long: the 10x-budget reference takes tens of minutes"]
fn target_is_no_worse_than_ten_times_the_old_budget() {
    let tmp = tempfile::tempdir().unwrap();
    let big = crate::common::big_warehouse::write(&tmp.path().join("map")).unwrap();
    let shipped = Path::new(env!("CARGO_MANIFEST_DIR")).join("scenes/maps/warehouse.yaml");
    for map in [shipped, big] {
        let ours = fewest_on(&map, &tmp.path().join("ours"), &["--force"]);
        let reference = fewest_on(
            &map,
            &tmp.path().join("reference"),
            &["--force", "--search", "sampled", "--budget", "12000"],
        );
        eprintln!(
            "{}: ours {ours:?}, 10x reference {reference:?}",
            map.display()
        );
        if let Some(r) = reference {
            let o = ours.unwrap_or_else(|| {
                panic!(
                    "{}: the reference reached it with {r}, ours did not",
                    map.display()
                )
            });
            assert!(o <= r, "{}: ours {o} > reference {r}", map.display());
        }
    }
}

/// Issue 42 item 1: with a search grid coarser than the scene's, each
/// row's bound covers the scene's grid (where value is judged), over the
/// candidates its placement lies on: the returned markers are candidate
/// positions, its value is at most the bound, and `lower_bound_n` comes
/// from those bounds and the checks'.
#[test]
fn with_a_coarse_search_grid_the_rows_bounds_cover_the_scenes_grid() {
    use locspace::optimize::Search;
    use locspace::optimize::Space;
    use locspace::optimize::score::candidates::CandidateSet;
    let s = room();
    let cfg = SweepConfig {
        landmarks: (2..=7).collect(),
        modes: vec![PlacementMode::Border],
        objective: Objective::Projected,
        seed: 2,
        budget: 60,
        population: 8,
        search_resolution: Some(10),
        d_lim: None,
        target: Some(0.7),
        route: None,
        search: Search::Lattice,
        candidate_spacing: Some(0.4),
        existing: None,
    };
    let tmp = tempfile::tempdir().unwrap();
    let o = sweep::run(
        sweep::new_state(&s, cfg),
        BackendChoice::Cpu,
        None,
        &mut Never,
        &mut SweepFolder::fresh(&tmp.path().join("t"), false).unwrap(),
    )
    .unwrap();
    let engine = Engine::new(&s, BackendChoice::Cpu, None).unwrap();
    let mut ev = Evaluator::new(&engine, Objective::Projected, None);
    let set = CandidateSet::new(&Space::new(&s, PlacementMode::Border), 0.4).unwrap();
    let pos = set.positions();
    let mut differ = 0;
    for r in &o.results {
        assert_ne!(r.search_grid, r.reported_grid);
        let l = r.lattice.as_ref().unwrap();
        let bound = r.bound.expect("a row's bound");
        let placed: Vec<DVec2> = l.placed.iter().map(|&c| pos[c]).collect();
        let returned: Vec<DVec2> = r.landmarks.iter().map(|p| DVec2::new(p[0], p[1])).collect();
        assert_eq!(
            placed, returned,
            "n = {}: the returned markers are not its candidates",
            r.n
        );
        let on_scene = ev.evaluate(&placed).unwrap().fitness.value;
        assert!((on_scene - r.value).abs() < 1e-12, "{on_scene} {}", r.value);
        assert!(
            bound >= on_scene,
            "n = {}: bound {bound} below the scene-grid value {on_scene} of its placement over candidates",
            r.n
        );
        differ += (bound != l.bound) as usize;
    }
    assert!(differ > 0, "every row's bound is the search grid's");
    let t = o.target.unwrap();
    let mut bounds: Vec<_> = (o.results.iter())
        .map(|r| (r.n, r.placement, r.bound.unwrap()))
        .collect();
    bounds.extend(t.bound_checks.iter().map(|c| (c.n, c.placement, c.bound)));
    assert_eq!(
        t.lower_bound_n,
        sweep::fewest_by_bounds(
            &bounds,
            &(2..=7).collect::<Vec<_>>(),
            &[PlacementMode::Border],
            0.7
        )
    );
}

/// A 12 x 8 m nav2-style map at 0.2 m per pixel (walls, one rack in the
/// middle), written into `dir`; its scene (bare-map defaults: a 10 m,
/// 180 degree sensor, l = 2, cells of the map's 0.2 m).
fn small_map(dir: &Path) -> Scene {
    let (w, h) = (60usize, 40usize);
    let mut px = vec![254u8; w * h];
    for y in 0..h {
        for x in 0..w {
            let wall = x == 0 || y == 0 || x == w - 1 || y == h - 1;
            let rack = (20..40).contains(&x) && (18..23).contains(&y);
            if wall || rack {
                px[y * w + x] = 0;
            }
        }
    }
    std::fs::write(dir.join("m.pgm"), locspace::output::pgm(w, h, &px).unwrap()).unwrap();
    let yaml = dir.join("m.yaml");
    std::fs::write(
        &yaml,
        "image: m.pgm\nresolution: 0.2\norigin: [0.0, 0.0, 0.0]\nnegate: 0\noccupied_thresh: 0.65\nfree_thresh: 0.196\n",
    )
    .unwrap();
    Scene::from_map_yaml(&yaml, &SceneOverrides::default()).unwrap()
}

/// Issue 42 item 1, on a small map searched on a coarser grid: the
/// candidates the rows' bounds cover are spaced at most the scene's cell
/// size by default, every returned marker is one of them, and every row's
/// value (on the scene's grid) is at most its bound. Seen to fail before:
/// main's binary (98aca5d) on this map spaced them by the search grid's
/// cell and returned markers refined off them.
#[test]
fn the_answer_over_candidates_lies_on_them_below_its_bound() {
    use locspace::optimize::Search;
    use locspace::optimize::Space;
    use locspace::optimize::score::candidates::CandidateSet;
    let tmp = tempfile::tempdir().unwrap();
    let s = small_map(tmp.path());
    let h = Engine::new(&s, BackendChoice::Cpu, None).unwrap().grid().h;
    let cfg = SweepConfig {
        landmarks: (2..=8).collect(),
        modes: vec![PlacementMode::Border],
        objective: Objective::Projected,
        search_resolution: Some(20),
        target: Some(0.8),
        search: Search::Lattice,
        ..SweepConfig::for_scene(&s)
    };
    assert_eq!(cfg.candidate_spacing, None, "the default spacing is tested");
    let o = sweep::run(
        sweep::new_state(&s, cfg),
        BackendChoice::Cpu,
        None,
        &mut Never,
        &mut SweepFolder::fresh(&tmp.path().join("t"), false).unwrap(),
    )
    .unwrap();
    assert!(!o.results.is_empty());
    for r in &o.results {
        let l = r.lattice.as_ref().expect("a run over candidates");
        assert!(
            l.spacing <= h + 1e-12,
            "spacing {} above the scene's cell {h}",
            l.spacing
        );
        assert!(l.search_spacing >= l.spacing);
        let set = CandidateSet::new(&Space::new(&s, PlacementMode::Border), l.spacing).unwrap();
        assert_eq!(set.len(), l.candidates);
        let pos = set.positions();
        for p in &r.landmarks {
            assert!(
                pos.iter().any(|q| q.x == p[0] && q.y == p[1]),
                "n = {}: marker {p:?} is not a candidate position",
                r.n
            );
        }
        let bound = r.bound.expect("a row's bound");
        assert!(
            r.value <= bound,
            "n = {}: value {} above its bound {bound}",
            r.n,
            r.value
        );
    }
}

/// Issue 42 item 5: where every row is the exhaustive optimum over its
/// candidates (16 of them, at most 12,870 sets per n), the walk's answer
/// to a target is known (the first n whose optimum reaches it); the
/// bracketing sweep finds that n and searches fewer n than the walk would.
#[test]
fn a_bracketing_sweep_finds_the_walks_answer_with_fewer_searches() {
    use locspace::optimize::Search;
    let s = room();
    let cfg = SweepConfig {
        landmarks: (1..=12).collect(),
        modes: vec![PlacementMode::Border],
        objective: Objective::Projected,
        seed: 3,
        budget: 20,
        population: 4,
        search_resolution: None,
        d_lim: None,
        target: None,
        route: None,
        search: Search::Lattice,
        candidate_spacing: Some(1.0),
        existing: None,
    };
    let run = |cfg: SweepConfig, dir: &str| {
        let tmp = tempfile::tempdir().unwrap();
        sweep::run(
            sweep::new_state(&s, cfg),
            BackendChoice::Cpu,
            None,
            &mut Never,
            &mut SweepFolder::fresh(&tmp.path().join(dir), false).unwrap(),
        )
        .unwrap()
    };
    let every = run(cfg.clone(), "every");
    let optimum: Vec<f64> = (every.results.iter())
        .map(|r| {
            let l = r.lattice.as_ref().unwrap();
            assert!(l.optimal && l.candidates == 16, "{l:?}");
            r.value
        })
        .collect();
    // The n of the largest step up in 4..=10: a target just below its
    // optimum, above the one before.
    let k = (4..=10)
        .max_by(|&a, &b| {
            let step = |n: usize| optimum[n - 1] - optimum[n - 2];
            step(a).total_cmp(&step(b))
        })
        .unwrap();
    assert!(optimum[k - 1] > optimum[k - 2], "{optimum:?}");
    let x = (optimum[k - 1] + optimum[k - 2]) / 2.0;
    let walk = (1..=12).find(|&n| optimum[n - 1] >= x).unwrap();
    assert_eq!(walk, k);
    let o = run(
        SweepConfig {
            target: Some(x),
            ..cfg
        },
        "bracket",
    );
    let t = o.target.unwrap();
    assert_eq!(
        t.fewest,
        Some(walk),
        "{:?}",
        o.results.iter().map(|r| r.n).collect::<Vec<_>>()
    );
    assert!(
        o.results.len() < walk,
        "{} searches, the walk makes {walk}",
        o.results.len()
    );
    for r in &o.results {
        assert!((r.value - optimum[r.n - 1]).abs() < 1e-12, "n = {}", r.n);
    }
}

/// Issue 42 item 5: the default search grid follows the site: cells of
/// `DEFAULT_SEARCH_CELL` on a large site (a 60 x 100 m hall: 250 cells
/// along it, where 128 cells were 0.78 m), as fine as 128 cells along a
/// small one (the default hall, 10 x 10), and the scene's own grid where
/// that is no finer.
#[test]
fn the_default_search_grid_follows_the_site() {
    let hall = |w: f64, h: f64, res: u32| {
        let text = format!(
            "name = \"hall\"\n[workspace]\nouter = [[0, 0], [{w}, 0], [{w}, {h}], [0, {h}]]\n[sensor]\nrange = 10\nfov_deg = 180\nmin_landmarks = 2\n[grid]\nresolution = {res}\ntheta_step_deg = 30\n"
        );
        locspace::scene::parse_scene(&text, "hall", &SceneOverrides::default()).unwrap()
    };
    let big = SweepConfig::for_scene(&hall(100.0, 60.0, 1000));
    assert_eq!(big.search_resolution, Some(250));
    assert_eq!(sweep::DEFAULT_SEARCH_CELL, 0.4, "100 m in cells of 0.4");
    let small = SweepConfig::for_scene(&hall(10.0, 10.0, 256));
    assert_eq!(small.search_resolution, Some(sweep::SEARCH_CELLS_AT_LEAST));
    let coarse = SweepConfig::for_scene(&hall(100.0, 60.0, 200));
    assert_eq!(
        coarse.search_resolution, None,
        "0.5 m cells: the scene's own"
    );
}
