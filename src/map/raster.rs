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
    /// Pixels that are not fully opaque (alpha < 255: unknown, as
    /// map_server reads them).
    pub transparent: usize,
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
    let img = decode(&meta.image).map_err(refuse)?;
    let (width, height) = (img.width() as usize, img.height() as usize);
    let mut transparent = 0;
    let pixels = grey_and_alpha(&img)
        .map(|(v, a)| {
            transparent += usize::from(a < 255);
            classify(meta, v, a)
        })
        .collect();
    Ok(Raster {
        width,
        height,
        pixels,
        transparent,
    })
}

/// Bytes per pixel that reading an image costs at its peak: the decoded
/// image (up to four 16-bit channels), the pixel classes and the outline's
/// per-pixel masks and labels.
const BYTES_PER_PIXEL: u64 = 8 + 1 + 1 + 4;

/// Decodes the image at `path` (a map or a mask in its frame), after
/// checking from its header and size alone that the file can hold the
/// pixels its header claims (a file cut short, or a damaged header, is
/// named so before anything is allocated) and that they fit in the memory
/// the process may use, and, for a netpbm file, that no sample exceeds its
/// maxval (netpbm calls such a file invalid; the decoder would read it as
/// some other value). The message says what is wrong in the user's terms.
pub(crate) fn decode(path: &Path) -> std::result::Result<image::DynamicImage, String> {
    use image::ImageDecoder;
    let shown = path.display();
    let open = || {
        image::ImageReader::open(path)
            .map_err(|e| format!("cannot open the image {shown}: {e}; give the path of a PGM or PNG file (relative to the file that names it)"))?
            .with_guessed_format()
            .map_err(|e| format!("cannot read the image {shown}: {e}"))
    };
    let reader = open()?;
    let format = reader.format();
    let mut reader_limited = reader;
    reader_limited.no_limits();
    let kind = match format {
        Some(image::ImageFormat::Png) => Some("PNG"),
        Some(image::ImageFormat::Pnm) => Some("netpbm file"),
        _ => None,
    };
    let decoder = reader_limited.into_decoder().map_err(|e| match kind {
        // Its first bytes say what it is: its header is damaged.
        Some(k) => format!(
            "cannot read the header of the image {shown}, a {k}: {e}; the file is damaged: export the map again, or copy the whole file"
        ),
        None => {
            format!("cannot read the image {shown}: {e}; give an 8-bit PGM (P5 or P2) or a PNG")
        }
    })?;
    let (w, h) = decoder.dimensions();
    if w == 0 || h == 0 {
        return Err(format!("the image {shown} has no pixels"));
    }
    let file_len = std::fs::metadata(path).map_or(u64::MAX, |m| m.len());
    let claimed = format!("{w} x {h} pixels");
    if let Some(least) = least_file_bytes(format, decoder.total_bytes(), path)
        && file_len < least
    {
        return Err(format!(
            "the image {shown} is cut short or its header is damaged: its header claims {claimed} ({} bytes of samples), but the file holds {file_len} bytes, fewer than the {least} {} needs for them; export the map again, or copy the whole file",
            decoder.total_bytes(),
            if format == Some(image::ImageFormat::Png) {
                "a PNG at deflate's best compression"
            } else {
                "a netpbm file"
            }
        ));
    }
    let need = w as u64 * h as u64 * BYTES_PER_PIXEL;
    let limit = crate::memory::memory_limit_mib() << 20;
    if need > limit {
        return Err(format!(
            "the image {shown} is {w} x {h} pixels; reading it needs about {} MiB, more than the {} MiB this process may use (75% of the memory available, or LOCSPACE_MAX_MEMORY_MIB): crop the map to the part you need, or save it at a coarser resolution",
            need >> 20,
            limit >> 20
        ));
    }
    if format == Some(image::ImageFormat::Pnm) {
        let bytes =
            std::fs::read(path).map_err(|e| format!("cannot read the image {shown}: {e}"))?;
        super::pnm::check_samples(&bytes)
            .map_err(|e| format!("the image {shown} is not a valid netpbm file: {e}"))?;
    }
    image::DynamicImage::from_decoder(decoder).map_err(|e| match kind {
        // The header was read: the file is such an image, and damaged.
        Some(k) => format!(
            "cannot decode the image {shown}, a {k} whose header claims {claimed}, in {file_len} bytes: {e}; the file is damaged or cut short: export the map again, or copy the whole file"
        ),
        None => format!(
            "cannot decode the image {shown}: {e}; give an 8-bit PGM (P5 or P2) or a PNG"
        ),
    })
}

/// deflate's best ratio: a 258-byte match in about 2 bits, so a PNG's
/// compressed data is never smaller than 1/1032 of its samples.
const DEFLATE_MAX_RATIO: u64 = 1032;

/// The fewest bytes a file of `format` can hold `samples` bytes of samples
/// in (a netpbm file's magic number read from `path`: binary samples are
/// stored as they are, text ones take at least two characters each but
/// the last); `None` for other formats.
fn least_file_bytes(format: Option<image::ImageFormat>, samples: u64, path: &Path) -> Option<u64> {
    match format? {
        image::ImageFormat::Png => Some(samples / DEFLATE_MAX_RATIO),
        image::ImageFormat::Pnm => {
            let mut magic = [0u8; 2];
            use std::io::Read;
            std::fs::File::open(path)
                .ok()?
                .read_exact(&mut magic)
                .ok()?;
            match &magic {
                b"P4" => None,
                b"P1" | b"P2" | b"P3" => Some((2 * samples).saturating_sub(1)),
                _ => Some(samples),
            }
        }
        _ => None,
    }
}

/// Each pixel's grey value (the mean of its colour channels, or its grey
/// level) and alpha, row by row from the top: how a map image (and a
/// region-of-interest mask in its frame) is read.
pub(crate) fn grey_and_alpha(
    img: &image::DynamicImage,
) -> Box<dyn Iterator<Item = (f64, u8)> + '_> {
    use image::DynamicImage as D;
    // 8-bit grey and colour images are read in place; only the others
    // (16-bit, float) are converted, so a large grey map is not copied.
    match img {
        D::ImageLuma8(g) => Box::new(g.as_raw().iter().map(|&v| (v as f64, 255))),
        D::ImageLumaA8(g) => Box::new(g.as_raw().chunks_exact(2).map(|p| (p[0] as f64, p[1]))),
        D::ImageRgb8(c) => Box::new(c.as_raw().chunks_exact(3).map(|p| (mean3(p), 255))),
        D::ImageRgba8(c) => Box::new(c.as_raw().chunks_exact(4).map(|p| (mean3(p), p[3]))),
        _ => {
            let colour = img.color().has_color();
            let rgba = img.to_rgba8().into_raw();
            Box::new((0..rgba.len() / 4).map(move |i| {
                let p = &rgba[4 * i..4 * i + 4];
                (if colour { mean3(p) } else { p[0] as f64 }, p[3])
            }))
        }
    }
}

/// The mean of a pixel's three colour channels.
fn mean3(p: &[u8]) -> f64 {
    (p[0] as f64 + p[1] as f64 + p[2] as f64) / 3.0
}
