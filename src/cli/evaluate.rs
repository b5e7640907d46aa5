//! `locspace-gpu evaluate`: the measures and cost of the scene's own
//! landmarks, or of many placements in one run (JSON lines in, JSON lines
//! out) so that other tools can drive the evaluator without paying start-up
//! per placement. One engine and one footprint cache serve every line.

use anyhow::Result;
use clap::Args;
use glam::DVec2;
use locspace::measures::Measures;
use locspace::optimize::{Evaluator, Objective};
use locspace::output::files::EvaluationLine;
use serde::Deserialize;
use serde_json::Value;
use std::io::BufRead;
use std::path::PathBuf;

#[derive(Args)]
#[command(mut_arg("out", |a| a.requires("nav2").help("Output folder of --nav2 (default out/evaluate-<scene>); the masks go to its nav2/")))]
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
    #[command(flatten)]
    pub nav2: super::stack::Nav2Args,
    #[command(flatten)]
    pub out: super::OutArgs,
}

#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
struct Line {
    landmarks: Vec<[f64; 2]>,
    #[serde(default)]
    id: Option<Value>,
}

pub fn run(a: EvaluateArgs) -> Result<i32> {
    let nav2 = a.nav2.options()?;
    if nav2.is_some() && a.placements.is_some() {
        return Err(locspace::Error::parameter(
            "placements",
            a.placements
                .as_ref()
                .map_or(String::new(), |p| p.display().to_string()),
            "--nav2 writes the masks of the scene's own landmarks: leave out --placements",
        )
        .into());
    }
    let scene = a.scene.load()?;
    let generation = match nav2 {
        Some(_) => Some(a.out.begin("evaluate", "evaluate", &a.scene, true)?),
        None => None,
    };
    let engine = a.backend.engine(&scene)?;
    let mut ev = Evaluator::new(&engine, Objective::Cost, scene.optimize.min_distance);
    let Some(path) = &a.placements else {
        let pos = scene.landmark_positions();
        let m = ev.measures(&pos)?;
        if a.json {
            outln!(
                "{}",
                json_line(&EvaluationLine::scored(None, None, &pos, &m))
            );
        } else {
            outln!(
                "scene       {} ({}), {} landmarks",
                scene.name,
                scene.origin,
                pos.len()
            );
            outln!("backend     {}", engine.backend_description());
            for l in super::measure_lines(&m) {
                outln!("{l}");
            }
        }
        if let (Some(o), Some(generation)) = (&nav2, generation) {
            let build = engine.build(&pos, scene.optimize.min_distance)?;
            let dir = generation.dir().join("nav2");
            let (_, files) = generation.write(|s| {
                locspace::output::nav2::write_nav2(
                    &s.path().join("nav2"),
                    &dir,
                    &build.grid,
                    &build.free,
                    &build.localizable,
                    o,
                )
            })?;
            if !a.json {
                outln!(
                    "wrote       {} nav2 files to {}",
                    files.len(),
                    dir.display()
                );
            }
        }
        return Ok(0);
    };
    let input: Box<dyn BufRead> = if path.as_os_str() == "-" {
        Box::new(std::io::stdin().lock())
    } else {
        Box::new(std::io::BufReader::new(
            std::fs::File::open(path)
                .map_err(locspace::Error::io(path, "cannot read placements"))?,
        ))
    };
    let origin = path.display().to_string();
    let mut failures = 0usize;
    for (k, line) in input.lines().enumerate() {
        // A directory opens and fails at its first read: bad input, as a
        // missing file is, named by its path; a line that is not UTF-8 is
        // named by its number.
        let line = line.map_err(|e| match e.kind() {
            std::io::ErrorKind::InvalidData => locspace::Error::Parse {
                origin: origin.clone(),
                line: Some(k + 1),
                message: format!("not UTF-8 text ({e}); placements are JSON lines"),
            },
            _ => locspace::Error::io(path, "cannot read placements")(e),
        })?;
        // A byte-order mark (Windows editors) and CR line ends are fine.
        let text = line.trim_start_matches('\u{feff}').trim_end_matches('\r');
        if text.trim().is_empty() {
            continue;
        }
        let printed = match score_line(&scene, &mut ev, &origin, k + 1, text) {
            Ok((l, pos, m)) => json_line(&EvaluationLine::scored(
                Some(k + 1),
                l.id.as_ref(),
                &pos,
                &m,
            )),
            Err(error) => {
                failures += 1;
                json_line(&EvaluationLine::Refused { line: k + 1, error })
            }
        };
        outln!("{printed}");
        if super::term::stdout_closed() {
            // Nobody reads the results any more.
            break;
        }
    }
    if failures > 0 {
        errln!("error: {failures} placement line(s) refused (see their \"error\" fields)");
        return Ok(2);
    }
    Ok(0)
}

fn json_line(v: &EvaluationLine) -> String {
    serde_json::to_string(v).expect("plain data serialises")
}

/// Parses, snaps and scores one input line.
fn score_line(
    scene: &locspace::Scene,
    ev: &mut Evaluator,
    origin: &str,
    line_no: usize,
    text: &str,
) -> Result<(Line, Vec<DVec2>, Measures), String> {
    let l: Line = serde_json::from_str(text).map_err(|e| {
        format!(
            "{origin}:{line_no}: not a placement ({e}); expected {{\"landmarks\": [[x, y], ...]}}"
        )
    })?;
    let pts: Vec<DVec2> = l.landmarks.iter().map(|p| DVec2::new(p[0], p[1])).collect();
    let placed = scene
        .with_landmarks(&pts)
        .map_err(|e| format!("{origin}:{line_no}: {e}"))?;
    if let Some(m) = placed.listed_twice() {
        return Err(format!("{origin}:{line_no}: {m}"));
    }
    // Snapped to a fixed point, so that a line fed back with this output's
    // positions scores the very same positions.
    let pos = placed
        .landmark_positions()
        .into_iter()
        .map(|p| locspace::optimize::space::snap(scene, p))
        .collect::<locspace::Result<Vec<_>>>()
        .map_err(|e| e.to_string())?;
    let m = ev.measures(&pos).map_err(|e| e.to_string())?;
    Ok((l, pos, m))
}
