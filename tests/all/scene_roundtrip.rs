//! `Scene::to_toml` writes a file that reads back to the same scene: for
//! every shipped scene (whatever is in scenes/ now) and for random ones.

use crate::common::{Rng, random_scene};
use locspace::scene::{CellSpec, PlacementMode, PlanQuery, Robot, parse_scene};
use locspace::{Scene, SceneOverrides};

/// Writes `s`, reads it back under the same origin, and checks that the
/// scene is equal and that writing is a fixed point.
fn round_trip(s: &Scene) {
    let text = s.to_toml();
    let back = parse_scene(&text, &s.origin, &SceneOverrides::default())
        .unwrap_or_else(|e| panic!("{}: to_toml output does not parse: {e}\n{text}", s.origin));
    assert_eq!(&back, s, "{}: read back differs\n{text}", s.origin);
    assert_eq!(
        back.to_toml(),
        text,
        "{}: writing is not a fixed point",
        s.origin
    );
}

#[test]
fn shipped_scenes_round_trip() {
    let mut n = 0;
    for entry in std::fs::read_dir(concat!(env!("CARGO_MANIFEST_DIR"), "/scenes")).unwrap() {
        let path = entry.unwrap().path();
        if path.extension().is_some_and(|e| e == "toml") {
            let s =
                Scene::load(&path, &SceneOverrides::default()).unwrap_or_else(|e| panic!("{e}"));
            round_trip(&s);
            n += 1;
        }
    }
    assert!(n >= 2, "only {n} shipped scenes found");
    round_trip(&Scene::default_scene(&SceneOverrides::default()).unwrap());
}

#[test]
fn random_scenes_round_trip() {
    for seed in 0..60 {
        round_trip(&random_scene(seed, 48));
    }
}

/// Random scenes with every optional part filled in: robot, optimiser
/// defaults, cell size, plans with pans, names that need escaping. Angles
/// come from degrees, as they do from any file.
#[test]
fn random_scenes_with_every_table_round_trip() {
    for seed in 0..40 {
        let mut s = random_scene(seed, 32);
        let mut r = Rng::new(seed ^ 0xA5A5);
        s.name = format!("scene \"{seed}\" \\ \t é\u{1}");
        s.robot = Some(Robot {
            radius: r.range(0.0, 0.5),
            pan_limit: (r.below(181) as f64 + 0.25 * r.below(4) as f64)
                .min(180.0)
                .to_radians(),
        });
        s.optimize.placement = [
            PlacementMode::Inside,
            PlacementMode::Border,
            PlacementMode::Both,
        ][r.below(3)];
        s.optimize.min_distance = Some(r.range(0.1, 3.0));
        if seed % 2 == 0 {
            s.grid.cells = CellSpec::CellSize(r.range(0.2, 1.0));
        }
        for (b, l) in s.landmarks.iter_mut().enumerate() {
            l.name = (b % 2 == 0).then(|| format!("L{b} 'q' \"w\""));
        }
        let deg = |r: &mut Rng| (r.range(-720.0, 720.0) * 1000.0).round() / 1000.0;
        // A query's heading as a file's reads: reduced into [0, 360).
        let heading = |r: &mut Rng| locspace::geometry::heading_deg(deg(r)).to_radians();
        for _ in 0..r.below(3) {
            s.plans.push(PlanQuery {
                start: [r.range(0.0, 20.0), r.range(0.0, 20.0), heading(&mut r)],
                goal: [r.range(0.0, 20.0), r.range(0.0, 20.0), heading(&mut r)],
                start_pan: (deg(&mut r) / 4.0).clamp(-180.0, 180.0).to_radians(),
                goal_pan: (deg(&mut r) / 4.0).clamp(-180.0, 180.0).to_radians(),
            });
        }
        round_trip(&s);
    }
}

#[test]
fn snapped_landmarks_round_trip() {
    // A landmark moved onto a wall by the parser reads back where it was put.
    let text = std::fs::read_to_string(concat!(env!("CARGO_MANIFEST_DIR"), "/scenes/u_shape.toml"))
        .unwrap()
        .replace("x = 5.0\ny = 0.0", "x = 5.0\ny = -3e-7")
        .replace("x = 3.0\ny = 6.5", "x = 3.0000001\ny = 6.5");
    let s = parse_scene(&text, "snapped.toml", &SceneOverrides::default()).unwrap();
    assert!(s.workspace.contains(s.landmarks[0].pos));
    assert!(s.workspace.contains(s.landmarks[7].pos));
    assert_ne!(s.landmarks[0].pos.y, -3e-7, "not moved into W");
    round_trip(&s);
}
