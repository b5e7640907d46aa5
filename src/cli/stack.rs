//! The flags of the files that go back into a user's stack: nav2 masks
//! (`build`, `evaluate`) and marker lists (`build`, `optimize`). Parsed and
//! checked here, written by `locspace::output`.

use anyhow::Result;
use clap::Args;
use locspace::output::markers::{ImkOptions, MarkerFormat, MarkerFormats, TagOptions};
use locspace::output::nav2::{DEFAULT_SPEED_FLOOR, Nav2Options};

/// `--nav2` and its speed floor.
#[derive(Args, Clone, Debug)]
pub struct Nav2Args {
    /// Also write nav2/ in the output folder: keepout and speed costmap-filter masks (map_server YAML + PGM, mode raw) and filters.yaml, the nav2 parameters that load them.
    #[arg(long)]
    pub nav2: bool,
    /// The speed mask's slowest limit, percent of the maximum speed (1..100; 0 would read as no limit): where a cell is localizable in few orientations.
    #[arg(long = "nav2-speed-floor", value_name = "PERCENT", default_value_t = DEFAULT_SPEED_FLOOR as i64, value_parser = clap::value_parser!(i64).range(1..=100), allow_hyphen_values = true)]
    pub nav2_speed_floor: i64,
}

impl Nav2Args {
    /// The library's options, when `--nav2` was given.
    pub fn options(&self) -> Result<Option<Nav2Options>> {
        if !self.nav2 {
            return Ok(None);
        }
        Ok(Some(Nav2Options::new(self.nav2_speed_floor)?))
    }
}

/// A clap parser for a length > 0.
fn positive(s: &str) -> Result<f64, String> {
    match super::finite(s)? {
        v if v > 0.0 => Ok(v),
        _ => Err("give a length > 0".into()),
    }
}

/// `--markers-format` and the fields of the formats that a scene does not
/// hold.
#[derive(Args, Clone, Debug)]
pub struct MarkerArgs {
    /// Also write the marker list in these formats (repeat the flag or give a comma list): imk, the SICK NAV350 landmark layout as sick_scan_xd reads it; apriltag, an apriltag_ros tag bundle holding the map (needs --tag-size); dxf, markers.dxf: the markers and the localizable area's outline in the drawing's units, to overlay on the building's CAD drawing.
    #[arg(long = "markers-format", value_name = "FORMAT", value_delimiter = ',', value_parser = super::named::<MarkerFormat>(MarkerFormat::names()))]
    pub markers_format: Vec<MarkerFormat>,
    /// AprilTags: height of the tags' centres above the map plane, metres.
    #[arg(long = "tag-z", value_name = "M", default_value_t = 0.0, value_parser = super::finite, allow_hyphen_values = true)]
    pub tag_z: f64,
    /// AprilTags: the tags' edge in metres (apriltag_ros `size`).
    #[arg(long = "tag-size", value_name = "M", value_parser = positive, allow_hyphen_values = true)]
    pub tag_size: Option<f64>,
    /// NAV350 .imk: the reflectors' type code (0..255; 0 is what sick_scan_xd leaves unset: give the code SOPAS ET shows for your reflectors).
    #[arg(long = "imk-type", value_name = "N", default_value_t = 0)]
    pub imk_type: u8,
    /// NAV350 .imk: the reflectors' subtype code (0..65535).
    #[arg(long = "imk-subtype", value_name = "N", default_value_t = 0)]
    pub imk_subtype: u16,
    /// NAV350 .imk: the reflectors' size in millimetres (1..150; 80 is sick_nav_350.launch's reflector size).
    #[arg(long = "imk-size", value_name = "MM", default_value_t = 80, value_parser = clap::value_parser!(u16).range(1..=150))]
    pub imk_size: u16,
    /// NAV350 .imk: the layer the reflectors belong to (0 is sick_scan_xd's default nav_curr_layer).
    #[arg(long = "imk-layer", value_name = "N", default_value_t = 0)]
    pub imk_layer: u16,
}

impl MarkerArgs {
    /// The formats asked for, checked.
    pub fn formats(&self) -> Result<MarkerFormats> {
        let mut f = MarkerFormats::default();
        for m in &self.markers_format {
            match m {
                MarkerFormat::Imk => {
                    f.imk = Some(ImkOptions {
                        reflector_type: self.imk_type,
                        subtype: self.imk_subtype,
                        size_mm: self.imk_size,
                        layer: self.imk_layer,
                    })
                }
                MarkerFormat::Apriltag => {
                    let Some(size) = self.tag_size else {
                        return Err(locspace::Error::parameter(
                            "tag_size",
                            "(not given)",
                            "--markers-format apriltag needs the tags' edge in metres (apriltag_ros `size`), such as --tag-size 0.16",
                        )
                        .into());
                    };
                    f.apriltag = Some(TagOptions::new(self.tag_z, size)?);
                }
                MarkerFormat::Dxf => f.dxf = true,
            }
        }
        Ok(f)
    }
}
