//! Plane geometry in f64 shared by the scene validator, the grid and the
//! reference paths: polygons, edges, robust orientation.
//!
//! Orientation signs come from Shewchuk's adaptive predicates (`robust`), so
//! "does this segment cross that one" is exact for the f64 inputs; distances
//! and projections are ordinary floating point and are only ever used with a
//! stated tolerance.

use glam::DVec2;

/// Exact sign of the orientation of (a, b, c): > 0 counter-clockwise, < 0
/// clockwise, 0 collinear.
pub fn orient(a: DVec2, b: DVec2, c: DVec2) -> f64 {
    robust::orient2d(
        robust::Coord { x: a.x, y: a.y },
        robust::Coord { x: b.x, y: b.y },
        robust::Coord { x: c.x, y: c.y },
    )
}

/// Twice the signed area of a closed polygon (> 0 when counter-clockwise).
pub fn signed_area2(points: &[DVec2]) -> f64 {
    // Relative to the first vertex: far from the origin (1e9, say) the
    // products of absolute coordinates would cancel to a few digits, and
    // differences of nearby coordinates are exact (Sterbenz).
    let Some(&o) = points.first() else {
        return 0.0;
    };
    let n = points.len();
    (0..n)
        .map(|i| {
            let (a, b) = (points[i] - o, points[(i + 1) % n] - o);
            a.x * b.y - a.y * b.x
        })
        .sum()
}

/// `c` lies on the closed segment [a, b] (exact for collinearity).
pub fn on_segment(a: DVec2, b: DVec2, c: DVec2) -> bool {
    orient(a, b, c) == 0.0
        && c.x >= a.x.min(b.x)
        && c.x <= a.x.max(b.x)
        && c.y >= a.y.min(b.y)
        && c.y <= a.y.max(b.y)
}

/// Closed segments [a, b] and [c, d] share at least one point (exact).
pub fn segments_intersect(a: DVec2, b: DVec2, c: DVec2, d: DVec2) -> bool {
    let o1 = orient(a, b, c);
    let o2 = orient(a, b, d);
    let o3 = orient(c, d, a);
    let o4 = orient(c, d, b);
    if o1 * o2 < 0.0 && o3 * o4 < 0.0 {
        return true;
    }
    on_segment(a, b, c) || on_segment(a, b, d) || on_segment(c, d, a) || on_segment(c, d, b)
}

/// Distance from `p` to the closed segment [a, b], and the closest point.
pub fn closest_on_segment(a: DVec2, b: DVec2, p: DVec2) -> (f64, DVec2) {
    let ab = b - a;
    let len2 = ab.length_squared();
    let t = if len2 > 0.0 {
        ((p - a).dot(ab) / len2).clamp(0.0, 1.0)
    } else {
        0.0
    };
    let q = a + ab * t;
    (p.distance(q), q)
}

/// Even-odd point in polygon, boundary excluded (the caller handles the
/// boundary separately with [`on_segment`]).
pub fn inside_ring(ring: &[DVec2], p: DVec2) -> bool {
    let n = ring.len();
    let mut inside = false;
    for i in 0..n {
        let (a, b) = (ring[i], ring[(i + 1) % n]);
        // Half-open rule on y so that a vertex is counted once.
        if (a.y > p.y) != (b.y > p.y) {
            let o = orient(a, b, p);
            // p is left of an upward edge, or right of a downward one.
            if (b.y > a.y && o > 0.0) || (b.y < a.y && o < 0.0) {
                inside = !inside;
            }
        }
    }
    inside
}

/// A directed boundary edge of the workspace; the free space is on its left.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Edge {
    pub a: DVec2,
    pub b: DVec2,
}

/// The closed polygonal workspace W: outer ring counter-clockwise, holes
/// clockwise, so that W lies to the left of every edge.
#[derive(Clone, Debug)]
pub struct Workspace {
    pub outer: Vec<DVec2>,
    pub holes: Vec<Vec<DVec2>>,
    /// The map image W was outlined from, if any: messages then speak of
    /// its pixels, not of rings the user never wrote.
    pub map_frame: Option<MapFrame>,
    /// A map's real walls, fitted through its pixel staircase
    /// (`map::walls`): the normals markers face and the corners; `None`
    /// for a drawn workspace, whose edges are its walls.
    pub walls: Option<std::sync::Arc<WallFit>>,
}

/// One fitted wall of a ring: the ring's edges from vertex `start` to
/// vertex `end` (cyclically), their inward normal, and whether `start`
/// is a corner (the fitted walls turn there by 30 degrees or more).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct FittedWall {
    pub start: usize,
    pub end: usize,
    /// The inward normal (radians, in (-pi, pi]).
    pub normal: f64,
    pub corner: bool,
}

/// The fitted walls of every ring (outer first), and which wall each edge
/// belongs to.
#[derive(Clone, Debug, PartialEq)]
pub struct WallFit {
    pub rings: Vec<Vec<FittedWall>>,
    /// Per ring, per edge (edge i runs from vertex i to i + 1): its wall.
    edge_wall: Vec<Vec<u32>>,
}

impl WallFit {
    /// The fit of `ws` from each ring's walls (in ring order, each
    /// starting where the one before ends).
    pub fn new(rings: Vec<Vec<FittedWall>>, ws: &Workspace) -> WallFit {
        let edge_wall = ws
            .rings()
            .zip(&rings)
            .map(|(ring, walls)| {
                let n = ring.len();
                let mut of = vec![0u32; n];
                for (k, w) in walls.iter().enumerate() {
                    let mut i = w.start;
                    loop {
                        of[i] = k as u32;
                        i = (i + 1) % n;
                        if i == w.end {
                            break;
                        }
                    }
                }
                of
            })
            .collect();
        WallFit { rings, edge_wall }
    }

    /// The wall of edge `edge` of ring `ring`.
    pub fn wall_of(&self, ring: usize, edge: usize) -> &FittedWall {
        &self.rings[ring][self.edge_wall[ring][edge] as usize]
    }
}

/// Two workspaces are equal when their rings are: the map frame only names
/// things in messages.
impl PartialEq for Workspace {
    fn eq(&self, other: &Self) -> bool {
        self.outer == other.outer && self.holes == other.holes
    }
}

/// Where a map's pixels lie, for messages about a point of a map scene.
#[derive(Clone, Debug, PartialEq)]
pub struct MapFrame {
    /// The image file, as the map YAML names it (resolved).
    pub image: std::path::PathBuf,
    pub resolution: f64,
    /// The lower-left corner of the lower-left pixel.
    pub origin: DVec2,
    pub width: usize,
    pub height: usize,
}

impl MapFrame {
    /// "pixel (row 12, column 40) of IMAGE" for the pixel holding `p`
    /// (row 0 at the top, as in the image), or "a point off IMAGE".
    pub fn pixel_name(&self, p: DVec2) -> String {
        let c = ((p - self.origin) / self.resolution).floor();
        let image = self.image.display();
        if c.x < 0.0 || c.y < 0.0 || c.x >= self.width as f64 || c.y >= self.height as f64 {
            return format!("a point off the map image {image}");
        }
        let row = self.height - 1 - c.y as usize;
        format!("pixel (row {row}, column {}) of {image}", c.x as usize)
    }
}

impl Workspace {
    /// Builds a workspace from rings of either orientation.
    pub fn new(mut outer: Vec<DVec2>, mut holes: Vec<Vec<DVec2>>) -> Self {
        Self::oriented(&mut outer, &mut holes);
        Workspace {
            outer,
            holes,
            map_frame: None,
            walls: None,
        }
    }

    /// What lies at `p`, which is not in W, in the user's terms: inside
    /// obstacle `workspace.holes[k]` or outside `workspace.outer` for a
    /// drawn workspace, the blocked pixel for a map.
    pub fn blocked_name(&self, p: DVec2) -> String {
        if let Some(m) = &self.map_frame {
            return format!(
                "on an occupied or unknown part of the map ({}), outside its free region",
                m.pixel_name(p)
            );
        }
        match self.holes.iter().position(|h| inside_ring(h, p)) {
            Some(k) => format!("inside obstacle {k} (workspace.holes[{k}])"),
            None => "outside the workspace (workspace.outer)".to_string(),
        }
    }

    fn oriented(outer: &mut [DVec2], holes: &mut [Vec<DVec2>]) {
        if signed_area2(outer) < 0.0 {
            outer.reverse();
        }
        for h in holes {
            if signed_area2(h) > 0.0 {
                h.reverse();
            }
        }
    }

    /// All rings, outer first.
    pub fn rings(&self) -> impl Iterator<Item = &[DVec2]> {
        std::iter::once(self.outer.as_slice()).chain(self.holes.iter().map(|h| h.as_slice()))
    }

    /// Every boundary edge, W on the left; outer ring first, then holes in order.
    pub fn edges(&self) -> Vec<Edge> {
        let mut edges = Vec::new();
        for ring in self.rings() {
            let n = ring.len();
            for i in 0..n {
                edges.push(Edge {
                    a: ring[i],
                    b: ring[(i + 1) % n],
                });
            }
        }
        edges
    }

    /// Area of W (outer minus holes).
    pub fn area(&self) -> f64 {
        0.5 * (signed_area2(&self.outer) + self.holes.iter().map(|h| signed_area2(h)).sum::<f64>())
    }

    /// Axis-aligned bounding box (min, max).
    pub fn bbox(&self) -> (DVec2, DVec2) {
        let mut lo = DVec2::splat(f64::INFINITY);
        let mut hi = DVec2::splat(f64::NEG_INFINITY);
        for p in &self.outer {
            lo = lo.min(*p);
            hi = hi.max(*p);
        }
        (lo, hi)
    }

    /// Length of the whole boundary (outer and holes).
    pub fn perimeter(&self) -> f64 {
        self.edges().iter().map(|e| e.a.distance(e.b)).sum()
    }

    /// `p` lies on the boundary of W (exact).
    pub fn on_boundary(&self, p: DVec2) -> bool {
        self.edges().iter().any(|e| on_segment(e.a, e.b, p))
    }

    /// `p` lies in the closed set W (exact for the f64 input).
    pub fn contains(&self, p: DVec2) -> bool {
        if self.on_boundary(p) {
            return true;
        }
        inside_ring(&self.outer, p) && !self.holes.iter().any(|h| inside_ring(h, p))
    }

    /// Distance from `p` to the boundary, with the closest boundary point.
    pub fn boundary_distance(&self, p: DVec2) -> (f64, DVec2) {
        self.edges()
            .iter()
            .map(|e| closest_on_segment(e.a, e.b, p))
            .fold(
                (f64::INFINITY, p),
                |best, c| if c.0 < best.0 { c } else { best },
            )
    }

    /// The point at arc length `s` along the whole boundary (outer ring first,
    /// then holes), `s` taken modulo the perimeter. An edge holds the arc
    /// lengths from its start (included) to its end (excluded), so that the
    /// arc length of a ring's first vertex is that vertex, not the end of
    /// the ring before.
    pub fn point_at_arc_length(&self, s: f64) -> DVec2 {
        let edges = self.edges();
        let total = self.perimeter();
        let mut s = s.rem_euclid(total);
        for e in &edges {
            let len = e.a.distance(e.b);
            if s < len {
                return e.a + (e.b - e.a) * (s / len);
            }
            s -= len;
        }
        edges.last().map(|e| e.b).unwrap_or_default()
    }
}

/// Angle of a vector in [0, 2 pi).
pub fn angle_of(v: DVec2) -> f64 {
    v.y.atan2(v.x).rem_euclid(std::f64::consts::TAU)
}

/// A heading in degrees reduced into [0, 360), in degrees first: the f64
/// remainder is exact, then rounded once when a negative one is lifted by
/// 360, so any finite heading keeps its place on the circle (-1e20 is 80,
/// 1e20 is 280). Turned into radians before this, a heading of more than a
/// few thousand turns would lose its fraction of a turn (and past about
/// 1e16 degrees, everything).
///
/// ```
/// use locspace::geometry::heading_deg;
/// assert_eq!(heading_deg(-1e20), 80.0);
/// assert_eq!(heading_deg(-90.0), 270.0);
/// assert_eq!(heading_deg(720.5), 0.5);
/// assert_eq!(heading_deg(-1e-30), 0.0);
/// ```
pub fn heading_deg(d: f64) -> f64 {
    let r = d.rem_euclid(360.0);
    // A tiny negative remainder lifted by 360 rounds to 360 itself.
    if r >= 360.0 { 0.0 } else { r }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn square() -> Workspace {
        Workspace::new(
            vec![
                DVec2::new(0.0, 0.0),
                DVec2::new(0.0, 10.0),
                DVec2::new(10.0, 10.0),
                DVec2::new(10.0, 0.0),
            ],
            vec![vec![
                DVec2::new(4.0, 4.0),
                DVec2::new(6.0, 4.0),
                DVec2::new(6.0, 6.0),
                DVec2::new(4.0, 6.0),
            ]],
        )
    }

    #[test]
    fn orientation_is_normalised() {
        let w = square();
        assert!(signed_area2(&w.outer) > 0.0);
        assert!(signed_area2(&w.holes[0]) < 0.0);
        assert_eq!(w.area(), 96.0);
    }

    #[test]
    fn closed_containment() {
        let w = square();
        assert!(w.contains(DVec2::new(0.0, 5.0)));
        assert!(w.contains(DVec2::new(4.0, 5.0)));
        assert!(!w.contains(DVec2::new(5.0, 5.0)));
        assert!(!w.contains(DVec2::new(-0.1, 5.0)));
        assert!(w.contains(DVec2::new(1.0, 1.0)));
    }

    #[test]
    fn crossing_is_exact() {
        let (a, b) = (DVec2::new(0.0, 0.0), DVec2::new(1.0, 1.0));
        assert!(segments_intersect(
            a,
            b,
            DVec2::new(0.0, 1.0),
            DVec2::new(1.0, 0.0)
        ));
        assert!(segments_intersect(
            a,
            b,
            DVec2::new(1.0, 1.0),
            DVec2::new(2.0, 0.0)
        ));
        assert!(!segments_intersect(
            a,
            b,
            DVec2::new(0.0, 0.5),
            DVec2::new(0.4, 0.9)
        ));
    }

    #[test]
    fn arc_length_walks_the_boundary() {
        let w = square();
        assert_eq!(w.perimeter(), 48.0);
        let p = w.point_at_arc_length(5.0);
        assert!(w.on_boundary(p));
    }
}
