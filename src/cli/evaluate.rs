//! `locspace-gpu evaluate`: the measures and cost of the scene's own
//! landmarks, or of many placements in one run (JSON lines in, JSON lines
//! out) so that other tools can drive the evaluator without paying start-up
//! per placement. One engine and one footprint cache serve every line.

use anyhow::{Context, Result};
use clap::Args;
use glam::DVec2;
use locspace::measures::Measures;
use locspace::optimize::{Evaluator, Objective};
use serde::Deserialize;
use serde_json::{Value, json};
use std::io::{BufRead, Write};
use std::path::PathBuf;

#[derive(Args)]
pub struct EvaluateArgs {
    #[command(flatten)]
    pub scene: super::SceneArgs,
    #[command(flatten)]
    pub backend: super::BackendArgs,
    /// JSON lines, one placement each: {"landmarks": [[x, y], ...]} (an "id" field is echoed back); "-" reads stdin. Without it, the scene's own landmarks are evaluated.
    #[arg(long, value_name = "FILE")]
    pub placements: Option<PathBuf>,
    /// Print the scene's own result as a JSON line rather than a summary.
    #[arg(long)]
    pub json: bool,
}

#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
struct Line {
    landmarks: Vec<[f64; 2]>,
    #[serde(default)]
    id: Option<Value>,
}

/// The JSON object of one evaluated placement.
fn record(positions: &[DVec2], m: &Measures) -> Value {
    json!({
        "landmarks": positions.iter().map(|p| [p.x, p.y]).collect::<Vec<_>>(),
        "cost": m.cost,
        "volume": m.volume,
        "volume_fraction": m.volume_fraction,
        "components": m.components,
        "projected_area_fraction": m.projected_area_fraction,
        "secure_area_fraction": m.secure_area_fraction,
        "triangulation_quality": m.triangulation_quality,
        "d_min": m.d_min,
        "d_lim": m.d_lim,
        "k_factor": m.k_factor,
    })
}

pub fn run(a: EvaluateArgs) -> Result<i32> {
    let scene = a.scene.load()?;
    let engine = a.backend.engine(&scene)?;
    let mut ev = Evaluator::new(&engine, Objective::Cost, scene.optimize.min_distance);
    let Some(path) = &a.placements else {
        let pos = scene.landmark_positions();
        let m = ev.measures(&pos)?;
        if a.json {
            println!("{}", record(&pos, &m));
        } else {
            println!(
                "scene       {} ({}), {} landmarks",
                scene.name,
                scene.origin,
                pos.len()
            );
            println!("backend     {}", engine.backend_description());
            println!("volume      {:.2}% of W x 2pi", 100.0 * m.volume_fraction);
            println!("components  {}", m.components);
            println!("projected   {:.2}% of W", 100.0 * m.projected_area_fraction);
            println!("secure      {:.2}% of W", 100.0 * m.secure_area_fraction);
            if let Some(q) = m.triangulation_quality {
                println!("triangulation {:.1}% of the volume", 100.0 * q);
            }
            println!(
                "cost        C = {:.4} (K = {:.3}, d_min {}, d_lim {})",
                m.cost,
                m.k_factor,
                m.d_min.map_or("-".into(), |d| format!("{d:.3}")),
                m.d_lim.map_or("none".into(), |d| format!("{d}"))
            );
        }
        return Ok(0);
    };
    let input: Box<dyn BufRead> = if path.as_os_str() == "-" {
        Box::new(std::io::stdin().lock())
    } else {
        Box::new(std::io::BufReader::new(std::fs::File::open(path).map_err(
            |source| locspace::Error::Io {
                path: path.clone(),
                action: "cannot read placements",
                source,
            },
        )?))
    };
    let origin = path.display().to_string();
    let mut out = std::io::stdout().lock();
    let mut failures = 0usize;
    for (k, line) in input.lines().enumerate() {
        let line = line.with_context(|| format!("{origin}: cannot read line {}", k + 1))?;
        if line.trim().is_empty() {
            continue;
        }
        let result = (|| -> Result<Value, String> {
            let l: Line = serde_json::from_str(&line).map_err(|e| {
                format!(
                    "{origin}:{}: not a placement ({e}); expected {{\"landmarks\": [[x, y], ...]}}",
                    k + 1
                )
            })?;
            let pts: Vec<DVec2> = l.landmarks.iter().map(|p| DVec2::new(p[0], p[1])).collect();
            let placed = scene
                .with_landmarks(&pts)
                .map_err(|e| format!("{origin}:{}: {e}", k + 1))?;
            // Snapped to a fixed point, so that a line fed back with this
            // output's positions scores the very same positions.
            let pos = placed
                .landmark_positions()
                .into_iter()
                .map(|p| locspace::optimize::space::snap(&scene, p))
                .collect::<locspace::Result<Vec<_>>>()
                .map_err(|e| e.to_string())?;
            let m = ev.measures(&pos).map_err(|e| e.to_string())?;
            let mut v = record(&pos, &m);
            if let Some(id) = l.id {
                v["id"] = id;
            }
            Ok(v)
        })();
        let v = match result {
            Ok(mut v) => {
                v["line"] = json!(k + 1);
                v
            }
            Err(e) => {
                failures += 1;
                json!({"line": k + 1, "error": e})
            }
        };
        writeln!(out, "{v}")?;
        out.flush()?;
    }
    if failures > 0 {
        eprintln!("error: {failures} placement line(s) refused (see their \"error\" fields)");
        return Ok(2);
    }
    Ok(0)
}
