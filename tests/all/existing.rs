//! Markers already installed (issue 38 item 3): `optimize --existing
//! FILE.csv` keeps them exactly where they are and as they face, adds the
//! fewest markers (`--landmarks` counts those added, 0 allowed), counts
//! them in every value, gain and bound, keeps d_lim between them and every
//! marker added, and says which markers are which in every file it writes.
//! Checked against things computed apart: `evaluate` of the installed
//! layout, the files read back, full evaluations of the changed
//! placements, an exact LP solve, the exhaustive optimum, and the
//! independent pose test on the answer.

use crate::common::{self, bin, check_conservative, refused, stderr};
use glam::DVec2;
use locspace::optimize::score::bound::Bound;
use locspace::optimize::score::candidates::CandidateSet;
use locspace::optimize::score::coverage::Coverage;
use locspace::optimize::search::candidate_search::CandidateSearch;
use locspace::optimize::search::lattice::{Lattice, exhaustive};
use locspace::optimize::{Evaluator, Objective, PlacementMode, Rng, Space};
use locspace::{BackendChoice, Engine, Scene, SceneOverrides};
use serde_json::Value;
use std::path::{Path, PathBuf};

/// A 12 x 8 hall with a rack block, a 270 degree sensor of range 6, d_lim 1.
const HALL: &str = "name = \"hall\"\n[workspace]\nouter = [[0, 0], [12, 0], [12, 8], [0, 8]]\nholes = [[[3.5, 3.2], [8.5, 3.2], [8.5, 4.8], [3.5, 4.8]]]\n[sensor]\nrange = 6.0\nfov_deg = 270\nmin_landmarks = 2\n[grid]\nresolution = 36\ntheta_step_deg = 10\n[optimize]\nmin_distance = 1.0\n";

/// Four markers installed on the walls, one facing a given way with a
/// cone, at coordinates with no short binary form.
const FOUR: &str = "x,y,name,normal_deg,max_incidence_deg\n0,2.1,w1,,\n12,5.9,e1,170.3,60\n6.05,0,s1,,\n2.3,8,n1,,\n";

fn write(dir: &Path, name: &str, text: &str) -> PathBuf {
    let p = dir.join(name);
    std::fs::write(&p, text).unwrap();
    p
}

fn json(p: &Path) -> Value {
    serde_json::from_str(&std::fs::read_to_string(p).unwrap()).unwrap()
}

/// `optimize SCENE --existing FILE` on the CPU, quiet, into `out`.
fn optimize(scene: &Path, existing: &Path, out: &Path, args: &[&str]) -> std::process::Output {
    bin()
        .args(["optimize", scene.to_str().unwrap(), "--backend", "cpu"])
        .args(["--existing", existing.to_str().unwrap(), "--quiet"])
        .args(["--objective", "projected", "--budget", "120"])
        .args(args)
        .args(["--out", out.to_str().unwrap()])
        .output()
        .unwrap()
}

/// The installed markers as `optimize` reads them: `scene` with the
/// file's landmarks.
fn installed(scene: &Path, file: &Path) -> Scene {
    Scene::load(scene, &SceneOverrides::default())
        .unwrap()
        .with_landmarks_file(file)
        .unwrap()
}

/// The rows of markers.csv: (x, y, status).
fn marker_rows(p: &Path) -> (Vec<String>, Vec<(f64, f64, String)>) {
    let text = std::fs::read_to_string(p).unwrap();
    let mut lines = text.lines();
    let header: Vec<String> = lines.next().unwrap().split(',').map(String::from).collect();
    let at = |name: &str| header.iter().position(|h| h == name).unwrap();
    let (x, y, st) = (at("x"), at("y"), at("status"));
    let rows = lines
        .map(|l| {
            let f: Vec<&str> = l.split(',').collect();
            (
                f[x].parse().unwrap(),
                f[y].parse().unwrap(),
                f[st].to_string(),
            )
        })
        .collect();
    (header, rows)
}

/// Every row of a sweep around `existing` holds those markers bit for bit
/// (with their names and markers) and then its n added, in results.json,
/// its scene file and its markers.csv; the markers added keep d_lim from
/// every marker. Returns the rows.
fn check_rows(out: &Path, existing: &Scene, d_lim: f64) -> Vec<Value> {
    let v = json(&out.join("results.json"));
    let e = existing.landmarks.len();
    let rows = v["results"].as_array().unwrap().clone();
    assert!(!rows.is_empty());
    for r in &rows {
        let n = r["n"].as_u64().unwrap() as usize;
        assert_eq!(r["existing"], e, "{r}");
        assert_eq!(r["added"], n, "{r}");
        let lms: Vec<DVec2> = (r["landmarks"].as_array().unwrap().iter())
            .map(|p| DVec2::new(p[0].as_f64().unwrap(), p[1].as_f64().unwrap()))
            .collect();
        assert_eq!(lms.len(), e + n);
        let best = Scene::load(
            &out.join(r["scene_file"].as_str().unwrap()),
            &SceneOverrides::default(),
        )
        .unwrap();
        assert_eq!(best.landmarks.len(), e + n, "{}", r["scene_file"]);
        for (b, l) in existing.landmarks.iter().enumerate() {
            let (got, listed) = (&best.landmarks[b], lms[b]);
            assert_eq!(
                (got.pos.x.to_bits(), got.pos.y.to_bits()),
                (l.pos.x.to_bits(), l.pos.y.to_bits()),
                "landmark {b} of {} moved",
                r["scene_file"]
            );
            assert_eq!(listed, l.pos);
            assert_eq!((&got.name, got.marker), (&l.name, l.marker));
        }
        let stem = r["scene_file"].as_str().unwrap().trim_end_matches(".toml");
        let (header, marks) = marker_rows(&out.join(format!("{stem}_markers.csv")));
        assert_eq!(header.last().map(String::as_str), Some("status"));
        assert_eq!(marks.len(), e + n);
        for (b, (x, y, st)) in marks.iter().enumerate() {
            assert_eq!(st, if b < e { "existing" } else { "new" });
            assert_eq!(DVec2::new(*x, *y), best.landmarks[b].pos);
        }
        for b in e..e + n {
            for a in 0..b {
                let d = lms[a].distance(lms[b]);
                assert!(d >= d_lim, "{stem}: markers {a} and {b} are {d} apart");
            }
        }
        assert!(out.join(r["picture"].as_str().unwrap()).is_file());
    }
    // results.csv says the same per row.
    let mut csv = csv::Reader::from_path(out.join("results.csv")).unwrap();
    let h = csv.headers().unwrap().clone();
    let at = |name: &str| h.iter().position(|c| c == name).unwrap();
    let (ci, ca, cn) = (at("existing"), at("added"), at("n"));
    let recs: Vec<csv::StringRecord> = csv.records().map(Result::unwrap).collect();
    assert_eq!(recs.len(), rows.len());
    for rec in &recs {
        assert_eq!(rec[ci].parse::<usize>().unwrap(), e, "{rec:?}");
        assert_eq!(&rec[ca], &rec[cn], "{rec:?}");
    }
    rows
}

/// The bar: 4 installed markers, `--landmarks 0..8 --target 0.85`, over
/// candidates (both modes) and with the sampled search: the 4 kept
/// exactly, each scene file holds 4 + n landmarks, markers.csv says which
/// is which, the rows say existing 4 and added n; the row of n = 0 is
/// `evaluate`'s value of the installed layout alone; the answer reaches
/// the target and the rows below it do not; its layers pass the pose test.
#[test]
fn the_installed_markers_stay_and_the_fewest_are_added() {
    let dir = tempfile::tempdir().unwrap();
    let scene = write(dir.path(), "hall.toml", HALL);
    let file = write(dir.path(), "four.csv", FOUR);
    let existing = installed(&scene, &file);
    let alone = bin()
        .args([
            "evaluate",
            scene.to_str().unwrap(),
            "--backend",
            "cpu",
            "--json",
        ])
        .args(["--landmarks-file", file.to_str().unwrap()])
        .output()
        .unwrap();
    assert!(alone.status.success(), "{}", stderr(&alone));
    let alone: Value = serde_json::from_slice(&alone.stdout).unwrap();
    let alone = alone["projected_area_fraction"].as_f64().unwrap();
    assert!(
        alone < 0.85,
        "the installed markers alone reach the target: {alone}"
    );
    for (search, placement) in [("lattice", "both"), ("sampled", "border")] {
        let out = dir.path().join(format!("out-{search}"));
        let run = optimize(
            &scene,
            &file,
            &out,
            &[
                "--landmarks",
                "0..8",
                "--target",
                "0.85",
                "--search",
                search,
                "--placement",
                placement,
            ],
        );
        assert!(run.status.success(), "{search}: {}", stderr(&run));
        let rows = check_rows(&out, &existing, 1.0);
        let v = json(&out.join("results.json"));
        assert_eq!(v["config"]["existing"], file.to_str().unwrap());
        let fewest = v["target"]["fewest"].as_u64().expect("reached") as usize;
        assert!((1..=8).contains(&fewest), "{search}: {fewest}");
        for r in &rows {
            let (n, value) = (
                r["n"].as_u64().unwrap() as usize,
                r["value"].as_f64().unwrap(),
            );
            if n == 0 {
                assert_eq!(value, alone, "{search}: n = 0 is the installed layout");
                assert_eq!(r["evaluations"], 1);
            }
            assert_eq!(
                value >= 0.85,
                n >= fewest,
                "{search}: n = {n} scores {value}"
            );
            if let Some(l) = r["lattice"].as_object() {
                assert!(l["bound"].as_f64().unwrap() >= l["value"].as_f64().unwrap() - 1e-12);
                assert!(n > 0);
            }
        }
        // The answer's layers, built on the CPU, pass the pose test.
        let best = Scene::load(
            &out.join(v["target"]["scene_file"].as_str().unwrap()),
            &SceneOverrides::default(),
        )
        .unwrap();
        let engine = Engine::new(&best, BackendChoice::Cpu, None).unwrap();
        let b = engine.build(&best.landmark_positions(), None).unwrap();
        let (fails, checked) = check_conservative(&best, &b.layers, 3000, 38);
        assert!(
            fails == 0 && checked > 1000,
            "{fails} of {checked} poses fail"
        );
    }
}

/// A no-mount zone over the south wall: a marker installed there is kept
/// with a warning naming it, and no marker is added there; installed
/// markers closer than d_lim are kept with a note, and those added keep
/// d_lim from them; in both modes and both searches.
#[test]
fn zones_and_spacing_bind_the_added_markers_not_the_installed_ones() {
    let dir = tempfile::tempdir().unwrap();
    let zone = "[[no_mount_zone]]\nname = \"dock doors\"\npolygon = [[-1, -1], [13, -1], [13, 0.5], [-1, 0.5]]\n";
    let scene = write(dir.path(), "zoned.toml", &format!("{HALL}{zone}"));
    let file = write(dir.path(), "five.csv", &format!("{FOUR}0,2.6,w2,,\n"));
    let existing = installed(&scene, &file);
    for (search, placement) in [("lattice", "border"), ("sampled", "inside")] {
        let out = dir.path().join(format!("out-{search}"));
        let args = [
            "--landmarks",
            "3",
            "--search",
            search,
            "--placement",
            placement,
        ];
        let run = optimize(&scene, &file, &out, &args);
        let err = stderr(&run);
        assert!(run.status.success(), "{search}: {err}");
        assert!(
            err.contains(
                "existing marker s1 at (6.05, 0) stands in no_mount_zone[0] \"dock doors\""
            ),
            "{err}"
        );
        assert!(
            err.contains("existing markers w1 at (0, 2.1) and w2 at (0, 2.6) are 0.5 apart"),
            "{err}"
        );
        for r in check_rows(&out, &existing, 1.0) {
            for p in &r["landmarks"].as_array().unwrap()[5..] {
                let y = p[1].as_f64().unwrap();
                assert!(y > 0.5, "{search}: a marker added at {p} in the zone");
            }
        }
    }
}

/// A missing file, bad columns and a marker outside W are refused (exit
/// 2) naming the file, the line and the field; so are `--existing` with
/// `--landmarks-file` or `--resume`, and 0 landmarks without it.
#[test]
fn bad_installed_marker_files_are_refused() {
    let dir = tempfile::tempdir().unwrap();
    let scene = write(dir.path(), "hall.toml", HALL);
    let out = dir.path().join("out");
    let missing = dir.path().join("nope.csv");
    refused(
        &optimize(&scene, &missing, &out, &["--landmarks", "1"]),
        &["nope.csv", "cannot read"],
    );
    let bad = write(dir.path(), "bad.csv", "x,z\n1,1\n");
    refused(
        &optimize(&scene, &bad, &out, &["--landmarks", "1"]),
        &["bad.csv:1", "header", "`x` and `y`"],
    );
    let outside = write(dir.path(), "outside.csv", "x,y\n1,1\n20,3\n");
    refused(
        &optimize(&scene, &outside, &out, &["--landmarks", "1"]),
        &["outside.csv:3", "x,y", "outside the workspace"],
    );
    let file = write(dir.path(), "four.csv", FOUR);
    refused(
        &optimize(
            &scene,
            &file,
            &out,
            &["--landmarks", "1", "--landmarks-file", "x.csv"],
        ),
        &["--existing", "--landmarks-file"],
    );
    let zero = bin()
        .args(["optimize", scene.to_str().unwrap(), "--landmarks", "0..2"])
        .args(["--out", out.to_str().unwrap()])
        .output()
        .unwrap();
    refused(&zero, &["--landmarks", "0 added is a run with --existing"]);
    let resume = bin()
        .args(["optimize", "--resume", out.to_str().unwrap()])
        .args(["--existing", file.to_str().unwrap()])
        .output()
        .unwrap();
    refused(&resume, &["--existing", "--resume"]);
}

/// `--resume` digests the installed markers' file: a sweep stopped part
/// way refuses to go on once the file changed, and with the file as it
/// was ends with the rows of an uninterrupted sweep.
#[test]
fn resume_checks_the_installed_markers_file() {
    let dir = tempfile::tempdir().unwrap();
    let scene = write(dir.path(), "hall.toml", HALL);
    let file = write(dir.path(), "four.csv", FOUR);
    let args = [
        "--landmarks",
        "0..3",
        "--placement",
        "border",
        "--search",
        "sampled",
    ];
    let full = dir.path().join("full");
    let run = optimize(&scene, &file, &full, &args);
    assert!(run.status.success(), "{}", stderr(&run));
    let part = dir.path().join("part");
    let mut stopped = args.to_vec();
    stopped.extend(["--stop-after", "150"]);
    let run = optimize(&scene, &file, &part, &stopped);
    assert_eq!(run.status.code(), Some(130), "{}", stderr(&run));
    let resume = || {
        bin()
            .args(["optimize", "--quiet", "--backend", "cpu", "--resume"])
            .arg(&part)
            .output()
            .unwrap()
    };
    std::fs::write(&file, format!("{FOUR}9,8,n2,,\n")).unwrap();
    refused(&resume(), &["state.json", "four.csv changed"]);
    std::fs::write(&file, FOUR).unwrap();
    let run = resume();
    assert!(run.status.success(), "{}", stderr(&run));
    let (a, b) = (
        json(&full.join("results.json")),
        json(&part.join("results.json")),
    );
    let (a, b) = (
        a["results"].as_array().unwrap(),
        b["results"].as_array().unwrap(),
    );
    assert_eq!(a.len(), 4);
    assert_eq!(a.len(), b.len());
    for (x, y) in a.iter().zip(b) {
        for key in [
            "n",
            "existing",
            "added",
            "landmarks",
            "value",
            "interrupted",
        ] {
            assert_eq!(x[key], y[key], "{key}");
        }
    }
}

/// Over a map: the installed markers are read in the map's frame and kept,
/// and the bound on the scene's grid counts them.
#[test]
fn installed_markers_over_a_map_scene() {
    const MAPS: &str = concat!(env!("CARGO_MANIFEST_DIR"), "/scenes/maps");
    let dir = tempfile::tempdir().unwrap();
    let yaml = std::fs::read_to_string(Path::new(MAPS).join("warehouse.yaml")).unwrap();
    let pgm = Path::new(MAPS).join("warehouse.pgm");
    let yaml = yaml.replace("image: warehouse.pgm", &format!("image: {}", pgm.display()));
    std::fs::write(dir.path().join("warehouse.yaml"), yaml).unwrap();
    let text = "name = \"warehouse\"\n[workspace]\nmap = \"warehouse.yaml\"\n[sensor]\nrange = 8.0\nfov_deg = 180.0\nmin_landmarks = 2\n[grid]\ncell_size = 0.5\ntheta_step_deg = 20.0\n[optimize]\nmin_distance = 1.0\n";
    let scene = write(dir.path(), "scene.toml", text);
    // Two markers on the map's walls that see some cells together (l =
    // 2): 1.5 to 4 m apart.
    let s = Scene::load(&scene, &SceneOverrides::default()).unwrap();
    let space = Space::new(&s, PlacementMode::Border);
    let mut rng = Rng::new(3);
    let a = space.sample(&mut rng).unwrap();
    let b = (0..100_000)
        .map(|_| space.sample(&mut rng).unwrap())
        .find(|b| (1.5..4.0).contains(&a.pos().distance(b.pos())))
        .unwrap();
    let file = write(
        dir.path(),
        "two.csv",
        &format!("x,y\n{},{}\n{},{}\n", a.x, a.y, b.x, b.y),
    );
    let existing = installed(&scene, &file);
    let out = dir.path().join("out");
    let args = [
        "--landmarks",
        "0..1",
        "--placement",
        "border",
        "--search-resolution",
        "30",
    ];
    let run = optimize(&scene, &file, &out, &args);
    assert!(run.status.success(), "{}", stderr(&run));
    let rows = check_rows(&out, &existing, 1.0);
    assert_eq!(rows.len(), 2);
    // The row's bound, on the scene's grid (the search ran on a coarser
    // one), holds the installed markers: at least what they score alone.
    let alone = rows[0]["value"].as_f64().unwrap();
    assert_ne!(rows[1]["search_grid"], rows[1]["reported_grid"]);
    let bound = rows[1]["bound"].as_f64().expect("a bound over candidates");
    assert!(
        bound >= alone && alone > 0.0,
        "bound {bound}, the installed alone {alone}"
    );
}

/// Random scenes, candidates and installed markers (the scene's own
/// landmarks): every exact change of the search over candidates with the
/// installed markers held equals the full evaluation of the evaluator
/// that scores every placement after them; the spacing factor K of both
/// leaves the installed markers' own pairs out.
#[test]
fn with_installed_markers_every_exact_gain_equals_a_full_evaluation() {
    let mut checked = 0;
    for seed in 0..4 {
        let s = common::random_scene(700 + seed, 18);
        if s.landmarks.len() < 2 {
            continue;
        }
        let fixed: Vec<DVec2> = s.landmark_positions().into_iter().take(3).collect();
        let engine = Engine::new(&s, BackendChoice::Cpu, None).unwrap();
        let (g, l) = (engine.grid(), engine.min_landmarks());
        let d_lim = Some(3.0 * g.h);
        for mode in [PlacementMode::Border, PlacementMode::Inside] {
            let space = Space::new(&s, mode).with_fixed(&fixed);
            for o in [
                Objective::Volume,
                Objective::Projected,
                Objective::Secure,
                Objective::Accuracy,
            ] {
                let cs = CandidateSearch::new(&space, &engine, 2.0 * g.h, o, None).unwrap();
                let first = cs.set.len();
                let focus = (engine.workspace(), &s.roi[..], None);
                let cov = Coverage::new(
                    &cs.footprints,
                    &cs.positions,
                    g,
                    o,
                    l,
                    d_lim,
                    6 + fixed.len(),
                    focus,
                )
                .unwrap()
                .fixed_from(first);
                let mut cov = cov;
                for c in cs.fixed() {
                    cov.add(c).unwrap();
                }
                let mut ev = Evaluator::new(&engine, o, d_lim).with_fixed(&fixed);
                let mut rng = Rng::new(seed * 17 + o as u64);
                for step in 0..10 {
                    let added: Vec<usize> =
                        cov.placed().into_iter().filter(|&c| c < first).collect();
                    let before = cov.raw();
                    let remove = !added.is_empty() && (added.len() >= 6 || rng.chance(0.35));
                    let gain = if remove {
                        let slot = cov.slot_of(added[rng.below(added.len())]).unwrap();
                        let g = cov.remove_gain(slot);
                        cov.remove(slot);
                        g
                    } else {
                        let free: Vec<usize> =
                            (0..first).filter(|c| cov.slot_of(*c).is_none()).collect();
                        let c = free[rng.below(free.len())];
                        let g = cov.add_gain(c);
                        cov.add(c).unwrap();
                        g
                    };
                    let now: Vec<DVec2> = (cov.placed().into_iter())
                        .filter(|&c| c < first)
                        .map(|c| cs.positions[c])
                        .collect();
                    let full = ev.evaluate(&now).unwrap().fitness.value;
                    let predicted = cov.unscaled_value(before + gain);
                    let k = locspace::measures::k_factor(
                        locspace::measures::d_min_added(
                            &[&fixed[..], &now[..]].concat(),
                            fixed.len(),
                        ),
                        d_lim,
                    );
                    let close =
                        |a: f64, b: f64| (a - b).abs() <= 1e-9 * a.abs().max(b.abs()).max(1e-300);
                    assert!(
                        close(k * predicted, full) && close(cov.value(), full),
                        "seed {seed} {mode:?} {o:?} step {step}: gain predicts {predicted} (K {k}), coverage {}, full {full}",
                        cov.value()
                    );
                    checked += 1;
                }
            }
        }
    }
    assert!(checked >= 200, "{checked} changes checked");
}

/// Tiny cases with installed markers held at 1: the bound, solved tight,
/// is the exact LP optimum of the relaxation with each item's need less
/// the installed markers covering it plus what they count already, and
/// never below the exhaustive optimum of n candidates added to them.
#[test]
fn with_installed_markers_the_bound_is_the_exact_lp_and_above_the_optimum() {
    let (mut cases, mut counting) = (0, 0);
    for seed in 0..6 {
        let s = common::random_scene(800 + seed, 14);
        if s.landmarks.len() < 2 {
            continue;
        }
        let fixed: Vec<DVec2> = s.landmark_positions().into_iter().take(2).collect();
        let engine = Engine::new(&s, BackendChoice::Cpu, None).unwrap();
        let space = Space::new(&s, PlacementMode::Inside);
        let mut rng = Rng::new(seed);
        let genes: Vec<_> = (0..8).map(|_| space.sample(&mut rng).unwrap()).collect();
        let set = CandidateSet {
            genes,
            spacing: 1.0,
            corners: 0,
            inside: 8,
            inside_spacing: None,
        };
        let mut fp = set.footprints(&engine).unwrap();
        for d in engine.footprints(&engine.landmarks(&fixed)).unwrap() {
            fp.push_dense(&d);
        }
        let pos: Vec<DVec2> = set
            .positions()
            .into_iter()
            .chain(fixed.iter().copied())
            .collect();
        let (g, l) = (engine.grid(), engine.min_landmarks());
        let focus = (engine.workspace(), &s.roi[..], None);
        for o in [
            Objective::Volume,
            Objective::Projected,
            Objective::Secure,
            Objective::Accuracy,
        ] {
            let mut b = Bound::with_fixed(&fp, fixed.len(), g, o, l, focus).unwrap();
            b.lp_params = crate::bound::EXACT;
            let (weight, _) = b.lp().weights();
            let covers: Vec<Vec<usize>> = (0..set.len())
                .map(|c| b.lp().items_of(c).collect())
                .collect();
            for n in 1..=3 {
                let relax = crate::bound::exact_lp_each(weight, &|i| b.lp().need_of(i), &covers, n);
                let exact = b.counted() + relax;
                let got = b.bound(n, 0.0);
                assert!(
                    (got - exact).abs() <= 1e-6 * exact.abs() + 1e-9,
                    "seed {seed} {o:?} n {n}: bound {got}, exact LP {exact}"
                );
                let cov = Coverage::new(&fp, &pos, g, o, l, None, n + fixed.len(), focus)
                    .unwrap()
                    .fixed_from(set.len());
                let mut all = Lattice::new(cov, &pos, None);
                all.fix(&(set.len()..pos.len()).collect::<Vec<_>>());
                let (best, _) = exhaustive(&mut all, n, u64::MAX).unwrap();
                let opt = all.cov.unscaled_value(best);
                assert!(
                    got >= opt - 1e-12,
                    "seed {seed} {o:?} n {n}: bound {got} below the optimum {opt}"
                );
                cases += 1;
            }
            // Not vacuous: the installed markers count already.
            counting += (b.counted() > 0.0) as usize;
        }
    }
    assert!(
        cases >= 40 && counting >= 5,
        "{cases} cases, {counting} with counted items"
    );
}
