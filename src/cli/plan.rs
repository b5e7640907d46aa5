//! `locspace-gpu plan`: reliable paths (paper section 5).

use anyhow::Result;
use clap::Args;
use locspace::output::pictures::{write_plan_3d_picture, write_plan_picture};
use locspace::planner::{Outcome, PlanOptions, Planner};
use locspace::robot::RobotSpace;
use locspace::scene::{PlanQuery, Robot};
use std::path::{Path, PathBuf};

/// Exit code when a valid query has no reliable path (and `--allow-blind`
/// found none either).
pub const NO_PATH_EXIT: i32 = 3;

#[derive(Args)]
#[command(after_help = "\
Exit codes: 0 every query has a path (reliable, or blind with --allow-blind); \
2 bad input: scene file, flags, or a query outside W, inside an obstacle, where the robot \
does not fit or with a pan beyond the limit; 3 a valid query with no reliable path \
(start or goal not localizable, or in components of L that no pan move links); \
1 any other failure (including a trajectory failing the planner's own verification).

Writes plan.json (one query; plan-N.json for query N of several), plan.png (path, robot \
and beam at every waypoint) and plan_3d.png (path in x, y, theta over L).")]
pub struct PlanArgs {
    #[command(flatten)]
    pub scene: super::SceneArgs,
    #[command(flatten)]
    pub backend: super::BackendArgs,
    /// Start pose X,Y,THETA (THETA: robot orientation, degrees); with --goal,
    /// replaces the scene's [[plan]] queries.
    #[arg(
        long,
        value_name = "X,Y,THETA",
        requires = "goal",
        allow_hyphen_values = true
    )]
    pub start: Option<String>,
    /// Goal pose X,Y,THETA.
    #[arg(
        long,
        value_name = "X,Y,THETA",
        requires = "start",
        allow_hyphen_values = true
    )]
    pub goal: Option<String>,
    /// Pan angle at the start, degrees (default 0).
    #[arg(long = "start-pan", allow_hyphen_values = true)]
    pub start_pan: Option<f64>,
    /// Pan angle at the goal, degrees (default 0).
    #[arg(long = "goal-pan", allow_hyphen_values = true)]
    pub goal_pan: Option<f64>,
    /// w in cost = path length + w * rotation (scene units per radian of
    /// robot and pan rotation).
    #[arg(long = "rotation-weight", default_value_t = 1.0)]
    pub rotation_weight: f64,
    /// When no reliable path exists, return the path that minimises the
    /// motion outside L, with its longest blind stretch.
    #[arg(long = "allow-blind")]
    pub allow_blind: bool,
    /// Override the scene's [robot] radius.
    #[arg(long)]
    pub radius: Option<f64>,
    /// Override the scene's [robot] pan_limit_deg.
    #[arg(long = "pan-limit")]
    pub pan_limit: Option<f64>,
    /// Keep the raster path (no straight shortcuts).
    #[arg(long = "no-smooth")]
    pub no_smooth: bool,
    /// Output folder (default out/plan-<scene>).
    #[arg(long)]
    pub out: Option<PathBuf>,
}

fn pose(flag: &str, s: &str) -> Result<[f64; 3]> {
    let v: Vec<f64> = s
        .split(',')
        .map(|p| p.trim().parse::<f64>())
        .collect::<Result<_, _>>()
        .map_err(|_| {
            locspace::Error::Usage(format!("--{flag} {s}: give X,Y,THETA as three numbers"))
        })?;
    if v.len() != 3 || v.iter().any(|c| !c.is_finite()) {
        return Err(locspace::Error::Usage(format!(
            "--{flag} {s}: give X,Y,THETA as three finite numbers, e.g. 1.5,2,90"
        ))
        .into());
    }
    Ok([v[0], v[1], v[2].to_radians()])
}

fn write(path: &Path, text: String) -> Result<()> {
    std::fs::write(path, text).map_err(|source| locspace::Error::Io {
        path: path.to_path_buf(),
        action: "cannot write",
        source,
    })?;
    Ok(())
}

pub fn run(a: PlanArgs) -> Result<i32> {
    let mut scene = a.scene.load()?;
    if a.radius.is_some() || a.pan_limit.is_some() {
        let (r0, p0) = locspace::robot::robot_params(&scene);
        let radius = a.radius.unwrap_or(r0);
        let pan = a.pan_limit.map(f64::to_radians).unwrap_or(p0);
        if !(radius.is_finite() && radius >= 0.0) {
            return Err(
                locspace::Error::Usage(format!("--radius {radius}: give a length >= 0")).into(),
            );
        }
        if !(pan.is_finite() && (0.0..=std::f64::consts::PI).contains(&pan)) {
            return Err(
                locspace::Error::Usage("--pan-limit: give degrees in [0, 180]".into()).into(),
            );
        }
        scene.robot = Some(Robot {
            radius,
            pan_limit: pan,
        });
    }
    if !(a.rotation_weight.is_finite() && a.rotation_weight >= 0.0) {
        return Err(locspace::Error::Usage(format!(
            "--rotation-weight {}: give a number >= 0",
            a.rotation_weight
        ))
        .into());
    }
    let queries: Vec<PlanQuery> = match (&a.start, &a.goal) {
        (Some(s), Some(g)) => {
            let pan = |v: Option<f64>, f: &str| -> Result<f64> {
                match v {
                    None => Ok(0.0),
                    Some(d) if d.is_finite() => Ok(d.to_radians()),
                    Some(d) => {
                        Err(locspace::Error::Usage(format!("--{f} {d}: give degrees")).into())
                    }
                }
            };
            vec![PlanQuery {
                start: pose("start", s)?,
                goal: pose("goal", g)?,
                start_pan: pan(a.start_pan, "start-pan")?,
                goal_pan: pan(a.goal_pan, "goal-pan")?,
            }]
        }
        _ => {
            if scene.plans.is_empty() {
                return Err(locspace::Error::Usage(format!(
                    "{}: no [[plan]] query in the scene; give --start X,Y,THETA --goal X,Y,THETA",
                    scene.origin
                ))
                .into());
            }
            scene.plans.clone()
        }
    };
    let engine = a.backend.engine(&scene)?;
    let build = engine.build(&scene.landmark_positions(), None)?;
    let rs = RobotSpace::new(
        &scene,
        &engine.env.grid,
        &engine.env.free,
        &build.localizable,
    )?;
    let planner = Planner::new(&scene, &rs);
    let opts = PlanOptions {
        rotation_weight: a.rotation_weight,
        allow_blind: a.allow_blind,
        smooth: !a.no_smooth,
    };
    let out = a
        .out
        .unwrap_or_else(|| PathBuf::from(format!("out/plan-{}", a.scene.stem())));
    std::fs::create_dir_all(&out).map_err(|source| locspace::Error::Io {
        path: out.clone(),
        action: "cannot create output folder",
        source,
    })?;
    println!("scene       {} ({})", scene.name, scene.origin);
    println!(
        "robot       radius {}, pan limit +-{} deg ({} layers of {} deg); L built in {:.3}s on {}",
        rs.radius,
        rs.pan_limit.to_degrees(),
        rs.pan_layers,
        scene.grid.theta_step_deg,
        build.timings.total,
        engine.backend_description()
    );
    let mut code = 0;
    for (n, q) in queries.iter().enumerate() {
        let stem = if queries.len() == 1 {
            "plan".to_string()
        } else {
            format!("plan-{n}")
        };
        println!(
            "query {n}     start ({}, {}, {:.1} deg, pan {:.1}) -> goal ({}, {}, {:.1} deg, pan {:.1})",
            q.start[0],
            q.start[1],
            q.start[2].to_degrees(),
            q.start_pan.to_degrees(),
            q.goal[0],
            q.goal[1],
            q.goal[2].to_degrees(),
            q.goal_pan.to_degrees()
        );
        let outcome = planner.plan(q, &opts)?;
        let json_path = out.join(format!("{stem}.json"));
        match outcome {
            Outcome::Found(p) => {
                let mut v = serde_json::to_value(&*p)?;
                v["found"] = serde_json::Value::Bool(true);
                write(&json_path, serde_json::to_string_pretty(&v)? + "\n")?;
                let pic = out.join(format!("{stem}.png"));
                write_plan_picture(&pic, &scene, &rs, &p)?;
                let pic3 = out.join(format!("{stem}_3d.png"));
                write_plan_3d_picture(&pic3, &scene, &rs, &p)?;
                println!(
                    "            {} path: length {:.3}, rotation {:.1} deg, cost {:.3}, {} waypoints ({} raster steps), {} pan-only segment(s), verified on {} sampled poses; search {:.3}s",
                    if p.reliable { "reliable" } else { "BLIND" },
                    p.total_length,
                    p.total_rotation_deg,
                    p.cost,
                    p.waypoints.len(),
                    p.raster_steps,
                    p.intern_only_segments,
                    p.verification.poses_checked,
                    p.seconds
                );
                if !p.reliable {
                    println!(
                        "            no reliable path: {:.3} travelled outside L, longest blind stretch {:.3}",
                        p.blind_length, p.longest_blind_stretch
                    );
                }
                println!(
                    "wrote       {}, {}, {}",
                    json_path.display(),
                    pic.display(),
                    pic3.display()
                );
            }
            Outcome::NoPath(np) => {
                let v = serde_json::json!({
                    "found": false,
                    "reliable": false,
                    "kind": np.kind,
                    "reason": np.reason,
                    "waypoints": [],
                    "segments": [],
                });
                write(&json_path, serde_json::to_string_pretty(&v)? + "\n")?;
                println!("            no reliable path: {}", np.reason);
                println!("wrote       {}", json_path.display());
                code = NO_PATH_EXIT;
            }
        }
    }
    Ok(code)
}
