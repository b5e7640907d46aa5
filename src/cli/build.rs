//! `locspace-gpu build`: the main job.

use anyhow::Result;
use clap::Args;
use locspace::fmt::percent;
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
    let g = &build.grid;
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
    for l in super::measure_lines(m) {
        outln!("{l}");
    }
    // On the GPU path the two stages are one submission, timed as one.
    let stages = match engine.backend_name() {
        "gpu" => format!("visibility and layers {:.3}s", tm.visibility),
        _ => format!("visibility {:.3}s, layers {:.3}s", tm.visibility, tm.layers),
    };
    outln!(
        "time        setup {:.3}s, {stages}, measures {:.3}s, total {:.3}s; writing {:.2}s",
        tm.setup,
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
    let rs = RobotSpace::new(scene, &build.grid, &build.free, &build.localizable)?;
    let m = rs.measures(engine.area());
    outln!(
        "robot       radius {}, pan limit +-{} deg ({} layers); fits in {}% of W",
        m.radius,
        locspace::fmt::deg(m.pan_limit_deg),
        m.pan_layers,
        percent(Some(m.fits_area_fraction), 2)
    );
    outln!(
        "robot space volume {}% (sensor-space L where the robot fits: {}%), components {} (without pan: {}), projected {}%, secure {}%",
        percent(Some(m.volume_fraction), 2),
        percent(Some(m.restricted_volume_fraction), 2),
        m.components,
        m.restricted_components,
        percent(Some(m.projected_area_fraction), 2),
        percent(Some(m.secure_area_fraction), 2)
    );
    locspace::output::write_json(&out.join("robot_space.json"), &m)?;
    // The build's pictures read the map too (output::write_build): a map
    // image is read in milliseconds, next to building the robot space.
    let map = locspace::map::backdrop::for_map(scene.map.as_ref())?;
    write_robot_pictures(out, scene, &rs, map.as_ref())?;
    Ok(())
}
