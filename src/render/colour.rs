//! Colours and colour maps shared by every picture: the named colours, the
//! distinct palette for sets and components, the viridis-like ramp for
//! shares and counts, and the series colours of the plots. Owns no pixels.

/// An opaque RGB colour.
pub type Color = [u8; 3];

pub const WHITE: Color = [255, 255, 255];
pub const BLACK: Color = [0, 0, 0];
pub const GREY: Color = [200, 200, 200];
pub const DARK_GREY: Color = [90, 90, 90];
pub const RED: Color = [220, 30, 30];
pub const BLUE: Color = [30, 80, 220];
pub const ORANGE: Color = [235, 140, 20];
/// Start and goal markers of a plan.
pub const START: Color = [20, 150, 40];
pub const GOAL: Color = [150, 20, 150];

/// A colour darkened (f < 1) or kept (f = 1).
pub fn shade(c: Color, f: f64) -> Color {
    c.map(|v| (v as f64 * f).round().clamp(0.0, 255.0) as u8)
}

/// A colour moved towards white by `f` in [0, 1].
pub fn lighten(c: Color, f: f64) -> Color {
    c.map(|v| (v as f64 + (255.0 - v as f64) * f) as u8)
}

/// A distinct colour for index `n` (golden-angle hues, bright).
pub fn palette(n: usize) -> Color {
    let h = (n as f64 * 137.507_764) % 360.0;
    hsv(h, 0.65, 0.92)
}

/// Colour of the component of rank `rank` (0 = largest). Rank 0 skips
/// palette(0), a red too close to the landmark dots and blind paths.
pub fn component(rank: usize) -> Color {
    palette(rank + 1)
}

/// HSV (h in degrees) to RGB.
pub fn hsv(h: f64, s: f64, v: f64) -> Color {
    let c = v * s;
    let x = c * (1.0 - ((h / 60.0) % 2.0 - 1.0).abs());
    let m = v - c;
    let (r, g, b) = match (h / 60.0) as u32 {
        0 => (c, x, 0.0),
        1 => (x, c, 0.0),
        2 => (0.0, c, x),
        3 => (0.0, x, c),
        4 => (x, 0.0, c),
        _ => (c, 0.0, x),
    };
    [
        ((r + m) * 255.0) as u8,
        ((g + m) * 255.0) as u8,
        ((b + m) * 255.0) as u8,
    ]
}

/// A dark-to-bright ramp for t in [0, 1] (viridis-like, readable in grey).
pub fn ramp(t: f64) -> Color {
    let t = t.clamp(0.0, 1.0);
    let stops: [[f64; 3]; 5] = [
        [68.0, 1.0, 84.0],
        [59.0, 82.0, 139.0],
        [33.0, 145.0, 140.0],
        [94.0, 201.0, 98.0],
        [253.0, 231.0, 37.0],
    ];
    let x = t * 4.0;
    let k = (x.floor() as usize).min(3);
    let f = x - k as f64;
    let mut c = [0u8; 3];
    for d in 0..3 {
        c[d] = (stops[k][d] + (stops[k + 1][d] - stops[k][d]) * f) as u8;
    }
    c
}

/// Colour of plot series `key`: blue, red, then the palette, so that a
/// series keeps its colour whichever others are present.
pub fn series(key: usize) -> Color {
    match key {
        0 => BLUE,
        1 => RED,
        k => palette(k + 1),
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn ramp_ends_and_shades() {
        assert_eq!(ramp(0.0), [68, 1, 84]);
        assert_eq!(ramp(1.0), [253, 231, 37]);
        assert_eq!(ramp(-1.0), ramp(0.0));
        assert_eq!(shade(WHITE, 0.5), [128, 128, 128]);
        assert_eq!(lighten(BLACK, 1.0), WHITE);
        assert_ne!(palette(0), palette(1));
    }
}
