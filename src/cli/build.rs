//! `locspace-gpu build`: the main job.

use anyhow::Result;
use clap::Args;
use locspace::fmt::{or_dash, percent};
use locspace::output::{OutputOptions, write_build_into, write_report_into};

#[derive(Args)]
#[command(mut_arg("out", |a| a.visible_alias("export")))]
pub struct BuildArgs {
    #[command(flatten)]
    pub scene: super::SceneArgs,
    #[command(flatten)]
    pub backend: super::BackendArgs,
    #[command(flatten)]
    pub out: super::OutArgs,
    /// Also write one picture per layer (layers/layer_KKK.png).
    #[arg(long)]
    pub layer_images: bool,
    /// Also write the landmark set of every voxel: sets.npy (a set id per voxel) and set_table.npy (the sets as bits).
    #[arg(long)]
    pub sets: bool,
    #[command(flatten)]
    pub nav2: super::stack::Nav2Args,
    #[command(flatten)]
    pub markers: super::stack::MarkerArgs,
    /// Also write report.html: one self-contained page to explore the space in a browser (a heading slider, the landmarks counted under the pointer, the measures).
    #[arg(long)]
    pub html: bool,
}

pub fn run(a: BuildArgs) -> Result<i32> {
    let nav2 = a.nav2.options()?;
    let markers = a.markers.formats()?;
    let scene = a.scene.load()?;
    locspace::output::markers::check_formats(&scene, &markers)?;
    let generation = a.out.begin("build", "build", &a.scene, nav2.is_some())?;
    let out = generation.dir().to_path_buf();
    let engine = a.backend.engine(&scene)?;
    let d_lim = scene.optimize.min_distance;
    let build = engine.build(&scene.landmark_positions(), d_lim)?;
    let opts = OutputOptions {
        layer_images: a.layer_images,
        sets: a.sets,
        nav2,
        markers,
        html: a.html,
    };
    let bare = a.scene.scene.as_deref().is_some_and(super::is_map_yaml);
    let (_, files) = generation.write(|s| {
        let t = std::time::Instant::now();
        let timings = write_build_into(s, &scene, &engine, &build, &opts)?;
        summary(&scene, &engine, &build, bare, t.elapsed().as_secs_f64());
        if scene.robot.is_some() {
            robot_space(&scene, &engine, &build, s.path())?;
        }
        write_report_into(s, &scene, &engine, &build, &timings)
    })?;
    outln!("wrote       {} files to {}", files.len(), out.display());
    Ok(0)
}

/// The summary lines of a build.
fn summary(
    scene: &locspace::Scene,
    engine: &locspace::Engine,
    build: &locspace::Build,
    bare: bool,
    write_s: f64,
) {
    let g = &engine.env.grid;
    let m = &build.measures;
    let tm = &build.timings;
    outln!("scene       {} ({})", scene.name, scene.origin);
    for l in super::map_lines(scene, bare) {
        outln!("{l}");
    }
    outln!(
        "grid        {} x {} cells of {:.4} x {} layers of {} deg = {} voxels",
        g.nx,
        g.ny,
        g.h,
        g.layers,
        scene.grid.theta_step_deg,
        g.voxels()
    );
    for l in super::sensor_lines(scene) {
        outln!("{l}");
    }
    outln!("backend     {}", engine.backend_description());
    outln!(
        "volume      {:.2}% of W x 2pi ({:.4} units^2 rad)",
        100.0 * m.volume_fraction,
        m.volume
    );
    outln!(
        "components  {}{}; {} of at least {} units^2 rad counted in C",
        or_dash(m.components, |c| c.to_string()),
        m.component_list
            .first()
            .map(|c| format!(
                " (largest {:.1}% of the volume)",
                100.0 * c.volume / m.volume.max(f64::MIN_POSITIVE)
            ))
            .unwrap_or_default(),
        or_dash(m.components_counted, |c| c.to_string()),
        locspace::fmt::short(m.min_component)
    );
    outln!(
        "projected   {}% of W (some orientation)",
        percent(m.projected_area_fraction, 2)
    );
    outln!(
        "secure      {}% of W (every orientation)",
        percent(m.secure_area_fraction, 2)
    );
    match m.triangulation_quality {
        Some(q) => outln!(
            "triangulation {:.1}% of the volume has a landmark pair at 30..150 deg",
            100.0 * q
        ),
        None => outln!("triangulation n/a (no landmark sets)"),
    }
    outln!(
        "cost        C = K * volume / counted components = {} (K = {:.3})",
        or_dash(m.cost, |c| format!("{c:.4}")),
        m.k_factor
    );
    outln!(
        "time        setup {:.3}s, visibility {:.3}s, layers {:.3}s, measures {:.3}s, total {:.3}s; writing {:.2}s",
        tm.setup,
        tm.visibility,
        tm.layers,
        tm.measures,
        tm.total,
        write_s
    );
}

/// Robot-space summary lines, robot_space.json and the robot pictures
/// (DESIGN.md section 5), into `out`.
fn robot_space(
    scene: &locspace::Scene,
    engine: &locspace::Engine,
    build: &locspace::Build,
    out: &std::path::Path,
) -> locspace::Result<()> {
    use locspace::output::pictures::write_robot_pictures;
    use locspace::robot::RobotSpace;
    let rs = RobotSpace::new(
        scene,
        &engine.env.grid,
        &engine.env.free,
        &build.localizable,
    )?;
    let m = rs.measures(engine.env.area());
    outln!(
        "robot       radius {}, pan limit +-{} deg ({} layers); fits in {:.2}% of W",
        m.radius,
        m.pan_limit_deg,
        m.pan_layers,
        100.0 * m.fits_area_fraction
    );
    outln!(
        "robot space volume {:.2}% (sensor-space L where the robot fits: {:.2}%), components {} (without pan: {}), projected {:.2}%, secure {:.2}%",
        100.0 * m.volume_fraction,
        100.0 * m.restricted_volume_fraction,
        m.components,
        m.restricted_components,
        100.0 * m.projected_area_fraction,
        100.0 * m.secure_area_fraction
    );
    locspace::output::write_json(&out.join("robot_space.json"), &m)?;
    // The build's pictures read the map too (output::write_build): a map
    // image is read in milliseconds, next to building the robot space.
    let map = locspace::map::backdrop::for_map(scene.map.as_ref())?;
    write_robot_pictures(out, scene, &rs, map.as_ref())?;
    Ok(())
}
