//! The map's image read into free, occupied and unknown pixels, by the
//! rules of ROS map_server: colours averaged to grey; occupancy
//! p = (255 - v) / 255, or v / 255 with `negate`; p > occupied_thresh is
//! occupied, p < free_thresh is free, anything else unknown; a pixel that
//! is not fully opaque is unknown.
//!
//! Owns the image formats (PGM P5 and P2, PNG, through the `image` crate)
//! and the pixel classes; never looks at regions or outlines.

use super::Mode;
use super::yaml::MapYaml;
use crate::error::{Error, Result};
use std::path::Path;

/// What one pixel of the map says.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
#[repr(u8)]
pub enum Pixel {
    Free = 0,
    Occupied = 1,
    Unknown = 2,
}

/// The map's pixels, row 0 the top of the map (as in the image).
#[derive(Clone, Debug, PartialEq)]
pub struct Raster {
    pub width: usize,
    pub height: usize,
    /// Row-major, `width * height`.
    pub pixels: Vec<Pixel>,
}

impl Raster {
    /// The pixel at image row `row`, column `col`.
    pub fn at(&self, row: usize, col: usize) -> Pixel {
        self.pixels[row * self.width + col]
    }

    /// How many pixels are of class `p`.
    pub fn count(&self, p: Pixel) -> usize {
        self.pixels.iter().filter(|&&q| q == p).count()
    }
}

/// The class of one grey value `v` (0 to 255, a colour's mean) with alpha `a` under the YAML's rules.
pub fn classify(meta: &MapYaml, v: f64, a: u8) -> Pixel {
    if a < 255 {
        return Pixel::Unknown;
    }
    let p = match meta.mode {
        // Raw: the value is the occupancy in percent; above 100 (255 is
        // ROS's -1) it is unknown. `negate` does not apply, as in ROS.
        Mode::Raw if v > 100.0 => return Pixel::Unknown,
        Mode::Raw => v / 100.0,
        // Scale's intermediate probabilities are neither free nor
        // occupied: the workspace takes them as unknown, like trinary.
        Mode::Trinary | Mode::Scale if meta.negate => v / 255.0,
        Mode::Trinary | Mode::Scale => (255.0 - v) / 255.0,
    };
    if p > meta.occupied_thresh {
        Pixel::Occupied
    } else if p < meta.free_thresh {
        Pixel::Free
    } else {
        Pixel::Unknown
    }
}

/// Reads the image named by `meta`; `yaml` names the YAML file in messages.
pub fn read(meta: &MapYaml, yaml: &Path) -> Result<Raster> {
    let refuse = |message: String| Error::Invalid {
        origin: yaml.display().to_string(),
        field: "image".into(),
        line: None,
        message,
    };
    let img_path = &meta.image;
    let shown = img_path.display();
    let reader = image::ImageReader::open(img_path)
        .map_err(|e| refuse(format!("cannot open the image {shown}: {e}; give the path of a PGM or PNG file, relative to the YAML file")))?
        .with_guessed_format()
        .map_err(|e| refuse(format!("cannot read the image {shown}: {e}")))?;
    // The image crate's default limits (512 MiB per allocation) refuse an
    // image whose header claims an absurd size before it is allocated.
    let img = reader.decode().map_err(|e| {
        refuse(format!(
            "cannot decode the image {shown}: {e}; give an 8-bit PGM (P5 or P2) or a PNG"
        ))
    })?;
    let (width, height) = (img.width() as usize, img.height() as usize);
    if width == 0 || height == 0 {
        return Err(refuse(format!("the image {shown} has no pixels")));
    }
    let pixels = grey_and_alpha(&img)
        .map(|(v, a)| classify(meta, v, a))
        .collect();
    Ok(Raster {
        width,
        height,
        pixels,
    })
}

/// Each pixel's grey value (the mean of its colour channels, or its grey
/// level) and alpha, row by row from the top: how a map image (and a
/// region-of-interest mask in its frame) is read.
pub(crate) fn grey_and_alpha(img: &image::DynamicImage) -> impl Iterator<Item = (f64, u8)> {
    let colour = img.color().has_color();
    let rgba = img.to_rgba8();
    (0..rgba.len() / 4).map(move |i| {
        let [r, g, b, a] = [0, 1, 2, 3].map(|c| rgba.as_raw()[4 * i + c]);
        let v = if colour {
            (r as f64 + g as f64 + b as f64) / 3.0
        } else {
            r as f64
        };
        (v, a)
    })
}
