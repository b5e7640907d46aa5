//! Scenes: the workspace, the sensor, the grid parameters, the robot, the
//! landmarks and the planning queries, as read from a TOML file (DESIGN.md
//! section 6) and validated.
//!
//! Owns TOML -> validated [`Scene`] and every refusal on the way (each
//! names the file, the line, the field and what would be valid; a value
//! given by [`SceneOverrides`] is refused by its own name instead), the
//! snapping of landmarks onto walls, and writing a scene back. Nothing
//! downstream re-checks a scene's invariants. It never builds or touches
//! the voxel grid: it only asks the grid for its size, to refuse a grid
//! that cannot exist before anything is allocated.
//!
//! A workspace is given as rings, as a ROS map YAML file (`[workspace]
//! map = ...`, read by [`crate::map`]) or as a CAD drawing (`[workspace]
//! dxf = ...`, drawing.rs, read by [`crate::map::dxf`]); a map-built
//! workspace is valid by construction and skips the rings' pairwise checks.
//!
//! The steps, one file each: raw.rs reads the text into the schema,
//! overrides.rs puts the overrides in place of the file's values,
//! validate.rs (with polygon.rs for the rings and place.rs for the
//! landmarks) judges every section, write.rs writes a scene back. Nothing
//! here may panic on any input: the fuzz tests in `tests/all/fuzz_scene.rs`
//! hold it to that.

mod drawing;
mod field;
mod landmarks_csv;
mod overrides;
mod place;
mod polygon;
mod raw;
mod roi;
mod sensors;
mod shape;
mod validate;
mod write;

pub use overrides::SceneOverrides;
pub use roi::{MASK_WHITE, Roi, RoiMask, RoiShape};
pub use sensors::{MAX_SENSORS, Sensor};
pub use shape::{BYTES_PER_VOXEL, MAX_SIDE_CELLS, Shape, check_grid};
pub use write::exact_degrees;

use crate::error::{Error, Result};
use crate::geometry::Workspace;
use glam::DVec2;
use std::path::Path;

/// Largest grid side accepted, in cells.
pub const MAX_RESOLUTION: u32 = 16384;
/// Largest coordinate magnitude accepted: far beyond any real building, and
/// small enough that squared lengths and areas never overflow an f64.
pub const MAX_COORDINATE: f64 = 1e12;
/// Most layers a grid may have: the engine stores layer ranges in 16-bit
/// fields ([`crate::visibility::LayerRange`] is built on this cap).
pub const MAX_LAYERS: usize = 65535;

/// Parses and validates a scene. `origin` names the file in messages.
pub fn parse_scene(text: &str, origin: &str, overrides: &SceneOverrides) -> Result<Scene> {
    let mut raw = raw::read(text, origin)?;
    overrides.apply(&mut raw);
    let scene = validate::scene(raw, origin, text, None)?;
    // Refuses a grid too large for memory before anything is allocated.
    check_grid(&scene)?;
    Ok(scene)
}

/// The embedded default scene (the U-shaped hall of the paper's Fig. 5).
pub const DEFAULT_SCENE_TOML: &str = include_str!("../../scenes/u_shape.toml");
/// Name shown for the embedded default scene in messages.
pub const DEFAULT_SCENE_ORIGIN: &str = "<embedded u_shape.toml>";

/// The robot's sensors and how many landmarks it needs (DESIGN.md 1): a
/// landmark counts when one of the sensors sees it.
#[derive(Clone, Debug, PartialEq)]
pub struct Sensors {
    /// l: distinct landmarks needed to localize, >= 1.
    pub min_landmarks: u32,
    /// The sensors, at least one and at most [`MAX_SENSORS`], in file
    /// order; all at the robot's centre.
    pub list: Vec<Sensor>,
    /// Listed as `[[sensors]]` (written back so; the reports list them);
    /// false for `[sensor]` alone, one sensor at yaw 0.
    pub listed: bool,
}

/// How the grid is sized: cells along the longer side, or a cell size.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum CellSpec {
    Resolution(u32),
    CellSize(f64),
}

/// Grid parameters of the scene file.
#[derive(Clone, Debug, PartialEq)]
pub struct GridParams {
    pub cells: CellSpec,
    /// Layer width in degrees (divides 360).
    pub theta_step_deg: f64,
}

impl GridParams {
    /// Number of layers T = 360 / theta_step.
    pub fn layers(&self) -> usize {
        (360.0 / self.theta_step_deg).round() as usize
    }
    /// Layer width in radians.
    pub fn theta_step(&self) -> f64 {
        self.theta_step_deg.to_radians()
    }
}

/// The optional circular robot with a pan sensor (DESIGN.md section 5).
#[derive(Clone, Debug, PartialEq)]
pub struct Robot {
    pub radius: f64,
    /// beta_lim in radians.
    pub pan_limit: f64,
}

impl Robot {
    /// A robot checked as the scene file's `[robot]` is: a radius >= 0 and
    /// a pan limit in [0, 180] degrees. A refusal is an
    /// [`Error::Parameter`] named `"radius"` or `"pan_limit_deg"`.
    pub fn new(radius: f64, pan_limit_deg: f64) -> Result<Robot> {
        if let Some(m) = validate::radius_problem(radius) {
            return Err(Error::parameter("radius", crate::fmt::short(radius), m));
        }
        if let Some(m) = validate::pan_limit_problem(pan_limit_deg) {
            let v = crate::fmt::short(pan_limit_deg);
            return Err(Error::parameter("pan_limit_deg", v, m));
        }
        Ok(Robot {
            radius,
            pan_limit: pan_limit_deg.to_radians(),
        })
    }
}

crate::named_enum! {
    /// Where the optimiser may put landmarks: anywhere in the closed W, only
    /// on its boundary, or both compared (one run each).
    pub enum PlacementMode {
        /// Anywhere in the closed workspace.
        Inside = "inside",
        /// On the boundary of W (outer ring and obstacles).
        Border = "border",
        /// Both of the above, compared run by run.
        Both = "both",
    }
}

impl PlacementMode {
    /// The single placements a choice stands for: `Both` is `Inside` then
    /// `Border`; the others are themselves.
    pub fn modes(self) -> &'static [PlacementMode] {
        match self {
            PlacementMode::Inside => &[PlacementMode::Inside],
            PlacementMode::Border => &[PlacementMode::Border],
            PlacementMode::Both => &[PlacementMode::Inside, PlacementMode::Border],
        }
    }
}

/// Defaults for `optimize`.
#[derive(Clone, Debug, PartialEq)]
pub struct OptimizeParams {
    pub placement: PlacementMode,
    /// d_lim of the placement cost.
    pub min_distance: Option<f64>,
    /// Smallest volume of a component the cost counts (units^2 rad;
    /// `None`: the default of `measures::min_component`).
    pub min_component: Option<f64>,
}

/// A landmark, in file order (its index is its bit in the masks).
#[derive(Clone, Debug, PartialEq)]
pub struct Landmark {
    /// Position in scene units, in W. A position the file put outside W but
    /// within [`Scene::snap_tolerance`] of its boundary is moved onto it.
    pub pos: DVec2,
    pub name: Option<String>,
    /// Where it can be detected from (DESIGN.md 1), the file's values with
    /// the scene's `[markers]` defaults and the wall's normal filled in.
    pub marker: Marker,
}

/// How a marker is detected (DESIGN.md 1): from within `max_incidence` of
/// the direction it faces, and at a distance in [`min_range`, `range`].
/// Resolved: nothing here is "use the default" any more.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Marker {
    /// The direction it faces (radians, in (-pi, pi]): the file's
    /// `normal_deg`, else the wall's inward normal (the bisector of the
    /// free angle at a vertex); `None` for a free-standing landmark without
    /// one, which is seen from all directions.
    pub normal: Option<f64>,
    /// Largest angle between the normal and the direction from the marker
    /// to the sensor (radians, in (0, pi]; pi: no cone).
    pub max_incidence: f64,
    /// Nearest distance it is detected at (>= 0).
    pub min_range: f64,
    /// Farthest distance it is detected at (> `min_range`); `None`: the
    /// sensor's range. The sensor's range applies as well.
    pub range: Option<f64>,
}

impl Marker {
    /// Seen from everywhere the sensor alone allows.
    pub const ANY: Marker = Marker {
        normal: None,
        max_incidence: std::f64::consts::PI,
        min_range: 0.0,
        range: None,
    };

    /// The cone (normal, max_incidence) when it restricts directions: a
    /// normal and a max incidence below pi.
    pub fn cone(&self) -> Option<(f64, f64)> {
        let n = self.normal?;
        (self.max_incidence < std::f64::consts::PI).then_some((n, self.max_incidence))
    }
}

/// The scene-wide defaults of `[markers]`, for every landmark that does not
/// give its own (the optimiser's included).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct MarkerDefaults {
    /// Radians in (0, pi]; pi (the default): no cone. Applies only to a
    /// landmark with a normal (on a wall, or given).
    pub max_incidence: f64,
    pub min_range: f64,
    /// `None`: the sensor's range.
    pub range: Option<f64>,
}

impl Default for MarkerDefaults {
    fn default() -> MarkerDefaults {
        MarkerDefaults {
            max_incidence: std::f64::consts::PI,
            min_range: 0.0,
            range: None,
        }
    }
}

impl MarkerDefaults {
    /// The marker of a landmark at `pos` that gives nothing of its own: the
    /// defaults, facing the room when `pos` is on a wall of `ws`.
    pub fn at(&self, ws: &Workspace, pos: DVec2) -> Marker {
        Marker {
            normal: wall_normal(ws, pos),
            max_incidence: self.max_incidence,
            min_range: self.min_range,
            range: self.range,
        }
    }
}

pub use place::{Facing, facing, same_marker_tolerance, wall_normal};

/// A planning query: poses (x, y, theta in radians) of the robot; a scene
/// file's theta_deg is reduced into [0, 360) first
/// ([`crate::geometry::heading_deg`]), so a query read has theta in
/// [0, 2 pi).
#[derive(Clone, Debug, PartialEq)]
pub struct PlanQuery {
    pub start: [f64; 3],
    pub goal: [f64; 3],
    /// Pan angles in radians at start and goal (0 unless given).
    pub start_pan: f64,
    pub goal_pan: f64,
}

/// A validated scene.
#[derive(Clone, Debug, PartialEq)]
pub struct Scene {
    pub name: String,
    /// Where it came from (a path, or the embedded default), for messages.
    pub origin: String,
    pub workspace: Workspace,
    pub sensors: Sensors,
    pub grid: GridParams,
    pub robot: Option<Robot>,
    pub optimize: OptimizeParams,
    pub landmarks: Vec<Landmark>,
    /// `[markers]`: what a landmark that gives no marker fields of its own
    /// gets.
    pub markers: MarkerDefaults,
    pub plans: Vec<PlanQuery>,
    /// Regions of interest, in file order.
    pub roi: Vec<Roi>,
    /// The map the workspace was outlined from (`[workspace] map = ...`, or
    /// [`Scene::from_map_yaml`]): its file, thresholds, region and edge
    /// counts; `None` for a workspace given as rings.
    pub map: Option<crate::map::MapInfo>,
}

/// The sensor and grid of a scene made from a bare map
/// ([`Scene::from_map_yaml`]).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct MapDefaults {
    /// Metres.
    pub range: f64,
    pub fov_deg: f64,
    pub min_landmarks: u32,
    pub theta_step_deg: f64,
    /// Metres; the map's resolution instead when that is coarser.
    pub cell_size: f64,
}

/// What [`Scene::from_map_yaml`] gives a bare map: a 10 m, 180 degree
/// sensor that needs 2 landmarks, 5 degree layers, 0.1 m cells.
pub const MAP_DEFAULTS: MapDefaults = MapDefaults {
    range: 10.0,
    fov_deg: 180.0,
    min_landmarks: 2,
    theta_step_deg: 5.0,
    cell_size: 0.1,
};

/// Most landmarks a scene may hold (real warehouses have 100-300
/// reflectors): landmark sets are bitsets of any width, and counts.npy is
/// uint16 beyond 255 landmarks; the grid's memory check counts them too.
pub const MAX_LANDMARKS: usize = 65_535;

/// Largest l (`min_landmarks`): the layers' counts saturate at 255, which
/// decides counts >= l exactly for every l up to it.
pub const MAX_MIN_LANDMARKS: i64 = 255;

impl Scene {
    /// Reads and validates a scene file.
    pub fn load(path: &Path, overrides: &SceneOverrides) -> Result<Scene> {
        let text =
            crate::text::read_utf8(path, "cannot read scene file", "a scene file is TOML text")?;
        parse_scene(&text, &path.display().to_string(), overrides)
    }

    /// A scene made from a bare ROS map YAML file: the largest free region
    /// of the map (unknown pixels as obstacles), no landmarks, and the
    /// sensor and grid of [`MAP_DEFAULTS`] (range 10 m, opening 180
    /// degrees, 2 landmarks needed, theta step 5 degrees, cell size 0.1 m or
    /// the map's resolution if coarser), each replaced by `overrides` where
    /// given. The scene is named after the file; refusals of the map name
    /// the YAML file and its field.
    pub fn from_map_yaml(path: &Path, overrides: &SceneOverrides) -> Result<Scene> {
        let world = crate::map::load(path, &crate::map::MapOptions::default())?;
        let d = MAP_DEFAULTS;
        let cell = d.cell_size.max(world.info.meta.resolution);
        let text = format!(
            "[workspace]\n[sensor]\nrange = {:?}\nfov_deg = {:?}\nmin_landmarks = {}\n[grid]\ncell_size = {cell:?}\ntheta_step_deg = {:?}\n",
            d.range, d.fov_deg, d.min_landmarks, d.theta_step_deg
        );
        let origin = path.display().to_string();
        let mut raw = raw::read(&text, &origin)?;
        overrides.apply(&mut raw);
        let scene = validate::scene(raw, &origin, &text, Some(world))?;
        check_grid(&scene)?;
        Ok(scene)
    }

    /// The embedded default scene.
    pub fn default_scene(overrides: &SceneOverrides) -> Result<Scene> {
        parse_scene(DEFAULT_SCENE_TOML, DEFAULT_SCENE_ORIGIN, overrides)
    }

    /// Reads `path`, or the embedded default when `None`.
    pub fn load_or_default(path: Option<&Path>, overrides: &SceneOverrides) -> Result<Scene> {
        match path {
            Some(p) => Scene::load(p, overrides),
            None => Scene::default_scene(overrides),
        }
    }

    /// Why a landmark cannot go at `p`: on a map, which pixel it is on and
    /// how far the nearest free pixel is (the map is read again: this is
    /// the refusal path); else `generic`, the workspace's words.
    pub(crate) fn landmark_refusal(&self, p: DVec2, generic: String) -> String {
        let Some(info) = self.map.as_ref().filter(|_| p.is_finite()) else {
            return generic;
        };
        let options = crate::map::MapOptions {
            unknown: info.unknown,
            region: info.region.map(DVec2::from),
        };
        let world = match &info.drawing {
            Some(d) => crate::map::dxf::reload(d),
            None => crate::map::load(&info.yaml, &options),
        };
        match world {
            Ok(world) => world.landmark_problem(p),
            Err(_) => generic,
        }
    }

    /// Distance within which a landmark is taken to sit on the boundary.
    pub fn snap_tolerance(&self) -> f64 {
        snap_tolerance(&self.workspace)
    }

    /// Same scene with other landmarks (validated and snapped like the
    /// file's), each with the `[markers]` defaults and the normal of the
    /// wall it lands on; one at the position of a landmark of this scene
    /// keeps that landmark's marker (the k-th there its k-th). More than [`MAX_LANDMARKS`] is an [`Error::Parameter`]
    /// named `"landmarks"`.
    pub fn with_landmarks(&self, positions: &[DVec2]) -> Result<Scene> {
        if positions.len() > MAX_LANDMARKS {
            let n = positions.len();
            return Err(Error::parameter(
                "landmarks",
                format!("({n} landmarks)"),
                format!("{n} landmarks given; at most {MAX_LANDMARKS} are supported"),
            ));
        }
        let mut s = self.clone();
        s.landmarks = Vec::with_capacity(positions.len());
        for (i, &p) in positions.iter().enumerate() {
            let pos = place::place_landmark(&self.workspace, p).map_err(|m| Error::Invalid {
                origin: self.origin.clone(),
                field: format!("landmarks[{i}]"),
                line: None,
                message: self.landmark_refusal(p, m),
            })?;
            // As `visibility::Env::landmarks` does: the k-th landmark at a
            // position of this scene's own is its k-th marker there.
            let nth = s.landmarks.iter().filter(|l| l.pos == pos).count();
            let own = self.landmarks.iter().filter(|l| l.pos == pos).nth(nth);
            let marker = own.map_or_else(|| self.markers.at(&self.workspace, pos), |l| l.marker);
            s.landmarks.push(Landmark {
                pos,
                name: None,
                marker,
            });
        }
        Ok(s)
    }

    /// A marker listed twice: when landmark b lies within
    /// [`same_marker_tolerance`] of an earlier landmark a (the smallest such
    /// b), what is wrong, naming both as `landmarks[b]` and `landmarks[a]`.
    /// Every reader of a user's landmarks refuses them (a scene file, a
    /// landmarks file, `evaluate`'s placements); [`Scene::with_landmarks`]
    /// does not, for the optimiser's own candidates.
    pub fn listed_twice(&self) -> Option<String> {
        let pos = self.landmark_positions();
        let tol = same_marker_tolerance(&self.workspace);
        let (a, b) = place::twin(&pos, tol)?;
        let l = self.sensors.min_landmarks;
        let (later, earlier) = (format!("landmarks[{b}]"), format!("landmarks[{a}]"));
        Some(place::twin_message(&later, &earlier, pos[a], tol, l))
    }

    /// Landmarks that face along or into their wall (DESIGN.md 6): on a
    /// wall, with a cone, whose normal does not point into the room, though
    /// part of their cone does (a cone with no direction into the room is
    /// refused when read). One line each, naming the landmark, the share of
    /// its cone that sees the room and the wall's inward normal; what the
    /// binary prints as warnings.
    pub fn marker_warnings(&self) -> Vec<String> {
        let deg = |a: f64| crate::fmt::deg(a.to_degrees());
        let mut out = Vec::new();
        for (b, l) in self.landmarks.iter().enumerate() {
            let Some((n, i)) = l.marker.cone() else {
                continue;
            };
            let Some(f) = place::facing(&self.workspace, l.pos, n, i) else {
                continue;
            };
            if f.into_room {
                continue;
            }
            let name = l
                .name
                .as_ref()
                .map(|n| format!(" \"{n}\""))
                .unwrap_or_default();
            out.push(format!(
                "landmarks[{b}]{name} at ({}, {}) faces {} degrees, along or into its wall: only {} of its cone's {} degrees look into the room; the wall's inward normal there is {} degrees (normal_deg is the direction the marker faces, counter-clockwise from +x, not a compass bearing)",
                crate::fmt::short(l.pos.x),
                crate::fmt::short(l.pos.y),
                deg(n),
                deg(f.seen),
                deg(f.cone),
                deg(f.inward),
            ));
        }
        out
    }

    /// Landmark positions in file order.
    pub fn landmark_positions(&self) -> Vec<DVec2> {
        self.landmarks.iter().map(|l| l.pos).collect()
    }

    /// A short label for landmark `b` (its name, else "L{b}").
    pub fn landmark_label(&self, b: usize) -> String {
        self.landmarks
            .get(b)
            .and_then(|l| l.name.clone())
            .unwrap_or_else(|| format!("L{b}"))
    }

    /// Same scene with the robot's radius and pan limit (degrees) replaced
    /// where given (the rest from the scene's `[robot]`, else 0). Checked
    /// like the file's, and a radius too large for the workspace's bounding
    /// box is refused too; a refusal is an [`Error::Parameter`] named
    /// `"radius"` or `"pan_limit_deg"` that says which field it overrides.
    pub fn with_robot(&self, radius: Option<f64>, pan_limit_deg: Option<f64>) -> Result<Scene> {
        let short = crate::fmt::short;
        let refuse = |name, field, v: f64, message| {
            overrides::refusal(name, field, &self.origin, short(v), message)
        };
        let mut robot = self.robot.clone().unwrap_or(Robot {
            radius: 0.0,
            pan_limit: 0.0,
        });
        if let Some(r) = radius {
            let (lo, hi) = self.workspace.bbox();
            let room = (hi - lo).min_element() / 2.0;
            let too_big = (r > room).then(|| {
                format!(
                    "a robot of radius {} does not fit in the workspace, whose bounding box is {} x {}; give a radius below {}",
                    short(r),
                    short(hi.x - lo.x),
                    short(hi.y - lo.y),
                    short(room)
                )
            });
            if let Some(m) = validate::radius_problem(r).or(too_big) {
                return Err(refuse("radius", "robot.radius", r, m));
            }
            robot.radius = r;
        }
        if let Some(p) = pan_limit_deg {
            if let Some(m) = validate::pan_limit_problem(p) {
                return Err(refuse("pan_limit_deg", "robot.pan_limit_deg", p, m));
            }
            robot.pan_limit = p.to_radians();
        }
        let mut s = self.clone();
        s.robot = Some(robot);
        Ok(s)
    }

    /// The scene as TOML that [`Scene::load`] reads back to the same scene.
    pub fn to_toml(&self) -> String {
        write::write_scene(self)
    }
}

/// Snap tolerance for a workspace: 1e-7 of its larger side.
pub fn snap_tolerance(w: &Workspace) -> f64 {
    let (lo, hi) = w.bbox();
    let ext = (hi - lo).max_element();
    1e-7 * ext
}
