//! What several sensors cost (issue 32's bench): the shipped warehouse map
//! (scenes/warehouse.toml, 12 landmarks, range 10 m, opening 180 deg) built
//! with its one `[sensor]`, with the same sensor listed once as
//! `[[sensors]]`, and with two sensors (front and rear, 180 deg each, and
//! two 275 deg safety scanners), side by side in one process: the runs
//! alternate, and each variant's best engine time (footprints, layers,
//! measures) of the rounds is printed with its ratio to the one sensor.
//!
//! ```text
//! cargo run --release --example sensors_bench            # 5 rounds, CPU
//! cargo run --release --example sensors_bench -- 9 --gpu # 9 rounds, GPU path
//! ```

use locspace::{BackendChoice, Engine, Scene, SceneOverrides};
use std::time::Instant;

const SCENE: &str = concat!(env!("CARGO_MANIFEST_DIR"), "/scenes/warehouse.toml");

/// The shipped scene with its `[sensor]` replaced by `sensors` (text of
/// `[[sensors]]` tables), or as shipped for `None`.
fn variant(sensors: Option<&str>) -> Result<Scene, Box<dyn std::error::Error>> {
    let text = std::fs::read_to_string(SCENE)?;
    let text = match sensors {
        None => text,
        Some(s) => {
            let one = "[sensor]\nrange = 10.0\nfov_deg = 180.0\nmin_landmarks = 2\n";
            if !text.contains(one) {
                return Err(
                    "scenes/warehouse.toml's [sensor] is not the one this bench expects".into(),
                );
            }
            text.replace(one, &format!("[sensor]\nmin_landmarks = 2\n{s}"))
        }
    };
    Ok(locspace::scene::parse_scene(
        &text,
        SCENE,
        &SceneOverrides::default(),
    )?)
}

fn head(name: &str, yaw: f64, fov: f64) -> String {
    format!("[[sensors]]\nname = \"{name}\"\nyaw_deg = {yaw}\nfov_deg = {fov}\nrange = 10.0\n")
}

fn main() -> Result<(), Box<dyn std::error::Error>> {
    let args: Vec<String> = std::env::args().skip(1).collect();
    let rounds: usize = args
        .first()
        .filter(|a| !a.starts_with("--"))
        .map_or(Ok(5), |a| a.parse())?;
    let backend = if args.iter().any(|a| a == "--gpu") {
        BackendChoice::Gpu
    } else {
        BackendChoice::Cpu
    };
    let variants = [
        ("one [sensor] (as shipped)", variant(None)?),
        (
            "one of [[sensors]]",
            variant(Some(&head("front", 0.0, 180.0)))?,
        ),
        (
            "two: front + rear, 180 deg",
            variant(Some(
                &(head("front", 0.0, 180.0) + &head("rear", 180.0, 180.0)),
            ))?,
        ),
        (
            "two: front + rear, 275 deg",
            variant(Some(
                &(head("front", 0.0, 275.0) + &head("rear", 180.0, 275.0)),
            ))?,
        ),
    ];
    let engines: Vec<Engine> = (variants.iter())
        .map(|(_, s)| Engine::new(s, backend, None))
        .collect::<Result<_, _>>()?;
    let g = *engines[0].grid();
    println!(
        "warehouse: {} x {} x {} voxels, {} landmarks, {} edges; backend {}; best of {rounds} alternating rounds",
        g.nx,
        g.ny,
        g.layers,
        variants[0].1.landmarks.len(),
        engines[0].edge_count(),
        engines[0].backend_description()
    );
    let mut best = vec![(f64::INFINITY, f64::INFINITY, f64::INFINITY); variants.len()];
    let mut volume = vec![0.0; variants.len()];
    for _ in 0..rounds {
        for (v, ((_, scene), engine)) in variants.iter().zip(&engines).enumerate() {
            let t0 = Instant::now();
            let b = engine.build(&scene.landmark_positions(), None)?;
            let total = t0.elapsed().as_secs_f64();
            let t = &b.timings;
            let e = &mut best[v];
            *e = (e.0.min(total), e.1.min(t.visibility), e.2.min(t.layers));
            volume[v] = b.measures.volume_fraction;
        }
    }
    println!("| sensors | engine s | visibility s | layers s | x one [sensor] | volume fraction |");
    println!("|---|---|---|---|---|---|");
    for (v, (name, _)) in variants.iter().enumerate() {
        let (total, vis, lay) = best[v];
        println!(
            "| {name} | {total:.4} | {vis:.4} | {lay:.4} | {:.2} | {:.4} |",
            total / best[0].0,
            volume[v]
        );
    }
    Ok(())
}
