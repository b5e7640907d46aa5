//! `locspace-gpu plan`: reliable paths (paper section 5).

use anyhow::Result;
use clap::Args;
use locspace::output::files::PlanFile;
use locspace::output::generation::Staging;
use locspace::output::pictures::{write_plan_3d_picture, write_plan_picture};
use locspace::output::write_json;
use locspace::planner::{Outcome, PlanOptions, Planner};
use locspace::robot::RobotSpace;
use locspace::scene::PlanQuery;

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
    #[arg(long = "start-pan", allow_hyphen_values = true, value_parser = super::finite)]
    pub start_pan: Option<f64>,
    /// Pan angle at the goal, degrees (default 0).
    #[arg(long = "goal-pan", allow_hyphen_values = true, value_parser = super::finite)]
    pub goal_pan: Option<f64>,
    /// w in cost = path length + w * rotation (scene units per radian of
    /// robot and pan rotation).
    #[arg(long = "rotation-weight", default_value_t = 1.0, value_parser = super::finite, allow_hyphen_values = true)]
    pub rotation_weight: f64,
    /// When no reliable path exists, return the path that minimises the
    /// motion outside L, with its longest blind stretch.
    #[arg(long = "allow-blind")]
    pub allow_blind: bool,
    /// Override the scene's [robot] radius.
    #[arg(long, value_parser = super::finite, allow_hyphen_values = true)]
    pub radius: Option<f64>,
    /// Override the scene's [robot] pan_limit_deg.
    #[arg(long = "pan-limit", value_name = "PAN_LIMIT", value_parser = super::finite, allow_hyphen_values = true)]
    pub pan_limit_deg: Option<f64>,
    /// Keep the raster path (no straight shortcuts).
    #[arg(long = "no-smooth")]
    pub no_smooth: bool,
    #[command(flatten)]
    pub out: super::OutArgs,
}

/// "X,Y,THETA" (degrees) -> [x, y, theta in radians].
fn pose(name: &'static str, s: &str) -> Result<[f64; 3]> {
    let v: Vec<f64> = s
        .split(',')
        .map(|p| p.trim().parse::<f64>())
        .collect::<Result<_, _>>()
        .map_err(|_| locspace::Error::parameter(name, s, "give X,Y,THETA as three numbers"))?;
    if v.len() != 3 || v.iter().any(|c| !c.is_finite()) {
        return Err(locspace::Error::parameter(
            name,
            s,
            "give X,Y,THETA as three finite numbers, e.g. 1.5,2,90",
        )
        .into());
    }
    Ok([
        v[0],
        v[1],
        locspace::geometry::heading_deg(v[2]).to_radians(),
    ])
}

/// The queries to plan: --start/--goal, else the scene's [[plan]] ones;
/// --start-pan / --goal-pan apply to either.
fn queries(a: &PlanArgs, scene: &locspace::Scene) -> Result<Vec<PlanQuery>> {
    let mut qs = match (&a.start, &a.goal) {
        (Some(s), Some(g)) => vec![PlanQuery {
            start: pose("start", s)?,
            goal: pose("goal", g)?,
            start_pan: 0.0,
            goal_pan: 0.0,
        }],
        _ => {
            if scene.plans.is_empty() {
                return Err(locspace::Error::Query(format!(
                    "{}: no [[plan]] query in the scene; give --start X,Y,THETA --goal X,Y,THETA",
                    scene.origin
                ))
                .into());
            }
            scene.plans.clone()
        }
    };
    for q in &mut qs {
        if let Some(p) = a.start_pan {
            q.start_pan = p.to_radians();
        }
        if let Some(p) = a.goal_pan {
            q.goal_pan = p.to_radians();
        }
    }
    Ok(qs)
}

pub fn run(a: PlanArgs) -> Result<i32> {
    let mut scene = a.scene.load()?;
    if a.radius.is_some() || a.pan_limit_deg.is_some() {
        scene = scene.with_robot(a.radius, a.pan_limit_deg)?;
    }
    let queries = queries(&a, &scene)?;
    let opts = PlanOptions {
        rotation_weight: a.rotation_weight,
        allow_blind: a.allow_blind,
        smooth: !a.no_smooth,
    };
    // Before any work: the range depends on the grid alone.
    opts.check(&locspace::grid::Grid::new(&scene)?)?;
    let generation = a.out.begin("plan", "plan", &a.scene, false)?;
    let engine = a.backend.engine(&scene)?;
    let build = engine.build(&scene.landmark_positions(), None)?;
    let rs = RobotSpace::new(&scene, &build.grid, &build.free, &build.localizable)?;
    let planner = Planner::new(&scene, &rs);
    // Every query is judged before the first is planned, so a bad one is
    // refused before any work and names where it was given.
    let from_scene = a.start.is_none();
    for (n, q) in queries.iter().enumerate() {
        planner.check(q).map_err(|e| match e {
            locspace::Error::Query(m) if from_scene => {
                locspace::Error::Query(format!("{}: `plan[{n}]`: {m}", scene.origin))
            }
            e => e,
        })?;
    }
    outln!("scene       {} ({})", scene.name, scene.origin);
    outln!(
        "robot       radius {}, pan limit +-{} deg ({} layers of {} deg); L built in {:.3}s on {}",
        rs.radius,
        locspace::fmt::deg(rs.pan_limit.to_degrees()),
        rs.pan_layers,
        scene.grid.theta_step_deg,
        build.timings.total,
        engine.backend_description()
    );
    let map = locspace::map::backdrop::for_map(scene.map.as_ref())?;
    let ((code, wrote), _) = generation.write(|s| {
        let mut code = 0;
        let mut wrote = Vec::new();
        for (n, q) in queries.iter().enumerate() {
            let stem = if queries.len() == 1 {
                "plan".to_string()
            } else {
                format!("plan-{n}")
            };
            let (found, line) =
                plan_one(&planner, &scene, &rs, &opts, s, &stem, n, q, map.as_ref())?;
            if !found {
                code = NO_PATH_EXIT;
            }
            wrote.push(line);
        }
        Ok((code, wrote))
    })?;
    for line in wrote {
        outln!("{line}");
    }
    Ok(code)
}

/// Plans one query, writes its files and prints its lines; false when there
/// is no path, with the line naming its files (printed once they are in
/// place).
#[allow(clippy::too_many_arguments)]
fn plan_one(
    planner: &Planner,
    scene: &locspace::Scene,
    rs: &RobotSpace,
    opts: &PlanOptions,
    out: &Staging,
    stem: &str,
    n: usize,
    q: &PlanQuery,
    map: Option<&locspace::map::backdrop::Backdrop>,
) -> locspace::Result<(bool, String)> {
    outln!(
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
    let json_path = out.path().join(format!("{stem}.json"));
    match planner.plan(q, opts)? {
        Outcome::Found(p) => {
            write_json(&json_path, &PlanFile::found(&p))?;
            let pic = out.path().join(format!("{stem}.png"));
            write_plan_picture(&pic, scene, rs, &p, map)?;
            let pic3 = out.path().join(format!("{stem}_3d.png"));
            write_plan_3d_picture(&pic3, scene, rs, &p)?;
            outln!(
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
                outln!(
                    "            no reliable path: {:.3} travelled outside L, {:.1} deg turned outside L, longest blind stretch {:.3}",
                    p.blind_length,
                    p.blind_rotation_deg,
                    p.longest_blind_stretch
                );
            }
            let wrote = format!(
                "wrote       {}, {}, {}",
                out.final_path(&json_path).display(),
                out.final_path(&pic).display(),
                out.final_path(&pic3).display()
            );
            Ok((true, wrote))
        }
        Outcome::NoPath(np) => {
            write_json(&json_path, &PlanFile::no_path(&np))?;
            outln!("            no reliable path: {}", np.reason);
            let wrote = format!("wrote       {}", out.final_path(&json_path).display());
            Ok((false, wrote))
        }
    }
}
