//! Figure layout and colour keys: a title and subtitle lines on top, the
//! picture on the left, the key on the right. Every picture of the tool is
//! laid out here, so titles, keys and maps never overlap. Owns the layout
//! numbers; never decides what a colour means (the pictures do).

use super::canvas::{Canvas, Rect};
use super::colour::{BLACK, Color, DARK_GREY};
use super::text::Style;

/// Left and top padding of a figure's title.
const PAD: i64 = 12;
const TITLE_Y: i64 = 8;
/// Pitch of subtitle lines.
const SUB_LINE: i64 = 16;
/// Room between the last subtitle line and the picture.
const SUB_GAP: i64 = 8;
/// Room between the picture and the key, and the key's top offset.
const KEY_GAP: i64 = 12;
/// Room right of and below the key.
const KEY_END: i64 = 20;
/// Colour bars: width and height in pixels.
const BAR_W: i64 = 200;
const BAR_H: i64 = 14;
/// Height of a scale bar.
const SCALE_H: i64 = 6;
/// Swatches: width and height in pixels, and the text offset.
const SWATCH: (i64, i64) = (14, 12);
const SWATCH_TEXT: i64 = 20;

/// One entry of a colour key.
pub enum Legend {
    Heading(String),
    Text(String),
    Swatch(Color, String),
    /// A horizontal colour bar over [0, 1] with tick labels at positions.
    Bar(fn(f64) -> Color, Vec<(f64, String)>),
    Gap,
    /// Empty room of this many pixels (for an inset drawn afterwards).
    Space(i64),
    /// A scale bar this many pixels long, labelled with its length.
    Scale(i64, String),
}

impl Legend {
    pub fn height(&self) -> i64 {
        match self {
            Legend::Heading(_) => 20,
            Legend::Text(_) | Legend::Swatch(..) => 17,
            Legend::Bar(..) => BAR_H + 8 + Style::BODY.height() + 4,
            Legend::Gap => 8,
            Legend::Space(h) => *h,
            Legend::Scale(..) => SCALE_H + 4 + Style::BODY.height() + 4,
        }
    }

    fn width(&self) -> i64 {
        match self {
            Legend::Heading(t) => Style::HEADING.width(t),
            Legend::Text(t) => Style::BODY.width(t),
            Legend::Swatch(_, t) => SWATCH_TEXT + Style::BODY.width(t),
            Legend::Bar(..) => BAR_W + 24,
            Legend::Scale(px, t) => (*px + 1).max(Style::BODY.width(t)),
            Legend::Gap | Legend::Space(_) => 0,
        }
    }
}

/// Width and height of a key.
pub fn legend_size(items: &[Legend]) -> (i64, i64) {
    (
        items.iter().map(Legend::width).max().unwrap_or(0),
        items.iter().map(Legend::height).sum(),
    )
}

/// Draws a colour key with its top-left corner at (x, y); returns its height.
pub fn draw_legend(c: &mut Canvas, x: i64, y: i64, items: &[Legend]) -> i64 {
    let mut yy = y;
    for item in items {
        match item {
            Legend::Heading(t) => {
                c.text_px(x, yy + 3, t, Style::HEADING, BLACK);
            }
            Legend::Text(t) => {
                c.text_px(x, yy + 1, t, Style::BODY, BLACK);
            }
            Legend::Swatch(col, t) => {
                let (w, h) = SWATCH;
                c.fill_px(x, yy + 1, x + w - 1, yy + h, *col);
                c.rect_px(x, yy + 1, x + w - 1, yy + h, DARK_GREY);
                c.text_px(x + SWATCH_TEXT, yy, t, Style::BODY, BLACK);
            }
            Legend::Bar(f, ticks) => draw_bar(c, x, yy, *f, ticks),
            Legend::Scale(px, t) => draw_scale(c, x, yy, *px, t),
            Legend::Gap | Legend::Space(_) => {}
        }
        yy += item.height();
    }
    yy - y
}

fn draw_bar(c: &mut Canvas, x: i64, y: i64, f: fn(f64) -> Color, ticks: &[(f64, String)]) {
    for px in 0..BAR_W {
        let col = f(px as f64 / (BAR_W - 1) as f64);
        c.fill_px(x + px, y, x + px, y + BAR_H - 1, col);
    }
    c.rect_px(x, y, x + BAR_W - 1, y + BAR_H - 1, DARK_GREY);
    for (t, label) in ticks {
        let tx = x + (t * (BAR_W - 1) as f64).round() as i64;
        c.fill_px(tx, y + BAR_H, tx, y + BAR_H + 4, BLACK);
        let lw = Style::BODY.width(label);
        let lx = (tx - lw / 2).clamp(x - 4, x + BAR_W + 20 - lw);
        c.text_px(lx, y + BAR_H + 6, label, Style::BODY, BLACK);
    }
}

/// A scale bar: a bar in black and white halves with end ticks, its
/// length written under it.
fn draw_scale(c: &mut Canvas, x: i64, y: i64, px: i64, label: &str) {
    let y0 = y + 2;
    c.fill_px(x, y0, x + px / 2, y0 + SCALE_H - 1, BLACK);
    c.rect_px(x, y0, x + px, y0 + SCALE_H - 1, BLACK);
    c.fill_px(x, y0 - 2, x, y0 + SCALE_H + 1, BLACK);
    c.fill_px(x + px, y0 - 2, x + px, y0 + SCALE_H + 1, BLACK);
    c.text_px(x, y0 + SCALE_H + 3, label, Style::BODY, BLACK);
}

/// The length of a scale bar in metres: the largest round length (1, 2 or
/// 5 times a power of ten) at most a quarter of `extent` metres and at most
/// `max_px` pixels at `px_per_m`. 30 m -> 5 m.
pub fn scale_bar_metres(extent: f64, px_per_m: f64, max_px: f64) -> f64 {
    let cap = (extent / 4.0).min(max_px / px_per_m.max(f64::MIN_POSITIVE));
    if !(cap.is_finite() && cap > 0.0) {
        return 1.0;
    }
    let p = 10f64.powf(cap.log10().floor());
    [5.0, 2.0, 1.0]
        .iter()
        .map(|f| f * p)
        .find(|&l| l <= cap * (1.0 + 1e-9))
        .unwrap_or(p)
}

/// A length in metres for a scale bar ("5 m", "0.5 m", "20 m").
pub fn metres(l: f64) -> String {
    if l >= 1.0 {
        format!("{} m", l.round() as i64)
    } else {
        format!("{} m", crate::fmt::short(l))
    }
}

/// The key entries of a scale bar for a map canvas (the plane at
/// `c.scale` pixels per metre, `c.width()` pixels across with margins).
pub fn scale_legend(c: &Canvas) -> Vec<Legend> {
    let across = (c.width() as f64 - 2.0 * c.margin as f64).max(1.0);
    let tall = c.height as f64;
    let extent = across.max(tall) / c.scale;
    let l = scale_bar_metres(extent, c.scale, BAR_W as f64);
    vec![
        Legend::Gap,
        Legend::Heading("Scale".into()),
        Legend::Scale((l * c.scale).round() as i64, metres(l)),
    ]
}

/// Height of a figure's top band (title and `lines` subtitle lines).
pub fn figure_top(lines: usize) -> i64 {
    TITLE_Y + Style::TITLE.height() + 6 + SUB_LINE * lines as i64 + SUB_GAP
}

/// Where the key of a figure starts, for a picture `map_w` pixels wide
/// under `lines` subtitle lines.
pub fn key_origin(map_w: u32, lines: usize) -> (i64, i64) {
    (map_w as i64 + KEY_GAP, figure_top(lines) + KEY_GAP)
}

/// A figure: a title and subtitle lines on top, a picture on the left and a
/// colour key on the right.
pub fn figure(title: &str, subtitle: &[String], map: &Canvas, legend: &[Legend]) -> Canvas {
    let top = figure_top(subtitle.len());
    let (lw, lh) = legend_size(legend);
    let text_w = subtitle
        .iter()
        .map(|s| Style::BODY.width(s))
        .chain([Style::TITLE.width(title)])
        .max()
        .unwrap_or(0);
    let w = (map.width() as i64 + KEY_GAP + lw + KEY_END).max(text_w + 2 * PAD);
    let h = top + (map.img_height() as i64).max(KEY_GAP + lh + KEY_END);
    let mut f = Canvas::blank(w as u32, h as u32);
    f.text_px(PAD, TITLE_Y, title, Style::TITLE, BLACK);
    let sub_y = TITLE_Y + Style::TITLE.height() + 6;
    for (n, line) in subtitle.iter().enumerate() {
        f.text_px(
            PAD,
            sub_y + SUB_LINE * n as i64,
            line,
            Style::BODY,
            DARK_GREY,
        );
    }
    f.blit(map, 0, top);
    let (kx, ky) = key_origin(map.width(), subtitle.len());
    draw_legend(&mut f, kx, ky, legend);
    f.reserve(Rect::new(0, 0, w, top));
    f
}

/// "s" unless `n` is one.
pub fn plural(n: usize) -> &'static str {
    if n == 1 { "" } else { "s" }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn figure_keeps_title_map_and_key_apart() {
        let map = Canvas::blank(300, 200);
        let legend = [
            Legend::Heading("Key".into()),
            Legend::Text("a fairly long line of key".into()),
        ];
        let f = figure("A title", &["one line".into()], &map, &legend);
        let (kx, _) = key_origin(map.width(), 1);
        assert!(kx >= map.width() as i64);
        assert!(f.width() as i64 >= kx + legend_size(&legend).0);
        assert!(f.img_height() as i64 >= figure_top(1) + 200);
    }
}
