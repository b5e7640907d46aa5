//! Text in pictures: DejaVu Sans (regular and bold, embedded from
//! assets/fonts, so no system font is needed at run time or in CI),
//! laid out and rasterised with ab_glyph into coverage masks. Owns text
//! sizes and widths; never decides where a text goes (the canvas and the
//! figure layout do).

use ab_glyph::{Font, FontRef, PxScale, ScaleFont, point};
use std::sync::OnceLock;

/// DejaVu Sans, Bitstream Vera licence (assets/fonts/LICENSE).
pub(crate) const REGULAR_TTF: &[u8] = include_bytes!("../../assets/fonts/DejaVuSans.ttf");
pub(crate) const BOLD_TTF: &[u8] = include_bytes!("../../assets/fonts/DejaVuSans-Bold.ttf");

#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Weight {
    Regular,
    Bold,
}

/// A font size (pixels from the lowest descender to the highest ascender)
/// and weight.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Style {
    pub px: f32,
    pub weight: Weight,
}

impl Style {
    /// Tile captions and small indices on maps.
    pub const SMALL: Style = Style::regular(11.0);
    /// Labels, keys, subtitles.
    pub const BODY: Style = Style::regular(13.0);
    /// Key headings.
    pub const HEADING: Style = Style::bold(13.0);
    /// Axis names of the 3D views.
    pub const AXIS: Style = Style::bold(16.0);
    /// Figure titles.
    pub const TITLE: Style = Style::bold(20.0);

    pub const fn regular(px: f32) -> Style {
        Style {
            px,
            weight: Weight::Regular,
        }
    }

    pub const fn bold(px: f32) -> Style {
        Style {
            px,
            weight: Weight::Bold,
        }
    }

    /// Width of `text` in pixels, rounded up.
    pub fn width(self, text: &str) -> i64 {
        let f = face(self.weight).as_scaled(PxScale::from(self.px));
        let mut x = 0.0f32;
        let mut prev = None;
        for ch in text.chars() {
            let id = f.glyph_id(ch);
            if let Some(p) = prev {
                x += f.kern(p, id);
            }
            x += f.h_advance(id);
            prev = Some(id);
        }
        x.ceil() as i64
    }

    /// Height of a line of text in pixels, rounded up.
    pub fn height(self) -> i64 {
        let f = face(self.weight).as_scaled(PxScale::from(self.px));
        (f.ascent() - f.descent()).ceil() as i64
    }
}

fn face(w: Weight) -> &'static FontRef<'static> {
    static REGULAR: OnceLock<FontRef<'static>> = OnceLock::new();
    static BOLD: OnceLock<FontRef<'static>> = OnceLock::new();
    let (cell, bytes) = match w {
        Weight::Regular => (&REGULAR, REGULAR_TTF),
        Weight::Bold => (&BOLD, BOLD_TTF),
    };
    // The font is part of the binary; the font test parses both.
    cell.get_or_init(|| FontRef::try_from_slice(bytes).expect("the embedded font parses"))
}

/// Room kept around a mask for a halo.
pub const PAD: i64 = 2;

/// Coverage of a text, [`PAD`] pixels of room on every side: the text's
/// top-left corner is at (PAD, PAD).
pub struct Mask {
    pub w: usize,
    pub h: usize,
    pub alpha: Vec<f32>,
}

impl Mask {
    /// The mask grown by one pixel (3x3 maximum): a halo under the text.
    pub fn dilated(&self) -> Mask {
        let mut alpha = vec![0f32; self.alpha.len()];
        for y in 0..self.h {
            for x in 0..self.w {
                let mut a = 0f32;
                for yy in y.saturating_sub(1)..(y + 2).min(self.h) {
                    for xx in x.saturating_sub(1)..(x + 2).min(self.w) {
                        a = a.max(self.alpha[yy * self.w + xx]);
                    }
                }
                alpha[y * self.w + x] = a;
            }
        }
        Mask {
            w: self.w,
            h: self.h,
            alpha,
        }
    }
}

/// Rasterises `text` in `style`.
pub fn mask(text: &str, style: Style) -> Mask {
    let font = face(style.weight);
    let scale = PxScale::from(style.px);
    let f = font.as_scaled(scale);
    let w = (style.width(text) + 2 * PAD) as usize;
    let h = (style.height() + 2 * PAD) as usize;
    let mut alpha = vec![0f32; w * h];
    let (mut x, base) = (PAD as f32, PAD as f32 + f.ascent());
    let mut prev = None;
    for ch in text.chars() {
        let id = f.glyph_id(ch);
        if let Some(p) = prev {
            x += f.kern(p, id);
        }
        let glyph = id.with_scale_and_position(scale, point(x, base));
        x += f.h_advance(id);
        prev = Some(id);
        let Some(outline) = font.outline_glyph(glyph) else {
            continue;
        };
        let b = outline.px_bounds();
        outline.draw(|gx, gy, c| {
            let (px, py) = (b.min.x as i64 + gx as i64, b.min.y as i64 + gy as i64);
            if px >= 0 && py >= 0 && (px as usize) < w && (py as usize) < h {
                let a = &mut alpha[py as usize * w + px as usize];
                *a = (*a + c).min(1.0);
            }
        });
    }
    Mask { w, h, alpha }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn embedded_fonts_parse_and_measure() {
        for s in [Style::BODY, Style::TITLE] {
            assert!(s.width("landmark") > s.width("lm"));
            assert!(s.height() >= s.px as i64 - 1);
            let m = mask("Ag", s);
            assert!(m.alpha.iter().any(|&a| a > 0.9));
            assert!(m.dilated().alpha.iter().sum::<f32>() > m.alpha.iter().sum::<f32>());
        }
        assert_eq!(Style::BODY.width(""), 0);
    }
}
