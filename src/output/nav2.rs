//! nav2 costmap-filter masks (DESIGN.md section 8, "nav2/"): a keepout mask
//! and a speed mask as map_server maps in `mode: raw`, and the parameters
//! that load them (`filters.yaml`).
//!
//! map_server's raw mode (nav2_map_server/src/map_io.cpp, `loadMapFromFile`,
//! case `MapMode::Raw`) takes a pixel's grey value v as the OccupancyGrid
//! value when 0 <= v <= 100 and as -1 (no information) otherwise; negate and
//! the thresholds play no part, and image row 0 is the top of the map
//! (`data[width * (height - y - 1) + x]`). So a PGM pixel here IS the cell's
//! OccupancyGrid value, 255 standing for -1.
//!
//! Owns the mask values ([`MaskValues`]) and their files; reads finished
//! results (the free cells and the localizable voxels), computes nothing of
//! the localization space.

use super::{atomic_write, create_dir};
use crate::error::{Error, Result};
use crate::grid::Grid;
use serde::Serialize;
use serde_saphyr::{Commented, FlowSeq};
use std::path::{Path, PathBuf};

/// The pixel value map_server reads as -1 (no information) in raw mode.
pub const NO_INFORMATION: u8 = 255;

/// The default `--nav2-speed-floor`: the slowest share of the maximum speed
/// the speed mask asks for, in percent.
pub const DEFAULT_SPEED_FLOOR: u8 = 10;

/// The nav2 release whose parameter names filters.yaml follows.
pub const NAV2_RELEASE: &str = "Jazzy";

/// What `--nav2` writes beyond the defaults.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct Nav2Options {
    /// Percent in 1..=100: the speed limit where a cell is localizable in
    /// few orientations (0 is refused: the speed filter reads 0 as "no
    /// limit").
    pub speed_floor: u8,
}

impl Default for Nav2Options {
    fn default() -> Nav2Options {
        Nav2Options {
            speed_floor: DEFAULT_SPEED_FLOOR,
        }
    }
}

impl Nav2Options {
    /// Options with a checked speed floor; a refusal is an
    /// [`Error::Parameter`] named `"nav2_speed_floor"`.
    pub fn new(speed_floor: i64) -> Result<Nav2Options> {
        if !(1..=100).contains(&speed_floor) {
            return Err(Error::parameter(
                "nav2_speed_floor",
                speed_floor,
                "give a percent of the maximum speed in 1..100 (nav2's speed filter reads 0 as no limit)",
            ));
        }
        Ok(Nav2Options {
            speed_floor: speed_floor as u8,
        })
    }
}

/// The two masks' pixels, row-major, row 0 at the TOP (the largest y), as
/// map_server reads an image.
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct MaskValues {
    pub width: usize,
    pub height: usize,
    /// round(100 (1 - s)) on cells wholly in W, s the share of layers in
    /// which the cell is localizable; [`NO_INFORMATION`] elsewhere.
    pub keepout: Vec<u8>,
    /// 0 (no limit) where s = 1, else max(floor, round(100 s)), percent of
    /// the maximum speed; [`NO_INFORMATION`] off W.
    pub speed: Vec<u8>,
}

/// round(100 a / b) for 0 <= a <= b, b > 0, halves up (as `std::round`
/// does for positive values), in integers so no value depends on rounding
/// of a float.
fn percent(a: usize, b: usize) -> u8 {
    ((200 * a as u64 + b as u64) / (2 * b as u64)) as u8
}

impl MaskValues {
    /// The masks of a build: `free` (ny x nx, 1 where the cell lies wholly
    /// in W) and `localizable` (T x ny x nx, 0/1).
    pub fn new(grid: &Grid, free: &[u8], localizable: &[u8], opts: &Nav2Options) -> MaskValues {
        let (nx, ny, t) = (grid.nx, grid.ny, grid.layers);
        let cells = nx * ny;
        let mut layers_in = vec![0u32; cells];
        for layer in localizable.chunks_exact(cells) {
            for (n, &v) in layers_in.iter_mut().zip(layer) {
                *n += (v != 0) as u32;
            }
        }
        let mut keepout = vec![NO_INFORMATION; cells];
        let mut speed = vec![NO_INFORMATION; cells];
        for i in 0..ny {
            let top = ny - 1 - i;
            for j in 0..nx {
                let c = i * nx + j;
                if free[c] == 0 {
                    continue;
                }
                let k = layers_in[c] as usize;
                let px = top * nx + j;
                keepout[px] = percent(t - k, t);
                speed[px] = if k == t {
                    0
                } else {
                    percent(k, t).max(opts.speed_floor)
                };
            }
        }
        MaskValues {
            width: nx,
            height: ny,
            keepout,
            speed,
        }
    }
}

/// A map_server map YAML of a raw-mode mask (nav2_map_server map_io.cpp
/// `loadMapYaml`): `origin` the grid's lower-left corner (yaw 0),
/// `resolution` its cell size.
#[derive(Serialize)]
struct MaskYaml<'a> {
    image: &'a str,
    mode: &'static str,
    resolution: f64,
    origin: FlowSeq<[f64; 3]>,
    negate: u8,
    occupied_thresh: f64,
    free_thresh: f64,
}

/// The text of a mask's YAML, `what` its first comment line(s).
fn mask_yaml(image: &str, what: &str, grid: &Grid) -> Result<String> {
    let header = format!(
        "# {what}.\n\
         # Written by locspace-gpu. mode raw: a pixel's value is the OccupancyGrid value\n\
         # (0..100); 255 is -1, no information (cells not wholly in the workspace).\n\
         # Row 0 of the image is the top (largest y).\n"
    );
    super::yaml_text(
        &header,
        &MaskYaml {
            image,
            mode: "raw",
            resolution: grid.h,
            origin: FlowSeq([grid.origin.x, grid.origin.y, 0.0]),
            negate: 0,
            occupied_thresh: 0.65,
            free_thresh: 0.196,
        },
    )
}

/// Refuses an output folder whose path filters.yaml could not hold as it
/// is: YAML is UTF-8 text, and the masks are named by their path (absolute,
/// where map_server will read them). A refusal is an [`Error::Parameter`]
/// named `"out"`.
pub fn check_folder(dir: &Path) -> Result<()> {
    let abs = std::path::absolute(dir).unwrap_or_else(|_| dir.to_path_buf());
    if abs.to_str().is_none() {
        return Err(Error::parameter(
            "out",
            abs.display(),
            "filters.yaml names the nav2 masks by their path, and YAML, UTF-8 text, cannot hold this one, whose name is not valid UTF-8: give an output folder whose path is UTF-8",
        ));
    }
    Ok(())
}

/// A ROS 2 node's parameters, as a params file nests them.
#[derive(Serialize)]
struct Node<T> {
    #[serde(rename = "ros__parameters")]
    parameters: T,
}

/// A costmap filter mask's map_server.
#[derive(Serialize)]
struct MaskServer<'a> {
    frame_id: &'static str,
    topic_name: &'static str,
    yaml_filename: &'a str,
}

/// A costmap_filter_info_server: `type` 0 keepout, 1 speed in percent.
#[derive(Serialize)]
struct InfoServer {
    #[serde(rename = "type")]
    kind: u8,
    filter_info_topic: &'static str,
    mask_topic: &'static str,
    base: f64,
    multiplier: f64,
}

#[derive(Serialize)]
struct LifecycleManager {
    autostart: bool,
    node_names: FlowSeq<[&'static str; 4]>,
}

/// A costmap's filter plugin entry.
#[derive(Serialize)]
struct Filter {
    plugin: &'static str,
    enabled: bool,
    filter_info_topic: &'static str,
    #[serde(skip_serializing_if = "Option::is_none")]
    speed_limit_topic: Option<&'static str>,
}

#[derive(Serialize)]
struct Inflation {
    plugin: &'static str,
    cost_scaling_factor: Commented<f64>,
    inflation_radius: f64,
}

/// A costmap's filters, in the order of its `filters` list.
#[derive(Serialize)]
struct CostmapFilters {
    filters: FlowSeq<Vec<&'static str>>,
    keepout_filter: Filter,
    #[serde(skip_serializing_if = "Option::is_none")]
    speed_filter: Option<Filter>,
    keepout_inflation_layer: Inflation,
}

#[derive(Serialize)]
struct GlobalCostmap {
    global_costmap: Node<CostmapFilters>,
}

#[derive(Serialize)]
struct LocalCostmap {
    local_costmap: Node<CostmapFilters>,
}

/// filters.yaml, field by field.
#[derive(Serialize)]
struct FiltersYaml<'a> {
    keepout_filter_mask_server: Node<MaskServer<'a>>,
    keepout_costmap_filter_info_server: Node<InfoServer>,
    speed_filter_mask_server: Node<MaskServer<'a>>,
    speed_costmap_filter_info_server: Node<InfoServer>,
    lifecycle_manager_costmap_filters: Node<LifecycleManager>,
    global_costmap: GlobalCostmap,
    local_costmap: LocalCostmap,
}

/// filters.yaml: a map_server and a costmap_filter_info_server per mask
/// (topics matched), their lifecycle manager, and the costmap entries of
/// the keepout and speed filters, the keepout filter before an inflation
/// layer in the `filters` list.
pub fn filters_yaml(keepout_yaml: &str, speed_yaml: &str) -> Result<String> {
    let header = format!(
        "# nav2 parameters that load the masks beside this file (written by locspace-gpu).\n\
         # Parameter names follow nav2 {NAV2_RELEASE}: nav2_bringup/params/keepout_params.yaml,\n\
         # speed_filter_params.yaml and keepout_nav2_params.yaml, and docs.nav2.org (Costmap Filter\n\
         # Info Server, Keepout Filter, Speed Filter). Include it in your params file, run the four\n\
         # servers below under lifecycle_manager_costmap_filters, and point your controller_server's\n\
         # speed_limit_topic at /speed_limit. Speed filter values are percent of the maximum speed\n\
         # (type 1): speed_limit = base + multiplier * mask value, 0 = no limit.\n\
         # Filters take no inflation of their own: the inflation layer after the keepout\n\
         # filter inflates its lethal cells (docs.nav2.org, Keepout Filter, note).\n"
    );
    let mask = |topic, yaml_filename| Node {
        parameters: MaskServer {
            frame_id: "map",
            topic_name: topic,
            yaml_filename,
        },
    };
    let info = |kind, filter_info_topic, mask_topic| Node {
        parameters: InfoServer {
            kind,
            filter_info_topic,
            mask_topic,
            base: 0.0,
            multiplier: 1.0,
        },
    };
    let keepout_filter = || Filter {
        plugin: "nav2_costmap_2d::KeepoutFilter",
        enabled: true,
        filter_info_topic: "/keepout_costmap_filter_info",
        speed_limit_topic: None,
    };
    let inflation = || Inflation {
        plugin: "nav2_costmap_2d::InflationLayer",
        cost_scaling_factor: Commented(
            3.0,
            "nav2_bringup's values: tune them to your robot".into(),
        ),
        inflation_radius: 0.7,
    };
    let filters = FiltersYaml {
        keepout_filter_mask_server: mask("/keepout_filter_mask", keepout_yaml),
        keepout_costmap_filter_info_server: info(
            0,
            "/keepout_costmap_filter_info",
            "/keepout_filter_mask",
        ),
        speed_filter_mask_server: mask("/speed_filter_mask", speed_yaml),
        speed_costmap_filter_info_server: info(
            1,
            "/speed_costmap_filter_info",
            "/speed_filter_mask",
        ),
        lifecycle_manager_costmap_filters: Node {
            parameters: LifecycleManager {
                autostart: true,
                node_names: FlowSeq([
                    "keepout_filter_mask_server",
                    "keepout_costmap_filter_info_server",
                    "speed_filter_mask_server",
                    "speed_costmap_filter_info_server",
                ]),
            },
        },
        global_costmap: GlobalCostmap {
            global_costmap: Node {
                parameters: CostmapFilters {
                    filters: FlowSeq(vec![
                        "keepout_filter",
                        "speed_filter",
                        "keepout_inflation_layer",
                    ]),
                    keepout_filter: keepout_filter(),
                    speed_filter: Some(Filter {
                        plugin: "nav2_costmap_2d::SpeedFilter",
                        enabled: true,
                        filter_info_topic: "/speed_costmap_filter_info",
                        speed_limit_topic: Some("/speed_limit"),
                    }),
                    keepout_inflation_layer: inflation(),
                },
            },
        },
        local_costmap: LocalCostmap {
            local_costmap: Node {
                parameters: CostmapFilters {
                    filters: FlowSeq(vec!["keepout_filter", "keepout_inflation_layer"]),
                    keepout_filter: keepout_filter(),
                    speed_filter: None,
                    keepout_inflation_layer: inflation(),
                },
            },
        },
    };
    super::yaml_text(&header, &filters)
}

/// Writes `dir` (created if needed): keepout.pgm/.yaml, speed.pgm/.yaml and
/// filters.yaml, which names the mask files as they will be read from
/// `read_from` (the output folder's nav2/ when `dir` is a staging folder,
/// [`super::generation`]); returns their paths.
pub fn write_nav2(
    dir: &Path,
    read_from: &Path,
    grid: &Grid,
    free: &[u8],
    localizable: &[u8],
    opts: &Nav2Options,
) -> Result<Vec<PathBuf>> {
    if free.len() != grid.cells() || localizable.len() != grid.voxels() {
        return Err(Error::Internal(format!(
            "nav2 masks: {} free cells and {} voxels do not fit the grid {} x {} x {}",
            free.len(),
            localizable.len(),
            grid.nx,
            grid.ny,
            grid.layers
        )));
    }
    check_folder(read_from)?;
    create_dir(dir)?;
    let m = MaskValues::new(grid, free, localizable, opts);
    let mut files = Vec::new();
    let masks = [
        (
            "keepout",
            &m.keepout,
            "Keepout mask (nav2 KeepoutFilter, type 0): 100 where the robot localizes in no\n# orientation, 0 in every one",
        ),
        (
            "speed",
            &m.speed,
            "Speed mask (nav2 SpeedFilter, type 1): percent of the maximum speed; 0 = no limit,\n# where the robot localizes in every orientation",
        ),
    ];
    let mut yamls = Vec::new();
    for (name, px, what) in masks {
        let image = dir.join(format!("{name}.pgm"));
        atomic_write(&image, &super::pgm(m.width, m.height, px)?)?;
        let yaml = dir.join(format!("{name}.yaml"));
        atomic_write(
            &yaml,
            mask_yaml(&format!("{name}.pgm"), what, grid)?.as_bytes(),
        )?;
        files.extend([image, yaml.clone()]);
        let read = read_from.join(format!("{name}.yaml"));
        let read = std::path::absolute(&read).unwrap_or(read);
        // UTF-8: check_folder.
        yamls.push(read.to_string_lossy().into_owned());
    }
    let filters = dir.join("filters.yaml");
    atomic_write(&filters, filters_yaml(&yamls[0], &yamls[1])?.as_bytes())?;
    files.push(filters);
    Ok(files)
}

#[cfg(test)]
mod tests {
    use super::*;
    use glam::DVec2;

    #[test]
    fn percent_rounds_halves_up_in_integers() {
        assert_eq!(percent(0, 72), 0);
        assert_eq!(percent(72, 72), 100);
        assert_eq!(percent(1, 200), 1); // 0.5 rounds up
        assert_eq!(percent(1, 201), 0);
        assert_eq!(percent(36, 72), 50);
    }

    #[test]
    fn masks_put_row_zero_at_the_top() {
        let grid = Grid {
            origin: DVec2::ZERO,
            h: 1.0,
            nx: 2,
            ny: 2,
            layers: 4,
            step: std::f64::consts::FRAC_PI_2,
        };
        // Cell (0, 0) bottom left: in all 4 layers; (0, 1): in 1; (1, 0):
        // none; (1, 1): not free.
        let free = [1, 1, 1, 0];
        let mut loc = vec![0u8; 16];
        for k in 0..4 {
            loc[k * 4] = 1;
        }
        loc[1] = 1;
        let m = MaskValues::new(&grid, &free, &loc, &Nav2Options { speed_floor: 30 });
        assert_eq!(m.keepout, vec![100, 255, 0, 75]);
        assert_eq!(m.speed, vec![30, 255, 0, 30]);
        assert!(Nav2Options::new(0).is_err() && Nav2Options::new(101).is_err());
    }
}
