//! Occupancy-grid maps as workspaces: a ROS map_server YAML file and its
//! image (PGM or PNG) -> the free region the robot is in, outlined exactly
//! in pixel edges, as a [`Workspace`] in the map frame (metres).
//!
//! Owns the map format (yaml.rs: the YAML's fields; raster.rs: pixels and
//! their classes), the choice of the free region and its outline
//! (outline.rs), its optional simplification (simplify.rs: the free region
//! only shrinks), and every refusal of a map, each naming the YAML file and
//! its field and saying what is valid. A CAD drawing (DXF) is made into
//! such a raster first (dxf/) and takes the same path. Never reads scene
//! files: the scene room asks for a map by path and options.

pub mod backdrop;
pub mod dxf;
pub mod outline;
mod pnm;
pub mod raster;
pub mod simplify;
pub mod walls;
pub mod yaml;

pub use outline::CHAMFER;
pub use raster::{Pixel, Raster};
pub use yaml::MapYaml;

use crate::error::{Error, Result};
use crate::fmt::short;
use crate::geometry::Workspace;
use glam::DVec2;
use serde::Serialize;
use std::path::{Path, PathBuf};

crate::named_enum! {
    /// How the image's values are read (ROS map_server's `mode`).
    pub enum Mode {
        /// Free, occupied or unknown by the thresholds (the default).
        Trinary = "trinary",
        /// Like trinary here: values between the thresholds are unknown.
        Scale = "scale",
        /// The value is the occupancy in percent (0 to 100); above is unknown.
        Raw = "raw",
    }
}

crate::named_enum! {
    /// What unknown pixels are to the workspace.
    pub enum UnknownAs {
        /// Obstacles: no line of sight crosses them, the robot never goes
        /// there (the default).
        Obstacle = "obstacle",
        /// Free space, like free pixels.
        Free = "free",
    }
}

/// How a map becomes a workspace.
#[derive(Clone, Debug, PartialEq)]
pub struct MapOptions {
    pub unknown: UnknownAs,
    /// A point of the free region to take (map frame); `None` takes the
    /// largest free region.
    pub region: Option<DVec2>,
}

impl Default for MapOptions {
    fn default() -> Self {
        MapOptions {
            unknown: UnknownAs::Obstacle,
            region: None,
        }
    }
}

/// What a workspace built from a map came from, for reports and for
/// writing the scene back.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct MapInfo {
    /// The YAML file, as found (absolute when it could be made so).
    pub yaml: PathBuf,
    /// The YAML's fields: image, resolution, origin (the image's lower-left
    /// corner in the map frame), negate, thresholds, mode.
    #[serde(flatten)]
    pub meta: MapYaml,
    pub width: usize,
    pub height: usize,
    pub free_pixels: usize,
    pub occupied_pixels: usize,
    pub unknown_pixels: usize,
    pub unknown: UnknownAs,
    /// The region point given, if any.
    pub region: Option<[f64; 2]>,
    /// Free regions (4-connected) under the unknown policy, and the size in
    /// pixels of the one taken.
    pub regions: usize,
    pub region_pixels: usize,
    /// Edges of the exact outline (outer ring and holes).
    pub edges_exact: usize,
    /// Edges of the workspace: the exact outline's, or fewer after
    /// [`MapWorld::simplify`].
    pub edges: usize,
    /// The simplification's distance in metres (0: the exact outline).
    pub simplify: f64,
    /// Holes of the outline.
    pub holes: usize,
    /// Pixel corners cut by chamfers (see [`CHAMFER`]).
    pub pinches: usize,
    /// The CAD drawing the raster was made from ([`dxf`]); `None` for a map
    /// YAML. For a drawing, `yaml` and `image` name the DXF file and the
    /// thresholds are unused.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub drawing: Option<dxf::DrawingInfo>,
}

/// A map read and outlined.
#[derive(Clone, Debug, PartialEq)]
pub struct MapWorld {
    pub workspace: Workspace,
    pub info: MapInfo,
    pub raster: Raster,
    /// The pixels of the region taken (row-major, row 0 at the top).
    pub region: Vec<bool>,
}

/// Reads the map YAML at `path` and outlines its free region.
pub fn load(path: &Path, options: &MapOptions) -> Result<MapWorld> {
    let path = std::path::absolute(path).unwrap_or_else(|_| path.to_path_buf());
    let meta = yaml::read(&path)?;
    let raster = raster::read(&meta, &path)?;
    from_raster(&path, meta, raster, options)
}

/// Outlines the free region of an already read map; `path` names the
/// YAML file in messages.
pub fn from_raster(
    path: &Path,
    meta: MapYaml,
    raster: Raster,
    options: &MapOptions,
) -> Result<MapWorld> {
    let origin = path.display().to_string();
    let (w, h) = (raster.width, raster.height);
    let free_pixels = raster.count(Pixel::Free);
    if free_pixels == 0 {
        let message = if raster.transparent == w * h {
            format!(
                "every pixel of {} ({w} x {h}) is transparent; map_server reads a pixel that is not fully opaque as unknown, so the map has no free space: save the image without an alpha channel (or with opaque pixels)",
                meta.image.display()
            )
        } else {
            format!(
                "{} has no free pixel (of {w} x {h}); with occupancy p = {} a pixel is free when p < free_thresh {}: check negate and the thresholds",
                meta.image.display(),
                if meta.negate {
                    "v / 255"
                } else {
                    "(255 - v) / 255"
                },
                short(meta.free_thresh)
            )
        };
        return Err(Error::Invalid {
            origin,
            field: "image".into(),
            line: None,
            message,
        });
    }
    let free_mask: Vec<bool> = raster
        .pixels
        .iter()
        .map(|&p| p == Pixel::Free || (p == Pixel::Unknown && options.unknown == UnknownAs::Free))
        .collect();
    let (labels, sizes) = outline::components(&free_mask, w, h);
    let id = match options.region {
        None => (1..sizes.len())
            .max_by_key(|&i| (sizes[i], usize::MAX - i))
            .unwrap_or(1),
        Some(p) => {
            let refuse = |what: String| Error::Invalid {
                origin: origin.clone(),
                field: "region".into(),
                line: None,
                message: format!(
                    "the region point [{}, {}] {what}; give a point on a free pixel of the map",
                    short(p.x),
                    short(p.y)
                ),
            };
            let Some((r, c)) = pixel_of(&meta, w, h, p) else {
                return Err(refuse(format!(
                    "is outside the map, which spans x in [{}, {}] and y in [{}, {}]",
                    short(meta.origin[0]),
                    short(meta.origin[0] + w as f64 * meta.resolution),
                    short(meta.origin[1]),
                    short(meta.origin[1] + h as f64 * meta.resolution)
                )));
            };
            match labels[r * w + c] {
                0 => {
                    let class = raster.at(r, c);
                    return Err(refuse(format!(
                        "is on {} (row {r}, column {c})",
                        pixel_words(class)
                    )));
                }
                id => id as usize,
            }
        }
    };
    let region: Vec<bool> = labels.iter().map(|&l| l as usize == id).collect();
    let origin_v = DVec2::new(meta.origin[0], meta.origin[1]);
    let outline = outline::outline(&region, w, h, meta.resolution, origin_v)?;
    let mut ws = outline.workspace;
    ws.map_frame = Some(crate::geometry::MapFrame {
        image: meta.image.clone(),
        resolution: meta.resolution,
        origin: origin_v,
        width: w,
        height: h,
    });
    ws.walls = Some(std::sync::Arc::new(walls::fit(&ws, meta.resolution)));
    let info = MapInfo {
        yaml: path.to_path_buf(),
        meta: meta.clone(),
        width: w,
        height: h,
        free_pixels,
        occupied_pixels: raster.count(Pixel::Occupied),
        unknown_pixels: raster.count(Pixel::Unknown),
        unknown: options.unknown,
        region: options.region.map(|p| [p.x, p.y]),
        regions: sizes.len() - 1,
        region_pixels: sizes[id],
        edges_exact: ws.rings().map(|r| r.len()).sum(),
        edges: ws.rings().map(|r| r.len()).sum(),
        simplify: 0.0,
        holes: ws.holes.len(),
        pinches: outline.pinches,
        drawing: None,
    };
    Ok(MapWorld {
        workspace: ws,
        info,
        raster,
        region,
    })
}

/// A pixel class in words: "an occupied pixel", ...
pub fn pixel_words(p: Pixel) -> &'static str {
    match p {
        Pixel::Free => "a free pixel of another region (not connected to the one taken)",
        Pixel::Occupied => "an occupied pixel",
        Pixel::Unknown => "an unknown pixel",
    }
}

/// The pixel (row, column) holding map point `p`, if on the map; a point on
/// a pixel edge belongs to the pixel above and to the right of it.
pub fn pixel_of(meta: &MapYaml, w: usize, h: usize, p: DVec2) -> Option<(usize, usize)> {
    let u = (p.x - meta.origin[0]) / meta.resolution;
    let v = (p.y - meta.origin[1]) / meta.resolution;
    if !(u >= 0.0 && v >= 0.0 && u < w as f64 && v < h as f64) {
        return None;
    }
    let (c, y) = (u.floor() as usize, v.floor() as usize);
    Some((h - 1 - y, c))
}

impl MapWorld {
    /// Simplifies the outline within `tol` metres (see [`simplify`]): the
    /// free region only shrinks, every exact vertex stays within `tol` of
    /// the new boundary, and each point of `keep` (the scene's landmarks)
    /// that is in W stays in W. `tol` must be finite and >= 0; 0 keeps the
    /// exact outline. [`MapInfo`] records `tol` and both edge counts.
    pub fn simplify(&mut self, tol: f64, keep: &[DVec2]) {
        if tol > 0.0 {
            let frame = self.workspace.map_frame.take();
            self.workspace = simplify::simplify(&self.workspace, tol, keep);
            self.workspace.map_frame = frame;
        }
        self.info.simplify = tol.max(0.0);
        self.info.edges = self.workspace.rings().map(|r| r.len()).sum();
        let fit = walls::fit(&self.workspace, self.info.meta.resolution);
        self.workspace.walls = Some(std::sync::Arc::new(fit));
    }

    /// Distance from `p` to the nearest pixel of the region taken (closed
    /// squares), and that pixel (row, column).
    pub fn nearest_region_pixel(&self, p: DVec2) -> (f64, (usize, usize)) {
        let (w, h) = (self.raster.width, self.raster.height);
        let res = self.info.meta.resolution;
        let o = DVec2::from(self.info.meta.origin);
        let mut best = (f64::INFINITY, (0, 0));
        for (k, _) in self.region.iter().enumerate().filter(|(_, r)| **r) {
            let (r, c) = (k / w, k % w);
            let lo = o + DVec2::new(c as f64, (h - 1 - r) as f64) * res;
            let q = p.clamp(lo, lo + DVec2::splat(res));
            let d = p.distance(q);
            if d < best.0 {
                best = (d, (r, c));
            }
        }
        best
    }

    /// Why landmark position `p` is not on the region taken, in words
    /// (which pixel it is on, how far the nearest free pixel is).
    pub fn landmark_problem(&self, p: DVec2) -> String {
        let meta = &self.info.meta;
        let (w, h) = (self.raster.width, self.raster.height);
        let on = match pixel_of(meta, w, h, p) {
            None => "is outside the map".to_string(),
            Some((r, c)) => format!(
                "is on {} (row {r}, column {c}) of {}",
                pixel_words(self.raster.at(r, c)),
                self.info.yaml.display()
            ),
        };
        let (d, (r, c)) = self.nearest_region_pixel(p);
        format!(
            "position ({}, {}) {on}; the nearest free pixel of the region (row {r}, column {c}) is {} m away: move the landmark onto it or onto its edge",
            short(p.x),
            short(p.y),
            short(d)
        )
    }
}
