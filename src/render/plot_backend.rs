//! A plotters backend that draws on our [`Canvas`]: anti-aliased shapes and
//! the embedded font, so that a PNG plot looks like every other picture
//! while its chart code is the one the SVG plot uses. Never writes files.

use super::canvas::Canvas;
use super::text::{self, Style};
use plotters_backend::text_anchor::{HPos, VPos};
use plotters_backend::{
    BackendColor, BackendCoord, BackendStyle, BackendTextStyle, DrawingBackend, DrawingErrorKind,
    FontStyle,
};
use std::convert::Infallible;

pub struct CanvasBackend<'a> {
    pub canvas: &'a mut Canvas,
}

type R = Result<(), DrawingErrorKind<Infallible>>;

fn rgb(c: &BackendColor) -> [u8; 3] {
    [c.rgb.0, c.rgb.1, c.rgb.2]
}

fn alpha(c: &BackendColor) -> u8 {
    (c.alpha.clamp(0.0, 1.0) * 255.0).round() as u8
}

fn font<T: BackendTextStyle>(s: &T) -> Style {
    let px = s.size() as f32;
    match s.style() {
        FontStyle::Bold => Style::bold(px),
        _ => Style::regular(px),
    }
}

fn fpt(p: BackendCoord) -> (f64, f64) {
    (p.0 as f64, p.1 as f64)
}

impl DrawingBackend for CanvasBackend<'_> {
    type ErrorType = Infallible;

    fn get_size(&self) -> (u32, u32) {
        (self.canvas.width(), self.canvas.img_height())
    }

    fn ensure_prepared(&mut self) -> R {
        Ok(())
    }

    fn present(&mut self) -> R {
        Ok(())
    }

    fn draw_pixel(&mut self, p: BackendCoord, c: BackendColor) -> R {
        self.canvas
            .blend(p.0 as i64, p.1 as i64, rgb(&c), c.alpha as f32);
        Ok(())
    }

    fn draw_line<S: BackendStyle>(&mut self, from: BackendCoord, to: BackendCoord, s: &S) -> R {
        self.draw_path([from, to], s)
    }

    fn draw_rect<S: BackendStyle>(
        &mut self,
        ul: BackendCoord,
        br: BackendCoord,
        s: &S,
        fill: bool,
    ) -> R {
        let c = s.color();
        if fill {
            let pts = [ul, (br.0, ul.1), br, (ul.0, br.1)].map(fpt);
            self.canvas.fill_polygon_px(&pts, rgb(&c), alpha(&c));
        } else {
            let (x0, y0, x1, y1) = (ul.0 as i64, ul.1 as i64, br.0 as i64, br.1 as i64);
            self.canvas.rect_px(x0, y0, x1, y1, rgb(&c));
        }
        Ok(())
    }

    fn draw_path<S: BackendStyle, I: IntoIterator<Item = BackendCoord>>(
        &mut self,
        path: I,
        s: &S,
    ) -> R {
        let c = s.color();
        if c.alpha == 0.0 {
            return Ok(());
        }
        let pts: Vec<(f64, f64)> = path.into_iter().map(fpt).collect();
        // One-pixel grid lines sit on pixel centres, so that they stay crisp.
        let (pts, w) = match s.stroke_width() {
            1 => (pts.iter().map(|p| (p.0 + 0.5, p.1 + 0.5)).collect(), 1.0),
            w => (pts, w as f64),
        };
        self.canvas.polyline_px_alpha(&pts, w, rgb(&c), alpha(&c));
        Ok(())
    }

    fn draw_circle<S: BackendStyle>(
        &mut self,
        centre: BackendCoord,
        r: u32,
        s: &S,
        fill: bool,
    ) -> R {
        let (c, (x, y)) = (s.color(), fpt(centre));
        if fill {
            self.canvas.disk_px(x, y, r as f64, rgb(&c));
        } else {
            self.canvas
                .circle_px(x, y, r as f64, s.stroke_width() as f64, rgb(&c));
        }
        Ok(())
    }

    fn fill_polygon<S: BackendStyle, I: IntoIterator<Item = BackendCoord>>(
        &mut self,
        vert: I,
        s: &S,
    ) -> R {
        let c = s.color();
        let pts: Vec<(f64, f64)> = vert.into_iter().map(fpt).collect();
        self.canvas.fill_polygon_px(&pts, rgb(&c), alpha(&c));
        Ok(())
    }

    fn draw_text<T: BackendTextStyle>(&mut self, s: &str, style: &T, pos: BackendCoord) -> R {
        let c = style.color();
        let f = font(style);
        let m = text::mask(s, f);
        let (w, h) = (f.width(s) as i32, f.height() as i32);
        let anchor = style.anchor();
        let dx = match anchor.h_pos {
            HPos::Left => 0,
            HPos::Right => -w,
            HPos::Center => -w / 2,
        };
        let dy = match anchor.v_pos {
            VPos::Top => 0,
            VPos::Center => -h / 2,
            VPos::Bottom => -h,
        };
        let trans = style.transform();
        let pad = text::PAD as i32;
        for my in 0..m.h {
            for mx in 0..m.w {
                let a = m.alpha[my * m.w + mx] * c.alpha as f32;
                if a > 0.0 {
                    let (x, y) = trans.transform(mx as i32 - pad + dx, my as i32 - pad + dy);
                    self.canvas
                        .blend((pos.0 + x) as i64, (pos.1 + y) as i64, rgb(&c), a);
                }
            }
        }
        Ok(())
    }

    fn estimate_text_size<T: BackendTextStyle>(
        &self,
        s: &str,
        style: &T,
    ) -> Result<(u32, u32), DrawingErrorKind<Infallible>> {
        let f = font(style);
        Ok((f.width(s) as u32, f.height() as u32))
    }
}
