//! Regions of interest (`[[roi]]`): a polygon, or a mask image in the
//! map's frame (white = matters), and the one question the rest of the
//! crate asks of either, [`Roi::contains`].
//!
//! Owns the mask's reading (PNG or PGM through `image`, the same grey rule
//! as the map's image) and every refusal of a `[[roi]]` entry, each naming
//! `roi[N].polygon` or `roi[N].mask` and what is valid. Never touches the
//! grid: which cells a region selects is the optimiser's question
//! (`optimize::score::evaluator::roi_cells`).

use super::field::Ctx;
use super::polygon;
use super::raw::{Given, RawRoi};
use crate::error::Result;
use crate::geometry::Workspace;
use crate::map::MapWorld;
use glam::DVec2;
use std::path::{Path, PathBuf};
use std::sync::Arc;

/// A region of interest (`[[roi]]`): where it matters that the robot
/// localizes (the `roi` objective of `optimize`).
#[derive(Clone, Debug, PartialEq)]
pub struct Roi {
    pub name: Option<String>,
    pub shape: RoiShape,
}

/// What a region of interest is given as.
#[derive(Clone, Debug, PartialEq)]
pub enum RoiShape {
    /// A simple polygon, as given (it may reach beyond W: only its cells
    /// in W count).
    Polygon(Vec<DVec2>),
    /// A mask image in the map's frame. Shared: scenes are cloned per
    /// placement, the pixels never change.
    Mask(Arc<RoiMask>),
}

/// A mask image read for a map-based scene: one flag per map pixel
/// (row 0 the top of the map, as in the image), in the map's frame (its
/// origin and resolution; maps have yaw 0).
#[derive(Clone, Debug, PartialEq)]
pub struct RoiMask {
    /// The image file as found (absolute when it could be made so), so
    /// that a written scene reads the same file from anywhere.
    pub file: PathBuf,
    pub width: usize,
    pub height: usize,
    /// The map's lower-left corner (metres) and pixel size.
    pub origin: DVec2,
    pub resolution: f64,
    /// Row-major, `width * height`: whether the pixel matters.
    pub pixels: Vec<bool>,
}

impl RoiMask {
    /// The pixel (row, column) holding `p`, as [`crate::map::pixel_of`]
    /// finds the map's: a point on a pixel edge belongs to the pixel above
    /// and to the right of it.
    pub fn pixel_of(&self, p: DVec2) -> Option<(usize, usize)> {
        let u = (p.x - self.origin.x) / self.resolution;
        let v = (p.y - self.origin.y) / self.resolution;
        if !(u >= 0.0 && v >= 0.0 && u < self.width as f64 && v < self.height as f64) {
            return None;
        }
        let (c, y) = (u.floor() as usize, v.floor() as usize);
        Some((self.height - 1 - y, c))
    }

    /// Whether `p` lies on a pixel that matters (off the image: no).
    pub fn contains(&self, p: DVec2) -> bool {
        self.pixel_of(p)
            .is_some_and(|(r, c)| self.pixels[r * self.width + c])
    }

    /// The centre of pixel (row, column) in the map frame.
    pub fn pixel_centre(&self, r: usize, c: usize) -> DVec2 {
        self.origin
            + self.resolution * DVec2::new(c as f64 + 0.5, (self.height - 1 - r) as f64 + 0.5)
    }
}

impl Roi {
    /// Whether `p` is in the region: inside the polygon (its boundary
    /// included, as [`crate::geometry::inside_ring`] decides), or on a
    /// pixel of the mask that matters.
    pub fn contains(&self, p: DVec2) -> bool {
        match &self.shape {
            RoiShape::Polygon(ring) => crate::geometry::inside_ring(ring, p),
            RoiShape::Mask(m) => m.contains(p),
        }
    }

    /// The polygon, if the region is one.
    pub fn polygon(&self) -> Option<&[DVec2]> {
        match &self.shape {
            RoiShape::Polygon(r) => Some(r),
            RoiShape::Mask(_) => None,
        }
    }

    /// The mask, if the region is one.
    pub fn mask(&self) -> Option<&RoiMask> {
        match &self.shape {
            RoiShape::Mask(m) => Some(m),
            RoiShape::Polygon(_) => None,
        }
    }
}

/// Grey value at or above which a mask pixel matters (0 to 255, the mean
/// of a colour's channels).
pub const MASK_WHITE: f64 = 128.0;

/// Validates every `[[roi]]`: exactly one of `polygon` and `mask`; a mask
/// only over a map, of the map image's size, with a pixel that matters in
/// W.
pub(super) fn rois(
    cx: &Ctx,
    raw: &[Given<RawRoi>],
    map: Option<&MapWorld>,
    ws: &Workspace,
) -> Result<Vec<Roi>> {
    regions(cx, "roi", raw, map, ws)
}

/// [`rois`] for any table of regions read as `[[roi]]` is: `table` names
/// the table in messages (`roi`, `no_mount_zone`, `mount_zone`).
pub(super) fn regions(
    cx: &Ctx,
    table: &str,
    raw: &[Given<RawRoi>],
    map: Option<&MapWorld>,
    ws: &Workspace,
) -> Result<Vec<Roi>> {
    raw.iter()
        .enumerate()
        .map(|(q, g)| {
            let r = &g.value;
            let shape = match (&r.polygon, &r.mask) {
                (Some(p), None) => {
                    RoiShape::Polygon(polygon::ring(cx, &format!("{table}[{q}].polygon"), p)?)
                }
                (None, Some(m)) => {
                    RoiShape::Mask(Arc::new(mask(cx, &format!("{table}[{q}].mask"), m, map, ws)?))
                }
                (Some(_), Some(m)) => {
                    return Err(cx.invalid(
                        format!("{table}[{q}].mask"),
                        cx.lines.of(&m.at),
                        format!("both polygon and mask are given; give one of them per [[{table}]]: polygon = [[x, y], ...] or mask = \"region.png\""),
                    ));
                }
                (None, None) => {
                    return Err(cx.invalid(
                        format!("{table}[{q}]"),
                        cx.lines.of(&g.at),
                        "neither polygon nor mask is given; give polygon = [[x, y], ...] or, in a map-based scene, mask = \"region.png\" (white = matters, the map image's size)",
                    ));
                }
            };
            Ok(Roi {
                name: r.name.clone(),
                shape,
            })
        })
        .collect()
}

/// Reads and checks the mask named by `field` (`roi[q].mask`).
fn mask(
    cx: &Ctx,
    field: &str,
    m: &Given<String>,
    map: Option<&MapWorld>,
    ws: &Workspace,
) -> Result<RoiMask> {
    let refuse = |message: String| cx.invalid(field, cx.lines.of(&m.at), message);
    let Some(world) = map else {
        return Err(refuse(
            "a mask is in the map's frame and applies only to a map-based scene ([workspace] map = \"floor.yaml\"); give polygon = [[x, y], ...] instead".into(),
        ));
    };
    let folder = Path::new(cx.origin).parent().unwrap_or(Path::new(""));
    let joined = folder.join(&m.value);
    let file = std::path::absolute(&joined).unwrap_or(joined);
    let (width, height, pixels) = read_mask(&file).map_err(|e| {
        refuse(format!(
            "cannot read the mask {}: {e}; give a PNG or PGM image of the map's size ({} x {}), relative to this file",
            file.display(),
            world.info.width,
            world.info.height
        ))
    })?;
    let (mw, mh) = (world.info.width, world.info.height);
    if (width, height) != (mw, mh) {
        return Err(refuse(format!(
            "the mask {} is {width} x {height} pixels but the map image {} is {mw} x {mh}; give a mask of the map's size (pixel for pixel over the map)",
            file.display(),
            world.info.meta.image.display()
        )));
    }
    let meta = &world.info.meta;
    let mask = RoiMask {
        file,
        width,
        height,
        origin: DVec2::new(meta.origin[0], meta.origin[1]),
        resolution: meta.resolution,
        pixels,
    };
    if !any_in_workspace(&mask, world, ws) {
        return Err(refuse(format!(
            "the mask {} has no pixel that matters inside the workspace; a pixel matters when it is opaque with grey >= {} (white), and it must lie on the map's free region taken",
            mask.file.display(),
            MASK_WHITE
        )));
    }
    Ok(mask)
}

/// Whether some pixel of `mask` that matters has its centre in W. The
/// region taken is where W is (up to simplification, which only shrinks
/// W), so only its pixels are tested against W itself.
fn any_in_workspace(mask: &RoiMask, world: &MapWorld, ws: &Workspace) -> bool {
    (0..mask.pixels.len())
        .filter(|&i| mask.pixels[i] && world.region.get(i).copied().unwrap_or(false))
        .any(|i| ws.contains(mask.pixel_centre(i / mask.width, i % mask.width)))
}

/// The image's size and, per pixel, whether it matters: opaque (alpha
/// 255, as the map's image is read) with a grey value (the mean of the
/// colour channels) >= [`MASK_WHITE`].
fn read_mask(path: &Path) -> std::result::Result<(usize, usize, Vec<bool>), String> {
    let img = crate::map::raster::decode(path)?;
    let (w, h) = (img.width() as usize, img.height() as usize);
    let pixels = crate::map::raster::grey_and_alpha(&img)
        .map(|(v, a)| a == 255 && v >= MASK_WHITE)
        .collect();
    Ok((w, h, pixels))
}
