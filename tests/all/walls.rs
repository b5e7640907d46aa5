//! Cells that touch a wall (DESIGN.md 3, items 1 and 2): W is closed, so a
//! cell with a side on a wall lies in W, and a sight line that ends on the
//! wall or runs along it is a line of sight. Such cells count a landmark
//! when nothing blocks them, and not when something does; checked on
//! hand-made rooms cell by cell, and on random grid-aligned rooms against
//! the independent pose test.
//!
//! Also the range cut of the same footprints (`visibility::Reach`): shadows
//! of edges beyond a landmark's range are skipped and the cells beyond it
//! not visited, with the same words as a run with infinite range masked by
//! the range test.

use crate::common::{Rng, check_conservative, random_scene};
use glam::DVec2;
use locspace::geometry::segments_intersect;
use locspace::grid::cell_box;
use locspace::visibility::{Env, LayerRange, Margins, footprint, shadowing_edges};
use locspace::{BackendChoice, Engine, Scene, SceneOverrides, pose, scene::parse_scene};

/// A 10 x 10 room, 0.5 cells (20 x 20, walls on grid lines), seeing all
/// around (l = 1), with these holes and landmarks.
fn room(holes: &str, landmarks: &[(f64, f64)]) -> Scene {
    let mut text = format!(
        "[workspace]\nouter = [[0, 0], [10, 0], [10, 10], [0, 10]]\nholes = [{holes}]\n[sensor]\nrange = \"inf\"\nfov_deg = 360\nmin_landmarks = 1\n[grid]\nresolution = 20\ntheta_step_deg = 10\n"
    );
    for (x, y) in landmarks {
        text.push_str(&format!("[[landmarks]]\nx = {x}\ny = {y}\n"));
    }
    parse_scene(&text, "walls", &SceneOverrides::default()).unwrap()
}

/// Footprint of landmark 0 with the CPU's margins.
fn cpu_footprint(scene: &Scene) -> (Env, Vec<u32>) {
    let env = Env::new(scene).unwrap();
    let lm = env.landmark(scene.landmark_positions()[0]);
    let fp = footprint(&env, &lm, &Margins::cpu(&env.grid));
    (env, fp)
}

fn counted(env: &Env, fp: &[u32], i: usize, j: usize) -> bool {
    !LayerRange::from_word(fp[i * env.grid.nx + j]).is_empty()
}

/// The cells of the one-cell band along the outer wall.
fn wall_band(n: usize) -> Vec<(usize, usize)> {
    (0..n)
        .flat_map(|k| [(0, k), (n - 1, k), (k, 0), (k, n - 1)])
        .collect()
}

/// Every pose of cell (i, j) sampled on a lattice (corners, sides and
/// inside) sees the landmark in some orientation: the pose test agrees that
/// nothing blocks the cell.
fn pose_test_sees_cell(scene: &Scene, env: &Env, i: usize, j: usize) -> bool {
    let b = scene.landmark_positions()[0];
    let (lo, hi) = cell_box(&env.grid, i, j);
    (0..=4).all(|a| {
        (0..=4).all(|c| {
            let x = lo + (hi - lo) * DVec2::new(a as f64 / 4.0, c as f64 / 4.0);
            let d = b - x;
            pose::sees(&scene.workspace, &scene.sensors, x, d.y.atan2(d.x), b)
        })
    })
}

#[test]
fn cells_touching_a_wall_are_counted_when_nothing_blocks_them() {
    let scene = room("", &[(5.25, 5.25)]);
    let (env, fp) = cpu_footprint(&scene);
    assert!(
        env.free.iter().all(|&f| f == 1),
        "every cell of the room is free"
    );
    for (i, j) in wall_band(20) {
        assert!(counted(&env, &fp, i, j), "wall cell (i {i}, j {j}) lost");
        assert!(pose_test_sees_cell(&scene, &env, i, j));
    }
    // The GPU's margins keep the old, stricter rule: the band is lost there
    // (conservative), which tests/gpu.rs brackets.
    let lm = env.landmark(scene.landmark_positions()[0]);
    let strict = footprint(&env, &lm, &Margins::gpu(&env.grid));
    assert!(
        wall_band(20)
            .iter()
            .all(|&(i, j)| !counted(&env, &strict, i, j))
    );
}

#[test]
fn cells_along_the_landmarks_own_wall_are_counted() {
    // On the bottom wall, and in the room's corner.
    for b in [(5.25, 0.0), (0.0, 0.0)] {
        let scene = room("", &[b]);
        let (env, fp) = cpu_footprint(&scene);
        for (i, j) in wall_band(20) {
            let (lo, hi) = cell_box(&env.grid, i, j);
            let has_b = lo.x <= b.0 && b.0 <= hi.x && lo.y <= b.1 && b.1 <= hi.y;
            // A cell holding B is never counted: the pose at B sees nothing.
            assert_eq!(
                counted(&env, &fp, i, j),
                !has_b,
                "landmark {b:?}, wall cell (i {i}, j {j})"
            );
        }
    }
}

#[test]
fn cells_along_a_wall_behind_an_obstacle_are_not_counted() {
    // Obstacle [4, 6] x [4, 6] (grid-aligned), landmark below it.
    let hole = "[[4, 4], [6, 4], [6, 6], [4, 6]]";
    let scene = room(hole, &[(5.25, 1.25)]);
    let (env, fp) = cpu_footprint(&scene);
    // Top wall straight behind the obstacle: blocked.
    for j in 9..=11 {
        assert!(!counted(&env, &fp, 19, j), "top wall cell j {j} counted");
    }
    // The obstacle's far (top) face, seen from behind: blocked, although
    // those cells touch a wall.
    for j in 8..12 {
        assert!(
            !counted(&env, &fp, 12, j),
            "cell j {j} on the far face counted"
        );
    }
    // Its near (bottom) face and its side faces' lower ends: counted.
    for j in 8..12 {
        assert!(counted(&env, &fp, 7, j), "cell j {j} on the near face lost");
        assert!(pose_test_sees_cell(&scene, &env, 7, j));
    }
    // Outer walls left and right of the obstacle's shadow: counted.
    for i in 0..8 {
        assert!(counted(&env, &fp, i, 0) && counted(&env, &fp, i, 19));
    }
}

#[test]
fn a_cell_grazing_an_obstacle_corner_counts_and_the_one_behind_it_does_not() {
    let hole = "[[4, 4], [6, 4], [6, 6], [4, 6]]";
    let scene = room(hole, &[(2.0, 2.0)]);
    let (env, fp) = cpu_footprint(&scene);
    // Cell [6, 6.5] x [3.5, 4]: sight lines to it touch the corner (6, 4)
    // at most at their end.
    assert!(counted(&env, &fp, 7, 12));
    assert!(pose_test_sees_cell(&scene, &env, 7, 12));
    // Cell [7.5, 8] x [4.5, 5]: the line through the corner reaches it, but
    // most of its sight lines cross the obstacle.
    assert!(!counted(&env, &fp, 9, 15));
    assert!(!pose_test_sees_cell(&scene, &env, 9, 15));
}

/// The closed segment [a, b] meets the closed box (lo, hi) (exact).
fn segment_meets_closed_box(a: DVec2, b: DVec2, lo: DVec2, hi: DVec2) -> bool {
    let inside = |p: DVec2| lo.x <= p.x && p.x <= hi.x && lo.y <= p.y && p.y <= hi.y;
    let c = [lo, DVec2::new(hi.x, lo.y), hi, DVec2::new(lo.x, hi.y)];
    inside(a) || inside(b) || (0..4).any(|k| segments_intersect(a, b, c[k], c[(k + 1) % 4]))
}

/// A random room on a grid: the outer box and rectangular obstacles with
/// corners on grid lines (cell size h), landmarks on walls, at obstacle
/// corners and inside, a random sensor.
fn grid_aligned_scene(seed: u64) -> Scene {
    let mut r = Rng::new(seed);
    // h = 0.5 (exact) or 0.2 (rounded): walls exactly on, or within
    // rounding of, grid lines.
    let (n, h) = if seed.is_multiple_of(2) {
        (24, 0.5)
    } else {
        (60, 0.2)
    };
    let side = n as f64 * h;
    let at = |k: usize| k as f64 * h;
    let mut boxes: Vec<[usize; 4]> = Vec::new();
    let want_boxes = 1 + r.below(4);
    for _ in 0..40 {
        if boxes.len() >= want_boxes {
            break;
        }
        let (w, t) = (1 + r.below(n / 4), 1 + r.below(n / 4));
        let (x0, y0) = (1 + r.below(n - w - 1), 1 + r.below(n - t - 1));
        let b = [x0, y0, x0 + w, y0 + t];
        // Apart from each other by a cell at least (they may not touch).
        let apart = boxes
            .iter()
            .all(|o| b[0] > o[2] || o[0] > b[2] || b[1] > o[3] || o[1] > b[3]);
        if apart && b[2] < n && b[3] < n {
            boxes.push(b);
        }
    }
    let holes: Vec<String> = boxes
        .iter()
        .map(|b| {
            format!(
                "[[{}, {}], [{}, {}], [{}, {}], [{}, {}]]",
                at(b[0]),
                at(b[1]),
                at(b[2]),
                at(b[1]),
                at(b[2]),
                at(b[3]),
                at(b[0]),
                at(b[3])
            )
        })
        .collect();
    let fov = [90.0, 135.0, 200.0, 360.0][r.below(4)];
    let step = [5.0, 10.0, 15.0][r.below(3)];
    let range = if r.below(2) == 0 {
        "\"inf\"".to_string()
    } else {
        format!("{}", r.range(3.0, side))
    };
    let base = format!(
        "[workspace]\nouter = [[0, 0], [{side}, 0], [{side}, {side}], [0, {side}]]\nholes = [{}]\n[sensor]\nrange = {range}\nfov_deg = {fov}\nmin_landmarks = {}\n[grid]\nresolution = {n}\ntheta_step_deg = {step}\n",
        holes.join(", "),
        1 + r.below(2)
    );
    let ws = parse_scene(&base, "grid-aligned", &SceneOverrides::default())
        .unwrap()
        .workspace;
    let mut text = base.clone();
    let (mut placed, want) = (0, 3 + r.below(4));
    let mut seen: Vec<DVec2> = Vec::new();
    while placed < want {
        let p = match r.below(4) {
            // On the outer wall, at a grid point or between.
            0 => DVec2::new(at(r.below(n + 1)), 0.0),
            1 => DVec2::new(side, r.range(0.0, side)),
            // At an obstacle's corner.
            2 if !boxes.is_empty() => {
                let b = boxes[r.below(boxes.len())];
                DVec2::new(at(b[2 * r.below(2)]), at(b[1 + 2 * r.below(2)]))
            }
            _ => DVec2::new(r.range(0.0, side), r.range(0.0, side)),
        };
        // A scene lists each marker once (a second at the same place is refused).
        if ws.contains(p) && !seen.iter().any(|q: &DVec2| q.distance(p) < 1e-3) {
            seen.push(p);
            text.push_str(&format!("[[landmarks]]\nx = {}\ny = {}\n", p.x, p.y));
            placed += 1;
        }
    }
    parse_scene(&text, "grid-aligned", &SceneOverrides::default()).unwrap()
}

/// On random grid-aligned rooms, where every wall runs along a grid line:
/// every sampled pose (a quarter of them at cell corners, so on walls) of a
/// localizable voxel sees its landmarks, by the pose test; and the cells
/// along walls are really counted (the test is not vacuous).
#[test]
fn grid_aligned_rooms_are_conservative_and_count_their_wall_cells() {
    let (mut wall_voxels, mut checked) = (0usize, 0usize);
    for seed in 0..24 {
        let scene = grid_aligned_scene(seed);
        let engine = Engine::new(&scene, BackendChoice::Cpu, None).unwrap();
        let b = engine.build(&scene.landmark_positions(), None).unwrap();
        let (fails, c) = check_conservative(&scene, &b.layers, 4000, seed);
        assert_eq!(fails, 0, "seed {seed}: {fails} of {c} sampled poses fail");
        checked += c;
        let g = &b.layers.grid;
        let env = Env::new(&scene).unwrap();
        for k in 0..g.layers {
            for i in 0..g.ny {
                for j in 0..g.nx {
                    let (lo, hi) = cell_box(g, i, j);
                    let touches = env
                        .edges
                        .iter()
                        .any(|e| segment_meets_closed_box(e.a, e.b, lo, hi));
                    if touches && b.localizable[(k * g.ny + i) * g.nx + j] != 0 {
                        wall_voxels += 1;
                    }
                }
            }
        }
    }
    assert!(checked > 40_000, "only {checked} poses checked");
    assert!(
        wall_voxels > 10_000,
        "only {wall_voxels} localizable voxels touch a wall"
    );
}

/// The footprint with the range cut equals the footprint of the same
/// landmark with an infinite range, masked by the range test (which is all
/// a finite range changes): the cut loses and gains nothing.
fn assert_range_cut_changes_nothing(scene: &Scene, m_of: impl Fn(&Env) -> Margins) -> usize {
    let env = Env::new(scene).unwrap();
    let r = env.range_cells.expect("a range-limited scene");
    let m = m_of(&env);
    let mut unlimited = env.clone();
    unlimited.range_cells = None;
    let g = env.grid;
    let mut counted = 0;
    for (b, p) in scene.landmark_positions().into_iter().enumerate() {
        let lm = env.landmark(p);
        let cut = footprint(&env, &lm, &m);
        let all = footprint(&unlimited, &lm, &m);
        for i in 0..g.ny {
            for j in 0..g.nx {
                let (u0, v0) = (j as f64 - lm.cell.x, i as f64 - lm.cell.y);
                let far = [(0.0, 0.0), (1.0, 0.0), (1.0, 1.0), (0.0, 1.0)]
                    .map(|(du, dv)| DVec2::new(u0 + du, v0 + dv).length_squared())
                    .into_iter()
                    .fold(0.0, f64::max);
                let c = i * g.nx + j;
                let want = if far > r * r * (1.0 - m.range_rel) {
                    0
                } else {
                    all[c]
                };
                assert_eq!(
                    cut[c], want,
                    "{}: landmark {b} at {p:?}, cell (i {i}, j {j})",
                    scene.origin
                );
                counted += (want != 0) as usize;
            }
        }
    }
    counted
}

fn warehouse(range: f64, cell_size: f64) -> Scene {
    let ov = SceneOverrides {
        cell_size: Some(cell_size),
        range: Some(Some(range)),
        ..Default::default()
    };
    let path = concat!(env!("CARGO_MANIFEST_DIR"), "/scenes/warehouse.toml");
    Scene::load(std::path::Path::new(path), &ov).unwrap()
}

/// The warehouse map with its landmarks and random ones (inside and on
/// walls), so that both kinds see many edges near and far.
fn warehouse_with_random_landmarks(seed: u64, range: f64) -> Scene {
    let base = warehouse(range, 0.2);
    let (lo, hi) = base.workspace.bbox();
    let edges = base.workspace.edges();
    let mut r = Rng::new(seed);
    let mut pts = base.landmark_positions();
    while pts.len() < 24 {
        let p = if r.below(2) == 0 {
            let e = edges[r.below(edges.len())];
            e.a + (e.b - e.a) * r.range(0.0, 1.0)
        } else {
            DVec2::new(r.range(lo.x, hi.x), r.range(lo.y, hi.y))
        };
        if base.workspace.contains(p) {
            pts.push(p);
        }
    }
    base.with_landmarks(&pts).unwrap()
}

#[test]
fn the_range_cut_changes_no_footprint_word() {
    let (mut scenes, mut counted) = (0, 0);
    for seed in 0..40 {
        let scene = random_scene(seed, 64);
        if scene.sensors.range().is_none() {
            continue;
        }
        counted += assert_range_cut_changes_nothing(&scene, |e| Margins::cpu(&e.grid));
        // The GPU's margins on the f64 path: a wider delta, no exact contact.
        counted += assert_range_cut_changes_nothing(&scene, |e| Margins::gpu(&e.grid));
        scenes += 1;
    }
    for (seed, range) in [(1, 2.5), (2, 6.0)] {
        let scene = warehouse_with_random_landmarks(seed, range);
        counted += assert_range_cut_changes_nothing(&scene, |e| Margins::cpu(&e.grid));
        counted += assert_range_cut_changes_nothing(&scene, |e| Margins::gpu(&e.grid));
        scenes += 1;
    }
    assert!(scenes >= 20, "only {scenes} range-limited scenes");
    assert!(counted > 100_000, "only {counted} cells counted");
}

/// Distance from p to the segment [a, b].
fn segment_distance(p: DVec2, a: DVec2, b: DVec2) -> f64 {
    let d = b - a;
    let t = ((p - a).dot(d) / d.length_squared()).clamp(0.0, 1.0);
    p.distance(a + d * t)
}

/// Per landmark, the edges whose shadows are rasterised are those near it
/// that face it: every edge well within range with the landmark on its
/// left (W's side) or on its line is, none well beyond range is, and on the
/// CPU path none with the landmark strictly on its outer side (a segment
/// leaving W crosses a facing edge first); with the GPU's margins, which
/// keep every shadow, all near edges are. On the warehouse with a 3 m
/// range most of its edges are skipped.
#[test]
fn shadows_are_rasterised_only_for_edges_within_range() {
    let scene = warehouse(3.0, 0.1);
    let env = Env::new(&scene).unwrap();
    let m = Margins::cpu(&env.grid);
    let (h, r) = (env.grid.h, scene.sensors.range().unwrap());
    let (mut rasterised, mut all) = (0, 0);
    for p in scene.landmark_positions() {
        let lm = env.landmark(p);
        let n = shadowing_edges(&env, &lm, &m);
        let through = lm.excluded.iter().filter(|&&e| e != u32::MAX).count();
        let near = |limit: f64, facing: bool| {
            env.edges
                .iter()
                .filter(|e| segment_distance(p, e.a, e.b) <= limit)
                .filter(|e| !facing || locspace::geometry::orient(e.a, e.b, p) >= 0.0)
                .count()
        };
        assert!(
            n + through >= near(r - h, true),
            "landmark {p:?}: {n} edges rasterised"
        );
        assert!(
            n <= near(r + h, true),
            "landmark {p:?}: {n} edges rasterised"
        );
        assert!(
            near(r - h, true) < near(r - h, false),
            "landmark {p:?}: no edge near it faces away"
        );
        let gpu = Margins::gpu(&env.grid);
        let all_near = shadowing_edges(&env, &lm, &gpu);
        assert!(all_near + through >= near(r - h, false), "landmark {p:?}");
        assert!(all_near <= near(r + 3.0 * h, false), "landmark {p:?}");
        rasterised += n;
        all += env.edges.len();
    }
    assert!(
        4 * rasterised < all,
        "{rasterised} of {all} (landmark, edge) shadows rasterised"
    );
    // Without a range, every edge not through the landmark that faces it
    // is (every edge with the GPU's margins).
    let mut unlimited = env.clone();
    unlimited.range_cells = None;
    let p = scene.landmark_positions()[0];
    let lm = unlimited.landmark(p);
    let through = lm.excluded.iter().filter(|&&e| e != u32::MAX).count();
    let facing = (env.edges.iter())
        .filter(|e| locspace::geometry::orient(e.a, e.b, p) >= 0.0)
        .count();
    assert_eq!(shadowing_edges(&unlimited, &lm, &m) + through, facing);
    let gpu = Margins::gpu(&env.grid);
    assert_eq!(
        shadowing_edges(&unlimited, &lm, &gpu) + through,
        env.edges.len()
    );
}
