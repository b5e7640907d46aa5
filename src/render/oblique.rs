//! The one oblique parallel projection of the pictures in (x, y, theta):
//! x to the right, y receding up and to the right, the vertical axis up.
//! Used by the voxel view (view3d) and by the plan's 3D picture, so both
//! look the same way at the space. Owns the viewing angle and depth;
//! never draws.

/// Direction in which y recedes, from the x axis.
pub const ANGLE_DEG: f64 = 35.0;
/// Foreshortening of y.
pub const DEPTH: f64 = 0.75;
/// Height of the vertical (theta) axis, as a share of the longer side of
/// the plane: tall enough to read layers apart, short enough to fit.
pub const VERTICAL_SHARE: f64 = 0.8;

/// Room in pixels around the projected box (axes, labels).
#[derive(Clone, Copy, Debug)]
pub struct Margins {
    pub left: f64,
    pub right: f64,
    pub top: f64,
    pub bottom: f64,
}

/// World (X, Y, Z) in any unit -> pixel, and depth along the viewing
/// direction.
#[derive(Clone, Copy, Debug)]
pub struct Oblique {
    c: f64,
    s: f64,
    pub scale: f64,
    ox: f64,
    oy: f64,
}

impl Oblique {
    /// A projection showing the box [0, ext] with `target` pixels along the
    /// longer projected side, and the picture size (width, height).
    pub fn fit(ext: [f64; 3], target: f64, m: Margins) -> (Oblique, usize, usize) {
        let ang = ANGLE_DEG.to_radians();
        let (c, s) = (DEPTH * ang.cos(), DEPTH * ang.sin());
        let (ew, eh) = (ext[0] + c * ext[1], ext[2] + s * ext[1]);
        let scale = target / ew.max(eh).max(1e-12);
        let w = (ew * scale + m.left + m.right).ceil() as usize;
        let h = (eh * scale + m.top + m.bottom).ceil() as usize;
        let o = Oblique {
            c,
            s,
            scale,
            ox: m.left,
            oy: m.top + eh * scale,
        };
        (o, w, h)
    }

    pub fn px(&self, p: [f64; 3]) -> (f64, f64) {
        let (dx, dy) = self.vec(p);
        (self.ox + dx, self.oy + dy)
    }

    /// A world vector in pixels.
    pub fn vec(&self, e: [f64; 3]) -> (f64, f64) {
        (
            self.scale * (e[0] + self.c * e[1]),
            -self.scale * (e[2] + self.s * e[1]),
        )
    }

    /// Larger is farther: (-c, 1, -s) projects to a single pixel.
    pub fn depth(&self, p: [f64; 3]) -> f64 {
        -self.c * p[0] + p[1] - self.s * p[2]
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn fits_the_box_with_z_up_and_y_receding() {
        let m = Margins {
            left: 10.0,
            right: 10.0,
            top: 10.0,
            bottom: 10.0,
        };
        let (o, w, h) = Oblique::fit([4.0, 2.0, 3.0], 400.0, m);
        let (x0, y0) = o.px([0.0, 0.0, 0.0]);
        // The size is rounded up to whole pixels.
        assert!((x0 - 10.0).abs() < 1e-9 && (y0 - (h as f64 - 10.0)).abs() < 1.0);
        let (_, yz) = o.px([0.0, 0.0, 3.0]);
        assert!(yz < y0);
        let (xy, yy) = o.px([0.0, 2.0, 0.0]);
        assert!(xy > x0 && yy < y0);
        let (x1, _) = o.px([4.0, 2.0, 0.0]);
        assert!(x1 <= w as f64 - 10.0 + 1e-6);
        assert!(o.depth([0.0, 1.0, 0.0]) > o.depth([0.0, 0.0, 0.0]));
    }
}
