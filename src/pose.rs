//! The independent pose test: does a sensor at pose (X, theta) see landmark
//! B? Straight from DESIGN.md section 1, in f64, with no grid, no margins and
//! none of the engine's code: each sensor placed at its mounting position
//! (X plus its offset turned by theta), range, angle, the marker's cone and
//! distance band from there, and the segment from there to B checked
//! against every boundary edge (so a sensor outside W sees nothing).
//!
//! A landmark is anything [`Target`]: a bare position (seen from all
//! directions at any distance the sensor allows) or a scene's
//! [`Landmark`] with its marker.
//!
//! This is the judge of the conservative property (tests sample poses in
//! localizable voxels and ask it) and of the planner's trajectories.
//! Degenerate touching (a segment running exactly along a wall) is decided
//! by the exact containment of the pieces' midpoints.

use crate::geometry::{Workspace, orient};
use crate::scene::{Landmark, Marker, Sensor, Sensors};
use glam::DVec2;

/// A landmark as the pose test sees it.
pub trait Target {
    /// Its position.
    fn at(&self) -> DVec2;
    /// Where it can be detected from.
    fn marker(&self) -> Marker {
        Marker::ANY
    }
}

impl Target for DVec2 {
    fn at(&self) -> DVec2 {
        *self
    }
}

impl Target for Landmark {
    fn at(&self) -> DVec2 {
        self.pos
    }
    fn marker(&self) -> Marker {
        self.marker
    }
}

impl<T: Target> Target for &T {
    fn at(&self) -> DVec2 {
        (*self).at()
    }
    fn marker(&self) -> Marker {
        (*self).marker()
    }
}

/// Marker `m` at `b` is detected from `x`: the angle between its normal
/// and x - b at most its max incidence, and min_range <= |x - b| <= range.
pub fn detected_from(m: &Marker, b: DVec2, x: DVec2) -> bool {
    let d = x - b;
    let dist = d.length();
    if dist < m.min_range || m.range.is_some_and(|r| dist > r) {
        return false;
    }
    match m.cone() {
        None => true,
        Some((normal, max_incidence)) => {
            let n = DVec2::new(normal.cos(), normal.sin());
            n.perp_dot(d).atan2(n.dot(d)).abs() <= max_incidence
        }
    }
}

/// The closed segment [x, b] lies in the closed set W.
pub fn segment_in_w(ws: &Workspace, x: DVec2, b: DVec2) -> bool {
    if !ws.contains(x) || !ws.contains(b) {
        return false;
    }
    let d = b - x;
    let len2 = d.length_squared();
    if len2 == 0.0 {
        return true;
    }
    // Parameters where the segment meets the boundary cut it into pieces;
    // each piece lies wholly inside or outside W, judged at its midpoint.
    let mut ts = vec![0.0, 1.0];
    for ring in ws.rings() {
        let n = ring.len();
        for k in 0..n {
            let (p, q) = (ring[k], ring[(k + 1) % n]);
            let (o1, o2) = (orient(x, b, p), orient(x, b, q));
            if o1 == 0.0 && o2 == 0.0 {
                for e in [p, q] {
                    let t = (e - x).dot(d) / len2;
                    if (0.0..=1.0).contains(&t) {
                        ts.push(t);
                    }
                }
                continue;
            }
            if o1 * o2 > 0.0 {
                continue;
            }
            let (o3, o4) = (orient(p, q, x), orient(p, q, b));
            if o3 * o4 > 0.0 {
                continue;
            }
            // The lines cross within both segments. Where an endpoint lies
            // exactly on the other line the crossing is that endpoint: a
            // solve there, with the lines nearly parallel (a landmark on a
            // wall seen from beside the same wall), lands a rounding error
            // short of it and leaves a sliver whose midpoint is judged on
            // the wall's wrong side. Otherwise solve for t.
            let t = if o3 == 0.0 {
                0.0
            } else if o4 == 0.0 {
                1.0
            } else if o1 == 0.0 {
                (p - x).dot(d) / len2
            } else if o2 == 0.0 {
                (q - x).dot(d) / len2
            } else {
                let e = q - p;
                let den = d.perp_dot(e);
                if den == 0.0 {
                    continue;
                }
                (p - x).perp_dot(e) / den
            };
            ts.push(t.clamp(0.0, 1.0));
        }
    }
    ts.sort_by(f64::total_cmp);
    ts.windows(2)
        .filter(|w| w[1] - w[0] > 1e-12)
        .all(|w| ws.contains(x + d * ((w[0] + w[1]) * 0.5)))
}

/// The robot at (x, theta) sees landmark `target`: one of its sensors
/// does ([`head_sees`]).
pub fn sees(ws: &Workspace, sensor: &Sensors, x: DVec2, theta: f64, target: impl Target) -> bool {
    let b = target.at();
    let marker = target.marker();
    // Sensors at one position share the walls' verdict (all of them, for
    // a robot whose sensors sit at its centre).
    let mut blocked: Option<DVec2> = None;
    (sensor.list.iter()).any(|h| {
        let at = mounted_at(h, x, theta);
        if blocked == Some(at) || !head_in_view(h, at, theta, b) || !detected_from(&marker, b, at) {
            return false;
        }
        let clear = segment_in_w(ws, at, b);
        if !clear {
            blocked = Some(at);
        }
        clear
    })
}

/// Sensor `h` of a robot at (x, theta) sees landmark `target`: from its
/// mounting position ([`mounted_at`]), within its range and nearest
/// distance, within half its opening of its own heading theta + yaw, the
/// marker detected from there, the segment from there to b in W.
pub fn head_sees(ws: &Workspace, h: &Sensor, x: DVec2, theta: f64, target: impl Target) -> bool {
    let b = target.at();
    let at = mounted_at(h, x, theta);
    head_in_view(h, at, theta, b)
        && detected_from(&target.marker(), b, at)
        && segment_in_w(ws, at, b)
}

/// Where sensor `h` stands when the robot is at (x, theta): x plus its
/// offset (robot frame: along the heading, to the left) turned by theta.
/// Computed here, not taken from the scene's helper, so that the judge
/// shares no code with what it judges.
pub fn mounted_at(h: &Sensor, x: DVec2, theta: f64) -> DVec2 {
    let (s, c) = theta.sin_cos();
    let o = h.offset;
    x + DVec2::new(c * o.x - s * o.y, s * o.x + c * o.y)
}

/// Range, nearest distance and opening of sensor `h` standing at `x`
/// (no walls, no marker).
fn head_in_view(h: &Sensor, x: DVec2, theta: f64, b: DVec2) -> bool {
    let d = b - x;
    let dist = d.length();
    if dist == 0.0 || dist < h.min_range || h.range.is_some_and(|r| dist > r) {
        return false;
    }
    let a = theta + h.yaw;
    let heading = DVec2::new(a.cos(), a.sin());
    let angle = heading.perp_dot(d).atan2(heading.dot(d)).abs();
    angle <= h.fov * 0.5
}

/// Landmarks seen from (x, theta), by index.
pub fn seen<T: Target>(
    ws: &Workspace,
    sensor: &Sensors,
    landmarks: &[T],
    x: DVec2,
    theta: f64,
) -> Vec<usize> {
    (0..landmarks.len())
        .filter(|&b| sees(ws, sensor, x, theta, &landmarks[b]))
        .collect()
}

/// The pose is localizable: at least l landmarks seen.
pub fn localizable<T: Target>(
    ws: &Workspace,
    sensor: &Sensors,
    landmarks: &[T],
    x: DVec2,
    theta: f64,
) -> bool {
    let mut n = 0;
    for b in landmarks {
        if sees(ws, sensor, x, theta, b) {
            n += 1;
            if n >= sensor.min_landmarks {
                return true;
            }
        }
    }
    false
}

#[cfg(test)]
mod tests {
    use super::*;

    fn room() -> Workspace {
        Workspace::new(
            vec![
                DVec2::new(0.0, 0.0),
                DVec2::new(10.0, 0.0),
                DVec2::new(10.0, 10.0),
                DVec2::new(0.0, 10.0),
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
    fn obstacle_blocks_and_walls_host_landmarks() {
        let w = room();
        assert!(!segment_in_w(
            &w,
            DVec2::new(1.0, 5.0),
            DVec2::new(9.0, 5.0)
        ));
        assert!(segment_in_w(&w, DVec2::new(1.0, 1.0), DVec2::new(0.0, 5.0)));
        // Through the obstacle corner to corner: blocked; along its wall: in W.
        assert!(!segment_in_w(
            &w,
            DVec2::new(2.0, 2.0),
            DVec2::new(6.0, 6.0)
        ));
        assert!(segment_in_w(&w, DVec2::new(2.0, 6.0), DVec2::new(6.0, 6.0)));
    }

    /// In a convex W every segment between two of its points lies in W:
    /// from points a hair inside a wall (down to 1e-9) to every vertex,
    /// the segment nearly along the wall when the vertex ends that wall.
    /// The first case is the one a stress run of the conservative check
    /// found (a cell corner 72 um inside the wall a landmark ends).
    #[test]
    fn in_a_convex_w_a_point_beside_a_wall_sees_every_vertex() {
        let found = Workspace::new(
            vec![
                DVec2::new(19.502699355654556, 12.06366133459129),
                DVec2::new(4.898061433455156, 16.64595744469959),
                DVec2::new(2.583489137123606, 13.654261447090096),
                DVec2::new(6.825483073092052, 4.935555900563113),
                DVec2::new(14.726304189619334, 1.2406574712673795),
            ],
            vec![],
        );
        let x = DVec2::new(6.813291691756343, 16.044966412481962);
        assert!(segment_in_w(&found, x, found.outer[1]));
        let mut rng = crate::optimize::Rng::new(7);
        let mut unit = || rng.f64();
        let mut checked = 0;
        for _ in 0..300 {
            let n = 3 + (unit() * 6.0) as usize;
            let c = DVec2::new(unit() * 20.0, unit() * 20.0);
            let r = 1.0 + unit() * 10.0;
            let mut angles: Vec<f64> = (0..n).map(|_| unit() * std::f64::consts::TAU).collect();
            angles.sort_by(f64::total_cmp);
            let ring: Vec<DVec2> = angles
                .iter()
                .map(|a| c + DVec2::new(a.cos(), a.sin()) * r)
                .collect();
            let ws = Workspace::new(ring.clone(), vec![]);
            for k in 0..n {
                let (p, q) = (ring[k], ring[(k + 1) % n]);
                let on = p + (q - p) * unit();
                let inward = (c - on).normalize_or_zero();
                let off = [1e-3, 1e-5, 1e-7, 1e-9][(unit() * 4.0) as usize % 4];
                let x = on + inward * off;
                if !ws.contains(x) {
                    continue;
                }
                for &v in &ring {
                    assert!(
                        segment_in_w(&ws, x, v),
                        "convex W {ring:?}: {x:?} ({off} inside edge {k}) to vertex {v:?}"
                    );
                    checked += 1;
                }
            }
        }
        assert!(checked > 3000, "{checked} segments checked");
    }

    /// A marker facing +y within 60 degrees, seen from 1 to 4 away.
    #[test]
    fn markers_cone_and_band() {
        let m = Marker {
            normal: Some(std::f64::consts::FRAC_PI_2),
            max_incidence: 60f64.to_radians(),
            min_range: 1.0,
            range: Some(4.0),
        };
        let b = DVec2::new(5.0, 0.0);
        assert!(detected_from(&m, b, DVec2::new(5.0, 2.0)));
        assert!(detected_from(&m, b, DVec2::new(6.0, 1.0)));
        assert!(!detected_from(&m, b, DVec2::new(7.0, 1.0))); // 63.4 degrees off
        assert!(!detected_from(&m, b, DVec2::new(5.0, 0.5))); // too near
        assert!(!detected_from(&m, b, DVec2::new(5.0, 4.5))); // too far
        let free = Marker { normal: None, ..m };
        assert!(detected_from(&free, b, DVec2::new(5.0, -2.0)));
    }

    #[test]
    fn angle_and_range() {
        let w = room();
        let s = Sensors::single(Some(3.0), 90f64.to_radians(), 1);
        let x = DVec2::new(1.0, 1.0);
        assert!(sees(&w, &s, x, 0.0, DVec2::new(3.0, 1.0)));
        assert!(!sees(&w, &s, x, std::f64::consts::PI, DVec2::new(3.0, 1.0)));
        assert!(!sees(&w, &s, x, 0.0, DVec2::new(5.0, 1.0)));
    }

    /// A rear sensor sees behind; each sensor keeps its own range and
    /// nearest distance; a landmark counts when any one sees it.
    #[test]
    fn each_sensor_its_own_yaw_opening_and_band() {
        let w = room();
        let head = |name: &str, yaw: f64, fov: f64, range: Option<f64>, min_range: f64| Sensor {
            name: name.into(),
            yaw: f64::to_radians(yaw),
            fov: f64::to_radians(fov),
            range,
            min_range,
            offset: DVec2::ZERO,
        };
        let s = Sensors {
            min_landmarks: 1,
            list: vec![
                head("front", 0.0, 90.0, Some(3.0), 0.0),
                head("rear", 180.0, 60.0, Some(8.0), 1.5),
            ],
            listed: true,
        };
        let x = DVec2::new(5.0, 2.0);
        let ahead = DVec2::new(7.0, 2.0);
        let behind_near = DVec2::new(4.0, 2.0);
        let behind_far = DVec2::new(1.0, 2.0);
        assert!(sees(&w, &s, x, 0.0, ahead));
        assert!(head_sees(&w, &s.list[0], x, 0.0, ahead));
        assert!(!head_sees(&w, &s.list[1], x, 0.0, ahead));
        // Behind: the rear sensor, but not nearer than 1.5.
        assert!(sees(&w, &s, x, 0.0, behind_far));
        assert!(!sees(&w, &s, x, 0.0, behind_near));
        // Turned around: the front sensor sees what was behind, within 3.
        assert!(sees(&w, &s, x, std::f64::consts::PI, behind_near));
        assert!(!head_sees(
            &w,
            &s.list[0],
            x,
            std::f64::consts::PI,
            behind_far
        ));
        assert!(!sees(&w, &s, x, std::f64::consts::PI, behind_far));
        // ... and the rear one what was ahead, 2 away (beyond its 1.5).
        assert!(head_sees(&w, &s.list[1], x, std::f64::consts::PI, ahead));
        // Beyond every range.
        assert!(!sees(
            &w,
            &s,
            DVec2::new(0.5, 0.5),
            0.0,
            DVec2::new(9.5, 0.5)
        ));
        assert_eq!(
            seen(&w, &s, &[ahead, behind_far, behind_near], x, 0.0),
            [0, 1]
        );
    }
    /// A sensor mounted off the centre sees from where it stands, turned
    /// with the robot, and sees nothing when that lies outside W.
    #[test]
    fn a_mounted_sensor_sees_from_its_offset() {
        let w = room();
        let head = |x: f64, y: f64, fov: f64| Sensor {
            name: "m".into(),
            yaw: 0.0,
            fov: f64::to_radians(fov),
            range: Some(3.0),
            min_range: 0.0,
            offset: DVec2::new(x, y),
        };
        let one = |h: Sensor| Sensors {
            min_landmarks: 1,
            list: vec![h],
            listed: true,
        };
        let (x, quarter) = (DVec2::new(1.0, 1.0), std::f64::consts::FRAC_PI_2);
        // 1 ahead: from (2, 1) the landmark 2.5 away is within range, from
        // the centre (3.5 away) it would not be.
        let ahead = one(head(1.0, 0.0, 90.0));
        let centred = one(head(0.0, 0.0, 90.0));
        let b = DVec2::new(4.5, 1.0);
        assert!(sees(&w, &ahead, x, 0.0, b));
        assert!(!sees(&w, &centred, x, 0.0, b));
        assert_eq!(mounted_at(&ahead.list[0], x, 0.0), DVec2::new(2.0, 1.0));
        // Turned a quarter: the sensor stands at (1, 2), looking up.
        let at = mounted_at(&ahead.list[0], x, quarter);
        assert!((at - DVec2::new(1.0, 2.0)).length() < 1e-12, "{at:?}");
        assert!(sees(&w, &ahead, x, quarter, DVec2::new(1.0, 4.5)));
        assert!(!sees(&w, &centred, x, quarter, DVec2::new(1.0, 4.5)));
        assert!(!sees(&w, &ahead, x, quarter, b));
        // 1 to the left of a robot at (0.5, 5) beside the wall x = 0:
        // facing -x the sensor stands at (0.5, 4), facing -y at (1.5, 5),
        // facing +y at (-0.5, 5), outside W, where it sees nothing, not
        // even a landmark on the wall beside it.
        let left = one(head(0.0, 1.0, 360.0));
        let near_wall = DVec2::new(0.5, 5.0);
        let at = mounted_at(&left.list[0], near_wall, std::f64::consts::PI);
        assert!((at - DVec2::new(0.5, 4.0)).length() < 1e-12, "{at:?}");
        let at = mounted_at(&left.list[0], near_wall, -quarter);
        assert!((at - DVec2::new(1.5, 5.0)).length() < 1e-12, "{at:?}");
        let outside = mounted_at(&left.list[0], near_wall, quarter);
        assert!((outside - DVec2::new(-0.5, 5.0)).length() < 1e-12);
        for lm in [
            DVec2::new(2.5, 5.0),
            DVec2::new(0.0, 6.0),
            DVec2::new(0.0, 5.0),
        ] {
            assert!(!sees(&w, &left, near_wall, quarter, lm), "{lm:?}");
            assert!(!head_sees(&w, &left.list[0], near_wall, quarter, lm));
            assert!(sees(&w, &left, near_wall, -quarter, lm), "{lm:?}");
        }
    }
}
