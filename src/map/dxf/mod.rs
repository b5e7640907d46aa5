//! A CAD drawing (DXF) as the workspace: the entities of its obstacle
//! layers -> drawn geometry in metres -> an occupancy raster in which every
//! pixel that a drawn line touches, or comes within its widening of, is
//! occupied -> the map path ([`super::from_raster`]: the free region's
//! exact pixel outline, the region choice, `simplify`).
//!
//! Why W lies in the drawing's free space: every drawn curve is cut into
//! chords that stay within a known distance e of it (zero for lines; the
//! sagitta for arcs and ellipses; the control polygon's distance from the
//! chord for splines, curves.rs), and a pixel is occupied when its closed
//! square comes within e + half the drawn width + [`EPS_PIXELS`] of a chord
//! (raster.rs). So every free pixel is farther than [`EPS_PIXELS`] pixels
//! from every drawn curve, W (a union of free pixels, only shrunk by the
//! map path) holds no drawn point, and no segment in W crosses or touches a
//! drawn line: what is localizable in W is localizable against the exact
//! drawing (DESIGN.md section 6, "Drawings").
//!
//! Owns the DXF file's checks (file.rs: ASCII or binary, truncated, not a
//! DXF), the entities and block references read as geometry (entities.rs),
//! flattening with its error bound (curves.rs), rasterising (raster.rs),
//! units and layers, and every refusal of a drawing, each naming the file
//! and the entity (kind, handle, layer) or the layer. Reading the DXF
//! format itself is the `dxf` crate's. Never reads scene files.

mod curves;
mod entities;
mod file;
mod raster;

use super::{MapOptions, MapWorld, Mode, UnknownAs, yaml::MapYaml};
use crate::error::{Error, Result};
use crate::fmt::short;
use glam::DVec2;
use serde::Serialize;
use std::collections::BTreeMap;
use std::path::{Path, PathBuf};

crate::named_enum! {
    /// A drawing's length unit (`$INSUNITS`, or `dxf_units`).
    pub enum DxfUnits {
        Millimetres = "mm",
        Centimetres = "cm",
        Decimetres = "dm",
        Metres = "m",
        Inches = "in",
        Feet = "ft",
        Yards = "yd",
    }
}

impl DxfUnits {
    /// Metres per drawing unit.
    pub fn metres(self) -> f64 {
        match self {
            DxfUnits::Millimetres => 1e-3,
            DxfUnits::Centimetres => 1e-2,
            DxfUnits::Decimetres => 0.1,
            DxfUnits::Metres => 1.0,
            DxfUnits::Inches => 0.0254,
            DxfUnits::Feet => 0.3048,
            DxfUnits::Yards => 0.9144,
        }
    }

    /// The `$INSUNITS` code (DXF reference, HEADER section: 1 inches, 2
    /// feet, 4 millimetres, 5 centimetres, 6 metres, 10 yards, 14
    /// decimetres).
    pub fn insunits(self) -> i16 {
        match self {
            DxfUnits::Inches => 1,
            DxfUnits::Feet => 2,
            DxfUnits::Millimetres => 4,
            DxfUnits::Centimetres => 5,
            DxfUnits::Metres => 6,
            DxfUnits::Yards => 10,
            DxfUnits::Decimetres => 14,
        }
    }

    /// The unit of an `$INSUNITS` code, if it is one of these.
    pub fn from_insunits(code: i16) -> Option<DxfUnits> {
        DxfUnits::ALL.iter().copied().find(|u| u.insunits() == code)
    }
}

/// Pixels of a drawing's raster (default 5 cm).
pub const DEFAULT_RESOLUTION: f64 = 0.05;
/// The widening every stroke gets beyond its flattening error and half its
/// width, in pixels: it covers the rounding of coordinates and transforms
/// (relative errors of about 1e-16 of the coordinates) many times over.
pub const EPS_PIXELS: f64 = 1e-2;
/// A drawn curve is flattened within this share of a pixel.
pub const TOLERANCE_PIXELS: f64 = 0.1;
/// The largest side of the drawn obstacles, in metres, that is taken for
/// a building: beyond it the units are wrong (a 40 x 25 m hall drawn in
/// millimetres and read as metres spans 40 km).
pub const MAX_EXTENT: f64 = 2000.0;
/// The smallest largest side, in metres (a 40 m hall drawn in metres and
/// read as millimetres spans 4 cm).
pub const MIN_EXTENT: f64 = 0.5;

/// How a drawing becomes a workspace.
#[derive(Clone, Debug, PartialEq)]
pub struct DxfOptions {
    /// The layers whose entities are obstacles (matched without regard to
    /// case, as CAD programs do); `None`: every layer.
    pub layers: Option<Vec<String>>,
    /// The drawing's unit; `None`: its `$INSUNITS`.
    pub units: Option<DxfUnits>,
    /// Metres per raster pixel.
    pub resolution: f64,
    /// A point of the free region to take (metres, the drawing's frame);
    /// `None`: the largest.
    pub region: Option<DVec2>,
}

impl Default for DxfOptions {
    fn default() -> Self {
        DxfOptions {
            layers: None,
            units: None,
            resolution: DEFAULT_RESOLUTION,
            region: None,
        }
    }
}

/// What a workspace read from a drawing came from ([`super::MapInfo`]'s
/// `drawing`), for the summary, report.json, markers.dxf and reading the
/// drawing again.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct DrawingInfo {
    /// The DXF file, as found (absolute when it could be made so).
    pub file: PathBuf,
    /// "ascii" or "binary".
    pub encoding: &'static str,
    pub units: DxfUnits,
    /// Where the unit came from: "$INSUNITS" or "dxf_units".
    pub units_from: &'static str,
    /// The header's `$INSUNITS` (0: unitless or absent).
    pub insunits: i16,
    pub metres_per_unit: f64,
    /// The obstacle layers, as the drawing spells them.
    pub layers: Vec<String>,
    /// Whether `dxf_layers` chose them (else every layer of the drawing).
    pub layers_given: bool,
    /// Entities read as obstacles, by DXF type; an entity of a block
    /// counts once per time it is drawn (INSERTs counted too).
    pub entities: BTreeMap<&'static str, usize>,
    /// Entities of the obstacle layers that are not obstacles (text,
    /// dimensions, points), by type.
    pub ignored: BTreeMap<&'static str, usize>,
    /// Chords the drawn curves were cut into.
    pub segments: usize,
    /// Metres per pixel.
    pub resolution: f64,
    /// The flattening tolerance, metres.
    pub tolerance: f64,
    /// The drawn obstacles' extent in metres: [[xmin, ymin], [xmax, ymax]].
    pub extent: [[f64; 2]; 2],
    /// The options it was read with, to read it again (pictures).
    #[serde(skip)]
    pub options: DxfOptions,
}

impl DrawingInfo {
    /// One summary line: the file, its units, the layers and the counts.
    pub fn summary(&self) -> String {
        let counts = |m: &BTreeMap<&str, usize>| {
            m.iter()
                .map(|(k, n)| format!("{n} {k}"))
                .collect::<Vec<_>>()
                .join(", ")
        };
        let ignored = if self.ignored.is_empty() {
            String::new()
        } else {
            format!("; not obstacles: {}", counts(&self.ignored))
        };
        format!(
            "{} ({} DXF in {} from {}; layers {}{}): {}{ignored}; {} chords, widened and rasterised at {} m",
            self.file.display(),
            self.encoding,
            self.units,
            self.units_from,
            self.layers.join(", "),
            if self.layers_given {
                ""
            } else {
                " (every layer: give dxf_layers to choose)"
            },
            counts(&self.entities),
            self.segments,
            short(self.resolution)
        )
    }
}

/// Reads the drawing at `path` and outlines its free region.
pub fn load(path: &Path, options: &DxfOptions) -> Result<MapWorld> {
    let path = std::path::absolute(path).unwrap_or_else(|_| path.to_path_buf());
    let origin = path.display().to_string();
    let invalid = |field: &str, message: String| Error::Invalid {
        origin: origin.clone(),
        field: field.to_string(),
        line: None,
        message,
    };
    let res = options.resolution;
    if !(res.is_finite() && super::yaml::RESOLUTION.contains(&res)) {
        return Err(Error::parameter(
            "dxf_resolution",
            short(res),
            "give metres per pixel in [0.0001, 1000], such as 0.05",
        ));
    }
    let (drawing, encoding) = file::read(&path)?;
    let (units, units_from, insunits) = units(&drawing, options, &invalid)?;
    let scale = units.metres();
    let layers = entities::choose_layers(&drawing, options.layers.as_deref(), &invalid)?;
    let tolerance = TOLERANCE_PIXELS * res;
    let eps = EPS_PIXELS * res;
    let geometry = entities::read(&drawing, &layers, scale, tolerance, &invalid)?;
    let Some((lo, hi)) = geometry.extent() else {
        return Err(invalid(
            "dxf_layers",
            format!(
                "the layers {} hold no obstacle geometry (LINE, LWPOLYLINE, POLYLINE, CIRCLE, ARC, ELLIPSE, SPLINE, SOLID, INSERT){}; give the layers of the walls, racks and columns",
                layers.names.join(", "),
                ignored_words(&geometry.ignored)
            ),
        ));
    };
    check_extent(lo, hi, units, units_from, &invalid)?;
    let grid = raster::Grid::covering(&geometry.strokes, res, eps, &invalid)?;
    let raster = grid.rasterize(&geometry.strokes, eps);
    if raster.count(super::Pixel::Free) == 0 {
        return Err(invalid(
            "dxf_resolution",
            format!(
                "at {} m per pixel every pixel lies within a drawn line's widening: no free space is left; give a finer dxf_resolution",
                short(res)
            ),
        ));
    }
    if let Some(p) = options.region {
        grid.check_region(p, &raster, &geometry, &invalid)?;
    }
    let meta = MapYaml {
        image: path.clone(),
        resolution: res,
        origin: [grid.origin.x, grid.origin.y],
        negate: false,
        occupied_thresh: 0.65,
        free_thresh: 0.196,
        mode: Mode::Trinary,
    };
    let map_options = MapOptions {
        unknown: UnknownAs::Obstacle,
        region: options.region,
    };
    let mut world = super::from_raster(&path, meta, raster, &map_options)?;
    world.info.drawing = Some(DrawingInfo {
        file: path.clone(),
        encoding: encoding.name(),
        units,
        units_from,
        insunits,
        metres_per_unit: scale,
        layers: layers.names.clone(),
        layers_given: options.layers.is_some(),
        entities: geometry.counts.clone(),
        ignored: geometry.ignored.clone(),
        segments: geometry.strokes.iter().map(|s| s.segments()).sum(),
        resolution: res,
        tolerance,
        extent: [[lo.x, lo.y], [hi.x, hi.y]],
        options: options.clone(),
    });
    Ok(world)
}

/// Reads the drawing a scene was built from again, with the same options
/// (the pictures' backdrop).
pub fn reload(info: &DrawingInfo) -> Result<MapWorld> {
    load(&info.file, &info.options)
}

fn ignored_words(ignored: &BTreeMap<&'static str, usize>) -> String {
    if ignored.is_empty() {
        return String::new();
    }
    let list: Vec<String> = ignored.iter().map(|(k, n)| format!("{n} {k}")).collect();
    format!(" (only {}, which are not obstacles)", list.join(", "))
}

/// The drawing's unit: `dxf_units` when given, else its `$INSUNITS`.
fn units(
    drawing: &dxf::Drawing,
    options: &DxfOptions,
    invalid: &dyn Fn(&str, String) -> Error,
) -> Result<(DxfUnits, &'static str, i16)> {
    let code = drawing.header.default_drawing_units as i16;
    if let Some(u) = options.units {
        return Ok((u, "dxf_units", code));
    }
    match DxfUnits::from_insunits(code) {
        Some(u) => Ok((u, "$INSUNITS", code)),
        None => {
            let names: Vec<String> = DxfUnits::ALL
                .iter()
                .map(|u| format!("\"{}\" ({})", u.name(), u.insunits()))
                .collect();
            let what = if code == 0 {
                "0: the drawing says it has no unit".to_string()
            } else {
                format!("{code}, a unit no building is drawn in")
            };
            Err(invalid(
                "$INSUNITS",
                format!(
                    "the header's $INSUNITS is {what}; give the unit it is drawn in as dxf_units = one of {} in [workspace]",
                    names.join(", ")
                ),
            ))
        }
    }
}

/// Refuses units that make the building absurd: its largest side beyond
/// [`MAX_EXTENT`] or below [`MIN_EXTENT`].
fn check_extent(
    lo: DVec2,
    hi: DVec2,
    units: DxfUnits,
    from: &str,
    invalid: &dyn Fn(&str, String) -> Error,
) -> Result<()> {
    let size = hi - lo;
    let side = size.max_element();
    if (MIN_EXTENT..=MAX_EXTENT).contains(&side) {
        return Ok(());
    }
    let field = if from == "dxf_units" {
        "dxf_units"
    } else {
        "$INSUNITS"
    };
    // The units that would make it a building, for the message.
    let fits: Vec<String> = DxfUnits::ALL
        .iter()
        .filter(|u| {
            let s = side / units.metres() * u.metres();
            (MIN_EXTENT..=MAX_EXTENT).contains(&s) && (5.0..=500.0).contains(&s)
        })
        .map(|u| format!("\"{}\"", u.name()))
        .collect();
    Err(invalid(
        field,
        format!(
            "read in {} (from {from}) the drawn obstacles span {} x {} m, {} any building (their largest side must lie in [{}, {}] m): the drawing is in other units; give dxf_units = {} in [workspace]",
            units.name(),
            short(size.x),
            short(size.y),
            if side > MAX_EXTENT {
                "larger than"
            } else {
                "smaller than"
            },
            short(MIN_EXTENT),
            short(MAX_EXTENT),
            if fits.is_empty() {
                "the unit it is drawn in".to_string()
            } else {
                fits.join(" or ")
            }
        ),
    ))
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The codes of the DXF reference's $INSUNITS table.
    #[test]
    fn insunits_codes() {
        let codes = [
            (1, "in"),
            (2, "ft"),
            (4, "mm"),
            (5, "cm"),
            (6, "m"),
            (10, "yd"),
            (14, "dm"),
        ];
        for (code, name) in codes {
            assert_eq!(DxfUnits::from_insunits(code).map(|u| u.name()), Some(name));
        }
        for code in [0, 3, 7, 8, 9, 11, 12, 13, 15, 20, 21, -1] {
            assert_eq!(DxfUnits::from_insunits(code), None, "{code}");
        }
        assert_eq!(DxfUnits::Feet.metres(), 0.3048);
    }
}
