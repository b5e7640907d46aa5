//! Where a label goes: a greedy search for a box beside its marker that
//! overlaps no box taken so far (other labels, markers, reserved keys) and
//! stays inside the picture; first the eight places next to the marker,
//! then rings farther out (the picture draws a leader line to those).
//! Pure geometry on pixel boxes; never draws.

/// A pixel rectangle [x0, x1) x [y0, y1).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Rect {
    pub x0: i64,
    pub y0: i64,
    pub x1: i64,
    pub y1: i64,
}

impl Rect {
    pub fn new(x: i64, y: i64, w: i64, h: i64) -> Rect {
        Rect {
            x0: x,
            y0: y,
            x1: x + w,
            y1: y + h,
        }
    }

    /// Area shared with `o`.
    pub fn overlap(&self, o: &Rect) -> i64 {
        let w = (self.x1.min(o.x1) - self.x0.max(o.x0)).max(0);
        let h = (self.y1.min(o.y1) - self.y0.max(o.y0)).max(0);
        w * h
    }
}

/// Gap between a marker and the label beside it, pixels.
pub const LABEL_GAP: i64 = 5;
/// Ring spacing of the search beyond the adjacent places, pixels.
const RING_STEP: i64 = 6;

/// A label's box and whether it was moved away from its marker (a leader
/// line then shows whose it is).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Placed {
    pub rect: Rect,
    pub moved: bool,
}

fn clear(r: &Rect, taken: &[Rect], bounds: &Rect) -> bool {
    r.x0 >= bounds.x0
        && r.y0 >= bounds.y0
        && r.x1 <= bounds.x1
        && r.y1 <= bounds.y1
        && taken.iter().all(|t| t.overlap(r) == 0)
}

/// The first box of `w` x `h` pixels for a label of the marker at pixel
/// `at` that lies inside `bounds` and overlaps none of `taken`: right and
/// above, right and below, left, above, below, beside; else on rings ever
/// farther out, nearest first. `None` when no such box exists anywhere.
pub fn place_label(
    taken: &[Rect],
    at: (f64, f64),
    w: i64,
    h: i64,
    bounds: &Rect,
) -> Option<Placed> {
    let (x, y, g) = (at.0.round() as i64, at.1.round() as i64, LABEL_GAP);
    let near = [
        (x + g, y - h - 2),
        (x + g, y + 2),
        (x - g - w, y - h - 2),
        (x - g - w, y + 2),
        (x - w / 2, y - h - g),
        (x - w / 2, y + g),
        (x + g, y - h / 2),
        (x - g - w, y - h / 2),
    ];
    if let Some(r) = near
        .iter()
        .map(|&(lx, ly)| Rect::new(lx, ly, w, h))
        .find(|r| clear(r, taken, bounds))
    {
        return Some(Placed {
            rect: r,
            moved: false,
        });
    }
    let reach = (bounds.x1 - bounds.x0).max(bounds.y1 - bounds.y0) + w + h;
    let mut radius = g + h;
    while radius <= reach {
        let n = ((std::f64::consts::TAU * radius as f64) / RING_STEP as f64).ceil() as usize;
        let n = n.clamp(8, 256);
        for s in 0..n {
            let a = std::f64::consts::TAU * s as f64 / n as f64;
            let cx = x + (radius as f64 * a.cos()).round() as i64;
            let cy = y - (radius as f64 * a.sin()).round() as i64;
            let r = Rect::new(cx - w / 2, cy - h / 2, w, h);
            if clear(&r, taken, bounds) {
                return Some(Placed {
                    rect: r,
                    moved: true,
                });
            }
        }
        radius += RING_STEP;
    }
    None
}

/// The point of `r` nearest to `p` (where a leader line ends).
pub fn nearest_point(r: &Rect, p: (f64, f64)) -> (f64, f64) {
    (
        p.0.clamp(r.x0 as f64, (r.x1 - 1) as f64),
        p.1.clamp(r.y0 as f64, (r.y1 - 1) as f64),
    )
}
