//! No scene file makes the program panic (issue: "Bad input"). Property
//! tests feed the parser and validator arbitrary bytes, mutated versions of
//! the shipped scenes and random polygons; every outcome must be either a
//! scene that holds the validator's invariants (and builds on the engine at a
//! tiny resolution) or an error whose message names the file.
//!
//! Case counts are modest so that the file runs in well under a minute;
//! `PROPTEST_CASES=N` raises them all for a longer hunt. What a hunt found
//! is kept below as `regression_*` tests.

use glam::DVec2;
use locspace::geometry::{inside_ring, orient, segments_intersect, signed_area2};
use locspace::scene::parse_scene;
use locspace::{BackendChoice, Engine, Scene, SceneOverrides};
use proptest::prelude::*;
use proptest::test_runner::Config;
use std::panic::{AssertUnwindSafe, catch_unwind};

const ORIGIN: &str = "fuzz-input.toml";

/// Every shipped scene's text, read at run time so that new files count.
fn shipped() -> Vec<String> {
    let dir = concat!(env!("CARGO_MANIFEST_DIR"), "/scenes");
    let mut v: Vec<_> = std::fs::read_dir(dir)
        .unwrap()
        .map(|e| e.unwrap().path())
        .filter(|p| p.extension().is_some_and(|e| e == "toml"))
        .collect();
    v.sort();
    v.iter()
        .map(|p| std::fs::read_to_string(p).unwrap())
        .collect()
}

fn cases(default: u32) -> Config {
    let n = std::env::var("PROPTEST_CASES")
        .ok()
        .and_then(|v| v.parse().ok())
        .unwrap_or(default);
    Config {
        cases: n,
        failure_persistence: None,
        ..Config::default()
    }
}

/// Independent re-check of what an accepted scene promises
/// (DESIGN.md section 6 and the `Workspace` orientation convention).
fn check_invariants(s: &Scene) -> Result<(), String> {
    let w = &s.workspace;
    let simple = |r: &[DVec2]| -> bool {
        let n = r.len();
        for i in 0..n {
            for j in i + 1..n {
                let adjacent = j == i + 1 || (i == 0 && j == n - 1);
                let (a, b, c, d) = (r[i], r[(i + 1) % n], r[j], r[(j + 1) % n]);
                if adjacent {
                    // Adjacent edges meet only at their shared vertex.
                    let (sh, p, q) = if j == i + 1 { (b, a, d) } else { (a, b, c) };
                    if orient(p, sh, q) == 0.0 && (p - sh).dot(q - sh) > 0.0 {
                        return false;
                    }
                } else if segments_intersect(a, b, c, d) {
                    return false;
                }
            }
        }
        true
    };
    if w.outer.len() < 3 || !simple(&w.outer) || signed_area2(&w.outer) <= 0.0 {
        return Err("outer ring not simple and counter-clockwise".into());
    }
    for (k, h) in w.holes.iter().enumerate() {
        if h.len() < 3 || !simple(h) || signed_area2(h) >= 0.0 {
            return Err(format!("hole {k} not simple and clockwise"));
        }
        if !h.iter().all(|&p| inside_ring(&w.outer, p)) {
            return Err(format!("hole {k} not inside the outer ring"));
        }
        let ring_edges = |r: &[DVec2]| {
            (0..r.len())
                .map(|i| (r[i], r[(i + 1) % r.len()]))
                .collect::<Vec<_>>()
        };
        for (a, b) in ring_edges(h) {
            if ring_edges(&w.outer)
                .iter()
                .any(|&(c, d)| segments_intersect(a, b, c, d))
            {
                return Err(format!("hole {k} touches the outer ring"));
            }
        }
        for (m, g) in w.holes.iter().enumerate().take(k) {
            let touch = ring_edges(h).iter().any(|&(a, b)| {
                ring_edges(g)
                    .iter()
                    .any(|&(c, d)| segments_intersect(a, b, c, d))
            });
            if touch || inside_ring(g, h[0]) || inside_ring(h, g[0]) {
                return Err(format!("holes {m} and {k} not disjoint"));
            }
        }
    }
    if w.area().is_nan() || w.area() <= 0.0 {
        return Err(format!("area {} not positive", w.area()));
    }
    for (b, l) in s.landmarks.iter().enumerate() {
        if !w.contains(l.pos) {
            return Err(format!("landmark {b} at {:?} not in W", l.pos));
        }
    }
    if s.landmarks.len() > 255 {
        return Err("more than 255 landmarks".into());
    }
    let sn = &s.sensors;
    let head_ok = |h: &locspace::scene::Sensor| {
        h.fov > 0.0
            && h.fov <= std::f64::consts::TAU + 1e-12
            && h.range.is_none_or(|r| r.is_finite() && r > 0.0)
    };
    if !sn.list.iter().all(head_ok) || sn.list.is_empty() || !(1..=255).contains(&sn.min_landmarks)
    {
        return Err(format!("sensor {sn:?} out of range"));
    }
    let narrowest = sn.list.iter().map(|h| h.fov).fold(f64::INFINITY, f64::min);
    let t = s.grid.layers();
    if t == 0 || ((t as f64) * s.grid.theta_step_deg - 360.0).abs() > 1e-9 {
        return Err(format!("{t} layers of {} degrees", s.grid.theta_step_deg));
    }
    if s.grid.theta_step_deg >= narrowest.to_degrees() + 1e-9 {
        return Err("theta step not below the opening".into());
    }
    if let Some(r) = &s.robot
        && !(r.radius >= 0.0 && (0.0..=std::f64::consts::PI + 1e-12).contains(&r.pan_limit))
    {
        return Err(format!("robot {r:?} out of range"));
    }
    for p in &s.plans {
        if !p.start.iter().chain(&p.goal).all(|c| c.is_finite()) {
            return Err("plan pose not finite".into());
        }
    }
    locspace::grid::Grid::new(s).map_err(|e| format!("accepted scene has no grid: {e}"))?;
    Ok(())
}

/// Parses `text` under catch_unwind; Ok(Some(scene)) when accepted (and
/// valid), Ok(None) when refused with a proper message, Err on a defect.
fn judge(text: &str) -> Result<Option<Scene>, String> {
    let r = catch_unwind(AssertUnwindSafe(|| {
        parse_scene(text, ORIGIN, &SceneOverrides::default())
    }));
    match r {
        Err(_) => Err(format!("parse_scene panicked on:\n{text}")),
        Ok(Err(e)) => {
            let m = e.to_string();
            if m.contains(ORIGIN) {
                Ok(None)
            } else {
                Err(format!("message does not name the file: {m}\non:\n{text}"))
            }
        }
        Ok(Ok(s)) => check_invariants(&s)
            .map(|()| Some(s))
            .map_err(|e| format!("accepted an invalid scene ({e}):\n{text}")),
    }
}

/// An accepted scene also goes through the engine at a tiny resolution.
fn build_tiny(text: &str) -> Result<(), String> {
    let ov = SceneOverrides {
        resolution: Some(6),
        ..Default::default()
    };
    let r = catch_unwind(AssertUnwindSafe(|| -> locspace::Result<()> {
        let s = parse_scene(text, ORIGIN, &ov)?;
        let e = Engine::new(&s, BackendChoice::Cpu, None)?;
        let b = e.build(&s.landmark_positions(), s.optimize.min_distance)?;
        assert_eq!(b.layers.counts.len(), b.layers.grid.voxels());
        Ok(())
    }));
    match r {
        Err(_) => Err(format!("the engine panicked on:\n{text}")),
        Ok(Err(e)) if !e.to_string().contains(ORIGIN) => Err(format!(
            "engine error does not name the file: {e}\non:\n{text}"
        )),
        Ok(_) => Ok(()),
    }
}

fn judge_and_build(text: &str) -> Result<bool, String> {
    let accepted = judge(text)?.is_some();
    if accepted {
        build_tiny(text)?;
    }
    Ok(accepted)
}

/// Splits a text into tokens: runs of word characters, and single other
/// characters (spaces and newlines included), so that joining gives it back.
fn tokens(text: &str) -> Vec<String> {
    let mut out: Vec<String> = Vec::new();
    let word = |c: char| c.is_alphanumeric() || "._-+\"".contains(c);
    for c in text.chars() {
        match out.last_mut() {
            Some(t) if word(c) && t.chars().all(word) => t.push(c),
            _ => out.push(c.to_string()),
        }
    }
    out
}

/// Values a mutation may drop in: edge cases of numbers and of TOML.
const POOL: &[&str] = &[
    "nan",
    "inf",
    "-inf",
    "+inf",
    "-nan",
    "0",
    "-0.0",
    "-1",
    "1e308",
    "-1e308",
    "1e-308",
    "5e-324",
    "1e12",
    "1e13",
    "1e-12",
    "3",
    "0.5",
    "2",
    "7",
    "360",
    "360.0001",
    "255",
    "256",
    "65535",
    "65536",
    "16384",
    "16385",
    "9223372036854775807",
    "\"inf\"",
    "\"\"",
    "true",
    "[]",
    "[[]]",
    "[0, 0]",
    "[1, 2, 3]",
    "{}",
    "[",
    "]",
    ",",
    "=",
    "#",
    "\n",
    "[[landmarks]]",
    "[[plan]]",
    "[robot]",
    "[optimize]",
    "[grid]",
    "x",
    "y",
    "holes",
    "outer",
    "cell_size",
    "resolution",
    "\u{e9}",
    "\"\u{1}\"",
    "'''",
    "\"\"\"",
];

#[derive(Clone, Debug)]
enum Mutation {
    Delete(usize),
    Duplicate(usize),
    Replace(usize, usize),
    Number(usize, f64),
    Swap(usize, usize),
    Insert(usize, String),
}

fn mutation() -> impl Strategy<Value = Mutation> {
    let num = prop_oneof![
        any::<f64>(),
        -1e3f64..1e3,
        -20.0f64..20.0,
        Just(f64::NAN),
        Just(f64::INFINITY),
        Just(f64::MIN_POSITIVE),
        Just(1e300),
    ];
    prop_oneof![
        any::<usize>().prop_map(Mutation::Delete),
        any::<usize>().prop_map(Mutation::Duplicate),
        (any::<usize>(), any::<usize>()).prop_map(|(a, b)| Mutation::Replace(a, b)),
        (any::<usize>(), num).prop_map(|(a, v)| Mutation::Number(a, v)),
        (any::<usize>(), any::<usize>()).prop_map(|(a, b)| Mutation::Swap(a, b)),
        (any::<usize>(), "[ -~\n]{0,12}").prop_map(|(a, s)| Mutation::Insert(a, s)),
    ]
}

fn mutate(text: &str, muts: &[Mutation]) -> String {
    let mut t = tokens(text);
    for m in muts {
        if t.is_empty() {
            t.push(String::new());
        }
        let n = t.len();
        match m {
            Mutation::Delete(i) => {
                t.remove(i % n);
            }
            Mutation::Duplicate(i) => {
                let v = t[i % n].clone();
                t.insert(i % n, v);
            }
            Mutation::Replace(i, p) => t[i % n] = POOL[p % POOL.len()].to_string(),
            Mutation::Number(i, v) => {
                // Replace a number token when there is one near i.
                let j = (0..n)
                    .map(|k| (i + k) % n)
                    .find(|&k| t[k].parse::<f64>().is_ok())
                    .unwrap_or(i % n);
                t[j] = if v.is_nan() {
                    "nan".into()
                } else if v.is_infinite() {
                    if *v > 0.0 {
                        "inf".into()
                    } else {
                        "-inf".into()
                    }
                } else {
                    format!("{v:?}")
                };
            }
            Mutation::Swap(a, b) => t.swap(a % n, b % n),
            Mutation::Insert(i, s) => t.insert(i % (n + 1), s.clone()),
        }
    }
    t.concat()
}

proptest! {
    #![proptest_config(cases(1000))]

    /// (a) Arbitrary bytes (lossily made text) never panic.
    #[test]
    fn arbitrary_bytes_never_panic(bytes in proptest::collection::vec(any::<u8>(), 0..600)) {
        let text = String::from_utf8_lossy(&bytes);
        judge(&text).map_err(TestCaseError::fail)?;
    }

    /// (a) TOML-looking noise: keys, brackets, numbers, quotes.
    #[test]
    fn toml_like_noise_never_panics(text in r#"(\[{1,2}[a-z]{1,9}\]{1,2}\n|[a-z_]{1,12} = [-+0-9.e\[\], "a-z]{0,30}\n){0,25}"#) {
        judge(&text).map_err(TestCaseError::fail)?;
    }
}

/// Runs `strategy` through `test` (proptest, with shrinking) and returns how
/// many cases were accepted scenes, so that a caller can insist that the
/// accepting path was exercised too.
fn run_counting<S: Strategy>(
    n: u32,
    strategy: S,
    test: impl Fn(S::Value) -> Result<bool, String>,
) -> (usize, usize) {
    use std::sync::atomic::{AtomicUsize, Ordering::Relaxed};
    let (seen, accepted) = (AtomicUsize::new(0), AtomicUsize::new(0));
    let mut runner = proptest::test_runner::TestRunner::new(cases(n));
    let r = runner.run(&strategy, |v| {
        let ok = test(v).map_err(TestCaseError::fail)?;
        seen.fetch_add(1, Relaxed);
        accepted.fetch_add(ok as usize, Relaxed);
        Ok(())
    });
    if let Err(e) = r {
        panic!("{e}");
    }
    let (s, a) = (seen.into_inner(), accepted.into_inner());
    eprintln!("{a} of {s} cases accepted");
    (s, a)
}

/// (a) + (c) Mutated shipped scenes: refused with the file named, or
/// valid and buildable.
#[test]
fn mutated_shipped_scenes_never_panic() {
    let texts = shipped();
    let (seen, accepted) = run_counting(
        1000,
        (any::<usize>(), proptest::collection::vec(mutation(), 1..6)),
        |(which, muts)| judge_and_build(&mutate(&texts[which % texts.len()], &muts)),
    );
    assert!(
        accepted * 20 >= seen,
        "only {accepted} of {seen} mutants accepted"
    );
}

/// (a) + (c) One mutation of one number at a time: the values that most
/// often slip through a validator.
#[test]
fn shipped_scenes_with_one_odd_number_never_panic() {
    let texts = shipped();
    let (seen, accepted) = run_counting(
        1000,
        (
            any::<usize>(),
            any::<usize>(),
            prop_oneof![
                Just(f64::NAN),
                Just(f64::INFINITY),
                Just(f64::NEG_INFINITY),
                Just(0.0),
                Just(-0.0),
                Just(1e-300),
                Just(5e-324),
                Just(1e300),
                Just(-1e300),
                Just(1e12),
                Just(-1.0),
                Just(1e-7),
                -1e4f64..1e4,
                any::<f64>(),
            ],
        ),
        |(which, at, v)| {
            judge_and_build(&mutate(
                &texts[which % texts.len()],
                &[Mutation::Number(at, v)],
            ))
        },
    );
    assert!(
        accepted * 10 >= seen,
        "only {accepted} of {seen} mutants accepted"
    );
}

/// A ring as TOML.
fn ring_toml(r: &[(f64, f64)]) -> String {
    let v: Vec<String> = r.iter().map(|(x, y)| format!("[{x:?}, {y:?}]")).collect();
    format!("[{}]", v.join(", "))
}

/// Coordinates that make degenerate cases likely: a coarse integer lattice
/// (repeats, collinear runs, touching), sometimes with a tiny offset.
fn coord() -> impl Strategy<Value = f64> {
    prop_oneof![
        4 => (0i32..=10).prop_map(f64::from),
        2 => 0.0f64..10.0,
        1 => (0i32..=10, prop_oneof![Just(1e-9), Just(-1e-9), Just(1e-15)])
            .prop_map(|(a, e)| f64::from(a) + e),
    ]
}

fn polygon(max: usize) -> impl Strategy<Value = Vec<(f64, f64)>> {
    proptest::collection::vec((coord(), coord()), 0..max)
}

/// A star-shaped (so usually valid) polygon around `c` with radius r.
fn star(n: usize, c: (f64, f64), r: f64, jitter: &[f64]) -> Vec<(f64, f64)> {
    (0..n)
        .map(|k| {
            let a = (k as f64 + 0.5 * jitter[k % jitter.len()]) / n as f64 * std::f64::consts::TAU;
            let rr = r * (0.6 + 0.4 * jitter[(k + 1) % jitter.len()]);
            (c.0 + rr * a.cos(), c.1 + rr * a.sin())
        })
        .collect()
}

fn scene_toml(outer: &[(f64, f64)], holes: &[Vec<(f64, f64)>], lms: &[(f64, f64)]) -> String {
    let mut t = format!(
        "[workspace]\nouter = {}\nholes = [{}]\n[sensor]\nrange = 8.0\nfov_deg = 120\nmin_landmarks = 1\n[grid]\nresolution = 16\ntheta_step_deg = 30\n",
        ring_toml(outer),
        holes
            .iter()
            .map(|h| ring_toml(h))
            .collect::<Vec<_>>()
            .join(", ")
    );
    for (x, y) in lms {
        t.push_str(&format!("[[landmarks]]\nx = {x:?}\ny = {y:?}\n"));
    }
    t
}

/// (b) + (c) Random vertex lists on a coarse lattice: accepted scenes hold
/// every invariant and build; refused ones name the file.
#[test]
fn random_polygons_validate_or_are_refused() {
    let (seen, accepted) = run_counting(
        1000,
        (
            polygon(8),
            proptest::collection::vec(polygon(5), 0..2),
            proptest::collection::vec((coord(), coord()), 0..5),
        ),
        |(outer, holes, lms)| {
            // The workspace alone, then with landmarks that may lie anywhere.
            let w = judge_and_build(&scene_toml(&outer, &holes, &[]))?;
            judge_and_build(&scene_toml(&outer, &holes, &lms))?;
            Ok(w)
        },
    );
    assert!(accepted * 50 >= seen, "only {accepted} of {seen} accepted");
}

/// (b) + (c) Star-shaped rooms with star-shaped obstacles placed at random:
/// many are valid, some holes overlap or cross the walls.
#[test]
fn random_star_rooms_validate_or_are_refused() {
    let (seen, accepted) = run_counting(
        600,
        (
            3usize..12,
            proptest::collection::vec(0.0f64..1.0, 1..12),
            proptest::collection::vec((3usize..7, 1.0f64..9.0, 1.0f64..9.0, 0.2f64..3.0), 0..4),
            proptest::collection::vec((coord(), coord()), 0..6),
            any::<bool>(),
        ),
        |(n, jitter, hole_specs, lms, reverse)| {
            let mut outer = star(n, (5.0, 5.0), 5.0, &jitter);
            if reverse {
                outer.reverse();
            }
            let holes: Vec<_> = hole_specs
                .iter()
                .map(|&(m, x, y, r)| star(m, (x, y), r, &jitter))
                .collect();
            let w = judge_and_build(&scene_toml(&outer, &holes, &[]))?;
            judge_and_build(&scene_toml(&outer, &holes, &lms))?;
            Ok(w)
        },
    );
    assert!(accepted * 5 >= seen, "only {accepted} of {seen} accepted");
}

/// The fuzzers must also reach acceptance, or (b) and (c) check nothing.
#[test]
fn star_rooms_are_often_accepted() {
    let mut accepted = 0;
    for k in 0..40 {
        let j: Vec<f64> = (0..7)
            .map(|i| ((k * 7 + i) as f64 * 0.618).fract())
            .collect();
        let outer = star(5 + k % 6, (5.0, 5.0), 5.0, &j);
        let hole = star(3 + k % 3, (5.0, 5.0), 0.8, &j);
        let text = scene_toml(&outer, &[hole], &[(5.0, 3.5), (outer[0].0, outer[0].1)]);
        if judge_and_build(&text).unwrap() {
            accepted += 1;
        }
    }
    assert!(accepted >= 30, "only {accepted} of 40 star rooms accepted");
}

/// How an extreme scene fared: refused (with the message), or accepted and
/// built (with its measures).
enum Outcome {
    Refused(String),
    Built(locspace::measures::Measures),
}

/// Parses `text` and, when accepted, builds it at a tiny resolution;
/// Err on a panic, a refusal that names no file and field, an accepted
/// scene that breaks an invariant, or measures out of their ranges.
fn extreme_outcome(text: &str) -> Result<Outcome, String> {
    let parsed = catch_unwind(AssertUnwindSafe(|| {
        parse_scene(text, ORIGIN, &SceneOverrides::default())
    }))
    .map_err(|_| "parse_scene panicked".to_string())?;
    let s = match parsed {
        Err(e) => {
            let m = e.to_string();
            let named = m.contains(ORIGIN)
                && (matches!(&e, locspace::Error::Invalid { field, .. } if !field.is_empty())
                    || m.contains('`'));
            return if named {
                Ok(Outcome::Refused(m))
            } else {
                Err(format!("refused without naming the file and field: {m}"))
            };
        }
        Ok(s) => s,
    };
    check_invariants(&s).map_err(|e| format!("accepted an invalid scene: {e}"))?;
    let ov = SceneOverrides {
        resolution: Some(6),
        ..Default::default()
    };
    let built = catch_unwind(AssertUnwindSafe(|| -> locspace::Result<_> {
        let s = parse_scene(text, ORIGIN, &ov)?;
        let e = Engine::new(&s, BackendChoice::Cpu, None)?;
        let b = e.build(&s.landmark_positions(), s.optimize.min_distance)?;
        Ok((b.layers.counts.len() == b.layers.grid.voxels(), b.measures))
    }))
    .map_err(|_| "the engine panicked".to_string())?;
    let (sizes_match, m) = built.map_err(|e| format!("accepted but does not build: {e}"))?;
    if !sizes_match {
        return Err("counts do not cover the grid".into());
    }
    let fractions = [
        ("volume_fraction", Some(m.volume_fraction)),
        ("projected_area_fraction", m.projected_area_fraction),
        ("secure_area_fraction", m.secure_area_fraction),
    ];
    for (name, f) in fractions {
        let Some(f) = f else {
            return Err(format!("a build left {name} uncounted"));
        };
        if !(0.0..=1.0).contains(&f) {
            return Err(format!("{name} = {f}, outside [0, 1]"));
        }
    }
    let cost = m.cost.ok_or("a build left the cost uncounted")?;
    if !(m.volume.is_finite() && m.volume >= 0.0 && cost.is_finite() && cost >= 0.0) {
        return Err(format!(
            "volume {} or cost {cost} not finite and >= 0",
            m.volume
        ));
    }
    if m.secure_area_fraction > m.projected_area_fraction {
        return Err("more secure area than projected area".into());
    }
    Ok(Outcome::Built(m))
}

/// Extreme but valid geometry: tiny, huge, far from the origin, thin, many
/// vertices. Each is either refused with a message naming the file and the
/// field, or accepted and then built without panic, with fractions in
/// [0, 1], a finite volume and cost, and no more secure than projected area.
#[test]
fn extreme_geometry_is_handled() {
    let square = |lo: f64, size: f64| {
        vec![
            (lo, lo),
            (lo + size, lo),
            (lo + size, lo + size),
            (lo, lo + size),
        ]
    };
    let mut cases: Vec<(&str, String)> = vec![
        ("tiny", scene_toml(&square(0.0, 1e-150), &[], &[(0.0, 0.0)])),
        ("subnormal", scene_toml(&square(0.0, 1e-310), &[], &[])),
        (
            "huge",
            scene_toml(&square(-1e12, 2e12), &[square(-1e11, 1e11)], &[(1e12, 0.0)]),
        ),
        (
            "far from the origin",
            scene_toml(&square(1e12 - 1.0, 1.0), &[], &[(1e12 - 0.5, 1e12 - 0.5)]),
        ),
        (
            "thin",
            scene_toml(
                &[(0.0, 0.0), (1e6, 0.0), (1e6, 1e-6), (0.0, 1e-6)],
                &[],
                &[(5e5, 0.0)],
            ),
        ),
        (
            "needle",
            scene_toml(&[(0.0, 0.0), (10.0, 0.0), (10.0, 1e-13)], &[], &[]),
        ),
    ];
    let many: Vec<(f64, f64)> = (0..2000)
        .map(|k| {
            let a = k as f64 / 2000.0 * std::f64::consts::TAU;
            let r = 5.0 + 0.5 * (7.0 * a).sin();
            (5.0 + r * a.cos(), 5.0 + r * a.sin())
        })
        .collect();
    cases.push((
        "2000 vertices",
        scene_toml(&many, &[square(4.0, 2.0)], &[many[10]]),
    ));
    let mut built = Vec::new();
    for (what, text) in &cases {
        match extreme_outcome(text).unwrap_or_else(|e| panic!("{what}: {e}")) {
            Outcome::Refused(m) => eprintln!("{what}: refused: {m}"),
            Outcome::Built(m) => {
                eprintln!("{what}: built, volume fraction {}", m.volume_fraction);
                built.push(*what);
            }
        }
    }
    // The accepting path is exercised, not only refusals.
    for must in ["huge", "2000 vertices"] {
        assert!(built.contains(&must), "{must} was not built: {built:?}");
    }
}

/// Landmarks near walls, the snapping path: a point within the snap
/// tolerance of the boundary is always accepted and ends in W; a point
/// farther outside W is refused; a point of W stays where it is.
#[test]
fn near_wall_landmarks_snap_into_w() {
    let texts = shipped();
    // Map scenes name their map relative to their own file, which ORIGIN
    // is not; their landmarks are judged in tests/map.rs.
    let scenes: Vec<Scene> = texts
        .iter()
        .filter(|t| !t.contains("\nmap = "))
        .map(|t| parse_scene(t, ORIGIN, &SceneOverrides::default()).unwrap())
        .collect();
    let offset = prop_oneof![
        Just(0.0),
        -1.0f64..1.0,
        (-20i32..-3).prop_map(|e| 10f64.powi(e)),
        (-20i32..-3).prop_map(|e| -(10f64.powi(e))),
    ];
    let (seen, accepted) = run_counting(
        2000,
        (any::<usize>(), any::<usize>(), 0.0f64..=1.0, offset),
        |(which, edge, t, off)| {
            let s = &scenes[which % scenes.len()];
            let edges = s.workspace.edges();
            let e = edges[edge % edges.len()];
            let ext = {
                let (lo, hi) = s.workspace.bbox();
                (hi - lo).max_element()
            };
            // Along the inward normal (W is on the left of every edge).
            let n = (e.b - e.a).perp().normalize();
            let p = e.a + (e.b - e.a) * t + n * (off * ext);
            let tol = s.snap_tolerance();
            let (d, _) = s.workspace.boundary_distance(p);
            let inside = s.workspace.contains(p);
            let r = catch_unwind(AssertUnwindSafe(|| s.with_landmarks(&[p])))
                .map_err(|_| format!("with_landmarks panicked at {p:?}"))?;
            match r {
                Ok(s2) => {
                    let q = s2.landmarks[0].pos;
                    if !s2.workspace.contains(q) {
                        return Err(format!("{p:?} placed at {q:?}, outside W"));
                    }
                    if inside && q != p {
                        return Err(format!("{p:?} is in W but was moved to {q:?}"));
                    }
                    if q.distance(p) > 2.0 * tol {
                        return Err(format!("{p:?} moved {} (tolerance {tol})", q.distance(p)));
                    }
                    Ok(true)
                }
                Err(e) => {
                    if inside || d <= tol {
                        Err(format!(
                            "{p:?} ({d:e} from a wall, tolerance {tol:e}) refused: {e}"
                        ))
                    } else if !e.to_string().contains(ORIGIN) {
                        Err(format!("message does not name the file: {e}"))
                    } else {
                        Ok(false)
                    }
                }
            }
        },
    );
    assert!(
        accepted * 2 >= seen && accepted < seen,
        "{accepted} of {seen} accepted"
    );
}
