//! A map as the backdrop of a picture: its pixel classes (free, occupied,
//! unknown) where the map frame puts them, so that pictures of a map-based
//! scene show the user's building under the results.
//!
//! Owns making a backdrop from a scene's [`MapInfo`] (the image is read
//! again through [`super::raster`], which owns reading maps); never draws
//! (render does) and never decides colours.

use super::MapInfo;
use super::raster::{self, Pixel, Raster};
use super::yaml::MapYaml;
use crate::error::Result;
use glam::DVec2;

/// A map's pixel classes in the map frame.
#[derive(Clone, Debug, PartialEq)]
pub struct Backdrop {
    pub width: usize,
    pub height: usize,
    /// Map-frame position of the lower-left corner of the image.
    pub origin: DVec2,
    /// Metres per pixel.
    pub resolution: f64,
    /// One [`Pixel`] as u8 per pixel, row-major, row 0 at the TOP of the
    /// map (as in the image).
    pub classes: Vec<u8>,
}

impl Backdrop {
    /// The backdrop of an already read map.
    pub fn from_raster(meta: &MapYaml, raster: &Raster) -> Backdrop {
        Backdrop {
            width: raster.width,
            height: raster.height,
            origin: DVec2::from(meta.origin),
            resolution: meta.resolution,
            classes: raster.pixels.iter().map(|&p| p as u8).collect(),
        }
    }

    /// Reads the image of the map a scene was built from. The map was read
    /// moments before, so a failure here is an error, not a picture without
    /// its map.
    pub fn read(info: &MapInfo) -> Result<Backdrop> {
        if let Some(d) = &info.drawing {
            let world = super::dxf::reload(d)?;
            return Ok(Backdrop::from_raster(&world.info.meta, &world.raster));
        }
        let raster = raster::read(&info.meta, &info.yaml)?;
        Ok(Backdrop::from_raster(&info.meta, &raster))
    }

    /// The class at map point `p`, if on the map; a point on a pixel edge
    /// belongs to the pixel above and to the right of it.
    pub fn class_at(&self, p: DVec2) -> Option<Pixel> {
        let u = (p - self.origin) / self.resolution;
        if !(u.x >= 0.0 && u.y >= 0.0 && u.x < self.width as f64 && u.y < self.height as f64) {
            return None;
        }
        let (c, r) = (u.x as usize, self.height - 1 - u.y as usize);
        Some(match self.classes[r * self.width + c] {
            0 => Pixel::Free,
            1 => Pixel::Occupied,
            _ => Pixel::Unknown,
        })
    }

    /// The map's extent in the map frame: lower-left and upper-right corners.
    pub fn extent(&self) -> (DVec2, DVec2) {
        let size = DVec2::new(self.width as f64, self.height as f64) * self.resolution;
        (self.origin, self.origin + size)
    }
}

/// The backdrop of a scene built from a map (`scene.map`), or `None` for a
/// scene without one.
pub fn for_map(info: Option<&MapInfo>) -> Result<Option<Backdrop>> {
    info.map(Backdrop::read).transpose()
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn classes_are_placed_north_up() {
        // 2 x 2 map, row 0 (top): occupied, free; row 1: unknown, free.
        let raster = Raster {
            width: 2,
            height: 2,
            pixels: vec![Pixel::Occupied, Pixel::Free, Pixel::Unknown, Pixel::Free],
            transparent: 0,
        };
        let meta = MapYaml {
            image: "x.pgm".into(),
            resolution: 0.5,
            origin: [1.0, 2.0],
            negate: false,
            occupied_thresh: 0.65,
            free_thresh: 0.196,
            mode: super::super::Mode::Trinary,
        };
        let b = Backdrop::from_raster(&meta, &raster);
        assert_eq!(b.class_at(DVec2::new(1.1, 2.9)), Some(Pixel::Occupied));
        assert_eq!(b.class_at(DVec2::new(1.1, 2.1)), Some(Pixel::Unknown));
        assert_eq!(b.class_at(DVec2::new(1.6, 2.1)), Some(Pixel::Free));
        assert_eq!(b.class_at(DVec2::new(0.9, 2.1)), None);
        assert_eq!(b.class_at(DVec2::new(1.1, 3.0)), None);
        assert_eq!(b.extent().1, DVec2::new(2.0, 3.0));
    }
}
