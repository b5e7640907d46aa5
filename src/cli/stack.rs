//! The flags of the files that go back into a user's stack: nav2 masks
//! (`build`, `evaluate`) and marker lists (`build`, `optimize`). Parsed and
//! checked here, written by `locspace::output`.

use anyhow::Result;
use clap::Args;
use locspace::fmt::short;
use locspace::output::markers::{ImkOptions, MarkerFormat, MarkerFormats, TagOptions};
use locspace::output::nav2::{DEFAULT_SPEED_FLOOR, Nav2Options};

/// `--nav2` and its speed floor.
#[derive(Args, Clone, Debug)]
pub struct Nav2Args {
    /// Also write nav2/ in the output folder: keepout and speed costmap-filter masks (map_server YAML + PGM, mode raw) and filters.yaml, the nav2 parameters that load them.
    #[arg(long)]
    pub nav2: bool,
    /// The speed mask's slowest limit, percent of the maximum speed (1..100; 0 would read as no limit): where a cell is localizable in few orientations.
    #[arg(long = "nav2-speed-floor", value_name = "PERCENT", default_value_t = DEFAULT_SPEED_FLOOR as i64, value_parser = clap::value_parser!(i64).range(1..=100), allow_hyphen_values = true, requires = "nav2")]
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
    /// AprilTags: height of the tags' centres above the map plane, metres (default 0).
    #[arg(long = "tag-z", value_name = "M", value_parser = super::finite, allow_hyphen_values = true, requires = "markers_format")]
    pub tag_z: Option<f64>,
    /// AprilTags: the tags' edge in metres (apriltag_ros `size`).
    #[arg(long = "tag-size", value_name = "M", value_parser = positive, allow_hyphen_values = true, requires = "markers_format")]
    pub tag_size: Option<f64>,
    /// NAV350 .imk: the reflectors' type code (0..255, default 0: what sick_scan_xd leaves unset; give the code SOPAS ET shows for your reflectors).
    #[arg(long = "imk-type", value_name = "N", requires = "markers_format")]
    pub imk_type: Option<u8>,
    /// NAV350 .imk: the reflectors' subtype code (0..65535, default 0).
    #[arg(long = "imk-subtype", value_name = "N", requires = "markers_format")]
    pub imk_subtype: Option<u16>,
    /// NAV350 .imk: the reflectors' size in millimetres (1..150, default 80: sick_nav_350.launch's reflector size).
    #[arg(long = "imk-size", value_name = "MM", value_parser = clap::value_parser!(u16).range(1..=150), requires = "markers_format")]
    pub imk_size: Option<u16>,
    /// NAV350 .imk: the layer the reflectors belong to (default 0, sick_scan_xd's default nav_curr_layer).
    #[arg(long = "imk-layer", value_name = "N", requires = "markers_format")]
    pub imk_layer: Option<u16>,
}

/// The .imk's defaults: sick_scan_xd's `NAV350ImkLandmark` (type, subtype
/// and layer 0) and sick_nav_350.launch's reflector size.
const IMK_DEFAULTS: ImkOptions = ImkOptions {
    reflector_type: 0,
    subtype: 0,
    size_mm: 80,
    layer: 0,
};

impl MarkerArgs {
    /// The formats asked for, checked: a field of a format that is not
    /// asked for is refused (clap's `requires` refuses it without any
    /// `--markers-format`).
    pub fn formats(&self) -> Result<MarkerFormats> {
        let given = |f: MarkerFormat| self.markers_format.contains(&f);
        let fields = [
            (MarkerFormat::Apriltag, "tag_z", self.tag_z.map(short)),
            (MarkerFormat::Apriltag, "tag_size", self.tag_size.map(short)),
            (
                MarkerFormat::Imk,
                "imk_type",
                self.imk_type.map(|v| v.to_string()),
            ),
            (
                MarkerFormat::Imk,
                "imk_subtype",
                self.imk_subtype.map(|v| v.to_string()),
            ),
            (
                MarkerFormat::Imk,
                "imk_size",
                self.imk_size.map(|v| v.to_string()),
            ),
            (
                MarkerFormat::Imk,
                "imk_layer",
                self.imk_layer.map(|v| v.to_string()),
            ),
        ];
        let stray = fields
            .into_iter()
            .find(|(f, _, v)| v.is_some() && !given(*f));
        if let Some((format, name, Some(value))) = stray {
            let asked: Vec<&str> = self.markers_format.iter().map(|f| f.name()).collect();
            return Err(locspace::Error::parameter(
                name,
                value,
                format!(
                    "applies to --markers-format {}, which is not asked for (--markers-format {}): add {} to --markers-format, or leave the flag out",
                    format.name(),
                    asked.join(","),
                    format.name()
                ),
            )
            .into());
        }
        let mut f = MarkerFormats::default();
        for m in &self.markers_format {
            match m {
                MarkerFormat::Imk => {
                    let d = IMK_DEFAULTS;
                    f.imk = Some(ImkOptions {
                        reflector_type: self.imk_type.unwrap_or(d.reflector_type),
                        subtype: self.imk_subtype.unwrap_or(d.subtype),
                        size_mm: self.imk_size.unwrap_or(d.size_mm),
                        layer: self.imk_layer.unwrap_or(d.layer),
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
                    f.apriltag = Some(TagOptions::new(self.tag_z.unwrap_or(0.0), size)?);
                }
                MarkerFormat::Dxf => f.dxf = true,
            }
        }
        Ok(f)
    }
}
